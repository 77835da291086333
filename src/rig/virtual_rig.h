/* SPDX-License-Identifier: GPL-3.0-or-later */
/* virtual_rig.h - the rig logic (firmware/common/rig.c) on a simulated plant, served over
 * a pseudo-terminal or serial device, with fault injection; and the offline reference
 * simulations a lockstep session against it must reproduce (docs/rig.md). */
#ifndef FLEXARM_VIRTUAL_RIG_H
#define FLEXARM_VIRTUAL_RIG_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "config/config.h"
#include "run/run.h"
#include "sim/sim.h"

typedef enum {
    FA_VFAULT_DROP = 0,        /* drop SAMPLE frames: every N-th, or with probability P */
    FA_VFAULT_CORRUPT,         /* flip a byte in SAMPLE frames: every N-th, or with probability P */
    FA_VFAULT_STALL,           /* stop answering (no input, no periods, no output) for ARG seconds */
    FA_VFAULT_DISCONNECT,      /* close the line and exit */
    FA_VFAULT_FAULT,           /* the rig latches a fault: ARG sensor (default) or estop */
    FA_VFAULT_IGNORE,          /* COMMANDs never reach the rig logic */
    FA_VFAULT_NOISE,           /* a burst of ARG random bytes on the line, both ways: into SAMPLE PERIOD
                                  and into the next COMMAND frame the host sends after it */
    FA_VFAULT_ENCODER          /* the encoder reads ARG rad more from PERIOD on (a miscount) */
} fa_vfault_kind;

typedef struct {
    int kind;                  /* fa_vfault_kind */
    long every;                /* drop/corrupt: every N-th SAMPLE (0: use prob) */
    double prob;               /* drop/corrupt: probability per SAMPLE */
    double seconds;            /* stall */
    long bytes;                /* noise: the burst's length */
    double shift;              /* encoder: the shift [rad] */
    int estop;                 /* fault: 1 = local emergency stop, 0 = failed sensor read */
    long at;                   /* first period it applies to */
} fa_vfault;

#define FA_VRIG_MAX_FAULTS 8

/* Parse "KIND[:ARG][@PERIOD]".  drop:N / drop:P, corrupt:N / corrupt:P (from period 0),
 * stall:SECONDS, disconnect, fault[:sensor|estop], ignore, noise:BYTES, encoder:RAD (from
 * period 50 unless @PERIOD).
 * Returns 0, or -1 with a message. */
int fa_vfault_parse(const char *spec, fa_vfault *f, char *err, size_t errlen);

typedef struct {
    const char *device;        /* NULL: create a pseudo-terminal and print its path */
    int lockstep;              /* one period per COMMAND */
    int n_faults;
    fa_vfault faults[FA_VRIG_MAX_FAULTS];
    int quiet;                 /* no diagnostics on stderr */
    int cpu;                   /* >= 0: run on that CPU only (--cpu); -1: any */
    int has_start_angle;       /* the plant starts at rest at start_angle [rad] (motor), the beam in
                                  equilibrium; otherwise at the experiment's start, as the simulator */
    double start_angle;
    int sessions;              /* exit at the STOP that ends the sessions-th session (0: 1) */
} fa_vrig_opts;

/* Serve the configured plant until the host sends STOP (exit 0; with o->sessions, the STOP
 * that ends that many sessions, a clearing STOP of a latched one included), SIGINT/SIGTERM (0), an
 * injected disconnect (0), or a set-up failure (1/2, message in err).  Prints the pty
 * path on stdout (one line, flushed) and nothing else on stdout. */
int fa_vrig_serve(const fa_config *cfg, const fa_vrig_opts *o, char *err, size_t errlen);

/* The simulator a virtual rig for this config runs: the config's plant and sensors, the
 * encoder at fa_rig_counts_per_rev; delay 0 when the rig applies commands itself. */
void fa_vrig_sim_opts(const fa_config *cfg, int rig_applies_delay, fa_sim_opts *o);

/* The plant I/O of the offline reference: the config's simulator seen through the wire,
 * i.e. every measurement and command rounded exactly as a SAMPLE / COMMAND carries it. */
typedef struct {
    fa_sim *sim;
    uint32_t cpr;
    double T;
} fa_wire_io_ctx;
fa_plant_io fa_wire_plant_io(fa_wire_io_ctx *w);

/* Sample the simulator as the virtual rig's sensors do (SAMPLE fields). */
void fa_vrig_measure(fa_sim *sim, uint32_t cpr, fa_sample *raw, int32_t *counts, float *tip, float *inter,
                     float *current);

/* The offline reference of a lockstep session: current mode = fa_run over the wire I/O;
 * inner mode = the same plant with the inner loop where the rig runs it (θmr taken one
 * period after the sample it was computed from, as over the wire).  Writes the standard
 * trace to `trace` (may be NULL); returns 0 or 1 (message in err). */
int fa_vrig_reference_run(const fa_config *cfg, const fa_controllers *ctl, FILE *trace, fa_metrics *m, char *err,
                          size_t errlen);

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* rig_session.h - the host side of a rig session over a serial port (docs/rig.md).
 *
 * The rig sets the pace: it samples every period and sends a SAMPLE; the host answers
 * each SAMPLE with one COMMAND (current [A], or θmr [rad] when the rig closes the inner
 * loop).  The control loop allocates nothing and prints nothing: trace rows go to a
 * preallocated ring drained by a writer thread, per-period timings to preallocated
 * arrays that are summarised after the run. */
#ifndef FLEXARM_RIG_SESSION_H
#define FLEXARM_RIG_SESSION_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "config/config.h"
#include "flexarm/protocol.h"
#include "run/run.h"
#include "sim/sim.h"

/* Encoder resolution used when the config's sensors are ideal (encoder_cpr = 0): 2^22
 * counts per revolution, 1.5 µrad. */
#define FA_RIG_DEFAULT_CPR 4194304u

/* Encoder counts per revolution a rig for this config has (config value or the default). */
uint32_t fa_rig_counts_per_rev(const fa_config *cfg);

/* A SAMPLE as the controllers see it: θm from the counts (2π/cpr each, the encoder
 * quantisation of the simulator), θ1..θn-1 from the intermediate sensors, θn the tip,
 * t = index·T.  The one conversion used by the session and the reference simulations. */
void fa_rig_sample_convert(const fa_msg_sample *m, uint32_t cpr, int n_masses, double T, fa_sample *out);

/* ---- the session ------------------------------------------------------------------------ */
typedef struct {
    const char *device;          /* NULL: [rig] device */
    const char *out_dir;         /* where trace.csv and summary.ini go (must exist) */
    int quiet;
    int accept_design_mismatch;  /* run a rig whose design hash is not the config's (START with hash 0) */
    int clear_fault;             /* clear a latched fault that needs a person (e-stop, limits, sensor) */
    const char *live;            /* --live[=MODE]: NULL none, "window", "png:FILE", "term" (rig/live_view.h) */
    int cpu;                     /* >= 0: the control loop runs on that CPU only (--cpu); -1: any */
} fa_rig_session_opts;

typedef struct {
    long periods;                /* SAMPLEs answered */
    long samples_missed;         /* gaps in the SAMPLE index (dropped or corrupt frames) */
    long overruns;               /* periods the rig ran without a fresh COMMAND, or answers later than T */
    long overruns_rig, overruns_host, overruns_transport; /* the same by cause (they add up to overruns) */
    int cpu;                     /* the CPU the loop was bound to (--cpu), -1 any */
    long frames_ok, frames_corrupt;
    long trace_rows_lost;        /* rows the writer thread could not keep up with */
    long host_behind_max;        /* most SAMPLEs answered in a row that were queued before the last COMMAND */
    double jitter_p50_us, jitter_p99_us, jitter_max_us;     /* |SAMPLE interval - T| at the host */
    double rig_jitter_p50_us, rig_jitter_p99_us, rig_jitter_max_us; /* the same on the rig's SAMPLE timestamps */
    double latency_p50_us, latency_p99_us, latency_max_us;  /* COMMAND written -> first SAMPLE echoing it */
    double reaction_p50_us, reaction_p99_us, reaction_max_us; /* SAMPLE received -> its COMMAND written */
    int sched_fifo, mlocked;
    long home_offset_counts;     /* homing: the encoder's reading of the move's start, counts */
    double home_offset_rad;      /* the same in rad (rig frame = trajectory frame + this) */
    char rig_name[FA_PROTO_NAME_LEN];
    /* the design's identity (flexarm/design_hash.h) */
    uint32_t design_hash;        /* the config's coefficients (as `design` and the emitted header show) */
    uint32_t expected_hash;      /* the design hash the host expects in HELLO (with the rig's parameters) */
    uint32_t rig_design_hash;    /* HELLO's design hash */
    uint32_t rig_coeff_hash;     /* the rig's coefficients' hash (its HELLO blocks 0-3) */
    char rig_design_name[FA_PROTO_DESIGN_NAME_LEN];
    int rig_clock;               /* fa_clock_source */
    int design_mismatch;         /* the hashes differ (run only with accept_design_mismatch) */
    char design_diff[256];       /* what differs, when they do */
    char fault_cleared[64];      /* the latched fault this session cleared before START, "" none */
    long resends;                /* COMMANDs sent again (no SAMPLE within [rig] resend_periods) */
    long cmd_gap_flags;          /* SAMPLEs with FA_STATUS_CMD_GAP: the rig saw a COMMAND sequence gap */
    long live_frames, live_dropped, live_samples_lost;   /* the live view (--live): frames drawn, dropped */
    fa_metrics metrics;
    char failure[512];           /* empty on success */
} fa_rig_session_result;

/* Run the configured experiment on the rig.  Writes out_dir/trace.csv (the simulation's
 * columns plus rig_time_us and seq) and out_dir/summary.ini, each complete or absent
 * (base/outfile.h), after removing the files of an earlier run.  Returns the exit code:
 * 0 ok, 1 runtime failure, safety stop or the first failed write (message in err, also in
 * res->failure), 2 the device does not exist or the config cannot run on a rig, 130/143
 * stopped by SIGINT/SIGTERM (summary status = interrupted). */
int fa_rig_session_run(const fa_config *cfg, const fa_controllers *ctl, const fa_rig_session_opts *o,
                       fa_rig_session_result *res, char *err, size_t errlen);

/* Write the trace header with the rig columns. */
void fa_rig_trace_header(FILE *f, int n_masses);
/* One trace row with the rig columns. */
void fa_rig_trace_write(FILE *f, const fa_trace_row *r, int n_masses, uint32_t rig_time_us, uint32_t seq);

#endif

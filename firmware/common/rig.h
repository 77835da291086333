/* SPDX-License-Identifier: MIT */
/* rig.h - the portable rig logic: the rig side of the wire protocol (docs/firmware.md).
 *
 * Per sampling period (tick), in this order:
 *   1. apply a current: in current mode the latest COMMAND (checked against the
 *      current limit first); in inner mode the current the loop chose at the previous
 *      tick -- the one-sample computation delay of the paper's inner-loop model (M(z),
 *      eq. 64); 0 before the first COMMAND and whenever something is latched;
 *   2. read encoder, tip/intermediate sensors and measured current (the sampling instant);
 *   3. check the sensor read, the motor-angle limit and the COMMAND watchdog;
 *   4. inner mode: run the inner loop (include/flexarm/inner.h) on the latest θmr and
 *      the new θm, and check its current against the limit;
 *   5. send a SAMPLE.
 * A limit, the watchdog, a failed sensor read or a bad COMMAND zeroes the current at once
 * and latches a fault (FAULT sent once, SAMPLEs keep coming with FA_STATUS_FAULT) until
 * STOP.  ESTOP zeroes the current on receipt and is latched likewise.  START is refused
 * while anything is latched.
 */
#ifndef FLEXARM_RIG_H
#define FLEXARM_RIG_H

#include <stddef.h>
#include <stdint.h>

#include "flexarm/design_hash.h"
#include "flexarm/inner.h"
#include "flexarm/protocol.h"
#include "flexarm/types.h"
#include "rig_hal.h"

#ifndef FA_RIG_TX_QUEUE
#define FA_RIG_TX_QUEUE 512   /* bytes of outgoing frames buffered while the UART is busy */
#endif

typedef struct {
    const char *name;             /* reported in HELLO (15 characters kept) */
    uint8_t sensors;              /* FA_SENSOR_* bits */
    int n_intermediate;           /* intermediate sensors, 0..FA_PROTO_MAX_INTER */
    uint32_t counts_per_rev;      /* encoder counts per motor revolution, > 0 */
    fa_real current_limit;        /* |current| above this faults [A], > 0 */
    fa_real angle_limit;          /* |θm| above this faults [rad], > 0 */
    uint32_t min_period_us, max_period_us;  /* accepted START periods */
    uint32_t watchdog_us;         /* default COMMAND watchdog (START may override), > 0 */
    const fa_inner_coeffs *inner; /* inner-loop coefficients; NULL: inner mode unavailable */
    int lockstep;                 /* non-zero: fa_rig_poll never runs a period by the clock;
                                     the driver calls fa_rig_step_period */
    uint32_t baud;                /* the line's speed, in HELLO and the design hash (0: not a UART) */
    uint8_t clock_source;         /* fa_clock_source, in HELLO */
    const char *design_name;      /* the config the inner loop came from (NULL: the emitted
                                     header's FLEXARM_DESIGN_NAME, or none) */
} fa_rig_config;

typedef struct {
    uint32_t frames_ok;           /* same as the decoder's, kept for STATUS */
    uint32_t commands;            /* COMMANDs accepted */
    uint32_t cmd_seq_gaps;        /* COMMANDs whose seq was not the previous + 1 */
    uint32_t cmd_repeats;         /* COMMANDs sent again by the host (the seq of the latest): the
                                     last SAMPLE is sent again, no period runs */
    uint32_t ignored;             /* valid frames that made no sense in the current state */
    uint32_t samples;             /* SAMPLEs queued */
    uint32_t overruns;            /* periods started late */
    uint32_t tx_dropped;          /* frames that did not fit the TX queue */
} fa_rig_counters;

typedef struct {
    fa_rig_config cfg;
    fa_rig_hal hal;
    fa_proto_decoder dec;
    fa_inner_state inner_state;

    int running;                  /* a session is active (START accepted, no STOP yet) */
    int mode;                     /* fa_rig_mode of the session */
    uint16_t fault;               /* latched fa_fault_code, 0 = none */
    int estop;                    /* ESTOP latched */
    uint32_t period_us, watchdog_us;
    uint32_t next_tick_us;        /* clock value of the next period (clock mode) */
    uint32_t last_cmd_us;         /* clock value when the last valid COMMAND arrived (or START) */
    uint32_t index;               /* period number since START */

    fa_real cmd_value;            /* latest COMMAND value: current [A] or θmr [rad] */
    uint16_t cmd_seq;             /* its seq */
    int have_cmd, cmd_fresh, cmd_gap;
    int inner_started;            /* the inner loop was seeded at the first COMMAND */
    fa_real next_current;         /* chosen at the last tick, applied at the next */
    fa_real applied_current;      /* what the drive was last told */
    int overrun;

    int config_fault;             /* the inner loop is for another arm than the sensors measure:
                                     FAULT CONFIG after each HELLO, every START refused */
    fa_real config_detail;        /* the masses that inner loop is for */

    uint32_t block_hash[FA_DESIGN_BLOCKS]; /* the design's identity (HELLO, flexarm/design_hash.h) */
    uint32_t design_hash;
    uint8_t design_flags;
    fa_msg last_sample;           /* sent again when the host repeats the COMMAND it answers */
    int have_sample;

    uint16_t tx_seq;
    uint8_t tx[FA_RIG_TX_QUEUE];
    size_t tx_head, tx_len;       /* ring buffer */
    fa_rig_counters count;

    /* rig-side stops and the clock (fa_rig_estop_input, fa_rig_clock_fallback) */
    int estop_input;              /* the local e-stop input is active (debounced by the board) */
    int clock_fallback;           /* the MCU runs on its fallback clock: CLOCK after every HELLO */
    uint8_t clock_event;          /* FA_CLOCK_AT_BOOT / FA_CLOCK_AT_RUNTIME */
    uint32_t clock_hz;            /* the core clock then */
    uint16_t cpu_fault;           /* the exception that caused the last reset, 0 = none */
    uint32_t cpu_fault_pc;        /* its stacked PC */
} fa_rig;

/* Validate the configuration, make the drive safe (current 0) and queue a HELLO.
 * Returns FA_OK or FA_EINVAL (then the rig must not be polled).  An inner loop designed
 * for another number of masses than the sensors measure is not FA_EINVAL: the rig then
 * talks, sends FAULT CONFIG (detail: the loop's masses) after every HELLO and refuses
 * every START with it, so that the host can say why. */
int fa_rig_init(fa_rig *rig, const fa_rig_config *cfg, const fa_rig_hal *hal);

/* Main-loop work, non-blocking: drain received bytes and act on them, run a period when
 * its time has come (not in lockstep), and push queued bytes to the UART. */
void fa_rig_poll(fa_rig *rig);

/* Run exactly one period now (a lockstep driver: one per COMMAND).  Does nothing unless
 * a session is running.  Queued output is flushed by the next fa_rig_poll. */
void fa_rig_step_period(fa_rig *rig);

/* Emergency stop from the rig side (e.g. a button): as if ESTOP had been received. */
void fa_rig_estop(fa_rig *rig);

/* The local e-stop input, debounced by the board (rig_estop.h), given at every main-loop
 * pass.  Becoming active (or still active after a STOP) latches ESTOP as fa_rig_estop does
 * -- drive enable off, current 0 -- then sends RIG_STOP (FA_STOP_LOCAL_ESTOP, the period)
 * and FAULT ESTOP.  While it is active every START is refused (LATCHED). */
void fa_rig_estop_input(fa_rig *rig, int active);

/* The MCU fell back to its internal clock (sysclk_hz now): at boot (FA_CLOCK_AT_BOOT, the
 * crystal did not start) or at run time (FA_CLOCK_AT_RUNTIME, the clock security system).
 * While running: the drive goes off and FAULT CLOCK (FA_FAULT_CLOCK) is latched, then CLOCK
 * and RIG_STOP (FA_STOP_CLOCK).  CLOCK is sent now and after every HELLO. */
void fa_rig_clock_fallback(fa_rig *rig, uint32_t sysclk_hz, int event);

/* The last reset followed a CPU fault (exception number, stacked PC; the board's fault
 * handlers record them): RIG_STOP (FA_STOP_CPU_FAULT) now and after every HELLO until the
 * next START. */
void fa_rig_cpu_fault_report(fa_rig *rig, int exception, uint32_t pc);

/* Motor angle [rad] from encoder counts. */
fa_real fa_rig_counts_to_rad(const fa_rig *rig, int32_t counts);

#endif /* FLEXARM_RIG_H */

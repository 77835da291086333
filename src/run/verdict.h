/* SPDX-License-Identifier: GPL-3.0-or-later */
/* verdict.h - what happened in a run, for summary.ini's `status` (docs/model.md, "Run verdicts").
 *
 *   unstable   the envelope of the tip error grows over the last part of the run;
 *   limit      the peak |θm − θn| exceeds [beam] max_deflection;
 *   saturated  the applied current sits at its limit for a large share of the move;
 *   ok         none of these.
 * `failed` (a runtime failure) is the caller's: it is not a verdict on the motion.
 *
 * The accumulator is fed one trace row at a time with fixed-size state (no allocation), so
 * the simulator loop and the rig session's real-time loop compute the same verdict; it is
 * part of the run metrics (run.h) and needs nothing from the caller.
 */
#ifndef FLEXARM_VERDICT_H
#define FLEXARM_VERDICT_H

#include <stdio.h>

#include "config/config.h"

/* The rules' constants (docs/model.md). */
#define FA_VERDICT_BLOCKS 96          /* envelope blocks over [0, duration] */
#define FA_VERDICT_GROWTH 1.5         /* unstable: late envelope > 1.5 x the early one */
#define FA_VERDICT_FLOOR_PCT 0.5      /* ... and > 0.5 % of the move (and > 6 tip-noise std) */
#define FA_VERDICT_SUSTAINED 1.0     /* unstable too: late envelope > the move (a bounded divergence) */
#define FA_VERDICT_MIN_BLOCKS 2       /* blocks per compared window, else not assessed */
#define FA_VERDICT_SAT_LEVEL 0.995    /* at the limit: |i| >= 0.995 x the current limit */
#define FA_VERDICT_SAT_SHARE 0.2      /* saturated: at the limit for >= 20 % of the move */
#define FA_VERDICT_BAND_PCT 5.0       /* the move lasts until the output is within 5 % of its end */

typedef enum { FA_STATUS_OK = 0, FA_STATUS_SATURATED = 1, FA_STATUS_LIMIT = 2, FA_STATUS_UNSTABLE = 3,
               FA_STATUS_FAILED = 4 } fa_run_status;

typedef struct {
    double T, duration, scale, floor, i_limit, defl_limit, t_start, t_quiet, target, end_ref;
    int motor_step;
    double t_arrive;                  /* last time the reference was not yet at its end */
    int move_done;                    /* output entered the band after the reference arrived */
    double t_move_end, t_sat, t_last;
    double blk[FA_VERDICT_BLOCKS];    /* max |tip error| per block; -1: no sample */
    long n;
} fa_verdict_acc;

typedef struct {
    int status;                       /* fa_run_status, the most severe that holds */
    int unstable, limit, saturated;   /* every rule on its own */
    double env_early, env_late;       /* envelope of the two compared windows [rad]; -1: not assessed */
    double window_start, window_mid, window_late, window_end;   /* early [start, mid), late [late, end] [s] */
    double growth;                    /* env_late / env_early; -1: not assessed */
    double floor;                     /* smallest envelope counted as growth [rad] */
    double max_deflection, defl_limit;   /* [rad] */
    double sat_time, move_time, sat_share, i_limit;   /* [s], [s], 1, [A] */
} fa_verdict;

void fa_verdict_init(fa_verdict_acc *a, const fa_config *cfg);
/* One row: time, reference at the end?, the error whose envelope is judged (tip − θnr, or
 * θm − θmr for a motor step), the output and its target, the applied current. */
void fa_verdict_add(fa_verdict_acc *a, double t, double theta_ref, double err, double y, double current);
void fa_verdict_finish(const fa_verdict_acc *a, double max_deflection, fa_verdict *v);

const char *fa_status_name(int status);
/* fa_run's return value when a signal stopped it; as fa_verdict_write_ini's `failed`: the
 * status is `interrupted` */
#define FA_RUN_INTERRUPTED 3
/* The [summary] keys: status (or `failed` when failed, `interrupted` when failed is
 * FA_RUN_INTERRUPTED) and the figures behind it. */
void fa_verdict_write_ini(FILE *f, const fa_verdict *v, int failed);
/* One "flexarm-run: warning: NAME: RULE: ..." line on f per rule that holds; returns their number. */
int fa_verdict_warn(FILE *f, const char *name, const fa_verdict *v);

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* verdict.h - what happened in a run, for summary.ini's `status` (docs/model.md, "Run verdicts").
 *
 *   unstable      the envelope of one of the run's states grows over the last part of the run:
 *                 the tip error (the motor error for a motor step), the motor error θm − θmr,
 *                 the applied current, each mass's deflection θk − θm (`unstable_signal` names
 *                 the first that grew);
 *   limit         the peak |θm − θn| exceeds [beam] max_deflection;
 *   not_reached   the output never came within 5 % of the move of its target;
 *   limit_cycle   a bounded oscillation of the error above the growth floor to the end of the
 *                 run, neither growing nor decaying (friction hunting), with its amplitude
 *                 and period;
 *   undetermined  the error oscillates above the floor, not clearly decaying, and the compared
 *                 windows are shorter than its period: the run is too short to tell growth
 *                 from a bounded cycle;
 *   saturated     the applied current sits at its limit for a large share of the move;
 *   not_settled   the output did not stay within its settling band (2 % of the move for the
 *                 tip, 5 % of the step for the motor) for the dwell (one period of the arm's
 *                 first mode) before the end of the run;
 *   ok            none of these.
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
#define FA_VERDICT_CURRENT_FLOOR 0.05 /* current growth counts above 5 % of its peak up to the late window */
#define FA_VERDICT_CROSSINGS 256      /* error turning points kept (a ring) for the oscillation's period */
#define FA_VERDICT_SETTLE_TIP_PCT 2.0 /* not_settled: the tip's band, % of the move */
#define FA_VERDICT_SETTLE_MOTOR_PCT 5.0   /* ... the motor's, % of the step */
/* the signals judged for growth: the error, the motor error, the current, each mass's deflection */
enum { FA_VSIG_ERROR = 0, FA_VSIG_MOTOR = 1, FA_VSIG_CURRENT = 2, FA_VSIG_DEFL = 3 };
#define FA_VERDICT_SIGNALS (FA_VSIG_DEFL + FA_MAX_MASSES)

typedef enum { FA_STATUS_OK = 0, FA_STATUS_SATURATED = 1, FA_STATUS_LIMIT = 2, FA_STATUS_UNSTABLE = 3,
               FA_STATUS_FAILED = 4, FA_STATUS_LIMIT_CYCLE = 5, FA_STATUS_UNDETERMINED = 6, FA_STATUS_NOT_REACHED = 7,
               FA_STATUS_NOT_SETTLED = 8, FA_STATUS_N = 9 } fa_run_status;

typedef struct {
    double T, duration, scale, floor, i_limit, defl_limit, t_start, t_quiet, target, end_ref;
    int motor_step;
    double t_arrive;                  /* last time the reference was not yet at its end */
    int move_done;                    /* output entered the band after the reference arrived */
    double t_move_end, t_sat, t_last;
    double blk[FA_VERDICT_BLOCKS];    /* max |tip error| per block; -1: no sample */
    double bmin[FA_VERDICT_BLOCKS], bmax[FA_VERDICT_BLOCKS];   /* the error's extremes per block */
    long n;
    /* the other states (fa_verdict_add_states): max |signal| per block, -1: no sample */
    int n_sig;                        /* signals fed: FA_VSIG_DEFL + masses, or 1 (the error alone) */
    double sblk[FA_VERDICT_SIGNALS][FA_VERDICT_BLOCKS];
    /* turning points of the error (hysteresis of half the floor) since the reference arrived
     * and the last disturbance: their times, the last FA_VERDICT_CROSSINGS of them */
    int sign;                         /* +1 rising, -1 falling, 2 first (rising, not counted), 0 none yet */
    double ext, t_ext;                /* the extreme since the last turn, and when */
    long n_cross;
    double cross[FA_VERDICT_CROSSINGS];
    /* settling: the output's last time outside its band after the start; the dwell asked for */
    double settle_band, t_out, dwell;
    /* the block of the last row (fa_verdict_add_states records there), and the times
     * [blk_lo, blk_hi) that fall in it: a row inside them needs no division
     * (fa__verdict_block, verdict_row.h) */
    int blk_k;
    double blk_lo, blk_hi;
    /* the thresholds the rows are compared with (fixed at init) */
    double arrive_tol, band_tol, sat_from, sat_level, half_floor;
} fa_verdict_acc;

typedef struct {
    int status;                       /* fa_run_status, the most severe that holds */
    int unstable, limit, saturated;   /* every rule on its own */
    int limit_cycle, undetermined, not_reached, not_settled;
    int unstable_signal;              /* FA_VSIG_* of the first signal that grew; -1 none */
    double sig_growth[FA_VERDICT_SIGNALS];   /* each signal's late / early envelope; -1 not assessed */
    int n_sig;
    double period;                    /* the error's oscillation period after the move [s]; -1 none seen */
    double cycle_amplitude, cycle_period;    /* limit_cycle: late envelope [rad], period there [s] */
    double window_len;                /* each compared window's length [s] */
    double swing_late;                /* the error's peak-to-peak in the late window [rad] */
    double settle_time;               /* last entry into the settling band, from the start [s]; -1 not settled */
    double settle_band, dwell;        /* band [rad] and dwell asked for [s] */
    /* against the linear loop model (fa_verdict_check_model): its spectral radius (-1: not
     * compared) and FA_MODEL_* */
    double model_rho, model_ratio;    /* ratio: the growth (or decay) ρ predicts across the windows */
    int model_check;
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
/* The other states of the same row, after fa_verdict_add: the motor error θm − θmr and the
 * deflections θk − θm of the n masses (the current is the one fa_verdict_add had). */
void fa_verdict_add_states(fa_verdict_acc *a, double motor_err, const double *defl, int n);
/* Both in one call, the deflections θk − θm from the angles theta[0..n-1] and θm. */
void fa_verdict_add_row(fa_verdict_acc *a, double t, double theta_ref, double err, double y, double current,
                        double motor_err, const double *theta, double theta_m, int n);
/* The dwell a settling needs before the end of the run [s] (fa_verdict_init sets one period
 * of the arm's first mode, fa_verdict_first_mode_period). */
void fa_verdict_set_dwell(fa_verdict_acc *a, double dwell);
/* One period of the arm's first mode [s]: the lowest natural frequency of the beam (M^-1 A),
 * with the tip clamped for a motor step (none for a single mass: 0). */
double fa_verdict_first_mode_period(const fa_config *cfg);
/* "tip error", "motor error", "current", "deflection 2", ... */
const char *fa_verdict_signal_name(int sig, char *buf, size_t len);
void fa_verdict_finish(const fa_verdict_acc *a, double max_deflection, fa_verdict *v);

const char *fa_status_name(int status);

/* The verdict against the loop model (src/analysis/loop_model.h) of a run: where the run is
 * linear (no Coulomb friction or its compensation, no encoder, no tip noise, the current
 * below its limit), `unstable` must hold exactly when the spectral radius rho (per period
 * T of the model) is above 1; unless the growth or decay rho predicts between the compared
 * windows is under FA_VERDICT_MODEL_MARGIN either way (too slow for the run to show). */
#define FA_VERDICT_MODEL_MARGIN 10.0
enum { FA_MODEL_NOT_COMPARED = 0, FA_MODEL_NOT_LINEAR, FA_MODEL_MARGINAL, FA_MODEL_AGREES, FA_MODEL_DISAGREES };
void fa_verdict_check_model(fa_verdict *v, const fa_config *cfg, double rho, double T, double peak_current);
/* fa_run's return value when a signal stopped it; as fa_verdict_write_ini's `failed`: the
 * status is `interrupted` */
#define FA_RUN_INTERRUPTED 3
/* The [summary] keys: status (or `failed` when failed, `interrupted` when failed is
 * FA_RUN_INTERRUPTED) and the figures behind it. */
void fa_verdict_write_ini(FILE *f, const fa_verdict *v, int failed);
/* One "flexarm-run: warning: NAME: RULE: ..." line on f per rule that holds; returns their number. */
int fa_verdict_warn(FILE *f, const char *name, const fa_verdict *v);

#endif

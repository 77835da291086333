/* SPDX-License-Identifier: GPL-3.0-or-later */
/* run.h - one experiment: controllers built from a config, run against a plant I/O
 * (simulator or rig), traced to CSV and summarised. */
#ifndef FLEXARM_RUN_H
#define FLEXARM_RUN_H

#include <signal.h>
#include <stdio.h>

#include "config/config.h"
#include "design/controllers.h"
#include "design/design.h"
#include "design/inner_config.h"
#include "design/inner_ff.h"
#include "run/sizing.h"
#include "run/verdict.h"
#include "flexarm/feedforward.h"
#include "flexarm/inner.h"
#include "flexarm/outer.h"
#include "flexarm/scheme1.h"
#include "flexarm/scheme2.h"
#include "flexarm/state_feedback.h"
#include "flexarm/qparabola.h"
#include "flexarm/shaper.h"
#include "flexarm/trajectory.h"
#include "sim/sim.h"
#include "sim/sim_config.h"

/* fa_controllers_design (design/controllers.h) with the closed loop of this layer: the loop
 * model (src/analysis/loop_cost.c) and closed-loop sizing (src/run/sizing.c). */
extern const fa_controllers_loop fa_run_loop;
int fa_controllers_build(const fa_config *cfg, const fa_arm *arm, fa_controllers *ctl, char *err, size_t errlen);

/* Sizing by the whole loop (src/run/sizing.c, docs/model.md).  fa_sizing_closed_loop sets
 * the move of ctl (built with the eq. 52 guess) to the largest one within the limits;
 * fa_sizing_predict simulates ctl's move and fills ctl->sizing's peaks.  0, or -1 with a
 * FILE:LINE: error in err. */
int fa_sizing_closed_loop(const fa_config *cfg, const fa_arm *arm, const fa_design *d, const fa_design *dff,
                          fa_controllers *ctl, char *err, size_t errlen);
int fa_sizing_predict(const fa_config *cfg, const fa_arm *arm, const fa_design *d, fa_controllers *ctl, char *err,
                      size_t errlen);
/* How the move was sized and what the simulation predicts, for `design` (two or three lines). */
void fa_sizing_print(FILE *f, const fa_config *cfg, const fa_sizing *s);
/* fa_controllers_reschedule with fa_run_loop. */
int fa_controllers_resize(const fa_config *cfg, const fa_design *dff, fa_controllers *ctl, double acc, double snap);

/* One traced row (all SI). */
typedef struct {
    double t, theta_ref, theta_nr, theta_mr, theta_m, theta[FA_MAX_MASSES], current_cmd, current, i_comp,
        feedforward, feedback, deflection, motor_disturbance;
    int outer_update;
} fa_trace_row;

typedef struct {
    double tip_settling_2pct, tip_settling_5pct, tip_overshoot_pct, tip_sse, tip_ise, max_deflection, peak_current,
        motor_settling_1pct, motor_settling_5pct, motor_sse, motor_overshoot_pct, final_tip, final_motor;
    double tip_error_at_check;       /* |tip - end| at tip_error_check_time; -1 if not reached */
    double tip_error_check_time;     /* [s] after the move started: [experiment] tip_error_check_time, or the
                                        end of the move + settling_allowance; -1: the move did not end */
    double tip_ripple_pct;           /* largest |tip - end| after the reference reached the end, % of the move */
    double tip_max_tracking_error;   /* max |tip - θnr| [rad] */
    double dist_peak, dist_ise;      /* max |tip - θnr| and its ISE from the first disturbance on; -1: none */
    /* the residual tip - end after the reference arrived, split by the beam's modes: a least-
     * squares fit of c + Σ_k (a_k cos ω_k τ + b_k sin ω_k τ), ω_k the natural frequencies of
     * M^-1 A (ascending), τ the time since arrival; each mode's part is its amplitude, % of the
     * move; fit_pct the largest misfit (-1: no move or too few samples) */
    int n_modes;
    double tip_residual_mode_pct[FA_MAX_MASSES], tip_residual_omega[FA_MAX_MASSES], tip_residual_fit_pct;
    long n_rows;
    fa_verdict verdict;              /* status: unstable / limit / saturated / ok (verdict.h) */
} fa_metrics;

/* Incremental metrics of a run (fixed size, no allocation: usable in a real-time loop). */
#define FA_METRICS_WINDOW 4096
typedef struct {
    double T, target, scale, dir, t_start, t_last;
    int motor_step, window;
    double ise, max_defl, peak_current, peak_over, last_out_1, last_out_2, last_out_5;
    double end_ref, err_check, t_check, allowance, t_arrive, ripple, max_track, t_dist, dist_peak, dist_ise;
    long n;
    int n_modes;                     /* the modal split of the residual (fa_metrics) */
    double modal_omega[FA_MAX_MASSES];
    long n_res, res_stride;          /* residual samples kept after arrival (every res_stride-th) */
    double res_t0, res_v[FA_METRICS_WINDOW];
    double ring_tip[FA_METRICS_WINDOW], ring_motor[FA_METRICS_WINDOW];   /* last 50 ms */
    int ring_i;                      /* n % window: where the next row goes */
    /* the thresholds the settling bands and the arrival test compare with (fixed at init) */
    double band_1, band_2, band_5, arrive_tol, half_T;
    fa_verdict_acc verdict;
} fa_metrics_acc;

void fa_metrics_init(fa_metrics_acc *a, const fa_config *cfg);
void fa_metrics_add(fa_metrics_acc *a, const fa_trace_row *r, int n_masses);
void fa_metrics_finish(const fa_metrics_acc *a, fa_metrics *m);

/* One control period of the configured experiment: the scheme and the inner loop, from
 * one sample to one current command.  No allocation, no I/O: the simulation loop and the
 * real-time rig loop both call it. */
typedef struct {
    const fa_config *cfg;
    const fa_controllers *ctl;
    fa_inner_state inner;
    fa_outer_state outer;
    long k;                          /* inner samples so far */
    double theta_mr, ff, fb, theta_nr;
    double dist_from;                /* δ1 applies from this time on (INFINITY: none), set at init */
} fa_runner;

void fa_runner_init(fa_runner *r, const fa_config *cfg, const fa_controllers *ctl, const fa_sample *first);
/* Returns the current command [A] for this sample and fills the trace row. */
double fa_runner_step(fa_runner *r, const fa_sample *smp, fa_trace_row *row);
/* The outer part alone (trajectory, outer scheme at the outer rate, δ1): returns the motor
 * reference θmr [rad] and fills the row but for current_cmd and i_comp.  For a rig that
 * closes the inner loop itself; fa_runner_step is this followed by the inner loop. */
double fa_runner_outer_step(fa_runner *r, const fa_sample *smp, fa_trace_row *row);

typedef struct {
    FILE *trace;                     /* NULL: no trace */
    int decimate;
    int quiet;
    int progress;                    /* print progress on stderr */
    void (*on_row)(void *ctx, const fa_trace_row *r);   /* NULL, or called with each period's row (run --realtime) */
    void *on_row_ctx;
} fa_run_opts;

/* Set by a SIGINT/SIGTERM handler (to the signal): fa_run finishes the current row and
 * returns FA_RUN_INTERRUPTED. */
extern volatile sig_atomic_t fa_run_stop;

/* Run the configured experiment for cfg->sim_duration against io.  Returns 0, 1 on a
 * runtime failure (message in err; the trace holds every row up to the failure) or on the
 * first failed write to the trace (err: "error: cannot write the trace: REASON (the run
 * stopped at t = ...)"; the run stops there), or FA_RUN_INTERRUPTED when fa_run_stop was set
 * (the rows so far are complete). */
int fa_run(const fa_config *cfg, const fa_controllers *ctl, fa_plant_io *io, const fa_run_opts *o, fa_metrics *m,
           char *err, size_t errlen);

void fa_trace_header(FILE *f, int n_masses);
void fa_trace_write(FILE *f, const fa_trace_row *r, int n_masses);
/* [output] trace_format: full (fa_trace_write) or compact: the same columns, every real to 9
 * significant digits (within 5e-9 relative), t as %.6f, trailing zeros dropped (FA_TRACE_* in
 * config/config.h). */
#define FA_TRACE_COMPACT_MAX (32 + 16 * (14 + FA_MAX_MASSES))   /* a compact row's bytes at most */
void fa_trace_write_as(FILE *f, const fa_trace_row *r, int n_masses, int format);
/* One compact row (with its newline, no NUL) at p, FA_TRACE_COMPACT_MAX bytes at most; its end. */
char *fa_trace_format_compact(char *p, const fa_trace_row *r, int n_masses);
void fa_metrics_write_ini(FILE *f, const fa_config *cfg, const fa_controllers *ctl, const fa_metrics *m);
void fa_metrics_print(FILE *f, const fa_config *cfg, const fa_metrics *m);


#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* run.h - one experiment: controllers built from a config, run against a plant I/O
 * (simulator or rig), traced to CSV and summarised. */
#ifndef FLEXARM_RUN_H
#define FLEXARM_RUN_H

#include <signal.h>
#include <stdio.h>

#include "config/config.h"
#include "design/design.h"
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

/* The controllers of one run, all in the header library's own types. */
typedef struct {
    fa_inner_coeffs inner;
    /* the outer loop of the configured scheme (include/flexarm/outer.h): feedforward, tip
     * reference filter (non-minimum-phase arms: θnr = f̂ P_p, eq. 45), and scheme 1
     * (R(z)), 2 (θmr = θn + C ĝ'' P_p + C R2 (θnr - θn); with the designed feedforward
     * C ĝ'' P_p = ĝ_n P_p - θnr, with an explicit one C is a gain folded into ff) or 3
     * (γ = Λ1 (Θr - Θ) + Λ2 Δ(Θr - Θ)/T, Θr = mass_ref P_p, eqs. 60-61) */
    fa_outer_coeffs outer;
    int traj_kind;                   /* fa_traj_kind */
    fa_parabola_coeffs parabola;
    fa_qparabola_coeffs qparabola;
    double traj_t0, traj_start, traj_end;
    double acceleration;             /* the move's acceleration [rad/s^2] (given or from max_deflection) */
    double design_deflection;        /* peak |θm − θn| the design predicts for the move [rad]; NAN: none */
    double acc_dd;                   /* quasi-parabola: bound on d^2(acc)/dt^2 [rad/s^4] */
    fa_shaper_coeffs shaper;         /* [trajectory] shaper on the move (n = 0: none) */
    int shaper_kind, shaper_n_modes;
    double shaper_omega[FA_MAX_MASSES], shaper_zeta[FA_MAX_MASSES];   /* the modes it was designed for */
    int outer_ratio;                 /* outer period / inner period */
    int n_masses;
    double lambda[2 * FA_MAX_MASSES];
    /* the designed outer loop (ideal inner loop, M = 1): every closed-loop pole */
    int n_cl_poles;
    double cl_pole_re[FA_POLY_MAX], cl_pole_im[FA_POLY_MAX];
    char outer_note[256];            /* what was designed, one line */
    double lqr_residual;
    int payload_retuned;             /* feedforward parts retuned to the simulated tip mass (eq. 67) */
    /* disturbance δ1 added to θmr (eq. 74) */
    double motor_disturbance, motor_disturbance_time;
    fa_sizing sizing;                /* how the move was sized, and its simulated peaks (sizing.h) */
    /* [scheme] feedforward = inner_aware: the M(z) correction designed for the move (inner_ff.h) */
    int has_inner_ff;
    fa_inner_ff inner_ff;
    char inner_ff_note[200];
    /* closed-loop sizing (sizing.c): 1 keeps inner_ff's f(z) on a resized move (only the
     * feedforward's taps are rescheduled), 2 designs it warm-started from inner_ff_warm; 0: cold */
    int inner_ff_mode;
    fa_ztf inner_ff_warm;
} fa_controllers;

/* Run the design engine for a config (outer period, inner model, deflection limit). */
int fa_config_design(const fa_config *cfg, const fa_arm *arm, fa_design *d, char *err, size_t errlen);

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
/* Set ctl's trajectory to acceleration acc (and snap for a quasi-parabola): 0, or FA_EINVAL.
 * The feedforward blocks are scheduled on the move's breakpoints: fa_controllers_resize sets
 * the move of built controllers and reschedules them with the feedforward design dff (0 or -1). */
int fa_controllers_set_move(fa_controllers *ctl, double acc, double snap);
int fa_controllers_resize(const fa_config *cfg, const fa_design *dff, fa_controllers *ctl, double acc, double snap);

/* The configured tip trajectory at time t, and its duration. */
/* The piecewise-constant derivative of a trajectory kind (0 step, 2 parabola, 4 quasi-parabola). */
int fa_traj_kind_order(int kind);
/* The configured move's breakpoints: that derivative jumps by jump[b] at t[b] [s]; their
 * number (room for FA_TRAJ_MAX_BREAKS: the shaper multiplies them). */
#define FA_TRAJ_MAX_BREAKS (FLEXARM_QPARABOLA_MAX_BREAKS * FLEXARM_SHAPER_MAX)
int fa_controllers_trajectory_breaks(const fa_controllers *ctl, double *t, double *jump);
/* (shaped by ctl->shaper: the sum of its impulses' delayed copies, flexarm/shaper.h) */
fa_traj_sample fa_controllers_trajectory(const fa_controllers *ctl, double t);
double fa_controllers_trajectory_duration(const fa_controllers *ctl);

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
} fa_run_opts;

/* Set by a SIGINT/SIGTERM handler (to the signal): fa_run finishes the current row and
 * returns FA_RUN_INTERRUPTED. */
extern volatile sig_atomic_t fa_run_stop;

/* Run the configured experiment for cfg->sim_duration against io.  Returns 0, 1 on a
 * runtime failure (message in err; the trace holds every row up to the failure) or on the
 * first failed write to the trace (err: "error: write failed ..."; the run stops there), or
 * FA_RUN_INTERRUPTED when fa_run_stop was set (the rows so far are complete). */
int fa_run(const fa_config *cfg, const fa_controllers *ctl, fa_plant_io *io, const fa_run_opts *o, fa_metrics *m,
           char *err, size_t errlen);

void fa_trace_header(FILE *f, int n_masses);
void fa_trace_write(FILE *f, const fa_trace_row *r, int n_masses);
void fa_metrics_write_ini(FILE *f, const fa_config *cfg, const fa_controllers *ctl, const fa_metrics *m);
void fa_metrics_print(FILE *f, const fa_config *cfg, const fa_metrics *m);

/* The simulator options a config implies. */
void fa_config_sim_opts(const fa_config *cfg, fa_sim_opts *o);

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* controllers.h - what a design produces: the controllers of one run, every real-time
 * coefficient struct in the header library's own types, designed from a config
 * (fa_controllers_design), and the move they follow.
 *
 * Two steps of a build need the whole closed loop, which lives above design/: the cost of
 * feedforward = inner_aware's f(z) (the loop model, src/analysis) and [trajectory] sizing =
 * closed_loop (the runner on the simulator, src/run/sizing.c).  The caller passes them in an
 * fa_controllers_loop; fa_controllers_build (run/run.h) is fa_controllers_design with both.
 */
#ifndef FLEXARM_CONTROLLERS_H
#define FLEXARM_CONTROLLERS_H

#include <stddef.h>

#include "config/config.h"
#include "design/design.h"
#include "design/inner_ff.h"
#include "design/pole_place.h"
#include "flexarm/feedforward.h"
#include "flexarm/inner.h"
#include "flexarm/outer.h"
#include "flexarm/qparabola.h"
#include "flexarm/scheme1.h"
#include "flexarm/scheme2.h"
#include "flexarm/shaper.h"
#include "flexarm/state_feedback.h"
#include "flexarm/trajectory.h"
#include "model/arm.h"

/* How a move was sized (run/sizing.h, docs/model.md) and what the simulation predicts. */
typedef struct {
    int method;                    /* fa_sizing_kind; -1: the move was given (acceleration) */
    double defl_limit;             /* the deflection the move is sized for [rad] (0: none) */
    double i_limit;                /* current limit [A] */
    double acc_guess, snap_guess;  /* eq. 52 [rad/s^2], [rad/s^4] (0: not sized) */
    int evaluations;               /* simulations run by the bisection */
    int ff_designs, ff_iter;       /* feedforward = inner_aware: f(z) minimisations run by the sizing
                                    * (after the one on the eq. 52 guess move) and their simplex
                                    * iterations */
    double acc_held;               /* the move the search with the guess's f(z) held found [rad/s^2] */
    int bound;                     /* what stops a faster move: 1 deflection, 2 current, 0 neither/unknown;
                                    * -1: the loop is unstable (loop model), the eq. 52 guess is kept */
    /* the simulation of the chosen move (every method) */
    int predicted;                 /* 1 when the figures below were simulated */
    double peak_deflection;        /* max |θm − θn| [rad] */
    double peak_current;           /* max |applied current| [A] */
    double sim_duration;           /* the simulated horizon [s] */
} fa_sizing;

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
    /* [scheme] design_on = real (src/analysis/real_design.h): what the design on the loop as it
     * runs did; real_method 0: not run, 1: scheme 3 output-feedback LQR, 2: pole placement */
    int real_method;
    double real_cost_ideal, real_cost;   /* the LQR cost on the real loop of the ideal and real gains */
    double real_cost_model;              /* the ideal gains' cost on the ideal model (trace P of eq. 58) */
    double real_rho_ideal, real_rho;     /* spectral radius as run, ideal and real design */
    double lambda_ideal[2 * FA_MAX_MASSES];
    int real_evals;                      /* cost evaluations (LQR), or solver iterations (pole placement) */
    /* controller = pole_placement (schemes 1, 2): the ideal design's R(s), and what precedes it
     * in the realised loop (scheme 2's C(s); 1) */
    fa_pp_result pp;
    fa_rat pp_pre;
    int real_n_req;                      /* requested poles, and the worst relative miss as run */
    double real_pp_miss;
    int real_pp_partial;                 /* 1: the requested poles were not all reachable; placed as far as they are */
    char real_how[32];                   /* the method, in a word (json "method") */
    /* the ideal design's margins as it runs, per break (current, θmr): valid, gain margin up,
     * down, phase margin [deg], peak sensitivity, its frequency [rad/s] */
    double real_margins_ideal[2][6];
    char real_note[400];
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

/* The closed-loop steps of a build (see the top of this file). */
typedef struct {
    /* feedforward = inner_aware: point pr->loop_ise, loop_err, loop_ctx at the linear model of
     * ctl's closed loop fed with the reference thnr[0..n-1] (or leave them NULL); returns what
     * to free() once f(z) is designed (NULL: nothing) */
    void *(*inner_ff_loop)(const fa_config *cfg, const fa_controllers *ctl, const double *thnr, int n,
                           fa_inner_ff_problem *pr);
    /* [trajectory] sizing = closed_loop: set ctl's move to the largest within the limits
     * (fa_sizing_closed_loop); 0, or -1 with a FILE:LINE: error in err */
    int (*size_closed_loop)(const fa_config *cfg, const fa_arm *arm, const fa_design *d, const fa_design *dff,
                            fa_controllers *ctl, char *err, size_t errlen);
    /* [scheme] design_on = real: redesign ctl's outer controller on the loop as it runs
     * (fa_real_design, src/analysis/real_design.h); 0, or -1 with a FILE:LINE: error */
    int (*design_real)(const fa_config *cfg, const fa_arm *arm, fa_controllers *ctl, char *err, size_t errlen);
} fa_controllers_loop;

/* Every coefficient struct for cfg: 0, or -1 (or 2) with a FILE:LINE: error in err. */
int fa_controllers_design(const fa_config *cfg, const fa_arm *arm, const fa_controllers_loop *loop, fa_controllers *ctl,
                          char *err, size_t errlen);

/* Set ctl's trajectory to acceleration acc (and snap for a quasi-parabola): 0, or FA_EINVAL.
 * The feedforward blocks are scheduled on the move's breakpoints: fa_controllers_reschedule
 * sets the move of built controllers and reschedules them with the feedforward design dff
 * (0 or -1). */
int fa_controllers_set_move(fa_controllers *ctl, double acc, double snap);
int fa_controllers_reschedule(const fa_config *cfg, const fa_design *dff, const fa_controllers_loop *loop,
                              fa_controllers *ctl, double acc, double snap);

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

/* fa_controllers_trajectory for the per-period loop: the common move, an unshaped parabola,
 * evaluated inline (the same fa_parabola_eval the shaper's n = 0 path returns), every other
 * one through the function (a call across translation units is not inlined at -O2). */
static inline fa_traj_sample fa_controllers_trajectory_inline(const fa_controllers *ctl, double t)
{
    if (ctl->shaper.n == 0 && ctl->traj_kind == FA_TRAJ_PARABOLIC) return fa_parabola_eval(&ctl->parabola, (fa_real)t);
    return fa_controllers_trajectory(ctl, t);
}

#endif

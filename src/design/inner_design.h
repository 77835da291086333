/* SPDX-License-Identifier: GPL-3.0-or-later */
/* inner_design.h - design of the inner motor loop's a(z), b(z) (paper §4.1, Fig. 4) and
 * the figures of its step response.
 *
 * The loop is the one of include/flexarm/inner.h with the friction and the coupling
 * compensated (the premise of §4.1 and §5.1.1):
 *   J θm'' + V θm' = K i,   i = a(z) (θmr - b(z) θm),   current applied `delay` samples
 *   after the measurement, clamped at the current limit.
 * Structure kept from the paper (eqs. 27-28): a(z) = a0 + a1 z^-1 (phase lead on the
 * error), b(z) = b0 + (1 - b0) z^-1 (phase lead on the measured angle, b(1) = 1 so the
 * steady-state error is zero).  The design minimises the 1 % settling time of a step
 * in θmr subject to the overshoot bound, the current limit for the design step and
 * stability (GSL Nelder-Mead simplex from a fixed grid of starting points; see
 * docs/design.md).
 */
#ifndef FLEXARM_INNER_DESIGN_H
#define FLEXARM_INNER_DESIGN_H

#include <stddef.h>
#include <stdio.h>

/* The motor and the sampled loop around it. */
typedef struct {
    double K, J, V;      /* [N m/A], [kg m^2], [N m s/rad] */
    double T;            /* period [s] */
    int delay;           /* computation delay [samples], 0..4 */
    double i_limit;      /* current clamp [A]; 0 = none */
} fa_inner_plant;

/* a(z) = an/ad, b(z) = bn/bd in powers of z^-1, up to 3 coefficients each; ad[0], bd[0] != 0. */
typedef struct {
    double an[3], ad[3], bn[3], bd[3];
    int n_an, n_ad, n_bn, n_bd;
} fa_inner_ctrl;

/* Step-response figures of the inner loop for a step of `step` rad in θmr from rest,
 * times from the step, at the sample instants (as the run summary measures them);
 * the overshoot also looks between samples. */
typedef struct {
    double step;              /* [rad] */
    double overshoot_pct;     /* % of the step, >= 0 */
    double settling_1pct;     /* [s]; -1 = not settled within the horizon */
    double settling_5pct;     /* [s]; -1 = not settled */
    double rise_time;         /* first sample within 1 % of the step [s]; -1 = never */
    double peak_current;      /* largest |i| commanded before the clamp [A] */
    int saturates;            /* the clamp was active */
    double pole_radius;       /* largest |pole| of the sampled closed loop M(z) */
    double horizon;           /* simulated time [s] */
} fa_inner_step_figures;

/* Figures of the linear loop for a step.  horizon <= 0: chosen from the loop.  Returns 0,
 * or -1 for invalid input. */
int fa_inner_step_eval(const fa_inner_plant *p, const fa_inner_ctrl *c, double step, double horizon,
                       fa_inner_step_figures *f);

/* The motor-angle samples θm(kT), k = 0..n-1, of the same step (for tests and plots). */
int fa_inner_step_response(const fa_inner_plant *p, const fa_inner_ctrl *c, double step, double *theta, int n);

/* Lower bound on the 1 % settling time of any controller with |i| <= i_limit (the
 * continuous-time, time-optimal entry into the band that can still stop inside it),
 * plus the computation delay. */
double fa_inner_settling_bound(const fa_inner_plant *p, double step);

typedef enum {
    FA_INNER_PAPER = 0,       /* a0 + a1 z^-1, b0 + b1 z^-1 (eqs. 27-28) */
    FA_INNER_LEAD = 1         /* the same with a pole each: (a0 + a1 z^-1)/(1 - pa z^-1), ... */
} fa_inner_structure;

typedef struct {
    int structure;            /* fa_inner_structure */
    double step;              /* design step [rad]: its peak current must stay within i_limit */
    double max_overshoot_pct; /* overshoot bound [%] (0: none) */
    double settling_target;   /* required 1 % settling time [s]; 0 = minimise only */
} fa_inner_design_opts;

typedef struct {
    fa_inner_ctrl ctrl;       /* a(z) = a0 + a1 z^-1, b(z) = b0 + b1 z^-1 */
    fa_inner_step_figures fig;
    double bound;             /* fa_inner_settling_bound for the design step */
    int met;                  /* every target reached */
    int current_bound;        /* the current limit is active at the optimum */
    char note[512];           /* what was reached and, if a target was missed, why */
} fa_inner_design_result;

/* Returns 0 (check r->met), or -1 with err set for invalid input. */
int fa_inner_design(const fa_inner_plant *p, const fa_inner_design_opts *o, fa_inner_design_result *r, char *err,
                    size_t errlen);

/* The warning the step figures call for, into buf: 1 for an unstable loop, or an overshoot above
 * FA_INNER_WARN_OVERSHOOT_PCT that is more than accepted_pct (a config's [inner]
 * accept_overshoot: a known property it keeps, e.g. the paper's own a(z), b(z)); 0: none. */
int fa_inner_figures_warning(const fa_inner_step_figures *fig, double accepted_pct, char *buf, size_t len);
/* One paragraph: the figures, and the warning line fa_inner_figures_warning calls for (or a line
 * that names the accepted overshoot). */
void fa_inner_figures_print(FILE *f, const fa_inner_step_figures *fig, double i_limit, double accepted_pct);

/* Overshoot counted as none [%] (2 µrad on a 200 mrad step, far below any encoder). */
#define FA_INNER_OVERSHOOT_TOL_PCT 1e-3
/* Overshoot above which `design` and `run` warn [%]. */
#define FA_INNER_WARN_OVERSHOOT_PCT 5.0

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* inner_ff.h - the feedforward correction for the inner loop's dynamics M(z)
 * (paper §5.2.3, eqs. 53-57, Lemma 2; §6.1.2.2).
 *
 * The designed feedforward x = ĝ_n P_p assumes M(z) = 1.  With the real inner loop
 * M(z) = z^-D β0 Π(1 - ρ_i z^-1) Π(1 - σ_j z^-1) / A(z^-1), where ρ_i are the zeros that
 * cannot be inverted smoothly (Re < 0 or outside the unit circle) and σ_j the others, the
 * motor reference becomes (eq. 53)
 *
 *     θmr = C(z) x(k + D),   C(z) = z^D M^-1(z) Π(1 - ρ_i z^-1)/(1 - ρ_i) f(z)
 *                                 = A(z^-1) f(z) / (β0 Π(1 - ρ_i) Π(1 - σ_j z^-1)),
 *
 * causal and stable; x is evaluated D samples ahead (the trajectory is known in advance,
 * which is how the paper precomputes it).  Then θm = U(z) x with
 *
 *     U(z) = Π(1 - ρ_i z^-1)/(1 - ρ_i) f(z)
 *
 * and the correction f(z) = (b0 + b1 z^-1)/f_d(z^-1) is fixed by §5.2.3: a parabola is
 * followed without steady-state error, 1 - U(z) = (1 - z^-1)^2 W(z) (eq. 54), i.e.
 * U(1) = 1 and dU/dz^-1 (1) = 0, which fix b0, b1 (eq. 57: order 1); f_d has order
 * n_ρ + D' + ν + 1 (eq. 56) with D' = 0 (the preview removes the delay) and ν = 0 (ĝ_n
 * inverts g_n exactly at the samples for the moves flexarm generates), and its
 * coefficients minimise the ISE of the feedforward's tracking error (1 - U) θnr on the
 * configured move, with the poles of f kept out of the left half plane (they would make
 * the oscillating inverse the ρ factor avoids) and inside |z| <= 0.99 (GSL nmsimplex2).
 * The paper's other physical limit (§5.2.2.2) enters too: inverting M asks for current
 * impulses at every jump of the move's top derivative, so when a current bound is given the
 * current of the linear inner loop a(z) (θmr - b(z) θm) on the move may exceed it no more
 * than the uncompensated feedforward's does (the excess sum (|i| - i_max)^2 T, a penalty).
 *
 * With a multirate loop (outer period = r inner periods) M is taken at the outer period
 * with θmr held over it (the lifted state-space model), so D counts outer periods.
 */
#ifndef FLEXARM_INNER_FF_H
#define FLEXARM_INNER_FF_H

#include <complex.h>
#include <stddef.h>

#include "flexarm/filter.h"
#include "model/discretize.h"

#define FA_INNER_FF_MAX_ZEROS 16

typedef struct {
    double T;                  /* outer period [s] */
    int ratio;                 /* outer / inner period */
    fa_ztf Mr;                 /* M(z) at the outer period, θmr held over it */
    int D;                     /* pure delays of Mr [outer periods] */
    double preview;            /* D T [s]: how far ahead the feedforward reads the move */
    int n_rho;                 /* zeros cancelled by the factor (Re < 0 or |ρ| > 1) */
    double complex rho[FA_INNER_FF_MAX_ZEROS];
    fa_ztf rho_factor;         /* Π(1 - ρ z^-1)/(1 - ρ) */
    int n_sigma;               /* the other zeros of M (kept as poles of C) */
    double complex sigma[FA_INNER_FF_MAX_ZEROS];
    double c_gain;             /* β0 Π(1 - ρ) */
    int fd_order;              /* order of f_d (eq. 56) */
    fa_ztf f;                  /* f(z) = (b0 + b1 z^-1)/f_d(z^-1) */
    fa_ztf U;                  /* θm / x(k + D) = rho_factor f */
    fa_ztf comp;               /* C(z): θmr = C x(k + D) */
    fa_sos_coeffs sos;         /* C(z) as second-order sections */
    double ise;                /* ISE [rad^2 s] of (1 - U) P_p on the design move */
    double ise_uncompensated;  /* the same with θmr = x(k) (no correction, no preview): 1 - M */
    double i_peak, i_peak_uncompensated;   /* peak current of the linear loop [A] (x given) */
    double i_max;                          /* the bound [A]; 0: none */
    double excess, excess_uncompensated;   /* sum of (|i| - i_max)^2 T over the move [A^2 s] */
    int minimiser_iter;        /* simplex iterations over all starts */
    int starts;                /* simplex starts (3 cold, 1 warm) */
    int loop_diverges;         /* the caller's loop model diverged on the uncompensated move: the
                                * feedforward's own error (1 - U) θnr was the cost instead */
} fa_inner_ff;

typedef struct {
    const fa_ztf *M;           /* inner loop θm/θmr at T_inner (eq. 36) */
    double T_inner;
    int ratio;                 /* outer / inner period */
    const double *p;           /* θnr on the move at the outer period, from rest (the ISE) */
    const double *x;           /* ĝ_n P_p on the move at the outer period (the current); NULL: no bound */
    int n;
    const fa_ztf *a, *b;       /* inner a(z), b(z) at T_inner (the current) */
    double i_max;              /* current available to a(z) e [A]; 0: no bound */
    int fd_order;              /* < 0: eq. 56 */
    /* the tracking error's ISE for a feedforward u = C x(k + D) (n samples at the outer period,
     * from rest), e.g. through the whole closed loop (eq. 41); NULL: (1 - U) p, the
     * feedforward alone with M as given */
    double (*loop_ise)(void *ctx, const double *u, int n);
    void *loop_ctx;
    /* a previous f (designed on a nearby move, same M and order): one simplex start from its
     * denominator instead of the three cold ones, a smaller first simplex (0.02) and the simplex
     * stopped at size 1e-7 instead of 1e-10; NULL: cold */
    const fa_ztf *warm;
    /* optional, with loop_ise: the tracking error e[0..n-1] itself for the feedforward u, affine
     * in u (a linear loop model), loop_ise = T Σ e² with T the outer period.  The minimisation
     * then runs the loop twice (u = 0, and u = the move through C's part that does not depend on
     * f) instead of once per candidate: with u = f(z) w, e(u) = e(0) − f(z) (e(0) − e(w)).  The
     * current of the linear inner loop is likewise filtered from one run (always) */
    void (*loop_err)(void *ctx, const double *u, double *e, int n);
    /* optional, with loop_err: the current commanded through the same loop for the feedforward
     * u, at the inner period (cur[k ratio + j], n ratio values), affine in u; the current bound
     * then holds for the loop's current (the feedback's share included) instead of a(z)'s on
     * θmr = C x alone with M as given */
    void (*loop_cur)(void *ctx, const double *u, double *cur, int n);
} fa_inner_ff_problem;

/* 0, or -1 with a message. */
int fa_inner_ff_design(const fa_inner_ff_problem *pr, fa_inner_ff *out, char *err, size_t errlen);

/* Peak |a(z) (θmr - b(z) θm)| [A] of the linear inner loop for θmr = C x(k + D) held over the
 * outer period (x from rest at x[0]); comp = NULL: θmr = x(k). */
double fa_inner_ff_peak_current(const fa_inner_ff_problem *pr, const fa_ztf *comp, int D);

/* ISE [rad^2 s] of e = (1 - U) p on p[0..n-1] at period T (p from rest at p[0]). */
double fa_inner_ff_ise(const fa_ztf *U, const double *p, int n, double T);

/* d^k G / d(z^-1)^k at z = 1, k = 0 or 1. */
double fa_ztf_deriv_at_1(const fa_ztf *g, int k);

/* M at the period r T with the input held over it (exact lifting of a state-space
 * realisation).  0 or -1. */
int fa_ztf_lift_hold(const fa_ztf *M, int r, fa_ztf *out);

/* The transfer function of x+ = A x + B u, y = C x + D u (n states, row-major A). 0 or -1. */
int fa_ss_to_ztf(int n, const double *A, const double *B, const double *C, double D, fa_ztf *out);

#endif

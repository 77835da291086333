/* SPDX-License-Identifier: GPL-3.0-or-later */
/* pole_place.h - outer-loop controllers R(s) by pole placement (paper §5.3.1-5.3.2,
 * §6.1.4, §6.2.3, §7.4) and the scheme-2 reduced plant.
 *
 * Plant g(s) and controller R(s) are fa_rat (discretize.h), ascending powers of s.
 * The loop is the unity negative feedback of R on g; its characteristic polynomial is
 *   c(s) = den_g(s) Rd(s) + num_g(s) Rn(s).
 * Discretise a designed R(s) with fa_c2d_tustin (discretize.h); that needs a proper
 * R, i.e. a PD or PID with its derivative filter.
 */
#ifndef FLEXARM_POLE_PLACE_H
#define FLEXARM_POLE_PLACE_H

#include <complex.h>
#include <stddef.h>

#include "model/discretize.h"
#include "model/poly.h"

/* Controller structure  R(s) = (r0 + r1 s + ... + r_nn s^nn) / (F(s) (1 + d1 s + ... + d_k s^k)).
 * All r_j and d_i are designed; F is fixed (1; s for integral action; a filter chosen
 * beforehand).  The design takes exactly nn + 1 + k poles; the remaining closed-loop
 * poles (deg c - that many) follow and are reported. */
typedef struct {
    int num_deg;        /* nn */
    fa_poly den_fixed;  /* F(s) */
    int den_free_deg;   /* k */
} fa_pp_form;

fa_pp_form fa_pp_form_pd(void);           /* kp + kd s                          (2 poles) */
fa_pp_form fa_pp_form_pd_filtered(void);  /* (kp + kd s)/(1 + tau s), tau designed (3 poles) */
fa_pp_form fa_pp_form_pid(void);          /* (ki + kp s + kd s^2)/s            (3 poles) */
fa_pp_form fa_pp_form_pid_filtered(void); /* (ki + kp s + kd s^2)/(s (1 + tau s)) (4 poles) */

typedef struct {
    fa_rat R;                            /* the controller */
    fa_poly charpoly;                    /* c(s) */
    int n_poles;                         /* deg c */
    double complex poles[FA_POLY_MAX];   /* every closed-loop pole, by decreasing real part */
    fa_pp_form form;                     /* the form R was designed in (fa_scheme_pole_placement) */
} fa_pp_result;

/* Design R of the given form so that the requested poles (real, or conjugate pairs) are
 * closed-loop poles: c(s) = D(s) q(s), D = prod (s - p_i), q free, solved as one linear
 * system (GSL SVD, columns equilibrated).  Returns 0; or -1 with a message in err on bad
 * input, a singular system, or a closed loop with any pole in Re >= 0 (out is then
 * filled so that the caller can see the offending poles). */
int fa_pp_design(const fa_rat *g, const fa_pp_form *form, const double complex *poles, int n_poles,
                 fa_pp_result *out, char *err, size_t errlen);

/* The same in discrete time, in the delta operator δ = (z - 1)/T (Middleton & Goodwin): g is
 * a discrete plant as polynomials in δ (fa_c2d_zoh_delta), the poles are δ-plane poles
 * ((e^{sT} - 1)/T for an s-plane pole s), R comes out in δ, and stability is |1 + T δ| < 1.
 * The δ form keeps the conditioning of the s-plane design where z-plane poles cluster at 1. */
int fa_pp_design_delta(const fa_rat *g, const fa_pp_form *form, const double complex *poles, int n_poles, double T,
                       fa_pp_result *out, char *err, size_t errlen);

/* Closed loop of a given R on g: fills out (R copied), returns 0 if every pole has
 * Re < 0, 1 if not (message in err), -1 on bad input. */
int fa_pp_analyse(const fa_rat *g, const fa_rat *R, fa_pp_result *out, char *err, size_t errlen);

/* Scheme 2 (§5.3.2, §6.2.3).  The positive unity tip feedback gives
 *   g'(s) = num/(den - num);  den - num = lead * P0(s) r(s),
 * P0 = the two roots nearest the origin (s^2 for an undamped beam, since g(0) = 1;
 * s (s + d) for a damped single mass), r monic.  The compensator
 *   C(s) = lead * r(s) / (num(0) N_mp(s))
 * cancels r (its roots are the fixed closed-loop poles) and the minimum-phase zeros, and
 * leaves   g''(s) = N_nmp(s) / P0(s),
 * with N_mp, N_nmp the products of (1 - s/z) over the zeros with Re < 0 and Re >= 0: both
 * normalised to N(0) = 1, so g'' = (1 - s/αz)/s^2 for the two-mass arm (docs/paper-numbers.md) and
 * 1/s^2 for an undamped single mass (C = 1/ω1^2, §6.1.4).  The feedforward designed on
 * g'' must use the same normalisation.  Fails if g(0) != 1 (relative 1e-6). */
typedef struct {
    fa_rat reduced;                      /* g''(s) */
    fa_rat comp;                         /* C(s), may be improper (as printed in §6.2.3) */
    int n_fixed;
    double complex fixed[FA_POLY_MAX];   /* roots of r: fixed closed-loop poles of scheme 2 */
} fa_scheme2_plant;

int fa_scheme2_reduce(const fa_rat *g, fa_scheme2_plant *out, char *err, size_t errlen);

#endif

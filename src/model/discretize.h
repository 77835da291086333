/* SPDX-License-Identifier: GPL-3.0-or-later */
/* discretize.h - continuous-to-discrete equivalents (paper eqs. 33-36) and the
 * conversion of z^-1 transfer functions into second-order-section cascades.
 *
 * Rational functions in s are fa_rat (ascending powers of s).  Discrete transfer
 * functions are fa_ztf: b and a are polynomials in z^-1 stored as fa_poly (so
 * b.c[k] is the coefficient of z^-k), a.c[0] = 1 (SciPy order, include/flexarm/types.h).
 *
 * The discretisations are exact (augmented matrix exponential, eq. 33 in state-space
 * form), not series approximations:
 *   zero-order hold (eq. 35):  exact for piecewise-constant input;
 *   triangle hold   (eq. 34):  the non-causal first-order hold, exact for input that is
 *                              piecewise linear between samples.  The resulting G(z) is
 *                              still causal in the output sample (it has a direct term).
 *   Tustin:                    s = (2/T)(1 - z^-1)/(1 + z^-1), for controllers.
 */
#ifndef FLEXARM_DISCRETIZE_H
#define FLEXARM_DISCRETIZE_H

#include <complex.h>

#include "flexarm/filter.h"
#include "model/poly.h"

typedef struct {
    fa_poly num, den;   /* G(s) = num(s)/den(s), ascending powers of s */
} fa_rat;

typedef struct {
    fa_poly b, a;       /* G(z) = b(z^-1)/a(z^-1), a.c[0] = 1 */
} fa_ztf;

/* All return 0 on success, -1 on bad input (improper G, zero denominator, T <= 0,
 * numerical failure). */
int fa_c2d_zoh(const fa_rat *g, double T, fa_ztf *out);
int fa_c2d_triangle(const fa_rat *g, double T, fa_ztf *out);
int fa_c2d_tustin(const fa_rat *g, double T, fa_ztf *out);
/* The zero-order-hold equivalent with `delay` samples of computation delay, in the delta
 * operator δ = (z - 1)/T: G(δ) = num/den, ascending powers of δ.  The poles are mapped
 * exactly, δ_i = (e^{p_i T} - 1)/T, the numerator is interpolated from the exact state-space
 * ZOH on a circle; unlike the z form, nothing cancels when the poles cluster at z = 1, so
 * pole placement on it keeps the s-plane's conditioning (fa_pp_design_delta).  0 or -1. */
int fa_c2d_zoh_delta(const fa_rat *g, double T, int delay, fa_rat *out);
/* δ = (e^{sT} - 1)/T without cancellation, and back, s = ln(1 + T δ)/T. */
double complex fa_delta_of_s(double complex s, double T);
double complex fa_s_of_delta(double complex delta, double T);
/* A balanced discrete realisation of a strictly proper G at period T (the controllability
 * gramian taken along B, the observability along C; states whose Hankel singular value
 * is below 1e-15 of the largest are exact cancellations and dropped):
 *     x_{k+1} = Φ x_k,  y_k = C x_k,  h(kT + θ) = C Φ^k w(θ),  w(θ) = T^-1 e^{Aθ} B.
 * Fills Φ (row-major, leading dimension ldphi) and C when not NULL, and w(θ) when w is not
 * NULL (θ >= 0).  Returns the order r (<= ldphi), or -1.  Balanced coordinates keep the
 * rounding of a float realisation near its least (feedforward.h). */
int fa_c2d_balanced(const fa_rat *g, double T, double theta, double *Phi, int ldphi, double *C, double *w);

/* Inner motor loop (eq. 36): M(z) = a(z) m(z) / (1 + a(z) b(z) m(z)), with
 * m(z) = z^-delay * ZOH[(K/J) / (s (s + V/J))].  a, b: z^-1 coefficient arrays of
 * na, nb entries (eqs. 27-28). */
int fa_inner_loop_ztf(double K_over_J, double V_over_J, const double *a, int na, const double *b,
                      int nb, double T, int delay, fa_ztf *M);
/* The same with IIR a(z) = a->b/a->a and b(z) = b->b/b->a. */
int fa_inner_loop_ztf_iir(double K_over_J, double V_over_J, const fa_ztf *a, const fa_ztf *b, double T,
                          int delay, fa_ztf *M);

/* Exact zero-order-hold equivalent of the state space x' = A x + B u (n states, m inputs;
 * row-major, contiguous): x+ = Phi x + Gamma u over T, by the augmented matrix exponential
 * exp([A B; 0 0] T) (the same exponential as the transfer-function holds above).  Phi is
 * n x n, Gamma n x m.  Returns 0, or -1 on bad input or numerical failure. */
int fa_c2d_ss_zoh(int n, int m, const double *A, const double *B, double T, double *Phi, double *Gamma);

/* Operations on z^-1 transfer functions. */
fa_ztf fa_ztf_mul(const fa_ztf *x, const fa_ztf *y);
/* G(z) at a complex z (not z^-1). */
double complex fa_ztf_eval(const fa_ztf *g, double complex z);
/* DC gain G(1). */
double fa_ztf_dc(const fa_ztf *g);
/* Number of leading zero coefficients of b (pure delays, the D of §5.2.3). */
int fa_ztf_delay(const fa_ztf *g, double tol);
/* Simulate y = G(z) u over n samples from rest (direct form; for tests and design only). */
void fa_ztf_filter(const fa_ztf *g, const double *u, double *y, int n);

/* Rational functions in s. */
double complex fa_rat_eval(const fa_rat *g, double complex s);

/* b(z^-1)/a(z^-1) -> cascade of second-order sections.  nb, na = number of
 * coefficients; a[0] != 0 (the result is normalised by it).  Leading zeros of b are
 * pure delays.  Complex roots are paired with their conjugates, real roots with their
 * nearest real neighbour; each pole pair takes the zero pair nearest to it.  Returns
 * 0, or -1 (bad input, root finding failed) or -2 (more than FLEXARM_SOS_MAX sections). */
int fa_tf_to_sos(const double *b, int nb, const double *a, int na, fa_sos_coeffs *out);

/* The same from factored form: G(z) = gain * z^-delay * prod(1 - zeros z^-1) /
 * prod(1 - poles z^-1).  Preferred when the poles are known exactly (exp(p T)), since
 * root finding of a polynomial whose roots cluster at z = 1 loses digits. */
int fa_zpk_to_sos(const double complex *zeros, int nz, const double complex *poles, int np,
                  double gain, int delay, fa_sos_coeffs *out);

#endif

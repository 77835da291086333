/* SPDX-License-Identifier: GPL-3.0-or-later */
/* poly.h - real polynomials for design-time computations (host side, double).
 *
 * Coefficients in ASCENDING powers: p(x) = c[0] + c[1] x + ... + c[deg] x^deg.
 * (Difference equations in include/flexarm use z^-1 order b0, b1, ... which is the
 * same array read as a polynomial in z^-1.)  Fixed capacity, no heap.
 */
#ifndef FLEXARM_POLY_H
#define FLEXARM_POLY_H

#include <complex.h>
#include <stdio.h>

#define FA_POLY_MAX 24   /* maximum degree */

typedef struct {
    int deg;                      /* degree; the zero polynomial has deg 0, c[0] = 0 */
    double c[FA_POLY_MAX + 1];
} fa_poly;

fa_poly fa_poly_const(double a);
fa_poly fa_poly_from_coeffs(const double *c, int deg);   /* ascending */
fa_poly fa_poly_add(const fa_poly *a, const fa_poly *b);
fa_poly fa_poly_sub(const fa_poly *a, const fa_poly *b);
fa_poly fa_poly_mul(const fa_poly *a, const fa_poly *b);
fa_poly fa_poly_scale(const fa_poly *a, double k);
fa_poly fa_poly_deriv(const fa_poly *a);
/* quotient and remainder of a / b (b not zero) */
void fa_poly_divmod(const fa_poly *a, const fa_poly *b, fa_poly *q, fa_poly *r);
double fa_poly_eval(const fa_poly *a, double x);
double complex fa_poly_eval_c(const fa_poly *a, double complex x);
/* drop leading coefficients with |c| <= tol * max|c| */
void fa_poly_trim(fa_poly *a, double tol);
/* monic polynomial with the given roots (complex roots must come in conjugate pairs) */
fa_poly fa_poly_from_roots(const double complex *roots, int n);
/* roots via GSL (gsl_poly_complex_solve); returns the number of roots or -1 on failure */
int fa_poly_roots(const fa_poly *a, double complex *roots);
/* p(x) -> p(k x) */
fa_poly fa_poly_scale_arg(const fa_poly *a, double k);

/* Print c[0] + c[1] x^(dir) + ... (n coefficients) for reading: "s⁴ + 1637.1 s² + 57903.4"
 * (descending, dir = +1, var "s") or "0.03 z⁻² − 0.0043 z⁻⁴" (ascending, dir = -1, var "z").
 * Terms below 1e-12 of the largest coefficient are left out, a minus is U+2212 between
 * terms, unit coefficients of x^k (k != 0) are implied and -0 prints 0; all zero prints 0.
 * prec: significant digits. */
void fa_poly_fprint(FILE *f, const double *c, int n, const char *var, int dir, int descending, int prec);
/* The same with every nonzero coefficient, however small beside the largest (a beam's
 * polynomials span many decades: d(s) of four masses has s⁸ = 1 beside 1e20). */
void fa_poly_fprint_all(FILE *f, const double *c, int n, const char *var, int dir, int descending, int prec);
/* A number for reading: 0 when |x| <= tiny (also for -0), else x. */
double fa_print_clean(double x, double tiny);

#endif

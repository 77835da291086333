/* SPDX-License-Identifier: GPL-3.0-or-later */
/* numeric.h - the one number reader of config values, and the guard before every iterative
 * GSL routine the library calls.
 *
 * Numbers: a config value is a decimal number, [+-]digits[.digits][e[+-]digits]; hex floats
 * (0x1p-3), inf, infinity and nan are refused, and so are numbers beyond the range of a double
 * and subnormal ones (below DBL_MIN, nonzero): what strtod makes of them is not what a user
 * means.
 *
 * Range: FA_NUM_MAX bounds the magnitude of every value a config gives and of every array
 * derived from them (the discretised plant, the inner loop's polynomials, the coupling
 * compensation, the controllers, the loop model), so that a product of two stays finite.
 *
 * Guard: GSL's balancing (gsl_linalg_balance_matrix, the first step of gsl_eigen_nonsymm and of
 * gsl_poly_complex_solve) loops without end on a matrix with an infinite or NaN entry, or with
 * entries whose row sums overflow.  The fa_gsl_* wrappers refuse such input with GSL_EDOM
 * (without calling GSL), run GSL with its error handler off (an error is a return code, never
 * an abort) and return GSL's status otherwise; the callers turn a failure into a message that
 * names the config keys. */
#ifndef FLEXARM_NUMERIC_H
#define FLEXARM_NUMERIC_H

#include <stddef.h>

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_poly.h>
#include <gsl/gsl_vector.h>

#define FA_NUM_MAX 1e150

/* What fa_number_scan found at s. */
enum { FA_NUM_OK = 0, FA_NUM_NONE = -1, FA_NUM_REFUSED = -2 };

/* Read the number that starts at s (no leading space).  FA_NUM_OK: *out is the value and *end
 * points past it.  FA_NUM_NONE: no number starts at s (*end = s).  FA_NUM_REFUSED: the text at
 * s is a number this reader refuses (hex float, inf, nan, beyond the range of a double,
 * subnormal); *end points past that token and why says so, naming the text ("'0x1p-3' is a hex
 * float; write a decimal number").  why may be NULL. */
int fa_number_scan(const char *s, const char **end, double *out, char *why, size_t whylen);

/* A whole string as one number (spaces around it allowed): 0, or -1 with why ("'abc' is not a
 * number", or the reason of a refused number). */
int fa_number_parse(const char *s, double *out, char *why, size_t whylen);

/* 1 when every entry is finite with magnitude at most FA_NUM_MAX; the index of the first that is
 * not in *bad (may be NULL) otherwise 0. */
int fa_array_in_range(const double *v, size_t n, size_t *bad);
int fa_gsl_matrix_in_range(const gsl_matrix *m);

/* The guarded GSL routines (see above): GSL_EDOM for input out of range, else GSL's status. */
int fa_gsl_eigen_nonsymm(gsl_matrix *A, gsl_vector_complex *eval, gsl_eigen_nonsymm_workspace *w);
int fa_gsl_eigen_nonsymm_Z(gsl_matrix *A, gsl_vector_complex *eval, gsl_matrix *Z, gsl_eigen_nonsymm_workspace *w);
int fa_gsl_eigen_nonsymmv(gsl_matrix *A, gsl_vector_complex *eval, gsl_matrix_complex *evec,
                          gsl_eigen_nonsymmv_workspace *w);
int fa_gsl_eigen_gen(gsl_matrix *A, gsl_matrix *B, gsl_vector_complex *alpha, gsl_vector *beta,
                     gsl_eigen_gen_workspace *w);
int fa_gsl_eigen_herm(gsl_matrix_complex *A, gsl_vector *eval, gsl_eigen_herm_workspace *w);
int fa_gsl_balance_matrix(gsl_matrix *A, gsl_vector *D);
int fa_gsl_expm(const gsl_matrix *A, gsl_matrix *E);
int fa_gsl_poly_complex_solve(const double *a, size_t n, gsl_poly_complex_workspace *w, double *z);

#endif

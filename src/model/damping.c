/* SPDX-License-Identifier: GPL-3.0-or-later */
/* damping.c - the modal damping matrix of damping.h (GSL eigen-decomposition). */
#include "model/damping.h"
#include "base/numeric.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_permutation.h>

int fa_beam_modes(const fa_beam *b, double w[FA_MAX_MASSES], double Phi[FA_MAX_MASSES][FA_MAX_MASSES],
                  double Phi_inv[FA_MAX_MASSES][FA_MAX_MASSES], char *err, size_t errlen)
{
    const int n = b->n;
    int rc = -1, sign;
    if (n < 1 || n > FA_MAX_MASSES) { snprintf(err, errlen, "modes: %d masses", n); return -1; }
    gsl_matrix *M = gsl_matrix_alloc((size_t)n, (size_t)n), *W = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_matrix *P = gsl_matrix_alloc((size_t)n, (size_t)n), *Pi = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_matrix_complex *evec = gsl_matrix_complex_alloc((size_t)n, (size_t)n);
    gsl_vector_complex *eval = gsl_vector_complex_alloc((size_t)n);
    gsl_permutation *perm = gsl_permutation_alloc((size_t)n);
    gsl_eigen_nonsymmv_workspace *ws = gsl_eigen_nonsymmv_alloc((size_t)n);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    double wu[FA_MAX_MASSES];
    int order[FA_MAX_MASSES];
    if (!M || !W || !P || !Pi || !evec || !eval || !perm || !ws) { snprintf(err, errlen, "modes: out of memory"); goto out; }
    /* W = M^-1 A */
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) gsl_matrix_set(M, (size_t)i, (size_t)j, b->M[i][j]);
    if (gsl_linalg_LU_decomp(M, perm, &sign)) { snprintf(err, errlen, "modes: the mass matrix is singular"); goto out; }
    for (int j = 0; j < n; j++) {
        gsl_vector_view col = gsl_matrix_column(W, (size_t)j);
        for (int i = 0; i < n; i++) gsl_vector_set(&col.vector, (size_t)i, b->A[i][j]);
        if (gsl_linalg_LU_svx(M, perm, &col.vector)) { snprintf(err, errlen, "modes: the mass matrix is singular"); goto out; }
    }
    gsl_matrix_memcpy(P, W);
    if (fa_gsl_eigen_nonsymmv(P, eval, evec, ws)) { snprintf(err, errlen, "modes: eigen-decomposition failed"); goto out; }
    for (int k = 0; k < n; k++) {
        gsl_complex l = gsl_vector_complex_get(eval, (size_t)k);
        double re = GSL_REAL(l), im = GSL_IMAG(l);
        if (!(re < 0.0) || fabs(im) > 1e-9 * fabs(re)) {
            snprintf(err, errlen, "modes: the beam with the motor held has a mode that is not oscillatory "
                     "(eigenvalue %g%+gj of M^-1 A)", re, im);
            goto out;
        }
        wu[k] = sqrt(-re);
        order[k] = k;
    }
    for (int i = 1; i < n; i++) {   /* ascending frequency */
        int t = order[i], j = i - 1;
        while (j >= 0 && wu[order[j]] > wu[t]) { order[j + 1] = order[j]; j--; }
        order[j + 1] = t;
    }
    /* P = real eigenvectors (columns, ascending), Pi = P^-1 */
    for (int i = 0; i < n; i++)
        for (int k = 0; k < n; k++)
            gsl_matrix_set(P, (size_t)i, (size_t)k, GSL_REAL(gsl_matrix_complex_get(evec, (size_t)i, (size_t)order[k])));
    gsl_matrix_memcpy(W, P);
    if (gsl_linalg_LU_decomp(W, perm, &sign) || fabs(gsl_linalg_LU_det(W, sign)) < 1e-300 || gsl_linalg_LU_invert(W, perm, Pi)) {
        snprintf(err, errlen, "modes: the modes are not independent");
        goto out;
    }
    for (int k = 0; k < n; k++) w[k] = wu[order[k]];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            Phi[i][j] = gsl_matrix_get(P, (size_t)i, (size_t)j);
            Phi_inv[i][j] = gsl_matrix_get(Pi, (size_t)i, (size_t)j);
        }
    rc = 0;
out:
    gsl_set_error_handler(old);
    if (ws) gsl_eigen_nonsymmv_free(ws);
    if (perm) gsl_permutation_free(perm);
    if (eval) gsl_vector_complex_free(eval);
    if (evec) gsl_matrix_complex_free(evec);
    if (Pi) gsl_matrix_free(Pi);
    if (P) gsl_matrix_free(P);
    if (W) gsl_matrix_free(W);
    if (M) gsl_matrix_free(M);
    return rc;
}

int fa_beam_damping_matrix(const fa_beam *b, const double *zeta, int nz, double G[FA_MAX_MASSES][FA_MAX_MASSES],
                           char *err, size_t errlen)
{
    const int n = b->n;
    double w[FA_MAX_MASSES], P[FA_MAX_MASSES][FA_MAX_MASSES], Pi[FA_MAX_MASSES][FA_MAX_MASSES];
    if (n < 1 || n > FA_MAX_MASSES || nz > n) { snprintf(err, errlen, "damping: %d ratios for %d modes", nz, n); return -1; }
    if (fa_beam_modes(b, w, P, Pi, err, errlen)) return -1;
    for (int i = 0; i < FA_MAX_MASSES; i++)
        for (int j = 0; j < FA_MAX_MASSES; j++) {
            double g = 0.0;
            if (i < n && j < n)
                for (int k = 0; k < nz; k++) g += P[i][k] * (2.0 * zeta[k] / w[k]) * Pi[k][j];
            G[i][j] = g;
        }
    return 0;
}

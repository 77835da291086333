/* SPDX-License-Identifier: GPL-3.0-or-later */
/* lqr.h - continuous-time LQR (paper eq. 58) and the scheme-3 state model (eq. 59).
 *
 * All matrices are dense, row-major, double.  Functions return 0 on success and a
 * non-zero code with a message in err (if err != NULL) on failure; outputs are
 * only meaningful on success.
 */
#ifndef FLEXARM_LQR_H
#define FLEXARM_LQR_H

#include <complex.h>
#include <stddef.h>

#include "model/arm.h"

#define FA_LQR_MAX_STATES (2 * FA_MAX_MASSES)

/* Solve A'P + PA - P B R^-1 B' P + Q = 0 for the stabilising P (n x n) and the gain
 * K = R^-1 B' P (m x n), so that u = -K x minimises the integral of x'Qx + u'Ru.
 * Q symmetric positive semidefinite (n x n), R symmetric positive definite (m x m).
 * cl_poles (n entries, may be NULL): eigenvalues of A - B K, sorted by decreasing real
 * part then increasing imaginary part.  residual (may be NULL): the Riccati residual
 * ||A'P + PA - PBR^-1B'P + Q||_F / (||A'P||_F + ||PA||_F + ||PBR^-1B'P||_F + ||Q||_F).
 * Method: stable invariant subspace of the Hamiltonian (GSL nonsymmetric eigensolver),
 * then Newton-Kleinman refinement steps while they lower the residual. */
int fa_lqr_solve(int n, int m, const double *A, const double *B, const double *Q, const double *R,
                 double *K, double *P, double complex *cl_poles, double *residual, char *err,
                 size_t errlen);

/* Solve the Lyapunov equation A'X + XA + Q = 0 (n x n, A stable for a unique X). */
int fa_lyap_solve(int n, const double *A, const double *Q, double *X, char *err, size_t errlen);

/* Eigenvalues of A - B K (n states, m inputs), sorted as in fa_lqr_solve. */
int fa_state_fb_poles(int n, int m, const double *A, const double *B, const double *K,
                      double complex *poles, char *err, size_t errlen);

/* Scheme-3 state model (eq. 59) of the beam with the motor angle as input:
 *   x = (θ1..θn, θ'1..θ'n),  x' = A x + B θm,
 *   A = [0, I; M^-1 𝒜, -d M^-1 M_nn e_n e_n'],  B = [0; M^-1 ℬ]
 * (the tip-damping term acts on θ'_n only).  A is 2n x 2n, B is 2n x 1.
 * Error coordinates: with the reference state x_r driven by the feedforward θm_ff
 * (x_r' = A x_r + B θm_ff) and θm = θm_ff + γ, the error e = x_r - x obeys
 * e' = A e - B γ; the LQR gain K of (A, B) gives γ = K e = Λ1 (Θr - Θ) + Λ2 (Θr - Θ)',
 * i.e. Λ = K: Λ1 = K[0..n-1], Λ2 = K[n..2n-1] (the Riccati equation only sees B B'). */
int fa_scheme3_model(const fa_beam *beam, double *A, double *B, char *err, size_t errlen);

/* Scheme-3 LQR (eq. 58): R1 (2n x 2n) on the state error, R2 > 0 on γ.  Fills lambda
 * (2n: Λ1 then Λ2), and optionally cl_poles (2n) and residual as fa_lqr_solve. */
int fa_scheme3_lqr(const fa_beam *beam, const double *R1, double R2, double *lambda,
                   double complex *cl_poles, double *residual, char *err, size_t errlen);

#endif

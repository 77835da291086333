/* SPDX-License-Identifier: GPL-3.0-or-later */
/* lqr.c - see lqr.h */
#include "base/errmsg.h"
#include "design/lqr.h"
#include "base/numeric.h"

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


static double fa__fro(int r, int c, const double *X)
{
    double s = 0.0;
    for (int i = 0; i < r * c; i++) s += X[i] * X[i];
    return sqrt(s);
}

/* C = A (r x k) * B (k x c), row-major; C must not alias A or B */
static void fa__matmul(int r, int k, int c, const double *A, const double *B, double *C)
{
    for (int i = 0; i < r; i++)
        for (int j = 0; j < c; j++) {
            double s = 0.0;
            for (int l = 0; l < k; l++) s += A[i * k + l] * B[l * c + j];
            C[i * c + j] = s;
        }
}

static int fa__cmp_poles(const void *pa, const void *pb)
{
    double complex a = *(const double complex *)pa, b = *(const double complex *)pb;
    if (creal(a) != creal(b)) return creal(a) > creal(b) ? -1 : 1;
    if (cimag(a) != cimag(b)) return cimag(a) < cimag(b) ? -1 : 1;
    return 0;
}

static int fa__eig(int n, const double *A, double complex *ev)
{
    gsl_matrix *M = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_vector_complex *e = gsl_vector_complex_alloc((size_t)n);
    gsl_eigen_nonsymm_workspace *w = gsl_eigen_nonsymm_alloc((size_t)n);
    int st = -1;
    if (M && e && w) {
        memcpy(M->data, A, sizeof(double) * (size_t)n * (size_t)n);   /* tda == n for a fresh matrix */
        st = fa_gsl_eigen_nonsymm(M, e, w);
        if (st == GSL_SUCCESS)
            for (int i = 0; i < n; i++) {
                gsl_complex z = gsl_vector_complex_get(e, (size_t)i);
                ev[i] = GSL_REAL(z) + I * GSL_IMAG(z);
            }
        qsort(ev, (size_t)n, sizeof *ev, fa__cmp_poles);
    }
    if (w) gsl_eigen_nonsymm_free(w);
    if (e) gsl_vector_complex_free(e);
    if (M) gsl_matrix_free(M);
    return st == GSL_SUCCESS ? 0 : -1;
}

int fa_state_fb_poles(int n, int m, const double *A, const double *B, const double *K,
                      double complex *poles, char *err, size_t errlen)
{
    double Acl[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES], BK[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES];
    if (n < 1 || n > FA_LQR_MAX_STATES || m < 1 || m > n)
        return fa_errf(err, errlen, "state feedback: need 1 <= m <= n <= %d (got n=%d, m=%d)",
                            FA_LQR_MAX_STATES, n, m);
    fa__matmul(n, m, n, B, K, BK);
    for (int i = 0; i < n * n; i++) Acl[i] = A[i] - BK[i];
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = fa__eig(n, Acl, poles);
    gsl_set_error_handler(old);
    return st ? fa_errf(err, errlen, "state feedback: eigensolver failed") : 0;
}

int fa_lyap_solve(int n, const double *A, const double *Q, double *X, char *err, size_t errlen)
{
    if (n < 1 || n > FA_LQR_MAX_STATES)
        return fa_errf(err, errlen, "lyapunov: need 1 <= n <= %d (got %d)", FA_LQR_MAX_STATES, n);
    size_t N = (size_t)n * (size_t)n;
    gsl_matrix *L = gsl_matrix_calloc(N, N);
    gsl_vector *b = gsl_vector_alloc(N), *x = gsl_vector_alloc(N);
    gsl_permutation *p = gsl_permutation_alloc(N);
    int st = -1, sg = 0;
    if (L && b && x && p) {
        /* (A'X + XA)_ij = sum_k A_ki X_kj + sum_k X_ik A_kj, unknown X_ij at index i n + j */
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                size_t row = (size_t)(i * n + j);
                for (int k = 0; k < n; k++) {
                    *gsl_matrix_ptr(L, row, (size_t)(k * n + j)) += A[k * n + i];
                    *gsl_matrix_ptr(L, row, (size_t)(i * n + k)) += A[k * n + j];
                }
                gsl_vector_set(b, row, -Q[i * n + j]);
            }
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        st = gsl_linalg_LU_decomp(L, p, &sg);
        if (st == GSL_SUCCESS) {
            int singular = 0;
            for (size_t i = 0; i < N; i++)
                if (gsl_matrix_get(L, i, i) == 0.0) singular = 1;
            st = singular ? GSL_ESING : gsl_linalg_LU_solve(L, p, b, x);
        }
        gsl_set_error_handler(old);
        if (st == GSL_SUCCESS) {
            for (size_t i = 0; i < N; i++) X[i] = gsl_vector_get(x, i);
            for (int i = 0; i < n; i++)      /* symmetrise away rounding */
                for (int j = i + 1; j < n; j++) {
                    double s = 0.5 * (X[i * n + j] + X[j * n + i]);
                    X[i * n + j] = X[j * n + i] = s;
                }
        }
    }
    if (p) gsl_permutation_free(p);
    if (x) gsl_vector_free(x);
    if (b) gsl_vector_free(b);
    if (L) gsl_matrix_free(L);
    return st == GSL_SUCCESS ? 0
                             : fa_errf(err, errlen, "lyapunov: singular (A has eigenvalues λi + λj = 0)");
}

/* relative Riccati residual for P, with S = B R^-1 B' */
static double fa__riccati_residual(int n, const double *A, const double *S, const double *Q, const double *P)
{
    double AtP[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES], PA[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES];
    double SP[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES], PSP[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES];
    double Res[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES];
    fa__matmul(n, n, n, P, A, PA);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) AtP[i * n + j] = PA[j * n + i];   /* A'P = (PA)' since P = P' */
    fa__matmul(n, n, n, S, P, SP);
    fa__matmul(n, n, n, P, SP, PSP);
    for (int i = 0; i < n * n; i++) Res[i] = AtP[i] + PA[i] - PSP[i] + Q[i];
    double scale = fa__fro(n, n, AtP) + fa__fro(n, n, PA) + fa__fro(n, n, PSP) + fa__fro(n, n, Q);
    return scale > 0.0 ? fa__fro(n, n, Res) / scale : fa__fro(n, n, Res);
}

/* P from the stable invariant subspace [X1; X2] of H = [A, -S; -Q, -A']: P = X2 X1^-1 */
static int fa__care_hamiltonian(int n, const double *A, const double *S, const double *Q, double *P,
                                char *err, size_t errlen)
{
    size_t N = 2 * (size_t)n;
    gsl_matrix *H = gsl_matrix_alloc(N, N);
    gsl_vector_complex *ev = gsl_vector_complex_alloc(N);
    gsl_matrix_complex *V = gsl_matrix_complex_alloc(N, N);
    gsl_eigen_nonsymmv_workspace *w = gsl_eigen_nonsymmv_alloc(N);
    gsl_matrix_complex *X1t = gsl_matrix_complex_alloc((size_t)n, (size_t)n);
    gsl_vector_complex *rhs = gsl_vector_complex_alloc((size_t)n), *sol = gsl_vector_complex_alloc((size_t)n);
    gsl_permutation *perm = gsl_permutation_alloc((size_t)n);
    int rc = -1;
    if (!H || !ev || !V || !w || !X1t || !rhs || !sol || !perm) {
        fa_errf(err, errlen, "lqr: out of memory");
        goto out;
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            gsl_matrix_set(H, (size_t)i, (size_t)j, A[i * n + j]);
            gsl_matrix_set(H, (size_t)i, (size_t)(n + j), -S[i * n + j]);
            gsl_matrix_set(H, (size_t)(n + i), (size_t)j, -Q[i * n + j]);
            gsl_matrix_set(H, (size_t)(n + i), (size_t)(n + j), -A[j * n + i]);
        }
    double hnorm = 0.0;
    for (size_t i = 0; i < N * N; i++) hnorm = fmax(hnorm, fabs(H->data[i]));
    gsl_eigen_nonsymmv_params(1, w);   /* balance: the arm's entries span several decades */
    if (fa_gsl_eigen_nonsymmv(H, ev, V, w) != GSL_SUCCESS) {
        fa_errf(err, errlen, "lqr: Hamiltonian eigensolver failed");
        goto out;
    }
    int ns = 0;
    for (size_t k = 0; k < N; k++) {
        double re = GSL_REAL(gsl_vector_complex_get(ev, k));
        if (fabs(re) <= 1e-10 * (hnorm > 1.0 ? hnorm : 1.0)) {
            fa_errf(err, errlen,
                         "lqr: Hamiltonian eigenvalue on the imaginary axis (re = %g): (A,B) not "
                         "stabilisable or (Q,A) not detectable", re);
            goto out;
        }
        if (re < 0.0) {
            if (ns == n) break;
            for (int i = 0; i < n; i++) {
                gsl_matrix_complex_set(X1t, (size_t)ns, (size_t)i, gsl_matrix_complex_get(V, (size_t)i, k));
            }
            ns++;
        }
    }
    if (ns != n) {
        fa_errf(err, errlen, "lqr: found %d stable Hamiltonian eigenvalues, need %d", ns, n);
        goto out;
    }
    /* X1' P' = X2': one complex LU of X1', one solve per column of P' */
    int sg = 0;
    gsl_matrix_complex *X1tlu = X1t;   /* factored in place */
    if (gsl_linalg_complex_LU_decomp(X1tlu, perm, &sg) != GSL_SUCCESS) {
        fa_errf(err, errlen, "lqr: stable subspace is not a graph (X1 singular)");
        goto out;
    }
    for (int i = 0; i < n; i++) {
        gsl_complex d = gsl_matrix_complex_get(X1tlu, (size_t)i, (size_t)i);
        if (GSL_REAL(d) == 0.0 && GSL_IMAG(d) == 0.0) {
            fa_errf(err, errlen, "lqr: stable subspace is not a graph (X1 singular)");
            goto out;
        }
    }
    double imag_max = 0.0, real_max = 0.0;
    for (int j = 0; j < n; j++) {   /* column j of P' = row j of P */
        int col = 0;
        for (size_t k = 0; k < N; k++) {
            if (GSL_REAL(gsl_vector_complex_get(ev, k)) < 0.0) {
                if (col == n) break;
                gsl_vector_complex_set(rhs, (size_t)col, gsl_matrix_complex_get(V, (size_t)(n + j), k));
                col++;
            }
        }
        gsl_linalg_complex_LU_solve(X1tlu, perm, rhs, sol);
        for (int i = 0; i < n; i++) {
            gsl_complex z = gsl_vector_complex_get(sol, (size_t)i);
            P[j * n + i] = GSL_REAL(z);
            imag_max = fmax(imag_max, fabs(GSL_IMAG(z)));
            real_max = fmax(real_max, fabs(GSL_REAL(z)));
        }
    }
    if (imag_max > 1e-6 * (real_max > 0.0 ? real_max : 1.0)) {
        fa_errf(err, errlen, "lqr: Riccati solution is not real (imag/real = %g)", imag_max / real_max);
        goto out;
    }
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++) {
            double s = 0.5 * (P[i * n + j] + P[j * n + i]);
            P[i * n + j] = P[j * n + i] = s;
        }
    rc = 0;
out:
    if (perm) gsl_permutation_free(perm);
    if (sol) gsl_vector_complex_free(sol);
    if (rhs) gsl_vector_complex_free(rhs);
    if (X1t) gsl_matrix_complex_free(X1t);
    if (w) gsl_eigen_nonsymmv_free(w);
    if (V) gsl_matrix_complex_free(V);
    if (ev) gsl_vector_complex_free(ev);
    if (H) gsl_matrix_free(H);
    return rc;
}

/* R^-1 (m x m) by Cholesky; fails unless R is symmetric positive definite */
static int fa__spd_inverse(int m, const double *R, double *Rinv)
{
    for (int i = 0; i < m; i++)
        for (int j = 0; j < m; j++)
            if (fabs(R[i * m + j] - R[j * m + i]) > 1e-12 * (fabs(R[i * m + j]) + fabs(R[j * m + i])))
                return -1;
    gsl_matrix *L = gsl_matrix_alloc((size_t)m, (size_t)m);
    if (!L) return -1;
    memcpy(L->data, R, sizeof(double) * (size_t)m * (size_t)m);
    int st = gsl_linalg_cholesky_decomp1(L);
    if (st == GSL_SUCCESS) st = gsl_linalg_cholesky_invert(L);
    if (st == GSL_SUCCESS) memcpy(Rinv, L->data, sizeof(double) * (size_t)m * (size_t)m);
    gsl_matrix_free(L);
    return st == GSL_SUCCESS ? 0 : -1;
}

int fa_lqr_solve(int n, int m, const double *A, const double *B, const double *Q, const double *R,
                 double *K, double *P, double complex *cl_poles, double *residual, char *err,
                 size_t errlen)
{
    enum { NN = FA_LQR_MAX_STATES * FA_LQR_MAX_STATES };
    double Rinv[NN], S[NN], BRinv[NN], Bt[NN], RinvBt[NN], Pn[NN], Kn[NN], Acl[NN], Qk[NN], KtR[NN],
        KtRK[NN], Qs[NN];
    double complex poles[FA_LQR_MAX_STATES];
    if (n < 1 || n > FA_LQR_MAX_STATES || m < 1 || m > n)
        return fa_errf(err, errlen, "lqr: need 1 <= m <= n <= %d (got n=%d, m=%d)", FA_LQR_MAX_STATES,
                            n, m);
    for (int i = 0; i < n * n; i++)
        if (!isfinite(A[i]) || !isfinite(Q[i])) return fa_errf(err, errlen, "lqr: A or Q not finite");
    for (int i = 0; i < n * m; i++)
        if (!isfinite(B[i])) return fa_errf(err, errlen, "lqr: B not finite");
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            if (fabs(Q[i * n + j] - Q[j * n + i]) > 1e-12 * (fabs(Q[i * n + j]) + fabs(Q[j * n + i])))
                return fa_errf(err, errlen, "lqr: Q is not symmetric");
            Qs[i * n + j] = 0.5 * (Q[i * n + j] + Q[j * n + i]);
        }
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int rc = 0;
    if (fa__spd_inverse(m, R, Rinv)) {
        rc = fa_errf(err, errlen, "lqr: R is not symmetric positive definite");
        goto out;
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < m; j++) Bt[j * n + i] = B[i * m + j];
    fa__matmul(n, m, m, B, Rinv, BRinv);
    fa__matmul(n, m, n, BRinv, Bt, S);
    fa__matmul(m, m, n, Rinv, Bt, RinvBt);
    if ((rc = fa__care_hamiltonian(n, A, S, Qs, P, err, errlen)) != 0) goto out;
    double res = fa__riccati_residual(n, A, S, Qs, P);
    /* Newton-Kleinman: K = R^-1 B'P, (A-BK)'P+ + P+(A-BK) + Q + K'RK = 0; keep while it helps */
    for (int it = 0; it < 3 && res > 1e-15; it++) {
        fa__matmul(m, n, n, RinvBt, P, Kn);
        if (fa_state_fb_poles(n, m, A, B, Kn, poles, NULL, 0) || creal(poles[0]) >= 0.0) break;
        double BK[NN];
        fa__matmul(n, m, n, B, Kn, BK);
        for (int i = 0; i < n * n; i++) Acl[i] = A[i] - BK[i];
        for (int i = 0; i < n; i++)
            for (int j = 0; j < m; j++) KtR[i * m + j] = 0.0;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < m; j++)
                for (int l = 0; l < m; l++) KtR[i * m + j] += Kn[l * n + i] * R[l * m + j];
        fa__matmul(n, m, n, KtR, Kn, KtRK);
        for (int i = 0; i < n * n; i++) Qk[i] = Qs[i] + KtRK[i];
        if (fa_lyap_solve(n, Acl, Qk, Pn, NULL, 0)) break;
        double res_n = fa__riccati_residual(n, A, S, Qs, Pn);
        if (!(res_n < res)) break;
        memcpy(P, Pn, sizeof(double) * (size_t)n * (size_t)n);
        res = res_n;
    }
    fa__matmul(m, n, n, RinvBt, P, K);
    if (fa_state_fb_poles(n, m, A, B, K, poles, err, errlen)) { rc = -1; goto out; }
    if (creal(poles[0]) >= 0.0) {
        rc = fa_errf(err, errlen, "lqr: closed loop not stable (pole %g%+gj)", creal(poles[0]),
                          cimag(poles[0]));
        goto out;
    }
    if (cl_poles) memcpy(cl_poles, poles, sizeof(double complex) * (size_t)n);
    if (residual) *residual = res;
out:
    gsl_set_error_handler(old);
    return rc;
}

int fa_scheme3_model(const fa_beam *beam, double *A, double *B, char *err, size_t errlen)
{
    int n = beam ? beam->n : 0;
    if (n < 1 || n > FA_MAX_MASSES)
        return fa_errf(err, errlen, "scheme-3 model: beam needs 1..%d masses (got %d)", FA_MAX_MASSES, n);
    int N = 2 * n;
    gsl_matrix *M = gsl_matrix_alloc((size_t)n, (size_t)n), *Mi = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_permutation *p = gsl_permutation_alloc((size_t)n);
    int rc = -1, sg = 0;
    if (!M || !Mi || !p) { fa_errf(err, errlen, "scheme-3 model: out of memory"); goto out; }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) gsl_matrix_set(M, (size_t)i, (size_t)j, beam->M[i][j]);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = gsl_linalg_LU_decomp(M, p, &sg);
    if (st == GSL_SUCCESS && gsl_linalg_LU_det(M, sg) != 0.0) st = gsl_linalg_LU_invert(M, p, Mi);
    else st = GSL_ESING;
    gsl_set_error_handler(old);
    if (st != GSL_SUCCESS) { fa_errf(err, errlen, "scheme-3 model: mass matrix is singular"); goto out; }
    for (int i = 0; i < N * N; i++) A[i] = 0.0;
    for (int i = 0; i < n; i++) {
        A[i * N + n + i] = 1.0;
        double b = 0.0;
        for (int j = 0; j < n; j++) {
            double a = 0.0;
            for (int k = 0; k < n; k++) a += gsl_matrix_get(Mi, (size_t)i, (size_t)k) * beam->A[k][j];
            A[(n + i) * N + j] = a;
            b += gsl_matrix_get(Mi, (size_t)i, (size_t)j) * beam->B[j];
        }
        /* -d M_nn θ'_n e_n, premultiplied by M^-1, lands in the column of θ'_n */
        A[(n + i) * N + (N - 1)] =
            -beam->tip_damping * gsl_matrix_get(Mi, (size_t)i, (size_t)(n - 1)) * beam->M[n - 1][n - 1];
        B[i] = 0.0;
        B[n + i] = b;
    }
    rc = 0;
out:
    if (p) gsl_permutation_free(p);
    if (Mi) gsl_matrix_free(Mi);
    if (M) gsl_matrix_free(M);
    return rc;
}

int fa_scheme3_lqr(const fa_beam *beam, const double *R1, double R2, double *lambda,
                   double complex *cl_poles, double *residual, char *err, size_t errlen)
{
    double A[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES], B[FA_LQR_MAX_STATES], P[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES];
    if (fa_scheme3_model(beam, A, B, err, errlen)) return -1;
    if (!(R2 > 0.0) || !isfinite(R2)) return fa_errf(err, errlen, "scheme-3 lqr: R2 must be > 0 (got %g)", R2);
    return fa_lqr_solve(2 * beam->n, 1, A, B, R1, &R2, lambda, P, cl_poles, residual, err, errlen);
}

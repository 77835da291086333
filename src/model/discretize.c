/* SPDX-License-Identifier: GPL-3.0-or-later */
/* discretize.c - see discretize.h */
#include "model/discretize.h"
#include "base/numeric.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <math.h>
#include <string.h>

static int fa__rat_norm(const fa_rat *g, fa_poly *num, fa_poly *den)
{
    *num = g->num;
    *den = g->den;
    fa_poly_trim(num, 0.0);
    fa_poly_trim(den, 0.0);
    if (den->c[den->deg] == 0.0 || num->deg > den->deg) return -1;
    double lead = den->c[den->deg];
    *num = fa_poly_scale(num, 1.0 / lead);
    *den = fa_poly_scale(den, 1.0 / lead);
    den->c[den->deg] = 1.0;
    return 0;
}

/* Discrete z^-1 denominator prod(1 - exp(p T) z^-1) from the continuous poles: the
 * exact pole mapping, better conditioned than the characteristic polynomial of Φ. */
static int fa__mapped_den(const fa_poly *den, double T, fa_poly *a)
{
    double complex r[FA_POLY_MAX];
    int n = den->deg;
    if (n == 0) { *a = fa_poly_const(1.0); return 0; }
    if (fa_poly_roots(den, r) != n) return -1;
    for (int i = 0; i < n; i++) r[i] = cexp(r[i] * T);
    /* from_roots gives prod(x - zi) (monic in x); the z^-1 form is its reverse */
    fa_poly m = fa_poly_from_roots(r, n);
    *a = fa_poly_const(0.0);
    a->deg = n;
    for (int k = 0; k <= n; k++) a->c[k] = m.c[n - k];
    return 0;
}

/* Balanced controllable canonical form of a proper G = num/den (den monic, degree n > 0):
 * x' = A x + B u, y = C x + D u.  Balancing keeps the exponentials accurate when the
 * coefficients spread widely.  A is n x n (caller frees); 0 or -1. */
static int fa__rat_ss(const fa_poly *num, const fa_poly *den, gsl_matrix **A, double *B, double *C, double *D)
{
    int n = den->deg;
    *D = num->deg == n ? num->c[n] : 0.0;
    fa_poly np = *num;
    if (num->deg == n) {
        fa_poly t = fa_poly_scale(den, *D);
        np = fa_poly_sub(num, &t);
    }
    gsl_matrix *Ab = gsl_matrix_calloc((size_t)n, (size_t)n);
    gsl_vector *Dbal = gsl_vector_alloc((size_t)n);
    if (!Ab || !Dbal) {
        if (Ab) gsl_matrix_free(Ab);
        if (Dbal) gsl_vector_free(Dbal);
        return -1;
    }
    for (int i = 0; i + 1 < n; i++) gsl_matrix_set(Ab, (size_t)i, (size_t)i + 1, 1.0);
    for (int j = 0; j < n; j++) gsl_matrix_set(Ab, (size_t)n - 1, (size_t)j, -den->c[j]);
    if (fa_gsl_balance_matrix(Ab, Dbal)) {   /* a denominator out of range (base/numeric.h) */
        gsl_matrix_free(Ab);
        gsl_vector_free(Dbal);
        return -1;
    }
    for (int i = 0; i < n; i++) {
        double di = gsl_vector_get(Dbal, (size_t)i);
        B[i] = (i == n - 1 ? 1.0 : 0.0) / di;
        C[i] = (i <= np.deg ? np.c[i] : 0.0) * di;
    }
    gsl_vector_free(Dbal);
    *A = Ab;
    return 0;
}

static int fa__expm(const gsl_matrix *M, gsl_matrix *E)
{
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = fa_gsl_expm(M, E);
    gsl_set_error_handler(old);
    return st == GSL_SUCCESS ? 0 : -1;
}

/* y = M x (n x n) */
static void fa__matvec(const gsl_matrix *M, const double *x, double *y, int n)
{
    for (int i = 0; i < n; i++) {
        double acc = 0.0;
        for (int j = 0; j < n; j++) acc += gsl_matrix_get(M, (size_t)i, (size_t)j) * x[j];
        y[i] = acc;
    }
}

/* b = a(z^-1) * sum_k h_k z^-k truncated at degree deg (exact when the series is b/a) */
static fa_poly fa__num_from_impulse(const fa_poly *a, const double *h, int deg)
{
    fa_poly b = fa_poly_const(0.0);
    b.deg = deg;
    for (int k = 0; k <= deg; k++) {
        double s = 0.0;
        for (int j = 0; j <= k && j <= a->deg; j++) s += a->c[j] * h[k - j];
        b.c[k] = s;
    }
    return b;
}

/* Exact hold equivalent by the augmented matrix exponential.  hold: 0 = ZOH,
 * 1 = triangle (non-causal first-order) hold. */
static int fa__c2d_hold(const fa_rat *g, double T, int hold, fa_ztf *out)
{
    fa_poly num, den;
    if (!(T > 0.0) || fa__rat_norm(g, &num, &den) != 0) return -1;
    int n = den.deg;
    if (n == 0) {
        out->b = num;
        out->a = fa_poly_const(1.0);
        return 0;
    }
    double Bv[FA_POLY_MAX], Cv[FA_POLY_MAX], Dft;
    gsl_matrix *Ab = NULL;
    if (fa__rat_ss(&num, &den, &Ab, Bv, Cv, &Dft)) return -1;
    int ext = hold == 0 ? 1 : 2;
    int N = n + ext;
    gsl_matrix *Aug = gsl_matrix_calloc((size_t)N, (size_t)N);
    gsl_matrix *E = gsl_matrix_alloc((size_t)N, (size_t)N);
    gsl_matrix_view Ev;
    if (!Aug || !E) goto fail;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) gsl_matrix_set(Aug, (size_t)i, (size_t)j, gsl_matrix_get(Ab, (size_t)i, (size_t)j) * T);
        gsl_matrix_set(Aug, (size_t)i, (size_t)n, Bv[i] * T);
    }
    if (hold == 1) gsl_matrix_set(Aug, (size_t)n, (size_t)n + 1, T);
    if (fa__expm(Aug, E)) goto fail;
    /* x_{k+1} = Φ x_k + Γa u_k + Γb u_{k+1}; with w = x - Γb u:
     * w_{k+1} = Φ w_k + (Γa + Φ Γb) u_k,  y_k = C w_k + (D + C Γb) u_k */
    double G1[FA_POLY_MAX], Gb[FA_POLY_MAX], v[FA_POLY_MAX], t[FA_POLY_MAX];
    for (int i = 0; i < n; i++) {
        G1[i] = gsl_matrix_get(E, (size_t)i, (size_t)n);
        Gb[i] = hold == 1 ? gsl_matrix_get(E, (size_t)i, (size_t)n + 1) / T : 0.0;
    }
    Ev = gsl_matrix_submatrix(E, 0, 0, (size_t)n, (size_t)n);
    fa__matvec(&Ev.matrix, Gb, t, n);
    for (int i = 0; i < n; i++) v[i] = G1[i] - Gb[i] + t[i];
    double h[FA_POLY_MAX + 1];
    h[0] = Dft;
    for (int i = 0; i < n; i++) h[0] += Cv[i] * Gb[i];
    for (int k = 1; k <= n; k++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += Cv[i] * v[i];
        h[k] = s;
        fa__matvec(&Ev.matrix, v, t, n);
        memcpy(v, t, sizeof(double) * (size_t)n);
    }
    gsl_matrix_free(Aug); gsl_matrix_free(E); gsl_matrix_free(Ab);
    if (fa__mapped_den(&den, T, &out->a) != 0) return -1;
    /* numerator = a(z^-1) * sum h_k z^-k, truncated at order n (exact: the rest is 0) */
    out->b = fa__num_from_impulse(&out->a, h, n);
    return 0;
fail:
    if (Aug) gsl_matrix_free(Aug);
    if (E) gsl_matrix_free(E);
    gsl_matrix_free(Ab);
    return -1;
}

/* Discrete gramian sum_k F^k Q F'^k (F stable) by doubling: P <- P + F P F', F <- F^2. */
static int fa__gramian(const gsl_matrix *F0, gsl_matrix *P)
{
    size_t n = F0->size1;
    gsl_matrix *F = gsl_matrix_alloc(n, n), *W = gsl_matrix_alloc(n, n), *X = gsl_matrix_alloc(n, n);
    int rc = -1;
    if (!F || !W || !X) goto done;
    gsl_matrix_memcpy(F, F0);
    for (int it = 0; it < 80; it++) {
        /* P += F P F' */
        gsl_blas_dgemm(CblasNoTrans, CblasNoTrans, 1.0, F, P, 0.0, W);
        gsl_blas_dgemm(CblasNoTrans, CblasTrans, 1.0, W, F, 0.0, X);
        gsl_matrix_add(P, X);
        gsl_blas_dgemm(CblasNoTrans, CblasNoTrans, 1.0, F, F, 0.0, W);
        gsl_matrix_memcpy(F, W);
        double fm = 0.0;
        for (size_t i = 0; i < n; i++)
            for (size_t j = 0; j < n; j++) fm = fmax(fm, fabs(gsl_matrix_get(F, i, j)));
        if (fm < 1e-30) { rc = 0; break; }
        if (!isfinite(fm)) break;
    }
done:
    if (F) gsl_matrix_free(F);
    if (W) gsl_matrix_free(W);
    if (X) gsl_matrix_free(X);
    return rc;
}

/* L with L L' = P for a symmetric positive semi-definite P: U S^(1/2) from its SVD. */
static int fa__psd_sqrt(const gsl_matrix *P, gsl_matrix *L)
{
    size_t n = P->size1;
    gsl_matrix *U = gsl_matrix_alloc(n, n), *V = gsl_matrix_alloc(n, n);
    gsl_vector *S = gsl_vector_alloc(n), *wk = gsl_vector_alloc(n);
    int rc = -1;
    if (U && V && S && wk) {
        gsl_matrix_memcpy(U, P);
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int st = gsl_linalg_SV_decomp(U, V, S, wk);
        gsl_set_error_handler(old);
        if (st == GSL_SUCCESS) {
            for (size_t i = 0; i < n; i++)
                for (size_t j = 0; j < n; j++) gsl_matrix_set(L, i, j, gsl_matrix_get(U, i, j) * sqrt(gsl_vector_get(S, j)));
            rc = 0;
        }
    }
    if (U) gsl_matrix_free(U);
    if (V) gsl_matrix_free(V);
    if (S) gsl_vector_free(S);
    if (wk) gsl_vector_free(wk);
    return rc;
}

int fa_c2d_balanced(const fa_rat *g, double T, double theta, double *Phi, int ldphi, double *C, double *w)
{
    fa_poly num, den;
    if (!(T > 0.0) || fa__rat_norm(g, &num, &den) != 0) return -1;
    int n = den.deg;
    if (n == 0 || num.deg >= n) return -1;
    double Bv[FA_POLY_MAX], Cv[FA_POLY_MAX], Dft;
    gsl_matrix *Ab = NULL;
    if (fa__rat_ss(&num, &den, &Ab, Bv, Cv, &Dft)) return -1;
    size_t N = (size_t)n;
    gsl_matrix *M = gsl_matrix_alloc(N, N), *F = gsl_matrix_alloc(N, N), *E = gsl_matrix_alloc(N, N);
    gsl_matrix *Pc = gsl_matrix_calloc(N, N), *Po = gsl_matrix_calloc(N, N), *Lc = gsl_matrix_alloc(N, N);
    gsl_matrix *Lo = gsl_matrix_alloc(N, N), *H = gsl_matrix_alloc(N, N), *V = gsl_matrix_alloc(N, N);
    gsl_matrix *Tm = gsl_matrix_alloc(N, N), *Ti = gsl_matrix_alloc(N, N), *X = gsl_matrix_alloc(N, N);
    gsl_vector *S = gsl_vector_alloc(N), *wk = gsl_vector_alloc(N);
    int rc = -1, r = 0;
    if (!M || !F || !E || !Pc || !Po || !Lc || !Lo || !H || !V || !Tm || !Ti || !X || !S || !wk) goto done;
    gsl_matrix_memcpy(M, Ab);
    gsl_matrix_scale(M, T);
    if (fa__expm(M, F)) goto done;
    /* gramians of (F, B, C): the breakpoint injections enter along e^{Aθ}B, close to B */
    for (size_t i = 0; i < N; i++)
        for (size_t j = 0; j < N; j++) {
            gsl_matrix_set(Pc, i, j, Bv[i] * Bv[j]);
            gsl_matrix_set(Po, i, j, Cv[i] * Cv[j]);
        }
    if (fa__gramian(F, Pc)) goto done;
    gsl_matrix_transpose_memcpy(E, F);
    if (fa__gramian(E, Po)) goto done;
    if (fa__psd_sqrt(Pc, Lc) || fa__psd_sqrt(Po, Lo)) goto done;
    /* H = Lo' Lc = U S V'; T = Lc V S^-1/2, T^-1 = S^-1/2 U' Lo' */
    gsl_blas_dgemm(CblasTrans, CblasNoTrans, 1.0, Lo, Lc, 0.0, H);
    {
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int st = gsl_linalg_SV_decomp(H, V, S, wk);
        gsl_set_error_handler(old);
        if (st != GSL_SUCCESS) goto done;
    }
    /* keep the states with Hankel singular values above rounding: the rest is exact
     * cancellation (truncating them changes the response by at most 2 sum of them) */
    double s0 = gsl_vector_get(S, 0);
    for (r = 0; r < n && gsl_vector_get(S, (size_t)r) > 1e-15 * s0; r++) ;
    if (r == 0 || r > ldphi) goto done;
    for (size_t i = 0; i < N; i++)
        for (int j = 0; j < r; j++) {
            double sj = 1.0 / sqrt(gsl_vector_get(S, (size_t)j));
            double t = 0.0, ti = 0.0;
            for (size_t k = 0; k < N; k++) {
                t += gsl_matrix_get(Lc, i, k) * gsl_matrix_get(V, k, (size_t)j);
                ti += gsl_matrix_get(H, k, (size_t)j) * gsl_matrix_get(Lo, i, k);   /* (Lo U)_ij */
            }
            gsl_matrix_set(Tm, i, (size_t)j, t * sj);
            gsl_matrix_set(Ti, (size_t)j, i, ti * sj);
        }
    /* Φb = T^-1 F T, Cb = C T */
    gsl_matrix_set_zero(X);
    for (int i = 0; i < r; i++)
        for (int j = 0; j < r; j++) {
            double acc = 0.0;
            for (size_t k = 0; k < N; k++) {
                double ft = 0.0;
                for (size_t l = 0; l < N; l++) ft += gsl_matrix_get(F, k, l) * gsl_matrix_get(Tm, l, (size_t)j);
                acc += gsl_matrix_get(Ti, (size_t)i, k) * ft;
            }
            if (Phi) Phi[i * ldphi + j] = acc;
        }
    if (C)
        for (int j = 0; j < r; j++) {
            double acc = 0.0;
            for (size_t k = 0; k < N; k++) acc += Cv[k] * gsl_matrix_get(Tm, k, (size_t)j);
            C[j] = acc;
        }
    if (w) {   /* w = T^-1 e^{Aθ} B */
        double v[FA_POLY_MAX];
        if (!(theta >= 0.0)) goto done;
        gsl_matrix_memcpy(M, Ab);
        gsl_matrix_scale(M, theta);
        if (fa__expm(M, E)) goto done;
        fa__matvec(E, Bv, v, n);
        for (int i = 0; i < r; i++) {
            double acc = 0.0;
            for (size_t k = 0; k < N; k++) acc += gsl_matrix_get(Ti, (size_t)i, k) * v[k];
            w[i] = acc;
        }
    }
    rc = r;
done:;
    gsl_matrix *all[] = {Ab, M, F, E, Pc, Po, Lc, Lo, H, V, Tm, Ti, X};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++)
        if (all[i]) gsl_matrix_free(all[i]);
    if (S) gsl_vector_free(S);
    if (wk) gsl_vector_free(wk);
    return rc;
}


int fa_c2d_zoh(const fa_rat *g, double T, fa_ztf *out) { return fa__c2d_hold(g, T, 0, out); }

double complex fa_delta_of_s(double complex s, double T)
{
    /* e^w - 1 without cancellation: expm1(x) cos y - 2 sin^2(y/2) + j e^x sin y */
    double x = creal(s) * T, y = cimag(s) * T, h = sin(0.5 * y);
    return (expm1(x) * cos(y) - 2.0 * h * h + I * exp(x) * sin(y)) / T;
}

double complex fa_s_of_delta(double complex delta, double T) { return clog(1.0 + T * delta) / T; }

int fa_c2d_zoh_delta(const fa_rat *g, double T, int delay, fa_rat *out)
{
    fa_poly num, den;
    if (!(T > 0.0) || delay < 0 || fa__rat_norm(g, &num, &den) != 0) return -1;
    int n = den.deg;
    if (n + delay > FA_POLY_MAX) return -1;
    double complex r[FA_POLY_MAX];
    if (n > 0 && fa_poly_roots(&den, r) != n) return -1;
    for (int i = 0; i < n; i++) r[i] = fa_delta_of_s(r[i], T);
    fa_poly dd = fa_poly_from_roots(r, n);          /* prod (δ - δ_i), monic */
    fa_poly nd = fa_poly_const(n == 0 ? num.c[0] : 0.0);
    if (n > 0) {
        double Bv[FA_POLY_MAX], Cv[FA_POLY_MAX], Dft;
        gsl_matrix *Ab = NULL;
        if (fa__rat_ss(&num, &den, &Ab, Bv, Cv, &Dft)) return -1;
        int N = n + 1, ok = 0;
        gsl_matrix *Aug = gsl_matrix_calloc((size_t)N, (size_t)N), *E = gsl_matrix_alloc((size_t)N, (size_t)N);
        gsl_matrix_complex *Z = gsl_matrix_complex_alloc((size_t)n, (size_t)n);
        gsl_permutation *perm = gsl_permutation_alloc((size_t)n);
        gsl_vector_complex *rhs = gsl_vector_complex_alloc((size_t)n), *x = gsl_vector_complex_alloc((size_t)n);
        if (Aug && E && Z && perm && rhs && x) {
            for (int i = 0; i < n; i++) {
                for (int j = 0; j < n; j++) gsl_matrix_set(Aug, (size_t)i, (size_t)j, gsl_matrix_get(Ab, (size_t)i, (size_t)j) * T);
                gsl_matrix_set(Aug, (size_t)i, (size_t)n, Bv[i] * T);
            }
            ok = fa__expm(Aug, E) == 0;
        }
        /* num(δ) = G0(δ) prod(δ - δ_i), degree < n, from its values on a circle (a DFT):
         * G0(δ) = C (δ I - (Φ - I)/T)^-1 Γ/T + D, Φ = e^{AT}, Γ the ZOH input column */
        /* radius 1/T, the scale of the sampling zeros: each coefficient c_j r^j comes out with
         * an error of eps |num(r)|, small against num(0) when the zeros lie near or beyond r */
        double rad = 1.0 / T;
        double complex coef[FA_POLY_MAX];
        for (int j = 0; j < n; j++) coef[j] = 0.0;
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        for (int k = 0; ok && k < n; k++) {
            double complex dk = rad * cexp(I * (2.0 * M_PI * k / n + 0.3));
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    double complex v = (i == j ? dk : 0.0) - (gsl_matrix_get(E, (size_t)i, (size_t)j) - (i == j ? 1.0 : 0.0)) / T;
                    gsl_matrix_complex_set(Z, (size_t)i, (size_t)j, gsl_complex_rect(creal(v), cimag(v)));
                }
            for (int i = 0; i < n; i++)
                gsl_vector_complex_set(rhs, (size_t)i, gsl_complex_rect(gsl_matrix_get(E, (size_t)i, (size_t)n) / T, 0.0));
            int sg;
            if (gsl_linalg_complex_LU_decomp(Z, perm, &sg) != GSL_SUCCESS ||
                gsl_linalg_complex_LU_solve(Z, perm, rhs, x) != GSL_SUCCESS) { ok = 0; break; }
            double complex G0 = Dft;
            for (int i = 0; i < n; i++) {
                gsl_complex xi = gsl_vector_complex_get(x, (size_t)i);
                G0 += Cv[i] * (GSL_REAL(xi) + I * GSL_IMAG(xi));
            }
            double complex v = (G0 - Dft) * fa_poly_eval_c(&dd, dk);
            for (int j = 0; j < n; j++) coef[j] += v * cexp(-I * (2.0 * M_PI * k * j / n)) / n;
        }
        gsl_set_error_handler(old);
        if (Aug) gsl_matrix_free(Aug);
        if (E) gsl_matrix_free(E);
        if (Z) gsl_matrix_complex_free(Z);
        if (perm) gsl_permutation_free(perm);
        if (rhs) gsl_vector_complex_free(rhs);
        if (x) gsl_vector_complex_free(x);
        gsl_matrix_free(Ab);
        if (!ok) return -1;
        nd.deg = n - 1;
        for (int j = 0; j < n; j++) nd.c[j] = creal(coef[j] / cpow(rad * cexp(I * 0.3), j));
        if (Dft != 0.0) {   /* a direct term adds D prod(δ - δ_i), of degree n */
            fa_poly t = fa_poly_scale(&dd, Dft);
            nd = fa_poly_add(&nd, &t);
        }
    }
    /* z^-delay = (1 + T δ)^-delay */
    for (int k = 0; k < delay; k++) {
        const double f[2] = {1.0, T};
        fa_poly p = fa_poly_from_coeffs(f, 1);
        dd = fa_poly_mul(&dd, &p);
    }
    out->num = nd;
    out->den = dd;
    return 0;
}

int fa_c2d_triangle(const fa_rat *g, double T, fa_ztf *out) { return fa__c2d_hold(g, T, 1, out); }

int fa_c2d_tustin(const fa_rat *g, double T, fa_ztf *out)
{
    fa_poly num, den;
    if (!(T > 0.0) || fa__rat_norm(g, &num, &den) != 0) return -1;
    int n = den.deg;
    const double cm[2] = {1.0, -1.0}, cp[2] = {1.0, 1.0};
    fa_poly om = fa_poly_from_coeffs(cm, 1), op = fa_poly_from_coeffs(cp, 1);
    fa_poly b = fa_poly_const(0.0), a = fa_poly_const(0.0);
    for (int k = 0; k <= n; k++) {
        fa_poly term = fa_poly_const(pow(2.0 / T, k));
        for (int i = 0; i < k; i++) term = fa_poly_mul(&term, &om);
        for (int i = k; i < n; i++) term = fa_poly_mul(&term, &op);
        fa_poly tb = fa_poly_scale(&term, k <= num.deg ? num.c[k] : 0.0);
        fa_poly ta = fa_poly_scale(&term, den.c[k]);
        b = fa_poly_add(&b, &tb);
        a = fa_poly_add(&a, &ta);
    }
    if (a.c[0] == 0.0) return -1;
    out->b = fa_poly_scale(&b, 1.0 / a.c[0]);
    out->a = fa_poly_scale(&a, 1.0 / a.c[0]);
    out->a.c[0] = 1.0;
    return 0;
}

fa_ztf fa_ztf_mul(const fa_ztf *x, const fa_ztf *y)
{
    fa_ztf r;
    r.b = fa_poly_mul(&x->b, &y->b);
    r.a = fa_poly_mul(&x->a, &y->a);
    return r;
}

double complex fa_ztf_eval(const fa_ztf *g, double complex z)
{
    double complex w = 1.0 / z;
    return fa_poly_eval_c(&g->b, w) / fa_poly_eval_c(&g->a, w);
}

double fa_ztf_dc(const fa_ztf *g) { return fa_poly_eval(&g->b, 1.0) / fa_poly_eval(&g->a, 1.0); }

double complex fa_rat_eval(const fa_rat *g, double complex s)
{
    return fa_poly_eval_c(&g->num, s) / fa_poly_eval_c(&g->den, s);
}

int fa_ztf_delay(const fa_ztf *g, double tol)
{
    double m = 0.0;
    for (int i = 0; i <= g->b.deg; i++) m = fmax(m, fabs(g->b.c[i]));
    int d = 0;
    while (d < g->b.deg && fabs(g->b.c[d]) <= tol * m) d++;
    return d;
}

void fa_ztf_filter(const fa_ztf *g, const double *u, double *y, int n)
{
    for (int k = 0; k < n; k++) {
        double s = 0.0;
        for (int j = 0; j <= g->b.deg && j <= k; j++) s += g->b.c[j] * u[k - j];
        for (int j = 1; j <= g->a.deg && j <= k; j++) s -= g->a.c[j] * y[k - j];
        y[k] = s / g->a.c[0];
    }
}

int fa_inner_loop_ztf_iir(double K_over_J, double V_over_J, const fa_ztf *a, const fa_ztf *b, double T,
                          int delay, fa_ztf *M)
{
    if (!(K_over_J > 0.0) || !(V_over_J >= 0.0) || delay < 0 || delay > 4 || a->a.c[0] == 0.0 ||
        b->a.c[0] == 0.0)
        return -1;
    fa_rat motor;
    const double md[3] = {0.0, V_over_J, 1.0};
    motor.num = fa_poly_const(K_over_J);
    motor.den = fa_poly_from_coeffs(md, 2);
    fa_ztf m;
    if (fa_c2d_zoh(&motor, T, &m) != 0) return -1;
    fa_poly dl = fa_poly_const(0.0);
    dl.deg = delay;
    dl.c[delay] = 1.0;
    m.b = fa_poly_mul(&m.b, &dl);
    /* a = an/ad, b = bn/bd:  M = an bd mn / (ad bd md + an bn mn) */
    fa_poly an_mn = fa_poly_mul(&a->b, &m.b);
    fa_poly num = fa_poly_mul(&an_mn, &b->a);
    fa_poly adbd = fa_poly_mul(&a->a, &b->a);
    fa_poly t1 = fa_poly_mul(&adbd, &m.a);
    fa_poly t2 = fa_poly_mul(&an_mn, &b->b);
    fa_poly den = fa_poly_add(&t1, &t2);
    if (den.c[0] == 0.0) return -1;
    double a0 = den.c[0];
    M->b = fa_poly_scale(&num, 1.0 / a0);
    M->a = fa_poly_scale(&den, 1.0 / a0);
    M->a.c[0] = 1.0;
    return 0;
}

int fa_inner_loop_ztf(double K_over_J, double V_over_J, const double *a, int na, const double *b,
                      int nb, double T, int delay, fa_ztf *M)
{
    if (!a || !b || na < 1 || nb < 1 || na > FA_POLY_MAX + 1 || nb > FA_POLY_MAX + 1) return -1;
    fa_ztf za, zb;
    za.b = fa_poly_from_coeffs(a, na - 1);
    za.a = fa_poly_const(1.0);
    zb.b = fa_poly_from_coeffs(b, nb - 1);
    zb.a = fa_poly_const(1.0);
    return fa_inner_loop_ztf_iir(K_over_J, V_over_J, &za, &zb, T, delay, M);
}

/* ---- second-order sections ---------------------------------------------------- */

/* one first-order factor c0 + c1 z^-1, with the z-plane location used for pairing */
typedef struct {
    double c0, c1;
    double complex loc;
} fa__fac1;

/* a section polynomial q0 + q1 z^-1 + q2 z^-2 with its root locations */
typedef struct {
    double q[3];
    double complex loc[2];
    int nloc;
} fa__fac2;

/* Group roots into real-coefficient quadratics: conjugate pairs together, real roots
 * sorted and paired with their neighbours, delays (z^-1 factors, located at 0) last. */
static int fa__group(const double complex *r, int n, int delay, fa__fac2 *out)
{
    fa__fac1 real[FA_POLY_MAX + 8];
    int used[FA_POLY_MAX] = {0};
    int nr = 0, nq = 0;
    if (n > FA_POLY_MAX) return -1;
    for (int i = 0; i < n; i++) {
        if (used[i]) continue;
        double scale = fmax(1.0, cabs(r[i]));
        if (fabs(cimag(r[i])) > 1e-9 * scale) {
            /* find the conjugate */
            int best = -1;
            double bd = INFINITY;
            for (int j = i + 1; j < n; j++) {
                if (used[j]) continue;
                double d = cabs(r[j] - conj(r[i]));
                if (d < bd) { bd = d; best = j; }
            }
            if (best < 0) return -1;
            used[i] = used[best] = 1;
            double re = 0.5 * (creal(r[i]) + creal(r[best]));
            double m2 = creal(r[i] * r[best]);
            out[nq].q[0] = 1.0; out[nq].q[1] = -2.0 * re; out[nq].q[2] = m2;
            out[nq].loc[0] = r[i]; out[nq].loc[1] = r[best]; out[nq].nloc = 2;
            nq++;
        } else {
            used[i] = 1;
            real[nr].c0 = 1.0; real[nr].c1 = -creal(r[i]); real[nr].loc = creal(r[i]);
            nr++;
        }
    }
    /* sort real roots (insertion sort on the location) so neighbours pair */
    for (int i = 1; i < nr; i++) {
        fa__fac1 t = real[i];
        int j = i - 1;
        while (j >= 0 && creal(real[j].loc) > creal(t.loc)) { real[j + 1] = real[j]; j--; }
        real[j + 1] = t;
    }
    for (int i = 0; i < delay; i++) {
        real[nr].c0 = 0.0; real[nr].c1 = 1.0; real[nr].loc = 0.0;
        nr++;
    }
    for (int i = 0; i < nr; i += 2) {
        if (i + 1 < nr) {
            out[nq].q[0] = real[i].c0 * real[i + 1].c0;
            out[nq].q[1] = real[i].c0 * real[i + 1].c1 + real[i].c1 * real[i + 1].c0;
            out[nq].q[2] = real[i].c1 * real[i + 1].c1;
            out[nq].loc[0] = real[i].loc; out[nq].loc[1] = real[i + 1].loc; out[nq].nloc = 2;
        } else {
            out[nq].q[0] = real[i].c0; out[nq].q[1] = real[i].c1; out[nq].q[2] = 0.0;
            out[nq].loc[0] = real[i].loc; out[nq].nloc = 1;
        }
        nq++;
    }
    return nq;
}

static double fa__fac_dist(const fa__fac2 *x, const fa__fac2 *y)
{
    double d = INFINITY;
    for (int i = 0; i < x->nloc; i++)
        for (int j = 0; j < y->nloc; j++) d = fmin(d, cabs(x->loc[i] - y->loc[j]));
    return d;
}

int fa_zpk_to_sos(const double complex *zeros, int nz, const double complex *poles, int np,
                  double gain, int delay, fa_sos_coeffs *out)
{
    fa__fac2 zq[FA_POLY_MAX + 8], pq[FA_POLY_MAX + 8];
    if (nz < 0 || np < 0 || delay < 0 || nz + delay > FA_POLY_MAX || !isfinite(gain)) return -1;
    int nzq = fa__group(zeros, nz, delay, zq);
    int npq = fa__group(poles, np, 0, pq);
    if (nzq < 0 || npq < 0) return -1;
    int ns = nzq > npq ? nzq : npq;
    if (ns > FLEXARM_SOS_MAX) return -2;
    fa_sos_init(out, gain);
    /* poles nearest the unit circle first, each taking its nearest zero pair */
    int order[FA_POLY_MAX + 8], zused[FA_POLY_MAX + 8] = {0};
    for (int i = 0; i < npq; i++) order[i] = i;
    for (int i = 1; i < npq; i++) {
        int t = order[i], j = i - 1;
        double rt = cabs(pq[t].loc[0]);
        while (j >= 0 && cabs(pq[order[j]].loc[0]) < rt) { order[j + 1] = order[j]; j--; }
        order[j + 1] = t;
    }
    int k = 0;
    for (int ii = 0; ii < npq; ii++) {
        const fa__fac2 *p = &pq[order[ii]];
        int best = -1;
        double bd = INFINITY;
        for (int j = 0; j < nzq; j++) {
            if (zused[j]) continue;
            double d = fa__fac_dist(p, &zq[j]);
            if (d < bd) { bd = d; best = j; }
        }
        double b0 = 1.0, b1 = 0.0, b2 = 0.0;
        if (best >= 0) {
            zused[best] = 1;
            b0 = zq[best].q[0]; b1 = zq[best].q[1]; b2 = zq[best].q[2];
        }
        if (fa_sos_set_section(out, k++, b0, b1, b2, p->q[1], p->q[2]) != FA_OK) return -1;
    }
    for (int j = 0; j < nzq; j++) {
        if (zused[j]) continue;
        if (fa_sos_set_section(out, k++, zq[j].q[0], zq[j].q[1], zq[j].q[2], 0.0, 0.0) != FA_OK)
            return -1;
    }
    return 0;
}

/* roots (in z) of c[0] + c[1] z^-1 + ... + c[m] z^-m, c[0] != 0: the roots of the
 * reversed polynomial c[0] z^m + ... + c[m] */
static int fa__zinv_roots(const double *c, int m, double complex *r)
{
    if (m == 0) return 0;
    fa_poly p = fa_poly_const(0.0);
    p.deg = m;
    for (int j = 0; j <= m; j++) p.c[j] = c[m - j];
    return fa_poly_roots(&p, r) == m ? m : -1;
}

int fa_tf_to_sos(const double *b, int nb, const double *a, int na, fa_sos_coeffs *out)
{
    if (!b || !a || nb < 1 || na < 1 || nb > FA_POLY_MAX + 1 || na > FA_POLY_MAX + 1 || a[0] == 0.0)
        return -1;
    for (int i = 0; i < nb; i++) if (!isfinite(b[i])) return -1;
    for (int i = 0; i < na; i++) if (!isfinite(a[i])) return -1;
    while (nb > 1 && b[nb - 1] == 0.0) nb--;
    while (na > 1 && a[na - 1] == 0.0) na--;
    int delay = 0;
    while (delay < nb - 1 && b[delay] == 0.0) delay++;
    if (b[delay] == 0.0) { fa_sos_init(out, 0.0); return 0; }
    double complex zr[FA_POLY_MAX], pr[FA_POLY_MAX];
    int nz = fa__zinv_roots(b + delay, nb - 1 - delay, zr);
    int np = fa__zinv_roots(a, na - 1, pr);
    if (nz < 0 || np < 0) return -1;
    return fa_zpk_to_sos(zr, nz, pr, np, b[delay] / a[0], delay, out);
}

int fa_c2d_ss_zoh(int n, int m, const double *A, const double *B, double T, double *Phi, double *Gamma)
{
    if (n < 1 || m < 0 || !(T > 0.0)) return -1;
    size_t N = (size_t)(n + m);
    gsl_matrix *Aug = gsl_matrix_calloc(N, N), *E = gsl_matrix_alloc(N, N);
    int st = -1;
    if (Aug && E) {
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) gsl_matrix_set(Aug, (size_t)i, (size_t)j, A[i * n + j] * T);
            for (int j = 0; j < m; j++) gsl_matrix_set(Aug, (size_t)i, (size_t)(n + j), B[i * m + j] * T);
        }
        st = fa__expm(Aug, E);
        if (!st)
            for (int i = 0; i < n; i++) {
                for (int j = 0; j < n; j++) Phi[i * n + j] = gsl_matrix_get(E, (size_t)i, (size_t)j);
                for (int j = 0; j < m; j++) Gamma[i * m + j] = gsl_matrix_get(E, (size_t)i, (size_t)(n + j));
            }
    }
    if (Aug) gsl_matrix_free(Aug);
    if (E) gsl_matrix_free(E);
    return st;
}

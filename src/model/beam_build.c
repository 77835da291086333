/* SPDX-License-Identifier: GPL-3.0-or-later */
/* beam_build.c - see beam_build.h */
#include "model/beam_build.h"

#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>

#include "base/errmsg.h"
#include "base/numeric.h"

void fa_cantilever_flexibility(const fa_cantilever *c, double *F)
{
    int n = c->n;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double a = fmin(c->x[i], c->x[j]), b = fmax(c->x[i], c->x[j]);
            F[i * n + j] = a * a * (3.0 * b - a) / (6.0 * c->EI);
        }
}

/* Inverse of the n x n row-major matrix a (LU with partial pivoting, GSL). */
static int fa__invert(int n, const double *a, double *inv)
{
    double lu[FA_MAX_MASSES * FA_MAX_MASSES];
    int sign, st;
    gsl_permutation *p = gsl_permutation_alloc((size_t)n);
    if (!p) return -1;
    memcpy(lu, a, sizeof(double) * (size_t)(n * n));
    gsl_matrix_view L = gsl_matrix_view_array(lu, (size_t)n, (size_t)n);
    gsl_matrix_view V = gsl_matrix_view_array(inv, (size_t)n, (size_t)n);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    st = gsl_linalg_LU_decomp(&L.matrix, p, &sign);
    if (st == GSL_SUCCESS) {
        double scale = 0.0, pmin = HUGE_VAL;
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) scale = fmax(scale, fabs(a[i * n + j]));
            pmin = fmin(pmin, fabs(lu[i * n + i]));
        }
        if (!(pmin > 1e-13 * scale)) st = GSL_ESING;
        else st = gsl_linalg_LU_invert(&L.matrix, p, &V.matrix);
    }
    gsl_set_error_handler(old);
    gsl_permutation_free(p);
    return st == GSL_SUCCESS ? 0 : -1;
}

int fa_beam_lumped_cantilever(const fa_cantilever *c, fa_beam *beam, fa_coupling *cpl, char *err, size_t errlen)
{
    int n = c->n;
    double F[FA_MAX_MASSES * FA_MAX_MASSES], Kw[FA_MAX_MASSES * FA_MAX_MASSES], R[FA_MAX_MASSES];
    if (n < 1 || n > FA_MAX_MASSES) return fa_errf(err, errlen, "lumped cantilever: 1 to %d masses (got %d)", FA_MAX_MASSES, n);
    if (!(c->EI > 0.0) || !isfinite(c->EI)) return fa_errf(err, errlen, "lumped cantilever: EI must be > 0 (got %g)", c->EI);
    if (!(c->length > 0.0) || !isfinite(c->length))
        return fa_errf(err, errlen, "lumped cantilever: length must be > 0 (got %g)", c->length);
    if (!(c->hub_radius >= 0.0) || !isfinite(c->hub_radius))
        return fa_errf(err, errlen, "lumped cantilever: hub_radius must be >= 0 (got %g)", c->hub_radius);
    for (int i = 0; i < n; i++) {
        if (!(c->m[i] > 0.0) || !isfinite(c->m[i]))
            return fa_errf(err, errlen, "lumped cantilever: mass %d must be > 0 kg (got %g)", i + 1, c->m[i]);
        if (!(c->x[i] > (i ? c->x[i - 1] : 0.0)))
            return fa_errf(err, errlen, "lumped cantilever: positions must increase from the clamp, > 0 (position %d = %g m)",
                           i + 1, c->x[i]);
        if (c->x[i] > c->length * (1.0 + 1e-12))
            return fa_errf(err, errlen, "lumped cantilever: position %d (%g m) is beyond the beam's length (%g m)", i + 1,
                           c->x[i], c->length);
        R[i] = c->hub_radius + c->x[i];
    }
    fa_cantilever_flexibility(c, F);
    if (fa__invert(n, F, Kw)) return fa_errf(err, errlen, "lumped cantilever: the flexibility matrix is singular");
    memset(beam->M, 0, sizeof beam->M);
    memset(cpl, 0, sizeof *cpl);
    beam->n = n;
    for (int i = 0; i < n; i++) {
        double bi = 0.0;
        beam->M[i][i] = c->m[i] * R[i] * R[i];
        for (int j = 0; j < n; j++) {
            /* symmetrise: K_w is symmetric up to rounding */
            double s = 0.5 * (Kw[i * n + j] + Kw[j * n + i]) * R[i] * R[j];
            beam->A[i][j] = -s;
            bi += s;
        }
        beam->B[i] = bi;
    }
    for (int j = 0; j < n; j++) {
        double hj = 0.0;
        for (int i = 0; i < n; i++) hj += beam->A[i][j];
        cpl->H[j] = hj;
        cpl->h += beam->B[j];
    }
    return 0;
}

static int fa__cmp_real(const void *pa, const void *pb)
{
    double a = *(const double *)pa, b = *(const double *)pb;
    return a < b ? 1 : a > b ? -1 : 0;   /* descending: the slowest mode (λ nearest 0) first */
}

int fa_beam_from_tf(int n, const fa_poly *num, const fa_poly *den, fa_beam *beam, char *err, size_t errlen)
{
    double scale = 0.0, lam[FA_MAX_MASSES], Rm[FA_MAX_MASSES * FA_MAX_MASSES], Ri[FA_MAX_MASSES * FA_MAX_MASSES];
    fa_poly d = *den, D, dD;
    if (n < 1 || n > FA_MAX_MASSES) return fa_errf(err, errlen, "transfer functions: 1 to %d masses (got %d)", FA_MAX_MASSES, n);
    fa_poly_trim(&d, 0.0);
    if (d.deg != 2 * n)
        return fa_errf(err, errlen, "transfer functions: the denominator of %d mass%s must have degree %d (got %d)", n,
                       n > 1 ? "es" : "", 2 * n, d.deg);
    d = fa_poly_scale(&d, 1.0 / d.c[d.deg]);
    /* the frequency scale rho = |d(0)|^(1/deg): tolerances on c_k scale with rho^(deg-k) */
    scale = pow(fabs(d.c[0]) > 0.0 ? fabs(d.c[0]) : 1.0, 1.0 / d.deg);
    memset(beam, 0, sizeof *beam);
    beam->n = n;
    if (n == 1 && d.c[1] != 0.0) {
        /* g1 = b/(s² + d s + ω²): the tip damping d */
        if (!(d.c[1] > 0.0)) return fa_errf(err, errlen, "transfer functions: negative damping in the denominator (%g s)", d.c[1]);
        beam->tip_damping = d.c[1];
        d.c[1] = 0.0;
    }
    for (int k = 1; k <= d.deg; k += 2)
        if (fabs(d.c[k]) > 1e-9 * pow(scale, d.deg - k))
            return fa_errf(err, errlen, "transfer functions: the denominator has odd powers of s (damping); the beam form "
                           "imports undamped arms with more than one mass: give the undamped g_i and [beam] tip_damping");
    /* D(λ) with s² = λ */
    D = fa_poly_const(0.0);
    D.deg = n;
    for (int k = 0; k <= n; k++) D.c[k] = d.c[2 * k];
    dD = fa_poly_deriv(&D);
    {
        double complex r[FA_POLY_MAX];
        if (fa_poly_roots(&D, r) != n) return fa_errf(err, errlen, "transfer functions: cannot find the denominator's roots");
        for (int k = 0; k < n; k++) {
            if (fabs(cimag(r[k])) > 1e-9 * (cabs(r[k]) + 1e-300) || !(creal(r[k]) < 0.0))
                return fa_errf(err, errlen, "transfer functions: every pole pair must be ±jω with ω > 0 (an oscillatory "
                               "mode); den(√λ) has the root λ = %g%+gj", creal(r[k]), cimag(r[k]));
            lam[k] = creal(r[k]);
        }
    }
    qsort(lam, (size_t)n, sizeof lam[0], fa__cmp_real);
    for (int k = 1; k < n; k++)
        if (fabs(lam[k] - lam[k - 1]) <= 1e-9 * fabs(lam[k]))
            return fa_errf(err, errlen, "transfer functions: repeated mode ω² = %g; not a lumped beam", -lam[k]);
    for (int i = 0; i < n; i++) {
        fa_poly N = fa_poly_const(0.0), nu = num[i];
        double ns = 0.0;
        fa_poly_trim(&nu, 0.0);
        for (int k = 0; k <= nu.deg; k++) ns = fmax(ns, fabs(nu.c[k]) * pow(scale, k));
        if (nu.deg > 2 * n - 2)
            return fa_errf(err, errlen, "transfer functions: g_%d's numerator has degree %d; a beam's g_i has relative degree "
                           ">= 2 (at most %d)", i + 1, nu.deg, 2 * n - 2);
        for (int k = 1; k <= nu.deg; k += 2)
            if (fabs(nu.c[k]) * pow(scale, k) > 1e-9 * ns)
                return fa_errf(err, errlen, "transfer functions: g_%d's numerator has odd powers of s; an undamped beam's "
                               "numerators are polynomials in s²", i + 1);
        N.deg = nu.deg / 2;
        for (int k = 0; k <= N.deg; k++) N.c[k] = nu.c[2 * k] / den->c[den->deg];
        for (int k = 0; k < n; k++) Rm[i * n + k] = fa_poly_eval(&N, lam[k]) / fa_poly_eval(&dD, lam[k]);
    }
    if (fa__invert(n, Rm, Ri))
        return fa_errf(err, errlen, "transfer functions: the residues of the modes are linearly dependent (a mode no "
                       "mass sees, or masses that move together); not a lumped beam");
    for (int i = 0; i < n; i++) {
        double b = 0.0;
        beam->M[i][i] = 1.0;
        for (int j = 0; j < n; j++) {
            double a = 0.0;
            for (int k = 0; k < n; k++) a += Rm[i * n + k] * lam[k] * Ri[k * n + j];
            beam->A[i][j] = a;
            b += Rm[i * n + j];
        }
        beam->B[i] = b;
    }
    return 0;
}

/* monic characteristic polynomial det(sI - A), from the eigenvalues (GSL) */
/* also the rounding scale of each coefficient: the polynomial with roots -|ev| */
static int fa__charpoly(int ns, const double *A, fa_poly *p, fa_poly *mag)
{
    double complex am[2 * FA_MAX_MASSES];
    double buf[4 * FA_MAX_MASSES * FA_MAX_MASSES];
    double complex ev[2 * FA_MAX_MASSES];
    gsl_matrix_view M = gsl_matrix_view_array(buf, (size_t)ns, (size_t)ns);
    gsl_vector_complex *e = gsl_vector_complex_alloc((size_t)ns);
    gsl_eigen_nonsymm_workspace *w = gsl_eigen_nonsymm_alloc((size_t)ns);
    int st = -1;
    memcpy(buf, A, sizeof(double) * (size_t)(ns * ns));
    if (e && w) {
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        st = fa_gsl_eigen_nonsymm(&M.matrix, e, w);
        gsl_set_error_handler(old);
    }
    if (st == GSL_SUCCESS) {
        for (int i = 0; i < ns; i++) {
            gsl_complex z = gsl_vector_complex_get(e, (size_t)i);
            ev[i] = GSL_REAL(z) + I * GSL_IMAG(z);
            am[i] = -cabs(ev[i]);
        }
        *p = fa_poly_from_roots(ev, ns);
        *mag = fa_poly_from_roots(am, ns);
    }
    if (w) gsl_eigen_nonsymm_free(w);
    if (e) gsl_vector_complex_free(e);
    return st == GSL_SUCCESS ? 0 : -1;
}

int fa_ss_to_tf(int ns, int n, const double *A, const double *B, const double *C, fa_poly *num, fa_poly *den,
                char *err, size_t errlen)
{
    double Ab[4 * FA_MAX_MASSES * FA_MAX_MASSES];
    if (ns < 1 || ns > 2 * FA_MAX_MASSES || n < 1 || n > FA_MAX_MASSES)
        return fa_errf(err, errlen, "state space: %d states and %d outputs are not supported", ns, n);
    fa_poly dmag, qmag;
    if (fa__charpoly(ns, A, den, &dmag)) return fa_errf(err, errlen, "state space: eigenvalues of A failed");
    for (int k = 0; k <= den->deg; k++)
        if (fabs(den->c[k]) <= 1e-12 * dmag.c[k]) den->c[k] = 0.0;
    for (int i = 0; i < n; i++) {
        fa_poly q;
        for (int r = 0; r < ns; r++)
            for (int c = 0; c < ns; c++) Ab[r * ns + c] = A[r * ns + c] - B[r] * C[i * ns + c];
        if (fa__charpoly(ns, Ab, &q, &qmag)) return fa_errf(err, errlen, "state space: eigenvalues of A - B C_%d failed", i + 1);
        /* C_i adj(sI - A) B = det(sI - A + B C_i) - det(sI - A) */
        num[i] = fa_poly_sub(&q, den);
        /* the difference cancels terms: drop what is rounding of the products of eigenvalues */
        for (int k = 0; k <= num[i].deg; k++)
            if (fabs(num[i].c[k]) <= 1e-10 * fmax(dmag.c[k], qmag.c[k])) num[i].c[k] = 0.0;
        fa_poly_trim(&num[i], 0.0);
    }
    return 0;
}

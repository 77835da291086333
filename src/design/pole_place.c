/* SPDX-License-Identifier: GPL-3.0-or-later */
/* pole_place.c - see pole_place.h */
#include "base/errmsg.h"
#include "design/pole_place.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


static fa_pp_form fa__form(int nn, int integrator, int k)
{
    fa_pp_form f;
    const double s1[2] = {0.0, 1.0};
    f.num_deg = nn;
    f.den_fixed = integrator ? fa_poly_from_coeffs(s1, 1) : fa_poly_const(1.0);
    f.den_free_deg = k;
    return f;
}

fa_pp_form fa_pp_form_pd(void) { return fa__form(1, 0, 0); }
fa_pp_form fa_pp_form_pd_filtered(void) { return fa__form(1, 0, 1); }
fa_pp_form fa_pp_form_pid(void) { return fa__form(2, 1, 0); }
fa_pp_form fa_pp_form_pid_filtered(void) { return fa__form(2, 1, 1); }

static int fa__cmp_poles(const void *pa, const void *pb)
{
    double complex a = *(const double complex *)pa, b = *(const double complex *)pb;
    if (creal(a) != creal(b)) return creal(a) > creal(b) ? -1 : 1;
    if (cimag(a) != cimag(b)) return cimag(a) < cimag(b) ? -1 : 1;
    return 0;
}

static int fa__poly_ok(const fa_poly *p)
{
    if (p->deg < 0 || p->deg > FA_POLY_MAX) return 0;
    for (int i = 0; i <= p->deg; i++)
        if (!isfinite(p->c[i])) return 0;
    return 1;
}

static int fa__is_zero_poly(const fa_poly *p)
{
    for (int i = 0; i <= p->deg; i++)
        if (p->c[i] != 0.0) return 0;
    return 1;
}

/* c = den_g Rd + num_g Rn, its roots, and the stability verdict (0 stable, 1 not); T > 0: the
 * polynomials are in δ = (z - 1)/T and stability is |1 + T δ| < 1 */
static int fa__closed_loop(const fa_rat *g, const fa_rat *R, double T, fa_pp_result *out, char *err, size_t errlen)
{
    fa_poly a = fa_poly_mul(&g->den, &R->den), b = fa_poly_mul(&g->num, &R->num);
    out->R = *R;
    out->charpoly = fa_poly_add(&a, &b);
    fa_poly_trim(&out->charpoly, 1e-13);
    out->n_poles = 0;
    if (fa__is_zero_poly(&out->charpoly))
        return fa_errf(err, errlen, "pole placement: characteristic polynomial is zero");
    int n = fa_poly_roots(&out->charpoly, out->poles);
    if (n < 0) return fa_errf(err, errlen, "pole placement: root finding failed");
    out->n_poles = n;
    qsort(out->poles, (size_t)n, sizeof out->poles[0], fa__cmp_poles);
    if (T > 0.0) {
        for (int i = 0; i < n; i++)
            if (!(cabs(1.0 + T * out->poles[i]) < 1.0)) {
                fa_errf(err, errlen, "pole placement: closed loop unstable (|z| = %.6f)", cabs(1.0 + T * out->poles[i]));
                return 1;
            }
        return 0;
    }
    if (n > 0 && !(creal(out->poles[0]) < 0.0)) {
        fa_errf(err, errlen, "pole placement: closed loop unstable (pole %.6g%+.6gj)", creal(out->poles[0]),
                    cimag(out->poles[0]));
        return 1;
    }
    return 0;
}

int fa_pp_analyse(const fa_rat *g, const fa_rat *R, fa_pp_result *out, char *err, size_t errlen)
{
    if (!g || !R || !out || !fa__poly_ok(&g->num) || !fa__poly_ok(&g->den) || !fa__poly_ok(&R->num) ||
        !fa__poly_ok(&R->den) || fa__is_zero_poly(&g->den) || fa__is_zero_poly(&R->den))
        return fa_errf(err, errlen, "pole placement: bad plant or controller polynomials");
    return fa__closed_loop(g, R, 0.0, out, err, errlen);
}

/* the requested poles must be real or come in conjugate pairs (D(s) has real coefficients) */
static int fa__paired(const double complex *p, int n)
{
    for (int i = 0; i < n; i++) {
        double tol = 1e-9 * (1.0 + cabs(p[i]));
        if (!isfinite(creal(p[i])) || !isfinite(cimag(p[i]))) return 0;
        if (fabs(cimag(p[i])) <= tol) continue;
        int found = 0;
        for (int j = 0; j < n && !found; j++)
            if (j != i && cabs(p[j] - conj(p[i])) <= tol) found = 1;
        if (!found) return 0;
    }
    return 1;
}

static int fa__pp_design(const fa_rat *g, const fa_pp_form *form, const double complex *poles, int n_poles,
                         double T, fa_pp_result *out, char *err, size_t errlen)
{
    if (!g || !form || !out || !fa__poly_ok(&g->num) || !fa__poly_ok(&g->den) || !fa__poly_ok(&form->den_fixed) ||
        fa__is_zero_poly(&g->den) || fa__is_zero_poly(&g->num) || fa__is_zero_poly(&form->den_fixed))
        return fa_errf(err, errlen, "pole placement: bad plant or controller form");
    int nn = form->num_deg, k = form->den_free_deg;
    if (nn < 0 || k < 0) return fa_errf(err, errlen, "pole placement: negative controller degree");
    if (n_poles != nn + 1 + k)
        return fa_errf(err, errlen, "pole placement: this form designs %d parameters, so it takes %d poles (got %d)",
                           nn + 1 + k, nn + 1 + k, n_poles);
    if (!poles || !fa__paired(poles, n_poles))
        return fa_errf(err, errlen, "pole placement: poles must be finite, real or in conjugate pairs");
    fa_poly e = fa_poly_mul(&g->den, &form->den_fixed);
    int N = e.deg + k > g->num.deg + nn ? e.deg + k : g->num.deg + nn;
    if (N > FA_POLY_MAX) return fa_errf(err, errlen, "pole placement: closed loop of degree %d too large", N);
    if (N < n_poles)
        return fa_errf(err, errlen, "pole placement: closed loop has degree %d < %d requested poles", N, n_poles);
    int dq = N - n_poles, nu = N + 1;
    fa_poly D = fa_poly_from_roots(poles, n_poles);

    /* columns: r_0..r_nn (num_g s^j), d_1..d_k (e s^i), q_0..q_dq (-D s^l); rows: powers s^0..s^N */
    gsl_matrix *M = gsl_matrix_calloc((size_t)nu, (size_t)nu), *V = gsl_matrix_alloc((size_t)nu, (size_t)nu);
    gsl_vector *S = gsl_vector_alloc((size_t)nu), *w = gsl_vector_alloc((size_t)nu);
    gsl_vector *rhs = gsl_vector_alloc((size_t)nu), *x = gsl_vector_alloc((size_t)nu);
    double colscale[FA_POLY_MAX + 1];
    int rc = -1;
    if (!M || !V || !S || !w || !rhs || !x) { fa_errf(err, errlen, "pole placement: out of memory"); goto out; }
    int col = 0;
    for (int j = 0; j <= nn; j++, col++)
        for (int i = 0; i <= g->num.deg; i++) gsl_matrix_set(M, (size_t)(i + j), (size_t)col, g->num.c[i]);
    /* the free denominator: 1 + d1 s + .. + dk s^k in s; monic d0 + .. + d_{k-1} δ^{k-1} + δ^k in
     * δ, where the loop's natural controller may have a pole at δ = 0 (z = 1), which the
     * constant normalisation cannot represent */
    int monic = T > 0.0, j0 = monic ? 0 : 1, j1 = monic ? k - 1 : k;
    for (int j = j0; j <= j1; j++, col++)
        for (int i = 0; i <= e.deg; i++) gsl_matrix_set(M, (size_t)(i + j), (size_t)col, e.c[i]);
    for (int j = 0; j <= dq; j++, col++)
        for (int i = 0; i <= D.deg; i++) gsl_matrix_set(M, (size_t)(i + j), (size_t)col, -D.c[i]);
    for (int i = 0; i < nu; i++) {
        int ie = monic ? i - k : i;   /* the fixed term: e (constant 1) or e δ^k (monic) */
        gsl_vector_set(rhs, (size_t)i, ie >= 0 && ie <= e.deg ? -e.c[ie] : 0.0);
    }
    /* δ form: the rows (powers of δ) span many more decades with a full-order controller (a
     * δ^12 row against a δ^0 one): equilibrate them too (the solution does not change) */
    if (T > 0.0)
        for (int i = 0; i < nu; i++) {
            gsl_vector_view ri = gsl_matrix_row(M, (size_t)i);
            double nrm = gsl_blas_dnrm2(&ri.vector);
            if (nrm > 0.0) {
                gsl_vector_scale(&ri.vector, 1.0 / nrm);
                gsl_vector_set(rhs, (size_t)i, gsl_vector_get(rhs, (size_t)i) / nrm);
            }
        }
    /* equilibrate columns: plant coefficients span many decades (57903 vs 1 for the two-mass arm) */
    for (int j = 0; j < nu; j++) {
        gsl_vector_view cj = gsl_matrix_column(M, (size_t)j);
        double nrm = gsl_blas_dnrm2(&cj.vector);
        colscale[j] = nrm > 0.0 ? 1.0 / nrm : 1.0;
        gsl_vector_scale(&cj.vector, colscale[j]);
    }
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = gsl_linalg_SV_decomp(M, V, S, w);
    double smax = gsl_vector_get(S, 0), smin = gsl_vector_get(S, (size_t)nu - 1);
    if (st == GSL_SUCCESS && smin > 1e-12 * smax) st = gsl_linalg_SV_solve(M, V, S, rhs, x);
    gsl_set_error_handler(old);
    if (st != GSL_SUCCESS || !(smin > 1e-12 * smax)) {
        fa_errf(err, errlen,
                    "pole placement: singular equations (condition %.3g): the form cannot place these poles on "
                    "this plant (common factor, or too few parameters)",
                    smin > 0.0 ? smax / smin : INFINITY);
        goto out;
    }
    fa_rat R;
    R.num = fa_poly_const(0.0);
    R.num.deg = nn;
    for (int j = 0; j <= nn; j++) R.num.c[j] = gsl_vector_get(x, (size_t)j) * colscale[j];
    fa_poly df = fa_poly_const(1.0);
    df.deg = k;
    if (monic) {
        for (int j = 0; j < k; j++) df.c[j] = gsl_vector_get(x, (size_t)(nn + 1 + j)) * colscale[nn + 1 + j];
        df.c[k] = 1.0;
    } else
        for (int j = 1; j <= k; j++) df.c[j] = gsl_vector_get(x, (size_t)(nn + j)) * colscale[nn + j];
    fa_poly_trim(&R.num, 0.0);
    fa_poly_trim(&df, 0.0);
    R.den = fa_poly_mul(&form->den_fixed, &df);
    st = fa__closed_loop(g, &R, T, out, err, errlen);
    rc = st == 0 ? 0 : -1;
out:
    if (x) gsl_vector_free(x);
    if (rhs) gsl_vector_free(rhs);
    if (w) gsl_vector_free(w);
    if (S) gsl_vector_free(S);
    if (V) gsl_matrix_free(V);
    if (M) gsl_matrix_free(M);
    return rc;
}

int fa_pp_design(const fa_rat *g, const fa_pp_form *form, const double complex *poles, int n_poles,
                 fa_pp_result *out, char *err, size_t errlen)
{
    return fa__pp_design(g, form, poles, n_poles, 0.0, out, err, errlen);
}

int fa_pp_design_delta(const fa_rat *g, const fa_pp_form *form, const double complex *poles, int n_poles, double T,
                       fa_pp_result *out, char *err, size_t errlen)
{
    if (!(T > 0.0) || !isfinite(T)) return fa_errf(err, errlen, "pole placement: the period must be > 0");
    if (!g || !form || !out || !poles || n_poles < 1 || n_poles > FA_POLY_MAX)
        return fa_errf(err, errlen, "pole placement: bad plant or controller form");
    /* design in x = δ/ρ, ρ the geometric mean of the requested poles' moduli: the coefficients
     * of a full-order loop then stay within a few decades instead of twenty */
    double lr = 0.0;
    int nr = 0;
    for (int i = 0; i < n_poles; i++)
        if (cabs(poles[i]) > 0.0 && isfinite(cabs(poles[i]))) { lr += log(cabs(poles[i])); nr++; }
    double rho = nr ? exp(lr / nr) : 1.0;
    fa_rat gx = {fa_poly_scale_arg(&g->num, rho), fa_poly_scale_arg(&g->den, rho)};
    fa_pp_form fx = *form;
    fx.den_fixed = fa_poly_scale_arg(&form->den_fixed, rho);
    double complex px[FA_POLY_MAX];
    for (int i = 0; i < n_poles; i++) px[i] = poles[i] / rho;
    int rc = fa__pp_design(&gx, &fx, px, n_poles, T * rho, out, err, errlen);
    /* back to δ: R(δ) = Rx(δ/ρ) */
    out->R.num = fa_poly_scale_arg(&out->R.num, 1.0 / rho);
    out->R.den = fa_poly_scale_arg(&out->R.den, 1.0 / rho);
    out->charpoly = fa_poly_scale_arg(&out->charpoly, 1.0 / rho);
    for (int i = 0; i < out->n_poles; i++) out->poles[i] *= rho;
    return rc;
}

/* prod (1 - s/z_i) over the given zeros (all nonzero, conjugates included) */
static fa_poly fa__unit_dc_product(const double complex *z, int n)
{
    fa_poly p = fa_poly_from_roots(z, n);
    return fa_poly_scale(&p, 1.0 / p.c[0]);
}

int fa_scheme2_reduce(const fa_rat *g, fa_scheme2_plant *out, char *err, size_t errlen)
{
    if (!g || !out || !fa__poly_ok(&g->num) || !fa__poly_ok(&g->den) || fa__is_zero_poly(&g->den))
        return fa_errf(err, errlen, "scheme 2: bad plant polynomials");
    double n0 = g->num.c[0], d0 = g->den.c[0];
    if (!(fabs(n0 - d0) <= 1e-6 * fabs(d0)) || d0 == 0.0)
        return fa_errf(err, errlen, "scheme 2: needs g(0) = 1 (got num(0) = %.9g, den(0) = %.9g)", n0, d0);
    fa_poly p = fa_poly_sub(&g->den, &g->num);
    p.c[0] = 0.0;   /* g(0) = 1: the positive feedback always puts a pole at the origin */
    fa_poly_trim(&p, 1e-13);
    if (p.deg < 2) return fa_errf(err, errlen, "scheme 2: den - num must have degree >= 2 (got %d)", p.deg);
    double complex rp[FA_POLY_MAX];
    int np = fa_poly_roots(&p, rp);
    if (np != p.deg) return fa_errf(err, errlen, "scheme 2: root finding failed on den - num");
    /* the two roots nearest the origin stay in the loop; the rest are cancelled */
    int i0 = 0, i1 = -1;
    for (int i = 1; i < np; i++)
        if (cabs(rp[i]) < cabs(rp[i0])) i0 = i;
    for (int i = 0; i < np; i++)
        if (i != i0 && (i1 < 0 || cabs(rp[i]) < cabs(rp[i1]))) i1 = i;
    double complex kept[2] = {rp[i0], rp[i1]};
    if (fabs(cimag(kept[0]) + cimag(kept[1])) > 1e-9 * (1.0 + cabs(kept[0]) + cabs(kept[1])))
        return fa_errf(err, errlen, "scheme 2: the two poles nearest the origin are not a real pair");
    if (fabs(cimag(rp[i0])) > 0.0) {   /* a conjugate pair */
        kept[0] = rp[i0];
        kept[1] = conj(rp[i0]);
    } else {
        kept[0] = creal(rp[i0]);
        kept[1] = creal(rp[i1]);
    }
    fa_poly P0 = fa_poly_from_roots(kept, 2), r, rem;
    fa_poly_divmod(&p, &P0, &r, &rem);
    out->n_fixed = 0;
    for (int i = 0; i < np; i++)
        if (i != i0 && i != i1) out->fixed[out->n_fixed++] = rp[i];
    qsort(out->fixed, (size_t)out->n_fixed, sizeof out->fixed[0], fa__cmp_poles);

    double complex zr[FA_POLY_MAX], zmp[FA_POLY_MAX], znmp[FA_POLY_MAX];
    fa_poly num = g->num;
    fa_poly_trim(&num, 1e-13);
    int nz = num.deg > 0 ? fa_poly_roots(&num, zr) : 0, nmp = 0, nnmp = 0;
    if (nz < 0) return fa_errf(err, errlen, "scheme 2: root finding failed on the plant zeros");
    for (int i = 0; i < nz; i++) {
        if (creal(zr[i]) < 0.0) zmp[nmp++] = zr[i];
        else znmp[nnmp++] = zr[i];
    }
    fa_poly Nmp = fa__unit_dc_product(zmp, nmp), Nnmp = fa__unit_dc_product(znmp, nnmp);
    out->reduced.num = Nnmp;
    out->reduced.den = P0;
    out->comp.num = r;
    out->comp.den = fa_poly_scale(&Nmp, n0);
    return 0;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* inner_ff.c - see inner_ff.h. */
#include "design/inner_ff.h"

#include "base/errmsg.h"
#include "base/numeric.h"

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_multimin.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define FA__POLE_MAX 0.99   /* |pole of f| bound */

double fa_ztf_deriv_at_1(const fa_ztf *g, int k)
{
    double b = 0.0, a = 0.0, db = 0.0, da = 0.0;
    for (int j = 0; j <= g->b.deg; j++) { b += g->b.c[j]; db += j * g->b.c[j]; }
    for (int j = 0; j <= g->a.deg; j++) { a += g->a.c[j]; da += j * g->a.c[j]; }
    if (k == 0) return b / a;
    return (db * a - b * da) / (a * a);
}

double fa_inner_ff_ise(const fa_ztf *U, const double *p, int n, double T)
{
    double *u = n > 0 ? calloc(2 * (size_t)n, sizeof *u) : NULL, s = 0.0;
    if (!u) return NAN;
    double *y = u + n;
    for (int k = 0; k < n; k++) u[k] = p[k] - p[0];
    fa_ztf_filter(U, u, y, n);
    for (int k = 0; k < n; k++) s += (u[k] - y[k]) * (u[k] - y[k]);
    free(u);
    return T * s;
}

/* Characteristic polynomial det(zI - A) (monic, ascending in z) from GSL eigenvalues. */
static int fa__charpoly(const double *A, int n, fa_poly *p)
{
    gsl_matrix *W = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_vector_complex *ev = gsl_vector_complex_alloc((size_t)n);
    gsl_eigen_nonsymm_workspace *ws = gsl_eigen_nonsymm_alloc((size_t)n);
    int rc = -1;
    if (W && ev && ws) {
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) gsl_matrix_set(W, (size_t)i, (size_t)j, A[i * n + j]);
        gsl_eigen_nonsymm_params(0, 1, ws);
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int st = fa_gsl_eigen_nonsymm(W, ev, ws);
        gsl_set_error_handler(old);
        if (st == GSL_SUCCESS) {
            double complex r[FA_POLY_MAX];
            for (int i = 0; i < n; i++) {
                gsl_complex z = gsl_vector_complex_get(ev, (size_t)i);
                r[i] = GSL_REAL(z) + I * GSL_IMAG(z);
            }
            *p = fa_poly_from_roots(r, n);
            rc = 0;
        }
    }
    if (W) gsl_matrix_free(W);
    if (ev) gsl_vector_complex_free(ev);
    if (ws) gsl_eigen_nonsymm_free(ws);
    return rc;
}

int fa_ztf_lift_hold(const fa_ztf *M, int r, fa_ztf *out)
{
    if (r < 1 || M->a.c[0] == 0.0) return -1;
    if (r == 1) { *out = *M; return 0; }
    int n = M->a.deg > M->b.deg ? M->a.deg : M->b.deg;
    if (n < 1 || n > FA_POLY_MAX) return -1;
    double a[FA_POLY_MAX + 1] = {0}, b[FA_POLY_MAX + 1] = {0};
    for (int j = 0; j <= M->a.deg; j++) a[j] = M->a.c[j] / M->a.c[0];
    for (int j = 0; j <= M->b.deg; j++) b[j] = M->b.c[j] / M->a.c[0];
    /* controllable canonical form of (b0 + b1 w + ..)/(1 + a1 w + ..), w = z^-1 */
    double *A = calloc((size_t)(4 * n * n + 4 * n), sizeof *A);
    if (!A) return -1;
    double *Ar = A + n * n, *T = Ar + n * n, *Ab = T + n * n, *B = Ab + n * n, *Br = B + n, *C = Br + n, *v = C + n;
    for (int j = 0; j < n; j++) A[j] = -a[j + 1];
    for (int i = 1; i < n; i++) A[i * n + i - 1] = 1.0;
    B[0] = 1.0;
    for (int j = 0; j < n; j++) C[j] = b[j + 1] - b[0] * a[j + 1];
    double Dd = b[0];
    /* Ar = A^r, Br = sum_{i<r} A^i B */
    for (int i = 0; i < n; i++) { Ar[i * n + i] = 1.0; Br[i] = 0.0; }
    for (int k = 0; k < r; k++) {
        for (int i = 0; i < n; i++) {   /* Br += Ar B (Ar = A^k) */
            double s = 0.0;
            for (int j = 0; j < n; j++) s += Ar[i * n + j] * B[j];
            Br[i] += s;
        }
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double s = 0.0;
                for (int l = 0; l < n; l++) s += A[i * n + l] * Ar[l * n + j];
                T[i * n + j] = s;
            }
        memcpy(Ar, T, (size_t)(n * n) * sizeof *Ar);
    }
    (void)v;
    (void)Ab;
    int rc = fa_ss_to_ztf(n, Ar, Br, C, Dd, out);
    free(A);
    return rc;
}

int fa_ss_to_ztf(int n, const double *Ar, const double *Br, const double *C, double Dd, fa_ztf *out)
{
    if (n < 1 || n > FA_POLY_MAX) return -1;
    double *Ab = malloc((size_t)(n * n) * sizeof *Ab);
    if (!Ab) return -1;
    /* G = C (zI - Ar)^-1 Br + D = [det(zI - Ar + Br C) - det(zI - Ar)] / det(zI - Ar) + D */
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) Ab[i * n + j] = Ar[i * n + j] - Br[i] * C[j];
    fa_poly p0, p1;
    int rc = fa__charpoly(Ar, n, &p0) == 0 && fa__charpoly(Ab, n, &p1) == 0 ? 0 : -1;
    free(Ab);
    if (rc) return -1;
    fa_poly num = fa_poly_sub(&p1, &p0);
    fa_poly dp = fa_poly_scale(&p0, Dd);
    num = fa_poly_add(&num, &dp);
    /* z^-n: ascending in z -> ascending in z^-1 */
    out->a = fa_poly_const(0.0);
    out->b = fa_poly_const(0.0);
    out->a.deg = out->b.deg = n;
    double big = 0.0;
    for (int j = 0; j <= n; j++) {
        out->a.c[j] = p0.c[n - j];
        out->b.c[j] = j <= n && n - j <= num.deg ? num.c[n - j] : 0.0;
        big = fmax(big, fabs(out->b.c[j]));
    }
    for (int j = 0; j <= n; j++)   /* rounding residue of the eigen-solver */
        if (fabs(out->b.c[j]) <= 1e-11 * big) out->b.c[j] = 0.0;
    fa_poly_trim(&out->b, 0.0);
    return 0;
}

/* ---- the constrained ISE design of f ---- */

typedef struct {
    const fa_ztf *rho_factor;
    double dPi;                /* dΠ/dw at 1 */
    const double *p;
    int n, m;
    double T;
    const fa_inner_ff_problem *pr;
    const fa_inner_ff *o;      /* M at the outer period, ρ, σ, β0 for C */
    double ise_ref;            /* the penalty's scale */
    double i_max;              /* the current bound [A]; 0: none */
    double excess_ref, excess_scale;   /* the uncompensated saturation excess [A^2 s], its scale */
    /* linearity (fa__linear_setup): u = C x(k + D) = f(z) w with w = P x(k + D), P = C / f the
     * part of C that does not depend on f.  lin: e0 = e(0), q = e(0) − e(w) from loop_err, so
     * e(u) = e0 − f q; cur_lin: g = the linear inner loop's current for θmr = w held (inner
     * rate), whose phase j at the outer samples, filtered by f, is the current for u */
    int lin, cur_lin;
    double *e0, *q, *g, *buf, *buf2;   /* n, n, n r, n, n */
    double *i0;                        /* pr->loop_cur: the loop's current for u = 0 (n r) */
    double *mem;                       /* their allocation (NULL: none) */
} fa__fctx;

/* peak |i| and, with i_max > 0, the saturation excess sum max(0, |i| - i_max)^2 T_inner */
static double fa__current(const fa_inner_ff_problem *pr, const fa_ztf *comp, int D, double i_max, double *excess);

double fa_inner_ff_peak_current(const fa_inner_ff_problem *pr, const fa_ztf *comp, int D)
{
    return fa__current(pr, comp, D, 0.0, NULL);
}

static double fa__current(const fa_inner_ff_problem *pr, const fa_ztf *comp, int D, double i_max, double *excess)
{
    if (excess) *excess = 0.0;
    int r = pr->ratio, n = pr->n, ni = n * r;
    if (!pr->x || (!pr->loop_cur && (!pr->a || !pr->b)) || n < 1) return 0.0;
    double *w = calloc(4 * (size_t)ni + (size_t)n, sizeof *w);
    if (!w) return NAN;
    double *xo = w + 4 * (size_t)ni, *mr = w, *thm = w + ni, *e = w + 2 * ni, *cur = w + 3 * ni;
    for (int k = 0; k < n; k++) xo[k] = pr->x[k + D < n ? k + D : n - 1] - pr->x[0];
    if (comp) {
        double *y = calloc((size_t)n, sizeof *y);
        if (!y) { free(w); return NAN; }
        fa_ztf_filter(comp, xo, y, n);
        memcpy(xo, y, (size_t)n * sizeof *y);
        free(y);
    }
    if (pr->loop_cur)
        pr->loop_cur(pr->loop_ctx, xo, cur, n);
    else {
        for (int j = 0; j < ni; j++) mr[j] = xo[j / r];
        fa_ztf_filter(pr->M, mr, thm, ni);
        fa_ztf_filter(pr->b, thm, e, ni);
        for (int j = 0; j < ni; j++) e[j] = mr[j] - e[j];
        fa_ztf_filter(pr->a, e, cur, ni);
    }
    double peak = 0.0, ex = 0.0;
    for (int j = 0; j < ni; j++) {
        peak = fmax(peak, fabs(cur[j]));
        if (i_max > 0.0 && fabs(cur[j]) > i_max) ex += (fabs(cur[j]) - i_max) * (fabs(cur[j]) - i_max) * pr->T_inner;
    }
    if (excess) *excess = ex;
    free(w);
    return peak;
}

static void fa__comp_ztf(const fa_inner_ff *o, const fa_ztf *f, fa_ztf *comp);

/* the ISE through the caller's loop model for u = C x(k + D) */
static double fa__loop_cost(const fa__fctx *x, const fa_ztf *f)
{
    const fa_inner_ff_problem *pr = x->pr;
    int n = pr->n, D = x->o->D;
    fa_ztf comp;
    fa__comp_ztf(x->o, f, &comp);
    double *w = malloc(2 * (size_t)n * sizeof *w);
    if (!w) return INFINITY;
    for (int k = 0; k < n; k++) w[k] = pr->x[k + D < n ? k + D : n - 1] - pr->x[0];
    fa_ztf_filter(&comp, w, w + n, n);
    double v = pr->loop_ise(pr->loop_ctx, w + n, n);
    free(w);
    return v;
}

/* f from the denominator coefficients d[0..m-1] (f_d = 1 + d1 w + ...): b0, b1 by eq. 54 */
static void fa__f_from(const fa__fctx *x, const double *dcoef, fa_ztf *f)
{
    double fd1 = 1.0, dfd1 = 0.0;
    f->a = fa_poly_const(1.0);
    f->a.deg = x->m;
    for (int j = 1; j <= x->m; j++) {
        f->a.c[j] = dcoef[j - 1];
        fd1 += dcoef[j - 1];
        dfd1 += j * dcoef[j - 1];
    }
    double b1 = dfd1 - x->dPi * fd1, b0 = fd1 - b1;
    f->b = fa_poly_const(b0);
    f->b.deg = 1;
    f->b.c[1] = b1;
}

/* how far the poles of f_d are outside Re >= 0, |z| <= 0.99 (0: feasible) */
static double fa__violation(const fa_ztf *f)
{
    if (f->a.deg < 1) return 0.0;
    fa_poly zp = fa_poly_const(0.0);   /* z^m + d1 z^(m-1) + .. , ascending in z */
    zp.deg = f->a.deg;
    for (int j = 0; j <= f->a.deg; j++) zp.c[j] = f->a.c[f->a.deg - j];
    double complex r[FA_POLY_MAX];
    if (zp.c[0] == 0.0) {   /* poles at 0 (a trailing zero coefficient): drop them */
        int s = 0;
        while (s < zp.deg && zp.c[s] == 0.0) s++;
        for (int j = 0; j + s <= zp.deg; j++) zp.c[j] = zp.c[j + s];
        zp.deg -= s;
        if (zp.deg == 0) return 0.0;
    }
    int nr = fa_poly_roots(&zp, r);
    if (nr < 0) return 1e3;
    double v = 0.0;
    for (int i = 0; i < nr; i++) {
        if (creal(r[i]) < 0.0) v += -creal(r[i]);
        if (cabs(r[i]) > FA__POLE_MAX) v += cabs(r[i]) - FA__POLE_MAX;
    }
    return v;
}

/* ISE T Σ (e0 − f q)² (x->lin) */
static double fa__lin_ise(const fa__fctx *x, const fa_ztf *f)
{
    int n = x->pr->n;
    fa_ztf_filter(f, x->q, x->buf, n);
    double s = 0.0;
    for (int k = 0; k < n; k++) s += (x->e0[k] - x->buf[k]) * (x->e0[k] - x->buf[k]);
    return x->T * s;
}

/* the saturation excess Σ max(0, |i| − i_max)² T_inner of the current for u = f w (x->cur_lin) */
static double fa__lin_excess(const fa__fctx *x, const fa_ztf *f)
{
    const fa_inner_ff_problem *pr = x->pr;
    int n = pr->n, r = pr->ratio;
    double ex = 0.0;
    for (int j = 0; j < r; j++) {
        for (int k = 0; k < n; k++) x->buf2[k] = x->g[k * r + j];
        fa_ztf_filter(f, x->buf2, x->buf, n);
        for (int k = 0; k < n; k++) {
            double a = fabs(x->buf[k] + (x->i0 ? x->i0[k * r + j] : 0.0));
            if (a > x->i_max) ex += (a - x->i_max) * (a - x->i_max) * pr->T_inner;
        }
    }
    return ex;
}

static double fa__cost(const gsl_vector *v, void *params)
{
    const fa__fctx *x = params;
    double dc[FA_POLY_MAX];
    for (int j = 0; j < x->m; j++) dc[j] = gsl_vector_get(v, (size_t)j);
    fa_ztf f, U;
    fa__f_from(x, dc, &f);
    U = fa_ztf_mul(x->rho_factor, &f);
    double viol = fa__violation(&f);
    if (viol > 0.0) return 1e6 * (1.0 + viol) * (1.0 + viol);
    double base = x->lin ? fa__lin_ise(x, &f) : x->pr->loop_ise ? fa__loop_cost(x, &f)
                : fa_inner_ff_ise(&U, x->p, x->n, x->T);
    if (!isfinite(base)) return 1e300;   /* an unstable loop model diverges: the simplex needs a finite value */
    if (x->i_max > 0.0 && x->pr->x) {
        fa_ztf comp;
        double e;
        if (x->cur_lin) e = fa__lin_excess(x, &f);
        else {
            fa__comp_ztf(x->o, &f, &comp);
            (void)fa__current(x->pr, &comp, x->o->D, x->i_max, &e);
        }
        double ex = (e - x->excess_ref) / x->excess_scale;
        if (ex > 0.0) base += x->ise_ref * 1e3 * ex * ex;
    }
    return isfinite(base) ? base : 1e300;
}

static void fa__comp_ztf(const fa_inner_ff *o, const fa_ztf *f, fa_ztf *comp)
{
    comp->b = fa_poly_mul(&o->Mr.a, &f->b);
    fa_poly ps = fa_poly_from_roots(o->sigma, o->n_sigma), bs = fa_poly_const(0.0);
    bs.deg = o->n_sigma;
    for (int j = 0; j <= o->n_sigma; j++) bs.c[j] = ps.c[o->n_sigma - j];
    fa_poly den = fa_poly_mul(&bs, &f->a);
    comp->a = fa_poly_scale(&den, o->c_gain);
    double a0 = comp->a.c[0];
    comp->a = fa_poly_scale(&comp->a, 1.0 / a0);
    comp->b = fa_poly_scale(&comp->b, 1.0 / a0);
}

/* The fixed parts of the cost (see fa__fctx); 0, or -1 out of memory */
static int fa__linear_setup(fa__fctx *x)
{
    const fa_inner_ff_problem *pr = x->pr;
    int n = pr->n, r = pr->ratio, D = x->o->D, ni = n * r;
    int want_cur = x->i_max > 0.0 && pr->x && ((pr->a && pr->b) || pr->loop_cur);
    x->lin = x->cur_lin = 0;
    x->i0 = NULL;
    if (!(pr->loop_ise && pr->loop_err) && !want_cur) return 0;
    double *m = calloc(4 * (size_t)n + 5 * (size_t)ni, sizeof *m);
    if (!m) return -1;
    x->mem = m;
    x->e0 = m;
    x->q = m + n;
    x->buf = m + 2 * n;
    x->buf2 = m + 3 * n;
    x->g = m + 4 * n;
    double *w = x->g + ni, *t1 = w + ni, *t2 = t1 + ni;   /* w: n; t1, t2: ni */
    fa_ztf one, P;
    one.b = fa_poly_const(1.0);
    one.a = fa_poly_const(1.0);
    fa__comp_ztf(x->o, &one, &P);
    for (int k = 0; k < n; k++) x->buf[k] = pr->x[k + D < n ? k + D : n - 1] - pr->x[0];
    fa_ztf_filter(&P, x->buf, w, n);
    if (pr->loop_ise && pr->loop_err) {
        memset(x->buf, 0, (size_t)n * sizeof *x->buf);
        pr->loop_err(pr->loop_ctx, x->buf, x->e0, n);
        pr->loop_err(pr->loop_ctx, w, x->q, n);
        int ok = 1;
        for (int k = 0; k < n; k++) {
            x->q[k] = x->e0[k] - x->q[k];
            if (!isfinite(x->q[k]) || !isfinite(x->e0[k])) ok = 0;
        }
        x->lin = ok;
    }
    if (want_cur && pr->loop_cur) {   /* through the loop: i(u) = i0 + f (i(w) - i0), phase by phase */
        x->i0 = t2 + ni;
        memset(x->buf, 0, (size_t)n * sizeof *x->buf);
        pr->loop_cur(pr->loop_ctx, x->buf, x->i0, n);
        pr->loop_cur(pr->loop_ctx, w, x->g, n);
        for (int j = 0; j < ni; j++) x->g[j] -= x->i0[j];
        x->cur_lin = 1;
    } else if (want_cur) {   /* as fa__current, for θmr = w held over the outer period */
        for (int j = 0; j < ni; j++) t1[j] = w[j / r];
        fa_ztf_filter(pr->M, t1, t2, ni);
        fa_ztf_filter(pr->b, t2, x->g, ni);
        for (int j = 0; j < ni; j++) t2[j] = t1[j] - x->g[j];
        fa_ztf_filter(pr->a, t2, x->g, ni);
        x->cur_lin = 1;
    }
    return 0;
}

/* M at the outer period and its factors: the delay D, the zeros ρ f cannot cancel (negative
 * or outside the unit circle, in Π(1 - ρ w)/(1 - ρ)), the rest σ; sig, *nsig: σ, *beta0: M's
 * first non-zero numerator coefficient, *g: Π(1 - ρ).  0, or -1 with err. */
static int fa__ff_factor_M(const fa_inner_ff_problem *pr, fa_inner_ff *o, double complex *sig, int *nsig,
                           double *beta0, double complex *g_out, char *err, size_t errlen)
{
    const fa_ztf *M = pr->M;
    double T_inner = pr->T_inner;
    int ratio = pr->ratio, fd_order = pr->fd_order;
    o->ratio = ratio;
    o->T = ratio * T_inner;
    if (fa_ztf_lift_hold(M, ratio, &o->Mr) != 0)
        return fa_errf(err, errlen, "inner-loop feedforward: M(z) at the outer period failed");
    double bmax = 0.0;
    for (int j = 0; j <= o->Mr.b.deg; j++) bmax = fmax(bmax, fabs(o->Mr.b.c[j]));
    if (!(bmax > 0.0)) return fa_errf(err, errlen, "inner-loop feedforward: M(z) is zero");
    o->D = 0;
    while (o->D < o->Mr.b.deg && fabs(o->Mr.b.c[o->D]) <= 1e-12 * bmax) o->D++;
    o->preview = o->D * o->T;
    *beta0 = o->Mr.b.c[o->D];
    /* zeros of M: roots of z^nb + (b_{D+1}/β0) z^(nb-1) + .. */
    int nb = o->Mr.b.deg - o->D;
    double complex zr[FA_POLY_MAX];
    *nsig = 0;
    if (nb > FA_INNER_FF_MAX_ZEROS) return fa_errf(err, errlen, "inner-loop feedforward: M(z) has too many zeros");
    if (nb > 0) {
        fa_poly zp = fa_poly_const(0.0);
        zp.deg = nb;
        for (int j = 0; j <= nb; j++) zp.c[j] = o->Mr.b.c[o->D + nb - j];
        if (fa_poly_roots(&zp, zr) != nb) return fa_errf(err, errlen, "inner-loop feedforward: zeros of M(z) not found");
    }
    double complex g = 1.0;
    for (int j = 0; j < nb; j++) {
        double complex z = zr[j];
        if (fabs(cimag(z)) <= 1e-9 * fmax(1.0, cabs(z))) z = creal(z);
        if (creal(z) < 0.0 || cabs(z) > 1.0) { o->rho[o->n_rho++] = z; g *= 1.0 - z; }
        else sig[(*nsig)++] = z;
    }
    /* Π(1 - ρ w)/(1 - ρ) */
    {
        fa_poly pz = fa_poly_from_roots(o->rho, o->n_rho);   /* ascending in z: Π(z - ρ) */
        o->rho_factor.b = fa_poly_const(0.0);
        o->rho_factor.b.deg = o->n_rho;
        for (int j = 0; j <= o->n_rho; j++) o->rho_factor.b.c[j] = pz.c[o->n_rho - j] / creal(g);
        o->rho_factor.a = fa_poly_const(1.0);
    }
    o->fd_order = fd_order >= 0 ? fd_order : o->n_rho + 1;   /* eq. 56 with D' = ν = 0 */
    if (o->fd_order > 6) o->fd_order = 6;
    o->n_sigma = *nsig;
    for (int j = 0; j < *nsig; j++) o->sigma[j] = sig[j];
    o->c_gain = *beta0 * creal(g);
    *g_out = g;
    return 0;
}

/* The cost's scales and bounds (x set up by the caller): the uncompensated ISE, the loop model
 * or, when it diverges on the uncompensated move, the feedforward's own error (*pr_own then
 * holds the problem without the loop), the current bound; then fa__linear_setup.  0, or -1
 * with err. */
static int fa__ff_cost_setup(fa__fctx *x, fa_inner_ff_problem *pr_own, fa_inner_ff *o, char *err, size_t errlen)
{
    const fa_inner_ff_problem *pr = x->pr;
    const double *p = x->p;
    int n = x->n;
    /* the penalty's scale: the uncompensated ISE (1 % excess current costs 0.1 of it) */
    x->ise_ref = fmax(fa_inner_ff_ise(&o->Mr, p, n, o->T), 1e-30);
    if (pr->loop_ise && !pr->x) return fa_errf(err, errlen, "inner-loop feedforward: the loop's ISE needs x");
    /* a loop model that diverges on the uncompensated move ranks no f (every candidate costs the
     * same overflow, and the simplex would run its cap on every start): the feedforward's own
     * error is the cost then */
    if (pr->loop_ise) {
        double *w = malloc((size_t)n * sizeof *w), u0 = NAN;
        if (w) {
            for (int k = 0; k < n; k++) w[k] = pr->x[k] - pr->x[0];
            u0 = pr->loop_ise(pr->loop_ctx, w, n);
            free(w);
        }
        if (!isfinite(u0) || u0 > 1e100) {
            *pr_own = *pr;
            pr_own->loop_ise = NULL;
            pr_own->loop_err = NULL;
            pr_own->loop_ctx = NULL;
            pr = pr_own;
            x->pr = pr;
            o->loop_diverges = 1;
        }
    }
    /* the bound: the available current, or what the uncompensated feedforward already asks
     * when that is more (the correction must not saturate the amplifier more than it) */
    o->i_max = pr->i_max;
    x->i_max = o->i_max;
    o->i_peak_uncompensated = fa__current(pr, NULL, 0, o->i_max, &o->excess_uncompensated);
    x->excess_ref = o->excess_uncompensated;
    x->excess_scale = fmax(o->excess_uncompensated, 0.01 * o->i_max * o->i_max * pr->T_inner);
    if (fa__linear_setup(x)) return fa_errf(err, errlen, "inner-loop feedforward: out of memory");
    return 0;
}

/* f's denominator by the simplex from a few starts (or warm from pr->warm): best[0..x->m-1].
 * 0, or -1 with err (x->mem is freed then). */
static int fa__ff_minimise(fa__fctx *x, fa_inner_ff *o, double *best, char *err, size_t errlen)
{
    const fa_inner_ff_problem *pr = x->pr;
    if (x->m <= 0) return 0;
    const gsl_multimin_fminimizer_type *ty = gsl_multimin_fminimizer_nmsimplex2;
    gsl_multimin_fminimizer *s = gsl_multimin_fminimizer_alloc(ty, (size_t)x->m);
    gsl_vector *v = gsl_vector_alloc((size_t)x->m), *st = gsl_vector_alloc((size_t)x->m);
    if (!s || !v || !st) {
        if (s) gsl_multimin_fminimizer_free(s);
        if (v) gsl_vector_free(v);
        if (st) gsl_vector_free(st);
        free(x->mem);
        return fa_errf(err, errlen, "inner-loop feedforward: out of memory");
    }
    gsl_multimin_function fn = {fa__cost, (size_t)x->m, x};
    gsl_error_handler_t *old_handler = gsl_set_error_handler_off();
    double bestc = INFINITY;
    /* starts: all poles at 0, and a real pole at 0.6 and 0.9 (the rest at 0); warm: the
     * previous f's denominator alone, with a smaller first simplex */
    const double starts[] = {0.0, -0.6, -0.9};
    int warm = pr->warm && pr->warm->a.deg <= x->m && pr->warm->a.c[0] == 1.0;
    size_t n_starts = warm ? 1 : sizeof starts / sizeof starts[0];
    for (size_t k = 0; k < n_starts; k++) {
        for (int j = 0; j < x->m; j++)
            gsl_vector_set(v, (size_t)j, warm ? (j + 1 <= pr->warm->a.deg ? pr->warm->a.c[j + 1] : 0.0)
                                              : j == 0 ? starts[k] : 0.0);
        gsl_vector_set_all(st, warm ? 0.02 : 0.1);
        o->starts++;
        gsl_multimin_fminimizer_set(s, &fn, v, st);
        int it = 0, status;
        do {
            status = gsl_multimin_fminimizer_iterate(s);
            if (status) break;
            status = gsl_multimin_test_size(gsl_multimin_fminimizer_size(s), warm ? 1e-7 : 1e-10);
        } while (status == GSL_CONTINUE && ++it < 600);
        o->minimiser_iter += it;
        if (s->fval < bestc) {
            bestc = s->fval;
            for (int j = 0; j < x->m; j++) best[j] = gsl_vector_get(s->x, (size_t)j);
        }
    }
    gsl_set_error_handler(old_handler);
    gsl_multimin_fminimizer_free(s);
    gsl_vector_free(v);
    gsl_vector_free(st);
    /* coefficients within rounding of 0 are 0 (the optimum often sits at a pole at 0) */
    for (int j = 0; j < x->m; j++)
        if (fabs(best[j]) < 1e-9) best[j] = 0.0;
    return 0;
}

/* f from the minimiser's best, U = Π f, the figures (ISE through the loop when there is one,
 * with and without the correction), C and its peak current.  0, or -1 with err. */
static int fa__ff_figures(fa__fctx *x, fa_inner_ff *o, const double *best, char *err, size_t errlen)
{
    const fa_inner_ff_problem *pr = x->pr;
    const double *p = x->p;
    int n = x->n;
    free(x->mem);
    x->mem = NULL;
    x->lin = x->cur_lin = 0;   /* the figures below through the loop as given */
    fa__f_from(x, best, &o->f);
    if (fa__violation(&o->f) > 1e-9) return fa_errf(err, errlen, "inner-loop feedforward: no admissible f(z) found");
    fa_poly_trim(&o->f.a, 0.0);
    o->U = fa_ztf_mul(&o->rho_factor, &o->f);
    o->ise = fa_inner_ff_ise(&o->U, p, n, o->T);
    o->ise_uncompensated = fa_inner_ff_ise(&o->Mr, p, n, o->T);
    if (pr->loop_ise && pr->x) {   /* through the loop: with the correction, and with u = x(k) */
        o->ise = fa__loop_cost(x, &o->f);
        double *w = malloc((size_t)n * sizeof *w);
        if (w) {
            for (int k = 0; k < n; k++) w[k] = pr->x[k] - pr->x[0];
            o->ise_uncompensated = pr->loop_ise(pr->loop_ctx, w, n);
            free(w);
        }
    }
    /* C = A(w) fn(w) / (β0 Π(1 - ρ) Π(1 - σ w) f_d(w)) */
    fa__comp_ztf(o, &o->f, &o->comp);
    o->i_peak = fa__current(pr, &o->comp, o->D, o->i_max, &o->excess);
    return 0;
}

/* C's factored form for the sections: zeros = poles of M and the zero of f_n, poles = σ and
 * f's.  0, or -1 with err. */
static int fa__ff_sections(fa_inner_ff *o, const double complex *sig, int nsig, double beta0, double complex g,
                           char *err, size_t errlen)
{
    double complex zz[FA_POLY_MAX + 2], pp[FA_POLY_MAX + 2];
    int nz = 0, np = 0;
    fa_poly az = fa_poly_const(0.0);
    az.deg = o->Mr.a.deg;
    for (int j = 0; j <= az.deg; j++) az.c[j] = o->Mr.a.c[az.deg - j];
    if (az.deg > 0 && (nz = fa_poly_roots(&az, zz)) != az.deg)
        return fa_errf(err, errlen, "inner-loop feedforward: poles of M(z) not found");
    double b0 = o->f.b.c[0], b1 = o->f.b.deg >= 1 ? o->f.b.c[1] : 0.0;
    if (b1 != 0.0) zz[nz++] = -b1 / b0;
    for (int j = 0; j < nsig; j++) pp[np++] = sig[j];
    if (o->f.a.deg > 0) {
        fa_poly fz = fa_poly_const(0.0);
        fz.deg = o->f.a.deg;
        for (int j = 0; j <= fz.deg; j++) fz.c[j] = o->f.a.c[fz.deg - j];
        int s0 = 0;
        while (s0 < fz.deg && fz.c[s0] == 0.0) { pp[np++] = 0.0; s0++; }
        if (s0) {
            for (int j = 0; j + s0 <= fz.deg; j++) fz.c[j] = fz.c[j + s0];
            fz.deg -= s0;
        }
        if (fz.deg > 0) {
            int k = fa_poly_roots(&fz, pp + np);
            if (k != fz.deg) return fa_errf(err, errlen, "inner-loop feedforward: poles of f(z) not found");
            np += k;
        }
    }
    int rc = fa_zpk_to_sos(zz, nz, pp, np, b0 / (beta0 * creal(g)), 0, &o->sos);
    if (rc == -2) return fa_errf(err, errlen, "inner-loop feedforward: C(z) needs more than %d sections", FLEXARM_SOS_MAX);
    if (rc != 0) return fa_errf(err, errlen, "inner-loop feedforward: C(z) cannot be factored into sections");
    return 0;
}

int fa_inner_ff_design(const fa_inner_ff_problem *pr, fa_inner_ff *o, char *err, size_t errlen)
{
    int n = pr->n;
    const double *p = pr->p;
    memset(o, 0, sizeof *o);
    if (!(pr->T_inner > 0.0) || pr->ratio < 1 || n < 4 || !p)
        return fa_errf(err, errlen, "inner-loop feedforward: bad period, ratio or move");
    double complex sig[FA_POLY_MAX], g = 1.0;
    double beta0 = 0.0;
    int nsig = 0;
    if (fa__ff_factor_M(pr, o, sig, &nsig, &beta0, &g, err, errlen)) return -1;
    fa__fctx x = {&o->rho_factor, fa_ztf_deriv_at_1(&o->rho_factor, 1), p, n, o->fd_order, o->T, pr, o, 0.0, 0.0, 0.0, 1.0,
                  0, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
    fa_inner_ff_problem pr_own;
    double best[8] = {0};
    if (fa__ff_cost_setup(&x, &pr_own, o, err, errlen) || fa__ff_minimise(&x, o, best, err, errlen) ||
        fa__ff_figures(&x, o, best, err, errlen))
        return -1;
    return fa__ff_sections(o, sig, nsig, beta0, g, err, errlen);
}

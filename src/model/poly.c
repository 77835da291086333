/* SPDX-License-Identifier: GPL-3.0-or-later */
/* poly.c - see poly.h */
#include "model/poly.h"
#include "base/numeric.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_poly.h>
#include <math.h>
#include <string.h>

fa_poly fa_poly_const(double a)
{
    fa_poly p;
    memset(&p, 0, sizeof p);
    p.c[0] = a;
    return p;
}

fa_poly fa_poly_from_coeffs(const double *c, int deg)
{
    fa_poly p = fa_poly_const(0.0);
    if (deg > FA_POLY_MAX) deg = FA_POLY_MAX;
    for (int i = 0; i <= deg; i++) p.c[i] = c[i];
    p.deg = deg < 0 ? 0 : deg;
    return p;
}

static void fa__poly_fix_deg(fa_poly *p)
{
    while (p->deg > 0 && p->c[p->deg] == 0.0) p->deg--;
}

fa_poly fa_poly_add(const fa_poly *a, const fa_poly *b)
{
    fa_poly r = fa_poly_const(0.0);
    r.deg = a->deg > b->deg ? a->deg : b->deg;
    for (int i = 0; i <= r.deg; i++)
        r.c[i] = (i <= a->deg ? a->c[i] : 0.0) + (i <= b->deg ? b->c[i] : 0.0);
    fa__poly_fix_deg(&r);
    return r;
}

fa_poly fa_poly_scale(const fa_poly *a, double k)
{
    fa_poly r = *a;
    for (int i = 0; i <= r.deg; i++) r.c[i] *= k;
    fa__poly_fix_deg(&r);
    return r;
}

fa_poly fa_poly_sub(const fa_poly *a, const fa_poly *b)
{
    fa_poly nb = fa_poly_scale(b, -1.0);
    return fa_poly_add(a, &nb);
}

fa_poly fa_poly_mul(const fa_poly *a, const fa_poly *b)
{
    fa_poly r = fa_poly_const(0.0);
    r.deg = a->deg + b->deg;
    if (r.deg > FA_POLY_MAX) r.deg = FA_POLY_MAX;   /* callers stay far below the cap */
    for (int i = 0; i <= a->deg; i++)
        for (int j = 0; j <= b->deg && i + j <= FA_POLY_MAX; j++)
            r.c[i + j] += a->c[i] * b->c[j];
    fa__poly_fix_deg(&r);
    return r;
}

fa_poly fa_poly_deriv(const fa_poly *a)
{
    fa_poly r = fa_poly_const(0.0);
    if (a->deg == 0) return r;
    r.deg = a->deg - 1;
    for (int i = 1; i <= a->deg; i++) r.c[i - 1] = i * a->c[i];
    return r;
}

void fa_poly_divmod(const fa_poly *a, const fa_poly *b, fa_poly *q, fa_poly *r)
{
    fa_poly rem = *a, quo = fa_poly_const(0.0);
    fa_poly d = *b;
    fa__poly_fix_deg(&d);
    if (rem.deg >= d.deg) {
        quo.deg = rem.deg - d.deg;
        for (int k = rem.deg - d.deg; k >= 0; k--) {
            double f = rem.c[k + d.deg] / d.c[d.deg];
            quo.c[k] = f;
            for (int j = 0; j <= d.deg; j++) rem.c[k + j] -= f * d.c[j];
            rem.c[k + d.deg] = 0.0;
        }
        rem.deg = d.deg > 0 ? d.deg - 1 : 0;
        fa__poly_fix_deg(&rem);
    }
    if (q) *q = quo;
    if (r) *r = rem;
}

double fa_poly_eval(const fa_poly *a, double x)
{
    double y = 0.0;
    for (int i = a->deg; i >= 0; i--) y = y * x + a->c[i];
    return y;
}

double complex fa_poly_eval_c(const fa_poly *a, double complex x)
{
    double complex y = 0.0;
    for (int i = a->deg; i >= 0; i--) y = y * x + a->c[i];
    return y;
}

void fa_poly_trim(fa_poly *a, double tol)
{
    double m = 0.0;
    for (int i = 0; i <= a->deg; i++) m = fmax(m, fabs(a->c[i]));
    while (a->deg > 0 && fabs(a->c[a->deg]) <= tol * m) { a->c[a->deg] = 0.0; a->deg--; }
}

fa_poly fa_poly_from_roots(const double complex *roots, int n)
{
    /* multiply in complex arithmetic, then keep the real part (conjugate pairs) */
    double complex c[FA_POLY_MAX + 1];
    for (int i = 0; i <= FA_POLY_MAX; i++) c[i] = 0.0;
    c[0] = 1.0;
    if (n > FA_POLY_MAX) n = FA_POLY_MAX;
    for (int k = 0; k < n; k++) {
        for (int i = k + 1; i >= 1; i--) c[i] = c[i - 1] - roots[k] * c[i];
        c[0] = -roots[k] * c[0];
    }
    fa_poly p = fa_poly_const(0.0);
    p.deg = n;
    for (int i = 0; i <= n; i++) p.c[i] = creal(c[i]);
    return p;
}

int fa_poly_roots(const fa_poly *a, double complex *roots)
{
    fa_poly p = *a;
    fa__poly_fix_deg(&p);
    int nz = 0;               /* roots at zero are split off exactly */
    while (nz < p.deg && p.c[nz] == 0.0) nz++;
    int n = p.deg - nz;
    for (int i = 0; i < nz; i++) roots[i] = 0.0;
    if (n == 0) return nz;
    if (n == 1) { roots[nz] = -p.c[nz] / p.c[nz + 1]; return nz + 1; }
    double z[2 * FA_POLY_MAX];
    gsl_poly_complex_workspace *w = gsl_poly_complex_workspace_alloc((size_t)n + 1);
    if (!w) return -1;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = fa_gsl_poly_complex_solve(p.c + nz, (size_t)n + 1, w, z);
    gsl_set_error_handler(old);
    gsl_poly_complex_workspace_free(w);
    if (st != GSL_SUCCESS) return -1;
    for (int i = 0; i < n; i++) roots[nz + i] = z[2 * i] + I * z[2 * i + 1];
    return nz + n;
}

fa_poly fa_poly_scale_arg(const fa_poly *a, double k)
{
    fa_poly r = *a;
    double f = 1.0;
    for (int i = 0; i <= r.deg; i++) { r.c[i] *= f; f *= k; }
    return r;
}

/* ---------- printing ---------- */

double fa_print_clean(double x, double tiny)
{
    return fabs(x) <= tiny ? 0.0 : x;
}

static void fa__superscript(FILE *f, int k)
{
    static const char *const digit[10] = {"⁰", "¹", "²", "³", "⁴", "⁵", "⁶", "⁷", "⁸", "⁹"};
    char buf[16];
    if (k < 0) fputs("⁻", f);
    snprintf(buf, sizeof buf, "%d", k < 0 ? -k : k);
    for (const char *p = buf; *p; p++) fputs(digit[*p - '0'], f);
}

static void fa__poly_fprint(FILE *f, const double *c, int n, const char *var, int dir, int descending, int prec, int all)
{
    double scale = 0.0;
    int first = 1;
    for (int k = 0; k < n; k++) scale = fmax(scale, fabs(c[k]));
    for (int j = 0; j < n; j++) {
        int k = descending ? n - 1 - j : j;
        double v = all ? c[k] : fa_print_clean(c[k], 1e-12 * scale), a = fabs(v);
        if (v == 0.0) continue;
        if (first) fputs(v < 0 ? "−" : "", f);
        else fputs(v < 0 ? " − " : " + ", f);
        first = 0;
        int unit = k != 0 && fabs(a - 1.0) <= 1e-12;
        if (!unit) fprintf(f, "%.*g", prec, a);
        if (k == 0) continue;
        fprintf(f, "%s%s", unit ? "" : " ", var);
        if (dir * k != 1) fa__superscript(f, dir * k);
    }
    if (first) fputs("0", f);
}

void fa_poly_fprint(FILE *f, const double *c, int n, const char *var, int dir, int descending, int prec)
{
    fa__poly_fprint(f, c, n, var, dir, descending, prec, 0);
}

void fa_poly_fprint_all(FILE *f, const double *c, int n, const char *var, int dir, int descending, int prec)
{
    fa__poly_fprint(f, c, n, var, dir, descending, prec, 1);
}

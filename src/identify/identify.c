/* SPDX-License-Identifier: GPL-3.0-or-later */
/* identify.c - see identify.h */
#include "identify/identify.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_fft_real.h>
#include <gsl/gsl_multifit.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_vector.h>

#include "base/errmsg.h"

static int fa__uniform(const double *t, int n, double *dt, char *err, size_t errlen)
{
    if (n < 16) return fa_errf(err, errlen, "too few samples (%d)", n);
    *dt = (t[n - 1] - t[0]) / (n - 1);
    if (!(*dt > 0.0)) return fa_errf(err, errlen, "time does not increase");
    for (int k = 1; k < n; k++)
        if (fabs(t[k] - t[k - 1] - *dt) > 0.01 * *dt + 1e-9)
            return fa_errf(err, errlen, "samples are not uniform in time (at t = %g s)", t[k]);
    return 0;
}

/* ---------- nonlinear least squares (GSL multifit_nlinear, finite-difference Jacobian) ---------- */

typedef int (*fa__resid_fn)(const gsl_vector *p, void *data, gsl_vector *r);

/* cov (np x np, row-major; NULL: not wanted): the parameters' covariance at the solution,
 * σ² (JᵀJ)⁻¹ with σ² = |r|² / (n - np) */
static int fa__nls_cov(fa__resid_fn fn, void *data, int n, double *p, int np, double *cov, char *err, size_t errlen);

static int fa__nls(fa__resid_fn fn, void *data, int n, double *p, int np, char *err, size_t errlen)
{
    return fa__nls_cov(fn, data, n, p, np, NULL, err, errlen);
}

static int fa__nls_cov(fa__resid_fn fn, void *data, int n, double *p, int np, double *cov, char *err, size_t errlen)
{
    const gsl_multifit_nlinear_type *T = gsl_multifit_nlinear_trust;
    gsl_multifit_nlinear_parameters params = gsl_multifit_nlinear_default_parameters();
    gsl_multifit_nlinear_fdf fdf;
    gsl_vector_view x0 = gsl_vector_view_array(p, (size_t)np);
    int info, st;
    memset(&fdf, 0, sizeof fdf);
    fdf.f = fn;
    fdf.df = NULL;   /* finite differences */
    fdf.n = (size_t)n;
    fdf.p = (size_t)np;
    fdf.params = data;
    params.trs = gsl_multifit_nlinear_trs_lm;
    params.scale = gsl_multifit_nlinear_scale_more;
    gsl_multifit_nlinear_workspace *w = gsl_multifit_nlinear_alloc(T, &params, (size_t)n, (size_t)np);
    if (!w) return fa_errf(err, errlen, "out of memory");
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    st = gsl_multifit_nlinear_init(&x0.vector, &fdf, w);
    if (st == GSL_SUCCESS) st = gsl_multifit_nlinear_driver(200, 1e-10, 1e-10, 1e-12, NULL, NULL, &info, w);
    gsl_set_error_handler(old);
    if (st == GSL_SUCCESS || st == GSL_EMAXITER)
        for (int k = 0; k < np; k++) p[k] = gsl_vector_get(w->x, (size_t)k);
    if (cov && (st == GSL_SUCCESS || st == GSL_EMAXITER)) {
        gsl_matrix *C = gsl_matrix_alloc((size_t)np, (size_t)np);
        gsl_vector *f = gsl_multifit_nlinear_residual(w);
        double chisq = 0.0;
        for (int i = 0; i < n; i++) chisq += gsl_vector_get(f, (size_t)i) * gsl_vector_get(f, (size_t)i);
        double s2 = n > np ? chisq / (n - np) : NAN;
        if (C && gsl_multifit_nlinear_covar(gsl_multifit_nlinear_jac(w), 0.0, C) == GSL_SUCCESS)
            for (int i = 0; i < np; i++)
                for (int j = 0; j < np; j++) cov[i * np + j] = s2 * gsl_matrix_get(C, (size_t)i, (size_t)j);
        else
            for (int i = 0; i < np * np; i++) cov[i] = NAN;
        if (C) gsl_matrix_free(C);
    }
    gsl_multifit_nlinear_free(w);
    if (st != GSL_SUCCESS && st != GSL_EMAXITER) return fa_errf(err, errlen, "the fit did not converge (%s)", gsl_strerror(st));
    return 0;
}

/* ---------- modes ---------- */

typedef struct {
    const double *t, *y;
    int n, m;
    double t0;
} fa__modes_data;

static double fa__modes_model(const double *p, int m, double tau)
{
    double y = p[0];
    for (int k = 0; k < m; k++) {
        double w = p[1 + 4 * k], z = p[2 + 4 * k], wd = w * sqrt(fmax(1.0 - z * z, 1e-12));
        y += exp(-z * w * tau) * (p[3 + 4 * k] * cos(wd * tau) + p[4 + 4 * k] * sin(wd * tau));
    }
    return y;
}

static int fa__modes_resid(const gsl_vector *pv, void *data, gsl_vector *r)
{
    const fa__modes_data *d = data;
    for (int i = 0; i < d->n; i++)
        gsl_vector_set(r, (size_t)i, fa__modes_model(pv->data, d->m, d->t[i] - d->t0) - d->y[i]);
    return GSL_SUCCESS;
}

static int fa__cmp_desc(const void *a, const void *b)
{
    const double *x = a, *y = b;
    return x[1] < y[1] ? 1 : x[1] > y[1] ? -1 : 0;
}

static int fa__cmp_asc(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int fa_identify_modes(const double *t, const double *y, int n, int n_modes, fa_modes_fit *out, char *err, size_t errlen)
{
    double dt, mean = 0.0, p[1 + 4 * FA_ID_MAX_MODES];
    int m = n_modes;
    memset(out, 0, sizeof *out);
    if (m < 1 || m > FA_ID_MAX_MODES) return fa_errf(err, errlen, "modes: 1 to %d modes (got %d)", FA_ID_MAX_MODES, m);
    if (fa__uniform(t, n, &dt, err, errlen)) return -1;
    for (int i = 0; i < n; i++) mean += y[i] / n;
    /* start values: the largest peaks of the spectrum (Hann window, parabolic interpolation) */
    double *x = malloc(sizeof(double) * (size_t)n), (*peaks)[2] = malloc(sizeof *peaks * (size_t)n);
    if (!x || !peaks) { free(x); free(peaks); return fa_errf(err, errlen, "out of memory"); }
    for (int i = 0; i < n; i++) x[i] = (y[i] - mean) * (0.5 - 0.5 * cos(2.0 * M_PI * i / (n - 1)));
    gsl_fft_real_wavetable *wt = gsl_fft_real_wavetable_alloc((size_t)n);
    gsl_fft_real_workspace *ws = gsl_fft_real_workspace_alloc((size_t)n);
    int st = wt && ws ? gsl_fft_real_transform(x, 1, (size_t)n, wt, ws) : -1;
    if (wt) gsl_fft_real_wavetable_free(wt);
    if (ws) gsl_fft_real_workspace_free(ws);
    if (st) { free(x); free(peaks); return fa_errf(err, errlen, "modes: FFT failed"); }
    /* halfcomplex: x[0] = DC, x[2k-1], x[2k] = Re, Im of bin k */
    int nb = (n - 1) / 2, np = 0;
    double *mag = malloc(sizeof(double) * (size_t)(nb + 1));
    if (!mag) { free(x); free(peaks); return fa_errf(err, errlen, "out of memory"); }
    mag[0] = 0.0;
    for (int k = 1; k <= nb; k++) mag[k] = hypot(x[2 * k - 1], x[2 * k]);
    for (int k = 2; k < nb; k++)
        if (mag[k] > mag[k - 1] && mag[k] >= mag[k + 1]) {
            double a = log(mag[k - 1] + 1e-300), b = log(mag[k]), c = log(mag[k + 1] + 1e-300);
            double den = a - 2.0 * b + c, off = den != 0.0 ? 0.5 * (a - c) / den : 0.0;
            peaks[np][0] = 2.0 * M_PI * (k + off) / (n * dt);
            peaks[np][1] = mag[k];
            np++;
        }
    free(mag);
    free(x);
    if (np < m) { free(peaks); return fa_errf(err, errlen, "modes: the spectrum has %d peak%s, %d wanted", np, np == 1 ? "" : "s", m); }
    qsort(peaks, (size_t)np, sizeof *peaks, fa__cmp_desc);
    for (int k = 0; k < m; k++) out->omega_fft[k] = peaks[k][0];
    free(peaks);
    qsort(out->omega_fft, (size_t)m, sizeof(double), fa__cmp_asc);
    /* amplitudes for the start frequencies (linear least squares, ζ = 0.01) */
    {
        int nc = 1 + 2 * m;
        gsl_matrix *X = gsl_matrix_alloc((size_t)n, (size_t)nc), *cov = gsl_matrix_alloc((size_t)nc, (size_t)nc);
        gsl_vector *yy = gsl_vector_alloc((size_t)n), *c = gsl_vector_alloc((size_t)nc);
        gsl_multifit_linear_workspace *lw = gsl_multifit_linear_alloc((size_t)n, (size_t)nc);
        double chisq;
        if (!X || !cov || !yy || !c || !lw) return fa_errf(err, errlen, "out of memory");
        for (int i = 0; i < n; i++) {
            double tau = t[i] - t[0];
            gsl_matrix_set(X, (size_t)i, 0, 1.0);
            for (int k = 0; k < m; k++) {
                double w = out->omega_fft[k], e = exp(-0.01 * w * tau);
                gsl_matrix_set(X, (size_t)i, (size_t)(1 + 2 * k), e * cos(w * tau));
                gsl_matrix_set(X, (size_t)i, (size_t)(2 + 2 * k), e * sin(w * tau));
            }
            gsl_vector_set(yy, (size_t)i, y[i]);
        }
        gsl_multifit_linear(X, yy, c, cov, &chisq, lw);
        p[0] = gsl_vector_get(c, 0);
        for (int k = 0; k < m; k++) {
            p[1 + 4 * k] = out->omega_fft[k];
            p[2 + 4 * k] = 0.01;
            p[3 + 4 * k] = gsl_vector_get(c, (size_t)(1 + 2 * k));
            p[4 + 4 * k] = gsl_vector_get(c, (size_t)(2 + 2 * k));
        }
        gsl_multifit_linear_free(lw);
        gsl_matrix_free(X); gsl_matrix_free(cov); gsl_vector_free(yy); gsl_vector_free(c);
    }
    fa__modes_data d = {t, y, n, m, t[0]};
    const int npar = 1 + 4 * m;
    double *cov = malloc(sizeof(double) * (size_t)(npar * npar));
    if (!cov) return fa_errf(err, errlen, "out of memory");
    if (fa__nls_cov(fa__modes_resid, &d, n, p, npar, cov, err, errlen)) { free(cov); return -1; }
    out->n_modes = m;
    out->offset = p[0];
    out->t0 = t[0];
    for (int k = 0; k < m; k++) {
        out->omega[k] = fabs(p[1 + 4 * k]);
        out->zeta[k] = p[2 + 4 * k];
        out->a[k] = p[3 + 4 * k];
        out->b[k] = p[4 + 4 * k];
        out->omega_se[k] = sqrt(fabs(cov[(1 + 4 * k) * npar + 1 + 4 * k]));
        out->zeta_se[k] = sqrt(fabs(cov[(2 + 4 * k) * npar + 2 + 4 * k]));
    }
    free(cov);
    /* each mode's own part of the trace, RMS over the samples */
    for (int k = 0; k < m; k++) {
        double sq = 0.0, w = out->omega[k], z = out->zeta[k], wd = w * sqrt(fmax(1.0 - z * z, 1e-12));
        for (int i = 0; i < n; i++) {
            double tau = t[i] - t[0], v = exp(-z * w * tau) * (out->a[k] * cos(wd * tau) + out->b[k] * sin(wd * tau));
            sq += v * v;
        }
        out->part_rms[k] = sqrt(sq / n);
    }
    /* ascending frequency */
    for (int i = 0; i < m; i++)
        for (int j = i + 1; j < m; j++)
            if (out->omega[j] < out->omega[i]) {
                double s;
                s = out->omega[i]; out->omega[i] = out->omega[j]; out->omega[j] = s;
                s = out->zeta[i]; out->zeta[i] = out->zeta[j]; out->zeta[j] = s;
                s = out->a[i]; out->a[i] = out->a[j]; out->a[j] = s;
                s = out->b[i]; out->b[i] = out->b[j]; out->b[j] = s;
                s = out->omega_se[i]; out->omega_se[i] = out->omega_se[j]; out->omega_se[j] = s;
                s = out->zeta_se[i]; out->zeta_se[i] = out->zeta_se[j]; out->zeta_se[j] = s;
                s = out->part_rms[i]; out->part_rms[i] = out->part_rms[j]; out->part_rms[j] = s;
            }
    {
        double sr = 0.0, sd = 0.0;
        for (int i = 0; i < n; i++) {
            double e = fa_modes_eval(out, t[i]) - y[i];
            sr += e * e;
            sd += (y[i] - out->offset) * (y[i] - out->offset);
        }
        out->rms = sqrt(sr / n);
        out->rms_data = sqrt(sd / n);
    }
    /* supported: its part of the trace stands out of the residual, and its frequency is
     * pinned down (the 95 % interval within 10 % of it) */
    for (int k = 0; k < m; k++)
        out->supported[k] = out->part_rms[k] > FA_ID_MODE_PART * out->rms &&
                            1.96 * out->omega_se[k] < FA_ID_MODE_CI * out->omega[k];
    return 0;
}

double fa_modes_eval(const fa_modes_fit *f, double t)
{
    double p[1 + 4 * FA_ID_MAX_MODES];
    p[0] = f->offset;
    for (int k = 0; k < f->n_modes; k++) {
        p[1 + 4 * k] = f->omega[k]; p[2 + 4 * k] = f->zeta[k]; p[3 + 4 * k] = f->a[k]; p[4 + 4 * k] = f->b[k];
    }
    return fa__modes_model(p, f->n_modes, t - f->t0);
}

/* ---------- friction ---------- */

/* velocity and acceleration from the slopes over two 20 ms half windows; every sample in
 * motion (|ω| above 2 % of the largest) at a constant current enters the regression
 * i = F+/K [ω > 0] - F-/K [ω < 0] + (V/K) ω + (J/K) ω' */
int fa_identify_friction(const double *t, const double *theta_m, const double *current, int n, fa_friction_fit *out,
                         char *err, size_t errlen)
{
    double dt;
    int h;
    memset(out, 0, sizeof *out);
    if (fa__uniform(t, n, &dt, err, errlen)) return -1;
    h = (int)fmax(3.0, floor(0.02 / dt + 0.5));   /* 20 ms half windows */
    if (n < 4 * h + 4) return fa_errf(err, errlen, "friction: trace too short");
    double *w = malloc(sizeof(double) * (size_t)n), *ia = malloc(sizeof(double) * (size_t)n);
    double *acc = malloc(sizeof(double) * (size_t)n);
    int *use = calloc((size_t)n, sizeof(int)), nu = 0;
    double wmax = 0.0;
    if (!w || !ia || !use || !acc) { free(w); free(ia); free(use); free(acc); return fa_errf(err, errlen, "out of memory"); }
    for (int i = h; i < n - h; i++) {
        double w1 = (theta_m[i] - theta_m[i - h]) / (h * dt), w2 = (theta_m[i + h] - theta_m[i]) / (h * dt);
        double imean = 0.0, ivar = 0.0;
        for (int j = i - h; j <= i + h; j++) imean += current[j] / (2 * h + 1);
        for (int j = i - h; j <= i + h; j++) ivar = fmax(ivar, fabs(current[j] - imean));
        w[i] = 0.5 * (w1 + w2);
        acc[i] = (w2 - w1) / (h * dt);
        ia[i] = imean;
        wmax = fmax(wmax, fabs(w[i]));
        use[i] = ivar < 0.02 * fabs(imean) + 1e-9;
    }
    for (int i = h; i < n - h; i++) {
        use[i] = use[i] && fabs(w[i]) > 0.02 * wmax;
        nu += use[i];
    }
    if (nu < 10) { free(w); free(ia); free(use); free(acc); return fa_errf(err, errlen, "friction: fewer than 10 samples in motion at a constant current"); }
    int npos = 0, nneg = 0;
    for (int i = 0; i < n; i++) if (use[i]) { if (w[i] > 0) npos++; else nneg++; }
    int nc = (npos && nneg) ? 4 : 3;
    gsl_matrix *X = gsl_matrix_alloc((size_t)nu, (size_t)nc), *cov = gsl_matrix_alloc((size_t)nc, (size_t)nc);
    gsl_vector *yy = gsl_vector_alloc((size_t)nu), *c = gsl_vector_alloc((size_t)nc);
    gsl_multifit_linear_workspace *lw = gsl_multifit_linear_alloc((size_t)nu, (size_t)nc);
    double chisq;
    int r = 0;
    for (int i = 0; i < n; i++) {
        if (!use[i]) continue;
        double pos = w[i] > 0 ? 1.0 : 0.0, neg = w[i] < 0 ? -1.0 : 0.0;
        if (nc == 4) { gsl_matrix_set(X, (size_t)r, 0, pos); gsl_matrix_set(X, (size_t)r, 1, neg); }
        else gsl_matrix_set(X, (size_t)r, 0, pos + neg);
        gsl_matrix_set(X, (size_t)r, (size_t)(nc - 2), w[i]);
        gsl_matrix_set(X, (size_t)r, (size_t)(nc - 1), acc[i]);
        gsl_vector_set(yy, (size_t)r, ia[i]);
        r++;
    }
    gsl_multifit_linear(X, yy, c, cov, &chisq, lw);
    if (nc == 4) {
        out->coulomb_pos_A = gsl_vector_get(c, 0);
        out->coulomb_neg_A = gsl_vector_get(c, 1);
    } else out->coulomb_pos_A = out->coulomb_neg_A = gsl_vector_get(c, 0);
    out->viscous_A = gsl_vector_get(c, (size_t)(nc - 2));
    out->inertia_A = gsl_vector_get(c, (size_t)(nc - 1));
    out->n_used = nu;
    out->rms = sqrt(chisq / nu);
    gsl_multifit_linear_free(lw);
    gsl_matrix_free(X); gsl_matrix_free(cov); gsl_vector_free(yy); gsl_vector_free(c);
    free(w); free(ia); free(use); free(acc);
    return 0;
}

/* ---------- current step ---------- */

typedef struct {
    const double *t, *y;
    int n;
} fa__step_data;

static double fa__step_model(const double *p, double t)
{
    double tau = t - p[0], a = p[3];
    if (tau <= 0.0) return p[1];
    return p[1] + p[2] * (tau - (1.0 - exp(-a * tau)) / a);
}

static int fa__step_resid(const gsl_vector *pv, void *data, gsl_vector *r)
{
    const fa__step_data *d = data;
    for (int i = 0; i < d->n; i++) gsl_vector_set(r, (size_t)i, fa__step_model(pv->data, d->t[i]) - d->y[i]);
    return GSL_SUCCESS;
}

int fa_identify_current_step(const double *t, const double *theta_m, const double *current, int n, double coulomb_A,
                             fa_step_fit *out, char *err, size_t errlen)
{
    double dt, imax = 0.0, p[4];
    int k0 = -1;
    memset(out, 0, sizeof *out);
    if (fa__uniform(t, n, &dt, err, errlen)) return -1;
    for (int i = 0; i < n; i++) imax = fabs(current[i]) > fabs(imax) ? current[i] : imax;
    for (int i = 0; i < n && k0 < 0; i++) if (fabs(current[i]) > 0.5 * fabs(imax)) k0 = i;
    if (k0 < 0 || imax == 0.0) return fa_errf(err, errlen, "current step: no step in the current column");
    {
        double s = 0.0;
        int c = 0;
        for (int i = k0; i < n; i++) if (fabs(current[i] - imax) < 0.05 * fabs(imax)) { s += current[i]; c++; }
        out->i0 = s / c;
    }
    /* start values: the end velocity and a time constant from where it reaches 63 % */
    double wend = (theta_m[n - 1] - theta_m[n - 1 - 5]) / (5 * dt), a0 = 1.0;
    for (int i = k0 + 5; i < n; i++)
        if (fabs((theta_m[i] - theta_m[i - 5]) / (5 * dt)) > 0.63 * fabs(wend)) { a0 = 1.0 / fmax(t[i] - t[k0], dt); break; }
    p[0] = t[k0]; p[1] = theta_m[k0]; p[2] = wend; p[3] = a0;
    fa__step_data d = {t + k0, theta_m + k0, n - k0};
    if (n - k0 < 20) return fa_errf(err, errlen, "current step: fewer than 20 samples after the step");
    if (fa__nls(fa__step_resid, &d, n - k0, p, 4, err, errlen)) return -1;
    out->t_step = p[0]; out->theta0 = p[1]; out->omega_inf = p[2]; out->V_over_J = p[3];
    {
        double drive = out->i0 - (out->i0 > 0 ? coulomb_A : -coulomb_A);
        if (!(fabs(drive) > 0.0)) return fa_errf(err, errlen, "current step: the step (%g A) is within the Coulomb level", out->i0);
        out->K_over_J = out->V_over_J * out->omega_inf / drive;
    }
    {
        double sr = 0.0;
        for (int i = k0; i < n; i++) { double e = fa_step_eval(out, t[i]) - theta_m[i]; sr += e * e; }
        out->rms = sqrt(sr / (n - k0));
    }
    return 0;
}

double fa_step_eval(const fa_step_fit *f, double t)
{
    double p[4] = {f->t_step, f->theta0, f->omega_inf, f->V_over_J};
    return fa__step_model(p, t);
}

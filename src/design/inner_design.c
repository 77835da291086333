/* SPDX-License-Identifier: GPL-3.0-or-later */
/* inner_design.c - a(z), b(z) of the inner motor loop (paper §4.1) and its step figures.
 *
 * The step response is computed on the continuous motor J θ'' + V θ' = K i with the
 * current held between samples (exact zero-order-hold solution, evaluated at sub-sample
 * points for the overshoot), the discrete controller of include/flexarm/inner.h, the
 * computation delay and the current clamp.  Stability is checked on the poles of M(z)
 * (eq. 36, fa_inner_loop_ztf_iir).  See docs/design.md, "Inner loop".
 */
#include "design/inner_design.h"

#include <complex.h>
#include <math.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_multimin.h>
#include <gsl/gsl_roots.h>
#include <gsl/gsl_vector.h>

#include "model/discretize.h"
#include "model/poly.h"

#define FA__SUB 8            /* sub-sample points per period for the overshoot */
#define FA__MAX_HORIZON 4000 /* samples */

/* exact zero-order-hold step of θ'' = κ u - α θ' over h */
typedef struct {
    double e, phi1, phi2;   /* ω+ = e ω + κ u phi1;  θ+ = θ + phi1 ω + κ u phi2 */
} fa__zoh;

static fa__zoh fa__zoh_make(double alpha, double h)
{
    fa__zoh z;
    double x = alpha * h;
    z.e = exp(-x);
    if (x < 1e-4) {
        z.phi1 = h * (1.0 - x / 2.0 + x * x / 6.0);
        z.phi2 = h * h * (0.5 - x / 6.0 + x * x / 24.0);
    } else {
        z.phi1 = -expm1(-x) / alpha;
        z.phi2 = (h - z.phi1) / alpha;
    }
    return z;
}

static int fa__ctrl_ok(const fa_inner_ctrl *c)
{
    if (c->n_an < 1 || c->n_an > 3 || c->n_bn < 1 || c->n_bn > 3 || c->n_ad < 0 || c->n_ad > 3 || c->n_bd < 0 ||
        c->n_bd > 3)
        return 0;
    if ((c->n_ad && c->ad[0] == 0.0) || (c->n_bd && c->bd[0] == 0.0)) return 0;
    for (int k = 0; k < 3; k++)
        if ((k < c->n_an && !isfinite(c->an[k])) || (k < c->n_bn && !isfinite(c->bn[k])) ||
            (k < c->n_ad && !isfinite(c->ad[k])) || (k < c->n_bd && !isfinite(c->bd[k])))
            return 0;
    return 1;
}

static int fa__plant_ok(const fa_inner_plant *p)
{
    return p->K > 0.0 && p->J > 0.0 && p->V >= 0.0 && isfinite(p->K) && isfinite(p->J) && isfinite(p->V) && p->T > 0.0 &&
           isfinite(p->T) && p->delay >= 0 && p->delay <= 4 && p->i_limit >= 0.0;
}

/* a direct-form filter num/den of up to 3 coefficients each */
typedef struct {
    double n[3], d[3];
    int nn, nd;
    double x[3], y[3];   /* x[0] newest input, y[0] newest output */
} fa__df;

static void fa__df_init(fa__df *f, const double *num, int nn, const double *den, int nd)
{
    memset(f, 0, sizeof *f);
    double d0 = nd ? den[0] : 1.0;
    for (int k = 0; k < nn; k++) f->n[k] = num[k] / d0;
    for (int k = 0; k < nd; k++) f->d[k] = den[k] / d0;
    f->nn = nn;
    f->nd = nd;
}

static double fa__df_step(fa__df *f, double u)
{
    f->x[2] = f->x[1]; f->x[1] = f->x[0]; f->x[0] = u;
    double y = 0.0;
    for (int k = 0; k < f->nn; k++) y += f->n[k] * f->x[k];
    for (int k = 1; k < f->nd; k++) y -= f->d[k] * f->y[k - 1];
    f->y[2] = f->y[1]; f->y[1] = f->y[0]; f->y[0] = y;
    return y;
}

/* largest |pole| of M(z) */
static double fa__pole_radius(const fa_inner_plant *p, const fa_inner_ctrl *c)
{
    fa_ztf za, zb, M;
    static const double one = 1.0;
    za.b = fa_poly_from_coeffs(c->an, c->n_an - 1);
    za.a = c->n_ad ? fa_poly_from_coeffs(c->ad, c->n_ad - 1) : fa_poly_from_coeffs(&one, 0);
    zb.b = fa_poly_from_coeffs(c->bn, c->n_bn - 1);
    zb.a = c->n_bd ? fa_poly_from_coeffs(c->bd, c->n_bd - 1) : fa_poly_from_coeffs(&one, 0);
    if (fa_inner_loop_ztf_iir(p->K / p->J, p->V / p->J, &za, &zb, p->T, p->delay, &M)) return INFINITY;
    /* poles in z: roots of z^n A(1/z), A in powers of z^-1 */
    fa_poly r;
    int n = M.a.deg;
    while (n > 0 && M.a.c[n] == 0.0) n--;
    if (n == 0) return 0.0;
    r.deg = n;
    for (int k = 0; k <= n; k++) r.c[k] = M.a.c[n - k];
    double complex z[FA_POLY_MAX];
    int nr = fa_poly_roots(&r, z);
    if (nr < 0) return INFINITY;
    double m = 0.0;
    for (int k = 0; k < nr; k++) if (cabs(z[k]) > m) m = cabs(z[k]);
    return m;
}

/* one simulated step; theta (optional, n samples) gets θm(kT).  Returns the figures and,
 * in *ts_cont, the 1 % settling time interpolated between sub-sample points [s]
 * (-1: not settled), in *tail the largest deviation over the last tenth [fraction]. */
static void fa__simulate(const fa_inner_plant *p, const fa_inner_ctrl *c, double S, int N, int clamp,
                         fa_inner_step_figures *f, double *ts_cont, double *tail, double *theta, int n_theta)
{
    const double kappa = p->K / p->J, alpha = p->V / p->J, hs = p->T / FA__SUB;
    const fa__zoh z = fa__zoh_make(alpha, hs);
    const double absS = fabs(S), dir = S >= 0 ? 1.0 : -1.0;
    const double b1 = 0.01 * absS, b5 = 0.05 * absS;
    fa__df fa, fb;
    static const double one = 1.0;
    fa__df_init(&fa, c->an, c->n_an, c->n_ad ? c->ad : &one, c->n_ad ? c->n_ad : 1);
    fa__df_init(&fb, c->bn, c->n_bn, c->n_bd ? c->bd : &one, c->n_bd ? c->n_bd : 1);
    double th = 0.0, om = 0.0, q[5] = {0, 0, 0, 0, 0};
    long last1 = -1, last5 = -1, first_in = -1;
    double over = 0.0, peak = 0.0, tail_dev = 0.0;
    int sat = 0;
    /* continuous 1 % settling: last sub-sample point outside the band */
    double t_out = -1.0, d_out = 0.0, t_cross = -1.0;
    int pending = 0;
    for (long k = 0; k < N; k++) {
        if (theta && k < n_theta) theta[k] = th;
        double dev = fabs(th - S);
        if (dev > b1) last1 = k;
        else if (first_in < 0) first_in = k;
        if (dev > b5) last5 = k;
        if (k >= N - N / 10 && dev / (absS > 0 ? absS : 1.0) > tail_dev) tail_dev = dev / (absS > 0 ? absS : 1.0);
        double e = S - fa__df_step(&fb, th);
        double i = fa__df_step(&fa, e);
        if (fabs(i) > peak) peak = fabs(i);
        double ic = i;
        if (clamp && p->i_limit > 0.0 && fabs(i) > p->i_limit) { ic = i > 0 ? p->i_limit : -p->i_limit; sat = 1; }
        double u = ic;
        if (p->delay > 0) {
            u = q[0];
            for (int j = 0; j + 1 < p->delay; j++) q[j] = q[j + 1];
            q[p->delay - 1] = ic;
        }
        for (int s = 0; s < FA__SUB; s++) {
            double t = (double)k * p->T + s * hs;
            double d = fabs(th - S);
            if (d > b1) { t_out = t; d_out = d; pending = 1; }
            else if (pending) { t_cross = t_out + hs * (d_out - b1) / (d_out - d); pending = 0; }
            double o = (th - S) * dir;
            if (o > over) over = o;
            double nth = th + z.phi1 * om + kappa * u * z.phi2;
            om = z.e * om + kappa * u * z.phi1;
            th = nth;
        }
    }
    memset(f, 0, sizeof *f);
    f->step = S;
    f->overshoot_pct = absS > 0 ? 100.0 * over / absS : 0.0;
    f->settling_1pct = last1 < 0 ? 0.0 : last1 >= N - 1 ? -1.0 : (double)(last1 + 1) * p->T;
    f->settling_5pct = last5 < 0 ? 0.0 : last5 >= N - 1 ? -1.0 : (double)(last5 + 1) * p->T;
    f->rise_time = first_in < 0 ? -1.0 : (double)first_in * p->T;
    f->peak_current = peak;
    f->saturates = sat;
    f->horizon = (double)N * p->T;
    if (ts_cont) *ts_cont = pending ? -1.0 : t_cross < 0 ? 0.0 : t_cross;
    if (tail) *tail = tail_dev;
}

double fa_inner_settling_bound(const fa_inner_plant *p, double step);

static int fa__horizon(const fa_inner_plant *p, double step, double hint)
{
    double b = fa_inner_settling_bound(p, step);
    double t = fmax(fmax(b, hint), 25.0 * p->T);
    double n = ceil(8.0 * t / p->T);
    if (!(n < FA__MAX_HORIZON)) n = FA__MAX_HORIZON;
    if (n < 100) n = 100;
    return (int)n;
}

int fa_inner_step_eval(const fa_inner_plant *p, const fa_inner_ctrl *c, double step, double horizon,
                       fa_inner_step_figures *f)
{
    if (!fa__plant_ok(p) || !fa__ctrl_ok(c) || !isfinite(step) || step == 0.0) return -1;
    int N = horizon > 0 ? (int)fmin(ceil(horizon / p->T), 100.0 * FA__MAX_HORIZON) : fa__horizon(p, step, 0.0);
    fa__simulate(p, c, step, N, 1, f, NULL, NULL, NULL, 0);
    f->pole_radius = fa__pole_radius(p, c);
    return 0;
}

int fa_inner_step_response(const fa_inner_plant *p, const fa_inner_ctrl *c, double step, double *theta, int n)
{
    fa_inner_step_figures f;
    if (!fa__plant_ok(p) || !fa__ctrl_ok(c) || !isfinite(step) || n < 1) return -1;
    fa__simulate(p, c, step, n, 1, &f, NULL, NULL, theta, n);
    return 0;
}

/* ---- time-optimal bound ---- */

/* rest-to-rest bang-bang with ±I: accelerate for t1, then brake until ω = 0.  Distance
 * covered and the velocity at the switch. */
typedef struct {
    double kI, alpha;
} fa__bb;

static double fa__bb_vel(const fa__bb *b, double t1)
{
    return b->alpha * t1 < 1e-8 ? b->kI * t1 : b->kI * (-expm1(-b->alpha * t1)) / b->alpha;
}

/* distance while accelerating for t1 from rest */
static double fa__bb_acc_dist(const fa__bb *b, double t1)
{
    double x = b->alpha * t1;
    if (x < 1e-4) return b->kI * t1 * t1 * (0.5 - x / 6.0 + x * x / 24.0);
    return b->kI * (t1 - (-expm1(-x)) / b->alpha) / b->alpha;
}

/* braking from velocity w to rest at full current: time and distance */
static void fa__bb_brake(const fa__bb *b, double w, double *t, double *d)
{
    double r = b->alpha * w / b->kI;
    if (r < 1e-8) { *t = w / b->kI; *d = 0.5 * w * w / b->kI; return; }
    *t = log1p(r) / b->alpha;
    *d = (w - b->kI * *t) / b->alpha;
}

typedef struct {
    const fa__bb *b;
    double target;
} fa__bb_par;

static double fa__bb_f(double t1, void *vp)
{
    const fa__bb_par *q = vp;
    double tb, db;
    fa__bb_brake(q->b, fa__bb_vel(q->b, t1), &tb, &db);
    return fa__bb_acc_dist(q->b, t1) + db - q->target;
}

double fa_inner_settling_bound(const fa_inner_plant *p, double step)
{
    if (!fa__plant_ok(p) || !(fabs(step) > 0.0) || !isfinite(step)) return 0.0;
    double delay = p->delay * p->T;
    if (!(p->i_limit > 0.0)) return delay;
    fa__bb b = {p->K / p->J * p->i_limit, p->V / p->J};
    double S = fabs(step);
    /* the fastest entry into the 1 % band that can still stop inside it: the time-optimal
     * rest-to-rest move to 1.01 S, up to the moment it passes 0.99 S */
    fa__bb_par q = {&b, 1.01 * S};
    double hi = sqrt(S / b.kI);
    while (fa__bb_f(hi, &q) < 0.0 && hi < 1e6) hi *= 2.0;
    gsl_function F = {fa__bb_f, &q};
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (!s) return delay;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    double t1 = hi;
    if (gsl_root_fsolver_set(s, &F, 0.0, hi) == GSL_SUCCESS) {
        for (int it = 0; it < 200; it++) {
            if (gsl_root_fsolver_iterate(s) != GSL_SUCCESS) break;
            double lo = gsl_root_fsolver_x_lower(s), up = gsl_root_fsolver_x_upper(s);
            t1 = gsl_root_fsolver_root(s);
            if (gsl_root_test_interval(lo, up, 0.0, 1e-12) == GSL_SUCCESS) break;
        }
    }
    gsl_set_error_handler(old);
    gsl_root_fsolver_free(s);
    double w1 = fa__bb_vel(&b, t1), tb, db;
    fa__bb_brake(&b, w1, &tb, &db);
    double x1 = fa__bb_acc_dist(&b, t1);
    /* passing 0.99 S: while accelerating, or while braking */
    if (x1 >= 0.99 * S) {
        /* invert the acceleration distance by bisection on [0, t1] */
        double lo = 0.0, up = t1;
        for (int it = 0; it < 200; it++) {
            double m = 0.5 * (lo + up);
            if (fa__bb_acc_dist(&b, m) < 0.99 * S) lo = m; else up = m;
        }
        return delay + up;
    }
    /* braking phase: distance left to stop from θ = 0.99 S is 0.02 S; find the velocity
     * whose braking distance is 0.02 S, then the braking time from w1 down to it */
    double lo = 0.0, up = w1;
    for (int it = 0; it < 200; it++) {
        double m = 0.5 * (lo + up), t, d;
        fa__bb_brake(&b, m, &t, &d);
        if (d < 0.02 * S) lo = m; else up = m;
    }
    double t_rest, d_rest;
    fa__bb_brake(&b, up, &t_rest, &d_rest);
    return delay + t1 + (tb - t_rest);
}

/* ---- the design ---- */

typedef struct {
    const fa_inner_plant *p;
    const fa_inner_design_opts *o;
    int N, n, structure;
    double kT2;
    double i_lim;
} fa__obj_par;

/* x = (u0, u1, beta[, pa, pb]): a(z) = (a0 + a1 z^-1)/(1 - pa z^-1) with a0 = u0/(κT²) and
 * a(1) = u1/(κT²); b(z) = (b0 + b1 z^-1)/(1 - pb z^-1) with b0 = 1 + beta and b(1) = 1.
 * Without the poles (n = 3) this is the paper's a0 + a1 z^-1, 1 + beta (1 - z^-1). */
static void fa__x_to_ctrl(const double *x, int n, double kT2, fa_inner_ctrl *c)
{
    double pa = n > 3 ? x[3] : 0.0, pb = n > 3 ? x[4] : 0.0;
    memset(c, 0, sizeof *c);
    c->an[0] = x[0] / kT2;
    c->an[1] = x[1] * (1.0 - pa) / kT2 - c->an[0];
    c->n_an = 2;
    c->bn[0] = 1.0 + x[2];
    c->bn[1] = -pb - x[2];
    c->n_bn = 2;
    c->ad[0] = c->bd[0] = 1.0;
    c->ad[1] = -pa;
    c->bd[1] = -pb;
    c->n_ad = c->n_bd = n > 3 ? 2 : 1;
}

static double fa__cost(const double *x, const fa__obj_par *q, fa_inner_step_figures *fig)
{
    fa_inner_ctrl c;
    fa_inner_step_figures f;
    double ts, tail;
    const double N = q->N;
    for (int k = 0; k < q->n; k++) if (!isfinite(x[k])) return 1e12;
    if (!(x[1] > 0.0)) return 1e9 + 1e6 * fabs(x[1]);
    if (q->n > 3 && (fabs(x[3]) > 0.95 || fabs(x[4]) > 0.95))
        return 1e9 + 1e6 * (fmax(fabs(x[3]), fabs(x[4])) - 0.95);
    fa__x_to_ctrl(x, q->n, q->kT2, &c);
    double rad = fa__pole_radius(q->p, &c);
    if (!(rad < 1.0)) return 3.0 * N + 100.0 * N * (isfinite(rad) ? rad : 10.0);
    fa__simulate(q->p, &c, q->o->step, q->N, 0, &f, &ts, &tail, NULL, 0);
    if (fig) { *fig = f; fig->pole_radius = rad; }
    double cost = ts < 0 ? 2.0 * N + N * fmin(tail, 10.0) : ts / q->p->T;
    double os = f.overshoot_pct - q->o->max_overshoot_pct;
    if (os > 0) cost += 1e3 * os;   /* 1 % over the bound costs 1000 samples */
    if (q->i_lim > 0 && f.peak_current > q->i_lim) cost += 10.0 * N * (f.peak_current / q->i_lim - 1.0);
    return cost;
}

static double fa__gsl_cost(const gsl_vector *v, void *vp)
{
    const fa__obj_par *q = vp;
    double x[5] = {0, 0, 0, 0, 0};
    for (int k = 0; k < q->n; k++) x[k] = gsl_vector_get(v, (size_t)k);
    return fa__cost(x, q, NULL);
}

/* Nelder-Mead from x with initial steps dx; x is replaced by the minimum */
static double fa__nm(const fa__obj_par *q, double *x, const double *dx, int iters)
{
    const size_t n = (size_t)q->n;
    gsl_multimin_fminimizer *s = gsl_multimin_fminimizer_alloc(gsl_multimin_fminimizer_nmsimplex2, n);
    gsl_vector *xv = gsl_vector_alloc(n), *sv = gsl_vector_alloc(n);
    double best = INFINITY;
    if (!s || !xv || !sv) goto out;
    for (size_t k = 0; k < n; k++) { gsl_vector_set(xv, k, x[k]); gsl_vector_set(sv, k, dx[k]); }
    gsl_multimin_function F = {fa__gsl_cost, n, (void *)q};
    if (gsl_multimin_fminimizer_set(s, &F, xv, sv) != GSL_SUCCESS) goto out;
    for (int it = 0; it < iters; it++) {
        if (gsl_multimin_fminimizer_iterate(s) != GSL_SUCCESS) break;
        if (gsl_multimin_test_size(gsl_multimin_fminimizer_size(s), 1e-7) == GSL_SUCCESS) break;
    }
    best = s->fval;
    for (size_t k = 0; k < n; k++) x[k] = gsl_vector_get(s->x, k);
out:
    if (s) gsl_multimin_fminimizer_free(s);
    if (xv) gsl_vector_free(xv);
    if (sv) gsl_vector_free(sv);
    return best;
}

static double fa__search(fa__obj_par *q, double u0top, double *xb)
{
    static const double f0[] = {0.3, 0.6, 0.95}, rr[] = {0.4, 0.85}, bb[] = {1.0, 4.0, 10.0};
    double best = INFINITY;
    q->n = 3;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 2; j++)
            for (int k = 0; k < 3; k++) {
                double x[5] = {f0[i] * u0top, rr[j] * f0[i] * u0top, bb[k], 0, 0};
                double dx[5] = {0.2 * x[0], 0.2 * x[1], 0.3 * x[2], 0, 0};
                double v = fa__nm(q, x, dx, 600);
                if (v < best) { best = v; memcpy(xb, x, 5 * sizeof *x); }
            }
    if (q->structure == FA_INNER_LEAD && isfinite(best)) {
        /* the lead sections: start from the paper's optimum, both poles free */
        static const double pst[][2] = {{0, 0}, {0.3, 0}, {-0.3, 0}, {0, 0.3}, {0, -0.3}, {0.3, 0.3}};
        double x0[5];
        memcpy(x0, xb, sizeof x0);
        q->n = 5;
        for (size_t k = 0; k < sizeof pst / sizeof pst[0]; k++) {
            double x[5] = {x0[0], x0[1], x0[2], pst[k][0], pst[k][1]};
            double dx[5] = {0.15 * x[0], 0.15 * x[1], 0.2 * x[2] + 0.1, 0.15, 0.15};
            double v = fa__nm(q, x, dx, 1500);
            if (v < best) { best = v; memcpy(xb, x, sizeof x); }
        }
    }
    /* polish from the best point */
    for (int pass = 0; pass < 2 && isfinite(best); pass++) {
        double x[5], dx[5];
        memcpy(x, xb, sizeof x);
        for (int k = 0; k < 5; k++) dx[k] = 0.05 * fabs(x[k]) + (k < 2 ? 1e-9 : 1e-3);
        double v = fa__nm(q, x, dx, 1500);
        if (v <= best) { best = v; memcpy(xb, x, sizeof x); }
    }
    return best;
}

int fa_inner_design(const fa_inner_plant *p, const fa_inner_design_opts *o, fa_inner_design_result *r, char *err,
                    size_t errlen)
{
    memset(r, 0, sizeof *r);
    if (!fa__plant_ok(p)) { snprintf(err, errlen, "the motor (K, J > 0, V >= 0) or the period is invalid"); return -1; }
    if (!(fabs(o->step) > 0.0) || !isfinite(o->step)) { snprintf(err, errlen, "the design step must be non-zero"); return -1; }
    if (!(o->max_overshoot_pct >= 0.0) || !(o->settling_target >= 0.0)) {
        snprintf(err, errlen, "the overshoot bound and the settling target must be >= 0");
        return -1;
    }
    fa__obj_par q;
    q.p = p;
    q.o = o;
    q.structure = o->structure;
    q.kT2 = p->K / p->J * p->T * p->T;
    q.i_lim = p->i_limit;
    q.N = fa__horizon(p, o->step, o->settling_target);
    r->bound = fa_inner_settling_bound(p, o->step);
    /* the first sample after the step commands a0 |step|: a0 <= i_limit / |step| */
    double u0max = p->i_limit > 0 ? q.kT2 * p->i_limit / fabs(o->step) : 1.0;
    double xb[5] = {0, 0, 0, 0, 0};
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    double best = fa__search(&q, fmin(u0max, 1.0), xb);
    gsl_set_error_handler(old);
    if (!isfinite(best) || !(xb[1] > 0.0)) {
        snprintf(err, errlen, "the minimiser found no stable a(z), b(z)");
        return -1;
    }
    fa__x_to_ctrl(xb, q.n, q.kT2, &r->ctrl);
    fa_inner_step_eval(p, &r->ctrl, o->step, q.N * p->T, &r->fig);
    const fa_inner_step_figures *f = &r->fig;
    int os_ok = f->overshoot_pct <= o->max_overshoot_pct + FA_INNER_OVERSHOOT_TOL_PCT;
    int cur_ok = !(p->i_limit > 0) || f->peak_current <= p->i_limit * (1.0 + 1e-6);
    int st_ok = f->settling_1pct >= 0 && (o->settling_target <= 0 || f->settling_1pct <= o->settling_target + 1e-12);
    int stable = f->pole_radius < 1.0;
    const char *form = q.n > 3 ? "first-order lead a(z), b(z)" : "paper's a0 + a1 z^-1, b0 + b1 z^-1";
    r->current_bound = p->i_limit > 0 && f->peak_current >= 0.995 * p->i_limit;
    r->met = os_ok && cur_ok && st_ok && stable;
    int n = snprintf(r->note, sizeof r->note,
                     "%s: 1 %% settling %.4g ms (overshoot %.3g %%, peak %.4g A for %.4g mrad)", form,
                     1e3 * f->settling_1pct, f->overshoot_pct, f->peak_current, 1e3 * o->step);
    if (n < 0 || (size_t)n >= sizeof r->note) return 0;
    if (!r->met) {
        const char *why;
        if (!stable) why = "no stable loop was found";
        else if (!os_ok) why = "the overshoot bound cannot be kept with this structure";
        else if (!cur_ok) why = "the current limit is exceeded";
        else if (o->settling_target > 0 && r->bound > o->settling_target)
            why = "impossible for any controller: with the current limit a time-optimal move cannot even enter the "
                  "1 % band and stop inside it by the target";
        else if (r->current_bound)
            why = "the current limit bounds a0 (the first sample commands a0 times the step), which bounds the speed "
                  "of this structure";
        else why = q.n > 3 ? "not reached by this structure" : "not reached by this structure (design = lead adds a pole to each)";
        snprintf(r->note + n, sizeof r->note - (size_t)n,
                 "; target %.4g ms not reached: %s (time-optimal bound %.4g ms)", 1e3 * o->settling_target, why,
                 1e3 * r->bound);
    } else if (r->current_bound) {
        snprintf(r->note + n, sizeof r->note - (size_t)n, "; the current limit is active (time-optimal bound %.4g ms)",
                 1e3 * r->bound);
    }
    return 0;
}

int fa_inner_figures_warning(const fa_inner_step_figures *g, double accepted_pct, char *buf, size_t len)
{
    if (g->pole_radius >= 1.0) {
        snprintf(buf, len, "the inner loop is unstable (%.4g mrad step: |pole| %.6g >= 1); [inner] design = paper or lead "
                 "designs a(z), b(z) for this motor", 1e3 * g->step, g->pole_radius);
        return 1;
    }
    if (g->overshoot_pct > FA_INNER_WARN_OVERSHOOT_PCT && g->overshoot_pct > accepted_pct) {
        snprintf(buf, len, "the inner loop overshoots (%.4g mrad step: overshoot %.3g %% > %g %%); [inner] design = paper or "
                 "lead designs a(z), b(z) for this motor, or [inner] accept_overshoot = %.3g (%%) keeps them knowingly",
                 1e3 * g->step, g->overshoot_pct, FA_INNER_WARN_OVERSHOOT_PCT, ceil(g->overshoot_pct));
        return 1;
    }
    return 0;
}

void fa_inner_figures_print(FILE *f, const fa_inner_step_figures *g, double i_limit, double accepted_pct)
{
    char w[320];
    char s1[32], s5[32];
    if (g->settling_1pct < 0) snprintf(s1, sizeof s1, "not within %.3g s", g->horizon);
    else snprintf(s1, sizeof s1, "%.4g ms", 1e3 * g->settling_1pct);
    if (g->settling_5pct < 0) snprintf(s5, sizeof s5, "not within %.3g s", g->horizon);
    else snprintf(s5, sizeof s5, "%.4g ms", 1e3 * g->settling_5pct);
    fprintf(f, "  inner-loop step of %.4g mrad (linear loop, friction and coupling compensated):\n", 1e3 * g->step);
    fprintf(f, "    overshoot %.3g %%, settling 1 %% %s, 5 %% %s, peak current %.4g A%s, largest |pole| of M(z) %.6g\n",
            g->overshoot_pct, s1, s5, g->peak_current,
            g->saturates ? " (saturates at the current limit)" : i_limit > 0 ? " (within the limit)" : "", g->pole_radius);
    if (fa_inner_figures_warning(g, accepted_pct, w, sizeof w)) fprintf(f, "  warning: %s\n", w);
    else if (g->overshoot_pct > FA_INNER_WARN_OVERSHOOT_PCT)
        fprintf(f, "  overshoot accepted by the config ([inner] accept_overshoot = %g, in %%)\n", accepted_pct);
}

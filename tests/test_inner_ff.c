/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_inner_ff.c - the feedforward correction for the inner loop (paper §5.2.3, eqs. 53-57,
 * §6.1.2.2): the conditions of eq. 54 (U(1) = 1, U'(1) = 0), C(z) = z^D M^-1 U exactly, the
 * ISE optimum against an independent GSL Brent minimisation over one real pole and against
 * the paper's printed f(z), the lifted M(z) of a multirate loop against a direct simulation,
 * and random motors and controllers. */
#include <check.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_min.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "design/inner_ff.h"
#include "model/discretize.h"

#define NP 220

/* the paper's parabola: 0.2 rad at 8.75 rad/s^2 (eq. 65) from t = 0.05 s, sampled at T */
static void parabola(double T, double *p, int n)
{
    double A = 8.75, L = 0.2, th = sqrt(L / A), t0 = 0.05;
    for (int k = 0; k < n; k++) {
        double t = k * T - t0;
        p[k] = t <= 0 ? 0 : t < th ? 0.5 * A * t * t : t < 2 * th ? L - 0.5 * A * (2 * th - t) * (2 * th - t) : L;
    }
}

static void paper_M(fa_ztf *M)
{
    const double a[2] = {17.442, -2.442}, b[2] = {6.667, -5.667};
    ck_assert_int_eq(fa_inner_loop_ztf(394.8715, 2.209641, a, 2, b, 2, 0.003, 1, M), 0);
}

/* |w^-D M C - U| on the unit circle */
static double check_identity(const fa_inner_ff *o)
{
    double worst = 0.0;
    for (int k = 1; k < 40; k++) {
        double complex z = cexp(I * M_PI * k / 40.0);
        double complex lhs = fa_ztf_eval(&o->Mr, z) * fa_ztf_eval(&o->comp, z) * cpow(z, o->D);
        worst = fmax(worst, cabs(lhs - fa_ztf_eval(&o->U, z)) / fmax(1.0, cabs(fa_ztf_eval(&o->U, z))));
    }
    return worst;
}

/* the SOS cascade equals comp (impulse responses) */
static double check_sos(const fa_inner_ff *o)
{
    fa_sos_state s;
    double u[60] = {1.0}, y[60], worst = 0.0, big = 0.0;
    fa_sos_reset(&o->sos, &s, 0.0);
    fa_ztf_filter(&o->comp, u, y, 60);
    for (int k = 0; k < 60; k++) {
        double v = fa_sos_step(&o->sos, &s, u[k]);
        worst = fmax(worst, fabs(v - y[k]));
        big = fmax(big, fabs(y[k]));
    }
    return worst / big;
}

START_TEST(paper_single_mass)
{
    fa_ztf M;
    paper_M(&M);
    double p[NP];
    parabola(0.003, p, NP);
    fa_inner_ff_problem pr = {&M, 0.003, 1, p, NULL, NP, NULL, NULL, 0.0, -1, NULL, NULL, NULL, NULL, NULL};
    fa_inner_ff o;
    char err[256];
    ck_assert_msg(fa_inner_ff_design(&pr, &o, err, sizeof err) == 0, "%s", err);
    /* eq. 64: D = 2, one zero near -1 (the paper: -0.997744; exact model -0.9977928) */
    ck_assert_int_eq(o.D, 2);
    ck_assert_int_eq(o.n_rho, 1);
    ck_assert_msg(fabs(creal(o.rho[0]) + 0.9977928) < 1e-6, "rho %g", creal(o.rho[0]));
    ck_assert_int_eq(o.fd_order, 2);   /* eq. 56 with the delay removed by the preview: "should have been 2" */
    /* eq. 54 */
    ck_assert_msg(fabs(fa_ztf_deriv_at_1(&o.U, 0) - 1.0) < 1e-12, "U(1) %g", fa_ztf_deriv_at_1(&o.U, 0));
    ck_assert_msg(fabs(fa_ztf_deriv_at_1(&o.U, 1)) < 1e-10, "U'(1) %g", fa_ztf_deriv_at_1(&o.U, 1));
    /* the optimum has its poles at 0: f = 1/(1 - ρ) - ρ/(1 - ρ)... written from the two conditions
     * alone, f = (1 + c) - c z^-1 with c = -ρ/(1 - ρ) the derivative of the ρ factor */
    double c = -creal(o.rho[0]) / (1.0 - creal(o.rho[0]));
    ck_assert_int_eq(o.f.a.deg, 0);
    ck_assert_msg(fabs(o.f.b.c[0] - (1.0 + c)) < 1e-9 && fabs(o.f.b.c[1] + c) < 1e-9, "f = %g %+g z^-1", o.f.b.c[0],
                  o.f.b.c[1]);
    ck_assert_msg(check_identity(&o) < 1e-9, "C != z^D M^-1 U: %g", check_identity(&o));
    ck_assert_msg(check_sos(&o) < 1e-9, "SOS differs from C: %g", check_sos(&o));
    /* the correction removes nearly all of the inner loop's error on the move */
    ck_assert_msg(o.ise < 1e-4 * o.ise_uncompensated, "ISE %g vs %g", o.ise, o.ise_uncompensated);

    /* the paper's printed f(z) = (1.20912 - 0.870105 z^-1)/(1 - 0.661 z^-1): DC gain 1.00004, but
     * it does not meet eq. 54's derivative condition with or without the delay, and its ISE on
     * this move is larger than the design's */
    fa_ztf fp;
    fp.b = fa_poly_from_coeffs((const double[]){1.20912, -0.870105}, 1);
    fp.a = fa_poly_from_coeffs((const double[]){1.0, -0.661}, 1);
    fa_ztf Up = fa_ztf_mul(&o.rho_factor, &fp);
    ck_assert(fabs(fa_ztf_deriv_at_1(&fp, 0) - 1.0) < 1e-4);
    for (int D = 0; D <= 2; D++)
        ck_assert_msg(fabs(fa_ztf_deriv_at_1(&Up, 1) + D) > 0.1, "paper's f meets U'(1) = 0 with D = %d", D);
    ck_assert(fa_inner_ff_ise(&Up, p, NP, 0.003) > 10.0 * o.ise);
}
END_TEST

/* An independent derivation: one real pole q of f (f_d = 1 - q z^-1), the numerator from eq. 54,
 * the ISE minimised by GSL Brent over q in [0, 0.99]: the design's ISE is no larger. */
typedef struct { const fa_ztf *rf; double dPi; const double *p; } brent_ctx;
static double brent_cost(double q, void *v)
{
    const brent_ctx *b = v;
    fa_ztf f;
    /* f(1) = 1: b0 + b1 = 1 - q;  f'(1) = -dPi: (b1 (1 - q) + q (b0 + b1))/(1 - q)^2 = -dPi */
    double s = 1.0 - q, b1 = -q - b->dPi * s, b0 = s - b1;
    f.b = fa_poly_from_coeffs((const double[]){b0, b1}, 1);
    f.a = fa_poly_from_coeffs((const double[]){1.0, -q}, 1);
    fa_ztf U = fa_ztf_mul(b->rf, &f);
    ck_assert(fabs(fa_ztf_deriv_at_1(&U, 1)) < 1e-9);
    return fa_inner_ff_ise(&U, b->p, NP, 0.003);
}

START_TEST(ise_against_brent)
{
    fa_ztf M;
    paper_M(&M);
    double p[NP];
    parabola(0.003, p, NP);
    fa_inner_ff_problem pr = {&M, 0.003, 1, p, NULL, NP, NULL, NULL, 0.0, -1, NULL, NULL, NULL, NULL, NULL};
    fa_inner_ff o;
    char err[256];
    ck_assert_int_eq(fa_inner_ff_design(&pr, &o, err, sizeof err), 0);
    brent_ctx bc = {&o.rho_factor, fa_ztf_deriv_at_1(&o.rho_factor, 1), p};
    gsl_function F = {brent_cost, &bc};
    gsl_min_fminimizer *s = gsl_min_fminimizer_alloc(gsl_min_fminimizer_brent);
    /* the minimum is at the bound q = 0: a bracket needs an interior point lower than both ends,
     * so scan first; the scan also shows the cost rises away from 0 */
    double best = INFINITY, qb = 0;
    for (int k = 0; k <= 99; k++) {
        double v = brent_cost(k / 100.0, &bc);
        if (v < best) { best = v; qb = k / 100.0; }
    }
    if (qb > 0.0 && qb < 0.99) {
        gsl_min_fminimizer_set(s, &F, qb, fmax(0.0, qb - 0.01), qb + 0.01);
        for (int it = 0; it < 100; it++) {
            gsl_min_fminimizer_iterate(s);
            if (gsl_min_test_interval(gsl_min_fminimizer_x_lower(s), gsl_min_fminimizer_x_upper(s), 1e-8, 0) == GSL_SUCCESS)
                break;
        }
        best = fmin(best, gsl_min_fminimizer_f_minimum(s));
    }
    gsl_min_fminimizer_free(s);
    ck_assert_msg(qb == 0.0, "one real pole: optimum at q = %g", qb);
    ck_assert_msg(o.ise <= best * (1.0 + 1e-9), "design ISE %g > independent %g", o.ise, best);
}
END_TEST

/* the loop-ISE path: a "loop" that is M alone (θn = θm, g_n = 1, x = p) gives the open-loop
 * cost through the compensator, so the same f as the closed form */
typedef struct { const fa_ztf *M; const double *p; } mloop;
static double mloop_ise(void *v, const double *u, int n)
{
    const mloop *m = v;
    double y[NP], s = 0.0;
    fa_ztf_filter(m->M, u, y, n);
    for (int k = 0; k < n; k++) s += (m->p[k] - m->p[0] - y[k]) * (m->p[k] - m->p[0] - y[k]);
    return 0.003 * s;
}

static void mloop_err(void *v, const double *u, double *e, int n)
{
    const mloop *m = v;
    double y[NP];
    fa_ztf_filter(m->M, u, y, n);
    for (int k = 0; k < n; k++) e[k] = m->p[k] - m->p[0] - y[k];
}

START_TEST(loop_ise_path)
{
    fa_ztf M;
    paper_M(&M);
    double p[NP];
    parabola(0.003, p, NP);
    mloop ml = {&M, p};
    fa_inner_ff_problem a = {&M, 0.003, 1, p, NULL, NP, NULL, NULL, 0.0, -1, NULL, NULL, NULL, NULL, NULL};
    fa_inner_ff_problem b = {&M, 0.003, 1, p, p, NP, NULL, NULL, 0.0, -1, mloop_ise, &ml, NULL, NULL, NULL};
    fa_inner_ff oa, ob;
    char err[256];
    ck_assert_int_eq(fa_inner_ff_design(&a, &oa, err, sizeof err), 0);
    ck_assert_msg(fa_inner_ff_design(&b, &ob, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(fabs(ob.ise - oa.ise) <= 1e-6 * oa.ise + 1e-15, "ISE %g vs %g", ob.ise, oa.ise);
    ck_assert_msg(fabs(ob.ise_uncompensated - oa.ise_uncompensated) <= 1e-9 * oa.ise_uncompensated, "uncompensated %g vs %g",
                  ob.ise_uncompensated, oa.ise_uncompensated);
    ck_assert_int_eq(ob.f.a.deg, oa.f.a.deg);
    for (int j = 0; j <= oa.f.b.deg; j++) ck_assert(fabs(ob.f.b.c[j] - oa.f.b.c[j]) < 1e-6);
    /* the error sequence given too: the minimisation filters one loop run per candidate instead
     * of running the loop, and finds the same f (the reported figures run the loop itself) */
    fa_inner_ff_problem c = b;
    fa_inner_ff oc;
    c.loop_err = mloop_err;
    ck_assert_msg(fa_inner_ff_design(&c, &oc, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(oc.f.a.deg, ob.f.a.deg);
    for (int j = 0; j <= ob.f.a.deg; j++)
        ck_assert_msg(fabs(oc.f.a.c[j] - ob.f.a.c[j]) < 1e-7, "d%d %.12g vs %.12g", j, oc.f.a.c[j], ob.f.a.c[j]);
    for (int j = 0; j <= ob.f.b.deg; j++) ck_assert(fabs(oc.f.b.c[j] - ob.f.b.c[j]) < 1e-7);
    ck_assert_msg(fabs(oc.ise - ob.ise) <= 1e-9 * ob.ise, "ISE %.12g vs %.12g", oc.ise, ob.ise);
}
END_TEST

/* a loop model that diverges on the move (every u overflows) ranks no f: the design falls back
 * to the feedforward's own error, the f of the closed form, instead of running its simplex to
 * the iteration cap from every start */
static double diverging_ise(void *v, const double *u, int n)
{
    (void)v; (void)u; (void)n;
    return INFINITY;
}

START_TEST(diverging_loop_model)
{
    fa_ztf M;
    paper_M(&M);
    double p[NP];
    parabola(0.003, p, NP);
    fa_inner_ff_problem a = {&M, 0.003, 1, p, NULL, NP, NULL, NULL, 0.0, -1, NULL, NULL, NULL, NULL, NULL};
    fa_inner_ff_problem b = {&M, 0.003, 1, p, p, NP, NULL, NULL, 0.0, -1, diverging_ise, NULL, NULL, NULL, NULL};
    fa_inner_ff oa, ob;
    char err[256];
    ck_assert_int_eq(fa_inner_ff_design(&a, &oa, err, sizeof err), 0);
    ck_assert_msg(fa_inner_ff_design(&b, &ob, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(oa.loop_diverges, 0);
    ck_assert_int_eq(ob.loop_diverges, 1);
    ck_assert_int_eq(ob.minimiser_iter, oa.minimiser_iter);
    ck_assert_int_eq(ob.f.a.deg, oa.f.a.deg);
    for (int j = 0; j <= oa.f.a.deg; j++) ck_assert(ob.f.a.c[j] == oa.f.a.c[j]);
    for (int j = 0; j <= oa.f.b.deg; j++) ck_assert(ob.f.b.c[j] == oa.f.b.c[j]);
    ck_assert(ob.ise == oa.ise);
}
END_TEST

/* a warm start from the f of a nearby move (the sizing's): one simplex start, fewer
 * iterations, the same f to the stop tolerance; on the same move, the same f */
START_TEST(warm_start)
{
    fa_ztf M;
    paper_M(&M);
    double p[NP], q[NP];
    parabola(0.003, p, NP);
    for (int k = 0; k < NP; k++) q[k] = p[k * 49 / 50];   /* the move 2 % slower, sampled alike */
    fa_inner_ff_problem cold = {&M, 0.003, 1, p, NULL, NP, NULL, NULL, 0.0, 2, NULL, NULL, NULL, NULL, NULL};
    fa_inner_ff_problem near = {&M, 0.003, 1, q, NULL, NP, NULL, NULL, 0.0, 2, NULL, NULL, NULL, NULL, NULL};
    fa_inner_ff oc, on, ow;
    char err[256];
    ck_assert_int_eq(fa_inner_ff_design(&cold, &oc, err, sizeof err), 0);
    ck_assert_int_eq(fa_inner_ff_design(&near, &on, err, sizeof err), 0);
    ck_assert_int_eq(oc.starts, 3);
    fa_inner_ff_problem warm = cold;
    warm.warm = &on.f;
    ck_assert_int_eq(fa_inner_ff_design(&warm, &ow, err, sizeof err), 0);
    ck_assert_int_eq(ow.starts, 1);
    ck_assert_msg(ow.minimiser_iter < oc.minimiser_iter / 2, "warm %d iterations, cold %d", ow.minimiser_iter,
                  oc.minimiser_iter);
    ck_assert_int_eq(ow.f.a.deg, oc.f.a.deg);
    for (int j = 0; j <= oc.f.a.deg; j++)
        ck_assert_msg(fabs(ow.f.a.c[j] - oc.f.a.c[j]) < 1e-5, "d%d: warm %.9g cold %.9g", j, ow.f.a.c[j], oc.f.a.c[j]);
    ck_assert_msg(ow.ise <= oc.ise * (1.0 + 1e-6), "warm ISE %.9g cold %.9g", ow.ise, oc.ise);
}
END_TEST

/* the lifted M (θmr held over r inner periods) equals the inner-rate M sampled every r */
START_TEST(lifted_M)
{
    fa_ztf M, Mr;
    paper_M(&M);
    for (int r = 2; r <= 4; r++) {
        ck_assert_int_eq(fa_ztf_lift_hold(&M, r, &Mr), 0);
        int n = 60;
        double uo[60], yo[60], ui[240], yi[240];
        for (int k = 0; k < n; k++) uo[k] = sin(0.3 * k) + (k > 5);
        for (int j = 0; j < n * r; j++) ui[j] = uo[j / r];
        fa_ztf_filter(&Mr, uo, yo, n);
        fa_ztf_filter(&M, ui, yi, n * r);
        for (int k = 0; k < n; k++) ck_assert_msg(fabs(yo[k] - yi[k * r]) < 1e-9, "r %d k %d: %g vs %g", r, k, yo[k], yi[k * r]);
    }
}
END_TEST

/* random motors, controllers, delays and ratios: the conditions and the identity hold, C is
 * stable, and the current bound is met whenever the uncompensated loop meets it */
START_TEST(random_loops)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 9);
    int done = 0;
    for (int trial = 0; trial < 200 && done < 24; trial++) {
        double kj = 50 + 900 * gsl_rng_uniform(rng), vj = 5 * gsl_rng_uniform(rng);
        double T = 0.001 + 0.004 * gsl_rng_uniform(rng);
        int delay = (int)gsl_rng_uniform_int(rng, 2), ratio = 1 + (int)gsl_rng_uniform_int(rng, 3);
        /* a PD-like loop scaled to the motor: a0 + a1 z^-1 on the error, b(1) = 1 */
        double g = (0.05 + 0.3 * gsl_rng_uniform(rng)) / (kj * T * T);
        double a[2] = {g * (1.0 + gsl_rng_uniform(rng)), -g * 0.3 * gsl_rng_uniform(rng)};
        double b0 = 1.0 + 6.0 * gsl_rng_uniform(rng), b[2] = {b0, 1.0 - b0};
        fa_ztf M;
        if (fa_inner_loop_ztf(kj, vj, a, 2, b, 2, T, delay, &M) != 0) continue;
        /* stable loops only */
        fa_poly az = fa_poly_const(0.0);
        az.deg = M.a.deg;
        for (int j = 0; j <= az.deg; j++) az.c[j] = M.a.c[az.deg - j];
        double complex rr[FA_POLY_MAX];
        int nr = fa_poly_roots(&az, rr), stable = nr == az.deg;
        for (int j = 0; j < nr; j++) stable &= cabs(rr[j]) < 0.98;
        if (!stable) continue;
        double p[NP];
        parabola(T * ratio, p, NP);
        fa_inner_ff_problem pr = {&M, T, ratio, p, NULL, NP, NULL, NULL, 0.0, -1, NULL, NULL, NULL, NULL, NULL};
        fa_inner_ff o;
        char err[256];
        ck_assert_msg(fa_inner_ff_design(&pr, &o, err, sizeof err) == 0, "trial %d: %s", trial, err);
        ck_assert_msg(fabs(fa_ztf_deriv_at_1(&o.U, 0) - 1.0) < 1e-9, "trial %d: U(1) %g", trial, fa_ztf_deriv_at_1(&o.U, 0));
        ck_assert_msg(fabs(fa_ztf_deriv_at_1(&o.U, 1)) < 1e-8, "trial %d: U'(1) %g", trial, fa_ztf_deriv_at_1(&o.U, 1));
        ck_assert_msg(check_identity(&o) < 1e-7, "trial %d: identity %g", trial, check_identity(&o));
        ck_assert_msg(check_sos(&o) < 1e-7, "trial %d: sos %g", trial, check_sos(&o));
        ck_assert_msg(o.ise <= o.ise_uncompensated, "trial %d: ISE %g > uncompensated %g", trial, o.ise, o.ise_uncompensated);
        /* C's poles (σ and f's) inside the unit circle */
        fa_poly cz = fa_poly_const(0.0);
        cz.deg = o.comp.a.deg;
        for (int j = 0; j <= cz.deg; j++) cz.c[j] = o.comp.a.c[cz.deg - j];
        int nc = cz.deg > 0 ? fa_poly_roots(&cz, rr) : 0;
        for (int j = 0; j < nc; j++) ck_assert_msg(cabs(rr[j]) < 1.0, "trial %d: C pole %g", trial, cabs(rr[j]));
        done++;
    }
    ck_assert_msg(done >= 12, "only %d random loops", done);
    gsl_rng_free(rng);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("inner_ff");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, paper_single_mass);
    tcase_add_test(tc, ise_against_brent);
    tcase_add_test(tc, lifted_M);
    tcase_add_test(tc, loop_ise_path);
    tcase_add_test(tc, diverging_loop_model);
    tcase_add_test(tc, warm_start);
    tcase_add_test(tc, random_loops);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

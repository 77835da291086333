/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_discretize.c - exact discretisations (eqs. 33-36), Tustin, SOS conversion. */
#include <check.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>

#include "model/discretize.h"

static fa_rat single_mass(void)
{
    const double den[3] = {43.75, 0.06, 1.0};
    fa_rat g;
    g.num = fa_poly_const(43.75);
    g.den = fa_poly_from_coeffs(den, 2);
    return g;
}

/* eq. 63: exact figures tight, the paper's printed ones within 0.5 % */
START_TEST(triangle_hold_single_mass_golden)
{
    fa_rat g = single_mass();
    fa_ztf d;
    ck_assert_int_eq(fa_c2d_triangle(&g, 0.003, &d), 0);
    ck_assert_int_eq(d.b.deg, 2);
    ck_assert_int_eq(d.a.deg, 2);
    double k = d.b.c[0];
    ck_assert_double_eq_tol(k, 6.562076e-5, 5e-12);
    ck_assert_double_eq_tol(d.b.c[1] / k, 3.999741, 2e-6);
    ck_assert_double_eq_tol(d.b.c[2] / k, 0.999910, 2e-6);
    ck_assert_double_eq_tol(d.a.c[1], -1.9994263, 2e-7);
    ck_assert_double_eq_tol(d.a.c[2], 0.9998200, 2e-7);
    /* paper eq. 63 */
    ck_assert_double_eq_tol(k, 0.6583e-4, 0.005 * 0.6583e-4);
    ck_assert_double_eq_tol(d.b.c[1] / k, 3.984848485, 0.005 * 3.984848485);
    ck_assert_double_eq_tol(d.b.c[2] / k, 1.0, 0.005);
    ck_assert_double_eq_tol(d.a.c[1], -1.999423, 0.005 * 1.999423);
    ck_assert_double_eq_tol(d.a.c[2], 0.999817, 0.005);
    /* DC gain is preserved by the exact hold */
    ck_assert_double_eq_tol(fa_ztf_dc(&d), 1.0, 1e-9);
}
END_TEST

/* eq. 64 from the motor model of docs/paper-numbers.md */
START_TEST(inner_loop_single_mass_golden)
{
    const double a[2] = {17.442, -2.442}, b[2] = {6.667, -5.667};
    fa_ztf M;
    ck_assert_int_eq(fa_inner_loop_ztf(394.8715, 2.209641, a, 2, b, 2, 0.003, 1, &M), 0);
    const double den_exact[6] = {1, -1.993393, 1.1995680, 0.0016037, -0.1791294, 0.0244821};
    const double den_paper[6] = {1, -1.993393, 1.199567748, 0.00159364, -0.179119249, 0.0244809};
    ck_assert_int_eq(M.a.deg, 5);
    for (int i = 0; i < 6; i++) {
        ck_assert_double_eq_tol(M.a.c[i], den_exact[i], 2e-6);
        ck_assert_double_eq_tol(M.a.c[i], den_paper[i], 2e-5);
    }
    ck_assert_int_eq(fa_ztf_delay(&M, 1e-12), 2);
    double k = M.b.c[2];
    ck_assert_double_eq_tol(k, 0.0309247, 2e-6);
    /* paper: 0.0309247 z^-2 (1 + 0.857737056 z^-1 - 0.139691015 z^-2) */
    ck_assert_double_eq_tol(M.b.c[3] / k, 0.857737056, 2e-5 / 0.0309247);
    ck_assert_double_eq_tol(M.b.c[4] / k, -0.139691015, 2e-5 / 0.0309247);
    /* zero at -0.99774 (§6.1.1) and DC gain 1 (b(1) = 1) */
    double complex r[4];
    fa_poly nz = fa_poly_from_coeffs(&M.b.c[2], 2);
    ck_assert_int_eq(fa_poly_roots(&nz, r), 2);
    double zneg = creal(r[0]) < creal(r[1]) ? creal(r[0]) : creal(r[1]);
    ck_assert_double_eq_tol(zneg, -1.0 / 0.99779, 1e-4);   /* root in z^-1 */
    ck_assert_double_eq_tol(fa_ztf_dc(&M), 1.0, 1e-9);
}
END_TEST

/* ---- exactness against an independent integration --------------------------- */

typedef struct {
    fa_poly den;         /* monic */
    double u0, du;       /* input on the current segment: u0 + du t */
} ode_ctx;

/* controllable canonical form of 1/den driven by u; the output is C x + D u */
static int ode_rhs(double t, const double x[], double dx[], void *p)
{
    ode_ctx *c = p;
    int n = c->den.deg;
    for (int i = 0; i + 1 < n; i++) dx[i] = x[i + 1];
    double s = c->u0 + c->du * t;
    for (int j = 0; j < n; j++) s -= c->den.c[j] * x[j];
    dx[n - 1] = s;
    return GSL_SUCCESS;
}

/* Response of g to input samples u[k], interpolated by hold (0 = constant, 1 = linear). */
static void simulate(const fa_rat *g, double T, const double *u, double *y, int n, int hold)
{
    ode_ctx c;
    double lead = g->den.c[g->den.deg];
    c.den = fa_poly_scale(&g->den, 1.0 / lead);
    fa_poly num = fa_poly_scale(&g->num, 1.0 / lead);
    int m = c.den.deg;
    double Dft = num.deg == m ? num.c[m] : 0.0;
    double x[FA_POLY_MAX] = {0};
    gsl_odeiv2_system sys = {ode_rhs, NULL, (size_t)m, &c};
    gsl_odeiv2_driver *drv = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_rk8pd, 1e-6 * T,
                                                           1e-14, 1e-14);
    for (int k = 0; k < n; k++) {
        double s = Dft * u[k];
        for (int i = 0; i < m; i++) s += (i <= num.deg ? num.c[i] - Dft * c.den.c[i] : 0.0) * x[i];
        y[k] = s;
        if (k + 1 == n) break;
        c.u0 = u[k];
        c.du = hold ? (u[k + 1] - u[k]) / T : 0.0;
        double t = 0.0;
        gsl_odeiv2_driver_reset(drv);
        ck_assert_int_eq(gsl_odeiv2_driver_apply(drv, &t, T, x), GSL_SUCCESS);
    }
    gsl_odeiv2_driver_free(drv);
}

/* random stable G(s) of the given order, numerator of degree <= order */
static fa_rat random_rat(gsl_rng *r, int order, int proper)
{
    double complex p[FA_POLY_MAX], z[FA_POLY_MAX];
    int k = 0;
    while (k < order) {
        if (k + 1 < order && gsl_rng_uniform(r) < 0.6) {
            double w = 1.0 + 60.0 * gsl_rng_uniform(r), zeta = 0.002 + 0.5 * gsl_rng_uniform(r);
            p[k++] = -zeta * w + I * w * sqrt(1 - zeta * zeta);
            p[k++] = -zeta * w - I * w * sqrt(1 - zeta * zeta);
        } else {
            p[k++] = -(0.5 + 50.0 * gsl_rng_uniform(r));
        }
    }
    int nz = proper ? order : order - 1 - (int)gsl_rng_uniform_int(r, 2);
    if (nz < 0) nz = 0;
    for (int i = 0; i < nz; i++) z[i] = 40.0 * (gsl_rng_uniform(r) - 0.5);
    fa_rat g;
    g.den = fa_poly_from_roots(p, order);
    g.num = fa_poly_from_roots(z, nz);
    g.num = fa_poly_scale(&g.num, 0.5 + gsl_rng_uniform(r));
    return g;
}

static double max_rel_err(const double *a, const double *b, int n)
{
    double m = 0.0, e = 0.0;
    for (int i = 0; i < n; i++) { m = fmax(m, fabs(b[i])); e = fmax(e, fabs(a[i] - b[i])); }
    return e / m;
}

static void exactness(int hold)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    enum { N = 120 };
    double u[N], yd[N], yc[N];
    for (unsigned seed = 1; seed <= 12; seed++) {
        gsl_rng_set(r, seed);
        int order = 1 + (int)gsl_rng_uniform_int(r, 6);
        fa_rat g = random_rat(r, order, seed % 3 == 0);
        double T = seed % 2 ? 0.003 : 0.02;
        for (int i = 0; i < N; i++) u[i] = i < 3 ? 0.0 : gsl_rng_uniform(r) - 0.3;
        fa_ztf d;
        ck_assert_int_eq(hold ? fa_c2d_triangle(&g, T, &d) : fa_c2d_zoh(&g, T, &d), 0);
        fa_ztf_filter(&d, u, yd, N);
        simulate(&g, T, u, yc, N, hold);
        double e = max_rel_err(yd, yc, N);
        ck_assert_msg(e < 1e-9, "seed %u order %d hold %d: rel err %g", seed, order, hold, e);
    }
    gsl_rng_free(r);
}

START_TEST(triangle_hold_exact_for_piecewise_linear) { exactness(1); }
END_TEST

START_TEST(zoh_exact_for_piecewise_constant) { exactness(0); }
END_TEST

/* Tustin of a PD lead: the bilinear map of the pole and zero, and equal DC gain */
START_TEST(tustin_maps_poles_bilinearly)
{
    const double num[2] = {2.0, 0.5}, den[2] = {10.0, 1.0};
    fa_rat g = {fa_poly_from_coeffs(num, 1), fa_poly_from_coeffs(den, 1)};
    fa_ztf d;
    double T = 0.003;
    ck_assert_int_eq(fa_c2d_tustin(&g, T, &d), 0);
    double zp = (1 - 10.0 * T / 2) / (1 + 10.0 * T / 2), zz = (1 - 4.0 * T / 2) / (1 + 4.0 * T / 2);
    ck_assert_double_eq_tol(d.a.c[1], -zp, 1e-14);
    ck_assert_double_eq_tol(d.b.c[1] / d.b.c[0], -zz, 1e-13);
    ck_assert_double_eq_tol(fa_ztf_dc(&d), 0.2, 1e-13);
    /* frequency warping: G(z) at z = e^{jωT} equals G(s) at s = j (2/T) tan(ωT/2) */
    double w = 50.0;
    double complex gz = fa_ztf_eval(&d, cexp(I * w * T));
    double complex gs = fa_rat_eval(&g, I * 2.0 / T * tan(w * T / 2));
    ck_assert_double_eq_tol(cabs(gz - gs), 0.0, 1e-12);
}
END_TEST

static double complex sos_eval(const fa_sos_coeffs *c, double complex z)
{
    double complex w = 1.0 / z, h = c->gain;
    for (int k = 0; k < c->n_sections; k++) {
        const fa_biquad_coeffs *q = &c->sec[k];
        h *= (q->b0 + q->b1 * w + q->b2 * w * w) / (1.0 + q->a1 * w + q->a2 * w * w);
    }
    return h;
}

/* the cascade has the same frequency response and impulse response as b/a */
START_TEST(tf_to_sos_matches_direct_form)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    for (unsigned seed = 1; seed <= 10; seed++) {
        gsl_rng_set(r, seed);
        int order = 1 + (int)gsl_rng_uniform_int(r, 7);
        fa_rat g = random_rat(r, order, seed % 2);
        fa_ztf d;
        ck_assert_int_eq(fa_c2d_zoh(&g, 0.01, &d), 0);   /* has a pure delay when strictly proper */
        fa_sos_coeffs sos;
        ck_assert_int_eq(fa_tf_to_sos(d.b.c, d.b.deg + 1, d.a.c, d.a.deg + 1, &sos), 0);
        ck_assert_int_le(sos.n_sections, (order + 1) / 2 + 1);
        for (int k = 0; k < sos.n_sections; k++) {
            /* every section is stable */
            const fa_biquad_coeffs *q = &sos.sec[k];
            ck_assert(fabs(q->a2) < 1.0 && fabs(q->a1) < 1.0 + q->a2);
        }
        for (int i = 1; i <= 6; i++) {
            double complex z = cexp(I * 0.45 * i);
            double complex h1 = fa_ztf_eval(&d, z), h2 = sos_eval(&sos, z);
            ck_assert_msg(cabs(h1 - h2) <= 1e-9 * cabs(h1) + 1e-15, "seed %u", seed);
        }
        enum { N = 200 };
        double u[N] = {1.0}, y[N];
        fa_ztf_filter(&d, u, y, N);
        fa_sos_state st;
        fa_sos_reset(&sos, &st, 0.0);
        double e = 0.0, m = 0.0;
        for (int k = 0; k < N; k++) {
            double ys = fa_sos_step(&sos, &st, u[k]);
            e = fmax(e, fabs(ys - y[k]));
            m = fmax(m, fabs(y[k]));
        }
        ck_assert_msg(e <= 1e-9 * m, "seed %u impulse err %g", seed, e / m);
    }
    gsl_rng_free(r);
}
END_TEST

/* eq. 64 as SOS: delay handled, DC gain 1 kept, bad input refused */
START_TEST(tf_to_sos_inner_loop_and_errors)
{
    const double a[2] = {17.442, -2.442}, b[2] = {6.667, -5.667};
    fa_ztf M;
    ck_assert_int_eq(fa_inner_loop_ztf(394.8715, 2.209641, a, 2, b, 2, 0.003, 1, &M), 0);
    fa_sos_coeffs sos;
    ck_assert_int_eq(fa_tf_to_sos(M.b.c, M.b.deg + 1, M.a.c, M.a.deg + 1, &sos), 0);
    ck_assert_int_eq(sos.n_sections, 3);
    ck_assert_double_eq_tol(fa_sos_dc_gain(&sos), 1.0, 1e-9);
    const double bb[2] = {1.0, 0.5}, a0[2] = {0.0, 1.0};
    ck_assert_int_eq(fa_tf_to_sos(bb, 2, a0, 2, &sos), -1);
    double big[FA_POLY_MAX + 1];
    for (int i = 0; i <= FA_POLY_MAX; i++) big[i] = 1.0 / (i + 1);
    ck_assert_int_eq(fa_tf_to_sos(big, 20, bb, 2, &sos), -2);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("discretize");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, triangle_hold_single_mass_golden);
    tcase_add_test(tc, inner_loop_single_mass_golden);
    tcase_add_test(tc, triangle_hold_exact_for_piecewise_linear);
    tcase_add_test(tc, zoh_exact_for_piecewise_constant);
    tcase_add_test(tc, tustin_maps_poles_bilinearly);
    tcase_add_test(tc, tf_to_sos_matches_direct_form);
    tcase_add_test(tc, tf_to_sos_inner_loop_and_errors);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_qparabola.c - the quasi-parabolic trajectory (Fig. 25, §5.2.2, §6.2.1.1). */
#include <check.h>
#include <math.h>
#include <stdlib.h>

#include "flexarm/qparabola.h"

/* the paper's two-mass move: -100 -> +100 mrad, 7875 mrad/s^2, 8 648 646 mrad/s^4 */
#define P0 (-0.1)
#define P1 (0.1)
#define ACC 7.875
#define SNAP 8648.646

/* ---- a float instance of the same header, renamed, for the float-vs-double check ---- */
#undef FLEXARM_QPARABOLA_H
#undef FA_R
#undef FA__FABS
#undef FA__SQRT
#define FA_R(x) ((float)(x##f))
#define FA__FABS(x) fabsf(x)
#define FA__SQRT(x) sqrtf(x)
#define fa_real float
#define fa__is_finite fa__is_finite_f
#define fa_traj_sample fa_traj_sample_f
#define fa_qparabola_coeffs fa_qparabola_coeffs_f
#define fa__qp_advance fa__qp_advance_f
#define fa__qp_build fa__qp_build_f
#define fa_qparabola_init fa_qparabola_init_f
#define fa_qparabola_duration fa_qparabola_duration_f
#define fa_qparabola_eval fa_qparabola_eval_f
#define fa_qparabola_breaks fa_qparabola_breaks_f
typedef struct { float pos, vel, acc, jerk, snap; } fa_traj_sample_f;
static inline int fa__is_finite_f(float x) { return isfinite(x) ? 1 : 0; }
#include "flexarm/qparabola.h"
#undef fa_real
#undef fa__is_finite
#undef fa_traj_sample
#undef fa_qparabola_coeffs
#undef fa__qp_advance
#undef fa__qp_build
#undef fa_qparabola_breaks
#undef fa_qparabola_init
#undef fa_qparabola_duration
#undef fa_qparabola_eval
#undef FA_R
#undef FA__FABS
#undef FA__SQRT
#define FA_R(x) ((fa_real)(x))
#define FA__FABS(x) fabs(x)
#define FA__SQRT(x) sqrt(x)
/* ---- end of the float instance ---- */

static fa_qparabola_coeffs paper_move(void)
{
    fa_qparabola_coeffs c;
    ck_assert_int_eq(fa_qparabola_init(&c, 0.0, P0, P1, ACC, SNAP), FA_OK);
    return c;
}

static double level(fa_traj_sample s, int k)
{
    switch (k) {
    case 0: return s.pos;
    case 1: return s.vel;
    case 2: return s.acc;
    case 3: return s.jerk;
    default: return s.snap;
    }
}

START_TEST(paper_move_duration)
{
    fa_qparabola_coeffs c = paper_move();
    double T = fa_qparabola_duration(&c);
    /* t1 = sqrt(A/S), t2 = sqrt(2A/S); the plateau from the distance; independent check below */
    ck_assert_double_eq_tol(T, 0.380029, 2e-6);
    ck_assert(T > 2.0 * sqrt((P1 - P0) / ACC));            /* longer than the parabola (0.3187 s) */
    ck_assert_double_eq(fa_qparabola_eval(&c, T).pos, P1);
    fa_traj_sample e = fa_qparabola_eval(&c, T - 1e-9);
    ck_assert_double_eq_tol(e.pos, P1, 1e-12);
    ck_assert_double_eq_tol(e.vel, 0.0, 1e-9);
    ck_assert_double_eq_tol(e.acc, 0.0, 1e-5);
    /* the paper reads the target as reached at 0.36 s: within 0.06 mrad there */
    double miss = P1 - fa_qparabola_eval(&c, 0.36).pos;
    ck_assert_msg(miss > 0.0 && miss < 6e-5, "miss at 0.36 s = %g rad", miss);
    ck_assert_double_eq(fa_qparabola_eval(&c, -1.0).pos, P0);
    ck_assert_double_eq(fa_qparabola_eval(&c, 5.0).pos, P1);
    /* independent: integrate the snap profile (+S t1, -S t1, 0 tc, -S t2, then mirrored) numerically */
    double t1 = sqrt(ACC / SNAP), t2 = sqrt(2 * ACC / SNAP), tc = T / 2 - 2 * t1 - t2;
    double x = 0, v = 0, a = 0, j = 0;
    const int n = 400000;
    double dt = T / n;
    for (int i = 0; i < n; i++) {
        double tm = (i + 0.5) * dt, u = tm < T / 2 ? tm : T - tm, s;
        if (u < t1) s = SNAP;
        else if (u < 2 * t1) s = -SNAP;
        else if (u < 2 * t1 + tc) s = 0;
        else s = -SNAP;
        if (tm > T / 2) s = -s;
        x += dt * (v + dt * (a / 2 + dt * (j / 6 + dt * s / 24)));
        v += dt * (a + dt * (j / 2 + dt * s / 6));
        a += dt * (j + dt * s / 2);
        j += dt * s;
    }
    /* (the midpoint rule smears each snap jump over one step: O(dt) error, dt ~ 1e-6 s) */
    ck_assert_double_eq_tol(x, P1 - P0, 1e-5);
    ck_assert_double_eq_tol(v, 0.0, 1e-4);
}
END_TEST

START_TEST(continuous_derivatives)
{
    fa_qparabola_coeffs c = paper_move();
    double T = fa_qparabola_duration(&c);
    /* each level is the derivative of the one above (central differences away from snap jumps) */
    const double h = 1e-6;
    const double scale[5] = {P1 - P0, 1.0, ACC, sqrt(2 * ACC * SNAP), SNAP};
    for (int i = 1; i < 2000; i++) {
        double t = T * i / 2000.0 + 1.234e-5;
        int near_knot = 0;
        for (int k = 0; k < 4; k++) {
            if (fabs(t - c.seg_t[k]) < 2 * h || fabs(T - t - c.seg_t[k]) < 2 * h) near_knot = 1;
        }
        if (fabs(t - T / 2) < 2 * h) near_knot = 1;
        fa_traj_sample sp = fa_qparabola_eval(&c, t + h), sm = fa_qparabola_eval(&c, t - h),
                       s0 = fa_qparabola_eval(&c, t);
        for (int k = 0; k < 4; k++) {
            if (k == 3 && near_knot) continue;
            double d = (level(sp, k) - level(sm, k)) / (2 * h);
            ck_assert_msg(fabs(d - level(s0, k + 1)) < 1e-5 * scale[k + 1],
                          "level %d at t = %g: d/dt %g vs %g", k, t, d, level(s0, k + 1));
        }
    }
    /* no jumps up to the jerk at every knot (both halves, the midpoint, start and end) */
    double knots[12];
    int nk = 0;
    for (int k = 0; k < 4; k++) { knots[nk++] = c.seg_t[k]; knots[nk++] = T - c.seg_t[k]; }
    knots[nk++] = T / 2;
    knots[nk++] = T;
    for (int i = 0; i < nk; i++) {
        fa_traj_sample a = fa_qparabola_eval(&c, knots[i] - 1e-10), b = fa_qparabola_eval(&c, knots[i] + 1e-10);
        for (int k = 0; k < 4; k++)
            ck_assert_msg(fabs(level(a, k) - level(b, k)) < 1e-6 * scale[k], "jump in level %d at t = %g (%g)", k,
                          knots[i], level(b, k) - level(a, k));
    }
}
END_TEST

START_TEST(bounded_as_configured)
{
    fa_qparabola_coeffs c = paper_move();
    double T = fa_qparabola_duration(&c), amax = 0, jmax = 0, smax = 0;
    for (int i = 0; i <= 100000; i++) {
        fa_traj_sample s = fa_qparabola_eval(&c, -0.01 + (T + 0.02) * i / 100000.0);
        amax = fmax(amax, fabs(s.acc));
        jmax = fmax(jmax, fabs(s.jerk));
        smax = fmax(smax, fabs(s.snap));
        ck_assert(s.pos >= P0 - 1e-15 && s.pos <= P1 + 1e-15);
        ck_assert(s.vel >= 0.0);
    }
    ck_assert(amax <= ACC * (1 + 1e-12));
    ck_assert(amax > ACC * (1 - 1e-9));                  /* the plateau is reached */
    ck_assert(jmax <= sqrt(2 * ACC * SNAP) * (1 + 1e-9));
    ck_assert(smax <= SNAP);
    ck_assert_double_eq(smax, SNAP);
    /* most of the time it is the parabola: acceleration exactly ±A on the plateaus */
    double tc = T / 2 - 2 * sqrt(ACC / SNAP) - sqrt(2 * ACC / SNAP);
    ck_assert(tc > 0.0);
    ck_assert_double_eq_tol(fa_qparabola_eval(&c, T / 2 - sqrt(2 * ACC / SNAP) - tc / 2).acc, ACC, 1e-12);
    ck_assert_double_eq_tol(fa_qparabola_eval(&c, T / 2 + sqrt(2 * ACC / SNAP) + tc / 2).acc, -ACC, 1e-12);
}
END_TEST

START_TEST(symmetric)
{
    fa_qparabola_coeffs c = paper_move(), m;
    double T = fa_qparabola_duration(&c);
    ck_assert_int_eq(fa_qparabola_init(&m, 1.0, P1, P0, ACC, SNAP), FA_OK);   /* the reverse move, later */
    ck_assert_double_eq_tol(fa_qparabola_duration(&m), T, 1e-15);
    for (int i = 0; i <= 500; i++) {
        double t = T * i / 500.0;
        fa_traj_sample a = fa_qparabola_eval(&c, t), b = fa_qparabola_eval(&c, T - t), r = fa_qparabola_eval(&m, 1.0 + t);
        ck_assert_double_eq_tol(a.pos + b.pos, P0 + P1, 1e-15);
        ck_assert_double_eq_tol(a.vel, b.vel, 1e-12);
        ck_assert_double_eq_tol(a.acc, -b.acc, 1e-9);
        ck_assert_double_eq_tol(a.jerk, b.jerk, 1e-6);
        ck_assert_double_eq_tol(r.pos, -a.pos, 1e-15);
        ck_assert_double_eq_tol(r.vel, -a.vel, 1e-15);
        ck_assert_double_eq_tol(r.acc, -a.acc, 1e-12);
    }
}
END_TEST

START_TEST(short_move_lowers_peak)
{
    /* 1 mrad is too short for the plateau: peak below A, bounds kept, end reached */
    fa_qparabola_coeffs c;
    ck_assert_int_eq(fa_qparabola_init(&c, 0.0, 0.0, 0.001, ACC, SNAP), FA_OK);
    double T = fa_qparabola_duration(&c), amax = 0, smax = 0;
    ck_assert(c.acc_peak < ACC);
    for (int i = 0; i <= 20000; i++) {
        fa_traj_sample s = fa_qparabola_eval(&c, T * i / 20000.0);
        amax = fmax(amax, fabs(s.acc));
        smax = fmax(smax, fabs(s.snap));
    }
    ck_assert(amax <= c.acc_peak * (1 + 1e-12));
    ck_assert(smax <= SNAP);
    ck_assert_double_eq_tol(fa_qparabola_eval(&c, T * (1 - 1e-9)).pos, 0.001, 1e-12);
    ck_assert_double_eq_tol(fa_qparabola_eval(&c, T / 2).pos, 0.0005, 1e-15);
    /* distance ∝ A'^2/S with tc = 0: four times the distance doubles the peak */
    fa_qparabola_coeffs c4;
    ck_assert_int_eq(fa_qparabola_init(&c4, 0.0, 0.0, 0.004, ACC, SNAP), FA_OK);
    ck_assert_double_eq_tol(c4.acc_peak, 2 * c.acc_peak, 1e-12);
}
END_TEST

START_TEST(degenerate_and_invalid)
{
    fa_qparabola_coeffs c;
    ck_assert_int_eq(fa_qparabola_init(&c, 0.0, 0.3, 0.3, ACC, SNAP), FA_OK);
    ck_assert_double_eq(fa_qparabola_duration(&c), 0.0);
    fa_traj_sample s = fa_qparabola_eval(&c, 0.1);
    ck_assert_double_eq(s.pos, 0.3);
    ck_assert_double_eq(s.vel, 0.0);
    ck_assert_int_eq(fa_qparabola_init(&c, 0.0, 0.0, 1.0, 0.0, SNAP), FA_EINVAL);
    ck_assert_int_eq(fa_qparabola_init(&c, 0.0, 0.0, 1.0, ACC, -1.0), FA_EINVAL);
    ck_assert_int_eq(fa_qparabola_init(&c, 0.0, NAN, 1.0, ACC, SNAP), FA_EINVAL);
    ck_assert_int_eq(fa_qparabola_init(&c, INFINITY, 0.0, 1.0, ACC, SNAP), FA_EINVAL);
    c = paper_move();
    ck_assert_double_eq(fa_qparabola_eval(&c, NAN).pos, P0);   /* a NaN time holds the start */
}
END_TEST

START_TEST(float_matches_double)
{
    fa_qparabola_coeffs c = paper_move();
    fa_qparabola_coeffs_f cf;
    ck_assert_int_eq(fa_qparabola_init_f(&cf, 0.0f, -0.1f, 0.1f, 7.875f, 8648.646f), FA_OK);
    double T = fa_qparabola_duration(&c);
    ck_assert_double_eq_tol(fa_qparabola_duration_f(&cf), T, 1e-6);
    for (int i = 0; i <= 1000; i++) {
        double t = T * i / 1000.0;
        fa_traj_sample d = fa_qparabola_eval(&c, t);
        fa_traj_sample_f f = fa_qparabola_eval_f(&cf, (float)t);
        ck_assert_msg(fabs(f.pos - d.pos) < 2e-6, "pos at %g: %g vs %g", t, (double)f.pos, d.pos);
        ck_assert_msg(fabs(f.vel - d.vel) < 1e-4, "vel at %g", t);
        ck_assert_msg(fabs(f.acc - d.acc) < 2e-2, "acc at %g: %g vs %g", t, (double)f.acc, d.acc);
    }
    ck_assert_float_eq(fa_qparabola_eval_f(&cf, 1.0f).pos, 0.1f);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("qparabola");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, paper_move_duration);
    tcase_add_test(tc, continuous_derivatives);
    tcase_add_test(tc, bounded_as_configured);
    tcase_add_test(tc, symmetric);
    tcase_add_test(tc, short_move_lowers_peak);
    tcase_add_test(tc, degenerate_and_invalid);
    tcase_add_test(tc, float_matches_double);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

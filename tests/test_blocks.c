/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_blocks.c - header blocks against their analytic responses: SOS cascades, PID
 * (anti-windup, bumpless reset), parabolic trajectory, inner-loop logic, scheme-1 step. */
#include <check.h>
#include <math.h>
#include <stdlib.h>

#include "flexarm/filter.h"
#include "flexarm/inner.h"
#include "flexarm/pid.h"
#include "flexarm/scheme1.h"
#include "flexarm/trajectory.h"

/* First-order section y = 0.2 x + 0.8 y[-1]: step response 1 - 0.8^(k+1). */
START_TEST(test_first_order_step)
{
    fa_sos_coeffs c;
    fa_sos_state s;
    ck_assert_int_eq(fa_sos_init(&c, 1.0), FA_OK);
    ck_assert_int_eq(fa_sos_set_section(&c, 0, 0.2, 0.0, 0.0, -0.8, 0.0), FA_OK);
    fa_sos_reset(&c, &s, 0.0);
    for (int k = 0; k < 200; k++) {
        double y = fa_sos_step(&c, &s, 1.0);
        ck_assert_double_eq_tol(y, 1.0 - pow(0.8, k + 1), 1e-14);
    }
}
END_TEST

/* Resonant biquad with poles r e^{±jw}: impulse response r^k sin((k+1)w)/sin(w). */
START_TEST(test_biquad_impulse)
{
    double r = 0.999, w = 0.02;
    fa_sos_coeffs c;
    fa_sos_state s;
    fa_sos_init(&c, 1.0);
    fa_sos_set_section(&c, 0, 1.0, 0.0, 0.0, -2 * r * cos(w), r * r);
    fa_sos_reset(&c, &s, 0.0);
    for (int k = 0; k < 5000; k++) {
        double y = fa_sos_step(&c, &s, k == 0 ? 1.0 : 0.0);
        ck_assert_double_eq_tol(y, pow(r, k) * sin((k + 1) * w) / sin(w), 1e-9);
    }
}
END_TEST

/* A cascade equals the product: two first-order sections vs their convolution. */
START_TEST(test_cascade_product_and_dc)
{
    fa_sos_coeffs c;
    fa_sos_state s;
    fa_sos_init(&c, 2.0);
    fa_sos_set_section(&c, 0, 1.0, -0.5, 0.0, -0.9, 0.0);
    fa_sos_set_section(&c, 1, 0.3, 0.0, 0.0, -0.7, 0.0);
    ck_assert_double_eq_tol(fa_sos_dc_gain(&c), 2.0 * (0.5 / 0.1) * (0.3 / 0.3), 1e-12);
    /* steady state seeding: a constant input gives a constant output from the first step */
    fa_sos_reset(&c, &s, 1.5);
    for (int k = 0; k < 10; k++) ck_assert_double_eq_tol(fa_sos_step(&c, &s, 1.5), 1.5 * fa_sos_dc_gain(&c), 1e-12);
}
END_TEST

START_TEST(test_sos_nan_holds)
{
    fa_sos_coeffs c;
    fa_sos_state s;
    fa_sos_init(&c, 1.0);
    fa_sos_set_section(&c, 0, 0.2, 0.0, 0.0, -0.8, 0.0);
    fa_sos_reset(&c, &s, 0.0);
    double y1 = fa_sos_step(&c, &s, 1.0);
    ck_assert_double_eq(fa_sos_step(&c, &s, NAN), y1);
    ck_assert_double_eq(fa_sos_step(&c, &s, INFINITY), y1);
    ck_assert_uint_eq(s.bad_inputs, 2);
    /* the state was untouched: the next good sample continues the step response */
    ck_assert_double_eq_tol(fa_sos_step(&c, &s, 1.0), 1.0 - 0.8 * 0.8, 1e-14);
    ck_assert_int_eq(fa_sos_set_section(&c, 1, NAN, 0, 0, 0, 0), FA_EINVAL);
}
END_TEST

/* PI on a constant error: u = kp e + ki T e (k+1). */
START_TEST(test_pid_ramp)
{
    fa_pid_coeffs c;
    fa_pid_state s;
    ck_assert_int_eq(fa_pid_init(&c, 2.0, 10.0, 0.0, 0.0, 0.01, -100, 100, FA_AW_NONE, 0), FA_OK);
    fa_pid_reset(&c, &s, 0.0, 0.0);
    for (int k = 0; k < 50; k++) ck_assert_double_eq_tol(fa_pid_step(&c, &s, 0.5), 2.0 * 0.5 + 10.0 * 0.01 * 0.5 * (k + 1), 1e-12);
}
END_TEST

/* Derivative with filter: D[k] on a unit error step = kd/(tf+T) a^k. */
START_TEST(test_pid_derivative_filter)
{
    double T = 0.003, tf = 0.01, kd = 0.5, a = tf / (tf + T);
    fa_pid_coeffs c;
    fa_pid_state s;
    fa_pid_init(&c, 0.0, 0.0, kd, tf, T, -1e9, 1e9, FA_AW_NONE, 0);
    fa_pid_reset(&c, &s, 0.0, 0.0);
    for (int k = 0; k < 30; k++) ck_assert_double_eq_tol(fa_pid_step(&c, &s, 1.0), kd / (tf + T) * pow(a, k), 1e-12);
}
END_TEST

/* Anti-windup: after a long saturation, the conditional-integration and back-calculation
 * PIDs leave saturation as soon as the error changes sign; the plain one stays stuck. */
static int steps_to_leave_saturation(fa_antiwindup aw)
{
    fa_pid_coeffs c;
    fa_pid_state s;
    fa_pid_init(&c, 1.0, 5.0, 0.0, 0.0, 0.01, -1.0, 1.0, aw, 50.0);
    fa_pid_reset(&c, &s, 0.0, 0.0);
    for (int k = 0; k < 1000; k++) fa_pid_step(&c, &s, 2.0);   /* saturated at +1 for 10 s */
    for (int k = 0; k < 100000; k++)
        if (fa_pid_step(&c, &s, -0.5) < 1.0) return k;
    return 100000;
}

START_TEST(test_pid_antiwindup)
{
    int none = steps_to_leave_saturation(FA_AW_NONE);
    int cond = steps_to_leave_saturation(FA_AW_CONDITIONAL);
    int back = steps_to_leave_saturation(FA_AW_BACK_CALC);
    ck_assert_int_le(cond, 1);
    ck_assert_int_le(back, 2);
    /* the unprotected integral holds ~ 5*0.01*2*1000 = 100 and unwinds at 0.025 per step */
    ck_assert_int_gt(none, 3000);
}
END_TEST

START_TEST(test_pid_bumpless_reset)
{
    fa_pid_coeffs c;
    fa_pid_state s;
    fa_pid_init(&c, 3.0, 7.0, 0.1, 0.0, 0.005, -10, 10, FA_AW_CONDITIONAL, 0);
    fa_pid_reset(&c, &s, 1.25, 0.2);
    ck_assert_double_eq_tol(fa_pid_step(&c, &s, 0.2), 1.25, 1e-12);
    ck_assert_int_eq(fa_pid_init(&c, 1, 0, 0, 0, 0.0, -1, 1, FA_AW_NONE, 0), FA_EINVAL);
    ck_assert_int_eq(fa_pid_init(&c, 1, 0, 0, 0, 0.01, 1, -1, FA_AW_NONE, 0), FA_EINVAL);
}
END_TEST

/* Parabola: ends at t0 + 2 sqrt(D/A), |acc| = A throughout, continuous position and velocity. */
START_TEST(test_parabola)
{
    fa_parabola_coeffs c;
    double D = 0.2, A = 8.75, t0 = 0.05, tf = 2 * sqrt(D / A);
    ck_assert_int_eq(fa_parabola_init(&c, t0, -0.1, 0.1, A), FA_OK);
    ck_assert_double_eq_tol(fa_parabola_duration(&c), tf, 1e-15);
    fa_traj_sample prev = fa_parabola_eval(&c, 0.0);
    for (int k = 1; k <= 10000; k++) {
        double t = k * 1e-4;
        fa_traj_sample p = fa_parabola_eval(&c, t);
        ck_assert(fabs(p.acc) <= A);
        ck_assert(fabs(p.pos - prev.pos) <= A * tf / 2 * 1e-4 + 1e-12);   /* |v| <= A tf/2 */
        ck_assert(fabs(p.vel - prev.vel) <= A * 1e-4 + 1e-12);
        if (t > t0 + 1e-9 && t < t0 + tf - 1e-9) ck_assert_double_eq(fabs(p.acc), A);
        prev = p;
    }
    fa_traj_sample mid = fa_parabola_eval(&c, t0 + tf / 2);
    ck_assert_double_eq_tol(mid.pos, 0.0, 1e-12);
    ck_assert_double_eq_tol(mid.vel, A * tf / 2, 1e-12);
    fa_traj_sample end = fa_parabola_eval(&c, t0 + tf);
    ck_assert_double_eq_tol(end.pos, 0.1, 1e-15);
    ck_assert_double_eq_tol(end.vel, 0.0, 1e-15);
    ck_assert_int_eq(fa_parabola_init(&c, 0, 0, 1, -1.0), FA_EINVAL);
}
END_TEST

static void paper_inner(fa_inner_coeffs *c)
{
    const fa_real an[3] = {17.442, -2.442, 0}, bn[3] = {6.667, -5.667, 0}, d[2] = {0, 0};
    ck_assert_int_eq(fa_inner_loop_init(c, an, d, bn, d, 0.112985), FA_OK);
}

/* The difference equation of eq. 22 by hand for three samples. */
START_TEST(test_inner_difference_equation)
{
    fa_inner_coeffs c;
    fa_inner_state s;
    paper_inner(&c);
    fa_inner_loop_reset(&c, &s, 0.0);
    double th[] = {0.0, 0.001, 0.004}, ref = 0.2, bprev = 0.0, eprev = 0.0, mprev = 0.0;
    for (int k = 0; k < 3; k++) {
        double b = 6.667 * th[k] - 5.667 * mprev;
        double e = ref - b;
        double i = 17.442 * e - 2.442 * eprev;
        ck_assert_double_eq_tol(fa_inner_loop_step(&c, &s, ref, th[k], NULL), i, 1e-12);
        (void)bprev;
        eprev = e;
        mprev = th[k];
    }
}
END_TEST

/* Coulomb sign: backward difference above the limit, the position error below it. */
START_TEST(test_inner_coulomb_sign_rule)
{
    fa_inner_coeffs c;
    paper_inner(&c);
    c.sign_limit = 0.002;
    ck_assert_double_eq(fa_inner_coulomb_sign(&c, 0.003, -1.0), 1.0);    /* moving up fast */
    ck_assert_double_eq(fa_inner_coulomb_sign(&c, -0.0025, 1.0), -1.0);
    ck_assert_double_eq(fa_inner_coulomb_sign(&c, 0.001, -0.01), -1.0);  /* slow: error decides */
    ck_assert_double_eq(fa_inner_coulomb_sign(&c, 0.0, 0.01), 1.0);
    ck_assert_double_eq(fa_inner_coulomb_sign(&c, 0.0, 0.0), 0.0);
    c.sign_limit = 0.0;
    ck_assert_double_eq(fa_inner_coulomb_sign(&c, 1e-9, -1.0), 1.0);
}
END_TEST

/* Compensation current: (Ĉt + Ĉf sign)/K, asymmetric Coulomb, constant and exact decoupling. */
START_TEST(test_inner_compensation)
{
    fa_inner_coeffs c;
    fa_inner_state s;
    paper_inner(&c);
    c.coulomb_pos_A = 0.161;
    c.coulomb_neg_A = 0.152;
    c.decoupling = FA_DECOUPLE_CONSTANT;
    c.c0 = 0.0761519;
    c.n_masses = 1;
    fa_real tip[1] = {0.0};
    fa_inner_loop_reset(&c, &s, 0.2);
    fa_inner_loop_step(&c, &s, 0.21, 0.2, tip);            /* at rest, error > 0 */
    ck_assert_double_eq_tol(s.i_comp, 0.0761519 * 0.2 / 0.112985 + 0.161, 1e-12);
    fa_inner_loop_step(&c, &s, 0.19, 0.2, tip);
    ck_assert_double_eq_tol(s.i_comp, 0.0761519 * 0.2 / 0.112985 - 0.152, 1e-12);
    /* exact decoupling, two masses: C_t = -6.159 θ1 + 2.053 θ2 + 4.106 θm (eq. 30, lb·in) */
    c.decoupling = FA_DECOUPLE_EXACT;
    c.n_masses = 2;
    c.H[0] = -6.159; c.H[1] = 2.053; c.h = 4.106;
    fa_real th2[2] = {0.05, 0.02};
    ck_assert_double_eq_tol(fa_inner_coupling_estimate(&c, 0.1, th2), -6.159 * 0.05 + 2.053 * 0.02 + 4.106 * 0.1, 1e-12);
}
END_TEST

START_TEST(test_inner_nan_and_clamp)
{
    fa_inner_coeffs c;
    fa_inner_state s;
    paper_inner(&c);
    c.i_limit = 6.0;
    fa_inner_loop_reset(&c, &s, 0.0);
    double i1 = fa_inner_loop_step(&c, &s, 1.0, 0.0, NULL);   /* 17.442 A demanded */
    ck_assert_double_eq(i1, 6.0);
    ck_assert_double_eq(fa_inner_loop_step(&c, &s, NAN, 0.0, NULL), 6.0);
    ck_assert_double_eq(fa_inner_loop_step(&c, &s, 1.0, INFINITY, NULL), 6.0);
    ck_assert_uint_eq(s.bad_inputs, 2);
}
END_TEST

/* Scheme 1 with R(z) as SOS: θmr = ff + R(z) e. */
START_TEST(test_scheme1_step)
{
    fa_scheme1_coeffs c;
    fa_scheme1_state s;
    c.kind = FA_R_SOS;
    fa_sos_init(&c.r, 100.0);
    fa_sos_set_section(&c.r, 0, 1.0, -0.98, 0.0, -1.0, 0.0);
    fa_sos_set_section(&c.r, 1, 1.0, -0.99, 0.0, -0.61, 0.0);
    fa_scheme1_reset(&c, &s);
    /* direct form of the same R(z) = 100 (1 - 1.97 z^-1 + 0.9702 z^-2)/(1 - 1.61 z^-1 + 0.61 z^-2) */
    double e[6] = {0.01, 0.008, 0.005, 0.001, -0.002, 0.0}, y[6];
    for (int k = 0; k < 6; k++) {
        double ek1 = k > 0 ? e[k - 1] : 0, ek2 = k > 1 ? e[k - 2] : 0, yk1 = k > 0 ? y[k - 1] : 0, yk2 = k > 1 ? y[k - 2] : 0;
        y[k] = 100 * (e[k] - 1.97 * ek1 + 0.9702 * ek2) + 1.61 * yk1 - 0.61 * yk2;
        ck_assert_double_eq_tol(fa_scheme1_step(&c, &s, 0.5, e[k], 0.0), 0.5 + y[k], 1e-10);
    }
}
END_TEST

int main(void)
{
    Suite *su = suite_create("blocks");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_first_order_step);
    tcase_add_test(tc, test_biquad_impulse);
    tcase_add_test(tc, test_cascade_product_and_dc);
    tcase_add_test(tc, test_sos_nan_holds);
    tcase_add_test(tc, test_pid_ramp);
    tcase_add_test(tc, test_pid_derivative_filter);
    tcase_add_test(tc, test_pid_antiwindup);
    tcase_add_test(tc, test_pid_bumpless_reset);
    tcase_add_test(tc, test_parabola);
    tcase_add_test(tc, test_inner_difference_equation);
    tcase_add_test(tc, test_inner_coulomb_sign_rule);
    tcase_add_test(tc, test_inner_compensation);
    tcase_add_test(tc, test_inner_nan_and_clamp);
    tcase_add_test(tc, test_scheme1_step);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_lqr.c - continuous LQR (eq. 58) and the scheme-3 state model (eq. 59). */
#include <check.h>
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "flexarm/state_feedback.h"
#include "design/lqr.h"

static fa_beam two_mass(void)
{
    fa_beam b;
    memset(&b, 0, sizeof b);
    b.n = 2;
    b.M[0][0] = b.M[1][1] = 0.12136;
    b.A[0][0] = -176.6032; b.A[0][1] = 110.377;
    b.A[1][0] = 27.59425;  b.A[1][1] = -22.0754;
    b.B[0] = 66.2262; b.B[1] = -5.51885;
    return b;
}

/* every expected pole has a computed pole within tol */
static void assert_poles(const double complex *got, int n, const double complex *want, int nw, double tol)
{
    for (int i = 0; i < nw; i++) {
        double best = INFINITY;
        for (int j = 0; j < n; j++) best = fmin(best, cabs(got[j] - want[i]));
        ck_assert_msg(best < tol, "pole %g%+gj missing (closest %g away)", creal(want[i]), cimag(want[i]), best);
    }
}

START_TEST(two_mass_golden)
{
    fa_beam b = two_mass();
    double R1[16] = {0};
    R1[0] = 1.0; R1[5] = 2.0;
    double lam[4], res = 1.0;
    double complex poles[4];
    char err[160] = "";
    ck_assert_msg(fa_scheme3_lqr(&b, R1, 1.0, lam, poles, &res, err, sizeof err) == 0, "%s", err);
    const double want[4] = {0.4428055, 0.5571945, 0.0533503, 0.1828296};
    for (int i = 0; i < 4; i++) ck_assert_double_eq_tol(lam[i], want[i], 1e-4);
    const double complex wp[4] = {-3.78957 + 7.37492 * I, -3.78957 - 7.37492 * I, -6.60996 + 40.50635 * I,
                                  -6.60996 - 40.50635 * I};
    assert_poles(poles, 4, wp, 4, 1e-3);
    ck_assert_msg(res < 1e-9, "residual %g", res);
    /* the static gain is exactly 1 from Θr to the tip: Λ1 sums to 1 (rows of 𝒜 sum to -ℬ) */
    ck_assert_double_eq_tol(lam[0] + lam[1], 1.0, 1e-7);
}
END_TEST

START_TEST(paper_rounded_gain_poles)
{
    /* the paper's printed Λ (eq. 71) places its own, slightly different poles (docs/paper-numbers.md) */
    fa_beam b = two_mass();
    double A[16], B[4];
    ck_assert_int_eq(fa_scheme3_model(&b, A, B, NULL, 0), 0);
    const double K[4] = {0.4428, 0.5572, 0.0534, 0.1828};
    double complex p[4];
    ck_assert_int_eq(fa_state_fb_poles(4, 1, A, B, K, p, NULL, 0), 0);
    const double complex wp[4] = {-3.7898 + 7.3754 * I, -3.7898 - 7.3754 * I, -6.6239 + 40.5012 * I,
                                  -6.6239 - 40.5012 * I};
    assert_poles(p, 4, wp, 4, 2e-3);
}
END_TEST

START_TEST(model_structure)
{
    fa_beam b = two_mass();
    b.tip_damping = 0.5;
    double A[16], B[4];
    ck_assert_int_eq(fa_scheme3_model(&b, A, B, NULL, 0), 0);
    /* [0 I; M^-1 𝒜, damping on θ'_n] and [0; M^-1 ℬ] */
    ck_assert_double_eq(A[0 * 4 + 2], 1.0);
    ck_assert_double_eq(A[1 * 4 + 3], 1.0);
    ck_assert_double_eq_tol(A[2 * 4 + 0], -176.6032 / 0.12136, 1e-9);
    ck_assert_double_eq_tol(A[3 * 4 + 1], -22.0754 / 0.12136, 1e-9);
    ck_assert_double_eq_tol(A[3 * 4 + 3], -0.5, 1e-12);
    ck_assert_double_eq(A[2 * 4 + 3], 0.0);
    ck_assert_double_eq_tol(B[2], 66.2262 / 0.12136, 1e-9);
    ck_assert_double_eq(B[0], 0.0);
    /* open loop undamped: ±jω1, ±jω2 with ω1 = 6.014029, ω2 = 40.011656 */
    b.tip_damping = 0.0;
    ck_assert_int_eq(fa_scheme3_model(&b, A, B, NULL, 0), 0);
    const double K0[4] = {0, 0, 0, 0};
    double complex p[4];
    ck_assert_int_eq(fa_state_fb_poles(4, 1, A, B, K0, p, NULL, 0), 0);
    const double complex wp[4] = {6.014029 * I, -6.014029 * I, 40.011656 * I, -40.011656 * I};
    assert_poles(p, 4, wp, 4, 1e-5);
}
END_TEST

START_TEST(double_integrator_closed_form)
{
    const double A[4] = {0, 1, 0, 0}, B[2] = {0, 1};
    const double cases[][3] = {{1, 0, 1}, {4, 1, 0.5}, {100, 3, 2}, {1e-2, 1e2, 1e-3}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        double q1 = cases[c][0], q2 = cases[c][1], r = cases[c][2];
        double Q[4] = {q1, 0, 0, q2}, K[2], P[4], res;
        double complex p[2];
        char err[160] = "";
        ck_assert_msg(fa_lqr_solve(2, 1, A, B, Q, &r, K, P, p, &res, err, sizeof err) == 0, "%s", err);
        ck_assert_double_eq_tol(K[0], sqrt(q1 / r), 1e-9 * (1 + sqrt(q1 / r)));
        ck_assert_double_eq_tol(K[1], sqrt(q2 / r + 2 * sqrt(q1 / r)), 1e-9 * (1 + K[1]));
        ck_assert_msg(res < 1e-12, "residual %g", res);
        ck_assert(creal(p[0]) < 0 && creal(p[1]) < 0);
    }
}
END_TEST

START_TEST(gain_is_optimal)
{
    /* perturbing the optimal gain raises the cost x0' P_K x0, P_K from the closed-loop Lyapunov equation */
    fa_beam b = two_mass();
    double A[16], B[4], Q[16] = {0}, K[4], P[16], R = 1.0;
    Q[0] = 1; Q[5] = 2;
    ck_assert_int_eq(fa_scheme3_model(&b, A, B, NULL, 0), 0);
    ck_assert_int_eq(fa_lqr_solve(4, 1, A, B, Q, &R, K, P, NULL, NULL, NULL, 0), 0);
    const double x0[4] = {0.1, -0.05, 0.3, 0.2};
    double cost[9];
    for (int k = -1; k < 8; k++) {
        double Kp[4], Acl[16], Qk[16], X[16];
        memcpy(Kp, K, sizeof Kp);
        if (k >= 0) Kp[k / 2] *= (k % 2) ? 0.98 : 1.02;
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++) {
                Acl[i * 4 + j] = A[i * 4 + j] - B[i] * Kp[j];
                Qk[i * 4 + j] = Q[i * 4 + j] + Kp[i] * R * Kp[j];
            }
        ck_assert_int_eq(fa_lyap_solve(4, Acl, Qk, X, NULL, 0), 0);
        double J = 0;
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 4; j++) J += x0[i] * X[i * 4 + j] * x0[j];
        cost[k + 1] = J;
    }
    double Jopt = 0;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) Jopt += x0[i] * P[i * 4 + j] * x0[j];
    ck_assert_double_eq_tol(cost[0], Jopt, 1e-9 * Jopt);
    for (int k = 1; k < 9; k++) ck_assert_msg(cost[k] > cost[0], "perturbation %d lowers the cost", k - 1);
}
END_TEST

START_TEST(lyapunov_known)
{
    /* A = diag(-1,-2), Q = I: X = diag(1/2, 1/4) */
    const double A[4] = {-1, 0, 0, -2}, Q[4] = {1, 0, 0, 1};
    double X[4];
    ck_assert_int_eq(fa_lyap_solve(2, A, Q, X, NULL, 0), 0);
    ck_assert_double_eq_tol(X[0], 0.5, 1e-14);
    ck_assert_double_eq_tol(X[3], 0.25, 1e-14);
    ck_assert_double_eq_tol(X[1], 0.0, 1e-14);
}
END_TEST

START_TEST(refuses_bad_problems)
{
    char err[160];
    double K[2], P[4];
    /* uncontrollable unstable mode: x1' = x1, B acts on x2 only */
    const double A[4] = {1, 0, 0, -1}, B[2] = {0, 1}, Q[4] = {1, 0, 0, 1};
    double r = 1.0;
    err[0] = 0;
    ck_assert_int_ne(fa_lqr_solve(2, 1, A, B, Q, &r, K, P, NULL, NULL, err, sizeof err), 0);
    ck_assert(strlen(err) > 0);
    /* R not positive definite */
    const double Ai[4] = {0, 1, 0, 0}, Bi[2] = {0, 1};
    r = 0.0;
    err[0] = 0;
    ck_assert_int_ne(fa_lqr_solve(2, 1, Ai, Bi, Q, &r, K, P, NULL, NULL, err, sizeof err), 0);
    ck_assert(strstr(err, "R") != NULL);
    /* undetectable marginal mode: Q = 0 on an undamped oscillator */
    const double Ao[4] = {0, 1, -4, 0}, Q0[4] = {0, 0, 0, 0};
    r = 1.0;
    ck_assert_int_ne(fa_lqr_solve(2, 1, Ao, Bi, Q0, &r, K, P, NULL, NULL, err, sizeof err), 0);
    fa_beam b = two_mass();
    b.n = 0;
    double As[16], Bs[4];
    ck_assert_int_ne(fa_scheme3_model(&b, As, Bs, err, sizeof err), 0);
}
END_TEST


START_TEST(state_feedback_hand_computation)
{
    /* Λ of eq. 71 at T = 6 ms; errors and differences worked out by hand */
    const double l1[2] = {0.4428, 0.5572}, l2[2] = {0.0534, 0.1828};
    fa_state_feedback_coeffs c;
    fa_state_feedback_state s;
    ck_assert_int_eq(fa_state_feedback_init(&c, 2, l1, l2, 0.006), FA_OK);
    fa_state_feedback_reset(&c, &s, NULL, NULL);
    const double r[2] = {0.01, 0.02}, y1[2] = {0.004, 0.001}, y2[2] = {0.006, 0.004};
    /* e = (0.006, 0.019): 0.4428*0.006 + 0.5572*0.019 + (0.0534*0.006 + 0.1828*0.019)/0.006 */
    ck_assert_double_eq_tol(fa_state_feedback_step(&c, &s, r, y1), 0.64551027, 1e-8);
    /* e = (0.004, 0.016), Δe = (-0.002, -0.003) */
    ck_assert_double_eq_tol(fa_state_feedback_step(&c, &s, r, y2), -0.0985136, 1e-8);
    const double bad[2] = {NAN, 0.0};
    ck_assert_double_eq_tol(fa_state_feedback_step(&c, &s, r, bad), -0.0985136, 1e-8);
    ck_assert_uint_eq(s.bad_inputs, 1);
    /* the NaN sample did not enter the difference: same measurement again, Δe = 0 */
    ck_assert_double_eq_tol(fa_state_feedback_step(&c, &s, r, y2), 0.4428 * 0.004 + 0.5572 * 0.016, 1e-12);
    /* reset seeds the error: no derivative kick */
    fa_state_feedback_reset(&c, &s, r, y1);
    ck_assert_double_eq_tol(s.u, 0.4428 * 0.006 + 0.5572 * 0.019, 1e-12);
    ck_assert_double_eq_tol(fa_state_feedback_step(&c, &s, r, y1), 0.4428 * 0.006 + 0.5572 * 0.019, 1e-12);
    ck_assert_int_eq(fa_state_feedback_init(&c, 0, l1, l2, 0.006), FA_EORDER);
    ck_assert_int_eq(fa_state_feedback_init(&c, FLEXARM_MAX_MASSES + 1, l1, l2, 0.006), FA_EORDER);
    ck_assert_int_eq(fa_state_feedback_init(&c, 2, l1, l2, 0.0), FA_EINVAL);
}
END_TEST

START_TEST(state_feedback_closes_the_loop)
{
    /* the LQR gain through the header at 6 ms on the continuous beam (RK4, γ held):
     * an initial deflection decays at about the dominant rate 3.79 1/s */
    fa_beam b = two_mass();
    double R1[16] = {0}, lam[4], A[16], B[4];
    R1[0] = 1.0; R1[5] = 2.0;
    ck_assert_int_eq(fa_scheme3_lqr(&b, R1, 1.0, lam, NULL, NULL, NULL, 0), 0);
    ck_assert_int_eq(fa_scheme3_model(&b, A, B, NULL, 0), 0);
    fa_state_feedback_coeffs c;
    fa_state_feedback_state s;
    const double T = 0.006;
    ck_assert_int_eq(fa_state_feedback_init(&c, 2, lam, lam + 2, T), FA_OK);
    double x[4] = {0.01, 0.02, 0.0, 0.0}, zero[2] = {0.0, 0.0};
    fa_state_feedback_reset(&c, &s, zero, x);
    double peak_late = 0.0;
    for (int k = 0; k < 500; k++) {   /* 3 s */
        double g = fa_state_feedback_step(&c, &s, zero, x);
        const int sub = 24;
        double h = T / sub;
        for (int m = 0; m < sub; m++) {
            double k1[4], k2[4], k3[4], k4[4], t[4];
            double *ks[4] = {k1, k2, k3, k4};
            for (int st = 0; st < 4; st++) {
                const double *src = st == 0 ? x : t;
                for (int i = 0; i < 4; i++) {
                    double d = B[i] * g;
                    for (int j = 0; j < 4; j++) d += A[i * 4 + j] * src[j];
                    ks[st][i] = d;
                }
                double f = st < 2 ? 0.5 : 1.0;
                if (st < 3)
                    for (int i = 0; i < 4; i++) t[i] = x[i] + f * h * ks[st][i];
            }
            for (int i = 0; i < 4; i++) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
        }
        if (k >= 400) peak_late = fmax(peak_late, fmax(fabs(x[0]), fabs(x[1])));
    }
    /* exp(-3.79 * 2.4) = 1.1e-4 of the initial 0.02; allow for the sampled loop */
    ck_assert_msg(peak_late < 0.02 * 2e-3, "late peak %g", peak_late);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("lqr");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, two_mass_golden);
    tcase_add_test(tc, paper_rounded_gain_poles);
    tcase_add_test(tc, model_structure);
    tcase_add_test(tc, double_integrator_closed_form);
    tcase_add_test(tc, gain_is_optimal);
    tcase_add_test(tc, lyapunov_known);
    tcase_add_test(tc, refuses_bad_problems);
    tcase_add_test(tc, state_feedback_hand_computation);
    tcase_add_test(tc, state_feedback_closes_the_loop);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

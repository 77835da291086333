/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_beam_build.c - [beam] model = lumped_cantilever against closed forms and an
 * independent static solution of the Euler-Bernoulli beam; the imports transfer_function
 * and state_space round-trip the paper's two-mass arm and random arms of 1-6 masses. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <gsl/gsl_linalg.h>
#include <gsl/gsl_rng.h>

#include "config/config.h"
#include "design/inner_config.h"
#include "design/design.h"
#include "model/beam_build.h"

static double urand(gsl_rng *r, double lo, double hi) { return lo + (hi - lo) * gsl_rng_uniform(r); }

static void random_cantilever(gsl_rng *r, int n, fa_cantilever *c)
{
    memset(c, 0, sizeof *c);
    c->n = n;
    c->EI = urand(r, 0.005, 5.0);
    c->length = urand(r, 0.2, 1.5);
    c->hub_radius = urand(r, 0.0, 0.05);
    for (int i = 0; i < n; i++) {
        c->x[i] = c->length * (i + urand(r, 0.3, 1.0)) / n;
        c->m[i] = urand(r, 0.005, 0.5);
    }
    c->x[n - 1] = c->length;
}

/* One mass at the tip: k = 3 EI / L^3, M = m R^2, A = -k R^2, B = k R^2, H = -k R^2, h = k R^2. */
START_TEST(test_tip_mass_closed_form)
{
    fa_cantilever c = {.EI = 0.75, .length = 0.6, .hub_radius = 0.03, .n = 1, .x = {0.6}, .m = {0.2}};
    fa_beam b;
    fa_coupling cpl;
    double k = 3.0 * 0.75 / (0.6 * 0.6 * 0.6), R = 0.63;
    ck_assert_int_eq(fa_beam_lumped_cantilever(&c, &b, &cpl, NULL, 0), 0);
    ck_assert_double_eq_tol(b.M[0][0], 0.2 * R * R, 1e-15);
    ck_assert_double_eq_tol(b.A[0][0], -k * R * R, 1e-12 * k);
    ck_assert_double_eq_tol(b.B[0], k * R * R, 1e-12 * k);
    ck_assert_double_eq_tol(cpl.H[0], -k * R * R, 1e-12 * k);
    ck_assert_double_eq_tol(cpl.h, k * R * R, 1e-12 * k);
    /* the natural frequency of a massless cantilever with a tip mass, sqrt(k/m) */
    ck_assert_double_eq_tol(sqrt(-b.A[0][0] / b.M[0][0]), sqrt(k / 0.2), 1e-12);
}
END_TEST

/* Two lumps: the stiffness inverts the flexibility matrix of the cantilever,
 * F = [[a^3/3, a^2 (3L - a)/6], [.., L^3/3]] / EI, written out here by hand. */
START_TEST(test_two_lumps_flexibility)
{
    double EI = 1.3, a = 0.25, L = 0.7, r = 0.0;
    fa_cantilever c = {.EI = EI, .length = L, .hub_radius = r, .n = 2, .x = {a, L}, .m = {0.1, 0.3}};
    fa_beam b;
    fa_coupling cpl;
    double F[2][2] = {{a * a * a / 3 / EI, a * a * (3 * L - a) / 6 / EI}, {a * a * (3 * L - a) / 6 / EI, L * L * L / 3 / EI}};
    ck_assert_int_eq(fa_beam_lumped_cantilever(&c, &b, &cpl, NULL, 0), 0);
    /* -diag(1/R) A diag(1/R) = K_w, and K_w F = I */
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            double s = 0.0;
            for (int k = 0; k < 2; k++) s += -b.A[i][k] / (c.x[i] * c.x[k]) * F[k][j];
            ck_assert_double_eq_tol(s, i == j ? 1.0 : 0.0, 1e-12);
        }
}
END_TEST

/* Static check by an independent route: apply forces P at the lumps, integrate the beam's
 * curvature w'' = M(x)/EI twice numerically from the clamp, and ask the built A for the
 * forces that hold those deflections: -(A Θ)_i / R_i = P_i with Θ_i = w(x_i)/R_i. */
START_TEST(test_static_deflection_random)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 13);
    for (int trial = 0; trial < 30; trial++) {
        int n = 1 + trial % 6;
        fa_cantilever c;
        fa_beam b;
        fa_coupling cpl;
        double P[FA_MAX_MASSES], w[FA_MAX_MASSES], th[FA_MAX_MASSES];
        random_cantilever(rng, n, &c);
        ck_assert_int_eq(fa_beam_lumped_cantilever(&c, &b, &cpl, NULL, 0), 0);
        for (int i = 0; i < n; i++) P[i] = urand(rng, -1.0, 1.0);
        /* midpoint rule on curvature, slope and deflection */
        const int N = 200000;
        double h = c.length / N, slope = 0.0, defl = 0.0;
        int next = 0;
        for (int s = 0; s < N && next < n; s++) {
            double x = (s + 0.5) * h, M = 0.0;
            for (int j = 0; j < n; j++)
                if (c.x[j] > x) M += P[j] * (c.x[j] - x);
            double slope_new = slope + h * M / c.EI;
            defl += h * 0.5 * (slope + slope_new);
            slope = slope_new;
            while (next < n && fabs((s + 1) * h - c.x[next]) < 0.5 * h) w[next++] = defl;
        }
        for (; next < n; next++) w[next] = defl;
        /* the deflections the built A holds against the torques R_i P_i: A Θ = -R∘P */
        {
            double a[FA_MAX_MASSES * FA_MAX_MASSES], rhs[FA_MAX_MASSES], wmax = 0.0;
            int sgn;
            gsl_permutation *pm = gsl_permutation_alloc((size_t)n);
            for (int i = 0; i < n; i++) {
                rhs[i] = -(c.hub_radius + c.x[i]) * P[i];
                for (int j = 0; j < n; j++) a[i * n + j] = b.A[i][j];
                wmax = fmax(wmax, fabs(w[i]));
            }
            gsl_matrix_view A = gsl_matrix_view_array(a, (size_t)n, (size_t)n);
            gsl_vector_view x = gsl_vector_view_array(rhs, (size_t)n);
            gsl_linalg_LU_decomp(&A.matrix, pm, &sgn);
            gsl_linalg_LU_svx(&A.matrix, pm, &x.vector);
            gsl_permutation_free(pm);
            for (int i = 0; i < n; i++) {
                th[i] = rhs[i] * (c.hub_radius + c.x[i]);   /* back to a deflection [m] */
                ck_assert_msg(fabs(th[i] - w[i]) < 1e-4 * wmax, "trial %d mass %d: deflection %g, integrated %g", trial, i, th[i],
                              w[i]);
            }
        }
        /* the hub torque is the beam's reaction: C_t = sum_i (A Θ + B θm)_i for any Θ, θm */
        for (int j = 0; j < n; j++) {
            double col = 0.0;
            for (int i = 0; i < n; i++) col += b.A[i][j];
            ck_assert_double_eq_tol(cpl.H[j], col, 1e-12 * fabs(col) + 1e-15);
        }
        double sb = 0.0;
        for (int i = 0; i < n; i++) sb += b.B[i];
        ck_assert_double_eq_tol(cpl.h, sb, 1e-12 * fabs(sb));
    }
    gsl_rng_free(rng);
}
END_TEST

/* A uniform beam as 6 equal lumps (one per sixth, at its outer end) tends to the continuous
 * Euler-Bernoulli cantilever: omega_1 = 1.8751^2 sqrt(EI / (rho A L^4)). */
START_TEST(test_uniform_beam_first_mode)
{
    double EI = 2.0, L = 1.0, mass = 0.6;
    fa_cantilever c = {.EI = EI, .length = L, .n = 6};
    fa_beam b;
    fa_coupling cpl;
    fa_design d;
    fa_design_opts o;
    char err[256];
    for (int i = 0; i < 6; i++) { c.x[i] = L * (i + 1) / 6.0; c.m[i] = mass / 6.0; }
    c.m[5] = mass / 12.0;   /* the tip lump carries half a segment */
    ck_assert_int_eq(fa_beam_lumped_cantilever(&c, &b, &cpl, NULL, 0), 0);
    fa_arm arm;
    memset(&arm, 0, sizeof arm);
    arm.beam = b;
    fa_design_opts_default(&o);
    ck_assert_msg(fa_design_arm(&arm, &o, &d, err, sizeof err) == 0, "%s", err);
    double w1 = 1.875104 * 1.875104 * sqrt(EI / (mass / L * L * L * L));
    ck_assert_msg(fabs(d.omega[0] / w1 - 1.0) < 0.03, "omega_1 = %g, Euler-Bernoulli %g", d.omega[0], w1);
    /* every g_i(0) = 1: at rest the beam is straight */
    for (int i = 0; i < 6; i++) ck_assert_double_eq_tol(d.dc_gain[i], 1.0, 1e-9);
}
END_TEST

/* g_i(0) = 1 for random cantilevers of 1-6 masses. */
START_TEST(test_random_dc_gain)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 7);
    for (int trial = 0; trial < 24; trial++) {
        int n = 1 + trial % 6;
        fa_cantilever c;
        fa_arm arm;
        static fa_design d;
        fa_design_opts o;
        char err[256];
        random_cantilever(rng, n, &c);
        memset(&arm, 0, sizeof arm);
        ck_assert_int_eq(fa_beam_lumped_cantilever(&c, &arm.beam, &arm.coupling, NULL, 0), 0);
        fa_design_opts_default(&o);
        ck_assert_msg(fa_design_arm(&arm, &o, &d, err, sizeof err) == 0, "trial %d: %s", trial, err);
        ck_assert_int_eq(d.n_modes, n);
        for (int i = 0; i < n; i++) ck_assert_msg(fabs(d.dc_gain[i] - 1.0) < 1e-8, "trial %d g_%d(0) = %.12g", trial, i + 1, d.dc_gain[i]);
    }
    gsl_rng_free(rng);
}
END_TEST

/* The paper's two-mass beam (data/two_mass_scheme1.ini), M^-1 A and M^-1 B. */
static const double pM = 0.12136, pA[2][2] = {{-176.6032, 110.377}, {27.59425, -22.0754}}, pB[2] = {66.2262, -5.51885};

static void check_same_beam(const fa_beam *x, const fa_beam *y, double tol)
{
    for (int i = 0; i < x->n; i++) {
        double s = 0.0;
        for (int j = 0; j < x->n; j++) s = fmax(s, fabs(x->A[i][j] / x->M[i][i]));
        for (int j = 0; j < x->n; j++)
            ck_assert_msg(fabs(x->A[i][j] / x->M[i][i] - y->A[i][j] / y->M[i][i]) <= tol * s, "M^-1 A [%d][%d]: %.12g vs %.12g", i,
                          j, x->A[i][j] / x->M[i][i], y->A[i][j] / y->M[i][i]);
        ck_assert_msg(fabs(x->B[i] / x->M[i][i] - y->B[i] / y->M[i][i]) <= tol * s, "M^-1 B [%d]", i);
    }
}

/* design -> g_i(s) -> transfer_function import -> the same M^-1 A, M^-1 B; and through
 * x = (Θ, Θ') as a state-space model. Paper's two-mass arm, then random arms. */
START_TEST(test_tf_ss_round_trip)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 99);
    for (int trial = -1; trial < 18; trial++) {
        fa_arm arm;
        static fa_design d;
        fa_design_opts o;
        fa_beam back, back2;
        fa_poly num[FA_MAX_MASSES], den;
        char err[256];
        int n;
        memset(&arm, 0, sizeof arm);
        if (trial < 0) {
            n = arm.beam.n = 2;
            for (int i = 0; i < 2; i++) {
                arm.beam.M[i][i] = pM;
                arm.beam.B[i] = pB[i];
                for (int j = 0; j < 2; j++) arm.beam.A[i][j] = pA[i][j];
            }
        } else {
            fa_cantilever c;
            n = 1 + trial % 6;
            random_cantilever(rng, n, &c);
            ck_assert_int_eq(fa_beam_lumped_cantilever(&c, &arm.beam, &arm.coupling, NULL, 0), 0);
        }
        fa_design_opts_default(&o);
        ck_assert_msg(fa_design_arm(&arm, &o, &d, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_beam_from_tf(n, d.num, &d.den, &back, err, sizeof err) == 0, "trial %d: %s", trial, err);
        check_same_beam(&arm.beam, &back, n > 4 ? 1e-5 : 1e-7);
        /* state space x = (Θ, Θ'), A = [0 I; M^-1 A 0], B = (0, M^-1 B), C = [I 0] */
        {
            int ns = 2 * n;
            double A[4 * FA_MAX_MASSES * FA_MAX_MASSES] = {0}, B[2 * FA_MAX_MASSES] = {0}, C[2 * FA_MAX_MASSES * FA_MAX_MASSES] = {0};
            for (int i = 0; i < n; i++) {
                A[i * ns + n + i] = 1.0;
                for (int j = 0; j < n; j++) A[(n + i) * ns + j] = arm.beam.A[i][j] / arm.beam.M[i][i];
                B[n + i] = arm.beam.B[i] / arm.beam.M[i][i];
                C[i * ns + i] = 1.0;
            }
            ck_assert_msg(fa_ss_to_tf(ns, n, A, B, C, num, &den, err, sizeof err) == 0, "%s", err);
            ck_assert_msg(fa_beam_from_tf(n, num, &den, &back2, err, sizeof err) == 0, "trial %d (ss): %s", trial, err);
            check_same_beam(&arm.beam, &back2, n > 4 ? 1e-5 : 1e-7);
        }
    }
    gsl_rng_free(rng);
}
END_TEST

/* The single-mass g1 = 43.75/(s^2 + 0.06 s + 43.75) imports with its tip damping. */
START_TEST(test_tf_single_mass_damping)
{
    fa_poly num = fa_poly_const(43.75), den = fa_poly_const(43.75);
    fa_beam b;
    den.deg = 2; den.c[1] = 0.06; den.c[2] = 1.0;
    ck_assert_int_eq(fa_beam_from_tf(1, &num, &den, &b, NULL, 0), 0);
    ck_assert_double_eq_tol(b.A[0][0] / b.M[0][0], -43.75, 1e-12);
    ck_assert_double_eq_tol(b.B[0] / b.M[0][0], 43.75, 1e-12);
    ck_assert_double_eq_tol(b.tip_damping, 0.06, 1e-15);
    /* damped two-mass denominators cannot be put in the beam form: an error, not a guess */
    fa_poly n2[2] = {fa_poly_const(1.0), fa_poly_const(1.0)}, d2 = fa_poly_const(2.0);
    char err[256];
    d2.deg = 4; d2.c[1] = 0.1; d2.c[2] = 3.0; d2.c[4] = 1.0;
    ck_assert_int_eq(fa_beam_from_tf(2, n2, &d2, &b, err, sizeof err), -1);
    ck_assert_msg(strstr(err, "odd powers") != NULL, "%s", err);
}
END_TEST

static int load_text(const char *text, fa_config *cfg, char *err, size_t len)
{
    char path[] = "/tmp/flexarm-beam-XXXXXX";
    int fd = mkstemp(path);
    ck_assert(fd >= 0);
    FILE *f = fdopen(fd, "w");
    fputs(text, f);
    fclose(f);
    int rc = fa_config_load_designed(cfg, path, NULL, 0, err, len);
    unlink(path);
    return rc;
}

#define MOTOR_INNER "[motor]\nK = 0.112985\nJ = 2.861311e-4\nV = 6.322469e-4\ncurrent_limit = 6\n" \
                    "[inner]\na = 17.442 -2.442\nb = 6.667 -5.667\n[trajectory]\nstart = -0.1\nend = 0.1\nacceleration = 1\n"

START_TEST(test_config_builder_and_warning)
{
    static fa_config cfg;
    char err[512];
    ck_assert_msg(load_text("[beam]\nmodel = lumped_cantilever\nEI = 0.75\nlength = 0.6\nhub_radius = 0.03\nmasses = 0.2\n"
                            MOTOR_INNER, &cfg, err, sizeof err) == 0, "%s", err);
    double k = 3 * 0.75 / 0.216, R = 0.63;
    ck_assert_double_eq_tol(cfg.beam_A.v[0], -k * R * R, 1e-9);
    ck_assert_double_eq_tol(cfg.coupling_h, k * R * R, 1e-9);
    ck_assert_double_eq_tol(cfg.coupling_H.v[0], -k * R * R, 1e-9);
    ck_assert_double_eq_tol(cfg.inner_h, k * R * R, 1e-9);   /* the exact decoupling defaults to it */
    ck_assert_msg(cfg.warnings[0] == '\0', "unexpected warning: %s", cfg.warnings);
    /* matrix form without coupling: a warning at the line of B */
    ck_assert_int_eq(load_text("[beam]\nM = 0.12136\nA = -5.3095\nB = 5.3095\n" MOTOR_INNER, &cfg, err, sizeof err), 0);
    ck_assert_msg(strstr(cfg.warnings, ":4: warning: [coupling] H and h are zero") && strstr(cfg.warnings, "lumped_cantilever"),
                  "%s", cfg.warnings);
    /* the builder computes the coupling: giving it too is an error at its line */
    ck_assert_int_eq(load_text("[beam]\nmodel = lumped_cantilever\nEI = 1\nlength = 1\nmasses = 1\n[coupling]\nh = 1\n" MOTOR_INNER,
                               &cfg, err, sizeof err), 2);
    ck_assert_msg(strstr(err, ":7: error: [coupling] H and h follow from") != NULL, "%s", err);
    /* a key of another model */
    ck_assert_int_eq(load_text("[beam]\nmodel = lumped_cantilever\nEI = 1\nlength = 1\nmasses = 1\nM = 1\n" MOTOR_INNER, &cfg, err,
                               sizeof err), 2);
    ck_assert_msg(strstr(err, ":6: error: [beam] M belongs to model = matrix") != NULL, "%s", err);
    ck_assert_int_eq(load_text("[beam]\nmodel = lumped_cantilever\nEI = 1\nlength = 1\nmasses = 1 2\npositions = 0.5 1.2\n"
                               MOTOR_INNER, &cfg, err, sizeof err), 2);
    ck_assert_msg(strstr(err, ":6: error: [beam] lumped cantilever: position 2 (1.2 m) is beyond") != NULL, "%s", err);
    /* default positions: equally spaced, the last at the tip */
    ck_assert_int_eq(load_text("[beam]\nmodel = lumped_cantilever\nEI = 1\nlength = 1\nmasses = 0.1 0.1\n" MOTOR_INNER, &cfg, err,
                               sizeof err), 0);
    {
        fa_cantilever c = {.EI = 1, .length = 1, .n = 2, .x = {0.5, 1.0}, .m = {0.1, 0.1}};
        fa_beam b;
        fa_coupling cpl;
        fa_beam_lumped_cantilever(&c, &b, &cpl, NULL, 0);
        for (int i = 0; i < 4; i++) ck_assert_double_eq_tol(cfg.beam_A.v[i], b.A[i / 2][i % 2], 1e-12);
    }
    /* imports */
    ck_assert_msg(load_text("[beam]\nmodel = transfer_function\nnum = 43.75\nden = 1 0.06 43.75\n[coupling]\nh = 0.07\nH = -0.07\n"
                            MOTOR_INNER, &cfg, err, sizeof err) == 0, "%s", err);
    ck_assert_double_eq_tol(cfg.beam_A.v[0], -43.75, 1e-12);
    ck_assert_double_eq_tol(cfg.tip_damping, 0.06, 1e-15);
    ck_assert_int_eq(load_text("[beam]\nmodel = state_space\nss_A = 0 1|-43.75 0\nss_B = 0 43.75\nss_C = 1 0|0 1\n" MOTOR_INNER,
                               &cfg, err, sizeof err), 2);
    ck_assert_msg(strstr(err, ":5: error: [beam] ss_C has 2 rows (masses) for 2 states") != NULL, "%s", err);
    ck_assert_msg(load_text("[beam]\nmodel = state_space\nss_A = 0 1|-43.75 0\nss_B = 0 43.75\nss_C = 1 0\n" MOTOR_INNER, &cfg, err,
                            sizeof err) == 0, "%s", err);
    ck_assert_double_eq_tol(cfg.beam_A.v[0], -43.75, 1e-9);
    ck_assert_double_eq_tol(cfg.beam_B.v[0], 43.75, 1e-9);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("beam_build");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_tip_mass_closed_form);
    tcase_add_test(tc, test_two_lumps_flexibility);
    tcase_add_test(tc, test_static_deflection_random);
    tcase_add_test(tc, test_uniform_beam_first_mode);
    tcase_add_test(tc, test_random_dc_gain);
    tcase_add_test(tc, test_tf_ss_round_trip);
    tcase_add_test(tc, test_tf_single_mass_damping);
    tcase_add_test(tc, test_config_builder_and_warning);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_sim_exact.c - the exact plant integrator (matrix exponential between located
 * stick/slip events) against the RK4 reference at 100 substeps, on every shipped config
 * and with asymmetric friction; and the event location itself. */
#include <check.h>
#include <glob.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run/run.h"
#include "sim/sim.h"
#include "support_run.h"

/* Run the config closed loop on the exact plant; drive an RK4 plant (100 substeps) with
 * the same current sequence, so any difference is the integrator.  Returns the largest
 * difference of any angle [rad]; *events: friction events the exact plant located. */
static double exact_vs_rk4(const char *path, const char *const *sets, int n_sets, long *events)
{
    fa_config cfg;
    fa_arm arm;
    fa_controllers ctl;
    fa_sim a, b;
    fa_sim_opts so;
    char err[256];
    fa_test_load(&cfg, path, sets, n_sets);
    fa_config_arm(&cfg, &arm);
    ck_assert_int_eq(fa_controllers_build(&cfg, &arm, &ctl, err, sizeof err), 0);
    fa_config_sim_opts(&cfg, &so);
    so.method = FA_SIM_EXACT;
    ck_assert_int_eq(fa_sim_init(&a, &arm, &so, err, sizeof err), 0);
    so.method = FA_SIM_RK4;
    so.substeps = 100;
    ck_assert_int_eq(fa_sim_init(&b, &arm, &so, err, sizeof err), 0);
    fa_runner r;
    fa_sample smp;
    fa_trace_row row;
    double worst = 0.0;
    for (long k = 0; k < (long)(cfg.sim_duration / cfg.inner_period); k++) {
        fa_sim_measure(&a, &smp);
        if (k == 0) fa_runner_init(&r, &cfg, &ctl, &smp);
        double i = fa_runner_step(&r, &smp, &row);
        fa_sim_step(&a, i);
        fa_sim_step(&b, i);
        worst = fmax(worst, fabs(a.theta_m - b.theta_m));
        for (int m = 0; m < a.n; m++) worst = fmax(worst, fabs(a.theta[m] - b.theta[m]));
    }
    *events = a.events;
    ck_assert_int_eq(a.event_overflow, 0);
    fa_sim_free(&a);
    fa_sim_free(&b);
    return worst;
}

START_TEST(test_exact_matches_rk4_shipped)
{
    glob_t g;
    ck_assert_int_eq(glob("data/*.ini", 0, NULL, &g), 0);
    ck_assert_uint_ge(g.gl_pathc, 6);
    for (size_t k = 0; k < g.gl_pathc; k++) {
        long ev;
        double w = exact_vs_rk4(g.gl_pathv[k], NULL, 0, &ev);
        printf("  %-36s exact vs RK4/100: %.3g rad, %ld friction events\n", g.gl_pathv[k], w, ev);
        ck_assert_msg(w <= 1e-7, "%s: exact vs RK4 at 100 substeps differ by %g rad", g.gl_pathv[k], w);
        ck_assert_msg(ev > 0, "%s: no friction event was exercised", g.gl_pathv[k]);
    }
    globfree(&g);
}
END_TEST

START_TEST(test_exact_matches_rk4_asymmetric)
{
    const char *asym[] = {"friction.coulomb_pos=0.02", "friction.coulomb_neg=0.012", "inner.coulomb_comp=0.1"};
    const char *heavy[] = {"friction.coulomb=0.04", "inner.coulomb_comp=0", "experiment.payload_scale=2"};
    long ev;
    double w = exact_vs_rk4(FA_TEST_DATA("two_mass_scheme1.ini"), asym, 3, &ev);
    printf("  two-mass, asymmetric friction: %.3g rad, %ld events\n", w, ev);
    ck_assert_msg(w <= 1e-7, "asymmetric friction: %g rad", w);
    /* no Coulomb friction: the window is crossed many times but the plant stays linear (a
     * drive crossing zero inside the window must not stop the motor) */
    const char *none[] = {"friction.coulomb=0", "inner.coulomb_comp=0", "sim.duration=9",
                          "experiment.tip_disturbance=0.01", "experiment.tip_disturbance_time=0.05"};
    w = exact_vs_rk4(FA_TEST_DATA("two_mass_scheme1.ini"), none, 5, &ev);
    printf("  two-mass, no Coulomb friction, 9 s: %.3g rad, %ld window crossings\n", w, ev);
    ck_assert_msg(w <= 1e-9, "no Coulomb friction: %g rad", w);
    w = exact_vs_rk4(FA_TEST_DATA("single_mass_scheme1.ini"), heavy, 3, &ev);
    printf("  single-mass, 0.04 N m uncompensated, 2x payload: %.3g rad, %ld events\n", w, ev);
    /* RK4 lets a motor that sticks creep at up to the window speed until the end of its
     * substep (1e-3 rad/s x 30 us); the exact plant stops it at once: the two differ by at
     * most that creep per stick, plus 1e-8 for the rest */
    ck_assert_msg(w <= ev * 1e-3 * 0.003 / 100 + 1e-8, "uncompensated friction: %g rad over %ld events", w, ev);
}
END_TEST

/* Random chains of 1-6 masses on the motor hub, driven open loop by a random
 * piecewise-constant current around the breakaway level (many stick/slip events), with
 * asymmetric friction: exact against RK4 at 100 substeps. */
START_TEST(test_exact_matches_rk4_random_arms)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 20261216);
    for (int trial = 0; trial < 12; trial++) {
        fa_arm arm;
        fa_sim a, b;
        char err[256];
        int n = 1 + trial % 6;
        memset(&arm, 0, sizeof arm);
        arm.beam.n = n;
        double k[FA_MAX_MASSES + 1];
        for (int m = 0; m <= n; m++) k[m] = m < n ? gsl_ran_flat(rng, 2.0, 60.0) : 0.0;
        for (int m = 0; m < n; m++) {
            arm.beam.M[m][m] = gsl_ran_flat(rng, 0.02, 0.15);
            arm.beam.A[m][m] = -(k[m] + k[m + 1]);
            if (m > 0) arm.beam.A[m][m - 1] = k[m];
            if (m + 1 < n) arm.beam.A[m][m + 1] = k[m + 1];
        }
        arm.beam.B[0] = k[0];
        arm.beam.tip_damping = trial % 2 ? 0.05 : 0.0;
        arm.coupling.H[0] = -k[0];
        arm.coupling.h = k[0];
        arm.motor.K = 0.113; arm.motor.J = gsl_ran_flat(rng, 1e-4, 5e-4); arm.motor.V = 6e-4; arm.motor.i_max = 6;
        arm.friction.coulomb_pos = gsl_ran_flat(rng, 0.005, 0.03);
        arm.friction.coulomb_neg = gsl_ran_flat(rng, 0.005, 0.03);
        arm.friction.stiction_window = 1e-3;
        fa_sim_opts o = {.T = 0.003, .method = FA_SIM_EXACT, .substeps = 100, .seed = 1, .payload_scale = 1.0};
        ck_assert_int_eq(fa_sim_init(&a, &arm, &o, err, sizeof err), 0);
        o.method = FA_SIM_RK4;
        ck_assert_int_eq(fa_sim_init(&b, &arm, &o, err, sizeof err), 0);
        double worst = 0.0, i = 0.0, lvl = fmax(arm.friction.coulomb_pos, arm.friction.coulomb_neg) / arm.motor.K;
        for (int p = 0; p < 700; p++) {
            if (p % 25 == 0) i = gsl_ran_flat(rng, -2.5, 2.5) * lvl;
            fa_sim_step(&a, i);
            fa_sim_step(&b, i);
            worst = fmax(worst, fabs(a.theta_m - b.theta_m));
            for (int m = 0; m < n; m++) worst = fmax(worst, fabs(a.theta[m] - b.theta[m]));
        }
        printf("  random arm %2d, %d masses: exact vs RK4/100 %.3g rad, %ld events\n", trial, n, worst, a.events);
        ck_assert_int_gt(a.events, 10);
        ck_assert_int_eq(a.event_overflow, 0);
        ck_assert_msg(worst <= a.events * 1e-3 * 0.003 / 100 + 1e-8, "random arm %d (%d masses): %g rad over %ld events",
                      trial, n, worst, a.events);
        fa_sim_free(&a);
        fa_sim_free(&b);
    }
    gsl_rng_free(rng);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("sim_exact");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_exact_matches_rk4_shipped);
    tcase_add_test(tc, test_exact_matches_rk4_asymmetric);
    tcase_add_test(tc, test_exact_matches_rk4_random_arms);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_sim.c - the plant simulator and the experiment loop: energy conservation of the
 * undamped friction-free plant, Karnopp sticking, determinism, the inner loop's motor-step
 * experiments (Figs. 13-15) and single-mass scheme 1 (Fig. 32). */
#include <check.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model/discretize.h"
#include "sim/sim.h"
#include "support_run.h"

/* A conservative two-mass plant: symmetric A, coupling = the beam's own reaction (H = -B'),
 * no friction, no damping, no current: the energy must stay constant. */
START_TEST(test_energy_conservation)
{
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts o = {.T = 0.003, .substeps = 10, .seed = 1, .payload_scale = 1.0};
    char err[256];
    memset(&arm, 0, sizeof arm);
    arm.beam.n = 2;
    arm.beam.M[0][0] = 0.12; arm.beam.M[1][1] = 0.08;
    arm.beam.A[0][0] = -30; arm.beam.A[0][1] = 10; arm.beam.A[1][0] = 10; arm.beam.A[1][1] = -10;
    arm.beam.B[0] = 20; arm.beam.B[1] = 0;
    arm.coupling.H[0] = -20; arm.coupling.H[1] = 0; arm.coupling.h = 20;
    arm.motor.K = 0.1; arm.motor.J = 0.01; arm.motor.V = 0; arm.motor.i_max = 10;
    arm.friction.stiction_window = 1e-9;
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &o, err, sizeof err), 0);
    sim.theta[0] = 0.1; sim.theta[1] = -0.05; sim.omega_m = 0.3;
    double e0 = fa_sim_beam_energy(&sim), emax = 0;
    for (int k = 0; k < 3334; k++) {   /* 10 s */
        fa_sim_step(&sim, 0.0);
        double de = fabs(fa_sim_beam_energy(&sim) - e0) / e0;
        if (de > emax) emax = de;
    }
    /* RK4 with h = 0.3 ms on modes up to ~25 rad/s: error O((w h)^4) per step; bound 1e-8 */
    ck_assert_msg(emax < 1e-8, "relative energy drift %g over 10 s", emax);
    fa_sim_free(&sim);
}
END_TEST

/* A plant too stiff for the exact method's sub-steps (the series that locate stick/slip
 * events need ‖A‖ h small) is refused with its figures, not simulated for minutes with
 * 10^5 sub-steps a period (a viscous coefficient 10^8 times the paper's: J/V = 4.5 ns). */
START_TEST(test_too_stiff_refused)
{
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts o = {.T = 0.003, .substeps = 10, .seed = 1, .payload_scale = 1.0};
    char err[512] = "";
    memset(&arm, 0, sizeof arm);
    arm.beam.n = 1;
    arm.beam.M[0][0] = 0.12136; arm.beam.A[0][0] = -5.3095; arm.beam.B[0] = 5.3095;
    arm.coupling.H[0] = -0.0761519; arm.coupling.h = 0.0761519;
    arm.motor.K = 0.112985; arm.motor.J = 2.861311e-4; arm.motor.i_max = 6;
    arm.friction.coulomb_pos = arm.friction.coulomb_neg = 0.014914;
    arm.friction.stiction_window = 1e-3;
    arm.motor.V = 6.322469e-4;   /* the paper's: a couple of sub-steps */
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &o, err, sizeof err), 0);
    ck_assert_int_le(sim.n_sub, 4);
    fa_sim_free(&sim);
    arm.motor.V = 6.3e4;
    ck_assert_int_ne(fa_sim_init(&sim, &arm, &o, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "too stiff") && strstr(err, "sub-steps") && strstr(err, "V/J = 2.2e+08"), "%s", err);
    /* the RK4 reference has no sub-step series: it is left to the user's substeps */
    o.method = FA_SIM_RK4;
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &o, err, sizeof err), 0);
    fa_sim_free(&sim);
}
END_TEST

/* Karnopp: a torque below the Coulomb level leaves the motor exactly still (no creep),
 * one above breaks it away. */
START_TEST(test_stiction_holds)
{
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts o = {.T = 0.003, .substeps = 10, .seed = 1, .payload_scale = 1.0};
    char err[256];
    memset(&arm, 0, sizeof arm);
    arm.beam.n = 1;
    arm.beam.M[0][0] = 0.12136; arm.beam.A[0][0] = -5.3095; arm.beam.B[0] = 5.3095;
    arm.motor.K = 0.112985; arm.motor.J = 2.861311e-4; arm.motor.V = 6.322469e-4; arm.motor.i_max = 6;
    arm.friction.coulomb_pos = arm.friction.coulomb_neg = 0.014914;
    arm.friction.stiction_window = 1e-3;
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &o, err, sizeof err), 0);
    for (int k = 0; k < 1000; k++) fa_sim_step(&sim, 0.9 * 0.132);
    ck_assert_double_eq(sim.theta_m, 0.0);
    ck_assert_double_eq(sim.omega_m, 0.0);
    for (int k = 0; k < 100; k++) fa_sim_step(&sim, 1.2 * 0.132);
    ck_assert(sim.theta_m > 1e-3);
    fa_sim_free(&sim);
}
END_TEST

/* Without friction and coupling, the header inner loop + simulator must reproduce the
 * discrete M(z) of eq. 36 at the samples (ZOH + one-sample delay are exact). */
START_TEST(test_inner_loop_matches_Mz)
{
    fa_config cfg;
    const char *sets[] = {"friction.coulomb=0", "inner.coulomb_comp=0", "inner.decoupling=none", "coupling.H=0",
                          "coupling.h=0", "sim.substeps=50", "experiment.step_time=0", "experiment.clamp_tip=false",
                          "beam.tip_damping=0", "sim.duration=0.3"};
    fa_test_load(&cfg, FA_TEST_DATA("single_mass_motor_step.ini"), sets, 10);
    fa_metrics m;
    const char *tr = "/tmp/flexarm-test-mz.csv";
    ck_assert_int_eq(fa_test_simulate(&cfg, &m, tr), 0);
    const double a[] = {17.442, -2.442}, b[] = {6.667, -5.667};
    fa_ztf M;
    ck_assert_int_eq(fa_inner_loop_ztf(394.8715, 2.209641, a, 2, b, 2, 0.003, 1, &M), 0);
    double u[101], y[101];
    for (int k = 0; k <= 100; k++) u[k] = 0.2;
    fa_ztf_filter(&M, u, y, 101);
    /* read theta_m from the trace (column 5) */
    FILE *f = fopen(tr, "r");
    char line[4096];
    ck_assert(fgets(line, sizeof line, f) != NULL);
    double worst = 0, peak = 0;
    for (int k = 0; k <= 100 && fgets(line, sizeof line, f); k++) {
        double t, ref, nr, mr, thm;
        ck_assert_int_eq(sscanf(line, "%lf,%lf,%lf,%lf,%lf", &t, &ref, &nr, &mr, &thm), 5);
        worst = fmax(worst, fabs(thm - y[k]));
        peak = fmax(peak, thm);
    }
    fclose(f);
    /* the simulated motor uses K/J, V/J rounded to 7 digits and RK4: agreement to 1e-6 rad */
    ck_assert_msg(worst < 1e-6, "sim vs M(z): %g rad", worst);
    /* docs/paper-numbers.md: the linear M(z) step peaks at 1.0670, is within 5 % after 42 ms and
     * within 1 % after 69 ms (one 3 ms sample of tolerance) */
    ck_assert_double_eq_tol(peak / 0.2, 1.0670, 5e-4);
    int last5 = -1, last1 = -1;
    for (int k = 0; k <= 100; k++) {
        if (fabs(y[k] / 0.2 - 1.0) > 0.05) last5 = k;
        if (fabs(y[k] / 0.2 - 1.0) > 0.01) last1 = k;
    }
    ck_assert_double_eq_tol((last5 + 1) * 0.003, 0.042, 0.0031);
    ck_assert_double_eq_tol((last1 + 1) * 0.003, 0.069, 0.0031);
}
END_TEST

static double motor_step_sse(const char *const *sets, int n_sets, double amplitude)
{
    fa_config cfg;
    fa_metrics m;
    char amp[64];
    const char *all[8];
    for (int k = 0; k < n_sets; k++) all[k] = sets[k];
    snprintf(amp, sizeof amp, "experiment.step_amplitude=%g", amplitude);
    all[n_sets] = amp;
    fa_test_load(&cfg, FA_TEST_DATA("single_mass_motor_step.ini"), all, n_sets + 1);
    ck_assert_int_eq(fa_test_simulate(&cfg, &m, NULL), 0);
    return m.motor_sse;
}

/* §4.1, Figs. 13-15, over steps of 50..300 mrad with the tip clamped.  With Coulomb and
 * coupling compensation the motor has no steady-state error.  Without the decoupling the
 * bending torque (0.0762 N m/rad x step) is held by the proportional a(1) = 15 A/rad:
 * the motor stops short by about C0 step/(K 15) (9 mrad at 200 mrad).  Without the Coulomb
 * compensation the motor sticks wherever the loop's drive first falls below the Coulomb
 * level: somewhere within ±0.132 A / 15 A/rad = ±8.8 mrad, so the error is visible but
 * its size depends on the step.  Under-compensation (half) leaves the motor short. */
START_TEST(test_motor_step_compensation)
{
    const double amps[] = {0.05, 0.1, 0.15, 0.2, 0.25, 0.3};
    const char *no_coulomb[] = {"inner.coulomb_comp=0"};
    const char *no_decoupling[] = {"inner.decoupling=none"};
    const char *under[] = {"inner.coulomb_comp=0.066"};
    double worst_full = 0, worst_nc = 0, mean_nc = 0;
    for (int k = 0; k < 6; k++) {
        double a = amps[k];
        double full = motor_step_sse(NULL, 0, a), nc = motor_step_sse(no_coulomb, 1, a);
        double nd = motor_step_sse(no_decoupling, 1, a);
        double predicted = 0.0761519 * a / (0.112985 * 15.0);
        worst_full = fmax(worst_full, fabs(full));
        worst_nc = fmax(worst_nc, fabs(nc));
        mean_nc += fabs(nc) / 6;
        ck_assert_msg(fabs(nc) < 0.132 / 15 + 1e-4, "no Coulomb comp at %g rad: %g rad outside the stick band", a, nc);
        /* the motor sticks where |15 e + 0.132 sign(e) - bending current| <= 0.132 A: short of
         * the target (e > 0), by at most the bending error plus nothing beyond it */
        ck_assert_msg(nd > 0 && nd <= predicted + 1e-4, "no decoupling at %g rad: %g rad (bending alone predicts %g)",
                      a, nd, predicted);
        if (a >= 0.2) ck_assert_msg(nd > 0.6 * predicted, "no decoupling at %g rad: %g rad, predicted %g", a, nd, predicted);
    }
    ck_assert_msg(worst_full < 5e-5, "with full compensation the worst error is %g rad", worst_full);
    ck_assert_msg(worst_nc > 3e-3 && mean_nc > 1e-3, "without Coulomb compensation: worst %g, mean %g rad", worst_nc,
                  mean_nc);
    /* Under-compensation: the motor stops short of the target in the direction of its last
     * motion (the paper's non-overshooting loop approaches from below, so it stays below; our
     * linear M(z) overshoots by 6.7 %, so the last approach may come from above), within
     * the band (0.132 - 0.066)/15 A/rad = 4.4 mrad left by the missing compensation. */
    for (int k = 0; k < 6; k++) {
        fa_config cfg;
        fa_metrics m;
        char amp[64];
        snprintf(amp, sizeof amp, "experiment.step_amplitude=%g", amps[k] * (k % 2 ? -1 : 1));
        const char *sets[] = {under[0], amp};
        fa_test_load(&cfg, FA_TEST_DATA("single_mass_motor_step.ini"), sets, 2);
        ck_assert_int_eq(fa_test_simulate(&cfg, &m, "/tmp/flexarm-under.csv"), 0);
        FILE *f = fopen("/tmp/flexarm-under.csv", "r");
        char line[4096];
        double prev = 0, dir = 0, thm = 0, t, r1, r2, r3;
        ck_assert(fgets(line, sizeof line, f) != NULL);
        while (fgets(line, sizeof line, f)) {
            ck_assert_int_eq(sscanf(line, "%lf,%lf,%lf,%lf,%lf", &t, &r1, &r2, &r3, &thm), 5);
            if (thm != prev) dir = thm > prev ? 1 : -1;
            prev = thm;
        }
        fclose(f);
        ck_assert_msg(fabs(m.motor_sse) <= 0.066 / 15 + 1e-4, "under-compensated: %g rad", m.motor_sse);
        ck_assert_msg(m.motor_sse * dir > 0, "under-compensated step %s: error %g rad, last motion %+g", amp,
                      m.motor_sse, dir);
    }
}
END_TEST

/* The closed-form substep (RK4 of the linear segments between friction events) is the same
 * method as the plain RK4 step: both paths agree to rounding over whole experiments, with
 * sliding, sticking and break-away all exercised, and the closed form does most of the work. */
static void run_both_paths(const char *cfg_path, const char *const *sets, int n_sets, double *worst, long *fast, long *slow)
{
    fa_config cfg;
    fa_arm arm;
    fa_controllers ctl;
    fa_sim a, b;
    fa_sim_opts so;
    char err[256];
    fa_test_load(&cfg, cfg_path, sets, n_sets);
    fa_config_arm(&cfg, &arm);
    ck_assert_int_eq(fa_controllers_build(&cfg, &arm, &ctl, err, sizeof err), 0);
    fa_config_sim_opts(&cfg, &so);
    so.method = FA_SIM_RK4;
    ck_assert_int_eq(fa_sim_init(&a, &arm, &so, err, sizeof err), 0);
    ck_assert_int_eq(fa_sim_init(&b, &arm, &so, err, sizeof err), 0);
    b.closed_form = 0;
    /* drive both with the same current sequence (from a), so any difference is the integrator */
    fa_runner r;
    fa_sample smp;
    fa_trace_row row;
    *worst = 0;
    for (long k = 0; k < (long)(cfg.sim_duration / cfg.inner_period); k++) {
        fa_sim_measure(&a, &smp);
        if (k == 0) fa_runner_init(&r, &cfg, &ctl, &smp);
        double i = fa_runner_step(&r, &smp, &row);
        fa_sim_step(&a, i);
        fa_sim_step(&b, i);
        *worst = fmax(*worst, fabs(a.theta_m - b.theta_m));
        for (int m = 0; m < a.n; m++) *worst = fmax(*worst, fabs(a.theta[m] - b.theta[m]));
    }
    *fast = a.fast_substeps;
    *slow = a.slow_substeps;
    ck_assert_int_eq(b.fast_substeps, 0);
    fa_sim_free(&a);
    fa_sim_free(&b);
}

START_TEST(test_closed_form_equals_rk4)
{
    double worst;
    long fast, slow;
    run_both_paths(FA_TEST_DATA("single_mass_scheme1.ini"), NULL, 0, &worst, &fast, &slow);
    ck_assert_msg(worst < 1e-9, "scheme 1: closed form vs RK4 differ by %g rad", worst);
    ck_assert_msg(fast > 4 * slow, "closed form used for %ld of %ld substeps", fast, fast + slow);
    run_both_paths(FA_TEST_DATA("single_mass_motor_step.ini"), NULL, 0, &worst, &fast, &slow);
    ck_assert_msg(worst < 1e-9, "motor step: closed form vs RK4 differ by %g rad", worst);
    const char *asym[] = {"friction.coulomb_pos=0.02", "friction.coulomb_neg=0.012", "inner.coulomb_comp=0.1"};
    run_both_paths(FA_TEST_DATA("two_mass_scheme1.ini"), asym, 3, &worst, &fast, &slow);
    ck_assert_msg(worst < 1e-9, "two-mass, asymmetric friction: closed form vs RK4 differ by %g rad", worst);
}
END_TEST

/* The same config and seed give byte-identical traces (with sensor noise on). */
START_TEST(test_determinism)
{
    fa_config cfg;
    fa_metrics m;
    const char *sets[] = {"sensors.tip_noise_std=0.001", "sensors.seed=7", "sensors.encoder_cpr=4096"};
    fa_test_load(&cfg, FA_TEST_DATA("single_mass_scheme1.ini"), sets, 3);
    ck_assert_int_eq(fa_test_simulate(&cfg, &m, "/tmp/flexarm-det-a.csv"), 0);
    ck_assert_int_eq(fa_test_simulate(&cfg, &m, "/tmp/flexarm-det-b.csv"), 0);
    long la, lb;
    char *a = fa_test_slurp("/tmp/flexarm-det-a.csv", &la), *b = fa_test_slurp("/tmp/flexarm-det-b.csv", &lb);
    ck_assert(a && b);
    ck_assert_int_eq(la, lb);
    ck_assert(memcmp(a, b, (size_t)la) == 0);
    free(a);
    free(b);
    /* another seed changes it */
    const char *sets2[] = {"sensors.tip_noise_std=0.001", "sensors.seed=8", "sensors.encoder_cpr=4096"};
    fa_test_load(&cfg, FA_TEST_DATA("single_mass_scheme1.ini"), sets2, 3);
    ck_assert_int_eq(fa_test_simulate(&cfg, &m, "/tmp/flexarm-det-b.csv"), 0);
    a = fa_test_slurp("/tmp/flexarm-det-a.csv", &la);
    b = fa_test_slurp("/tmp/flexarm-det-b.csv", &lb);
    ck_assert(la != lb || memcmp(a, b, (size_t)la) != 0);
    free(a);
    free(b);
}
END_TEST

/* §6.1.3, Fig. 32: single-mass scheme 1 reaches and holds the target; friction without
 * inner-loop compensation makes it measurably worse. */
START_TEST(test_single_mass_scheme1)
{
    fa_config cfg;
    fa_metrics m, bad;
    fa_test_load(&cfg, FA_TEST_DATA("single_mass_scheme1.ini"), NULL, 0);
    ck_assert_int_eq(fa_test_simulate(&cfg, &m, NULL), 0);
    ck_assert_msg(fabs(m.tip_sse) < 1e-3, "steady-state error %g rad", m.tip_sse);
    ck_assert_msg(m.tip_settling_2pct > 0 && m.tip_settling_2pct < 0.6, "settling %g s", m.tip_settling_2pct);
    ck_assert_msg(m.tip_overshoot_pct < 5.0, "overshoot %g %%", m.tip_overshoot_pct);
    const char *sets[] = {"inner.coulomb_comp=0", "inner.decoupling=none", "friction.coulomb=0.03"};
    fa_test_load(&cfg, FA_TEST_DATA("single_mass_scheme1.ini"), sets, 3);
    ck_assert_int_eq(fa_test_simulate(&cfg, &bad, NULL), 0);
    ck_assert_msg(bad.tip_ise > 1.2 * m.tip_ise, "ISE with uncompensated friction %g vs %g", bad.tip_ise, m.tip_ise);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("sim");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_energy_conservation);
    tcase_add_test(tc, test_too_stiff_refused);
    tcase_add_test(tc, test_stiction_holds);
    tcase_add_test(tc, test_inner_loop_matches_Mz);
    tcase_add_test(tc, test_motor_step_compensation);
    tcase_add_test(tc, test_determinism);
    tcase_add_test(tc, test_closed_form_equals_rk4);
    tcase_add_test(tc, test_single_mass_scheme1);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

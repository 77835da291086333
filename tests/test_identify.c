/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_identify.c - src/identify on traces from flexarm's own simulator with sensor noise:
 * the beam's modes from a free oscillation, Coulomb and viscous friction from velocity
 * steps, K/J and V/J from a current step, each recovered within the bounds stated here. */
#include <check.h>
#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "design/design.h"
#include "identify/identify.h"
#include "sim/sim.h"

#define PERIOD 0.003

/* the paper's single-mass arm (data/single_mass_scheme1.ini), SI */
static void paper_single(fa_arm *a, int coupled)
{
    memset(a, 0, sizeof *a);
    a->beam.n = 1;
    a->beam.M[0][0] = 0.12136; a->beam.A[0][0] = -5.3095; a->beam.B[0] = 5.3095;
    a->beam.tip_damping = 0.06;
    a->motor.K = 0.112985; a->motor.J = 2.861311e-4; a->motor.V = 6.322469e-4; a->motor.i_max = 6;
    a->friction.coulomb_pos = a->friction.coulomb_neg = 0.014914;
    a->friction.stiction_window = 1e-3;
    if (coupled) { a->coupling.H[0] = -0.0761519; a->coupling.h = 0.0761519; }
}

static void sim_open(fa_sim *s, const fa_arm *a, double encoder_cpr, double noise, unsigned long seed)
{
    fa_sim_opts o;
    char err[256];
    memset(&o, 0, sizeof o);
    o.T = PERIOD; o.substeps = 10; o.delay = 1; o.encoder_cpr = encoder_cpr; o.tip_noise_std = noise; o.seed = seed;
    o.payload_scale = 1.0;
    ck_assert_msg(fa_sim_init(s, a, &o, err, sizeof err) == 0, "%s", err);
    fa_sim_set_rest(s, 0.0);
}

/* Free oscillation of the paper's two-mass beam (motor held by a huge inertia), tip
 * displaced by 50 mrad, 0.2 mrad noise on the tip: both modes within 0.3 %, the damping
 * ratios within 0.002 of the design's. */
START_TEST(test_modes_two_mass)
{
    static const double A[2][2] = {{-176.6032, 110.377}, {27.59425, -22.0754}}, B[2] = {66.2262, -5.51885};
    fa_arm a;
    fa_sim s;
    static fa_design d;
    fa_design_opts o;
    fa_modes_fit f;
    char err[256];
    enum { N = 1500 };
    static double t[N], y[N];
    memset(&a, 0, sizeof a);
    a.beam.n = 2;
    for (int i = 0; i < 2; i++) {
        a.beam.M[i][i] = 0.12136; a.beam.B[i] = B[i];
        for (int j = 0; j < 2; j++) a.beam.A[i][j] = A[i][j];
    }
    a.beam.tip_damping = 0.4;
    a.motor.K = 0.112985; a.motor.J = 1e4; a.motor.i_max = 6; a.friction.stiction_window = 1e-3;
    fa_design_opts_default(&o);
    ck_assert_msg(fa_design_arm(&a, &o, &d, err, sizeof err) == 0, "%s", err);
    sim_open(&s, &a, 0, 2e-4, 3);
    fa_sim_perturb(&s, 1, 0.05);
    for (int k = 0; k < N; k++) {
        fa_sample m;
        fa_sim_measure(&s, &m);
        t[k] = m.t; y[k] = m.theta[1];
        fa_sim_step(&s, 0.0);
    }
    fa_sim_free(&s);
    ck_assert_msg(fa_identify_modes(t, y, N, 2, &f, err, sizeof err) == 0, "%s", err);
    for (int k = 0; k < 2; k++) {
        ck_assert_msg(fabs(f.omega[k] / d.omega[k] - 1.0) < 3e-3, "mode %d: omega %g, designed %g (FFT start %g)", k + 1, f.omega[k],
                      d.omega[k], f.omega_fft[k]);
        ck_assert_msg(fabs(f.zeta[k] - d.zeta[k]) < 2e-3, "mode %d: zeta %g, designed %g", k + 1, f.zeta[k], d.zeta[k]);
    }
    ck_assert_msg(f.rms < 4e-4, "residual %g rad (noise 2e-4)", f.rms);
    /* both modes stand out of the noise, their frequencies known to well within 10 % */
    for (int k = 0; k < 2; k++)
        ck_assert_msg(f.supported[k] && 1.96 * f.omega_se[k] < 0.01 * f.omega[k] && f.part_rms[k] > 2.0 * f.rms,
                      "mode %d: ± %g rad/s, part %g rad against %g", k + 1, 1.96 * f.omega_se[k], f.part_rms[k], f.rms);
    /* a single mode asked of a two-mode trace fits the stronger one only: a worse residual */
    fa_modes_fit g;
    ck_assert_int_eq(fa_identify_modes(t, y, N, 1, &g, err, sizeof err), 0);
    ck_assert(g.rms > 2.0 * f.rms);
}
END_TEST

/* One mode in the trace (6.6 rad/s, ζ 0.02, 50 mrad, 0.2 mrad of noise), two asked for (a
 * two-mass config): the second "mode" is fitted to the noise and flagged as not supported by
 * the data (its part below twice the residual or its frequency unknown to 10 %); the real one
 * is supported, with a 95 % interval that holds the true frequency.  Asked for one, it is. */
START_TEST(test_modes_noise_not_supported)
{
    enum { N = 1500 };
    static double t[N], y[N];
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 7);
    const double w = 6.6, z = 0.02;
    for (int k = 0; k < N; k++) {
        t[k] = 0.002 * k;
        y[k] = 0.05 * exp(-z * w * t[k]) * cos(w * sqrt(1.0 - z * z) * t[k]) + gsl_ran_gaussian(r, 2e-4);
    }
    gsl_rng_free(r);
    fa_modes_fit f;
    char err[256];
    ck_assert_msg(fa_identify_modes(t, y, N, 2, &f, err, sizeof err) == 0, "%s", err);
    int real = fabs(f.omega[0] - w) < fabs(f.omega[1] - w) ? 0 : 1, ghost = 1 - real;
    for (int k = 0; k < 2; k++)
        printf("fitted mode %d: %.6g ± %.3g rad/s, part %.3g rad RMS, residual %.3g rad RMS: %s\n", k + 1, f.omega[k],
               1.96 * f.omega_se[k], f.part_rms[k], f.rms, f.supported[k] ? "supported" : "not supported");
    ck_assert_msg(f.supported[real] && fabs(f.omega[real] - w) < 1.96 * f.omega_se[real] + 1e-9,
                  "the real mode: %g ± %g rad/s", f.omega[real], 1.96 * f.omega_se[real]);
    ck_assert_msg(!f.supported[ghost], "a mode at %g rad/s fitted to noise (part %g rad, residual %g, ± %g rad/s) is "
                  "reported as supported", f.omega[ghost], f.part_rms[ghost], f.rms, 1.96 * f.omega_se[ghost]);
    ck_assert_msg(fa_identify_modes(t, y, N, 1, &f, err, sizeof err) == 0, "%s", err);
    ck_assert(f.supported[0] && fabs(f.omega[0] - w) < 1e-2);
}
END_TEST

/* Velocity steps of the paper's motor with the beam taken off (its oscillation would be a
 * torque the regression does not model) at five current levels, a 20000-count encoder:
 * Coulomb friction (0.132 A) and V/K within 2 %, J/K within 5 %. */
START_TEST(test_friction_steps)
{
    fa_arm a;
    fa_sim s;
    fa_friction_fit f;
    char err[256];
    static const double level[] = {0.3, 0.6, 1.0, -0.4, -0.8};
    enum { PER = 1000, N = 5 * PER };
    static double t[N], th[N], cur[N];
    paper_single(&a, 0);
    sim_open(&s, &a, 20000, 0, 5);
    for (int k = 0; k < N; k++) {
        fa_sample m;
        fa_sim_measure(&s, &m);
        t[k] = m.t; th[k] = m.theta_m; cur[k] = m.current;
        fa_sim_step(&s, level[k / PER]);
    }
    fa_sim_free(&s);
    ck_assert_msg(fa_identify_friction(t, th, cur, N, &f, err, sizeof err) == 0, "%s", err);
    double cA = 0.014914 / 0.112985, vA = 6.322469e-4 / 0.112985;
    ck_assert_msg(fabs(f.coulomb_pos_A / cA - 1) < 0.02 && fabs(f.coulomb_neg_A / cA - 1) < 0.02, "Coulomb %g / %g A, true %g A",
                  f.coulomb_pos_A, f.coulomb_neg_A, cA);
    ck_assert_msg(fabs(f.viscous_A / vA - 1) < 0.02, "V/K %g, true %g", f.viscous_A, vA);
    ck_assert_msg(fabs(f.inertia_A / (2.861311e-4 / 0.112985) - 1) < 0.05, "J/K %g, true %g", f.inertia_A, 2.861311e-4 / 0.112985);
    ck_assert(f.n_used > 500);
}
END_TEST

/* A 0.5 A current step of the motor (eq. 64: K/J = 394.8715, V/J = 2.209641), encoder with
 * 20000 counts per turn, the Coulomb level known from the friction fit: both within 1 %. */
START_TEST(test_current_step)
{
    fa_arm a;
    fa_sim s;
    fa_step_fit f;
    char err[256];
    enum { N = 500 };
    static double t[N], th[N], cur[N];
    paper_single(&a, 0);
    sim_open(&s, &a, 20000, 0, 9);
    for (int k = 0; k < N; k++) {
        fa_sample m;
        fa_sim_measure(&s, &m);
        t[k] = m.t; th[k] = m.theta_m; cur[k] = m.current;
        fa_sim_step(&s, k >= 30 ? 0.5 : 0.0);
    }
    fa_sim_free(&s);
    ck_assert_msg(fa_identify_current_step(t, th, cur, N, 0.014914 / 0.112985, &f, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(fabs(f.K_over_J / 394.8715 - 1) < 0.01, "K/J %g, true 394.8715", f.K_over_J);
    ck_assert_msg(fabs(f.V_over_J / 2.209641 - 1) < 0.01, "V/J %g, true 2.209641", f.V_over_J);
    ck_assert_double_eq_tol(f.i0, 0.5, 1e-12);
}
END_TEST


/* The CLI on simulated traces written as CSV: `flexarm-run identify` reports, writes the
 * suggested config lines (J within 1 %), the fits as .dat, the gnuplot script, and the PNGs
 * when gnuplot is installed; a malformed CSV is an error at its line. */
static void write_csv(const char *path, const double *t, const double *th, const double *tip, const double *cur, int n)
{
    FILE *f = fopen(path, "w");
    ck_assert(f != NULL);
    fprintf(f, "t_s,theta_m_rad,tip_rad,current_A\n");
    for (int k = 0; k < n; k++) fprintf(f, "%.6f,%.17g,%.17g,%.17g\n", t[k], th[k], tip[k], cur[k]);
    fclose(f);
}

START_TEST(test_cli_identify)
{
    enum { N = 1500 };
    static double t[N], th[N], tip[N], cur[N];
    char dir[] = "/tmp/flexarm-identify-XXXXXX", path[256], cmd[1024], line[256];
    fa_arm a;
    fa_sim s;
    ck_assert(mkdtemp(dir) != NULL);
    /* free oscillation of the single-mass beam, motor held */
    paper_single(&a, 0);
    a.motor.J = 1e4;
    sim_open(&s, &a, 0, 2e-4, 11);
    fa_sim_perturb(&s, 0, 0.05);
    for (int k = 0; k < N; k++) {
        fa_sample m;
        fa_sim_measure(&s, &m);
        t[k] = m.t; th[k] = m.theta_m; tip[k] = m.theta[0]; cur[k] = m.current;
        fa_sim_step(&s, 0.0);
    }
    fa_sim_free(&s);
    snprintf(path, sizeof path, "%s/free.csv", dir);
    write_csv(path, t, th, tip, cur, N);
    /* current step of the motor */
    paper_single(&a, 0);
    sim_open(&s, &a, 20000, 0, 12);
    for (int k = 0; k < 500; k++) {
        fa_sample m;
        fa_sim_measure(&s, &m);
        t[k] = m.t; th[k] = m.theta_m; tip[k] = m.theta[0]; cur[k] = m.current;
        fa_sim_step(&s, k >= 30 ? 0.5 : 0.0);
    }
    fa_sim_free(&s);
    snprintf(path, sizeof path, "%s/step.csv", dir);
    write_csv(path, t, th, tip, cur, 500);
    /* planted in the output directory: a symlink at a plot's name, an earlier run's fit
     * (no --friction this time), a file of the user's */
    snprintf(cmd, sizeof cmd, "mkdir %s/out && echo precious > %s/victim && ln -s ../victim %s/out/modes.png && "
             "ln -s ../victim %s/out/identify.txt && echo old > %s/out/friction.dat && echo mine > %s/out/keep.txt",
             dir, dir, dir, dir, dir, dir);
    ck_assert_int_eq(system(cmd), 0);
    snprintf(cmd, sizeof cmd, "${FLEXARM_RUN:-build/flexarm-run} identify data/single_mass_scheme1.ini --modes %s/free.csv --current-step %s/step.csv "
             "--out %s/out --quiet 2>&1", dir, dir, dir);
    ck_assert_int_eq(WEXITSTATUS(system(cmd)), 0);
    snprintf(cmd, sizeof cmd, "grep -qx precious %s/victim && [ -f %s/out/identify.txt ] && [ ! -L %s/out/identify.txt ] && "
             "[ ! -e %s/out/friction.dat ] && [ -f %s/out/keep.txt ] && [ ! -L %s/out/modes.png ] && "
             "[ -z \"$(ls -A %s/out | grep '^\\.')\" ]", dir, dir, dir, dir, dir, dir, dir);
    ck_assert_msg(system(cmd) == 0, "identify followed a symlink, kept a stale fit or left a temporary file");
    /* an --out of 600 characters is used whole */
    snprintf(cmd, sizeof cmd, "d=%s/$(printf '%%0200d/%%0200d/%%0194d' 0 0 0) && ${FLEXARM_RUN:-build/flexarm-run} identify "
             "data/single_mass_scheme1.ini --current-step %s/step.csv --out $d --quiet 2>&1 && [ -s $d/identify.ini ]", dir, dir);
    ck_assert_msg(system(cmd) == 0, "identify --out of 600 characters");
    /* a config name with a newline adds no key to identify.ini (the newline is literal inside
     * the shell's double quotes) */
    snprintf(cmd, sizeof cmd, "cp data/single_mass_scheme1.ini \"%s/n\nK = 9.ini\" && ${FLEXARM_RUN:-build/flexarm-run} identify "
             "\"%s/n\nK = 9.ini\" --current-step %s/step.csv --out %s/inj --quiet 2>&1 && [ -s %s/inj/identify.ini ] && "
             "! grep -q '^K = 9' %s/inj/identify.ini", dir, dir, dir, dir, dir, dir);
    ck_assert_msg(system(cmd) == 0, "a newline in the config name added keys to identify.ini");
    snprintf(path, sizeof path, "%s/out/identify.ini", dir);
    FILE *f = fopen(path, "r");
    ck_assert(f != NULL);
    double J = 0, num = 0;
    while (fgets(line, sizeof line, f)) {
        sscanf(line, "J = %lf", &J);
        sscanf(line, "num = %lf", &num);
    }
    fclose(f);
    ck_assert_msg(fabs(J / 2.861311e-4 - 1) < 0.01, "J = %g", J);
    ck_assert_msg(fabs(num / 43.75 - 1) < 0.005, "omega^2 = %g, beam 43.75", num);
    snprintf(path, sizeof path, "%s/out/modes.dat", dir);
    ck_assert_int_eq(access(path, R_OK), 0);
    snprintf(path, sizeof path, "%s/out/identify.gp", dir);
    ck_assert_int_eq(access(path, R_OK), 0);
    if (system("command -v gnuplot >/dev/null 2>&1") == 0) {
        snprintf(path, sizeof path, "%s/out/modes.png", dir);
        ck_assert_msg(access(path, R_OK) == 0, "no modes.png");
    }
    /* a malformed row: FILE:LINE, exit 2 */
    snprintf(cmd, sizeof cmd, "printf 't_s,tip_rad\n0,1\n0.003,x\n' > %s/bad.csv; ${FLEXARM_RUN:-build/flexarm-run} identify data/single_mass_scheme1.ini "
             "--modes %s/bad.csv --out %s/out2 --quiet 2>%s/err", dir, dir, dir, dir);
    ck_assert_int_eq(WEXITSTATUS(system(cmd)), 2);
    snprintf(path, sizeof path, "%s/err", dir);
    f = fopen(path, "r");
    ck_assert(f && fgets(line, sizeof line, f));
    fclose(f);
    ck_assert_msg(strstr(line, "bad.csv:3: error: not a row of numbers") != NULL, "%s", line);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("identify");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_modes_two_mass);
    tcase_add_test(tc, test_modes_noise_not_supported);
    tcase_add_test(tc, test_friction_steps);
    tcase_add_test(tc, test_current_step);
    tcase_add_test(tc, test_cli_identify);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

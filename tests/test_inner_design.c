/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_inner_design.c - the inner-loop design (paper §4.1): eq. 64's step figures, the
 * step response against M(z) (an independent derivation), the designed loop for the
 * paper's motor, random motors against the full simulator, and the config keys. */
#include <check.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "design/inner_design.h"
#include "model/discretize.h"
#include "support_run.h"

static const fa_inner_plant PAPER = {0.112985, 0.112985 / 394.8715, 2.209641 * 0.112985 / 394.8715, 0.003, 1, 6.0};

static fa_inner_ctrl ctrl2(double a0, double a1, double b0, double b1)
{
    fa_inner_ctrl c;
    memset(&c, 0, sizeof c);
    c.an[0] = a0; c.an[1] = a1; c.n_an = 2;
    c.bn[0] = b0; c.bn[1] = b1; c.n_bn = 2;
    c.ad[0] = c.bd[0] = 1.0; c.n_ad = c.n_bd = 1;
    return c;
}

/* eq. 64 (a, b of eqs. 27-28): 6.7 % overshoot, 5 % after 42 ms, 1 % after 69 ms
 * (docs/paper-numbers.md), peak a0 * 0.2 rad */
START_TEST(paper_loop_figures)
{
    fa_inner_ctrl c = ctrl2(17.442, -2.442, 6.667, -5.667);
    fa_inner_step_figures f;
    ck_assert_int_eq(fa_inner_step_eval(&PAPER, &c, 0.2, 0.0, &f), 0);
    ck_assert_msg(fabs(f.overshoot_pct - 6.7) < 0.05, "overshoot %g", f.overshoot_pct);
    ck_assert_msg(fabs(f.settling_1pct - 0.069) < 1e-9, "1 %% %g", f.settling_1pct);
    ck_assert_msg(fabs(f.settling_5pct - 0.042) < 1e-9, "5 %% %g", f.settling_5pct);
    ck_assert_msg(fabs(f.peak_current - 17.442 * 0.2) < 1e-12, "peak %g", f.peak_current);
    ck_assert(!f.saturates);
    ck_assert(f.pole_radius > 0.5 && f.pole_radius < 1.0);
}
END_TEST

/* the sampled response equals the step response of M(z) (eq. 36, fa_inner_loop_ztf_iir)
 * for random FIR and IIR controllers: two derivations, one by simulation of the
 * continuous motor, one by the discretised transfer function */
START_TEST(response_equals_Mz)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 9);
    for (int t = 0; t < 40; t++) {
        fa_inner_plant p = PAPER;
        p.K = 0.1;
        p.J = p.K / pow(10.0, 1.0 + 4.0 * gsl_rng_uniform(r));
        p.V = p.J * (t % 3 ? pow(10.0, -2.0 + 4.0 * gsl_rng_uniform(r)) : 0.0);
        p.T = pow(10.0, -4.0 + 2.0 * gsl_rng_uniform(r));
        p.delay = t % 2;
        p.i_limit = 0.0;
        fa_inner_ctrl c = ctrl2(gsl_rng_uniform(r) * 20, -gsl_rng_uniform(r) * 5, 1 + 5 * gsl_rng_uniform(r), 0);
        c.bn[1] = 1.0 - c.bn[0];
        if (t % 4 == 3) {   /* IIR, b(1) = 1 kept */
            c.ad[1] = -0.5 * gsl_rng_uniform(r); c.n_ad = 2;
            c.bd[1] = 0.4 * gsl_rng_uniform(r) - 0.2; c.n_bd = 2;
            c.bn[1] = 1.0 + c.bd[1] - c.bn[0];
        }
        fa_ztf za, zb, M;
        za.b = fa_poly_from_coeffs(c.an, c.n_an - 1);
        za.a = fa_poly_from_coeffs(c.ad, c.n_ad - 1);
        zb.b = fa_poly_from_coeffs(c.bn, c.n_bn - 1);
        zb.a = fa_poly_from_coeffs(c.bd, c.n_bd - 1);
        ck_assert_int_eq(fa_inner_loop_ztf_iir(p.K / p.J, p.V / p.J, &za, &zb, p.T, p.delay, &M), 0);
        enum { N = 60 };
        double u[N], y[N], th[N];
        for (int k = 0; k < N; k++) u[k] = 0.3;
        fa_ztf_filter(&M, u, y, N);
        ck_assert_int_eq(fa_inner_step_response(&p, &c, 0.3, th, N), 0);
        double scale = 1e-12;
        for (int k = 0; k < N; k++) scale = fmax(scale, fabs(y[k]));
        for (int k = 0; k < N; k++)
            ck_assert_msg(fabs(th[k] - y[k]) <= 1e-7 * scale, "t %d k %d: %.12g vs M(z) %.12g", t, k, th[k], y[k]);
    }
    gsl_rng_free(r);
}
END_TEST

/* §4.1 for the paper's motor: no overshoot, 1 % within 35 ms (the paper measured 30-33 ms,
 * Fig. 13), the current within 6 A for 200 mrad */
START_TEST(paper_motor_designs)
{
    fa_inner_design_opts o = {FA_INNER_LEAD, 0.2, 0.0, 0.035};
    fa_inner_design_result r;
    char err[256];
    ck_assert_int_eq(fa_inner_design(&PAPER, &o, &r, err, sizeof err), 0);
    ck_assert_msg(r.met, "%s", r.note);
    ck_assert(r.fig.overshoot_pct <= FA_INNER_OVERSHOOT_TOL_PCT);
    ck_assert(r.fig.settling_1pct > 0 && r.fig.settling_1pct <= 0.035);
    ck_assert(r.fig.peak_current <= 6.0);
    ck_assert(r.fig.settling_1pct >= r.bound);
    /* b(1) = 1 exactly: zero steady-state error */
    ck_assert(fabs((r.ctrl.bn[0] + r.ctrl.bn[1]) / (r.ctrl.bd[0] + r.ctrl.bd[1]) - 1.0) < 1e-12);
    /* the paper's FIR structure: the best is 36 ms, which misses 35 ms; the report says so */
    o.structure = FA_INNER_PAPER;
    ck_assert_int_eq(fa_inner_design(&PAPER, &o, &r, err, sizeof err), 0);
    ck_assert(!r.met);
    ck_assert_msg(fabs(r.fig.settling_1pct - 0.036) < 1e-9, "%g", r.fig.settling_1pct);
    ck_assert(r.fig.overshoot_pct <= FA_INNER_OVERSHOOT_TOL_PCT);
    ck_assert(strstr(r.note, "not reached") != NULL);
    ck_assert(r.ctrl.n_ad == 1 && r.ctrl.n_bd == 1);
    ck_assert(fabs(r.ctrl.bn[0] + r.ctrl.bn[1] - 1.0) < 1e-12);
    /* an impossible target is reported as such, with the time-optimal bound */
    o.structure = FA_INNER_LEAD;
    o.settling_target = 0.015;
    ck_assert_int_eq(fa_inner_design(&PAPER, &o, &r, err, sizeof err), 0);
    ck_assert(!r.met);
    ck_assert_msg(strstr(r.note, "impossible") != NULL, "%s", r.note);
    ck_assert(r.bound > 0.015 && r.bound < 0.025);
}
END_TEST

/* the time-optimal bound: no controller within the current limit beats it; for V = 0 it
 * has a closed form: 2 sqrt(1.01 S/a) - sqrt(0.04 S/a) */
START_TEST(settling_bound)
{
    fa_inner_plant p = PAPER;
    p.V = 0.0;
    p.delay = 0;
    double a = p.K / p.J * p.i_limit, S = 0.2;
    double t1 = sqrt(1.01 * S / a), tb = sqrt(0.04 * S / a);   /* switch at half of 1.01 S; brake the last 0.02 S */
    double expect = 2.0 * t1 - tb;
    ck_assert_msg(fabs(fa_inner_settling_bound(&p, S) - expect) < 1e-9, "%.12g vs %.12g", fa_inner_settling_bound(&p, S), expect);
    p.delay = 1;
    ck_assert(fabs(fa_inner_settling_bound(&p, S) - expect - p.T) < 1e-9);
    /* viscous friction slows the acceleration more than it helps the braking */
    ck_assert(fa_inner_settling_bound(&PAPER, S) > expect + p.T - 1e-6);
}
END_TEST

static const char *motor_ini(double K, double J, double V, double T, double ilim, double step, const char *design)
{
    static char buf[2048];
    snprintf(buf, sizeof buf,
             "[beam]\nM = 0.12136\nA = -5.3095\nB = 5.3095\n[motor]\nK = %.17g\nJ = %.17g\nV = %.17g\ncurrent_limit = %.17g\n"
             "[inner]\nperiod = %.17g\ndesign = %s\ndesign_step = %.17g\n"
             "[experiment]\ntype = motor_step\nstep_amplitude = %.17g\nstep_time = %.17g\nclamp_tip = true\n"
             "[sim]\nduration = %.17g\nsubsteps = 10\n",
             K, J, V, ilim, T, design, step, step, 3 * T, 400 * T);
    return buf;
}

/* random motors (K/J, V/J over decades, other periods): the design meets its targets (no
 * overshoot, current within the limit, stable) or says why, and the printed figures are
 * those of the full simulator running the designed loop */
START_TEST(random_motors_against_simulator)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 2026);
    fa_config *cfg = malloc(sizeof *cfg);
    for (int t = 0; t < 10; t++) {
        double K = pow(10.0, -2.0 + 2.0 * gsl_rng_uniform(r));
        double J = K / pow(10.0, 1.0 + 4.0 * gsl_rng_uniform(r));           /* K/J 10 .. 1e5 */
        double V = J * (t % 4 == 0 ? 0.0 : pow(10.0, -2.0 + 4.0 * gsl_rng_uniform(r)));   /* V/J 0, 0.01 .. 100 */
        double T = pow(10.0, -3.7 + 1.7 * gsl_rng_uniform(r));             /* 0.2 .. 10 ms */
        double ilim = 1.0 + 9.0 * gsl_rng_uniform(r), step = 0.05 + 0.5 * gsl_rng_uniform(r);
        const char *ini = fa_test_tmpfile(motor_ini(K, J, V, T, ilim, step, t % 2 ? "lead" : "paper"), ".ini");
        fa_test_load(cfg, ini, NULL, 0);
        ck_assert_msg(cfg->inner_design_met, "motor %d: %s", t, cfg->inner_design_note);
        fa_inner_step_figures f;
        ck_assert_int_eq(fa_config_inner_figures(cfg, step, &f), 0);
        ck_assert(f.overshoot_pct <= FA_INNER_OVERSHOOT_TOL_PCT);
        ck_assert(f.peak_current <= ilim * (1 + 1e-9));
        ck_assert(f.pole_radius < 1.0);
        ck_assert(f.settling_1pct > 0);
        if (f.settling_1pct > 300 * T) continue;   /* beyond the simulated time */
        fa_metrics m;
        ck_assert_int_eq(fa_test_simulate(cfg, &m, NULL), 0);
        ck_assert_msg(fabs(m.motor_settling_1pct - f.settling_1pct) < 0.5 * T, "motor %d: simulated %g s, printed %g s", t,
                      m.motor_settling_1pct, f.settling_1pct);
        ck_assert_msg(m.motor_overshoot_pct <= f.overshoot_pct + 1e-3, "motor %d: simulated %g %%, printed %g %%", t,
                      m.motor_overshoot_pct, f.overshoot_pct);
        ck_assert_msg(m.peak_current <= f.peak_current * (1 + 1e-6) + 1e-9 && m.peak_current >= 0.999 * f.peak_current,
                      "motor %d: simulated %g A, printed %g A", t, m.peak_current, f.peak_current);
    }
    free(cfg);
    gsl_rng_free(r);
}
END_TEST

/* an overshooting loop from given a, b is simulated with the figures printed */
START_TEST(given_loop_against_simulator)
{
    fa_config *cfg = malloc(sizeof *cfg);
    const char *sets[] = {"friction.coulomb=0", "inner.coulomb_comp=0", "coupling.h=0", "coupling.H=0",
                          "inner.decoupling=none", "experiment.step_time=0.009"};
    fa_test_load(cfg, FA_TEST_DATA("single_mass_motor_step.ini"), sets, 6);
    ck_assert(!cfg->inner_design);
    fa_inner_step_figures f;
    ck_assert_int_eq(fa_config_inner_figures(cfg, cfg->step_amplitude, &f), 0);
    fa_metrics m;
    ck_assert_int_eq(fa_test_simulate(cfg, &m, NULL), 0);
    ck_assert_msg(fabs(m.motor_settling_1pct - f.settling_1pct) < 1e-9, "%g vs %g", m.motor_settling_1pct, f.settling_1pct);
    ck_assert_msg(fabs(m.motor_overshoot_pct - f.overshoot_pct) < 0.05, "%g vs %g", m.motor_overshoot_pct, f.overshoot_pct);
    free(cfg);
}
END_TEST

/* the config keys: design replaces a, b (which are then not required); the Coulomb
 * compensation is taken off the current budget; the paper's motor meets the target */
START_TEST(config_design)
{
    fa_config *cfg = malloc(sizeof *cfg);
    const char *sets[] = {"inner.design=lead", "inner.settling_time=0.035"};
    fa_test_load(cfg, FA_TEST_DATA("single_mass_motor_step.ini"), sets, 2);
    ck_assert_msg(cfg->inner_design_met, "%s", cfg->inner_design_note);
    ck_assert(cfg->inner_a_den.n == 2 && cfg->inner_b_den.n == 2);
    fa_inner_step_figures f;
    ck_assert_int_eq(fa_config_inner_figures(cfg, 0.2, &f), 0);
    ck_assert(f.peak_current <= 6.0 - 0.132 + 1e-9);
    /* the full experiment: friction, its compensation, the coupling and its decoupling */
    fa_metrics m;
    ck_assert_int_eq(fa_test_simulate(cfg, &m, NULL), 0);
    ck_assert_msg(m.motor_overshoot_pct < 0.01, "%g", m.motor_overshoot_pct);
    ck_assert_msg(m.motor_settling_1pct <= 0.035 + 1e-9, "%g", m.motor_settling_1pct);
    ck_assert(m.peak_current <= 6.0 + 1e-9);
    ck_assert(fabs(m.motor_sse) < 1e-4);
    const char *bad = fa_test_tmpfile("[beam]\nM = 1\nA = -1\nB = 1\n[motor]\nK = 0.1\nJ = 1e-4\ncurrent_limit = 1\n"
                                      "[inner]\ndesign = paper\ncoulomb_comp = 2\n", ".ini");
    char err[512];
    ck_assert_int_eq(fa_config_load_designed(cfg, bad, NULL, 0, err, sizeof err), 2);
    ck_assert_msg(strstr(err, ":10: error: [inner] design") != NULL, "%s", err);
    free(cfg);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("inner_design");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, paper_loop_figures);
    tcase_add_test(tc, response_equals_Mz);
    tcase_add_test(tc, paper_motor_designs);
    tcase_add_test(tc, settling_bound);
    tcase_add_test(tc, random_motors_against_simulator);
    tcase_add_test(tc, given_loop_against_simulator);
    tcase_add_test(tc, config_design);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

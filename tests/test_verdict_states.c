/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_verdict_states.c - the run verdict on linear runs of random arms against the loop
 * model's spectral radius (every state judged, not only the tip), and friction hunting as a
 * limit cycle whatever the run's length (src/run/verdict.c). */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include "analysis/loop_model.h"
#include "config/config.h"
#include "run/run.h"
#include "run/verdict.h"
#include "support_run.h"

/* Linear runs: no friction, no compensation, no quantisation or noise, no clamp reached. */
static const char *const LINEAR[] = {
    "friction.coulomb=0",       "friction.coulomb_pos=0",  "friction.coulomb_neg=0", "inner.coulomb_comp=0",
    "inner.coulomb_comp_pos=0", "inner.coulomb_comp_neg=0", "motor.current_limit=1e15", "inner.current_limit=1e15",
    "sensors.encoder_cpr=0",    "sensors.tip_noise_std=0", "scheme.out_min=-1e12", "scheme.out_max=1e12",
    "scheme.allow_unstable=true", "scheme.feedforward=none", "trajectory.sizing=feedforward", "beam.max_deflection=1e9",
    "trajectory.start=0", "trajectory.end=0.001",
};
#define N_LINEAR (int)(sizeof LINEAR / sizeof LINEAR[0])

/* Random arms of 1-6 masses (fa_test_random_chain), scheme 3 by LQR or scheme 1 with the
 * paper's R(z) at 0.3 x, undamped or with 2 % modal damping, run linear and long enough that
 * the spectral radius ρ predicts a growth or decay of ARM_MARGIN = 1000 x between the verdict's
 * compared windows, with each window longer than two periods of the dominant mode: then the
 * dominant mode outgrows (or the transient outlasts) whatever else the move excited, whatever
 * their shares (a 10 x margin is not: a growing mode excited 10 x less than the move's transient
 * reads 0.93).  An arm is left out, counted as marginal, only when that run would exceed 40 s.
 * The move is 1 mrad (the loop is linear: every figure scales with it, the floor too), so a
 * growth of 1e5 stays far below the simulator's 1000 rad divergence stop.  On every other arm
 * `unstable` holds exactly when ρ > 1, and the run's own check against the model agrees. */
#define ARM_MARGIN 1000.0
START_TEST(random_arms_unstable_iff_rho_above_1)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *lm = malloc(sizeof *lm);
    char err[1024];
    int per_n[FA_MAX_MASSES + 1][2] = {{0}}, n_unstable = 0, n_stable = 0, n_marginal = 0, n_skipped = 0;
    for (unsigned seed = 1; seed <= 300; seed++) {
        int n = 1 + (int)(seed % 6), scheme = (seed / 6) % 2 ? 3 : 1;
        if (per_n[n][0] >= 2 && per_n[n][1] >= 2) continue;
        gsl_rng_set(r, seed);
        fa_test_chain_text txt;
        const char *sets[N_LINEAR + 16];
        int ns = 0;
        for (int i = 0; i < N_LINEAR; i++) sets[ns++] = LINEAR[i];
        ns += fa_test_random_chain(r, n, seed % 4 < 2, &txt, sets + ns);
        sets[ns++] = "inner.decoupling=exact";
        if (scheme == 1) sets[ns++] = "scheme.R_num=1.4673 -1.445451903";
        char damp[128] = "beam.modal_damping=";
        for (int i = 0; i < n; i++) strcat(damp, i ? " 0.02" : "0.02");
        if (seed % 3 == 0) sets[ns++] = damp;
        const char *base = scheme == 1 ? FA_TEST_DATA("two_mass_scheme1.ini") : FA_TEST_DATA("two_mass_scheme3.ini");
        fa_test_load(c, base, sets, ns);
        fa_arm arm;
        fa_config_arm(c, &arm);
        if (fa_controllers_build(c, &arm, ctl, err, sizeof err)) { n_skipped++; continue; }
        if (fa_loop_model_build(c, &arm, ctl, lm, err, sizeof err)) { n_skipped++; continue; }
        if (per_n[n][lm->rho > 1.0] >= 2) continue;
        double lam = log(lm->rho) / lm->T_outer, wd = fabs(cimag(fa_loop_s_plane(lm->eig[lm->i_max], lm->T_outer)));
        /* after the move: thirds of L; the windows' starts are 2L/3 apart, each L/3 long */
        double t_arr = c->traj_t0 + fa_controllers_trajectory_duration(ctl);
        double L = fmax(1.5 * log(ARM_MARGIN) / fmax(fabs(lam), 1e-300), wd > 0.0 ? 3.0 * 2.0 * 2.0 * M_PI / wd : 0.0);
        L = fmax(L, 0.5);
        if (!(t_arr + L + 0.2 < 40.0)) { n_marginal++; continue; }
        char dur[64];
        snprintf(dur, sizeof dur, "sim.duration=%.6g", t_arr + L + 0.2);
        sets[ns++] = dur;
        fa_test_load(c, base, sets, ns);
        fa_metrics m;
        int rc = fa_test_simulate_ctl(c, &arm, ctl, c->sim_duration, &m);
        if (rc) printf("seed %u: failed, rho %g lam %g dur %g n %d scheme %d\n", seed, lm->rho, lam, c->sim_duration, n, scheme);
        ck_assert_msg(rc == 0, "seed %u: the run failed", seed);
        fa_verdict v = m.verdict;
        fa_verdict_check_model(&v, c, lm->rho, lm->T_outer, m.peak_current);
        printf("random arm %u (%d masses, scheme %d, %s): rho %.6f (%.4g 1/s), %.4g s: %s (%s), growth tip %.3g, "
               "predicted %.3g, check %d\n", seed, n, scheme, seed % 3 == 0 ? "damped" : "undamped", lm->rho, lam,
               c->sim_duration, fa_status_name(v.status), v.unstable ? "unstable" : "-", v.growth, v.model_ratio,
               v.model_check);
        ck_assert_msg(v.window_len > 0.0, "seed %u: windows not assessed", seed);
        ck_assert_msg(v.unstable == (lm->rho > 1.0), "seed %u: rho %.6f but %s (growth %g, signal %d)", seed, lm->rho,
                      v.unstable ? "unstable" : fa_status_name(v.status), v.growth, v.unstable_signal);
        ck_assert_int_eq(v.model_check, FA_MODEL_AGREES);
        if (v.unstable) n_unstable++;
        else n_stable++;
        per_n[n][lm->rho > 1.0]++;
    }
    printf("random arms: %d unstable, %d stable (rho < 1), %d marginal (left out), %d not designed\n", n_unstable,
           n_stable, n_marginal, n_skipped);
    for (int n = 1; n <= 6; n++) ck_assert_msg(per_n[n][0] + per_n[n][1] >= 1, "no random arm of %d masses", n);
    ck_assert_int_ge(n_unstable, 3);
    ck_assert_int_ge(n_stable, 3);
    gsl_rng_free(r);
    free(c);
    free(ctl);
    free(lm);
}
END_TEST

/* Random arms of 2-6 masses under scheme 1 that are unstable as they run (ρ > 1), over 8 s:
 * where the growth is slow, the motor error, the current or a deflection grows past its floor
 * while the tip's envelope does not (the tip error's late / early below 1.5): the run is
 * `unstable` all the same, by that state. */
START_TEST(random_arms_internal_state_grows)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *lm = malloc(sizeof *lm);
    char err[1024];
    int found = 0, tried = 0;
    for (unsigned seed = 1; seed <= 200 && found < 3; seed++) {
        int n = 2 + (int)(seed % 5);
        gsl_rng_set(r, seed);
        fa_test_chain_text txt;
        const char *sets[N_LINEAR + 16];
        int ns = 0;
        for (int i = 0; i < N_LINEAR; i++) sets[ns++] = LINEAR[i];
        ns += fa_test_random_chain(r, n, seed % 4 < 2, &txt, sets + ns);
        sets[ns++] = "inner.decoupling=exact";
        sets[ns++] = "scheme.R_num=1.4673 -1.445451903";
        sets[ns++] = "sim.duration=8";
        fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets, ns);
        fa_arm arm;
        fa_config_arm(c, &arm);
        if (fa_controllers_build(c, &arm, ctl, err, sizeof err) || fa_loop_model_build(c, &arm, ctl, lm, err, sizeof err))
            continue;
        double lam = log(lm->rho) / lm->T_outer;
        if (!(lm->rho > 1.0) || lam * 8.0 > 13.0) continue;   /* stable, or past 1000 rad within 8 s */
        fa_metrics m;
        ck_assert_int_eq(fa_test_simulate_ctl(c, &arm, ctl, c->sim_duration, &m), 0);
        tried++;
        const fa_verdict *v = &m.verdict;
        if (v->unstable && v->unstable_signal != FA_VSIG_ERROR && v->growth < FA_VERDICT_GROWTH) {
            char nm[32];
            printf("random arm %u (%d masses): rho %.6f (%.3g 1/s): unstable by the %s (x %.3g), the tip's envelope x %.3g\n",
                   seed, n, lm->rho, lam, fa_verdict_signal_name(v->unstable_signal, nm, sizeof nm),
                   v->sig_growth[v->unstable_signal], v->growth);
            found++;
        }
    }
    printf("internal states: %d of %d unstable arms grew with the tip calm\n", found, tried);
    ck_assert_int_ge(found, 3);
    gsl_rng_free(r);
    free(c);
    free(ctl);
    free(lm);
}
END_TEST

/* Simulate a shipped config with --set lines; its metrics. */
static fa_metrics run_shipped(const char *path, const char *const *sets, int n)
{
    fa_config *c = malloc(sizeof *c);
    fa_metrics m;
    fa_test_load(c, path, sets, n);
    ck_assert_int_eq(fa_test_simulate(c, &m, NULL), 0);
    free(c);
    return m;
}

/* single_mass_scheme1 with 3x the Coulomb friction hunts at ±1.82 mrad with a 0.28 s period
 * (the linear loop is stable, ρ 0.9925): a limit cycle whatever the run's length once its
 * windows hold the cycle (1.5-6 s), undetermined while they do not (0.8 s and 1 s: 0.125 s and
 * 0.19 s windows, the cycle still building up), never unstable. */
START_TEST(friction_hunting_is_a_limit_cycle)
{
    static const char *const durs[] = {"sim.duration=0.8", "sim.duration=1", "sim.duration=1.5", "sim.duration=2",
                                       "sim.duration=3", "sim.duration=6"};
    for (int k = 0; k < 6; k++) {
        const char *sets[] = {"friction.coulomb=0.044742", durs[k]};
        fa_metrics m = run_shipped(FA_TEST_DATA("single_mass_scheme1.ini"), sets, 2);
        const fa_verdict *v = &m.verdict;
        if (v->limit_cycle)
            printf("3x friction, %s s: limit_cycle, amplitude %.4g mrad, period %.4g s, windows %.3g s\n", durs[k] + 13,
                   1e3 * v->cycle_amplitude, v->cycle_period, v->window_len);
        else
            printf("3x friction, %s s: %s, late envelope %.4g mrad, windows %.3g s\n", durs[k] + 13,
                   fa_status_name(v->status), 1e3 * v->env_late, v->window_len);
        ck_assert_msg(!v->unstable, "%s: unstable", durs[k]);
        if (k < 2) {
            ck_assert_msg(v->status == FA_STATUS_UNDETERMINED, "%s: %s", durs[k], fa_status_name(v->status));
            continue;
        }
        ck_assert_msg(v->status == FA_STATUS_LIMIT_CYCLE, "%s: %s", durs[k], fa_status_name(v->status));
        ck_assert_msg(fabs(v->cycle_amplitude - 1.82e-3) < 0.05e-3, "%s: amplitude %g", durs[k], v->cycle_amplitude);
        ck_assert_msg(fabs(v->cycle_period - 0.28) < 0.01, "%s: period %g", durs[k], v->cycle_period);
        ck_assert_msg(m.tip_settling_2pct >= 0.0, "%s: a 1.8 mrad cycle is within the 4 mrad band", durs[k]);
    }
}
END_TEST

/* two_mass_scheme1 with 3x friction for 3 s: a ±19.5 mrad tip cycle (10 % of the move) to the
 * end; it only swings through the 2 % band in the last samples, so it has no settling time. */
START_TEST(swinging_through_the_band_is_not_settled)
{
    const char *sets[] = {"friction.coulomb=0.044742", "sim.duration=3"};
    fa_metrics m = run_shipped(FA_TEST_DATA("two_mass_scheme1.ini"), sets, 2);
    ck_assert_msg(m.tip_settling_2pct < 0.0 && m.tip_settling_5pct < 0.0, "settles at %g s (2 %%), %g s (5 %%)",
                  m.tip_settling_2pct, m.tip_settling_5pct);
    ck_assert(m.verdict.not_settled && m.verdict.limit_cycle);
    ck_assert_int_eq(m.verdict.status, FA_STATUS_LIMIT_CYCLE);
    ck_assert_msg(fabs(m.verdict.cycle_amplitude - 19.5e-3) < 1e-3, "amplitude %g", m.verdict.cycle_amplitude);
    /* the shipped run settles, with a first-mode period (1.045 s) in the band before its end */
    m = run_shipped(FA_TEST_DATA("two_mass_scheme1.ini"), NULL, 0);
    ck_assert_msg(m.verdict.status == FA_STATUS_OK && fabs(m.tip_settling_2pct - 0.787) < 0.002, "%s, %g s",
                  fa_status_name(m.verdict.status), m.tip_settling_2pct);
    ck_assert_double_eq_tol(m.verdict.dwell, 2.0 * M_PI / 6.014029, 1e-5);
}
END_TEST

/* A motor that never moves is not ok: a torque constant of 1e-12, or a Coulomb friction of
 * 1e6 N·m (the motor gives 0.68 N·m; 1e308 is refused as out of range), keeps the whole 0.2 rad
 * step as error. */
START_TEST(a_motor_that_never_moves_is_not_reached)
{
    const char *k[] = {"motor.K=1e-12"};
    fa_metrics m = run_shipped(FA_TEST_DATA("single_mass_motor_step.ini"), k, 1);
    ck_assert_msg(m.verdict.status == FA_STATUS_NOT_REACHED && fabs(m.motor_sse - 0.2) < 1e-6, "%s, error %g",
                  fa_status_name(m.verdict.status), m.motor_sse);
    const char *f[] = {"friction.coulomb=1e6"};
    m = run_shipped(FA_TEST_DATA("two_mass_motor_step.ini"), f, 1);
    ck_assert_msg(m.verdict.status == FA_STATUS_NOT_REACHED, "%s", fa_status_name(m.verdict.status));
    /* as shipped: reached, ok */
    ck_assert_int_eq(run_shipped(FA_TEST_DATA("single_mass_motor_step.ini"), NULL, 0).verdict.status, FA_STATUS_OK);
    ck_assert_int_eq(run_shipped(FA_TEST_DATA("two_mass_motor_step.ini"), NULL, 0).verdict.status, FA_STATUS_OK);
}
END_TEST

int main(void)
{
    setvbuf(stdout, NULL, _IOLBF, 0);
    Suite *s = suite_create("verdict_states");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, random_arms_unstable_iff_rho_above_1);
    tcase_add_test(tc, random_arms_internal_state_grows);
    tcase_add_test(tc, friction_hunting_is_a_limit_cycle);
    tcase_add_test(tc, swinging_through_the_band_is_not_settled);
    tcase_add_test(tc, a_motor_that_never_moves_is_not_reached);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}

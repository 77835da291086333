/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_verdict.c - run verdicts (status unstable / limit / saturated / ok, src/run/verdict.c)
 * and moves sized by the closed loop (src/run/sizing.c): the rules on synthetic signals, runs
 * made to diverge, to over-deflect and to starve of current, the shipped configs, bisection
 * optimality on perturbed arms, and the acceleration a quasi-parabola really reaches. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/config.h"
#include "run/run.h"
#include "run/verdict.h"
#include "sim/sim.h"
#include "support_run.h"

/* ---------- the rules on synthetic signals ---------- */

/* Feed a verdict accumulator a move that arrives at t_arr, then an error
 * amp exp(sigma (t - t_arr)) sin(40 t); the current sits at the limit over [t0, t0 + t_sat).
 * The settling dwell is synthetic_dwell (0.2 s unless a test sets it). */
static double synthetic_dwell = 0.2;
static fa_verdict synthetic(const fa_config *c, double t_arr, double amp, double sigma, double t_sat, double defl)
{
    fa_verdict_acc a;
    fa_verdict v;
    fa_verdict_init(&a, c);
    fa_verdict_set_dwell(&a, synthetic_dwell);
    long steps = (long)floor(c->sim_duration / c->inner_period + 0.5) + 1;
    for (long k = 0; k < steps; k++) {
        double t = k * c->inner_period, moving = t < t_arr;
        double ref = moving ? c->traj_start + (c->traj_end - c->traj_start) * (t > c->traj_t0 ? (t - c->traj_t0) / (t_arr - c->traj_t0) : 0.0)
                            : c->traj_end;
        double e = moving ? 0.0 : amp * exp(sigma * (t - t_arr)) * sin(40.0 * t);
        double i = t >= c->traj_t0 && t < c->traj_t0 + t_sat ? -c->motor_current_limit : 0.3;
        fa_verdict_add(&a, t, ref, e, ref + e, i);
    }
    fa_verdict_finish(&a, defl, &v);
    return v;
}

/* The same move; after it, every signal given by a function of τ = t - t_arr (NULL: 0): the
 * error, the motor error, the current (the move's own current is 2 A), the deflection of
 * mass 1 of 2; the output is the reference plus the error plus out_offset. */
typedef double (*sig_fn)(double tau);
static fa_verdict synthetic_states(const fa_config *c, double t_arr, sig_fn err, sig_fn motor, sig_fn cur, sig_fn defl1,
                                   double out_offset)
{
    fa_verdict_acc a;
    fa_verdict v;
    fa_verdict_init(&a, c);
    fa_verdict_set_dwell(&a, synthetic_dwell);
    long steps = (long)floor(c->sim_duration / c->inner_period + 0.5) + 1;
    for (long k = 0; k < steps; k++) {
        double t = k * c->inner_period, tau = t - t_arr, moving = t < t_arr;
        double ref = moving ? c->traj_start + (c->traj_end - c->traj_start) * (t > c->traj_t0 ? (t - c->traj_t0) / (t_arr - c->traj_t0) : 0.0)
                            : c->traj_end;
        double e = moving || !err ? 0.0 : err(tau);
        double i = moving ? (t >= c->traj_t0 ? 2.0 : 0.0) : cur ? cur(tau) : 0.0;
        double d[2] = {moving || !defl1 ? 0.0 : defl1(tau), 0.0};
        fa_verdict_add(&a, t, ref, e, ref + e + out_offset, i);
        fa_verdict_add_states(&a, moving || !motor ? 0.0 : motor(tau), d, 2);
    }
    fa_verdict_finish(&a, 0.1, &v);
    return v;
}

static double f_decay(double tau) { return 4e-3 * exp(-3.0 * tau); }
static double f_decay_osc(double tau) { return 4e-3 * exp(-3.0 * tau) * cos(40.0 * tau); }
static double f_grow_osc(double tau) { return 2e-3 * exp(2.5 * tau) * sin(60.0 * tau); }
static double f_cur_grow(double tau) { return 0.2 * exp(2.5 * tau) * sin(60.0 * tau); }
static double f_cycle(double tau) { return 1.8e-3 * sin(2.0 * M_PI * tau / 0.28); }

/* The summary's modal split of the residual (fa_metrics): after the move arrives, the tip
 * is end + c + A1 sin(ω1 τ + 0.3) + A2 cos(ω2 τ) at the two-mass arm's natural frequencies
 * (6.014, 40.01 rad/s); the fit returns A1 and A2 and no misfit.  Also with one mode only. */
static void residual_split(double A1, double A2, fa_metrics *m)
{
    fa_config c;
    fa_metrics_acc *a = malloc(sizeof *a);
    fa_test_load(&c, FA_TEST_DATA("two_mass_scheme1.ini"), NULL, 0);
    ck_assert(a != NULL);
    fa_metrics_init(a, &c);
    ck_assert_int_eq(a->n_modes, 2);
    ck_assert_msg(fabs(a->modal_omega[0] - 6.014029) < 1e-4 && fabs(a->modal_omega[1] - 40.011656) < 1e-4, "ω %g %g",
                  a->modal_omega[0], a->modal_omega[1]);
    long steps = (long)floor(c.sim_duration / c.inner_period + 0.5);
    double t_arr = 0.43;
    for (long k = 0; k < steps; k++) {
        fa_trace_row r;
        memset(&r, 0, sizeof r);
        r.t = k * c.inner_period;
        double tau = r.t - t_arr;
        r.theta_ref = tau < 0 ? c.traj_start + (c.traj_end - c.traj_start) * fmax(0.0, r.t - c.traj_t0) / (t_arr - c.traj_t0)
                              : c.traj_end;
        double tip = tau < 0 ? r.theta_ref
                             : c.traj_end + 1e-3 + A1 * sin(a->modal_omega[0] * tau + 0.3) + A2 * cos(a->modal_omega[1] * tau);
        r.theta_nr = r.theta_ref;
        r.theta[0] = r.theta[1] = r.theta_m = tip;
        fa_metrics_add(a, &r, 2);
    }
    fa_metrics_finish(a, m);
    free(a);
}

START_TEST(test_residual_modes)
{
    fa_metrics m;
    residual_split(0.004, 0.002, &m);   /* 2 % and 1 % of the 0.2 rad move */
    ck_assert_int_eq(m.n_modes, 2);
    ck_assert_msg(fabs(m.tip_residual_mode_pct[0] - 2.0) < 1e-6 && fabs(m.tip_residual_mode_pct[1] - 1.0) < 1e-6,
                  "modes %g %% %g %%", m.tip_residual_mode_pct[0], m.tip_residual_mode_pct[1]);
    ck_assert_msg(m.tip_residual_fit_pct < 1e-6, "misfit %g %%", m.tip_residual_fit_pct);
    residual_split(0.0, 0.005, &m);
    ck_assert_msg(m.tip_residual_mode_pct[0] < 1e-6 && fabs(m.tip_residual_mode_pct[1] - 2.5) < 1e-6, "modes %g %% %g %%",
                  m.tip_residual_mode_pct[0], m.tip_residual_mode_pct[1]);
}
END_TEST

/* the synthetic signals are laid over the shipped single-mass run at 1 s */
static const char *const ONE_S[] = {"sim.duration=1"};

START_TEST(test_rules_synthetic)
{
    fa_config c;
    fa_test_load(&c, FA_TEST_DATA("single_mass_scheme1.ini"), ONE_S, 1);   /* 0.2 rad move, 1 s, 6 A, 400 mrad */
    ck_assert(c.beam_max_deflection == 0.4);
    /* a growing oscillation after the move: unstable; the same decaying: ok */
    fa_verdict v = synthetic(&c, 0.35, 5e-3, 3.0, 0.0, 0.1);
    ck_assert_int_eq(v.status, FA_STATUS_UNSTABLE);
    ck_assert_int_eq(v.unstable_signal, FA_VSIG_ERROR);
    ck_assert_msg(v.growth > 2.5 && v.growth < 5.0, "growth %g", v.growth);
    v = synthetic(&c, 0.35, 5e-3, -3.0, 0.0, 0.1);
    ck_assert_int_eq(v.status, FA_STATUS_OK);
    ck_assert_msg(v.growth < 0.4, "growth %g", v.growth);
    /* constant amplitude above the floor: a limit cycle (friction hunting), not growth; its
     * period 2π/40 s is within the 0.208 s windows */
    v = synthetic(&c, 0.35, 5e-3, 0.0, 0.0, 0.1);
    ck_assert_msg(v.status == FA_STATUS_LIMIT_CYCLE && !v.unstable, "status %s", fa_status_name(v.status));
    ck_assert_msg(fabs(v.cycle_period - 2.0 * M_PI / 40.0) < 2.0 * c.inner_period, "period %g", v.cycle_period);
    ck_assert_msg(fabs(v.cycle_amplitude - 5e-3) < 5e-3 * 0.01, "amplitude %g", v.cycle_amplitude);
    /* ... below the floor (noise): ok */
    ck_assert_int_eq(synthetic(&c, 0.35, 5e-4, 0.0, 0.0, 0.1).status, FA_STATUS_OK);
    /* growth far below the floor (0.5 % of the move) is rounding, not instability */
    v = synthetic(&c, 0.35, 1e-7, 3.0, 0.0, 0.1);
    ck_assert_int_eq(v.unstable, 0);
    ck_assert_double_eq_tol(v.floor, 1e-3, 1e-15);
    /* held by saturation but larger than the move: a bounded divergence */
    v = synthetic(&c, 0.35, 0.5, 0.0, 0.0, 0.1);
    ck_assert_int_eq(v.status, FA_STATUS_UNSTABLE);
    /* the windows start after the last disturbance: growth that ends before it does not count */
    c.motor_disturbance = 0.01;
    c.motor_disturbance_time = 0.7;
    v = synthetic(&c, 0.35, 5e-3, 3.0, 0.0, 0.1);
    ck_assert_msg(v.window_start >= 0.7 - 1e-9, "window from %g s", v.window_start);
    c.motor_disturbance = 0.0;
    /* limit: strictly above [beam] max_deflection */
    ck_assert_int_eq(synthetic(&c, 0.35, 1e-4, -3.0, 0.0, 0.4001).status, FA_STATUS_LIMIT);
    ck_assert_int_eq(synthetic(&c, 0.35, 1e-4, -3.0, 0.0, 0.4).status, FA_STATUS_OK);
    /* saturated: at the limit for >= 20 % of the move (t0 = 0.05 to the arrival at 0.35 s) */
    v = synthetic(&c, 0.35, 1e-4, -3.0, 0.08, 0.1);
    ck_assert_int_eq(v.status, FA_STATUS_SATURATED);
    ck_assert_msg(fabs(v.sat_share - 0.08 / 0.303) < 0.02, "share %g", v.sat_share);
    ck_assert_int_eq(synthetic(&c, 0.35, 1e-4, -3.0, 0.04, 0.1).status, FA_STATUS_OK);
    /* every rule at once: the most severe names the status, all are listed */
    v = synthetic(&c, 0.35, 5e-3, 3.0, 0.08, 0.5);
    ck_assert_int_eq(v.status, FA_STATUS_UNSTABLE);
    ck_assert(v.limit && v.saturated && v.unstable);
    FILE *f = tmpfile();
    ck_assert_int_eq(fa_verdict_warn(f, "x", &v), 4);   /* and not_settled: it grows out of the band */
    fa_verdict_write_ini(f, &v, 0);
    rewind(f);
    char buf[8192];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    ck_assert_msg(strstr(buf, "status = unstable\n") && strstr(buf, "verdicts = unstable limit saturated not_settled") &&
                  strstr(buf, "unstable_signal = error "), "%s", buf);
    ck_assert_str_eq(fa_status_name(FA_STATUS_FAILED), "failed");
}
END_TEST

/* The windows and the envelope on a monotonic decay e(τ) = 4 mrad exp(-3 τ): the 1 s run's
 * 96 blocks of 1/96 s; the move arrives at 0.35 s, so the compared part is blocks 34..95 (the
 * last sample at 1 s falls in the last block), 62 blocks, thirds of 20: early [34, 54), late
 * [76, 96) / 96 s.  A decay's envelope over a window is its value at the window's first
 * sample: both are known to rounding. */
START_TEST(test_rules_windows_exact)
{
    fa_config c;
    fa_test_load(&c, FA_TEST_DATA("single_mass_scheme1.ini"), ONE_S, 1);
    ck_assert(c.sim_duration == 1.0 && c.inner_period == 0.003);
    fa_verdict v = synthetic_states(&c, 0.35, f_decay, NULL, NULL, NULL, 0.0);
    ck_assert_double_eq_tol(v.window_start, 34.0 / 96.0, 1e-12);
    ck_assert_double_eq_tol(v.window_mid, 54.0 / 96.0, 1e-12);
    ck_assert_double_eq_tol(v.window_late, 76.0 / 96.0, 1e-12);
    ck_assert_double_eq_tol(v.window_len, 20.0 / 96.0, 1e-12);
    ck_assert_double_eq_tol(v.window_end, 333 * 0.003, 1e-12);
    /* the first samples at or after 76/96 s and 34/96 s: k = 264 (0.792 s) and 119 (0.357 s) */
    double late = f_decay(264 * 0.003 - 0.35), early = f_decay(119 * 0.003 - 0.35);
    ck_assert_msg(fabs(v.env_late - late) <= 1e-12 * late, "late envelope %.17g, want %.17g", v.env_late, late);
    ck_assert_msg(fabs(v.env_early - early) <= 1e-12 * early, "early envelope %.17g, want %.17g", v.env_early, early);
    ck_assert_msg(fabs(v.growth - late / early) <= 1e-12 * late / early, "growth %.17g", v.growth);
    ck_assert_int_eq(v.status, FA_STATUS_OK);
}
END_TEST

/* The current's saturation band: 0.995 x the limit counts as at the limit (a rig's measured
 * current sits below the amplifier's clamp): 0.997 x it for the whole move is saturated,
 * 0.994 x it is not. */
START_TEST(test_rules_saturation_band)
{
    fa_config c;
    fa_test_load(&c, FA_TEST_DATA("single_mass_scheme1.ini"), ONE_S, 1);
    double lim = c.inner_current_limit < c.motor_current_limit ? c.inner_current_limit : c.motor_current_limit;
    for (int pass = 0; pass < 2; pass++) {
        double level = pass ? 0.994 : 0.997;
        fa_verdict_acc a;
        fa_verdict v;
        fa_verdict_init(&a, &c);
        fa_verdict_set_dwell(&a, 0.2);
        long steps = (long)floor(c.sim_duration / c.inner_period + 0.5) + 1;
        for (long k = 0; k < steps; k++) {
            double t = k * c.inner_period, moving = t < 0.35;
            double ref = moving ? c.traj_start + (c.traj_end - c.traj_start) * (t > c.traj_t0 ? (t - c.traj_t0) / (0.35 - c.traj_t0) : 0.0)
                                : c.traj_end;
            fa_verdict_add(&a, t, ref, 0.0, ref, moving && t >= c.traj_t0 ? level * lim : 0.1);
        }
        fa_verdict_finish(&a, 0.1, &v);
        ck_assert_msg(v.saturated == !pass, "%.3f x the limit: share %g %%", level, 100.0 * v.sat_share);
        if (!pass) ck_assert_msg(v.sat_share > 0.95 && v.status == FA_STATUS_SATURATED, "share %g", v.sat_share);
    }
}
END_TEST

/* Every state is judged: the tip error decays while the deflection, the current or the motor
 * error grows; the signal that grew is named. */
START_TEST(test_rules_every_state)
{
    fa_config c;
    fa_test_load(&c, FA_TEST_DATA("single_mass_scheme1.ini"), (const char *const[]){"sim.duration=2"}, 1);
    fa_verdict v = synthetic_states(&c, 0.35, f_decay_osc, NULL, NULL, NULL, 0.0);
    ck_assert_int_eq(v.status, FA_STATUS_OK);
    v = synthetic_states(&c, 0.35, f_decay_osc, NULL, NULL, f_grow_osc, 0.0);
    ck_assert_msg(v.unstable && v.unstable_signal == FA_VSIG_DEFL && v.growth < 0.1, "status %s, signal %d, tip %g",
                  fa_status_name(v.status), v.unstable_signal, v.growth);
    ck_assert_msg(v.sig_growth[FA_VSIG_DEFL] > 10.0, "deflection growth %g", v.sig_growth[FA_VSIG_DEFL]);
    v = synthetic_states(&c, 0.35, f_decay_osc, NULL, f_cur_grow, NULL, 0.0);
    ck_assert_msg(v.unstable && v.unstable_signal == FA_VSIG_CURRENT, "status %s, signal %d", fa_status_name(v.status),
                  v.unstable_signal);
    v = synthetic_states(&c, 0.35, f_decay_osc, f_grow_osc, NULL, NULL, 0.0);
    ck_assert_msg(v.unstable && v.unstable_signal == FA_VSIG_MOTOR, "status %s, signal %d", fa_status_name(v.status),
                  v.unstable_signal);
    /* below its floor (0.5 % of the move), a state's growth is not counted */
    v = synthetic_states(&c, 0.35, f_decay_osc, NULL, NULL, f_decay, 0.0);
    ck_assert_int_eq(v.unstable, 0);
    FILE *f = tmpfile();
    v = synthetic_states(&c, 0.35, f_decay_osc, NULL, NULL, f_grow_osc, 0.0);
    fa_verdict_write_ini(f, &v, 0);
    fa_verdict_warn(f, "x", &v);
    rewind(f);
    char buf[8192];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    ck_assert_msg(strstr(buf, "unstable_signal = deflection1 ") && strstr(buf, "unstable: the deflection1's envelope grew"), "%s", buf);
}
END_TEST

/* A bounded cycle of 1.8 mrad and 0.28 s: `limit_cycle` with that amplitude and period
 * whatever the run's length once the windows hold a period; `undetermined` while they do not
 * (a 1 s run: 0.21 s windows); a steady offset above the floor is neither. */
START_TEST(test_rules_limit_cycle)
{
    fa_config c;
    static const char *const durs[] = {"sim.duration=1", "sim.duration=1.6", "sim.duration=2", "sim.duration=3", "sim.duration=6"};
    for (int k = 0; k < 5; k++) {
        fa_test_load(&c, FA_TEST_DATA("single_mass_scheme1.ini"), &durs[k], 1);
        fa_verdict v = synthetic_states(&c, 0.35, f_cycle, NULL, NULL, NULL, 0.0);
        if (k == 0) {
            ck_assert_msg(v.status == FA_STATUS_UNDETERMINED && v.window_len < 0.28, "%s: %s", durs[k], fa_status_name(v.status));
            continue;
        }
        ck_assert_msg(v.status == FA_STATUS_LIMIT_CYCLE, "%s: %s (windows %g s, period %g s)", durs[k],
                      fa_status_name(v.status), v.window_len, v.period);
        ck_assert_msg(fabs(v.cycle_period - 0.28) < 2.0 * c.inner_period, "%s: period %g", durs[k], v.cycle_period);
        ck_assert_msg(fabs(v.cycle_amplitude - 1.8e-3) < 1.8e-3 * 0.01, "%s: amplitude %g", durs[k], v.cycle_amplitude);
    }
    /* a steady offset of 3 mrad (friction stopped the arm off its target) */
    fa_test_load(&c, FA_TEST_DATA("single_mass_scheme1.ini"), ONE_S, 1);
    fa_verdict_acc a;
    fa_verdict v;
    fa_verdict_init(&a, &c);
    fa_verdict_set_dwell(&a, 0.2);
    for (long k = 0; k <= 333; k++) {
        double t = k * c.inner_period, ref = t < 0.35 ? c.traj_start + (c.traj_end - c.traj_start) * t / 0.35 : c.traj_end;
        fa_verdict_add(&a, t, ref, t < 0.35 ? 0.0 : 3e-3, ref + (t < 0.35 ? 0.0 : 3e-3), 0.1);
    }
    fa_verdict_finish(&a, 0.1, &v);
    ck_assert_msg(v.status == FA_STATUS_OK, "offset: %s", fa_status_name(v.status));
}
END_TEST

/* The output never reaches its target: not_reached; reaches it but swings through the 2 %
 * band to the end: not_settled (the settling time needs the dwell in the band). */
START_TEST(test_rules_reached_settled)
{
    fa_config c;
    fa_test_load(&c, FA_TEST_DATA("single_mass_scheme1.ini"), (const char *const[]){"sim.duration=2"}, 1);
    fa_verdict v = synthetic_states(&c, 0.35, f_decay, NULL, NULL, NULL, -0.05);   /* stops 25 % short */
    ck_assert_msg(v.status == FA_STATUS_NOT_REACHED && v.not_settled, "%s", fa_status_name(v.status));
    v = synthetic_states(&c, 0.35, f_decay, NULL, NULL, NULL, 0.0);
    ck_assert_msg(v.status == FA_STATUS_OK && fabs(v.settle_time - 0.30) < 0.01, "%s, settled at %g s",
                  fa_status_name(v.status), v.settle_time);
    /* the dwell: one period of the first mode; a run that ends before it is over is not settled */
    synthetic_dwell = 1.7;
    v = synthetic_states(&c, 0.35, f_decay, NULL, NULL, NULL, 0.0);
    ck_assert_msg(v.status == FA_STATUS_NOT_SETTLED && v.settle_time < 0.0, "%s", fa_status_name(v.status));
    synthetic_dwell = 0.2;
    ck_assert_double_eq_tol(fa_verdict_first_mode_period(&c), 2.0 * M_PI / sqrt(5.3095 / 0.12136), 1e-9);
}
END_TEST

/* ---------- runs ---------- */

/* Build and simulate; the run's verdict (also checks fa_run succeeded). */
static fa_verdict run_cfg(const char *path, const char *const *sets, int n, fa_metrics *mo)
{
    fa_config *c = malloc(sizeof *c);
    fa_metrics m;
    fa_test_load(c, path, sets, n);
    ck_assert_int_eq(fa_test_simulate(c, &m, NULL), 0);
    if (mo) *mo = m;
    free(c);
    return m.verdict;
}

/* data/single_mass_scheme1.ini with R(z) replaced by the PID gains of sets */
static const char *pid_config(void)
{
    return fa_test_config_without(FA_TEST_DATA("single_mass_scheme1.ini"), (const char *const[]){"R_num", "R_den", NULL});
}

START_TEST(test_run_unstable)
{
    /* scheme 1 with a tip PID whose gain is raised until the loop diverges */
    const char *pid = pid_config();
    const char *hi[] = {"scheme.kp=12", "scheme.ki=2", "trajectory.sizing=feedforward", "trajectory.max_deflection=0.2",
                        "sim.duration=2"};
    fa_verdict v = run_cfg(pid, hi, 5, NULL);
    ck_assert_msg(v.status == FA_STATUS_UNSTABLE, "status %s, growth %g", fa_status_name(v.status), v.growth);
    ck_assert_msg(v.growth > 3.0 && v.unstable_signal == FA_VSIG_ERROR, "growth %g", v.growth);
    /* over 1 s its 0.21 s windows are shorter than its 0.28 s oscillation (s = 4.19 + 22.6j):
     * growing x 5.7 or building up to a bounded cycle, the run cannot tell */
    hi[4] = "sim.duration=1";
    v = run_cfg(pid, hi, 5, NULL);
    ck_assert_msg(v.undetermined && !v.unstable && v.window_len < v.period, "status %s, windows %g s, period %g s",
                  fa_status_name(v.status), v.window_len, v.period);
    /* closed-loop sizing of that unstable loop (the file's own sizing) finds no move within the
     * limits: it keeps eq. 52's guess and leaves the refusal to the loop model */
    {
        fa_config *c = malloc(sizeof *c);
        fa_controllers *ctl = malloc(sizeof *ctl);
        fa_arm arm;
        char err[1024];
        fa_test_load(c, pid, hi, 2);
        ck_assert_int_eq(c->traj_sizing, FA_SIZING_CLOSED_LOOP);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_int_eq(ctl->sizing.bound, -1);
        ck_assert_double_eq_tol(ctl->acceleration, 0.36 * 43.75, 1e-9);
        free(c);
        free(ctl);
    }
    /* the two-mass R(z) at three times its gain: grows until the current holds it */
    const char *r3[] = {"scheme.R_num=14 -13.79154"};
    v = run_cfg(FA_TEST_DATA("two_mass_scheme1.ini"), r3, 1, NULL);
    ck_assert_msg(v.status == FA_STATUS_UNSTABLE, "status %s, growth %g", fa_status_name(v.status), v.growth);
}
END_TEST

START_TEST(test_run_limit_and_saturated)
{
    fa_metrics m;
    /* too large a move: eq. 52 for 300 mrad of feedforward deflection alone */
    const char *big[] = {"trajectory.sizing=feedforward", "trajectory.max_deflection=0.3"};
    fa_verdict v = run_cfg(FA_TEST_DATA("single_mass_scheme1.ini"), big, 2, &m);
    ck_assert_msg(v.status == FA_STATUS_LIMIT, "status %s", fa_status_name(v.status));
    ck_assert_msg(m.max_deflection > 0.4 && !v.unstable, "peak %g rad", m.max_deflection);
    /* the same with a beam that allows it */
    const char *big_ok[] = {"trajectory.sizing=feedforward", "trajectory.max_deflection=0.3", "beam.max_deflection=2"};
    v = run_cfg(FA_TEST_DATA("single_mass_scheme1.ini"), big_ok, 3, NULL);
    ck_assert_int_eq(v.limit, 0);
    /* current-starved: a 1.5 A amplifier under the paper's two-mass move */
    const char *starved[] = {"motor.current_limit=1.5"};
    v = run_cfg(FA_TEST_DATA("two_mass_scheme1.ini"), starved, 1, &m);
    ck_assert_msg(v.status == FA_STATUS_SATURATED, "status %s (share %g)", fa_status_name(v.status), v.sat_share);
    ck_assert_msg(v.sat_share > 0.3 && v.sat_share < 0.6, "share %g", v.sat_share);
    ck_assert(v.i_limit == 1.5);
}
END_TEST

static const char *const shipped[] = {"single_mass_motor_step.ini", "single_mass_scheme1.ini", "single_mass_scheme2.ini",
                                      "two_mass_scheme1.ini", "two_mass_scheme2.ini", "two_mass_scheme3.ini"};

/* Every shipped config: status ok, within its beam limit; the current-limit exceptions are the
 * two-mass files that keep the paper's move (their comments say why). */
START_TEST(test_shipped_verdicts)
{
    for (size_t k = 0; k < sizeof shipped / sizeof shipped[0]; k++) {
        char path[128];
        fa_metrics m;
        snprintf(path, sizeof path, "data/%s", shipped[k]);
        fa_verdict v = run_cfg(path, NULL, 0, &m);
        ck_assert_msg(v.status == FA_STATUS_OK, "%s: status %s", path, fa_status_name(v.status));
        ck_assert_msg(m.max_deflection <= v.defl_limit, "%s: %g rad", path, m.max_deflection);
        ck_assert_msg(v.growth >= 0.0 && v.growth < 1.0, "%s: growth %g", path, v.growth);
        if (strncmp(shipped[k], "two_mass", 8))
            ck_assert_msg(m.peak_current < FA_VERDICT_SAT_LEVEL * v.i_limit, "%s: %g A", path, m.peak_current);
        else ck_assert_msg(v.sat_share < 0.1, "%s: share %g", path, v.sat_share);
    }
}
END_TEST

/* ---------- sizing ---------- */

/* The closed-loop sized move is within both limits, and a slightly faster one is not: the
 * peak deflection is a sawtooth in the acceleration (the trajectory's corners move across the
 * sampling grid: a tooth is 2T/t_half, 3.6 % for the demo), so the bisection's 0.1 % lands on
 * a crossing, and a move at most a tooth or two faster crosses a bound. */
static void check_sized(const fa_config *c)
{
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_metrics m;
    char err[1024];
    fa_design *d = malloc(sizeof *d);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(fa_config_design(c, &arm, d, err, sizeof err), 0);
    const fa_sizing *s = &ctl->sizing;
    ck_assert_int_eq(s->method, FA_SIZING_CLOSED_LOOP);
    double dur = s->sim_duration, acc = ctl->acceleration, snap = ctl->acc_dd;
    ck_assert_int_eq(fa_test_simulate_ctl(c, &arm, ctl, dur, &m), 0);
    ck_assert_msg(m.max_deflection <= s->defl_limit, "%g > %g rad", m.max_deflection, s->defl_limit);
    ck_assert_msg(m.peak_current < FA_VERDICT_SAT_LEVEL * s->i_limit, "%g A", m.peak_current);
    ck_assert_double_eq_tol(m.max_deflection, s->peak_deflection, 1e-12);
    /* one bound is active: within 10 % faster, in 0.5 % steps, a move crosses it */
    double a_nom = ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? snap / (s->snap_guess / s->acc_guess) : acc;
    int crossed = 0;
    for (int j = 1; j <= 20 && !crossed; j++) {
        double k = 1.0 + 0.005 * j;
        ck_assert_int_eq(fa_controllers_resize(c, d, ctl, a_nom * k, snap * k), 0);
        int rc = fa_test_simulate_ctl(c, &arm, ctl, dur, &m);
        crossed = rc != 0 || m.max_deflection > s->defl_limit || m.peak_current >= FA_VERDICT_SAT_LEVEL * s->i_limit;
    }
    ck_assert_msg(crossed, "%s: 10 %% faster still within the limits", c->path);
    ck_assert(s->bound == 1 || s->bound == 2);
    free(ctl);
    free(d);
}

START_TEST(test_closed_loop_sizing_largest)
{
    fa_config *c = malloc(sizeof *c);
    fa_test_load(c, FA_TEST_DATA("single_mass_scheme1.ini"), NULL, 0);
    check_sized(c);
    /* quasi-parabolas on the two-mass arm, three schemes (snap in eq. 52's ratio) */
    static const char *const qp[] = {"two_mass_scheme1.ini", "two_mass_scheme2.ini", "two_mass_scheme3.ini"};
    for (int k = 0; k < 3; k++) {
        char path[128];
        snprintf(path, sizeof path, "data/%s", qp[k]);
        const char *tmp = fa_test_config_without(path, (const char *const[]){"acceleration", "acc_dd", NULL});
        const char *sets[] = {"trajectory.sizing=closed_loop", "trajectory.max_deflection=0.3"};
        fa_test_load(c, tmp, sets, 2);
        check_sized(c);
    }
    free(c);
}
END_TEST

/* A candidate move is simulated to its end plus the settling horizon (docs/model.md), not
 * for the whole [sim] duration: a long run sizes the same move, in the same simulations. */
START_TEST(test_closed_loop_sizing_horizon)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_arm arm;
    char err[1024];
    double acc[2], horizon[2];
    int evals[2];
    const char *durations[] = {"sim.duration=1", "sim.duration=30"};
    for (int k = 0; k < 2; k++) {
        fa_test_load(c, FA_TEST_DATA("single_mass_scheme1.ini"), &durations[k], 1);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_int_eq(ctl->sizing.method, FA_SIZING_CLOSED_LOOP);
        acc[k] = ctl->acceleration;
        horizon[k] = ctl->sizing.sim_duration;
        evals[k] = ctl->sizing.evaluations;
        /* the move's end, one period of the slowest mode (6.6 rad/s) and 0.1 s */
        double t_end = c->traj_t0 + fa_controllers_trajectory_duration(ctl);
        ck_assert_msg(horizon[k] > t_end && horizon[k] < t_end + 2.0 * M_PI / 6.0 + 0.1, "%s: simulated to %g s, the move "
                      "ends at %g s", durations[k], horizon[k], t_end);
    }
    ck_assert_double_eq(acc[0], acc[1]);
    ck_assert_double_eq(horizon[0], horizon[1]);
    ck_assert_int_eq(evals[0], evals[1]);
    free(ctl);
    free(c);
}
END_TEST

/* Perturbed arms: the single-mass beam with its stiffness, mass and motor inertia scaled at
 * random by 0.6..1.6 (the loop keeps its R(z)), and the two-mass beam under an LQR designed for
 * it, each sized against a random limit. */
START_TEST(test_closed_loop_sizing_random_arms)
{
    unsigned long seed = 12345;
    fa_config *c = malloc(sizeof *c);
    for (int trial = 0; trial < 6; trial++) {
        double r[4];
        for (int k = 0; k < 4; k++) {
            seed = seed * 6364136223846793005UL + 1442695040888963407UL;
            r[k] = (double)((seed >> 33) & 0xffffff) / (double)0x1000000;
        }
        double ks = 0.6 + r[0], ms = 0.6 + r[1], js = 0.8 + 0.4 * r[2], lim = 0.1 + 0.3 * r[3];
        char s_m[64], s_a[64], s_b[64], s_j[64], s_h[64], s_hh[64], s_c0[64], s_l[64];
        snprintf(s_m, sizeof s_m, "beam.M=%.9g", 0.12136 * ms);
        snprintf(s_a, sizeof s_a, "beam.A=%.9g", -5.3095 * ks);
        snprintf(s_b, sizeof s_b, "beam.B=%.9g", 5.3095 * ks);
        snprintf(s_j, sizeof s_j, "motor.J=%.9g", 2.861311e-4 * js);
        snprintf(s_h, sizeof s_h, "coupling.H=%.9g", -0.0761519 * ks);
        snprintf(s_hh, sizeof s_hh, "coupling.h=%.9g", 0.0761519 * ks);
        snprintf(s_c0, sizeof s_c0, "inner.c0=%.9g", 0.0761519 * ks);
        snprintf(s_l, sizeof s_l, "trajectory.max_deflection=%.9g", lim);
        const char *sets[] = {s_m, s_a, s_b, s_j, s_h, s_hh, s_c0, s_l, "sim.duration=3"};
        fa_test_load(c, FA_TEST_DATA("single_mass_scheme1.ini"), sets, 9);
        check_sized(c);
    }
    /* two masses: the eq. 98 beam with its stiffness and both masses scaled at random, scheme 3
     * with Λ by LQR for that arm, a quasi-parabola */
    const char *tmp = fa_test_config_without(FA_TEST_DATA("two_mass_scheme3.ini"), (const char *const[]){"acceleration", "acc_dd", NULL});
    for (int trial = 0; trial < 4; trial++) {
        double r[4];
        for (int k = 0; k < 4; k++) {
            seed = seed * 6364136223846793005UL + 1442695040888963407UL;
            r[k] = (double)((seed >> 33) & 0xffffff) / (double)0x1000000;
        }
        double ks = 0.6 + r[0], m1 = 0.6 + r[1], m2 = 0.6 + r[2], lim = 0.15 + 0.25 * r[3];
        char s_m[96], s_a[128], s_b[96], s_h[96], s_hh[64], s_c0[64], s_l[64];
        snprintf(s_m, sizeof s_m, "beam.M=%.9g 0|0 %.9g", 0.12136 * m1, 0.12136 * m2);
        snprintf(s_a, sizeof s_a, "beam.A=%.9g %.9g|%.9g %.9g", -176.6032 * ks, 110.377 * ks, 27.59425 * ks, -22.0754 * ks);
        snprintf(s_b, sizeof s_b, "beam.B=%.9g %.9g", 66.2262 * ks, -5.51885 * ks);
        snprintf(s_h, sizeof s_h, "coupling.H=%.9g %.9g", -0.695875 * ks, 0.231958 * ks);
        snprintf(s_hh, sizeof s_hh, "coupling.h=%.9g", 0.463916 * ks);
        snprintf(s_c0, sizeof s_c0, "inner.c0=%.9g", 0.219304 * ks);
        snprintf(s_l, sizeof s_l, "trajectory.max_deflection=%.9g", lim);
        const char *sets[] = {s_m, s_a, s_b, s_h, s_hh, s_c0, s_l, "trajectory.sizing=closed_loop", "sim.duration=3"};
        fa_test_load(c, tmp, sets, 9);
        check_sized(c);
    }
    free(c);
}
END_TEST

/* A sized quasi-parabola too short for its plateau peaks below the nominal acceleration
 * (qparabola.h): what the controllers report is what the trajectory reaches. */
START_TEST(test_qparabola_reports_reached_acceleration)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_arm arm;
    char err[1024];
    const char *tmp = fa_test_config_without(FA_TEST_DATA("two_mass_scheme1.ini"), (const char *const[]){"acceleration", "acc_dd", NULL});
    static const char *const lims[] = {"trajectory.max_deflection=0.05", "trajectory.max_deflection=0.2",
                                       "trajectory.max_deflection=0.5"};
    int lowered = 0;
    for (int k = 0; k < 3; k++) {
        const char *sets[] = {lims[k], "sim.duration=2"};
        fa_test_load(c, tmp, sets, 2);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        double peak = 0.0, dur = fa_controllers_trajectory_duration(ctl);
        for (long i = 0; i <= 200000; i++) {
            fa_traj_sample p = fa_controllers_trajectory(ctl, c->traj_t0 + dur * (double)i / 200000.0);
            peak = fmax(peak, fabs((double)p.acc));
        }
        ck_assert_msg(fabs(peak - ctl->acceleration) <= 1e-6 * peak, "%s: reports %g rad/s^2, peaks at %g", lims[k],
                      ctl->acceleration, peak);
        /* eq. 52's nominal plateau 0.9 acc_max, which a short move does not reach */
        if (ctl->sizing.acc_guess > 0 && peak < 0.9 * 0.9 * ctl->sizing.acc_guess) lowered++;
    }
    ck_assert_msg(lowered >= 1, "no case exercised the short-move branch");
    free(c); free(ctl);
}
END_TEST

/* sizing = closed_loop with a given acceleration is a config error at the acceleration's line */
START_TEST(test_closed_loop_sizing_config_errors)
{
    fa_config *c = malloc(sizeof *c);
    char err[1024];
    const char *sets[] = {"trajectory.sizing=closed_loop"};
    ck_assert_int_eq(fa_config_load_designed(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets, 1, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "data/two_mass_scheme1.ini:") && strstr(err, ": error: [trajectory] sizing = closed_loop sizes "
                  "the move itself; remove acceleration"), "%s", err);
    /* [rig] max_deflection defaults to [beam] max_deflection */
    const char *sets2[] = {"trajectory.sizing=closed_loop", "beam.max_deflection=0.3"};
    fa_test_load(c, FA_TEST_DATA("single_mass_scheme1.ini"), sets2, 2);
    ck_assert(c->beam_max_deflection == 0.3 && c->rig_max_deflection == 0.3);
    free(c);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("verdict");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_residual_modes);
    tcase_add_test(tc, test_rules_synthetic);
    tcase_add_test(tc, test_rules_windows_exact);
    tcase_add_test(tc, test_rules_saturation_band);
    tcase_add_test(tc, test_rules_every_state);
    tcase_add_test(tc, test_rules_limit_cycle);
    tcase_add_test(tc, test_rules_reached_settled);
    tcase_add_test(tc, test_run_unstable);
    tcase_add_test(tc, test_run_limit_and_saturated);
    tcase_add_test(tc, test_shipped_verdicts);
    tcase_add_test(tc, test_closed_loop_sizing_largest);
    tcase_add_test(tc, test_closed_loop_sizing_horizon);
    tcase_add_test(tc, test_closed_loop_sizing_random_arms);
    tcase_add_test(tc, test_qparabola_reports_reached_acceleration);
    tcase_add_test(tc, test_closed_loop_sizing_config_errors);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

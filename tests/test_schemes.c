/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_schemes.c - the three outer-loop schemes (§5.3, §6.1.4, §6.2.2-6.2.4, §7.3-7.4):
 * ideal-case equivalence, motor-disturbance ranking, multirate, refused pole placement,
 * payload retuning (eq. 67), the scheme-2 feedforward on the reduced plant. */
#include <check.h>
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "config/config.h"
#include "design/design.h"
#include "design/pole_place.h"
#include "run/run.h"
#include "design/schemes.h"
#include "sim/sim.h"
#include "support_run.h"

#define MAXN 1000

/* ideal plant: no friction (so no compensation), exact decoupling, no noise */
static const char *const ideal[] = {"friction.coulomb=0", "inner.coulomb_comp=0", "inner.decoupling=exact",
                                    "sim.duration=1.2"};
#define N_IDEAL 4
/* a slower move (the paper: tracking errors "significantly smaller when the trajectory is
 * slower"): the snap term of ĝ_n then steps θmr by 20 mrad instead of 300 mrad, the current
 * stays below 1 A, and the inner loop is close to the M = 1 the comparison assumes */
static const char *const slow[] = {"trajectory.acceleration=2", "trajectory.acc_dd=600", "sim.duration=1.5"};
#define N_SLOW 3

/* §7.4.2 R1: the scheme-1 controller with scheme 3's dominant poles and secondary poles
 * of the same real part, behind a fast fixed filter so that Tustin applies */
static const char *const r1_pp[] = {"scheme.controller=pole_placement", "scheme.poles=-3.7901 7.3751|-6.6112 23.3499",
                                    "scheme.pp_num_deg=2", "scheme.pp_den_deg=1", "scheme.pp_filter_tau=0.002"};
#define N_R1 5

typedef struct {
    int n;
    double t[MAXN], tip[MAXN], nr[MAXN], mr[MAXN];
    int outer[MAXN];
    fa_metrics m;
} run_rec;

static void load_sets(fa_config *c, const char *file, const char *const *a, int na, const char *const *b, int nb,
                      const char *extra)
{
    const char *sets[32];
    int k = 0;
    for (int i = 0; i < na; i++) sets[k++] = a[i];
    for (int i = 0; i < nb; i++) sets[k++] = b[i];
    if (extra) sets[k++] = extra;
    fa_test_load(c, file, sets, k);
}

/* The runner against the simulator, recording every inner sample. */
static void simulate(const fa_config *c, run_rec *r)
{
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_sim sim;
    fa_sim_opts so;
    fa_runner *rn = malloc(sizeof *rn);
    fa_metrics_acc *acc = malloc(sizeof *acc);
    char err[1024];
    ck_assert(ctl && rn && acc);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    fa_config_sim_opts(c, &so);
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &so, err, sizeof err), 0);
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_metrics_init(acc, c);
    long steps = (long)floor(c->sim_duration / c->inner_period + 0.5) + 1;
    ck_assert(steps <= MAXN);
    r->n = (int)steps;
    for (long k = 0; k < steps; k++) {
        fa_sample smp;
        fa_trace_row row;
        ck_assert_int_eq(io.read(io.ctx, &smp), 0);
        if (k == 0) fa_runner_init(rn, c, ctl, &smp);
        double i = fa_runner_step(rn, &smp, &row);
        fa_metrics_add(acc, &row, ctl->n_masses);
        r->t[k] = row.t;
        r->tip[k] = row.theta[ctl->n_masses - 1];
        r->nr[k] = row.theta_nr;
        r->mr[k] = row.theta_mr;
        r->outer[k] = row.outer_update;
        ck_assert_int_eq(io.command(io.ctx, i), 0);
    }
    fa_metrics_finish(acc, &r->m);
    fa_sim_free(&sim);
    free(ctl);
    free(rn);
    free(acc);
}

static double max_diff(const run_rec *a, const run_rec *b)
{
    double m = 0.0;
    for (int k = 0; k < a->n; k++) m = fmax(m, fabs(a->tip[k] - b->tip[k]));
    return m;
}

/* §7.2: "in the ideal case, when there are no perturbations, these three control schemes
 * produce the same dynamic behaviour": θn = f̂ P_p for each, up to the inner loop's own
 * dynamics (M(z) is not 1: docs/paper-numbers.md, 6.7 % overshoot, ~40 ms; its lag alone is about
 * 4 mrad of tracking error on this move) that each feedback corrects differently.
 * Measured: 2-4 mrad between schemes, 4-6 mrad from θnr.  Bound: 3 % of the 200 mrad
 * move between any two schemes, 3.5 % from θnr; a wrong sign or gain in any scheme is far
 * outside it (unstable, or the 20 mrad errors of the fast move). */
/* §6.2.2, Fig. 40: the shipped two-mass scheme-1 experiment (friction, compensation,
 * quasi-parabola, the paper's PD) tracks the move and holds the target.  The paper reports
 * 0.3 s settling and a largest residual ripple < 3 % (experiment); the model's figures are
 * printed beside them and explained in docs/reproduction.md (the inner loop is not M = 1
 * and the snap term of ĝ_n saturates the amplifier). */
START_TEST(test_two_mass_scheme1_tracks)
{
    fa_config c;
    fa_metrics m;
    fa_test_load(&c, FA_TEST_DATA("two_mass_scheme1.ini"), NULL, 0);
    ck_assert_int_eq(fa_test_simulate(&c, &m, NULL), 0);
    printf("two-mass scheme 1: settling 5 %% %.3f s, 2 %% %.3f s (paper 0.3 s); ripple %.2f %% (paper < 3 %%); "
           "error %.3f s after the start %.2f %%\n",
           m.tip_settling_5pct, m.tip_settling_2pct, m.tip_ripple_pct, m.tip_error_check_time, 100.0 * m.tip_error_at_check / 0.2);
    ck_assert_msg(m.tip_settling_5pct > 0 && m.tip_settling_5pct < 0.8, "5 %% settling %g s", m.tip_settling_5pct);
    ck_assert_msg(m.tip_settling_2pct > 0 && m.tip_settling_2pct < 1.0, "2 %% settling %g s", m.tip_settling_2pct);
    ck_assert_msg(fabs(m.tip_sse) < 1e-3, "steady-state error %g rad", m.tip_sse);
    ck_assert_msg(m.tip_ripple_pct < 10.0, "ripple %g %%", m.tip_ripple_pct);
    ck_assert_msg(m.tip_max_tracking_error < 0.03, "largest |tip - θnr| %g rad", m.tip_max_tracking_error);
}
END_TEST

START_TEST(test_ideal_same_response)
{
    static run_rec r[3];
    fa_config *c = malloc(sizeof *c);
    const char *sets[16];
    int k = 0;
    for (int i = 0; i < N_IDEAL; i++) sets[k++] = ideal[i];
    for (int i = 0; i < N_SLOW; i++) sets[k++] = slow[i];
    load_sets(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets, k, NULL, 0, NULL);   /* §6.2.2 PD */
    simulate(c, &r[0]);
    /* scheme 2 refuses the exact decoupling on this arm (its fixed poles, tests/test_scheme2_decoupling.c) */
    load_sets(c, FA_TEST_DATA("two_mass_scheme2.ini"), sets, k, NULL, 0, "inner.decoupling=constant");
    simulate(c, &r[1]);
    load_sets(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, k, NULL, 0, "scheme.period=0.003");
    simulate(c, &r[2]);
    double d12 = max_diff(&r[0], &r[1]), d13 = max_diff(&r[0], &r[2]), d23 = max_diff(&r[1], &r[2]);
    fprintf(stderr, "ideal: max |tip_i - tip_j|: 1-2 %.3g, 1-3 %.3g, 2-3 %.3g mrad; tracking %.3g %.3g %.3g mrad\n",
            1e3 * d12, 1e3 * d13, 1e3 * d23, 1e3 * r[0].m.tip_max_tracking_error, 1e3 * r[1].m.tip_max_tracking_error,
            1e3 * r[2].m.tip_max_tracking_error);
    ck_assert_double_lt(d12, 6e-3);
    ck_assert_double_lt(d13, 6e-3);
    ck_assert_double_lt(d23, 6e-3);
    for (int i = 0; i < 3; i++) {
        ck_assert_double_lt(r[i].m.peak_current, 1.0);
        ck_assert_double_lt(r[i].m.tip_max_tracking_error, 7e-3);
        ck_assert_double_lt(fabs(r[i].m.tip_sse), 5e-4);
    }
    free(c);
}
END_TEST

/* §7.4.2.1: a motor position disturbance (eq. 74, a step δ1 in θm) is removed better by
 * scheme 3 than by scheme 1 with the same dominant poles. */
START_TEST(test_motor_disturbance_ranking)
{
    static run_rec r1, r3;
    const char *const dist[] = {"experiment.motor_disturbance=0.01", "experiment.motor_disturbance_time=0.6"};
    fa_config *c = malloc(sizeof *c);
    const char *sets[16];
    int k = 0;
    for (int i = 0; i < N_IDEAL; i++) sets[k++] = ideal[i];
    for (int i = 0; i < 2; i++) sets[k++] = dist[i];
    load_sets(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets, k, r1_pp, N_R1, NULL);
    simulate(c, &r1);
    load_sets(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, k, NULL, 0, "scheme.period=0.003");
    simulate(c, &r3);
    fprintf(stderr, "motor step 10 mrad: peak |tip - nr| scheme 1 %.3g, scheme 3 %.3g mrad; ISE %.3g, %.3g\n",
            1e3 * r1.m.dist_peak, 1e3 * r3.m.dist_peak, r1.m.dist_ise, r3.m.dist_ise);
    ck_assert_double_gt(r1.m.dist_peak, 1e-3);   /* the disturbance did act */
    ck_assert_double_lt(r3.m.dist_ise, r1.m.dist_ise);
    ck_assert_double_lt(r3.m.dist_peak, r1.m.dist_peak);
    free(c);
}
END_TEST

/* §6.2.4: scheme 3 with the outer loop at 6 ms over the 3 ms inner loop on the paper's
 * move: stable, tracks, and the outer loop runs on every second inner sample only (θmr held
 * in between).  The move's snap term steps θmr by ±0.3 rad every 30 ms and saturates the
 * 6 A amplifier, so the tracking error is 17 mrad at worst (bound 25 mrad); the paper's
 * "within 2 % at 0.4 s" is compared in docs/reproduction.md (the model gives 3.5 %), here
 * within 5 %; the second mode rings for about a second, so the end is checked at 2.5 s. */
START_TEST(test_multirate_scheme3)
{
    static run_rec r;
    fa_config *c = malloc(sizeof *c);
    load_sets(c, FA_TEST_DATA("two_mass_scheme3.ini"), ideal, N_IDEAL, NULL, 0, "sim.duration=2.5");
    ck_assert_double_eq_tol(c->outer_period, 0.006, 1e-15);
    simulate(c, &r);
    for (int k = 0; k < r.n; k++) {
        ck_assert_int_eq(r.outer[k], k % 2 == 0);
        if (k % 2) ck_assert_double_eq(r.mr[k], r.mr[k - 1]);
    }
    fprintf(stderr, "multirate scheme 3: max tracking error %.3g mrad, error at 0.4 s %.3g mrad\n",
            1e3 * r.m.tip_max_tracking_error, 1e3 * r.m.tip_error_at_check);
    ck_assert_double_lt(r.m.tip_max_tracking_error, 25e-3);
    ck_assert_double_lt(fabs(r.m.tip_sse), 2e-4);
    ck_assert_double_eq_tol(r.m.tip_error_check_time, 0.4, 1e-12);   /* the shipped config sets the paper's time */
    ck_assert_double_ge(r.m.tip_error_at_check, 0.0);
    ck_assert_double_lt(r.m.tip_error_at_check, 0.05 * 0.2);
    free(c);
}
END_TEST

/* Pole placement is refused, with the config line, when the closed loop is unstable. */
START_TEST(test_pole_placement_refused)
{
    const char *text = "[beam]\nM = 0.12136\nA = -5.3095\nB = 5.3095\n[motor]\nK = 0.112985\nJ = 2.861311e-4\n"
                       "current_limit = 6\n[inner]\na = 17.442 -2.442\nb = 6.667 -5.667\n[scheme]\n"
                       "controller = pole_placement\npoles = 2 0|-30 0\npp_filter_tau = 0.01\n"
                       "[trajectory]\nstart = 0\nend = 0.1\nacceleration = 5\n";
    const char *path = fa_test_tmpfile(text, ".ini");
    fa_config *c = malloc(sizeof *c);
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl);
    char err[1024], want[512];
    fa_test_load(c, path, NULL, 0);
    fa_config_arm(c, &arm);
    ck_assert_int_ne(fa_controllers_build(c, &arm, ctl, err, sizeof err), 0);
    snprintf(want, sizeof want, "%s:14: error: [scheme] pole placement refused", path);
    ck_assert_msg(strstr(err, want) != NULL, "got: %s", err);
    ck_assert_msg(strstr(err, "2+0j") != NULL, "the poles are listed: %s", err);
    /* the same form with stable poles: every closed-loop pole reported, the placed ones among them */
    const char *sets[] = {"scheme.poles=-5.031 0|-32.59 0"};
    fa_test_load(c, path, sets, 1);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(ctl->n_cl_poles, 3);   /* PD behind 1/(1 + τ s) on a second-order plant */
    int found = 0;
    for (int i = 0; i < ctl->n_cl_poles; i++) {
        ck_assert_double_lt(ctl->cl_pole_re[i], 0.0);
        if (fabs(ctl->cl_pole_re[i] + 5.031) < 1e-6 || fabs(ctl->cl_pole_re[i] + 32.59) < 1e-6) found++;
    }
    ck_assert_int_eq(found, 2);
    /* a PD without a filter cannot be discretised with Tustin: refused with the reason */
    const char *sets2[] = {"scheme.poles=-5.031 0|-32.59 0", "scheme.pp_filter_tau=0"};
    fa_test_load(c, path, sets2, 2);
    ck_assert_int_ne(fa_controllers_build(c, &arm, ctl, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "pp_filter_tau") != NULL, "%s", err);
    free(c);
    free(ctl);
}
END_TEST

/* Taylor coefficients at s = 0 of (n4 s^4 + n2 s^2 + n0)(1 + 0.0560486 s + 0.00157072 s^2)/(0.6697676 (s + αz)^2) */
static void paper_ghat_taylor(double n4, double n2, double n0, double *t)
{
    const double P[3] = {1.0, 0.0560486, 0.00157072}, N[5] = {n0, 0.0, n2, 0.0, n4};
    const double az = 35.683342, Dd[3] = {0.6697676 * az * az, 0.6697676 * 2.0 * az, 0.6697676};
    fa_rat g;
    fa_poly pn = fa_poly_from_coeffs(N, 4), pp = fa_poly_from_coeffs(P, 2);
    g.num = fa_poly_mul(&pn, &pp);
    g.den = fa_poly_from_coeffs(Dd, 2);
    ck_assert_int_eq(fa_rat_taylor(&g, 4, t), 0);
}

/* eq. 67: retuning to another payload changes only the tip mass multiplying d_mass in the
 * numerator of ĝ_n; the controllers built with retune_payload = true carry exactly the
 * feedforward of an arm designed for that tip mass, and without it the nominal one. */
START_TEST(test_payload_retune)
{
    fa_config *c = malloc(sizeof *c);
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl), *ref = malloc(sizeof *ref), *nom = malloc(sizeof *nom);
    fa_design *d = malloc(2 * sizeof *d);
    char err[1024];
    const double k = 1.5, m2 = 0.12136;
    const char *sets[] = {"experiment.payload_scale=1.5", "scheme.retune_payload=true"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets, 2);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(ctl->payload_retuned, 1);
    const char *sets_ref[] = {"beam.M=0.12136 0|0 0.18204"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets_ref, 1);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ref, err, sizeof err) == 0, "%s", err);
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets, 1);   /* payload changed, not retuned */
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, nom, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(nom->payload_retuned, 0);
    /* ĝ_n (eq. 67) in the paper's form: numerator (0.12136 m2 s^4 + (176.6032 m2 + 2.6791) s^2
     * + 852.81575)(1 + 0.05605 s + 0.00157075 s^2) over 0.6697676 (s + 35.68333)^2 */
    /* the real-time block's Taylor part c_0..c_4 (include/flexarm/feedforward.h) carries the
     * payload: the s^2 and s^4 terms */
    double t15[5], t1[5];
    paper_ghat_taylor(0.12136 * k * m2, 176.6032 * k * m2 + 2.6791, 852.81575, t15);
    paper_ghat_taylor(0.12136 * m2, 176.6032 * m2 + 2.6791, 852.81575, t1);
    for (int j = 0; j < FLEXARM_FF_NPOLY; j++) {
        double a = ctl->outer.ff.c[j], b = ref->outer.ff.c[j], e = nom->outer.ff.c[j];
        ck_assert_double_le(fabs(a - b), 1e-9 * fmax(fabs(b), 1e-6));
        /* the paper's coefficients are rounded to 4-5 digits */
        ck_assert_msg(fabs(a - t15[j]) <= 5e-3 * fmax(fabs(t15[j]), 1e-4), "c%d %g vs %g", j, a, t15[j]);
        ck_assert_msg(fabs(e - t1[j]) <= 5e-3 * fmax(fabs(t1[j]), 1e-4), "c%d %g vs %g", j, e, t1[j]);
        if (j == 2 || j == 4) ck_assert_double_gt(fabs(a - e), 1e-2 * fabs(e));   /* the s^2, s^4 terms matter */
    }
    /* the tip filter f̂ does not depend on the payload (zero invariance) */
    for (int i = 0; i < FLEXARM_FF_NPOLY; i++) ck_assert_double_eq_tol(ctl->outer.tip_filter.c[i], nom->outer.tip_filter.c[i], 1e-12);
    /* and in the design: d(s) det(M) = d_fixed + m2 d_mass, d_mass = m1 s^4 + 176.6032 s^2 */
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), NULL, 0);
    fa_config_arm(c, &arm);
    ck_assert_int_eq(fa_config_design(c, &arm, d, err, sizeof err), 0);
    ck_assert_int_eq(fa_design_retune_payload(d, k, d + 1, err, sizeof err), 0);
    for (int i = 0; i <= 4; i++) {
        double base = d[0].den.c[i] * d[0].detM, tuned = d[1].den.c[i] * d[1].detM;
        double want = (i == 4 ? 0.12136 * m2 : i == 2 ? 176.6032 * m2 : 0.0) * (k - 1.0);
        ck_assert_double_eq_tol(tuned - base, want, 1e-6 * fmax(1.0, fabs(want)));
    }
    free(c); free(ctl); free(ref); free(nom); free(d);
}
END_TEST

/* §6.2.3: the scheme-2 feedforward on the reduced plant is ĝ'' = αz s² (1 + 2s/αz + 2s²/αz²)/(s + αz)
 * (the printed s²/(s + αz)(…) in the normalisation g'' = (1 - s/αz)/s²), and C ĝ'' = ĝ_n - f̂,
 * which is how the runner realises it.  Single mass (§6.1.4): C = 1/43.75, g'' = 1/(s² + 0.06 s). */
START_TEST(test_scheme2_feedforward)
{
    fa_config *c = malloc(sizeof *c);
    fa_arm arm;
    fa_design *d = malloc(sizeof *d);
    char err[1024];
    const double az = 35.683342;
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme2.ini"), NULL, 0);
    fa_config_arm(c, &arm);
    ck_assert_int_eq(fa_config_design(c, &arm, d, err, sizeof err), 0);
    fa_rat g = {d->num[1], d->den};
    fa_scheme2_plant sp;
    ck_assert_int_eq(fa_scheme2_reduce(&g, &sp, err, sizeof err), 0);
    fa_rat g2 = fa_scheme2_feedforward_s(d, &sp);
    for (int j = 0; j < 4; j++) {
        double complex s = 0.3 + I * (1.0 + 9.0 * j);
        double complex want = az * s * s * (1.0 + 2.0 * s / az + 2.0 * s * s / (az * az)) / (s + az);
        double complex got = fa_rat_eval(&g2, s);
        ck_assert_double_lt(cabs(got - want), 1e-6 * cabs(want));
        double complex cg = fa_rat_eval(&sp.comp, s) * got;
        double complex via = fa_rat_eval(&d->ghat, s) - fa_rat_eval(&d->fhat, s);
        ck_assert_double_lt(cabs(cg - via), 1e-6 * cabs(via));
    }
    /* single mass: the loop is R(z)/43.75 */
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_test_load(c, FA_TEST_DATA("single_mass_scheme2.ini"), NULL, 0);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(ctl->outer.scheme, 2);
    double dc = (double)fa_sos_dc_gain(&ctl->outer.scheme2.loop);
    ck_assert_double_eq_tol(dc, 3281.25 * (1 - 0.987) / (1 - 0.74) / 43.75, 1e-9);
    ck_assert_double_eq_tol((double)ctl->outer.ff.c[2], 1.0 / 43.75, 1e-12);   /* acceleration × C */
    free(c); free(d); free(ctl);
}
END_TEST

/* Scheme 3 takes the tip reference from its mass references (Υ_n = 1, eq. 61): the tip
 * filter the two-mass configs carry for schemes 1 and 2 must not run (its result would be
 * thrown away). */
START_TEST(test_scheme3_runs_no_tip_filter)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_outer_state *s = malloc(sizeof *s);
    fa_arm arm;
    char err[512];
    fa_real th[FA_MAX_MASSES];
    fa_traj_sample p;
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), NULL, 0);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(ctl->outer.scheme, 3);
    ck_assert_int_eq(ctl->outer.use_tip_filter, 1);
    p = ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? fa_qparabola_eval(&ctl->qparabola, 0.0) : fa_parabola_eval(&ctl->parabola, 0.0);
    for (int i = 0; i < ctl->n_masses; i++) th[i] = p.pos;
    fa_outer_reset(&ctl->outer, s, &p, th);
    for (int k = 1; k <= 100; k++) {
        double t = k * c->inner_period;
        p = ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? fa_qparabola_eval(&ctl->qparabola, t) : fa_parabola_eval(&ctl->parabola, t);
        fa_outer_step(&ctl->outer, s, &p, th);
        ck_assert_double_eq(s->theta_nr, s->mrs[ctl->n_masses - 1].y_last);   /* θnr is the tip's mass reference */
    }
    ck_assert_int_eq(s->tfs.k, 0);   /* the tip filter never stepped */
    free(s);
    free(ctl);
    free(c);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("schemes");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_two_mass_scheme1_tracks);
    tcase_add_test(tc, test_ideal_same_response);
    tcase_add_test(tc, test_motor_disturbance_ranking);
    tcase_add_test(tc, test_multirate_scheme3);
    tcase_add_test(tc, test_pole_placement_refused);
    tcase_add_test(tc, test_payload_retune);
    tcase_add_test(tc, test_scheme2_feedforward);
    tcase_add_test(tc, test_scheme3_runs_no_tip_filter);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

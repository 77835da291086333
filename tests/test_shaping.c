/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_shaping.c - [trajectory] shaper: shapers designed from the paper arms' modes sum to 1;
 * on the linear arm g_n (motor angle -> tip, its exact step response from the matrix
 * exponential) a shaped step leaves no residual vibration at the design frequency (ZV, ZVD)
 * and EI leaves its 5 %; the measured residual equals the closed form of shaper.h off the
 * design frequency, and ZVD and EI are less sensitive than ZV at ±20 %; the runner's
 * shaped move is the sum of the impulses' delayed copies with their breakpoints; the
 * refusals name their line. */
#include <check.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/config.h"
#include "design/design.h"
#include "flexarm/shaper.h"
#include "model/discretize.h"
#include "run/run.h"
#include "support_run.h"

/* unit step response of g at t (exact: one ZOH period of length t from rest) */
static double step_response(const fa_rat *g, double t)
{
    fa_ztf z;
    if (t <= 0.0) return 0.0;
    ck_assert_int_eq(fa_c2d_zoh(g, t, &z), 0);
    return z.b.deg >= 1 ? z.b.c[1] : 0.0;
}

/* largest |y(t) - 1| of the shaped unit step over [t_N, t_N + span] */
static double residual(const fa_rat *g, const fa_shaper_coeffs *sh, double span)
{
    double tn = sh->n ? sh->t[sh->n - 1] : 0.0, r = 0.0;
    for (int k = 0; k <= 400; k++) {
        double t = tn + span * k / 400.0, y = 0.0;
        if (sh->n == 0) y = step_response(g, t);
        for (int i = 0; i < sh->n; i++) y += sh->amp[i] * step_response(g, t - sh->t[i]);
        r = fmax(r, fabs(y - 1.0));
    }
    return r;
}

static void paper_design(const char *cfg, fa_design *d)
{
    fa_config *c = malloc(sizeof *c);
    fa_arm arm;
    char err[512];
    fa_test_load(c, cfg, NULL, 0);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_config_design(c, &arm, d, err, sizeof err) == 0, "%s", err);
    free(c);
}

static void design_all(fa_shaper_coeffs *out, fa_shaper_kind kind, const fa_design *d)
{
    memset(out, 0, sizeof *out);
    for (int k = 0; k < d->n_modes; k++) {
        fa_shaper_coeffs one, acc = *out;
        ck_assert_int_eq(fa_shaper_design(&one, kind, d->omega[k], fmax(0.0, d->zeta[k])), FA_OK);
        ck_assert_int_eq(fa_shaper_convolve(&acc, &one, out), FA_OK);
    }
}

START_TEST(impulses_sum_to_one)
{
    fa_design *d = malloc(sizeof *d);
    const char *cfgs[] = {FA_TEST_DATA("single_mass_scheme1.ini"), FA_TEST_DATA("two_mass_scheme1.ini")};
    for (int a = 0; a < 2; a++) {
        paper_design(cfgs[a], d);
        for (int kind = FA_SHAPER_ZV; kind <= FA_SHAPER_EI; kind++) {
            fa_shaper_coeffs sh;
            design_all(&sh, (fa_shaper_kind)kind, d);
            double sum = 0.0;
            for (int i = 0; i < sh.n; i++) {
                sum += sh.amp[i];
                ck_assert(sh.amp[i] > 0.0);
                if (i) ck_assert(sh.t[i] >= sh.t[i - 1]);
            }
            ck_assert_int_eq(sh.n, kind == FA_SHAPER_ZV ? (a ? 4 : 2) : (a ? 9 : 3));
            ck_assert_msg(fabs(sum - 1.0) < 1e-14, "arm %d kind %d: sum %.17g", a, kind, sum);
            ck_assert(sh.t[0] == 0.0);
        }
    }
    free(d);
}
END_TEST

/* the arm's linear tip response: ZV and ZVD cancel every designed mode, EI leaves V = 5 % */
START_TEST(zero_residual_at_design_frequency)
{
    fa_design *d = malloc(sizeof *d);
    const char *cfgs[] = {FA_TEST_DATA("single_mass_scheme1.ini"), FA_TEST_DATA("two_mass_scheme1.ini")};
    for (int a = 0; a < 2; a++) {
        paper_design(cfgs[a], d);
        fa_rat g = {d->num[d->n - 1], d->den};
        double span = 2.0 * 2.0 * M_PI / d->omega[0];
        fa_shaper_coeffs none = {0, {0}, {0}}, zv, zvd, ei;
        design_all(&zv, FA_SHAPER_ZV, d);
        design_all(&zvd, FA_SHAPER_ZVD, d);
        double r0 = residual(&g, &none, span), rzv = residual(&g, &zv, span), rzvd = residual(&g, &zvd, span);
        printf("%s: residual vibration of a unit step: none %.4f, ZV %.2e, ZVD %.2e\n", a ? "two masses" : "single mass", r0,
               rzv, rzvd);
        ck_assert(r0 > 0.3);
        ck_assert_msg(rzv < 1e-8 && rzvd < 1e-8, "ZV %g, ZVD %g", rzv, rzvd);
        if (!a) {   /* one mode: EI leaves exactly its residual of the closed form, 5 % */
            design_all(&ei, FA_SHAPER_EI, d);
            double rei = residual(&g, &ei, span), want = fa_shaper_residual(&ei, d->omega[0], fmax(0.0, d->zeta[0]));
            printf("single mass: EI %.5f of %.5f unshaped (closed form %.5f)\n", rei, r0, want);
            ck_assert(fabs(want - FA_SHAPER_EI_V) < 0.01);
            ck_assert_msg(fabs(rei / r0 - want) < 0.02 * want, "EI measured %g, closed form %g", rei / r0, want);
        }
    }
    free(d);
}
END_TEST

/* a mode 20 % off the design frequency (the plant's 2nd-order mode moved, the shaper kept):
 * the residual measured on the plant equals shaper.h's closed form, ZVD and EI stay well
 * below ZV, which leaves cos(π/2 · 1.2) = 31 % */
START_TEST(insensitivity_curves)
{
    const double w0 = 6.6144, z0 = 0.0;
    fa_shaper_coeffs zv, zvd, ei;
    ck_assert_int_eq(fa_shaper_design(&zv, FA_SHAPER_ZV, w0, z0), FA_OK);
    ck_assert_int_eq(fa_shaper_design(&zvd, FA_SHAPER_ZVD, w0, z0), FA_OK);
    ck_assert_int_eq(fa_shaper_design(&ei, FA_SHAPER_EI, w0, z0), FA_OK);
    for (double r = 0.8; r <= 1.21; r += 0.4) {
        double w = r * w0;
        const double num[1] = {w * w}, den[3] = {w * w, 2.0 * z0 * w, 1.0};
        fa_rat g = {fa_poly_from_coeffs(num, 0), fa_poly_from_coeffs(den, 2)};
        fa_shaper_coeffs none = {0, {0}, {0}};
        double span = 2.0 * 2.0 * M_PI / w;
        double r0 = residual(&g, &none, span), m[3];
        const fa_shaper_coeffs *sh[3] = {&zv, &zvd, &ei};
        for (int k = 0; k < 3; k++) {
            /* the unshaped amplitude decays over the shaper's duration: compare like with like */
            double tn = sh[k]->t[sh[k]->n - 1], decay = exp(-z0 * w * tn);
            m[k] = residual(&g, sh[k], span) / (r0 * decay);
            double want = fa_shaper_residual(sh[k], w, z0);
            ck_assert_msg(fabs(m[k] - want) < 0.02 * want + 1e-6, "ratio %.2f kind %d: measured %g, closed form %g", r, k,
                          m[k], want);
        }
        printf("mode at %.0f %% of the design frequency: residual ZV %.1f %%, ZVD %.1f %%, EI %.1f %%\n", 100 * r,
               100 * m[0], 100 * m[1], 100 * m[2]);
        ck_assert(m[0] > 0.25 && m[1] < 0.5 * m[0] && m[2] < 0.6 * m[0] && m[1] < 0.12 && m[2] < 0.2);
    }
}
END_TEST

/* the runner's shaped move: fa_controllers_trajectory = sum A_i raw(t - t_i), its duration and
 * breakpoints; the run keeps the shaped reference as θ_ref */
START_TEST(runner_shapes_the_move)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *raw = malloc(sizeof *raw), *sh = malloc(sizeof *sh);
    fa_arm arm;
    char err[1024];
    const char *base[] = {"scheme.feedforward=explicit", "scheme.ff_coeffs=1", "trajectory.sizing=feedforward",
                          "sim.duration=2"};
    const char *zvd[] = {"scheme.feedforward=explicit", "scheme.ff_coeffs=1", "trajectory.sizing=feedforward",
                         "sim.duration=2", "trajectory.shaper=zvd"};
    fa_test_load(c, FA_TEST_DATA("single_mass_scheme1.ini"), base, 4);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, raw, err, sizeof err) == 0, "%s", err);
    fa_test_load(c, FA_TEST_DATA("single_mass_scheme1.ini"), zvd, 5);
    ck_assert_msg(fa_controllers_build(c, &arm, sh, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(sh->shaper.n, 3);
    ck_assert(fabs(fa_controllers_trajectory_duration(sh) - fa_controllers_trajectory_duration(raw) -
                   sh->shaper.t[2]) < 1e-12);
    for (double t = 0.0; t < 1.5; t += 0.0137) {
        fa_traj_sample p = fa_controllers_trajectory(sh, t), q = {0, 0, 0, 0, 0};
        for (int i = 0; i < 3; i++) {
            fa_traj_sample r = fa_controllers_trajectory(raw, t - sh->shaper.t[i]);
            q.pos += sh->shaper.amp[i] * r.pos;
            q.acc += sh->shaper.amp[i] * r.acc;
        }
        ck_assert(fabs(p.pos - q.pos) < 1e-12 && fabs(p.acc - q.acc) < 1e-9);
    }
    double tb[FA_TRAJ_MAX_BREAKS], jb[FA_TRAJ_MAX_BREAKS], tr[FA_TRAJ_MAX_BREAKS], jr[FA_TRAJ_MAX_BREAKS];
    int nb = fa_controllers_trajectory_breaks(sh, tb, jb), nr = fa_controllers_trajectory_breaks(raw, tr, jr);
    ck_assert_int_eq(nb, 3 * nr);
    double sj = 0.0, sr = 0.0;
    for (int b = 0; b < nb; b++) { sj += jb[b]; if (b) ck_assert(tb[b] >= tb[b - 1]); }
    for (int b = 0; b < nr; b++) sr += jr[b];
    ck_assert(fabs(sj - sr) < 1e-12);
    /* a simulated run ends on the target */
    fa_metrics m;
    ck_assert_int_eq(fa_test_simulate(c, &m, NULL), 0);
    ck_assert_msg(fabs(m.tip_sse) < 5e-3, "tip error at the end %g", m.tip_sse);
    free(c);
    free(raw);
    free(sh);
}
END_TEST

START_TEST(refusals)
{
    fa_config *c = malloc(sizeof *c);
    char err[1024];
    const char *ff[] = {"trajectory.shaper=zv"};
    ck_assert_int_eq(fa_config_load_designed(c, FA_TEST_DATA("single_mass_scheme1.ini"), ff, 1, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "feedforward = explicit"), "%s", err);
    const char *step[] = {"trajectory.shaper=zv"};
    ck_assert_int_eq(fa_config_load_designed(c, FA_TEST_DATA("single_mass_motor_step.ini"), step, 1, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "motor_step"), "%s", err);
    const char *bad[] = {"trajectory.shaper=zvdd"};
    ck_assert_int_eq(fa_config_load_designed(c, FA_TEST_DATA("single_mass_scheme1.ini"), bad, 1, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "none|zv|zvd|ei"), "%s", err);
    const char *modes[] = {"scheme.feedforward=none", "trajectory.shaper=zv", "trajectory.shaper_modes=3"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), modes, 3);
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_config_arm(c, &arm);
    ck_assert_int_ne(fa_controllers_build(c, &arm, ctl, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "shaper_modes = 3") && strstr(err, "2 modes"), "%s", err);
    free(ctl);
    free(c);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("shaping");
    TCase *t = tcase_create("core");
    tcase_set_timeout(t, 300);
    tcase_add_test(t, impulses_sum_to_one);
    tcase_add_test(t, zero_residual_at_design_frequency);
    tcase_add_test(t, insensitivity_curves);
    tcase_add_test(t, runner_shapes_the_move);
    tcase_add_test(t, refusals);
    suite_add_tcase(s, t);
    SRunner *r = srunner_create(s);
    srunner_run_all(r, CK_NORMAL);
    int failed = srunner_ntests_failed(r);
    srunner_free(r);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}

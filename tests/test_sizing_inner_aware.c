/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_sizing_inner_aware.c - [trajectory] sizing = closed_loop with [scheme] feedforward =
 * inner_aware (src/run/sizing.c): the sized move, run with the f(z) the controllers carry, is
 * within the limits and is the move the sizing reports; the sizing is deterministic; and it
 * runs a few f(z) minimisations, not one per simulated candidate. */
#include <check.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/loop_model.h"
#include "run/run.h"
#include "run/verdict.h"
#include "sim/sim.h"
#include "support_run.h"

/* Size c's move; check it and return the sizing's f(z) minimisation iterations over those of
 * one cold design on the sized move. */
static double check_sized(const fa_config *c, const char *what)
{
    fa_arm arm;
    fa_controllers *ctl = malloc(2 * sizeof *ctl);
    fa_design *d = malloc(sizeof *d);
    fa_metrics m;
    char err[1024];
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s: %s", what, err);
    ck_assert_int_eq(fa_config_design(c, &arm, d, err, sizeof err), 0);
    const fa_sizing *s = &ctl->sizing;
    ck_assert_int_eq(s->method, FA_SIZING_CLOSED_LOOP);
    ck_assert_msg(ctl->has_inner_ff && ctl->inner_ff_mode == 0, "%s: no f(z), or left held", what);
    ck_assert_msg(s->bound == 1 || s->bound == 2, "%s: bound %d", what, s->bound);
    /* the move as built runs within both limits, with exactly the figures the sizing reports */
    ck_assert_int_eq(fa_test_simulate_ctl(c, &arm, ctl, s->sim_duration, &m), 0);
    ck_assert_msg(m.max_deflection <= s->defl_limit, "%s: %g > %g rad", what, m.max_deflection, s->defl_limit);
    ck_assert_msg(m.peak_current < FA_VERDICT_SAT_LEVEL * s->i_limit, "%s: %g A", what, m.peak_current);
    ck_assert_msg(m.max_deflection == s->peak_deflection && m.peak_current == s->peak_current,
                  "%s: run %.17g rad %.17g A, sizing reports %.17g rad %.17g A", what, m.max_deflection,
                  m.peak_current, s->peak_deflection, s->peak_current);
    /* deterministic: the same move and the same f(z) again */
    ck_assert_msg(fa_controllers_build(c, &arm, ctl + 1, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(ctl[1].acceleration == ctl->acceleration && ctl[1].acc_dd == ctl->acc_dd, "%s: %.17g vs %.17g", what,
                  ctl[1].acceleration, ctl->acceleration);
    ck_assert_int_eq(ctl[1].inner_ff.f.a.deg, ctl->inner_ff.f.a.deg);
    for (int j = 0; j <= ctl->inner_ff.f.a.deg; j++) ck_assert(ctl[1].inner_ff.f.a.c[j] == ctl->inner_ff.f.a.c[j]);
    for (int j = 0; j <= ctl->inner_ff.f.b.deg; j++) ck_assert(ctl[1].inner_ff.f.b.c[j] == ctl->inner_ff.f.b.c[j]);
    /* a few minimisations (one on the move found, one to verify it, the step-downs), not one per
     * candidate; each warm-started (one simplex start) */
    ck_assert_msg(s->ff_designs >= 2 && s->ff_designs <= s->evaluations - 10, "%s: %d f(z) designs for %d simulations",
                  what, s->ff_designs, s->evaluations);
    ck_assert_int_eq(ctl->inner_ff.starts, 1);
    /* a cold design (three starts) on the same move, for scale */
    ck_assert_int_eq(fa_controllers_resize(c, d, ctl + 1, ctl->acceleration, ctl->acc_dd), 0);
    ck_assert_int_eq(ctl[1].inner_ff.starts, 3);
    double rel = (double)s->ff_iter / (double)(ctl[1].inner_ff.minimiser_iter > 0 ? ctl[1].inner_ff.minimiser_iter : 1);
    printf("%s: %.4g rad/s^2 (%.4g with the guess's f(z) held), %d simulations, %d f(z) designs, %d iterations (%.2f x "
           "one cold design), peak %.4g mrad %.4g A\n", what, ctl->acceleration, s->acc_held, s->evaluations,
           s->ff_designs, s->ff_iter, rel, 1e3 * m.max_deflection, m.peak_current);
    free(ctl);
    free(d);
    return rel;
}

/* The paper's single-mass arm, schemes 1 and 2 (R(z), R2(z)) */
START_TEST(paper_single_mass)
{
    fa_config *c = malloc(sizeof *c);
    const char *sets[] = {"scheme.feedforward=inner_aware"};
    fa_test_load(c, FA_TEST_DATA("single_mass_scheme1.ini"), sets, 1);
    ck_assert_int_eq(c->traj_sizing, FA_SIZING_CLOSED_LOOP);
    double rel = check_sized(c, "single_mass_scheme1");
    ck_assert_msg(rel <= 2.0, "%.3g x one cold design", rel);
    fa_test_load(c, FA_TEST_DATA("single_mass_scheme2.ini"), sets, 1);
    rel = check_sized(c, "single_mass_scheme2");
    ck_assert_msg(rel <= 2.0, "%.3g x one cold design", rel);
    free(c);
}
END_TEST

/* Random chain arms of 1-6 masses (non-minimum-phase tips) under scheme 3 by LQR, quasi-
 * parabolic moves sized against a random deflection limit */
START_TEST(random_arms)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *lm = malloc(sizeof *lm);
    const char *tmp = fa_test_config_without(FA_TEST_DATA("two_mass_scheme3.ini"), (const char *const[]){"acceleration", "acc_dd", NULL});
    int done = 0, masses = 0;
    for (unsigned seed = 1; seed <= 40 && done < 6; seed++)
        for (int para = 0; para < 2; para++) {   /* a quasi-parabola, or where eq. 52 cannot size one, a parabola */
            gsl_rng_set(r, seed);
            int n = 1 + (int)((seed - 1) % 6);
            fa_test_chain_text t;
            const char *sets[16];
            char lim[64], what[96];
            int ns = fa_test_random_chain(r, n, 0, &t, sets);
            snprintf(lim, sizeof lim, "trajectory.max_deflection=%.6g", 0.1 + 0.2 * gsl_rng_uniform(r));
            sets[ns++] = lim;
            sets[ns++] = "trajectory.sizing=closed_loop";
            sets[ns++] = "sim.duration=3";
            if (para) sets[ns++] = "trajectory.type=parabolic";
            sets[ns++] = "scheme.feedforward=design";
            fa_test_load(c, tmp, sets, ns);
            fa_arm arm;
            char err[1024];
            fa_config_arm(c, &arm);
            /* arms whose designed loop cannot be sized (no first guess, no move fits, an unstable
             * loop) are not this test's */
            if (fa_controllers_build(c, &arm, ctl, err, sizeof err) || ctl->sizing.bound < 1) continue;
            ck_assert_msg(fa_loop_model_build(c, &arm, ctl, lm, err, sizeof err) == 0, "%s", err);
            if (lm->rho >= 0.999) continue;
            sets[ns - 1] = "scheme.feedforward=inner_aware";
            fa_test_load(c, tmp, sets, ns);
            snprintf(what, sizeof what, "seed %u (%d masses, %s)", seed, n, para ? "parabola" : "quasi-parabola");
            double rel = check_sized(c, what);
            ck_assert_msg(rel <= 4.0, "%s: %.3g x one cold design", what, rel);
            done++;
            masses |= 1 << n;
            break;
        }
    ck_assert_msg(done >= 4, "only %d random arms sized", done);
    ck_assert_msg((masses & (1 << 1)) && (masses & ~3 & ~(1 << 2)), "masses covered: %#x", masses);
    free(c);
    free(ctl);
    free(lm);
    gsl_rng_free(r);
}
END_TEST

/* A loop for which no move is within the limits (the single-mass arm under a tip PID whose gain
 * makes it diverge): the sizing keeps eq. 52's guess for the loop model to refuse, and gets
 * there without designing f(z) for the ever longer gentler moves it simulates (designed on moves
 * of up to 77 000 samples, through a diverging loop model, that took minutes; test_inner_ff.c
 * checks the design's fallback when the loop model diverges) */
START_TEST(unstable_loop)
{
    const char *pid = fa_test_config_without(FA_TEST_DATA("single_mass_scheme1.ini"), (const char *const[]){"R_num", "R_den", NULL});
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_arm arm;
    char err[1024];
    const char *sets[] = {"scheme.kp=12", "scheme.ki=2", "scheme.feedforward=inner_aware"};
    fa_test_load(c, pid, sets, 3);
    ck_assert_int_eq(c->traj_sizing, FA_SIZING_CLOSED_LOOP);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(ctl->sizing.bound, -1);
    ck_assert_double_eq_tol(ctl->acceleration, 0.36 * 43.75, 1e-9);
    ck_assert_int_eq(ctl->sizing.ff_designs, 0);
    ck_assert_msg(ctl->inner_ff.minimiser_iter < 3 * 600, "%d simplex iterations", ctl->inner_ff.minimiser_iter);
    ck_assert_msg(ctl->sizing.evaluations <= 12, "%d simulations", ctl->sizing.evaluations);
    printf("unstable loop: %d simulations, f(z) on the guess move in %d iterations\n", ctl->sizing.evaluations,
           ctl->inner_ff.minimiser_iter);
    free(c);
    free(ctl);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("sizing_inner_aware");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, paper_single_mass);
    tcase_add_test(tc, random_arms);
    tcase_add_test(tc, unstable_loop);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_scheme2_decoupling.c - why scheme 2 refuses the exact decoupling on the two-mass arm:
 * with the constant decoupling the tip settles; the same controllers with the exact
 * decoupling (set in the coefficient struct, past the config check) grow a 41 rad/s
 * oscillation to the current limit.  And the config check itself. */
#include <check.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim/sim.h"
#include "support_run.h"

static double ripple_pct(const fa_config *cfg, int exact)
{
    fa_arm arm;
    fa_controllers ctl;
    fa_sim sim;
    fa_sim_opts so;
    fa_metrics m;
    char err[1024];
    fa_config_arm(cfg, &arm);
    ck_assert_msg(fa_controllers_build(cfg, &arm, &ctl, err, sizeof err) == 0, "%s", err);
    if (exact) {
        ctl.inner.decoupling = FA_DECOUPLE_EXACT;
        for (int k = 0; k < arm.beam.n; k++) ctl.inner.H[k] = arm.coupling.H[k];
        ctl.inner.h = arm.coupling.h;
    }
    fa_config_sim_opts(cfg, &so);
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &so, err, sizeof err), 0);
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {NULL, 1, 1, 0, NULL, NULL};
    int rc = fa_run(cfg, &ctl, &io, &ro, &m, err, sizeof err);
    fa_sim_free(&sim);
    ck_assert_msg(rc == 0, "%s", err);
    return m.tip_ripple_pct;
}

START_TEST(exact_grows_constant_settles)
{
    fa_config *cfg = malloc(sizeof *cfg);
    const char *sets[] = {"sim.duration=5"};
    fa_test_load(cfg, FA_TEST_DATA("two_mass_scheme2.ini"), sets, 1);
    double rc = ripple_pct(cfg, 0), re = ripple_pct(cfg, 1);
    ck_assert_msg(rc < 5.0, "constant decoupling: ripple %g %%", rc);
    ck_assert_msg(re > 50.0, "exact decoupling: ripple %g %%", re);
    free(cfg);
}
END_TEST

START_TEST(config_refuses_exact)
{
    fa_config *cfg = malloc(sizeof *cfg);
    fa_arm arm;
    fa_controllers ctl;
    char err[1024];
    const char *sets[] = {"inner.decoupling=exact"};
    fa_test_load(cfg, FA_TEST_DATA("two_mass_scheme2.ini"), sets, 1);
    fa_config_arm(cfg, &arm);
    ck_assert_int_ne(fa_controllers_build(cfg, &arm, &ctl, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "--set: error: [inner] decoupling = exact with [scheme] type = 2") != NULL, "%s", err);
    ck_assert_msg(strstr(err, "41.02") != NULL, "%s", err);
    /* the single-mass arm's scheme 2 (damped tip, static compensator) is not refused */
    fa_test_load(cfg, FA_TEST_DATA("single_mass_scheme2.ini"), sets, 1);
    fa_config_arm(cfg, &arm);
    ck_assert_msg(fa_controllers_build(cfg, &arm, &ctl, err, sizeof err) == 0, "%s", err);
    free(cfg);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("scheme2_decoupling");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, exact_grows_constant_settles);
    tcase_add_test(tc, config_refuses_exact);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

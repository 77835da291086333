/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_units.c - units in config values: conversion to the key's unit, the family check
 * (an error at FILE:LINE), and the warnings for bare values very likely in another unit. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config/config.h"
#include "design/inner_config.h"
#include "config/units.h"

static int load_text(const char *text, fa_config *cfg, char *err, size_t len)
{
    char path[] = "/tmp/flexarm-units-XXXXXX";
    int fd = mkstemp(path);
    ck_assert(fd >= 0);
    FILE *f = fdopen(fd, "w");
    fputs(text, f);
    fclose(f);
    int rc = fa_config_load_designed(cfg, path, NULL, 0, err, len);
    unlink(path);
    return rc;
}

/* a valid single-mass config; traj is spliced into [trajectory] (line 16 on) */
#define CFG(traj) "[beam]\nM = 0.12136\nA = -5.3095\nB = 5.3095\n[coupling]\nH = -0.0761519\nh = 0.0761519\n" \
                  "[motor]\nK = 0.112985\nJ = 2.861311e-4\ncurrent_limit = 6\n[inner]\na = 17.442 -2.442\nb = 6.667 -5.667\n" \
                  "[trajectory]\n" traj "\n[sim]\nduration = 5\n"

START_TEST(test_unit_parse)
{
    fa_unit u;
    char why[128];
    ck_assert_int_eq(fa_unit_parse("deg", &u, why, sizeof why), 0);
    ck_assert_double_eq_tol(u.scale, M_PI / 180.0, 1e-16);
    ck_assert_int_eq(fa_unit_parse("mrad/s^2", &u, why, sizeof why), 0);
    ck_assert_double_eq_tol(u.scale, 1e-3, 1e-18);
    ck_assert_int_eq(u.dim[2], -2);
    ck_assert_int_eq(u.dim[4], 1);
    fa_unit v;
    ck_assert_int_eq(fa_unit_parse("rad/s²", &v, why, sizeof why), 0);
    ck_assert(fa_unit_same_dim(&u, &v));
    ck_assert_int_eq(fa_unit_parse("N·m·s/rad", &u, why, sizeof why), 0);
    ck_assert_int_eq(fa_unit_parse("N*m*s/rad", &v, why, sizeof why), 0);
    ck_assert(fa_unit_same_dim(&u, &v));
    ck_assert_int_eq(fa_unit_parse("lbf*in", &u, why, sizeof why), 0);
    ck_assert_double_eq_tol(u.scale, 0.112984829, 1e-9);   /* the paper's 1 lb·in = 0.112985 N·m */
    ck_assert_int_eq(fa_unit_parse("g*cm^2", &u, why, sizeof why), 0);
    ck_assert_double_eq_tol(u.scale, 1e-7, 1e-20);
    ck_assert_int_eq(fa_unit_parse("kg·m²", &v, why, sizeof why), 0);
    ck_assert(fa_unit_same_dim(&u, &v));
    ck_assert_int_eq(fa_unit_parse("counts/rev", &u, why, sizeof why), 0);
    ck_assert_double_eq_tol(u.scale, 1.0 / (2 * M_PI), 1e-15);
    ck_assert_int_eq(fa_unit_parse("furlong", &u, why, sizeof why), -1);
    ck_assert_msg(strstr(why, "unknown unit 'furlong'"), "%s", why);
    ck_assert_int_eq(fa_unit_parse("N m", &u, why, sizeof why), -1);
    ck_assert_int_eq(fa_unit_parse("s^", &u, why, sizeof why), -1);
}
END_TEST

START_TEST(test_values_convert)
{
    static fa_config c;
    char err[512];
    ck_assert_msg(load_text("[beam]\nM = 0.12136\nA = -5.3095\nB = 5.3095\n[coupling]\nH = -76.1519 mN*m/rad\nh = 0.674 lbf*in/rad\n"
                            "[motor]\nK = 112.985 mN*m/A\nJ = 2861.311 g*cm^2\nV = 6.322469e-4 N·m·s/rad\ncurrent_limit = 6000 mA\n"
                            "[friction]\ncoulomb = 14.914 mN*m\n"
                            "[inner]\nperiod = 3 ms\na = 17.442 -2.442 A/rad\nb = 6.667 -5.667\nsign_limit = 2 mrad\n"
                            "[trajectory]\nstart = -100 mrad\nend = 5.7295779513deg\nt0 = 50 ms\nacceleration = 8750 mrad/s^2\n"
                            "[sim]\nduration = 1 s\n",
                            &c, err, sizeof err) == 0, "%s", err);
    ck_assert_double_eq_tol(c.coupling_H.v[0], -0.0761519, 1e-12);
    ck_assert_double_eq_tol(c.coupling_h, 0.0761517, 1e-6);
    ck_assert_double_eq_tol(c.motor_K, 0.112985, 1e-12);
    ck_assert_double_eq_tol(c.motor_J, 2.861311e-4, 1e-15);
    ck_assert_double_eq_tol(c.motor_current_limit, 6.0, 1e-12);
    ck_assert_double_eq_tol(c.coulomb, 0.014914, 1e-12);
    ck_assert_double_eq_tol(c.inner_period, 0.003, 1e-15);
    ck_assert_double_eq_tol(c.inner_sign_limit, 0.002, 1e-15);
    ck_assert_double_eq_tol(c.traj_start, -0.1, 1e-15);
    ck_assert_double_eq_tol(c.traj_end, 0.1, 1e-11);
    ck_assert_double_eq_tol(c.traj_t0, 0.05, 1e-15);
    ck_assert_double_eq_tol(c.traj_acceleration, 8.75, 1e-12);
    ck_assert_msg(c.warnings[0] == '\0', "%s", c.warnings);
    /* the same through --set */
    {
        const char *sets[] = {"trajectory.end=30 deg"};
        char path[] = "/tmp/flexarm-units-XXXXXX";
        int fd = mkstemp(path);
        FILE *f = fdopen(fd, "w");
        fputs(CFG("start = 0\nend = 0.1\nacceleration = 1"), f);
        fclose(f);
        ck_assert_msg(fa_config_load_designed(&c, path, sets, 1, err, sizeof err) == 0, "%s", err);
        ck_assert_double_eq_tol(c.traj_end, M_PI / 6, 1e-15);
        const char *bad[] = {"inner.period=3 A"};
        ck_assert_int_eq(fa_config_load_designed(&c, path, bad, 1, err, sizeof err), 2);
        ck_assert_msg(strstr(err, "--set: error: [inner] period: '3 A' is a current, but the key takes a time (s)"), "%s", err);
        unlink(path);
    }
}
END_TEST

static const struct {
    const char *traj, *want;
} bad[] = {
    {"start = 0\nend = 3 A\nacceleration = 1", ":17: error: [trajectory] end: '3 A' is a current, but the key takes an angle (rad)"},
    {"start = 0\nend = 0.1\nacceleration = 8 rad/s", ":18: error: [trajectory] acceleration: '8 rad/s' is an angular velocity, "
                                                     "but the key takes an angular acceleration (rad/s²)"},
    {"start = 0\nend = 0.1\nt0 = 3 furlong\nacceleration = 1", ":18: error: [trajectory] t0: unknown unit 'furlong'"},
    {"start = 0 1 rad\nend = 0.1\nacceleration = 1", ":16: error: [trajectory] start: '0 1 rad' is not a number"},
    {"start = 0\nend = 0.1\nacceleration = 1 N m", ":18: error: [trajectory] acceleration: 'N m' is not a unit"},
};

START_TEST(test_wrong_family_is_an_error)
{
    static fa_config c;
    char err[512], text[1024];
    snprintf(text, sizeof text, CFG("%s"), bad[_i].traj);
    ck_assert_int_eq(load_text(text, &c, err, sizeof err), 2);
    ck_assert_msg(strstr(err, bad[_i].want) != NULL, "case %d: %s", _i, err);
}
END_TEST

START_TEST(test_likely_wrong_unit_warns)
{
    static fa_config c;
    char err[512];
    ck_assert_msg(load_text(CFG("start = 0\nend = 30\nacceleration = 1"), &c, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(strstr(c.warnings, ":17: warning: [trajectory] end = 30 is in rad: a 4.8-turn move"), "%s", c.warnings);
    ck_assert_msg(load_text(CFG("start = 0\nend = 30 deg\nacceleration = 1"), &c, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(c.warnings[0] == '\0', "%s", c.warnings);
    ck_assert_msg(load_text(CFG("start = 0\nend = 0.1\nmax_deflection = 5"), &c, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(strstr(c.warnings, ":18: warning: [trajectory] max_deflection = 5 is in rad: a deflection of 5 rad (286 deg) "
                                     "is not a beam"), "%s", c.warnings);
    ck_assert_msg(load_text(CFG("start = 0\nend = 0.1\nmax_deflection = 200 mrad"), &c, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(c.warnings[0] == '\0', "%s", c.warnings);
    ck_assert_double_eq_tol(c.traj_max_deflection, 0.2, 1e-15);
    ck_assert_msg(load_text(CFG("start = 0\nend = 0.1\nacceleration = 8750"), &c, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(strstr(c.warnings, ":18: warning: [trajectory] acceleration = 8750 is in rad/s²") &&
                  strstr(c.warnings, "8750 mrad/s²"), "%s", c.warnings);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("units");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_unit_parse);
    tcase_add_test(tc, test_values_convert);
    tcase_add_loop_test(tc, test_wrong_family_is_an_error, 0, (int)(sizeof bad / sizeof bad[0]));
    tcase_add_test(tc, test_likely_wrong_unit_warns);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_cmsis.c - `design --emit-header FILE --cmsis`: a reference of CMSIS-DSP's
 * arm_biquad_cascade_df2T_f32 (tests/cmsis_replay.c) run on the emitted CMSIS arrays gives
 * the same output as flexarm's fa_sos_step on the emitted fa_sos_coeffs, for every cascade
 * of the shipped configs with a cascade outer loop; and the arrays do carry the sign flip
 * (a non-zero a somewhere). */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

/* the configs whose outer loop is a cascade (scheme 3's is a gain vector) */
static const char *const configs[] = {"data/single_mass_scheme1.ini", "data/single_mass_scheme2.ini",
                                      "data/two_mass_scheme1.ini", "data/two_mass_scheme2.ini"};

START_TEST(test_cmsis_matches_sos)
{
    char cmd[2048], d[128], line[256];
    snprintf(d, sizeof d, "/tmp/flexarm-cmsis-%d-%d", (int)getpid(), _i);
    snprintf(cmd, sizeof cmd,
             "set -e; d=%s; rm -rf $d; mkdir -p $d; ${FLEXARM_RUN:-build/flexarm-run} design %s --emit-header $d/c.h --cmsis --quiet 2>/dev/null; "
             "cc -std=c99 -pedantic -Wall -Wextra -Werror -DFLEXARM_REAL_FLOAT -Iinclude -include $d/c.h tests/cmsis_replay.c "
             "-o $d/replay -lm; $d/replay > $d/result",
             d, configs[_i]);
    int st = system(cmd);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 0, "emit/compile/run failed for %s", configs[_i]);
    snprintf(cmd, sizeof cmd, "%s/result", d);
    FILE *f = fopen(cmd, "r");
    ck_assert(f != NULL);
    int n = 0, with_a = 0;
    while (fgets(line, sizeof line, f)) {
        char name[64];
        double worst, ymax;
        int a_nz;
        ck_assert_int_eq(sscanf(line, "%63s %lf %lf %d", name, &worst, &ymax, &a_nz), 4);
        ck_assert_msg(ymax > 0.0, "%s %s: zero output", configs[_i], name);
        ck_assert_msg(worst <= 1e-4 * ymax, "%s %s: CMSIS reference and fa_sos_step differ by %g (output up to %g)", configs[_i],
                      name, worst, ymax);
        n++;
        with_a += a_nz;
    }
    fclose(f);
    ck_assert_msg(n >= 3, "%s: only %d cascades compared", configs[_i], n);
    ck_assert_msg(with_a >= 1, "%s: no cascade with poles (the sign convention is not exercised)", configs[_i]);
    snprintf(cmd, sizeof cmd, "rm -rf %s", d);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

/* The header's CMSIS order: {b0, b1, b2, -a1, -a2}; the scheme-1 R(z) of the paper's two-mass
 * arm has the pole 0.94174 (R_den = 1 -0.94174), so -a1 = +0.94174. */
START_TEST(test_cmsis_sign)
{
    char cmd[1024], d[128];
    static char buf[1 << 20];
    snprintf(d, sizeof d, "/tmp/flexarm-cmsis-sign-%d", (int)getpid());
    snprintf(cmd, sizeof cmd, "mkdir -p %s && ${FLEXARM_RUN:-build/flexarm-run} design data/two_mass_scheme1.ini --emit-header %s/c.h --cmsis "
             "--quiet 2>/dev/null", d, d);
    ck_assert_int_eq(system(cmd), 0);
    snprintf(cmd, sizeof cmd, "%s/c.h", d);
    FILE *f = fopen(cmd, "r");
    ck_assert(f != NULL);
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    const char *p = strstr(buf, "flexarm_cmsis_scheme1_r[5 * 1] = {");
    ck_assert_msg(p != NULL, "no scheme-1 CMSIS array");
    float c[5];
    ck_assert_int_eq(sscanf(strchr(p, '{') + 1, " %ff, %ff, %ff, %ff, %ff", &c[0], &c[1], &c[2], &c[3], &c[4]), 5);
    ck_assert_msg(fabsf(c[3] - 0.94174f) < 1e-6f && c[4] == 0.0f, "-a1 = %g, -a2 = %g", (double)c[3], (double)c[4]);
    /* --cmsis alone is a command-line error */
    ck_assert_int_eq(WEXITSTATUS(system("${FLEXARM_RUN:-build/flexarm-run} design data/two_mass_scheme1.ini --cmsis --quiet 2>/dev/null")), 2);
    snprintf(cmd, sizeof cmd, "rm -rf %s", d);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("cmsis");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_loop_test(tc, test_cmsis_matches_sos, 0, (int)(sizeof configs / sizeof configs[0]));
    tcase_add_test(tc, test_cmsis_sign);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

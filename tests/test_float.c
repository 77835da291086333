/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_float.c - every header block in single precision against double over 1e5 steps at
 * T = 3 ms (poles near z = 1), with the bounds stated below (relative to each output's range). */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

static const char *const names[] = {"g1(z) biquad (eq. 63)", "feedforward", "scheme-1 R(z) (pole at 1)", "PID",
                                    "inner loop current", "state feedback", "quasi-parabola pos", "quasi-parabola acc"};
/* bounds on max |float - double| / (max - min of the double output) */
static const double bound[] = {2e-3, 1e-5, 1e-3, 1e-5, 1e-4, 1e-4, 1e-5, 1e-4};

START_TEST(test_float_vs_double)
{
    char cmd[1024], pd[128], pf[128];
    /* a directory of this process: concurrent test runs must not share it */
    snprintf(cmd, sizeof cmd, "set -e; d=/tmp/flexarm-float-%d; mkdir -p $d; "
             "cc -std=c99 -O2 -Iinclude tests/float_blocks.c -o $d/double -lm; "
             "cc -std=c99 -O2 -DFLEXARM_REAL_FLOAT -Iinclude tests/float_blocks.c -o $d/float -lm; "
             "$d/double > $d/double.txt; $d/float > $d/float.txt", (int)getpid());
    int st = system(cmd);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 0, "building or running tests/float_blocks.c failed");
    snprintf(pd, sizeof pd, "/tmp/flexarm-float-%d/double.txt", (int)getpid());
    snprintf(pf, sizeof pf, "/tmp/flexarm-float-%d/float.txt", (int)getpid());
    FILE *fd = fopen(pd, "r"), *ff = fopen(pf, "r");
    ck_assert(fd && ff);
    double lo[8], hi[8], worst[8];
    long rows = 0, inner_flips = 0;
    for (int j = 0; j < 8; j++) { lo[j] = INFINITY; hi[j] = -INFINITY; worst[j] = 0; }
    double a[8], b[8];
    while (fscanf(fd, "%lf %lf %lf %lf %lf %lf %lf %lf", &a[0], &a[1], &a[2], &a[3], &a[4], &a[5], &a[6], &a[7]) == 8) {
        ck_assert_int_eq(fscanf(ff, "%lf %lf %lf %lf %lf %lf %lf %lf", &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &b[6], &b[7]), 8);
        for (int j = 0; j < 8; j++) {
            lo[j] = fmin(lo[j], a[j]);
            hi[j] = fmax(hi[j], a[j]);
            double d = fabs(a[j] - b[j]);
            /* the inner loop's Coulomb term switches by ±0.132 A on the sign of a tiny error:
             * count the samples where float and double pick different signs, bound the rest */
            if (j == 4 && (fabs(d - 0.132) < 0.01 || fabs(d - 0.264) < 0.01)) { inner_flips++; continue; }
            worst[j] = fmax(worst[j], d);
        }
        rows++;
    }
    fclose(fd);
    fclose(ff);
    snprintf(cmd, sizeof cmd, "rm -rf /tmp/flexarm-float-%d", (int)getpid());
    ck_assert_int_eq(system(cmd), 0);
    ck_assert_int_eq(rows, 100000);
    for (int j = 0; j < 8; j++) {
        double rel = worst[j] / (hi[j] - lo[j]);
        printf("float vs double, %-28s max |diff| %.3g (%.3g of range, bound %.0e)\n", names[j], worst[j], rel, bound[j]);
        ck_assert_msg(rel <= bound[j], "%s: float differs by %g of its range (bound %g)", names[j], rel, bound[j]);
    }
    printf("inner loop: %ld of %ld samples with a different Coulomb sign in float\n", inner_flips, rows);
    ck_assert_msg(inner_flips < rows / 100, "inner loop: %ld Coulomb sign flips", inner_flips);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("float");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_float_vs_double);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

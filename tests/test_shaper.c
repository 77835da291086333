/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_shaper.c - include/flexarm/shaper.h against the closed forms of Singer & Seering:
 * undamped ZV leaves |cos(πω/2ω0)|, ZVD its square, EI |(1+V)/2 cos(πω/ω0) + (1-V)/2|
 * (V = 5 % at ω0, zero at two frequencies around it); damped shapers cancel their mode;
 * convolved shapers cancel every mode; a shaped step reaches 1. */
#include <check.h>
#include <math.h>
#include <stdlib.h>

#include "flexarm/shaper.h"

START_TEST(undamped_closed_forms)
{
    fa_shaper_coeffs zv, zvd, ei;
    const double w0 = 6.014, V = FA_SHAPER_EI_V;
    ck_assert_int_eq(fa_shaper_design(&zv, FA_SHAPER_ZV, w0, 0.0), FA_OK);
    ck_assert_int_eq(fa_shaper_design(&zvd, FA_SHAPER_ZVD, w0, 0.0), FA_OK);
    ck_assert_int_eq(fa_shaper_design(&ei, FA_SHAPER_EI, w0, 0.0), FA_OK);
    ck_assert(fabs(fa_shaper_duration(&zv) - M_PI / w0) < 1e-12);
    ck_assert(fabs(fa_shaper_duration(&zvd) - 2.0 * M_PI / w0) < 1e-12);
    for (double r = 0.5; r <= 1.5; r += 0.01) {
        double w = r * w0, c = cos(M_PI * r / 2.0);
        ck_assert(fabs(fa_shaper_residual(&zv, w, 0.0) - fabs(c)) < 1e-12);
        ck_assert(fabs(fa_shaper_residual(&zvd, w, 0.0) - c * c) < 1e-12);
        ck_assert(fabs(fa_shaper_residual(&ei, w, 0.0) - fabs((1.0 + V) / 2.0 * cos(M_PI * r) + (1.0 - V) / 2.0)) < 1e-12);
    }
    /* ±20 % frequency error: ZV 30.9 %, ZVD 9.55 %, EI within 5 % over a wider band */
    ck_assert(fabs(fa_shaper_residual(&zv, 1.2 * w0, 0.0) - 0.309017) < 1e-6);
    ck_assert(fabs(fa_shaper_residual(&zvd, 0.8 * w0, 0.0) - 0.0954915) < 1e-6);
    ck_assert(fabs(fa_shaper_residual(&ei, w0, 0.0) - V) < 1e-12);
    double x = acos(-(1.0 - V) / (1.0 + V)) / M_PI;   /* EI's zeros at ω0 x and ω0 (2 - x) */
    ck_assert(fa_shaper_residual(&ei, x * w0, 0.0) < 1e-12 && fa_shaper_residual(&ei, (2.0 - x) * w0, 0.0) < 1e-12);
    ck_assert(fa_shaper_residual(&zv, w0, 0.0) < 1e-15);
}
END_TEST

START_TEST(damped_and_convolved)
{
    fa_shaper_coeffs a, b, ab;
    for (int kind = FA_SHAPER_ZV; kind <= FA_SHAPER_ZVD; kind++) {
        ck_assert_int_eq(fa_shaper_design(&a, (fa_shaper_kind)kind, 6.6144, 0.1), FA_OK);
        ck_assert(fa_shaper_residual(&a, 6.6144, 0.1) < 1e-12);
        ck_assert_int_eq(fa_shaper_design(&b, (fa_shaper_kind)kind, 40.0117, 0.02), FA_OK);
        ck_assert_int_eq(fa_shaper_convolve(&a, &b, &ab), FA_OK);
        ck_assert_int_eq(ab.n, a.n * b.n);
        double sum = 0.0;
        for (int i = 0; i < ab.n; i++) {
            sum += ab.amp[i];
            if (i) ck_assert(ab.t[i] >= ab.t[i - 1]);
        }
        ck_assert(fabs(sum - 1.0) < 1e-12);
        ck_assert(fa_shaper_residual(&ab, 6.6144, 0.1) < 1e-12);
        ck_assert(fa_shaper_residual(&ab, 40.0117, 0.02) < 1e-12);
        ck_assert(fabs(fa_shaper_duration(&ab) - fa_shaper_duration(&a) - fa_shaper_duration(&b)) < 1e-12);
    }
    ck_assert_int_eq(fa_shaper_design(&a, FA_SHAPER_ZV, 0.0, 0.0), FA_EINVAL);
    ck_assert_int_eq(fa_shaper_design(&a, FA_SHAPER_ZV, 5.0, 1.0), FA_EINVAL);
    ck_assert_int_eq(fa_shaper_design(&a, (fa_shaper_kind)9, 5.0, 0.0), FA_EINVAL);
    ck_assert_int_eq(fa_shaper_design(&a, FA_SHAPER_NONE, 5.0, 0.0), FA_OK);
    ck_assert_int_eq(a.n, 0);
    ck_assert(fa_shaper_residual(&a, 5.0, 0.0) == 1.0);
    /* too many impulses */
    fa_shaper_coeffs c, d;
    ck_assert_int_eq(fa_shaper_design(&b, FA_SHAPER_ZVD, 5.0, 0.0), FA_OK);
    ck_assert_int_eq(fa_shaper_convolve(&b, &b, &c), FA_OK);
    ck_assert_int_eq(fa_shaper_convolve(&c, &b, &d), FA_OK);
    ck_assert_int_eq(d.n, 27);
    ck_assert_int_eq(fa_shaper_convolve(&d, &b, &c), FA_EINVAL);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("shaper");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, undamped_closed_forms);
    tcase_add_test(tc, damped_and_convolved);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_loop_freq - frequency responses through the Hessenberg form (fa_loop_freq: one
 * reduction, an elimination and a refined solve per point, as analyze's curves and the margins'
 * peak sensitivity evaluate them) agree with a complex LU per point (fa_loop_ss_freq) to 1e-10 relative, on
 * analyze's grids: the cuts at the current and at θmr and the closed loop's inputs and
 * outputs, for the shipped tip configs and random arms; the standard loop's likewise.  Both
 * against H by long double elimination: the Hessenberg path within 1e-10 of it everywhere, and of
 * the LU wherever the LU is within 1e-11 of it (near a pole the LU alone loses digits). */
#include <check.h>
#include <complex.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "analysis/analysis.h"
#include "analysis/loop_model.h"
#include "support_run.h"

#define NW 400
#define TOL 1e-10

static double worst, worst_lu;   /* the largest relative differences seen: Hessenberg and LU against the reference */
static long lu_off;              /* points where the LU (not the Hessenberg path) was off by more than 1e-10 */

/* The reference: H by Gaussian elimination with partial pivoting in long double. */
static void reference(const fa_loop_ss *ss, double w, long double complex *H)
{
    int n = ss->nz, nu = ss->nu, W = n + nu;
    long double complex z = cexpl(I * (long double)w * (long double)ss->T);
    long double complex *M = malloc(sizeof *M * (size_t)(n * W)), x[FA_LOOP_MAX_STATE];
    ck_assert(M != NULL);
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) M[i * W + j] = (i == j ? z : 0.0L) - (long double)ss->A[i * n + j];
        for (int c = 0; c < nu; c++) M[i * W + n + c] = ss->B[i * nu + c];
    }
    for (int k = 0; k < n; k++) {
        int p = k;
        for (int i = k + 1; i < n; i++)
            if (cabsl(M[i * W + k]) > cabsl(M[p * W + k])) p = i;
        for (int j = 0; j < W; j++) {
            long double complex t = M[k * W + j];
            M[k * W + j] = M[p * W + j], M[p * W + j] = t;
        }
        for (int i = k + 1; i < n; i++) {
            long double complex g = M[i * W + k] / M[k * W + k];
            for (int j = k; j < W; j++) M[i * W + j] -= g * M[k * W + j];
        }
    }
    for (int c = 0; c < nu; c++) {
        for (int i = n - 1; i >= 0; i--) {
            long double complex v = M[i * W + n + c];
            for (int j = i + 1; j < n; j++) v -= M[i * W + j] * x[j];
            x[i] = v / M[i * W + i];
        }
        for (int r = 0; r < ss->ny; r++) {
            long double complex v = ss->D[r * nu + c];
            for (int i = 0; i < n; i++) v += ss->C[r * n + i] * x[i];
            H[r * nu + c] = v;
        }
    }
    free(M);
}

/* every entry of H at analyze's 400 points, from 0.02 x w1 to 0.999 x Nyquist */
static void compare_ss(const fa_loop_ss *ss, double w1, const char *what)
{
    fa_loop_freq fr;
    ck_assert_msg(fa_loop_freq_ss(&fr, ss) == 0, "%s: no Hessenberg form", what);
    double lo = 0.02 * w1, hi = M_PI / ss->T * 0.999;
    for (int k = 0; k < NW; k++) {
        double w = lo * pow(hi / lo, (double)k / (NW - 1));
        double complex Hl[FA_LOUT_N * FA_LIN_N_IN], Hs[FA_LOUT_N * FA_LIN_N_IN];
        long double complex Hr[FA_LOUT_N * FA_LIN_N_IN];
        ck_assert(ss->ny * ss->nu <= FA_LOUT_N * FA_LIN_N_IN);
        int rl = fa_loop_ss_freq(ss, w, Hl), rs = fa_loop_freq_eval(&fr, w, Hs);
        ck_assert_msg(rl == 0 && rs == 0, "%s at %g rad/s: LU %d, Hessenberg %d", what, w, rl, rs);
        reference(ss, w, Hr);
        for (int i = 0; i < ss->ny * ss->nu; i++) {
            double a = (double)cabsl(Hr[i]), ds = (double)cabsl(Hs[i] - Hr[i]), dl = (double)cabsl(Hl[i] - Hr[i]);
            double d = cabs(Hs[i] - Hl[i]);
            if (a == 0.0) { ck_assert_msg(cabs(Hs[i]) == 0.0, "%s at %g rad/s entry %d: 0, Hessenberg %g", what, w, i, cabs(Hs[i])); continue; }
            worst = fmax(worst, ds / a);
            worst_lu = fmax(worst_lu, dl / a);
            /* within 1e-10 of the long double value, and of the LU's wherever the LU is */
            ck_assert_msg(ds <= TOL * a, "%s at %g rad/s entry %d: Hessenberg %.17g%+.17gj, reference %.17Lg%+.17Lgj (%.3g relative)",
                          what, w, i, creal(Hs[i]), cimag(Hs[i]), creall(Hr[i]), cimagl(Hr[i]), ds / a);
            if (dl <= 0.1 * TOL * a)
                ck_assert_msg(d <= TOL * cabs(Hl[i]), "%s at %g rad/s entry %d: LU %.17g%+.17gj, Hessenberg %.17g%+.17gj (%.3g relative)",
                              what, w, i, creal(Hl[i]), cimag(Hl[i]), creal(Hs[i]), cimag(Hs[i]), d / cabs(Hl[i]));
            else if (d > TOL * cabs(Hl[i])) lu_off++;
        }
    }
    fa_loop_freq_free(&fr);
}

/* the cuts and the closed loop of a loaded config's loop */
static int compare_config(const fa_config *c, const char *what, int standard)
{
    fa_arm arm;
    char err[1024], lab[300];
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_ss *ss = malloc(sizeof *ss);
    ck_assert(ctl && ss);
    fa_config_arm(c, &arm);
    if (fa_controllers_build(c, &arm, ctl, err, sizeof err)) { free(ctl), free(ss); return 0; }
    double w1 = 1.0;
    {
        fa_an_seven *s7 = malloc(sizeof *s7);
        ck_assert(s7 != NULL);
        if (fa_an_seven_design(c, &arm, ctl, s7, err, sizeof err) == 0 && s7->d.n_modes > 0) w1 = s7->d.omega[0];
        free(s7);
    }
    ck_assert_msg(fa_loop_model_cut(c, &arm, ctl, FA_BREAK_CURRENT, 1, ss, err, sizeof err) == 0, "%s", err);
    snprintf(lab, sizeof lab, "%s: the cut at the current", what);
    compare_ss(ss, w1, lab);
    ck_assert_msg(fa_loop_model_cut(c, &arm, ctl, FA_BREAK_THETA_MR, 0, ss, err, sizeof err) == 0, "%s", err);
    snprintf(lab, sizeof lab, "%s: the cut at theta_mr", what);
    compare_ss(ss, w1, lab);
    ck_assert_msg(fa_loop_model_closed_io(c, &arm, ctl, 0, ss, err, sizeof err) == 0, "%s", err);
    snprintf(lab, sizeof lab, "%s: the closed loop", what);
    compare_ss(ss, w1, lab);
    if (standard) {
        /* the standard loop at s = jω */
        fa_an_standard *st = malloc(sizeof *st);
        ck_assert(st != NULL);
        double target = INFINITY;
        for (int i = 0; i < ctl->n_cl_poles; i++) {
            double mod = hypot(ctl->cl_pole_re[i], ctl->cl_pole_im[i]);
            if (mod > 1e-9) target = fmin(target, mod);
        }
        if (isfinite(target) && fa_an_standard_design(c, &arm, target, st, err, sizeof err) == 0) {
            fa_loop_freq fr;
            ck_assert_int_eq(fa_an_standard_freq(st, &fr), 0);
            for (int k = 0; k < NW; k++) {
                double w = 0.02 * w1 * pow(1e4, (double)k / (NW - 1));
                double complex r0, e0, r1, e1;
                fa_an_standard_eval(st, w, &r0, &e0);
                ck_assert_int_eq(fa_an_standard_eval_fr(st, &fr, w, &r1, &e1), 0);
                worst = fmax(worst, cabs(e1 - e0) / cabs(e0));
                ck_assert_msg(cabs(e1 - e0) <= TOL * cabs(e0) && cabs(r1 - r0) <= TOL * cabs(r0),
                              "%s: the standard loop at %g rad/s: LU %.17g%+.17gj, Hessenberg %.17g%+.17gj", what, w,
                              creal(e0), cimag(e0), creal(e1), cimag(e1));
            }
            fa_loop_freq_free(&fr);
        }
        free(st);
    }
    free(ctl);
    free(ss);
    return 1;
}

START_TEST(shipped_configs)
{
    static const char *const cfgs[] = {"single_mass_scheme1.ini", "single_mass_scheme2.ini", "two_mass_scheme1.ini",
                                       "two_mass_scheme2.ini", "two_mass_scheme3.ini"};
    worst = worst_lu = 0.0;
    lu_off = 0;
    for (int i = 0; i < 5; i++) {
        fa_config c;
        char path[256];
        snprintf(path, sizeof path, "data/%s", cfgs[i]);
        fa_test_load(&c, path, NULL, 0);
        ck_assert(compare_config(&c, path, 1));
    }
    printf("shipped configs: against the long double reference, Hessenberg %.3g and LU %.3g relative at most; "
           "%ld entries where the LU alone was off by more than 1e-10\n", worst, worst_lu, lu_off);
}
END_TEST

/* random chains of 1-4 masses (scheme 3 by LQR at 3 or 6 ms, exact decoupling, as
 * test_analysis's random arms), unstable loops included */
START_TEST(random_arms)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config *c = malloc(sizeof *c);
    ck_assert(r && c);
    int done = 0;
    worst = worst_lu = 0.0;
    lu_off = 0;
    for (unsigned seed = 1; seed <= 40 && done < 10; seed++) {
        gsl_rng_set(r, seed);
        int n = 1 + (int)(seed % 4);
        fa_test_chain_text txt;
        const char *sets[16];
        int ns = fa_test_random_chain(r, n, seed % 2, &txt, sets);
        sets[ns++] = "inner.decoupling=exact";
        sets[ns++] = "scheme.allow_unstable=true";
        fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns);
        char what[64];
        snprintf(what, sizeof what, "seed %u (%d masses)", seed, n);
        done += compare_config(c, what, 0);
    }
    ck_assert_msg(done >= 6, "only %d random arms compared", done);
    printf("random arms: %d compared; against the long double reference, Hessenberg %.3g and LU %.3g relative at most; "
           "%ld entries where the LU alone was off by more than 1e-10\n", done, worst, worst_lu, lu_off);
    gsl_rng_free(r);
    free(c);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("loop_freq");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, shipped_configs);
    tcase_add_test(tc, random_arms);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

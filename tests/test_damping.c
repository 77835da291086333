/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_damping.c - [beam] modal_damping (model/damping.h): each clamped-motor mode of random
 * chains of 1-6 masses gets exactly its damping ratio. */
#include <check.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model/damping.h"
#include "support_run.h"

static fa_beam random_chain(gsl_rng *r, int n)
{
    fa_beam b;
    double k[FA_MAX_MASSES + 1];
    memset(&b, 0, sizeof b);
    b.n = n;
    for (int i = 0; i < n; i++) { b.M[i][i] = 0.05 + gsl_rng_uniform(r); k[i] = 1.0 + 100.0 * gsl_rng_uniform(r); }
    k[n] = 0.0;
    for (int i = 0; i < n; i++) {
        b.A[i][i] = -(k[i] + k[i + 1]);
        if (i > 0) b.A[i][i - 1] = k[i];
        if (i + 1 < n) b.A[i][i + 1] = k[i + 1];
    }
    b.B[0] = k[0];
    return b;
}

START_TEST(modal_ratios_exact)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 17);
    for (int t = 0; t < 30; t++) {
        int n = 1 + t % 6;
        fa_beam b = random_chain(r, n);
        double z[FA_MAX_MASSES], G[FA_MAX_MASSES][FA_MAX_MASSES];
        int nz = 1 + (int)gsl_rng_uniform_int(r, (unsigned long)n);
        for (int k = 0; k < nz; k++) z[k] = 0.3 * gsl_rng_uniform(r);
        char err[256];
        ck_assert_msg(fa_beam_damping_matrix(&b, z, nz, G, err, sizeof err) == 0, "%s", err);
        /* x' = [[0 I], [W, W G]] x with W = M^-1 A (motor held) */
        int m = 2 * n;
        gsl_matrix *S = gsl_matrix_calloc((size_t)m, (size_t)m);
        double W[FA_MAX_MASSES][FA_MAX_MASSES];
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) W[i][j] = b.A[i][j] / b.M[i][i];   /* diagonal M */
        for (int i = 0; i < n; i++) {
            gsl_matrix_set(S, (size_t)i, (size_t)(n + i), 1.0);
            for (int j = 0; j < n; j++) {
                double wg = 0.0;
                for (int l = 0; l < n; l++) wg += W[i][l] * G[l][j];
                gsl_matrix_set(S, (size_t)(n + i), (size_t)j, W[i][j]);
                gsl_matrix_set(S, (size_t)(n + i), (size_t)(n + j), wg);
            }
        }
        gsl_vector_complex *ev = gsl_vector_complex_alloc((size_t)m);
        gsl_eigen_nonsymm_workspace *ws = gsl_eigen_nonsymm_alloc((size_t)m);
        ck_assert_int_eq(gsl_eigen_nonsymm(S, ev, ws), 0);
        /* undamped frequencies, ascending, and the damping ratio of each pair */
        double w0[FA_MAX_MASSES], zz[FA_MAX_MASSES];
        int np = 0;
        for (int k = 0; k < m; k++) {
            gsl_complex l = gsl_vector_complex_get(ev, (size_t)k);
            if (GSL_IMAG(l) <= 0) continue;
            double a = hypot(GSL_REAL(l), GSL_IMAG(l));
            ck_assert(np < n);
            w0[np] = a;
            zz[np] = -GSL_REAL(l) / a;
            np++;
        }
        ck_assert_int_eq(np, n);
        for (int i = 1; i < n; i++)
            for (int j = i; j > 0 && w0[j - 1] > w0[j]; j--) {
                double t1 = w0[j]; w0[j] = w0[j - 1]; w0[j - 1] = t1;
                t1 = zz[j]; zz[j] = zz[j - 1]; zz[j - 1] = t1;
            }
        for (int k = 0; k < n; k++)
            ck_assert_msg(fabs(zz[k] - (k < nz ? z[k] : 0.0)) < 1e-8, "n %d mode %d: zeta %.10g, want %.10g", n, k, zz[k],
                          k < nz ? z[k] : 0.0);
        gsl_vector_complex_free(ev);
        gsl_eigen_nonsymm_free(ws);
        gsl_matrix_free(S);
    }
    gsl_rng_free(r);
}
END_TEST

/* the simulated two-mass motor step with damping settles sooner; bad ratios are refused */
START_TEST(sim_and_config)
{
    fa_config *cfg = malloc(sizeof *cfg);
    fa_metrics m0, m1;
    const char *s0[] = {"sim.duration=2"}, *s1[] = {"sim.duration=2", "beam.modal_damping=0.05 0.05"};
    fa_test_load(cfg, FA_TEST_DATA("two_mass_motor_step.ini"), s0, 1);
    ck_assert_int_eq(fa_test_simulate(cfg, &m0, NULL), 0);
    fa_test_load(cfg, FA_TEST_DATA("two_mass_motor_step.ini"), s1, 2);
    ck_assert_int_eq(cfg->beam_modal_damping.n, 2);
    ck_assert_int_eq(fa_test_simulate(cfg, &m1, NULL), 0);
    /* damped, the motor settles where the static decoupling puts it; the ripple dies sooner */
    ck_assert_msg(fabs(m1.final_motor - 0.2) < 1e-3, "%g", m1.final_motor);
    ck_assert(m1.motor_settling_5pct > 0 && m1.motor_settling_5pct < m0.motor_settling_5pct);
    char err[512];
    const char *bad[] = {"beam.modal_damping=0.1 0.1 0.1"}, *bad2[] = {"beam.modal_damping=1.5"};
    ck_assert_int_eq(fa_config_load_designed(cfg, FA_TEST_DATA("two_mass_motor_step.ini"), bad, 1, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "--set: error: [beam] modal_damping has 3 values for 2 modes") != NULL, "%s", err);
    ck_assert_int_eq(fa_config_load_designed(cfg, FA_TEST_DATA("two_mass_motor_step.ini"), bad2, 1, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "must be in [0, 1)") != NULL, "%s", err);
    free(cfg);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("damping");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, modal_ratios_exact);
    tcase_add_test(tc, sim_and_config);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_standard.c - the standard single loop of §2.2 ([scheme] type = standard): the
 * delta-operator ZOH plant against the z form, the direct inner block, the loop model's
 * eigenvalues at the designed poles (paper arms and random 1-4 mass arms, full-order
 * controllers), the refusals, and the paper's claim measured in the simulator: Coulomb
 * friction moves the nested scheme's tip much less than the standard loop's. */
#include <check.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include "analysis/loop_model.h"
#include "config/config.h"
#include "design/schemes.h"
#include "model/discretize.h"
#include "run/run.h"
#include "sim/sim.h"
#include "support_run.h"

/* the poles used for the paper arms in make reproduce (scripts/reproduce) */
#define SM_POLES "scheme.poles=-8 8|-15 15|-25 0|-30 0|-40 0"
#define TM_POLES "scheme.poles=-3.79 7.375|-8 20|-10 35|-20 0|-25 0|-30 0|-35 0|-40 0"
static const char *const SM_STD[] = {"scheme.type=standard", "scheme.controller=pole_placement", SM_POLES,
                                     "scheme.pp_num_deg=3", "scheme.pp_den_deg=3", "trajectory.sizing=feedforward"};
static const char *const TM_STD[] = {"scheme.type=standard", "scheme.controller=pole_placement", TM_POLES,
                                     "scheme.pp_num_deg=5", "scheme.pp_den_deg=5"};

/* ZOH in δ = (z - 1)/T against the z-form ZOH (an independent derivation: impulse response
 * and mapped poles), with and without the delay, on a lightly damped 4th-order plant */
START_TEST(delta_zoh_matches_z_form)
{
    const double T = 0.003, n[1] = {5.0}, d[5] = {0, 0.7, 2.1, 0.3, 1.0};
    fa_rat g = {fa_poly_from_coeffs(n, 0), fa_poly_from_coeffs(d, 4)};
    fa_ztf z;
    ck_assert_int_eq(fa_c2d_zoh(&g, T, &z), 0);
    for (int delay = 0; delay <= 1; delay++) {
        fa_rat gd;
        ck_assert_int_eq(fa_c2d_zoh_delta(&g, T, delay, &gd), 0);
        for (double w = 3.0; w < 1000.0; w *= 2.3) {
            double complex zz = cexp(I * w * T), a = fa_ztf_eval(&z, zz) / (delay ? zz : 1.0);
            double complex b = fa_rat_eval(&gd, (zz - 1.0) / T);
            ck_assert_msg(cabs(a - b) <= 1e-6 * cabs(a), "w %g: z form %g%+gj, δ form %g%+gj", w, creal(a), cimag(a),
                          creal(b), cimag(b));
        }
    }
    /* the δ mapping and its inverse */
    double complex s = -3.79 + 7.375 * I, dl = fa_delta_of_s(s, T);
    ck_assert(cabs(dl - (cexp(s * T) - 1.0) / T) < 1e-9 * cabs(dl));
    ck_assert(cabs(fa_s_of_delta(dl, T) - s) < 1e-12 * cabs(s));
    ck_assert(cabs(fa_delta_of_s(1e-9, T) - 1e-9) < 1e-20);   /* no cancellation near s = 0 */
}
END_TEST

START_TEST(direct_inner_block)
{
    fa_inner_coeffs c;
    fa_inner_state s;
    const fa_real one[3] = {1, 0, 0}, none[2] = {0, 0};
    ck_assert_int_eq(fa_inner_loop_init(&c, one, none, one, none, 0.1), FA_OK);
    ck_assert_int_eq(c.direct, 0);
    c.direct = 1;
    c.i_limit = 2.0;
    c.coulomb_pos_A = c.coulomb_neg_A = 0.5;   /* unused by a direct block */
    fa_inner_loop_reset(&c, &s, 0.3);
    ck_assert(fa_inner_loop_step(&c, &s, 1.25, 0.7, NULL) == 1.25);
    ck_assert(s.i_comp == 0.0);
    ck_assert(fa_inner_loop_step(&c, &s, -5.0, 0.7, NULL) == -2.0);
    ck_assert(fa_inner_loop_step(&c, &s, NAN, 0.7, NULL) == -2.0);   /* last good output */
    ck_assert_int_eq((int)s.bad_inputs, 1);
}
END_TEST

/* every designed pole is an eigenvalue of the loop as it runs (s = ln z / T) */
static void check_poles_in_loop(const fa_config *c, const char *what, double tol)
{
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *m = malloc(sizeof *m);
    char err[1024];
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s: %s", what, err);
    ck_assert_int_eq(ctl->outer.scheme, FA_SCHEME_STANDARD);
    ck_assert_int_eq(ctl->inner.direct, 1);
    ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s: %s", what, err);
    ck_assert_msg(m->rho < 1.0, "%s: the loop is unstable (rho %g)", what, m->rho);
    ck_assert_int_eq(fa_loop_model_check(c, m, err, sizeof err), 0);
    int placed = 0;
    double worst = 0.0;
    for (int i = 0; i < ctl->n_cl_poles; i++) {
        double complex p = ctl->cl_pole_re[i] + I * ctl->cl_pole_im[i], zp = cexp(p * m->T_outer);
        double best = INFINITY;
        for (int k = 0; k < m->nz; k++) best = fmin(best, cabs(m->eig[k] - zp));
        /* in the s-plane near z = 1: |Δz| / T is |Δs| */
        double rel = best / m->T_outer / fmax(1.0, cabs(p));
        if (cabs(zp) > 1e-3) {   /* a pole at z ~ 0 is a deadbeat state, not a rate */
            worst = fmax(worst, rel);
            ck_assert_msg(rel < tol, "%s: designed pole %g%+gj is %.3g (relative) from every loop eigenvalue", what,
                          creal(p), cimag(p), rel);
            placed++;
        }
    }
    printf("%s: %d designed poles, worst relative distance to a loop eigenvalue %.2g\n", what, placed, worst);
    ck_assert(placed >= 5);
    free(ctl);
    free(m);
}

START_TEST(poles_where_designed_paper_arms)
{
    fa_config *c = malloc(sizeof *c);
    const char *sm[8], *tm[8];
    int ns = 0, nt = 0;
    for (size_t i = 0; i < sizeof SM_STD / sizeof SM_STD[0]; i++) sm[ns++] = SM_STD[i];
    for (size_t i = 0; i < sizeof TM_STD / sizeof TM_STD[0]; i++) tm[nt++] = TM_STD[i];
    sm[ns++] = "friction.coulomb=0";
    tm[nt++] = "friction.coulomb=0";
    fa_test_load(c, FA_TEST_DATA("single_mass_scheme1.ini"), sm, ns);
    check_poles_in_loop(c, "single mass", 1e-7);
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), tm, nt);
    check_poles_in_loop(c, "two masses", 1e-6);
    /* without the computation delay too */
    tm[nt++] = "inner.delay=0";
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), tm, nt);
    check_poles_in_loop(c, "two masses, no delay", 1e-6);
    free(c);
}
END_TEST

/* random arms near the paper's: the single- and two-mass arms with the beam's stiffness and
 * masses, the motor inertia and the tip damping each scaled by 0.6-1.6 (each draw a new arm),
 * the paper-arm poles scaled by the first mode's change; every designed pole in the loop.
 * (Full-order placement of arbitrary poles on the chain arms of fa_test_random_chain needs
 * unstable controllers of gain ~1e6 there, whose loops hold no pole to 1e-4: not a test of
 * the design but of that design method.) */
START_TEST(poles_where_designed_random_arms)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config *c = malloc(sizeof *c);
    gsl_rng_set(r, 7);
    for (int k = 0; k < 10; k++) {
        int two = k % 2;
        double sA = 0.6 + gsl_rng_uniform(r), sM = 0.6 + gsl_rng_uniform(r), sJ = 0.6 + gsl_rng_uniform(r);
        double td = 0.1 * gsl_rng_uniform(r), w = sqrt(sA / sM);
        char M[128], A[160], B[128], H[128], hh[64], J[64], tdamp[64], poles[256];
        if (two) {
            snprintf(M, sizeof M, "beam.M=%.9g 0|0 %.9g", 0.12136 * sM, 0.12136 * sM);
            snprintf(A, sizeof A, "beam.A=%.9g %.9g|%.9g %.9g", -176.6032 * sA, 110.377 * sA, 27.59425 * sA, -22.0754 * sA);
            snprintf(B, sizeof B, "beam.B=%.9g %.9g", 66.2262 * sA, -5.51885 * sA);
            snprintf(H, sizeof H, "coupling.H=%.9g %.9g", -0.695875 * sA, 0.231958 * sA);
            snprintf(hh, sizeof hh, "coupling.h=%.9g", 0.463916 * sA);
            snprintf(poles, sizeof poles, "scheme.poles=%.6g %.6g|%.6g %.6g|%.6g %.6g|%.6g 0|%.6g 0|%.6g 0|%.6g 0|%.6g 0",
                     -3.79 * w, 7.375 * w, -8 * w, 20 * w, -10 * w, 35 * w, -20 * w, -25 * w, -30 * w, -35 * w, -40 * w);
        } else {
            snprintf(M, sizeof M, "beam.M=%.9g", 0.12136 * sM);
            snprintf(A, sizeof A, "beam.A=%.9g", -5.3095 * sA);
            snprintf(B, sizeof B, "beam.B=%.9g", 5.3095 * sA);
            snprintf(H, sizeof H, "coupling.H=%.9g", -0.0761519 * sA);
            snprintf(hh, sizeof hh, "coupling.h=%.9g", 0.0761519 * sA);
            snprintf(poles, sizeof poles, "scheme.poles=%.6g %.6g|%.6g %.6g|%.6g 0|%.6g 0|%.6g 0", -8 * w, 8 * w, -15 * w,
                     15 * w, -25 * w, -30 * w, -40 * w);
        }
        snprintf(J, sizeof J, "motor.J=%.9g", 2.861311e-4 * sJ);
        snprintf(tdamp, sizeof tdamp, "beam.tip_damping=%.6g", td);
        const char *sets[16] = {M, A, B, H, hh, J, tdamp, poles, "scheme.type=standard", "scheme.controller=pole_placement",
                                two ? "scheme.pp_num_deg=5" : "scheme.pp_num_deg=3",
                                two ? "scheme.pp_den_deg=5" : "scheme.pp_den_deg=3", "friction.coulomb=0",
                                "trajectory.sizing=feedforward"};
        fa_test_load(c, two ? FA_TEST_DATA("two_mass_scheme1.ini") : FA_TEST_DATA("single_mass_scheme1.ini"), sets,
                     two ? 13 : 14);
        char what[96];
        snprintf(what, sizeof what, "random arm %d (%d mass%s, stiffness x%.2f, mass x%.2f, J x%.2f)", k, 1 + two,
                 two ? "es" : "", sA, sM, sJ);
        check_poles_in_loop(c, what, 1e-6);
    }
    free(c);
    gsl_rng_free(r);
}
END_TEST

START_TEST(refusals)
{
    fa_config *c = malloc(sizeof *c);
    char err[1024];
    const char *rig[] = {"scheme.type=standard", "rig.mode=inner"};
    const char *step[] = {"scheme.type=standard"};
    const char *per[] = {"scheme.type=standard", "scheme.period=0.006"};
    const char *zero[] = {"scheme.type=0"};
    ck_assert_int_eq(fa_config_load_designed(c, FA_TEST_DATA("two_mass_scheme1.ini"), rig, 2, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "rig.mode") || strstr(err, "[rig] mode = inner"), "%s", err);
    ck_assert_int_eq(fa_config_load_designed(c, FA_TEST_DATA("two_mass_motor_step.ini"), step, 1, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "motor_step"), "%s", err);
    ck_assert_int_eq(fa_config_load_designed(c, FA_TEST_DATA("two_mass_scheme1.ini"), per, 2, err, sizeof err), 2);
    ck_assert_msg(strstr(err, "must equal"), "%s", err);
    ck_assert_int_eq(fa_config_load_designed(c, FA_TEST_DATA("two_mass_scheme1.ini"), zero, 1, err, sizeof err), 2);
    /* a file error names its line */
    const char *path = fa_test_tmpfile("[beam]\nM = 1\nA = -4\nB = 4\n[motor]\nK = 0.1\nJ = 1e-3\ncurrent_limit = 5\n"
                                       "[scheme]\ntype = standard\n[rig]\nmode = inner\n", ".ini");
    ck_assert_int_eq(fa_config_load_designed(c, path, NULL, 0, err, sizeof err), 2);
    char want[128];
    snprintf(want, sizeof want, "%s:12: error:", path);
    ck_assert_msg(strstr(err, want), "%s", err);
    /* too many masses for a full-order controller: a clear refusal, not a crash */
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), TM_STD, 5);
    const char *big[] = {"scheme.type=standard", "scheme.controller=pole_placement", "scheme.pp_num_deg=2",
                         "scheme.pp_den_deg=2", "scheme.poles=-3 0|-4 1|-5 2"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), big, 5);
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_config_arm(c, &arm);
    int rc = fa_controllers_build(c, &arm, ctl, err, sizeof err);
    ck_assert_int_ne(rc, 0);   /* these poles leave free ones unstable on the two-mass arm */
    ck_assert_msg(strstr(err, "error:") && strstr(err, "pole placement refused"), "%s", err);
    free(ctl);
    free(c);
}
END_TEST

/* the tip trace of a run */
static double *tip_trace(const fa_config *c, long *n)
{
    const char *path = fa_test_tmpfile("", ".csv");
    fa_metrics m;
    ck_assert_int_eq(fa_test_simulate(c, &m, path), 0);
    FILE *f = fopen(path, "r");
    ck_assert_ptr_nonnull(f);
    char line[8192];
    ck_assert_ptr_nonnull(fgets(line, sizeof line, f));
    int col = -1, k = 0;
    for (char *t = strtok(line, ",\n"); t; t = strtok(NULL, ",\n"), k++)
        if (!strcmp(t, "tip_rad")) col = k;
    ck_assert_int_ge(col, 0);
    double *y = malloc(sizeof(double) * (size_t)(m.n_rows + 1));
    long i = 0;
    while (fgets(line, sizeof line, f) && i <= m.n_rows) {
        char *t = line;
        for (int j = 0; j < col; j++) t = strchr(t, ',') + 1;
        y[i++] = strtod(t, NULL);
    }
    fclose(f);
    remove(path);
    *n = i;
    return y;
}

/* max |tip(friction) - tip(no friction)| over the run [rad] */
static double friction_effect(const char *cfg, const char *const *sets, int ns, const char *friction)
{
    fa_config *c = malloc(sizeof *c);
    const char *s[16];
    long n0, n1;
    for (int i = 0; i < ns; i++) s[i] = sets[i];
    s[ns] = "friction.coulomb=0";
    fa_test_load(c, cfg, s, ns + 1);
    double *y0 = tip_trace(c, &n0);
    s[ns] = friction;
    fa_test_load(c, cfg, s, ns + 1);
    double *y1 = tip_trace(c, &n1);
    ck_assert_int_eq(n0, n1);
    double d = 0.0;
    for (long i = 0; i < n0; i++) d = fmax(d, fabs(y1[i] - y0[i]));
    free(y0);
    free(y1);
    free(c);
    return d;
}

/* §2.2: the inner loop makes the friction (nearly) vanish for the outer loop.  The Coulomb
 * compensation stays at its design value (0.132 A = the paper's friction), so the nested
 * runs see it over- and under-compensated at 0x and 2x. */
START_TEST(friction_moves_nested_much_less)
{
    const char *nested_sm[] = {"trajectory.sizing=feedforward"};
    const char *nocomp_sm[] = {"trajectory.sizing=feedforward", "inner.coulomb_comp=0"};
    const char *nested_tm[] = {"inner.coulomb_comp=0.132"};
    for (int arm = 0; arm < 2; arm++) {
        const char *cfg = arm ? FA_TEST_DATA("two_mass_scheme1.ini") : FA_TEST_DATA("single_mass_scheme1.ini");
        for (int f = 1; f <= 2; f++) {
            const char *fr = f == 1 ? "friction.coulomb=0.014914" : "friction.coulomb=0.029828";
            double dn = arm ? friction_effect(cfg, nested_tm, 1, fr) : friction_effect(cfg, nested_sm, 1, fr);
            double ds = arm ? friction_effect(cfg, TM_STD, 5, fr) : friction_effect(cfg, SM_STD, 6, fr);
            printf("%s, friction %dx: max |tip change| nested %.3f mrad, standard %.3f mrad (ratio %.3f)\n",
                   arm ? "two masses" : "single mass", f, 1e3 * dn, 1e3 * ds, dn / ds);
            ck_assert_msg(dn < 0.25 * ds, "friction %dx: nested %g rad, standard %g rad", f, dn, ds);
            ck_assert(ds > 1e-3);   /* the standard loop does feel it: a real effect, not noise */
            if (!arm) {
                double dc = friction_effect(cfg, nocomp_sm, 2, fr);
                printf("  single mass without Coulomb compensation: %.3f mrad\n", 1e3 * dc);
                ck_assert_msg(dc < 0.5 * ds, "the inner loop alone (no compensation): %g rad against %g", dc, ds);
            }
        }
    }
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("standard");
    TCase *t = tcase_create("core");
    tcase_set_timeout(t, 600);
    tcase_add_test(t, delta_zoh_matches_z_form);
    tcase_add_test(t, direct_inner_block);
    tcase_add_test(t, poles_where_designed_paper_arms);
    tcase_add_test(t, poles_where_designed_random_arms);
    tcase_add_test(t, refusals);
    tcase_add_test(t, friction_moves_nested_much_less);
    suite_add_tcase(s, t);
    return s;
}

int main(void)
{
    SRunner *r = srunner_create(suite());
    srunner_run_all(r, CK_NORMAL);
    int failed = srunner_ntests_failed(r);
    srunner_free(r);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}

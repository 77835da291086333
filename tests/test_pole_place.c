/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_pole_place.c - outer-loop controllers by pole placement (§6.1.4, §6.2.3, §7.4). */
#include <check.h>
#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "design/pole_place.h"

static const double T_INNER = 0.003;
static const double ALPHA_Z = 35.683342;

static fa_rat rat(const double *num, int nd, const double *den, int dd)
{
    fa_rat g;
    g.num = fa_poly_from_coeffs(num, nd);
    g.den = fa_poly_from_coeffs(den, dd);
    return g;
}

/* g1 = 43.75/(s^2 + damping s + 43.75) */
static fa_rat single_mass(double damping)
{
    const double n[1] = {43.75}, d[3] = {43.75, damping, 1.0};
    return rat(n, 0, d, 2);
}

/* tip transfer function of the two-mass beam, by hand from (M s^2 - 𝒜) Θ = ℬ θm:
 * det = (m s^2 - a11)(m s^2 - a22) - a12 a21, tip numerator a21 b1 + (m s^2 - a11) b2 */
static fa_rat two_mass(void)
{
    const double m = 0.12136, a11 = -176.6032, a12 = 110.377, a21 = 27.59425, a22 = -22.0754;
    const double b1 = 66.2262, b2 = -5.51885;
    const double n[3] = {(a21 * b1 - a11 * b2) / (m * m), 0.0, b2 * m / (m * m)};
    const double d[5] = {(a11 * a22 - a12 * a21) / (m * m), 0.0, -(a11 + a22) * m / (m * m), 0.0, 1.0};
    return rat(n, 2, d, 4);
}

static void assert_has_poles(const fa_pp_result *r, const double complex *want, int nw, double tol)
{
    for (int i = 0; i < nw; i++) {
        double best = INFINITY;
        for (int j = 0; j < r->n_poles; j++) best = fmin(best, cabs(r->poles[j] - want[i]));
        ck_assert_msg(best < tol, "pole %g%+gj missing (closest %g away)", creal(want[i]), cimag(want[i]), best);
    }
}

static void assert_rel(double got, double want, double rel)
{
    ck_assert_msg(fabs(got - want) <= rel * fabs(want), "got %.9g, want %.9g (rel %g)", got, want, rel);
}

START_TEST(two_mass_plant_matches_paper)
{
    fa_rat g = two_mass();
    /* d(s) = s^4 + 1637.101 s^2 + 57903.40, tip zeros ±αz, g(0) = 1 */
    assert_rel(g.den.c[2], 1637.101, 1e-6);
    assert_rel(g.den.c[0], 57903.40, 1e-6);
    assert_rel(g.num.c[0], g.den.c[0], 1e-6);
    assert_rel(sqrt(-g.num.c[0] / g.num.c[2]), ALPHA_Z, 1e-6);
}
END_TEST

START_TEST(single_mass_scheme1_and_scheme2_7_4_1)
{
    /* §7.4.1: R1 = 0.86 s + 2.748 on g1 and R2 = 37.61 s + 163.98 on 1/s^2, both from -5.031, -32.59 */
    const double complex p[2] = {-5.031, -32.59};
    fa_rat g = single_mass(0.0);
    fa_pp_form pd = fa_pp_form_pd();
    fa_pp_result r1, r2;
    char err[200] = "";
    ck_assert_msg(fa_pp_design(&g, &pd, p, 2, &r1, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(r1.R.num.deg, 1);
    ck_assert_int_eq(r1.R.den.deg, 0);
    assert_rel(r1.R.num.c[1] / r1.R.den.c[0], 0.86, 1e-3);
    assert_rel(r1.R.num.c[0] / r1.R.den.c[0], 2.748, 1e-3);
    ck_assert_int_eq(r1.n_poles, 2);
    assert_has_poles(&r1, p, 2, 1e-9);

    fa_scheme2_plant s2;
    ck_assert_msg(fa_scheme2_reduce(&g, &s2, err, sizeof err) == 0, "%s", err);
    /* 1/s^2, compensator 1/ω1^2, nothing cancelled */
    ck_assert_int_eq(s2.reduced.den.deg, 2);
    ck_assert_double_eq_tol(s2.reduced.den.c[0], 0.0, 1e-12);
    ck_assert_double_eq_tol(s2.reduced.den.c[1], 0.0, 1e-12);
    ck_assert_int_eq(s2.reduced.num.deg, 0);
    ck_assert_int_eq(s2.n_fixed, 0);
    assert_rel(fa_poly_eval(&s2.comp.num, 0.0) / fa_poly_eval(&s2.comp.den, 0.0), 1.0 / 43.75, 1e-12);
    ck_assert_msg(fa_pp_design(&s2.reduced, &pd, p, 2, &r2, err, sizeof err) == 0, "%s", err);
    assert_rel(r2.R.num.c[1] / r2.R.den.c[0], 37.61, 1e-3);
    assert_rel(r2.R.num.c[0] / r2.R.den.c[0], 163.98, 1e-3);
    assert_has_poles(&r2, p, 2, 1e-9);
}
END_TEST

START_TEST(single_mass_scheme2_tustin_6_1_4)
{
    /* §6.1.4: R(z) = 3281.25 (1 - 0.987 z^-1)/(1 - 0.74 z^-1), Tustin of a PD at T = 3 ms on
     * g1' = 1/(s^2 + 0.06 s).  Its pole 0.74 is a derivative filter 1 + tau s with
     * tau = (T/2)(1 + 0.74)/(1 - 0.74) = 0.01004 s; design with tau = 0.01 s fixed. */
    fa_rat g = single_mass(0.06);
    fa_scheme2_plant s2;
    char err[200] = "";
    ck_assert_msg(fa_scheme2_reduce(&g, &s2, err, sizeof err) == 0, "%s", err);
    /* the damped arm keeps s (s + 0.06): the 0.06 s term is not cancelled (§6.1.4) */
    assert_rel(s2.reduced.den.c[1] / s2.reduced.den.c[2], 0.06, 1e-9);
    ck_assert_double_eq_tol(s2.reduced.den.c[0], 0.0, 1e-12);
    ck_assert_int_eq(s2.n_fixed, 0);

    /* the printed zero 0.987 is that of the unfiltered PD (zero at -k0/k1 = -4.37): design the PD
     * for -5.031, -32.59, then append the filter */
    fa_pp_form pd = fa_pp_form_pd();
    const double complex p[2] = {-5.031, -32.59};
    fa_pp_result r;
    ck_assert_msg(fa_pp_design(&s2.reduced, &pd, p, 2, &r, err, sizeof err) == 0, "%s", err);
    assert_has_poles(&r, p, 2, 1e-9);
    const double filt[2] = {1.0, 0.01};
    fa_poly fp = fa_poly_from_coeffs(filt, 1);
    fa_rat Rf = r.R;
    Rf.den = fa_poly_mul(&r.R.den, &fp);
    fa_ztf z;
    ck_assert_int_eq(fa_c2d_tustin(&Rf, T_INNER, &z), 0);
    ck_assert_int_eq(z.b.deg, 1);
    ck_assert_int_eq(z.a.deg, 1);
    assert_rel(-z.b.c[1] / z.b.c[0], 0.987, 1e-4);   /* zero */
    assert_rel(-z.a.c[1], 0.74, 2e-3);               /* pole */
    assert_rel(z.b.c[0], 3281.25, 5e-3);             /* gain */
    assert_rel(fa_ztf_dc(&z), 3281.25 * 0.013 / 0.26, 2e-3);

    /* what the printed R(z) places: invert Tustin (s = (2/T)(1 - w)/(1 + w)) analytically */
    double zz = 0.987, zp = 0.74, k = 3281.25, c = 2.0 / T_INNER;
    double tau = (1.0 + zp) / ((1.0 - zp) * c);
    double k0 = k * (1.0 - zz) / (1.0 - zp);                   /* DC gain */
    /* high-frequency gain of R(s), k1/tau, is R(z = -1) = k (1 + zz)/(1 + zp) */
    double k1 = k * (1.0 + zz) / (1.0 + zp) * tau;
    const double rn[2] = {k0, k1}, rd[2] = {1.0, tau};
    fa_rat Rp = rat(rn, 1, rd, 1);
    fa_ztf zb;
    ck_assert_int_eq(fa_c2d_tustin(&Rp, T_INNER, &zb), 0);
    assert_rel(zb.b.c[0], k, 1e-12);
    assert_rel(-zb.b.c[1] / zb.b.c[0], zz, 1e-12);
    assert_rel(-zb.a.c[1], zp, 1e-12);
    fa_pp_result rp;
    ck_assert_int_eq(fa_pp_analyse(&s2.reduced, &Rp, &rp, err, sizeof err), 0);
    ck_assert_int_eq(rp.n_poles, 3);
    /* the printed controller is the §7.4.1 PD (-5.03, -32.6) behind a 100 rad/s filter: without
     * the filter it places -5.025 and -32.650; with it the dominant pole stays at -4.981 and the
     * fast one becomes a pair near -47.3 ± j32.2 (continuous-time loop) */
    const double complex dom[1] = {-4.98067};
    assert_has_poles(&rp, dom, 1, 1e-4);
    ck_assert_double_eq_tol(creal(rp.poles[1]), -47.348, 1e-2);
    ck_assert_double_eq_tol(fabs(cimag(rp.poles[1])), 32.242, 1e-2);
    Rp.den = fa_poly_const(1.0);
    ck_assert_int_eq(fa_pp_analyse(&s2.reduced, &Rp, &rp, err, sizeof err), 0);
    const double complex unf[2] = {-5.031, -32.59};
    assert_has_poles(&rp, unf, 2, 0.07);
}
END_TEST

START_TEST(two_mass_scheme1_7_4_2_given)
{
    /* the printed R1 places -3.7901 ± j7.3751, -6.6112 ± j23.3499, -35.6825 when the sign lost
     * in the extraction is a minus: R1 = -0.457438 (s^2 - 6.58135 s + 23.45615)/(s + 35.683) */
    fa_rat g = two_mass();
    const double k = -0.457438;
    const double rn[3] = {k * 23.45615, -k * 6.58135, k}, rd[2] = {35.683, 1.0};
    fa_rat R = rat(rn, 2, rd, 1);
    fa_pp_result r;
    char err[200] = "";
    ck_assert_msg(fa_pp_analyse(&g, &R, &r, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(r.n_poles, 5);
    const double complex want[5] = {-3.7901 + 7.3751 * I, -3.7901 - 7.3751 * I, -6.6112 + 23.3499 * I,
                                    -6.6112 - 23.3499 * I, -35.6825};
    assert_has_poles(&r, want, 5, 2e-3);
    /* with a plus sign the loop is unstable */
    const double rplus[3] = {k * 23.45615, k * 6.58135, k};
    fa_rat Rplus = rat(rplus, 2, rd, 1);
    ck_assert_int_eq(fa_pp_analyse(&g, &Rplus, &r, err, sizeof err), 1);
}
END_TEST

START_TEST(two_mass_scheme1_7_4_2_designed)
{
    /* design R1 = (r0 + r1 s + r2 s^2)/(1 + d1 s) from the four printed poles: the fifth pole and
     * the controller come out as printed (its pole cancels the plant's zero at -αz) */
    fa_rat g = two_mass();
    fa_pp_form f = fa_pp_form_pd();
    f.num_deg = 2;
    f.den_free_deg = 1;
    const double complex p[4] = {-3.7901 + 7.3751 * I, -3.7901 - 7.3751 * I, -6.6112 + 23.3499 * I,
                                 -6.6112 - 23.3499 * I};
    fa_pp_result r;
    char err[200] = "";
    ck_assert_msg(fa_pp_design(&g, &f, p, 4, &r, err, sizeof err) == 0, "%s", err);
    assert_has_poles(&r, p, 4, 1e-6);
    const double complex fifth[1] = {-35.6825};
    assert_has_poles(&r, fifth, 1, 2e-3);
    double d1 = r.R.den.c[1];
    assert_rel(1.0 / d1, 35.683, 1e-4);                      /* controller pole at -αz */
    double gain = r.R.num.c[2] / d1;
    assert_rel(gain, -0.457438, 1e-4);
    assert_rel(r.R.num.c[1] / r.R.num.c[2], -6.58135, 1e-4);
    assert_rel(r.R.num.c[0] / r.R.num.c[2], 23.45615, 1e-4);
}
END_TEST

START_TEST(two_mass_scheme2)
{
    fa_rat g = two_mass();
    fa_scheme2_plant s2;
    char err[200] = "";
    ck_assert_msg(fa_scheme2_reduce(&g, &s2, err, sizeof err) == 0, "%s", err);
    /* g'' = (1 - s/αz)/s^2; fixed poles ±j sqrt(ω1^2 + ω2^2 + K̄) = ±j41.02 */
    ck_assert_int_eq(s2.reduced.num.deg, 1);
    assert_rel(s2.reduced.num.c[0], 1.0, 1e-12);
    assert_rel(-1.0 / s2.reduced.num.c[1], ALPHA_Z, 1e-6);
    ck_assert_int_eq(s2.reduced.den.deg, 2);
    ck_assert_double_eq_tol(s2.reduced.den.c[0], 0.0, 1e-9);
    ck_assert_double_eq_tol(s2.reduced.den.c[1], 0.0, 1e-9);
    ck_assert_int_eq(s2.n_fixed, 2);
    double wf = sqrt(1637.101 + 45.4750);
    ck_assert_double_eq_tol(creal(s2.fixed[0]), 0.0, 1e-6);
    ck_assert_double_eq_tol(fabs(cimag(s2.fixed[0])), wf, 1e-3);
    ck_assert_double_eq_tol(wf, 41.02, 5e-3);
    /* C g' = g'': C = (s^2 + wf^2)/(K̄ αz (s + αz)) = (s^2 + wf^2)/(ω1^2 ω2^2 (1 + s/αz)) */
    for (double w = 0.5; w < 200.0; w *= 3.0) {
        double complex s = I * w;
        double complex gp = fa_poly_eval_c(&g.num, s) / (fa_poly_eval_c(&g.den, s) - fa_poly_eval_c(&g.num, s));
        double complex c = fa_poly_eval_c(&s2.comp.num, s) / fa_poly_eval_c(&s2.comp.den, s);
        double complex gpp = fa_poly_eval_c(&s2.reduced.num, s) / fa_poly_eval_c(&s2.reduced.den, s);
        ck_assert_msg(cabs(c * gp - gpp) < 1e-9 * cabs(gpp), "C g' != g'' at w = %g", w);
    }
    /* PD from -3.79 ± j7.375: R2 = 7.5226 (s + 7.21292) within the rounding of the printed poles */
    const double complex p[2] = {-3.79 + 7.375 * I, -3.79 - 7.375 * I};
    fa_pp_form pd = fa_pp_form_pd();
    fa_pp_result r;
    ck_assert_msg(fa_pp_design(&s2.reduced, &pd, p, 2, &r, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(r.n_poles, 2);
    assert_has_poles(&r, p, 2, 1e-9);
    assert_rel(r.R.num.c[1], 7.5226, 5e-3);
    assert_rel(r.R.num.c[0] / r.R.num.c[1], 7.21292, 5e-3);
    /* the printed R2 on this normalisation places -3.79 ± j7.375 to 0.02 ... */
    const double rn[2] = {7.5226 * 7.21292, 7.5226}, rd[1] = {1.0};
    fa_rat R2 = rat(rn, 1, rd, 0);
    fa_pp_result rp;
    ck_assert_int_eq(fa_pp_analyse(&s2.reduced, &R2, &rp, err, sizeof err), 0);
    assert_has_poles(&rp, p, 2, 2e-2);
    /* ... and is unstable on g'' = (αz - s)/s^2 as printed in eq. 69 */
    fa_rat gun = s2.reduced;
    gun.num = fa_poly_scale(&gun.num, ALPHA_Z);
    ck_assert_int_eq(fa_pp_analyse(&gun, &R2, &rp, err, sizeof err), 1);
    ck_assert(strstr(err, "unstable") != NULL);
}
END_TEST

START_TEST(pid_places_all_poles)
{
    /* PID with filter on g1: 4 designed parameters, 4 closed-loop poles, all placed */
    fa_rat g = single_mass(0.06);
    fa_pp_form f = fa_pp_form_pid_filtered();
    const double complex p[4] = {-5.0 + 3.0 * I, -5.0 - 3.0 * I, -20.0, -80.0};
    fa_pp_result r;
    char err[200] = "";
    ck_assert_msg(fa_pp_design(&g, &f, p, 4, &r, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(r.n_poles, 4);
    assert_has_poles(&r, p, 4, 1e-8);
    ck_assert_double_eq(r.R.den.c[0], 0.0);   /* integral action */
    /* PID without filter: 3 poles */
    fa_pp_form f2 = fa_pp_form_pid();
    ck_assert_msg(fa_pp_design(&g, &f2, p + 1, 3, &r, err, sizeof err) != 0, "unpaired pole accepted");
    const double complex p3[3] = {-5.0 + 3.0 * I, -5.0 - 3.0 * I, -20.0};
    ck_assert_msg(fa_pp_design(&g, &f2, p3, 3, &r, err, sizeof err) == 0, "%s", err);
    assert_has_poles(&r, p3, 3, 1e-8);
    ck_assert_int_eq(r.n_poles, 3);
}
END_TEST

START_TEST(refusals)
{
    fa_rat g = single_mass(0.0);
    fa_pp_form pd = fa_pp_form_pd();
    fa_pp_result r;
    char err[200];
    /* unstable requested pole */
    const double complex bad[2] = {1.0, -3.0};
    err[0] = 0;
    ck_assert_int_ne(fa_pp_design(&g, &pd, bad, 2, &r, err, sizeof err), 0);
    ck_assert(strstr(err, "unstable") != NULL);
    /* wrong number of poles */
    const double complex three[3] = {-1.0, -2.0, -3.0};
    ck_assert_int_ne(fa_pp_design(&g, &pd, three, 3, &r, err, sizeof err), 0);
    ck_assert(strstr(err, "takes 2 poles") != NULL);
    /* singular: plant (s+1)/(s^2 (s+1)) cannot move its cancelled mode, and -1 is requested */
    const double n[2] = {1.0, 1.0}, d[4] = {0.0, 0.0, 1.0, 1.0};
    fa_rat gc = rat(n, 1, d, 3);
    const double complex pc[2] = {-1.0, -2.0};
    err[0] = 0;
    ck_assert_int_ne(fa_pp_design(&gc, &pd, pc, 2, &r, err, sizeof err), 0);
    ck_assert(strstr(err, "singular") != NULL);
    /* scheme 2 needs g(0) = 1 */
    const double n2[1] = {40.0}, d2[3] = {43.75, 0.0, 1.0};
    fa_rat g2 = rat(n2, 0, d2, 2);
    fa_scheme2_plant s2;
    ck_assert_int_ne(fa_scheme2_reduce(&g2, &s2, err, sizeof err), 0);
    ck_assert(strstr(err, "g(0) = 1") != NULL);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("pole_place");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, two_mass_plant_matches_paper);
    tcase_add_test(tc, single_mass_scheme1_and_scheme2_7_4_1);
    tcase_add_test(tc, single_mass_scheme2_tustin_6_1_4);
    tcase_add_test(tc, two_mass_scheme1_7_4_2_given);
    tcase_add_test(tc, two_mass_scheme1_7_4_2_designed);
    tcase_add_test(tc, two_mass_scheme2);
    tcase_add_test(tc, pid_places_all_poles);
    tcase_add_test(tc, refusals);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_design.c - the design engine against the paper's figures (docs/paper-numbers.md) and
 * independent properties on random stable arms. */
#include <check.h>
#include <gsl/gsl_complex.h>
#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "design/design.h"

static fa_design D;   /* large: keep off the stack */
static fa_design D2;

#define REL(x, ref, tol) ck_assert_msg(fabs((x) - (ref)) <= (tol) * fabs(ref), "%s = %.10g, expected %.10g", #x, (double)(x), (double)(ref))

static fa_arm single_mass_arm(void)
{
    fa_arm a;
    memset(&a, 0, sizeof a);
    a.beam.n = 1;
    a.beam.M[0][0] = 0.12136;
    a.beam.A[0][0] = -5.3095;
    a.beam.B[0] = 5.3095;
    a.beam.tip_damping = 0.06;
    a.motor.K = 0.112985;
    a.motor.J = 0.112985 / 394.8715;
    a.motor.V = 2.209641 * a.motor.J;
    return a;
}

static fa_arm two_mass_arm(void)
{
    fa_arm a = single_mass_arm();
    const double A[2][2] = {{-176.6032, 110.377}, {27.59425, -22.0754}};
    a.beam.n = 2;
    a.beam.M[0][0] = a.beam.M[1][1] = 0.12136;
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) a.beam.A[i][j] = A[i][j];
    a.beam.B[0] = 66.2262;
    a.beam.B[1] = -5.51885;
    a.beam.tip_damping = 0.0;
    return a;
}

static fa_design_opts paper_opts(void)
{
    fa_design_opts o;
    fa_design_opts_default(&o);
    o.T = 0.003;
    o.inner_model = 1;
    o.inner_a[0] = 17.442; o.inner_a[1] = -2.442; o.n_inner_a = 2;
    o.inner_b[0] = 6.667; o.inner_b[1] = -5.667; o.n_inner_b = 2;
    o.inner_delay = 1;
    o.deflection_limit = 0.2;
    return o;
}

static void design_ok(const fa_arm *a, const fa_design_opts *o, fa_design *d)
{
    char err[256] = "";
    ck_assert_msg(fa_design_arm(a, o, d, err, sizeof err) == 0, "%s", err);
}

START_TEST(single_mass_golden)
{
    fa_arm a = single_mass_arm();
    fa_design_opts o = paper_opts();
    design_ok(&a, &o, &D);
    /* g1 = 43.75/(s^2 + 0.06 s + 43.75) (eq. 62) */
    ck_assert_int_eq(D.den.deg, 2);
    REL(D.den.c[0], 43.75, 1e-12);
    REL(D.den.c[1], 0.06, 1e-9);
    ck_assert_int_eq(D.num[0].deg, 0);
    REL(D.num[0].c[0], 43.75, 1e-12);
    REL(D.dc_gain[0], 1.0, 1e-12);
    ck_assert_int_eq(D.n_modes, 1);
    REL(D.omega[0], sqrt(43.75), 1e-12);
    ck_assert_int_eq(D.n_zeros, 0);
    /* eq. 63 through the design */
    REL(D.gz.b.c[0], 6.562076e-5, 1e-6);
    REL(D.gz.a.c[1], -1.9994263, 1e-7);
    /* minimum phase: g^1 = 1 + (0.06/43.75) s + s^2/43.75, no proper part, f^ = 1 */
    ck_assert_int_eq(D.ghat_split.poly.deg, 2);
    REL(D.ff.c[0], 1.0, 1e-12);
    REL(D.ff.c[1], 0.06 / 43.75, 1e-9);
    REL(D.ff.c[2], 1.0 / 43.75, 1e-12);
    ck_assert(D.ff.c[3] == 0.0 && D.ff.c[4] == 0.0);
    ck_assert_int_eq(D.ff.n_state, 0);
    REL(D.tipref.c[0], 1.0, 1e-15);
    ck_assert_int_eq(D.tipref.n_state, 0);
    /* eq. 65: 200 mrad -> 8750 mrad/s^2 */
    REL(D.acc_max, 8.75, 1e-9);
    /* the sizing rule ignores the (small) velocity term: the simulated peak of a 400 mrad
     * move is within 2 % above the limit */
    double pk = fa_design_parabola_peak_deflection(&D, 0.4, D.acc_max);
    ck_assert_msg(pk >= 0.2 && pk < 0.204, "peak %g", pk);
    /* §6.1.1-6.1.2.2: D = 2, zero at -0.997744, factor (1 + 0.997744 z^-1)/1.997744 */
    ck_assert_int_eq(D.Mz_delay, 2);
    ck_assert_int_eq(D.n_rho, 1);
    ck_assert_double_eq_tol(creal(D.rho[0]), -0.997744, 1e-4);
    ck_assert_double_eq_tol(D.rho_factor.b.c[0], 1.0 / 1.997744, 2e-5);
    ck_assert_double_eq_tol(D.rho_factor.b.c[1], 0.997744 / 1.997744, 2e-5);
    ck_assert_double_eq_tol(fa_poly_eval(&D.rho_factor.b, 1.0), 1.0, 1e-12);
}
END_TEST

START_TEST(two_mass_golden)
{
    fa_arm a = two_mass_arm();
    fa_design_opts o = paper_opts();
    design_ok(&a, &o, &D);
    REL(D.omega[0], 6.014029, 1e-6);
    REL(D.omega[1], 40.011656, 1e-6);
    ck_assert_int_eq(D.n_nmp, 1);
    ck_assert_int_eq(D.n_mp, 1);
    ck_assert_int_eq(D.n_imag, 0);
    REL(creal(D.zeros_nmp[0]), 35.683342, 1e-6);
    REL(creal(D.zeros_mp[0]), -35.683342, 1e-6);
    /* d(s) = s^4 + 1637.101 s^2 + 57903.40 */
    REL(D.den.c[4], 1.0, 1e-15);
    REL(D.den.c[2], 1637.101, 1e-6);
    REL(D.den.c[0], 57903.40, 1e-6);
    ck_assert(D.den.c[1] == 0.0 && D.den.c[3] == 0.0);
    REL(D.Kbar, 45.4750, 1e-4);
    REL(D.Kbar, D.omega[0] * D.omega[0] * D.omega[1] * D.omega[1] / (35.683342 * 35.683342), 1e-6);
    for (int i = 0; i < 2; i++) REL(D.dc_gain[i], 1.0, 1e-9);
    /* eq. 66: P = 1 + 0.0560486 s + 0.00157072 s^2 */
    REL(D.P[0], 1.0, 1e-12);
    REL(D.P[1], 0.0560486, 1e-5);
    REL(D.P[2], 0.00157072, 1e-5);
    /* f^ = P (αz - s)/(αz + s) */
    ck_assert_int_eq(D.fhat.den.deg, 1);
    REL(D.fhat.den.c[0] / D.fhat.den.c[1], 35.683342, 1e-6);
    /* eq. 68: (s^4 + 1637.1 s^2 + 57903.3)(P)/(45.475 (s + 35.6833)^2) */
    fa_poly Pp = fa_poly_from_coeffs(D.P, 2);
    fa_poly dP = fa_poly_mul(&D.den, &Pp);
    for (int k = 0; k <= 6; k++) REL(D.ghat.num.c[k], dP.c[k], 1e-12);
    REL(D.ghat.den.c[2], 45.475, 1e-4);
    REL(D.ghat.den.c[1] / D.ghat.den.c[2], 2 * 35.6833, 1e-4);
    REL(D.ghat.den.c[0] / D.ghat.den.c[2], 35.6833 * 35.6833, 1e-4);
    /* non-minimum phase: the 4th derivative is needed (Lemma 1) */
    ck_assert_int_eq(D.ghat_split.poly.deg, 4);
    REL(D.ghat_split.poly.c[4], 0.00157072 / 45.475, 1e-4);
    /* the real-time block carries the Taylor coefficients of ĝ_n (feedforward.h) */
    double tg[5];
    ck_assert_int_eq(fa_rat_taylor(&D.ghat, 4, tg), 0);
    for (int k = 0; k < 5; k++) REL(D.ff.c[k], tg[k], 1e-12);
    REL(tg[0], 1.0, 1e-12);
    /* eq. 70: Υ numerators 545.7 (s^2 + 106.108), -45.475 (s^2 - 1273.30), over the latter */
    REL(D.upsilon[0].num.c[2], 545.7, 1e-4);
    REL(D.upsilon[0].num.c[0] / D.upsilon[0].num.c[2], 106.108, 1e-4);
    REL(D.upsilon[1].num.c[2], -45.475, 1e-4);
    REL(D.upsilon[1].num.c[0] / D.upsilon[1].num.c[2], -1273.30, 1e-4);
    for (int i = 0; i < 2; i++) {
        REL(D.upsilon[i].den.c[2], -45.475, 1e-4);
        REL(D.upsilon[i].den.c[0] / D.upsilon[i].den.c[2], -1273.30, 1e-4);
    }
    /* the mass references g_i ĝ_n = Υ_i f^ with the right-half-plane zero cancelled:
     * they have no pole at +αz and agree with Υ_i f^ elsewhere */
    for (int i = 0; i < 2; i++) {
        ck_assert(D.mass_ref_ok[i]);
        double complex r[4];
        int nr = fa_poly_roots(&D.mass_ref[i].den, r);
        for (int k = 0; k < nr; k++) ck_assert(creal(r[k]) < 0.0);
        for (int k = 1; k <= 4; k++) {
            double complex s = 3.0 * k * cexp(I * 0.4 * k);
            double complex a1 = fa_rat_eval(&D.mass_ref[i], s);
            double complex a2 = fa_rat_eval(&D.upsilon[i], s) * fa_rat_eval(&D.fhat, s);
            ck_assert(cabs(a1 - a2) <= 1e-10 * cabs(a2));
        }
    }
    /* eq. 67: det(M) d = (2.6791 s^2 + 852.81575) + m2 (0.12136 s^4 + 176.6032 s^2), and
     * the ĝ denominator 0.6697676 (s + αz)^2 is K̄ det(M) */
    REL(D.tip_mass, 0.12136, 1e-15);
    REL(D.d_mass.c[4], 0.12136, 1e-9);
    REL(D.d_mass.c[2], 176.6032, 1e-9);
    REL(D.d_fixed.c[2], 2.6791, 1e-4);
    REL(D.d_fixed.c[0], 852.81575, 1e-5);
    REL(D.Kbar * D.detM, 0.6697676, 1e-5);
}
END_TEST

/* Payload change: one coefficient (the tip mass on d_mass) retunes ĝ; zeros, f^ and the
 * Υ denominators are unchanged (zero invariance). */
START_TEST(payload_retune)
{
    fa_arm a = two_mass_arm();
    fa_design_opts o = paper_opts();
    design_ok(&a, &o, &D);
    char err[256];
    ck_assert_int_eq(fa_design_retune_payload(&D, 2.5, &D2, err, sizeof err), 0);
    fa_poly pd = fa_design_payload_den(&D, 2.5);
    for (int k = 0; k <= 4; k++) ck_assert_double_eq_tol(D2.den.c[k], pd.c[k], 1e-9 * fabs(D.den.c[0]));
    REL(creal(D2.zeros_nmp[0]), creal(D.zeros_nmp[0]), 1e-9);
    for (int k = 0; k <= D.fhat.num.deg; k++) ck_assert_double_eq_tol(D2.fhat.num.c[k], D.fhat.num.c[k], 1e-9);
    /* the tip numerator is independent of the tip mass up to det(M) scaling */
    REL(D2.num[1].c[2] * D2.detM, D.num[1].c[2] * D.detM, 1e-9);
    ck_assert(D2.omega[0] < D.omega[0]);   /* heavier tip: slower first mode */
    ck_assert_int_ne(fa_design_retune_payload(&D, -1.0, &D2, err, sizeof err), 0);
}
END_TEST

/* ---- random stable arms ----------------------------------------------------- */

/* Springs between every pair of nodes (motor = node 0) with random stiffness: the
 * stiffness matrix is symmetric positive definite on the masses and its rows sum to
 * zero, so the rows of A sum to -B and every g_i(0) = 1.  chain = 1 keeps only the
 * neighbour springs (the tip numerator is then constant: minimum phase). */
static fa_arm random_arm(gsl_rng *r, int n, int chain)
{
    fa_arm a;
    double K[FA_MAX_MASSES + 1][FA_MAX_MASSES + 1] = {{0}};
    memset(&a, 0, sizeof a);
    a.beam.n = n;
    for (int i = 0; i <= n; i++)
        for (int j = i + 1; j <= n; j++) {
            if (chain && j != i + 1) continue;
            double k = (j == i + 1 ? 2.0 : 0.3) * (0.5 + gsl_rng_uniform(r));
            K[i][j] -= k; K[j][i] -= k; K[i][i] += k; K[j][j] += k;
        }
    for (int i = 0; i < n; i++) {
        a.beam.M[i][i] = 0.02 + 0.2 * gsl_rng_uniform(r);
        a.beam.B[i] = -K[i + 1][0];
        for (int j = 0; j < n; j++) a.beam.A[i][j] = -K[i + 1][j + 1];
    }
    a.beam.tip_damping = gsl_rng_uniform(r) < 0.5 ? 0.0 : 0.2 * gsl_rng_uniform(r);
    return a;
}

/* g_i(s) by solving (M s^2 + D s - A) Θ = B at one complex s: independent of the design's
 * eigenvalue route */
static double complex direct_g(const fa_arm *a, int i, double complex s)
{
    int n = a->beam.n;
    gsl_matrix_complex *P = gsl_matrix_complex_alloc((size_t)n, (size_t)n);
    gsl_vector_complex *b = gsl_vector_complex_alloc((size_t)n), *x = gsl_vector_complex_alloc((size_t)n);
    gsl_permutation *p = gsl_permutation_alloc((size_t)n);
    int sg;
    for (int r = 0; r < n; r++) {
        for (int c = 0; c < n; c++) {
            double complex v = a->beam.M[r][c] * s * s - a->beam.A[r][c];
            if (r == n - 1 && c == n - 1) v += a->beam.tip_damping * a->beam.M[r][c] * s;
            gsl_matrix_complex_set(P, (size_t)r, (size_t)c, gsl_complex_rect(creal(v), cimag(v)));
        }
        gsl_vector_complex_set(b, (size_t)r, gsl_complex_rect(a->beam.B[r], 0.0));
    }
    gsl_linalg_complex_LU_decomp(P, p, &sg);
    gsl_linalg_complex_LU_solve(P, p, b, x);
    gsl_complex z = gsl_vector_complex_get(x, (size_t)i);
    double complex out = GSL_REAL(z) + I * GSL_IMAG(z);
    gsl_matrix_complex_free(P); gsl_vector_complex_free(b); gsl_vector_complex_free(x); gsl_permutation_free(p);
    return out;
}

START_TEST(random_arms_properties)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_design_opts o;
    fa_design_opts_default(&o);
    o.T = 0.003;
    int n_minphase = 0, n_nonmin = 0;
    for (unsigned seed = 1; seed <= 24; seed++) {
        gsl_rng_set(r, seed);
        int n = 1 + (int)(seed % 4);
        fa_arm a = random_arm(r, n, n <= 2 && seed % 3 == 0);
        design_ok(&a, &o, &D);
        for (int i = 0; i < n; i++) {
            ck_assert_double_eq_tol(D.dc_gain[i], 1.0, 1e-9);
            for (int k = 1; k <= 3; k++) {
                double complex s = (0.7 * k + 0.3) * cexp(I * 0.5 * k) * D.omega[0];
                double complex g1 = fa_poly_eval_c(&D.num[i], s) / fa_poly_eval_c(&D.den, s);
                double complex g2 = direct_g(&a, i, s);
                ck_assert_msg(cabs(g1 - g2) <= 1e-8 * fmax(cabs(g2), 1e-3), "seed %u mass %d: %g", seed, i,
                              cabs(g1 - g2));
            }
        }
        for (int k = 0; k < D.n_poles; k++) ck_assert(creal(D.poles[k]) <= 1e-9 * cabs(D.poles[k]));
        if (!D.has_ff) { ck_assert_int_gt(D.n_imag, 0); continue; }
        /* f^(0) = 1 and f^ = 1 + O(s^3): exact tracking of a parabola in steady state */
        double c[5];
        ck_assert_int_eq(fa_rat_taylor(&D.fhat, 2, c), 0);
        ck_assert_double_eq_tol(c[0], 1.0, 1e-9);
        ck_assert_double_eq_tol(c[1], 0.0, 1e-9);
        ck_assert_double_eq_tol(c[2], 0.0, 1e-9);
        for (int k = 1; k <= 4; k++) {
            double complex s = 2.0 * k * cexp(I * 0.35 * k);
            double complex gn = fa_poly_eval_c(&D.num[n - 1], s) / fa_poly_eval_c(&D.den, s);
            double complex gg = gn * fa_rat_eval(&D.ghat, s);
            /* f^ is exactly g_n ĝ_n, and is 1 when g_n is minimum phase */
            ck_assert(cabs(gg - fa_rat_eval(&D.fhat, s)) <= 1e-8 * cabs(gg));
            if (D.n_nmp == 0) ck_assert_msg(cabs(gg - 1.0) <= 1e-9, "seed %u: %g", seed, cabs(gg - 1.0));
        }
        /* ĝ_n is stable */
        double complex rr[FA_POLY_MAX];
        int nr = fa_poly_roots(&D.ghat.den, rr);
        for (int k = 0; k < nr; k++) ck_assert(creal(rr[k]) < 0.0);
        if (D.n_nmp == 0) n_minphase++; else n_nonmin++;
    }
    /* both kinds were exercised */
    ck_assert_int_gt(n_minphase, 2);
    ck_assert_int_gt(n_nonmin, 2);
    gsl_rng_free(r);
}
END_TEST

/* ---- ISE optimality ------------------------------------------------------------ */

/* <x, y> = ∫ x(t) y(t) dt = sum over the (simple, left half-plane) poles p of x of
 * Res_p x(s) y(-s) (Parseval), for strictly proper stable x, y. */
static double inner(const fa_rat *x, const fa_rat *y)
{
    double complex r[FA_POLY_MAX];
    int n = fa_poly_roots(&x->den, r);
    ck_assert_int_eq(n, x->den.deg);
    fa_poly dd = fa_poly_deriv(&x->den);
    double complex s = 0.0;
    for (int i = 0; i < n; i++) s += fa_poly_eval_c(&x->num, r[i]) / fa_poly_eval_c(&dd, r[i]) * fa_rat_eval(y, -r[i]);
    return creal(s);
}

/* For the parabola u = 2/s^3 the tip error of the design is e = 2 (1 - f^)/s^3.  Any
 * other stable feedforward with finite ISE is ĝ + δ X with X = s^3 d(s)/q(s), q stable of
 * degree deg d + 4, which adds -δ w, w = 2 num_n/q, to the error.  Optimality (eqs. 43-44):
 * e is orthogonal to every such w, so ISE(δ) = |e|^2 + δ^2 |w|^2 rises for δ != 0. */
static void ise_optimal_for(const fa_design *d)
{
    /* 1 - f^ = (Nh - P Dh)/Nh, with Nh = fhat.den, P Dh = fhat.num */
    fa_poly E = fa_poly_sub(&d->fhat.den, &d->fhat.num);
    double m = 0.0;
    for (int k = 0; k <= E.deg; k++) m = fmax(m, fabs(E.c[k]));
    for (int k = 0; k < 3; k++) ck_assert(fabs(E.c[k]) <= 1e-10 * m);
    if (E.deg < 3) return;   /* minimum phase: e = 0 */
    fa_rat e;
    e.num = fa_poly_const(0.0);
    e.num.deg = E.deg - 3;
    for (int k = 3; k <= E.deg; k++) e.num.c[k - 3] = 2.0 * E.c[k];
    e.den = d->fhat.den;
    double ee = inner(&e, &e);
    ck_assert(ee > 0.0);
    const double cs[3] = {3.0, 20.0, 80.0};
    for (int ic = 0; ic < 3; ic++) {
        double complex q[FA_POLY_MAX];
        int nq = d->den.deg + 4;
        for (int k = 0; k < nq; k++) q[k] = -cs[ic] * (1.0 + 0.37 * k);
        fa_rat w = {fa_poly_scale(&d->num[d->n - 1], 2.0), fa_poly_from_roots(q, nq)};
        double ew = inner(&e, &w), ww = inner(&w, &w);
        double corr = ew / sqrt(ee * ww);
        ck_assert_msg(fabs(corr) < 1e-8, "c = %g: correlation %g", cs[ic], corr);
        for (int sg = -1; sg <= 1; sg += 2) {
            double dl = sg * 0.05 * sqrt(ee / ww);
            ck_assert(ee - 2 * dl * ew + dl * dl * ww > ee);
        }
        /* control: without the factor num_n (X would need the unstable 1/num_n) the
         * direction is not admissible, and e is not orthogonal to it: the test can fail */
        fa_rat w2 = {fa_poly_const(1.0), fa_poly_from_roots(q, 4)};
        double c2 = inner(&e, &w2) / sqrt(ee * inner(&w2, &w2));
        ck_assert_msg(fabs(c2) > 1e-3, "control correlation %g", c2);
    }
}

START_TEST(feedforward_is_ise_optimal)
{
    fa_arm a = two_mass_arm();
    fa_design_opts o = paper_opts();
    design_ok(&a, &o, &D);
    ise_optimal_for(&D);
    /* and on random non-minimum-phase arms */
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_design_opts_default(&o);
    int tested = 0;
    for (unsigned seed = 100; seed < 130 && tested < 5; seed++) {
        gsl_rng_set(r, seed);
        fa_arm ra = random_arm(r, 2 + (int)(seed % 3), 0);
        design_ok(&ra, &o, &D2);
        if (!D2.has_ff || D2.n_nmp == 0) continue;
        ise_optimal_for(&D2);
        tested++;
    }
    ck_assert_int_ge(tested, 3);
    gsl_rng_free(r);
}
END_TEST

/* eq. 46 for the minimum-phase arm: N(z) applied to samples of t^2 gives the samples of
 * ĝ applied to t^2, i.e. t^2 + (c/p) 2t + (m/p) 2 (one sample late, as stored). */
START_TEST(eq46_exact_on_parabola)
{
    fa_arm a = single_mass_arm();
    fa_design_opts o = paper_opts();
    design_ok(&a, &o, &D);
    ck_assert(D.has_Nz);
    enum { N = 200 };
    double u[N], y[N], T = D.T;
    for (int k = 0; k < N; k++) u[k] = (k * T) * (k * T);
    fa_ztf_filter(&D.Nz, u, y, N);
    for (int k = 3; k < N; k++) {
        double t = (k - 1) * T;
        double ex = t * t + D.ff.c[1] * 2.0 * t + D.ff.c[2] * 2.0;
        ck_assert_msg(fabs(y[k] - ex) <= 1e-7 * fabs(ex), "k %d: %g vs %g", k, y[k], ex);
    }
}
END_TEST

START_TEST(bad_input_rejected)
{
    fa_arm a = single_mass_arm();
    fa_design_opts o = paper_opts();
    char err[256] = "";
    o.T = 0.0;
    ck_assert_int_ne(fa_design_arm(&a, &o, &D, err, sizeof err), 0);
    ck_assert(strstr(err, "T") != NULL);
    o = paper_opts();
    a.beam.A[0][0] = 5.3095;   /* unstable beam */
    ck_assert_int_ne(fa_design_arm(&a, &o, &D, err, sizeof err), 0);
    ck_assert(strstr(err, "unstable") != NULL);
    a = single_mass_arm();
    a.beam.n = 0;
    ck_assert_int_ne(fa_design_arm(&a, &o, &D, err, sizeof err), 0);
}
END_TEST

/* the report names the figures; the emitted header compiles and holds the coefficients */
START_TEST(report_and_header)
{
    fa_arm a = two_mass_arm();
    fa_design_opts o = paper_opts();
    design_ok(&a, &o, &D);
    char buf[65536];
    FILE *f = fmemopen(buf, sizeof buf, "w");
    fa_design_print(&D, f);
    fclose(f);
    ck_assert(strstr(buf, "omega_2 = 40.01165") != NULL);
    ck_assert(strstr(buf, "35.68334") != NULL);
    ck_assert(strstr(buf, "Upsilon_1") != NULL);
    ck_assert(strstr(buf, "M(z)") != NULL);
    char path[] = "/tmp/flexarm_design_XXXXXX.h";
    int fd = mkstemps(path, 2);
    ck_assert_int_ge(fd, 0);
    f = fdopen(fd, "w");
    ck_assert_int_eq(fa_design_emit_header(&D, f), 0);
    fclose(f);
    char cmd[1024];
    const char *cc = getenv("CC") ? getenv("CC") : "cc";
    for (int fl = 0; fl < 2; fl++) {
        char prog[] = "/tmp/flexarm_use_XXXXXX.c";
        int pf = mkstemps(prog, 2);
        FILE *p = fdopen(pf, "w");
        fprintf(p, "#include \"%s\"\n#include <stdio.h>\nint main(void){ fa_feedforward_state s; fa_traj_sample q = {1,0,0,0,0};\n"
                   "fa_feedforward_reset(&flexarm_design_feedforward, &s, &q);\n"
                   "printf(\"%%.9f\\n\", (double)fa_feedforward_step(&flexarm_design_feedforward, &s, &q)); return 0; }\n", path);
        fclose(p);
        snprintf(cmd, sizeof cmd, "%s -std=c99 -pedantic -Wall -Wextra -Werror %s -Iinclude -o %s.bin %s -lm && %s.bin > %s.out",
                 cc, fl ? "-DFLEXARM_REAL_FLOAT" : "", prog, prog, prog, prog);
        ck_assert_msg(system(cmd) == 0, "%s", cmd);
        snprintf(cmd, sizeof cmd, "%s.out", prog);
        FILE *r = fopen(cmd, "r");
        double v = 0;
        ck_assert_int_eq(fscanf(r, "%lf", &v), 1);
        fclose(r);
        /* at rest at 1 rad the feedforward is ĝ(0) = 1 */
        ck_assert_double_eq_tol(v, 1.0, fl ? 1e-4 : 1e-9);
        remove(cmd);
        snprintf(cmd, sizeof cmd, "%s.bin", prog);
        remove(cmd);
        remove(prog);
    }
    remove(path);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("design");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, single_mass_golden);
    tcase_add_test(tc, two_mass_golden);
    tcase_add_test(tc, payload_retune);
    tcase_add_test(tc, random_arms_properties);
    tcase_add_test(tc, feedforward_is_ise_optimal);
    tcase_add_test(tc, eq46_exact_on_parabola);
    tcase_add_test(tc, bad_input_rejected);
    tcase_add_test(tc, report_and_header);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

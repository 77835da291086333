/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_feedforward.c - the real-time feedforward, tip reference and mass-reference blocks
 * (include/flexarm/feedforward.h) against an independent integration of the continuous
 * filter, on random arms and on the paper's; float against double; NaN handling.
 *
 * The reference: y = G(s) p with G = N/D (D monic) is N(s) w where D(s) w = p.  GSL's
 * rk8pd integrates w, .., w^(n-1) segment by segment (never across a breakpoint of the
 * trajectory), and y = sum N_k w^(k), the derivatives above n - 1 coming from the ODE and
 * the trajectory's analytic derivatives.  Nothing of the block's Taylor/remainder split
 * or of the matrix exponential is used. */
#include <check.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "design/design.h"
#include "flexarm/qparabola.h"

static fa_design D;

static fa_arm two_mass_arm(void)
{
    fa_arm a;
    const double A[2][2] = {{-176.6032, 110.377}, {27.59425, -22.0754}};
    memset(&a, 0, sizeof a);
    a.beam.n = 2;
    a.beam.M[0][0] = a.beam.M[1][1] = 0.12136;
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) a.beam.A[i][j] = A[i][j];
    a.beam.B[0] = 66.2262;
    a.beam.B[1] = -5.51885;
    return a;
}

static fa_arm single_mass_arm(void)
{
    fa_arm a;
    memset(&a, 0, sizeof a);
    a.beam.n = 1;
    a.beam.M[0][0] = 0.12136;
    a.beam.A[0][0] = -5.3095;
    a.beam.B[0] = 5.3095;
    a.beam.tip_damping = 0.06;
    return a;
}

static int design(const fa_arm *a, double T, int order)
{
    fa_design_opts o;
    char err[256];
    fa_design_opts_default(&o);
    o.T = T;
    o.traj_order = order;
    return fa_design_arm(a, &o, &D, err, sizeof err);
}

/* A chain of n springs from the motor (node 0) to the tip, plus a motor-tip coupling c
 * (c < 0 is what puts non-minimum-phase zeros on the tip, as the paper's two-mass ℬ_2).
 * K 1 = 0 keeps every g_i(0) = 1. */
static fa_arm chain_arm(int n, const double *m, const double *k, double c, double damping)
{
    double K[FA_MAX_MASSES + 1][FA_MAX_MASSES + 1];
    fa_arm a;
    memset(&a, 0, sizeof a);
    memset(K, 0, sizeof K);
    for (int i = 0; i < n; i++) {   /* spring i between node i and i + 1 */
        K[i][i] += k[i]; K[i + 1][i + 1] += k[i]; K[i][i + 1] -= k[i]; K[i + 1][i] -= k[i];
    }
    K[0][0] += c; K[n][n] += c; K[0][n] -= c; K[n][0] -= c;
    a.beam.n = n;
    for (int i = 0; i < n; i++) {
        a.beam.M[i][i] = m[i];
        a.beam.B[i] = -K[i + 1][0];
        for (int j = 0; j < n; j++) a.beam.A[i][j] = -K[i + 1][j + 1];
    }
    a.beam.tip_damping = damping;
    return a;
}

/* smallest non-minimum-phase tip zero over the first mode; 0 if none, -1 on failure */
static double nmp_ratio(const fa_arm *a)
{
    if (design(a, 0.003, 4) != 0 || D.n_modes < 1) return -1.0;
    double b = INFINITY;
    for (int j = 0; j < D.n_nmp; j++) b = fmin(b, cabs(D.zeros_nmp[j]));
    return D.n_nmp ? b / D.omega[0] : 0.0;
}

/* A random arm of n masses whose nearest non-minimum-phase zero sits at `ratio` times the
 * first mode (bisection on the coupling), or minimum phase for ratio = 0. */
static int random_arm(gsl_rng *r, int n, double ratio, fa_arm *out)
{
    double m[FA_MAX_MASSES], k[FA_MAX_MASSES];
    for (int i = 0; i < n; i++) {
        m[i] = 0.05 + 0.2 * gsl_rng_uniform(r);
        k[i] = 5.0 * pow(10.0, 1.5 * gsl_rng_uniform(r));
    }
    double damp = gsl_rng_uniform(r) < 0.5 ? 0.0 : 0.1 * gsl_rng_uniform(r);
    if (ratio == 0.0 || n == 1) {
        *out = chain_arm(n, m, k, n == 1 ? 0.0 : 0.05 * k[n - 1], damp);
        return nmp_ratio(out) == 0.0 || n == 1 ? 0 : -1;
    }
    /* c from -1e-6 k (zeros far away) towards -k_n/2 (zeros low); the ratio falls with c */
    double lo = -0.45 * k[n - 1], hi = -1e-7 * k[n - 1];
    fa_arm a = chain_arm(n, m, k, lo, damp);
    double rl = nmp_ratio(&a);
    a = chain_arm(n, m, k, hi, damp);
    double rh = nmp_ratio(&a);
    if (!(rl > 0.0 && rh > ratio && rl < ratio)) return -1;
    for (int it = 0; it < 60; it++) {
        double mid = -sqrt(lo * hi);
        a = chain_arm(n, m, k, mid, damp);
        double rm = nmp_ratio(&a);
        if (rm <= 0.0) return -1;
        if (rm < ratio) lo = mid; else hi = mid;
    }
    *out = chain_arm(n, m, k, -sqrt(lo * hi), damp);
    return nmp_ratio(out) > 0.0 ? 0 : -1;
}

/* ---- the independent reference --------------------------------------------------- */

typedef struct {
    const fa_qparabola_coeffs *q;
    fa_poly den;   /* monic */
} ode_ctx;

static int ode_rhs(double t, const double y[], double dy[], void *params)
{
    const ode_ctx *c = params;
    int n = c->den.deg;
    fa_traj_sample p = fa_qparabola_eval(c->q, t);
    for (int i = 0; i + 1 < n; i++) dy[i] = y[i + 1];
    double s = p.pos;
    for (int j = 0; j < n; j++) s -= c->den.c[j] * y[j];
    dy[n - 1] = s;
    return GSL_SUCCESS;
}

/* the continuous G applied to the move, at t = k T for k < nsamp: G = Q(s) + N/D (the
 * quotient of eq. 50), Q on the trajectory's analytic derivatives and N/D through the
 * integrated w (D(s) w = p, y = sum N_k w^(k), k < deg D) */
static void reference_tol(const fa_rat *g, const fa_qparabola_coeffs *q, double T, int nsamp, double *out, double rtol)
{
    ode_ctx c;
    fa_rat_split sp = fa_rat_split_proper(g);
    fa_poly num = sp.proper.num, den = sp.proper.den;
    fa_poly_trim(&num, 0.0);
    fa_poly_trim(&den, 0.0);
    double lead = den.c[den.deg];
    c.q = q;
    c.den = fa_poly_scale(&den, 1.0 / lead);
    c.den.c[c.den.deg] = 1.0;
    num = fa_poly_scale(&num, 1.0 / lead);
    int n = c.den.deg;
    double w[FA_POLY_MAX] = {0};
    if (n > 0) w[0] = q->p0 / c.den.c[0];   /* at rest on p0 */
    double tb[FLEXARM_QPARABOLA_MAX_BREAKS], jb[FLEXARM_QPARABOLA_MAX_BREAKS];
    int nb = fa_qparabola_breaks(q, tb, jb), ib = 0;
    gsl_odeiv2_system sys = {ode_rhs, NULL, (size_t)(n > 0 ? n : 1), &c};
    gsl_odeiv2_driver *drv = n > 0 ? gsl_odeiv2_driver_alloc_y_new(&sys, gsl_odeiv2_step_rk8pd, 1e-5 * T, 1e-22, rtol) : NULL;
    double t = 0.0;
    for (int k = 0; k < nsamp; k++) {
        double tk = k * T;
        while (ib < nb && tb[ib] <= tk) {   /* integrate up to the breakpoint, then restart */
            if (drv && tb[ib] > t) ck_assert_int_eq(gsl_odeiv2_driver_apply(drv, &t, tb[ib], w), GSL_SUCCESS);
            if (drv) gsl_odeiv2_driver_reset(drv);
            ib++;
        }
        if (drv && tk > t) ck_assert_int_eq(gsl_odeiv2_driver_apply(drv, &t, tk, w), GSL_SUCCESS);
        fa_traj_sample p = fa_qparabola_eval(q, tk);
        double pd[5] = {p.pos, p.vel, p.acc, p.jerk, p.snap}, y = 0.0;
        for (int j = 0; j <= sp.poly.deg && j < 5; j++) y += sp.poly.c[j] * pd[j];
        for (int j = 0; j <= num.deg && j < n; j++) y += num.c[j] * w[j];
        out[k] = y;
    }
    if (drv) gsl_odeiv2_driver_free(drv);
}

/* the reference, and the size of its own integration error (from a 10x looser run) */
static double reference(const fa_rat *g, const fa_qparabola_coeffs *q, double T, int nsamp, double *out)
{
    double *loose = malloc(sizeof(double) * (size_t)nsamp), e = 0.0;
    reference_tol(g, q, T, nsamp, out, 1e-14);
    reference_tol(g, q, T, nsamp, loose, 1e-13);
    for (int k = 0; k < nsamp; k++) e = fmax(e, fabs(out[k] - loose[k]));
    free(loose);
    return e;
}

/* the block for g, scheduled for q, stepped at T from t = 0 */
static void run_block(const fa_feedforward_coeffs *blk, const fa_rat *rem, const fa_qparabola_coeffs *q, double T,
                      int nsamp, double *out)
{
    fa_feedforward_coeffs c = *blk;
    double tb[FLEXARM_QPARABOLA_MAX_BREAKS], jb[FLEXARM_QPARABOLA_MAX_BREAKS];
    int nb = fa_qparabola_breaks(q, tb, jb);
    ck_assert_int_eq(fa_feedforward_schedule(&c, rem, T, FLEXARM_QPARABOLA_ORDER, nb, tb, jb), 0);
    fa_feedforward_state st;
    fa_traj_sample p0 = fa_qparabola_eval(q, 0.0);
    fa_feedforward_reset(&c, &st, &p0);
    for (int k = 0; k < nsamp; k++) {
        fa_traj_sample p = fa_qparabola_eval(q, k * T);
        out[k] = fa_feedforward_step(&c, &st, &p);
    }
}

/* How much the remainder's realisation amplifies rounding: sum_k |Φ^k| over the decay,
 * in the max norm (a gauge of the noise gain; balanced coordinates keep it small) */
static double noise_gain(const fa_feedforward_coeffs *c)
{
    int n = c->n_state;
    double P[FLEXARM_FF_MAX_STATE][FLEXARM_FF_MAX_STATE], Q[FLEXARM_FF_MAX_STATE][FLEXARM_FF_MAX_STATE], g = 0.0;
    if (n == 0) return 1.0;
    memset(P, 0, sizeof P);
    for (int i = 0; i < n; i++) P[i][i] = 1.0;
    for (int k = 0; k < 100000; k++) {
        double m = 0.0;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) m = fmax(m, fabs(P[i][j]));
        g += m;
        if (m < 1e-12) break;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double a = 0.0;
                for (int l = 0; l < n; l++) a += c->phi[i][l] * P[l][j];
                Q[i][j] = a;
            }
        memcpy(P, Q, sizeof P);
    }
    return g;
}

static double max_err(const double *a, const double *b, int n)
{
    double e = 0.0;
    for (int k = 0; k < n; k++) e = fmax(e, fabs(a[k] - b[k]));
    return e;
}

/* The property: on random arms of 1-4 masses with non-minimum-phase zeros from
 * 1.5x to 50x the first mode, the feedforward, the tip reference and every mass reference
 * equal the continuous filter on the move to <= 1e-8 of the move, at any period and with
 * breakpoints anywhere between samples. */
START_TEST(random_arms_exact_at_samples)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    int tried = 0, n_nmp = 0, n_mp = 0;
    double worst = 0.0, worst_wc = 0.0, worst_ref = 0.0, rmax = 0.0, ratio_max = 0.0;
    for (unsigned seed = 1; seed <= 400 && tried < 24; seed++) {
        gsl_rng_set(r, seed);
        int n = 1 + (int)(seed % 4);
        double ratio = (seed % 5 == 0 || n == 1) ? 0.0 : 1.5 * pow(50.0 / 1.5, gsl_rng_uniform(r));
        fa_arm a;
        if (random_arm(r, n, ratio, &a) != 0) continue;
        double T = 0.001 + 0.007 * gsl_rng_uniform(r);
        if (design(&a, T, 4) != 0 || !D.has_ff) continue;
        /* a move sized from the deflection limit as the design would, started off-grid */
        double dist = 0.05 + 0.3 * gsl_rng_uniform(r), w1 = D.omega[0];
        double A = (0.5 + gsl_rng_uniform(r)) * 0.2 * w1 * w1, S = A * w1 * w1 * (2.0 + 8.0 * gsl_rng_uniform(r));
        fa_qparabola_coeffs q;
        ck_assert_int_eq(fa_qparabola_init(&q, 0.013 + 0.05 * gsl_rng_uniform(r), -0.3 * dist, 0.7 * dist, A, S), FA_OK);
        int nsamp = (int)((q.t0 + q.t_end + 8.0 / w1) / T);
        if (nsamp > 20000) nsamp = 20000;
        double *yb = malloc(sizeof(double) * (size_t)nsamp), *yr = malloc(sizeof(double) * (size_t)nsamp);
        const fa_feedforward_coeffs *blk[2 + FA_MAX_MASSES] = {&D.ff, &D.tipref};
        const fa_rat *g[2 + FA_MAX_MASSES] = {&D.ghat, &D.fhat}, *rem[2 + FA_MAX_MASSES] = {&D.ff_rem, &D.tipref_rem};
        int nbk = 2;
        for (int i = 0; i < n; i++) {
            if (!D.mass_ref_ok[i]) continue;
            blk[nbk] = &D.mass_ref_rt[i]; g[nbk] = &D.mass_ref[i]; rem[nbk] = &D.mass_ref_rem[i]; nbk++;
        }
        for (int b = 0; b < nbk; b++) {
            run_block(blk[b], rem[b], &q, T, nsamp, yb);
            double eref = reference(g[b], &q, T, nsamp, yr) / dist;
            double e = max_err(yb, yr, nsamp) / dist, G = noise_gain(blk[b]);
            worst = fmax(worst, e);
            /* 1e-8 of the move, plus the reference's own integration error (10x its change
             * with a 10x looser tolerance) */
            ck_assert_msg(e <= 1e-8 + 10.0 * eref, "seed %u, %d masses, zero ratio %.3g, T %.4g, block %d: "
                          "error %.3g of the move (noise gain %.3g, reference %.3g)", seed, n, ratio, T, b, e, G, eref);
            worst_ref = fmax(worst_ref, eref);
            if (eref < 1e-10) worst_wc = fmax(worst_wc, e);
        }
        /* how large the old remainder's DC gain was (quotient split of eq. 50) */
        fa_rat_split sp = fa_rat_split_proper(&D.ghat);
        if (sp.proper.den.c[0] != 0.0) rmax = fmax(rmax, fabs(sp.proper.num.c[0] / sp.proper.den.c[0]));
        if (D.n_nmp) { n_nmp++; ratio_max = fmax(ratio_max, ratio); } else n_mp++;
        tried++;
        free(yb);
        free(yr);
    }
    gsl_rng_free(r);
    printf("random arms: %d (%d non-minimum phase, zero ratio up to %.3g, old R(0) up to %.3g), worst error %.3g of "
           "the move (%.3g where the reference is better than 1e-10; reference error up to "
           "%.3g)\n", tried, n_nmp, ratio_max, rmax, worst, worst_wc, worst_ref);
    ck_assert_msg(worst_wc <= 1e-8, "%g", worst_wc);
    ck_assert_int_ge(tried, 16);
    ck_assert_int_ge(n_nmp, 8);
    ck_assert_int_ge(n_mp, 3);
    ck_assert_msg(rmax > 1e3, "the sample reached old R(0) only %g", rmax);
}
END_TEST

/* The paper's arms: the single-mass parabola (order 2) and the two-mass quasi-parabola. */
START_TEST(paper_arms_exact)
{
    fa_arm s = single_mass_arm();
    ck_assert_int_eq(design(&s, 0.003, 2), 0);
    /* minimum phase: ĝ_1 = 1 + (0.06/43.75) s + s^2/43.75 and no remainder */
    ck_assert_double_eq_tol(D.ff.c[0], 1.0, 1e-12);
    ck_assert_double_eq_tol(D.ff.c[1], 0.06 / 43.75, 1e-12);
    ck_assert_double_eq_tol(D.ff.c[2], 1.0 / 43.75, 1e-12);
    ck_assert_int_eq(D.ff.order, 2);
    ck_assert_int_eq(D.ff.n_state, 0);
    fa_parabola_coeffs pc;
    ck_assert_int_eq(fa_parabola_init(&pc, 0.1001, 0.0, 0.2, 8.75), FA_OK);
    double tb[3], jb[3];
    int nb = fa_parabola_breaks(&pc, tb, jb);
    ck_assert_int_eq(nb, 3);
    fa_feedforward_coeffs c = D.ff;
    ck_assert_int_eq(fa_feedforward_schedule(&c, &D.ff_rem, 0.003, 2, nb, tb, jb), 0);
    fa_feedforward_state st;
    fa_traj_sample p0 = fa_parabola_eval(&pc, 0.0);
    fa_feedforward_reset(&c, &st, &p0);
    for (int k = 0; k < 200; k++) {
        double t = 0.003 * k;
        fa_traj_sample p = fa_parabola_eval(&pc, t);
        double y = fa_feedforward_step(&c, &st, &p);
        /* at a sample: p + (c/p) p' + p''/ω² with the acceleration of the segment the sample starts */
        double acc = t < tb[0] ? 0.0 : t < tb[1] ? 8.75 : t < tb[2] ? -8.75 : 0.0;
        ck_assert_double_eq_tol(y, p.pos + p.vel * 0.06 / 43.75 + acc / 43.75, 1e-12);
    }
    /* the two-mass arm: exact against the integration */
    fa_arm a = two_mass_arm();
    ck_assert_int_eq(design(&a, 0.006, 4), 0);
    fa_qparabola_coeffs q;
    ck_assert_int_eq(fa_qparabola_init(&q, 0.1, -0.1, 0.1, 7.875, 8648.646), FA_OK);
    int nsamp = 200;
    double yb[200], yr[200];
    run_block(&D.ff, &D.ff_rem, &q, 0.006, nsamp, yb);
    double eref = reference(&D.ghat, &q, 0.006, nsamp, yr);
    ck_assert_msg(max_err(yb, yr, nsamp) <= 1e-9 + 10.0 * eref, "two-mass ĝ: %g", max_err(yb, yr, nsamp));
}
END_TEST

/* A parabola on a non-minimum-phase arm needs the 3rd and 4th derivatives, which are
 * impulses: the design says so instead of building a wrong block. */
START_TEST(parabola_refused_on_nonminimum_phase)
{
    fa_arm a = two_mass_arm();
    ck_assert_int_eq(design(&a, 0.003, 2), 0);
    ck_assert_int_eq(D.has_ff, 0);
    ck_assert_msg(strstr(D.ff_note, "quasi-parabolic") != NULL, "%s", D.ff_note);
    /* and a block built for one order refuses a move of another */
    ck_assert_int_eq(design(&a, 0.003, 4), 0);
    fa_feedforward_coeffs c = D.ff;
    double tb[1] = {0.1}, jb[1] = {1.0};
    ck_assert_int_ne(fa_feedforward_schedule(&c, &D.ff_rem, 0.003, 2, 1, tb, jb), 0);
}
END_TEST

/* Run a block from an emitted header in a separate program, in double or float: the
 * trajectory and the block both from the headers alone. */
static int run_emitted(const char *hdr, int use_float, int nsamp, double T, const char *out)
{
    char prog[] = "/tmp/flexarm_ff_XXXXXX.c";
    int fd = mkstemps(prog, 2);
    if (fd < 0) return -1;
    FILE *f = fdopen(fd, "w");
    fprintf(f, "#include \"%s\"\n#include <stdio.h>\n", hdr);
    fprintf(f, "int main(void) {\n  fa_feedforward_state s;\n  long k;\n"
               "  fa_traj_sample p = fa_qparabola_eval(&move, FA_R(0.0));\n  fa_feedforward_reset(&block, &s, &p);\n"
               "  for (k = 0; k < %d; k++) {\n    p = fa_qparabola_eval(&move, (fa_real)k * (fa_real)%.17g);\n"
               "    printf(\"%%.12e\\n\", (double)fa_feedforward_step(&block, &s, &p));\n  }\n  return 0;\n}\n",
            nsamp, T);
    fclose(f);
    char cmd[1024];
    const char *cc = getenv("CC") ? getenv("CC") : "cc";
    snprintf(cmd, sizeof cmd,
             "%s -std=c99 -pedantic -Wall -Wextra -Werror %s -Iinclude -O2 -o %s.bin %s -lm && %s.bin > %s", cc,
             use_float ? "-DFLEXARM_REAL_FLOAT" : "", prog, prog, prog, out);
    int rc = system(cmd);
    snprintf(cmd, sizeof cmd, "%s.bin", prog);
    remove(cmd);
    remove(prog);
    return rc;
}

static void emit_block_header(const char *path, const fa_feedforward_coeffs *c, const fa_qparabola_coeffs *q)
{
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fprintf(f, "#include \"flexarm/feedforward.h\"\n#include \"flexarm/qparabola.h\"\n");
    fa_emit_ff_block(f, "block", "fa_feedforward_coeffs", c);
    fprintf(f, "static const fa_qparabola_coeffs move = {");
    const double head[7] = {q->t0, q->p0, q->p1, q->dir, q->dist, q->acc_peak, q->snap};
    for (int i = 0; i < 7; i++) { fa_emit_real(f, head[i]); fprintf(f, ", "); }
    fa_emit_real(f, q->t_end);
    const fa_real *segs[6] = {q->seg_t, q->seg_x, q->seg_v, q->seg_a, q->seg_j, q->seg_s};
    for (int a = 0; a < 6; a++) {
        fprintf(f, ", {");
        for (int k = 0; k < 4; k++) { if (k) fprintf(f, ", "); fa_emit_real(f, segs[a][k]); }
        fprintf(f, "}");
    }
    fprintf(f, "};\n");
    fclose(f);
}

/* Float: the emitted block and trajectory in single precision against the double
 * reference, on the paper's two-mass arm and on random arms with near and far zeros
 * (complex zero quadruples among them, whose repeated lightly damped poles an all-pole
 * cascade amplified to 0.8 of the move).  Stated bound (docs/design.md): 1e-5 of the move. */
START_TEST(float_against_double)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    double worst = 0.0;
    int done = 0;
    for (unsigned seed = 0; seed < 80 && done < 8; seed++) {
        fa_arm a;
        double T = 0.003, ratio = seed == 0 ? 0.0 : (seed % 2 ? 40.0 : 3.0);
        if (seed == 0) a = two_mass_arm();
        else {
            gsl_rng_set(r, 100 + seed);
            if (random_arm(r, 2 + (int)(seed % 3), ratio, &a) != 0) continue;
        }
        if (design(&a, T, 4) != 0 || !D.has_ff) continue;
        double w1 = D.omega[0], A = 0.2 * w1 * w1, S = 5.0 * A * w1 * w1;
        fa_qparabola_coeffs q;
        if (seed == 0) { A = 7.875; S = 8648.646; }
        ck_assert_int_eq(fa_qparabola_init(&q, 0.0301, -0.1, 0.1, A, S), FA_OK);
        int nsamp = (int)((q.t0 + q.t_end + 6.0 / w1) / T);
        fa_feedforward_coeffs c = D.ff;
        double tb[FLEXARM_QPARABOLA_MAX_BREAKS], jb[FLEXARM_QPARABOLA_MAX_BREAKS];
        int nb = fa_qparabola_breaks(&q, tb, jb);
        ck_assert_int_eq(fa_feedforward_schedule(&c, &D.ff_rem, T, 4, nb, tb, jb), 0);
        char hdr[] = "/tmp/flexarm_ffh_XXXXXX.h", od[] = "/tmp/flexarm_ffd_XXXXXX", of[] = "/tmp/flexarm_fff_XXXXXX";
        close(mkstemps(hdr, 2));
        close(mkstemp(od));
        close(mkstemp(of));
        emit_block_header(hdr, &c, &q);
        ck_assert_int_eq(run_emitted(hdr, 0, nsamp, T, od), 0);
        ck_assert_int_eq(run_emitted(hdr, 1, nsamp, T, of), 0);
        double *yr = malloc(sizeof(double) * (size_t)nsamp);
        double eref = reference(&D.ghat, &q, T, nsamp, yr) / 0.2;
        FILE *fd_ = fopen(od, "r"), *ff_ = fopen(of, "r");
        double ed = 0.0, ef = 0.0;
        for (int k = 0; k < nsamp; k++) {
            double yd, yf;
            ck_assert_int_eq(fscanf(fd_, "%lf", &yd), 1);
            ck_assert_int_eq(fscanf(ff_, "%lf", &yf), 1);
            ed = fmax(ed, fabs(yd - yr[k]));
            ef = fmax(ef, fabs(yf - yr[k]));
        }
        fclose(fd_); fclose(ff_);
        remove(od); remove(of); remove(hdr);
        free(yr);
        ed /= 0.2;
        ef /= 0.2;
        double G = noise_gain(&c);
        printf("float: arm %u (zero ratio %g, noise gain %.3g): double %.3g, float %.3g of the move\n", seed,
               seed ? ratio : 5.93, G, ed, ef);
        ck_assert_msg(ed <= 1e-8 + 10.0 * eref, "emitted double: %g (reference %g)", ed, eref);
        /* stated bound (docs/design.md): 1e-5 of the move in float */
        ck_assert_msg(ef <= 1e-5, "float: %g of the move (noise gain %g)", ef, G);
        if (seed == 0) ck_assert_msg(ef <= 1e-5, "paper's two-mass arm in float: %g", ef);
        worst = fmax(worst, ef);
        done++;
    }
    gsl_rng_free(r);
    ck_assert_int_ge(done, 6);
    printf("float worst %.3g of the move\n", worst);
}
END_TEST

START_TEST(nan_sample_is_held)
{
    fa_arm a = two_mass_arm();
    ck_assert_int_eq(design(&a, 0.003, 4), 0);
    fa_qparabola_coeffs q;
    ck_assert_int_eq(fa_qparabola_init(&q, 0.0, -0.1, 0.1, 7.875, 8648.646), FA_OK);
    double yr[100], yb[100];
    run_block(&D.ff, &D.ff_rem, &q, 0.003, 100, yr);
    fa_feedforward_coeffs c = D.ff;
    double tb[FLEXARM_QPARABOLA_MAX_BREAKS], jb[FLEXARM_QPARABOLA_MAX_BREAKS];
    int nb = fa_qparabola_breaks(&q, tb, jb);
    ck_assert_int_eq(fa_feedforward_schedule(&c, &D.ff_rem, 0.003, 4, nb, tb, jb), 0);
    fa_feedforward_state st;
    fa_traj_sample p = fa_qparabola_eval(&q, 0.0);
    fa_feedforward_reset(&c, &st, &p);
    for (int k = 0; k < 100; k++) {
        p = fa_qparabola_eval(&q, 0.003 * k);
        if (k == 40) p.snap = NAN;
        yb[k] = fa_feedforward_step(&c, &st, &p);
    }
    ck_assert(yb[40] == yb[39]);
    ck_assert_int_eq((int)st.bad_inputs, 1);
    /* the block kept time: the samples after the bad one are exact again */
    for (int k = 41; k < 100; k++) ck_assert_double_eq_tol(yb[k], yr[k], 1e-12);
    /* init refuses bad coefficients */
    double poly[2] = {1.0, NAN};
    ck_assert_int_ne(fa_feedforward_init(&c, poly, 2), FA_OK);
    ck_assert_int_ne(fa_feedforward_init(&c, poly, 6), FA_OK);
    /* an explicit polynomial block uses the sampled derivatives */
    double pe[5] = {1.0, 0.5, 0.25, 0.125, 0.0625};
    ck_assert_int_eq(fa_feedforward_init(&c, pe, 5), FA_OK);
    fa_traj_sample s = {0.1, 0.2, 3.0, 7.0, 11.0};
    fa_feedforward_reset(&c, &st, &s);
    ck_assert_double_eq_tol(fa_feedforward_step(&c, &st, &s), 0.1 + 0.1 + 0.75 + 0.875 + 0.6875, 1e-12);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("feedforward");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, paper_arms_exact);
    tcase_add_test(tc, parabola_refused_on_nonminimum_phase);
    tcase_add_test(tc, random_arms_exact_at_samples);
    tcase_add_test(tc, float_against_double);
    tcase_add_test(tc, nan_sample_is_held);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

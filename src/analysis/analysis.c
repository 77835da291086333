/* SPDX-License-Identifier: GPL-3.0-or-later */
/* analysis.c - see analysis.h */
#include "analysis/analysis.h"

#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_multimin.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/errmsg.h"
#include "flexarm/shaper.h"
#include "design/lqr.h"
#include "design/pole_place.h"
#include "base/outfile.h"
#include "sim/sim_config.h"

static double complex rat_eval(const fa_rat *g, double complex s)
{
    return fa_poly_eval_c(&g->num, s) / fa_poly_eval_c(&g->den, s);
}

/* ---------------------------------------------------------------- margins */

int fa_an_loop_gain(const fa_loop_ss *ss, double omega, double complex *L)
{
    double complex H;
    if (ss->nu != 1 || ss->ny != 1 || fa_loop_ss_freq(ss, omega, &H)) return -1;
    *L = -H;
    return 0;
}

int fa_an_loop_gain_fr(const fa_loop_freq *fr, double omega, double complex *L)
{
    double complex H;
    if (fr->nu != 1 || fr->ny != 1 || fa_loop_freq_eval(fr, omega, &H)) return -1;
    *L = -H;
    return 0;
}

void fa_an_margins_from_curve(const double *w, const double complex *L, int n, fa_an_margins *m)
{
    m->gm_db = m->pm_deg = INFINITY;
    m->gm_omega = m->pm_omega = NAN;
    for (int k = 1; k < n; k++) {
        double a0 = cabs(L[k - 1]), a1 = cabs(L[k]);
        if ((a0 - 1.0) * (a1 - 1.0) <= 0.0 && a0 != a1) {   /* gain crossover */
            double t = (a0 - 1.0) / (a0 - a1);
            double complex Lc = L[k - 1] + t * (L[k] - L[k - 1]);
            /* the phase that puts L on -1: |∠L - 180°| wrapped (either sign of rotation; the open
             * loop may be unstable, as the inner loop alone can be) */
            double pm = 180.0 - fabs(carg(Lc)) * 180.0 / M_PI;
            if (fabs(pm) < fabs(m->pm_deg)) { m->pm_deg = pm; m->pm_omega = w[k - 1] + t * (w[k] - w[k - 1]); }
        }
        /* phase crossover: L crosses the negative real axis */
        double i0 = cimag(L[k - 1]), i1 = cimag(L[k]);
        if (i0 * i1 <= 0.0 && i0 != i1) {
            double t = i0 / (i0 - i1);
            double re = creal(L[k - 1]) + t * (creal(L[k]) - creal(L[k - 1]));
            if (re < 0.0) {
                double gm = -20.0 * log10(-re);
                if (fabs(gm) < fabs(m->gm_db)) { m->gm_db = gm; m->gm_omega = w[k - 1] + t * (w[k] - w[k - 1]); }
            }
        }
    }
}

/* ---------------------------------------------------------------- §7 */

typedef struct {
    const fa_an_seven *s;
    fa_poly F;                /* fixed denominator of R1 */
    int p;                    /* free coefficients of N */
    double x0[FA_POLY_MAX + 1], v[FA_POLY_MAX + 1][FA_POLY_MAX + 1];
    int nv;
    double complex dom[2];
    int n_sec3;
    double sec3_re[FA_POLY_MAX];
} fa__r1;

static int cmp_imag(const void *a, const void *b)
{
    double x = fabs(cimag(*(const double complex *)a)), y = fabs(cimag(*(const double complex *)b));
    return x < y ? -1 : x > y;
}

/* remove the root nearest to r from z[0..n-1]; returns n - 1 */
static int remove_nearest(double complex *z, int n, double complex r)
{
    int best = 0;
    for (int i = 1; i < n; i++)
        if (cabs(z[i] - r) < cabs(z[best] - r)) best = i;
    z[best] = z[n - 1];
    return n - 1;
}

static void r1_coeffs(const fa__r1 *q, const double *t, fa_poly *N)
{
    *N = fa_poly_const(0.0);
    N->deg = q->p - 1;
    for (int k = 0; k < q->p; k++) {
        N->c[k] = q->x0[k];
        for (int j = 0; j < q->nv; j++) N->c[k] += t[j] * q->v[j][k];
    }
}

static int r1_poles(const fa__r1 *q, const fa_poly *N, double complex *z)
{
    const fa_rat *g = &q->s->g[q->s->n - 1];
    fa_poly a = fa_poly_mul(&g->den, &q->F), b = fa_poly_mul(&g->num, N), c = fa_poly_add(&a, &b);
    fa_poly_trim(&c, 0.0);
    return fa_poly_roots(&c, z);
}

/* the secondary poles of scheme 1 (dominant pair and F's roots removed), by |Im| */
static int r1_secondary(const fa__r1 *q, const fa_poly *N, double complex *z)
{
    double complex F[FA_POLY_MAX];
    int n = r1_poles(q, N, z);
    if (n < 0) return -1;
    n = remove_nearest(z, n, q->dom[0]);
    n = remove_nearest(z, n, q->dom[1]);
    int nf = fa_poly_roots(&q->F, F);
    for (int i = 0; i < nf && n > 0; i++) n = remove_nearest(z, n, F[i]);
    qsort(z, (size_t)n, sizeof z[0], cmp_imag);
    return n;
}

static double r1_cost(const gsl_vector *x, void *par)
{
    const fa__r1 *q = par;
    double t[FA_POLY_MAX + 1];
    double complex z[FA_POLY_MAX];
    fa_poly N;
    for (int j = 0; j < q->nv; j++) t[j] = gsl_vector_get(x, (size_t)j);
    r1_coeffs(q, t, &N);
    int n = r1_secondary(q, &N, z);
    if (n < 0) return 1e30;
    double cost = 0.0;
    for (int i = 0; i < n; i++) {
        if (creal(z[i]) >= 0.0) cost += 1e6 * (1.0 + creal(z[i]));
        if (i < q->n_sec3) cost += (creal(z[i]) - q->sec3_re[i]) * (creal(z[i]) - q->sec3_re[i]);
    }
    return cost;
}

static int design_r1(fa_an_seven *s, const double complex *p3, int n3, char *err, size_t errlen)
{
    static fa__r1 q;
    memset(&q, 0, sizeof q);
    q.s = s;
    const fa_design *d = &s->d;
    const fa_rat *g = &s->g[s->n - 1];
    q.F = fa_poly_from_roots(d->zeros_mp, d->n_mp);
    q.p = d->den.deg - d->n_nmp - d->n_imag;
    if (q.p < 2) return fa_errf(err, errlen, "§7: scheme 1 has %d free coefficients, fewer than the dominant pair", q.p);
    q.dom[0] = s->dom;
    q.dom[1] = conj(s->dom);
    if (cimag(s->dom) == 0.0) {   /* two real dominant poles: the two slowest */
        double complex sorted[FA_POLY_MAX];
        memcpy(sorted, p3, sizeof(double complex) * (size_t)n3);
        int i1 = 0;
        for (int i = 1; i < n3; i++) if (creal(sorted[i]) > creal(sorted[i1])) i1 = i;
        q.dom[0] = sorted[i1];
        sorted[i1] = sorted[n3 - 1];
        int i2 = 0;
        for (int i = 1; i < n3 - 1; i++) if (creal(sorted[i]) > creal(sorted[i2])) i2 = i;
        q.dom[1] = sorted[i2];
    }
    /* scheme 3's secondary poles */
    double complex sec[FA_POLY_MAX];
    memcpy(sec, p3, sizeof(double complex) * (size_t)n3);
    int ns = remove_nearest(sec, n3, q.dom[0]);
    ns = remove_nearest(sec, ns, q.dom[1]);
    qsort(sec, (size_t)ns, sizeof sec[0], cmp_imag);
    q.n_sec3 = ns;
    for (int i = 0; i < ns; i++) q.sec3_re[i] = creal(sec[i]);
    /* rows: c(η) = den F (η) + Σ N_k num(η) η^k = 0 at the dominant poles */
    double row[2][FA_POLY_MAX + 1], rhs[2];
    int real_pair = cimag(q.dom[0]) == 0.0;
    for (int r = 0; r < 2; r++) {
        double complex eta = real_pair ? q.dom[r] : q.dom[0];
        double complex base = fa_poly_eval_c(&g->num, eta), c0 = -fa_poly_eval_c(&g->den, eta) * fa_poly_eval_c(&q.F, eta);
        for (int k = 0; k < q.p; k++) {
            double complex v = base * cpow(eta, k);
            row[r][k] = real_pair || r == 0 ? creal(v) : cimag(v);
        }
        rhs[r] = real_pair || r == 0 ? creal(c0) : cimag(c0);
    }
    /* least-norm particular solution and an orthonormal basis of the null space (GSL QR of the rows' transpose) */
    int p = q.p;
    gsl_matrix *At = gsl_matrix_alloc((size_t)p, 2), *Q = gsl_matrix_alloc((size_t)p, (size_t)p), *Rm = gsl_matrix_alloc((size_t)p, 2);
    gsl_vector *tau = gsl_vector_alloc(2);
    for (int k = 0; k < p; k++)
        for (int r = 0; r < 2; r++) gsl_matrix_set(At, (size_t)k, (size_t)r, row[r][k]);
    gsl_linalg_QR_decomp(At, tau);
    gsl_linalg_QR_unpack(At, tau, Q, Rm);
    /* A x = rhs with A = Rm^T Q^T: x = Q1 y, Rm1^T y = rhs */
    double r00 = gsl_matrix_get(Rm, 0, 0), r01 = gsl_matrix_get(Rm, 0, 1), r11 = gsl_matrix_get(Rm, 1, 1);
    int bad = fabs(r00) < 1e-300 || fabs(r11) < 1e-12 * fabs(r00);
    double y0 = bad ? 0.0 : rhs[0] / r00, y1 = bad ? 0.0 : (rhs[1] - r01 * y0) / r11;
    for (int k = 0; k < p; k++) q.x0[k] = gsl_matrix_get(Q, (size_t)k, 0) * y0 + gsl_matrix_get(Q, (size_t)k, 1) * y1;
    q.nv = p - 2;
    for (int j = 0; j < q.nv; j++)
        for (int k = 0; k < p; k++) q.v[j][k] = gsl_matrix_get(Q, (size_t)k, (size_t)(j + 2));
    gsl_matrix_free(At);
    gsl_matrix_free(Q);
    gsl_matrix_free(Rm);
    gsl_vector_free(tau);
    if (bad) return fa_errf(err, errlen, "§7: scheme 1 cannot place the dominant poles (singular system)");
    double t[FA_POLY_MAX + 1] = {0};
    if (q.nv > 0) {
        gsl_multimin_function fn = {r1_cost, (size_t)q.nv, &q};
        gsl_vector *x = gsl_vector_calloc((size_t)q.nv), *st = gsl_vector_alloc((size_t)q.nv);
        double nx0 = 0.0;
        for (int k = 0; k < p; k++) nx0 += q.x0[k] * q.x0[k];
        gsl_vector_set_all(st, 0.5 * sqrt(nx0) + 1e-3);
        gsl_multimin_fminimizer *mn = gsl_multimin_fminimizer_alloc(gsl_multimin_fminimizer_nmsimplex2, (size_t)q.nv);
        gsl_multimin_fminimizer_set(mn, &fn, x, st);
        for (int it = 0; it < 5000; it++) {
            if (gsl_multimin_fminimizer_iterate(mn)) break;
            if (gsl_multimin_test_size(gsl_multimin_fminimizer_size(mn), 1e-12 * (sqrt(nx0) + 1.0)) == GSL_SUCCESS) break;
        }
        for (int j = 0; j < q.nv; j++) t[j] = gsl_vector_get(mn->x, (size_t)j);
        gsl_multimin_fminimizer_free(mn);
        gsl_vector_free(x);
        gsl_vector_free(st);
    }
    fa_poly N;
    r1_coeffs(&q, t, &N);
    s->R1.num = N;
    s->R1.den = q.F;
    s->np[0] = r1_poles(&q, &N, s->poles[0]);
    for (int i = 0; i < s->np[0]; i++)
        if (creal(s->poles[0][i]) >= 0.0)
            return fa_errf(err, errlen, "§7: scheme 1 with the dominant poles of scheme 3 is unstable (pole %.4g%+.4gj)",
                           creal(s->poles[0][i]), cimag(s->poles[0][i]));
    return 0;
}

int fa_an_seven_design(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_an_seven *s, char *err,
                       size_t errlen)
{
    char why[512];
    memset(s, 0, sizeof *s);
    if (fa_config_design(c, arm, &s->d, why, sizeof why)) return fa_errf(err, errlen, "§7: %s", why);
    const fa_design *d = &s->d;
    int n = s->n = d->n;
    for (int i = 0; i < n; i++) { s->g[i].num = d->num[i]; s->g[i].den = d->den; }
    /* scheme 3 */
    double complex p3[2 * FA_MAX_MASSES];
    if (ctl->outer.scheme == 3) {
        memcpy(s->lambda, ctl->lambda, sizeof(double) * (size_t)(2 * n));
        double A[4 * FA_MAX_MASSES * FA_MAX_MASSES], B[2 * FA_MAX_MASSES];
        if (fa_scheme3_model(&d->arm.beam, A, B, why, sizeof why) || fa_state_fb_poles(2 * n, 1, A, B, s->lambda, p3, why, sizeof why))
            return fa_errf(err, errlen, "§7: scheme 3: %s", why);
        snprintf(s->note, sizeof s->note, "scheme 3: the config's Λ");
    } else {
        double R1[4 * FA_MAX_MASSES * FA_MAX_MASSES];
        int m = 2 * n;
        memset(R1, 0, sizeof R1);
        if (c->lqr_R1.n == m && c->lqr_R1.rows == 1) for (int i = 0; i < m; i++) R1[i * m + i] = c->lqr_R1.v[i];
        else if (c->lqr_R1.n == m * m) for (int i = 0; i < m * m; i++) R1[i] = c->lqr_R1.v[i];
        else for (int i = 0; i < n; i++) R1[i * m + i] = i == n - 1 && n > 1 ? 2.0 : 1.0;   /* §6.2.4: diag(1, .., 2, 0, ..) */
        double R2 = c->lqr_R2 > 0.0 ? c->lqr_R2 : 1.0;
        double res;
        if (fa_scheme3_lqr(&d->arm.beam, R1, R2, s->lambda, p3, &res, why, sizeof why))
            return fa_errf(err, errlen, "§7: scheme 3 LQR: %s", why);
        snprintf(s->note, sizeof s->note, "scheme 3: Λ by LQR (eq. 58), position weights (1, .., 2) on the tip, R2 = %g", R2);
    }
    s->np[2] = 2 * n;
    memcpy(s->poles[2], p3, sizeof(double complex) * (size_t)(2 * n));
    /* the dominant pole: the slowest with Im >= 0 */
    int id = -1;
    for (int i = 0; i < 2 * n; i++)
        if (cimag(p3[i]) >= 0.0 && (id < 0 || creal(p3[i]) > creal(p3[id]))) id = i;
    s->dom = p3[id];
    if (design_r1(s, p3, 2 * n, err, errlen)) return -1;
    /* scheme 2 */
    fa_scheme2_plant sp;
    if (fa_scheme2_reduce(&s->g[n - 1], &sp, why, sizeof why)) return fa_errf(err, errlen, "§7: scheme 2: %s", why);
    s->C = sp.comp;
    double complex dp[2] = {s->dom, conj(s->dom)};
    if (cimag(s->dom) == 0.0) { dp[0] = s->poles[0][0]; dp[1] = s->dom; }
    fa_pp_form pd = fa_pp_form_pd();
    fa_pp_result pp;
    if (fa_pp_design(&sp.reduced, &pd, dp, 2, &pp, why, sizeof why)) return fa_errf(err, errlen, "§7: scheme 2 R2: %s", why);
    s->R2 = pp.R;
    s->np[1] = 0;
    for (int i = 0; i < sp.n_fixed; i++) s->poles[1][s->np[1]++] = sp.fixed[i];
    for (int i = 0; i < pp.n_poles; i++) s->poles[1][s->np[1]++] = pp.poles[i];
    /* payload */
    static fa_design dd;
    s->pay_h = 3e-4;
    for (int k = 0; k < 2; k++) {
        fa_arm a2 = *arm;
        a2.beam.M[n - 1][n - 1] *= k ? 1.0 + s->pay_h : 1.0 - s->pay_h;
        if (fa_config_design(c, &a2, &dd, why, sizeof why)) return fa_errf(err, errlen, "§7: payload: %s", why);
        for (int i = 0; i < n; i++) { s->g_pay[k][i].num = dd.num[i]; s->g_pay[k][i].den = dd.den; }
    }
    return 0;
}

/* the loop denominators of the schemes with a gain M on the inner loop and the tip-mass
 * d(s): T_i ∝ M g_n / den_i(M) (the feedforward and reference factors do not depend on M
 * or m_n, so they cancel in the logarithmic sensitivities) */
static double complex seven_T(const fa_an_seven *s, int scheme, double complex M, const fa_rat *gi, double complex x)
{
    int n = s->n;
    double complex g[FA_MAX_MASSES];
    for (int i = 0; i < n; i++) g[i] = rat_eval(&gi[i], x);
    double complex gn = g[n - 1], q;
    if (scheme == 1) q = 1.0 + M * gn * rat_eval(&s->R1, x);
    else if (scheme == 2) q = 1.0 - M * gn + M * gn * rat_eval(&s->C, x) * rat_eval(&s->R2, x);
    else {
        double complex sum = 0.0;
        for (int i = 0; i < n; i++) sum += (s->lambda[i] + s->lambda[n + i] * x) * g[i];
        q = 1.0 + M * sum;
    }
    return M * gn / q;
}

void fa_an_seven_eval(const fa_an_seven *s, double omega, fa_an_seven_point *p)
{
    double complex x = I * omega, G[4], S[4], L[4];
    const fa_rat *den = s->g;
    const double h = 1e-6, hp = s->pay_h;
    for (int k = 1; k <= 3; k++) {
        G[k] = seven_T(s, k, 1.0, den, x);   /* at M = 1, θn/ε = T/M */
        S[k] = (seven_T(s, k, 1.0 + h, den, x) - seven_T(s, k, 1.0 - h, den, x)) / (2.0 * h * G[k]);
        L[k] = (seven_T(s, k, 1.0, s->g_pay[1], x) - seven_T(s, k, 1.0, s->g_pay[0], x)) / (2.0 * hp * G[k]);
    }
    p->rho21 = G[2] / G[1];
    p->rho31 = G[3] / G[1];
    p->rho32 = G[3] / G[2];
    p->tau21 = S[2] / S[1];
    p->tau31 = S[3] / S[1];
    p->tau32 = S[3] / S[2];
    p->lam21 = L[2] / L[1];
    p->lam31 = L[3] / L[1];
    p->lam32 = L[3] / L[2];
    /* open loop (eqs. 82-85): T1 = f̂ M, T2 = f̂ M (1 - g_n)/(1 - M g_n) */
    double complex gn = rat_eval(&s->g[s->n - 1], x);
    double complex t2p = (1.0 + h) / (1.0 - (1.0 + h) * gn), t2m = (1.0 - h) / (1.0 - (1.0 - h) * gn), t20 = 1.0 / (1.0 - gn);
    double complex s1 = 1.0, s2 = (t2p - t2m) / (2.0 * h * t20);
    p->tau21_open = s2 / s1;
}

/* ---------------------------------------------------------------- §2.2 standard loop */

static int standard_lqr(fa_an_standard *s, double q, double complex *poles)
{
    int nx = s->nx;
    double Q[FA_SIM_NX * FA_SIM_NX] = {0}, R = 1.0, P[FA_SIM_NX * FA_SIM_NX], A[FA_SIM_NX * FA_SIM_NX];
    Q[s->tip * nx + s->tip] = q;
    for (int i = 0; i < nx * nx; i++) A[i] = s->A[i];
    return fa_lqr_solve(nx, 1, A, s->b, Q, &R, s->K, P, poles, NULL, NULL, 0);
}

static double slowest_modulus(const double complex *p, int n)
{
    double m = INFINITY;
    for (int i = 0; i < n; i++) m = fmin(m, cabs(p[i]));
    return m;
}

int fa_an_standard_design(const fa_config *c, const fa_arm *arm, double target, fa_an_standard *s, char *err, size_t errlen)
{
    fa_sim sim;
    fa_sim_opts so;
    char why[256];
    double A[FA_SIM_NX * FA_SIM_NX], b[FA_SIM_NX];
    memset(s, 0, sizeof *s);
    fa_config_sim_opts(c, &so);
    so.tip_noise_std = 0.0;
    so.encoder_cpr = 0.0;
    so.clamp_tip = 0;
    if (fa_sim_init(&sim, arm, &so, why, sizeof why)) return fa_errf(err, errlen, "standard loop: %s", why);
    fa_sim_linear_model(&sim, A, FA_SIM_NX, b);
    int nx = s->nx = sim.nx, n = sim.n;
    fa_sim_free(&sim);
    for (int i = 0; i < nx; i++) {
        for (int j = 0; j < nx; j++) s->A[i * nx + j] = A[i * FA_SIM_NX + j];
        s->b[i] = b[i] * arm->motor.K;
    }
    s->tip = 1 + n;
    /* bisection on log q: the slowest closed-loop pole's modulus grows with the tip weight */
    double lo = -8.0, hi = 12.0;
    for (int it = 0; it < 60; it++) {
        double mid = 0.5 * (lo + hi);
        if (standard_lqr(s, pow(10.0, mid), s->poles)) { hi = mid; continue; }
        if (slowest_modulus(s->poles, nx) < target) lo = mid; else hi = mid;
    }
    s->q = pow(10.0, 0.5 * (lo + hi));
    if (standard_lqr(s, s->q, s->poles)) return fa_errf(err, errlen, "standard loop: LQR failed");
    s->kc1 = s->K[s->tip];
    return 0;
}

void fa_an_standard_eval(const fa_an_standard *s, double omega, double complex *ref, double complex *eps)
{
    int nx = s->nx, sg;
    gsl_matrix_complex *Z = gsl_matrix_complex_alloc((size_t)nx, (size_t)nx);
    gsl_permutation *perm = gsl_permutation_alloc((size_t)nx);
    gsl_vector_complex *r = gsl_vector_complex_alloc((size_t)nx), *x = gsl_vector_complex_alloc((size_t)nx);
    for (int i = 0; i < nx; i++) {
        for (int j = 0; j < nx; j++) {
            double v = -(s->A[i * nx + j] - s->b[i] * s->K[j]);
            gsl_matrix_complex_set(Z, (size_t)i, (size_t)j, gsl_complex_rect(v, i == j ? omega : 0.0));
        }
        gsl_vector_complex_set(r, (size_t)i, gsl_complex_rect(s->b[i], 0.0));
    }
    gsl_linalg_complex_LU_decomp(Z, perm, &sg);
    gsl_linalg_complex_LU_solve(Z, perm, r, x);
    gsl_complex t = gsl_vector_complex_get(x, (size_t)s->tip);
    *eps = GSL_REAL(t) + I * GSL_IMAG(t);
    *ref = s->kc1 * *eps;
    gsl_matrix_complex_free(Z);
    gsl_permutation_free(perm);
    gsl_vector_complex_free(r);
    gsl_vector_complex_free(x);
}

int fa_an_standard_freq(const fa_an_standard *s, fa_loop_freq *fr)
{
    int nx = s->nx;
    double A[FA_SIM_NX * FA_SIM_NX], C[FA_SIM_NX], D = 0.0;
    for (int i = 0; i < nx; i++) {
        for (int j = 0; j < nx; j++) A[i * nx + j] = s->A[i * nx + j] - s->b[i] * s->K[j];
        C[i] = i == s->tip ? 1.0 : 0.0;
    }
    return fa_loop_freq_init(fr, A, s->b, C, &D, nx, 1, 1, 0.0);
}

int fa_an_standard_eval_fr(const fa_an_standard *s, const fa_loop_freq *fr, double omega, double complex *ref,
                           double complex *eps)
{
    if (fa_loop_freq_at(fr, I * omega, eps)) return -1;
    *ref = s->kc1 * *eps;
    return 0;
}

/* ---------------------------------------------------------------- files */

#define NW 400

static void logspace(double *w, int n, double lo, double hi)
{
    for (int k = 0; k < n; k++) w[k] = lo * pow(hi / lo, (double)k / (n - 1));
}

static double db(double complex v) { return 20.0 * log10(cabs(v)); }

/* phase in degrees, unwrapped along a curve */
static double unwrap(double prev, double complex v, int first)
{
    double p = carg(v) * 180.0 / M_PI;
    if (!first && isfinite(prev)) p -= 360.0 * round((p - prev) / 360.0);   /* no loop: prev may be anything */
    return p;
}

/* The file being written (one at a time): a temporary file renamed over its name when
 * complete (base/outfile.h). */
static fa_outfile fa__out;
static int fa__out_failed;

const char *const fa_analysis_output_names[] = {
    "analysis.json", "loop_inner.csv", "loop_outer.csv", "closed_loop.csv", "snr.csv", "seven.csv", "polezero.csv",
    "shaper.csv", "labels.gp", NULL,
};
const char *const fa_analysis_plot_names[] = {
    "loop_gain.png", "closed_loop.png", "sensitivities.png", "polezero.png", "snr.png", "rho.png", "lambda.png",
    "tau_open.png", "shaper.png", NULL,
};

static FILE *open_in(const char *dir, const char *name, char *err, size_t errlen)
{
    if (fa_outfile_open(&fa__out, dir, name, err, errlen)) { fa__out_failed = 1; return NULL; }
    return fa__out.f;
}

static int close_file(FILE *f, const char *dir, const char *name, char *err, size_t errlen)
{
    (void)f; (void)dir; (void)name;
    if (fa_outfile_commit(&fa__out, err, errlen)) { fa__out_failed = 1; return -1; }
    return 0;
}

/* a string for gnuplot's enhanced text inside single quotes */
static void gp_string(FILE *f, const char *s)
{
    fputc('\'', f);
    for (; *s; s++) {
        if (*s == '\'') fputs("''", f);
        else if (strchr("_^@&~{}\\", *s)) { fputc('\\', f); fputc(*s, f); }
        else if ((unsigned char)*s >= 32) fputc(*s, f);
    }
    fputc('\'', f);
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') { fputc('\\', f); fputc(ch, f); }
        else if (ch < 32) fprintf(f, "\\u%04x", ch);
        else fputc(ch, f);
    }
    fputc('"', f);
}

static void json_num(FILE *f, double v)
{
    if (isfinite(v)) fprintf(f, "%.10g", v);
    else fputs("null", f);
}

static void json_poles(FILE *f, const double complex *p, int n)
{
    fputc('[', f);
    for (int i = 0; i < n; i++) {
        fprintf(f, "%s[", i ? ", " : "");
        json_num(f, creal(p[i]));
        fputs(", ", f);
        json_num(f, cimag(p[i]));
        fputc(']', f);
    }
    fputc(']', f);
}

static void json_poly(FILE *f, const fa_poly *p)
{
    fputc('[', f);
    for (int i = 0; i <= p->deg; i++) { fputs(i ? ", " : "", f); json_num(f, p->c[i]); }
    fputc(']', f);
}

static void json_margins(FILE *f, const char *name, const fa_an_margins *a, const fa_loop_margins *b, int last)
{
    fprintf(f, "    \"%s\": {\"gain_margin_db\": ", name);
    json_num(f, a->gm_db);
    fputs(", \"gain_margin_omega_rad_s\": ", f);
    json_num(f, a->gm_omega);
    fputs(", \"phase_margin_deg\": ", f);
    json_num(f, a->pm_deg);
    fputs(", \"phase_margin_omega_rad_s\": ", f);
    json_num(f, a->pm_omega);
    if (b && b->valid) {
        fputs(", \"model_gain_up\": ", f);
        json_num(f, b->gm_up);
        fputs(", \"model_gain_down\": ", f);
        json_num(f, b->gm_down);
        fputs(", \"model_phase_margin_deg\": ", f);
        json_num(f, b->pm_deg);
        fputs(", \"peak_sensitivity\": ", f);
        json_num(f, b->ms);
    }
    fprintf(f, "}%s\n", last ? "" : ",");
}

typedef struct {
    fa_loop_model m;
    fa_loop_ss cut_in, cut_out, io, io_in, io_vp, io_vm;
    fa_an_seven seven;
    fa_an_standard std;
    double w_in[NW], w_out[NW], w7[NW];
    double complex L_in[NW], L_out[NW];
    double target;                   /* the standard loop's speed [rad/s] */
    double w1, wmax, Ti, To;         /* the slowest and fastest mode [rad/s], the periods [s] */
    fa_an_margins mg[2];             /* at the inner and the outer break */
    double complex zl[FA_LOOP_MAX_STATE + 1], zi[FA_LOOP_MAX_STATE + 1];   /* loop and inner zeros */
    int nzl, nzi;
    fa_shaper_coeffs shp[4];         /* by fa_shaper_kind */
    int nmodes;                      /* the modes the shapers cancel */
    /* the curves' models in their Hessenberg forms (fa_loop_freq; Hs NULL: not found, a complex LU
     * per point instead): cut_in, cut_out, io, io_vp, io_vm; the standard loop, V - h, V + h */
    fa_loop_freq fr_in, fr_out, fr_io, fr_vp, fr_vm, fr_std[3];
    fa_an_standard std_v[2];         /* the standard loop with V - h and V + h in the plant */
} fa__work;

/* H of ss at e^{jωT}, the columns of the inputs in cols at least: through fr when its
 * Hessenberg form was found */
static int fa__an_freq(const fa_loop_freq *fr, const fa_loop_ss *ss, double omega, unsigned long cols, double complex *H)
{
    return fr->Hs ? fa_loop_freq_at_cols(fr, cexp(I * omega * fr->T), cols, H) : fa_loop_ss_freq(ss, omega, H);
}

static void fa__an_std(const fa__work *W, int v, double omega, double complex *ref, double complex *eps)
{
    const fa_an_standard *s = v == 0 ? &W->std : &W->std_v[v - 1];
    if (!W->fr_std[v].Hs || fa_an_standard_eval_fr(s, &W->fr_std[v], omega, ref, eps)) fa_an_standard_eval(s, omega, ref, eps);
}

static void fa__an_free(fa__work *W)
{
    fa_loop_freq *f[] = {&W->fr_in, &W->fr_out, &W->fr_io, &W->fr_vp, &W->fr_vm, &W->fr_std[0], &W->fr_std[1], &W->fr_std[2]};
    for (int i = 0; i < 8; i++) fa_loop_freq_free(f[i]);
}

/* V ± h for the sensitivity to the viscous coefficient */
static const double fa__an_hv = 1e-4;

/* The loop's models, §7's designs, the standard loop and the frequency grids. */
static int fa__an_models(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa__work *W, char *err,
                         size_t errlen)
{
    if (fa_loop_model_build(c, arm, ctl, &W->m, err, errlen) ||
        fa_loop_model_cut(c, arm, ctl, FA_BREAK_CURRENT, 1, &W->cut_in, err, errlen) ||
        fa_loop_model_cut(c, arm, ctl, FA_BREAK_THETA_MR, 0, &W->cut_out, err, errlen) ||
        fa_loop_model_closed_io(c, arm, ctl, 0, &W->io, err, errlen) ||
        fa_loop_model_closed_io(c, arm, ctl, 1, &W->io_in, err, errlen) ||
        fa_an_seven_design(c, arm, ctl, &W->seven, err, errlen))
        return -1;
    const double hv = fa__an_hv;
    {
        fa_arm a2 = *arm;
        a2.motor.V = arm->motor.V * (1.0 + hv);
        if (fa_loop_model_closed_io(c, &a2, ctl, 0, &W->io_vp, err, errlen)) return -1;
        a2.motor.V = arm->motor.V * (1.0 - hv);
        if (fa_loop_model_closed_io(c, &a2, ctl, 0, &W->io_vm, err, errlen)) return -1;
    }
    /* the standard loop's speed: the nested design's slowest pole */
    double target = INFINITY;
    for (int i = 0; i < ctl->n_cl_poles; i++) {
        double mod = hypot(ctl->cl_pole_re[i], ctl->cl_pole_im[i]);
        if (mod > 1e-9) target = fmin(target, mod);
    }
    if (!isfinite(target)) target = cabs(W->seven.dom);
    W->target = target;
    if (fa_an_standard_design(c, arm, target, &W->std, err, errlen)) return -1;

    const fa_design *d = &W->seven.d;
    W->w1 = d->n_modes > 0 ? d->omega[0] : 1.0;
    W->wmax = d->n_modes > 0 ? d->omega[d->n_modes - 1] : 10.0;
    W->Ti = W->cut_in.T;
    W->To = W->cut_out.T;
    logspace(W->w_in, NW, 0.02 * W->w1, M_PI / W->Ti * 0.999);
    logspace(W->w_out, NW, 0.02 * W->w1, M_PI / W->To * 0.999);
    logspace(W->w7, NW, 0.05 * W->w1, 30.0 * W->wmax);
    /* one Hessenberg form each; a model whose form is not found is evaluated by LU per point */
    (void)fa_loop_freq_ss(&W->fr_in, &W->cut_in);
    (void)fa_loop_freq_ss(&W->fr_out, &W->cut_out);
    (void)fa_loop_freq_ss(&W->fr_io, &W->io);
    (void)fa_loop_freq_ss(&W->fr_vp, &W->io_vp);
    (void)fa_loop_freq_ss(&W->fr_vm, &W->io_vm);
    /* standard: V ± h in the plant's θm' row */
    double dv = arm->motor.V / arm->motor.J * hv;
    for (int v = 0; v < 2; v++) {
        W->std_v[v] = W->std;
        W->std_v[v].A[1 * W->std.nx + 1] = W->std.A[1 * W->std.nx + 1] + (v == 0 ? -dv : dv);
    }
    (void)fa_an_standard_freq(&W->std, &W->fr_std[0]);
    (void)fa_an_standard_freq(&W->std_v[0], &W->fr_std[1]);
    (void)fa_an_standard_freq(&W->std_v[1], &W->fr_std[2]);
    return 0;
}

/* loop_inner.csv, loop_outer.csv: the loop gains at the two breaks, and their margins */
static int fa__an_write_loop_gains(fa__work *W, const char *dir, char *err, size_t errlen)
{
    const char *lg[2] = {"loop_inner.csv", "loop_outer.csv"};
    for (int b = 0; b < 2; b++) {
        const fa_loop_ss *ss = b ? &W->cut_out : &W->cut_in;
        const fa_loop_freq *fr = b ? &W->fr_out : &W->fr_in;
        const double *w = b ? W->w_out : W->w_in;
        double complex *L = b ? W->L_out : W->L_in;
        FILE *f = open_in(dir, lg[b], err, errlen);
        if (!f) return -1;
        fprintf(f, "omega_rad_s,mag_db,phase_deg\n");
        double ph = 0.0;
        for (int k = 0; k < NW; k++) {
            if (fr->Hs ? fa_an_loop_gain_fr(fr, w[k], &L[k]) : fa_an_loop_gain(ss, w[k], &L[k])) L[k] = NAN;
            ph = unwrap(ph, L[k], k == 0);
            fprintf(f, "%.8g,%.8g,%.8g\n", w[k], db(L[k]), ph);
        }
        if (close_file(f, dir, lg[b], err, errlen)) return -1;
    }
    fa_an_margins_from_curve(W->w_in, W->L_in, NW, &W->mg[0]);
    fa_an_margins_from_curve(W->w_out, W->L_out, NW, &W->mg[1]);
    return 0;
}

/* closed_loop.csv: the tip's responses to the reference and the disturbances */
static int fa__an_write_closed_loop(const fa__work *W, const char *dir, char *err, size_t errlen)
{
    FILE *f = open_in(dir, "closed_loop.csv", err, errlen);
    if (!f) return -1;
    fprintf(f, "omega_rad_s,ref_db,ref_phase_deg,motor_dist_db,tip_dist_db,friction_db,noise_db\n");
    double ph = 0.0;
    for (int k = 0; k < NW; k++) {
        double complex H[FA_LOUT_N * FA_LIN_N_IN];
        if (fa__an_freq(&W->fr_io, &W->io, W->w_out[k], ~0UL, H)) continue;
        const double complex *t = H + FA_LOUT_TIP * FA_LIN_N_IN;
        ph = unwrap(ph, t[FA_LIN_REF], k == 0);
        fprintf(f, "%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g\n", W->w_out[k], db(t[FA_LIN_REF]), ph, db(t[FA_LIN_MOTOR_DIST]),
                db(t[FA_LIN_TIP_DIST]), db(t[FA_LIN_FRICTION]), db(t[FA_LIN_NOISE]));
    }
    return close_file(f, dir, "closed_loop.csv", err, errlen);
}

/* snr.csv: §2.2, the nested loops against the standard one */
static int fa__an_write_snr(const fa__work *W, const fa_arm *arm, const char *dir, char *err, size_t errlen)
{
    const double hv = fa__an_hv;
    FILE *f = open_in(dir, "snr.csv", err, errlen);
    if (!f) return -1;
    fprintf(f, "omega_rad_s,nested_snr_db,standard_snr_db,nested_sv_db,standard_sv_db\n");
    for (int k = 0; k < NW; k++) {
        double w = W->w_out[k];
        double complex H[FA_LOUT_N * FA_LIN_N_IN], Hp[FA_LOUT_N * FA_LIN_N_IN], Hm[FA_LOUT_N * FA_LIN_N_IN];
        const unsigned long ref_col = 1UL << FA_LIN_REF;
        if (fa__an_freq(&W->fr_io, &W->io, w, ref_col | 1UL << FA_LIN_FRICTION, H) ||
            fa__an_freq(&W->fr_vp, &W->io_vp, w, ref_col, Hp) || fa__an_freq(&W->fr_vm, &W->io_vm, w, ref_col, Hm))
            continue;
        double complex ref = H[FA_LIN_REF], eps = -H[FA_LIN_FRICTION] * arm->motor.K;   /* ε: a current [A] */
        double complex sv = (Hp[FA_LIN_REF] - Hm[FA_LIN_REF]) / (2.0 * hv * ref);
        double complex sr, se, srp, sep, srm, sem;
        fa__an_std(W, 0, w, &sr, &se);
        fa__an_std(W, 1, w, &srp, &sep);   /* standard: V - h in the plant's θm' row */
        fa__an_std(W, 2, w, &srm, &sem);   /* V + h */
        double complex svs = (srp - srm) / (2.0 * hv * sr);
        fprintf(f, "%.8g,%.8g,%.8g,%.8g,%.8g\n", w, db(ref / eps), db(sr / se), db(sv), db(svs));
    }
    return close_file(f, dir, "snr.csv", err, errlen);
}

/* seven.csv: §7's indices among schemes 1-3 */
static int fa__an_write_seven(const fa__work *W, const char *dir, char *err, size_t errlen)
{
    FILE *f = open_in(dir, "seven.csv", err, errlen);
    if (!f) return -1;
    fprintf(f, "omega_rad_s,rho21,rho31,rho32,tau21,tau31,tau32,lambda21,lambda31,lambda32,tau21_open\n");
    for (int k = 0; k < NW; k++) {
        fa_an_seven_point p;
        fa_an_seven_eval(&W->seven, W->w7[k], &p);
        fprintf(f, "%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g\n", W->w7[k], cabs(p.rho21), cabs(p.rho31),
                cabs(p.rho32), cabs(p.tau21), cabs(p.tau31), cabs(p.tau32), cabs(p.lam21), cabs(p.lam31), cabs(p.lam32),
                cabs(p.tau21_open));
    }
    return close_file(f, dir, "seven.csv", err, errlen);
}

/* polezero.csv: the poles and zeros of the loop, the inner loop and the arm */
static int fa__an_write_polezero(fa__work *W, const char *dir, char *err, size_t errlen)
{
    const fa_design *d = &W->seven.d;
    W->nzl = fa_loop_ss_zeros(&W->io, FA_LOUT_TIP, FA_LIN_REF, W->zl);
    W->nzi = fa_loop_ss_zeros(&W->io_in, FA_LOUT_MOTOR, FA_LIN_REF, W->zi);
    FILE *f = open_in(dir, "polezero.csv", err, errlen);
    if (!f) return -1;
    fprintf(f, "set,kind,re,im\n");
    for (int i = 0; i < W->m.nz; i++) fprintf(f, "loop,pole,%.10g,%.10g\n", creal(W->m.eig[i]), cimag(W->m.eig[i]));
    for (int i = 0; i < W->nzl; i++) fprintf(f, "loop,zero,%.10g,%.10g\n", creal(W->zl[i]), cimag(W->zl[i]));
    for (int i = 0; i < W->m.nzi; i++) fprintf(f, "inner,pole,%.10g,%.10g\n", creal(W->m.eig_inner[i]), cimag(W->m.eig_inner[i]));
    for (int i = 0; i < W->nzi; i++) fprintf(f, "inner,zero,%.10g,%.10g\n", creal(W->zi[i]), cimag(W->zi[i]));
    for (int i = 0; i < d->n_poles; i++) fprintf(f, "arm,pole,%.10g,%.10g\n", creal(d->poles[i]), cimag(d->poles[i]));
    for (int i = 0; i < d->n_zeros; i++) fprintf(f, "arm,zero,%.10g,%.10g\n", creal(d->zeros[i]), cimag(d->zeros[i]));
    return close_file(f, dir, "polezero.csv", err, errlen);
}

/* shaper.csv: input shapers on the arm's modes (up to 3, convolved): residual vibration of
 * each mode against the error in its frequency */
static int fa__an_write_shaper(fa__work *W, const char *dir, char *err, size_t errlen)
{
    const fa_design *d = &W->seven.d;
    fa_shaper_coeffs *shp = W->shp;
    int nmodes = W->nmodes = d->n_modes < 3 ? d->n_modes : 3;
    memset(W->shp, 0, sizeof W->shp);
    for (int kind = FA_SHAPER_ZV; kind <= FA_SHAPER_EI; kind++) {
        fa_shaper_coeffs one, acc;
        acc.n = 0;
        for (int i = 0; i < nmodes; i++) {
            if (fa_shaper_design(&one, (fa_shaper_kind)kind, d->omega[i], fmax(0.0, d->zeta[i])) ||
                fa_shaper_convolve(&acc, &one, &shp[kind])) { shp[kind].n = 0; break; }
            acc = shp[kind];
        }
    }
    FILE *f = open_in(dir, "shaper.csv", err, errlen);
    if (!f) return -1;
    fprintf(f, "frequency_ratio");
    for (int i = 0; i < nmodes; i++) fprintf(f, ",zv_mode%d,zvd_mode%d,ei_mode%d", i + 1, i + 1, i + 1);
    fprintf(f, "\n");
    for (int k = 0; k <= 200; k++) {
        double r = 0.5 + k * 0.005;
        fprintf(f, "%.4f", r);
        for (int i = 0; i < nmodes; i++)
            for (int kind = FA_SHAPER_ZV; kind <= FA_SHAPER_EI; kind++)
                fprintf(f, ",%.8g", fa_shaper_residual(&shp[kind], r * d->omega[i], fmax(0.0, d->zeta[i])));
        fprintf(f, "\n");
    }
    return close_file(f, dir, "shaper.csv", err, errlen);
}

/* labels.gp: labels and margins for the plot script */
static int fa__an_write_labels(const fa_config *c, const fa__work *W, const char *dir, char *err, size_t errlen)
{
    const fa_an_margins *mg = W->mg;
    FILE *f = open_in(dir, "labels.gp", err, errlen);
    if (!f) return -1;
    const char *base = strrchr(c->path, '/');
    base = base ? base + 1 : c->path;
    fprintf(f, "config_name = ");
    gp_string(f, base);
    fprintf(f, "\nT_inner_ms = %.6g\nT_outer_ms = %.6g\nn_modes = %d\n", 1e3 * W->Ti, 1e3 * W->To, W->nmodes);
    for (int b = 0; b < 2; b++) {
        const char *nm = b ? "outer" : "inner";
        fprintf(f, "%s_gm_db = %.8g\n%s_gm_w = %.8g\n%s_pm_deg = %.8g\n%s_pm_w = %.8g\n", nm,
                isfinite(mg[b].gm_db) ? mg[b].gm_db : 0.0, nm, isfinite(mg[b].gm_omega) ? mg[b].gm_omega : 0.0, nm,
                isfinite(mg[b].pm_deg) ? mg[b].pm_deg : 0.0, nm, isfinite(mg[b].pm_omega) ? mg[b].pm_omega : 0.0);
        fprintf(f, "%s_has_gm = %d\n%s_has_pm = %d\n", nm, isfinite(mg[b].gm_db), nm, isfinite(mg[b].pm_deg));
    }
    return close_file(f, dir, "labels.gp", err, errlen);
}

/* analysis.json: the loops' poles and zeros, the margins and the standard loop */
static void fa__an_json_loops(FILE *f, const fa_config *c, const fa_controllers *ctl, const fa__work *W, int n)
{
    const fa_design *d = &W->seven.d;
    fprintf(f, "{\n  \"config\": ");
    json_string(f, c->path);
    fprintf(f, ",\n  \"masses\": %d,\n  \"scheme\": %d,\n  \"T_inner_s\": %.10g,\n  \"T_outer_s\": %.10g,\n", n,
            ctl->outer.scheme, W->Ti, W->To);
    fprintf(f, "  \"loop\": {\"states\": %d, \"spectral_radius\": ", W->m.nz);
    json_num(f, W->m.rho);
    fprintf(f, ", \"stable\": %s, \"poles_z\": ", W->m.rho < 1.0 ? "true" : "false");
    json_poles(f, W->m.eig, W->m.nz);
    fprintf(f, ", \"tip_ref_zeros_z\": ");
    json_poles(f, W->zl, W->nzl);
    fprintf(f, "},\n  \"inner_loop\": {\"states\": %d, \"spectral_radius\": ", W->m.nzi);
    json_num(f, W->m.rho_inner);
    fprintf(f, ", \"poles_z\": ");
    json_poles(f, W->m.eig_inner, W->m.nzi);
    fprintf(f, ", \"zeros_z\": ");
    json_poles(f, W->zi, W->nzi);
    fprintf(f, "},\n  \"arm\": {\"poles_s\": ");
    json_poles(f, d->poles, d->n_poles);
    fprintf(f, ", \"tip_zeros_s\": ");
    json_poles(f, d->zeros, d->n_zeros);
    fprintf(f, "},\n  \"margins\": {\n");
    /* named as analysis/breaks.h; the whole loop at the current is the model's alone */
    json_margins(f, "current_inner_loop_alone", &W->mg[0], NULL, 0);
    json_margins(f, "theta_mr", &W->mg[1], &W->m.margins[FA_BREAK_THETA_MR], 0);
    fa_an_margins none = {INFINITY, NAN, INFINITY, NAN};
    json_margins(f, "current_whole_loop", &none, &W->m.margins[FA_BREAK_CURRENT], 1);
    fprintf(f, "  },\n  \"standard_loop\": {\"kc1_A_per_rad\": ");
    json_num(f, W->std.kc1);
    fprintf(f, ", \"lqr_tip_weight\": ");
    json_num(f, W->std.q);
    fprintf(f, ", \"K\": [");
    for (int i = 0; i < W->std.nx; i++) { fputs(i ? ", " : "", f); json_num(f, W->std.K[i]); }
    fprintf(f, "], \"poles_s\": ");
    json_poles(f, W->std.poles, W->std.nx);
    fprintf(f, ", \"slowest_pole_target_rad_s\": ");
    json_num(f, W->target);
}

/* analysis.json: §7's designs and indices */
static void fa__an_json_seven(FILE *f, const fa__work *W, int n)
{
    fprintf(f, "},\n  \"section7\": {\n    \"note\": ");
    json_string(f, W->seven.note);
    fprintf(f, ",\n    \"dominant_pole_s\": [");
    json_num(f, creal(W->seven.dom));
    fputs(", ", f);
    json_num(f, cimag(W->seven.dom));
    fprintf(f, "],\n    \"R1_num\": ");
    json_poly(f, &W->seven.R1.num);
    fprintf(f, ", \"R1_den\": ");
    json_poly(f, &W->seven.R1.den);
    fprintf(f, ",\n    \"R2_num\": ");
    json_poly(f, &W->seven.R2.num);
    fprintf(f, ", \"R2_den\": ");
    json_poly(f, &W->seven.R2.den);
    fprintf(f, ",\n    \"lambda\": [");
    for (int i = 0; i < 2 * n; i++) { fputs(i ? ", " : "", f); json_num(f, W->seven.lambda[i]); }
    fprintf(f, "],\n");
    for (int k = 0; k < 3; k++) {
        fprintf(f, "    \"poles_scheme%d_s\": ", k + 1);
        json_poles(f, W->seven.poles[k], W->seven.np[k]);
        fprintf(f, ",\n");
    }
    /* the indices at low and high frequency, and how far τ is from ρ and λ21 from ρ21 */
    fa_an_seven_point lo, hi, p;
    fa_an_seven_eval(&W->seven, 0.1 * W->w1, &lo);
    fa_an_seven_eval(&W->seven, 30.0 * W->wmax, &hi);
    double dtau = 0.0, dlam = 0.0;
    for (int k = 0; k < NW; k++) {
        fa_an_seven_eval(&W->seven, W->w7[k], &p);
        dtau = fmax(dtau, cabs(p.tau21 - p.rho21) / cabs(p.rho21));
        dtau = fmax(dtau, cabs(p.tau31 - p.rho31) / cabs(p.rho31));
        dtau = fmax(dtau, cabs(p.tau32 - p.rho32) / cabs(p.rho32));
        dlam = fmax(dlam, cabs(p.lam21 - p.rho21) / cabs(p.rho21));
    }
    const char *nm[5] = {"rho21", "rho31", "rho32", "lambda31", "lambda32"};
    double complex vl[5] = {lo.rho21, lo.rho31, lo.rho32, lo.lam31, lo.lam32};
    double complex vh[5] = {hi.rho21, hi.rho31, hi.rho32, hi.lam31, hi.lam32};
    fprintf(f, "    \"low_omega_rad_s\": %.6g, \"high_omega_rad_s\": %.6g,\n", 0.1 * W->w1, 30.0 * W->wmax);
    for (int k = 0; k < 5; k++) {
        fprintf(f, "    \"%s\": {\"low\": ", nm[k]);
        json_num(f, cabs(vl[k]));
        fprintf(f, ", \"high\": ");
        json_num(f, cabs(vh[k]));
        fprintf(f, "},\n");
    }
    fprintf(f, "    \"max_rel_tau_minus_rho\": ");
    json_num(f, dtau);
    fprintf(f, ", \"max_rel_lambda21_minus_rho21\": ");
    json_num(f, dlam);
    fprintf(f, "\n  },\n");
}

/* analysis.json: the shapers, and the list of files */
static void fa__an_json_shapers(FILE *f, const fa__work *W)
{
    const fa_design *d = &W->seven.d;
    fprintf(f, "  \"shapers\": {\"modes\": %d", W->nmodes);
    static const char *const sk[4] = {"", "zv", "zvd", "ei"};
    for (int kind = FA_SHAPER_ZV; kind <= FA_SHAPER_EI; kind++) {
        fprintf(f, ",\n    \"%s\": {\"impulses\": %d, \"duration_s\": ", sk[kind], W->shp[kind].n);
        json_num(f, fa_shaper_duration(&W->shp[kind]));
        fprintf(f, ", \"residual_at_0.8_1.0_1.2\": [");
        for (int i = 0; i < W->nmodes; i++)
            for (int e = 0; e < 3; e++) {
                fputs(i || e ? ", " : "", f);
                json_num(f, fa_shaper_residual(&W->shp[kind], (0.8 + 0.2 * e) * d->omega[i], fmax(0.0, d->zeta[i])));
            }
        fputs("]}", f);
    }
    fprintf(f, "\n  },\n");
    fprintf(f, "  \"files\": [\"loop_inner.csv\", \"loop_outer.csv\", \"closed_loop.csv\", \"polezero.csv\", \"snr.csv\", "
               "\"seven.csv\", \"shaper.csv\", \"labels.gp\"]\n}\n");
}

static int fa__an_write_json(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, const fa__work *W,
                             const char *dir, char *err, size_t errlen)
{
    FILE *f = open_in(dir, "analysis.json", err, errlen);
    if (!f) return -1;
    fa__an_json_loops(f, c, ctl, W, arm->beam.n);
    fa__an_json_seven(f, W, arm->beam.n);
    fa__an_json_shapers(f, W);
    return close_file(f, dir, "analysis.json", err, errlen);
}

int fa_analysis_write(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, const char *dir, char *err,
                      size_t errlen)
{
    if (c->exp_kind != FA_EXP_TIP_TRAJECTORY)
        return fa_config_error_at(c, "experiment", "type", err, errlen,
                                  "analyze needs a tip-trajectory experiment (the outer loop and the free tip)");
    if (c->scheme_type == FA_SCHEME_STANDARD)
        return fa_config_error_at(c, "scheme", "type", err, errlen,
                                  "analyze studies the nested loops (the inner break, M(z), §2.2 against a standard "
                                  "loop and §7 among schemes 1-3); [scheme] type = standard has no inner loop: "
                                  "`design` prints its loop model (eigenvalues, margins at the current)");
    fa__work *W = calloc(1, sizeof *W);
    fa__out_failed = 0;
    if (!W) return fa_errf(err, errlen, "analyze: out of memory");
    /* every file goes whole or not at all (close_file); the first failure stops the rest */
    int rc = fa__an_models(c, arm, ctl, W, err, errlen) || fa__an_write_loop_gains(W, dir, err, errlen) ||
             fa__an_write_closed_loop(W, dir, err, errlen) || fa__an_write_snr(W, arm, dir, err, errlen) ||
             fa__an_write_seven(W, dir, err, errlen) || fa__an_write_polezero(W, dir, err, errlen) ||
             fa__an_write_shaper(W, dir, err, errlen) || fa__an_write_labels(c, W, dir, err, errlen) ||
             fa__an_write_json(c, arm, ctl, W, dir, err, errlen)
                 ? -1
                 : 0;
    if (rc && fa__out_failed) rc = -2;
    fa__an_free(W);
    free(W);
    return rc;
}

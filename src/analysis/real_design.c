/* SPDX-License-Identifier: GPL-3.0-or-later */
/* real_design.c - see real_design.h */
#include "analysis/real_design.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_multimin.h>
#include <gsl/gsl_multiroots.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/loop_model.h"
#include "base/errmsg.h"
#include "design/lqr.h"
#include "design/schemes.h"
#include "flexarm/state_feedback.h"
#include "sim/sim.h"
#include "sim/sim_config.h"
#include "base/numeric.h"

#define NZ FA_LOOP_MAX_STATE
#define NG (2 * FA_MAX_MASSES)

/* The real loop of scheme 3 as an affine function of Λ: cut at θmr, z+ = A z + B w,
 * w = θmr = (C0 + Σ λk Ck) z (D = 0: the sample is taken before the command), and the cost
 * of one outer period Σ_k ∫ x'Wx + R2 θm² = [z; w]' Ql [z; w]. */
typedef struct {
    int nz, ng;
    double A[NZ * NZ], B[NZ];
    double C0[NZ], Ck[NG][NZ];
    double Ql[(NZ + 1) * (NZ + 1)];
    double X0[NZ * NZ];              /* initial-state covariance: unit on the plant's states */
    int evals;
    double sum_l1;                   /* ΣΛ1 held (fa__hold_static) */
    /* work */
    double Acl[NZ * NZ], Q[NZ * NZ], P[NZ * NZ], Ak[NZ * NZ], T1[NZ * NZ], T2[NZ * NZ], At[NZ * NZ], S[NZ * NZ];
} fa__lqr_problem;

static void fa__mm(int n, const double *X, const double *Y, double *Z)   /* Z = X Y, n x n */
{
    for (int i = 0; i < n; i++) {
        double *zr = Z + i * n;
        for (int j = 0; j < n; j++) zr[j] = 0.0;
        for (int l = 0; l < n; l++) {
            double x = X[i * n + l];
            if (x == 0.0) continue;
            const double *yr = Y + l * n;
            for (int j = 0; j < n; j++) zr[j] += x * yr[j];
        }
    }
}

static double fa__rho(int n, const double *A)
{
    static gsl_matrix *M;
    static gsl_vector_complex *e;
    static gsl_eigen_nonsymm_workspace *w;
    static int nw;
    if (nw != n) {
        if (M) { gsl_matrix_free(M); gsl_vector_complex_free(e); gsl_eigen_nonsymm_free(w); }
        M = gsl_matrix_alloc((size_t)n, (size_t)n);
        e = gsl_vector_complex_alloc((size_t)n);
        w = gsl_eigen_nonsymm_alloc((size_t)n);
        nw = n;
    }
    memcpy(M->data, A, sizeof(double) * (size_t)(n * n));
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = fa_gsl_eigen_nonsymm(M, e, w);
    gsl_set_error_handler(old);
    if (st != GSL_SUCCESS) return NAN;
    double r = 0.0;
    for (int i = 0; i < n; i++) r = fmax(r, gsl_complex_abs(gsl_vector_complex_get(e, (size_t)i)));
    return r;
}

/* Acl for the gains lam; returns its spectral radius */
static double fa__closed(fa__lqr_problem *p, const double *lam, double *G)
{
    int n = p->nz;
    for (int j = 0; j < n; j++) {
        double g = p->C0[j];
        for (int k = 0; k < p->ng; k++) g += lam[k] * p->Ck[k][j];
        G[j] = g;
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) p->Acl[i * n + j] = p->A[i * n + j] + p->B[i] * G[j];
    return fa__rho(n, p->Acl);
}

/* X = Σ_k (M')^k Y M^k (Smith doubling, in place: X holds Y on entry); 0, or -1 when it diverges */
static int fa__stein(fa__lqr_problem *p, const double *M, double *X)
{
    int n = p->nz;
    memcpy(p->Ak, M, sizeof(double) * (size_t)(n * n));
    for (int it = 0; it < 64; it++) {
        /* X += Ak' X Ak; Ak = Ak Ak */
        fa__mm(n, X, p->Ak, p->T1);
        double inc = 0.0, pn = 0.0;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double s = 0.0;
                for (int l = 0; l < n; l++) s += p->Ak[l * n + i] * p->T1[l * n + j];
                p->T2[i * n + j] = s;
            }
        for (int i = 0; i < n * n; i++) {
            X[i] += p->T2[i];
            inc = fmax(inc, fabs(p->T2[i]));
            pn = fmax(pn, fabs(X[i]));
        }
        if (!isfinite(pn)) return -1;
        if (inc <= 1e-15 * pn) break;
        fa__mm(n, p->Ak, p->Ak, p->T1);
        memcpy(p->Ak, p->T1, sizeof(double) * (size_t)(n * n));
    }
    return 0;
}

/* trace(P X0), P = Σ Acl'^k Q Acl^k; INFINITY when unstable.  grad (NULL: not wanted): dJ/dΛ,
 * from S = Σ Acl^k X0 Acl'^k: dJ/dG = 2 (Ql_wz + Ql_ww G + B' P Acl) S, dG/dλk = Ck */
static double fa__cost_grad(fa__lqr_problem *p, const double *lam, double *rho_out, double *grad)
{
    int n = p->nz, m = n + 1;
    double G[NZ];
    p->evals++;
    double rho = fa__closed(p, lam, G);
    if (rho_out) *rho_out = rho;
    if (!(rho < 1.0)) return INFINITY;
    /* Q = [I; G]' Ql [I; G] */
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double q = p->Ql[i * m + j] + G[i] * p->Ql[n * m + j] + p->Ql[i * m + n] * G[j] + G[i] * p->Ql[n * m + n] * G[j];
            p->Q[i * n + j] = q;
        }
    memcpy(p->P, p->Q, sizeof(double) * (size_t)(n * n));
    if (fa__stein(p, p->Acl, p->P)) return INFINITY;
    double J = 0.0;
    for (int i = 0; i < n * n; i++) J += p->P[i] * p->X0[i];
    if (!grad) return J;
    /* S: the same sum on Acl' */
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) p->At[i * n + j] = p->Acl[j * n + i];
    memcpy(p->S, p->X0, sizeof(double) * (size_t)(n * n));
    if (fa__stein(p, p->At, p->S)) return INFINITY;
    double v[NZ], gG[NZ];
    /* v = Ql_wz + Ql_ww G + B' P Acl (a row) */
    for (int j = 0; j < n; j++) {
        v[j] = p->Ql[n * m + j] + p->Ql[n * m + n] * G[j];
    }
    double bP[NZ];
    for (int l = 0; l < n; l++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += p->B[i] * p->P[i * n + l];
        bP[l] = s;
    }
    for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int l = 0; l < n; l++) s += bP[l] * p->Acl[l * n + j];
        v[j] += s;
    }
    for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += v[i] * p->S[i * n + j];
        gG[j] = 2.0 * s;
    }
    for (int k = 0; k < p->ng; k++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += gG[j] * p->Ck[k][j];
        grad[k] = s;
    }
    return J;
}

static double fa__cost(fa__lqr_problem *p, const double *lam, double *rho_out)
{
    return fa__cost_grad(p, lam, rho_out, NULL);
}

/* exp of a square matrix (row-major, N x N) */
static int fa__expm(int N, const double *M, double *E)
{
    gsl_matrix *a = gsl_matrix_alloc((size_t)N, (size_t)N), *e = gsl_matrix_alloc((size_t)N, (size_t)N);
    if (!a || !e) { if (a) gsl_matrix_free(a); if (e) gsl_matrix_free(e); return -1; }
    memcpy(a->data, M, sizeof(double) * (size_t)(N * N));
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = fa_gsl_expm(a, e);
    gsl_set_error_handler(old);
    memcpy(E, e->data, sizeof(double) * (size_t)(N * N));
    gsl_matrix_free(a);
    gsl_matrix_free(e);
    return st == GSL_SUCCESS ? 0 : -1;
}

static void fa__set_gains(const fa_config *c, fa_controllers *ctl, int n, const double *lam)
{
    fa_real l1[FLEXARM_MAX_MASSES], l2[FLEXARM_MAX_MASSES];
    for (int i = 0; i < n; i++) { l1[i] = (fa_real)lam[i]; l2[i] = (fa_real)lam[n + i]; }
    (void)fa_state_feedback_init(&ctl->outer.state_fb, n, l1, l2, (fa_real)c->outer_period);
}

/* Build the problem for scheme 3 (Λ about lambda0). 0 or -1. */
static int fa__lqr_setup(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl0, fa__lqr_problem *p,
                         char *err, size_t errlen)
{
    static fa_controllers ctl;
    static fa_loop_ss ss;
    static double steps[NZ * (FA_SIM_NX + 1) * (NZ + 1)];
    int n = ctl0->n_masses, nx = 0;
    double lam[NG];
    ctl = *ctl0;
    memset(p, 0, sizeof *p);
    p->ng = 2 * n;
    for (int k = -1; k < 2 * n; k++) {
        for (int i = 0; i < 2 * n; i++) lam[i] = i == k ? 1.0 : 0.0;
        fa__set_gains(c, &ctl, n, lam);
        if (fa_loop_model_cut_steps(c, arm, &ctl, &ss, steps, &nx, err, errlen))
            return -1;
        if (fabs(ss.D[0]) > 0.0) return fa_errf(err, errlen, "real design: θmr feeds through within a period");
        if (k < 0) {
            p->nz = ss.nz;
            memcpy(p->A, ss.A, sizeof(double) * (size_t)(ss.nz * ss.nz));
            memcpy(p->B, ss.B, sizeof(double) * (size_t)ss.nz);
            memcpy(p->C0, ss.C, sizeof(double) * (size_t)ss.nz);
        } else {
            for (int j = 0; j < ss.nz; j++) p->Ck[k][j] = ss.C[j] - p->C0[j];
        }
    }
    /* the steps do not depend on Λ (the gains enter only through w): recompute them at Λ = 0 */
    for (int i = 0; i < 2 * n; i++) lam[i] = 0.0;
    fa__set_gains(c, &ctl, n, lam);
    if (fa_loop_model_cut_steps(c, arm, &ctl, &ss, steps, &nx, err, errlen)) return -1;
    int nz = p->nz, m = nz + 1, r = nx + 1, ratio = ctl0->outer_ratio > 0 ? ctl0->outer_ratio : 1;
    /* the continuous plant x' = Ac x + bc i (what the loop model discretises) */
    fa_sim sim;
    fa_sim_opts so;
    char why[256];
    fa_config_sim_opts(c, &so);
    so.tip_noise_std = 0.0;
    so.encoder_cpr = 0.0;
    so.tip_perturb = 0.0;
    if (fa_sim_init(&sim, arm, &so, why, sizeof why)) return fa_errf(err, errlen, "real design: %s", why);
    double Ac[FA_SIM_NX * FA_SIM_NX], bc[FA_SIM_NX];
    fa_sim_linear_model(&sim, Ac, FA_SIM_NX, bc);
    int clamp = sim.clamp_tip;
    fa_sim_free(&sim);
    if (clamp) return fa_errf(err, errlen, "real design: a clamped tip has no tip to design for");
    /* Van Loan: F = [[Ac, bc K], [0, 0]], W = the eq. 58 weight on (θm, Θ, Θ'); over one inner
     * period h, ∫0^h [x; i]' W [x; i] dt = [x0; i]' Qd [x0; i], Qd = E22' E12 of
     * exp([[-F', W], [0, F]] h) */
    static double Mv[4 * (FA_SIM_NX + 1) * (FA_SIM_NX + 1)], Ev[4 * (FA_SIM_NX + 1) * (FA_SIM_NX + 1)];
    double F[(FA_SIM_NX + 1) * (FA_SIM_NX + 1)], W[(FA_SIM_NX + 1) * (FA_SIM_NX + 1)], Qd[(FA_SIM_NX + 1) * (FA_SIM_NX + 1)];
    memset(F, 0, sizeof F);
    memset(W, 0, sizeof W);
    for (int i = 0; i < nx; i++) {
        for (int j = 0; j < nx; j++) F[i * r + j] = Ac[i * FA_SIM_NX + j];
        F[i * r + nx] = bc[i] * arm->motor.K;
    }
    int m2 = 2 * n;
    for (int a = 0; a < m2; a++)
        for (int b = 0; b < m2; b++)
            W[(2 + a) * r + (2 + b)] = c->lqr_R1.rows == 1 ? (a == b ? c->lqr_R1.v[a] : 0.0) : c->lqr_R1.v[a * m2 + b];
    W[0] += c->lqr_R2;   /* eq. 58's R2 on the motor angle, the ideal design's input */
    double h = c->inner_period;
    int R2 = 2 * r;
    memset(Mv, 0, sizeof(double) * (size_t)(R2 * R2));
    for (int i = 0; i < r; i++)
        for (int j = 0; j < r; j++) {
            Mv[i * R2 + j] = -F[j * r + i] * h;
            Mv[i * R2 + r + j] = W[i * r + j] * h;
            Mv[(r + i) * R2 + r + j] = F[i * r + j] * h;
        }
    if (fa__expm(R2, Mv, Ev)) return fa_errf(err, errlen, "real design: the sampled cost's exponential failed");
    for (int i = 0; i < r; i++)
        for (int j = 0; j < r; j++) {
            double s = 0.0;
            for (int l = 0; l < r; l++) s += Ev[(r + l) * R2 + r + i] * Ev[l * R2 + r + j];
            Qd[i * r + j] = s;
        }
    for (int i = 0; i < r; i++)
        for (int j = i + 1; j < r; j++) Qd[i * r + j] = Qd[j * r + i] = 0.5 * (Qd[i * r + j] + Qd[j * r + i]);
    /* lifted: Ql = Σ_k S_k' Qd S_k, S_k = steps of inner period k (r x m) */
    memset(p->Ql, 0, sizeof p->Ql);
    for (int k = 0; k < ratio; k++) {
        const double *S = steps + (size_t)k * r * m;
        for (int a = 0; a < r; a++)
            for (int b = 0; b < r; b++) {
                double q = Qd[a * r + b];
                if (q == 0.0) continue;
                for (int i = 0; i < m; i++) {
                    double si = S[a * m + i] * q;
                    if (si == 0.0) continue;
                    for (int j = 0; j < m; j++) p->Ql[i * m + j] += si * S[b * m + j];
                }
            }
    }

    /* X0 = S0' S0 over the rows of (Θ, Θ'): unit covariance on the masses' state at the
     * period's start, the rest at rest (the ideal LQR's cost trace(P) is for the same) */
    for (int i = 0; i < nz; i++)
        for (int j = 0; j < nz; j++) {
            double s = 0.0;
            for (int a = 2; a < 2 + 2 * n; a++) s += steps[a * m + i] * steps[a * m + j];
            p->X0[i * nz + j] = s;
        }
    return 0;
}

/* ΣΛ1, the outer loop's static gain from a rigid tip error, held at the ideal design's:
 * the cost does not see the friction, which that gain holds the tip against */
static void fa__hold_static(const fa__lqr_problem *p, double *lam)
{
    int n = p->ng / 2;
    double s = 0.0;
    for (int i = 0; i < n; i++) s += lam[i];
    for (int i = 0; i < n; i++) lam[i] += (p->sum_l1 - s) / n;
}

typedef struct {
    fa__lqr_problem *p;
    const double *lam0, *scale;
    int phase;                       /* 1: minimise the spectral radius; 2: the cost */
} fa__mm_ctx;

static double fa__nm_f(const gsl_vector *v, void *vp)
{
    fa__mm_ctx *x = vp;
    double lam[NG], rho = NAN;
    for (int k = 0; k < x->p->ng; k++) lam[k] = x->lam0[k] + x->scale[k] * gsl_vector_get(v, (size_t)k);
    if (x->phase == 2) fa__hold_static(x->p, lam);
    if (x->phase == 1) {
        double G[NZ];
        x->p->evals++;
        rho = fa__closed(x->p, lam, G);
        return isfinite(rho) ? rho : 1e30;
    }
    double J = fa__cost(x->p, lam, &rho);
    if (!isfinite(J)) return 1e30 * (1.0 + (isfinite(rho) ? rho : 1.0));
    return J;
}

/* Nelder-Mead from lam (in place), phase 1 or 2; returns the final value */
static double fa__nm(fa__lqr_problem *p, double *lam, int phase, int max_iter, double stop_below)
{
    int ng = p->ng;
    double lam0[NG], scale[NG], amax = 0.0;
    for (int k = 0; k < ng; k++) { lam0[k] = lam[k]; amax = fmax(amax, fabs(lam[k])); }
    for (int k = 0; k < ng; k++) scale[k] = fmax(fabs(lam[k]), 1e-3 * (amax > 0.0 ? amax : 1.0));
    fa__mm_ctx x = {p, lam0, scale, phase};
    gsl_multimin_function fn = {fa__nm_f, (size_t)ng, &x};
    gsl_vector *v = gsl_vector_calloc((size_t)ng), *st = gsl_vector_alloc((size_t)ng);
    gsl_vector_set_all(st, 0.2);
    gsl_multimin_fminimizer *s = gsl_multimin_fminimizer_alloc(gsl_multimin_fminimizer_nmsimplex2, (size_t)ng);
    gsl_multimin_fminimizer_set(s, &fn, v, st);
    double best = s->fval;
    for (int it = 0; it < max_iter; it++) {
        if (gsl_multimin_fminimizer_iterate(s) != GSL_SUCCESS) break;
        best = s->fval;
        if (best < stop_below) break;
        if (gsl_multimin_test_size(gsl_multimin_fminimizer_size(s), 1e-7) == GSL_SUCCESS) break;
    }
    for (int k = 0; k < ng; k++) lam[k] = lam0[k] + scale[k] * gsl_vector_get(s->x, (size_t)k);
    if (phase == 2) fa__hold_static(p, lam);
    gsl_multimin_fminimizer_free(s);
    gsl_vector_free(st);
    gsl_vector_free(v);
    return best;
}

/* phase 2 by BFGS on the analytic gradient: x -> Λ = lam0 + scale x, ΣΛ1 held (a projection,
 * so the gradient is projected the same way) */
static void fa__lam_of_x(const fa__mm_ctx *x, const gsl_vector *v, double *lam)
{
    for (int k = 0; k < x->p->ng; k++) lam[k] = x->lam0[k] + x->scale[k] * gsl_vector_get(v, (size_t)k);
    fa__hold_static(x->p, lam);
}

static void fa__bfgs_fdf(const gsl_vector *v, void *vp, double *f, gsl_vector *df)
{
    fa__mm_ctx *x = vp;
    int ng = x->p->ng, n = ng / 2;
    double lam[NG], g[NG], rho = NAN;
    fa__lam_of_x(x, v, lam);
    double J = fa__cost_grad(x->p, lam, &rho, df ? g : NULL);
    if (!isfinite(J)) {
        if (f) *f = 1e30 * (1.0 + (isfinite(rho) ? rho : 1.0));
        if (df) gsl_vector_set_zero(df);
        return;
    }
    if (f) *f = J;
    if (df) {
        double mean = 0.0;
        for (int k = 0; k < n; k++) mean += g[k] / n;
        for (int k = 0; k < ng; k++) gsl_vector_set(df, (size_t)k, x->scale[k] * (k < n ? g[k] - mean : g[k]));
    }
}

static double fa__bfgs_f(const gsl_vector *v, void *vp)
{
    double f = 0.0;
    fa__bfgs_fdf(v, vp, &f, NULL);
    return f;
}

static void fa__bfgs_df(const gsl_vector *v, void *vp, gsl_vector *df)
{
    double f = 0.0;
    fa__bfgs_fdf(v, vp, &f, df);
}

/* BFGS from lam (in place, ΣΛ1 held at p->sum_l1); returns the final cost and *conv: 1 when the
 * projected gradient fell below 1e-8 of the cost (a stationary point) */
static double fa__bfgs(fa__lqr_problem *p, double *lam, int max_iter, int *conv)
{
    int ng = p->ng;
    double lam0[NG], scale[NG], amax = 0.0;
    for (int k = 0; k < ng; k++) { lam0[k] = lam[k]; amax = fmax(amax, fabs(lam[k])); }
    for (int k = 0; k < ng; k++) scale[k] = fmax(fabs(lam[k]), 1e-3 * (amax > 0.0 ? amax : 1.0));
    fa__mm_ctx x = {p, lam0, scale, 2};
    gsl_multimin_function_fdf fn = {fa__bfgs_f, fa__bfgs_df, fa__bfgs_fdf, (size_t)ng, &x};
    gsl_vector *v = gsl_vector_calloc((size_t)ng);
    gsl_multimin_fdfminimizer *s = gsl_multimin_fdfminimizer_alloc(gsl_multimin_fdfminimizer_vector_bfgs2, (size_t)ng);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    *conv = 0;
    double best = INFINITY;
    if (gsl_multimin_fdfminimizer_set(s, &fn, v, 0.01, 0.1) == GSL_SUCCESS && s->f < 1e29) {
        for (int it = 0; it < max_iter; it++) {
            int st = gsl_multimin_fdfminimizer_iterate(s);
            if (gsl_multimin_test_gradient(s->gradient, 1e-8 * fabs(s->f)) == GSL_SUCCESS) { *conv = 1; break; }
            if (st != GSL_SUCCESS) break;
        }
        best = s->f;
        fa__lam_of_x(&x, s->x, lam);
    }
    gsl_set_error_handler(old);
    gsl_multimin_fdfminimizer_free(s);
    gsl_vector_free(v);
    return best;
}

double fa_real_lqr_cost_grad(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, const double *lambda,
                             double *grad)
{
    static fa__lqr_problem p;
    if (fa__lqr_setup(c, arm, ctl, &p, NULL, 0)) return NAN;
    return fa__cost_grad(&p, lambda, NULL, grad);
}

double fa_real_lqr_cost(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, const double *lambda,
                        double *rho)
{
    static fa__lqr_problem p;
    if (fa__lqr_setup(c, arm, ctl, &p, NULL, 0)) return NAN;
    return fa__cost(&p, lambda, rho);
}

/* trace P of the ideal design on the ideal model (eq. 58 with the ideal inner loop) */
static double fa__ideal_cost(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl)
{
    int n = ctl->n_masses, m2 = 2 * n;
    double A[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES], B[FA_LQR_MAX_STATES], R1[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES];
    double K[FA_LQR_MAX_STATES], P[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES];
    (void)ctl;
    if (fa_scheme3_model(&arm->beam, A, B, NULL, 0)) return NAN;
    for (int a = 0; a < m2; a++)
        for (int b = 0; b < m2; b++)
            R1[a * m2 + b] = c->lqr_R1.rows == 1 ? (a == b ? c->lqr_R1.v[a] : 0.0) : c->lqr_R1.v[a * m2 + b];
    if (fa_lqr_solve(m2, 1, A, B, R1, &c->lqr_R2, K, P, NULL, NULL, NULL, 0)) return NAN;
    double t = 0.0;
    for (int i = 0; i < m2; i++) t += P[i * m2 + i];
    return t;
}

static int fa__real_lqr(const fa_config *c, const fa_arm *arm, fa_controllers *ctl, char *err, size_t errlen)
{
    static fa__lqr_problem p;
    int n = ctl->n_masses, ng = 2 * n;
    if (fa__lqr_setup(c, arm, ctl, &p, err, errlen)) return -1;
    double lam[NG], rho0 = NAN, rho = NAN;
    memcpy(ctl->lambda_ideal, ctl->lambda, sizeof(double) * (size_t)ng);
    memcpy(lam, ctl->lambda, sizeof(double) * (size_t)ng);
    double J0 = fa__cost(&p, lam, &rho0);
    ctl->real_cost_ideal = J0;
    ctl->real_cost_model = fa__ideal_cost(c, arm, ctl);
    ctl->real_rho_ideal = rho0;
    /* an ideal design unstable as it runs: first the least spectral radius, from it */
    if (!(rho0 < 1.0)) {
        for (int round = 0; round < 4; round++) {
            double r = fa__nm(&p, lam, 1, 400 * ng, 0.98);
            if (r < 0.98) break;
        }
    }
    double J = fa__cost(&p, lam, &rho);
    if (!isfinite(J))
        return fa_config_error_at(c, "scheme", "design_on", err, errlen,
                                  "[scheme] design_on = real: no Λ found that makes the loop as it runs stable "
                                  "(least spectral radius %.6f; the ideal design's %.6f)", rho, rho0), -1;
    /* ΣΛ1 held where phase 1 left it (the ideal design's when that was stable) */
    p.sum_l1 = 0.0;
    for (int i = 0; i < n; i++) p.sum_l1 += lam[i];
    /* the cost: BFGS on its analytic gradient, restarted (a fresh Hessian estimate) until the
     * gradient vanishes or a restart no longer improves it by 1e-9; Nelder-Mead, restarted so,
     * from where BFGS stopped when it did not reach a stationary point */
    int conv = 0;
    for (int round = 0; round < 4; round++) {
        double lb[NG];
        memcpy(lb, lam, sizeof lb);
        double Jn = fa__bfgs(&p, lb, 200 * ng, &conv);
        int better = Jn < J;
        if (better) memcpy(lam, lb, sizeof lb);
        int done = conv || !(Jn < J * (1.0 - 1e-9));
        J = fmin(J, Jn);
        if (done) break;
    }
    for (int round = 0; !conv && round < 6; round++) {
        double Jn = fa__nm(&p, lam, 2, 500 * ng, -INFINITY);
        int done = !(Jn < J * (1.0 - 1e-9));
        J = fmin(J, Jn);
        if (done) break;
    }
    J = fa__cost(&p, lam, &rho);
    if (isfinite(J0) && !(J <= J0)) {   /* the minimiser keeps its best vertex: never worse than the start */
        memcpy(lam, ctl->lambda_ideal, sizeof(double) * (size_t)ng);
        J = fa__cost(&p, lam, &rho);
    }
    memcpy(ctl->lambda, lam, sizeof(double) * (size_t)ng);
    fa__set_gains(c, ctl, n, lam);
    /* the printed poles of the outer loop on the ideal inner loop: those of the real Λ */
    double Ai[FA_LQR_MAX_STATES * FA_LQR_MAX_STATES], Bi[FA_LQR_MAX_STATES];
    double complex poles[FA_LQR_MAX_STATES];
    if (fa_scheme3_model(&arm->beam, Ai, Bi, NULL, 0) == 0 && fa_state_fb_poles(ng, 1, Ai, Bi, lam, poles, NULL, 0) == 0) {
        ctl->n_cl_poles = 0;
        for (int i = 0; i < ng && i < FA_POLY_MAX; i++) {
            ctl->cl_pole_re[i] = creal(poles[i]);
            ctl->cl_pole_im[i] = cimag(poles[i]);
            ctl->n_cl_poles++;
        }
    }
    ctl->real_method = 1;
    snprintf(ctl->real_how, sizeof ctl->real_how, "%s", rho0 < 1.0 ? "oflqr" : "oflqr-2phase");
    ctl->real_cost = J;
    ctl->real_rho = rho;
    ctl->real_evals = p.evals;
    snprintf(ctl->real_note, sizeof ctl->real_note,
             "output-feedback LQR on the loop as it runs (%d states, %d of them fed back through Λ), %s from the ideal Λ, "
             "%d cost evaluations", p.nz, ng,
             rho0 < 1.0 ? (conv ? "BFGS on the analytic gradient" : "BFGS and Nelder-Mead")
                        : (conv ? "least spectral radius (Nelder-Mead), then BFGS on the analytic gradient"
                                : "least spectral radius, then BFGS and Nelder-Mead"), p.evals);
    return 0;
}

/* ---------- pole placement on the loop as it runs (schemes 1, 2) ---------- */

typedef struct {
    const fa_config *c;
    const fa_arm *arm;
    fa_controllers *ctl;           /* its outer loop is rewritten at every evaluation */
    int nn, k, nc;                 /* numerator degree, free denominator degree, coefficients of R */
    int npre;                      /* scheme 2: C(s)'s numerator coefficients set free (0: C as designed) */
    fa_poly pre0;                  /* C(s)'s numerator as designed (r(s), whose roots are the fixed poles) */
    double coef0[2 * FA_POLY_MAX + 2], scale[2 * FA_POLY_MAX + 2];
    int nreq;                      /* requested poles (one of each pair) */
    int nfix;                      /* of them, the last nfix are scheme 2's fixed poles (npre > 0) */
    double complex zreq[2 * FA_POLY_MAX];
    double dnorm[2 * FA_POLY_MAX]; /* |det(z I - Φ)| at the start, per requested pole */
    int nz, failed;
    double resid;                  /* the solver's final residual (normalised as the equations) */
    double Phi[NZ * NZ];
} fa__pp_problem;

/* R(s) from the coefficients: r_0 .. r_nn over F(s) (1 + d_1 s + .. + d_k s^k) */
static fa_rat fa__pp_R(const fa__pp_problem *p, const double *coef)
{
    fa_rat R;
    double d[FA_POLY_MAX + 1];
    R.num = fa_poly_from_coeffs(coef, p->nn);
    d[0] = 1.0;
    for (int i = 1; i <= p->k; i++) d[i] = coef[p->nn + i];
    fa_poly rd = fa_poly_from_coeffs(d, p->k);
    R.den = fa_poly_mul(&p->ctl->pp.form.den_fixed, &rd);
    return R;
}

/* C(s)'s numerator from the coefficients after R's (the leading one as designed) */
static void fa__pp_pre(fa__pp_problem *p, const double *coef)
{
    p->ctl->pp_pre.num = p->pre0;
    for (int i = 0; i < p->npre; i++) p->ctl->pp_pre.num.c[i] = coef[p->nc + i];
}

/* Φ of the loop as it runs with the coefficients coef; 0 or -1 */
static int fa__pp_phi(fa__pp_problem *p, const double *coef)
{
    static fa_loop_ss ss;
    fa_rat R = fa__pp_R(p, coef);
    fa__pp_pre(p, coef);
    if (fa_scheme_pp_realise(p->c, p->ctl, &R, NULL, 0)) return -1;
    if (fa_loop_model_cut(p->c, p->arm, p->ctl, FA_BREAK_THETA_MR, 0, &ss, NULL, 0)) return -1;
    if (fabs(1.0 - ss.D[0]) < 1e-12) return -1;
    p->nz = ss.nz;
    for (int i = 0; i < ss.nz; i++)
        for (int j = 0; j < ss.nz; j++) p->Phi[i * ss.nz + j] = ss.A[i * ss.nz + j] + ss.B[i] * ss.C[j] / (1.0 - ss.D[0]);
    return 0;
}

/* det(z I - Φ) */
static double complex fa__det(int n, const double *Phi, double complex z)
{
    gsl_matrix_complex *M = gsl_matrix_complex_alloc((size_t)n, (size_t)n);
    gsl_permutation *pm = gsl_permutation_alloc((size_t)n);
    int sg = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double complex v = (i == j ? z : 0.0) - Phi[i * n + j];
            gsl_matrix_complex_set(M, (size_t)i, (size_t)j, gsl_complex_rect(creal(v), cimag(v)));
        }
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    gsl_linalg_complex_LU_decomp(M, pm, &sg);
    gsl_complex d = gsl_linalg_complex_LU_det(M, sg);
    gsl_set_error_handler(old);
    gsl_permutation_free(pm);
    gsl_matrix_complex_free(M);
    return GSL_REAL(d) + I * GSL_IMAG(d);
}

static int fa__pp_f(const gsl_vector *x, void *vp, gsl_vector *f)
{
    fa__pp_problem *p = vp;
    double coef[2 * FA_POLY_MAX + 2];
    for (int i = 0; i < p->nc + p->npre; i++) coef[i] = p->coef0[i] + p->scale[i] * gsl_vector_get(x, (size_t)i);
    if (fa__pp_phi(p, coef)) { p->failed = 1; return GSL_EDOM; }
    int e = 0;
    for (int r = 0; r < p->nreq; r++) {
        double complex d = fa__det(p->nz, p->Phi, p->zreq[r]) / p->dnorm[r];
        gsl_vector_set(f, (size_t)e++, creal(d));
        if (cimag(p->zreq[r]) != 0.0) gsl_vector_set(f, (size_t)e++, cimag(d));
    }
    return GSL_SUCCESS;
}

static int fa__trimmed_deg_pp(const fa_poly *q)
{
    int d = q->deg;
    double m = 0.0;
    for (int i = 0; i <= q->deg; i++) m = fmax(m, fabs(q->c[i]));
    while (d > 0 && fabs(q->c[d]) <= 1e-13 * m) d--;
    return d;
}

static int fa__cmp_mod_desc(const void *a, const void *b)
{
    double x = cabs(*(const double complex *)a), y = cabs(*(const double complex *)b);
    return x < y ? 1 : x > y ? -1 : 0;
}

/* Powell's hybrid method on the characteristic equations from coef0 (the unknowns: R's nc
 * coefficients and C's npre); coef: the result; returns the iterations */
static int fa__pp_solve(fa__pp_problem *p, double *coef)
{
    int nu = p->nc + p->npre;
    if (fa__pp_phi(p, p->coef0)) return -1;
    for (int r = 0; r < p->nreq; r++) {
        p->dnorm[r] = cabs(fa__det(p->nz, p->Phi, p->zreq[r]));
        if (!(p->dnorm[r] > 0.0) || !isfinite(p->dnorm[r])) p->dnorm[r] = 1.0;
    }
    gsl_multiroot_function fn = {fa__pp_f, (size_t)nu, p};
    gsl_vector *x = gsl_vector_calloc((size_t)nu);
    gsl_multiroot_fsolver *s = gsl_multiroot_fsolver_alloc(gsl_multiroot_fsolver_hybrids, (size_t)nu);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = gsl_multiroot_fsolver_set(s, &fn, x), it = 0;
    while (st == GSL_SUCCESS && it < 200) {
        it++;
        st = gsl_multiroot_fsolver_iterate(s);
        if (st != GSL_SUCCESS) break;
        if (gsl_multiroot_test_residual(s->f, 1e-13) == GSL_SUCCESS) break;
    }
    gsl_set_error_handler(old);
    for (int i = 0; i < nu; i++) coef[i] = p->coef0[i] + p->scale[i] * gsl_vector_get(s->x, (size_t)i);
    p->resid = st == GSL_SUCCESS || it > 0 ? gsl_blas_dnrm2(s->f) : INFINITY;
    if (!isfinite(p->resid)) p->resid = INFINITY;
    gsl_multiroot_fsolver_free(s);
    gsl_vector_free(x);
    return it;
}

/* the loop as it runs with coef: lm, the worst miss of the requested (and fixed) poles, and the
 * other eigenvalues sorted by |z| (descending); 0 or -1 */
static int fa__pp_check(fa__pp_problem *p, const double *coef, fa_loop_model *lm, double *miss, double complex *rest_z,
                        int *nrest, char *err, size_t errlen)
{
    const fa_config *c = p->c;
    fa_rat R = fa__pp_R(p, coef);
    fa__pp_pre(p, coef);
    if (fa_scheme_pp_realise(c, p->ctl, &R, err, errlen)) return -1;
    if (fa_loop_model_build(c, p->arm, p->ctl, lm, err, errlen)) return -1;
    /* each requested pole against the nearest eigenvalue, in s = ln z / T */
    int used[FA_LOOP_MAX_STATE] = {0};
    *miss = 0.0;
    for (int r = 0; r < p->nreq; r++) {
        double complex s0 = fa_loop_s_plane(p->zreq[r], lm->T_outer);
        for (int sgn = 0; sgn < (cimag(p->zreq[r]) != 0.0 ? 2 : 1); sgn++) {
            double complex sr = sgn ? conj(s0) : s0;
            int best = -1;
            double bd = INFINITY;
            for (int i = 0; i < lm->nz; i++) {
                if (used[i] || cabs(lm->eig[i]) == 0.0) continue;
                double dd = cabs(fa_loop_s_plane(lm->eig[i], lm->T_outer) - sr);
                if (dd < bd) { bd = dd; best = i; }
            }
            if (best >= 0) used[best] = 1;
            *miss = fmax(*miss, bd / cabs(sr));
        }
    }
    *nrest = 0;
    for (int i = 0; i < lm->nz; i++)
        if (!used[i]) rest_z[(*nrest)++] = lm->eig[i];
    qsort(rest_z, (size_t)*nrest, sizeof *rest_z, fa__cmp_mod_desc);
    return 0;
}

/* the eigenvalues of an n x n matrix; 0 or -1 */
static int fa__eig(int n, const double *A, double complex *ev)
{
    gsl_matrix *M = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_vector_complex *e = gsl_vector_complex_alloc((size_t)n);
    gsl_eigen_nonsymm_workspace *w = gsl_eigen_nonsymm_alloc((size_t)n);
    memcpy(M->data, A, sizeof(double) * (size_t)(n * n));
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = fa_gsl_eigen_nonsymm(M, e, w);
    gsl_set_error_handler(old);
    for (int i = 0; i < n; i++) {
        gsl_complex z = gsl_vector_complex_get(e, (size_t)i);
        ev[i] = GSL_REAL(z) + I * GSL_IMAG(z);
    }
    gsl_eigen_nonsymm_free(w);
    gsl_vector_complex_free(e);
    gsl_matrix_free(M);
    return st == GSL_SUCCESS ? 0 : -1;
}

/* As far as the requested poles are reachable: a continuation from the eigenvalues of the loop
 * as it runs at p->coef0 nearest to them, s_i(t) = (1 - t) s0_i + t s_i (s = ln z / T), t from 0
 * to 1, Powell's method at each step from the last one's solution (steps halved when it fails,
 * to 1/512).  The loop must be stable along the way (the model at every accepted step): coef
 * gets the solution of the largest t with a stable loop, *t_out that t (-1: none), and p->zreq
 * the poles placed there. Returns the solver's iterations. */
static int fa__pp_continue(fa__pp_problem *p, double *coef, double *t_out)
{
    static fa_loop_model lm;
    double complex zfin[2 * FA_POLY_MAX], s0[2 * FA_POLY_MAX], ev[FA_LOOP_MAX_STATE];
    double T = p->c->outer_period, cur[2 * FA_POLY_MAX + 2], best[2 * FA_POLY_MAX + 2], t = 0.0, dt = 0.25, tbest = -1.0;
    int iters = 0, used[FA_LOOP_MAX_STATE] = {0};
    *t_out = -1.0;
    memcpy(zfin, p->zreq, sizeof zfin);
    memcpy(cur, p->coef0, sizeof cur);
    if (fa__pp_phi(p, cur) || fa__eig(p->nz, p->Phi, ev)) return 0;
    for (int r = 0; r < p->nreq; r++) {
        int cplx = cimag(zfin[r]) != 0.0, bi = -1;
        double bd = INFINITY;
        for (int i = 0; i < p->nz; i++) {
            if (used[i] || cabs(ev[i]) < 1e-9 || (cplx ? !(cimag(ev[i]) > 1e-12) : fabs(cimag(ev[i])) > 0.0)) continue;
            double d = cabs(clog(ev[i]) - clog(zfin[r]));
            if (d < bd) { bd = d; bi = i; }
        }
        if (bi < 0) return 0;
        used[bi] = 1;
        s0[r] = clog(ev[bi]) / T;
    }
    while (t < 1.0 && dt >= 1.0 / 512.0) {
        double tn = fmin(1.0, t + dt), next[2 * FA_POLY_MAX + 2];
        for (int r = 0; r < p->nreq; r++) {
            double complex sr = clog(zfin[r]) / T, st = (1.0 - tn) * s0[r] + tn * sr;
            p->zreq[r] = cimag(zfin[r]) != 0.0 ? cexp(st * T) : creal(cexp(st * T));
        }
        memcpy(p->coef0, cur, sizeof cur);
        int it = fa__pp_solve(p, next);
        iters += it > 0 ? it : 0;
        int ok = it >= 0 && p->resid < 1e-6;   /* of the step's own start */
        if (ok) {
            memcpy(cur, next, sizeof cur);
            t = tn;
            dt = fmin(0.5, 1.5 * dt);
            fa_rat R = fa__pp_R(p, cur);
            fa__pp_pre(p, cur);
            if (fa_scheme_pp_realise(p->c, p->ctl, &R, NULL, 0) == 0 &&
                fa_loop_model_build(p->c, p->arm, p->ctl, &lm, NULL, 0) == 0 && lm.rho < 1.0) {
                tbest = t;
                memcpy(best, cur, sizeof best);
            }
        } else
            dt *= 0.5;
    }
    if (tbest >= 0.0) {
        memcpy(coef, best, sizeof best);
        for (int r = 0; r < p->nreq; r++) {
            double complex sr = clog(zfin[r]) / T, st = (1.0 - tbest) * s0[r] + tbest * sr;
            p->zreq[r] = cimag(zfin[r]) != 0.0 ? cexp(st * T) : creal(cexp(st * T));
        }
    } else
        memcpy(p->zreq, zfin, sizeof zfin);
    *t_out = tbest;
    return iters;
}

static int fa__real_pp(const fa_config *c, const fa_arm *arm, fa_controllers *ctl, char *err, size_t errlen)
{
    static fa__pp_problem p;
    static fa_loop_model lm;
    const fa_pp_form *fm = &ctl->pp.form;
    double T = c->outer_period;
    memset(&p, 0, sizeof p);
    p.c = c;
    p.arm = arm;
    p.ctl = ctl;
    p.nn = fm->num_deg;
    p.k = fm->den_free_deg;
    p.nc = p.nn + 1 + p.k;
    p.pre0 = ctl->pp_pre.num;
    /* the ideal R(s) = Rn / (F Rd): Rn as designed, Rd = R.den / F (ascending division after
     * F's zeros at s = 0), scaled to Rd(0) = 1 */
    const fa_poly *F = &fm->den_fixed, *D = &ctl->pp.R.den;
    int a0 = 0;
    while (a0 < F->deg && F->c[a0] == 0.0) a0++;
    double rd[FA_POLY_MAX + 1] = {0};
    for (int j = 0; j <= p.k; j++) {
        double v = j + a0 <= D->deg ? D->c[j + a0] : 0.0;
        for (int i = 1; i <= j && i + a0 <= F->deg; i++) v -= F->c[i + a0] * rd[j - i];
        rd[j] = v / F->c[a0];
    }
    if (!(fabs(rd[0]) > 0.0))
        return fa_config_error_at(c, "scheme", "design_on", err, errlen,
                                  "[scheme] design_on = real: the ideal R(s) has no constant term in its denominator"), -1;
    for (int i = 0; i <= p.nn; i++) p.coef0[i] = (i <= ctl->pp.R.num.deg ? ctl->pp.R.num.c[i] : 0.0) / rd[0];
    for (int i = 1; i <= p.k; i++) p.coef0[p.nn + i] = rd[i] / rd[0];
    double amax = 0.0;
    for (int i = 0; i < p.nc; i++) amax = fmax(amax, fabs(p.coef0[i]));
    for (int i = 0; i < p.nc; i++) p.scale[i] = fabs(p.coef0[i]) > 0.0 ? fabs(p.coef0[i]) : 1e-6 * amax + 1e-12;
    /* the requested poles, one of each pair, in z at the outer period */
    int nreq_total = 0;
    for (int r = 0; r < c->pp_poles.rows && p.nreq < FA_POLY_MAX; r++) {
        double re = c->pp_poles.v[2 * r], im = fabs(c->pp_poles.v[2 * r + 1]);
        p.zreq[p.nreq++] = cexp((re + I * im) * T);
        nreq_total += im != 0.0 ? 2 : 1;
    }
    if (nreq_total != p.nc)
        return fa_config_error_at(c, "scheme", "poles", err, errlen,
                                  "[scheme] design_on = real: %d poles for %d coefficients", nreq_total, p.nc), -1;
    int nreq0 = p.nreq;
    static fa__pp_problem p0;
    p0 = p;   /* the problem as posed (C as designed), from the ideal R(s) */
    double complex fix_z[FA_POLY_MAX];
    double fix_c0[FA_POLY_MAX + 1], fix_sc[FA_POLY_MAX + 1], fix_zeta = NAN;
    int fix_n = 0;
    double coef[2 * FA_POLY_MAX + 2], miss = INFINITY, rest = INFINITY;
    double complex rest_z[FA_LOOP_MAX_STATE];
    int nrest = 0, it = fa__pp_solve(&p, coef), it_total = it > 0 ? it : 0, adapted = 0;
    if (it < 0)
        return fa_config_error_at(c, "scheme", "design_on", err, errlen, "[scheme] design_on = real: the loop model failed"), -1;
    if (fa__pp_check(&p, coef, &lm, &miss, rest_z, &nrest, err, errlen)) return -1;
    rest = nrest ? cabs(rest_z[0]) : 0.0;
    /* Scheme 2: C(s) cancels the fixed poles r(s) of the ideal positive feedback, which the loop
     * as it runs does not have where the ideal one has them; a cancelled pole barely moves under
     * R2, and the fixed poles are lightly damped.  When they end unstable (or the requested
     * poles out of reach), C's numerator is set free as well and the fixed poles are placed on
     * the loop as it runs where the ideal loop has them (the roots of r). */
    int deg_pre = fa__trimmed_deg_pp(&p.pre0);
    double zeta_fix = NAN;
    if (ctl->outer.scheme == 2 && deg_pre > 0 && (!(miss <= 1e-6) || !(rest < 1.0))) {
        double complex fx[FA_POLY_MAX];
        fa_poly r = p.pre0;
        r.deg = deg_pre;
        int nf = fa_poly_roots(&r, fx);
        /* the least and the most damping among the requested poles */
        double zmin = 1.0, zmax = 0.0;
        for (int i = 0; i < p.nreq; i++) {
            double complex sr = fa_loop_s_plane(p.zreq[i], T);
            if (cabs(sr) > 0.0) {
                zmin = fmin(zmin, -creal(sr) / cabs(sr));
                zmax = fmax(zmax, -creal(sr) / cabs(sr));
            }
        }
        static fa__pp_problem q;
        /* the fixed poles' targets: the ideal ones where damped enough; an undamped one at its
         * frequency with damping ζ: the requested poles' most, else their least, down to a
         * twentieth of it (the first that the loop as it runs reaches, stable) */
        const double zetas[5] = {zmax, zmin, zmin / 2.0, zmin / 5.0, zmin / 20.0};
        for (int attempt = 0; nf == deg_pre && zmin > 0.0 && attempt < 5 && !adapted; attempt++) {
            double zeta = zetas[attempt];
            if (attempt == 1 && !(zmin < zmax)) continue;
            q = p;
            q.npre = deg_pre;
            for (int i = 0; i < nf; i++) {
                if (cimag(fx[i]) < 0.0) continue;
                double complex sf = fx[i];
                double w = cabs(sf);
                if (!(-creal(sf) >= zeta * w))
                    sf = cimag(sf) > 0.0 ? w * (-zeta + I * sqrt(1.0 - zeta * zeta)) : -zeta * w;
                q.zreq[q.nreq++] = cexp(sf * T);
                q.nfix++;
            }
            for (int i = 0; i < q.npre; i++) {
                q.coef0[q.nc + i] = p.pre0.c[i];
                /* a zero coefficient (an undamped r(s)) on the scale of its neighbours' */
                double geo = pow(fabs(p.pre0.c[0]), (double)(deg_pre - i) / deg_pre) *
                             pow(fabs(p.pre0.c[deg_pre]), (double)i / deg_pre);
                q.scale[q.nc + i] = fabs(p.pre0.c[i]) > 0.0 ? fabs(p.pre0.c[i]) : geo > 0.0 ? geo : 1.0;
            }
            if (attempt == 0) {   /* for the continuation, should every attempt fail */
                fix_n = q.nfix;
                for (int i = 0; i < q.nfix; i++) fix_z[i] = q.zreq[q.nreq - q.nfix + i];
                for (int i = 0; i < q.npre; i++) { fix_c0[i] = q.coef0[q.nc + i]; fix_sc[i] = q.scale[q.nc + i]; }
                fix_zeta = zeta;
            }
            double coef2[2 * FA_POLY_MAX + 2], miss2 = INFINITY;
            int nrest2 = 0, it2 = fa__pp_solve(&q, coef2);
            double complex rest2[FA_LOOP_MAX_STATE];
            if (it2 >= 0) it_total += it2;
            if (it2 >= 0 && fa__pp_check(&q, coef2, &lm, &miss2, rest2, &nrest2, NULL, 0) == 0) {
                double rest2m = nrest2 ? cabs(rest2[0]) : 0.0;
                if (miss2 <= 1e-6 && rest2m < 1.0) {
                    p = q;
                    memcpy(coef, coef2, sizeof coef);
                    adapted = 1;
                    zeta_fix = zeta;
                }
            }
        }
        /* the loop as chosen */
        if (fa__pp_check(&p, coef, &lm, &miss, rest_z, &nrest, err, errlen)) return -1;
        rest = nrest ? cabs(rest_z[0]) : 0.0;
    }
    /* out of reach, or the rest unstable: the requested poles as far as they are reachable with
     * a stable loop, by a continuation from the ideal design's poles as it runs (scheme 2 with
     * fixed poles: with C's numerator free and their most damped targets) */
    double t_cont = -1.0, miss_req = miss;
    if (!(miss <= 1e-6) || !(rest < 1.0)) {
        static fa__pp_problem q;
        q = p0;
        if (ctl->outer.scheme == 2 && deg_pre > 0 && fix_n > 0) {
            q.npre = deg_pre;
            for (int i = 0; i < fix_n; i++) { q.zreq[q.nreq++] = fix_z[i]; q.nfix++; }
            for (int i = 0; i < q.npre; i++) { q.coef0[q.nc + i] = fix_c0[i]; q.scale[q.nc + i] = fix_sc[i]; }
        }
        static fa__pp_problem qreq;
        qreq = q;   /* the targets in full, for the miss */
        double coef3[2 * FA_POLY_MAX + 2];
        it_total += fa__pp_continue(&q, coef3, &t_cont);
        double miss3 = INFINITY, rest3 = INFINITY;
        int nrest3 = 0;
        double complex rest3z[FA_LOOP_MAX_STATE];
        if (t_cont >= 0.0 && fa__pp_check(&q, coef3, &lm, &miss3, rest3z, &nrest3, NULL, 0) == 0) {
            rest3 = nrest3 ? cabs(rest3z[0]) : 0.0;
            if (miss3 <= 1e-6 && rest3 < 1.0) {
                /* the worst requested pole's miss, against the targets in full */
                double m_full = INFINITY;
                int nr = 0;
                static fa_loop_model lm2;
                static double complex rz[FA_LOOP_MAX_STATE];
                if (fa__pp_check(&qreq, coef3, &lm2, &m_full, rz, &nr, NULL, 0) == 0) miss_req = m_full;
                p = q;
                memcpy(coef, coef3, sizeof coef);
                adapted = q.npre > 0;
                zeta_fix = fix_zeta;
                if (fa__pp_check(&p, coef, &lm, &miss, rest_z, &nrest, err, errlen)) return -1;
                rest = nrest ? cabs(rest_z[0]) : 0.0;
            }
        }
        if (!(t_cont >= 0.0 && miss <= 1e-6 && rest < 1.0)) {
            t_cont = -1.0;
            miss_req = miss;
        }
    } else
        miss_req = miss;
    ctl->real_method = 2;
    ctl->real_evals = it_total;
    int partial = t_cont >= 0.0 && t_cont < 1.0;
    ctl->real_pp_miss = miss_req;
    ctl->real_n_req = nreq_total;
    ctl->real_rho = lm.rho;
    ctl->real_pp_partial = partial;
    snprintf(ctl->real_how, sizeof ctl->real_how, "%s%s%s", adapted ? "pp+C" : "pp", t_cont >= 0.0 ? "+cont" : "",
             partial ? "-part" : "");
    if (!(miss <= 1e-6)) {
        return fa_config_error_at(c, "scheme", "poles", err, errlen,
                                  "[scheme] design_on = real: no controller of this form puts the requested poles on the "
                                  "loop as it runs (Powell's hybrid method stopped after %d iterations%s, the worst "
                                  "requested pole %.3g relative from the nearest eigenvalue)", it_total,
                                  p.failed ? " on a failed model" : "", miss), -1;
    }
    if (!(rest < 1.0)) {
        double complex sz = fa_loop_s_plane(rest_z[0], lm.T_outer);
        return fa_config_error_at(c, "scheme", "poles", err, errlen,
                                  "[scheme] design_on = real: the requested poles are eigenvalues of the loop as it runs, "
                                  "but another one is unstable: z = %.6f %+.6fj, |z| = %.6f (s = %.4g %+.4gj rad/s)",
                                  creal(rest_z[0]), cimag(rest_z[0]), cabs(rest_z[0]), creal(sz), cimag(sz)), -1;
    }
    (void)nreq0;
    if (partial) {
        if (adapted)
            snprintf(ctl->real_note, sizeof ctl->real_note,
                     "pole placement on the loop as it runs: the requested poles are out of reach with a stable loop; "
                     "placed %.0f %% of the way from the ideal design's poles as it runs (a continuation, Powell's method "
                     "at each step, %d iterations; C(s)'s numerator adapted, the fixed poles' damping %.3g); the worst "
                     "requested pole %.3g relative from an eigenvalue; the other eigenvalues' largest |z| %.6f",
                     100.0 * t_cont, it_total, zeta_fix, miss_req, rest);
        else
            snprintf(ctl->real_note, sizeof ctl->real_note,
                     "pole placement on the loop as it runs: the requested poles are out of reach with a stable loop; "
                     "placed %.0f %% of the way from the ideal design's poles as it runs (a continuation, Powell's method "
                     "at each step, %d iterations); the worst requested pole %.3g relative from an eigenvalue; the other "
                     "eigenvalues' largest |z| %.6f", 100.0 * t_cont, it_total, miss_req, rest);
    } else if (adapted)
        snprintf(ctl->real_note, sizeof ctl->real_note,
                 "pole placement on the loop as it runs (Powell's hybrid method on det(z I - Φ) = 0, %d iterations), "
                 "C(s)'s numerator adapted, scheme 2's %d fixed poles placed at their frequencies with damping %.3g: "
                 "requested poles within %.2g relative; the other eigenvalues' largest |z| %.6f", it_total, p.npre,
                 zeta_fix, miss, rest);
    else
        snprintf(ctl->real_note, sizeof ctl->real_note,
                 "pole placement on the loop as it runs (Powell's hybrid method on det(z I - Φ) = 0, %d iterations): "
                 "requested poles within %.2g relative; the other eigenvalues' largest |z| %.6f", it_total, miss, rest);
    return 0;
}

/* the ideal design as it runs: its spectral radius and margins, before the real design replaces it */
static void fa__ideal_as_run(const fa_config *c, const fa_arm *arm, fa_controllers *ctl)
{
    static fa_loop_model lm;
    memset(ctl->real_margins_ideal, 0, sizeof ctl->real_margins_ideal);
    ctl->real_rho_ideal = NAN;
    if (fa_loop_model_build(c, arm, ctl, &lm, NULL, 0)) return;
    ctl->real_rho_ideal = lm.rho;
    for (int b = 0; b < FA_N_BREAKS && b < 2; b++) {
        const fa_loop_margins *m = &lm.margins[b];
        double *o = ctl->real_margins_ideal[b];
        o[0] = m->valid;
        o[1] = m->gm_up;
        o[2] = m->gm_down;
        o[3] = m->pm_deg;
        o[4] = m->ms;
        o[5] = m->ms_omega;
    }
}

int fa_real_design(const fa_config *c, const fa_arm *arm, fa_controllers *ctl, char *err, size_t errlen)
{
    if ((c->scheme_type == 3 && c->controller == FA_CTRL_LQR) ||
        ((c->scheme_type == 1 || c->scheme_type == 2) && c->controller == FA_CTRL_POLE_PLACEMENT))
        fa__ideal_as_run(c, arm, ctl);
    ctl->real_method = 0;
    ctl->real_note[0] = '\0';
    ctl->real_how[0] = '\0';
    if (c->scheme_type == 3 && c->controller == FA_CTRL_LQR) return fa__real_lqr(c, arm, ctl, err, errlen);
    if ((c->scheme_type == 1 || c->scheme_type == 2) && c->controller == FA_CTRL_POLE_PLACEMENT)
        return fa__real_pp(c, arm, ctl, err, errlen);
    snprintf(ctl->real_note, sizeof ctl->real_note,
             "design_on = real changes nothing here: the controller is given, not designed");
    return 0;
}

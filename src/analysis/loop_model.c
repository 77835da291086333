/* SPDX-License-Identifier: GPL-3.0-or-later */
/* loop_model.c - see loop_model.h */
#include "analysis/loop_model.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <gsl/gsl_roots.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "base/errmsg.h"
#include "flexarm/inner.h"
#include "flexarm/outer.h"
#include "sim/sim_config.h"
#include "base/numeric.h"

#define NXP FA_SIM_NX

/* The loop being modelled: linearised controllers and the plant over one inner period. */
typedef struct {
    fa_controllers ctl;         /* copy: no Coulomb compensation, no clamps, no move */
    int n, nx, delay, ratio, has_outer, clamp_tip;
    double Phi_p[NXP * NXP], Gam_p[NXP];
    double Gam_tip[NXP];        /* ZOH column of a tip acceleration [rad/s^2] */
    double Kt;                  /* motor torque constant [N m/A] */
    const double *ext;          /* the disturbance inputs of fa_loop_model_closed_io (FA_LIN_*), or NULL */
    int brk;                    /* -1: closed; else the break (loop_model.h) */
    double gain_at_break;       /* for closed-loop runs with a real gain at brk */
    double *steps;              /* fa_loop_model_cut_steps: (x, applied current) at each inner step, or NULL */
} fa__loop;

typedef struct {
    double x[NXP];
    double i_pending;
    fa_inner_state inner;
    fa_outer_state outer;
} fa__loop_state;

/* Pointers to every dynamic variable of the stacked state, in a fixed order. */
static int fa__state_ptrs(const fa__loop *L, fa__loop_state *s, double **p, int inner_only)
{
    int k = 0, n = L->n;
    for (int i = 0; i < L->nx; i++) {
        /* a clamped tip is not a state: θn = θn' = 0 for ever */
        if (L->clamp_tip && (i == 1 + n || i == 1 + 2 * n)) continue;
        p[k++] = &s->x[i];
    }
    if (L->delay) p[k++] = &s->i_pending;
    /* a direct inner block (the standard scheme) has no state */
    for (int j = 0; !L->ctl.inner.direct && j < L->ctl.inner.a.n_sections; j++) { p[k++] = &s->inner.a.s1[j]; p[k++] = &s->inner.a.s2[j]; }
    for (int j = 0; !L->ctl.inner.direct && j < L->ctl.inner.b.n_sections; j++) { p[k++] = &s->inner.b.s1[j]; p[k++] = &s->inner.b.s2[j]; }
    if (inner_only || !L->has_outer) return k;
    const fa_outer_coeffs *o = &L->ctl.outer;
    if (o->scheme == 2) {
        for (int j = 0; j < o->scheme2.loop.n_sections; j++) { p[k++] = &s->outer.s2.loop.s1[j]; p[k++] = &s->outer.s2.loop.s2[j]; }
    } else if (o->scheme == 3) {
        for (int i = 0; i < n; i++) p[k++] = &s->outer.sfs.e_prev[i];
    } else if (o->scheme1.kind == FA_R_PID) {
        p[k++] = &s->outer.s1.pid.integ;
        p[k++] = &s->outer.s1.pid.deriv;
        p[k++] = &s->outer.s1.pid.e_prev;
    } else {
        for (int j = 0; j < o->scheme1.r.n_sections; j++) { p[k++] = &s->outer.s1.r.s1[j]; p[k++] = &s->outer.s1.r.s2[j]; }
    }
    return k;
}

/* One outer period (or one inner period with inner_only, θmr held at 0) exactly as the
 * runner sequences it: sample, outer update on the first inner period, inner step,
 * command with the computation delay, plant over the period.  w replaces the signal at
 * the break (y receives what the controller produced there); NULL when closed. */
static void fa__period(const fa__loop *L, fa__loop_state *s, const double *w, double *y, int inner_only)
{
    int n = L->n, steps = inner_only || !L->has_outer ? 1 : L->ratio;
    fa_traj_sample p0;
    fa_real theta_mr = FA_R(0.0);
    memset(&p0, 0, sizeof p0);
    for (int j = 0; j < steps; j++) {
        fa_real th[FLEXARM_MAX_MASSES];
        for (int i = 0; i < n; i++) th[i] = (fa_real)s->x[2 + i];
        if (L->ext) {
            th[n - 1] += (fa_real)L->ext[FA_LIN_NOISE];
            p0.pos = (fa_real)L->ext[FA_LIN_REF];
        }
        if (inner_only && L->ext) theta_mr = (fa_real)(L->ext[FA_LIN_REF] + L->ext[FA_LIN_MOTOR_DIST]);   /* inner loop alone: θmr */
        if (!inner_only && L->has_outer && j == 0) {
            theta_mr = fa_outer_step(&L->ctl.outer, &s->outer, &p0, th);
            if (L->ext) theta_mr += (fa_real)L->ext[FA_LIN_MOTOR_DIST];
            if (L->brk == FA_BREAK_THETA_MR) {
                if (y) y[0] = theta_mr;
                theta_mr = w ? w[0] : L->gain_at_break * theta_mr;
            }
        }
        double i = fa_inner_loop_step(&L->ctl.inner, &s->inner, theta_mr, (fa_real)s->x[0], th);
        if (L->brk == FA_BREAK_CURRENT) {
            if (y) y[j] = i;
            i = w ? w[j] : L->gain_at_break * i;
        }
        double ia = L->delay ? s->i_pending : i;
        if (L->delay) s->i_pending = i;
        if (L->steps) {
            memcpy(L->steps + j * (L->nx + 1), s->x, sizeof(double) * (size_t)L->nx);
            L->steps[j * (L->nx + 1) + L->nx] = ia;
        }
        double xn[NXP];
        double fr = L->ext ? L->ext[FA_LIN_FRICTION] / L->Kt : 0.0, ta = L->ext ? L->ext[FA_LIN_TIP_DIST] : 0.0;
        for (int r = 0; r < L->nx; r++) {
            double acc = L->Gam_p[r] * (ia - fr) + L->Gam_tip[r] * ta;
            for (int c = 0; c < L->nx; c++) acc += L->Phi_p[r * NXP + c] * s->x[c];
            xn[r] = acc;
        }
        memcpy(s->x, xn, sizeof(double) * (size_t)L->nx);
    }
}

/* The period map by probing: Phi (nz x nz) and, with a break of m signals, Gam (nz x m),
 * C (m x nz), D (m x m).  Row-major, leading dimension = column count. */
static int fa__probe(const fa__loop *L, int inner_only, int m, double *Phi, double *Gam, double *C, double *D)
{
    fa__loop_state s;
    double *p[FA_LOOP_MAX_STATE + 8];
    int nz = fa__state_ptrs(L, &s, p, inner_only);
    double w[FA_LOOP_MAX_STATE] = {0}, y[FA_LOOP_MAX_STATE];
    for (int j = 0; j < nz + m; j++) {
        memset(&s, 0, sizeof s);
        (void)fa__state_ptrs(L, &s, p, inner_only);
        memset(w, 0, sizeof w);
        memset(y, 0, sizeof y);
        if (j < nz) *p[j] = 1.0;
        else w[j - nz] = 1.0;
        fa__period(L, &s, m ? w : NULL, m ? y : NULL, inner_only);
        for (int i = 0; i < nz; i++) {
            if (j < nz) Phi[i * nz + j] = *p[i];
            else Gam[i * m + (j - nz)] = *p[i];
        }
        for (int i = 0; i < m; i++) {
            if (j < nz) C[i * nz + j] = y[i];
            else D[i * m + (j - nz)] = y[i];
        }
    }
    return nz;
}

static int fa__eig(const double *A, int n, double complex *ev)
{
    gsl_matrix *W = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_vector_complex *e = gsl_vector_complex_alloc((size_t)n);
    gsl_eigen_nonsymm_workspace *ws = gsl_eigen_nonsymm_alloc((size_t)n);
    int rc = -1;
    if (W && e && ws) {
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) gsl_matrix_set(W, (size_t)i, (size_t)j, A[i * n + j]);
        gsl_eigen_nonsymm_params(0, 1, ws);
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int st = fa_gsl_eigen_nonsymm(W, e, ws);
        gsl_set_error_handler(old);
        if (st == GSL_SUCCESS) {
            for (int i = 0; i < n; i++) {
                gsl_complex z = gsl_vector_complex_get(e, (size_t)i);
                ev[i] = GSL_REAL(z) + I * GSL_IMAG(z);
            }
            rc = 0;
        }
    }
    if (W) gsl_matrix_free(W);
    if (e) gsl_vector_complex_free(e);
    if (ws) gsl_eigen_nonsymm_free(ws);
    return rc;
}

static double fa__rho(const double *A, int n)
{
    double complex ev[2 * FA_LOOP_MAX_STATE];
    if (n == 0) return 0.0;
    if (fa__eig(A, n, ev)) return NAN;
    double r = 0.0;
    for (int i = 0; i < n; i++) r = fmax(r, cabs(ev[i]));
    return r;
}

/* The broken loop, and the spectral radius of Φo + g Γo (I - g Do)^-1 Co for complex g
 * (a complex matrix M has the spectral radius of its real form [[Re M, -Im M], [Im M, Re M]]). */
typedef struct {
    int nz, m;
    double Phi[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE], Gam[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE];
    double C[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE], D[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE];
} fa__broken;

/* The margins' scans.  A margin is the first parameter t along a path of gains - t = ln g
 * (g real, up to 1e3 or down to 1e-3) or t = φ (g = e^{jφ}, to 180°) - at which the
 * spectral radius ρ(t) of the loop with the gain g reaches 1, starting from the real loop
 * (t = 0, ρ < 1).  An eigenvalue must move out through the unit circle there, so the scan
 * follows every eigenvalue λ_i(t) in steps sized so that none can leave the disc between
 * two points: each eigenvalue of a new point is matched to its nearest of the last one and
 * compared with the straight-line extrapolation of its last two positions; the gap is about
 * |λ''| h (h + h_prev) / 2, and the path within the step departs from its chord by about
 * |λ''| h^2 / 8.  The chord of two points inside the disc stays at least
 * (1 - s) d0 + s d1 >= (√d0 + √d1)^2 / (4 s (1 - s)) from the circle (d = 1 - |λ|, the
 * disc convex), so the step is taken when twice the estimated departure is below
 * (√d0 + √d1)^2 / 4 for every eigenvalue, shrunk and retried when not, and grown or shrunk
 * for the next step by the square root of the worst ratio (a second-order error).  A
 * mismatched eigenvalue only looks curved: it costs a smaller step, never a missed
 * crossing.  Eigenvalues far inside the disc therefore cost nothing, and the slow approach
 * of the rigid-body mode to z = 1 as g -> 0 is taken in large steps.  The first point
 * beyond the circle brackets the crossing, found by Brent's method (fa__scan_root). */
#define FA__MAX_EV (2 * FA_LOOP_MAX_STATE)

typedef struct {
    const fa__broken *b;
    int phase;                         /* 0: t = ln g; 1: t = φ, g = e^{jφ} */
    gsl_matrix *R[2];                  /* nz x nz (a real g) and its 2nz x 2nz real form (a complex one) */
    gsl_vector_complex *ev[2];
    gsl_eigen_nonsymm_workspace *ws[2];
    double bt[2], brho[2];             /* the bracket's ends, not evaluated again by the root finder */
    double complex bc[2];              /* the crossing eigenvalue there */
    int track;
    double last_t, last_rho, last_c;
} fa__scan;

/* The eigenvalues of Φo + g Γo (I - g Do)^-1 Co at t: their number (nz, or 2nz for a
 * complex g: those of the real form, the loop's and their conjugates), -1 on failure. */
static int fa__scan_eig(fa__scan *S, double t, double complex *ev, double *rho)
{
    const fa__broken *b = S->b;
    int nz = b->nz, m = b->m;
    double complex g = S->phase ? cexp(I * t) : exp(t);
    if (S->phase && (t == 0.0 || t == M_PI)) g = creal(g) > 0.0 ? 1.0 : -1.0;   /* real there: the small problem */
    int real = cimag(g) == 0.0, N = real ? nz : 2 * nz, k = real ? 0 : 1;
    double complex K[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE], KC[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE];
    /* K = g (I - g D)^-1: D is strictly lower triangular (causal within the period) */
    for (int c = 0; c < m; c++)
        for (int r = 0; r < m; r++) {
            double complex v = r == c ? 1.0 : 0.0;
            for (int q = 0; q < r; q++) v += g * b->D[r * m + q] * K[q * m + c];
            K[r * m + c] = v;
        }
    for (int r = 0; r < m; r++)
        for (int j = 0; j < nz; j++) {
            double complex v = 0.0;
            for (int c = 0; c < m; c++) v += K[r * m + c] * b->C[c * nz + j];
            KC[r * nz + j] = g * v;
        }
    gsl_matrix *R = S->R[k];
    size_t td = R->tda;
    for (int i = 0; i < nz; i++)
        for (int j = 0; j < nz; j++) {
            double complex v = b->Phi[i * nz + j];
            for (int r = 0; r < m; r++) v += b->Gam[i * m + r] * KC[r * nz + j];
            if (real) R->data[(size_t)i * td + (size_t)j] = creal(v);
            else {
                R->data[(size_t)i * td + (size_t)j] = creal(v);
                R->data[(size_t)i * td + (size_t)(nz + j)] = -cimag(v);
                R->data[(size_t)(nz + i) * td + (size_t)j] = cimag(v);
                R->data[(size_t)(nz + i) * td + (size_t)(nz + j)] = creal(v);
            }
        }
    if (fa_gsl_eigen_nonsymm(R, S->ev[k], S->ws[k]) != GSL_SUCCESS) return -1;
    double r = 0.0;
    for (int i = 0; i < N; i++) {
        gsl_complex z = gsl_vector_complex_get(S->ev[k], (size_t)i);
        ev[i] = GSL_REAL(z) + I * GSL_IMAG(z);
        r = fmax(r, cabs(ev[i]));
    }
    *rho = r;
    if (S->phase && real) {
        /* the real form of a real g: its eigenvalues twice */
        for (int i = 0; i < N; i++) ev[N + i] = ev[i];
        N *= 2;
    }
    return N;
}

/* ρ(t) - 1, or with a tracked eigenvalue (S->track) |λ_c(t)| - 1: λ_c the eigenvalue nearest
 * to the straight line between its positions at the bracket's ends.  Each evaluation
 * leaves ρ and |λ_c| there in S->last_rho, S->last_c. */
static double fa__scan_f(double t, void *p)
{
    fa__scan *S = p;
    double complex ev[FA__MAX_EV];
    double rho;
    for (int e = 0; e < 2; e++)
        if (t == S->bt[e]) return (S->track ? cabs(S->bc[e]) : S->brho[e]) - 1.0;
    if (t == S->last_t) return (S->track ? S->last_c : S->last_rho) - 1.0;
    int n = fa__scan_eig(S, t, ev, &rho);
    if (n < 0) return NAN;
    S->last_t = t;
    S->last_rho = S->last_c = rho;
    if (S->track) {
        double complex pr = S->bc[0] + (t - S->bt[0]) / (S->bt[1] - S->bt[0]) * (S->bc[1] - S->bc[0]);
        double bd = INFINITY;
        for (int i = 0; i < n; i++)
            if (cabs(ev[i] - pr) < bd) { bd = cabs(ev[i] - pr); S->last_c = cabs(ev[i]); }
        return S->last_c - 1.0;
    }
    return rho - 1.0;
}

static double fa__brent(fa__scan *S, double a, double b, double tol)
{
    gsl_function F = {fa__scan_f, S};
    /* converged when the bracket is within tol, or when |f| is within a tenth of tol times
     * the bracket's slope (the root then within about tol) */
    double fa = fa__scan_f(a, S), fb = fa__scan_f(b, S), ftol = 0.1 * tol * fabs(fb - fa) / fabs(b - a);
    gsl_root_fsolver *sv = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    double lo = fmin(a, b), hi = fmax(a, b), root = NAN;
    if (sv && gsl_root_fsolver_set(sv, &F, lo, hi) == GSL_SUCCESS) {
        for (int it = 0; it < 200; it++) {
            if (gsl_root_fsolver_iterate(sv) != GSL_SUCCESS) { root = NAN; break; }
            root = gsl_root_fsolver_root(sv);
            lo = gsl_root_fsolver_x_lower(sv);
            hi = gsl_root_fsolver_x_upper(sv);
            if (gsl_root_test_interval(lo, hi, tol, 0.0) == GSL_SUCCESS) break;
            if (fabs(fa__scan_f(root, S)) < ftol) break;
        }
    }
    if (sv) gsl_root_fsolver_free(sv);
    return root;
}

/* The root of ρ(t) = 1 in [a, b] (ρ(a) < 1 <= ρ(b), either order) to tol in t, by Brent's
 * method.  When one eigenvalue λ_c (with its conjugate) is outside the circle at b, the
 * root is that of |λ_c(t)| = 1, smooth where ρ has a corner (where λ_c overtakes the
 * largest one); accepted when λ_c is the largest at the root (ρ = |λ_c| there, Brent's
 * root being its last evaluation), else the root of ρ - 1 itself. */
static double fa__scan_root(fa__scan *S, double a, double rho_a, const double complex *ev_a, double b, double rho_b,
                            const double complex *ev_b, const int *match, int n, double tol)
{
    /* λ_c: of those outside at b, the first out by the straight line between the ends */
    int c = -1;
    double first = INFINITY;
    for (int i = 0; i < n; i++) {
        double ra = cabs(ev_a[match[i]]), rb = cabs(ev_b[i]);
        if (rb < 1.0) continue;
        double s = (1.0 - ra) / (rb - ra);
        if (s < first) { first = s; c = i; }
    }
    double root = NAN;
    S->bt[0] = a; S->brho[0] = rho_a;
    S->bt[1] = b; S->brho[1] = rho_b;
    if (c >= 0) {
        S->track = 1;
        S->bc[0] = ev_a[match[c]];
        S->bc[1] = ev_b[c];
        S->last_t = S->last_rho = S->last_c = NAN;
        root = fa__brent(S, a, b, tol);
        S->track = 0;
        if (!(fabs(S->last_rho - S->last_c) <= 1e-12)) root = NAN;
    }
    S->last_t = NAN;
    if (isnan(root)) root = fa__brent(S, a, b, tol);
    S->bt[0] = S->bt[1] = NAN;
    return root;
}

/* The first t in (0, t_end] (t_end < 0: [t_end, 0)) with ρ(t) >= 1 into *t_cross, from the
 * eigenvalues at 0 (n of them, all inside the circle): 1, 0 when there is none up to t_end,
 * -1 when an eigenvalue problem or the root finder failed. */
static int fa__scan_crossing(fa__scan *S, const double complex *ev0, int n, double t_end, double h_max, double h_min,
                             double tol, double *t_cross)
{
    double complex cur[FA__MAX_EV], vel[FA__MAX_EV], tr[FA__MAX_EV], nvel[FA__MAX_EV];
    int used[FA__MAX_EV], match[FA__MAX_EV];
    double dir = t_end > 0.0 ? 1.0 : -1.0, t = 0.0, rho_t = 0.0, h = 0.25 * h_max, h_prev = 0.0;
    memcpy(cur, ev0, sizeof(double complex) * (size_t)n);
    for (int i = 0; i < n; i++) { vel[i] = 0.0; rho_t = fmax(rho_t, cabs(cur[i])); }
    for (long it = 0; dir * t < dir * t_end; it++) {
        if (it > 1000000) return -1;   /* steps of at least h_min; a bound whatever the input */
        double tn = t + dir * h, rho_n;
        if (dir * tn > dir * t_end) { tn = t_end; h = fabs(tn - t); }
        if (fa__scan_eig(S, tn, tr, &rho_n) != n) return -1;
        /* match each eigenvalue of the trial to the nearest unmatched one of the last point */
        memset(used, 0, sizeof(int) * (size_t)n);
        for (int i = 0; i < n; i++) {
            int best = -1;
            double bd = INFINITY;
            for (int j = 0; j < n; j++) {
                if (used[j]) continue;
                double dd = cabs(tr[i] - (cur[j] + vel[j] * (tn - t)));
                if (dd < bd) { bd = dd; best = j; }
            }
            used[best] = 1;
            match[i] = best;
        }
        /* the worst departure from the chord against what the disc allows */
        double q = 0.0;
        for (int i = 0; i < n; i++) {
            int j = match[i];
            double gap = cabs(tr[i] - (cur[j] + vel[j] * (tn - t)));
            double dep = h_prev > 0.0 ? gap * h / (h + h_prev) : gap;   /* 2 x |λ''| h^2 / 8; the whole move at first */
            double d0 = fmax(1.0 - cabs(cur[j]), 0.0), d1 = fmax(1.0 - cabs(tr[i]), 0.0);
            double room = 0.25 * (sqrt(d0) + sqrt(d1)) * (sqrt(d0) + sqrt(d1));
            q = fmax(q, dep / fmax(room, 1e-14));
        }
        if (q > 1.0 && h > h_min) {
            h = fmax(h_min, h * fmax(0.2, 0.8 / sqrt(q)));
            continue;
        }
        if (rho_n >= 1.0) {
            *t_cross = fa__scan_root(S, t, rho_t, cur, tn, rho_n, tr, match, n, tol);
            return isnan(*t_cross) ? -1 : 1;
        }
        for (int i = 0; i < n; i++) nvel[i] = (tr[i] - cur[match[i]]) / (tn - t);
        memcpy(cur, tr, sizeof(double complex) * (size_t)n);
        memcpy(vel, nvel, sizeof(double complex) * (size_t)n);
        t = tn;
        rho_t = rho_n;
        h_prev = h;
        h = fmin(h_max, fmax(h_min, h * fmin(2.0, 0.8 / sqrt(fmax(q, 1e-12)))));
    }
    return 0;
}

static void fa__peak_sensitivity(const fa__broken *b, double T, fa_loop_margins *mg);

static void fa__margins(const fa__broken *b, double T, fa_loop_margins *mg)
{
    int nz = b->nz;
    fa__scan sc;
    memset(&sc, 0, sizeof sc);
    sc.b = b;
    sc.bt[0] = sc.bt[1] = NAN;
    mg->valid = 1;
    mg->gm_up = mg->gm_down = mg->pm_deg = NAN;
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    for (int k = 0; k < 2; k++) {
        size_t N = (size_t)(k ? 2 * nz : nz);
        sc.R[k] = gsl_matrix_alloc(N, N);
        sc.ev[k] = gsl_vector_complex_alloc(N);
        sc.ws[k] = gsl_eigen_nonsymm_alloc(N);
        /* balanced: without it 2 % fewer instructions, but the grazing crossings (ρ within
         * 1e-5 of 1 over decades of g) move 4x further from the brute-force scan */
        if (sc.ws[k]) gsl_eigen_nonsymm_params(0, 1, sc.ws[k]);
    }
    double complex ev0[FA__MAX_EV];
    double rho0;
    int n0 = sc.R[0] && sc.R[1] && sc.ev[0] && sc.ev[1] && sc.ws[0] && sc.ws[1] ? fa__scan_eig(&sc, 0.0, ev0, &rho0) : -1;
    if (n0 < 0) {
        /* not modelled: NAN margins */
    } else if (rho0 >= 1.0) {
        /* unstable as it runs: no margin at all */
        mg->gm_up = mg->gm_down = 1.0;
        mg->pm_deg = 0.0;
    } else {
        /* gains: steps of at most x1.5, at least x1.002; ln g to 1e-9 */
        const double lg = log(1e3);
        double t;
        int st = fa__scan_crossing(&sc, ev0, n0, lg, log(1.5), log(1.002), 1e-9, &t);
        mg->gm_up = st > 0 ? exp(t) : st == 0 ? INFINITY : NAN;
        st = fa__scan_crossing(&sc, ev0, n0, -lg, log(1.5), log(1.002), 1e-9, &t);
        mg->gm_down = st > 0 ? exp(t) : st == 0 ? 0.0 : NAN;
        /* phase: g = e^{jφ}, φ in (0, 180°] (−φ gives the conjugate loop); the real form at
         * φ = 0 has the loop's eigenvalues twice */
        double complex ev2[FA__MAX_EV];
        for (int i = 0; i < n0; i++) ev2[i] = ev2[n0 + i] = ev0[i];
        sc.phase = 1;
        /* steps of 0.05° to 8°; φ to 1e-7 rad */
        st = fa__scan_crossing(&sc, ev2, 2 * n0, M_PI, 8.0 * M_PI / 180.0, 0.05 * M_PI / 180.0, 1e-7, &t);
        mg->pm_deg = st > 0 ? t * 180.0 / M_PI : st == 0 ? 180.0 : NAN;
    }
    for (int k = 0; k < 2; k++) {
        if (sc.R[k]) gsl_matrix_free(sc.R[k]);
        if (sc.ev[k]) gsl_vector_complex_free(sc.ev[k]);
        if (sc.ws[k]) gsl_eigen_nonsymm_free(sc.ws[k]);
    }
    gsl_set_error_handler(old);
    fa__peak_sensitivity(b, T, mg);
}

/* The peak sensitivity over a log grid up to the Nyquist frequency of the period:
 * T(z) = Co (zI - Φo)^-1 Γo + Do through Φo's Hessenberg form (fa_loop_freq: a factoring of
 * zI - Hs per frequency, a solve for each of the m signals). */
static void fa__peak_sensitivity(const fa__broken *b, double T, fa_loop_margins *mg)
{
    int nz = b->nz, m = b->m;
    fa_loop_freq fr;
    mg->ms = 0.0;
    mg->ms_omega = 0.0;
    if (nz == 0 || fa_loop_freq_init(&fr, b->Phi, b->Gam, b->C, b->D, nz, m, m, T)) { mg->ms = mg->ms_omega = NAN; return; }
    fr.refine = 0;   /* the peak to 3 digits: the first solve is enough */
    gsl_matrix_complex *S = gsl_matrix_complex_alloc((size_t)m, (size_t)m);
    gsl_vector *ev = gsl_vector_alloc((size_t)m);
    gsl_eigen_herm_workspace *hw = gsl_eigen_herm_alloc((size_t)m);
    double complex *Tm = malloc(sizeof *Tm * (size_t)m * (size_t)m);
    if (S && ev && hw && Tm) {
        double wn = M_PI / T;
        for (int k = 0; k < 400; k++) {
            double w = wn * pow(10.0, -4.0 * (1.0 - k / 399.0));
            if (fa_loop_freq_eval(&fr, w, Tm)) continue;   /* z an eigenvalue of Φo */
            for (int r = 0; r < m; r++)
                for (int c = 0; c < m; c++) Tm[r * m + c] = (r == c ? 1.0 : 0.0) - Tm[r * m + c];   /* I - T */
            /* σ_min(I - T)^2: smallest eigenvalue of (I - T)^H (I - T) */
            for (int r = 0; r < m; r++)
                for (int c = 0; c < m; c++) {
                    double complex v = 0.0;
                    for (int k2 = 0; k2 < m; k2++) v += conj(Tm[k2 * m + r]) * Tm[k2 * m + c];
                    gsl_matrix_complex_set(S, (size_t)r, (size_t)c, gsl_complex_rect(creal(v), cimag(v)));
                }
            if (fa_gsl_eigen_herm(S, ev, hw) != GSL_SUCCESS) continue;
            double smin = INFINITY;
            for (int r = 0; r < m; r++) smin = fmin(smin, gsl_vector_get(ev, (size_t)r));
            double ms = smin > 0.0 ? 1.0 / sqrt(smin) : INFINITY;
            if (ms > mg->ms) { mg->ms = ms; mg->ms_omega = w; }
        }
    }
    if (S) gsl_matrix_complex_free(S);
    if (ev) gsl_vector_free(ev);
    if (hw) gsl_eigen_herm_free(hw);
    free(Tm);
    fa_loop_freq_free(&fr);
}

static int fa__loop_init(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa__loop *L, char *err,
                         size_t errlen)
{
    fa_sim sim;
    fa_sim_opts so;
    char why[256];
    memset(L, 0, sizeof *L);
    L->ctl = *ctl;
    L->brk = -1;
    L->gain_at_break = 1.0;
    /* the nonlinear parts are left out: Coulomb compensation (it cancels the friction the
     * linear plant does not have), the current clamp and the PID's output limits */
    L->ctl.inner.coulomb_pos_A = L->ctl.inner.coulomb_neg_A = FA_R(0.0);
    L->ctl.inner.i_limit = FA_R(0.0);
    L->ctl.outer.scheme1.pid.u_min = -1e300;
    L->ctl.outer.scheme1.pid.u_max = 1e300;
    /* the move is outside the loop */
    L->ctl.outer.ff.n_events = L->ctl.outer.tip_filter.n_events = 0;
    for (int i = 0; i < FLEXARM_MAX_MASSES; i++) L->ctl.outer.mass_ref[i].n_events = 0;
    L->ratio = ctl->outer_ratio > 0 ? ctl->outer_ratio : 1;
    L->has_outer = c->exp_kind == FA_EXP_TIP_TRAJECTORY;
    fa_config_sim_opts(c, &so);
    so.tip_noise_std = 0.0;
    so.encoder_cpr = 0.0;
    so.tip_perturb = 0.0;
    if (fa_sim_init(&sim, arm, &so, why, sizeof why)) return fa_errf(err, errlen, "loop model: %s", why);
    L->n = sim.n;
    L->nx = sim.nx;
    L->delay = sim.delay;
    L->clamp_tip = sim.clamp_tip;
    /* exact ZOH over the inner period: exp([[A b], [0 0]] T) */
    int nx = sim.nx, N = nx + 2;
    double A[NXP * NXP], bb[NXP];
    fa_sim_linear_model(&sim, A, NXP, bb);
    double Kt = arm->motor.K;
    double T = sim.T;
    fa_sim_free(&sim);
    gsl_matrix *Au = gsl_matrix_calloc((size_t)N, (size_t)N), *E = gsl_matrix_alloc((size_t)N, (size_t)N);
    if (!Au || !E) { if (Au) gsl_matrix_free(Au); if (E) gsl_matrix_free(E); return fa_errf(err, errlen, "loop model: out of memory"); }
    for (int i = 0; i < nx; i++) {
        for (int j = 0; j < nx; j++) gsl_matrix_set(Au, (size_t)i, (size_t)j, A[i * NXP + j] * T);
        gsl_matrix_set(Au, (size_t)i, (size_t)nx, bb[i] * Kt * T);   /* input: the current */
    }
    /* second input: an angular acceleration of the tip mass (θ'_n row), absent with a clamped tip */
    if (!sim.clamp_tip) gsl_matrix_set(Au, (size_t)(1 + 2 * sim.n), (size_t)(nx + 1), T);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int st = fa_gsl_expm(Au, E);
    gsl_set_error_handler(old);
    for (int i = 0; i < nx; i++) {
        for (int j = 0; j < nx; j++) L->Phi_p[i * NXP + j] = gsl_matrix_get(E, (size_t)i, (size_t)j);
        L->Gam_p[i] = gsl_matrix_get(E, (size_t)i, (size_t)nx);
        L->Gam_tip[i] = gsl_matrix_get(E, (size_t)i, (size_t)(nx + 1));
    }
    L->Kt = Kt;
    gsl_matrix_free(Au);
    gsl_matrix_free(E);
    if (st != GSL_SUCCESS) return fa_errf(err, errlen, "loop model: the plant's matrix exponential failed");
    return 0;
}

/* what the loop model derives from */
static const char fa__loop_keys[] = "inner.* scheme.* motor.* coupling.* beam.* friction.viscous experiment.stiffness_scale "
                                    "experiment.clamp_tip";

int fa_loop_model_build(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_loop_model *m,
                        char *err, size_t errlen)
{
    static fa__loop L;
    static fa__broken b;
    static double C0[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE], D0[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE];
    memset(m, 0, sizeof *m);
    if (fa__loop_init(c, arm, ctl, &L, err, errlen)) return -1;
    fa__loop_state s;
    double *p[FA_LOOP_MAX_STATE + 8];
    memset(&s, 0, sizeof s);
    int nz = fa__state_ptrs(&L, &s, p, 0), nzi = fa__state_ptrs(&L, &s, p, 1);
    if (nz > FA_LOOP_MAX_STATE || L.ratio > FA_LOOP_MAX_STATE)
        return fa_errf(err, errlen, "loop model: %d states / period ratio %d exceed %d", nz, L.ratio, FA_LOOP_MAX_STATE);
    m->ratio = L.ratio;
    m->has_outer = L.has_outer;
    m->T_inner = c->inner_period;
    m->T_outer = L.has_outer ? c->inner_period * L.ratio : c->inner_period;
    /* the inner loop alone, θmr held */
    static double Pi[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE];
    (void)fa__probe(&L, 1, 0, Pi, NULL, NULL, NULL);
    m->nzi = nzi;
    /* in range before the eigensolver balances it (config.h, fa_config_check_derived) */
    if (fa_config_check_derived(c, "the inner loop's model (as it runs)", Pi, (size_t)(nzi * nzi), fa__loop_keys, err, errlen))
        return 2;
    if (fa__eig(Pi, nzi, m->eig_inner)) return fa_errf(err, errlen, "loop model: eigenvalues of the inner loop failed");
    m->rho_inner = 0.0;
    for (int i = 0; i < nzi; i++) m->rho_inner = fmax(m->rho_inner, cabs(m->eig_inner[i]));
    /* the whole loop over one outer period */
    m->nz = L.has_outer ? nz : nzi;
    if (L.has_outer) (void)fa__probe(&L, 0, 0, m->Phi, NULL, C0, D0);
    else memcpy(m->Phi, Pi, sizeof(double) * (size_t)(nzi * nzi));
    if (fa_config_check_derived(c, "the loop's model (as it runs)", m->Phi, (size_t)(m->nz * m->nz), fa__loop_keys, err, errlen))
        return 2;
    if (fa__eig(m->Phi, m->nz, m->eig)) return fa_errf(err, errlen, "loop model: eigenvalues of the loop failed");
    m->rho = 0.0;
    for (int i = 0; i < m->nz; i++)
        if (cabs(m->eig[i]) > m->rho) { m->rho = cabs(m->eig[i]); m->i_max = i; }
    /* margins at the two breaks */
    for (int k = 0; k < FA_N_BREAKS; k++) {
        if (k == FA_BREAK_THETA_MR && !L.has_outer) continue;
        L.brk = k;
        b.m = k == FA_BREAK_CURRENT ? (L.has_outer ? L.ratio : 1) : 1;
        b.nz = fa__probe(&L, !L.has_outer, b.m, b.Phi, b.Gam, b.C, b.D);
        if (!L.has_outer && k == FA_BREAK_CURRENT) {
            /* the inner loop alone is broken at the current too: probe it with the break */
            L.brk = k;
        }
        fa__margins(&b, m->T_outer, &m->margins[k]);
        L.brk = -1;
    }
    return 0;
}

double fa_loop_model_rho_at_gain(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, int brk, double g)
{
    static fa__loop L;
    static double Phi[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE];
    if (fa__loop_init(c, arm, ctl, &L, NULL, 0)) return NAN;
    L.brk = brk;
    L.gain_at_break = g;
    int nz = fa__probe(&L, !L.has_outer, 0, Phi, NULL, NULL, NULL);
    return fa__rho(Phi, nz);
}

double complex fa_loop_s_plane(double complex z, double T)
{
    return clog(z) / T;
}

static void fa__print_eig(FILE *f, double complex z, double T)
{
    if (cabs(z) < 1e-12) {
        fprintf(f, "    z = 0 (a pure delay: a deadbeat state)\n");
        return;
    }
    double complex s = fa_loop_s_plane(z, T);
    double wn = cabs(s), zeta = wn > 0.0 ? -creal(s) / wn : 0.0;
    fprintf(f, "    z = %+.6f %c %.6fj   |z| = %.6f   s = %.4g %c %.4gj rad/s   (ω %.4g rad/s, ζ %.3g)\n", creal(z),
            cimag(z) < 0 ? '-' : '+', fabs(cimag(z)), cabs(z), creal(s), cimag(s) < 0 ? '-' : '+', fabs(cimag(s)), wn,
            fabs(zeta) < 5e-13 ? 0.0 : zeta);
}

static int fa__cmp_mod(const void *a, const void *b)
{
    double x = cabs(*(const double complex *)a), y = cabs(*(const double complex *)b);
    return x < y ? 1 : x > y ? -1 : 0;
}

void fa_loop_model_print(const fa_loop_model *m, FILE *f)
{
    double complex ev[FA_LOOP_MAX_STATE];
    fprintf(f, "\nThe loop as it runs (linear model: inner loop M(z), delay, sampling%s; src/analysis/loop_model.h)\n",
            m->has_outer && m->ratio > 1 ? ", outer loop lifted to its period" : "");
    fprintf(f, "  %d states over one %s period of %g ms: spectral radius %.6f (%s)\n", m->nz,
            m->has_outer ? "outer" : "inner", 1e3 * m->T_outer, m->rho, m->rho < 1.0 ? "stable" : "UNSTABLE");
    memcpy(ev, m->eig, sizeof(double complex) * (size_t)m->nz);
    qsort(ev, (size_t)m->nz, sizeof ev[0], fa__cmp_mod);
    fprintf(f, "  closed-loop eigenvalues, largest first (s = ln z / T):\n");
    for (int i = 0; i < m->nz; i++) {
        if (cimag(ev[i]) < 0.0) continue;   /* one of each pair */
        fa__print_eig(f, ev[i], m->T_outer);
    }
    fprintf(f, "  the inner loop alone (θmr held) at %g ms: spectral radius %.6f%s\n", 1e3 * m->T_inner, m->rho_inner,
            m->has_outer && m->rho_inner >= 1.0 ? " (unstable alone: the outer loop must stabilise it)" : "");
    memcpy(ev, m->eig_inner, sizeof(double complex) * (size_t)m->nzi);
    qsort(ev, (size_t)m->nzi, sizeof ev[0], fa__cmp_mod);
    for (int i = 0; i < m->nzi; i++) {
        if (cimag(ev[i]) < 0.0) continue;
        fa__print_eig(f, ev[i], m->T_inner);
    }
    /* the names of docs/analysis.md, "Loop breaks" (analysis/breaks.h), as analyze prints them */
    static const char *const names[FA_N_BREAKS] = {"current break, whole loop (the current command, the outer loop closed)",
                                                   "θmr break (θmr, the real inner loop inside)"};
    for (int k = 0; k < FA_N_BREAKS; k++) {
        const fa_loop_margins *g = &m->margins[k];
        if (!g->valid) continue;
        fprintf(f, "  margins at the %s:\n    gain ×%.4g (%+.2f dB) up", names[k], g->gm_up,
                isfinite(g->gm_up) ? 20.0 * log10(g->gm_up) : INFINITY);
        if (g->gm_down > 0.0) fprintf(f, ", ×%.4g (%+.2f dB) down", g->gm_down, 20.0 * log10(g->gm_down));
        else fprintf(f, ", none down to ×0.001");
        fprintf(f, "; phase %.1f°", g->pm_deg);
        fprintf(f, "; peak sensitivity %.3g (%.2f dB) at %.4g rad/s\n", g->ms, 20.0 * log10(g->ms), g->ms_omega);
    }
}

int fa_loop_model_check(const fa_config *c, const fa_loop_model *m, char *err, size_t errlen)
{
    if (m->rho < 1.0 || c->allow_unstable) return 0;
    double complex z = m->eig[m->i_max], s = fa_loop_s_plane(z, m->T_outer);
    int inner = !m->has_outer;   /* a motor step runs the inner loop alone */
    return fa_config_error_at(c, inner ? "inner" : "scheme", inner ? "a" : "type", err, errlen,
                              "the %s loop as it runs (M(z), delay, sampling) is unstable: eigenvalue z = %.6f %c %.6fj, "
                              "|z| = %.6f (s = %.4g %c %.4gj rad/s); set [scheme] allow_unstable = true to run it anyway",
                              inner ? "inner" : "closed", creal(z), cimag(z) < 0 ? '-' : '+', fabs(cimag(z)), cabs(z),
                              creal(s), cimag(s) < 0 ? '-' : '+', fabs(cimag(s)));
}

int fa_loop_model_cut(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, int brk, int inner_only,
                      fa_loop_ss *ss, char *err, size_t errlen)
{
    static fa__loop L;
    if (fa__loop_init(c, arm, ctl, &L, err, errlen)) return -1;
    if (brk < 0 || brk >= FA_N_BREAKS) return fa_errf(err, errlen, "loop model: no break %d", brk);
    if (!L.has_outer) inner_only = 1;
    if (inner_only && brk != FA_BREAK_CURRENT) return fa_errf(err, errlen, "loop model: the inner loop alone has no θmr break");
    L.brk = brk;
    int m = brk == FA_BREAK_CURRENT && !inner_only ? L.ratio : 1;
    memset(ss, 0, sizeof *ss);
    ss->nz = fa__probe(&L, inner_only, m, ss->A, ss->B, ss->C, ss->D);
    ss->nu = ss->ny = m;
    ss->T = inner_only ? c->inner_period : c->inner_period * L.ratio;
    return 0;
}

int fa_loop_model_cut_steps(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_loop_ss *ss,
                            double *steps, int *nx, char *err, size_t errlen)
{
    static fa__loop L;
    static double rec[FA_LOOP_MAX_STATE * (NXP + 1)];
    if (fa__loop_init(c, arm, ctl, &L, err, errlen)) return -1;
    if (!L.has_outer) return fa_errf(err, errlen, "loop model: no outer loop to cut at θmr");
    L.brk = FA_BREAK_THETA_MR;
    fa__loop_state s;
    double *p[FA_LOOP_MAX_STATE + 8];
    memset(ss, 0, sizeof *ss);
    memset(&s, 0, sizeof s);
    int nz = fa__state_ptrs(&L, &s, p, 0), m = nz + 1, r = L.nx + 1;
    ss->nz = nz;
    ss->nu = ss->ny = 1;
    ss->T = c->inner_period * L.ratio;
    *nx = L.nx;
    for (int j = 0; j < m; j++) {
        double w = 0.0, y = 0.0;
        memset(&s, 0, sizeof s);
        (void)fa__state_ptrs(&L, &s, p, 0);
        if (j < nz) *p[j] = 1.0;
        else w = 1.0;
        L.steps = rec;
        fa__period(&L, &s, &w, &y, 0);
        L.steps = NULL;
        for (int i = 0; i < nz; i++) {
            if (j < nz) ss->A[i * nz + j] = *p[i];
            else ss->B[i] = *p[i];
        }
        if (j < nz) ss->C[j] = y;
        else ss->D[0] = y;
        for (int k = 0; k < L.ratio; k++)
            for (int i = 0; i < r; i++) steps[(k * r + i) * m + j] = rec[k * r + i];
    }
    return 0;
}

static int fa__closed_io(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, int inner_only,
                         fa_loop_ss *ss, double *Ci, double *Di, char *err, size_t errlen);

int fa_loop_model_closed_io(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, int inner_only,
                            fa_loop_ss *ss, char *err, size_t errlen)
{
    return fa__closed_io(c, arm, ctl, inner_only, ss, NULL, NULL, err, errlen);
}

int fa_loop_model_closed_io_current(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_loop_ss *ss,
                                    double *Ci, double *Di, char *err, size_t errlen)
{
    return fa__closed_io(c, arm, ctl, 0, ss, Ci, Di, err, errlen);
}

/* Ci, Di (NULL: not wanted): the current commanded in each inner period of the outer period,
 * Ci[j nz + i] on the state, Di[j FA_LIN_N_IN + u] on the inputs (read at the current break,
 * passed on unchanged) */
static int fa__closed_io(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, int inner_only,
                         fa_loop_ss *ss, double *Ci, double *Di, char *err, size_t errlen)
{
    static fa__loop L;
    if (fa__loop_init(c, arm, ctl, &L, err, errlen)) return -1;
    if (!L.has_outer) inner_only = 1;
    double ycur[FA_LOOP_MAX_STATE];
    if (Ci) L.brk = FA_BREAK_CURRENT;
    /* the reference enters at the feedback comparison: no feedforward, no tip filter */
    fa_outer_coeffs *o = &L.ctl.outer;
    o->use_feedforward = 0;
    o->use_tip_filter = 0;
    o->scheme2_ff_minus_ref = 0;
    for (int i = 0; i < FLEXARM_MAX_MASSES; i++) {
        const fa_real one = FA_R(1.0);
        (void)fa_feedforward_init(&o->mass_ref[i], &one, 1);
    }
    fa__loop_state s;
    double *p[FA_LOOP_MAX_STATE + 8];
    double ext[FA_LIN_N_IN];
    memset(ss, 0, sizeof *ss);
    memset(&s, 0, sizeof s);
    int nz = fa__state_ptrs(&L, &s, p, inner_only);
    ss->nz = nz;
    ss->nu = FA_LIN_N_IN;
    ss->ny = FA_LOUT_N;
    ss->T = inner_only ? c->inner_period : c->inner_period * L.ratio;
    for (int j = 0; j < nz + FA_LIN_N_IN; j++) {
        memset(&s, 0, sizeof s);
        (void)fa__state_ptrs(&L, &s, p, inner_only);
        memset(ext, 0, sizeof ext);
        if (j < nz) *p[j] = 1.0;
        else ext[j - nz] = 1.0;
        L.ext = ext;
        fa__period(&L, &s, NULL, Ci ? ycur : NULL, inner_only);
        L.ext = NULL;
        for (int i = 0; i < nz; i++) {
            if (j < nz) ss->A[i * nz + j] = *p[i];
            else ss->B[i * FA_LIN_N_IN + (j - nz)] = *p[i];
        }
        for (int k = 0; Ci && k < L.ratio; k++) {
            if (j < nz) Ci[k * nz + j] = ycur[k];
            else Di[k * FA_LIN_N_IN + (j - nz)] = ycur[k];
        }
    }
    memset(&s, 0, sizeof s);
    (void)fa__state_ptrs(&L, &s, p, inner_only);
    for (int i = 0; i < nz; i++) {
        if (p[i] == &s.x[1 + L.n]) ss->C[FA_LOUT_TIP * nz + i] = 1.0;
        if (p[i] == &s.x[0]) ss->C[FA_LOUT_MOTOR * nz + i] = 1.0;
    }
    return 0;
}

int fa_loop_ss_freq(const fa_loop_ss *ss, double omega, double complex *H)
{
    int nz = ss->nz, nu = ss->nu, ny = ss->ny, rc = -1;
    double complex z = cexp(I * omega * ss->T);
    gsl_matrix_complex *Z = gsl_matrix_complex_alloc((size_t)nz, (size_t)nz);
    gsl_permutation *perm = gsl_permutation_alloc((size_t)nz);
    gsl_vector_complex *rhs = gsl_vector_complex_alloc((size_t)nz), *x = gsl_vector_complex_alloc((size_t)nz);
    if (Z && perm && rhs && x) {
        for (int i = 0; i < nz; i++)
            for (int j = 0; j < nz; j++) {
                double complex v = (i == j ? z : 0.0) - ss->A[i * nz + j];
                gsl_matrix_complex_set(Z, (size_t)i, (size_t)j, gsl_complex_rect(creal(v), cimag(v)));
            }
        int sg;
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        if (gsl_linalg_complex_LU_decomp(Z, perm, &sg) == GSL_SUCCESS) {
            rc = 0;
            for (int cc = 0; cc < nu && rc == 0; cc++) {
                for (int i = 0; i < nz; i++) gsl_vector_complex_set(rhs, (size_t)i, gsl_complex_rect(ss->B[i * nu + cc], 0.0));
                if (gsl_linalg_complex_LU_solve(Z, perm, rhs, x) != GSL_SUCCESS) { rc = -1; break; }
                for (int r = 0; r < ny; r++) {
                    double complex v = ss->D[r * nu + cc];
                    for (int i = 0; i < nz; i++) {
                        gsl_complex xi = gsl_vector_complex_get(x, (size_t)i);
                        v += ss->C[r * nz + i] * (GSL_REAL(xi) + I * GSL_IMAG(xi));
                    }
                    H[r * nu + cc] = v;
                }
            }
        }
        gsl_set_error_handler(old);
    }
    if (Z) gsl_matrix_complex_free(Z);
    if (perm) gsl_permutation_free(perm);
    if (rhs) gsl_vector_complex_free(rhs);
    if (x) gsl_vector_complex_free(x);
    return rc;
}

int fa_loop_freq_init(fa_loop_freq *f, const double *A, const double *B, const double *C, const double *D, int nz,
                      int nu, int ny, double T)
{
    memset(f, 0, sizeof *f);
    f->nz = nz, f->nu = nu, f->ny = ny, f->T = T, f->refine = 1;
    size_t z = (size_t)(nz > 0 ? nz : 1), u = (size_t)(nu > 0 ? nu : 1), y = (size_t)(ny > 0 ? ny : 1);
    f->Hs = malloc(sizeof *f->Hs * z * z);
    f->U = malloc(sizeof *f->U * z * z);
    f->Bh = malloc(sizeof *f->Bh * z * u);
    f->Ch = malloc(sizeof *f->Ch * y * z);
    f->A = malloc(sizeof *f->A * z * z);
    f->B = malloc(sizeof *f->B * z * u);
    f->C = malloc(sizeof *f->C * y * z);
    f->D = malloc(sizeof *f->D * y * u);
    gsl_matrix *H = gsl_matrix_alloc(z, z), *Um = gsl_matrix_alloc(z, z);
    gsl_vector *tau = gsl_vector_alloc(z);
    int rc = -1, finite = 1;
    for (int i = 0; i < nz * nz && finite; i++) finite = isfinite(A[i]);   /* no reduction of a non-finite A */
    if (finite && nz <= FA_LOOP_MAX_STATE && f->Hs && f->U && f->Bh && f->Ch && f->A && f->B && f->C && f->D && H && Um && tau) {
        gsl_matrix_set_identity(Um);
        gsl_matrix_set_identity(H);
        for (int i = 0; i < nz; i++)
            for (int j = 0; j < nz; j++) gsl_matrix_set(H, (size_t)i, (size_t)j, A[i * nz + j]);
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        rc = nz < 2 ? 0 : gsl_linalg_hessenberg_decomp(H, tau) || gsl_linalg_hessenberg_unpack(H, tau, Um) ? -1 : 0;
        if (nz >= 2 && rc == 0) gsl_linalg_hessenberg_set_zero(H);
        gsl_set_error_handler(old);
    }
    if (rc == 0) {
        for (int i = 0; i < nz; i++)
            for (int j = 0; j < nz; j++) {
                f->Hs[i * nz + j] = gsl_matrix_get(H, (size_t)i, (size_t)j);
                f->U[i * nz + j] = gsl_matrix_get(Um, (size_t)i, (size_t)j);
            }
        for (int i = 0; i < nz; i++)   /* U^T B */
            for (int c = 0; c < nu; c++) {
                double v = 0.0;
                for (int q = 0; q < nz; q++) v += f->U[q * nz + i] * B[q * nu + c];
                f->Bh[i * nu + c] = v;
            }
        for (int r = 0; r < ny; r++)   /* C U */
            for (int j = 0; j < nz; j++) {
                double v = 0.0;
                for (int q = 0; q < nz; q++) v += C[r * nz + q] * f->U[q * nz + j];
                f->Ch[r * nz + j] = v;
            }
        memcpy(f->A, A, sizeof *f->A * (size_t)nz * (size_t)nz);
        memcpy(f->B, B, sizeof *f->B * (size_t)nz * (size_t)nu);
        memcpy(f->C, C, sizeof *f->C * (size_t)ny * (size_t)nz);
        memcpy(f->D, D, sizeof *f->D * (size_t)ny * (size_t)nu);
    }
    if (H) gsl_matrix_free(H);
    if (Um) gsl_matrix_free(Um);
    if (tau) gsl_vector_free(tau);
    if (rc) fa_loop_freq_free(f);
    return rc;
}

int fa_loop_freq_ss(fa_loop_freq *f, const fa_loop_ss *ss)
{
    return fa_loop_freq_init(f, ss->A, ss->B, ss->C, ss->D, ss->nz, ss->nu, ss->ny, ss->T);
}

/* The factors of zI - Hs (row-major, nz x nz, real and imaginary parts apart): the upper
 * triangle on and above the diagonal, the multiplier and the row swap of each elimination
 * step, the pivots' inverses.  Mr, Mi point into the allocation's tail (nz^2 each). */
typedef struct {
    double *Mr, *Mi;
    double lr[FA_LOOP_MAX_STATE], li[FA_LOOP_MAX_STATE], dr[FA_LOOP_MAX_STATE], di[FA_LOOP_MAX_STATE];
    unsigned char swap[FA_LOOP_MAX_STATE];
} fa__hess_lu;

/* y = (zI - Hs)^-1 y in place (yr + j yi) */
static void fa__hess_solve(const fa__hess_lu *F, int nz, double *yr, double *yi)
{
    for (int k = 0; k + 1 < nz; k++) {
        if (F->swap[k]) {
            double t = yr[k]; yr[k] = yr[k + 1]; yr[k + 1] = t;
            t = yi[k]; yi[k] = yi[k + 1]; yi[k + 1] = t;
        }
        yr[k + 1] -= F->lr[k] * yr[k] - F->li[k] * yi[k];
        yi[k + 1] -= F->lr[k] * yi[k] + F->li[k] * yr[k];
    }
    for (int i = nz - 1; i >= 0; i--) {
        double vr = yr[i], vi = yi[i];
        const double *mr = F->Mr + (size_t)i * (size_t)nz, *mi = F->Mi + (size_t)i * (size_t)nz;
        for (int j = i + 1; j < nz; j++) vr -= mr[j] * yr[j] - mi[j] * yi[j], vi -= mr[j] * yi[j] + mi[j] * yr[j];
        yr[i] = vr * F->dr[i] - vi * F->di[i];
        yi[i] = vr * F->di[i] + vi * F->dr[i];
    }
}

/* out = M in (M real n x n row-major, or its transpose), for a complex vector */
static void fa__real_mv(const double *M, int n, int transpose, const double *ir, const double *ii, double *outr, double *outi)
{
    for (int i = 0; i < n; i++) {
        double vr = 0.0, vi = 0.0;
        if (transpose)
            for (int q = 0; q < n; q++) vr += M[q * n + i] * ir[q], vi += M[q * n + i] * ii[q];
        else {
            const double *m = M + (size_t)i * (size_t)n;
            for (int q = 0; q < n; q++) vr += m[q] * ir[q], vi += m[q] * ii[q];
        }
        outr[i] = vr, outi[i] = vi;
    }
}

int fa_loop_freq_at_cols(const fa_loop_freq *f, double complex z, unsigned long cols, double complex *H)
{
    int nz = f->nz, nu = f->nu, ny = f->ny;
    const double *Hs = f->Hs, *U = f->U;
    if (!Hs) return -1;
    size_t n2 = (size_t)(nz > 0 ? nz : 1) * (size_t)(nz > 0 ? nz : 1);
    fa__hess_lu *F = malloc(sizeof *F + 2 * n2 * sizeof(double));   /* sized to the model: no large block a point */
    if (!F) return -1;
    F->Mr = (double *)(void *)(F + 1);
    F->Mi = F->Mr + n2;
    double *Mr = F->Mr, *Mi = F->Mi, zr = creal(z), zi = cimag(z);
    for (int i = 0; i < nz; i++)
        for (int j = i > 0 ? i - 1 : 0; j < nz; j++) {
            Mr[i * nz + j] = (i == j ? zr : 0.0) - Hs[i * nz + j];
            Mi[i * nz + j] = i == j ? zi : 0.0;
        }
    /* elimination between rows k and k + 1, the larger of the two (in |re| + |im|) as the pivot */
    int rc = 0;
    for (int k = 0; k < nz; k++) {
        double *ar = Mr + (size_t)k * (size_t)nz, *ai = Mi + (size_t)k * (size_t)nz, *br = ar + nz, *bi = ai + nz;
        F->swap[k] = k + 1 < nz && fabs(br[k]) + fabs(bi[k]) > fabs(ar[k]) + fabs(ai[k]);
        if (F->swap[k])
            for (int j = k; j < nz; j++) {
                double t = ar[j]; ar[j] = br[j]; br[j] = t;
                t = ai[j]; ai[j] = bi[j]; bi[j] = t;
            }
        /* 1 / pivot, scaled against overflow */
        double sc = fmax(fabs(ar[k]), fabs(ai[k]));
        if (!(sc > 0.0) || !isfinite(sc)) { rc = -1; break; }   /* z an eigenvalue (or not finite) */
        double pr = ar[k] / sc, pi = ai[k] / sc, q = sc * (pr * pr + pi * pi);
        F->dr[k] = pr / q, F->di[k] = -pi / q;
        if (k + 1 < nz) {
            double lr = br[k] * F->dr[k] - bi[k] * F->di[k], li = br[k] * F->di[k] + bi[k] * F->dr[k];
            F->lr[k] = lr, F->li[k] = li;
            for (int j = k + 1; j < nz; j++) br[j] -= lr * ar[j] - li * ai[j], bi[j] -= lr * ai[j] + li * ar[j];
            br[k] = bi[k] = 0.0;
        }
    }
    for (int c = 0; c < nu && rc == 0; c++) {
        if (c < (int)(8 * sizeof cols) && !(cols >> c & 1UL)) continue;
        double yr[FA_LOOP_MAX_STATE], yi[FA_LOOP_MAX_STATE], xr[FA_LOOP_MAX_STATE], xi[FA_LOOP_MAX_STATE];
        double rr[FA_LOOP_MAX_STATE], ri[FA_LOOP_MAX_STATE];
        for (int i = 0; i < nz; i++) yr[i] = f->Bh[i * nu + c], yi[i] = 0.0;
        fa__hess_solve(F, nz, yr, yi);
        if (!f->refine) {   /* H = (C U) y + D */
            for (int q = 0; q < ny; q++) {
                double vr = f->D[q * nu + c], vi = 0.0;
                const double *cq = f->Ch + (size_t)q * (size_t)nz;
                for (int i = 0; i < nz; i++) vr += cq[i] * yr[i], vi += cq[i] * yi[i];
                H[q * nu + c] = vr + I * vi;
            }
            continue;
        }
        fa__real_mv(U, nz, 0, yr, yi, xr, xi);   /* x = U y */
        /* one refinement: r = b - (zI - A) x, x += U (zI - Hs)^-1 U^T r */
        fa__real_mv(f->A, nz, 0, xr, xi, rr, ri);
        for (int i = 0; i < nz; i++) {
            double vr = f->B[i * nu + c] - (zr * xr[i] - zi * xi[i]) + rr[i], vi = -(zr * xi[i] + zi * xr[i]) + ri[i];
            rr[i] = vr, ri[i] = vi;
        }
        fa__real_mv(U, nz, 1, rr, ri, yr, yi);
        fa__hess_solve(F, nz, yr, yi);
        fa__real_mv(U, nz, 0, yr, yi, rr, ri);
        for (int i = 0; i < nz; i++) xr[i] += rr[i], xi[i] += ri[i];
        for (int q = 0; q < ny; q++) {
            double vr = f->D[q * nu + c], vi = 0.0;
            const double *cq = f->C + (size_t)q * (size_t)nz;
            for (int i = 0; i < nz; i++) vr += cq[i] * xr[i], vi += cq[i] * xi[i];
            H[q * nu + c] = vr + I * vi;
        }
    }
    free(F);
    return rc;
}

int fa_loop_freq_at(const fa_loop_freq *f, double complex z, double complex *H)
{
    return fa_loop_freq_at_cols(f, z, ~0UL, H);
}

int fa_loop_freq_eval(const fa_loop_freq *f, double omega, double complex *H)
{
    return fa_loop_freq_at(f, cexp(I * omega * f->T), H);
}

void fa_loop_freq_free(fa_loop_freq *f)
{
    free(f->Hs), free(f->U), free(f->Bh), free(f->Ch), free(f->A), free(f->B), free(f->C), free(f->D);
    f->Hs = f->U = f->Bh = f->Ch = f->A = f->B = f->C = f->D = NULL;
}

int fa_loop_ss_zeros(const fa_loop_ss *ss, int out, int in, double complex *zeros)
{
    int nz = ss->nz, N = nz + 1, k = 0;
    gsl_matrix *P = gsl_matrix_calloc((size_t)N, (size_t)N), *Q = gsl_matrix_calloc((size_t)N, (size_t)N);
    gsl_vector_complex *alpha = gsl_vector_complex_alloc((size_t)N);
    gsl_vector *beta = gsl_vector_alloc((size_t)N);
    gsl_eigen_gen_workspace *w = gsl_eigen_gen_alloc((size_t)N);
    if (P && Q && alpha && beta && w) {
        /* [A B; C D] v = z [I 0; 0 0] v */
        for (int i = 0; i < nz; i++) {
            for (int j = 0; j < nz; j++) gsl_matrix_set(P, (size_t)i, (size_t)j, ss->A[i * nz + j]);
            gsl_matrix_set(P, (size_t)i, (size_t)nz, ss->B[i * ss->nu + in]);
            gsl_matrix_set(P, (size_t)nz, (size_t)i, ss->C[out * nz + i]);
            gsl_matrix_set(Q, (size_t)i, (size_t)i, 1.0);
        }
        gsl_matrix_set(P, (size_t)nz, (size_t)nz, ss->D[out * ss->nu + in]);
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int st = fa_gsl_eigen_gen(P, Q, alpha, beta, w);
        gsl_set_error_handler(old);
        if (st == GSL_SUCCESS) {
            double scale = 1.0;
            for (int i = 0; i < nz * nz; i++) scale = fmax(scale, fabs(ss->A[i]));
            for (int i = 0; i < N; i++) {
                double b = gsl_vector_get(beta, (size_t)i);
                gsl_complex a = gsl_vector_complex_get(alpha, (size_t)i);
                double complex av = GSL_REAL(a) + I * GSL_IMAG(a);
                if (fabs(b) > 1e-9 * cabs(av) / scale && fabs(b) > 0.0) {
                    double complex zz = av / b;
                    if (cabs(zz) < 1e6) zeros[k++] = zz;
                }
            }
        }
    }
    if (P) gsl_matrix_free(P);
    if (Q) gsl_matrix_free(Q);
    if (alpha) gsl_vector_complex_free(alpha);
    if (beta) gsl_vector_free(beta);
    if (w) gsl_eigen_gen_free(w);
    return k;
}

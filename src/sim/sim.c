/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sim.c - stepping the simulator (see sim.h; its set-up: sim_setup.c): RK4 with event
 * splitting, the exact integration between friction events, sensors, the plant I/O. */
#include "sim/sim.h"
#include "model/damping.h"

#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_randist.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model/discretize.h"
#include "sim/sim_taylor.h"

/* x = (θm, ωm, θ1..θn, θ'1..θ'n).  The step functions take n as an argument that the
 * specialisations below make a compile-time constant, so the small loops unroll. */
#if defined(__GNUC__)
#define FA__HOT static inline __attribute__((always_inline))
#else
#define FA__HOT static inline
#endif

/* unroll the short fixed-length loops of the specialised step functions */
#if defined(__clang__)
#define FA__UNROLL                   /* clang unrolls these itself; forcing it makes sanitizer builds crawl */
#elif defined(__GNUC__) && __GNUC__ >= 8
#define FA__UNROLL _Pragma("GCC unroll 16")
#else
#define FA__UNROLL
#endif

FA__HOT double fa__dot(const double *a, const double *x, int nx)
{
    double d = 0.0;
    FA__UNROLL
    for (int k = 0; k < nx; k++) d += a[k] * x[k];
    return d;
}

/* torque on the motor from everything but Coulomb friction */
FA__HOT double fa__drive_torque(const fa_sim *s, const double *x, double i, int nx)
{
    return fa__dot(s->drive_row, x, nx) + s->arm.motor.K * i;
}

/* Karnopp: inside the window, stick while |drive| <= Coulomb level of its direction. */
FA__HOT int fa__sticks(const fa_sim *s, const double *x, double drive)
{
    const fa_friction *f = &s->arm.friction;
    if (fabs(x[1]) >= f->stiction_window) return 0;
    double lvl = drive >= 0 ? f->coulomb_pos : f->coulomb_neg;
    return fabs(drive) <= lvl;
}

/* cls (may be NULL): the friction at x, +1 for +F_c, -1 for -F_c, 0 static (balancing the drive) */
FA__HOT void fa__deriv_cls(const fa_sim *s, const double *x, double i, double *dx, int n, int *cls)
{
    const fa_friction *f = &s->arm.friction;
    int nx = 2 + 2 * n;
    double drive = fa__drive_torque(s, x, i, nx), fr;
    if (fabs(x[1]) < f->stiction_window) {
        /* inside the window: static friction cancels the drive up to the Coulomb level */
        double lvl = drive >= 0 ? f->coulomb_pos : f->coulomb_neg;
        fr = fabs(drive) <= lvl ? drive : (drive >= 0 ? lvl : -lvl);
        if (cls) *cls = fabs(drive) <= lvl ? 0 : drive >= 0 ? 1 : -1;
    } else {
        fr = x[1] > 0 ? f->coulomb_pos : -f->coulomb_neg;
        if (cls) *cls = x[1] > 0 ? 1 : -1;
    }
    dx[0] = x[1];
    dx[1] = (drive - fr) * s->inv_J;
    for (int r = 0; r < n; r++) {
        dx[2 + r] = x[2 + n + r];
        dx[2 + n + r] = fa__dot(s->acc_rows[r], x, nx);
    }
    if (s->clamp_tip) { dx[1 + n] = 0.0; dx[1 + 2 * n] = 0.0; }
}

/* One classical RK4 step; returns 1 when the four stages saw the same friction. */
FA__HOT int fa__rk4_cls(const fa_sim *s, double *x, double i, double h, int n)
{
    double k1[FA_SIM_NX], k2[FA_SIM_NX], k3[FA_SIM_NX], k4[FA_SIM_NX], t[FA_SIM_NX];
    int nx = 2 + 2 * n, c1, c2, c3, c4;
    fa__deriv_cls(s, x, i, k1, n, &c1);
    for (int k = 0; k < nx; k++) t[k] = x[k] + 0.5 * h * k1[k];
    fa__deriv_cls(s, t, i, k2, n, &c2);
    for (int k = 0; k < nx; k++) t[k] = x[k] + 0.5 * h * k2[k];
    fa__deriv_cls(s, t, i, k3, n, &c3);
    for (int k = 0; k < nx; k++) t[k] = x[k] + h * k3[k];
    fa__deriv_cls(s, t, i, k4, n, &c4);
    for (int k = 0; k < nx; k++) x[k] += h / 6 * (k1[k] + 2 * k2[k] + 2 * k3[k] + k4[k]);
    if (c1 == c2 && c2 == c3 && c3 == c4) return 1;
    /* +F_c and -F_c are one law when both are 0 */
    return s->arm.friction.coulomb_pos == 0.0 && s->arm.friction.coulomb_neg == 0.0 && c1 && c2 && c3 && c4;
}

/* hold a stuck motor exactly still (no creep inside the window) */
FA__HOT void fa__hold(const fa_sim *s, double *x, double i, int n)
{
    if (fabs(x[1]) < s->arm.friction.stiction_window && fa__sticks(s, x, fa__drive_torque(s, x, i, 2 + 2 * n)))
        x[1] = 0.0;
}

/* An RK4 step across a friction switch (its stages see different friction) is only first
 * order; it is halved, down to h / 2^FA__SPLIT_DEPTH, so the switch costs an error of that
 * step rather than of the whole substep. */
#define FA__SPLIT_DEPTH 20
#define FA__SPLIT_BUDGET 256         /* halvings per substep: a chattering step stops splitting */
static void fa__rk4_split(const fa_sim *s, double *x, double i, double h, int n, int depth, int *budget)
{
    double y[FA_SIM_NX];
    memcpy(y, x, sizeof y);
    if (fa__rk4_cls(s, y, i, h, n) || depth == 0 || *budget <= 0) { memcpy(x, y, sizeof y); return; }
    (*budget)--;
    fa__rk4_split(s, x, i, 0.5 * h, n, depth - 1, budget);
    fa__hold(s, x, i, n);
    fa__rk4_split(s, x, i, 0.5 * h, n, depth - 1, budget);
}

/* The closed-form substep, when the Coulomb force is the same at all four RK4 stages (then
 * it is the same arithmetic as fa__rk4, up to rounding); returns 0 when it does not apply. */
FA__HOT int fa__rk4_fast(const fa_sim *s, double *x, double i, int n)
{
    const fa_friction *f = &s->arm.friction;
    int nx = 2 + 2 * n;
    double w = x[1], y[FA_SIM_NX];
    if (w == 0.0) {   /* stuck: stays stuck while every stage's drive is within the Coulomb level */
        double ki = s->arm.motor.K * i;
        for (int st = 0; st < 4; st++) {
            double d = fa__dot(s->stuck_drive_row[st], x, nx) + ki;
            if (!(fabs(d) <= (d >= 0 ? f->coulomb_pos : f->coulomb_neg))) return 0;
        }
        if (!(f->stiction_window > 0)) return 0;
        for (int r = 0; r < nx; r++) y[r] = fa__dot(s->Ps[r], x, nx);
        for (int r = 0; r < nx; r++) x[r] = y[r];
        return 1;
    }
    double ki = s->arm.motor.K * i, u;
    if (fabs(w) >= f->stiction_window) {
        /* sliding: F = ±F_c by the sign of ω, at every stage */
        u = ki - (w > 0 ? f->coulomb_pos : -f->coulomb_neg);
        for (int st = 0; st < 3; st++) {
            double ws = fa__dot(s->stage_row[st], x, nx) + s->stage_u[st] * u;
            if (fabs(ws) < f->stiction_window || (ws > 0) != (w > 0)) return 0;
        }
    } else {
        /* breaking away inside the window: F = ±F_c by the sign of the drive, at every stage */
        double d0 = fa__dot(s->drive_row, x, nx) + ki;
        double lvl = d0 >= 0 ? f->coulomb_pos : f->coulomb_neg;
        if (!(fabs(d0) > lvl)) return 0;
        u = ki - (d0 >= 0 ? lvl : -lvl);
        for (int st = 0; st < 3; st++) {
            double ws = fa__dot(s->stage_row[st], x, nx) + s->stage_u[st] * u;
            double ds = fa__dot(s->stage_drive_row[st + 1], x, nx) + s->stage_drive_u[st + 1] * u + ki;
            if (!(fabs(ws) < f->stiction_window) || (ds >= 0) != (d0 >= 0) || !(fabs(ds) > lvl)) return 0;
        }
    }
    for (int r = 0; r < nx; r++) y[r] = fa__dot(s->P[r], x, nx) + s->q[r] * u;
    for (int r = 0; r < nx; r++) x[r] = y[r];
    return 1;
}

/* All substeps of one period. */
FA__HOT void fa__period(fa_sim *s, double *x, double i, double h, int n)
{
    for (int k = 0; k < s->substeps; k++) {
        if (s->closed_form && fa__rk4_fast(s, x, i, n)) s->fast_substeps++;
        else {
            int budget = FA__SPLIT_BUDGET;
            fa__rk4_split(s, x, i, h, n, FA__SPLIT_DEPTH, &budget);
            s->slow_substeps++;
        }
        fa__hold(s, x, i, n);
    }
}

/* ---- the exact method ---- */

#define FA__MAX(a, b) ((a) > (b) ? (a) : (b))

/* Friction regimes of the Karnopp law: stuck; Coulomb torque +F_c outside the window
 * (ω >= w) or inside it (|ω| < w, drive > F_c+); and the same for -F_c. */
enum { FA__STUCK = 0, FA__POS_OUT = 1, FA__POS_IN = 2, FA__NEG_OUT = -1, FA__NEG_IN = -2 };

/* An event function g = c·(ω or drive torque) + e, >= 0 while the regime holds; on
 * reaching zero the regime becomes `next` (FA__DECIDE: by the drive, inside the window). */
#define FA__DECIDE 9
typedef struct { int drive; double c, e; int next; } fa__ev;

FA__HOT int fa__events_of(const fa_sim *s, int r, fa__ev *ev)
{
    const fa_friction *f = &s->arm.friction;
    double w = f->stiction_window;
    /* a drive leaving +F_c or -F_c inside the window enters the static band [-F_c-, F_c+],
     * and sticks, unless the band is a point (no Coulomb friction): then it goes on through */
    int band = f->coulomb_pos + f->coulomb_neg > 0.0;
    switch (r) {
    case FA__STUCK:
        ev[0] = (fa__ev){1, -1.0, f->coulomb_pos, FA__POS_IN};
        ev[1] = (fa__ev){1, 1.0, f->coulomb_neg, FA__NEG_IN};
        return 2;
    case FA__POS_OUT: ev[0] = (fa__ev){0, 1.0, -w, FA__DECIDE}; return 1;
    case FA__NEG_OUT: ev[0] = (fa__ev){0, -1.0, -w, FA__DECIDE}; return 1;
    case FA__POS_IN:
        ev[0] = (fa__ev){1, 1.0, -f->coulomb_pos, band ? FA__STUCK : FA__NEG_IN};
        ev[1] = (fa__ev){0, -1.0, w, FA__POS_OUT};
        ev[2] = (fa__ev){0, 1.0, w, FA__NEG_OUT};
        return 3;
    default: /* FA__NEG_IN */
        ev[0] = (fa__ev){1, -1.0, -f->coulomb_neg, band ? FA__STUCK : FA__POS_IN};
        ev[1] = (fa__ev){0, 1.0, w, FA__NEG_OUT};
        ev[2] = (fa__ev){0, -1.0, w, FA__POS_OUT};
        return 3;
    }
}

/* Inside the window (or at rest): +F_c or -F_c by the drive, else stuck. */
FA__HOT int fa__window_regime(const fa_sim *s, double d)
{
    if (d > s->arm.friction.coulomb_pos) return FA__POS_IN;
    if (d < -s->arm.friction.coulomb_neg) return FA__NEG_IN;
    return FA__STUCK;
}

/* The regime of a state, as the RK4 reference reads it. */
FA__HOT int fa__regime(const fa_sim *s, const double *x, double ki, int nx)
{
    double w = s->arm.friction.stiction_window;
    if (x[1] >= w) return FA__POS_OUT;
    if (x[1] <= -w) return FA__NEG_OUT;
    return fa__window_regime(s, fa__dot(s->drive_row, x, nx) + ki);
}

/* The torque input u = K i - F of a sliding regime (0 when stuck). */
FA__HOT double fa__input(const fa_sim *s, int r, double ki)
{
    return r > 0 ? ki - s->arm.friction.coulomb_pos : r < 0 ? ki + s->arm.friction.coulomb_neg : 0.0;
}

#define FA__MIN(a, b) ((a) < (b) ? (a) : (b))
#define FA__MAX_EVENTS 1000          /* events per period: a Zeno guard */

/* The real roots of qa s² + qb s + qc (none, one or two). */
FA__HOT int fa__quad_roots(double qa, double qb, double qc, double *rt)
{
    if (fabs(qa) > 1e-300) {
        double disc = qb * qb - 4.0 * qa * qc;
        if (disc < 0.0) return 0;
        double sq = sqrt(disc), q = -0.5 * (qb + (qb >= 0 ? sq : -sq));
        rt[0] = q / qa;
        if (q == 0.0) return 1;
        rt[1] = qc / q;
        return 2;
    }
    if (fabs(qb) > 1e-300) { rt[0] = -qc / qb; return 1; }
    return 0;
}

/* 1 when g(s) >= b0 + b1 s + b2 s² + b3 s³ - rem s⁴ (rem: the bound of the rest of the
 * series) stays above the rounding allowance rnd on (0, 1]; or, from b0 >= 0, rises. */
FA__HOT int fa__cubic_clear(double b0, double b1, double b2, double b3, double rem, double rnd)
{
    double neg = FA__MIN(b2, 0.0) + FA__MIN(b3, 0.0) - rem;
    if (b0 + FA__MIN(b1, 0.0) + neg > rnd) return 1;
    if (b0 >= 0.0 && b1 + neg > rnd) return 1;   /* g(s) >= b0 + s (b1 + neg) */
    if (b0 - rem <= rnd || b0 + b1 + b2 + b3 - rem <= rnd) return 0;
    double rt[2];
    int nr = fa__quad_roots(3.0 * b3, 2.0 * b2, b1, rt);
    for (int k = 0; k < nr; k++)
        if (rt[k] > 0.0 && rt[k] < 1.0 && ((b3 * rt[k] + b2) * rt[k] + b1) * rt[k] + b0 - rem <= rnd) return 0;
    return 1;
}

/* The quantity an event function is made of: 0 ω, 1 the drive torque sliding, 2 stuck. */
FA__HOT int fa__ev_quantity(const fa__ev *ev, int r)
{
    return ev->drive ? (r == FA__STUCK ? 2 : 1) : 0;
}

/* 1 when no event function of regime r can reach zero within a sub-step from z: each
 * one's cubic from the rows ev_cub stays above the rest of its series (ev_rem·|z|) and a
 * rounding allowance.  Valid for any segment of at most a sub-step. */
FA__HOT int fa__clear(const fa_sim *s, int r, const double *z, double ki, int nz)
{
    fa__ev evs[3];
    int ne = fa__events_of(s, r, evs), have[3] = {0, 0, 0};
    double c[3][4], rem[3], sc[3], az[FA_SIM_NX + 1];
    FA__UNROLL
    for (int j = 0; j < nz; j++) az[j] = fabs(z[j]);
    for (int e = 0; e < ne; e++) {
        int q = fa__ev_quantity(&evs[e], r);
        if (!have[q]) {
            for (int k = 0; k < 4; k++) c[q][k] = fa__dot(s->ev_cub[q][k], z, nz);
            rem[q] = fa__dot(s->ev_rem[q], az, nz);
            sc[q] = fa__dot(s->ev_abs[q], az, nz);
            if (q) { c[q][0] += ki; sc[q] += fabs(ki); }
            have[q] = 1;
        }
        double cc = evs[e].c, b0 = cc * c[q][0] + evs[e].e, rnd = 1e-12 * (sc[q] + fabs(evs[e].e));
        if (fa__cubic_clear(b0, cc * c[q][1], cc * c[q][2], cc * c[q][3], rem[q], rnd)) continue;
        /* the bound from |z| can be loose (a rigid motion cancels in the drive torque):
         * once, the rest of the series term by term */
        if (have[q] == 1) {
            double hk = s->h_sub * s->h_sub * s->h_sub, t = 0.0;
            for (int k = 4; k <= s->K; k++) { hk *= s->h_sub; t += fabs(fa__dot(s->ev_row[q][k], z, nz)) * hk; }
            rem[q] = t;
            have[q] = 2;
        }
        if (!fa__cubic_clear(b0, cc * c[q][1], cc * c[q][2], cc * c[q][3], rem[q], rnd)) return 0;
    }
    return 1;
}

/* p(s) = Σ_{k<=K} b[k] s^k, and p', p'' */
static double fa__poly(const double *b, int K, double x)
{
    double v = b[K];
    for (int k = K - 1; k >= 0; k--) v = v * x + b[k];
    return v;
}

static void fa__poly_d12(const double *b, int K, double x, double *d1, double *d2)
{
    double v1 = K * b[K], v2 = (double)K * (K - 1) * b[K];
    for (int k = K - 1; k >= 1; k--) v1 = v1 * x + k * b[k];
    for (int k = K - 1; k >= 2; k--) v2 = v2 * x + (double)k * (k - 1) * b[k];
    *d1 = v1;
    *d2 = v2;
}

/* The earliest s in (0, smax] at which p turns negative, returned on the far side
 * (p < 0) within tol_s, or -1 when p stays >= 0.  p is checked at its turning points
 * (those of its cubic part, refined by Newton on p') and at smax; a sign change is then
 * bracketed and closed by regula falsi (Illinois), bisection when that stalls. */
static double fa__earliest_root(const double *b, int K, double smax, double tol_s)
{
    double cand[3], rt[2];
    int nc = 0, nr = fa__quad_roots(3.0 * b[3], 2.0 * b[2], b[1], rt);
    for (int j = 0; j < nr; j++) {
        double c = rt[j];
        for (int it = 0; it < 2 && c > -0.5 && c < 1.5; it++) {
            double d1, d2;
            fa__poly_d12(b, K, c, &d1, &d2);
            if (d2 != 0.0) c -= d1 / d2;
        }
        if (c > 0.0 && c < smax) cand[nc++] = c;
    }
    if (nc == 2 && cand[1] < cand[0]) { double t = cand[0]; cand[0] = cand[1]; cand[1] = t; }
    cand[nc++] = smax;
    double a = 0.0, ga = b[0] > 0.0 ? b[0] : 0.0;
    for (int j = 0; j < nc; j++) {
        double e = cand[j], ge;
        if (e <= a) continue;
        ge = fa__poly(b, K, e);
        if (ge >= 0.0) { a = e; ga = ge; continue; }
        if (a == 0.0 && b[0] < 0.0) return 0.0;   /* below zero from the start: at once */
        int side = 0;
        for (int it = 0; it < 200 && e - a > tol_s; it++) {
            double m = ga - ge > 0.0 ? a + (e - a) * ga / (ga - ge) : 0.5 * (a + e);
            if (!(m > a && m < e) || it >= 60) m = 0.5 * (a + e);
            double gm = fa__poly(b, K, m);
            if (gm < 0.0) {
                e = m; ge = gm;
                if (side == -1) ga *= 0.5;
                side = -1;
            } else {
                a = m; ga = gm;
                if (side == 1) ge *= 0.5;
                side = 1;
            }
        }
        return e;
    }
    return -1.0;
}

/* The Taylor order for a segment of length L (at most the sub-step's K). */
FA__HOT int fa__order(const fa_sim *s, double L)
{
    int K = fa__taylor_order(s->gen_norm * L, s->K);
    return K < 3 ? 3 : K;
}

/* The earliest event of regime r within the segment [0, L] from z: its time (on the far
 * side, within FA_SIM_EVENT_TOL) with *to the regime after it, or -1 when there is none. */
static double fa__locate(const fa_sim *s, int r, const double *z, double L, double ki, int *to)
{
    fa__ev evs[3];
    int ne = fa__events_of(s, r, evs), nz = s->nx + 1, K = fa__order(s, L), have[3] = {0, 0, 0};
    double cf[3][FA_SIM_KMAX + 1], b[FA_SIM_KMAX + 1], best = 1.0;
    int found = 0;
    for (int e = 0; e < ne; e++) {
        int q = fa__ev_quantity(&evs[e], r);
        if (!have[q]) {
            double Lk = 1.0;
            for (int k = 0; k <= K; k++) { cf[q][k] = fa__dot(s->ev_row[q][k], z, nz) * Lk; Lk *= L; }
            if (q) cf[q][0] += ki;
            have[q] = 1;
        }
        for (int k = 0; k <= K; k++) b[k] = evs[e].c * cf[q][k];
        b[0] += evs[e].e;
        double se = fa__earliest_root(b, K, best, FA_SIM_EVENT_TOL / L);
        if (se >= 0.0 && (!found || se < best)) { best = se; *to = evs[e].next; found = 1; }
    }
    return found ? best * L : -1.0;
}

/* z <- the flow of regime r over L (the Taylor series by Horner's rule). */
FA__HOT void fa__flow(const fa_sim *s, int r, double *z, double L, int nx)
{
    enum { NZ = FA_SIM_NX + 1 };
    const double (*M)[NZ] = r ? (const double (*)[NZ])s->Az : (const double (*)[NZ])s->Azs;
    int K = fa__order(s, L), i0 = r ? 0 : 2;
    double v[NZ], w[NZ];
    memcpy(v, z, sizeof(double) * (size_t)(nx + 1));
    for (int k = K; k >= 1; k--) {
        double f = L / k;
        for (int i = i0; i < nx; i++) w[i] = z[i] + f * fa__dot(M[i], v, nx + 1);
        for (int i = i0; i < nx; i++) v[i] = w[i];
    }
    for (int i = i0; i < nx; i++) z[i] = v[i];
}

/* z <- one whole sub-step of regime r by its exponential */
FA__HOT void fa__step_sub(const fa_sim *s, int r, double *z, int nx)
{
    double y[FA_SIM_NX];
    if (r) {
        FA__UNROLL
        for (int k = 0; k < nx; k++) y[k] = fa__dot(s->Phi[k], z, nx) + s->Gam[k] * z[nx];
        FA__UNROLL
        for (int k = 0; k < nx; k++) z[k] = y[k];
    } else {
        FA__UNROLL
        for (int k = 2; k < nx; k++) y[k] = fa__dot(s->PhiS[k], z, nx);
        FA__UNROLL
        for (int k = 2; k < nx; k++) z[k] = y[k];
    }
}

/* Switch to regime `to` at z (an event). */
FA__HOT int fa__switch(const fa_sim *s, int to, double *z, double ki, int nx)
{
    if (to == FA__DECIDE) to = fa__window_regime(s, fa__dot(s->drive_row, z, nx) + ki);
    if (to == FA__STUCK) z[1] = 0.0;
    z[nx] = fa__input(s, to, ki);
    return to;
}

/* acc = z^T F over the first no columns (F stored by columns of z: the outputs are
 * independent sums that the compiler may vectorise) */
#if defined(__GNUC__)
/* two lanes of doubles (GCC/clang vector extension; SSE2 on x86-64, NEON on AArch64) */
typedef double fa__v2 __attribute__((vector_size(16)));
FA__HOT void fa__colprod(const double (*F)[FA_SIM_NX + 4], const double *z, int nz, int no, double *acc)
{
    fa__v2 a[(FA_SIM_NX + 4) / 2], f, zj;
    int nv = no / 2;   /* no is even: nx + 2 or nx + 4 */
    zj = (fa__v2){z[0], z[0]};
    FA__UNROLL
    for (int v = 0; v < nv; v++) { memcpy(&f, &F[0][2 * v], sizeof f); a[v] = f * zj; }
    FA__UNROLL
    for (int j = 1; j < nz; j++) {
        zj = (fa__v2){z[j], z[j]};
        FA__UNROLL
        for (int v = 0; v < nv; v++) { memcpy(&f, &F[j][2 * v], sizeof f); a[v] += f * zj; }
    }
    FA__UNROLL
    for (int v = 0; v < nv; v++) memcpy(&acc[2 * v], &a[v], sizeof f);
}
#else
FA__HOT void fa__colprod(const double (*F)[FA_SIM_NX + 4], const double *z, int nz, int no, double *acc)
{
    for (int o = 0; o < no; o++) acc[o] = F[0][o] * z[0];
    for (int j = 1; j < nz; j++)
        for (int o = 0; o < no; o++) acc[o] += F[j][o] * z[j];
}
#endif

/* A whole sub-step in the regimes a motor spends its periods in, as one product: the
 * sub-step's map together with the drive torque's cubic D(s h) = d0 + d1 s + d2 s² + d3 s³
 * (+ at most md s⁴, md = ev_marg·|z|), then fa__clear's first test, each coefficient at its
 * worst sign.  Sliding, ω follows from the drive: ω' = (D - F)/J for the Coulomb torque F
 * of the regime, so ω(s h) = ω0 + (h/J) ((d0 - F) s + d1 s²/2 + d2 s³/3 + ...), with the
 * rest below (h/J)(|d3| + md)/4 s⁴.  Returns 1 with z advanced when the sub-step stands. */
FA__HOT int fa__quick_substep(const fa_sim *s, int r, double *z, double ki, int nx)
{
    const fa_friction *f = &s->arm.friction;
    int nz = nx + 1;
    double az[FA_SIM_NX + 1], acc[FA_SIM_NX + 4];
    FA__UNROLL
    for (int j = 0; j < nz; j++) az[j] = fabs(z[j]);
    if (r == FA__STUCK) {
        /* θ, Θ' of the beam (nx - 2), then the drive's cubic */
        fa__colprod((const double (*)[FA_SIM_NX + 4])s->Fs, z, nz, nx + 2, acc);
        double d0 = acc[nx - 2] + ki, d1 = acc[nx - 1], d2 = acc[nx], d3 = acc[nx + 1];
        double m = fa__dot(s->ev_marg[2], az, nz) + 1e-12 * (fabs(ki) + f->coulomb_pos + f->coulomb_neg);
        double up = d0 + FA__MAX(d1, 0.0) + FA__MAX(d2, 0.0) + FA__MAX(d3, 0.0);
        double lo = d0 + FA__MIN(d1, 0.0) + FA__MIN(d2, 0.0) + FA__MIN(d3, 0.0);
        if (!(up < f->coulomb_pos - m && lo > -f->coulomb_neg + m)) return 0;
        FA__UNROLL
        for (int k = 2; k < nx; k++) z[k] = acc[k - 2];
        return 1;
    }
    /* sliding: x+, then the drive's cubic */
    fa__colprod((const double (*)[FA_SIM_NX + 4])s->Fp, z, nz, nx + 4, acc);
    double c = r > 0 ? 1.0 : -1.0, w = f->stiction_window, lvl = r > 0 ? f->coulomb_pos : f->coulomb_neg;
    double d0 = c * (acc[nx] + ki), d1 = c * acc[nx + 1], d2 = c * acc[nx + 2], d3 = c * acc[nx + 3];
    double md = fa__dot(s->ev_marg[1], az, nz) + 1e-12 * (fabs(ki) + lvl);
    if (r == FA__POS_IN || r == FA__NEG_IN) {
        /* c·drive stays above its Coulomb level, so c ω rises: it stays inside the window
         * when it ends inside */
        if (!(d0 + FA__MIN(d1, 0.0) + FA__MIN(d2, 0.0) + FA__MIN(d3, 0.0) - lvl > md && c * acc[1] < w * (1.0 - 1e-12)))
            return 0;
    } else {
        /* c ω's cubic and the bound of the rest: it stays above the window */
        double hj = s->h_sub * s->inv_J, w0 = c * z[1], w1 = hj * (d0 - lvl), w2 = 0.5 * hj * d1, w3 = (1.0 / 3.0) * hj * d2;
        double mw = 0.25 * hj * (fabs(d3) + md) + 1e-12 * (w + fabs(w0) + fabs(w1));
        if (!(w0 + FA__MIN(w1, 0.0) + FA__MIN(w2, 0.0) + FA__MIN(w3, 0.0) - w > mw)) return 0;
    }
    FA__UNROLL
    for (int k = 0; k < nx; k++) z[k] = acc[k];
    return 1;
}

/* The whole period in one product: fa__quick_substep's test for each of its sub-steps, on
 * the sub-step's cubic as rows on the period's first z (per_p, per_s) and one margin for
 * them all (per_marg, from |Z_j| |z|, which bounds |z| at a sub-step's start), then z <- the
 * period's map.
 * A stiff arm's many sub-steps then cost a few rows each instead of a map each.  Returns 1
 * with z advanced when every sub-step stands. */
/* y[k0..nx) = M z, M by columns (C[j ld + k] = M[k][j], j < nz; nx - k0 even).  Each y[k] is the
 * sum of M[k][j] z[j] for j = 0, 1, ... from 0.0: fa__dot's terms in fa__dot's order on M's
 * row, so the result is the same to the bit.  With GCC's vector extension two rows share each
 * multiply and add (the sums held in registers), which halves the period's map on big arms. */
#if defined(__GNUC__)
typedef double fa__v2d __attribute__((vector_size(16)));
FA__HOT void fa__map_by_columns(const double *C, int ld, const double *z, int nz, int k0, int nx, double *y)
{
    fa__v2d acc[FA_SIM_NX / 2];
    const int np = (nx - k0) / 2;
    FA__UNROLL
    for (int p = 0; p < np; p++) acc[p] = (fa__v2d){0.0, 0.0};
    FA__UNROLL
    for (int j = 0; j < nz; j++) {
        const fa__v2d zj = {z[j], z[j]};
        FA__UNROLL
        for (int p = 0; p < np; p++) {
            fa__v2d c;
            memcpy(&c, &C[j * ld + k0 + 2 * p], sizeof c);
            acc[p] += c * zj;
        }
    }
    FA__UNROLL
    for (int p = 0; p < np; p++) memcpy(&y[k0 + 2 * p], &acc[p], sizeof acc[p]);
}
#else
FA__HOT void fa__map_by_columns(const double *C, int ld, const double *z, int nz, int k0, int nx, double *y)
{
    for (int k = k0; k < nx; k++) {
        double d = 0.0;
        for (int j = 0; j < nz; j++) d += C[j * ld + k] * z[j];
        y[k] = d;
    }
}
#endif

FA__HOT int fa__quick_period(const fa_sim *s, int r, double *z, double ki, int nx)
{
    const fa_friction *f = &s->arm.friction;
    int nz = nx + 1;
    double az[FA_SIM_NX + 1], y[FA_SIM_NX];
    FA__UNROLL
    for (int j = 0; j < nz; j++) az[j] = fabs(z[j]);
    if (r == FA__STUCK) {
        double m = fa__dot(s->per_marg[1], az, nz) + 1e-12 * (fabs(ki) + f->coulomb_pos + f->coulomb_neg);
        for (int j = 0; j < s->per_n; j++) {
            double R[4];   /* the rows of per_s[j] on z */
            fa__map_by_columns(&s->per_sc[j][0][0], 4, z, nz, 0, 4, R);
            double d0 = R[0] + ki, d1 = R[1], d2 = R[2], d3 = R[3];
            double up = d0 + FA__MAX(d1, 0.0) + FA__MAX(d2, 0.0) + FA__MAX(d3, 0.0);
            double lo = d0 + FA__MIN(d1, 0.0) + FA__MIN(d2, 0.0) + FA__MIN(d3, 0.0);
            if (!(up < f->coulomb_pos - m && lo > -f->coulomb_neg + m)) return 0;
        }
        fa__map_by_columns(&s->ZTsc[0][0], FA_SIM_NX, z, nz, 2, nx, y);
        FA__UNROLL
        for (int k = 2; k < nx; k++) z[k] = y[k];
        return 1;
    }
    double c = r > 0 ? 1.0 : -1.0, w = f->stiction_window, lvl = r > 0 ? f->coulomb_pos : f->coulomb_neg;
    double md = fa__dot(s->per_marg[0], az, nz) + 1e-12 * (fabs(ki) + lvl), hj = s->h_sub * s->inv_J;
    int in = r == FA__POS_IN || r == FA__NEG_IN;
    for (int j = 0; j < s->per_n; j++) {
        double R[6];   /* the rows of per_p[j] on z, all six (a row not needed costs less than a branch) */
        fa__map_by_columns(&s->per_pc[j][0][0], 6, z, nz, 0, 6, R);
        double d0 = c * (R[0] + ki), d1 = c * R[1], d2 = c * R[2];
        double d3 = c * R[3];
        if (in) {
            if (!(d0 + FA__MIN(d1, 0.0) + FA__MIN(d2, 0.0) + FA__MIN(d3, 0.0) - lvl > md &&
                  c * R[5] < w * (1.0 - 1e-12)))
                return 0;
        } else {
            double w0 = c * R[4], w1 = hj * (d0 - lvl), w2 = 0.5 * hj * d1, w3 = (1.0 / 3.0) * hj * d2;
            double mw = 0.25 * hj * (fabs(d3) + md) + 1e-12 * (w + fabs(w0) + fabs(w1));
            if (!(w0 + FA__MIN(w1, 0.0) + FA__MIN(w2, 0.0) + FA__MIN(w3, 0.0) - w > mw)) return 0;
        }
    }
    fa__map_by_columns(&s->ZTc[0][0], FA_SIM_NX, z, nz, 0, nx, y);
    FA__UNROLL
    for (int k = 0; k < nx; k++) z[k] = y[k];
    return 1;
}

/* One sub-step of the exact method from regime *rp; returns 1 if it was one step. */
#if defined(__GNUC__)
#define FA__COLD __attribute__((noinline))
#else
#define FA__COLD
#endif

/* The sub-step when the quick test fails (out of line below, so the period's common path
 * stays small): sub-step j of the period. */
FA__HOT int fa__exact_substep_slow(fa_sim *s, int *rp, double *z, double ki, int nx, int *nev, int j)
{
    int r = *rp;
    double t0 = s->t + j * s->h_sub;
    if (fa__clear(s, r, z, ki, nx + 1)) {
        fa__step_sub(s, r, z, nx);
        return 1;
    }
    /* segments from event to event: locate the earliest in what is left of the sub-step,
     * go there by the flow, switch the regime, go on */
    double tau = 0.0, h = s->h_sub;
    for (int first = 1;; first = 0) {
        double L = h - tau, te = -1.0;
        int to = 0;
        if (!first) {   /* after an event: the rest of the sub-step, or all of it after one at its start */
            if (tau == 0.0 && fa__quick_substep(s, r, z, ki, nx)) break;
            if (fa__clear(s, r, z, ki, nx + 1)) {
                if (tau == 0.0) fa__step_sub(s, r, z, nx);
                else fa__flow(s, r, z, L, nx);
                break;
            }
        }
        if (*nev < FA__MAX_EVENTS) te = fa__locate(s, r, z, L, ki, &to);
        else s->event_overflow++;   /* the period finishes in its regime */
        if (te < 0.0) {
            if (tau > 0.0) fa__flow(s, r, z, L, nx);
            else fa__step_sub(s, r, z, nx);
            break;
        }
        if (te > 0.0) fa__flow(s, r, z, te, nx);
        tau += te;
        r = fa__switch(s, to, z, ki, nx);
        (*nev)++;
        s->events++;
        s->last_event = t0 + tau;
        if (h - tau <= FA_SIM_EVENT_TOL) break;
    }
    *rp = r;
    return 0;
}

#define FA__SLOW_N(N) \
    static FA__COLD int fa__exact_substep_slow_##N(fa_sim *s, int *rp, double *z, double ki, int *nev, int j) \
    { \
        return fa__exact_substep_slow(s, rp, z, ki, 2 + 2 * N, nev, j); \
    }
FA__SLOW_N(1)
FA__SLOW_N(2)
FA__SLOW_N(3)
FA__SLOW_N(4)
FA__SLOW_N(5)
FA__SLOW_N(6)

/* One sub-step of the exact method from regime *rp; returns 1 if it was one step. */
FA__HOT int fa__exact_substep(fa_sim *s, int *rp, double *z, double ki, int nx, int *nev, int j)
{
    if (fa__quick_substep(s, *rp, z, ki, nx)) return 1;
    switch (nx) {
    case 4: return fa__exact_substep_slow_1(s, rp, z, ki, nev, j);
    case 6: return fa__exact_substep_slow_2(s, rp, z, ki, nev, j);
    case 8: return fa__exact_substep_slow_3(s, rp, z, ki, nev, j);
    case 10: return fa__exact_substep_slow_4(s, rp, z, ki, nev, j);
    case 12: return fa__exact_substep_slow_5(s, rp, z, ki, nev, j);
    default: return fa__exact_substep_slow_6(s, rp, z, ki, nev, j);
    }
}

/* One period of the exact method on the state in s; returns 1 if every sub-step was one
 * step (no event near). */
FA__HOT int fa__exact_period(fa_sim *s, double i, int n)
{
    enum { NZ = FA_SIM_NX + 1 };
    int nx = 2 + 2 * n, nev = 0, one = 1;
    double ki = s->arm.motor.K * i, z[NZ];
    z[0] = s->theta_m;
    z[1] = s->omega_m;
    FA__UNROLL
    for (int k = 0; k < n; k++) { z[2 + k] = s->theta[k]; z[2 + n + k] = s->dtheta[k]; }
    int r = fa__regime(s, z, ki, nx);
    if (r == FA__STUCK) {
        /* inside the window with the drive within the level: stuck, ω = 0.  That removes
         * the viscous part of the drive, which may then leave the band at once: the stuck
         * regime's event at t = 0 */
        z[1] = 0.0;
        r = fa__window_regime(s, fa__dot(s->drive_row, z, nx) + ki);
    }
    z[nx] = fa__input(s, r, ki);
    /* from 3 masses on (a constant here): lighter arms rarely need 3 sub-steps, and their
     * periods then keep the test out of their path */
    if (!(n >= 3 && s->per_n && fa__quick_period(s, r, z, ki, nx)))
        for (int j = 0; j < s->n_sub; j++) one &= fa__exact_substep(s, &r, z, ki, nx, &nev, j);
    s->theta_m = z[0];
    s->omega_m = z[1];
    FA__UNROLL
    for (int k = 0; k < n; k++) { s->theta[k] = z[2 + k]; s->dtheta[k] = z[2 + n + k]; }
    if (nev) s->event_periods++;
    return one;
}

/* One period for n = N masses (a constant here, so the small loops unroll); RK4 out of
 * line, so the exact method's function stays small. */
#define FA__PERIOD_N(N) \
    static FA__COLD void fa__rk4_period_##N(fa_sim *s, double i) \
    { \
        double x[FA_SIM_NX]; \
        x[0] = s->theta_m; \
        x[1] = s->omega_m; \
        for (int k = 0; k < N; k++) { x[2 + k] = s->theta[k]; x[2 + N + k] = s->dtheta[k]; } \
        fa__period(s, x, i, s->T / s->substeps, N); \
        s->theta_m = x[0]; \
        s->omega_m = x[1]; \
        for (int k = 0; k < N; k++) { s->theta[k] = x[2 + k]; s->dtheta[k] = x[2 + N + k]; } \
    } \
    static void fa__period_##N(fa_sim *s, double i) \
    { \
        if (s->method == FA_SIM_RK4) fa__rk4_period_##N(s, i); \
        else if (fa__exact_period(s, i, N)) s->fast_substeps++; \
        else s->slow_substeps++; \
    }
FA__PERIOD_N(1)
FA__PERIOD_N(2)
FA__PERIOD_N(3)
FA__PERIOD_N(4)
FA__PERIOD_N(5)
FA__PERIOD_N(6)
typedef char fa__period_covers_all[FA_MAX_MASSES == 6 ? 1 : -1];

/* fa_sim_step's and fa_sim_measure's bodies, forced inline into the plant interface's read and
 * command (fa_sim_plant_io) as well: a run calls them through it every period, and the extra
 * call layer was a share of the period. */
#if defined(__GNUC__)
#define FA__SIM_INLINE static inline __attribute__((always_inline))
#else
#define FA__SIM_INLINE static inline
#endif

FA__SIM_INLINE void fa__sim_step(fa_sim *s, double i_cmd)
{
    double i = s->delay ? s->i_pending : i_cmd;
    double lim = s->arm.motor.i_max;
    if (!isfinite(i)) i = 0.0;             /* a NaN command is never applied */
    if (i > lim) i = lim;
    if (i < -lim) i = -lim;
    s->i_pending = i_cmd;
    s->i_applied = i;
    switch (s->n) {
    case 1: fa__period_1(s, i); break;
    case 2: fa__period_2(s, i); break;
    case 3: fa__period_3(s, i); break;
    case 4: fa__period_4(s, i); break;
    case 5: fa__period_5(s, i); break;
    default: fa__period_6(s, i); break;
    }
    s->stuck = s->omega_m == 0.0;
    s->t += s->T;
    if (s->tip_perturb != 0.0 && !s->tip_perturbed && s->t >= s->tip_perturb_time - 0.5 * s->T) {
        fa_sim_perturb(s, s->n - 1, s->tip_perturb);
        s->tip_perturbed = 1;
    }
}

void fa_sim_step(fa_sim *s, double i_cmd)
{
    fa__sim_step(s, i_cmd);
}

void fa_sim_perturb(fa_sim *s, int mass, double dtheta)
{
    if (mass >= 0 && mass < s->n && !s->clamp_tip) s->theta[mass] += dtheta;
}

FA__SIM_INLINE void fa__sim_measure(fa_sim *s, fa_sample *out)
{
    out->t = s->t;
    if (s->encoder_cpr > 0) {
        double q = 2.0 * M_PI / s->encoder_cpr;
        out->theta_m = q * floor(s->theta_m / q + 0.5);
    } else out->theta_m = s->theta_m;
    for (int k = 0; k < s->n; k++) {
        double noise = s->tip_noise_std > 0 ? gsl_ran_gaussian(s->rng, s->tip_noise_std) : 0.0;
        out->theta[k] = s->theta[k] + noise;
    }
    out->current = s->i_applied;
}

void fa_sim_measure(fa_sim *s, fa_sample *out)
{
    fa__sim_measure(s, out);
}

double fa_sim_beam_energy(const fa_sim *s)
{
    /* E = 1/2 J wm^2 + 1/2 dΘ' M dΘ - 1/2 Θ' A Θ - θm B'Θ + 1/2 h θm^2: the Hamiltonian of
     * the model when A is symmetric and the coupling is the beam's own reaction (H = -B'). */
    int n = s->n;
    double e = 0.5 * s->arm.motor.J * s->omega_m * s->omega_m + 0.5 * s->arm.coupling.h * s->theta_m * s->theta_m;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            e += 0.5 * s->dtheta[i] * s->arm.beam.M[i][j] * s->dtheta[j];
            e -= 0.5 * s->theta[i] * s->arm.beam.A[i][j] * s->theta[j];
        }
        e -= s->theta[i] * s->arm.beam.B[i] * s->theta_m;
    }
    return e;
}

static int fa__sim_read(void *ctx, fa_sample *out)
{
    fa__sim_measure((fa_sim *)ctx, out);
    return 0;
}

static int fa__sim_command(void *ctx, double current)
{
    fa__sim_step((fa_sim *)ctx, current);
    return 0;
}

fa_plant_io fa_sim_plant_io(fa_sim *s)
{
    fa_plant_io io;
    io.ctx = s;
    io.n_masses = s->n;
    io.read = fa__sim_read;
    io.command = fa__sim_command;
    return io;
}

/* SPDX-License-Identifier: MIT */
/* flexarm/qparabola.h - quasi-parabolic trajectory (paper Fig. 25, §5.2.2, §6.2.1.1), analytic.
 *
 * The parabola's bang-bang acceleration (+A, then -A) with its three corners rounded
 * so that the acceleration's second derivative (the snap, 4th derivative of position)
 * is bounded by S: every corner is a bang-bang snap transition, so the jerk is
 * continuous and piecewise linear, the acceleration C^1 and piecewise quadratic.
 * First half of the move (d = |p1 - p0|, times from the start):
 *   [0, t1)              snap +S      acceleration 0 -> A/2      t1 = sqrt(A/S)
 *   [t1, 2 t1)           snap -S      acceleration A/2 -> A
 *   [2 t1, 2 t1 + tc)    snap 0       acceleration A (plateau)
 *   [2 t1 + tc, T/2)     snap -S      acceleration A -> 0        t2 = sqrt(2A/S)
 * and the second half is the point reflection: pos(T - t) = p0 + p1 - pos(t) (so the
 * middle corner A -> -A takes 2 t2 with snap -S then +S).  T = 2 (2 t1 + tc + t2), with
 * the plateau tc >= 0 fixed by the distance (a quadratic, solved in closed form).  A
 * move too short for a plateau keeps tc = 0 and lowers the peak acceleration to
 * A' = A sqrt(d / (2 X0)), X0 the half-distance of the tc = 0 profile at A (distance
 * scales as A'^2/S).  Bounds: |acc| <= A, |jerk| <= sqrt(2 A S), |snap| <= S.
 * This is the shortest profile that respects both bounds; for the paper's two-mass move
 * (200 mrad, A = 7.875 rad/s^2, S = 8648.646 rad/s^4) T = 0.3800 s, and the position is
 * within 0.06 mrad of the target at 0.36 s (the paper reads "reached in 0.36 s").
 * Units: rad, s (any consistent unit works).
 */
#ifndef FLEXARM_QPARABOLA_H
#define FLEXARM_QPARABOLA_H

#include "trajectory.h"
#include "types.h"

typedef struct {
    fa_real t0;          /* start time [s] */
    fa_real p0, p1;      /* start and end positions */
    fa_real dir;         /* +1 or -1: sign of p1 - p0 (0 for a zero-length move) */
    fa_real dist;        /* |p1 - p0| */
    fa_real acc_peak;    /* plateau acceleration (A, or less for a short move) */
    fa_real snap;        /* S */
    fa_real t_end;       /* duration T */
    /* the four segments of the first half: start time, start state (relative to p0, in
     * the direction of motion) and constant snap */
    fa_real seg_t[4], seg_x[4], seg_v[4], seg_a[4], seg_j[4], seg_s[4];
} fa_qparabola_coeffs;

/* state after u seconds of constant snap s from (x, v, a, j) */
static inline void fa__qp_advance(fa_real u, fa_real s, fa_real *x, fa_real *v, fa_real *a, fa_real *j)
{
    *x += u * (*v + u * (*a / FA_R(2.0) + u * (*j / FA_R(6.0) + u * s / FA_R(24.0))));
    *v += u * (*a + u * (*j / FA_R(2.0) + u * s / FA_R(6.0)));
    *a += u * (*j + u * s / FA_R(2.0));
    *j += u * s;
}

/* first-half segments for peak acceleration a and plateau tc; returns the half-distance */
static inline fa_real fa__qp_build(fa_qparabola_coeffs *c, fa_real a, fa_real tc)
{
    fa_real S = c->snap, t1 = FA__SQRT(a / S), t2 = FA__SQRT(FA_R(2.0) * a / S);
    const fa_real dur[4] = {t1, t1, tc, t2};
    const fa_real sn[4] = {S, -S, FA_R(0.0), -S};
    fa_real x = FA_R(0.0), v = FA_R(0.0), ac = FA_R(0.0), j = FA_R(0.0), t = FA_R(0.0);
    int k;
    for (k = 0; k < 4; k++) {
        c->seg_t[k] = t; c->seg_x[k] = x; c->seg_v[k] = v; c->seg_a[k] = ac; c->seg_j[k] = j;
        c->seg_s[k] = sn[k];
        fa__qp_advance(dur[k], sn[k], &x, &v, &ac, &j);
        t += dur[k];
    }
    c->acc_peak = a;
    c->t_end = FA_R(2.0) * t;
    return x;
}

/* acc > 0: plateau acceleration; acc_dd_max > 0: bound on the acceleration's second
 * derivative.  p0 == p1 gives a zero-length move (holds p0).  FA_EINVAL otherwise. */
static inline int fa_qparabola_init(fa_qparabola_coeffs *c, fa_real t0, fa_real p0, fa_real p1, fa_real acc,
                                    fa_real acc_dd_max)
{
    fa_real half, x0;
    int k;
    if (!fa__is_finite(t0) || !fa__is_finite(p0) || !fa__is_finite(p1) || !fa__is_finite(acc) ||
        !fa__is_finite(acc_dd_max) || !(acc > FA_R(0.0)) || !(acc_dd_max > FA_R(0.0)) ||
        !fa__is_finite(p1 - p0))
        return FA_EINVAL;
    c->t0 = t0; c->p0 = p0; c->p1 = p1;
    c->dir = p1 > p0 ? FA_R(1.0) : (p1 < p0 ? FA_R(-1.0) : FA_R(0.0));
    c->dist = FA__FABS(p1 - p0);
    c->snap = acc_dd_max;
    if (c->dist == FA_R(0.0)) {
        for (k = 0; k < 4; k++) {
            c->seg_t[k] = FA_R(0.0); c->seg_x[k] = FA_R(0.0); c->seg_v[k] = FA_R(0.0);
            c->seg_a[k] = FA_R(0.0); c->seg_j[k] = FA_R(0.0); c->seg_s[k] = FA_R(0.0);
        }
        c->acc_peak = acc; c->t_end = FA_R(0.0);
        return FA_OK;
    }
    half = c->dist / FA_R(2.0);
    x0 = fa__qp_build(c, acc, FA_R(0.0));
    if (x0 >= half) {
        (void)fa__qp_build(c, acc * FA__SQRT(half / x0), FA_R(0.0));
    } else {
        /* half-distance grows with the plateau as x0 + (v_p + A t2) tc + A tc^2 / 2 */
        fa_real vp = c->seg_v[2], t2 = FA__SQRT(FA_R(2.0) * acc / acc_dd_max), B = vp + acc * t2;
        fa_real r = half - x0;
        fa_real tc = FA_R(2.0) * r / (B + FA__SQRT(B * B + FA_R(2.0) * acc * r));
        (void)fa__qp_build(c, acc, tc);
    }
    return FA_OK;
}

static inline fa_real fa_qparabola_duration(const fa_qparabola_coeffs *c) { return c->t_end; }

/* Evaluate at absolute time t (before t0: p0 at rest; from t0 + T on: p1 at rest). */
static inline fa_traj_sample fa_qparabola_eval(const fa_qparabola_coeffs *c, fa_real t)
{
    fa_traj_sample s;
    fa_real tau = t - c->t0, u, x, v, a, j, sn;
    int k = 3, mirror;
    s.vel = FA_R(0.0); s.acc = FA_R(0.0); s.jerk = FA_R(0.0); s.snap = FA_R(0.0);
    if (!(tau > FA_R(0.0))) { s.pos = c->p0; return s; }   /* also a NaN time: hold the start */
    if (tau >= c->t_end) { s.pos = c->p1; return s; }
    mirror = tau > FA_R(0.5) * c->t_end;
    u = mirror ? c->t_end - tau : tau;
    while (k > 0 && u < c->seg_t[k]) k--;
    x = c->seg_x[k]; v = c->seg_v[k]; a = c->seg_a[k]; j = c->seg_j[k]; sn = c->seg_s[k];
    fa__qp_advance(u - c->seg_t[k], sn, &x, &v, &a, &j);
    if (mirror) { x = c->dist - x; a = -a; sn = -sn; }
    s.pos = c->p0 + c->dir * x;
    s.vel = c->dir * v;
    s.acc = c->dir * a;
    s.jerk = c->dir * j;
    s.snap = c->dir * sn;
    return s;
}

/* Breakpoints of the move: the snap (order 4, piecewise constant) jumps by jump[b] at
 * absolute time t[b], in time order; coinciding boundaries (no plateau) are merged and
 * zero jumps left out.  Returns their number (0..FLEXARM_QPARABOLA_MAX_BREAKS). */
#define FLEXARM_QPARABOLA_ORDER 4
#define FLEXARM_QPARABOLA_MAX_BREAKS 9
static inline int fa_qparabola_breaks(const fa_qparabola_coeffs *c, fa_real *t, fa_real *jump)
{
    /* segment boundaries over [0, T] and the snap that starts at each */
    fa_real tb[10], sn[10], prev = FA_R(0.0);
    int k, n = 0, nb = 0;
    if (!(c->t_end > FA_R(0.0))) return 0;
    for (k = 0; k < 4; k++) { tb[n] = c->seg_t[k]; sn[n] = c->dir * c->seg_s[k]; n++; }
    for (k = 3; k >= 0; k--) { tb[n] = c->t_end - (k < 3 ? c->seg_t[k + 1] : FA_R(0.5) * c->t_end); sn[n] = -c->dir * c->seg_s[k]; n++; }
    tb[n] = c->t_end; sn[n] = FA_R(0.0); n++;
    for (k = 0; k < n; k++) {
        /* a zero-length segment: the next boundary at the same time takes over */
        if (k + 1 < n && !(tb[k + 1] > tb[k])) continue;
        if (sn[k] != prev) {
            t[nb] = c->t0 + tb[k];
            jump[nb] = sn[k] - prev;
            nb++;
            prev = sn[k];
        }
    }
    return nb;
}

#endif /* FLEXARM_QPARABOLA_H */

/* SPDX-License-Identifier: MIT */
/* flexarm/feedforward.h - the real-time feedforward ĝ_n(s) (paper eqs. 48, 50), the
 * tip reference filter f̂(s) = g_n(s) ĝ_n(s) (eqs. 45, 49) and the mass references
 * g_i ĝ_n (eq. 61): one block for a rational G(s) applied to a trajectory P_p.
 *
 * Exact at the sampling instants for the trajectories flexarm generates. Their
 * m-th derivative is piecewise constant (m = 0 step, 2 parabola, 4 quasi-parabola) and
 * the lower ones are continuous, so with the Taylor coefficients c_k of G at s = 0
 *
 *   G(s) = c_0 + c_1 s + .. + c_m s^m + s^(m+1) R(s),   R strictly proper, and
 *   y(t) = sum_{k<m} c_k p^(k)(t) + c_m p^(m)(t) + sum_b Δ_b h(t - t_b)
 *
 * where Δ_b are the jumps of p^(m) at the trajectory's breakpoints t_b and h is the
 * impulse response of R (p^(m+1) is a train of impulses). The first sum uses the
 * trajectory's analytic derivatives (continuous, so sampling them is unambiguous); the
 * block tracks p^(m) itself from the jumps; the last sum runs as a balanced state-space
 * realisation of R (x_{k+1} = Φ x_k, r_k = C x_k): at the first sample after each
 * breakpoint the state receives Δ_b T^-1 e^{Aθ}B, θ the time since the breakpoint, which
 * makes it exact for a breakpoint anywhere between two samples, and the balanced
 * coordinates keep float rounding near its least.  The injections depend on the move,
 * so the host computes them (src/design/design.c, fa_feedforward_schedule) once the
 * trajectory is known; this header only runs them.
 * No large gain ever multiplies an approximated input: c_0 = G(0) takes the position,
 * and the only filtered signal is the transient R, driven by exact injections.
 *
 * A block with order = FLEXARM_FF_NPOLY (fa_feedforward_init, an explicit polynomial
 * feedforward) has no remainder: y = sum_k c_k p^(k) on the sampled derivatives.
 *
 * The block counts its steps from reset: step j must be the sample at t = j T of the
 * schedule (the runner resets at t = 0 and steps every outer period from t = 0 on).
 * Non-finite input (any field of the sample): the last good output is returned, the
 * remainder still advances (it does not depend on the sample) and `bad_inputs` counts it.
 */
#ifndef FLEXARM_FEEDFORWARD_H
#define FLEXARM_FEEDFORWARD_H

#include "filter.h"
#include "trajectory.h"
#include "types.h"

#define FLEXARM_FF_NPOLY 5   /* c0..c4: up to the 4th derivative (Lemma 1) */
#ifndef FLEXARM_FF_MAX_EVENTS
#define FLEXARM_FF_MAX_EVENTS 10   /* breakpoints of one move (a quasi-parabola has 9) */
#endif
#ifndef FLEXARM_FF_MAX_STATE
#define FLEXARM_FF_MAX_STATE (2 * FLEXARM_SOS_MAX)   /* order of the remainder R */
#endif

typedef struct {
    fa_real c[FLEXARM_FF_NPOLY];   /* Taylor coefficients on pos, vel, acc, jerk, snap */
    int order;                     /* m: the trajectory's piecewise-constant derivative, 0..4;
                                      FLEXARM_FF_NPOLY = polynomial only, all c on the samples */
    int n_state;                   /* order of R's realisation; 0 = no R */
    fa_real phi[FLEXARM_FF_MAX_STATE][FLEXARM_FF_MAX_STATE];   /* x_{k+1} = Φ x_k */
    fa_real out[FLEXARM_FF_MAX_STATE];                         /* r_k = C x_k */
    int n_events;                  /* breakpoints of the scheduled move */
    long event_k[FLEXARM_FF_MAX_EVENTS];     /* first step at or after the breakpoint */
    fa_real event_jump[FLEXARM_FF_MAX_EVENTS];   /* Δ_b: jump of p^(m) */
    fa_real event_x[FLEXARM_FF_MAX_EVENTS][FLEXARM_FF_MAX_STATE];   /* Δ_b T^-1 e^{Aθ} B */
} fa_feedforward_coeffs;

typedef struct {
    fa_real x[FLEXARM_FF_MAX_STATE];
    long k;                        /* steps since reset */
    unsigned next;                 /* first breakpoint not yet entered (they are in time order) */
    fa_real top;                   /* p^(m), tracked from the jumps */
    fa_real y_last;
    unsigned long bad_inputs;
} fa_feedforward_state;

/* A polynomial feedforward: y = sum_k poly[k] p^(k) (n_poly 0..5 coefficients, the rest 0),
 * no remainder, no schedule. */
static inline int fa_feedforward_init(fa_feedforward_coeffs *c, const fa_real *poly, int n_poly)
{
    int k;
    if (n_poly < 0 || n_poly > FLEXARM_FF_NPOLY || (n_poly > 0 && !poly)) return FA_EINVAL;
    for (k = 0; k < FLEXARM_FF_NPOLY; k++) {
        c->c[k] = k < n_poly ? poly[k] : FA_R(0.0);
        if (!fa__is_finite(c->c[k])) return FA_EINVAL;
    }
    c->order = FLEXARM_FF_NPOLY;
    c->n_state = 0;
    c->n_events = 0;
    return FA_OK;
}

static inline fa_real fa__traj_deriv(const fa_traj_sample *p, int k)
{
    switch (k) {
    case 1: return p->vel;
    case 2: return p->acc;
    case 3: return p->jerk;
    case 4: return p->snap;
    default: return p->pos;
    }
}

static inline int fa__traj_sample_finite(const fa_traj_sample *p)
{
    return fa__is_finite(p->pos) && fa__is_finite(p->vel) && fa__is_finite(p->acc) &&
           fa__is_finite(p->jerk) && fa__is_finite(p->snap);
}

/* The same test with a fast path, exact: an inf or NaN among the terms makes the sum inf or
 * NaN, so a finite sum means every derivative is finite; only a non-finite sum (a bad sample,
 * or finite terms whose sum overflows) takes the per-component test.  Fewer instructions where
 * the five derivatives come from memory (the outer loop's, outer.h), more where the compiler
 * sees some of them zero (an inlined parabola's jerk and snap): fa_feedforward_step keeps the
 * per-component test. */
static inline int fa__traj_sample_finite_fast(const fa_traj_sample *p)
{
    return fa__is_finite(p->pos + p->vel + p->acc + p->jerk + p->snap) || fa__traj_sample_finite(p);
}

/* the sample's derivatives as an array (pos, vel, acc, jerk, snap) */
static inline void fa__traj_derivs(const fa_traj_sample *p, fa_real d[FLEXARM_FF_NPOLY])
{
    d[0] = p->pos; d[1] = p->vel; d[2] = p->acc; d[3] = p->jerk; d[4] = p->snap;
}

/* sum_{k < order} c_k p^(k) + c_order top (the Taylor coefficients above the order are 0) */
static inline fa_real fa__ff_poly(const fa_feedforward_coeffs *c, const fa_real d[FLEXARM_FF_NPOLY], fa_real top)
{
    fa_real e[FLEXARM_FF_NPOLY];
    e[0] = d[0]; e[1] = d[1]; e[2] = d[2]; e[3] = d[3]; e[4] = d[4];
    if (c->order < FLEXARM_FF_NPOLY) e[c->order] = top;
    return c->c[0] * e[0] + c->c[1] * e[1] + c->c[2] * e[2] + c->c[3] * e[3] + c->c[4] * e[4];
}

/* Seed the state for the trajectory sample p0 held at rest, at step 0 of the schedule. */
static inline void fa_feedforward_reset(const fa_feedforward_coeffs *c, fa_feedforward_state *s,
                                        const fa_traj_sample *p0)
{
    fa_real d[FLEXARM_FF_NPOLY];
    int i;
    for (i = 0; i < FLEXARM_FF_MAX_STATE; i++) s->x[i] = FA_R(0.0);
    s->k = 0;
    s->next = 0u;
    s->top = FA_R(0.0);
    fa__traj_derivs(p0, d);
    s->y_last = fa__traj_sample_finite(p0) ? fa__ff_poly(c, d, s->top) : FA_R(0.0);
    s->bad_inputs = 0;
}

/* One step of the remainder: enter this step's breakpoints, read r = C x, advance x. */
static inline fa_real fa__ff_remainder(const fa_feedforward_coeffs *c, fa_feedforward_state *s)
{
    fa_real r = FA_R(0.0), xn[FLEXARM_FF_MAX_STATE];
    int i, j, n = c->n_state;
    while (s->next < (unsigned)c->n_events && s->next < FLEXARM_FF_MAX_EVENTS && c->event_k[s->next] <= s->k) {
        const fa_real *w = c->event_x[s->next];
        s->top += c->event_jump[s->next];
        for (i = 0; i < n; i++) s->x[i] += w[i];
        s->next++;
    }
    for (i = 0; i < n; i++) {
        fa_real acc = FA_R(0.0);
        r += c->out[i] * s->x[i];
        for (j = 0; j < n; j++) acc += c->phi[i][j] * s->x[j];
        xn[i] = acc;
    }
    for (i = 0; i < n; i++) s->x[i] = xn[i];
    s->k++;
    return r;
}

/* One step from the sample's derivatives d, which the caller has checked finite
 * (fa_outer_step checks a sample once for all its blocks). */
static inline fa_real fa_feedforward_step_derivs(const fa_feedforward_coeffs *c, fa_feedforward_state *s,
                                                 const fa_real d[FLEXARM_FF_NPOLY])
{
    fa_real r = fa__ff_remainder(c, s);
    s->y_last = fa__ff_poly(c, d, s->top) + r;
    return s->y_last;
}

static inline fa_real fa_feedforward_step(const fa_feedforward_coeffs *c, fa_feedforward_state *s,
                                          const fa_traj_sample *p)
{
    fa_real d[FLEXARM_FF_NPOLY];
    if (!fa__traj_sample_finite(p)) {   /* keep time: the remainder does not depend on the sample */
        (void)fa__ff_remainder(c, s);
        s->bad_inputs++;
        return s->y_last;
    }
    fa__traj_derivs(p, d);
    return fa_feedforward_step_derivs(c, s, d);
}

/* The tip reference filter θnr = f̂(s) P_p (eq. 45) is the same block with f̂'s
 * coefficients; the names keep the two roles apart at the call site. */
typedef fa_feedforward_coeffs fa_tip_reference_coeffs;
typedef fa_feedforward_state fa_tip_reference_state;

static inline int fa_tip_reference_init(fa_tip_reference_coeffs *c, const fa_real *poly, int n_poly)
{
    return fa_feedforward_init(c, poly, n_poly);
}

static inline void fa_tip_reference_reset(const fa_tip_reference_coeffs *c, fa_tip_reference_state *s,
                                          const fa_traj_sample *p0)
{
    fa_feedforward_reset(c, s, p0);
}

static inline fa_real fa_tip_reference_step(const fa_tip_reference_coeffs *c, fa_tip_reference_state *s,
                                            const fa_traj_sample *p)
{
    return fa_feedforward_step(c, s, p);
}

#endif /* FLEXARM_FEEDFORWARD_H */

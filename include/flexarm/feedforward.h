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
 * block tracks p^(m) itself from the jumps; the last sum runs as an all-pole cascade
 * 1/D(z^-1) (the poles of R mapped exactly, z = e^{pT}) fed, from the sample after each
 * breakpoint on, by n taps that are the numerator of the modified z-transform of
 * Δ_b h(t - t_b): exact for a breakpoint anywhere between two samples.  The taps
 * depend on the move, so the host computes them (src/design/design.c,
 * fa_feedforward_schedule) once the trajectory is known; this header only runs them.
 * No large gain ever multiplies an approximated input: c_0 = G(0) takes the position,
 * and the only filtered signal is the transient R, driven by exact taps.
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
#define FLEXARM_FF_MAX_TAPS (2 * FLEXARM_SOS_MAX)   /* order of the remainder R */

typedef struct {
    fa_real c[FLEXARM_FF_NPOLY];   /* Taylor coefficients on pos, vel, acc, jerk, snap */
    int order;                     /* m: the trajectory's piecewise-constant derivative, 0..4;
                                      FLEXARM_FF_NPOLY = polynomial only, all c on the samples */
    fa_sos_coeffs poles;           /* 1/D(z^-1), all-pole sections of R; 0 sections = no R */
    int n_taps;                    /* deg D: taps per breakpoint */
    int n_events;                  /* breakpoints of the scheduled move */
    long event_k[FLEXARM_FF_MAX_EVENTS];     /* first step at or after the breakpoint */
    fa_real event_jump[FLEXARM_FF_MAX_EVENTS];   /* Δ_b: jump of p^(m) */
    fa_real event_taps[FLEXARM_FF_MAX_EVENTS][FLEXARM_FF_MAX_TAPS];   /* Δ_b times the taps */
} fa_feedforward_coeffs;

typedef struct {
    fa_sos_state poles;
    long k;                        /* steps since reset */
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
    (void)fa_sos_init(&c->poles, FA_R(0.0));
    c->n_taps = 0;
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

/* sum_{k < order} c_k p^(k) + c_order top */
static inline fa_real fa__ff_poly(const fa_feedforward_coeffs *c, const fa_traj_sample *p, fa_real top)
{
    fa_real y = FA_R(0.0);
    int k, m = c->order < FLEXARM_FF_NPOLY ? c->order : FLEXARM_FF_NPOLY;
    for (k = m - 1; k >= 0; k--) y += c->c[k] * fa__traj_deriv(p, k);
    if (m < FLEXARM_FF_NPOLY) y += c->c[m] * top;
    return y;
}

/* Seed the state for the trajectory sample p0 held at rest, at step 0 of the schedule. */
static inline void fa_feedforward_reset(const fa_feedforward_coeffs *c, fa_feedforward_state *s,
                                        const fa_traj_sample *p0)
{
    fa_sos_reset(&c->poles, &s->poles, FA_R(0.0));
    s->k = 0;
    s->top = FA_R(0.0);
    s->y_last = fa__traj_sample_finite(p0) ? fa__ff_poly(c, p0, s->top) : FA_R(0.0);
    s->bad_inputs = 0;
}

static inline fa_real fa_feedforward_step(const fa_feedforward_coeffs *c, fa_feedforward_state *s,
                                          const fa_traj_sample *p)
{
    fa_real u = FA_R(0.0), r = FA_R(0.0);
    int b;
    for (b = 0; b < c->n_events; b++) {
        long j = s->k - c->event_k[b];
        if (j == 0) s->top += c->event_jump[b];
        if (j >= 0 && j < c->n_taps) u += c->event_taps[b][j];
    }
    if (c->n_taps > 0) r = fa_sos_step(&c->poles, &s->poles, u);
    s->k++;
    if (!fa__traj_sample_finite(p)) { s->bad_inputs++; return s->y_last; }
    s->y_last = fa__ff_poly(c, p, s->top) + r;
    return s->y_last;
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

/* SPDX-License-Identifier: MIT */
/* flexarm/feedforward.h - the real-time feedforward ĝ_n(s) (paper eqs. 48, 50) and the
 * tip reference filter f̂(s) = g_n(s) ĝ_n(s) (eqs. 45, 49).
 *
 * Both are rational functions of s whose numerator may exceed the denominator in
 * degree by up to 4 (Lemma 1), so both are realised as one block:
 *
 *   y = c0 p + c1 p' + c2 p'' + c3 p''' + c4 p''''  +  P(z) p^(m)      (eq. 50)
 *
 * the polynomial part applied to the trajectory's analytic derivatives
 * (fa_traj_sample: pos, vel, acc, jerk, snap) and a strictly proper part, realised as a
 * cascade of second-order sections driven by the m-th derivative (`proper_input`).
 * The design (src/design/design.c) uses m = 1: g = sum c_k s^k + s R(s), c0 = g(0) exactly, so
 * the position (large) never passes through a filter whose output cancels against
 * c0 p (in float that cancellation cost three digits), and R(s) is discretised with the
 * triangle hold, exact when the velocity is piecewise linear - which a parabola's is.
 * The design computes the coefficients; this header only runs them.
 *
 * A minimum-phase single-mode arm gives ĝ_1 = 1 + (c/p) s + (m/p) s^2: the same block
 * with c0..c2 and an empty proper part.  A minimum-phase arm has f̂ = 1: c0 = 1.
 *
 * Non-finite input (any field of the sample): the last good output is returned, the
 * state is left untouched and `bad_inputs` counts the sample.
 */
#ifndef FLEXARM_FEEDFORWARD_H
#define FLEXARM_FEEDFORWARD_H

#include "filter.h"
#include "trajectory.h"
#include "types.h"

#define FLEXARM_FF_NPOLY 5   /* c0..c4: up to the 4th derivative (Lemma 1) */

typedef struct {
    fa_real c[FLEXARM_FF_NPOLY];   /* polynomial part, on pos, vel, acc, jerk, snap */
    fa_sos_coeffs proper;          /* strictly proper part; 0 sections, gain 0 = none */
    int proper_input;              /* derivative driving it: 0 pos, 1 vel, .. 4 snap */
} fa_feedforward_coeffs;

typedef struct {
    fa_sos_state proper;
    fa_real y_last;
    unsigned long bad_inputs;
} fa_feedforward_state;

/* poly: n_poly (0..5) coefficients c0.. (the rest are 0); proper: NULL for none, driven
 * by derivative proper_input (0..4) of the trajectory. */
static inline int fa_feedforward_init_ex(fa_feedforward_coeffs *c, const fa_real *poly, int n_poly,
                                         const fa_sos_coeffs *proper, int proper_input)
{
    int k;
    if (n_poly < 0 || n_poly > FLEXARM_FF_NPOLY || (n_poly > 0 && !poly)) return FA_EINVAL;
    if (proper_input < 0 || proper_input >= FLEXARM_FF_NPOLY) return FA_EINVAL;
    c->proper_input = proper_input;
    for (k = 0; k < FLEXARM_FF_NPOLY; k++) {
        c->c[k] = k < n_poly ? poly[k] : FA_R(0.0);
        if (!fa__is_finite(c->c[k])) return FA_EINVAL;
    }
    if (proper) {
        if (proper->n_sections < 0 || proper->n_sections > FLEXARM_SOS_MAX) return FA_EORDER;
        if (!fa__is_finite(proper->gain)) return FA_EINVAL;
        c->proper = *proper;
    } else {
        (void)fa_sos_init(&c->proper, FA_R(0.0));
    }
    return FA_OK;
}

/* The same with the proper part (if any) driven by the position. */
static inline int fa_feedforward_init(fa_feedforward_coeffs *c, const fa_real *poly, int n_poly,
                                      const fa_sos_coeffs *proper)
{
    return fa_feedforward_init_ex(c, poly, n_poly, proper, 0);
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

static inline fa_real fa__ff_poly(const fa_feedforward_coeffs *c, const fa_traj_sample *p)
{
    return c->c[0] * p->pos + c->c[1] * p->vel + c->c[2] * p->acc + c->c[3] * p->jerk +
           c->c[4] * p->snap;
}

/* Seed the state for the trajectory sample p0 held (normally at rest). */
static inline void fa_feedforward_reset(const fa_feedforward_coeffs *c, fa_feedforward_state *s,
                                        const fa_traj_sample *p0)
{
    fa_real x = fa__traj_deriv(p0, c->proper_input);
    if (!fa__is_finite(x)) x = FA_R(0.0);
    fa_sos_reset(&c->proper, &s->proper, x);
    s->y_last = fa__traj_sample_finite(p0) ? fa__ff_poly(c, p0) + s->proper.y_last : FA_R(0.0);
    s->bad_inputs = 0;
}

static inline fa_real fa_feedforward_step(const fa_feedforward_coeffs *c, fa_feedforward_state *s,
                                          const fa_traj_sample *p)
{
    if (!fa__traj_sample_finite(p)) { s->bad_inputs++; return s->y_last; }
    s->y_last = fa__ff_poly(c, p) + fa_sos_step(&c->proper, &s->proper, fa__traj_deriv(p, c->proper_input));
    return s->y_last;
}

/* The tip reference filter θnr = f̂(s) P_p (eq. 45) is the same block with f̂'s
 * coefficients; the names keep the two roles apart at the call site. */
typedef fa_feedforward_coeffs fa_tip_reference_coeffs;
typedef fa_feedforward_state fa_tip_reference_state;

static inline int fa_tip_reference_init(fa_tip_reference_coeffs *c, const fa_real *poly, int n_poly,
                                        const fa_sos_coeffs *proper)
{
    return fa_feedforward_init(c, poly, n_poly, proper);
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

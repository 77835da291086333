/* SPDX-License-Identifier: MIT */
/* flexarm/scheme2.h - outer-loop scheme 2: positive unity tip feedback that removes the
 * first vibration mode, a compensator C(s) that cancels the remaining poles and the
 * minimum-phase zeros, and a PD R2 on the reduced plant g''(s) (paper §5.3.2, §6.1.4,
 * §6.2.3, Figs. 27, 34, 43):
 *
 *   θmr = θn + C (v),   v = ĝ''(s) P_p + R2 (θnr - θn)
 *
 * Because g(0) = 1 the positive feedback always puts a double pole at s = 0 (the first
 * mode is gone); C cancels the rest, leaving g'' = N_nmp(s)/s^2 (1/(s^2 + 0.06 s) for the
 * single mass after its 1/ω1² premultiplier).
 *
 * Realisation.  C is improper for arms with more than one mode (§6.2.3), so C and R2
 * are not run separately: the design hands over
 *   loop(z)     = C R2 discretised (Tustin of C(s) R2(s), whose R2 carries the filter
 *                 that makes the product proper; or C R2(z) when C is a gain), as SOS;
 *   feedforward = C ĝ'' P_p, computed by the feedforward block (feedforward.h).
 * With ĝ'' = f̂/g'' the designed C ĝ'' equals ĝ_n - f̂ (g' = C^-1 g'' = g/(1 - g)), so the
 * scheme-1 feedforward and tip filter blocks give it without another realisation.
 * Non-finite input: the last output is held and bad_inputs counts the sample.
 */
#ifndef FLEXARM_SCHEME2_H
#define FLEXARM_SCHEME2_H

#include "filter.h"
#include "types.h"

typedef struct {
    fa_sos_coeffs loop;     /* C(z) R2(z) on the tip error θnr - θn [rad/rad] */
} fa_scheme2_coeffs;

typedef struct {
    fa_sos_state loop;
    fa_real feedback;       /* last C R2 (θnr - θn) [rad] */
    fa_real theta_mr;       /* last output */
    unsigned long bad_inputs;
} fa_scheme2_state;

static inline int fa_scheme2_init(fa_scheme2_coeffs *c, const fa_sos_coeffs *loop)
{
    int k;
    if (!loop || loop->n_sections < 0 || loop->n_sections > FLEXARM_SOS_MAX) return FA_EINVAL;
    if (!fa__is_finite(loop->gain)) return FA_EINVAL;
    for (k = 0; k < loop->n_sections; k++) {
        const fa_biquad_coeffs *q = &loop->sec[k];
        if (!fa__is_finite(q->b0) || !fa__is_finite(q->b1) || !fa__is_finite(q->b2) || !fa__is_finite(q->a1) ||
            !fa__is_finite(q->a2))
            return FA_EINVAL;
    }
    c->loop = *loop;
    return FA_OK;
}

/* Seed for a zero tip error; theta_n0 is the tip at rest (the first output). */
static inline void fa_scheme2_reset(const fa_scheme2_coeffs *c, fa_scheme2_state *s, fa_real theta_n0)
{
    fa_sos_reset(&c->loop, &s->loop, FA_R(0.0));
    s->feedback = FA_R(0.0);
    s->theta_mr = theta_n0;
    s->bad_inputs = 0;
}

/* One outer period: feedforward = C ĝ'' P_p [rad]; returns θmr [rad]. */
static inline fa_real fa_scheme2_step(const fa_scheme2_coeffs *c, fa_scheme2_state *s, fa_real feedforward,
                                      fa_real theta_nr, fa_real theta_n)
{
    fa_real e = theta_nr - theta_n;
    if (!fa__is_finite(e) || !fa__is_finite(feedforward)) { s->bad_inputs++; return s->theta_mr; }
    s->feedback = fa_sos_step(&c->loop, &s->loop, e);
    s->theta_mr = theta_n + feedforward + s->feedback;   /* positive unity tip feedback */
    return s->theta_mr;
}

#endif /* FLEXARM_SCHEME2_H */

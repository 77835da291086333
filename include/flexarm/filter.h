/* SPDX-License-Identifier: MIT */
/* flexarm/filter.h - discrete transfer-function blocks: biquads and cascades of
 * second-order sections (SOS), in transposed direct form II.
 *
 * Why SOS: at T = 3 ms the arm's poles sit at z ~ 1; a high-order polynomial in
 * direct form loses its roots in float.  Every filter of order > 2 is therefore a
 * cascade of sections, each with its own poles (CMSIS-DSP arm_biquad_cascade_df2T).
 *
 * One section:  H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)
 * (a first-order section has b2 = a2 = 0).  The cascade output is
 * gain * H_1(z) * ... * H_n(z).
 *
 * Sign convention: a1, a2 are the MATLAB/SciPy denominator coefficients, so a section computes
 * y[n] = b0 x[n] + b1 x[n-1] + b2 x[n-2] - a1 y[n-1] - a2 y[n-2] (SciPy's sos row is
 * [b0 b1 b2 1 a1 a2]).  CMSIS-DSP's arm_biquad_cascade_df2T_f32 instead ADDS +a1 y[n-1] + a2
 * y[n-2] and takes {b0, b1, b2, a1, a2} per stage with no cascade gain: its coefficients are
 * {g b0, g b1, g b2, -a1, -a2} for the first stage (g = gain) and {b0, b1, b2, -a1, -a2} for
 * the others.  `flexarm-run design CONFIG --emit-header FILE --cmsis` writes the run's
 * cascades (inner a(z), b(z), scheme 1 R(z), scheme 2 C(z)R2(z)) that way too (flexarm_cmsis_* arrays, FLEXARM_CMSIS_*_STAGES), checked against a
 * reference of the CMSIS loop in tests/test_cmsis.c.
 *
 * Non-finite input: the step returns the last good output and leaves the state
 * untouched, so one NaN from a sensor cannot poison the filter; `bad_inputs`
 * counts such samples for the caller's fault handling.
 */
#ifndef FLEXARM_FILTER_H
#define FLEXARM_FILTER_H

#include "types.h"

#ifndef FLEXARM_SOS_MAX
#define FLEXARM_SOS_MAX 8
#endif

typedef struct {
    fa_real b0, b1, b2, a1, a2;
} fa_biquad_coeffs;

typedef struct {
    int n_sections;                              /* 0..FLEXARM_SOS_MAX; 0 = pure gain */
    fa_real gain;
    fa_biquad_coeffs sec[FLEXARM_SOS_MAX];
} fa_sos_coeffs;

typedef struct {
    fa_real s1[FLEXARM_SOS_MAX];
    fa_real s2[FLEXARM_SOS_MAX];
    fa_real y_last;
    unsigned long bad_inputs;
} fa_sos_state;

/* Set section k (0-based).  Returns FA_EINVAL for non-finite coefficients or k out of range. */
static inline int fa_sos_set_section(fa_sos_coeffs *c, int k, fa_real b0, fa_real b1, fa_real b2,
                                     fa_real a1, fa_real a2)
{
    if (k < 0 || k >= FLEXARM_SOS_MAX) return FA_EORDER;
    if (!fa__is_finite(b0) || !fa__is_finite(b1) || !fa__is_finite(b2) || !fa__is_finite(a1) ||
        !fa__is_finite(a2))
        return FA_EINVAL;
    c->sec[k].b0 = b0; c->sec[k].b1 = b1; c->sec[k].b2 = b2;
    c->sec[k].a1 = a1; c->sec[k].a2 = a2;
    if (k >= c->n_sections) c->n_sections = k + 1;
    return FA_OK;
}

/* An empty cascade of the given gain (a pure gain until sections are set). */
static inline int fa_sos_init(fa_sos_coeffs *c, fa_real gain)
{
    int k;
    if (!fa__is_finite(gain)) return FA_EINVAL;
    c->n_sections = 0;
    c->gain = gain;
    for (k = 0; k < FLEXARM_SOS_MAX; k++) {
        c->sec[k].b0 = FA_R(1.0); c->sec[k].b1 = FA_R(0.0); c->sec[k].b2 = FA_R(0.0);
        c->sec[k].a1 = FA_R(0.0); c->sec[k].a2 = FA_R(0.0);
    }
    return FA_OK;
}

/* DC gain of one section, (b0+b1+b2)/(1+a1+a2); returns 0 when the section has a pole at z = 1. */
static inline fa_real fa__biquad_dc(const fa_biquad_coeffs *s, int *has_integrator)
{
    fa_real den = FA_R(1.0) + s->a1 + s->a2;
    if (den == FA_R(0.0)) { *has_integrator = 1; return FA_R(0.0); }
    return (s->b0 + s->b1 + s->b2) / den;
}

/* Seed the steady state for a constant input x0 held forever (bumpless start, PX4
 * reset(sample)).  Sections with a pole at z = 1 are seeded with zero integrator
 * state and zero output for that section's steady input. */
static inline void fa_sos_reset(const fa_sos_coeffs *c, fa_sos_state *s, fa_real x0)
{
    int k, integ;
    fa_real u = c->gain * x0;
    for (k = 0; k < FLEXARM_SOS_MAX; k++) { s->s1[k] = FA_R(0.0); s->s2[k] = FA_R(0.0); }
    for (k = 0; k < c->n_sections; k++) {
        const fa_biquad_coeffs *q = &c->sec[k];
        fa_real y;
        integ = 0;
        y = fa__biquad_dc(q, &integ) * u;
        if (integ) { u = FA_R(0.0); continue; }
        /* DF2T steady state: s2 = b2 u - a2 y, s1 = b1 u - a1 y + s2 */
        s->s2[k] = q->b2 * u - q->a2 * y;
        s->s1[k] = q->b1 * u - q->a1 * y + s->s2[k];
        u = y;
    }
    s->y_last = u;
    s->bad_inputs = 0;
}

static inline fa_real fa_sos_step(const fa_sos_coeffs *c, fa_sos_state *s, fa_real x)
{
    int k;
    fa_real u;
    if (!fa__is_finite(x)) { s->bad_inputs++; return s->y_last; }
    u = c->gain * x;
    for (k = 0; k < c->n_sections; k++) {
        const fa_biquad_coeffs *q = &c->sec[k];
        fa_real y = q->b0 * u + s->s1[k];
        s->s1[k] = q->b1 * u - q->a1 * y + s->s2[k];
        s->s2[k] = q->b2 * u - q->a2 * y;
        u = y;
    }
    s->y_last = u;
    return u;
}

/* DC gain of the whole cascade (0 if any section integrates: caller checks). */
static inline fa_real fa_sos_dc_gain(const fa_sos_coeffs *c)
{
    int k, integ = 0;
    fa_real g = c->gain;
    for (k = 0; k < c->n_sections; k++) g *= fa__biquad_dc(&c->sec[k], &integ);
    return integ ? FA_R(0.0) : g;
}

#endif /* FLEXARM_FILTER_H */

/* SPDX-License-Identifier: MIT */
/* flexarm/outer.h - the outer (tip) loop of any of the three schemes, as one block:
 * trajectory sample -> feedforward, achievable tip reference, feedback -> θmr.
 *
 *   scheme 1 (§5.3.1):  θmr = ĝ_n P_p + R(z) (θnr - θn)
 *   scheme 2 (§5.3.2):  θmr = θn + C ĝ'' P_p + C R2 (θnr - θn)      (scheme2.h)
 *   scheme 3 (§5.3.3):  θmr = ĝ_n P_p + Λ1 (Θr - Θ) + Λ2 Δ(Θr - Θ)/T,  Θr = Υ θnr (eq. 61)
 * with θnr = f̂ P_p (eq. 45) for non-minimum-phase arms, θnr = P_p otherwise.
 *
 * The host runner, the rig session (when the rig closes the inner loop) and firmware all
 * run this one step; the design (host) fills fa_outer_coeffs, or a header emitted by
 * `flexarm-run design --emit-header` provides it as static const data.
 * Non-finite measurements are handled by the blocks (last good output held).
 */
#ifndef FLEXARM_OUTER_H
#define FLEXARM_OUTER_H

#include "feedforward.h"
#include "scheme1.h"
#include "scheme2.h"
#include "state_feedback.h"
#include "trajectory.h"
#include "types.h"

typedef struct {
    int scheme;                    /* 1, 2 or 3 */
    int n_masses;                  /* 1..FLEXARM_MAX_MASSES; theta[n_masses - 1] is the tip */
    int use_feedforward;           /* 0: no feedforward term */
    int use_tip_filter;            /* 1: θnr = f̂ P_p (non-minimum-phase arms) */
    int scheme2_ff_minus_ref;      /* scheme 2 with the designed ĝ_n: C ĝ'' P_p = ĝ_n P_p - θnr */
    fa_feedforward_coeffs ff;
    fa_tip_reference_coeffs tip_filter;
    fa_scheme1_coeffs scheme1;
    fa_scheme2_coeffs scheme2;
    fa_state_feedback_coeffs state_fb;
    fa_feedforward_coeffs mass_ref[FLEXARM_MAX_MASSES];   /* scheme 3: Θr_i from P_p */
} fa_outer_coeffs;

typedef struct {
    fa_feedforward_state ffs;
    fa_tip_reference_state tfs;
    fa_scheme1_state s1;
    fa_scheme2_state s2;
    fa_state_feedback_state sfs;
    fa_feedforward_state mrs[FLEXARM_MAX_MASSES];
    fa_real theta_nr, ff, fb, theta_mr;   /* the last step's parts [rad] */
} fa_outer_state;

/* Seed the loop at rest: p0 is the trajectory at the start, theta0 the measured mass angles. */
static inline void fa_outer_reset(const fa_outer_coeffs *c, fa_outer_state *s, const fa_traj_sample *p0,
                                  const fa_real *theta0)
{
    int i, n = c->n_masses;
    fa_scheme1_reset(&c->scheme1, &s->s1);
    if (c->use_feedforward) fa_feedforward_reset(&c->ff, &s->ffs, p0);
    if (c->use_tip_filter) fa_tip_reference_reset(&c->tip_filter, &s->tfs, p0);
    if (c->scheme == 2) fa_scheme2_reset(&c->scheme2, &s->s2, theta0[n - 1]);
    if (c->scheme == 3) {
        fa_real thr[FLEXARM_MAX_MASSES];
        for (i = 0; i < n; i++) {
            fa_feedforward_reset(&c->mass_ref[i], &s->mrs[i], p0);
            thr[i] = s->mrs[i].y_last;
        }
        fa_state_feedback_reset(&c->state_fb, &s->sfs, thr, theta0);
    }
    s->theta_nr = p0->pos;
    s->ff = FA_R(0.0);
    s->fb = FA_R(0.0);
    s->theta_mr = theta0[n - 1];
}

/* One outer period: returns θmr [rad] (also in s->theta_mr, with s->theta_nr, ff, fb). */
/* one trajectory-fed block: the sample was checked once (ok) for all of them */
static inline fa_real fa__outer_block(const fa_feedforward_coeffs *c, fa_feedforward_state *s, const fa_traj_sample *p,
                                      const fa_real *d, int ok)
{
    return ok ? fa_feedforward_step_derivs(c, s, d) : fa_feedforward_step(c, s, p);
}

static inline fa_real fa_outer_step(const fa_outer_coeffs *c, fa_outer_state *s, const fa_traj_sample *p,
                                    const fa_real *theta)
{
    int i, n = c->n_masses, ok = fa__traj_sample_finite(p);
    fa_real tip = theta[n - 1], d[FLEXARM_FF_NPOLY];
    fa__traj_derivs(p, d);
    /* scheme 3 takes θnr from its mass references below: no tip filter there */
    if (c->scheme != 3) s->theta_nr = c->use_tip_filter ? fa__outer_block(&c->tip_filter, &s->tfs, p, d, ok) : p->pos;
    s->ff = c->use_feedforward ? fa__outer_block(&c->ff, &s->ffs, p, d, ok) : FA_R(0.0);
    if (c->scheme == 2) {
        if (c->scheme2_ff_minus_ref) s->ff -= s->theta_nr;
        s->theta_mr = fa_scheme2_step(&c->scheme2, &s->s2, s->ff, s->theta_nr, tip);
        s->fb = s->s2.feedback;
    } else if (c->scheme == 3) {
        fa_real thr[FLEXARM_MAX_MASSES];
        for (i = 0; i < n; i++) thr[i] = fa__outer_block(&c->mass_ref[i], &s->mrs[i], p, d, ok);
        s->theta_nr = thr[n - 1];   /* Υ_n = 1: the tip reference is f̂ P_p */
        s->fb = fa_state_feedback_step(&c->state_fb, &s->sfs, thr, theta);
        s->theta_mr = s->ff + s->fb;
    } else {
        s->fb = fa_scheme1_feedback(&c->scheme1, &s->s1, s->theta_nr, tip);
        s->theta_mr = s->ff + s->fb;
    }
    return s->theta_mr;
}

#endif /* FLEXARM_OUTER_H */

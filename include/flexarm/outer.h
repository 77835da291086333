/* SPDX-License-Identifier: MIT */
/* flexarm/outer.h - the outer (tip) loop of any of the three schemes, as one block:
 * trajectory sample -> feedforward, achievable tip reference, feedback -> θmr.
 *
 *   scheme 1 (§5.3.1):  θmr = ĝ_n P_p + R(z) (θnr - θn)
 *   scheme 2 (§5.3.2):  θmr = θn + C ĝ'' P_p + C R2 (θnr - θn)      (scheme2.h)
 *   scheme 3 (§5.3.3):  θmr = ĝ_n P_p + Λ1 (Θr - Θ) + Λ2 Δ(Θr - Θ)/T,  Θr = Υ θnr (eq. 61)
 *   standard (0, §2.2, Fig. 3): i = R̂(z) (θnr - θn), the current command [A] in θmr's place,
 *                      for an inner loop with `direct` set (inner.h): the single-loop baseline
 * with θnr = f̂ P_p (eq. 45) for non-minimum-phase arms, θnr = P_p otherwise.
 *
 * Inner-loop compensation (use_inner_comp, §5.2.3, eq. 53): the feedforward term ĝ_n P_p
 * is replaced by C(z) ĝ_n P_p(t + preview), C = z^D M^-1 Π(1 - ρ z^-1)/(1 - ρ) f(z) a
 * causal cascade, read `preview` = D outer periods ahead on the move.  The caller then
 * evaluates the trajectory twice, at t and at t + preview, and calls fa_outer_step_ahead
 * (fa_outer_step is the same with no preview).  The feedforward block's schedule is
 * shifted by the preview on the host, so it steps in step with the others.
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
    int scheme;                    /* 1, 2 or 3; 0 the standard single loop (scheme1's R gives the current) */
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
    int use_inner_comp;            /* 1: ff = C(z) ĝ_n P_p(t + preview) (§5.2.3) */
    fa_real preview;               /* [s], D outer periods; 0 without use_inner_comp */
    fa_sos_coeffs inner_comp;      /* C(z) */
} fa_outer_coeffs;

typedef struct {
    fa_feedforward_state ffs;
    fa_tip_reference_state tfs;
    fa_scheme1_state s1;
    fa_scheme2_state s2;
    fa_state_feedback_state sfs;
    fa_feedforward_state mrs[FLEXARM_MAX_MASSES];
    fa_sos_state ics;                     /* C(z) of the inner-loop compensation */
    fa_real theta_nr, ff, fb, theta_mr;   /* the last step's parts [rad] */
} fa_outer_state;

/* Seed the loop at rest: p0 is the trajectory at the start, theta0 the measured mass angles. */
static inline void fa_outer_reset(const fa_outer_coeffs *c, fa_outer_state *s, const fa_traj_sample *p0,
                                  const fa_real *theta0)
{
    int i, n = c->n_masses;
    fa_scheme1_reset(&c->scheme1, &s->s1);
    if (c->use_feedforward) fa_feedforward_reset(&c->ff, &s->ffs, p0);
    if (c->use_feedforward && c->use_inner_comp) fa_sos_reset(&c->inner_comp, &s->ics, s->ffs.y_last);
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

/* One outer period with the move read `preview` ahead for the compensated feedforward:
 * p is the trajectory at t, p_ahead at t + c->preview (the same sample when preview = 0). */
static inline fa_real fa_outer_step_ahead(const fa_outer_coeffs *c, fa_outer_state *s, const fa_traj_sample *p,
                                          const fa_traj_sample *p_ahead, const fa_real *theta)
{
    int i, n = c->n_masses, ok = fa__traj_sample_finite_fast(p);
    fa_real tip = theta[n - 1], d[FLEXARM_FF_NPOLY];
    fa__traj_derivs(p, d);
    /* scheme 3 takes θnr from its mass references below: no tip filter there */
    if (c->scheme != 3) s->theta_nr = c->use_tip_filter ? fa__outer_block(&c->tip_filter, &s->tfs, p, d, ok) : p->pos;
    if (!c->use_feedforward) s->ff = FA_R(0.0);
    else {
        /* one call site of the block, so that compilers inline it as before the compensation */
        fa_real da[FLEXARM_FF_NPOLY];
        const fa_traj_sample *pf = p;
        const fa_real *df = d;
        int okf = ok;
        if (c->use_inner_comp) {
            okf = fa__traj_sample_finite_fast(p_ahead);
            fa__traj_derivs(p_ahead, da);
            pf = p_ahead;
            df = da;
        }
        s->ff = fa__outer_block(&c->ff, &s->ffs, pf, df, okf);
        if (c->use_inner_comp) s->ff = fa_sos_step(&c->inner_comp, &s->ics, s->ff);
    }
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

static inline fa_real fa_outer_step(const fa_outer_coeffs *c, fa_outer_state *s, const fa_traj_sample *p,
                                    const fa_real *theta)
{
    return fa_outer_step_ahead(c, s, p, p, theta);
}

#endif /* FLEXARM_OUTER_H */

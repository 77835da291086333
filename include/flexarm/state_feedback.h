/* SPDX-License-Identifier: MIT */
/* flexarm/state_feedback.h - scheme-3 outer-loop feedback on the measured positions of
 * all lumped masses (paper §5.3.3, Fig. 28, eq. 71):
 *
 *   e[k] = Θr[k] - Θ[k]                                  (n position errors)
 *   γ[k] = Λ1 e[k] + Λ2 (e[k] - e[k-1]) / T              (T = outer-loop period)
 *
 * The velocities are the backward difference of the position errors, not of the
 * positions (Fig. 28), so the reference's own velocity enters without a separate
 * signal.  θmr = feedforward + γ is formed by the caller.  Λ = (Λ1, Λ2) is the LQR gain
 * of the state model with the motor angle as input (src/design/lqr.h, fa_scheme3_lqr).
 * Non-finite input (any entry of Θr or Θ): the last output is held, the state is left
 * untouched, and bad_inputs counts the sample.
 */
#ifndef FLEXARM_STATE_FEEDBACK_H
#define FLEXARM_STATE_FEEDBACK_H

#include "types.h"

#ifndef FLEXARM_MAX_MASSES
#define FLEXARM_MAX_MASSES 6
#endif

typedef struct {
    int n;                                /* number of masses, 1..FLEXARM_MAX_MASSES */
    fa_real lambda1[FLEXARM_MAX_MASSES];  /* on the position errors [rad/rad] */
    fa_real lambda2_T[FLEXARM_MAX_MASSES];/* Λ2 / T, on the error differences [rad/rad] */
} fa_state_feedback_coeffs;

typedef struct {
    fa_real e_prev[FLEXARM_MAX_MASSES];
    fa_real u;                            /* last output γ */
    unsigned long bad_inputs;
} fa_state_feedback_state;

/* lambda1, lambda2: n gains each (Λ2 in rad s/rad); T_outer > 0 [s]. */
static inline int fa_state_feedback_init(fa_state_feedback_coeffs *c, int n, const fa_real *lambda1,
                                         const fa_real *lambda2, fa_real T_outer)
{
    int i;
    if (n < 1 || n > FLEXARM_MAX_MASSES) return FA_EORDER;
    if (!lambda1 || !lambda2 || !fa__is_finite(T_outer) || !(T_outer > FA_R(0.0))) return FA_EINVAL;
    for (i = 0; i < n; i++)
        if (!fa__is_finite(lambda1[i]) || !fa__is_finite(lambda2[i])) return FA_EINVAL;
    c->n = n;
    for (i = 0; i < FLEXARM_MAX_MASSES; i++) {
        c->lambda1[i] = i < n ? lambda1[i] : FA_R(0.0);
        c->lambda2_T[i] = i < n ? lambda2[i] / T_outer : FA_R(0.0);
    }
    return FA_OK;
}

/* Seed the previous error with Θr - Θ (NULL pointers read as zeros), so that the next
 * step with the same measurements has no derivative kick; u = Λ1 (Θr - Θ). */
static inline void fa_state_feedback_reset(const fa_state_feedback_coeffs *c, fa_state_feedback_state *s,
                                           const fa_real *theta_r, const fa_real *theta)
{
    int i;
    s->u = FA_R(0.0);
    for (i = 0; i < FLEXARM_MAX_MASSES; i++) {
        fa_real e = FA_R(0.0);
        if (i < c->n) e = (theta_r ? theta_r[i] : FA_R(0.0)) - (theta ? theta[i] : FA_R(0.0));
        s->e_prev[i] = e;
        s->u += c->lambda1[i] * e;
    }
    s->bad_inputs = 0;
}

static inline fa_real fa_state_feedback_step(const fa_state_feedback_coeffs *c, fa_state_feedback_state *s,
                                             const fa_real *theta_r, const fa_real *theta)
{
    fa_real e[FLEXARM_MAX_MASSES], u = FA_R(0.0);
    int i;
    for (i = 0; i < c->n; i++) {
        e[i] = theta_r[i] - theta[i];
        if (!fa__is_finite(e[i])) { s->bad_inputs++; return s->u; }
    }
    for (i = 0; i < c->n; i++) {
        u += c->lambda1[i] * e[i] + c->lambda2_T[i] * (e[i] - s->e_prev[i]);
        s->e_prev[i] = e[i];
    }
    s->u = u;
    return u;
}

#endif /* FLEXARM_STATE_FEEDBACK_H */

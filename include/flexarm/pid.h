/* SPDX-License-Identifier: MIT */
/* flexarm/pid.h - discrete PID/PD with output limits, anti-windup and bumpless reset.
 *
 *   u[k] = kp e[k] + I[k] + D[k]
 *   I[k] = I[k-1] + ki T e[k]                 (backward Euler; ki = 0 gives a PD)
 *   D[k] = a D[k-1] + b (e[k] - e[k-1]),  a = tf/(tf + T), b = kd/(tf + T)
 *          (backward-difference derivative through a first-order filter of time
 *           constant tf; tf = 0 is the pure backward difference kd (e[k]-e[k-1])/T)
 * u is clamped to [u_min, u_max].  Anti-windup while clamped:
 *   FA_AW_CONDITIONAL: the integral is not advanced when that would push u further
 *                      into the limit (conditional integration);
 *   FA_AW_BACK_CALC:   I += kt T (u_sat - u_unsat) (back-calculation, tracking gain kt [1/s]).
 * Non-finite e: the last output is held and the state left untouched.
 */
#ifndef FLEXARM_PID_H
#define FLEXARM_PID_H

#include "types.h"

typedef enum { FA_AW_NONE = 0, FA_AW_CONDITIONAL = 1, FA_AW_BACK_CALC = 2 } fa_antiwindup;

typedef struct {
    fa_real kp, ki_T, d_a, d_b;   /* kp, ki*T, derivative filter pole and gain */
    fa_real u_min, u_max;
    fa_antiwindup aw;
    fa_real kt_T;                 /* back-calculation gain kt*T */
} fa_pid_coeffs;

typedef struct {
    fa_real integ, deriv, e_prev, u;
    unsigned long bad_inputs;
} fa_pid_state;

/* kp [out/in], ki [out/(in s)], kd [out s/in], tf [s] >= 0, T [s] > 0, u_min < u_max,
 * kt [1/s] >= 0 (used by FA_AW_BACK_CALC). */
static inline int fa_pid_init(fa_pid_coeffs *c, fa_real kp, fa_real ki, fa_real kd, fa_real tf, fa_real T,
                              fa_real u_min, fa_real u_max, fa_antiwindup aw, fa_real kt)
{
    if (!fa__is_finite(kp) || !fa__is_finite(ki) || !fa__is_finite(kd) || !fa__is_finite(tf) ||
        !fa__is_finite(T) || !(T > FA_R(0.0)) || tf < FA_R(0.0) || !(u_min < u_max) || kt < FA_R(0.0) ||
        !fa__is_finite(kt))
        return FA_EINVAL;
    c->kp = kp;
    c->ki_T = ki * T;
    c->d_a = tf / (tf + T);
    c->d_b = kd / (tf + T);
    c->u_min = u_min;
    c->u_max = u_max;
    c->aw = aw;
    c->kt_T = kt * T;
    return FA_OK;
}

/* Bumpless reset: the next step with error e0 (and e0 held) outputs u0. */
static inline void fa_pid_reset(const fa_pid_coeffs *c, fa_pid_state *s, fa_real u0, fa_real e0)
{
    s->deriv = FA_R(0.0);
    s->e_prev = e0;
    s->integ = u0 - c->kp * e0 - c->ki_T * e0;   /* the step adds ki*T*e0 before output */
    s->u = u0;
    s->bad_inputs = 0;
}

static inline fa_real fa_pid_step(const fa_pid_coeffs *c, fa_pid_state *s, fa_real e)
{
    fa_real integ, u_unsat, u;
    if (!fa__is_finite(e)) { s->bad_inputs++; return s->u; }
    s->deriv = c->d_a * s->deriv + c->d_b * (e - s->e_prev);
    s->e_prev = e;
    integ = s->integ + c->ki_T * e;
    u_unsat = c->kp * e + integ + s->deriv;
    u = fa__clamp(u_unsat, c->u_min, c->u_max);
    if (c->aw == FA_AW_CONDITIONAL && u != u_unsat && (u_unsat - u) * e > FA_R(0.0))
        integ = s->integ;                       /* hold the integral: it would wind up */
    else if (c->aw == FA_AW_BACK_CALC)
        integ += c->kt_T * (u - u_unsat);
    s->integ = integ;
    s->u = u;
    return u;
}

#endif /* FLEXARM_PID_H */

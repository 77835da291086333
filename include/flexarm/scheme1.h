/* SPDX-License-Identifier: MIT */
/* flexarm/scheme1.h - outer-loop scheme 1: tip-position feedback PD/PID plus feedforward
 * (paper §5.3.1, Fig. 26):
 *
 *   θmr = feedforward + R(z) (θnr - θn)
 *
 * R(z) is either a cascade of sections (R(z) given as z^-1 polynomials and factored at
 * design time, e.g. the PID 100 (1-0.98z^-1)(1-0.99z^-1)/((1-z^-1)(1-0.61z^-1)) of §6.1.3)
 * or a fa_pid (gains, with limits and anti-windup).  The feedforward value comes from
 * the feedforward block (feedforward.h) evaluated on the same trajectory sample.
 */
#ifndef FLEXARM_SCHEME1_H
#define FLEXARM_SCHEME1_H

#include "filter.h"
#include "pid.h"
#include "types.h"

typedef enum { FA_R_SOS = 0, FA_R_PID = 1 } fa_r_kind;

typedef struct {
    fa_r_kind kind;
    fa_sos_coeffs r;     /* when kind == FA_R_SOS */
    fa_pid_coeffs pid;   /* when kind == FA_R_PID */
} fa_scheme1_coeffs;

typedef struct {
    fa_sos_state r;
    fa_pid_state pid;
    fa_real feedback;    /* last R(z) output [rad] */
    unsigned long bad_inputs;
} fa_scheme1_state;

static inline void fa_scheme1_reset(const fa_scheme1_coeffs *c, fa_scheme1_state *s)
{
    fa_sos_reset(&c->r, &s->r, FA_R(0.0));
    if (c->kind == FA_R_PID) fa_pid_reset(&c->pid, &s->pid, FA_R(0.0), FA_R(0.0));
    s->feedback = FA_R(0.0);
    s->bad_inputs = 0;
}

/* Tip feedback R(z)(θnr - θn) [rad] alone. */
static inline fa_real fa_scheme1_feedback(const fa_scheme1_coeffs *c, fa_scheme1_state *s, fa_real theta_nr,
                                          fa_real theta_n)
{
    fa_real e = theta_nr - theta_n;
    if (!fa__is_finite(e)) { s->bad_inputs++; return s->feedback; }
    s->feedback = c->kind == FA_R_PID ? fa_pid_step(&c->pid, &s->pid, e) : fa_sos_step(&c->r, &s->r, e);
    return s->feedback;
}

/* One outer period: returns the motor-angle reference θmr [rad]. */
static inline fa_real fa_scheme1_step(const fa_scheme1_coeffs *c, fa_scheme1_state *s, fa_real feedforward,
                                      fa_real theta_nr, fa_real theta_n)
{
    return feedforward + fa_scheme1_feedback(c, s, theta_nr, theta_n);
}

#endif /* FLEXARM_SCHEME1_H */

/* SPDX-License-Identifier: MIT */
/* flexarm/inner.h - the inner motor-angle loop (paper Fig. 4, eqs. 22, 27-29).
 *
 *   e   = θmr - b(z) θm                      (b(z): phase-lead on the measured angle)
 *   i   = a(z) e + i_c                       (a(z): high-gain phase-lead controller)
 *   i_c = (Ĉ_t + Ĉ_F(sign)) / K              (eq. 22: coupling + Coulomb compensation)
 *
 * Coulomb sign: from the backward difference Δθm = θm[k] - θm[k-1]; when |Δθm| is
 * below `sign_limit` (2 mrad in the paper, §4.1) the sign of the position error
 * θmr - θm is used instead, so the compensation pushes towards the reference while
 * the motor is (nearly) still.  Ĉ_F may be asymmetric (values for + and - sign).
 * Decoupling Ĉ_t: none; constant, C0 (θm - θn) (eqs. 29, 32); or exact ℋΘ + h θm
 * (eqs. 15, 30) from all mass angles.
 *
 * The one-sample computation delay of the paper is the caller's (plant I/O's)
 * business: the current returned here is applied one period later.
 * Non-finite θmr or θm: the last good current is returned and the state is left
 * untouched; `bad_inputs` counts such samples.
 */
#ifndef FLEXARM_INNER_H
#define FLEXARM_INNER_H

#include "filter.h"
#include "types.h"

#ifndef FLEXARM_MAX_MASSES
#define FLEXARM_MAX_MASSES 6
#endif

typedef enum {
    FA_DECOUPLE_NONE = 0,
    FA_DECOUPLE_CONSTANT = 1,   /* Ĉ_t = C0 (θm - θn) */
    FA_DECOUPLE_EXACT = 2       /* Ĉ_t = ℋ Θ + h θm */
} fa_decoupling;

typedef struct {
    fa_sos_coeffs a;            /* a(z) [A/rad] */
    fa_sos_coeffs b;            /* b(z), b(1) = 1 for zero steady-state error */
    fa_real inv_K;              /* 1/K [A/(N m)] */
    fa_real coulomb_pos_A;      /* Ĉ_F/K for positive sign [A] */
    fa_real coulomb_neg_A;      /* Ĉ_F/K magnitude for negative sign [A] */
    fa_real sign_limit;         /* [rad]; 0 = always use the backward difference */
    fa_decoupling decoupling;
    fa_real c0;                 /* [N m/rad] for FA_DECOUPLE_CONSTANT */
    int n_masses;               /* for FA_DECOUPLE_EXACT (θ1..θn); θn is the tip */
    fa_real H[FLEXARM_MAX_MASSES]; /* ℋ [N m/rad] */
    fa_real h;                  /* h_{n+1} [N m/rad] */
    fa_real i_limit;            /* command clamp [A]; 0 = no clamp */
    int direct;                 /* 1: no inner loop: the input is the current command itself [A] (the
                                   standard single loop of §2.2), only clamped; a, b, i_c unused */
} fa_inner_coeffs;

typedef struct {
    fa_sos_state a, b;
    fa_real theta_m_prev;
    fa_real current;            /* last commanded current [A] */
    fa_real i_comp;             /* last compensation current i_c [A] (for traces) */
    fa_real error;              /* last e = θmr - b(z)θm [rad] */
    int have_prev;
    unsigned long bad_inputs;
} fa_inner_state;

/* Basic set-up: a(z), b(z) as z^-1 FIR/IIR of order <= 2 each (a0..a2 / b0..b2 numerators
 * over monic denominators given by ad1, ad2 / bd1, bd2), no compensation.  Larger
 * controllers: fill c->a / c->b with fa_sos_set_section directly. */
static inline int fa_inner_loop_init(fa_inner_coeffs *c, const fa_real a_num[3], const fa_real a_den[2],
                                     const fa_real b_num[3], const fa_real b_den[2], fa_real K)
{
    int k, r;
    if (!(K > FA_R(0.0)) || !fa__is_finite(K)) return FA_EINVAL;
    if ((r = fa_sos_init(&c->a, FA_R(1.0))) != FA_OK) return r;
    if ((r = fa_sos_init(&c->b, FA_R(1.0))) != FA_OK) return r;
    if ((r = fa_sos_set_section(&c->a, 0, a_num[0], a_num[1], a_num[2], a_den[0], a_den[1])) != FA_OK) return r;
    if ((r = fa_sos_set_section(&c->b, 0, b_num[0], b_num[1], b_num[2], b_den[0], b_den[1])) != FA_OK) return r;
    c->inv_K = FA_R(1.0) / K;
    c->coulomb_pos_A = FA_R(0.0);
    c->coulomb_neg_A = FA_R(0.0);
    c->sign_limit = FA_R(0.0);
    c->decoupling = FA_DECOUPLE_NONE;
    c->c0 = FA_R(0.0);
    c->n_masses = 0;
    for (k = 0; k < FLEXARM_MAX_MASSES; k++) c->H[k] = FA_R(0.0);
    c->h = FA_R(0.0);
    c->i_limit = FA_R(0.0);
    c->direct = 0;
    return FA_OK;
}

/* Seed the loop at rest at motor angle theta_m0 with reference theta_m0. */
static inline void fa_inner_loop_reset(const fa_inner_coeffs *c, fa_inner_state *s, fa_real theta_m0)
{
    fa_sos_reset(&c->b, &s->b, theta_m0);
    fa_sos_reset(&c->a, &s->a, FA_R(0.0));
    s->theta_m_prev = theta_m0;
    s->current = FA_R(0.0);
    s->i_comp = FA_R(0.0);
    s->error = FA_R(0.0);
    s->have_prev = 1;
    s->bad_inputs = 0;
}

/* Estimated coupling torque Ĉ_t [N m]. theta_masses may be NULL unless decoupling is exact;
 * for constant decoupling θn is theta_masses[n-1] when given, else 0 (tip clamped). */
static inline fa_real fa_inner_coupling_estimate(const fa_inner_coeffs *c, fa_real theta_m,
                                                 const fa_real *theta_masses)
{
    int k;
    fa_real ct = FA_R(0.0);
    if (c->decoupling == FA_DECOUPLE_CONSTANT) {
        fa_real tip = (theta_masses && c->n_masses > 0) ? theta_masses[c->n_masses - 1] : FA_R(0.0);
        ct = c->c0 * (theta_m - tip);
    } else if (c->decoupling == FA_DECOUPLE_EXACT && theta_masses) {
        ct = c->h * theta_m;
        for (k = 0; k < c->n_masses; k++) ct += c->H[k] * theta_masses[k];
    }
    return ct;
}

/* Sign used for the Coulomb compensation (§4.1 and its 2 mrad rule). */
static inline fa_real fa_inner_coulomb_sign(const fa_inner_coeffs *c, fa_real dtheta_m, fa_real pos_error)
{
    if (FA__FABS(dtheta_m) >= c->sign_limit && dtheta_m != FA_R(0.0)) return fa__sign(dtheta_m);
    return fa__sign(pos_error);
}

/* One inner-loop period: returns the current command [A].  With c->direct, theta_mr is the
 * current command [A] of a single-loop controller, returned clamped. */
static inline fa_real fa_inner_loop_step(const fa_inner_coeffs *c, fa_inner_state *s, fa_real theta_mr,
                                         fa_real theta_m, const fa_real *theta_masses)
{
    fa_real bm, e, i_fb, sgn, i_c, dth;
    int k;
    if (!fa__is_finite(theta_mr) || !fa__is_finite(theta_m)) { s->bad_inputs++; return s->current; }
    if (theta_masses && c->decoupling != FA_DECOUPLE_NONE)
        for (k = 0; k < c->n_masses; k++)
            if (!fa__is_finite(theta_masses[k])) { s->bad_inputs++; return s->current; }
    if (c->direct) {   /* theta_mr carries the current command */
        s->theta_m_prev = theta_m;
        s->error = FA_R(0.0);
        s->i_comp = FA_R(0.0);
        s->current = c->i_limit > FA_R(0.0) ? fa__clamp(theta_mr, -c->i_limit, c->i_limit) : theta_mr;
        return s->current;
    }
    bm = fa_sos_step(&c->b, &s->b, theta_m);
    e = theta_mr - bm;
    i_fb = fa_sos_step(&c->a, &s->a, e);
    dth = s->have_prev ? theta_m - s->theta_m_prev : FA_R(0.0);
    sgn = fa_inner_coulomb_sign(c, dth, theta_mr - theta_m);
    i_c = fa_inner_coupling_estimate(c, theta_m, theta_masses) * c->inv_K;
    if (sgn > FA_R(0.0)) i_c += c->coulomb_pos_A;
    else if (sgn < FA_R(0.0)) i_c -= c->coulomb_neg_A;
    s->theta_m_prev = theta_m;
    s->have_prev = 1;
    s->error = e;
    s->i_comp = i_c;
    s->current = i_fb + i_c;
    if (c->i_limit > FA_R(0.0)) s->current = fa__clamp(s->current, -c->i_limit, c->i_limit);
    return s->current;
}

#endif /* FLEXARM_INNER_H */

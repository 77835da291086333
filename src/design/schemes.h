/* SPDX-License-Identifier: GPL-3.0-or-later */
/* schemes.h - design of the outer-loop feedback of schemes 1-3 from a config (paper §5.3,
 * §6.1.4, §6.2.3-6.2.4, §7.4): pole placement of R(s) on g_n (scheme 1) or on the
 * reduced plant g'' (scheme 2), Tustin at the outer period; LQR or given Λ (scheme 3). */
#ifndef FLEXARM_SCHEMES_H
#define FLEXARM_SCHEMES_H

#include "config/config.h"
#include "design/design.h"
#include "design/pole_place.h"
#include "design/controllers.h"

/* Pole placement of R(s) = (r0 + .. + r_nn s^nn)/(s^I (1 + τ s)^k (1 + d1 s + ..)) on plant g
 * from [scheme] poles and the pp_* keys.  extra_improper: how far the realised loop C R
 * is from R (deg num C - deg den C); k is chosen so that C R is proper.  Refuses (message
 * FILE:LINE of [scheme] poles) any closed loop with a pole in Re >= 0. */
int fa_scheme_pole_placement(const fa_config *c, const fa_rat *g, int extra_improper, fa_pp_result *out, char *err,
                             size_t errlen);

/* The scheme-2 feedforward on the reduced plant, ĝ'' = f̂ / g'' (eqs. 48-49 on g''). */
fa_rat fa_scheme2_feedforward_s(const fa_design *d, const fa_scheme2_plant *sp);

/* [scheme] design_on = real: realise the pole-placement controller R(s) (in ctl->pp.form) as
 * the scheme's discrete loop, behind ctl->pp_pre (scheme 2's compensator C(s); 1 for scheme 1),
 * Tustin at the outer period, as the ideal design does.  0 or -1. */
int fa_scheme_pp_realise(const fa_config *c, fa_controllers *ctl, const fa_rat *R, char *err, size_t errlen);

/* The standard scheme's plant (§2.2, Fig. 3): motor current -> tip, from the nominal design,
 *   m(s) g_n(s) = K num_n / ((J s^2 + V s + h) d(s) + sum_i H_i num_i)     (eqs. 14-16). */
fa_rat fa_standard_plant(const fa_design *d);

/* The outer loop of ctl->scheme from the nominal design d (fills scheme1 / scheme2 /
 * state_fb, the closed-loop poles and the note).  dff: the design whose feedforward
 * parts are used (d itself, or the payload-retuned one). */
int fa_schemes_build(const fa_config *c, const fa_design *d, const fa_design *dff, fa_controllers *ctl, char *err,
                     size_t errlen);

#endif

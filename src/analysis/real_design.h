/* SPDX-License-Identifier: GPL-3.0-or-later */
/* real_design.h - [scheme] design_on = real: the outer controller designed on the linear
 * model of the loop as it runs (loop_model.h: inner loop, delay, decoupling, multirate
 * lifting) instead of on the ideal inner loop (docs/design.md, "Design on the loop as it runs").
 *
 * Scheme 3, controller = lqr: the continuous cost of eq. 58, ∫ Θ'R1Θ + R2 θm² dt, is
 * integrated exactly over every inner period of the real loop (Van Loan), lifted to the
 * outer period, and minimised over Λ = (Λ1, Λ2) - the gains on what scheme 3 measures -
 * by an output-feedback LQR (the loop has states Λ cannot feed back: the motor, the
 * pending current, the inner controller and e_prev), warm-started from the ideal design.
 */
#ifndef FLEXARM_REAL_DESIGN_H
#define FLEXARM_REAL_DESIGN_H

#include <stddef.h>

#include "config/config.h"
#include "design/controllers.h"

/* fa_controllers_loop.design_real: redesign ctl's outer controller on the loop as it runs.
 * 0, or -1 with a FILE:LINE: error (no stable loop found, or no such design for this
 * controller).  ctl->real_* says what was done. */
int fa_real_design(const fa_config *c, const fa_arm *arm, fa_controllers *ctl, char *err, size_t errlen);

/* The LQR cost of scheme 3's gains lambda (2n) on the real loop (the cost fa_real_design
 * minimises); INFINITY when that loop is unstable, NAN on failure.  *rho: its spectral radius. */
double fa_real_lqr_cost(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, const double *lambda,
                        double *rho);

/* The same cost and its gradient dJ/dΛ (grad: 2n), analytic (the design's BFGS uses it). */
double fa_real_lqr_cost_grad(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, const double *lambda,
                             double *grad);

#endif

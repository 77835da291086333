/* SPDX-License-Identifier: GPL-3.0-or-later */
/* damping.h - structural damping of the beam, one ratio per mode (an assumption of the
 * simulated plant: the paper's beam models, eqs. 62 and 98, have none but the tip term).
 *
 * With the motor held, the beam's modes are those of M^-1 A = -Φ Ω² Φ^-1.  The damped beam is
 *   M Θ'' = A [(Θ - θm 1) + G (Θ' - θm' 1)],   G = Φ diag(2 ζ_k / ω_k) Φ^-1,
 * so every clamped-motor mode k gets the damping ratio ζ_k, a rigid motion (Θ = θm 1) is
 * not damped, and the hub torque is C_t = ℋ [(Θ - θm 1) + G (Θ' - θm' 1)] (the same
 * stiffness acting on the same damped deflection).  For ζ_k/ω_k equal this is
 * stiffness-proportional (Rayleigh) damping.
 */
#ifndef FLEXARM_DAMPING_H
#define FLEXARM_DAMPING_H

#include <stddef.h>

#include "model/arm.h"

/* The modes of the beam with the motor held: M^-1 A = -Φ diag(w²) Φ^-1, w ascending (w[k]
 * [rad/s], column k of Phi, row k of Phi_inv).  Returns 0, or -1 with err set. */
int fa_beam_modes(const fa_beam *b, double w[FA_MAX_MASSES], double Phi[FA_MAX_MASSES][FA_MAX_MASSES],
                  double Phi_inv[FA_MAX_MASSES][FA_MAX_MASSES], char *err, size_t errlen);

/* G for the ratios zeta[0..nz-1] (ascending mode frequency; missing modes undamped).
 * Returns 0, or -1 with err set (a mode that is not oscillatory, singular modes). */
int fa_beam_damping_matrix(const fa_beam *b, const double *zeta, int nz, double G[FA_MAX_MASSES][FA_MAX_MASSES],
                           char *err, size_t errlen);

#endif

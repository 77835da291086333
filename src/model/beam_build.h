/* SPDX-License-Identifier: GPL-3.0-or-later */
/* beam_build.h - the beam of eq. 72 (M Θ'' = A Θ + B θm) from physical data or from
 * transfer functions and state-space models identified elsewhere (docs/model.md).
 *
 * lumped_cantilever: a massless Euler-Bernoulli cantilever of bending stiffness EI,
 * clamped on a hub of radius r that turns with the motor, carrying point masses m_i at
 * distances x_i from the clamp (0 < x_1 < ... < x_n <= L).  With the flexibility matrix
 *     F_ij = a²(3b − a)/(6 EI),  a = min(x_i, x_j), b = max(x_i, x_j),
 * K_w = F⁻¹, R_i = r + x_i and S = diag(R) K_w diag(R) [N m/rad]:
 *     M = diag(m_i R_i²),  A = −S,  B = S·1,   H = −1ᵀS,  h = 1ᵀS1,
 * so the hub torque C_t = HΘ + hθm = Σ_i (AΘ + Bθm)_i is the beam's reaction on the hub
 * (the total angular momentum J θm' + Σ M_ii θ_i' is conserved without motor torque).
 *
 * Transfer functions: g_i(s) = num_i(s)/den(s), every mass, a common denominator of
 * degree 2n.  Undamped (den and num even in s), with distinct real negative roots λ_k of
 * den(√λ), the partial fractions N(λ)/D(λ) = Σ r_k/(λ − λ_k) give M = I, A = R Λ R⁻¹,
 * B = R·1 with R = (r_1 … r_n): the unique beam with these g_i.  A single mass may
 * carry damping: den = s² + d s + ω² gives tip_damping d.
 * State space: x' = A x + B θm, Θ = C x (2n states, n outputs): g_i from the
 * characteristic polynomials, num_i = det(sI − A + B C_i) − det(sI − A).
 */
#ifndef FLEXARM_BEAM_BUILD_H
#define FLEXARM_BEAM_BUILD_H

#include <stddef.h>

#include "model/arm.h"
#include "model/poly.h"

typedef struct {
    double EI;          /* bending stiffness [N m^2] */
    double length;      /* beam length from the clamp [m] */
    double hub_radius;  /* clamp distance from the motor axis [m] */
    int n;
    double x[FA_MAX_MASSES];   /* lump positions from the clamp [m], ascending, last <= length */
    double m[FA_MAX_MASSES];   /* lump masses [kg] */
} fa_cantilever;

/* Fills beam (M, A, B; tip_damping untouched) and coupling (H, h) in SI.  0 or -1 + err. */
int fa_beam_lumped_cantilever(const fa_cantilever *c, fa_beam *beam, fa_coupling *cpl, char *err, size_t errlen);

/* The flexibility matrix F (n x n, row-major) of the cantilever [m/N]. */
void fa_cantilever_flexibility(const fa_cantilever *c, double *F);

/* Beam from g_i = num[i]/den (ascending coefficients).  Sets M = I, A, B and tip_damping
 * (n = 1 with an s term in den; else 0).  0 or -1 + err. */
int fa_beam_from_tf(int n, const fa_poly *num, const fa_poly *den, fa_beam *beam, char *err, size_t errlen);

/* g_i of x' = A x + B u, y = C x (ns states, n outputs; A ns x ns, C n x ns, row-major):
 * den monic of degree ns, num[i].  0 or -1 + err. */
int fa_ss_to_tf(int ns, int n, const double *A, const double *B, const double *C, fa_poly *num, fa_poly *den,
                char *err, size_t errlen);

#endif

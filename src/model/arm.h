/* SPDX-License-Identifier: GPL-3.0-or-later */
/* arm.h - the physical description of one single-link flexible arm (host side).
 *
 * Beam (paper eq. 72):  M Θ'' = A Θ + B θm - d_tip M_nn θ'_n e_n
 *   Θ = (θ1 .. θn) the angles of the lumped masses (θn is the tip), θm the motor angle.
 *   The beam enters the dynamics only through M^-1 A and M^-1 B, so the paper's own
 *   mass units may be kept.  tip_damping [1/s] is the paper's absolute-velocity damping
 *   of the tip mass (single-mass arm: g1 = 43.75/(s^2 + 0.06 s + 43.75), tip_damping = 0.06).
 * Motor (eq. 14):  J θm'' = K sat(i) - V θm' - C_t - friction
 * Coupling (eq. 15): C_t = H Θ + h θm   [N m]
 */
#ifndef FLEXARM_ARM_H
#define FLEXARM_ARM_H

#define FA_MAX_MASSES 6

typedef struct {
    int n;                                   /* number of lumped masses, 1..FA_MAX_MASSES */
    double M[FA_MAX_MASSES][FA_MAX_MASSES];  /* mass matrix ℳ (row-major) */
    double A[FA_MAX_MASSES][FA_MAX_MASSES];  /* stiffness matrix 𝒜 */
    double B[FA_MAX_MASSES];                 /* motor-angle input ℬ */
    double tip_damping;                      /* [1/s], on the tip's absolute velocity */
    double modal_zeta[FA_MAX_MASSES];        /* structural damping ratio per mode (model/damping.h) */
    int n_modal_zeta;                        /* 0: undamped (the paper's models) */
} fa_beam;

typedef struct {
    double K;          /* torque constant [N m/A] */
    double J;          /* rotor + hub inertia [kg m^2] */
    double V;          /* viscous friction [N m s/rad] */
    double i_max;      /* amplifier current limit [A] (symmetric saturation) */
} fa_motor;

typedef struct {
    double coulomb_pos;   /* Coulomb torque for positive velocity [N m] */
    double coulomb_neg;   /* Coulomb torque magnitude for negative velocity [N m] */
    double viscous;       /* extra viscous friction beyond V [N m s/rad] */
    double stiction_window; /* Karnopp zero-velocity window [rad/s] */
} fa_friction;

typedef struct {
    double H[FA_MAX_MASSES];  /* ℋ [N m/rad] */
    double h;                 /* h_{n+1} [N m/rad] */
} fa_coupling;

typedef struct {
    fa_beam beam;
    fa_motor motor;
    fa_friction friction;
    fa_coupling coupling;
} fa_arm;

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* identify.h - an arm's parameters from measured traces (`flexarm-run identify`).
 *
 * modes          a free oscillation (motor held, tip displaced or struck):
 *                y(t) = c + Σ_k e^{-ζ_k ω_k t} (a_k cos ω_dk t + b_k sin ω_dk t),
 *                ω_dk = ω_k √(1 − ζ_k²); start values from the FFT's peaks (GSL
 *                gsl_fft_real_transform), then GSL's nonlinear least squares
 *                (gsl_multifit_nlinear, Levenberg-Marquardt) on every parameter.
 * friction       a slow ramp or velocity steps of the motor: on the samples in motion at a
 *                constant current, K i = F_c+ [ω > 0] − F_c− [ω < 0] + V ω + J ω', linear
 *                least squares (gsl_multifit_linear) for F_c±, V (and J).
 * current step   a step of current i0 from rest: ω(t) = ω∞ (1 − e^{−a (t − t_s)}), a = V/J,
 *                fitted to θm (gsl_multifit_nlinear; t_s free: the computation delay and the
 *                hold), then K/J = a ω∞ / (i0 − F_c/K sign i0).
 * Time series must be sampled uniformly.  All functions return 0, or -1 with a message.
 */
#ifndef FLEXARM_IDENTIFY_H
#define FLEXARM_IDENTIFY_H

#include <stddef.h>

#define FA_ID_MAX_MODES 6

typedef struct {
    int n_modes;
    double omega[FA_ID_MAX_MODES];   /* natural frequency [rad/s], ascending */
    double zeta[FA_ID_MAX_MODES];    /* damping ratio */
    double a[FA_ID_MAX_MODES], b[FA_ID_MAX_MODES];
    double offset, t0;               /* y = offset + ... in t - t0 */
    double rms, rms_data;            /* residual and data RMS (about the offset) */
    double omega_fft[FA_ID_MAX_MODES];  /* the FFT's start values */
    /* how far the data supports each mode: standard errors from the fit's Jacobian
     * (σ² (JᵀJ)⁻¹, σ² the residual variance; the 95 % interval is ±1.96 of them), the mode's
     * own part of the trace (RMS over the samples), and whether it is supported: that part
     * above FA_ID_MODE_PART x the residual RMS and the 95 % interval of ω within
     * FA_ID_MODE_CI of it.  A mode fitted to noise is not. */
    double omega_se[FA_ID_MAX_MODES], zeta_se[FA_ID_MAX_MODES], part_rms[FA_ID_MAX_MODES];
    int supported[FA_ID_MAX_MODES];
} fa_modes_fit;
#define FA_ID_MODE_PART 2.0
#define FA_ID_MODE_CI 0.1

typedef struct {
    double coulomb_pos_A, coulomb_neg_A;   /* F_c± / K [A] */
    double viscous_A;                      /* V / K [A s/rad] */
    double inertia_A;                      /* J / K [A s^2/rad] (the acceleration term) */
    int n_used;                            /* samples at steady velocity used */
    double rms;                            /* residual [A] */
} fa_friction_fit;

typedef struct {
    double i0;                 /* the step [A] */
    double t_step;             /* fitted start of the motion [s] */
    double theta0, omega_inf;  /* [rad], [rad/s] */
    double V_over_J;           /* a [1/s] */
    double K_over_J;           /* [rad/(A s^2)] */
    double rms;                /* residual [rad] */
} fa_step_fit;

int fa_identify_modes(const double *t, const double *y, int n, int n_modes, fa_modes_fit *out, char *err, size_t errlen);
double fa_modes_eval(const fa_modes_fit *f, double t);

int fa_identify_friction(const double *t, const double *theta_m, const double *current, int n, fa_friction_fit *out,
                         char *err, size_t errlen);

/* coulomb_A: F_c/K from a friction fit (0 if unknown) */
int fa_identify_current_step(const double *t, const double *theta_m, const double *current, int n, double coulomb_A,
                             fa_step_fit *out, char *err, size_t errlen);
double fa_step_eval(const fa_step_fit *f, double t);

#endif

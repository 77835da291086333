/* SPDX-License-Identifier: GPL-3.0-or-later */
/* loop_model.h - the linear discrete-time model of the whole nested loop as it runs.
 *
 * From the config alone: the motor and beam as the simulator integrates them between
 * friction events (fa_sim_linear_model: viscous friction, coupling, payload, clamped
 * tip), discretised exactly (zero-order hold of the current at the inner period); the
 * computation delay; a(z), b(z) and the decoupling (fa_inner_loop_step); the outer
 * scheme at its own period (fa_outer_step) - the very header step functions the runner
 * calls, on copies of the controllers with the Coulomb compensation and every clamp
 * removed (they are the nonlinear parts, which cancel the friction by design).  The
 * multirate loop is lifted to the outer period: one outer period is one linear map of
 * the stacked state (plant, pending current, every controller state), found column by
 * column by running that period from each unit state.  The trajectory is outside the loop.
 *
 * Loop breaks: the current command (at the inner rate: ratio inputs per outer period)
 * and θmr (at the outer rate).  Cut there, the period map becomes z+ = Φo z + Γo w,
 * y = Co z + Do w (w what the loop receives, y what the controller produced); the loop
 * with a gain g at the break is Φo + g Γo (I - g Do)^-1 Co, and g = 1 is the real loop.
 *   gain margins   the real g > 1 and g < 1 nearest 1 that put an eigenvalue on |z| = 1;
 *   phase margin   the smallest φ with g = e^{jφ} on the boundary
 *                  (both found by following every eigenvalue along g in steps that none
 *                  can leave the unit disc within, then Brent's method on the crossing);
 *   peak sensitivity  max over ω of σ_max((I - T(e^{jωT}))^-1), T = Co (zI - Φo)^-1 Γo + Do
 *                  (the classic |1/(1 + L)| for a single-rate loop, L = -T).
 */
#ifndef FLEXARM_LOOP_MODEL_H
#define FLEXARM_LOOP_MODEL_H

#include <complex.h>
#include <stddef.h>
#include <stdio.h>

#include "config/config.h"
#include "design/controllers.h"

#define FA_LOOP_MAX_STATE 96

enum { FA_BREAK_CURRENT = 0, FA_BREAK_THETA_MR = 1, FA_N_BREAKS = 2 };

typedef struct {
    int valid;                /* 0: the break is not in this loop (e.g. no outer loop) */
    double gm_up, gm_down;    /* gain factors (> 1, < 1); INFINITY / 0 when none within 1e3 / 1e-3 */
    double pm_deg;            /* phase margin [deg]; 180 when none */
                              /* (a loop unstable as it runs: 1, 1, 0; NAN: not computed) */
    double ms;                /* peak sensitivity */
    double ms_omega;          /* where [rad/s] */
} fa_loop_margins;

typedef struct {
    int nz;                   /* stacked state dimension */
    int ratio;                /* inner periods per outer period */
    int has_outer;            /* 0 for a motor-step experiment: the inner loop alone */
    double T_inner, T_outer;  /* [s] */
    double Phi[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE];   /* one outer period, row-major */
    double complex eig[FA_LOOP_MAX_STATE];
    double rho;               /* spectral radius */
    int i_max;                /* index of the eigenvalue of largest modulus */
    /* the inner loop alone (θmr held), at the inner period */
    int nzi;
    double complex eig_inner[FA_LOOP_MAX_STATE];
    double rho_inner;
    fa_loop_margins margins[FA_N_BREAKS];
} fa_loop_model;

/* A discrete linear model x+ = A x + B u, y = C x + D u over period T (row-major:
 * A nz x nz, B nz x nu, C ny x nz, D ny x nu, each with its column count as leading
 * dimension).  About 300 kB: allocate it. */
#define FA_LOOP_SS_MAX_IO FA_LOOP_MAX_STATE
typedef struct {
    int nz, nu, ny;
    double T;                 /* [s] */
    double A[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE], B[FA_LOOP_MAX_STATE * FA_LOOP_SS_MAX_IO];
    double C[FA_LOOP_SS_MAX_IO * FA_LOOP_MAX_STATE], D[FA_LOOP_SS_MAX_IO * FA_LOOP_SS_MAX_IO];
} fa_loop_ss;

/* The inputs and outputs of the closed loop (fa_loop_model_closed_io).  Each input is held
 * over the model's period (the outer period; the inner one for the inner loop alone):
 *   REF         the tip reference θnr at the feedback comparison [rad] (feedforward and tip
 *               filter off: the feedback path of the tracking; scheme 3: every mass's
 *               reference = θnr, the rigid shape); for the inner loop alone, θmr
 *   MOTOR_DIST  δ1 added to θmr (eq. 74) [rad]
 *   TIP_DIST    an angular acceleration of the tip mass [rad/s^2] (a tip torque / m_n)
 *   FRICTION    a friction torque against the motor (u = K i - F) [N m]
 *   NOISE       tip sensor noise added to the measured θn [rad]
 * outputs, sampled at the start of each period: the tip θn and the motor θm [rad]. */
enum { FA_LIN_REF = 0, FA_LIN_MOTOR_DIST, FA_LIN_TIP_DIST, FA_LIN_FRICTION, FA_LIN_NOISE, FA_LIN_N_IN };
enum { FA_LOUT_TIP = 0, FA_LOUT_MOTOR, FA_LOUT_N };

/* Build the model of the loop the config runs (controllers from fa_controllers_build on
 * that config and arm). 0, or -1 with a message; 2 with "FILE:LINE: error: ..." when the
 * loop's matrices are out of range (config.h, fa_config_check_derived: a config error, refused
 * before an eigensolver iterates on them). ~1 s for a 6-mass multirate loop. */
int fa_loop_model_build(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_loop_model *m,
                        char *err, size_t errlen);

/* The spectral radius of the loop with the real gain g at a break (for margin checks). */
double fa_loop_model_rho_at_gain(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, int brk, double g);

/* The loop cut at brk (FA_BREAK_*): z+ = Φo z + Γo w, y = Co z + Do w (ss->A, B, C, D), over
 * the outer period with ratio signals at the current break; inner_only: the inner loop
 * alone (θmr held) at the inner period, cut at the current (one signal).  0 or -1. */
int fa_loop_model_cut(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, int brk, int inner_only,
                      fa_loop_ss *ss, char *err, size_t errlen);

/* The whole loop cut at θmr (as fa_loop_model_cut with FA_BREAK_THETA_MR) and, for each of
 * the ratio inner periods of the outer period, the plant state x (nx = *nx, the simulator's
 * order) and the current applied over that inner period as linear maps of (z, w):
 * steps[(k (nx + 1) + i) (nz + 1) + j], row i = x_i (i < nx) or the current (i = nx) at inner
 * period k, column j = z_j (j < nz) or w (j = nz).  For costs integrated over the period
 * (src/analysis/real_design.c).  0 or -1. */
int fa_loop_model_cut_steps(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_loop_ss *ss,
                            double *steps, int *nx, char *err, size_t errlen);

/* The closed loop with the inputs FA_LIN_* and outputs FA_LOUT_* (the whole loop at the
 * outer period; inner_only: the inner loop alone at the inner period).  0 or -1. */
int fa_loop_model_closed_io(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, int inner_only,
                            fa_loop_ss *ss, char *err, size_t errlen);

/* The same closed loop (inner_only = 0) and the current commanded in each of the ratio inner
 * periods of the outer period: cur_k = Ci[k nz ..] z + Di[k FA_LIN_N_IN ..] u (the linear loop:
 * no Coulomb compensation, no clamp).  Ci: ratio x nz, Di: ratio x FA_LIN_N_IN.  0 or -1. */
int fa_loop_model_closed_io_current(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_loop_ss *ss,
                                    double *Ci, double *Di, char *err, size_t errlen);

/* fa_controllers_loop.inner_ff_loop (design/controllers.h) on this model: feedforward =
 * inner_aware's f(z) minimises the tracking error's ISE through the whole linear loop, the
 * correction entering as δ1 (src/analysis/loop_cost.c).  Not for scheme 3, whose model takes
 * the rigid shape as every mass's reference: there the feedforward's own error is the cost. */
void *fa_loop_model_inner_ff_loop(const fa_config *cfg, const fa_controllers *ctl, const double *thnr, int n,
                                  fa_inner_ff_problem *pr);

/* H = C (zI - A)^-1 B + D at z = e^{jωT}, ny x nu row-major.  0, or -1 when z is an eigenvalue.
 * A complex LU factorisation per point: for many points, fa_loop_freq. */
int fa_loop_ss_freq(const fa_loop_ss *ss, double omega, double complex *H);

/* Frequency responses of x+ = A x + B u, y = C x + D u through the Hessenberg form A = U Hs U^T
 * (U orthogonal, Hs upper Hessenberg), found once.  Per point, zI - Hs is factored by
 * elimination between neighbouring rows (nz^2 / 2 complex multiply-adds); for each input,
 * x = U (zI - Hs)^-1 U^T b, refined once on its residual b - (zI - A) x in A's own coordinates
 * (the reduction's rounding would otherwise cost digits near a pole), and H = C x + D: about
 * nz^2 complex and 5 nz^2 real-by-complex multiply-adds a point and input, against nz^3 / 3
 * complex ones for the LU of zI - A.  The margins' peak sensitivity and analyze's curves
 * both evaluate through it. */
typedef struct {
    int nz, nu, ny;
    double T;                 /* [s]: fa_loop_freq_eval's z = e^{jωT} */
    int refine;               /* 1 (init's): refine each solve; 0: H = (C U) y + D from the first (half the
                                 work, some digits fewer near a pole: the margins' peak sensitivity) */
    double *Hs, *U;           /* nz x nz: upper Hessenberg, orthogonal */
    double *Bh, *Ch;          /* U^T B (nz x nu), C U (ny x nz) */
    double *A, *B, *C, *D;    /* the model (row-major copies) */
} fa_loop_freq;

/* From row-major A (nz x nz), B (nz x nu), C (ny x nz), D (ny x nu).  0, or -1 (out of
 * memory, or nz above FA_LOOP_MAX_STATE: f holds nothing to free). */
int fa_loop_freq_init(fa_loop_freq *f, const double *A, const double *B, const double *C, const double *D, int nz,
                      int nu, int ny, double T);
int fa_loop_freq_ss(fa_loop_freq *f, const fa_loop_ss *ss);
/* H = C (zI - A)^-1 B + D (ny x nu row-major) at z; 0, or -1 when z is an eigenvalue of A. */
int fa_loop_freq_at(const fa_loop_freq *f, double complex z, double complex *H);
/* the same at z = e^{jωT} */
int fa_loop_freq_eval(const fa_loop_freq *f, double omega, double complex *H);
/* fa_loop_freq_at for the inputs c with bit c of cols set (all from bit 63 on), the others'
 * columns of H untouched */
int fa_loop_freq_at_cols(const fa_loop_freq *f, double complex z, unsigned long cols, double complex *H);
void fa_loop_freq_free(fa_loop_freq *f);

/* Transmission zeros of the channel in -> out (finite generalized eigenvalues of the
 * Rosenbrock pencil); their number. */
int fa_loop_ss_zeros(const fa_loop_ss *ss, int out, int in, double complex *zeros);

/* s-plane equivalent of a z-plane eigenvalue at period T: ln(z)/T [1/s] */
double complex fa_loop_s_plane(double complex z, double T);

void fa_loop_model_print(const fa_loop_model *m, FILE *f);

/* Refuse an unstable loop: 0 when stable or [scheme] allow_unstable; else -1 with a
 * FILE:LINE error at [scheme] type (or [inner] a when the inner loop alone is unstable). */
int fa_loop_model_check(const fa_config *c, const fa_loop_model *m, char *err, size_t errlen);

#endif

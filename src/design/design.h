/* SPDX-License-Identifier: GPL-3.0-or-later */
/* design.h - the design engine (paper §5.1-5.2, §5.3.3, eqs. 33-52, 61, 63-68, 70).
 *
 * From an arm (the beam M Θ'' = A Θ + B θm - d_tip M_nn θ'_n e_n, and the motor for the
 * inner loop) it computes, once, at start:
 *   g_i(s) = num_i(s)/d(s)   motor angle -> mass i (d monic, common), poles, ω_i, zeros
 *                            of the tip g_n split into minimum-phase a_i,
 *                            non-minimum-phase b_j and imaginary-axis zeros;
 *   g_n(z)                   triangle-hold equivalent (eq. 34, 63);
 *   M(z)                     inner loop (eq. 36, 64) when the motor model is given;
 *   ĝ_n(s), f̂(s)            ISE-optimal feedforward for parabolas (eqs. 47-49) and the tip
 *                            reference filter, split into polynomial + proper parts (eq. 50);
 *   Υ(s)                     references of every mass (eq. 61, 70), and g_i ĝ_n;
 *   trajectory sizing        acceleration for a deflection limit (eqs. 51-52, 65);
 *   real-time coefficients   fa_feedforward_coeffs / fa_tip_reference_coeffs.
 * fa_design is a plain struct (no heap), about 40 kB.
 */
#ifndef FLEXARM_DESIGN_H
#define FLEXARM_DESIGN_H

#include <complex.h>
#include <stddef.h>
#include <stdio.h>

#include "model/arm.h"
#include "model/discretize.h"
#include "flexarm/feedforward.h"
#include "flexarm/qparabola.h"
#include "model/poly.h"

#define FA_DESIGN_MAX_POLES (2 * FA_MAX_MASSES)
#define FA_DESIGN_MAX_INNER 6   /* coefficients of each inner-loop polynomial */

typedef struct {
    double T;                   /* outer (feedforward) sample period [s], > 0 */
    /* inner loop for M(z) (eq. 36); inner_model = 0 skips it */
    int inner_model;
    double T_inner;             /* [s]; 0 = T */
    double inner_a[FA_DESIGN_MAX_INNER], inner_a_den[FA_DESIGN_MAX_INNER];
    int n_inner_a, n_inner_a_den;   /* n_inner_a_den = 0: denominator 1 */
    double inner_b[FA_DESIGN_MAX_INNER], inner_b_den[FA_DESIGN_MAX_INNER];
    int n_inner_b, n_inner_b_den;
    int inner_delay;            /* computation delay [samples] (1 in the paper) */
    /* trajectory sizing (§5.2.2.2) */
    double deflection_limit;    /* [rad], 0 = no sizing */
    int deflection_mass;        /* deflection = θm - θ_i for this mass (1..n); 0 = tip */
    double corner_fraction;     /* quasi-parabola: share of the limit left to jerk/snap, 0 = 0.1 */
    /* the trajectory's piecewise-constant derivative the real-time blocks are built for:
     * 0 step, 2 parabola, 4 quasi-parabola; -1 = 2 when the arm allows it, else 4 */
    int traj_order;
} fa_design_opts;

/* defaults: T = 3 ms, no inner model, tip deflection, no limit */
void fa_design_opts_default(fa_design_opts *o);

typedef struct {
    fa_poly poly;               /* polynomial part (ascending s) */
    fa_rat proper;              /* strictly proper remainder */
} fa_rat_split;

typedef struct {
    int n;                      /* masses */
    double T;
    double T_inner;             /* period of M(z) [s] (has_inner) */
    /* -- transfer functions (item 1) -- */
    fa_poly den;                /* d(s), monic, degree 2n */
    fa_poly num[FA_MAX_MASSES]; /* g_i = num[i]/den (i = 0 .. n-1; n-1 is the tip) */
    double dc_gain[FA_MAX_MASSES];
    int n_poles;
    double complex poles[FA_DESIGN_MAX_POLES];
    int n_modes;                /* oscillatory modes, ascending frequency */
    double omega[FA_MAX_MASSES];  /* natural frequency |p| [rad/s] */
    double zeta[FA_MAX_MASSES];   /* damping ratio */
    int n_zeros, n_mp, n_nmp, n_imag;
    double complex zeros[FA_DESIGN_MAX_POLES];      /* of the tip g_n */
    double complex zeros_mp[FA_DESIGN_MAX_POLES];   /* a_i, Re < 0 */
    double complex zeros_nmp[FA_DESIGN_MAX_POLES];  /* b_j, Re > 0 */
    double complex zeros_imag[FA_DESIGN_MAX_POLES]; /* on the imaginary axis */
    double num_lead;            /* leading coefficient of num_n */
    double Kbar;                /* K̄ = (-1)^n2 num_lead (eq. 48 gain; 45.475 two-mass) */
    fa_ztf gz;                  /* tip g_n(z), triangle hold at T (eq. 63) */
    /* -- inner loop (eq. 36, 53) -- */
    int has_inner;
    fa_ztf Mz;
    int Mz_delay;               /* D */
    int n_rho;                  /* zeros of M(z) with negative real part or outside |z| = 1 */
    double complex rho[FA_DESIGN_MAX_POLES];
    fa_ztf rho_factor;          /* prod (1 - rho z^-1)/(1 - rho) (§5.2.3) */
    /* -- feedforward (items 3) -- */
    int has_ff;                 /* 0: no feedforward (reason in ff_note) */
    char ff_note[200];
    double P[3];                /* Taylor part of prod (b_j + s)/(b_j - s) */
    fa_rat ghat;                /* ĝ_n(s) (eq. 48) */
    fa_rat fhat;                /* f̂(s) = g_n ĝ_n (eq. 49) */
    fa_rat_split ghat_split, fhat_split;   /* eq. 50, for the report */
    int ff_min_order;           /* derivatives of the trajectory ĝ_n needs (its relative degree) */
    int traj_order;             /* what the real-time blocks are built for (fa_design_opts) */
    fa_rat ff_rem, tipref_rem;  /* their remainders R (feedforward.h), for the schedule */
    int has_Nz;                 /* eq. 46 (only when ĝ_n has polynomial part <= s^2) */
    fa_ztf Nz;                  /* z^-1 N(z): N(z) itself is non-causal by one sample */
    /* -- Υ(s) and mass references (eqs. 60-61, 70) -- */
    fa_rat upsilon[FA_MAX_MASSES];    /* num_i / num_n */
    fa_rat mass_ref[FA_MAX_MASSES];   /* g_i ĝ_n: Θ_ir = mass_ref_i P_p */
    int mass_ref_ok[FA_MAX_MASSES];   /* polynomial part within s^4 and SOS fit */
    fa_feedforward_coeffs mass_ref_rt[FA_MAX_MASSES];
    fa_rat mass_ref_rem[FA_MAX_MASSES];
    /* -- payload (eq. 67): det(M) d(s) = d_fixed(s) + m_n d_mass(s) -- */
    double tip_mass, detM;
    fa_poly d_fixed, d_mass;
    /* -- trajectory sizing (eqs. 51-52, 65) -- */
    double defl_taylor[5];      /* deflection per P_p: sum defl_taylor[k] s^k + O(s^5) */
    double deflection_limit;
    double acc_max;             /* parabola acceleration [rad/s^2], 0 if not sized */
    double qp_acc, qp_snap;     /* quasi-parabola acceleration and d^2acc/dt^2 bound */
    /* -- real-time coefficients -- */
    fa_feedforward_coeffs ff;
    fa_tip_reference_coeffs tipref;
    /* -- the inputs, kept for payload retuning -- */
    fa_arm arm;
    fa_design_opts opts;
} fa_design;

/* Returns 0, or -1 with a message in err (err may be NULL). */
int fa_design_arm(const fa_arm *arm, const fa_design_opts *opts, fa_design *out, char *err, size_t errlen);

/* Recompute everything that depends on the tip mass for m_n -> scale * m_n (eq. 67):
 * only d(s) changes, through d_fixed + m_n d_mass; zeros, f̂ and Υ's denominators stay. */
int fa_design_retune_payload(const fa_design *base, double tip_mass_scale, fa_design *out, char *err,
                             size_t errlen);

/* d(s) (monic) for a tip mass scale, from the payload split; the one coefficient the
 * paper retunes (eq. 67) is the tip mass multiplying d_mass. */
fa_poly fa_design_payload_den(const fa_design *d, double tip_mass_scale);

/* Taylor coefficients c[0..order] of num/den at s = 0 (den(0) != 0). */
int fa_rat_taylor(const fa_rat *g, int order, double *c);

/* Polynomial + strictly proper split (eq. 50). */
fa_rat_split fa_rat_split_proper(const fa_rat *g);

/* Peak |deflection| predicted for a parabola move of `distance` [rad] at acceleration
 * `acc` [rad/s^2], by simulating the deflection transfer function exactly (triangle hold
 * on a fine grid).  For checking the sizing rule.  NAN when ĝ_n needs the 3rd or 4th
 * derivative (non-minimum phase): a parabola is not admissible there (Lemma 1). */
double fa_design_parabola_peak_deflection(const fa_design *d, double distance, double acc);

/* The same for the quasi-parabola of include/flexarm/qparabola.h (acceleration acc,
 * snap bound `snap`), valid for every arm with a feedforward. */
double fa_design_qparabola_peak_deflection(const fa_design *d, double distance, double acc, double snap);

/* The breakpoint injections of a real-time block for one move (include/flexarm/feedforward.h):
 * the trajectory's derivative `order` jumps by jump[b] at t_b[b] >= 0 [s], time 0 being
 * the block's reset and T its step period; rem is the block's remainder from the design.
 * 0, or -1 (order differs from the block's, too many breakpoints, bad input). */
int fa_feedforward_schedule(fa_feedforward_coeffs *rt, const fa_rat *rem, double T, int order, int n_breaks,
                            const double *t_b, const double *jump);

void fa_design_print(const fa_design *d, FILE *f);
/* Pieces of the C-header emitters (here and src/emit/emit.c): an fa_real literal, an
 * fa_sos_coeffs initializer, and a static const feedforward-block definition. */
void fa_emit_real(FILE *f, double x);
void fa_emit_sos(FILE *f, const fa_sos_coeffs *c);
void fa_emit_ff_init(FILE *f, const fa_feedforward_coeffs *c);   /* the initializer alone */
void fa_emit_ff_block(FILE *f, const char *name, const char *type, const fa_feedforward_coeffs *c);

/* C header of static const coefficient structs for the header library. */
int fa_design_emit_header(const fa_design *d, FILE *f);

#endif

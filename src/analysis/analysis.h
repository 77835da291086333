/* SPDX-License-Identifier: GPL-3.0-or-later */
/* analysis.h - frequency-domain analysis of a config's loop (flexarm-run analyze, docs/analysis.md).
 *
 * Part 1, the real loop (src/analysis/loop_model.h): loop gains at the inner break (the
 * inner loop alone, cut at the current command, inner period) and at the outer break
 * (θmr, outer period, the real inner loop inside) with the margins read off the curves;
 * the closed-loop tip response to the reference and the sensitivities from the motor
 * disturbance, tip disturbance, friction torque and tip sensor noise (loop_model.h's
 * FA_LIN_* inputs, held over the outer period); pole-zero maps.
 *
 * §2.2: the nested loop against a standard single loop.  The standard loop is the
 * state feedback of the paper's Fig. 2 on the same linear plant (fa_sim_linear_model),
 * i = k_c1 θnr - K_c x, K_c by LQR on the tip angle, its weight chosen so that its
 * slowest closed-loop pole has the modulus of the nested design's dominant pole.
 * Signal-to-noise ratio (eq. 8): |tip per reference| / |tip per current disturbance ε|
 * [A/rad] (eqs. 10, 12); sensitivity to the viscous coefficient V (eq. 13) of the tip
 * response to the reference, by central differences on the model.
 *
 * §7: the three schemes at M = 1 in continuous time on the config's arm (fa_design's
 * g_i(s)), designed to the same dominant poles (§7.2): scheme 3 by LQR (eq. 58; the
 * config's Λ when it is a scheme-3 config), whose slowest pair is the anchor; scheme 1
 * R1 = N(s)/F(s), F the minimum-phase zeros of g_n (cancelled, as §7.4.2), N of degree
 * 2n - 1 - n_nmp placing the dominant pair, its remaining freedom used to give the
 * secondary poles the real parts of scheme 3's (§7.4.2's proximity criterion); scheme 2
 * R2 = PD on g'' (fa_scheme2_reduce) placing the dominant pair.
 *   G1 = g_n/(1 + R1 g_n)  G2 = g_n/(1 - g_n + g_n C R2)  G3 = g_n/(1 + Σ (λ1_i + λ2_i s) g_i)
 *   ρ_ij = G_i/G_j (eqs. 75-80); τ_ij = S_Ti,M / S_Tj,M, the sensitivities to the inner
 *   loop M by central differences of T_i(M) (eqs. 81-88); λ_ij the same for the tip
 *   payload m_n (eqs. 90-93, d(s) retuned by fa_design_retune_payload).
 */
#ifndef FLEXARM_ANALYSIS_H
#define FLEXARM_ANALYSIS_H

#include <complex.h>
#include <stddef.h>

#include "analysis/loop_model.h"
#include "config/config.h"
#include "design/design.h"
#include "design/controllers.h"
#include "sim/sim.h"

/* margins read off a SISO loop gain L (negative feedback: the loop closes as 1 + L) */
typedef struct {
    double gm_db;             /* smallest |20 log10 1/|L|| over the phase crossovers; INFINITY: none */
    double gm_omega;          /* [rad/s] */
    double pm_deg;            /* smallest phase margin over the gain crossovers; INFINITY: none */
    double pm_omega;
} fa_an_margins;

/* L(e^{jωT}) of a SISO cut (ss->nu = ss->ny = 1): L = -T */
int fa_an_loop_gain(const fa_loop_ss *ss, double omega, double complex *L);
/* the same through the cut's Hessenberg form (fa_loop_freq_ss of a SISO cut) */
int fa_an_loop_gain_fr(const fa_loop_freq *fr, double omega, double complex *L);
void fa_an_margins_from_curve(const double *w, const double complex *L, int n, fa_an_margins *m);

/* §7 */
typedef struct {
    int n;                    /* masses */
    fa_rat g[FA_MAX_MASSES];  /* g_i(s), nominal payload */
    fa_rat R1, R2, C;         /* scheme 1, scheme 2 and its compensator */
    double lambda[2 * FA_MAX_MASSES];
    double complex dom;       /* the dominant pole (upper half plane) */
    int np[3];
    double complex poles[3][FA_POLY_MAX];   /* closed-loop poles of schemes 1..3 */
    fa_rat g_pay[2][FA_MAX_MASSES];   /* g_i(s) designed with the tip mass × (1 - h), (1 + h) */
    double pay_h;
    char note[256];           /* how scheme 3 was obtained */
    fa_design d;              /* the config's arm design (payload split for λ) */
} fa_an_seven;

typedef struct {
    double complex rho21, rho31, rho32, tau21, tau31, tau32, lam21, lam31, lam32, tau21_open;
} fa_an_seven_point;

int fa_an_seven_design(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_an_seven *s, char *err,
                       size_t errlen);
void fa_an_seven_eval(const fa_an_seven *s, double omega, fa_an_seven_point *p);

/* §2.2 standard loop */
typedef struct {
    int nx;
    double A[FA_SIM_NX * FA_SIM_NX], b[FA_SIM_NX];   /* plant, input the current [A] */
    double K[FA_SIM_NX];      /* i = k_c1 θnr - K x */
    double kc1;               /* K at the tip angle */
    int tip;                  /* index of θn in x */
    double q;                 /* LQR weight on θn^2 (current weight 1) */
    double complex poles[FA_SIM_NX];
} fa_an_standard;

int fa_an_standard_design(const fa_config *c, const fa_arm *arm, double target_modulus, fa_an_standard *s, char *err,
                          size_t errlen);
/* tip per reference and tip per current disturbance ε at s = jω */
void fa_an_standard_eval(const fa_an_standard *s, double omega, double complex *ref, double complex *eps);
/* The standard loop's x' = (A - b K) x + b ε, tip out, for fa_an_standard_eval_fr: 0 or -1. */
int fa_an_standard_freq(const fa_an_standard *s, fa_loop_freq *fr);
/* fa_an_standard_eval through it; -1 at an eigenvalue */
int fa_an_standard_eval_fr(const fa_an_standard *s, const fa_loop_freq *fr, double omega, double complex *ref,
                           double complex *eps);

/* Everything of `flexarm-run analyze` into dir: analysis.json and the CSV files (the
 * plots are drawn by scripts/plot-analysis.gp from them), each file complete or absent
 * (base/outfile.h).  0, -1 with a message, or -2 when a file could not be written. */
int fa_analysis_write(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, const char *dir, char *err,
                      size_t errlen);
/* the names fa_analysis_write writes, and those of scripts/plot-analysis.gp (NULL-terminated) */
extern const char *const fa_analysis_output_names[];
extern const char *const fa_analysis_plot_names[];

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sim.h - the continuous plant simulator (motor + beam + friction + coupling), the
 * simulated sensors, and the plant I/O interface shared with the rig session.
 *
 *   J θm'' = K sat(i) - V θm' - C_t - F_friction,   C_t = ℋΘ + h θm          (eqs. 14-15)
 *   M Θ''  = A Θ + B θm - d M_nn θ'_n e_n                                      (eq. 72)
 * Zero-order hold on the current; amplifier saturation at ±i_max.  Two integrators:
 *  - exact (default): between friction events the plant is linear with a constant input,
 *    so a period is a few sub-steps (one on the shipped arms) of its exact zero-order-hold
 *    map z+ = Phi z (fa_c2d_ss_zoh, computed once at set-up for sliding and for stuck).  A
 *    sub-step stands when no event function can reach zero in it: each one's Taylor cubic
 *    over the sub-step, from precomputed rows, stays above the bound of the rest of its
 *    series.  Otherwise its events (velocity zero crossings while sliding, drive torque
 *    reaching the Coulomb level while stuck) are located on the exact solution, the
 *    event function's series to rounding, by regula falsi (Illinois) to FA_SIM_EVENT_TOL
 *    of time, and the segments between them are taken by the flow's series.
 *    The friction law is the Karnopp one below, exactly: the regimes are stuck, and
 *    Coulomb torque +F_c or -F_c, each outside or inside the window; a motor whose drive
 *    falls within the Coulomb level inside the window sticks at once (RK4 holds its
 *    velocity to the end of the substep, then sets it to 0: a creep of at most
 *    window x substep).
 *  - rk4: fixed-step RK4 with `substeps` steps per control period (the reference).  Friction: Coulomb (asymmetric) + viscous
 * with a Karnopp stick/slip window: while |θm'| < window and the driving torque is
 * below the Coulomb level the motor is held (velocity set to exactly 0 after each
 * step), so it neither chatters nor creeps.
 */
#ifndef FLEXARM_SIM_H
#define FLEXARM_SIM_H

#include <gsl/gsl_rng.h>

#include "model/arm.h"

#define FA_SIM_NX (2 + 2 * FA_MAX_MASSES)
#define FA_SIM_EVENT_TOL 1e-12       /* events located to this many seconds (exact method) */
#define FA_SIM_KMAX 24               /* highest Taylor order of the exact method's series */
#define FA_SIM_PER_MAX 16            /* sub-steps per period the exact method may take in one product */

typedef struct {
    double t;                        /* [s] */
    double theta_m;                  /* measured motor angle (encoder-quantised) [rad] */
    double theta[FA_MAX_MASSES];     /* measured mass angles (noisy) [rad]; theta[n-1] is the tip */
    double current;                  /* current applied during the last period [A] */
} fa_sample;

/* The plant I/O: a simulator or a rig behind the same two calls. */
typedef struct {
    void *ctx;
    int n_masses;
    /* sample at the current instant */
    int (*read)(void *ctx, fa_sample *out);
    /* hand over the command computed from that sample and advance one period */
    int (*command)(void *ctx, double current);
} fa_plant_io;

typedef struct {
    fa_arm arm;                      /* as simulated (payload already applied) */
    int n;
    double T;                        /* control period [s] */
    int substeps;
    int delay;                       /* 0 or 1 sample of computation delay */
    int clamp_tip;                   /* hold θn = 0 (the paper's motor experiments) */
    double MinvA[FA_MAX_MASSES][FA_MAX_MASSES];
    double MinvB[FA_MAX_MASSES];
    double Minv_damp[FA_MAX_MASSES]; /* M^-1 (d M_nn e_n) */
    /* the linear part in flat form over x = (θm, ωm, Θ, Θ'), nx = 2 + 2n, precomputed
     * for speed: drive torque = drive_row·x + K i;  Θ''_r = acc_rows[r]·x */
    int nx;
    double drive_row[FA_SIM_NX];
    double acc_rows[FA_MAX_MASSES][FA_SIM_NX];
    double inv_J;
    /* RK4 over one substep in closed form while the Coulomb force is constant (all four
     * stages outside the stick window with one sign of ω): x+ = P x + q u, u = K i - F;
     * the stages' ω are stage_row[j]·x + stage_u[j] u (j = stages 2..4) */
    double P[FA_SIM_NX][FA_SIM_NX], q[FA_SIM_NX];
    double stage_row[3][FA_SIM_NX], stage_u[3];
    double stage_drive_row[4][FA_SIM_NX], stage_drive_u[4];  /* drive torque at the stages 1..4 */
    /* the same while the motor is stuck (ω = 0, ω' = 0): x+ = Ps x, and the drive torque at
     * the four stages is stuck_drive_row[j]·x + K i, which must stay within the Coulomb level */
    double Ps[FA_SIM_NX][FA_SIM_NX];
    double stuck_drive_row[4][FA_SIM_NX];
    int closed_form;                 /* 1 (default): use the closed form where it applies; 0: plain RK4 */
    int method;                      /* FA_SIM_EXACT or FA_SIM_RK4 */
    /* exact method: z = (x, u) with u = K i - F the torque input of the sliding motor.
     * Sliding: z' = Az z (Az = [A e1/J; 0 0]); stuck: θm and ω held, the beam moves
     * (Azs).  A period is n_sub sub-steps of h_sub, with ‖B‖ h_sub <= 1/2 for B the
     * balanced generators (gen_norm = ‖B‖∞), over which the flow's Taylor series is
     * summed to order K (its tail below 1e-17); over a sub-step z+ = Phi z + Gam u
     * sliding, z+ = PhiS z stuck. */
    int n_sub;                       /* sub-steps per period */
    double h_sub;                    /* T / n_sub [s] */
    double gen_norm;                 /* ‖B‖∞ of the balanced generators [1/s] */
    int K;                           /* Taylor order over a sub-step */
    double Az[FA_SIM_NX + 1][FA_SIM_NX + 1], Azs[FA_SIM_NX + 1][FA_SIM_NX + 1];
    double Phi[FA_SIM_NX][FA_SIM_NX], Gam[FA_SIM_NX], PhiS[FA_SIM_NX][FA_SIM_NX];
    /* the event quantities q (0: ω sliding, 1: drive torque sliding, 2: drive torque stuck,
     * K i not included) along the flow, as rows on z: q(t) = Σ_k (ev_row[q][k]·z) t^k, with
     * ev_row[q][k] = q M^k / k!; the same scaled to a sub-step for k <= 3 (ev_cub, t = s h),
     * the absolute rows of the rest of the series (ev_rem) and of the cubic (ev_abs) */
    double ev_row[3][FA_SIM_KMAX + 1][FA_SIM_NX + 1];
    double ev_cub[3][4][FA_SIM_NX + 1], ev_rem[3][FA_SIM_NX + 1], ev_abs[3][FA_SIM_NX + 1];
    double ev_marg[3][FA_SIM_NX + 1];   /* ev_rem + 1e-12 ev_abs: the quick test's margin */
    /* the quick sub-step's products by columns of z: stuck, the beam's rows of PhiS and the
     * drive's ev_cub; sliding, (Phi Gam) and the drive's ev_cub */
    double Fs[FA_SIM_NX + 1][FA_SIM_NX + 4], Fp[FA_SIM_NX + 1][FA_SIM_NX + 4];
    /* the whole period in one product (3 <= n_sub <= FA_SIM_PER_MAX; per_n = n_sub, else 0):
     * for sub-step j, rows on the period's first z, with Z_j the map over j sub-steps: the
     * drive's cubic (ev_cub Z_j) and, sliding, ω at the sub-step's start and end; the margin
     * on |z| of them all (per_marg, sliding and stuck: the largest ev_marg |Z_j|, as
     * |Z_j z| <= |Z_j| |z| by components); and the period's map (ZT sliding, ZTs stuck: the
     * beam's rows) */
    int per_n;
    double per_p[FA_SIM_PER_MAX][6][FA_SIM_NX + 1], per_s[FA_SIM_PER_MAX][4][FA_SIM_NX + 1];
    double per_marg[2][FA_SIM_NX + 1];
    double per_pc[FA_SIM_PER_MAX][FA_SIM_NX + 1][6], per_sc[FA_SIM_PER_MAX][FA_SIM_NX + 1][4];   /* per_p, per_s by columns */
    double ZT[FA_SIM_NX][FA_SIM_NX + 1], ZTs[FA_SIM_NX][FA_SIM_NX + 1];
    /* the same maps by columns (ZTc[j][k] = ZT[k][j]), like per_pc and per_sc: the products as
     * sums of columns, two rows at a time (sim.c, fa__map_by_columns) */
    double ZTc[FA_SIM_NX + 1][FA_SIM_NX], ZTsc[FA_SIM_NX + 1][FA_SIM_NX];
    long events, event_periods, event_overflow;  /* diagnostics of the exact method: events
                                      * located, periods with one, periods that hit the
                                      * per-period limit of events (and finished in their regime) */
    double last_event;               /* time of the last event located (exact) [s] */
    long fast_substeps, slow_substeps;  /* periods taken in one step each / with the event search (exact);
                                      * RK4 substeps in closed form / split (rk4) */
    /* state: θm, ωm, Θ, Θ' */
    double t, theta_m, omega_m, theta[FA_MAX_MASSES], dtheta[FA_MAX_MASSES];
    int stuck;
    double i_pending;                /* command waiting for the next period (delay = 1) */
    double i_applied;                /* saturated current held over the last period */
    /* sensors */
    double encoder_cpr;              /* 0 = ideal */
    double tip_noise_std;
    gsl_rng *rng;
    double tip_perturb, tip_perturb_time;
    int tip_perturbed;
} fa_sim;

/* Integration methods ([sim] method). */
enum { FA_SIM_EXACT = 0, FA_SIM_RK4 = 1 };
/* The exact method's sub-steps per period at most: ‖A‖ T / 0.5 beyond this (‖A‖ above about
 * 1.7e6 1/s at a 3 ms period: a mode near 300 kHz, or J/V below a microsecond) is refused by
 * fa_sim_init rather than run 10^4 times slower than usual. */
#define FA_SIM_MAX_SUBSTEPS 10000

typedef struct {
    double T;
    int method;                      /* FA_SIM_EXACT (0, default) or FA_SIM_RK4 */
    int substeps, delay, clamp_tip;  /* substeps: RK4 steps per period (RK4 only) */
    double encoder_cpr, tip_noise_std;
    unsigned long seed;
    double payload_scale;            /* scales row n of M (the tip mass) */
    double stiffness_scale;          /* scales A, B, H and h (the beam's stiffness); 0 or 1: none */
    double theta_m0;                 /* initial motor angle, beam at rest in equilibrium [rad] */
    double tip_perturb, tip_perturb_time;  /* displace the tip by tip_perturb [rad] once, at that time (§5.1.2 δ2) */
} fa_sim_opts;

int fa_sim_init(fa_sim *s, const fa_arm *arm, const fa_sim_opts *o, char *err, size_t errlen);
void fa_sim_free(fa_sim *s);
/* Set the state at rest at motor angle theta_m0 with the beam in static equilibrium. */
void fa_sim_set_rest(fa_sim *s, double theta_m0);
/* Advance one period with current command i (applied now, or next period with delay). */
void fa_sim_step(fa_sim *s, double i_cmd);
void fa_sim_measure(fa_sim *s, fa_sample *out);
/* Displace mass i (0-based; n-1 the tip) by dtheta [rad], velocities unchanged: an
 * erroneous initial condition / external tip disturbance (§5.1.2, δ2). */
void fa_sim_perturb(fa_sim *s, int mass, double dtheta);
/* Mechanical energy; conserved without friction and damping when A is symmetric and H = -B' (test aid). */
double fa_sim_beam_energy(const fa_sim *s);
/* The plant's linear part, x' = A x + b u with x = (θm, ωm, Θ, Θ') (nx = 2 + 2n) and u the
 * motor torque K i minus friction: what the simulator integrates between friction
 * events, and the plant of the loop model (src/analysis/loop_model.h).  A is row-major
 * with leading dimension lda >= nx. */
void fa_sim_linear_model(const fa_sim *s, double *A, int lda, double *b);
/* The plant I/O over a simulator. */
fa_plant_io fa_sim_plant_io(fa_sim *s);

/* Static deflection of every mass relative to the motor per unit rigid acceleration:
 * under θm'' = Θ'' = a, the beam bends by δ = A^-1 M 1 a (Θ = θm 1 + δ); returns
 * dtheta_per_acc[i] = (θm - θi)/a.  This is the quasi-static deflection behind eqs. 52 and 65. */
int fa_beam_deflection_per_acceleration(const fa_beam *b, double *dtheta_per_acc);

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_analysis.c - flexarm-run analyze (src/analysis/analysis.h):
 *   - the closed-loop curves of the loop model (reference, motor disturbance, friction
 *     torque, sensor noise to the tip) against the steady-state response of the RK4
 *     simulator to a small sine, through the header step functions, on linear configs
 *     at one and two inner periods per outer period;
 *   - the margins read off the θmr loop-gain curve against the loop model's margins
 *     (spectral radius at a gain / a phase at the break);
 *   - the nested loop's signal-to-noise ratio against |R(z) a(z)| evaluated from the
 *     controllers' coefficients (eq. 10), and the standard loop's against k_c1 (eq. 12);
 *   - §7: the paper's two-mass controllers (§7.4.2), the ranking of §7.4, ρ21 = 1 for the
 *     single mass (§7.4.1), τ = ρ (eq. 89) and λ21 = ρ21 (eq. 94) numerically, the open-loop
 *     τ21 against 1/(1 - g_n) (eqs. 84-85), also on random arms; the curves on random arms too. */
#include <check.h>
#include <complex.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/analysis.h"
#include "config/config.h"
#include "run/run.h"
#include "sim/sim.h"
#include "support_run.h"

static const char *const LINEAR[] = {
    "friction.coulomb=0",       "friction.coulomb_pos=0",   "friction.coulomb_neg=0",   "inner.coulomb_comp=0",
    "inner.coulomb_comp_pos=0", "inner.coulomb_comp_neg=0", "motor.current_limit=1e15", "inner.current_limit=1e15",
    "sensors.encoder_cpr=0",    "sensors.tip_noise_std=0",  "trajectory.start=0",       "trajectory.end=0",
    "scheme.out_min=-1e12",     "scheme.out_max=1e12",
};
#define N_LINEAR (int)(sizeof LINEAR / sizeof LINEAR[0])

/* Steady-state complex gain from input channel `in` (held over the outer period) to the tip
 * sampled at the outer instants, fitted from a simulation of the RK4 plant. */
static double complex sim_response(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl0, int in, double w)
{
    fa_controllers *k = malloc(sizeof *k);
    *k = *ctl0;
    k->inner.i_limit = FA_R(0.0);
    k->outer.scheme1.pid.u_min = -1e300;
    k->outer.scheme1.pid.u_max = 1e300;
    k->outer.use_feedforward = k->outer.use_tip_filter = k->outer.scheme2_ff_minus_ref = 0;
    for (int i = 0; i < FLEXARM_MAX_MASSES; i++) {
        const fa_real one = FA_R(1.0);
        ck_assert_int_eq(fa_feedforward_init(&k->outer.mass_ref[i], &one, 1), 0);
    }
    fa_sim sim;
    fa_sim_opts so;
    char err[256];
    fa_config_sim_opts(c, &so);
    so.theta_m0 = 0.0;
    ck_assert_msg(fa_sim_init(&sim, arm, &so, err, sizeof err) == 0, "%s", err);
    fa_inner_state is;
    fa_outer_state os;
    memset(&is, 0, sizeof is);
    memset(&os, 0, sizeof os);
    int ratio = ctl0->outer_ratio > 0 ? ctl0->outer_ratio : 1, n = arm->beam.n;
    double T = c->inner_period, amp = 1e-3, dur = 12.0, fit0 = 8.0;
    long steps = (long)(dur / T);
    double S[3][3] = {{0}}, r[3] = {0}, u = 0.0, theta_mr = 0.0;
    for (long j = 0; j < steps; j++) {
        fa_sample smp;
        fa_sim_measure(&sim, &smp);
        double t = j * T;
        fa_real th[FLEXARM_MAX_MASSES] = {0};
        if (j % ratio == 0) {
            u = amp * sin(w * t);
            if (t >= fit0) {   /* least squares y = a sin + b cos + c */
                double phi[3] = {sin(w * t), cos(w * t), 1.0};
                for (int p = 0; p < 3; p++) {
                    r[p] += phi[p] * smp.theta[n - 1];
                    for (int q = 0; q < 3; q++) S[p][q] += phi[p] * phi[q];
                }
            }
        }
        for (int i = 0; i < n; i++) th[i] = (fa_real)smp.theta[i];
        if (in == FA_LIN_NOISE) th[n - 1] += (fa_real)u;
        if (j % ratio == 0) {
            fa_traj_sample p;
            memset(&p, 0, sizeof p);
            p.pos = in == FA_LIN_REF ? (fa_real)u : FA_R(0.0);
            theta_mr = fa_outer_step(&k->outer, &os, &p, th) + (in == FA_LIN_MOTOR_DIST ? u : 0.0);
        }
        double i = fa_inner_loop_step(&k->inner, &is, (fa_real)theta_mr, (fa_real)smp.theta_m, th);
        if (in == FA_LIN_FRICTION) {   /* the torque of the period this command is applied in */
            long ja = j + sim.delay;
            i -= amp * sin(w * (double)((ja / ratio) * ratio) * T) / arm->motor.K;
        }
        fa_sim_step(&sim, i);
    }
    fa_sim_free(&sim);
    free(k);
    gsl_matrix_view A = gsl_matrix_view_array(&S[0][0], 3, 3);
    gsl_vector_view b = gsl_vector_view_array(r, 3);
    gsl_vector *x = gsl_vector_alloc(3);
    gsl_permutation *pm = gsl_permutation_alloc(3);
    int sg;
    gsl_linalg_LU_decomp(&A.matrix, pm, &sg);
    gsl_linalg_LU_solve(&A.matrix, pm, &b.vector, x);
    double complex H = (gsl_vector_get(x, 0) + I * gsl_vector_get(x, 1)) / amp;
    gsl_vector_free(x);
    gsl_permutation_free(pm);
    return H;
}

static void load_linear(fa_config *c, const char *path, const char *extra)
{
    const char *sets[N_LINEAR + 1];
    for (int i = 0; i < N_LINEAR; i++) sets[i] = LINEAR[i];
    sets[N_LINEAR] = extra;
    fa_test_load(c, path, sets, N_LINEAR + (extra != NULL));
}

START_TEST(curves_match_the_simulator)
{
    static const struct { const char *cfg, *extra; } cases[] = {
        {"data/two_mass_scheme1.ini", NULL},
        {"data/two_mass_scheme3.ini", NULL},           /* outer period = 2 inner periods */
        {"data/single_mass_scheme2.ini", NULL},
    };
    static const int inputs[] = {FA_LIN_REF, FA_LIN_MOTOR_DIST, FA_LIN_FRICTION, FA_LIN_NOISE};
    static const double freqs[] = {2.0, 9.0, 45.0};
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_ss *io = malloc(sizeof *io);
    char err[1024];
    for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ci++) {
        fa_arm arm;
        load_linear(c, cases[ci].cfg, cases[ci].extra);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_loop_model_closed_io(c, &arm, ctl, 0, io, err, sizeof err) == 0, "%s", err);
        for (size_t k = 0; k < sizeof inputs / sizeof inputs[0]; k++)
            for (size_t f = 0; f < sizeof freqs / sizeof freqs[0]; f++) {
                double complex H[FA_LOUT_N * FA_LIN_N_IN];
                ck_assert_int_eq(fa_loop_ss_freq(io, freqs[f], H), 0);
                double complex hm = H[FA_LOUT_TIP * FA_LIN_N_IN + inputs[k]];
                double complex hs = sim_response(c, &arm, ctl, inputs[k], freqs[f]);
                ck_assert_msg(cabs(hm - hs) <= 1e-4 * cabs(hm) + 1e-7,
                              "%s input %d at %g rad/s: model %.8g%+.8gj, simulated %.8g%+.8gj", cases[ci].cfg, inputs[k],
                              freqs[f], creal(hm), cimag(hm), creal(hs), cimag(hs));
            }
    }
    free(c);
    free(ctl);
    free(io);
}
END_TEST


static double complex sos_at(const fa_sos_coeffs *c, double complex z)
{
    double complex v = c->gain, zi = 1.0 / z;
    for (int k = 0; k < c->n_sections; k++) {
        const fa_biquad_coeffs *q = &c->sec[k];
        v *= (q->b0 + q->b1 * zi + q->b2 * zi * zi) / (1.0 + q->a1 * zi + q->a2 * zi * zi);
    }
    return v;
}

static double complex scheme1_at(const fa_scheme1_coeffs *r, double complex z)
{
    if (r->kind == FA_R_SOS) return sos_at(&r->r, z);
    const fa_pid_coeffs *p = &r->pid;
    double complex zi = 1.0 / z;
    return p->kp + p->ki_T / (1.0 - zi) + p->d_b * (1.0 - zi) / (1.0 - p->d_a * zi);
}

/* margins read off the θmr loop gain = the loop model's (spectral radius with a gain or a
 * phase at the break), on every shipped tip config */
START_TEST(curve_margins_match_the_model)
{
    static const char *const cfgs[] = {"single_mass_scheme1.ini", "single_mass_scheme2.ini", "two_mass_scheme1.ini",
                                       "two_mass_scheme2.ini", "two_mass_scheme3.ini"};
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_ss *ss = malloc(sizeof *ss);
    fa_loop_model *m = malloc(sizeof *m);
    enum { NG = 4000 };
    static double w[NG];
    static double complex L[NG];
    char err[1024], path[256];
    for (size_t i = 0; i < sizeof cfgs / sizeof cfgs[0]; i++) {
        fa_arm arm;
        snprintf(path, sizeof path, "data/%s", cfgs[i]);
        fa_test_load(c, path, NULL, 0);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_loop_model_cut(c, &arm, ctl, FA_BREAK_THETA_MR, 0, ss, err, sizeof err) == 0, "%s", err);
        for (int k = 0; k < NG; k++) {
            w[k] = 0.05 * pow((M_PI / ss->T * 0.9999) / 0.05, (double)k / (NG - 1));
            ck_assert_int_eq(fa_an_loop_gain(ss, w[k], &L[k]), 0);
        }
        fa_an_margins mg;
        fa_an_margins_from_curve(w, L, NG, &mg);
        const fa_loop_margins *g = &m->margins[FA_BREAK_THETA_MR];
        double up = isfinite(g->gm_up) ? 20.0 * log10(g->gm_up) : INFINITY;
        double dn = g->gm_down > 0.0 ? -20.0 * log10(g->gm_down) : INFINITY;
        double model_gm = fmin(up, dn);
        ck_assert_msg(fabs(fabs(mg.gm_db) - model_gm) < 0.05, "%s: gain margin %.4f dB from the curve, %.4f dB by the model",
                      cfgs[i], mg.gm_db, model_gm);
        if (g->pm_deg < 180.0)
            ck_assert_msg(fabs(mg.pm_deg - g->pm_deg) < 0.3, "%s: phase margin %.3f° from the curve, %.3f° by the model",
                          cfgs[i], mg.pm_deg, g->pm_deg);
    }
    /* the inner break: the motor-step configs run the inner loop alone (the tip clamped), and
     * the model's margins at the current are then those of that SISO loop */
    static const char *const steps[] = {"single_mass_motor_step.ini", "two_mass_motor_step.ini"};
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++) {
        fa_arm arm;
        snprintf(path, sizeof path, "data/%s", steps[i]);
        fa_test_load(c, path, NULL, 0);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_loop_model_cut(c, &arm, ctl, FA_BREAK_CURRENT, 1, ss, err, sizeof err) == 0, "%s", err);
        ck_assert_int_eq(ss->nu, 1);
        for (int k = 0; k < NG; k++) {
            w[k] = 0.05 * pow((M_PI / ss->T * 0.9999) / 0.05, (double)k / (NG - 1));
            ck_assert_int_eq(fa_an_loop_gain(ss, w[k], &L[k]), 0);
        }
        fa_an_margins mg;
        fa_an_margins_from_curve(w, L, NG, &mg);
        const fa_loop_margins *g = &m->margins[FA_BREAK_CURRENT];
        ck_assert(g->valid);
        double up = isfinite(g->gm_up) ? 20.0 * log10(g->gm_up) : INFINITY;
        double dn = g->gm_down > 0.0 ? -20.0 * log10(g->gm_down) : INFINITY;
        ck_assert_msg(fabs(fabs(mg.gm_db) - fmin(up, dn)) < 0.05, "%s: inner gain margin %.4f dB from the curve, %.4f dB by the model",
                      steps[i], mg.gm_db, fmin(up, dn));
        if (g->pm_deg < 180.0)
            ck_assert_msg(fabs(mg.pm_deg - g->pm_deg) < 0.3, "%s: inner phase margin %.3f° from the curve, %.3f° by the model",
                          steps[i], mg.pm_deg, g->pm_deg);
    }
    free(c);
    free(ctl);
    free(ss);
    free(m);
}
END_TEST

/* eq. 10: the nested loop's signal-to-noise ratio is |R(z) a(z)| (scheme 1 at one period);
 * eq. 12: the standard loop's is k_c1 at every frequency */
START_TEST(signal_to_noise_ratios)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_ss *io = malloc(sizeof *io);
    fa_an_standard *st = malloc(sizeof *st);
    char err[1024];
    static const char *const cfgs[] = {"data/two_mass_scheme1.ini", "data/single_mass_scheme1.ini"};
    for (int ci = 0; ci < 2; ci++) {
        fa_arm arm;
        fa_test_load(c, cfgs[ci], NULL, 0);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_int_eq(ctl->outer_ratio, 1);
        ck_assert_msg(fa_loop_model_closed_io(c, &arm, ctl, 0, io, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_an_standard_design(c, &arm, 8.0, st, err, sizeof err) == 0, "%s", err);
        double slow = INFINITY;
        for (int i = 0; i < st->nx; i++) {
            slow = fmin(slow, cabs(st->poles[i]));
            ck_assert(creal(st->poles[i]) < 0.0);
        }
        ck_assert_msg(fabs(slow - 8.0) < 1e-3, "standard loop's slowest pole %g rad/s, asked 8", slow);
        for (double w = 0.3; w < 300.0; w *= 3.7) {
            double complex H[FA_LOUT_N * FA_LIN_N_IN], z = cexp(I * w * io->T);
            ck_assert_int_eq(fa_loop_ss_freq(io, w, H), 0);
            double snr = cabs(H[FA_LIN_REF] / (H[FA_LIN_FRICTION] * arm.motor.K));
            double ra = cabs(scheme1_at(&ctl->outer.scheme1, z) * sos_at(&ctl->inner.a, z));
            ck_assert_msg(fabs(snr - ra) < 1e-6 * ra, "%s at %g rad/s: SNR %.9g, |R a| %.9g", cfgs[ci], w, snr, ra);
            double complex r, e;
            fa_an_standard_eval(st, w, &r, &e);
            ck_assert(fabs(cabs(r / e) - fabs(st->kc1)) < 1e-9 * fabs(st->kc1));
        }
    }
    free(c);
    free(ctl);
    free(io);
    free(st);
}
END_TEST

static int has_pole(const double complex *p, int n, double complex q, double tol)
{
    for (int i = 0; i < n; i++)
        if (cabs(p[i] - q) < tol) return 1;
    return 0;
}

/* §7.4.2 on the paper's two-mass arm: the controllers, and the ranking of §7.4 */
START_TEST(section7_two_mass_paper)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_an_seven *s = malloc(sizeof *s);
    char err[1024];
    fa_arm arm;
    fa_test_load(c, "data/two_mass_scheme1.ini", NULL, 0);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(fa_an_seven_design(c, &arm, ctl, s, err, sizeof err) == 0, "%s", err);
    /* Λ (eq. 71 / §7.4.2): the LQR of PAPER-NOTES, poles -3.79 ± j7.375, -6.61 ± j40.506 */
    static const double lam[4] = {0.4428055, 0.5571945, 0.0533503, 0.1828296};
    for (int i = 0; i < 4; i++) ck_assert_msg(fabs(s->lambda[i] - lam[i]) < 2e-6, "Λ%d = %.8g", i, s->lambda[i]);
    ck_assert(cabs(s->dom - (-3.78957 + 7.37492 * I)) < 1e-4);
    /* R1 = -0.457438 (s^2 - 6.58135 s + 23.45615)/(s + 35.683) with poles -6.61 ± j23.35 */
    ck_assert_int_eq(s->R1.num.deg, 2);
    ck_assert_int_eq(s->R1.den.deg, 1);
    double k = s->R1.num.c[2] / s->R1.den.c[1];
    ck_assert_msg(fabs(k + 0.457438) < 2e-4, "R1 gain %.7g", k);
    ck_assert_msg(fabs(s->R1.num.c[1] / s->R1.num.c[2] + 6.58135) < 5e-3, "R1 s coefficient %.7g", s->R1.num.c[1] / s->R1.num.c[2]);
    ck_assert_msg(fabs(s->R1.num.c[0] / s->R1.num.c[2] - 23.45615) < 1e-2, "R1 constant %.7g", s->R1.num.c[0] / s->R1.num.c[2]);
    ck_assert(fabs(s->R1.den.c[0] / s->R1.den.c[1] - 35.683342) < 1e-5);
    ck_assert(has_pole(s->poles[0], s->np[0], -6.61 + 23.35 * I, 0.01));
    ck_assert(has_pole(s->poles[0], s->np[0], s->dom, 1e-6));
    /* R2 = 7.5226 (s + 7.21292): dominant pair, fixed poles ±j41.02 */
    double r21 = s->R2.num.c[1] / s->R2.den.c[0];
    ck_assert_msg(fabs(r21 - 7.5226) < 0.02 && fabs(s->R2.num.c[0] / s->R2.num.c[1] - 7.21292) < 0.03, "R2 = %.6g (s + %.6g)",
                  r21, s->R2.num.c[0] / s->R2.num.c[1]);
    ck_assert(has_pole(s->poles[1], s->np[1], 41.019 * I, 0.01));
    ck_assert(has_pole(s->poles[1], s->np[1], s->dom, 1e-6));
    /* §7.4.2.1: scheme 2 better than 1 at low and medium frequencies, worse at high ones
     * (ρ21 -> 1/(1 - r21/αz)); scheme 3 better than 1 at low frequencies and about the
     * same at high ones; scheme 3 better than 2 at all frequencies */
    for (double w = 0.2; w < 2000.0; w *= 1.07) {
        fa_an_seven_point p;
        fa_an_seven_eval(s, w, &p);
        if (w < 20.0) {
            ck_assert_msg(cabs(p.rho21) < 1.0, "|ρ21(%g)| = %g", w, cabs(p.rho21));
            ck_assert_msg(cabs(p.rho31) < 1.0, "|ρ31(%g)| = %g", w, cabs(p.rho31));
            ck_assert_msg(cabs(p.lam31) < 1.0, "|λ31(%g)| = %g", w, cabs(p.lam31));   /* §7.4.2.3 */
            if (w < 10.0) ck_assert_msg(cabs(p.lam32) < 1.0, "|λ32(%g)| = %g", w, cabs(p.lam32));
        }
        if (w > 200.0) {
            ck_assert_msg(cabs(p.rho21) > 1.0, "|ρ21(%g)| = %g", w, cabs(p.rho21));
            ck_assert_msg(fabs(cabs(p.rho31) - 1.0) < 0.05, "|ρ31(%g)| = %g", w, cabs(p.rho31));
            ck_assert_msg(cabs(p.lam32) < 1.0, "|λ32(%g)| = %g", w, cabs(p.lam32));
        }
        ck_assert_msg(cabs(p.rho32) < 1.0, "|ρ32(%g)| = %g", w, cabs(p.rho32));
        /* eq. 89 and eq. 94, numerically */
        ck_assert(cabs(p.tau21 - p.rho21) < 1e-5 * cabs(p.rho21));
        ck_assert(cabs(p.tau31 - p.rho31) < 1e-5 * cabs(p.rho31));
        ck_assert(cabs(p.tau32 - p.rho32) < 1e-5 * cabs(p.rho32));
        ck_assert_msg(cabs(p.lam21 - p.rho21) < 3e-4 * cabs(p.rho21), "λ21 %g, ρ21 %g at %g", cabs(p.lam21), cabs(p.rho21), w);
    }
    fa_an_seven_point hi;
    fa_an_seven_eval(s, 1e5, &hi);
    ck_assert_msg(fabs(cabs(hi.rho21) - 1.0 / (1.0 - r21 / 35.683342)) < 1e-3, "ρ21(∞) %g", cabs(hi.rho21));
    free(c);
    free(ctl);
    free(s);
}
END_TEST

/* §7.4.1: one mode: schemes 1 and 2 with the same poles give ρ21 = λ21 = 1; the open-loop
 * τ21 is 1/(1 - g_1) (1 - ω1^2/ω^2 undamped, Fig. 57) */
START_TEST(section7_single_mass)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_an_seven *s = malloc(sizeof *s);
    char err[1024];
    for (int damped = 0; damped < 2; damped++) {
        fa_arm arm;
        const char *set = "beam.tip_damping=0";
        fa_test_load(c, "data/single_mass_scheme1.ini", damped ? NULL : &set, damped ? 0 : 1);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_an_seven_design(c, &arm, ctl, s, err, sizeof err) == 0, "%s", err);
        double w1sq = -arm.beam.A[0][0] / arm.beam.M[0][0], d = arm.beam.tip_damping;
        for (double w = 0.5; w < 500.0; w *= 1.3) {
            fa_an_seven_point p;
            fa_an_seven_eval(s, w, &p);
            ck_assert_msg(cabs(p.rho21 - 1.0) < 1e-8, "ρ21(%g) = %g%+gj", w, creal(p.rho21), cimag(p.rho21));
            ck_assert(cabs(p.lam21 - 1.0) < 1e-5);
            ck_assert(cabs(p.tau21 - 1.0) < 1e-5);
            double complex x = I * w, open = (x * x + d * x + w1sq) / (x * x + d * x);
            ck_assert_msg(cabs(p.tau21_open - open) < 1e-6 * cabs(open), "open-loop τ21(%g)", w);
            if (!damped) ck_assert(fabs(creal(open) - (1.0 - w1sq / (w * w))) < 1e-9 * cabs(open));
        }
    }
    free(c);
    free(ctl);
    free(s);
}
END_TEST

/* Random arms (1-6 masses, chains and dense couplings): the §7 designs put the dominant
 * pair where asked; τ = ρ and λ21 = ρ21 hold numerically */
START_TEST(section7_random_arms)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 77);
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_an_seven *s = malloc(sizeof *s);
    char err[1024];
    int done = 0;
    fa_test_load(c, "data/two_mass_scheme1.ini", NULL, 0);
    memset(ctl, 0, sizeof *ctl);
    ctl->outer.scheme = 1;
    for (int trial = 0; trial < 30; trial++) {
        int n = 1 + (int)gsl_rng_uniform_int(r, 6);
        fa_arm arm;
        fa_config_arm(c, &arm);
        double K[FA_MAX_MASSES + 1][FA_MAX_MASSES + 1] = {{0}};
        memset(&arm.beam, 0, sizeof arm.beam);
        arm.beam.n = n;
        for (int i = 0; i <= n; i++)
            for (int j = i + 1; j <= n; j++) {
                if (trial % 2 && j != i + 1) continue;
                double kk = (j == i + 1 ? 2.0 : 0.3) * (0.5 + gsl_rng_uniform(r));
                K[i][j] -= kk; K[j][i] -= kk; K[i][i] += kk; K[j][j] += kk;
            }
        for (int i = 0; i < n; i++) {
            arm.beam.M[i][i] = 0.02 + 0.2 * gsl_rng_uniform(r);
            arm.beam.B[i] = -K[i + 1][0];
            for (int j = 0; j < n; j++) arm.beam.A[i][j] = -K[i + 1][j + 1];
        }
        if (fa_an_seven_design(c, &arm, ctl, s, err, sizeof err)) continue;   /* e.g. no stable scheme 1 */
        done++;
        ck_assert(has_pole(s->poles[0], s->np[0], s->dom, 1e-6 * cabs(s->dom)));
        ck_assert(has_pole(s->poles[1], s->np[1], s->dom, 1e-6 * cabs(s->dom)));
        for (double w = 0.1; w < 1000.0; w *= 2.9) {
            fa_an_seven_point p;
            fa_an_seven_eval(s, w, &p);
            ck_assert_msg(cabs(p.tau21 - p.rho21) < 1e-4 * cabs(p.rho21) && cabs(p.tau31 - p.rho31) < 1e-4 * cabs(p.rho31),
                          "n = %d, ω = %g: τ != ρ", n, w);
            ck_assert_msg(cabs(p.lam21 - p.rho21) < 1e-3 * cabs(p.rho21), "n = %d, ω = %g: λ21 %g, ρ21 %g", n, w,
                          cabs(p.lam21), cabs(p.rho21));
        }
    }
    ck_assert_msg(done >= 10, "only %d of 30 random arms designed", done);
    gsl_rng_free(r);
    free(c);
    free(ctl);
    free(s);
}
END_TEST

/* Random arms (1-4 masses, non-minimum-phase tips, exact decoupling, scheme 3 by LQR at 3
 * or 6 ms, as test_loop_model's): where the loop as it runs is stable and fades fast enough
 * for the fit, every curve matches the simulated sine response at two frequencies. */
START_TEST(random_arms_curves_match_the_simulator)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *m = malloc(sizeof *m);
    fa_loop_ss *io = malloc(sizeof *io);
    char err[1024];
    int done = 0;
    static const int inputs[] = {FA_LIN_REF, FA_LIN_MOTOR_DIST, FA_LIN_FRICTION, FA_LIN_NOISE};
    for (unsigned seed = 1; seed <= 80 && done < 6; seed++) {
        gsl_rng_set(r, seed);
        int n = 1 + (int)(seed % 4);
        fa_test_chain_text txt;
        const char *sets[N_LINEAR + 12];
        int ns = 0;
        for (int i = 0; i < N_LINEAR; i++) sets[ns++] = LINEAR[i];
        ns += fa_test_random_chain(r, n, seed % 2, &txt, sets + ns);
        sets[ns++] = "inner.decoupling=exact"; sets[ns++] = "scheme.allow_unstable=true";
        fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns);
        fa_arm arm;
        fa_config_arm(c, &arm);
        if (fa_controllers_build(c, &arm, ctl, err, sizeof err)) continue;
        ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s", err);
        if (log(m->rho) / m->T_outer > -1.6) continue;   /* unstable, or too slow to fade before the fit */
        ck_assert_msg(fa_loop_model_closed_io(c, &arm, ctl, 0, io, err, sizeof err) == 0, "%s", err);
        double freqs[2] = {1.3, 17.0};
        for (size_t k = 0; k < sizeof inputs / sizeof inputs[0]; k++)
            for (int f = 0; f < 2; f++) {
                double complex H[FA_LOUT_N * FA_LIN_N_IN];
                ck_assert_int_eq(fa_loop_ss_freq(io, freqs[f], H), 0);
                double complex hm = H[FA_LOUT_TIP * FA_LIN_N_IN + inputs[k]];
                double complex hs = sim_response(c, &arm, ctl, inputs[k], freqs[f]);
                ck_assert_msg(cabs(hm - hs) <= 1e-4 * cabs(hm) + 1e-7, "seed %u (%d masses) input %d at %g rad/s: model %.8g%+.8gj, simulated %.8g%+.8gj",
                              seed, n, inputs[k], freqs[f], creal(hm), cimag(hm), creal(hs), cimag(hs));
            }
        done++;
    }
    ck_assert_msg(done >= 4, "only %d random arms compared", done);
    printf("random arms: %d compared against the simulator\n", done);
    gsl_rng_free(r);
    free(c);
    free(ctl);
    free(m);
    free(io);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("analysis");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, curves_match_the_simulator);
    tcase_add_test(tc, random_arms_curves_match_the_simulator);
    tcase_add_test(tc, curve_margins_match_the_model);
    tcase_add_test(tc, signal_to_noise_ratios);
    tcase_add_test(tc, section7_two_mass_paper);
    tcase_add_test(tc, section7_single_mass);
    tcase_add_test(tc, section7_random_arms);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

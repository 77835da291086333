/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_loop_model.c - the linear model of the loop as it runs (src/analysis/loop_model.h)
 * against the simulator: on linear configs (no friction, no clamps, no noise) the decay or
 * growth rate fitted from a simulated trace equals ln|z_max|/T of the model's dominant
 * eigenvalue; the gain margin at the current, applied as a scaled motor torque constant in
 * the simulated plant only, separates decay from growth; the refusal names the eigenvalue. */
#include <check.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/loop_model.h"
#include "config/config.h"
#include "run/run.h"
#include "sim/sim.h"
#include "support_run.h"

#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_rng.h>

static const char *const LINEAR[] = {
    "friction.coulomb=0",          "friction.coulomb_pos=0",  "friction.coulomb_neg=0", "inner.coulomb_comp=0",
    "inner.coulomb_comp_pos=0",    "inner.coulomb_comp_neg=0", "motor.current_limit=1e15", "inner.current_limit=1e15",
    "sensors.encoder_cpr=0",       "sensors.tip_noise_std=0", "experiment.tip_disturbance=0.01",
    "experiment.tip_disturbance_time=0.05", "sim.duration=9", "trajectory.start=0", "trajectory.end=0",
    "scheme.out_min=-1e12", "scheme.out_max=1e12",
};
#define N_LINEAR (int)(sizeof LINEAR / sizeof LINEAR[0])

/* Simulate the config with the plant's torque constant scaled by k_scale (the controllers
 * keep the nominal one): that is a gain k_scale at the current break.  Returns the
 * growth rate [1/s] fitted from the RMS of θm over [t1, t1 + W] and [t2, t2 + W]. */
static double simulated_rate(const fa_config *c, const fa_controllers *ctl, double k_scale, double t1, double t2, double W)
{
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts so;
    char err[256];
    fa_config_arm(c, &arm);
    arm.motor.K *= k_scale;
    fa_config_sim_opts(c, &so);
    ck_assert_msg(fa_sim_init(&sim, &arm, &so, err, sizeof err) == 0, "%s", err);
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_runner *r = malloc(sizeof *r);
    fa_sample smp;
    fa_trace_row row;
    long steps = fa_config_samples(c);
    double e1 = 0.0, e2 = 0.0;
    long n1 = 0, n2 = 0;
    for (long k = 0; k < steps; k++) {
        ck_assert_int_eq(io.read(io.ctx, &smp), 0);
        if (k == 0) fa_runner_init(r, c, ctl, &smp);
        double i = fa_runner_step(r, &smp, &row);
        double t = k * c->inner_period, v = smp.theta_m;
        if (t >= t1 && t < t1 + W) { e1 += v * v; n1++; }
        if (t >= t2 && t < t2 + W) { e2 += v * v; n2++; }
        ck_assert_int_eq(io.command(io.ctx, i), 0);
    }
    free(r);
    fa_sim_free(&sim);
    ck_assert(n1 > 0 && n2 > 0 && e1 > 0.0);
    return 0.5 * log((e2 / n2) / (e1 / n1)) / (t2 - t1);
}

static void load_linear(fa_config *c, const char *path)
{
    fa_test_load(c, path, LINEAR, N_LINEAR);
}

/* Every shipped tip-trajectory config: the fitted decay rate is the dominant eigenvalue's. */
START_TEST(decay_rate_matches_dominant_eigenvalue)
{
    static const char *const cfgs[] = {"single_mass_scheme1.ini", "single_mass_scheme2.ini", "two_mass_scheme1.ini",
                                       "two_mass_scheme2.ini", "two_mass_scheme3.ini"};
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *m = malloc(sizeof *m);
    char err[1024], path[256];
    for (size_t i = 0; i < sizeof cfgs / sizeof cfgs[0]; i++) {
        fa_arm arm;
        snprintf(path, sizeof path, "data/%s", cfgs[i]);
        load_linear(c, path);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s", err);
        double want = log(m->rho) / m->T_outer;
        double got = simulated_rate(c, ctl, 1.0, 3.0, 6.5, 2.0);
        printf("%s: |z| %.6f -> %.4f 1/s, simulated %.4f 1/s\n", cfgs[i], m->rho, want, got);
        ck_assert_msg(fabs(got - want) <= 0.08 * fabs(want) + 0.05, "%s: model %.4f, simulation %.4f", cfgs[i], want, got);
    }
    free(c);
    free(ctl);
    free(m);
}
END_TEST

/* The gain margin at the current break: the model's loop at that gain has an eigenvalue on
 * the unit circle, and the simulator decays 10 % below it and grows 10 % above it, at the
 * rate the model gives there. */
START_TEST(gain_margin_brute_force)
{
    static const char *const cfgs[] = {"single_mass_scheme1.ini", "two_mass_scheme3.ini"};
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *m = malloc(sizeof *m);
    char err[1024], path[256];
    for (size_t i = 0; i < sizeof cfgs / sizeof cfgs[0]; i++) {
        fa_arm arm;
        snprintf(path, sizeof path, "data/%s", cfgs[i]);
        load_linear(c, path);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s", err);
        for (int b = 0; b < FA_N_BREAKS; b++) {
            const fa_loop_margins *g = &m->margins[b];
            ck_assert(g->valid);
            ck_assert(isfinite(g->gm_up) && g->gm_up > 1.0);
            double r = fa_loop_model_rho_at_gain(c, &arm, ctl, b, g->gm_up);
            ck_assert_msg(fabs(r - 1.0) < 1e-6, "%s break %d: rho at the margin %.9f", cfgs[i], b, r);
            ck_assert(fa_loop_model_rho_at_gain(c, &arm, ctl, b, 0.99 * g->gm_up) < 1.0);
            ck_assert(fa_loop_model_rho_at_gain(c, &arm, ctl, b, 1.01 * g->gm_up) > 1.0);
            ck_assert(g->pm_deg > 0.0 && g->pm_deg < 180.0);
            ck_assert(g->ms >= 1.0);
        }
        /* the simulator at ±10 % around the current-break margin */
        double gm = m->margins[FA_BREAK_CURRENT].gm_up;
        for (int s = -1; s <= 1; s += 2) {
            double k = gm * (1.0 + 0.1 * s);
            double want = log(fa_loop_model_rho_at_gain(c, &arm, ctl, FA_BREAK_CURRENT, k)) / m->T_outer;
            double got = simulated_rate(c, ctl, k, 1.0, 1.6, 0.3);
            printf("%s at %.3f x K: model %.3f 1/s, simulated %.3f 1/s\n", cfgs[i], k, want, got);
            ck_assert_msg(s < 0 ? got < 0.0 : got > 0.0, "%s: %g", cfgs[i], got);
            /* above the margin the growing mode dominates at once: its rate is the model's */
            if (s > 0) ck_assert_msg(fabs(got - want) <= 0.1 * fabs(want) + 0.5, "%s: model %.3f, sim %.3f", cfgs[i], want, got);
        }
    }
    free(c);
    free(ctl);
    free(m);
}
END_TEST

/* The margins by the brute-force scan (independent of src/analysis): the spectral radius of
 * Φo + g Γo (I - g Do)^-1 Co from fa_loop_model_cut, a complex g through the real form
 * [[Re, -Im], [Im, Re]]; the gain up from 1 in steps of REF_STEP to 1e3 and down to 1e-3,
 * the phase in REF_DEG steps to 180°, each first crossing bisected to the last bit. */
#define REF_STEP 1.03
#define REF_DEG 0.5
static double ref_rho(const fa_loop_ss *s, double complex g)
{
    int nz = s->nz, m = s->nu, real = cimag(g) == 0.0, N = real ? nz : 2 * nz;
    static double complex K[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE];
    for (int c = 0; c < m; c++)
        for (int r = 0; r < m; r++) {
            double complex v = r == c ? 1.0 : 0.0;
            for (int k = 0; k < r; k++) v += g * s->D[r * m + k] * K[k * m + c];
            K[r * m + c] = v;
        }
    for (int i = 0; i < m * m; i++) K[i] *= g;
    gsl_matrix *R = gsl_matrix_alloc((size_t)N, (size_t)N);
    gsl_vector_complex *e = gsl_vector_complex_alloc((size_t)N);
    gsl_eigen_nonsymm_workspace *w = gsl_eigen_nonsymm_alloc((size_t)N);
    for (int i = 0; i < nz; i++)
        for (int j = 0; j < nz; j++) {
            double complex v = s->A[i * nz + j];
            for (int r = 0; r < m; r++)
                for (int c = 0; c < m; c++) v += s->B[i * m + r] * K[r * m + c] * s->C[c * nz + j];
            gsl_matrix_set(R, (size_t)i, (size_t)j, creal(v));
            if (!real) {
                gsl_matrix_set(R, (size_t)i, (size_t)(nz + j), -cimag(v));
                gsl_matrix_set(R, (size_t)(nz + i), (size_t)j, cimag(v));
                gsl_matrix_set(R, (size_t)(nz + i), (size_t)(nz + j), creal(v));
            }
        }
    ck_assert_int_eq(gsl_eigen_nonsymm(R, e, w), 0);
    double r = 0.0;
    for (int i = 0; i < N; i++) r = fmax(r, gsl_complex_abs(gsl_vector_complex_get(e, (size_t)i)));
    gsl_matrix_free(R);
    gsl_vector_complex_free(e);
    gsl_eigen_nonsymm_free(w);
    return r;
}

static double ref_gain(const fa_loop_ss *s, double step, double g_end)
{
    for (double g = 1.0, gn; step > 1.0 ? g < g_end : g > g_end; g = gn) {
        gn = step > 1.0 ? fmin(g * step, g_end) : fmax(g * step, g_end);   /* none beyond g_end */
        if (ref_rho(s, gn) < 1.0) continue;
        double a = log(g), c = log(gn);
        for (int it = 0; it < 60; it++) {
            double mid = 0.5 * (a + c);
            if (ref_rho(s, exp(mid)) >= 1.0) c = mid; else a = mid;
        }
        return exp(0.5 * (a + c));
    }
    return step > 1.0 ? INFINITY : 0.0;
}

static double ref_phase(const fa_loop_ss *s)
{
    for (double d = REF_DEG; d <= 180.0 + 1e-9; d += REF_DEG) {
        if (ref_rho(s, cexp(I * d * M_PI / 180.0)) < 1.0) continue;
        double a = d - REF_DEG, c = d;
        for (int it = 0; it < 45; it++) {
            double mid = 0.5 * (a + c);
            if (ref_rho(s, cexp(I * mid * M_PI / 180.0)) >= 1.0) c = mid; else a = mid;
        }
        return 0.5 * (a + c);
    }
    return 180.0;
}

/* The peak sensitivity over the model's grid (400 frequencies, log-spaced from 1e-4 of the
 * Nyquist frequency to it): σ_min(I - T) from T = fa_loop_ss_freq (a complex LU per
 * frequency) and the eigenvalues of (I - T)^H (I - T); the value at omega into *at. */
static double ref_ms(const fa_loop_ss *s, double omega, double *at)
{
    int m = s->nu;
    double best = 0.0, wn = M_PI / s->T;
    *at = NAN;
    gsl_matrix_complex *S = gsl_matrix_complex_alloc((size_t)m, (size_t)m);
    gsl_vector *ev = gsl_vector_alloc((size_t)m);
    gsl_eigen_herm_workspace *hw = gsl_eigen_herm_alloc((size_t)m);
    for (int k = 0; k < 400; k++) {
        double w = wn * pow(10.0, -4.0 * (1.0 - k / 399.0));
        static double complex H[FA_LOOP_SS_MAX_IO * FA_LOOP_SS_MAX_IO];
        ck_assert_int_eq(fa_loop_ss_freq(s, w, H), 0);
        for (int r = 0; r < m; r++)
            for (int c = 0; c < m; c++) {
                double complex v = 0.0;
                for (int q = 0; q < m; q++) v += conj((q == r) - H[q * m + r]) * ((q == c) - H[q * m + c]);
                gsl_matrix_complex_set(S, (size_t)r, (size_t)c, gsl_complex_rect(creal(v), cimag(v)));
            }
        ck_assert_int_eq(gsl_eigen_herm(S, ev, hw), 0);
        double ms = 1.0 / sqrt(gsl_vector_min(ev));
        best = fmax(best, ms);
        if (w == omega) *at = ms;
    }
    gsl_matrix_complex_free(S);
    gsl_vector_free(ev);
    gsl_eigen_herm_free(hw);
    return best;
}

/* The model's margins at every break of the loaded config against the brute-force scan:
 * the gain margins to 1e-6 relative (or both none), the phase margin to 1e-4°, the peak
 * sensitivity on its grid to 1e-9 (worst in ms_err).  Counts the
 * conditionally stable breaks (a gain margin down) in *n_down; returns the breaks compared. */
static double ms_err;
static int margins_vs_scan(const fa_config *c, const char *name, int *n_down)
{
    fa_arm arm;
    static fa_controllers ctl;
    static fa_loop_model m;
    static fa_loop_ss ss;
    char err[1024];
    int done = 0;
    fa_config_arm(c, &arm);
    if (fa_controllers_build(c, &arm, &ctl, err, sizeof err)) { printf("%s: %s\n", name, err); return 0; }
    ck_assert_msg(fa_loop_model_build(c, &arm, &ctl, &m, err, sizeof err) == 0, "%s: %s", name, err);
    for (int b = 0; b < FA_N_BREAKS; b++) {
        const fa_loop_margins *g = &m.margins[b];
        if (!g->valid) continue;
        ck_assert_msg(fa_loop_model_cut(c, &arm, &ctl, b, 0, &ss, err, sizeof err) == 0, "%s: %s", name, err);
        if (ref_rho(&ss, 1.0) >= 1.0) {
            printf("%s break %d: unstable as it runs (spectral radius %.6f): no margins\n", name, b, ref_rho(&ss, 1.0));
            /* unstable as it runs: no margin */
            ck_assert_msg(g->gm_up == 1.0 && g->gm_down == 1.0 && g->pm_deg == 0.0, "%s break %d: unstable loop, margins %g %g %g",
                          name, b, g->gm_up, g->gm_down, g->pm_deg);
            continue;
        }
        double up = ref_gain(&ss, REF_STEP, 1e3), dn = ref_gain(&ss, 1.0 / REF_STEP, 1e-3), pm = ref_phase(&ss);
        printf("%s break %d (%d states, %d signals): gain x%.12g (scan %.12g), x%.12g down (scan %.12g), phase %.9f° (scan %.9f°)\n",
               name, b, ss.nz, ss.nu, g->gm_up, up, g->gm_down, dn, g->pm_deg, pm);
        if (isinf(up)) ck_assert_msg(isinf(g->gm_up), "%s break %d: gain up %.9g, the scan finds none", name, b, g->gm_up);
        else ck_assert_msg(fabs(g->gm_up / up - 1.0) < 1e-6, "%s break %d: gain up %.12g, scan %.12g", name, b, g->gm_up, up);
        if (dn == 0.0) ck_assert_msg(g->gm_down == 0.0, "%s break %d: gain down %.9g, the scan finds none", name, b, g->gm_down);
        else ck_assert_msg(fabs(g->gm_down / dn - 1.0) < 1e-6, "%s break %d: gain down %.12g, scan %.12g", name, b, g->gm_down, dn);
        ck_assert_msg(fabs(g->pm_deg - pm) < 1e-4, "%s break %d: phase %.9f°, scan %.9f°", name, b, g->pm_deg, pm);
        double at, ms = ref_ms(&ss, g->ms_omega, &at);
        ck_assert_msg(fabs(g->ms / ms - 1.0) < 1e-9 && fabs(at / ms - 1.0) < 1e-9, "%s break %d: peak sensitivity %.12g at %g rad/s, "
                      "by LU %.12g (%.12g there)", name, b, g->ms, g->ms_omega, ms, at);
        ms_err = fmax(ms_err, fabs(g->ms / ms - 1.0));
        if (dn > 0.0) (*n_down)++;
        done++;
    }
    return done;
}

/* The margins against the brute-force scan on every shipped config and on random arms of
 * 1 to 6 masses (scheme 3 by LQR, 3 and 6 ms; conditionally stable breaks among them). */
START_TEST(margins_match_fine_scan)
{
    const char *const *cfgs = fa_test_shipped;
    fa_config *c = malloc(sizeof *c);
    char path[256];
    int n_down = 0, done = 0, arms = 0, per_n[7] = {0};
    for (size_t i = 0; i < FA_TEST_N_SHIPPED; i++) {
        snprintf(path, sizeof path, "data/%s", cfgs[i]);
        fa_test_load(c, path, NULL, 0);
        done += margins_vs_scan(c, cfgs[i], &n_down);
    }
    ck_assert_int_ge(done, 12);
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    for (unsigned seed = 1; seed <= 60 && arms < 18; seed++) {
        gsl_rng_set(r, 1000 + seed);
        /* scheme 3 by LQR, scheme 1 with the paper's R(z) x 0.3, or the inner loop alone
         * (a motor step, the tip clamped) on the random arm */
        int n = 1 + (int)(seed % 6), scheme = (int)(seed / 6) % 3 + 1;
        if (per_n[n] >= 3) continue;
        fa_test_chain_text txt;
        const char *sets[16];
        int ns = fa_test_random_chain(r, n, seed % 4 < 2, &txt, sets);
        sets[ns++] = "inner.decoupling=exact";
        sets[ns++] = "scheme.allow_unstable=true";
        sets[ns++] = "scheme.feedforward=none";   /* the move is outside the loop */
        if (scheme == 1) sets[ns++] = "scheme.R_num=1.4673 -1.445451903";   /* the paper's R(z) x 0.3 */
        char damp[128] = "beam.modal_damping=";
        for (int i = 0; i < n; i++) strcat(damp, i ? " 0.02" : "0.02");
        if (scheme != 3) sets[ns++] = damp;   /* 2 % in every mode: the middle masses settle */
        const char *base = scheme == 1 ? FA_TEST_DATA("two_mass_scheme1.ini")
                           : scheme == 2 ? FA_TEST_DATA("two_mass_motor_step.ini") : FA_TEST_DATA("two_mass_scheme3.ini");
        fa_test_load(c, base, sets, ns);
        char name[128];
        snprintf(name, sizeof name, "random arm %u (%d masses, %s, %s)", seed, n,
                 scheme == 1 ? "scheme 1" : scheme == 2 ? "inner loop" : "scheme 3", txt.T + 14);
        int k = margins_vs_scan(c, name, &n_down);
        if (k) { arms++; per_n[n]++; }
        done += k;
    }
    printf("margins against the scan: %d breaks, %d random arms, %d conditionally stable; peak sensitivity within %.2g\n", done,
           arms, n_down, ms_err);
    for (int n = 1; n <= 6; n++) ck_assert_msg(per_n[n] >= 1, "no random arm of %d masses", n);
    ck_assert_int_ge(n_down, 1);
    gsl_rng_free(r);
    free(c);
}
END_TEST

/* An LQR pole pair far beyond what a 3 ms inner loop and 6 ms sampling can carry: the
 * ideal-loop design is stable, the real loop is not, and the check refuses it at [scheme]
 * with the eigenvalue; allow_unstable lets it through. */
START_TEST(unstable_loop_is_refused)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *m = malloc(sizeof *m);
    char err[1024];
    fa_arm arm;
    const char *sets[] = {"scheme.lqr_R1=300 600 0 0"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, 1);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s", err);
    printf("two_mass_scheme3 with R1 = 300 600 0 0: spectral radius %.6f\n", m->rho);
    ck_assert_msg(m->rho > 1.0, "rho %g", m->rho);
    ck_assert_int_ne(fa_loop_model_check(c, m, err, sizeof err), 0);
    ck_assert_msg(strstr(err, "two_mass_scheme3.ini:") && strstr(err, "error:") && strstr(err, "|z| = ") &&
                      strstr(err, "allow_unstable"),
                  "%s", err);
    const char *sets2[] = {"scheme.lqr_R1=300 600 0 0", "scheme.allow_unstable=true"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets2, 2);
    ck_assert_int_eq(fa_loop_model_check(c, m, err, sizeof err), 0);
    /* and the shipped configs are all stable as they run */
    static const char *const cfgs[] = {"single_mass_motor_step.ini", "single_mass_scheme1.ini", "single_mass_scheme2.ini",
                                       "two_mass_scheme1.ini", "two_mass_scheme2.ini", "two_mass_scheme3.ini"};
    for (size_t i = 0; i < sizeof cfgs / sizeof cfgs[0]; i++) {
        char path[256];
        snprintf(path, sizeof path, "data/%s", cfgs[i]);
        fa_test_load(c, path, NULL, 0);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s", err);
        ck_assert_msg(m->rho < 1.0, "%s: %g", cfgs[i], m->rho);
        ck_assert_int_eq(fa_loop_model_check(c, m, err, sizeof err), 0);
    }
    free(c);
    free(ctl);
    free(m);
}
END_TEST


/* Random arms (1-4 masses, a negative motor-tip spring giving real non-minimum-phase tip
 * zeros (fa_test_random_chain), exact decoupling, scheme 3
 * by LQR at 3 or 6 ms): whatever the loop does, the simulator decays or grows at the rate
 * of the model's dominant eigenvalue. */
START_TEST(random_arms_rate_matches)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *m = malloc(sizeof *m);
    char err[1024];
    int done = 0, unstable = 0, big = 0;
    for (unsigned seed = 1; seed <= 80 && done < 12; seed++) {
        gsl_rng_set(r, seed);
        int n = 1 + (int)(seed % 4);
        fa_test_chain_text txt;
        const char *sets[N_LINEAR + 12];
        int ns = 0;
        for (int i = 0; i < N_LINEAR; i++) sets[ns++] = LINEAR[i];
        ns += fa_test_random_chain(r, n, seed % 2, &txt, sets + ns);
        sets[ns++] = "inner.decoupling=exact"; sets[ns++] = "scheme.allow_unstable=true";
        sets[ns++] = "experiment.tip_error_check_time=0.5";
        fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns);
        fa_arm arm;
        fa_config_arm(c, &arm);
        if (fa_controllers_build(c, &arm, ctl, err, sizeof err)) continue;   /* e.g. tip zeros on the imaginary axis */
        ck_assert_msg(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err) == 0, "%s", err);
        /* the dominant mode, and how fast the next one fades against it */
        double rho2 = 0.0, lam = log(m->rho) / m->T_outer, wd = fabs(cimag(fa_loop_s_plane(m->eig[m->i_max], m->T_outer)));
        for (int i = 0; i < m->nz; i++) {
            double a = cabs(m->eig[i]);
            if (a < m->rho * (1.0 - 1e-9) && a > rho2) rho2 = a;
        }
        double gap = log(m->rho / fmax(rho2, 1e-300)) / m->T_outer;
        double W = fmax(0.2, wd > 0.0 ? 2.0 * 2.0 * M_PI / wd : 0.2);
        double t1 = fmax(0.3, 6.0 / gap), t2 = t1 + fmax(2.0 * W, 2.0 / fmax(fabs(lam), 0.5));
        if (!(t2 + W < 30.0) || fabs(lam) * (t2 + W) > 500.0 || fabs(lam) < 0.05) continue;   /* no clean window */
        char dur[64];
        snprintf(dur, sizeof dur, "sim.duration=%.6g", t2 + W + 0.01);
        sets[ns++] = dur;
        fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns);
        double got = simulated_rate(c, ctl, 1.0, t1, t2, W);
        printf("random arm %u (%d masses, T %s): |z| %.6f -> %.4f 1/s, simulated %.4f 1/s\n", seed, n, txt.T + 14, m->rho, lam, got);
        ck_assert_msg(fabs(got - lam) <= 0.05 * fabs(lam) + 0.05, "seed %u: model %.4f, simulation %.4f", seed, lam, got);
        if (m->rho > 1.0) unstable++;
        if (n >= 3) big++;
        done++;
    }
    printf("random arms: %d compared, %d of them unstable as they run\n", done, unstable);
    ck_assert_int_ge(done, 8);
    ck_assert_int_ge(big, 2);
    gsl_rng_free(r);
    free(c);
    free(ctl);
    free(m);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("loop_model");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, decay_rate_matches_dominant_eigenvalue);
    tcase_add_test(tc, gain_margin_brute_force);
    tcase_add_test(tc, unstable_loop_is_refused);
    tcase_add_test(tc, random_arms_rate_matches);
    suite_add_tcase(s, tc);
    TCase *tm = tcase_create("margins");
    tcase_set_timeout(tm, 300);
    tcase_add_test(tm, margins_match_fine_scan);
    suite_add_tcase(s, tm);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

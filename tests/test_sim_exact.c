/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_sim_exact.c - the exact plant integrator (matrix exponential between located
 * stick/slip events) against the RK4 reference at 100 substeps, on every shipped config,
 * with asymmetric and heavy friction, open loop on random arms and closed loop on random
 * chains; the event times against a fine RK4 reference; determinism. */
#include <check.h>
#include <glob.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run/run.h"
#include "sim/sim.h"
#include "support_run.h"

/* Run the config closed loop on the exact plant; drive an RK4 plant (100 substeps) with
 * the same current sequence, so any difference is the integrator.  Returns the largest
 * difference of any angle [rad]; *events: friction events the exact plant located. */
static double worst_first_second;   /* exact_vs_rk4's largest difference over t < 1 s */

static double exact_vs_rk4(const char *path, const char *const *sets, int n_sets, long *events)
{
    fa_config cfg;
    fa_arm arm;
    fa_controllers ctl;
    fa_sim a, b;
    fa_sim_opts so;
    char err[256];
    fa_test_load(&cfg, path, sets, n_sets);
    fa_config_arm(&cfg, &arm);
    ck_assert_int_eq(fa_controllers_build(&cfg, &arm, &ctl, err, sizeof err), 0);
    fa_config_sim_opts(&cfg, &so);
    so.method = FA_SIM_EXACT;
    ck_assert_int_eq(fa_sim_init(&a, &arm, &so, err, sizeof err), 0);
    so.method = FA_SIM_RK4;
    so.substeps = 100;
    ck_assert_int_eq(fa_sim_init(&b, &arm, &so, err, sizeof err), 0);
    fa_runner r;
    fa_sample smp;
    fa_trace_row row;
    double worst = 0.0;
    for (long k = 0; k < (long)(cfg.sim_duration / cfg.inner_period); k++) {
        fa_sim_measure(&a, &smp);
        if (k == 0) fa_runner_init(&r, &cfg, &ctl, &smp);
        double i = fa_runner_step(&r, &smp, &row);
        fa_sim_step(&a, i);
        fa_sim_step(&b, i);
        worst = fmax(worst, fabs(a.theta_m - b.theta_m));
        for (int m = 0; m < a.n; m++) worst = fmax(worst, fabs(a.theta[m] - b.theta[m]));
        if ((k + 1) * cfg.inner_period < 1.0 + 1e-9) worst_first_second = worst;
    }
    *events = a.events;
    ck_assert_int_eq(a.event_overflow, 0);
    fa_sim_free(&a);
    fa_sim_free(&b);
    return worst;
}

START_TEST(test_exact_matches_rk4_shipped)
{
    glob_t g;
    ck_assert_int_eq(glob("data/*.ini", 0, NULL, &g), 0);
    ck_assert_uint_ge(g.gl_pathc, 6);
    for (size_t k = 0; k < g.gl_pathc; k++) {
        long ev;
        double w = exact_vs_rk4(g.gl_pathv[k], NULL, 0, &ev);
        printf("  %-36s exact vs RK4/100: %.3g rad over the first second, %.3g rad over the run, %ld friction events\n",
               g.gl_pathv[k], worst_first_second, w, ev);
        /* the move and its settling (the first second) to 1e-7; the 2 s runs' hold after it to the
         * bound RK4's creep sets (a motor that sticks within a substep creeps by up to the window
         * speed times the substep, 3e-8 rad per event, plus 1e-8), as on the random arms below */
        ck_assert_msg(worst_first_second <= 1e-7, "%s: exact vs RK4 at 100 substeps differ by %g rad in the first second",
                      g.gl_pathv[k], worst_first_second);
        ck_assert_msg(w <= fmax(1e-7, ev * 1e-3 * 0.003 / 100 + 1e-8), "%s: exact vs RK4 at 100 substeps differ by %g rad "
                      "over %ld events", g.gl_pathv[k], w, ev);
        ck_assert_msg(ev > 0, "%s: no friction event was exercised", g.gl_pathv[k]);
    }
    globfree(&g);
}
END_TEST

START_TEST(test_exact_matches_rk4_asymmetric)
{
    const char *asym[] = {"friction.coulomb_pos=0.02", "friction.coulomb_neg=0.012", "inner.coulomb_comp=0.1"};
    const char *heavy[] = {"friction.coulomb=0.04", "inner.coulomb_comp=0", "experiment.payload_scale=2"};
    long ev;
    double w = exact_vs_rk4(FA_TEST_DATA("two_mass_scheme1.ini"), asym, 3, &ev);
    printf("  two-mass, asymmetric friction: %.3g rad, %ld events\n", w, ev);
    ck_assert_msg(w <= 1e-7, "asymmetric friction: %g rad", w);
    /* no Coulomb friction: the window is crossed many times but the plant stays linear (a
     * drive crossing zero inside the window must not stop the motor) */
    const char *none[] = {"friction.coulomb=0", "inner.coulomb_comp=0", "sim.duration=9",
                          "experiment.tip_disturbance=0.01", "experiment.tip_disturbance_time=0.05"};
    w = exact_vs_rk4(FA_TEST_DATA("two_mass_scheme1.ini"), none, 5, &ev);
    printf("  two-mass, no Coulomb friction, 9 s: %.3g rad, %ld window crossings\n", w, ev);
    ck_assert_msg(w <= 1e-9, "no Coulomb friction: %g rad", w);
    w = exact_vs_rk4(FA_TEST_DATA("single_mass_scheme1.ini"), heavy, 3, &ev);
    printf("  single-mass, 0.04 N m uncompensated, 2x payload: %.3g rad, %ld events\n", w, ev);
    /* RK4 lets a motor that sticks creep at up to the window speed until the end of its
     * substep (1e-3 rad/s x 30 us); the exact plant stops it at once: the two differ by at
     * most that creep per stick, plus 1e-8 for the rest */
    ck_assert_msg(w <= ev * 1e-3 * 0.003 / 100 + 1e-8, "uncompensated friction: %g rad over %ld events", w, ev);
}
END_TEST

/* Random chains of 1-6 masses on the motor hub, driven open loop by a random
 * piecewise-constant current around the breakaway level (many stick/slip events), with
 * asymmetric friction: exact against RK4 at 100 substeps. */
START_TEST(test_exact_matches_rk4_random_arms)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 20261216);
    for (int trial = 0; trial < 12; trial++) {
        fa_arm arm;
        fa_sim a, b;
        char err[256];
        int n = 1 + trial % 6;
        memset(&arm, 0, sizeof arm);
        arm.beam.n = n;
        double k[FA_MAX_MASSES + 1];
        for (int m = 0; m <= n; m++) k[m] = m < n ? gsl_ran_flat(rng, 2.0, 60.0) : 0.0;
        for (int m = 0; m < n; m++) {
            arm.beam.M[m][m] = gsl_ran_flat(rng, 0.02, 0.15);
            arm.beam.A[m][m] = -(k[m] + k[m + 1]);
            if (m > 0) arm.beam.A[m][m - 1] = k[m];
            if (m + 1 < n) arm.beam.A[m][m + 1] = k[m + 1];
        }
        arm.beam.B[0] = k[0];
        arm.beam.tip_damping = trial % 2 ? 0.05 : 0.0;
        arm.coupling.H[0] = -k[0];
        arm.coupling.h = k[0];
        arm.motor.K = 0.113; arm.motor.J = gsl_ran_flat(rng, 1e-4, 5e-4); arm.motor.V = 6e-4; arm.motor.i_max = 6;
        arm.friction.coulomb_pos = gsl_ran_flat(rng, 0.005, 0.03);
        arm.friction.coulomb_neg = gsl_ran_flat(rng, 0.005, 0.03);
        arm.friction.stiction_window = 1e-3;
        fa_sim_opts o = {.T = 0.003, .method = FA_SIM_EXACT, .substeps = 100, .seed = 1, .payload_scale = 1.0};
        ck_assert_int_eq(fa_sim_init(&a, &arm, &o, err, sizeof err), 0);
        o.method = FA_SIM_RK4;
        ck_assert_int_eq(fa_sim_init(&b, &arm, &o, err, sizeof err), 0);
        double worst = 0.0, i = 0.0, lvl = fmax(arm.friction.coulomb_pos, arm.friction.coulomb_neg) / arm.motor.K;
        for (int p = 0; p < 700; p++) {
            if (p % 25 == 0) i = gsl_ran_flat(rng, -2.5, 2.5) * lvl;
            fa_sim_step(&a, i);
            fa_sim_step(&b, i);
            worst = fmax(worst, fabs(a.theta_m - b.theta_m));
            for (int m = 0; m < n; m++) worst = fmax(worst, fabs(a.theta[m] - b.theta[m]));
        }
        printf("  random arm %2d, %d masses: exact vs RK4/100 %.3g rad, %ld events\n", trial, n, worst, a.events);
        ck_assert_int_gt(a.events, 10);
        ck_assert_int_eq(a.event_overflow, 0);
        ck_assert_msg(worst <= a.events * 1e-3 * 0.003 / 100 + 1e-8, "random arm %d (%d masses): %g rad over %ld events",
                      trial, n, worst, a.events);
        fa_sim_free(&a);
        fa_sim_free(&b);
    }
    gsl_rng_free(rng);
}
END_TEST

/* Closed loop on random chain arms (fa_test_random_chain, 1-4 masses, scheme 3 by LQR),
 * with the configs' friction and compensation: exact against RK4 at 100 substeps. */
START_TEST(test_exact_matches_rk4_random_chains)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config cfg;
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl);
    char err[1024];
    int done = 0;
    for (unsigned seed = 1; seed <= 40 && done < 6; seed++) {
        gsl_rng_set(r, seed);
        int n = 1 + (int)(seed % 4);
        fa_test_chain_text txt;
        const char *sets[16];
        int ns = fa_test_random_chain(r, n, seed % 2, &txt, sets);
        sets[ns++] = "inner.decoupling=exact";
        sets[ns++] = "sim.duration=2";
        fa_test_load(&cfg, FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns);
        fa_config_arm(&cfg, &arm);
        if (fa_controllers_build(&cfg, &arm, ctl, err, sizeof err)) continue;   /* e.g. an unstable design */
        long ev;
        double w = exact_vs_rk4(FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns, &ev);
        printf("  random chain, seed %2u, %d masses, closed loop: exact vs RK4/100 %.3g rad, %ld events\n", seed, n, w, ev);
        ck_assert_msg(w <= ev * 1e-3 * 0.003 / 100 + 1e-8, "random chain seed %u: %g rad over %ld events", seed, w, ev);
        done++;
    }
    ck_assert_int_ge(done, 4);
    free(ctl);
    gsl_rng_free(r);
}
END_TEST

/* A random chain of n masses on the motor hub (as in the test above). */
static void random_arm(gsl_rng *rng, int n, fa_arm *arm)
{
    double k[FA_MAX_MASSES + 1];
    memset(arm, 0, sizeof *arm);
    arm->beam.n = n;
    for (int m = 0; m <= n; m++) k[m] = m < n ? gsl_ran_flat(rng, 2.0, 60.0) : 0.0;
    for (int m = 0; m < n; m++) {
        arm->beam.M[m][m] = gsl_ran_flat(rng, 0.02, 0.15);
        arm->beam.A[m][m] = -(k[m] + k[m + 1]);
        if (m > 0) arm->beam.A[m][m - 1] = k[m];
        if (m + 1 < n) arm->beam.A[m][m + 1] = k[m + 1];
    }
    arm->beam.B[0] = k[0];
    arm->coupling.H[0] = -k[0];
    arm->coupling.h = k[0];
    arm->motor.K = 0.113; arm->motor.J = gsl_ran_flat(rng, 1e-4, 5e-4); arm->motor.V = 6e-4; arm->motor.i_max = 6;
    arm->friction.stiction_window = 1e-3;
}

/* Stick/slip-heavy open-loop drives on random arms: high Coulomb friction (0.05-0.12 N m)
 * under a current stepping within +-2x its breakaway level every 5 periods, and slow
 * reversals (a sine of 1.3x the breakaway level over 40 periods, so the motor stops and
 * turns round every 20). */
START_TEST(test_exact_matches_rk4_stick_slip_heavy)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 777);
    for (int trial = 0; trial < 12; trial++) {
        fa_arm arm;
        fa_sim a, b;
        char err[256];
        int n = 1 + trial % 6, reversals = trial >= 6;
        random_arm(rng, n, &arm);
        arm.beam.tip_damping = trial % 2 ? 0.05 : 0.0;
        double fc = reversals ? gsl_ran_flat(rng, 0.01, 0.03) : gsl_ran_flat(rng, 0.05, 0.12);
        arm.friction.coulomb_pos = fc;
        arm.friction.coulomb_neg = fc * gsl_ran_flat(rng, 0.7, 1.0);
        fa_sim_opts o = {.T = 0.003, .method = FA_SIM_EXACT, .substeps = 100, .seed = 1, .payload_scale = 1.0};
        ck_assert_int_eq(fa_sim_init(&a, &arm, &o, err, sizeof err), 0);
        o.method = FA_SIM_RK4;
        ck_assert_int_eq(fa_sim_init(&b, &arm, &o, err, sizeof err), 0);
        double worst = 0.0, i = 0.0, lvl = fc / arm.motor.K;
        long reversed = 0;
        double dir = 0.0;
        for (int p = 0; p < 800; p++) {
            if (reversals) i = 1.3 * lvl * sin(2.0 * M_PI * p / 40.0);
            else if (p % 5 == 0) i = gsl_ran_flat(rng, -2.0, 2.0) * lvl;
            fa_sim_step(&a, i);
            fa_sim_step(&b, i);
            if (a.omega_m * dir < 0.0) reversed++;
            if (a.omega_m != 0.0) dir = a.omega_m;
            worst = fmax(worst, fabs(a.theta_m - b.theta_m));
            for (int m = 0; m < n; m++) worst = fmax(worst, fabs(a.theta[m] - b.theta[m]));
        }
        printf("  %s, arm %2d, %d masses: exact vs RK4/100 %.3g rad, %ld events, %ld reversals\n",
               reversals ? "slow reversals" : "heavy friction", trial, n, worst, a.events, reversed);
        ck_assert_int_gt(a.events, 20);
        ck_assert_int_gt(reversed, 5);
        ck_assert_int_eq(a.event_overflow, 0);
        ck_assert_msg(worst <= a.events * 1e-3 * 0.003 / 100 + 1e-8, "arm %d (%d masses): %g rad over %ld events", trial,
                      n, worst, a.events);
        fa_sim_free(&a);
        fa_sim_free(&b);
    }
    gsl_rng_free(rng);
}
END_TEST

/* The reference for an event time: the plant's linear part (fa_sim_linear_model; stuck:
 * θm and θm' held) integrated by classical RK4 in steps of 1e-7 s from the state at the
 * start of the period, with the torque input u; the first time g = c·q + e falls below
 * zero, q being θm' or the drive torque dr·x + K i (stuck: against both Coulomb
 * levels), located within its step by
 * bisection on RK4 steps from the step's start. */
typedef struct {
    int nx;
    double A[FA_SIM_NX][FA_SIM_NX], b[FA_SIM_NX], dr[FA_SIM_NX], u, ki;
    int drive;
    double c, e, e2;   /* drive: also g2 = -c·q + e2 (stuck: both Coulomb levels) */
} ref_flow;

static void ref_rk4(const ref_flow *f, double *z, double h)
{
    double k[4][FA_SIM_NX], t[FA_SIM_NX];
    static const double c[4] = {0.0, 0.5, 0.5, 1.0};
    for (int st = 0; st < 4; st++) {
        for (int i = 0; i < f->nx; i++) t[i] = z[i] + (st ? c[st] * h * k[st - 1][i] : 0.0);
        for (int i = 0; i < f->nx; i++) {
            double d = f->b[i] * f->u;
            for (int j = 0; j < f->nx; j++) d += f->A[i][j] * t[j];
            k[st][i] = d;
        }
    }
    for (int i = 0; i < f->nx; i++) z[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
}

static double ref_g(const ref_flow *f, const double *z)
{
    double q = z[1];
    if (f->drive) {
        q = f->ki;
        for (int j = 0; j < f->nx; j++) q += f->dr[j] * z[j];
        return fmin(f->c * q + f->e, -f->c * q + f->e2);
    }
    return f->c * q + f->e;
}

static double ref_event(const ref_flow *f, const double *z0, double T)
{
    const double h = 1e-7;
    double z[FA_SIM_NX], y[FA_SIM_NX];
    memcpy(z, z0, sizeof z);
    for (long k = 0; k * h < T; k++) {
        memcpy(y, z, sizeof y);
        ref_rk4(f, y, h);
        if (ref_g(f, y) < 0.0) {
            double lo = 0.0, hi = h;
            for (int it = 0; it < 60; it++) {
                double m = 0.5 * (lo + hi), w[FA_SIM_NX];
                memcpy(w, z, sizeof w);
                ref_rk4(f, w, m);
                if (ref_g(f, w) < 0.0) hi = m; else lo = m;
            }
            return k * h + hi;
        }
        memcpy(z, y, sizeof z);
    }
    return -1.0;
}

/* The located event times against the fine RK4 reference, for the two kinds of event:
 * a sliding motor slowing into the window under Coulomb friction (ω = w), and a stuck
 * motor under a swinging beam whose drive torque reaches the Coulomb level (breakaway);
 * on the paper's single-mass arm and on random chains of 2-4 masses. */
START_TEST(test_event_times)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 4242);
    fa_config cfg;
    fa_arm paper;
    fa_test_load(&cfg, FA_TEST_DATA("single_mass_scheme1.ini"), NULL, 0);
    fa_config_arm(&cfg, &paper);
    int checked = 0;
    double worst = 0.0;
    for (int trial = 0; trial < 10; trial++) {
        fa_arm arm = paper;
        if (trial >= 2) {
            random_arm(rng, 2 + trial % 3, &arm);
            arm.friction.coulomb_pos = arm.friction.coulomb_neg = gsl_ran_flat(rng, 0.01, 0.03);
        }
        int breakaway = trial % 2, n = arm.beam.n;
        fa_sim s, before;
        char err[256];
        /* 0.3 ms periods: one event in the period of the first */
        fa_sim_opts o = {.T = 3e-4, .method = FA_SIM_EXACT, .substeps = 10, .seed = 1, .payload_scale = 1.0};
        ck_assert_int_eq(fa_sim_init(&s, &arm, &o, err, sizeof err), 0);
        double fc = arm.friction.coulomb_pos, i;
        if (!breakaway) {
            /* sliding with no current: Coulomb friction slows it into the window in a
             * few ms (about 1.9 ms on the paper's arm) */
            i = 0.0;
            s.omega_m = 0.1 * (fc / 0.0149) * (arm.motor.J / 2.86e-4);
            s.stuck = 0;
        } else {
            /* the tip displaced by -0.1 rad; the current 0.03 h short of breaking away
             * with the beam straight: the swing breaks it away */
            fa_sim_perturb(&s, n - 1, trial < 2 ? -0.1 : -fc / arm.coupling.h);
            i = (fc - 0.03 * arm.coupling.h) / arm.motor.K;
            if (trial >= 2) {   /* random arms: the drive starts at half the level */
                double A[FA_SIM_NX][FA_SIM_NX], b[FA_SIM_NX], x[FA_SIM_NX] = {0}, d = 0.0;
                fa_sim_linear_model(&s, &A[0][0], FA_SIM_NX, b);
                x[0] = s.theta_m;
                for (int k = 0; k < n; k++) x[2 + k] = s.theta[k];
                for (int j = 0; j < s.nx; j++) d += arm.motor.J * A[1][j] * x[j];
                i = (0.5 * fc - d) / arm.motor.K;
            }
        }
        long p;
        before = s;
        for (p = 0; p < 20000 && s.events == 0; p++) {
            before = s;
            fa_sim_step(&s, i);
        }
        if (s.events == 0) { fa_sim_free(&s); continue; }
        ck_assert_int_eq(s.events, 1);
        ref_flow f;
        memset(&f, 0, sizeof f);
        f.nx = s.nx;
        fa_sim_linear_model(&s, &f.A[0][0], FA_SIM_NX, f.b);
        for (int j = 0; j < f.nx; j++) f.dr[j] = arm.motor.J * f.A[1][j];   /* J θm'' = drive - F */
        f.ki = arm.motor.K * i;
        double z0[FA_SIM_NX] = {0};
        z0[0] = before.theta_m;
        z0[1] = before.omega_m;
        for (int k = 0; k < n; k++) { z0[2 + k] = before.theta[k]; z0[2 + n + k] = before.dtheta[k]; }
        if (!breakaway) {   /* sliding against +F_c: g = ω - w */
            f.u = f.ki - fc;
            f.drive = 0; f.c = 1.0; f.e = -arm.friction.stiction_window;
        } else {            /* stuck, θm and θm' held: g = F_c - drive */
            f.u = 0.0;
            for (int j = 0; j < f.nx; j++) { f.A[0][j] = 0.0; f.A[1][j] = 0.0; }
            z0[1] = 0.0;
            f.drive = 1; f.c = -1.0; f.e = fc; f.e2 = arm.friction.coulomb_neg;
        }
        double te = ref_event(&f, z0, s.T), at = s.last_event - before.t, dt = fabs(te - at);
        printf("  %s, arm %d (%d masses), period %ld: event at %.15f s, reference %.15f s, |dt| %.2g s\n",
               breakaway ? "breakaway" : "slowing into the window", trial, n, p, at, te, dt);
        ck_assert_msg(te >= 0.0 && dt <= 2e-12, "trial %d: event time off by %g s", trial, dt);
        worst = fmax(worst, dt);
        checked++;
        fa_sim_free(&s);
    }
    printf("  event times: %d checked, worst %.2g s (FA_SIM_EVENT_TOL %g s)\n", checked, worst, FA_SIM_EVENT_TOL);
    ck_assert_int_ge(checked, 6);
    gsl_rng_free(rng);
}
END_TEST

/* Two simulators driven alike through thousands of stick/slip events stay bit for bit
 * equal, and a second run from rest repeats the first. */
START_TEST(test_exact_determinism)
{
    fa_config cfg;
    fa_arm arm;
    fa_test_load(&cfg, FA_TEST_DATA("two_mass_scheme1.ini"), NULL, 0);
    fa_config_arm(&cfg, &arm);
    fa_sim_opts o;
    fa_config_sim_opts(&cfg, &o);
    o.method = FA_SIM_EXACT;
    fa_sim a, b;
    char err[256];
    ck_assert_int_eq(fa_sim_init(&a, &arm, &o, err, sizeof err), 0);
    ck_assert_int_eq(fa_sim_init(&b, &arm, &o, err, sizeof err), 0);
    double lvl = arm.friction.coulomb_pos / arm.motor.K, first[2];
    for (int run = 0; run < 2; run++) {
        fa_sim_set_rest(&a, 0.0);
        fa_sim_set_rest(&b, 0.0);
        a.events = b.events = 0;
        for (int p = 0; p < 3000; p++) {
            double i = 1.2 * lvl * sin(2.0 * M_PI * p / 37.0) + 0.3 * lvl * sin(2.0 * M_PI * p / 5.3);
            fa_sim_step(&a, i);
            fa_sim_step(&b, i);
            ck_assert(memcmp(&a.theta_m, &b.theta_m, sizeof a.theta_m) == 0);
            ck_assert(memcmp(&a.omega_m, &b.omega_m, sizeof a.omega_m) == 0);
            ck_assert(memcmp(a.theta, b.theta, sizeof a.theta) == 0);
            ck_assert(memcmp(a.dtheta, b.dtheta, sizeof a.dtheta) == 0);
        }
        ck_assert_int_eq(a.events, b.events);
        ck_assert_int_gt(a.events, 200);
        if (run == 0) { first[0] = a.theta_m; first[1] = a.theta[1]; }
        else {
            ck_assert(memcmp(&first[0], &a.theta_m, sizeof first[0]) == 0);
            ck_assert(memcmp(&first[1], &a.theta[1], sizeof first[1]) == 0);
        }
    }
    printf("  determinism: two runs of 3000 periods, %ld events each, bit for bit\n", a.events);
    fa_sim_free(&a);
    fa_sim_free(&b);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("sim_exact");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_exact_matches_rk4_shipped);
    tcase_add_test(tc, test_exact_matches_rk4_asymmetric);
    tcase_add_test(tc, test_exact_matches_rk4_random_arms);
    tcase_add_test(tc, test_exact_matches_rk4_random_chains);
    tcase_add_test(tc, test_exact_matches_rk4_stick_slip_heavy);
    tcase_add_test(tc, test_event_times);
    tcase_add_test(tc, test_exact_determinism);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

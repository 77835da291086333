/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_real_design.c - [scheme] design_on = real (src/analysis/real_design.c): the outer
 * controller designed on the linear model of the loop as it runs. */
#include <check.h>
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "analysis/loop_model.h"
#include "analysis/real_design.h"
#include "config/config.h"
#include "run/run.h"
#include "sim/sim.h"
#include "sim/sim_config.h"
#include "support_run.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_poly.h>
#include <gsl/gsl_rng.h>

typedef struct {
    int tried, built, refused, real_stable, real_ok, both_stable, cost_ok;
    double ms_max;                   /* the longest real design [ms] */
} fa__tally;

/* The overshoot of the reference the feedback follows, θnr = f̂ P_p (a non-minimum-phase arm's
 * achievable tip: it overshoots by itself), % of the move as the tip's */
typedef struct { double end, dir, scale, peak; } fa__ref_over;

static void ref_row(void *ctx, const fa_trace_row *r)
{
    fa__ref_over *o = ctx;
    double v = (r->theta_nr - o->end) * o->dir;
    if (v > o->peak) o->peak = v;
}

static int simulate(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_metrics *m, double *ref_over_pct)
{
    fa_sim sim;
    fa_sim_opts so;
    char err[512];
    fa__ref_over o = {c->traj_end, c->traj_end >= c->traj_start ? 1.0 : -1.0, fabs(c->traj_end - c->traj_start), 0.0};
    fa_config_sim_opts(c, &so);
    ck_assert_int_eq(fa_sim_init(&sim, arm, &so, err, sizeof err), 0);
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {NULL, 1, 1, 0, ref_row, &o};
    int rc = fa_run(c, ctl, &io, &ro, m, err, sizeof err);
    fa_sim_free(&sim);
    *ref_over_pct = o.scale > 0.0 ? 100.0 * o.peak / o.scale : 0.0;
    return rc;
}

/* One random arm with the config path and sets: the ideal design, and the real one; one row of
 * the table (masses, scheme, ideal ρ, real ρ, the method, and why it fails when it does).
 * ok: the real design's run stays within the beam and current limits with tip overshoot <= 10 %. */
static void one_arm(const char *path, const char **sets, int ns, unsigned seed, int n, fa__tally *t, int scheme)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl), *ctr = malloc(sizeof *ctr);
    fa_loop_model *m = malloc(sizeof *m);
    char err[1024], why[1100];
    fa_arm arm;
    fa_metrics mt;
    ck_assert_ptr_nonnull(c);
    ck_assert_ptr_nonnull(ctl);
    ck_assert_ptr_nonnull(ctr);
    ck_assert_ptr_nonnull(m);
    t->tried++;
    /* FA_SETS=SEED prints that arm's config and --set options, to rerun it with flexarm-run */
    if (getenv("FA_SETS") && (unsigned)atoi(getenv("FA_SETS")) == seed) {
        printf("%s", path);
        for (int i = 0; i < ns; i++) printf(" --set '%s'", sets[i]);
        printf("\n");
    }
    fa_test_load(c, path, sets, ns);
    fa_config_arm(c, &arm);
    if (fa_controllers_build(c, &arm, ctl, err, sizeof err) || fa_loop_model_build(c, &arm, ctl, m, err, sizeof err)) {
        const char *e = strstr(err, "error: ");
        printf("  %4u %d %d  no ideal design: %s\n", seed, n, scheme, e ? e + 7 : err);
        goto out;
    }
    t->built++;
    double rho_ideal = m->rho, ov_ideal = NAN;
    int refused = rho_ideal >= 1.0;
    if (!refused && fa_test_simulate_ctl(c, &arm, ctl, c->sim_duration, &mt) == 0) ov_ideal = mt.tip_overshoot_pct;
    t->refused += refused;
    sets[ns] = "scheme.design_on=real";
    fa_test_load(c, path, sets, ns + 1);
    clock_t t0 = clock();
    int brc = fa_controllers_build(c, &arm, ctr, err, sizeof err);
    double ms = 1e3 * (double)(clock() - t0) / CLOCKS_PER_SEC;
    t->ms_max = fmax(t->ms_max, ms);
    if (brc) {
        const char *e = strstr(err, "design_on = real: ");
        printf("  %4u %d %d  %8.5f %s %8s  %8.5f  %-16s %5.0f  %-16s refused: %s\n", seed, n, scheme, rho_ideal,
               refused ? "R" : " ", "-", m->rho_inner, "-", ms, "-", e ? e + 18 : err);
        goto out;
    }
    ck_assert_int_eq(fa_loop_model_build(c, &arm, ctr, m, err, sizeof err), 0);
    int stable = m->rho < 1.0;
    int ok = 0;
    why[0] = '\0';
    /* schemes 1, 2 with feedforward = inner_aware: f(z) designed through the loop as it runs
     * with the real outer controller (its model stable, so it does not fall back to the
     * feedforward's own error) */
    if (stable && scheme != 3 && c->ff_kind == FA_FF_INNER_AWARE)
        ck_assert_msg(ctr->has_inner_ff && !ctr->inner_ff.loop_diverges, "seed %u: f(z) not designed on the loop", seed);
    if (stable) {
        double rov = 0.0;
        int rc = simulate(c, &arm, ctr, &mt, &rov);
        int defl = mt.max_deflection <= c->beam_max_deflection, cur = mt.peak_current < arm.motor.i_max * (1.0 - 1e-9),
            ov = mt.tip_overshoot_pct <= 10.0;
        ok = rc == 0 && defl && cur && ov;
        snprintf(why, sizeof why, "overshoot %.2f %% (θnr %.2f %%, ideal %.2f %%), deflection %.3f, current %.3f A%s%s%s%s%s",
                 mt.tip_overshoot_pct, rov, ov_ideal, mt.max_deflection, mt.peak_current, ok ? "" : "  NOT OK:",
                 rc ? " run failed" : "", defl ? "" : " deflection limit", cur ? "" : " current limit",
                 ov ? "" : " overshoot > 10 %");
    } else
        snprintf(why, sizeof why, "unstable as it runs");
    double complex sdom = 0.0;
    for (int i = 0; i < m->nz; i++)
        if (cabs(m->eig[i]) >= m->rho * (1.0 - 1e-12) && cimag(m->eig[i]) >= 0.0) sdom = fa_loop_s_plane(m->eig[i], m->T_outer);
    char sd[48];
    snprintf(sd, sizeof sd, "%.3g%+.3gj", creal(sdom), fabs(cimag(sdom)));
    printf("  %4u %d %d  %8.5f %s %8.5f  %8.5f  %-16s %5.0f  %-16s %s\n", seed, n, scheme, rho_ideal, refused ? "R" : " ",
           m->rho, m->rho_inner, ctr->real_how[0] ? ctr->real_how : "none", ms, sd, why);
    if (refused) {
        t->real_stable += stable;
        t->real_ok += stable && ok;
    }
    if (ctr->real_method == 1 && !refused && stable) {
        t->both_stable++;
        t->cost_ok += ctr->real_cost <= ctr->real_cost_ideal * (1.0 + 1e-12);
        ck_assert_msg(ctr->real_cost <= ctr->real_cost_ideal * (1.0 + 1e-12), "seed %u: real cost %.9g > ideal's %.9g",
                      seed, ctr->real_cost, ctr->real_cost_ideal);
        /* the cost the design reports is the one fa_real_lqr_cost evaluates */
        double rho = 0.0, J = fa_real_lqr_cost(c, &arm, ctr, ctr->lambda_ideal, &rho);
        ck_assert_msg(fabs(J - ctr->real_cost_ideal) <= 1e-9 * J, "seed %u: %.12g vs %.12g", seed, J, ctr->real_cost_ideal);
    }
out:
    free(c);
    free(ctl);
    free(ctr);
    free(m);
}

static void header(void)
{
    printf("  seed n s  ideal |z| R  real |z|  inner |z|  method              ms  dominant s [1/s]  the real design's run, "
           "or why it fails (R: refused as it runs by the ideal design; inner: the inner loop alone as it runs; "
           "feedforward = inner_aware for both designs)\n");
}

static void report(const char *what, const fa__tally *t)
{
    printf("%s: %d arms, %d designed, %d refused as they run (ideal); of those, real stable %d, within limits and "
           "overshoot <= 10 %% %d; both stable %d, real cost <= ideal's on %d; longest real design %.0f ms\n", what, t->tried,
           t->built, t->refused, t->real_stable, t->real_ok, t->both_stable, t->cost_ok, t->ms_max);
}

/* Scheme 3 by LQR on random chain arms of 1-6 masses (fa_test_random_chain), exact
 * decoupling, none or the paper's constant one, outer period 3 to 12 ms, a 40 mrad quasi-parabola at 0.5 rad/s^2,
 * feedforward = inner_aware. */
START_TEST(lqr_random_arms)
{
    const char *path = FA_TEST_DATA("two_mass_scheme3.ini");
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa__tally t = {0};
    header();
    for (unsigned seed = 1; seed <= 120; seed++) {
        gsl_rng_set(r, seed);
        int n = 1 + (int)(seed % 6);
        fa_test_chain_text txt;
        const char *sets[24];
        int ns = fa_test_random_chain(r, n, seed % 2, &txt, sets);
        /* exact decoupling, none, or the paper's constant one (eq. 32, c0 of the two-mass arm): a
         * decoupling that does not fit the arm is where the ideal design fails as it runs */
        sets[ns++] = seed % 3 == 0 ? "inner.decoupling=exact" : seed % 3 == 1 ? "inner.decoupling=none" : "inner.decoupling=constant";
        static const char *const periods[] = {"scheme.period=0.003", "scheme.period=0.006", "scheme.period=0.009",
                                              "scheme.period=0.012"};
        sets[ns++] = periods[(seed / 3) % 4];   /* after fa_test_random_chain's: the slower outer loops fail more often */
        sets[ns++] = "trajectory.start=-0.02";
        sets[ns++] = "trajectory.end=0.02";
        sets[ns++] = "trajectory.acceleration=0.5";
        sets[ns++] = "trajectory.acc_dd=100";
        sets[ns++] = "sim.duration=4";
        sets[ns++] = "scheme.feedforward=inner_aware";   /* both designs: see pp_random_arms */
        one_arm(path, sets, ns, seed, n, &t, 3);
    }
    report("scheme 3 (lqr)", &t);
    ck_assert_int_ge(t.both_stable, 1);
    ck_assert_int_eq(t.real_stable, t.refused);   /* every arm refused as it runs is stabilised (linear model) */
    ck_assert_int_eq(t.cost_ok, t.both_stable);
    gsl_rng_free(r);
}
END_TEST

/* Schemes 1 and 2 by pole placement on random chain arms of 1-6 masses: the §7.4.2 poles
 * scaled to the arm's modes, ω1 (-0.63 ± j1.23) and ωi, i >= 2 (-0.165 ± j0.58); scheme 1's R of
 * the orders that n pairs need (num n, den n - 1: the §7.4.2 orders for two masses, a PD for
 * one), scheme 2's R2 on its reduced plant g'' (a PD for one mass, the §7.4.2 orders and two
 * pairs otherwise), filter τ = 2 ms. Where the real design is not refused, the requested
 * poles are eigenvalues of the loop as it runs to 1e-6 relative. */
START_TEST(pp_random_arms)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    fa_config *c = malloc(sizeof *c);
    fa_design *d = malloc(sizeof *d);
    fa__tally t[2] = {{0}, {0}};
    int placed[2] = {0, 0}, refused_real[2] = {0, 0};
    header();
    for (unsigned seed = 1; seed <= 120; seed++) {
        gsl_rng_set(r, seed);
        int n = 1 + (int)(seed % 6), scheme = 1 + (int)((seed / 6) % 2);
        fa_test_chain_text txt;
        const char *sets[32];
        char poles[512], num[32], den[32];
        int ns = fa_test_random_chain(r, n, 0, &txt, sets);
        sets[ns++] = "inner.decoupling=constant";
        sets[ns++] = "trajectory.start=-0.02";
        sets[ns++] = "trajectory.end=0.02";
        sets[ns++] = "trajectory.type=quasi_parabolic";
        sets[ns++] = "trajectory.acceleration=0.5";
        sets[ns++] = "trajectory.acc_dd=100";
        sets[ns++] = "sim.duration=4";
        sets[ns++] = "scheme.pp_filter_tau=0.002";
        /* the feedforward corrected for the inner loop, for both designs: its f(z) minimises the
         * tracking ISE through the loop model as it runs with the outer controller as designed
         * (with design_on = real, the real one); the ideal design's refusal (its loop's spectral
         * radius) does not depend on it */
        sets[ns++] = "scheme.feedforward=inner_aware";
        /* the arm's modes, from its design */
        const char *path = FA_TEST_DATA("two_mass_scheme1.ini");
        fa_test_load(c, path, sets, ns);
        fa_arm arm;
        fa_config_arm(c, &arm);
        char err[1024];
        if (fa_config_design(c, &arm, d, err, sizeof err) || d->n_modes < n) {
            printf("  %4u %d %d  no ideal design: %s\n", seed, n, scheme, err);
            continue;
        }
        int pairs = scheme == 1 ? n : (n > 1 ? 2 : 1), len = 0;
        len += snprintf(poles + len, sizeof poles - (size_t)len, "scheme.poles=");
        for (int i = 0; i < pairs; i++) {
            double w = d->omega[i], re = i == 0 ? -0.63 : -0.165, im = i == 0 ? 1.23 : 0.58;
            len += snprintf(poles + len, sizeof poles - (size_t)len, "%s%.9g %.9g", i ? "|" : "", re * w, im * w);
        }
        snprintf(num, sizeof num, "scheme.pp_num_deg=%d", pairs);
        snprintf(den, sizeof den, "scheme.pp_den_deg=%d", pairs - 1);
        sets[ns++] = scheme == 1 ? "scheme.type=1" : "scheme.type=2";
        sets[ns++] = "scheme.controller=pole_placement";
        sets[ns++] = poles;
        sets[ns++] = num;
        sets[ns++] = den;
        fa_controllers *ctl = malloc(sizeof *ctl);
        sets[ns] = "scheme.design_on=real";
        fa_test_load(c, path, sets, ns + 1);
        int rc = fa_controllers_build(c, &arm, ctl, err, sizeof err);
        if (rc == 0 && ctl->real_method == 2) {
            placed[scheme - 1]++;
            ck_assert_msg(ctl->real_pp_miss <= 1e-6 || ctl->real_pp_partial, "seed %u: %.3g", seed, ctl->real_pp_miss);
        } else if (rc)
            refused_real[scheme - 1]++;
        free(ctl);
        one_arm(path, sets, ns, seed, n, &t[scheme - 1], scheme);
    }
    for (int k = 0; k < 2; k++) {
        char what[64];
        snprintf(what, sizeof what, "scheme %d (pole placement)", k + 1);
        report(what, &t[k]);
        printf("  %s: the real design built on %d arms, refused on %d\n", what, placed[k], refused_real[k]);
    }
    ck_assert_int_ge(placed[0] + placed[1], 4);
    /* every arm refused as it runs is stabilised (linear model) */
    ck_assert_int_eq(t[0].real_stable, t[0].refused);
    ck_assert_int_eq(t[1].real_stable, t[1].refused);
    gsl_rng_free(r);
    free(c);
    free(d);
}
END_TEST

/* two_mass_scheme3 with design_on = real: the real Λ's cost on the loop as it runs is below the
 * ideal Λ's, and the loop is stable. */
START_TEST(lqr_two_mass)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    char err[1024];
    fa_arm arm;
    const char *sets[] = {"scheme.design_on=real"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, 1);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(ctl->real_method, 1);
    printf("two_mass_scheme3: cost ideal model %.6g, ideal Λ as run %.6g (|z| %.6f), real Λ %.6g (|z| %.6f), %d evaluations\n",
           ctl->real_cost_model, ctl->real_cost_ideal, ctl->real_rho_ideal, ctl->real_cost, ctl->real_rho, ctl->real_evals);
    ck_assert(ctl->real_cost < ctl->real_cost_ideal);
    ck_assert(ctl->real_rho < 1.0);
    /* a local minimum on the constraint ΣΛ1 = the ideal's: no step along Λ2 or along Λ1's
     * difference lowers the cost */
    double J = fa_real_lqr_cost(c, &arm, ctl, ctl->lambda, NULL);
    ck_assert_msg(fabs(J - ctl->real_cost) <= 1e-9 * J, "%.12g vs %.12g", J, ctl->real_cost);
    /* the analytic gradient BFGS uses, against central differences at the ideal Λ */
    {
        double g[4], worst = 0.0, gmax = 0.0;
        double J0 = fa_real_lqr_cost_grad(c, &arm, ctl, ctl->lambda_ideal, g);
        ck_assert(isfinite(J0));
        for (int k = 0; k < 4; k++) gmax = fmax(gmax, fabs(g[k]));
        for (int k = 0; k < 4; k++) {
            double lp[4], lm[4], h = 1e-6 * fmax(fabs(ctl->lambda_ideal[k]), 1e-3);
            memcpy(lp, ctl->lambda_ideal, sizeof lp);
            memcpy(lm, ctl->lambda_ideal, sizeof lm);
            lp[k] += h;
            lm[k] -= h;
            double fd = (fa_real_lqr_cost(c, &arm, ctl, lp, NULL) - fa_real_lqr_cost(c, &arm, ctl, lm, NULL)) / (2.0 * h);
            worst = fmax(worst, fabs(fd - g[k]) / gmax);
        }
        printf("two_mass_scheme3: the cost's analytic gradient against central differences: %.2g of its largest component\n",
               worst);
        ck_assert_msg(worst <= 1e-5, "%.3g", worst);
    }
    for (int k = 0; k < 3; k++)
        for (int sg = -1; sg <= 1; sg += 2) {
            double lam[4];
            memcpy(lam, ctl->lambda, sizeof lam);
            if (k == 0) { lam[0] += sg * 1e-3 * fabs(lam[0]); lam[1] -= sg * 1e-3 * fabs(lam[0]); }
            else lam[1 + k] *= 1.0 + sg * 1e-3;
            double Jp = fa_real_lqr_cost(c, &arm, ctl, lam, NULL);
            ck_assert_msg(Jp >= J * (1.0 - 1e-7), "direction %d, %+d: %.12g < %.12g", k, sg, Jp, J);
        }
    free(c);
    free(ctl);
}
END_TEST

/* §7.4.2 on two_mass_scheme1: R1(s) of the paper's orders, the requested poles eigenvalues of the
 * loop model as it runs to 1e-6 relative (as the design checks), and the rest stable. */
START_TEST(pp_two_mass_742)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *m = malloc(sizeof *m);
    char err[1024];
    fa_arm arm;
    const char *sets[] = {"scheme.controller=pole_placement", "scheme.poles=-3.7901 7.3751|-6.6112 23.3499",
                          "scheme.pp_num_deg=2", "scheme.pp_den_deg=1", "scheme.pp_filter_tau=0.002", "scheme.design_on=real"};
    const double complex req[4] = {-3.7901 + 7.3751 * I, -3.7901 - 7.3751 * I, -6.6112 + 23.3499 * I, -6.6112 - 23.3499 * I};
    for (int mode = 0; mode < 2; mode++) {
        fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets, mode ? 6 : 5);
        fa_config_arm(c, &arm);
        ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        ck_assert_int_eq(fa_loop_model_build(c, &arm, ctl, m, err, sizeof err), 0);
        double worst = 0.0;
        for (int r = 0; r < 4; r++) {
            double best = INFINITY;
            for (int i = 0; i < m->nz; i++)
                if (cabs(m->eig[i]) > 0.0) best = fmin(best, cabs(fa_loop_s_plane(m->eig[i], m->T_outer) - req[r]) / cabs(req[r]));
            worst = fmax(worst, best);
        }
        printf("§7.4.2 %s: worst requested pole %.3g relative from an eigenvalue as run, spectral radius %.6f\n",
               mode ? "design_on = real" : "ideal", worst, m->rho);
        if (mode) {
            ck_assert_int_eq(ctl->real_method, 2);
            ck_assert_msg(worst <= 1e-6, "%.3g", worst);
            ck_assert(m->rho < 1.0);
        } else
            ck_assert(worst > 1e-2);   /* the ideal design misses them as it runs (issue: -2.92 + j9.57) */
    }
    free(c);
    free(ctl);
    free(m);
}
END_TEST

/* The simulator's decay of the tip error against the placed poles: §7.4.2 on two_mass_scheme1
 * with design_on = real, run linear (no Coulomb friction and no compensation of it, a current
 * limit the run never reaches, no quantisation or noise).  After the move, once θnr has
 * arrived, the tip error e = θn - θnr is a free response of the loop: a sum of its modes.  A
 * 4th-order Prony fit (linear prediction by least squares on e sampled every 9 ms, the roots of
 * the predictor) over 0.3 s .. 2.3 s after the reference arrived separates the two slowest pairs;
 * the fast eigenvalues (|z| <= 0.81 per 3 ms period) have decayed by 1e-30 by then.  The fit
 * is exact for a sum of two damped sinusoids, so what it misses is what of the rest is left in
 * the window (the fit's residual, 1.4e-7 of the signal) and the simulator's substeps against
 * the loop model's exact discretisation: it gives the decay rate to 5e-4 and the frequency to
 * 2e-6 (printed); the test holds both to 1 %. */
typedef struct { int n, cap, nm; double *t, *e, *nr; } fa__tail;

static void tail_row(void *ctx, const fa_trace_row *r)
{
    fa__tail *x = ctx;
    if (x->n >= x->cap) return;
    x->t[x->n] = r->t;
    x->e[x->n] = r->theta[x->nm - 1] - r->theta_nr;
    x->nr[x->n] = r->theta_nr;
    x->n++;
}

START_TEST(pp_decay_rate)
{
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    char err[1024];
    fa_arm arm;
    fa_metrics mt;
    const char *sets[] = {"scheme.controller=pole_placement", "scheme.poles=-3.7901 7.3751|-6.6112 23.3499",
                          "scheme.pp_num_deg=2", "scheme.pp_den_deg=1", "scheme.pp_filter_tau=0.002",
                          "scheme.design_on=real", "friction.coulomb=0", "inner.coulomb_comp=0",
                          "motor.current_limit=1000", "sim.duration=4"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme1.ini"), sets, 10);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(ctl->real_method, 2);
    ck_assert(ctl->real_pp_miss <= 1e-6);
    fa__tail x = {0, 200000, ctl->n_masses, NULL, NULL, NULL};
    x.t = malloc(sizeof(double) * (size_t)x.cap);
    x.e = malloc(sizeof(double) * (size_t)x.cap);
    x.nr = malloc(sizeof(double) * (size_t)x.cap);
    fa_sim sim;
    fa_sim_opts so;
    fa_config_sim_opts(c, &so);
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &so, err, sizeof err), 0);
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {NULL, 1, 1, 0, tail_row, &x};
    ck_assert_int_eq(fa_run(c, ctl, &io, &ro, &mt, err, sizeof err), 0);
    fa_sim_free(&sim);
    ck_assert(mt.peak_current < 999.0);   /* never saturated */
    /* when θnr has arrived (to 1e-13 of the move) */
    double move = fabs(c->traj_end - c->traj_start), t_arr = -1.0;
    for (int k = x.n - 1; k >= 0; k--)
        if (fabs(x.nr[k] - c->traj_end) > 1e-13 * move) { t_arr = x.t[k]; break; }
    ck_assert(t_arr > 0.0 && t_arr + 2.4 < c->sim_duration);
    /* e every 9 ms (3 outer periods) over [t_arr + 0.3, t_arr + 2.3] */
    double dt = 0.009, y[400];
    int ny = 0;
    for (int k = 0; k < x.n && ny < 400; k++) {
        double tk = t_arr + 0.3 + ny * dt;
        if (tk > t_arr + 2.3) break;
        if (fabs(x.t[k] - tk) < 1e-9) y[ny++] = x.e[k];
    }
    ck_assert_int_ge(ny, 200);
    /* y[k] = a1 y[k-1] + .. + a4 y[k-4], least squares (normal equations, scaled) */
    double scale = 0.0;
    for (int k = 0; k < ny; k++) scale = fmax(scale, fabs(y[k]));
    ck_assert(scale > 1e-9);
    gsl_matrix *A = gsl_matrix_alloc((size_t)(ny - 4), 4);
    gsl_vector *b = gsl_vector_alloc((size_t)(ny - 4)), *a = gsl_vector_alloc(4), *res = gsl_vector_alloc((size_t)(ny - 4));
    gsl_vector *tau = gsl_vector_alloc(4);
    for (int k = 4; k < ny; k++) {
        for (int j = 0; j < 4; j++) gsl_matrix_set(A, (size_t)(k - 4), (size_t)j, y[k - 1 - j] / scale);
        gsl_vector_set(b, (size_t)(k - 4), y[k] / scale);
    }
    ck_assert_int_eq(gsl_linalg_QR_decomp(A, tau), 0);
    ck_assert_int_eq(gsl_linalg_QR_lssolve(A, tau, b, a, res), 0);
    double rn = gsl_blas_dnrm2(res), bn = gsl_blas_dnrm2(b);
    /* roots of z^4 - a1 z^3 - a2 z^2 - a3 z - a4 */
    double cf[5] = {-gsl_vector_get(a, 3), -gsl_vector_get(a, 2), -gsl_vector_get(a, 1), -gsl_vector_get(a, 0), 1.0}, zr[8];
    gsl_poly_complex_workspace *w = gsl_poly_complex_workspace_alloc(5);
    ck_assert_int_eq(gsl_poly_complex_solve(cf, 5, w, zr), 0);
    gsl_poly_complex_workspace_free(w);
    double complex sfit[4];
    for (int i = 0; i < 4; i++) sfit[i] = clog(zr[2 * i] + I * zr[2 * i + 1]) / dt;
    const double complex req[2] = {-3.7901 + 7.3751 * I, -6.6112 + 23.3499 * I};
    for (int r = 0; r < 2; r++) {
        double complex best = NAN;
        double bd = INFINITY;
        for (int i = 0; i < 4; i++)
            if (cimag(sfit[i]) > 0.0 && cabs(sfit[i] - req[r]) < bd) { bd = cabs(sfit[i] - req[r]); best = sfit[i]; }
        double e_sigma = fabs(creal(best) / creal(req[r]) - 1.0), e_omega = fabs(cimag(best) / cimag(req[r]) - 1.0);
        printf("decay as simulated (linear run, Prony fit, residual %.2g relative): placed %.4f %+.4fj, fitted %.6f %+.6fj rad/s: "
               "decay rate %.2g, frequency %.2g relative\n", bn > 0.0 ? rn / bn : 0.0, creal(req[r]), cimag(req[r]),
               creal(best), cimag(best), e_sigma, e_omega);
        ck_assert_msg(e_sigma <= 0.01 && e_omega <= 0.01, "pole %d: fitted %.6f%+.6fj", r, creal(best), cimag(best));
    }
    gsl_matrix_free(A);
    gsl_vector_free(b);
    gsl_vector_free(a);
    gsl_vector_free(res);
    gsl_vector_free(tau);
    free(x.t);
    free(x.e);
    free(x.nr);
    free(c);
    free(ctl);
}
END_TEST

/* design_on = ideal is the default and changes nothing: the shipped configs' controllers are the
 * same bytes with the key given as with it absent. */
START_TEST(ideal_is_default)
{
    static const char *const cfgs[] = {"single_mass_scheme1.ini", "single_mass_scheme2.ini", "two_mass_scheme1.ini",
                                       "two_mass_scheme2.ini", "two_mass_scheme3.ini", "two_mass_motor_step.ini"};
    fa_config *c = malloc(sizeof *c);
    fa_controllers *a = malloc(sizeof *a), *b = malloc(sizeof *b);
    char err[1024], path[256];
    fa_arm arm;
    const char *sets[] = {"scheme.design_on=ideal"};
    for (size_t k = 0; k < sizeof cfgs / sizeof cfgs[0]; k++) {
        snprintf(path, sizeof path, "data/%s", cfgs[k]);
        fa_test_load(c, path, NULL, 0);
        ck_assert_int_eq(c->design_on, FA_DESIGN_ON_IDEAL);
        fa_config_arm(c, &arm);
        memset(a, 0, sizeof *a);
        ck_assert_msg(fa_controllers_build(c, &arm, a, err, sizeof err) == 0, "%s", err);
        fa_test_load(c, path, sets, 1);
        memset(b, 0, sizeof *b);
        ck_assert_msg(fa_controllers_build(c, &arm, b, err, sizeof err) == 0, "%s", err);
        ck_assert_int_eq(b->real_method, 0);
        ck_assert_msg(!memcmp(&a->inner, &b->inner, sizeof a->inner) && !memcmp(&a->outer, &b->outer, sizeof a->outer),
                      "%s", cfgs[k]);
    }
    free(c);
    free(a);
    free(b);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("real_design");
    TCase *tc = tcase_create("lqr");
    tcase_set_timeout(tc, 600);
    tcase_add_test(tc, lqr_two_mass);
    tcase_add_test(tc, lqr_random_arms);
    suite_add_tcase(s, tc);
    TCase *tp = tcase_create("pole_placement");
    tcase_set_timeout(tp, 300);
    tcase_add_test(tp, pp_two_mass_742);
    tcase_add_test(tp, pp_decay_rate);
    tcase_add_test(tp, ideal_is_default);
    tcase_add_test(tp, pp_random_arms);
    suite_add_tcase(s, tp);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

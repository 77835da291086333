/* SPDX-License-Identifier: GPL-3.0-or-later */
/* bench_step - cost of one control step of the header library.
 *
 *   inner:    fa_inner_loop_step alone (paper a(z), b(z), Coulomb compensation 0.132 A,
 *             2 mrad sign limit, constant decoupling C0)
 *   combined: fa_parabola_eval + fa_feedforward_step + fa_scheme1_step + fa_inner_loop_step
 *
 * The measurements fed to the steps are a recorded closed-loop response: the same
 * controllers driving the project's simulator (data/single_mass_scheme1.ini) through a
 * back-and-forth 200 mrad move, so the branches (Coulomb sign, trajectory phase) change
 * as they do in a real run.  The controller state is restored at the start of every
 * cycle, so each cycle of the benchmark repeats the recorded run exactly (without that,
 * replaying open loop lets R(z)'s integrator drift); that costs < 0.2 instructions/step.  Each step sits in its own noinline function, so a profiler
 * can count that function alone (scripts/run-bench uses callgrind --toggle-collect).
 *
 * Usage: bench_step [--steps N] [--runs R] [--config FILE]   timing, best of R runs
 *        bench_step --count inner|combined N                N steps, nothing timed
 *        bench_step --dump                                  the recorded response as CSV
 * Build with -DFLEXARM_REAL_FLOAT for the single-precision figures (scripts/run-bench
 * does).  Lines starting with "@ " are for scripts/run-bench's summary.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config/config.h"
#include "run/run.h"
#include "sim/sim.h"
#include "flexarm/feedforward.h"
#include "flexarm/inner.h"
#include "flexarm/scheme1.h"
#include "flexarm/trajectory.h"

#if defined(__GNUC__) && !defined(__clang__)
#define BENCH_NOINLINE __attribute__((noinline, noclone))
#elif defined(__GNUC__)
#define BENCH_NOINLINE __attribute__((noinline))
#else
#define BENCH_NOINLINE
#endif

#ifdef FLEXARM_REAL_FLOAT
#define REAL_NAME "float"
#else
#define REAL_NAME "double"
#endif

/* One back-and-forth cycle of the recorded response: 1024 periods of 3 ms = 3.072 s. */
#define TABLE_LEN 1024
#define PERIOD 0.003
#define MOVE_A 8.75        /* [rad/s^2]: the config's 200 mrad deflection allowance / 43.75 */

typedef struct {
    fa_inner_coeffs in_c;
    fa_inner_state in_s;
    fa_parabola_coeffs traj[2];   /* -0.1 -> 0.1 rad, then back */
    fa_feedforward_coeffs ff_c;
    fa_feedforward_state ff_s;
    fa_scheme1_coeffs s1_c;
    fa_scheme1_state s1_s;
} bench_ctl;

typedef struct {
    fa_real t[TABLE_LEN];         /* [s] within the cycle */
    fa_real theta_m[TABLE_LEN];   /* measured motor angle [rad] */
    fa_real tip[TABLE_LEN];       /* measured tip angle θ1 [rad] */
    fa_real theta_mr[TABLE_LEN];  /* motor reference the outer loop produced [rad] */
    unsigned char leg[TABLE_LEN]; /* which of the two moves is active */
} bench_table;

static volatile fa_real sink;

static void bench_ctl_init(bench_ctl *b)
{
    /* the paper's inner loop (eqs. 22, 27-29, §4.1) */
    const fa_real a_num[3] = {FA_R(17.442), FA_R(-2.442), FA_R(0.0)}, a_den[2] = {FA_R(0.0), FA_R(0.0)};
    const fa_real b_num[3] = {FA_R(6.667), FA_R(-5.667), FA_R(0.0)}, b_den[2] = {FA_R(0.0), FA_R(0.0)};
    /* ĝ1 = 1 + (0.06/43.75) s + (1/43.75) s^2 of the single-mass arm g1 = 43.75/(s^2 + 0.06 s + 43.75) */
    const fa_real ff_poly[3] = {FA_R(1.0), FA_R(0.06) / FA_R(43.75), FA_R(1.0) / FA_R(43.75)};
    memset(b, 0, sizeof *b);
    if (fa_inner_loop_init(&b->in_c, a_num, a_den, b_num, b_den, FA_R(0.112985)) != FA_OK) abort();
    b->in_c.coulomb_pos_A = FA_R(0.132);
    b->in_c.coulomb_neg_A = FA_R(0.132);
    b->in_c.sign_limit = FA_R(0.002);
    b->in_c.decoupling = FA_DECOUPLE_CONSTANT;
    b->in_c.c0 = FA_R(0.0761519);
    b->in_c.n_masses = 1;
    /* R(z) = 100 (1 - 1.97 z^-1 + 0.9702 z^-2) / (1 - 1.61 z^-1 + 0.61 z^-2), one section */
    b->s1_c.kind = FA_R_SOS;
    if (fa_sos_init(&b->s1_c.r, FA_R(100.0)) != FA_OK ||
        fa_sos_set_section(&b->s1_c.r, 0, FA_R(1.0), FA_R(-1.97), FA_R(0.9702), FA_R(-1.61), FA_R(0.61)) != FA_OK)
        abort();
    if (fa_feedforward_init(&b->ff_c, ff_poly, 3) != FA_OK) abort();
    if (fa_parabola_init(&b->traj[0], FA_R(0.05), FA_R(-0.1), FA_R(0.1), (fa_real)MOVE_A) != FA_OK ||
        fa_parabola_init(&b->traj[1], (fa_real)(0.05 + TABLE_LEN / 2 * PERIOD), FA_R(0.1), FA_R(-0.1),
                         (fa_real)MOVE_A) != FA_OK)
        abort();
}

static void bench_ctl_reset(bench_ctl *b, fa_real theta_m0)
{
    fa_traj_sample p0 = fa_parabola_eval(&b->traj[0], FA_R(0.0));
    fa_inner_loop_reset(&b->in_c, &b->in_s, theta_m0);
    fa_scheme1_reset(&b->s1_c, &b->s1_s);
    fa_feedforward_reset(&b->ff_c, &b->ff_s, &p0);
}

static inline fa_real combined_body(bench_ctl *b, const fa_parabola_coeffs *traj, fa_real t, fa_real theta_m,
                                    const fa_real *theta_masses, fa_real *theta_mr_out)
{
    fa_traj_sample p = fa_parabola_eval(traj, t);
    fa_real ff = fa_feedforward_step(&b->ff_c, &b->ff_s, &p);
    fa_real theta_mr = fa_scheme1_step(&b->s1_c, &b->s1_s, ff, p.pos, theta_masses[0]);
    *theta_mr_out = theta_mr;
    return fa_inner_loop_step(&b->in_c, &b->in_s, theta_mr, theta_m, theta_masses);
}

/* The two measured functions (exported names: scripts/run-bench counts them by name). */
BENCH_NOINLINE fa_real bench_inner_step(const fa_inner_coeffs *c, fa_inner_state *s, fa_real theta_mr,
                                        fa_real theta_m, const fa_real *theta_masses);
BENCH_NOINLINE fa_real bench_combined_step(bench_ctl *b, const fa_parabola_coeffs *traj, fa_real t, fa_real theta_m,
                                           const fa_real *theta_masses);

BENCH_NOINLINE fa_real bench_inner_step(const fa_inner_coeffs *c, fa_inner_state *s, fa_real theta_mr,
                                        fa_real theta_m, const fa_real *theta_masses)
{
    return fa_inner_loop_step(c, s, theta_mr, theta_m, theta_masses);
}

BENCH_NOINLINE fa_real bench_combined_step(bench_ctl *b, const fa_parabola_coeffs *traj, fa_real t, fa_real theta_m,
                                           const fa_real *theta_masses)
{
    fa_real theta_mr;
    return combined_body(b, traj, t, theta_m, theta_masses, &theta_mr);
}

/* Record one cycle of the closed loop: these controllers (in this build's fa_real) on the
 * simulator configured by cfg_path.  Uses combined_body, not the measured functions, so
 * a profiler counting those sees only the benchmark's own calls. */
static void record_table(const char *cfg_path, bench_table *tab)
{
    static const char *const sets[] = {"sim.duration=4"};
    fa_config cfg;
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts so;
    fa_sample smp;
    bench_ctl b;
    char err[1024];
    int k;
    if (fa_config_load_designed(&cfg, cfg_path, sets, 1, err, sizeof err) != 0) {
        fprintf(stderr, "bench_step: %s\n", err);
        exit(2);
    }
    fa_config_arm(&cfg, &arm);
    fa_config_sim_opts(&cfg, &so);
    so.theta_m0 = -0.1;
    if (fa_sim_init(&sim, &arm, &so, err, sizeof err) != 0) {
        fprintf(stderr, "bench_step: %s\n", err);
        exit(2);
    }
    bench_ctl_init(&b);
    fa_sim_measure(&sim, &smp);
    bench_ctl_reset(&b, (fa_real)smp.theta_m);
    for (k = 0; k < TABLE_LEN; k++) {
        fa_real th[1], theta_mr, t = (fa_real)(k * PERIOD);
        int leg = k >= TABLE_LEN / 2;
        fa_real i_cmd;
        fa_sim_measure(&sim, &smp);
        th[0] = (fa_real)smp.theta[0];
        i_cmd = combined_body(&b, &b.traj[leg], t, (fa_real)smp.theta_m, th, &theta_mr);
        tab->t[k] = t;
        tab->theta_m[k] = (fa_real)smp.theta_m;
        tab->tip[k] = th[0];
        tab->theta_mr[k] = theta_mr;
        tab->leg[k] = (unsigned char)leg;
        fa_sim_step(&sim, (double)i_cmd);
    }
    fa_sim_free(&sim);
}

static void run_inner(const bench_ctl *b0, const bench_table *tab, long n)
{
    bench_ctl b = *b0;
    long k;
    fa_real acc = FA_R(0.0);
    for (k = 0; k < n; k++) {
        int i = (int)(k & (TABLE_LEN - 1));
        if (i == 0) b.in_s = b0->in_s;   /* replay the recorded closed loop exactly */
        acc += bench_inner_step(&b.in_c, &b.in_s, tab->theta_mr[i], tab->theta_m[i], &tab->tip[i]);
    }
    sink = acc;
}

static void run_combined(const bench_ctl *b0, const bench_table *tab, long n)
{
    bench_ctl b = *b0;
    long k;
    fa_real acc = FA_R(0.0);
    for (k = 0; k < n; k++) {
        int i = (int)(k & (TABLE_LEN - 1));
        if (i == 0) { b.in_s = b0->in_s; b.ff_s = b0->ff_s; b.s1_s = b0->s1_s; }
        acc += bench_combined_step(&b, &b.traj[tab->leg[i]], tab->t[i], tab->theta_m[i], &tab->tip[i]);
    }
    sink = acc;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* best (lowest) ns per step over `runs` runs of n steps */
static double time_ns(void (*fn)(const bench_ctl *, const bench_table *, long), const bench_ctl *b,
                      const bench_table *tab, long n, int runs)
{
    double best = -1.0;
    int r;
    fn(b, tab, n / 10 + 1);   /* warm caches and branch predictors */
    for (r = 0; r < runs; r++) {
        double t0 = now_s(), dt;
        fn(b, tab, n);
        dt = (now_s() - t0) * 1e9 / (double)n;
        if (best < 0.0 || dt < best) best = dt;
    }
    return best;
}

int main(int argc, char **argv)
{
    static bench_table tab;
    const char *cfg_path = "data/single_mass_scheme1.ini", *count = NULL;
    long steps = 5000000, count_n = 0;
    int runs = 5, i, dump = 0;
    bench_ctl b;
    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--steps") && i + 1 < argc) steps = atol(argv[++i]);
        else if (!strcmp(argv[i], "--runs") && i + 1 < argc) runs = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--config") && i + 1 < argc) cfg_path = argv[++i];
        else if (!strcmp(argv[i], "--count") && i + 2 < argc) { count = argv[++i]; count_n = atol(argv[++i]); }
        else if (!strcmp(argv[i], "--dump")) dump = 1;
        else {
            fprintf(stderr, "usage: bench_step [--steps N] [--runs R] [--config FILE] | --count inner|combined N | --dump\n");
            return 2;
        }
    }
    if (steps < 1 || runs < 1) { fprintf(stderr, "bench_step: --steps and --runs must be >= 1\n"); return 2; }

    record_table(cfg_path, &tab);
    bench_ctl_init(&b);
    bench_ctl_reset(&b, tab.theta_m[0]);

    if (dump) {   /* the recorded response, to check what the steps are fed */
        printf("t_s,theta_mr_rad,theta_m_rad,tip_rad\n");
        for (i = 0; i < TABLE_LEN; i++)
            printf("%.4f,%.6f,%.6f,%.6f\n", (double)tab.t[i], (double)tab.theta_mr[i], (double)tab.theta_m[i],
                   (double)tab.tip[i]);
        return 0;
    }
    if (count) {
        if (!strcmp(count, "inner")) run_inner(&b, &tab, count_n);
        else if (!strcmp(count, "combined")) run_combined(&b, &tab, count_n);
        else { fprintf(stderr, "bench_step: --count inner or combined\n"); return 2; }
        return 0;
    }

    {
        double ns_inner = time_ns(run_inner, &b, &tab, steps, runs);
        double ns_comb = time_ns(run_combined, &b, &tab, steps, runs);
        printf("bench_step (fa_real = %s, %u bytes), best of %d runs x %ld steps, clock_gettime(CLOCK_MONOTONIC)\n",
               REAL_NAME, (unsigned)sizeof(fa_real), runs, steps);
        printf("  inner loop alone (fa_inner_loop_step)            %8.2f ns/step\n", ns_inner);
        printf("  traj + feedforward + scheme 1 + inner loop       %8.2f ns/step\n", ns_comb);
        printf("@ step.%s.inner.ns %.2f\n", REAL_NAME, ns_inner);
        printf("@ step.%s.combined.ns %.2f\n", REAL_NAME, ns_comb);
    }
    return 0;
}

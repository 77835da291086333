/* SPDX-License-Identifier: GPL-3.0-or-later */
/* bench_sim - simulation speed: simulated seconds per wall-clock second of a whole run
 * (controllers + plant + metrics, as `flexarm-run` does it) for one config: the exact
 * plant and the RK4 plant (the config's substeps) with the trace off, run alternately in
 * the same process, and the exact plant with the trace written to a file in /tmp; then
 * the plant alone (the closed loop's currents replayed into each), with the ratios.
 *
 * Usage: bench_sim [--config FILE] [--duration S] [--runs R] [--trace-off-only] [--ref-substeps N] [--set SECTION.KEY=VALUE]...
 *        bench_sim [--config FILE] [--set ...] --count plant_exact|plant_rk4 N   (N plant periods, untimed)
 *        bench_sim [--config FILE] [--set ...] --count run_exact|run_rk4 N       (one whole run of N periods, untimed)
 *        bench_sim [--config FILE] [--set ...] --count run_trace N   (the same, exact plant, the trace written to /tmp)
 * Defaults: data/single_mass_scheme1.ini (scheme 1; RK4 with its 10 substeps per 3 ms
 * period), 1000 simulated seconds, best of 3 runs; besides, the whole run with RK4 at
 * --ref-substeps (100: the substeps the exact plant's agreement is stated against; 0: not
 * run).  Lines starting with "@ " are for scripts/run-bench's summary.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "config/config.h"
#include "run/run.h"
#include "sim/sim.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* the process's CPU time [s]: on a shared machine, the time the run had a core */
static double cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
static double last_cpu;              /* CPU time of the last timed run [s] */

/* Wall time [s] of one fa_run (simulator set-up excluded), or a negative value on failure. */
static double time_run(const fa_config *cfg, const fa_arm *arm, const fa_controllers *ctl, FILE *trace, int method)
{
    fa_sim sim;
    fa_sim_opts so;
    fa_plant_io io;
    fa_run_opts ro = {0};   /* every option off but those set below (on_row NULL) */
    fa_metrics m;
    char err[1024];
    double t0, dt;
    int rc;
    fa_config_sim_opts(cfg, &so);
    so.method = method;
    if (fa_sim_init(&sim, arm, &so, err, sizeof err) != 0) {
        fprintf(stderr, "bench_sim: %s\n", err);
        return -1.0;
    }
    io = fa_sim_plant_io(&sim);
    ro.trace = trace;
    ro.decimate = 1;
    ro.quiet = 1;
    ro.progress = 0;
    double c0 = cpu_s();
    t0 = now_s();
    rc = fa_run(cfg, ctl, &io, &ro, &m, err, sizeof err);
    if (trace) fflush(trace);
    dt = now_s() - t0;
    last_cpu = cpu_s() - c0;
    fa_sim_free(&sim);
    if (rc != 0) {
        fprintf(stderr, "bench_sim: run failed: %s\n", err);
        return -1.0;
    }
    return dt;
}

/* The plant alone: the recorded current sequence of a closed-loop run replayed open loop
 * into a fresh simulator; wall time [s], or negative on failure. */
static long plant_events, plant_event_periods, plant_one_step;   /* of the last exact plant-alone run */

static double time_plant(const fa_arm *arm, const fa_sim_opts *so0, int method, const double *cur, long n, double *sink)
{
    fa_sim sim;
    fa_sim_opts so = *so0;
    char err[1024];
    double t0, dt;
    so.method = method;
    if (fa_sim_init(&sim, arm, &so, err, sizeof err) != 0) { fprintf(stderr, "bench_sim: %s\n", err); return -1.0; }
    double c0 = cpu_s();
    t0 = now_s();
    for (long k = 0; k < n; k++) fa_sim_step(&sim, cur[k]);
    dt = now_s() - t0;
    last_cpu = cpu_s() - c0;
    *sink += sim.theta_m;
    if (method == FA_SIM_EXACT) {
        plant_events = sim.events;
        plant_event_periods = sim.event_periods;
        plant_one_step = sim.fast_substeps;
    }
    fa_sim_free(&sim);
    return dt;
}

/* One plant period of each method (exported: scripts/run-bench counts their
 * instructions with callgrind, `--count plant_exact|plant_rk4 N`). */
__attribute__((noinline)) void bench_plant_exact_step(fa_sim *s, double i) { fa_sim_step(s, i); }
__attribute__((noinline)) void bench_plant_rk4_step(fa_sim *s, double i) { fa_sim_step(s, i); }

/* One whole run of each method (exported: scripts/run-bench counts its instructions,
 * `--count run_exact|run_rk4 N`, a run of N periods: per period, the whole run's cost). */
__attribute__((noinline)) double bench_run_exact_step(const fa_config *c, const fa_arm *a, const fa_controllers *k)
{
    return time_run(c, a, k, NULL, FA_SIM_EXACT);
}
__attribute__((noinline)) double bench_run_rk4_step(const fa_config *c, const fa_arm *a, const fa_controllers *k)
{
    return time_run(c, a, k, NULL, FA_SIM_RK4);
}

/* One whole run with the trace written to f (`--count run_trace N`, the config's
 * [output] trace_format: scripts/run-bench counts it with callgrind over fewer periods). */
__attribute__((noinline)) double bench_run_trace(const fa_config *c, const fa_arm *a, const fa_controllers *k, FILE *f)
{
    return time_run(c, a, k, f, FA_SIM_EXACT);
}

/* The closed loop's current sequence on the exact plant. */
static double *record_currents(const fa_config *cfg, const fa_arm *arm, const fa_controllers *ctl, long n)
{
    fa_sim sim;
    fa_sim_opts so;
    fa_runner rn;
    fa_sample smp;
    fa_trace_row row;
    char err[1024];
    double *cur = malloc(sizeof(double) * (size_t)n);
    if (!cur) return NULL;
    fa_config_sim_opts(cfg, &so);
    so.method = FA_SIM_EXACT;
    if (fa_sim_init(&sim, arm, &so, err, sizeof err) != 0) { free(cur); return NULL; }
    for (long k = 0; k < n; k++) {
        fa_sim_measure(&sim, &smp);
        if (k == 0) fa_runner_init(&rn, cfg, ctl, &smp);
        cur[k] = fa_runner_step(&rn, &smp, &row);
        fa_sim_step(&sim, cur[k]);
    }
    fa_sim_free(&sim);
    return cur;
}

int main(int argc, char **argv)
{
    const char *cfg_path = "data/single_mass_scheme1.ini";
    double duration = 1000.0, best_off = -1.0, best_on = -1.0, best_rk4 = -1.0, best_ref = -1.0;
    double cpu_off = -1.0, cpu_rk4 = -1.0, cpu_pe = -1.0, cpu_pr = -1.0;   /* best CPU times */
    int runs = 3, i, r, fd, trace_off_only = 0, ref_substeps = 100;
    const char *count = NULL;
    long count_n = 0;
    char set_duration[64], trace_path[] = "/tmp/flexarm-bench-trace-XXXXXX.csv";
    const char *sets[17];
    int n_sets = 1;
    fa_config cfg;
    fa_arm arm;
    fa_controllers ctl;
    char err[1024];
    long trace_bytes = 0, periods;

    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--config") && i + 1 < argc) cfg_path = argv[++i];
        else if (!strcmp(argv[i], "--duration") && i + 1 < argc) duration = atof(argv[++i]);
        else if (!strcmp(argv[i], "--runs") && i + 1 < argc) runs = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--trace-off-only")) trace_off_only = 1;
        else if (!strcmp(argv[i], "--ref-substeps") && i + 1 < argc) ref_substeps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--count") && i + 2 < argc) { count = argv[++i]; count_n = atol(argv[++i]); }
        else if (!strcmp(argv[i], "--set") && i + 1 < argc && n_sets < 17) sets[n_sets++] = argv[++i];
        else {
            fprintf(stderr, "usage: bench_sim [--config FILE] [--duration S] [--runs R] [--trace-off-only] [--ref-substeps N] "
                            "[--set SECTION.KEY=VALUE]...\n");
            return 2;
        }
    }
    if (count) {
        /* N periods of the plant alone on the closed loop's recorded currents (the move,
         * then the hold, as in the timed runs), nothing timed */
        fa_sim sim;
        fa_sim_opts so;
        long np;
        double *cur;
        if (fa_config_load_designed(&cfg, cfg_path, sets + 1, n_sets - 1, err, sizeof err) != 0) { fprintf(stderr, "bench_sim: %s\n", err); return 2; }
        fa_config_arm(&cfg, &arm);
        if (fa_controllers_build(&cfg, &arm, &ctl, err, sizeof err) != 0) { fprintf(stderr, "bench_sim: %s\n", err); return 2; }
        if (!strcmp(count, "run_exact") || !strcmp(count, "run_rk4")) {
            cfg.sim_duration = (double)(count_n > 1 ? count_n - 1 : 0) * cfg.inner_period;   /* N periods */
            double dt = !strcmp(count, "run_exact") ? bench_run_exact_step(&cfg, &arm, &ctl) : bench_run_rk4_step(&cfg, &arm, &ctl);
            printf("%s\n", dt < 0 ? "failed" : "done");
            return dt < 0 ? 1 : 0;
        }
        if (!strcmp(count, "run_trace")) {   /* the exact plant with the trace to a file in /tmp */
            cfg.sim_duration = (double)(count_n > 1 ? count_n - 1 : 0) * cfg.inner_period;
            int tfd = mkstemps(trace_path, 4);
            FILE *tf = tfd >= 0 ? fdopen(tfd, "w") : NULL;
            if (!tf) { perror("bench_sim: trace file"); return 2; }
            double dt = bench_run_trace(&cfg, &arm, &ctl, tf);
            long bytes = ftell(tf);
            fclose(tf);
            remove(trace_path);
            printf("%s\n", dt < 0 ? "failed" : "done");
            fprintf(stderr, "bench_sim: %ld periods, trace (%s) %ld bytes, %.1f per row\n", count_n,
                    cfg.trace_format == FA_TRACE_COMPACT ? "compact" : "full", bytes, (double)bytes / (double)count_n);
            return dt < 0 ? 1 : 0;
        }
        np = count_n > 0 ? count_n : 1;
        if (!(cur = record_currents(&cfg, &arm, &ctl, np))) return 1;
        fa_config_sim_opts(&cfg, &so);
        so.method = !strcmp(count, "plant_exact") ? FA_SIM_EXACT : FA_SIM_RK4;
        if (strcmp(count, "plant_exact") && strcmp(count, "plant_rk4")) { fprintf(stderr, "bench_sim: --count plant_exact|plant_rk4|run_exact|run_rk4 N\n"); return 2; }
        if (fa_sim_init(&sim, &arm, &so, err, sizeof err) != 0) { fprintf(stderr, "bench_sim: %s\n", err); return 1; }
        for (long k = 0; k < count_n; k++) {
            if (so.method == FA_SIM_EXACT) bench_plant_exact_step(&sim, cur[k % np]);
            else bench_plant_rk4_step(&sim, cur[k % np]);
        }
        printf("%.17g\n", sim.theta_m);
        if (so.method == FA_SIM_EXACT)
            fprintf(stderr, "bench_sim: %ld periods, %ld in one step each, %ld with friction events (%ld events)\n",
                    count_n, sim.fast_substeps, sim.event_periods, sim.events);
        fa_sim_free(&sim);
        free(cur);
        return 0;
    }
    if (!(duration > 0.0) || runs < 1) { fprintf(stderr, "bench_sim: --duration > 0 and --runs >= 1\n"); return 2; }
    snprintf(set_duration, sizeof set_duration, "sim.duration=%.17g", duration);
    sets[0] = set_duration;
    if (fa_config_load_designed(&cfg, cfg_path, sets, n_sets, err, sizeof err) != 0) { fprintf(stderr, "bench_sim: %s\n", err); return 2; }
    fa_config_arm(&cfg, &arm);
    if (fa_controllers_build(&cfg, &arm, &ctl, err, sizeof err) != 0) { fprintf(stderr, "bench_sim: %s\n", err); return 2; }
    periods = (long)(cfg.sim_duration / cfg.inner_period + 0.5) + 1;
    fa_config *ref_cfg = NULL;
    if (ref_substeps > 0 && ref_substeps != cfg.sim_substeps) {
        ref_cfg = malloc(sizeof *ref_cfg);
        if (!ref_cfg) return 1;
        *ref_cfg = cfg;
        ref_cfg->sim_substeps = ref_substeps;
    }

    fd = mkstemps(trace_path, 4);
    if (fd < 0) { perror("bench_sim: mkstemps"); return 2; }
    close(fd);
    for (r = 0; r < runs; r++) {
        double dt_off, dt_on = 0.0, dt_rk4, dt_ref = 0.0;
        FILE *f;
        dt_off = time_run(&cfg, &arm, &ctl, NULL, FA_SIM_EXACT);
        if (cpu_off < 0.0 || last_cpu < cpu_off) cpu_off = last_cpu;
        dt_rk4 = time_run(&cfg, &arm, &ctl, NULL, FA_SIM_RK4);
        if (cpu_rk4 < 0.0 || last_cpu < cpu_rk4) cpu_rk4 = last_cpu;
        if (ref_cfg) {   /* RK4 at the substeps the agreement target is stated against */
            dt_ref = time_run(ref_cfg, &arm, &ctl, NULL, FA_SIM_RK4);
            if (dt_ref < 0.0) { remove(trace_path); return 1; }
            if (best_ref < 0.0 || dt_ref < best_ref) best_ref = dt_ref;
        }
        if (!trace_off_only) {
            f = fopen(trace_path, "w");
            if (!f) { perror("bench_sim: trace file"); remove(trace_path); return 2; }
            dt_on = time_run(&cfg, &arm, &ctl, f, FA_SIM_EXACT);
            trace_bytes = ftell(f);
            fclose(f);
        }
        if (dt_off < 0.0 || dt_on < 0.0 || dt_rk4 < 0.0) { remove(trace_path); return 1; }
        if (best_off < 0.0 || dt_off < best_off) best_off = dt_off;
        if (best_rk4 < 0.0 || dt_rk4 < best_rk4) best_rk4 = dt_rk4;
        if (best_on < 0.0 || dt_on < best_on) best_on = dt_on;
    }
    remove(trace_path);

    /* the plant alone, both methods, on the same current sequence */
    double *cur = record_currents(&cfg, &arm, &ctl, periods), best_pe = -1.0, best_pr = -1.0, sink = 0.0;
    fa_sim_opts so;
    if (!cur) { fprintf(stderr, "bench_sim: recording the currents failed\n"); return 1; }
    fa_config_sim_opts(&cfg, &so);
    for (r = 0; r < runs; r++) {
        double pe = time_plant(&arm, &so, FA_SIM_EXACT, cur, periods, &sink);
        if (cpu_pe < 0.0 || last_cpu < cpu_pe) cpu_pe = last_cpu;
        double pr = time_plant(&arm, &so, FA_SIM_RK4, cur, periods, &sink);
        if (cpu_pr < 0.0 || last_cpu < cpu_pr) cpu_pr = last_cpu;
        if (pe < 0.0 || pr < 0.0) { free(cur); return 1; }
        if (best_pe < 0.0 || pe < best_pe) best_pe = pe;
        if (best_pr < 0.0 || pr < best_pr) best_pr = pr;
    }
    free(cur);
    if (!isfinite(sink)) return 1;

    printf("bench_sim: %s, %.0f simulated s = %ld periods of %.4g s, best of %d runs\n",
           cfg.name, cfg.sim_duration, periods, cfg.inner_period, runs);
    printf("  exact plant, trace off      %10.0f x real time  (%8.3f s wall, %6.3f us per period)\n",
           cfg.sim_duration / best_off, best_off, 1e6 * best_off / (double)periods);
    printf("  RK4 plant (%3d substeps)    %10.0f x real time  (%8.3f s wall, %6.3f us per period)\n",
           cfg.sim_substeps, cfg.sim_duration / best_rk4, best_rk4, 1e6 * best_rk4 / (double)periods);
    printf("  exact / RK4                 %10.1f x\n", best_rk4 / best_off);
    if (ref_cfg)
        printf("  RK4 plant (%3d substeps)    %10.0f x real time  (%8.3f s wall, %6.3f us per period): exact / RK4 %.1f x\n",
               ref_substeps, cfg.sim_duration / best_ref, best_ref, 1e6 * best_ref / (double)periods, best_ref / best_off);
    printf("  plant alone, exact          %10.0f x real time  (%8.3f s wall, %6.3f us per period)\n",
           cfg.sim_duration / best_pe, best_pe, 1e6 * best_pe / (double)periods);
    printf("  plant alone, RK4            %10.0f x real time  (%8.3f s wall, %6.3f us per period)\n",
           cfg.sim_duration / best_pr, best_pr, 1e6 * best_pr / (double)periods);
    printf("  plant alone, exact / RK4    %10.1f x\n", best_pr / best_pe);
    printf("  exact plant: %ld of %ld periods in one step each, %ld with friction events (%ld events)\n",
           plant_one_step, periods, plant_event_periods, plant_events);
    printf("  by CPU time (best): whole run exact %.0f x, RK4 %.0f x, ratio %.1f; plant alone exact %.0f x, RK4 %.0f x, ratio %.1f\n",
           cfg.sim_duration / cpu_off, cfg.sim_duration / cpu_rk4, cpu_rk4 / cpu_off, cfg.sim_duration / cpu_pe,
           cfg.sim_duration / cpu_pr, cpu_pr / cpu_pe);
    printf("@ sim.cpu.trace_off.x %.0f\n", cfg.sim_duration / cpu_off);
    printf("@ sim.cpu.rk4.x %.0f\n", cfg.sim_duration / cpu_rk4);
    printf("@ sim.cpu.exact_over_rk4 %.1f\n", cpu_rk4 / cpu_off);
    printf("@ sim.cpu.plant.exact.x %.0f\n", cfg.sim_duration / cpu_pe);
    printf("@ sim.cpu.plant.rk4.x %.0f\n", cfg.sim_duration / cpu_pr);
    printf("@ sim.cpu.plant.exact_over_rk4 %.1f\n", cpu_pr / cpu_pe);
    printf("@ sim.plant.exact.x %.0f\n", cfg.sim_duration / best_pe);
    printf("@ sim.plant.rk4.x %.0f\n", cfg.sim_duration / best_pr);
    printf("@ sim.plant.exact_over_rk4 %.1f\n", best_pr / best_pe);
    if (!trace_off_only)
        printf("  exact plant, trace on       %10.0f x real time  (%8.3f s wall, %6.2f us per period, %.1f MB trace in /tmp)\n",
               cfg.sim_duration / best_on, best_on, 1e6 * best_on / (double)periods, (double)trace_bytes / 1e6);
    printf("@ sim.substeps %d\n", cfg.sim_substeps);
    printf("@ sim.period_s %.9g\n", cfg.inner_period);
    printf("@ sim.trace_off.x %.0f\n", cfg.sim_duration / best_off);
    printf("@ sim.rk4.x %.0f\n", cfg.sim_duration / best_rk4);
    printf("@ sim.exact_over_rk4 %.1f\n", best_rk4 / best_off);
    if (ref_cfg) {
        printf("@ sim.ref.substeps %d\n", ref_substeps);
        printf("@ sim.ref.x %.0f\n", cfg.sim_duration / best_ref);
        printf("@ sim.ref.us_per_period %.3f\n", 1e6 * best_ref / (double)periods);
        printf("@ sim.exact_over_ref %.1f\n", best_ref / best_off);
        free(ref_cfg);
    }
    printf("@ sim.trace_off.us_per_period %.3f\n", 1e6 * best_off / (double)periods);
    printf("@ sim.rk4.us_per_period %.3f\n", 1e6 * best_rk4 / (double)periods);
    if (!trace_off_only) {
        printf("@ sim.trace_on.x %.0f\n", cfg.sim_duration / best_on);
        printf("@ sim.trace_on.us_per_period %.2f\n", 1e6 * best_on / (double)periods);
    }
    return 0;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* bench_sim - simulation speed: simulated seconds per wall-clock second of a whole run
 * (controllers + RK4 plant + metrics, as `flexarm-run` does it) for one config, with the
 * trace off and with the trace written to a file in /tmp.
 *
 * Usage: bench_sim [--config FILE] [--duration S] [--runs R] [--set SECTION.KEY=VALUE]...
 * Defaults: data/single_mass_scheme1.ini (scheme 1, 10 RK4 substeps per 3 ms period),
 * 1000 simulated seconds, best of 3 runs.  Lines starting with "@ " are for
 * scripts/run-bench's summary.
 */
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

/* Wall time [s] of one fa_run (simulator set-up excluded), or a negative value on failure. */
static double time_run(const fa_config *cfg, const fa_arm *arm, const fa_controllers *ctl, FILE *trace)
{
    fa_sim sim;
    fa_sim_opts so;
    fa_plant_io io;
    fa_run_opts ro;
    fa_metrics m;
    char err[1024];
    double t0, dt;
    int rc;
    fa_config_sim_opts(cfg, &so);
    if (fa_sim_init(&sim, arm, &so, err, sizeof err) != 0) {
        fprintf(stderr, "bench_sim: %s\n", err);
        return -1.0;
    }
    io = fa_sim_plant_io(&sim);
    ro.trace = trace;
    ro.decimate = 1;
    ro.quiet = 1;
    ro.progress = 0;
    t0 = now_s();
    rc = fa_run(cfg, ctl, &io, &ro, &m, err, sizeof err);
    if (trace) fflush(trace);
    dt = now_s() - t0;
    fa_sim_free(&sim);
    if (rc != 0) {
        fprintf(stderr, "bench_sim: run failed: %s\n", err);
        return -1.0;
    }
    return dt;
}

int main(int argc, char **argv)
{
    const char *cfg_path = "data/single_mass_scheme1.ini";
    double duration = 1000.0, best_off = -1.0, best_on = -1.0;
    int runs = 3, i, r, fd;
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
        else if (!strcmp(argv[i], "--set") && i + 1 < argc && n_sets < 17) sets[n_sets++] = argv[++i];
        else {
            fprintf(stderr, "usage: bench_sim [--config FILE] [--duration S] [--runs R] [--set SECTION.KEY=VALUE]...\n");
            return 2;
        }
    }
    if (!(duration > 0.0) || runs < 1) { fprintf(stderr, "bench_sim: --duration > 0 and --runs >= 1\n"); return 2; }
    snprintf(set_duration, sizeof set_duration, "sim.duration=%.17g", duration);
    sets[0] = set_duration;
    if (fa_config_load(&cfg, cfg_path, sets, n_sets, err, sizeof err) != 0) { fprintf(stderr, "bench_sim: %s\n", err); return 2; }
    fa_config_arm(&cfg, &arm);
    if (fa_controllers_build(&cfg, &arm, &ctl, err, sizeof err) != 0) { fprintf(stderr, "bench_sim: %s\n", err); return 2; }
    periods = (long)(cfg.sim_duration / cfg.inner_period + 0.5) + 1;

    fd = mkstemps(trace_path, 4);
    if (fd < 0) { perror("bench_sim: mkstemps"); return 2; }
    close(fd);
    for (r = 0; r < runs; r++) {
        double dt_off, dt_on;
        FILE *f;
        dt_off = time_run(&cfg, &arm, &ctl, NULL);
        f = fopen(trace_path, "w");
        if (!f) { perror("bench_sim: trace file"); remove(trace_path); return 2; }
        dt_on = time_run(&cfg, &arm, &ctl, f);
        trace_bytes = ftell(f);
        fclose(f);
        if (dt_off < 0.0 || dt_on < 0.0) { remove(trace_path); return 1; }
        if (best_off < 0.0 || dt_off < best_off) best_off = dt_off;
        if (best_on < 0.0 || dt_on < best_on) best_on = dt_on;
    }
    remove(trace_path);

    printf("bench_sim: %s, %.0f simulated s = %ld periods of %.4g s, %d RK4 substeps each, best of %d runs\n",
           cfg.name, cfg.sim_duration, periods, cfg.inner_period, cfg.sim_substeps, runs);
    printf("  trace off                   %10.0f x real time  (%8.3f s wall, %6.2f us per period)\n",
           cfg.sim_duration / best_off, best_off, 1e6 * best_off / (double)periods);
    printf("  trace on (file in /tmp)     %10.0f x real time  (%8.3f s wall, %6.2f us per period, %.1f MB trace)\n",
           cfg.sim_duration / best_on, best_on, 1e6 * best_on / (double)periods, (double)trace_bytes / 1e6);
    printf("@ sim.substeps %d\n", cfg.sim_substeps);
    printf("@ sim.trace_off.x %.0f\n", cfg.sim_duration / best_off);
    printf("@ sim.trace_on.x %.0f\n", cfg.sim_duration / best_on);
    printf("@ sim.trace_off.us_per_period %.2f\n", 1e6 * best_off / (double)periods);
    printf("@ sim.trace_on.us_per_period %.2f\n", 1e6 * best_on / (double)periods);
    return 0;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* bench_sweep.c - samples per second of flexarm-run sweep (src/sweep): 10 000 samples of a
 * 30 ms motor step (trace off, loop check off: [scheme] allow_unstable) with Coulomb friction
 * and payload drawn, in this process and with two forked processes; and the shipped tip-trajectory
 * configs over a key only the plant reads (the design and the loop check built once, reused) and
 * over one the design reads (built per sample), in the same run.  Prints figures, asserts nothing
 * about speed; `@ key value` lines feed scripts/run-bench's summary. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sweep/sweep.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* samples/s of one sweep, or -1 */
static double run(const char *config, const char *const *sets, int n_sets, const char *const *varies, int n_vary,
                  long samples, int jobs, long *ok)
{
    fa_sweep *s = malloc(sizeof *s);
    fa_vary *v = malloc(FA_SWEEP_MAX_VARY * sizeof *v);
    fa_sweep_result *res = malloc((size_t)samples * sizeof *res);
    char err[1024];
    double rate = -1;
    if (!s || !v || !res) goto done;
    for (int k = 0; k < n_vary; k++)
        if (fa_vary_parse(varies[k], &v[k], err, sizeof err)) { fprintf(stderr, "bench_sweep: %s\n", err); goto done; }
    if (fa_sweep_init(s, config, sets, n_sets, v, n_vary, samples, 1, err, sizeof err)) { fprintf(stderr, "bench_sweep: %s\n", err); goto done; }
    double t0 = now();
    if (fa_sweep_execute(s, jobs, NULL, res, NULL, NULL, err, sizeof err)) { fprintf(stderr, "bench_sweep: %s\n", err); goto done; }
    double dt = now() - t0;
    *ok = 0;
    for (long i = 0; i < samples; i++) *ok += res[i].status == 0;
    rate = (double)samples / dt;
done:
    free(s);
    free(v);
    free(res);
    return rate;
}

int main(int argc, char **argv)
{
    long n = argc > 1 ? strtol(argv[1], NULL, 10) : 10000, ok = 0;
    if (n < 1) { fprintf(stderr, "usage: bench_sweep [SAMPLES]\n"); return 2; }
    const char *tiny[] = {"sim.duration=0.03", "output.trace=false", "scheme.allow_unstable=true"};
    const char *vt[] = {"friction.coulomb=rel-uniform:0:3", "experiment.payload_scale=rel-normal:1:0.1"};
    double r1 = run("data/single_mass_motor_step.ini", tiny, 3, vt, 2, n, 1, &ok);
    if (r1 < 0) return 1;
    printf("sweep: %ld samples of a 30 ms motor step (trace off, no loop check), 1 process: %.0f samples/s (%ld ok)\n", n, r1, ok);
    double r2 = run("data/single_mass_motor_step.ini", tiny, 3, vt, 2, n, 2, &ok);
    if (r2 < 0) return 1;
    printf("sweep: the same, --jobs 2: %.0f samples/s (%ld ok)\n", r2, ok);
    const char *vs[] = {"friction.coulomb=rel-uniform:0:3"}, *vc[] = {"inner.c0=rel-uniform:0.9:1.1"},
               *vn[] = {"sensors.tip_noise_std=uniform:0:2e-4"};
    long m = n / 100 > 20 ? n / 100 : 20;
    double r3 = run("data/two_mass_scheme1.ini", NULL, 0, vs, 1, m, 1, &ok);
    if (r3 < 0) return 1;
    printf("sweep: %ld samples of two_mass_scheme1 as shipped (2 s) over friction.coulomb (the plant's: one design), 1 process: "
           "%.1f samples/s (%ld ok)\n", m, r3, ok);
    double r4 = run("data/two_mass_scheme1.ini", NULL, 0, vc, 1, m, 1, &ok);
    if (r4 < 0) return 1;
    printf("sweep: the same over inner.c0 (the design's: design and loop check per sample): %.1f samples/s (%ld ok); "
           "ratio %.1f\n", r4, ok, r3 / r4);
    double r5 = run("data/single_mass_scheme1.ini", NULL, 0, vn, 1, m, 1, &ok);
    if (r5 < 0) return 1;
    printf("sweep: %ld samples of single_mass_scheme1 over sensors.tip_noise_std (the plant's: one design): %.1f samples/s "
           "(%ld ok)\n", m, r5, ok);
    double r6 = run("data/single_mass_scheme1.ini", NULL, 0, vs, 1, m, 1, &ok);
    if (r6 < 0) return 1;
    printf("sweep: the same over friction.coulomb (read by its closed-loop sizing: designed per sample): %.1f samples/s "
           "(%ld ok)\n", r6, ok);
    printf("@ sweep.tiny.samples_per_s %.0f\n@ sweep.tiny.jobs2.samples_per_s %.0f\n@ sweep.shipped.samples_per_s %.1f\n@ sweep.samples %ld\n",
           r1, r2, r3, n);
    printf("@ sweep.shipped.design_key.samples_per_s %.1f\n@ sweep.shipped.reuse_ratio %.1f\n"
           "@ sweep.single.plant_key.samples_per_s %.1f\n@ sweep.single.sizing_key.samples_per_s %.1f\n", r4, r3 / r4, r5, r6);
    return 0;
}

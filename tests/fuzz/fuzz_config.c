/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fuzz_config.c - libFuzzer harness: the config loader, the design and a short run.
 *
 * Input: a config file, optionally followed by a line "%%" and --set arguments, one per
 * line.  Invariants: the loader returns 0 or 2; an error is "ORIGIN[:LINE]: error: ..."; a
 * loaded config keeps every bound of config.h (period floor, sample count, period ratio,
 * 1..6 masses); building the controllers fails only with a message; a short run returns 0
 * or 1 and, when 0, finite metrics.  Any crash, leak, hang or undefined behaviour is a
 * finding (AddressSanitizer, UndefinedBehaviorSanitizer); scripts/run-fuzz gives each input a
 * few seconds (-timeout), so a hang is reported as a timeout and fails the run. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config/config.h"
#include "run/run.h"
#include "sim/sim.h"

#define MAX_SETS 8

static char path[64];

#define CHECK(c)                                                                                                      \
    do {                                                                                                              \
        if (!(c)) { fprintf(stderr, "fuzz_config: invariant failed: %s (line %d)\n", #c, __LINE__); abort(); }        \
    } while (0)

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void remove_path(void) { unlink(path); }

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    snprintf(path, sizeof path, "/tmp/flexarm-fuzz-%d.ini", (int)getpid());
    atexit(remove_path);
    return 0;
}

static void check_error(const char *err)
{
    CHECK(memchr(err, '\0', 1024) != NULL);
    CHECK(strstr(err, "error: ") != NULL);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const uint8_t *split = NULL;
    for (size_t k = 0; k + 4 <= size; k++)
        if (!memcmp(data + k, "\n%%\n", 4)) { split = data + k; break; }
    size_t cfg_len = split ? (size_t)(split - data) + 1 : size;
    FILE *f = fopen(path, "wb");
    if (!f) return 0;
    fwrite(data, 1, cfg_len, f);
    fclose(f);

    /* --set lines */
    char *sets_buf = NULL;
    const char *sets[MAX_SETS];
    int n_sets = 0;
    if (split) {
        size_t n = size - (size_t)(split + 4 - data);
        sets_buf = malloc(n + 1);
        memcpy(sets_buf, split + 4, n);
        sets_buf[n] = '\0';
        for (char *p = sets_buf; *p && n_sets < MAX_SETS;) {
            char *nl = strchr(p, '\n');
            if (nl) *nl = '\0';
            sets[n_sets++] = p;
            if (!nl) break;
            p = nl + 1;
        }
    }

    fa_config *cfg = malloc(sizeof *cfg);
    fa_controllers *ctl = malloc(sizeof *ctl);
    char err[1024];
    memset(err, 'x', sizeof err);
    int rc = fa_config_load_designed(cfg, path, sets, n_sets, err, sizeof err);
    CHECK(rc == 0 || rc == 2);
    if (rc) {
        check_error(err);
        goto out;
    }
    int n = fa_config_n_masses(cfg);
    CHECK(n >= 1 && n <= FA_MAX_MASSES);
    CHECK(cfg->inner_period >= FA_MIN_PERIOD && cfg->inner_period <= 1.0);
    CHECK(cfg->outer_period >= FA_MIN_PERIOD);
    CHECK(cfg->outer_period / cfg->inner_period <= FA_MAX_PERIOD_RATIO + 0.5);
    CHECK(fa_config_samples(cfg) >= 1 && fa_config_samples(cfg) <= FA_MAX_SAMPLES);
    CHECK(cfg->rig_sample_timeout_periods >= 1);

    /* the harness's own work is bounded whatever the input: closed-loop sizing and
     * feedforward = inner_aware simulate the loop inside the build, so its horizon is at most
     * 4000 inner periods (12 s at the shipped 3 ms; a move that ends later is refused, a path
     * worth fuzzing too) and RK4 takes at most 4 steps a period.  A slow-but-finite input then
     * takes well under the per-input timeout (scripts/run-fuzz), and a timeout is a hang. */
    cfg->sim_duration = fmin(cfg->sim_duration, 4000.0 * cfg->inner_period);
    if (cfg->sim_substeps > 4) cfg->sim_substeps = 4;

    fa_arm arm;
    fa_config_arm(cfg, &arm);
    if (fa_controllers_build(cfg, &arm, ctl, err, sizeof err)) {
        check_error(err);
        goto out;
    }
    CHECK(ctl->outer_ratio >= 1 && ctl->outer_ratio <= FA_MAX_PERIOD_RATIO);

    /* a short run: at most 200 inner periods, a few RK4 steps each */
    cfg->sim_duration = fmin(cfg->sim_duration, 200.0 * cfg->inner_period);
    {
        fa_sim sim;
        fa_sim_opts so;
        fa_metrics m;
        fa_config_sim_opts(cfg, &so);
        if (fa_sim_init(&sim, &arm, &so, err, sizeof err) == 0) {
            fa_plant_io io = fa_sim_plant_io(&sim);
            fa_run_opts ro = {NULL, 1, 1, 0, NULL, NULL};
            int r = fa_run(cfg, ctl, &io, &ro, &m, err, sizeof err);
            CHECK(r == 0 || r == 1);
            if (r == 0) {
                CHECK(m.n_rows == fa_config_samples(cfg));
                CHECK(isfinite(m.tip_ise) && isfinite(m.max_deflection) && isfinite(m.peak_current));
            }
            fa_sim_free(&sim);
        }
    }
out:
    free(cfg);
    free(ctl);
    free(sets_buf);
    return 0;
}

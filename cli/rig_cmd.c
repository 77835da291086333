/* SPDX-License-Identifier: GPL-3.0-or-later */
/* flexarm-run rig / virtual-rig: a real-time session against a rig over a serial port,
 * and the simulated rig that serves one over a pseudo-terminal (docs/rig.md). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "rig/rig_session.h"
#include "run/run.h"
#include "rig/virtual_rig.h"

#define FA__MAX_ARGS 256

/* Split off the options of these commands; the rest goes to the common parser. */
static int split_args(int argc, char **argv, char **rest, int *n_rest, const char **device, int *pty, int *lockstep,
                      fa_vrig_opts *vo, int virtual_rig)
{
    char err[512];
    *n_rest = 0;
    for (int i = 0; i < argc; i++) {
        const char *s = argv[i];
        int takes = !strcmp(s, "--device") || (virtual_rig && !strcmp(s, "--fault"));
        if (takes && i + 1 >= argc) { fprintf(stderr, "flexarm-run: error: %s needs a value\n", s); return 2; }
        if (!strcmp(s, "--device")) *device = argv[++i];
        else if (virtual_rig && !strcmp(s, "--pty")) *pty = 1;
        else if (virtual_rig && !strcmp(s, "--lockstep")) *lockstep = 1;
        else if (virtual_rig && !strcmp(s, "--fault")) {
            if (vo->n_faults >= FA_VRIG_MAX_FAULTS) { fprintf(stderr, "virtual-rig: error: at most %d faults\n", FA_VRIG_MAX_FAULTS); return 2; }
            if (fa_vfault_parse(argv[++i], &vo->faults[vo->n_faults], err, sizeof err)) { fprintf(stderr, "%s\n", err); return 2; }
            vo->n_faults++;
        } else if (*n_rest < FA__MAX_ARGS) rest[(*n_rest)++] = argv[i];
    }
    return 0;
}

static int cmd_rig(int argc, char **argv)
{
    char *rest[FA__MAX_ARGS], err[1024], dir[FA_NAME_MAX * 2];
    int n_rest, pty = 0, lockstep = 0, rc;
    const char *device = NULL;
    fa_vrig_opts vo;
    fa_cli_args a;
    fa_arm arm;
    fa_controllers ctl;
    fa_rig_session_opts so;
    fa_rig_session_result *res = malloc(sizeof *res);
    fa_config *cfg = malloc(sizeof *cfg);
    memset(&vo, 0, sizeof vo);
    if (!cfg || !res) { free(cfg); free(res); return 1; }
    if ((rc = split_args(argc, argv, rest, &n_rest, &device, &pty, &lockstep, &vo, 0)) ||
        (rc = fa_cli_parse_common(n_rest, rest, &a)) || (rc = fa_cli_load(&a, cfg)))
        goto out;
    fa_config_arm(cfg, &arm);
    if (fa_controllers_build(cfg, &arm, &ctl, err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 2; goto out; }
    if (a.out) snprintf(dir, sizeof dir, "%s", a.out);
    else snprintf(dir, sizeof dir, "out/%s", cfg->name);
    if (fa_cli_mkdir_p(dir)) { fprintf(stderr, "flexarm-run: error: cannot create output directory '%s': %s\n", dir, strerror(errno)); rc = 1; goto out; }
    memset(&so, 0, sizeof so);
    so.device = device;
    so.out_dir = dir;
    so.quiet = a.quiet;
    rc = fa_rig_session_run(cfg, &ctl, &so, res, err, sizeof err);
    if (rc) fprintf(stderr, "%s\n", err);
    if (!a.quiet && (rc == 0 || res->periods > 0)) {
        if (rc == 0) fa_metrics_print(stdout, cfg, &res->metrics);
        printf("  rig %s: %ld periods, %ld overruns, %ld samples missed, %ld corrupt frames\n", res->rig_name, res->periods,
               res->overruns, res->samples_missed, res->frames_corrupt);
        printf("  jitter p50/p99/max %.1f/%.1f/%.1f us, latency p50/p99/max %.1f/%.1f/%.1f us\n", res->jitter_p50_us,
               res->jitter_p99_us, res->jitter_max_us, res->latency_p50_us, res->latency_p99_us, res->latency_max_us);
        printf("  wrote %s/trace.csv and %s/summary.ini\n", dir, dir);
    }
out:
    free(cfg);
    free(res);
    return rc;
}

static int cmd_virtual_rig(int argc, char **argv)
{
    char *rest[FA__MAX_ARGS], err[1024];
    int n_rest, pty = 0, lockstep = 0, rc;
    const char *device = NULL;
    fa_vrig_opts vo;
    fa_cli_args a;
    fa_config *cfg = malloc(sizeof *cfg);
    memset(&vo, 0, sizeof vo);
    if (!cfg) return 1;
    if ((rc = split_args(argc, argv, rest, &n_rest, &device, &pty, &lockstep, &vo, 1)) ||
        (rc = fa_cli_parse_common(n_rest, rest, &a)) || (rc = fa_cli_load(&a, cfg)))
        goto out;
    if (pty && device) { fprintf(stderr, "virtual-rig: error: --pty and --device exclude each other\n"); rc = 2; goto out; }
    vo.device = device;
    vo.lockstep = lockstep;
    vo.quiet = a.quiet;
    rc = fa_vrig_serve(cfg, &vo, err, sizeof err);
    if (rc) fprintf(stderr, "%s\n", err);
out:
    free(cfg);
    return rc;
}

int fa_cli_rig(int argc, char **argv) { return cmd_rig(argc, argv); }
int fa_cli_virtual_rig(int argc, char **argv) { return cmd_virtual_rig(argc, argv); }

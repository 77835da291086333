/* SPDX-License-Identifier: GPL-3.0-or-later */
/* flexarm-run rig / virtual-rig: a real-time session against a rig over a serial port,
 * and the simulated rig that serves one over a pseudo-terminal (docs/rig.md). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "base/numeric.h"
#include "cli.h"
#include "config/ini.h"
#include "rig/live_view.h"
#include "rig/rig_session.h"
#include "run/run.h"
#include "rig/virtual_rig.h"

#define FA__RIG_OPTS (FA_OPT_CONFIG | FA_OPT_DEVICE | FA_OPT_OUT | FA_OPT_SET | FA_OPT_QUIET | FA_OPT_RIG_SAFETY | FA_OPT_CPU | FA_OPT_LIVE)
#define FA__VRIG_OPTS (FA_OPT_CONFIG | FA_OPT_DEVICE | FA_OPT_PTY | FA_OPT_LOCKSTEP | FA_OPT_FAULT | FA_OPT_SET | FA_OPT_QUIET | \
                       FA_OPT_START_ANGLE | FA_OPT_SESSIONS | FA_OPT_CPU)

/* --cpu N: -1 when absent, -2 (message printed) when not a CPU number */
static int fa__cpu_arg(const char *cmd, const char *text)
{
    char *end;
    long v;
    if (!text) return -1;
    errno = 0;
    v = strtol(text, &end, 10);
    if (!*text || *end || errno || v < 0 || v > 1023) {
        fprintf(stderr, "%s: error: --cpu '%s' is not a CPU number (0..1023)\n", cmd, text);
        return -2;
    }
    return (int)v;
}

static int cmd_rig(int argc, char **argv)
{
    char err[1024], dir[FA_PATH_MAX], name[4 * FA_PROTO_NAME_LEN];
    int rc;
    fa_cli_args a;
    fa_arm arm;
    fa_controllers ctl;
    fa_rig_session_opts so;
    fa_rig_session_result *res = malloc(sizeof *res);
    fa_config *cfg = malloc(sizeof *cfg);
    if (!cfg || !res) { free(cfg); free(res); return 1; }
    memset(&so, 0, sizeof so);
    if ((rc = fa_cli_parse_common(argc, argv, "rig", FA__RIG_OPTS, &a)) || (rc = fa_cli_load(&a, cfg))) goto out;
    if (a.live) {
        int mode;
        const char *png;
        if (fa_live_parse(a.live, &mode, &png, err, sizeof err)) { fprintf(stderr, "flexarm-run: error: %s\n", err); rc = 2; goto out; }
        if (mode == FA_LIVE_WINDOW && !getenv("DISPLAY")) {
            fprintf(stderr, "flexarm-run: error: --live opens a window and there is no display (DISPLAY is not set); "
                            "--live=png:FILE or --live=term draw without one\n");
            rc = 2;
            goto out;
        }
    }
    if ((so.cpu = fa__cpu_arg("flexarm-run", a.cpu)) == -2) { rc = 2; goto out; }
    fa_config_arm(cfg, &arm);
    if (fa_controllers_build(cfg, &arm, &ctl, err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 2; goto out; }
    if ((rc = fa_cli_check_loop(cfg, &arm, &ctl))) goto out;
    if ((rc = fa_cli_out_dir(&a, cfg, dir, sizeof dir))) goto out;
    if (fa_cli_mkdir_p(dir)) { fprintf(stderr, "flexarm-run: error: cannot create output directory '%s': %s\n", dir, strerror(errno)); rc = 1; goto out; }
    so.device = a.device;
    so.out_dir = dir;
    so.quiet = a.quiet;
    so.accept_design_mismatch = a.accept_design_mismatch;
    so.clear_fault = a.clear_fault;
    so.live = a.live;
    rc = fa_rig_session_run(cfg, &ctl, &so, res, err, sizeof err);
    if (rc) fprintf(stderr, "%s\n", err);
    else fa_verdict_warn(stderr, cfg->name, &res->metrics.verdict);
    if (!a.quiet && (rc == 0 || res->periods > 0)) {
        if (rc == 0) fa_metrics_print(stdout, cfg, &res->metrics);
        printf("  rig %s: %ld periods, %ld overruns, %ld samples missed, %ld corrupt frames\n", fa_ini_escape(res->rig_name, name, sizeof name), res->periods,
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
    char err[1024];
    int rc;
    fa_vrig_opts vo;
    fa_cli_args a;
    fa_config *cfg = malloc(sizeof *cfg);
    memset(&vo, 0, sizeof vo);
    if (!cfg) return 1;
    if ((rc = fa_cli_parse_common(argc, argv, "virtual-rig", FA__VRIG_OPTS, &a))) goto out;
    for (int i = 0; i < a.n_faults; i++) {
        if (vo.n_faults >= FA_VRIG_MAX_FAULTS) { fprintf(stderr, "virtual-rig: error: at most %d faults\n", FA_VRIG_MAX_FAULTS); rc = 2; goto out; }
        if (fa_vfault_parse(a.faults[i], &vo.faults[vo.n_faults], err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 2; goto out; }
        vo.n_faults++;
    }
    if ((rc = fa_cli_load(&a, cfg))) goto out;
    if (a.pty && a.device) { fprintf(stderr, "virtual-rig: error: --pty and --device exclude each other\n"); rc = 2; goto out; }
    if (a.start_angle) {
        double v = 0.0;
        char why[160];
        if (fa_number_parse(a.start_angle, &v, why, sizeof why) || !(fabs(v) <= 4.0 * M_PI)) {
            fprintf(stderr, "virtual-rig: error: --start-angle '%s' is not a motor angle in rad (a decimal number, at most two turns)\n",
                    a.start_angle);
            rc = 2;
            goto out;
        }
        vo.has_start_angle = 1;
        vo.start_angle = v;
    }
    if (a.sessions) {
        char *end;
        long n = strtol(a.sessions, &end, 10);
        if (*end || n < 1 || n > 1000000) {
            fprintf(stderr, "virtual-rig: error: --sessions '%s' is not a number of sessions (1..1000000)\n", a.sessions);
            rc = 2;
            goto out;
        }
        vo.sessions = (int)n;
    }
    if ((vo.cpu = fa__cpu_arg("virtual-rig", a.cpu)) == -2) { rc = 2; goto out; }
    vo.device = a.device;
    vo.lockstep = a.lockstep;
    vo.quiet = a.quiet;
    rc = fa_vrig_serve(cfg, &vo, err, sizeof err);
    if (rc) fprintf(stderr, "%s\n", err);
out:
    free(cfg);
    return rc;
}

int fa_cli_rig(int argc, char **argv) { return cmd_rig(argc, argv); }
int fa_cli_virtual_rig(int argc, char **argv) { return cmd_virtual_rig(argc, argv); }

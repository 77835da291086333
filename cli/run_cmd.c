/* SPDX-License-Identifier: GPL-3.0-or-later */
/* run_cmd.c - flexarm-run run (simulate the experiment) and config-doc. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "config/config.h"
#include "config/ini.h"
#include "base/outfile.h"
#include "run/run.h"
#include "sim/sim.h"

int fa_cli_run(int argc, char **argv)
{
    fa_cli_args a;
    fa_config *cfg = malloc(sizeof *cfg);
    fa_controllers ctl;
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts so;
    fa_metrics m;
    char err[1024] = "", dir[FA_PATH_MAX];
    int rc;
    if (!cfg) return 1;
    if ((rc = fa_cli_parse_common(argc, argv, "run", FA_OPT_CONFIG | FA_OPT_OUT | FA_OPT_SET | FA_OPT_QUIET | FA_OPT_DEVICE | FA_OPT_LIVE | FA_OPT_REALTIME, &a)) ||
        (rc = fa_cli_load(&a, cfg))) { free(cfg); return rc; }
    fa_config_arm(cfg, &arm);
    if (fa_controllers_build(cfg, &arm, &ctl, err, sizeof err)) { fprintf(stderr, "%s\n", err); free(cfg); return 2; }
    double rho = -1.0, rho_T = 0.0;
    if ((rc = fa_cli_check_loop_rho(cfg, &arm, &ctl, &rho, &rho_T))) { free(cfg); return rc; }
    if (cfg->target == FA_TARGET_RIG) {   /* the same experiment against the rig of [rig] device */
        free(cfg);
        return fa_cli_rig(argc, argv);
    }
    if (a.live && !a.realtime) {
        fprintf(stderr, "flexarm-run: error: run --live needs --realtime (a simulation runs faster than it can be watched)\n");
        free(cfg);
        return 2;
    }
    if (a.live && fa_cli_live_check(a.live)) { free(cfg); return 2; }
    if (a.device) {
        fprintf(stderr, "flexarm-run: error: --device needs [experiment] target = rig (or 'flexarm-run rig')\n");
        free(cfg);
        return 2;
    }
    {   /* a loop that does not suit the motor is worth a word before a long run */
        fa_inner_step_figures fig;
        char w[320];
        if (cfg->scheme_type != FA_SCHEME_STANDARD && fa_config_inner_figures(cfg, cfg->inner_design_step, &fig) == 0 &&
            fa_inner_figures_warning(&fig, cfg->inner_accept_overshoot, w, sizeof w))
            fprintf(stderr, "%s: warning: %s\n", cfg->path, w);
        if (cfg->inner_design && !cfg->inner_design_met)
            fprintf(stderr, "%s: warning: [inner] design: %s\n", cfg->path, cfg->inner_design_note);
    }
    fa_config_sim_opts(cfg, &so);
    if (fa_sim_init(&sim, &arm, &so, err, sizeof err)) { fprintf(stderr, "%s: %s\n", cfg->path, err); free(cfg); return 1; }
    if ((rc = fa_cli_out_dir(&a, cfg, dir, sizeof dir)) || fa_cli_mkdir_p(dir)) {
        if (!rc) fprintf(stderr, "flexarm-run: error: cannot create output directory '%s': %s\n", dir, strerror(errno));
        fa_sim_free(&sim);
        free(cfg);
        return rc ? rc : 1;
    }
    /* the earlier run's files go first (a run without a trace leaves no old trace.csv
     * beside its summary); then each output is written to a temporary file and renamed over
     * its name when complete (src/base/outfile.h) */
    fa_outfile tr, sm;
    memset(&tr, 0, sizeof tr);
    if (fa_outfile_remove_stale(dir, fa_run_output_names, err, sizeof err) ||
        (cfg->write_trace && fa_outfile_open(&tr, dir, "trace.csv", err, sizeof err))) {
        fprintf(stderr, "%s\n", err);
        fa_sim_free(&sim);
        free(cfg);
        return 1;
    }
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {tr.f, cfg->trace_decimate, a.quiet, !a.quiet && isatty(2) && cfg->sim_duration > 20.0, NULL, NULL};
    fa_cli_catch_stop(1);
    fa_cli_realtime rt;
    if (a.realtime) fa_cli_realtime_start(&rt, cfg, ctl.n_masses, a.live, a.quiet, &ro);
    rc = fa_run(cfg, &ctl, &io, &ro, &m, err, sizeof err);
    if (a.realtime) fa_cli_realtime_stop(&rt);
    fa_cli_catch_stop(0);
    if (!rc) fa_verdict_check_model(&m.verdict, cfg, rho, rho_T, m.peak_current);
    int sig = rc == FA_RUN_INTERRUPTED ? (int)fa_run_stop : 0;
    char why[FA_PATH_MAX + 1100];   /* the failure, for stderr and summary.ini */
    if (rc && tr.f && fa_outfile_failed(&tr))   /* the file and the reason, like every output (base/outfile.h) */
        snprintf(why, sizeof why, "flexarm-run: error: cannot write %s/trace.csv: %s", dir,
                 strncmp(err, "error: cannot write the trace: ", 31) ? err : err + 31);
    else snprintf(why, sizeof why, "%s: %s", cfg->path, err);
    if (rc) fprintf(stderr, "%s\n", why);   /* err is set exactly when fa_run failed */
    if (tr.f) {
        if (rc && fa_outfile_failed(&tr)) fa_outfile_discard(&tr);   /* cut: absent, never half a trace */
        else if (fa_outfile_commit(&tr, err, sizeof err)) {
            snprintf(why, sizeof why, "%s", err);
            fprintf(stderr, "%s\n", err);
            rc = 1;
        }
    }
    if (fa_outfile_open(&sm, dir, "summary.ini", err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = rc ? rc : 1; }
    else {
        char *esc = malloc(4 * sizeof why);
        fa_metrics_write_ini(sm.f, cfg, &ctl, &m);
        fa_verdict_write_ini(sm.f, &m.verdict, rc);
        if (rc && esc) fprintf(sm.f, "failure = %s\n", fa_ini_escape(why, esc, 4 * sizeof why));
        free(esc);
        if (fa_outfile_commit(&sm, err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = rc ? rc : 1; }
    }
    if (rc == FA_RUN_INTERRUPTED) rc = 128 + sig;   /* 130 SIGINT, 143 SIGTERM */
    if (!rc) fa_verdict_warn(stderr, cfg->name, &m.verdict);
    if (!rc && !a.quiet) {
        fa_metrics_print(stdout, cfg, &m);
        if (cfg->write_trace) printf("  wrote %s/trace.csv and %s/summary.ini\n", dir, dir);
        else printf("  wrote %s/summary.ini\n", dir);
    }
    fa_sim_free(&sim);
    free(cfg);
    return rc;
}

int fa_cli_config_doc(int argc, char **argv)
{
    fa_cli_args a;
    int rc = fa_cli_parse_common(argc, argv, "config-doc", FA_OPT_MAN | FA_OPT_LIST_KEYS, &a);
    if (rc) return rc;
    if (a.list_keys) fa_config_write_key_list(stdout);
    else if (a.man) fa_config_write_doc_man(stdout);
    else fa_config_write_doc_markdown(stdout);
    return 0;
}


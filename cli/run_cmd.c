/* SPDX-License-Identifier: GPL-3.0-or-later */
/* run_cmd.c - flexarm-run run (simulate the experiment) and config-doc. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "config/config.h"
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
    char err[1024] = "", dir[FA_PATH_MAX], path[FA_PATH_MAX + 32];
    int rc;
    if (!cfg) return 1;
    if ((rc = fa_cli_parse_common(argc, argv, "run", FA_OPT_CONFIG | FA_OPT_OUT | FA_OPT_SET | FA_OPT_QUIET | FA_OPT_DEVICE, &a)) ||
        (rc = fa_cli_load(&a, cfg))) { free(cfg); return rc; }
    fa_config_arm(cfg, &arm);
    if (fa_controllers_build(cfg, &arm, &ctl, err, sizeof err)) { fprintf(stderr, "%s\n", err); free(cfg); return 2; }
    if ((rc = fa_cli_check_loop(cfg, &arm, &ctl))) { free(cfg); return rc; }
    if (cfg->target == FA_TARGET_RIG) {   /* the same experiment against the rig of [rig] device */
        free(cfg);
        return fa_cli_rig(argc, argv);
    }
    if (a.device) {
        fprintf(stderr, "flexarm-run: error: --device needs [experiment] target = rig (or 'flexarm-run rig')\n");
        free(cfg);
        return 2;
    }
    {   /* a loop that does not suit the motor is worth a word before a long run */
        fa_inner_step_figures fig;
        if (fa_config_inner_figures(cfg, cfg->inner_design_step, &fig) == 0 &&
            (fig.pole_radius >= 1.0 || fig.overshoot_pct > FA_INNER_WARN_OVERSHOOT_PCT))
            fprintf(stderr, "%s: warning: the inner loop %s (%.4g mrad step: overshoot %.3g %%); "
                    "[inner] design = paper or lead designs a(z), b(z) for this motor\n", cfg->path,
                    fig.pole_radius >= 1.0 ? "is unstable" : "overshoots", 1e3 * fig.step, fig.overshoot_pct);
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
    FILE *trace = NULL;
    if (cfg->write_trace) {
        snprintf(path, sizeof path, "%s/trace.csv", dir);
        trace = fopen(path, "w");
        if (!trace) { fprintf(stderr, "flexarm-run: error: cannot write %s: %s\n", path, strerror(errno)); fa_sim_free(&sim); free(cfg); return 1; }
    }
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {trace, cfg->trace_decimate, a.quiet, !a.quiet && isatty(2) && cfg->sim_duration > 20.0};
    rc = fa_run(cfg, &ctl, &io, &ro, &m, err, sizeof err);
    if (rc) fprintf(stderr, "%s: %s\n", cfg->path, err);   /* err is set exactly when fa_run failed */
    if (trace && (ferror(trace) | fclose(trace))) { fprintf(stderr, "flexarm-run: error: writing %s failed\n", path); rc = 1; }
    snprintf(path, sizeof path, "%s/summary.ini", dir);
    FILE *sf = fopen(path, "w");
    if (!sf) { fprintf(stderr, "flexarm-run: error: cannot write %s: %s\n", path, strerror(errno)); rc = 1; }
    else {
        fa_metrics_write_ini(sf, cfg, &ctl, &m);
        fa_verdict_write_ini(sf, &m.verdict, rc);
        if (ferror(sf) | fclose(sf)) { fprintf(stderr, "flexarm-run: error: writing %s failed\n", path); rc = 1; }
    }
    if (!rc) fa_verdict_warn(stderr, cfg->name, &m.verdict);
    if (!rc && !a.quiet) {
        fa_metrics_print(stdout, cfg, &m);
        printf("  wrote %s/trace.csv and %s/summary.ini\n", dir, dir);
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


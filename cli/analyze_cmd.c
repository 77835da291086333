/* SPDX-License-Identifier: GPL-3.0-or-later */
/* flexarm-run analyze: frequency responses, margins, pole-zero maps and the paper's §2.2
 * and §7 comparisons of a config's loop (src/analysis/analysis.h, docs/analysis.md);
 * writes DIR/analysis.json, CSV files and, with gnuplot, PNG plots from
 * scripts/plot-analysis.gp. */
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "analysis/analysis.h"
#include "analysis/breaks.h"
#include "cli.h"
#include "base/outfile.h"

int fa_cli_analyze(int argc, char **argv)
{
    fa_cli_args a;
    fa_config *cfg = malloc(sizeof *cfg);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_arm arm;
    char err[1024] = "", dir[FA_PATH_MAX], script[PATH_MAX + 64];
    int rc;
    if (!cfg || !ctl) { free(cfg); free(ctl); return 1; }
    if ((rc = fa_cli_parse_common(argc, argv, "analyze", FA_OPT_CONFIG | FA_OPT_OUT | FA_OPT_SET | FA_OPT_QUIET, &a)) ||
        (rc = fa_cli_load(&a, cfg))) goto done;
    fa_config_arm(cfg, &arm);
    if (fa_controllers_build(cfg, &arm, ctl, err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 2; goto done; }
    if ((rc = fa_cli_out_dir(&a, cfg, dir, sizeof dir)) || fa_cli_mkdir_p(dir)) {
        if (!rc) fprintf(stderr, "flexarm-run: error: cannot create output directory '%s': %s\n", dir, strerror(errno));
        rc = rc ? rc : 1;
        goto done;
    }
    /* the earlier analysis's files go first; each file is complete or absent (base/outfile.h) */
    if (fa_outfile_remove_stale(dir, fa_analysis_output_names, err, sizeof err) ||
        fa_outfile_remove_stale(dir, fa_analysis_plot_names, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        rc = 1;
        goto done;
    }
    int w = fa_analysis_write(cfg, &arm, ctl, dir, err, sizeof err);
    if (w) {
        fprintf(stderr, "%s\n", err);
        rc = w != -2 && strchr(err, ':') && strstr(err, ": error:") ? 2 : 1;   /* -2: a file not written */
        goto done;
    }
    int plotted = 0;
    if (fa_cli_find_script("plot-analysis.gp", script, sizeof script)) {
        fprintf(stderr, "flexarm-run: warning: scripts/plot-analysis.gp not found (set FLEXARM_SCRIPTS): no plots\n");
    } else {
        /* gnuplot writes into a private directory; the PNGs are renamed out of it */
        char *pd = fa_outdir_tmp_make(dir, err, sizeof err);
        if (!pd) { fprintf(stderr, "%s\n", err); rc = 1; goto done; }
        int g = fa_cli_gnuplot(script, (const char *const[]){"dir", dir, "outdir", pd, NULL}, NULL);
        /* each plot whole, or an error naming it (a full disk: gnuplot may exit 0 with it cut) */
        int p = fa_cli_plots_commit(pd, dir, g, script, fa_analysis_plot_names, NULL);
        free(pd);
        if (p < 0) fprintf(stderr, "flexarm-run: warning: gnuplot not found: the CSV files are written, no plots\n");
        else if (p) { rc = 1; goto done; }
        plotted = p == 0;
    }
    if (!a.quiet) {
        fa_breaks br;
        if (fa_breaks_compute(cfg, &arm, ctl, &br, err, sizeof err) == 0) fa_breaks_print(stdout, &br);
        printf("analysis written to %s/analysis.json (CSV files%s beside it)\n", dir, plotted ? " and PNG plots" : "");
    }
    rc = 0;
done:
    free(cfg);
    free(ctl);
    return rc;
}

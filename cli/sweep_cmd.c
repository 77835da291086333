/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sweep_cmd.c - flexarm-run sweep: parameter sweeps and Monte Carlo over a config
 * (src/sweep/sweep.h, docs/robustness.md).  Writes DIR/sweep.csv, DIR/sweep.json and, with
 * gnuplot, PNG plots from scripts/plot-sweep.gp; --plan DIR writes the samples as a job list
 * for GNU parallel or a Slurm array, --merge DIR aggregates their runs. */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "base/outfile.h"
#include "sweep/sweep.h"

static const struct option fa__sweep_opts[] = {
    {"vary", required_argument, NULL, 'v'},    {"set", required_argument, NULL, 's'},
    {"samples", required_argument, NULL, 'n'}, {"jobs", required_argument, NULL, 'j'},
    {"seed", required_argument, NULL, 'S'},    {"out", required_argument, NULL, 'o'},
    {"plan", required_argument, NULL, 'P'},    {"merge", required_argument, NULL, 'M'},
    {"quiet", no_argument, NULL, 'q'},         {"program", required_argument, NULL, 'X'},
    {NULL, 0, NULL, 0},
};

static int fa__long_arg(const char *opt, const char *v, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long x = strtol(v, &end, 10);
    if (end == v || *end || errno || x < lo || x > hi) {
        fprintf(stderr, "flexarm-run: error: %s must be an integer from %ld to %ld (got '%s')\n", opt, lo, hi, v);
        return 2;
    }
    *out = x;
    return 0;
}

static double fa__now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

typedef struct {
    double t0, last;
} fa__progress;

static void fa__show_progress(void *user, long done, long total)
{
    fa__progress *pr = user;
    double t = fa__now();
    if (done < total && t - pr->last < 0.1) return;
    pr->last = t;
    char line[200];
    fa_sweep_progress_line(line, sizeof line, done, total, t - pr->t0);
    fprintf(stderr, "\r%s\033[K%s", line, done == total ? "\n" : "");
}

/* Write DIR/NAME through a temporary file renamed into place: a failed sweep never leaves a
 * half-written aggregate where an old one was. */
/* What a sweep writes into its directory (besides a plan's files and runs): the tables, the
 * plot labels, gnuplot's log and the plots, scatter_K.png for each possible --vary. */
static const char *const *fa__sweep_output_names(void)
{
    static char scatter[FA_SWEEP_MAX_VARY][24];
    static const char *names[FA_SWEEP_MAX_VARY + 6];
    if (!names[0]) {
        int k = 0;
        names[k++] = "sweep.csv";
        names[k++] = "sweep.json";
        names[k++] = "sweep_labels.gp";
        names[k++] = "plot.log";
        names[k++] = "histograms.png";
        for (int p = 0; p < FA_SWEEP_MAX_VARY; p++) {
            snprintf(scatter[p], sizeof scatter[p], "scatter_%d.png", p + 1);
            names[k++] = scatter[p];
        }
        names[k] = NULL;
    }
    return names;
}

/* The limits the samples' summaries state, for the plots' limit lines: per key the samples that
 * give it and its smallest and largest value (a band when a --vary moves it). */
static void fa__write_limits(FILE *f, const fa_sweep *s, const fa_sweep_result *res)
{
    for (int k = 0; k < FA_SWEEP_N_LIMITS; k++) {
        long n = 0;
        double lo = 0, hi = 0;
        for (long i = 0; i < s->n_samples; i++) {
            char *end;
            double x = strtod(res[i].lim[k], &end);
            if (end == res[i].lim[k] || *end) continue;
            if (!n || x < lo) lo = x;
            if (!n || x > hi) hi = x;
            n++;
        }
        fprintf(f, "lim_%s_n = %ld\nlim_%s_lo = %.10g\nlim_%s_hi = %.10g\n", fa_sweep_limit_keys[k], n,
                fa_sweep_limit_keys[k], lo, fa_sweep_limit_keys[k], hi);
    }
}

static int fa__write_file(const char *dir, const char *name, const fa_sweep *s, const fa_sweep_result *res, int what)
{
    fa_outfile o;
    char err[2 * FA_PATH_MAX];
    if (fa_outfile_open(&o, dir, name, err, sizeof err)) { fprintf(stderr, "%s\n", err); return 1; }
    int bad = 0;
    if (what == 0) fa_sweep_write_csv(o.f, s, res);
    else if (what == 1) bad = fa_sweep_write_json(o.f, s, res) != 0;
    else {
        fa_sweep_write_plot_labels(o.f, s);
        fa__write_limits(o.f, s, res);
    }
    if (bad && !fa_outfile_failed(&o)) {   /* not a write that failed: memory */
        fa_outfile_discard(&o);
        fprintf(stderr, "flexarm-run: error: cannot write %s/%s: out of memory\n", dir, name);
        return 1;
    }
    /* whole, or the file and the reason (base/outfile.h) */
    if (fa_outfile_commit(&o, err, sizeof err)) { fprintf(stderr, "%s\n", err); return 1; }
    return 0;
}

/* The PNGs from the sweep's files (scripts/plot-sweep.gp), when gnuplot is there: 0 (*plotted:
 * they were made), or 1 with the message printed.  jobs gnuplots share the plots (a scatter plot
 * per varied key and the histograms), each its own; their messages go to plot.log, one after
 * the other. */
static int fa__sweep_plots(const char *dir, const fa_sweep *s, long jobs, int *plotted)
{
    char err[2048] = "";
    char script[PATH_MAX + 64];
    *plotted = 0;
    if (fa_cli_find_script("plot-sweep.gp", script, sizeof script)) {
        fprintf(stderr, "flexarm-run: warning: scripts/plot-sweep.gp not found (set FLEXARM_SCRIPTS): no plots\n");
    } else {
        char log[FA_PATH_MAX + 16];   /* gnuplot's notes (an empty range adjusted, ...) */
        snprintf(log, sizeof log, "%s/plot.log", dir);
        /* gnuplot writes into a private directory; the PNGs are renamed out of it */
        char *pd = fa_outdir_tmp_make(dir, err, sizeof err);
        if (!pd) { fprintf(stderr, "%s\n", err); return 1; }
        int parts = (int)(jobs < s->n_vary + 1 ? jobs : s->n_vary + 1), g = 0;
        if (parts < 1) parts = 1;
        if (parts > FA_SWEEP_MAX_VARY + 1) parts = FA_SWEEP_MAX_VARY + 1;
        pid_t pid[FA_SWEEP_MAX_VARY + 1];
        char plog[FA_SWEEP_MAX_VARY + 1][FA_PATH_MAX + 32], part[FA_SWEEP_MAX_VARY + 1][16], nparts[16];
        snprintf(nparts, sizeof nparts, "%d", parts);
        for (int k = 0; k < parts; k++) {   /* the first writes plot.log, the others beside the PNGs */
            snprintf(part[k], sizeof part[k], "%d", k);
            if (k) snprintf(plog[k], sizeof plog[k], "%s/plot.%d.log", pd, k);
            else snprintf(plog[k], sizeof plog[k], "%s", log);
            pid[k] = fa_cli_gnuplot_start(script, (const char *const[]){"dir", dir, "outdir", pd, "part", part[k], "parts",
                                                                      nparts, NULL}, plog[k]);
        }
        for (int k = 0; k < parts; k++) {
            int gk = fa_cli_gnuplot_wait(pid[k]);
            if (gk && (g == 0 || gk < 0)) g = gk;
        }
        for (int k = 1; k < parts; k++) {   /* the others' messages after the first's */
            FILE *in = fopen(plog[k], "r"), *out = in ? fopen(log, "a") : NULL;
            char buf[4096];
            size_t nr;
            while (out && (nr = fread(buf, 1, sizeof buf, in)) > 0) fwrite(buf, 1, nr, out);
            if (out) fclose(out);
            if (in) fclose(in);
            remove(plog[k]);
        }
        /* the plots this sweep draws: each whole, or an error naming it (a full disk: gnuplot
         * may exit 0 with a plot cut) */
        char scatter[FA_SWEEP_MAX_VARY][24];
        const char *expected[FA_SWEEP_MAX_VARY + 2];
        int ne = 0;
        for (int p = 0; p < s->n_vary; p++) {
            snprintf(scatter[p], sizeof scatter[p], "scatter_%d.png", p + 1);
            expected[ne++] = scatter[p];
        }
        expected[ne++] = "histograms.png";
        expected[ne] = NULL;
        int pc = fa_cli_plots_commit(pd, dir, g, script, expected, fa__sweep_output_names());
        free(pd);
        if (pc < 0) fprintf(stderr, "flexarm-run: warning: gnuplot not found: sweep.csv and sweep.json are written, no plots\n");
        else if (pc > 0) {
            if (g > 0) fprintf(stderr, "  (gnuplot's messages: %s/plot.log)\n", dir);
            return 1;
        }
        *plotted = pc == 0;
    }
    return 0;
}

/* The closing lines: the samples by status, the time, the files. */
static void fa__sweep_report(const fa_sweep *s, const fa_sweep_result *res, double elapsed, long jobs, const char *dir,
                             int plotted)
{
    long count[FA_SWEEP_N_STATUS] = {0};
    for (long i = 0; i < s->n_samples; i++) count[res[i].status]++;
    printf("sweep %s: %ld samples in %.3g s (%.4g samples/s, %ld job%s):", s->config_name, s->n_samples, elapsed,
           elapsed > 0 ? (double)s->n_samples / elapsed : 0.0, jobs, jobs == 1 ? "" : "s");
    for (int st = 0; st < FA_SWEEP_N_STATUS; st++)
        if (count[st]) printf(" %s %ld", fa_sweep_status_name(st), count[st]);
    long n_set, n_unset;
    fa_sweep_count_settled(res, s->n_samples, &n_set, &n_unset);
    printf("; settled %ld of %ld (the output in its band for a period of the first mode before the end)\n", n_set,
           s->n_samples);
    fa_sweep_write_reuse(stdout, s, res);
    printf("  wrote %s/sweep.csv and %s/sweep.json%s\n", dir, dir, plotted ? " and PNG plots" : "");
}

int fa_cli_sweep(int argc, char **argv)
{
    const char *varies[FA_SWEEP_MAX_VARY], *sets[FA_SWEEP_MAX_SETS];
    const char *config = NULL, *out = NULL, *plan = NULL, *merge = NULL, *program = NULL;
    int n_vary = 0, n_sets = 0, quiet = 0, c, rc = 2;
    long samples = 0, jobs = 1, seed = 1;
    char err[2048] = "", dir[FA_PATH_MAX], abscfg[PATH_MAX];
    fa_sweep *s = NULL;
    fa_vary *vary = malloc(FA_SWEEP_MAX_VARY * sizeof *vary);
    fa_sweep_result *res = NULL;
    if (!vary) return 1;
    char **av = argv - 1;
    int ac = argc + 1;
    optind = 0;
    opterr = 0;
    while ((c = getopt_long(ac, av, ":qj:", fa__sweep_opts, NULL)) != -1) {
        const char *word = av[optind - 1];
        switch (c) {
        case '?':
            fprintf(stderr, "flexarm-run: error: unknown option '%.*s' for 'sweep' (see --help)\n", (int)strcspn(word, "="), word);
            goto done;
        case ':':
            fprintf(stderr, "flexarm-run: error: %.*s needs a value\n", (int)strcspn(word, "="), word);
            goto done;
        case 'v':
            if (n_vary >= FA_SWEEP_MAX_VARY) { fprintf(stderr, "--vary: error: more than %d given\n", FA_SWEEP_MAX_VARY); goto done; }
            if (fa_vary_parse(optarg, &vary[n_vary], err, sizeof err)) { fprintf(stderr, "%s\n", err); goto done; }
            varies[n_vary++] = optarg;
            break;
        case 's':
            if (n_sets >= FA_SWEEP_MAX_SETS) { fprintf(stderr, "--set: error: more than %d overrides\n", FA_SWEEP_MAX_SETS); goto done; }
            sets[n_sets++] = optarg;
            break;
        case 'n': if (fa__long_arg("--samples", optarg, 1, FA_SWEEP_MAX_SAMPLES, &samples)) goto done; break;
        case 'j': if (fa__long_arg("--jobs", optarg, 1, 256, &jobs)) goto done; break;
        case 'S': if (fa__long_arg("--seed", optarg, 0, 2147483647L, &seed)) goto done; break;
        case 'o': out = optarg; break;
        case 'P': plan = optarg; break;
        case 'M': merge = optarg; break;
        case 'X': program = optarg; break;
        case 'q': quiet = 1; break;
        }
    }
    for (int i = optind; i < ac; i++) {
        if (config) { fprintf(stderr, "flexarm-run: error: unexpected argument '%s' (one CONFIG only)\n", av[i]); goto done; }
        config = av[i];
    }
    (void)varies;
    s = malloc(sizeof *s);
    if (!s) { rc = 1; goto done; }
    if (merge) {
        if (config || n_vary || n_sets || plan || samples) {
            fprintf(stderr, "flexarm-run: error: sweep --merge DIR takes the sweep from DIR/plan.txt: no CONFIG, --vary, --set, --samples or --plan\n");
            goto done;
        }
        if ((rc = fa_sweep_plan_read(s, merge, err, sizeof err))) { fprintf(stderr, "%s\n", err); goto done; }
    } else {
        if (!config) { fprintf(stderr, "flexarm-run: error: no CONFIG given (see --help)\n"); goto done; }
        if (plan && out) { fprintf(stderr, "flexarm-run: error: --plan DIR is the output directory: no --out\n"); goto done; }
        if (plan) {   /* the jobs may run from anywhere: the config by its absolute path */
            if (!realpath(config, abscfg)) { fprintf(stderr, "%s: error: cannot read config: %s\n", config, strerror(errno)); goto done; }
            config = abscfg;
        }
        if ((rc = fa_sweep_init(s, config, sets, n_sets, vary, n_vary, samples, (unsigned long)seed, err, sizeof err))) {
            fprintf(stderr, "%s\n", err);
            goto done;
        }
    }
    rc = 2;
    if (program && !plan) { fprintf(stderr, "flexarm-run: error: --program PATH goes with --plan DIR (the program the planned jobs call)\n"); goto done; }
    if (plan) {   /* the jobs call this very binary by its absolute path, unless told otherwise */
        char self[PATH_MAX];
        if (!program && realpath("/proc/self/exe", self)) program = self;
        if (program && snprintf(s->program, sizeof s->program, "%s", program) >= (int)sizeof s->program) {
            fprintf(stderr, "flexarm-run: error: --program: the path is longer than %d characters\n", (int)sizeof s->program - 1);
            goto done;
        }
    }
    {
        int n = out ? snprintf(dir, sizeof dir, "%s", out)
                : plan ? snprintf(dir, sizeof dir, "%s", plan)
                : merge ? snprintf(dir, sizeof dir, "%s", merge) : snprintf(dir, sizeof dir, "out/%s-sweep", s->config_name);
        if (n < 0 || (size_t)n + 64 >= sizeof dir || !dir[0]) { fprintf(stderr, "flexarm-run: error: bad output directory\n"); goto done; }
    }
    if (fa_cli_mkdir_p(dir)) { fprintf(stderr, "flexarm-run: error: cannot create output directory '%s': %s\n", dir, strerror(errno)); rc = 1; goto done; }
    if (plan) {
        if (fa_sweep_plan_write(s, dir, err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 1; goto done; }
        if (!quiet)
            printf("sweep plan: %ld samples in %s/jobs.txt (one flexarm-run per line)\n"
                   "  run them:   parallel < %s/jobs.txt   (or sbatch %s/slurm.sh)\n"
                   "  then:       flexarm-run sweep --merge %s\n",
                   s->n_samples, dir, dir, dir, dir);
        rc = 0;
        goto done;
    }
    /* the earlier sweep's files go first (a sweep of fewer parameters leaves no stale scatter
     * plot); each file is complete or absent (base/outfile.h) */
    if (fa_outfile_remove_stale(dir, fa__sweep_output_names(), err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 1; goto done; }
    res = malloc((size_t)s->n_samples * sizeof *res);
    if (!res) { fprintf(stderr, "flexarm-run: error: out of memory for %ld samples\n", s->n_samples); rc = 1; goto done; }
    fa__progress pr = {fa__now(), 0};
    int show = !quiet && isatty(2);
    if (fa_sweep_execute(s, (int)jobs, merge, res, show ? fa__show_progress : NULL, &pr, err, sizeof err)) {
        if (show) fputc('\n', stderr);
        fprintf(stderr, "%s\n", err);
        rc = 1;
        goto done;
    }
    double elapsed = fa__now() - pr.t0;
    long missing = 0;
    for (long i = 0; i < s->n_samples; i++) missing += res[i].status == FA_SWEEP_MISSING;
    if (fa__write_file(dir, "sweep.csv", s, res, 0) || fa__write_file(dir, "sweep.json", s, res, 1) ||
        fa__write_file(dir, "sweep_labels.gp", s, res, 2)) { rc = 1; goto done; }
    int plotted = 0;
    if (fa__sweep_plots(dir, s, jobs, &plotted)) { rc = 1; goto done; }
    if (!quiet) fa__sweep_report(s, res, elapsed, jobs, dir, plotted);
    if (missing) {
        fprintf(stderr, "flexarm-run: error: %ld of %ld planned runs have no summary.ini (status 'missing' in sweep.csv)\n",
                missing, s->n_samples);
        rc = 1;
        goto done;
    }
    rc = 0;
done:
    free(vary);
    free(s);
    free(res);
    return rc;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sweep.h - parameter sweeps and Monte Carlo over a config (docs/robustness.md).
 *
 * A sweep is a nominal config, the user's --set overrides, and one or more `--vary KEY=SPEC`.
 * Sample i is the nominal config plus one --set per varied key: exactly what
 * `flexarm-run run CONFIG --set ...` runs, so each sample can be reproduced on its own.
 * Random draws come from a GSL generator seeded from (seed, i) alone, so the samples do not
 * depend on the order they run in nor on the number of processes.
 *
 * SPEC (KEY may be several keys joined by '+', all set from the same draw):
 *   v1,v2,...          the values, as written in a config (any key type but lists/matrices)
 *   lin:a:b:n          n values from a to b, equally spaced (n >= 1; n = 1 gives a)
 *   log:a:b:n          n values from a to b, equally spaced in log (a, b > 0)
 *   uniform:lo:hi      a uniform draw in [lo, hi)
 *   normal:mu:sigma    a normal draw
 *   rel-list:f1,f2,... rel-lin:a:b:n  rel-log:a:b:n  rel-uniform:lo:hi  rel-normal:mu:sigma
 *                      the same, as factors of the nominal value; a list or matrix key has
 *                      each element scaled (the only way to vary one)
 * The lists and ranges form a grid (every combination, the last --vary fastest); the
 * distributions are drawn per sample.  Without --samples a sweep of lists and ranges runs
 * the grid once; with --samples N sample i takes grid point i mod (grid size).
 */
#ifndef FLEXARM_SWEEP_H
#define FLEXARM_SWEEP_H

#include <stdint.h>
#include <stdio.h>

#include "config/config.h"
#include "run/verdict.h"

#define FA_SWEEP_MAX_VARY 16       /* --vary options */
#define FA_SWEEP_MAX_LINKED 8      /* keys joined by '+' in one --vary */
#define FA_SWEEP_MAX_VALUES 256    /* values of a list SPEC */
#define FA_SWEEP_MAX_SETS 64       /* the user's --set overrides */
#define FA_SWEEP_MAX_FIGS 16       /* summary figures of a sample */
#define FA_SWEEP_FIG_LEN 32        /* a figure as summary.ini writes it */
#define FA_SWEEP_MAX_SAMPLES 100000000L
#define FA_SWEEP_POINT_TEXT 65536  /* the --set texts of one sample */

typedef enum { FA_SPEC_LIST = 0, FA_SPEC_LIN, FA_SPEC_LOG, FA_SPEC_UNIFORM, FA_SPEC_NORMAL } fa_spec_kind;

/* One --vary KEY=SPEC. */
typedef struct {
    char text[512];                /* KEY=SPEC as given */
    char column[192];              /* its sweep.csv column: the keys and [unit] or [rel] */
    int n_keys;
    char section[FA_SWEEP_MAX_LINKED][32], key[FA_SWEEP_MAX_LINKED][48];
    int kind;                      /* fa_spec_kind */
    int rel;                       /* factors of the nominal value */
    double a, b;                   /* lin/log: from a to b; uniform: lo, hi; normal: mu, sigma */
    int n;                         /* lin/log: points; list: values */
    char values[FA_SWEEP_MAX_VALUES][64];   /* list: each value as given */
    double factor[FA_SWEEP_MAX_VALUES];     /* rel-list: the factors */
    /* against the nominal config (fa_sweep_init) */
    fa_key_value nominal[FA_SWEEP_MAX_LINKED];
} fa_vary;

/* Parse KEY=SPEC (syntax only): 0, or -1 with "--vary: error: ..." in err. */
int fa_vary_parse(const char *arg, fa_vary *v, char *err, size_t errlen);
/* Points of a list or range (1 for a distribution). */
int fa_vary_grid_size(const fa_vary *v);
/* Is it drawn at random? */
static inline int fa_vary_random(const fa_vary *v) { return v->kind == FA_SPEC_UNIFORM || v->kind == FA_SPEC_NORMAL; }

/* A figure of sweep.csv: a [summary] key of summary.ini. */
typedef struct {
    const char *key;               /* in summary.ini */
    const char *column;            /* in sweep.csv (the key, with its unit as a suffix) */
    const char *unit;              /* for plots and sweep.json */
    const char *label;             /* for plots */
    int worse;                     /* +1: larger |value| is worse; 0: no worst case */
    int minus1_unset;              /* -1 means "did not settle / not reached" */
} fa_sweep_fig;

typedef struct {
    char config[FA_PATH_MAX];      /* CONFIG as given */
    char config_name[FA_NAME_MAX];
    char program[FA_PATH_MAX];     /* the flexarm-run a sample's command calls ("": by name) */
    int n_sets;
    char sets[FA_SWEEP_MAX_SETS][1024];
    int n_vary;
    fa_vary vary[FA_SWEEP_MAX_VARY];
    long n_samples, grid;
    unsigned long seed;
    int seed_sensors;              /* each sample's seed is its [sensors] seed too */
    int exp_kind;                  /* of the nominal config */
    int n_figs;
    fa_sweep_fig figs[FA_SWEEP_MAX_FIGS];
    int closed_loop_sizing;        /* the nominal config sizes its move by the closed loop */
    int no_reuse;                  /* every sample builds its own design (FLEXARM_SWEEP_NO_REUSE=1) */
} fa_sweep;

/* Load the nominal config (with sets), resolve every --vary against it and count the samples
 * (samples <= 0: the grid's size, which needs no distribution).  0, or 2 with a message
 * ("FILE:LINE: error:" or "--vary: error:") in err. */
int fa_sweep_init(fa_sweep *s, const char *config, const char *const *sets, int n_sets, const fa_vary *vary,
                  int n_vary, long samples, unsigned long seed, char *err, size_t errlen);

/* Sample i's seed: a hash of (seed, i), 32 bits, never 0. */
uint32_t fa_sweep_sample_seed(unsigned long seed, long index);

/* One sample: its --set texts (the user's, then one per varied key, then [sensors] seed) and its
 * parameter columns. */
typedef struct {
    long index;
    uint32_t seed;
    int n_sets;
    const char *sets[FA_SWEEP_MAX_SETS + FA_SWEEP_MAX_VARY * FA_SWEEP_MAX_LINKED + 1];
    const char *column[FA_SWEEP_MAX_VARY];   /* sweep.csv's parameter cells */
    double value[FA_SWEEP_MAX_VARY];         /* the same as numbers (NAN: not a number) */
    size_t used;
    char text[FA_SWEEP_POINT_TEXT];
} fa_sweep_point;

/* 0, or -1 with a message (a value too long to write). */
int fa_sweep_point_make(const fa_sweep *s, long index, fa_sweep_point *p, char *err, size_t errlen);

/* What happened to a sample: a run verdict (fa_run_status) or one of these. */
enum { FA_SWEEP_INVALID = FA_STATUS_N,        /* the sample's config is refused (bad value) */
       FA_SWEEP_REFUSED = FA_STATUS_N + 1,    /* `run` refuses its loop (unstable as it runs) */
       FA_SWEEP_MISSING = FA_STATUS_N + 2,    /* merge: no summary.ini */
       FA_SWEEP_N_STATUS = FA_STATUS_N + 3 };
const char *fa_sweep_status_name(int status);

/* The limits a sample's summary.ini states, which the plots draw beside the figures. */
#define FA_SWEEP_N_LIMITS 3
extern const char *const fa_sweep_limit_keys[FA_SWEEP_N_LIMITS];

typedef struct {
    long index;
    uint32_t seed;
    int status;
    int settled;                   /* summary.ini's `settled`: 1 yes, 0 no, -1 not given */
    char fig[FA_SWEEP_MAX_FIGS][FA_SWEEP_FIG_LEN];   /* "" when summary.ini has none */
    char lim[FA_SWEEP_N_LIMITS][FA_SWEEP_FIG_LEN];   /* its limits, as fa_sweep_limit_keys (plots only) */
    char msg[240];
    int built;                     /* the sample built the design and the loop model (1), or reused them (0) */
} fa_sweep_result;
/* How many results settled (`settled = yes`) and how many did not (`settled = no`). */
void fa_sweep_count_settled(const fa_sweep_result *res, long n, long *settled, long *not_settled);

/* Run one sample in this process, as `run` would (trace off): 0, or -1 on an internal error
 * (no memory).  A refused or failing sample is a status, not an error. */
int fa_sweep_run_point(const fa_sweep *s, const fa_sweep_point *p, fa_sweep_result *r);
/* The same from the summary.ini a separate run wrote into run_dir (merge). */
int fa_sweep_merge_point(const fa_sweep *s, const fa_sweep_point *p, const char *run_dir, fa_sweep_result *r);
/* What the samples reuse: a sample builds the design (fa_controllers_build) and the loop model
 * once per distinct value of the varied keys those stages read (the key table's readers,
 * config.h), and reuses them otherwise; the results are those of samples built alone.  Written
 * to f: each varied key and the stages that read it, and how many samples built their own. */
void fa_sweep_write_reuse(FILE *f, const fa_sweep *s, const fa_sweep_result *res);
/* Fill r's figures and status from summary.ini text. */
void fa_sweep_result_from_summary(const fa_sweep *s, const char *text, fa_sweep_result *r);

/* Run (merge_dir NULL) or merge (runs under merge_dir/runs/) every sample, with jobs processes
 * (fork; results merged by index).  progress(user, done, total) is called in this process as
 * samples finish (may be NULL).  0, or 1 with a message. */
typedef void (*fa_sweep_progress_fn)(void *user, long done, long total);
int fa_sweep_execute(const fa_sweep *s, int jobs, const char *merge_dir, fa_sweep_result *res,
                     fa_sweep_progress_fn progress, void *user, char *err, size_t errlen);

/* The command that reproduces sample i: flexarm-run run CONFIG --set ... (shell-quoted). */
int fa_sweep_command(const fa_sweep *s, const fa_sweep_point *p, const char *extra, char *buf, size_t len);

/* sweep.csv and sweep.json; the plot labels (gnuplot) for scripts/plot-sweep.gp. */
void fa_sweep_write_csv(FILE *f, const fa_sweep *s, const fa_sweep_result *res);
int fa_sweep_write_json(FILE *f, const fa_sweep *s, const fa_sweep_result *res);
void fa_sweep_write_plot_labels(FILE *f, const fa_sweep *s);

/* --plan DIR: plan.txt (what --merge rebuilds the sweep from), jobs.txt (one `flexarm-run run`
 * per sample, for GNU parallel), index.tsv and slurm.sh (a Slurm job array).  0, or 1 with a
 * message.  fa_sweep_plan_read: the sweep of DIR/plan.txt (0, or 2 with a message). */
int fa_sweep_plan_write(const fa_sweep *s, const char *dir, char *err, size_t errlen);
int fa_sweep_plan_read(fa_sweep *s, const char *dir, char *err, size_t errlen);

/* The progress line: done/total, a bar, the rate and the time left (for a terminal). */
void fa_sweep_progress_line(char *buf, size_t len, long done, long total, double elapsed_s);

#endif

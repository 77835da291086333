/* SPDX-License-Identifier: GPL-3.0-or-later */
/* plan.c - a sweep as a job list for an existing engine (GNU parallel, a Slurm job array) and
 * back: plan.txt holds what defines the sweep, so `sweep --merge DIR` rebuilds the same
 * samples and reads each run's summary.ini (sweep.h, docs/robustness.md). */
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "base/outfile.h"
#include "sweep/sweep.h"

#define FA__PLAN_MAGIC "# flexarm-run sweep plan 1"

/* a line of plan.txt holds no line break */
static int fa__one_line(const char *s) { return !strchr(s, '\n') && !strchr(s, '\r'); }

/* The plan's four files: each goes to a temporary file beside its name (base/outfile.h), and
 * all four take their names only when every one was written whole; else none does, the
 * earlier plan's files stay as they were and the message names the file that failed and why. */
enum { FA__PLAN_TXT, FA__JOBS, FA__INDEX, FA__SLURM, FA__PLAN_FILES };
static const char *const fa__plan_names[FA__PLAN_FILES] = {"plan.txt", "jobs.txt", "index.tsv", "slurm.sh"};

int fa_sweep_plan_write(const fa_sweep *s, const char *dir, char *err, size_t errlen)
{
    char absdir[PATH_MAX], runs[FA_PATH_MAX + 64];
    fa_outfile o[FA__PLAN_FILES];
    FILE *f, *idx;
    int rc = 1, k;
    memset(o, 0, sizeof o);
    if (!realpath(dir, absdir)) { snprintf(err, errlen, "sweep: error: %s: %s", dir, strerror(errno)); return 1; }
    snprintf(runs, sizeof runs, "%s/runs", absdir);
    if (mkdir(runs, 0777) && errno != EEXIST) { snprintf(err, errlen, "sweep: error: cannot create %s: %s", runs, strerror(errno)); return 1; }
    for (int i = 0; i < s->n_sets; i++)
        if (!fa__one_line(s->sets[i])) { snprintf(err, errlen, "--set: error: a line break in a value cannot be planned"); return 1; }
    if (!fa__one_line(s->config)) { snprintf(err, errlen, "sweep: error: a line break in the config path cannot be planned"); return 1; }
    fa_sweep_point *p = malloc(sizeof *p);
    size_t cmdlen = FA_SWEEP_POINT_TEXT + 2 * FA_PATH_MAX + 256;
    char *cmd = malloc(cmdlen), *extra = malloc(FA_PATH_MAX + 128);
    if (!p || !cmd || !extra) { snprintf(err, errlen, "sweep: error: out of memory"); goto done; }
    for (k = 0; k < FA__PLAN_FILES; k++)
        if (fa_outfile_open(&o[k], absdir, fa__plan_names[k], err, errlen)) goto done;
    /* plan.txt: what --merge rebuilds the sweep from */
    f = o[FA__PLAN_TXT].f;
    fprintf(f, "%s\n# what defines the sweep; `flexarm-run sweep --merge DIR` rebuilds its samples from it\n", FA__PLAN_MAGIC);
    fprintf(f, "config=%s\nseed=%lu\nsamples=%ld\n", s->config, s->seed, s->n_samples);
    for (int i = 0; i < s->n_sets; i++) fprintf(f, "set=%s\n", s->sets[i]);
    for (int v = 0; v < s->n_vary; v++) fprintf(f, "vary=%s\n", s->vary[v].text);
    if (fa_outfile_close(&o[FA__PLAN_TXT], err, errlen)) goto done;
    /* jobs.txt (GNU parallel), index.tsv and slurm.sh (a job array) */
    f = o[FA__JOBS].f;
    idx = o[FA__INDEX].f;
    fprintf(idx, "index\tseed\trun_dir\n");
    for (long i = 0; i < s->n_samples; i++) {
        if (fa_sweep_point_make(s, i, p, err, errlen)) goto done;
        for (int j = 0; j < p->n_sets; j++)
            if (!fa__one_line(p->sets[j])) { snprintf(err, errlen, "--vary: error: a line break in a value cannot be planned"); goto done; }
        /* the run directory is quoted like the rest when it needs to be */
        snprintf(extra, FA_PATH_MAX + 128, "--set output.trace=false --out %s/runs/%06ld --quiet", absdir, i);
        if (strpbrk(absdir, " \t'\"\\$`*?[]{}()<>|&;!#~")) {
            char *q = extra;
            q += sprintf(q, "--set output.trace=false --out '");
            for (const char *c = absdir; *c && q < extra + FA_PATH_MAX + 64; c++) {
                if (*c == '\'') { strcpy(q, "'\\''"); q += 4; }
                else *q++ = *c;
            }
            sprintf(q, "/runs/%06ld' --quiet", i);
        }
        if (fa_sweep_command(s, p, extra, cmd, cmdlen)) { snprintf(err, errlen, "sweep: error: the command of sample %ld is too long", i); goto done; }
        fprintf(f, "%s\n", cmd);
        fprintf(idx, "%ld\t%lu\t%s/runs/%06ld\n", i, (unsigned long)p->seed, absdir, i);
        /* the first failed write ends it, naming its file */
        if (ferror(f) && fa_outfile_close(&o[FA__JOBS], err, errlen)) goto done;
        if (ferror(idx) && fa_outfile_close(&o[FA__INDEX], err, errlen)) goto done;
    }
    if (fa_outfile_close(&o[FA__JOBS], err, errlen) || fa_outfile_close(&o[FA__INDEX], err, errlen)) goto done;
    f = o[FA__SLURM].f;
    fprintf(f, "#!/bin/sh\n"
               "# A Slurm job array over the %ld samples of this plan: task i runs line i + 1 of jobs.txt.\n"
               "#   sbatch slurm.sh            (all of them; Slurm's MaxArraySize may ask for parts:)\n"
               "#   sbatch --array=0-999 --export=ALL,OFFSET=1000 slurm.sh   (samples 1000-1999)\n"
               "# then: flexarm-run sweep --merge %s\n"
               "#SBATCH --job-name=flexarm-sweep\n"
               "#SBATCH --array=0-%ld\n"
               "set -eu\n"
               "i=$((SLURM_ARRAY_TASK_ID + ${OFFSET:-0}))\n"
               "line=$(sed -n \"$((i + 1))p\" '%s/jobs.txt')\n"
               "[ -n \"$line\" ] || { echo \"slurm.sh: no sample $i in jobs.txt\" >&2; exit 1; }\n"
               "eval \"$line\"\n",
            s->n_samples, absdir, s->n_samples - 1, absdir);
    {
        mode_t mask = umask(0);
        umask(mask);
        fchmod(fileno(f), 0777 & ~mask);   /* executable, as sbatch and a shell take it */
    }
    if (fa_outfile_close(&o[FA__SLURM], err, errlen)) goto done;
    /* all four whole: each takes its name */
    for (k = 0; k < FA__PLAN_FILES; k++)
        if (fa_outfile_commit(&o[k], err, errlen)) goto done;
    rc = 0;
done:
    for (k = 0; k < FA__PLAN_FILES; k++) fa_outfile_discard(&o[k]);
    free(p);
    free(cmd);
    free(extra);
    return rc;
}

int fa_sweep_plan_read(fa_sweep *s, const char *dir, char *err, size_t errlen)
{
    char path[FA_PATH_MAX + 64], line[4096], config[FA_PATH_MAX] = "";
    const char *sets[FA_SWEEP_MAX_SETS];
    char (*setbuf)[1024] = malloc(FA_SWEEP_MAX_SETS * sizeof *setbuf);
    fa_vary *vary = malloc(FA_SWEEP_MAX_VARY * sizeof *vary);
    int n_sets = 0, n_vary = 0, lineno = 0, rc = 2, magic = 0;
    long samples = -1;
    unsigned long seed = 1;
    FILE *f = NULL;
    if (!setbuf || !vary) { snprintf(err, errlen, "sweep: error: out of memory"); goto done; }
    snprintf(path, sizeof path, "%s/plan.txt", dir);
    f = fopen(path, "r");
    if (!f) { snprintf(err, errlen, "%s: error: cannot read the plan: %s (made by sweep --plan DIR)", path, strerror(errno)); goto done; }
    while (fgets(line, sizeof line, f)) {
        lineno++;
        size_t l = strlen(line);
        if (l && line[l - 1] == '\n') line[--l] = '\0';
        else if (!feof(f)) { snprintf(err, errlen, "%s:%d: error: line too long", path, lineno); goto done; }
        if (lineno == 1) { magic = !strcmp(line, FA__PLAN_MAGIC); if (!magic) break; continue; }
        if (!line[0] || line[0] == '#') continue;
        char *eq = strchr(line, '=');
        if (!eq) { snprintf(err, errlen, "%s:%d: error: not key=value", path, lineno); goto done; }
        *eq = '\0';
        const char *v = eq + 1;
        if (!strcmp(line, "config")) snprintf(config, sizeof config, "%s", v);
        else if (!strcmp(line, "seed")) seed = strtoul(v, NULL, 10);
        else if (!strcmp(line, "samples")) samples = strtol(v, NULL, 10);
        else if (!strcmp(line, "set")) {
            if (n_sets >= FA_SWEEP_MAX_SETS) { snprintf(err, errlen, "%s:%d: error: too many set lines", path, lineno); goto done; }
            snprintf(setbuf[n_sets], sizeof setbuf[0], "%s", v);
            sets[n_sets] = setbuf[n_sets];
            n_sets++;
        } else if (!strcmp(line, "vary")) {
            char e[512];
            if (n_vary >= FA_SWEEP_MAX_VARY) { snprintf(err, errlen, "%s:%d: error: too many vary lines", path, lineno); goto done; }
            if (fa_vary_parse(v, &vary[n_vary], e, sizeof e)) { snprintf(err, errlen, "%s:%d: %s", path, lineno, e); goto done; }
            n_vary++;
        } else { snprintf(err, errlen, "%s:%d: error: unknown key '%s'", path, lineno, line); goto done; }
    }
    if (!magic) { snprintf(err, errlen, "%s:1: error: not a sweep plan (made by sweep --plan DIR)", path); goto done; }
    if (!config[0] || samples < 1) { snprintf(err, errlen, "%s: error: the plan has no config or samples", path); goto done; }
    rc = fa_sweep_init(s, config, sets, n_sets, vary, n_vary, samples, seed, err, errlen);
done:
    if (f) fclose(f);
    free(setbuf);
    free(vary);
    return rc;
}

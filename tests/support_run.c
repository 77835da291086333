/* SPDX-License-Identifier: GPL-3.0-or-later */
/* support_run.c - see support_run.h */
#include "support_run.h"

#include <check.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

void fa_test_load(fa_config *cfg, const char *path, const char *const *sets, int n_sets)
{
    char err[1024];
    int rc = fa_config_load(cfg, path, sets, n_sets, err, sizeof err);
    ck_assert_msg(rc == 0, "config %s failed to load: %s", path, err);
}

int fa_test_simulate(const fa_config *cfg, fa_metrics *m, const char *trace_path)
{
    fa_arm arm;
    fa_controllers ctl;
    fa_sim sim;
    fa_sim_opts so;
    char err[1024];
    fa_config_arm(cfg, &arm);
    int rc = fa_controllers_build(cfg, &arm, &ctl, err, sizeof err);
    ck_assert_msg(rc == 0, "controllers: %s", err);
    fa_config_sim_opts(cfg, &so);
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &so, err, sizeof err), 0);
    FILE *f = trace_path ? fopen(trace_path, "w") : NULL;
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {f, 1, 1, 0};
    rc = fa_run(cfg, &ctl, &io, &ro, m, err, sizeof err);
    if (f) fclose(f);
    fa_sim_free(&sim);
    return rc;
}

const char *fa_test_tmpfile(const char *text, const char *suffix)
{
    static char paths[16][64];
    static int slot;
    char *p = paths[slot++ % 16];
    snprintf(p, 64, "/tmp/flexarm-test-XXXXXX%s", suffix ? suffix : "");
    int fd = mkstemps(p, suffix ? (int)strlen(suffix) : 0);
    ck_assert_msg(fd >= 0, "mkstemps failed");
    size_t n = strlen(text);
    ck_assert_int_eq((long)write(fd, text, n), (long)n);
    close(fd);
    return p;
}

char *fa_test_slurp(const char *path, long *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = malloc((size_t)n + 1);
    if (b && fread(b, 1, (size_t)n, f) != (size_t)n) { free(b); b = NULL; }
    if (b) b[n] = '\0';
    fclose(f);
    if (len) *len = n;
    return b;
}

const char *fa_test_bin(void)
{
    const char *b = getenv("FLEXARM_RUN");
    return b && *b ? b : "build/flexarm-run";
}

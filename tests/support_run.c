/* SPDX-License-Identifier: GPL-3.0-or-later */
/* support_run.c - see support_run.h */
#include "support_run.h"

#include "sim/sim.h"

#include <math.h>
#include <stdio.h>

#include <check.h>
#include <glob.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

void fa_test_load(fa_config *cfg, const char *path, const char *const *sets, int n_sets)
{
    char err[1024];
    int rc = fa_config_load_designed(cfg, path, sets, n_sets, err, sizeof err);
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
    fa_run_opts ro = {f, 1, 1, 0, NULL, NULL};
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

const char *const fa_test_shipped[FA_TEST_N_SHIPPED] = {
    "single_mass_motor_step.ini", "single_mass_scheme1.ini", "single_mass_scheme2.ini", "two_mass_motor_step.ini",
    "two_mass_scheme1.ini",       "two_mass_scheme2.ini",    "two_mass_scheme3.ini"};

int fa_test_shipped_is_data_ini(void)
{
    glob_t g;
    size_t n = glob("data/*.ini", 0, NULL, &g) == 0 ? g.gl_pathc : 0;
    int ok = n == FA_TEST_N_SHIPPED;
    if (!ok) fprintf(stderr, "data/*.ini: %zu configs, the test list %d\n", n, FA_TEST_N_SHIPPED);
    for (size_t i = 0; ok && i < g.gl_pathc; i++)
        if (strcmp(g.gl_pathv[i] + 5, fa_test_shipped[i])) {
            fprintf(stderr, "data/*.ini: %s where the test list has %s\n", g.gl_pathv[i], fa_test_shipped[i]);
            ok = 0;
        }
    globfree(&g);
    return ok;
}

const char *fa_test_bin(void)
{
    const char *b = getenv("FLEXARM_RUN");
    return b && *b ? b : "build/flexarm-run";
}

int fa_test_random_chain(gsl_rng *r, int n, int outer_6ms, fa_test_chain_text *t, const char **sets)
{
    double K[FA_MAX_MASSES + 1][FA_MAX_MASSES + 1] = {{0}}, mass[FA_MAX_MASSES], flex = 0.0;
    for (int i = 0; i < n; i++) {
        double k = 5.0 * pow(10.0, 1.3 * gsl_rng_uniform(r));
        mass[i] = 0.05 + 0.15 * gsl_rng_uniform(r);
        K[i][i] += k; K[i + 1][i + 1] += k; K[i][i + 1] -= k; K[i + 1][i] -= k;
        flex += 1.0 / k;
    }
    double cpl = n > 1 ? -(0.05 + 0.75 * gsl_rng_uniform(r)) / flex : 0.0;
    K[0][0] += cpl; K[n][n] += cpl; K[0][n] -= cpl; K[n][0] -= cpl;
    /* ℳ, 𝒜 = -K_ΘΘ, ℬ = -K_Θm; the hub torque from the same springs, scaled to N·m */
    char *pm = t->M, *pa = t->A, *pb = t->B, *ph = t->H, *pr = t->R1;
    const double sc = 2e-3;
    pm += sprintf(pm, "beam.M="); pa += sprintf(pa, "beam.A="); pb += sprintf(pb, "beam.B=");
    ph += sprintf(ph, "coupling.H="); pr += sprintf(pr, "scheme.lqr_R1=");
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            pm += sprintf(pm, "%s%.9g", j ? " " : (i ? "|" : ""), i == j ? mass[i] : 0.0);
            pa += sprintf(pa, "%s%.9g", j ? " " : (i ? "|" : ""), -K[i + 1][j + 1]);
        }
        pb += sprintf(pb, "%s%.9g", i ? " " : "", -K[i + 1][0]);
        ph += sprintf(ph, "%s%.9g", i ? " " : "", sc * K[0][i + 1]);
    }
    for (int i = 0; i < 2 * n; i++) pr += sprintf(pr, "%s%s", i ? " " : "", i < n ? (i == n - 1 ? "2" : "1") : "0");
    snprintf(t->h, sizeof t->h, "coupling.h=%.9g", sc * K[0][0]);
    snprintf(t->T, sizeof t->T, "scheme.period=%s", outer_6ms ? "0.006" : "0.003");
    sets[0] = t->M; sets[1] = t->A; sets[2] = t->B; sets[3] = t->H; sets[4] = t->h; sets[5] = t->R1; sets[6] = t->T;
    return 7;
}

int fa_test_simulate_ctl(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, double duration, fa_metrics *m)
{
    fa_config *cc = malloc(sizeof *cc);
    fa_sim sim;
    fa_sim_opts so;
    char err[512];
    ck_assert_ptr_nonnull(cc);
    *cc = *c;
    cc->sim_duration = duration;
    fa_config_sim_opts(cc, &so);
    ck_assert_int_eq(fa_sim_init(&sim, arm, &so, err, sizeof err), 0);
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {NULL, 1, 1, 0, NULL, NULL};
    int rc = fa_run(cc, ctl, &io, &ro, m, err, sizeof err);
    fa_sim_free(&sim);
    free(cc);
    return rc;
}

const char *fa_test_config_without(const char *path, const char *const *prefixes)
{
    long len;
    char *txt = fa_test_slurp(path, &len), *out = txt ? malloc((size_t)len + 1) : NULL, *o = out;
    ck_assert_msg(txt && out, "cannot read %s", path);
    *o = '\0';
    for (char *line = strtok(txt, "\n"); line; line = strtok(NULL, "\n")) {
        int drop = 0;
        for (const char *const *q = prefixes; *q && !drop; q++) drop = !strncmp(line, *q, strlen(*q));
        if (!drop) o += sprintf(o, "%s\n", line);
    }
    const char *t = fa_test_tmpfile(out, ".ini");
    free(txt);
    free(out);
    return t;
}

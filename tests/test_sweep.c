/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_sweep.c - sweeps and Monte Carlo (src/sweep): SPEC parsing and refusals, grid values
 * and order, the moments of the drawn distributions against their statistical bounds,
 * relative specs on scalars, lists and matrices (random 1-6 mass arms), per-sample seeds,
 * the same results for any number of processes, a sample equal to a run of its config, and
 * samples that reuse a design equal to samples built alone. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include "config/config.h"
#include "run/run.h"
#include "sim/sim.h"
#include "support_run.h"
#include "sweep/sweep.h"

#define TINY FA_TEST_DATA("single_mass_motor_step.ini")

static fa_vary *vary_parse(const char *arg)
{
    static fa_vary v[4];
    static int slot;
    char err[512];
    fa_vary *p = &v[slot++ % 4];
    ck_assert_msg(fa_vary_parse(arg, p, err, sizeof err) == 0, "%s: %s", arg, err);
    return p;
}

static void vary_refused(const char *arg, const char *why)
{
    fa_vary *v = malloc(sizeof *v);
    char err[512] = "";
    ck_assert_msg(fa_vary_parse(arg, v, err, sizeof err) != 0, "%s was accepted", arg);
    ck_assert_msg(!strncmp(err, "--vary: error: ", 15) && strstr(err, why), "%s: '%s' (expected '%s')", arg, err, why);
    free(v);
}

/* A sweep of CONFIG; fails the test on error. */
static fa_sweep *sweep_make(const char *config, const char *const *sets, int n_sets, const char *const *varies, int n_vary,
                            long samples, unsigned long seed)
{
    fa_sweep *s = malloc(sizeof *s);
    fa_vary *v = malloc(FA_SWEEP_MAX_VARY * sizeof *v);
    char err[1024];
    for (int k = 0; k < n_vary; k++)
        ck_assert_msg(fa_vary_parse(varies[k], &v[k], err, sizeof err) == 0, "%s", err);
    ck_assert_msg(fa_sweep_init(s, config, sets, n_sets, v, n_vary, samples, seed, err, sizeof err) == 0, "%s", err);
    free(v);
    return s;
}

static int sweep_refused(const char *config, const char *vary, long samples, const char *why)
{
    fa_sweep *s = malloc(sizeof *s);
    fa_vary *v = malloc(sizeof *v);
    char err[1024] = "";
    ck_assert(fa_vary_parse(vary, v, err, sizeof err) == 0);
    int rc = fa_sweep_init(s, config, NULL, 0, v, 1, samples, 1, err, sizeof err);
    ck_assert_msg(rc == 2 && strstr(err, why), "%s: rc %d '%s' (expected '%s')", vary, rc, err, why);
    free(s);
    free(v);
    return 0;
}

/* the value of section.key=... among a point's --set texts */
static const char *set_of(const fa_sweep_point *p, const char *key)
{
    size_t l = strlen(key);
    for (int i = 0; i < p->n_sets; i++)
        if (!strncmp(p->sets[i], key, l) && p->sets[i][l] == '=') return p->sets[i] + l + 1;
    return NULL;
}

START_TEST(test_spec_parse)
{
    fa_vary *v = vary_parse("friction.coulomb=0,0.5e-2, 1");
    ck_assert(v->kind == FA_SPEC_LIST && !v->rel && v->n == 3 && v->n_keys == 1);
    ck_assert_str_eq(v->section[0], "friction");
    ck_assert_str_eq(v->key[0], "coulomb");
    ck_assert_str_eq(v->values[1], "0.5e-2");
    ck_assert_str_eq(v->values[2], "1");
    v = vary_parse("sim.method=exact,rk4");
    ck_assert(v->kind == FA_SPEC_LIST && v->n == 2 && !strcmp(v->values[1], "rk4"));
    v = vary_parse("beam.A+beam.B+coupling.H=rel-uniform:0.8:1.2");
    ck_assert(v->n_keys == 3 && v->rel && v->kind == FA_SPEC_UNIFORM && v->a == 0.8 && v->b == 1.2);
    ck_assert_str_eq(v->key[2], "H");
    v = vary_parse("experiment.payload_scale=log:0.5:2:5");
    ck_assert(v->kind == FA_SPEC_LOG && v->n == 5 && fa_vary_grid_size(v) == 5);
    v = vary_parse("inner.a=rel-lin:0.7:1.3:7");
    ck_assert(v->kind == FA_SPEC_LIN && v->rel && v->n == 7);
    v = vary_parse("friction.coulomb=rel-list:0,1,3");
    ck_assert(v->kind == FA_SPEC_LIST && v->rel && v->n == 3 && v->factor[2] == 3.0);
    v = vary_parse("motor.K=normal:0.1:0.01");
    ck_assert(v->kind == FA_SPEC_NORMAL && v->a == 0.1 && v->b == 0.01 && fa_vary_grid_size(v) == 1 && fa_vary_random(v));
    v = vary_parse("friction.coulomb=list:1,2");
    ck_assert(v->kind == FA_SPEC_LIST && v->n == 2);

    vary_refused("friction.coulomb", "is not KEY=SPEC");
    vary_refused("coulomb=1,2", "is not section.key");
    vary_refused("friction.coulomb=", "is not KEY=SPEC");
    vary_refused("friction.coulomb=gauss:1:2", "is not a SPEC kind");
    vary_refused("friction.coulomb=rel-gauss:1:2", "is not a SPEC kind");
    vary_refused("friction.coulomb=lin:0:1", "expected lin:FROM:TO:N");
    vary_refused("friction.coulomb=lin:0:1:0", "N must be an integer");
    vary_refused("friction.coulomb=lin:0:1:2.5", "N must be an integer");
    vary_refused("friction.coulomb=log:0:1:3", "FROM, TO > 0");
    vary_refused("friction.coulomb=uniform:1:1", "LO < HI");
    vary_refused("friction.coulomb=uniform:1:x", "with numbers");
    vary_refused("friction.coulomb=normal:1:-1", "SIGMA >= 0");
    vary_refused("friction.coulomb=normal:1:2:3", "expected normal:MU:SIGMA");
    vary_refused("friction.coulomb=1,,2", "an empty value");
    vary_refused("friction.coulomb=rel-list:1,x", "is not a number");
    vary_refused("beam.A+=rel-uniform:1:2", "a key is missing");
}
END_TEST

START_TEST(test_spec_against_config)
{
    sweep_refused(TINY, "friction.colomb=1,2", 0, "'friction.colomb' is not a config key");
    sweep_refused(TINY, "beam.A=1,2", 0, "beam.A is a matrix: vary it with a rel- SPEC");
    sweep_refused(TINY, "coupling.H=uniform:0:1", 10, "coupling.H is a list: vary it with a rel- SPEC");
    sweep_refused(TINY, "sim.method=rel-uniform:0:1", 10, "sim.method is not a number");
    sweep_refused(TINY, "friction.coulomb=uniform:0:1", 0, "a distribution SPEC needs --samples N");
    sweep_refused(TINY, "beam.modal_damping=rel-list:1,2", 0, "has no value");
    /* a key given twice by --set: `run` would refuse the command */
    {
        fa_sweep *s2 = malloc(sizeof *s2);
        fa_vary v1;
        char e2[512];
        const char *sets1[] = {"sim.duration=0.1", "friction.coulomb=0.01"}, *sets2[] = {"sim.duration=0.1", "sim.duration=0.2"};
        ck_assert(fa_vary_parse("motor.K+friction.coulomb=rel-list:1,2", &v1, e2, sizeof e2) == 0);
        /* a varied key given by --set: its value is the nominal, and the sample's replaces it */
        ck_assert_msg(fa_sweep_init(s2, TINY, sets1, 2, &v1, 1, 0, 1, e2, sizeof e2) == 0, "%s", e2);
        fa_sweep_point *pt = malloc(sizeof *pt);
        ck_assert(fa_sweep_point_make(s2, 1, pt, e2, sizeof e2) == 0);
        int n_coulomb = 0;
        for (int i = 0; i < pt->n_sets; i++) n_coulomb += !strncmp(pt->sets[i], "friction.coulomb=", 17);
        ck_assert_int_eq(n_coulomb, 1);
        ck_assert_str_eq(set_of(pt, "friction.coulomb"), "0.02");
        ck_assert_str_eq(set_of(pt, "sim.duration"), "0.1");
        free(pt);
        ck_assert(fa_sweep_init(s2, TINY, sets2, 2, &v1, 1, 0, 1, e2, sizeof e2) == 2);
        ck_assert_msg(strstr(e2, "--set: error: sim.duration is given twice"), "%s", e2);
        /* a key that only starts like another is not the same key */
        const char *sets3[] = {"friction.coulomb_pos=0.01"};
        ck_assert_msg(fa_sweep_init(s2, TINY, sets3, 1, &v1, 1, 0, 1, e2, sizeof e2) == 0, "%s", e2);
        free(s2);
    }
    /* twice the same key */
    const char *vs[] = {"friction.coulomb=1,2", "motor.K+friction.coulomb=rel-list:1"};
    fa_sweep *s = malloc(sizeof *s);
    fa_vary v[2];
    char err[512];
    ck_assert(fa_vary_parse(vs[0], &v[0], err, sizeof err) == 0 && fa_vary_parse(vs[1], &v[1], err, sizeof err) == 0);
    ck_assert(fa_sweep_init(s, TINY, NULL, 0, v, 2, 0, 1, err, sizeof err) == 2 && strstr(err, "friction.coulomb is varied twice"));
    free(s);
}
END_TEST

/* lists and ranges: the values, the grid's order (the last --vary fastest) and --samples cycling */
START_TEST(test_grid)
{
    const char *vs[] = {"experiment.payload_scale=lin:0.5:2:4", "friction.coulomb=log:0.001:0.1:3", "sim.method=exact,rk4"};
    fa_sweep *s = sweep_make(TINY, NULL, 0, vs, 3, 0, 1);
    fa_sweep_point *p = malloc(sizeof *p);
    char err[256];
    ck_assert_int_eq(s->n_samples, 24);
    ck_assert_int_eq(s->grid, 24);
    static const double pay[] = {0.5, 1.0, 1.5, 2.0}, cou[] = {0.001, 0.01, 0.1};
    for (long i = 0; i < 24; i++) {
        ck_assert(fa_sweep_point_make(s, i, p, err, sizeof err) == 0);
        ck_assert_msg(fabs(p->value[0] - pay[i / 6]) < 1e-15, "%ld: %g", i, p->value[0]);
        ck_assert_msg(fabs(p->value[1] - cou[(i / 2) % 3]) < 1e-15 * cou[(i / 2) % 3] * 10, "%ld: %.17g", i, p->value[1]);
        ck_assert_str_eq(p->column[2], i % 2 ? "rk4" : "exact");
        ck_assert_str_eq(set_of(p, "sim.method"), i % 2 ? "rk4" : "exact");
        /* the set text reads back as the value exactly */
        ck_assert(strtod(set_of(p, "friction.coulomb"), NULL) == p->value[1]);
        ck_assert(strtod(set_of(p, "experiment.payload_scale"), NULL) == p->value[0]);
    }
    free(s);
    /* with --samples: grid point i mod 24 */
    s = sweep_make(TINY, NULL, 0, vs, 3, 50, 1);
    fa_sweep_point *q = malloc(sizeof *q);
    for (long i = 24; i < 50; i++) {
        ck_assert(fa_sweep_point_make(s, i, p, err, sizeof err) == 0 && fa_sweep_point_make(s, i % 24, q, err, sizeof err) == 0);
        ck_assert(p->value[0] == q->value[0] && p->value[1] == q->value[1] && !strcmp(p->column[2], q->column[2]));
        ck_assert(p->seed != q->seed);   /* a new sample, with its own seed */
    }
    free(s);
    free(p);
    free(q);
}
END_TEST

/* Draws: mean within 5 standard errors, variance within 5 standard errors of the sample
 * variance (uniform: (b-a)^2/12, exact 4th moment; normal: 2 sigma^4 / (n-1)), uniform in
 * range, normal's share within 1 sigma; relative draws scale the nominal value. */
START_TEST(test_distribution_moments)
{
    const long n = 20000;
    const char *vs[] = {"friction.coulomb=uniform:2:4", "motor.K=rel-normal:1:0.1"};
    fa_sweep *s = sweep_make(TINY, NULL, 0, vs, 2, n, 7);
    fa_sweep_point *p = malloc(sizeof *p);
    char err[256];
    double su = 0, su2 = 0, sn = 0, sn2 = 0, K0 = 0.112985;
    long in1 = 0;
    for (long i = 0; i < n; i++) {
        if (fa_sweep_point_make(s, i, p, err, sizeof err)) ck_abort_msg("%s", err);
        double u = p->value[0], f = p->value[1], K = strtod(set_of(p, "motor.K"), NULL);
        if (!(u >= 2.0 && u < 4.0)) ck_abort_msg("uniform draw %g outside [2, 4)", u);
        if (!(fabs(K - K0 * f) <= 1e-15 * K0)) ck_abort_msg("K %.17g, f %.17g", K, f);
        su += u; su2 += u * u; sn += f; sn2 += f * f;
        in1 += fabs(f - 1.0) < 0.1;
    }
    double mu = su / n, vu = (su2 - n * mu * mu) / (n - 1), mn = sn / n, vn = (sn2 - n * mn * mn) / (n - 1);
    double var_u = 4.0 / 12.0, se_vu = sqrt((16.0 / 80.0 - var_u * var_u) / n);   /* (b-a)^4/80: 4th central moment */
    ck_assert_msg(fabs(mu - 3.0) < 5 * sqrt(var_u / n), "uniform mean %g", mu);
    ck_assert_msg(fabs(vu - var_u) < 5 * se_vu, "uniform variance %g", vu);
    ck_assert_msg(fabs(mn - 1.0) < 5 * 0.1 / sqrt(n), "normal mean %g", mn);
    ck_assert_msg(fabs(vn - 0.01) < 5 * 0.01 * sqrt(2.0 / (n - 1)), "normal variance %g", vn);
    double share = (double)in1 / n;   /* 0.6827, binomial */
    ck_assert_msg(fabs(share - 0.682689) < 5 * sqrt(0.6827 * 0.3173 / n), "share within 1 sigma %g", share);
    free(s);
    free(p);
}
END_TEST

static int cmp_u32(const void *x, const void *y)
{
    uint32_t a = *(const uint32_t *)x, b = *(const uint32_t *)y;
    return (a > b) - (a < b);
}

/* seeds: a hash of (seed, index), distinct over 10 000 samples and between sweep seeds; a
 * sample's draws depend on its index only, not on the order samples are made in */
START_TEST(test_seeds_and_order)
{
    enum { N = 10000 };
    uint32_t *a = malloc(N * sizeof *a);
    long bad = 0;
    for (long i = 0; i < N; i++) {
        a[i] = fa_sweep_sample_seed(1, i);
        bad += a[i] == 0 || a[i] == fa_sweep_sample_seed(2, i) || a[i] != fa_sweep_sample_seed(1, i);
    }
    ck_assert_int_eq(bad, 0);
    qsort(a, N, sizeof *a, cmp_u32);
    for (long i = 1; i < N; i++) bad += a[i] == a[i - 1];
    ck_assert_msg(bad == 0, "%ld equal seeds", bad);
    free(a);
    const char *vs[] = {"friction.coulomb=rel-uniform:0:3", "experiment.payload_scale=normal:1:0.2"};
    fa_sweep *s = sweep_make(TINY, NULL, 0, vs, 2, 100, 3);
    fa_sweep_point *p = malloc(sizeof *p), *q = malloc(sizeof *q);
    char err[256];
    ck_assert(fa_sweep_point_make(s, 57, p, err, sizeof err) == 0);
    for (long i = 99; i >= 0; i--) if (fa_sweep_point_make(s, i, q, err, sizeof err)) ck_abort_msg("%s", err);
    ck_assert(fa_sweep_point_make(s, 57, q, err, sizeof err) == 0);
    ck_assert(p->value[0] == q->value[0] && p->value[1] == q->value[1] && p->seed == q->seed);
    /* each sample's seed is its [sensors] seed (noise differs per sample) */
    ck_assert_int_eq(strtoul(set_of(p, "sensors.seed"), NULL, 10), p->seed);
    free(s);
    /* unless the user sets the sensors' seed */
    const char *sets[] = {"sensors.seed=5"};
    s = sweep_make(TINY, sets, 1, vs, 2, 10, 3);
    ck_assert(fa_sweep_point_make(s, 3, p, err, sizeof err) == 0);
    ck_assert_str_eq(set_of(p, "sensors.seed"), "5");
    free(s);
    free(p);
    free(q);
}
END_TEST

/* relative specs on list and matrix keys scale every element, rows kept: random 1-6 mass arms */
START_TEST(test_rel_matrix_random_arms)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 11);
    fa_config *c0 = malloc(sizeof *c0), *c1 = malloc(sizeof *c1);
    fa_sweep_point *p = malloc(sizeof *p);
    char err[1024];
    for (int n = 1; n <= 6; n++) {
        fa_test_chain_text t;
        const char *sets[8];
        int ns = fa_test_random_chain(r, n, 0, &t, sets);
        sets[ns++] = "sim.duration=0.05";
        const char *vs[] = {"beam.A+beam.B+coupling.H+coupling.h=rel-uniform:0.8:1.2"};
        fa_sweep *s = sweep_make(FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns, vs, 1, 4, (unsigned long)n);
        fa_test_load(c0, FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns);
        for (long i = 0; i < 4; i++) {
            ck_assert(fa_sweep_point_make(s, i, p, err, sizeof err) == 0);
            double f = p->value[0];
            ck_assert(f >= 0.8 && f < 1.2);
            ck_assert_msg(fa_config_load_designed(c1, FA_TEST_DATA("two_mass_scheme3.ini"), p->sets, p->n_sets, err, sizeof err) == 0,
                          "n = %d: %s", n, err);
            ck_assert_int_eq(c1->beam_A.n, n * n);
            ck_assert_int_eq(c1->beam_A.rows, n);
            for (int k = 0; k < n * n; k++)
                ck_assert_msg(fabs(c1->beam_A.v[k] - f * c0->beam_A.v[k]) <= 1e-15 * fabs(c0->beam_A.v[k]), "A[%d]", k);
            for (int k = 0; k < n; k++) {
                ck_assert(fabs(c1->beam_B.v[k] - f * c0->beam_B.v[k]) <= 1e-15 * fabs(c0->beam_B.v[k]));
                ck_assert(fabs(c1->coupling_H.v[k] - f * c0->coupling_H.v[k]) <= 1e-15 * fabs(c0->coupling_H.v[k]));
            }
            ck_assert(fabs(c1->coupling_h - f * c0->coupling_h) <= 1e-15 * fabs(c0->coupling_h));
            /* the mass matrix is not varied */
            for (int k = 0; k < n * n; k++) ck_assert(c1->beam_M.v[k] == c0->beam_M.v[k]);
        }
        free(s);
    }
    gsl_rng_free(r);
    free(c0);
    free(c1);
    free(p);
}
END_TEST

/* a sample's result is the summary of a separate run of its config (trace on) */
START_TEST(test_sample_equals_run)
{
    const char *vs[] = {"friction.coulomb=rel-uniform:0:3", "experiment.payload_scale=rel-uniform:0.5:2"};
    fa_sweep *s = sweep_make(FA_TEST_DATA("two_mass_scheme2.ini"), NULL, 0, vs, 2, 3, 9);
    fa_sweep_point *p = malloc(sizeof *p);
    fa_sweep_result *r = malloc(sizeof *r), *q = malloc(sizeof *q);
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    char err[1024];
    for (long i = 0; i < 3; i++) {
        ck_assert(fa_sweep_point_make(s, i, p, err, sizeof err) == 0);
        ck_assert(fa_sweep_run_point(s, p, r) == 0);
        /* the same config, run through the test helper, its summary written to a file */
        fa_test_load(c, FA_TEST_DATA("two_mass_scheme2.ini"), p->sets, p->n_sets);
        fa_metrics m;
        fa_arm arm;
        int rc = fa_test_simulate(c, &m, "/tmp/test_sweep_trace.csv");
        fa_config_arm(c, &arm);
        ck_assert(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0);
        char *text = NULL;
        size_t len = 0;
        FILE *f = open_memstream(&text, &len);
        fa_metrics_write_ini(f, c, ctl, &m);
        fa_verdict_write_ini(f, &m.verdict, rc);
        fclose(f);
        *q = *r;
        fa_sweep_result_from_summary(s, text, q);
        free(text);
        ck_assert_int_eq(q->status, r->status);
        int nonempty = 0;
        for (int k = 0; k < s->n_figs; k++) {
            ck_assert_msg(!strcmp(q->fig[k], r->fig[k]), "%s: run %s, sweep %s", s->figs[k].key, q->fig[k], r->fig[k]);
            nonempty += r->fig[k][0] != 0;
        }
        ck_assert_int_eq(nonempty, s->n_figs);
    }
    remove("/tmp/test_sweep_trace.csv");
    free(s); free(p); free(r); free(q); free(c); free(ctl);
}
END_TEST

/* the results do not depend on the number of processes; statuses and figures are filled */
START_TEST(test_jobs_identical)
{
    const char *sets[] = {"sim.duration=0.05", "scheme.allow_unstable=true"};
    const char *vs[] = {"friction.coulomb=rel-uniform:0:3", "inner.a=rel-normal:1:0.2"};
    fa_sweep *s = sweep_make(TINY, sets, 2, vs, 2, 60, 4);
    fa_sweep_result *r1 = malloc(60 * sizeof *r1), *r3 = malloc(60 * sizeof *r3);
    char err[512];
    memset(r1, 0, 60 * sizeof *r1);
    memset(r3, 0, 60 * sizeof *r3);
    ck_assert_msg(fa_sweep_execute(s, 1, NULL, r1, NULL, NULL, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(fa_sweep_execute(s, 3, NULL, r3, NULL, NULL, err, sizeof err) == 0, "%s", err);
    for (long i = 0; i < 60; i++) {
        ck_assert(r1[i].index == i && r1[i].status < FA_STATUS_N && r1[i].status != FA_STATUS_FAILED);
        ck_assert_msg(memcmp(&r1[i], &r3[i], sizeof r1[i]) == 0, "sample %ld differs", i);
    }
    char *a = NULL, *b = NULL;
    size_t la = 0, lb = 0;
    FILE *fa = open_memstream(&a, &la), *fb = open_memstream(&b, &lb);
    fa_sweep_write_csv(fa, s, r1);
    fa_sweep_write_csv(fb, s, r3);
    fclose(fa);
    fclose(fb);
    ck_assert(la == lb && la > 60 * 40 && memcmp(a, b, la) == 0);
    free(a); free(b); free(s); free(r1); free(r3);
}
END_TEST

/* sweep.csv of s run in this process (every sample built alone when no_reuse), and the samples
 * that built their design */
static char *csv_of(fa_sweep *s, int no_reuse, long *built)
{
    fa_sweep_result *r = calloc((size_t)s->n_samples, sizeof *r);
    char err[512], *text = NULL;
    size_t len = 0;
    s->no_reuse = no_reuse;
    ck_assert_msg(fa_sweep_execute(s, 1, NULL, r, NULL, NULL, err, sizeof err) == 0, "%s", err);
    *built = 0;
    for (long i = 0; i < s->n_samples; i++) *built += r[i].built;
    FILE *f = open_memstream(&text, &len);
    fa_sweep_write_csv(f, s, r);
    fclose(f);
    free(r);
    return text;
}

/* a sample reuses the design of an earlier one with the same inputs of it, never that of
 * another sweep's config with the same --set texts; the results are those built alone */
START_TEST(test_reuse)
{
    const char *sets[] = {"sim.duration=0.3"};
    const char *vs[] = {"friction.coulomb=rel-list:0.5,1,2", "sensors.tip_noise_std=0,1e-4"};
    const char *cfgs[] = {TINY, FA_TEST_DATA("two_mass_motor_step.ini"), TINY};
    for (int c = 0; c < 3; c++) {
        fa_sweep *s = sweep_make(cfgs[c], sets, 1, vs, 2, 0, 1);
        long b_alone, b_reuse;
        char *alone = csv_of(s, 1, &b_alone);
        fa_sweep *s2 = sweep_make(cfgs[c], sets, 1, vs, 2, 0, 1);
        if (c == 2) {   /* after a sweep of another config: nothing of it is reused */
            fa_sweep *o = sweep_make(cfgs[1], sets, 1, vs, 2, 0, 1);
            long b;
            free(csv_of(o, 0, &b));
            free(o);
            free(s2);
            s2 = sweep_make(cfgs[c], sets, 1, vs, 2, 0, 1);
        }
        char *reused = csv_of(s2, 0, &b_reuse);
        ck_assert_msg(!strcmp(alone, reused), "%s: the reused sweep differs:\n%s\n---\n%s", cfgs[c], alone, reused);
        ck_assert_msg(b_alone == 6 && b_reuse == 1, "%s: built %ld alone, %ld reusing", cfgs[c], b_alone, b_reuse);
        free(alone); free(reused); free(s); free(s2);
    }
    /* the stages the table records */
    ck_assert(fa_config_key_readers("friction", "coulomb") == (FA_READ_SIZING | FA_READ_PLANT));
    ck_assert(fa_config_key_readers("inner", "c0") == FA_READ_ALL);
    ck_assert(fa_config_key_readers("rig", "baud") == FA_READ_PLANT);
    ck_assert(fa_config_key_readers("friction", "nonsense") == FA_READ_ALL);
}
END_TEST

/* percentiles in sweep.json: GSL's quantiles of the figure over the samples that have it */
START_TEST(test_json_percentiles)
{
    const char *vs[] = {"experiment.step_amplitude=lin:0.01:0.2:20"};
    const char *sets[] = {"sim.duration=0.1"};
    fa_sweep *s = sweep_make(TINY, sets, 1, vs, 1, 0, 1);
    fa_sweep_result *r = malloc(20 * sizeof *r);
    char err[256];
    ck_assert(fa_sweep_execute(s, 2, NULL, r, NULL, NULL, err, sizeof err) == 0);
    /* peak current rises with the step: p50 is the mean of the 10th and 11th */
    int k = -1;
    for (int i = 0; i < s->n_figs; i++) if (!strcmp(s->figs[i].key, "peak_current_A")) k = i;
    ck_assert(k >= 0);
    double v[20];
    for (int i = 0; i < 20; i++) v[i] = strtod(r[i].fig[k], NULL);
    for (int i = 1; i < 20; i++) ck_assert(v[i] >= v[i - 1]);
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    ck_assert(fa_sweep_write_json(f, s, r) == 0);
    fclose(f);
    char want[128];
    snprintf(want, sizeof want, "\"peak_current_A\": {\"unit\": \"A\", \"n\": 20, \"min\": %.6g, \"p5\": %.6g, \"p50\": %.6g",
             v[0], v[0] + 0.95 * (v[1] - v[0]), 0.5 * (v[9] + v[10]));
    ck_assert_msg(strstr(text, want), "%s not in %s", want, text);
    ck_assert(strstr(text, "\"status\": {\"ok\": "));
    free(text); free(s); free(r);
}
END_TEST

/* [experiment] stiffness_scale k: the simulated plant is the arm with k A, k B, k H, k h (same
 * states under the same currents, random 1-6 mass arms); the controllers stay the nominal ones */
START_TEST(test_stiffness_scale_plant_only)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 5);
    fa_config *c = malloc(sizeof *c), *c2 = malloc(sizeof *c2);
    fa_controllers *k1 = malloc(sizeof *k1), *k2 = malloc(sizeof *k2);
    char err[512];
    for (int n = 1; n <= 6; n++) {
        fa_test_chain_text t;
        const char *sets[10];
        int ns = fa_test_random_chain(r, n, 0, &t, sets);
        fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns);
        sets[ns++] = "experiment.stiffness_scale=0.83";
        fa_test_load(c2, FA_TEST_DATA("two_mass_scheme3.ini"), sets, ns);
        fa_arm arm, scaled;
        fa_sim_opts o1, o2;
        fa_sim s1, s2;
        fa_config_arm(c2, &arm);
        scaled = arm;
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) scaled.beam.A[i][j] *= 0.83;
            scaled.beam.B[i] *= 0.83;
            scaled.coupling.H[i] *= 0.83;
        }
        scaled.coupling.h *= 0.83;
        fa_config_sim_opts(c2, &o1);
        fa_config_sim_opts(c, &o2);
        ck_assert(o1.stiffness_scale == 0.83 && o2.stiffness_scale == 1.0);
        ck_assert(fa_sim_init(&s1, &arm, &o1, err, sizeof err) == 0 && fa_sim_init(&s2, &scaled, &o2, err, sizeof err) == 0);
        double worst = 0;
        for (int k = 0; k < 300; k++) {
            double i_cmd = 2.0 * sin(0.05 * k) + (k % 37 < 5 ? 1.5 : 0.0);
            fa_sim_step(&s1, i_cmd);
            fa_sim_step(&s2, i_cmd);
            fa_sample a, b;
            fa_sim_measure(&s1, &a);
            fa_sim_measure(&s2, &b);
            double d = fabs(a.theta_m - b.theta_m);
            for (int i = 0; i < n; i++) d = fmax(d, fabs(a.theta[i] - b.theta[i]));
            worst = fmax(worst, d);
        }
        ck_assert_msg(worst <= 1e-12, "n = %d: %g rad", n, worst);
        fa_sim_free(&s1);
        fa_sim_free(&s2);
    }
    /* the designs do not see it (scheme 3: Λ from the LQR on the arm; the move's size) */
    const char *st[] = {"experiment.stiffness_scale=0.83"};
    fa_test_load(c, FA_TEST_DATA("two_mass_scheme3.ini"), NULL, 0);
    fa_test_load(c2, FA_TEST_DATA("two_mass_scheme3.ini"), st, 1);
    fa_arm a1, a2;
    fa_config_arm(c, &a1);
    fa_config_arm(c2, &a2);
    ck_assert_msg(fa_controllers_build(c, &a1, k1, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(fa_controllers_build(c2, &a2, k2, err, sizeof err) == 0, "%s", err);
    ck_assert(memcmp(k1->lambda, k2->lambda, sizeof k1->lambda) == 0 && k1->acceleration == k2->acceleration);
    fa_metrics m1, m2;
    fa_test_simulate(c, &m1, NULL);
    fa_test_simulate(c2, &m2, NULL);
    ck_assert_msg(fabs(m1.max_deflection - m2.max_deflection) > 1e-4, "the plant did not change: %g", m1.max_deflection);
    gsl_rng_free(r);
    free(c); free(c2); free(k1); free(k2);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("sweep");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, test_spec_parse);
    tcase_add_test(tc, test_spec_against_config);
    tcase_add_test(tc, test_grid);
    tcase_add_test(tc, test_distribution_moments);
    tcase_add_test(tc, test_seeds_and_order);
    tcase_add_test(tc, test_rel_matrix_random_arms);
    tcase_add_test(tc, test_sample_equals_run);
    tcase_add_test(tc, test_jobs_identical);
    tcase_add_test(tc, test_json_percentiles);
    tcase_add_test(tc, test_stiffness_scale_plant_only);
    tcase_add_test(tc, test_reuse);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

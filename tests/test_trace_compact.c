/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_trace_compact - [output] trace_format = compact: every value reads back within 5e-9
 * of the full trace's, relative (t exactly), with the same header, columns and rows; the
 * formatter writes what %.9g writes but for a last digit within rounding of halfway; and
 * [output] decimate keeps every k-th row, the first included. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run/run.h"
#include "support_run.h"

#define TOL 5.0000001e-9   /* relative: 9 significant digits */

/* the rows of a CSV trace (header skipped): values row-major into *v, their count per row */
static long read_csv(const char *text, double **v, int *cols, char *header, size_t hl)
{
    const char *p = strchr(text, '\n');
    ck_assert(p != NULL);
    snprintf(header, hl, "%.*s", (int)(p - text), text);
    int nc = 1;
    for (const char *q = text; q < p; q++) nc += *q == ',';
    long cap = 1024, n = 0;
    double *a = malloc(sizeof *a * (size_t)(cap * nc));
    ck_assert(a != NULL);
    p++;
    while (*p) {
        if (n == cap) { cap *= 2; a = realloc(a, sizeof *a * (size_t)(cap * nc)); ck_assert(a != NULL); }
        for (int c = 0; c < nc; c++) {
            char *end;
            a[n * nc + c] = strtod(p, &end);
            ck_assert_msg(end != p && *end == (c + 1 < nc ? ',' : '\n'), "row %ld column %d: '%.20s'", n, c, p);
            p = end + 1;
        }
        n++;
    }
    *v = a;
    *cols = nc;
    return n;
}

/* the config's run with its trace (decimated as [output] decimate says, as `run` does) */
static char *run_trace(const char *cfg_path, const char **sets, int n_sets, long *len)
{
    fa_config c;
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts so;
    fa_metrics m;
    char err[1024];
    fa_test_load(&c, cfg_path, sets, n_sets);
    fa_config_arm(&c, &arm);
    fa_controllers *ctl = malloc(sizeof *ctl);
    ck_assert(ctl != NULL);
    ck_assert_msg(fa_controllers_build(&c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    fa_config_sim_opts(&c, &so);
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &so, err, sizeof err), 0);
    const char *path = fa_test_tmpfile("", ".csv");
    FILE *f = fopen(path, "w");
    ck_assert(f != NULL);
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {f, c.trace_decimate, 1, 0, NULL, NULL};
    ck_assert_msg(fa_run(&c, ctl, &io, &ro, &m, err, sizeof err) == 0, "%s", err);
    fclose(f);
    fa_sim_free(&sim);
    free(ctl);
    char *s = fa_test_slurp(path, len);
    ck_assert(s != NULL);
    remove(path);
    return s;
}

START_TEST(compact_reads_back_as_the_full_trace)
{
    for (int ci = 0; ci < FA_TEST_N_SHIPPED; ci++) {
        if (ci == 0) ck_assert(fa_test_shipped_is_data_ini());
        char path[256], hf[4096], hc[4096];
        snprintf(path, sizeof path, "data/%s", fa_test_shipped[ci]);
        const char *compact[] = {"output.trace_format=compact"};
        long lf, lc;
        char *full = run_trace(path, NULL, 0, &lf), *cmp = run_trace(path, compact, 1, &lc);
        double *vf, *vc;
        int nf, nc;
        long rf = read_csv(full, &vf, &nf, hf, sizeof hf), rc = read_csv(cmp, &vc, &nc, hc, sizeof hc);
        ck_assert_str_eq(hf, hc);
        ck_assert_int_eq(nf, nc);
        ck_assert_int_eq(rf, rc);
        ck_assert_msg(lc < lf, "%s: compact %ld bytes, full %ld", path, lc, lf);
        for (long i = 0; i < rf * nf; i++) {
            double a = vf[i], b = vc[i];
            if (i % nf == 0) ck_assert_msg(a == b, "%s: t %.17g read back as %.17g", path, a, b);
            else ck_assert_msg(fabs(a - b) <= TOL * fabs(a), "%s: row %ld column %ld: %.17g read back as %.17g", path,
                               i / nf, i % nf, a, b);
        }
        free(full), free(cmp), free(vf), free(vc);
    }
}
END_TEST

static double urand(unsigned long *s)
{
    *s = *s * 6364136223846793005UL + 1442695040888963407UL;
    return (double)(*s >> 11) / 9007199254740992.0;
}

/* one value through a compact row's feedforward column */
static void fmt_one(double x, char *out, size_t cap)
{
    fa_trace_row r;
    char buf[FA_TRACE_COMPACT_MAX + 1];
    memset(&r, 0, sizeof r);
    r.feedforward = x;
    char *end = fa_trace_format_compact(buf, &r, 1);
    ck_assert(end - buf <= FA_TRACE_COMPACT_MAX);
    *end = '\0';
    /* t, 4 values, theta_1, tip, current_cmd, current, i_comp: feedforward is the 11th column */
    const char *p = buf;
    for (int c = 0; c < 10; c++) p = strchr(p, ',') + 1;
    snprintf(out, cap, "%.*s", (int)strcspn(p, ","), p);
}

START_TEST(formatter_against_printf)
{
    unsigned long seed = 7;
    long differ = 0, n = 200000;
    for (long k = 0; k < n + 12; k++) {
        double x;
        if (k < n) {   /* random magnitudes over 1e-300 .. 1e300, either sign; and round decimals */
            x = pow(10.0, (k % 3 ? 60.0 : 600.0) * urand(&seed) - (k % 3 ? 30.0 : 300.0)) * (urand(&seed) < 0.5 ? -1.0 : 1.0);
            if (k % 7 == 0) x = floor(x * 1e3) / 1e3;
        } else {
            static const double edge[] = {0.0, -0.0, 1.0, 1e-4, 9.9999999949999e-5, 999999999.5, 1e9, 123456789.0,
                                          0.1, -0.099999999999999908, 1e-300, 5e-310};
            x = edge[k - n];
        }
        char mine[64], ref[64];
        fmt_one(x, mine, sizeof mine);
        snprintf(ref, sizeof ref, "%.9g", x);
        double back = strtod(mine, NULL);
        ck_assert_msg(fabs(back - x) <= TOL * fabs(x), "%.17g written %s (printf %s)", x, mine, ref);
        if (strcmp(mine, ref)) {
            differ++;
            /* only in the last digit: the same length and value within one unit of it */
            ck_assert_msg(strlen(mine) <= strlen(ref) + 1 && fabs(strtod(ref, NULL) - back) <= 1.1e-8 * fabs(x),
                          "%.17g written %s, printf %s", x, mine, ref);
        }
    }
    ck_assert_msg(differ < n / 1000, "%ld of %ld values not as printf writes them", differ, n);
}
END_TEST

START_TEST(decimate_keeps_every_kth_row)
{
    char hf[4096], hd[4096];
    const char *dec[] = {"output.decimate=7", "output.trace_format=compact"}, *cmp[] = {"output.trace_format=compact"};
    long lf, ld;
    char *full = run_trace("data/two_mass_scheme1.ini", cmp, 1, &lf), *d = run_trace("data/two_mass_scheme1.ini", dec, 2, &ld);
    double *vf, *vd;
    int nf, nd;
    long rf = read_csv(full, &vf, &nf, hf, sizeof hf), rd = read_csv(d, &vd, &nd, hd, sizeof hd);
    ck_assert_str_eq(hf, hd);
    ck_assert_int_eq(rd, (rf - 1) / 7 + 1);
    for (long i = 0; i < rd; i++)
        for (int c = 0; c < nf; c++) ck_assert(vd[i * nf + c] == vf[7 * i * nf + c]);
    free(full), free(d), free(vf), free(vd);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("trace_compact");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, compact_reads_back_as_the_full_trace);
    tcase_add_test(tc, formatter_against_printf);
    tcase_add_test(tc, decimate_keeps_every_kth_row);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

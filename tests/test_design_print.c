/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_design_print.c - what `flexarm-run design` prints is the design: on random arms of 1-6
 * masses every polynomial of the printout, parsed back, is the one `design --json` writes,
 * coefficient by coefficient to 1e-12 relative (none left out beside a larger one). */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <gsl/gsl_rng.h>

#include "support_run.h"

#define MAXC 64

/* Run a shell command; its stdout (malloc'd); the exit status in *rc. */
static char *run_cmd(const char *cmd, int *rc)
{
    FILE *p = popen(cmd, "r");
    ck_assert_ptr_nonnull(p);
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    size_t k;
    while ((k = fread(buf + n, 1, cap - n - 1, p)) > 0) {
        n += k;
        if (cap - n < 4096) buf = realloc(buf, cap *= 2);
    }
    buf[n] = '\0';
    *rc = pclose(p);
    return buf;
}

/* One superscript digit or minus (UTF-8) at *s: its value (0-9, -1 for ⁻), advancing s; -2 none. */
static int superscript(const char **s)
{
    static const char *const dig[10] = {"⁰", "¹", "²", "³", "⁴", "⁵", "⁶", "⁷", "⁸", "⁹"};
    for (int d = 0; d < 10; d++)
        if (!strncmp(*s, dig[d], strlen(dig[d]))) { *s += strlen(dig[d]); return d; }
    if (!strncmp(*s, "⁻", strlen("⁻"))) { *s += strlen("⁻"); return -1; }
    return -2;
}

/* Parse a printed polynomial in var from s up to the end mark (a ')' or the line's end):
 * c[k] the coefficient of var^k (var^-k for z), zero where no term; the largest k seen.
 * Returns the position after the polynomial. */
static const char *parse_poly(const char *s, char var, double *c, int *deg)
{
    for (int k = 0; k < MAXC; k++) c[k] = 0.0;
    *deg = 0;
    int sign = 1;
    const char *minus = "−";
    size_t ml = strlen(minus);
    for (;;) {
        while (*s == ' ') s++;
        if (!strncmp(s, minus, ml)) { sign = -1; s += ml; while (*s == ' ') s++; }
        else if (*s == '+') { sign = 1; s++; while (*s == ' ') s++; }
        double v = 1.0;
        char *e;
        if (*s != var) {
            v = strtod(s, &e);
            ck_assert_msg(e != s, "no number at '%.40s'", s);
            s = e;
            while (*s == ' ') s++;
        }
        int k = 0;
        if (*s == var) {
            s++;
            k = 1;
            int neg = 0, d, got = 0, val = 0;
            while ((d = superscript(&s)) != -2) {
                if (d == -1) neg = 1;
                else val = 10 * val + d, got = 1;
            }
            if (got) k = val;
            (void)neg;   /* z⁻ᵏ: index k, as the JSON's ascending z⁻¹ arrays */
        }
        ck_assert_int_lt(k, MAXC);
        c[k] += sign * v;
        if (k > *deg) *deg = k;
        sign = 1;
        while (*s == ' ') s++;
        if (!strncmp(s, minus, ml) || *s == '+') continue;
        return s;
    }
}

/* The array after "key": ... "field": [ in the JSON text (after the object named key). */
static int json_array(const char *json, const char *key, const char *field, double *v)
{
    char pat[96];
    snprintf(pat, sizeof pat, "\"%s\": {", key);
    const char *p = strstr(json, pat);
    ck_assert_msg(p != NULL, "no %s in the JSON", key);
    snprintf(pat, sizeof pat, "\"%s\": [", field);
    p = strstr(p, pat);
    ck_assert_msg(p != NULL, "no %s.%s in the JSON", key, field);
    p += strlen(pat);
    int n = 0;
    while (*p && *p != ']') {
        char *e;
        v[n++] = strtod(p, &e);
        ck_assert(e != p);
        p = e;
        while (*p == ',' || *p == ' ') p++;
    }
    return n;
}

static int n_compared;

/* printed c (c[k] of var^k) against the JSON array (descending powers for s, ascending z⁻¹) */
static void compare(const char *what, const double *c, int deg, const double *j, int nj, int descending)
{
    ck_assert_msg(deg <= nj - 1, "%s: printed degree %d, the JSON has %d coefficients", what, deg, nj);
    for (int k = 0; k < nj; k++) {
        double want = descending ? j[nj - 1 - k] : j[k], got = c[k];
        ck_assert_msg(fabs(got - want) <= 1e-12 * fabs(want) || (want == 0.0 && got == 0.0),
                      "%s: coefficient of power %d printed %.17g, the JSON %.17g", what, k, got, want);
        n_compared++;
    }
}

/* "  NAME = (num) / (den)" on one line (after an optional "= ... =" prefix, f^'s "g_n g^_n") */
static void check_rat(const char *out, const char *json, const char *label, const char *key)
{
    const char *p = strstr(out, label);
    ck_assert_msg(p != NULL, "no '%s' in the printout", label);
    p = strchr(p + strlen(label), '(');
    double c[MAXC], j[MAXC];
    int deg, nj;
    p = parse_poly(p + 1, 's', c, &deg);
    ck_assert_msg(*p == ')', "%s: numerator ends at '%.20s'", label, p);
    nj = json_array(json, key, "num", j);
    compare(label, c, deg, j, nj, 1);
    p = strchr(p, '(');
    p = parse_poly(p + 1, 's', c, &deg);
    nj = json_array(json, key, "den", j);
    compare(label, c, deg, j, nj, 1);
}

/* "  NAME = (num)\n      / (den)   [T = ...]" in z⁻¹ */
static void check_ztf(const char *out, const char *json, const char *label, const char *key)
{
    const char *p = strstr(out, label);
    ck_assert_msg(p != NULL, "no '%s' in the printout", label);
    p = strchr(p + strlen(label), '(');
    double c[MAXC], j[MAXC];
    int deg, nj;
    p = parse_poly(p + 1, 'z', c, &deg);
    nj = json_array(json, key, "num", j);
    compare(label, c, deg, j, nj, 0);
    p = strchr(p, '(');
    p = parse_poly(p + 1, 'z', c, &deg);
    nj = json_array(json, key, "den", j);
    compare(label, c, deg, j, nj, 0);
}

START_TEST(printed_polynomials_are_the_json)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    int per_n[7] = {0}, arms = 0;
    char json_path[] = "/tmp/test_design_print_XXXXXX";
    int fd = mkstemp(json_path);
    ck_assert_int_ge(fd, 0);
    for (unsigned seed = 1; seed <= 60 && arms < 12; seed++) {
        int n = 1 + (int)(seed % 6);
        if (per_n[n] >= 2) continue;
        gsl_rng_set(r, seed);
        fa_test_chain_text txt;
        const char *sets[16];
        int ns = fa_test_random_chain(r, n, seed % 2, &txt, sets);
        char cmd[8192];
        size_t o = (size_t)snprintf(cmd, sizeof cmd, "%s design data/two_mass_scheme1.ini --json %s", fa_test_bin(), json_path);
        for (int i = 0; i < ns; i++) o += (size_t)snprintf(cmd + o, sizeof cmd - o, " --set '%s'", sets[i]);
        o += (size_t)snprintf(cmd + o, sizeof cmd - o, " --set scheme.allow_unstable=true");
        int rc;
        char *out = run_cmd(strcat(cmd, " 2>/dev/null"), &rc);
        if (rc != 0) {   /* tip zeros on the imaginary axis: no feedforward to design (the rest is printed) */
            free(out);
            snprintf(cmd + o, sizeof cmd - o, " --set scheme.feedforward=none --set trajectory.sizing=feedforward 2>/dev/null");
            out = run_cmd(cmd, &rc);
        }
        if (rc != 0) { free(out); continue; }
        long len;
        char *json = fa_test_slurp(json_path, &len);
        ck_assert_ptr_nonnull(json);
        int before = n_compared;
        /* d(s) alone, then every g_i(s) */
        {
            const char *p = strstr(out, "  d(s) = ");
            ck_assert_ptr_nonnull(p);
            double c[MAXC], j[MAXC];
            int deg;
            parse_poly(p + 9, 's', c, &deg);
            int nj = json_array(json, "g_1", "den", j);
            ck_assert_int_eq(deg, 2 * n);
            compare("d(s)", c, deg, j, nj, 1);
        }
        for (int i = 1; i <= n; i++) {
            char label[32], key[32];
            snprintf(label, sizeof label, "  g_%d(s)", i);
            snprintf(key, sizeof key, "g_%d", i);
            check_rat(out, json, label, key);
            if (strstr(out, "Upsilon_1(s)")) {
                snprintf(label, sizeof label, "  Upsilon_%d(s) = ", i);
                snprintf(key, sizeof key, "upsilon_%d", i);
                check_rat(out, json, label, key);
            }
        }
        if (strstr(out, "  g^_n(s) = ")) {
            check_rat(out, json, "  g^_n(s) = ", "ghat");
            check_rat(out, json, "  f^(s) = g_n g^_n = ", "fhat");
        }
        check_ztf(out, json, "  g_n(z) = ", "g_tip_z");
        if (strstr(out, "  M(z) = ")) check_ztf(out, json, "  M(z) = ", "M_z");
        printf("random arm %u (%d masses): %d coefficients printed as the JSON's\n", seed, n, n_compared - before);
        per_n[n]++;
        arms++;
        free(out);
        free(json);
    }
    close(fd);
    remove(json_path);
    for (int n = 1; n <= 6; n++) ck_assert_msg(per_n[n] >= 1, "no random arm of %d masses designed", n);
    gsl_rng_free(r);
}
END_TEST

int main(void)
{
    setvbuf(stdout, NULL, _IOLBF, 0);
    Suite *s = suite_create("design_print");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, printed_polynomials_are_the_json);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}

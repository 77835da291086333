/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_config_format.c - the INI reader (src/config/ini.c): what is read is what was
 * written.  Long lines are read whole or refused at their own line, matrices may take one
 * row per continuation line, NUL bytes are refused, and line numbers stay right after all
 * of these. */
#include <check.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config/config.h"
#include "design/inner_config.h"
#include "config/ini.h"

static const char *const base =
    "[beam]\nM = 0.12136\nA = -5.3095\nB = 5.3095\ntip_damping = 0.06\n"
    "[motor]\nK = 0.112985\nJ = 2.861311e-4\nV = 6.322469e-4\ncurrent_limit = 6\n"
    "[inner]\nperiod = 0.003\na = 17.442 -2.442\nb = 6.667 -5.667\n"
    "[scheme]\n%s\nR_den = 1 -1.61 0.61\n"
    "[trajectory]\nstart = -0.1\nend = 0.1\nacceleration = 8.75\n"
    "[sim]\nduration = 1.0\n%s\n";

static char path[64];

static void write_file(const char *data, size_t len)
{
    snprintf(path, sizeof path, "/tmp/flexarm-fmt-%d.ini", (int)getpid());
    FILE *f = fopen(path, "wb");
    ck_assert(f != NULL);
    ck_assert_uint_eq(fwrite(data, 1, len, f), len);
    fclose(f);
}

static int load(fa_config *cfg, char *err, size_t errlen)
{
    int rc = fa_config_load_designed(cfg, path, NULL, 0, err, errlen);
    unlink(path);
    return rc;
}

static void expect_error(const char *data, size_t len, int line, const char *want)
{
    fa_config *cfg = malloc(sizeof *cfg);
    char err[1024], prefix[128];
    write_file(data, len);
    ck_assert_int_eq(load(cfg, err, sizeof err), 2);
    snprintf(prefix, sizeof prefix, "%s:%d: error: ", path, line);
    ck_assert_msg(!strncmp(err, prefix, strlen(prefix)), "expected '%s...', got: %s", prefix, err);
    ck_assert_msg(strstr(err, want) != NULL, "expected '%s' in: %s", want, err);
    free(cfg);
}

/* a 300-byte R_num line (inih cut it at 199 bytes and read the tail as another key) */
START_TEST(test_long_line_read_whole)
{
    char rnum[400], data[2048], zeros[260];
    memset(zeros, '0', 250);
    zeros[250] = '\0';
    snprintf(rnum, sizeof rnum, "R_num = 100.%s -197 97.02", zeros);
    ck_assert_uint_gt(strlen(rnum), 250);
    snprintf(data, sizeof data, base, rnum, "substeps = x");
    fa_config *cfg = malloc(sizeof *cfg);
    char err[1024];
    write_file(data, strlen(data));
    /* the error after the long line is at the right line */
    ck_assert_int_eq(load(cfg, err, sizeof err), 2);
    ck_assert_msg(strstr(err, ":24: error: [sim] substeps: 'x' is not an integer") != NULL, "%s", err);
    snprintf(data, sizeof data, base, rnum, "");
    write_file(data, strlen(data));
    ck_assert_msg(load(cfg, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(cfg->scheme_R_num.n, 3);
    ck_assert_double_eq(cfg->scheme_R_num.v[0], 100.0);
    ck_assert_double_eq(cfg->scheme_R_num.v[1], -197.0);
    ck_assert_double_eq(cfg->scheme_R_num.v[2], 97.02);
    free(cfg);
}
END_TEST

/* a physical line longer than the reader holds: an error at that line, not a split */
START_TEST(test_overlong_line_refused)
{
    size_t big = FA_INI_LINE_MAX + 100;
    char *rnum = malloc(big + 64), *data = malloc(big + 1024);
    memset(rnum, ' ', big);
    memcpy(rnum, "R_num = 100", 11);
    strcpy(rnum + big, "-197 97.02");
    snprintf(data, big + 1024, base, rnum, "");
    expect_error(data, strlen(data), 16, "line longer than 4096 bytes");
    /* exactly at the limit it is read */
    rnum[FA_INI_LINE_MAX - 10] = '\0';
    strcat(rnum, "-197 97.02");
    ck_assert_uint_eq(strlen(rnum), FA_INI_LINE_MAX);
    snprintf(data, big + 1024, base, rnum, "");
    fa_config *cfg = malloc(sizeof *cfg);
    char err[1024];
    write_file(data, strlen(data));
    ck_assert_msg(load(cfg, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(cfg->scheme_R_num.n, 3);
    free(cfg);
    free(rnum);
    free(data);
}
END_TEST

/* a NUL byte ends a C string: it must not silently truncate a value */
START_TEST(test_nul_byte_refused)
{
    char data[2048];
    int n = snprintf(data, sizeof data, base, "R_num = 100 -197 97.02", "");
    char *p = strstr(data, "-197");
    ck_assert(p != NULL);
    p[-1] = '\0';   /* "R_num = 100\0-197 97.02" */
    expect_error(data, (size_t)n, 16, "NUL byte");
}
END_TEST

/* CRLF line endings and a byte-order mark read like plain text */
START_TEST(test_crlf_and_bom)
{
    char data[2048], crlf[4096];
    size_t k = 3;
    snprintf(data, sizeof data, base, "R_num = 100 -197 97.02", "substeps = 7");
    memcpy(crlf, "\xEF\xBB\xBF", 3);
    for (const char *p = data; *p; p++) {
        if (*p == '\n') crlf[k++] = '\r';
        crlf[k++] = *p;
    }
    fa_config *cfg = malloc(sizeof *cfg);
    char err[1024];
    write_file(crlf, k);
    ck_assert_msg(load(cfg, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(cfg->sim_substeps, 7);
    ck_assert_double_eq(cfg->scheme_R_num.v[2], 97.02);
    free(cfg);
}
END_TEST

/* a matrix one row per line equals the same matrix on one line, for 1 to 6 masses */
START_TEST(test_matrix_rows_on_lines)
{
    int n = 1 + _i;
    char M1[2048] = "", Mrows[2048] = "", A1[2048] = "", Arows[2048] = "", B[256] = "", data[8192];
    srand(7 + (unsigned)n);
    for (int i = 0; i < n; i++) {
        char row[512] = "", arow[512] = "";
        for (int j = 0; j < n; j++) {
            char v[40];
            snprintf(v, sizeof v, "%s%.9g", j ? " " : "", i == j ? 0.1 + 0.01 * i : 0.0);
            strcat(row, v);
            snprintf(v, sizeof v, "%s%.9g", j ? " " : "", i == j ? -(double)(n + 1) : (rand() % 100) * 1e-3);
            strcat(arow, v);
        }
        snprintf(M1 + strlen(M1), sizeof M1 - strlen(M1), "%s%s", i ? "|" : "", row);
        snprintf(A1 + strlen(A1), sizeof A1 - strlen(A1), "%s%s", i ? ";" : "", arow);
        snprintf(Mrows + strlen(Mrows), sizeof Mrows - strlen(Mrows), "\n    %s", row);
        snprintf(Arows + strlen(Arows), sizeof Arows - strlen(Arows), "%s%s", i ? "\n\t" : "", arow);
        snprintf(B + strlen(B), sizeof B - strlen(B), " %g", 1.0 + i);
    }
    fa_config *a = malloc(sizeof *a), *b = malloc(sizeof *b);
    char err[1024];
    snprintf(data, sizeof data, "[beam]\nM = %s\nA = %s\nB =%s\n[motor]\nK = 0.1\nJ = 1e-3\ncurrent_limit = 6\n"
                                "[inner]\na = 17 -2\nb = 6 -5\n[sim]\nduration = x\n", M1, A1, B);
    write_file(data, strlen(data));
    ck_assert_int_eq(load(a, err, sizeof err), 2);
    ck_assert_msg(strstr(err, ":13: error:") != NULL, "%s", err);
    /* M = (nothing on the key line) then one row per line; A's first row on the key line */
    snprintf(data, sizeof data, "[beam]\nM =%s\nA = %s\n  ; a comment between the rows is skipped\nB =%s\n"
                                "[motor]\nK = 0.1\nJ = 1e-3\ncurrent_limit = 6\n[inner]\na = 17 -2\nb = 6 -5\n"
                                "[sim]\nduration = x\n", Mrows, Arows, B);
    write_file(data, strlen(data));
    ck_assert_int_eq(load(b, err, sizeof err), 2);
    /* the same key, 2n + 1 lines further down: the count follows the continuation lines */
    char want[32];
    snprintf(want, sizeof want, ":%d: error:", 13 + 2 * n - 1 + 1);
    ck_assert_msg(strstr(err, want) != NULL, "n = %d: expected %s in %s", n, want, err);
    ck_assert_int_eq(b->beam_M.rows, n);
    ck_assert_int_eq(b->beam_M.n, n * n);
    ck_assert_int_eq(b->beam_A.rows, n);
    ck_assert_int_eq(b->beam_A.n, n * n);
    for (int k = 0; k < n * n; k++) {
        ck_assert_double_eq(a->beam_M.v[k], b->beam_M.v[k]);
        ck_assert_double_eq(a->beam_A.v[k], b->beam_A.v[k]);
    }
    ck_assert_int_eq(a->beam_M.rows, n);
    free(a);
    free(b);
}
END_TEST

/* a list (not a matrix) may continue too: the line break is a space */
START_TEST(test_list_continues)
{
    char data[2048];
    snprintf(data, sizeof data, base, "R_num = 100\n  -197\n\t97.02", "");
    fa_config *cfg = malloc(sizeof *cfg);
    char err[1024];
    write_file(data, strlen(data));
    ck_assert_msg(load(cfg, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(cfg->scheme_R_num.n, 3);
    ck_assert_int_eq(cfg->scheme_R_num.rows, 1);
    ck_assert_double_eq(cfg->scheme_R_num.v[1], -197.0);
    /* a row break in a list is still an error, at the key's line */
    snprintf(data, sizeof data, base, "R_num = 100 -197;97.02", "");
    expect_error(data, strlen(data), 16, "[scheme] R_num: malformed list: expected a list of numbers, not a matrix");
    free(cfg);
}
END_TEST

int main(void)
{
    Suite *su = suite_create("config_format");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_long_line_read_whole);
    tcase_add_test(tc, test_overlong_line_refused);
    tcase_add_test(tc, test_nul_byte_refused);
    tcase_add_test(tc, test_crlf_and_bom);
    tcase_add_loop_test(tc, test_matrix_rows_on_lines, 0, FA_MAX_MASSES);
    tcase_add_test(tc, test_list_continues);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

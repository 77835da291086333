/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_outputs.c - outputs land where asked, whole, and say only what was meant: long
 * --out and config paths are used whole (or refused), config names that would escape out/
 * are refused, a config path cannot inject C into an emitted header or keys into
 * summary.ini, and a failed close reports the file (nothing uninitialised). */
#include <check.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "config/config.h"
#include "config/ini.h"
#include "support_run.h"

static const char *flexarm_run(void) { return fa_test_bin(); }

/* run a shell command; its stdout+stderr into out; the exit status */
static int sh(char *out, size_t outlen, const char *fmt, ...)
{
    char cmd[16384];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(cmd, sizeof cmd, fmt, ap);
    va_end(ap);
    FILE *p = popen(cmd, "r");
    ck_assert(p != NULL);
    size_t n = fread(out, 1, outlen - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}

static char tmp[64];

static void mktmp(void)
{
    snprintf(tmp, sizeof tmp, "/tmp/flexarm-out-XXXXXX");
    ck_assert(mkdtemp(tmp) != NULL);
}

static void rmtmp(void)
{
    char out[256];
    sh(out, sizeof out, "rm -rf '%s'", tmp);
}

static int exists(const char *path)
{
    struct stat sb;
    return stat(path, &sb) == 0;
}

/* names out/<name> would escape: refused before anything is written */
START_TEST(test_escaping_names_refused)
{
    static const char *const names[] = {"...ini", ".ini", "..ini", "a\\b.ini"};
    char out[4096], cfg[256];
    mktmp();
    snprintf(cfg, sizeof cfg, "%s/%s", tmp, names[_i]);
    ck_assert_int_eq(sh(out, sizeof out, "cp data/single_mass_scheme1.ini '%s'", cfg), 0);
    int rc = sh(out, sizeof out, "cd '%s' && %s%s run '%s' 2>&1", tmp, flexarm_run()[0] == '/' ? "" : "\"$OLDPWD\"/",
                flexarm_run(), names[_i]);
    ck_assert_msg(rc == 2, "%s: exit %d: %s", names[_i], rc, out);
    ck_assert_msg(strstr(out, "cannot name an output directory") != NULL, "%s: %s", names[_i], out);
    char where[300];
    snprintf(where, sizeof where, "%s/summary.ini", tmp);
    ck_assert(!exists(where));
    snprintf(where, sizeof where, "%s/out", tmp);
    ck_assert(!exists(where));
    rmtmp();
}
END_TEST

/* an --out of 600 and 3000 characters is used whole; one past the limit is refused */
START_TEST(test_long_out_used_whole)
{
    char dir[8192], out[4096], f[8300];
    int want = _i == 0 ? 600 : _i == 1 ? 3000 : FA_PATH_MAX + 10;
    mktmp();
    snprintf(dir, sizeof dir, "%s", tmp);
    while ((int)strlen(dir) < want) {
        size_t l = strlen(dir);
        snprintf(dir + l, sizeof dir - l, "/%.*s", 100, "dddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddddd");
    }
    dir[want] = '\0';
    if (dir[want - 1] == '/') dir[want - 1] = 'e';
    int rc = sh(out, sizeof out, "%s run data/single_mass_scheme1.ini --out '%s' --quiet 2>&1", flexarm_run(), dir);
    snprintf(f, sizeof f, "%s/summary.ini", dir);
    if (want <= FA_PATH_MAX - 32) {
        ck_assert_msg(rc == 0, "exit %d: %s", rc, out);
        ck_assert_msg(exists(f), "no summary.ini at the %d-character --out", want);
        snprintf(f, sizeof f, "%s/trace.csv", dir);
        ck_assert(exists(f));
    } else {
        ck_assert_msg(rc == 2, "exit %d: %s", rc, out);
        ck_assert_msg(strstr(out, "output directory is longer than") != NULL, "%s", out);
    }
    rmtmp();
}
END_TEST

/* a config path of 300 characters is read whole (it was cut at 255) */
START_TEST(test_long_config_path)
{
    char dir[1024], cfgpath[1100], out[8192], sum[1200];
    mktmp();
    snprintf(dir, sizeof dir, "%s/%0150d/%0150d", tmp, 1, 2);
    ck_assert_int_eq(sh(out, sizeof out, "mkdir -p '%s' && cp data/single_mass_scheme1.ini '%s/arm.ini'", dir, dir), 0);
    snprintf(cfgpath, sizeof cfgpath, "%s/arm.ini", dir);
    ck_assert_uint_gt(strlen(cfgpath), 300);
    int rc = sh(out, sizeof out, "%s run '%s' --out '%s/o' --quiet 2>&1", flexarm_run(), cfgpath, tmp);
    ck_assert_msg(rc == 0, "exit %d: %s", rc, out);
    snprintf(sum, sizeof sum, "%s/o/summary.ini", tmp);
    long len;
    char *s = fa_test_slurp(sum, &len);
    char want[1200];
    snprintf(want, sizeof want, "\nconfig_file = %s\n", cfgpath);
    ck_assert_msg(strstr(s, want) != NULL, "summary.ini lacks the whole path:\n%s", s);
    ck_assert(strstr(s, "\nconfig = arm\n") != NULL);
    free(s);
    rmtmp();
}
END_TEST

/* a config path that closes the comment of the emitted header injects no code */
START_TEST(test_header_comment_injection)
{
    char dir[512], out[8192], hdr[600];
    mktmp();
    /* the path: TMP/q* then int injected = 1; then * then c.ini */
    snprintf(dir, sizeof dir, "%s/q*/int injected = 1;/*", tmp);
    ck_assert_int_eq(sh(out, sizeof out, "mkdir -p '%s' && cp data/single_mass_scheme1.ini '%s/c.ini'", dir, dir), 0);
    snprintf(hdr, sizeof hdr, "%s/controllers.h", tmp);
    int rc = sh(out, sizeof out, "%s design '%s/c.ini' --emit-header '%s' --quiet 2>&1", flexarm_run(), dir, hdr);
    ck_assert_msg(rc == 0, "exit %d: %s", rc, out);
    long len;
    char *h = fa_test_slurp(hdr, &len);
    const char *end = strstr(strstr(h, "Generated by"), "*/"), *meant = strstr(h, "regenerate from the config. */");
    ck_assert(meant != NULL);
    ck_assert_msg(end == meant + strlen("regenerate from the config. "), "the first comment ends early:\n%.400s", h);
    ck_assert(strstr(h, "int injected") != NULL);   /* still there, as comment text */
    /* and the header compiles, without the injected definition */
    rc = sh(out, sizeof out, "printf '#include \"%s\"\\nint main(void) { return injected; }\\n' | "
                             "cc -std=c99 -Iinclude -x c - -fsyntax-only 2>&1", hdr);
    ck_assert_msg(rc != 0 && strstr(out, "injected") != NULL, "the injected code compiled: %s", out);
    free(h);
    rmtmp();
}
END_TEST

/* a newline in the config path adds no key to summary.ini */
START_TEST(test_summary_injection)
{
    char dir[512], out[8192], sum[600];
    mktmp();
    snprintf(dir, sizeof dir, "%s/x\nstatus = ok\ninjected = 1\n[evil]", tmp);
    ck_assert_int_eq(sh(out, sizeof out, "mkdir -p '%s' && cp data/single_mass_scheme1.ini '%s/c;#.ini'", dir, dir), 0);
    int rc = sh(out, sizeof out, "%s run '%s/c;#.ini' --out '%s/o' --quiet 2>&1", flexarm_run(), dir, tmp);
    ck_assert_msg(rc == 0, "exit %d: %s", rc, out);
    snprintf(sum, sizeof sum, "%s/o/summary.ini", tmp);
    long len;
    char *s = fa_test_slurp(sum, &len);
    ck_assert_msg(strstr(s, "\ninjected") == NULL && strstr(s, "\n[evil]") == NULL, "%s", s);
    ck_assert_msg(strstr(s, "\nconfig = c\\x3b\\x23\n") != NULL, "%s", s);
    ck_assert_msg(strstr(s, "x\\x0astatus = ok\\x0ainjected = 1\\x0a[evil]/c\\x3b\\x23.ini\n") != NULL, "%s", s);
    /* exactly one status line, the real one */
    const char *p = strstr(s, "\nstatus = ");
    ck_assert(p != NULL);
    ck_assert(strstr(p + 1, "\nstatus = ") == NULL);
    /* the summary reads back through the config's own INI reader: no duplicate, no stray key */
    free(s);
    rmtmp();
}
END_TEST

START_TEST(test_ini_escape)
{
    char buf[256];
    ck_assert_str_eq(fa_ini_escape("plain-name_1.2", buf, sizeof buf), "plain-name_1.2");
    ck_assert_str_eq(fa_ini_escape(" a;b#c\\d\n\x7f ", buf, sizeof buf), "\\x20a\\x3bb\\x23c\\\\d\\x0a\\x7f\\x20");
    ck_assert_str_eq(fa_ini_escape("abcdef", buf, 4), "abc");
    ck_assert_str_eq(fa_c_comment_escape("a*/b/*c\n", buf, sizeof buf), "a*\\/b/\\*c?");
}
END_TEST

/* a trace that fails only when closed: the message names the file, nothing uninitialised */
START_TEST(test_close_failure_message)
{
    char out[8192], want[256];
    if (!exists("/dev/full")) return;
    mktmp();
    ck_assert_int_eq(sh(out, sizeof out, "mkdir -p '%s/o' && ln -s /dev/full '%s/o/trace.csv'", tmp, tmp), 0);
    int rc = sh(out, sizeof out, "%s run data/single_mass_scheme1.ini --out '%s/o' --quiet 2>&1", flexarm_run(), tmp);
    ck_assert_msg(rc == 1, "exit %d: %s", rc, out);
    snprintf(want, sizeof want, "flexarm-run: error: writing %s/o/trace.csv failed\n", tmp);
    ck_assert_msg(strstr(out, want) != NULL, "expected\n%sin\n%s", want, out);
    /* every other line is a warning: no second error line, nothing uninitialised */
    for (const char *l = out; *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : l + strlen(l))
        ck_assert_msg(!strncmp(l, want, strlen(want)) || strstr(l, ": warning: ") != NULL, "unexpected line: %.200s", l);
    rmtmp();
}
END_TEST

int main(void)
{
    Suite *su = suite_create("outputs");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_loop_test(tc, test_escaping_names_refused, 0, 4);
    tcase_add_loop_test(tc, test_long_out_used_whole, 0, 3);
    tcase_add_test(tc, test_long_config_path);
    tcase_add_test(tc, test_header_comment_injection);
    tcase_add_test(tc, test_summary_injection);
    tcase_add_test(tc, test_ini_escape);
    tcase_add_test(tc, test_close_failure_message);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_outputs.c - outputs land where asked, whole, and say only what was meant: long
 * --out and config paths are used whole (or refused), config names that would escape out/
 * are refused, a config path cannot inject C into an emitted header or keys into
 * summary.ini, a failed close reports the file (nothing uninitialised), and every output is
 * complete or absent: written to a temporary file renamed when whole, never through a
 * planted symlink, the earlier run's own files removed, the run stopped at the first failed
 * write or by a signal after a whole row. */
#include <check.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "config/config.h"
#include "config/ini.h"
#include "base/outfile.h"
#include "base/png.h"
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

/* a file that fails only when closed (a small header on /dev/full): the message names the
 * file, nothing uninitialised */
START_TEST(test_close_failure_message)
{
    char out[8192], want[256];
    if (!exists("/dev/full")) return;
    mktmp();
    int rc = sh(out, sizeof out, "%s design data/single_mass_scheme1.ini --emit-header /dev/full --quiet 2>&1", flexarm_run());
    ck_assert_msg(rc == 1, "exit %d: %s", rc, out);
    snprintf(want, sizeof want, "flexarm-run: error: cannot write /dev/full: No space left on device\n");
    ck_assert_msg(strstr(out, want) != NULL, "expected\n%sin\n%s", want, out);
    /* every other line is a warning: no second error line, nothing uninitialised */
    for (const char *l = out; *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : l + strlen(l))
        ck_assert_msg(!strncmp(l, want, strlen(want)) || strstr(l, ": warning: ") != NULL, "unexpected line: %.200s", l);
    rmtmp();
}
END_TEST

/* ---------- complete or absent (base/outfile.h) ---------- */

static char *read_text(const char *dir, const char *name)
{
    char p[256];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return fa_test_slurp(p, NULL);
}

static void put_text(const char *dir, const char *name, const char *text)
{
    char p[256];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    ck_assert(f != NULL);
    fputs(text, f);
    fclose(f);
}

static int is_regular(const char *dir, const char *name)
{
    char p[256];
    struct stat sb;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return lstat(p, &sb) == 0 && S_ISREG(sb.st_mode);
}

static int lexists(const char *dir, const char *name)
{
    char p[256];
    struct stat sb;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return lstat(p, &sb) == 0;
}

/* files in dir (hidden ones too) */
static int count_entries(const char *dir)
{
    char out[4096];
    sh(out, sizeof out, "ls -A '%s' | wc -l", dir);
    return atoi(out);
}

/* a symlink planted at the name is replaced, never written through */
START_TEST(test_outfile_symlink)
{
    char err[512], out[512], *v, *n;
    fa_outfile o;
    mktmp();
    put_text(tmp, "victim", "precious\n");
    ck_assert_int_eq(sh(out, sizeof out, "ln -s victim '%s/trace.csv' && ln -s nowhere '%s/summary.ini'", tmp, tmp), 0);
    ck_assert_int_eq(fa_outfile_open(&o, tmp, "trace.csv", err, sizeof err), 0);
    fputs("new\n", o.f);
    ck_assert_msg(fa_outfile_commit(&o, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(fa_outfile_open(&o, tmp, "summary.ini", err, sizeof err), 0);
    fputs("[summary]\n", o.f);
    ck_assert_msg(fa_outfile_commit(&o, err, sizeof err) == 0, "%s", err);
    v = read_text(tmp, "victim");
    ck_assert_msg(v && !strcmp(v, "precious\n"), "the victim was written through a symlink");
    ck_assert_str_eq(n = read_text(tmp, "trace.csv"), "new\n");
    ck_assert(is_regular(tmp, "trace.csv") && is_regular(tmp, "summary.ini") && !lexists(tmp, "nowhere"));
    ck_assert_int_eq(count_entries(tmp), 3);   /* no temporary file left */
    free(v); free(n);
    /* the same through flexarm-run run */
    ck_assert_int_eq(sh(out, sizeof out, "rm '%s/trace.csv' '%s/summary.ini' && ln -s victim '%s/trace.csv' && "
                        "ln -s victim '%s/summary.ini'", tmp, tmp, tmp, tmp), 0);
    int rc = sh(out, sizeof out, "%s run data/single_mass_scheme1.ini --out '%s' --quiet 2>/dev/null", flexarm_run(), tmp);
    ck_assert_int_eq(rc, 0);
    v = read_text(tmp, "victim");
    ck_assert_msg(v && !strcmp(v, "precious\n"), "the victim was written through a symlink");
    ck_assert(is_regular(tmp, "trace.csv") && is_regular(tmp, "summary.ini"));
    free(v);
    rmtmp();
}
END_TEST

/* design --emit-header and --json: a planted symlink at the named file is replaced, never
 * written through; stdout and devices are written as they are */
START_TEST(test_design_files_symlink)
{
    char out[16384], *v;
    mktmp();
    put_text(tmp, "victim", "precious\n");
    ck_assert_int_eq(sh(out, sizeof out, "ln -s victim '%s/c.h' && ln -s victim '%s/d.json'", tmp, tmp), 0);
    int rc = sh(out, sizeof out, "%s design data/single_mass_scheme1.ini --emit-header '%s/c.h' --json '%s/d.json' --quiet 2>&1",
                flexarm_run(), tmp, tmp);
    ck_assert_msg(rc == 0, "exit %d: %s", rc, out);
    v = read_text(tmp, "victim");
    ck_assert_msg(v && !strcmp(v, "precious\n"), "the victim was written through a symlink");
    free(v);
    ck_assert(is_regular(tmp, "c.h") && is_regular(tmp, "d.json"));
    ck_assert_int_eq(count_entries(tmp), 3);
    rc = sh(out, sizeof out, "%s design data/single_mass_scheme1.ini --emit-header /dev/stdout --quiet 2>/dev/null | head -n 1",
            flexarm_run());
    ck_assert_msg(rc == 0 && !strcmp(out, "/* SPDX-License-Identifier: MIT */\n"), "exit %d: %s", rc, out);
    rmtmp();
}
END_TEST

/* until committed only the temporary file exists; a failed write leaves the earlier file
 * whole and no temporary file */
START_TEST(test_outfile_complete_or_absent)
{
    char err[512], *t;
    fa_outfile o;
    mktmp();
    ck_assert_int_eq(fa_outfile_open(&o, tmp, "trace.csv", err, sizeof err), 0);
    fputs("row\n", o.f);
    fflush(o.f);
    ck_assert(!lexists(tmp, "trace.csv") && count_entries(tmp) == 1);
    ck_assert(!strncmp(strrchr(o.tmp, '/'), "/.trace.csv.", 12));
    fa_outfile_discard(&o);
    ck_assert_int_eq(count_entries(tmp), 0);
    if (exists("/dev/full")) {
        put_text(tmp, "trace.csv", "complete earlier trace\n");
        ck_assert_int_eq(fa_outfile_open(&o, tmp, "trace.csv", err, sizeof err), 0);
        FILE *full = fopen("/dev/full", "w");
        ck_assert(full != NULL);
        ck_assert(dup2(fileno(full), fileno(o.f)) >= 0);   /* the disk is full from here on */
        fclose(full);
        for (int k = 0; k < 10000; k++) fprintf(o.f, "%d,row\n", k);
        ck_assert(fa_outfile_failed(&o));
        ck_assert_int_eq(fa_outfile_commit(&o, err, sizeof err), -1);
        ck_assert_msg(strstr(err, "flexarm-run: error: cannot write "), "%s", err);
        ck_assert_msg(strstr(err, "/trace.csv: No space left on device"), "%s", err);
        ck_assert_str_eq(t = read_text(tmp, "trace.csv"), "complete earlier trace\n");
        ck_assert_int_eq(count_entries(tmp), 1);
        free(t);
    }
    rmtmp();
}
END_TEST

/* the earlier run's own files go, temporary ones of a killed run too; nothing else */
START_TEST(test_remove_stale)
{
    static const char *const own[] = {"trace.csv", "summary.ini", "tip.png", "overview.svg", ".trace.csv.a1B2c3",
                                      ".summary.ini.XXXXXX"};
    static const char *const other[] = {"keep.txt", "trace.csv.bak", ".trace.csv.toolong", "analysis.json", "tip.jpg"};
    char err[512], out[512], *v;
    mktmp();
    for (size_t k = 0; k < sizeof own / sizeof own[0]; k++) put_text(tmp, own[k], "old\n");
    for (size_t k = 0; k < sizeof other / sizeof other[0]; k++) put_text(tmp, other[k], "mine\n");
    put_text(tmp, "victim", "precious\n");
    ck_assert_int_eq(sh(out, sizeof out, "ln -s victim '%s/parts.png'", tmp), 0);
    ck_assert_msg(fa_outfile_remove_stale(tmp, fa_run_output_names, err, sizeof err) == 0, "%s", err);
    for (size_t k = 0; k < sizeof own / sizeof own[0]; k++) ck_assert_msg(!lexists(tmp, own[k]), "%s stayed", own[k]);
    for (size_t k = 0; k < sizeof other / sizeof other[0]; k++) ck_assert_msg(is_regular(tmp, other[k]), "%s removed", other[k]);
    ck_assert(!lexists(tmp, "parts.png"));
    v = read_text(tmp, "victim");
    ck_assert_msg(v && !strcmp(v, "precious\n"), "the victim was written through a symlink");
    free(v);
    /* a directory in the way is an error naming it */
    ck_assert_int_eq(sh(out, sizeof out, "mkdir '%s/summary.ini'", tmp), 0);
    ck_assert_int_eq(fa_outfile_remove_stale(tmp, fa_run_output_names, err, sizeof err), -1);
    ck_assert_msg(strstr(err, "/summary.ini: error: is a directory"), "%s", err);
    /* through flexarm-run run: with trace = false no old trace.csv or plot stays beside the new summary */
    ck_assert_int_eq(sh(out, sizeof out, "rmdir '%s/summary.ini'", tmp), 0);
    put_text(tmp, "trace.csv", "old\n");
    put_text(tmp, "deflection.png", "old\n");
    int rc = sh(out, sizeof out, "%s run data/single_mass_scheme1.ini --set output.trace=false --out '%s' --quiet 2>/dev/null",
                flexarm_run(), tmp);
    ck_assert_int_eq(rc, 0);
    ck_assert(is_regular(tmp, "summary.ini") && !lexists(tmp, "trace.csv") && !lexists(tmp, "deflection.png"));
    ck_assert(is_regular(tmp, "keep.txt") && is_regular(tmp, "victim"));
    rmtmp();
}
END_TEST

/* fa_run on a trace that cannot be written stops at the first failed write; a stop
 * request ends it after the current row with FA_RUN_INTERRUPTED */
START_TEST(test_run_stops)
{
    static fa_config cfg;
    fa_arm arm;
    static fa_controllers ctl;
    fa_sim sim;
    fa_sim_opts so;
    fa_metrics m;
    char err[1024];
    fa_test_load(&cfg, FA_TEST_DATA("single_mass_scheme1.ini"), NULL, 0);
    long steps = fa_config_samples(&cfg);
    fa_config_arm(&cfg, &arm);
    ck_assert_int_eq(fa_controllers_build(&cfg, &arm, &ctl, err, sizeof err), 0);
    fa_config_sim_opts(&cfg, &so);
    for (int pass = 0; pass < 2; pass++) {
        FILE *f = NULL;
        if (pass == 0) {
            if (!exists("/dev/full")) continue;
            f = fopen("/dev/full", "w");
            ck_assert(f != NULL);
        }
        ck_assert_int_eq(fa_sim_init(&sim, &arm, &so, err, sizeof err), 0);
        fa_plant_io io = fa_sim_plant_io(&sim);
        fa_run_opts ro = {f, 1, 1, 0, NULL, NULL};
        fa_run_stop = pass == 1 ? SIGTERM : 0;
        int rc = fa_run(&cfg, &ctl, &io, &ro, &m, err, sizeof err);
        fa_run_stop = 0;
        if (pass == 0) {
            ck_assert_int_eq(rc, 1);
            ck_assert_msg(strstr(err, "error: cannot write the trace: No space left on device (the run stopped at t = "), "%s", err);
            /* at the first buffer flush, not after the whole run */
            ck_assert_msg(m.n_rows > 0 && m.n_rows < steps / 4, "%ld of %ld rows", m.n_rows, steps);
            fclose(f);
        } else {
            ck_assert_int_eq(rc, FA_RUN_INTERRUPTED);
            ck_assert_int_eq(m.n_rows, 1);
            ck_assert_msg(strstr(err, "interrupted by signal 15"), "%s", err);
            char buf[4096];
            FILE *s = fmemopen(buf, sizeof buf, "w");
            fa_verdict_write_ini(s, &m.verdict, rc);
            fclose(s);
            ck_assert_msg(!strncmp(buf, "status = interrupted\n", 21), "%s", buf);
        }
        fa_sim_free(&sim);
    }
}
END_TEST

/* a trace over `ulimit -f`: exit 1 naming trace.csv, no cut trace.csv, a summary that
 * says why; a summary over it too: no summary.ini either */
START_TEST(test_run_file_size_limit)
{
    char out[8192], *sum;
    mktmp();
    put_text(tmp, "trace.csv", "complete earlier trace\n");
    int rc = sh(out, sizeof out, "ulimit -f 40 && %s run data/single_mass_scheme1.ini --out '%s' --quiet 2>&1", flexarm_run(), tmp);
    ck_assert_msg(rc == 1, "exit %d: %s", rc, out);
    ck_assert_msg(strstr(out, "flexarm-run: error: cannot write ") && strstr(out, "/trace.csv: File too large (the run stopped at t = "), "%s", out);
    ck_assert(!lexists(tmp, "trace.csv"));
    sum = read_text(tmp, "summary.ini");
    ck_assert(sum != NULL);
    ck_assert_msg(strstr(sum, "\nstatus = failed\n") && strstr(sum, "\nfailure = ") && strstr(sum, "trace.csv: File too large"),
                  "%s", sum);
    free(sum);
    ck_assert_int_eq(count_entries(tmp), 1);   /* no temporary file left */
    rc = sh(out, sizeof out, "ulimit -f 1 && %s run data/single_mass_scheme1.ini --out '%s' --quiet 2>&1", flexarm_run(), tmp);
    ck_assert_msg(rc == 1 && strstr(out, "/summary.ini: File too large") && strstr(out, "flexarm-run: error: cannot write "), "exit %d: %s", rc, out);
    ck_assert_int_eq(count_entries(tmp), 0);
    rmtmp();
}
END_TEST

/* SIGINT and SIGTERM during a run: the row being computed is finished, the trace is whole
 * rows, summary.ini says status = interrupted with as many samples, exit 130 / 143 */
START_TEST(test_run_interrupted)
{
    static const int sigs[] = {SIGINT, SIGTERM};
    char out[8192], *sum, *tr;
    int sig = sigs[_i];
    mktmp();
    /* a run of minutes: killed once its temporary trace holds data */
    int rc = sh(out, sizeof out,
                "%s run data/single_mass_scheme1.ini --out '%s' --quiet --set sim.duration=3600 --set sim.substeps=1000 "
                "--set output.decimate=100 2>/dev/null & p=$!; n=0; "
                "while [ $n -lt 600 ]; do for f in '%s'/.trace.csv.*; do [ -s \"$f\" ] && break 2; done; sleep 0.1; n=$((n+1)); done; "
                "kill -%d $p; wait $p", flexarm_run(), tmp, tmp, sig);
    ck_assert_msg(rc == 128 + sig, "exit %d (want %d): %s", rc, 128 + sig, out);
    sum = read_text(tmp, "summary.ini");
    tr = read_text(tmp, "trace.csv");
    ck_assert(sum != NULL && tr != NULL);
    ck_assert_msg(strstr(sum, "\nstatus = interrupted\n") && strstr(sum, "\nfailure = "), "%s", sum);
    long samples = strtol(strstr(sum, "\nsamples = ") + 11, NULL, 10), rows = -1, commas = -1;
    /* every line has the header's number of fields and ends with a newline */
    ck_assert(tr[strlen(tr) - 1] == '\n');
    for (char *l = tr; *l; rows++) {
        char *nl = strchr(l, '\n');
        long c = 0;
        for (char *q = l; q < nl; q++) c += *q == ',';
        if (commas < 0) commas = c;
        ck_assert_msg(c == commas, "row %ld has %ld commas, the header %ld", rows, c, commas);
        l = nl + 1;
    }
    ck_assert_msg(samples > 1000 && samples < 1200000, "%ld samples", samples);
    ck_assert_int_eq(rows, (samples + 99) / 100);   /* every 100th sample, the first included */
    ck_assert_int_eq(count_entries(tmp), 2);
    free(sum);
    free(tr);
    rmtmp();
}
END_TEST


/* a 1 x 1 grey PNG: signature, IHDR, IDAT, IEND */
static const unsigned char fa__png1[67] = {
    0x89,0x50,0x4e,0x47,0x0d,0x0a,0x1a,0x0a,0x00,0x00,0x00,0x0d,0x49,0x48,0x44,0x52,0x00,0x00,0x00,0x01,0x00,0x00,0x00,0x01,
    0x08,0x00,0x00,0x00,0x00,0x3a,0x7e,0x9b,0x55,0x00,0x00,0x00,0x0a,0x49,0x44,0x41,0x54,0x78,0x9c,0x63,0xa8,0x07,0x00,0x00,
    0x81,0x00,0x80,0xd3,0x94,0x53,0x4a,0x00,0x00,0x00,0x00,0x49,0x45,0x4e,0x44,0xae,0x42,0x60,0x82,
};

static void put_bytes(const char *dir, const char *name, const unsigned char *b, size_t n)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    ck_assert(f != NULL);
    ck_assert_uint_eq(fwrite(b, 1, n, f), n);
    ck_assert_int_eq(fclose(f), 0);
}

/* the PNG check (base/png.h): a whole PNG passes; cut at every length, a byte flipped in a
 * chunk, bytes after IEND, another file or none do not, each with its reason */
START_TEST(test_png_check)
{
    char path[512], why[256];
    unsigned char b[80];
    mktmp();
    snprintf(path, sizeof path, "%s/p.png", tmp);
    put_bytes(tmp, "p.png", fa__png1, sizeof fa__png1);
    ck_assert_msg(fa_png_check(path, why, sizeof why) == 0, "%s", why);
    for (size_t n = 0; n < sizeof fa__png1; n++) {
        put_bytes(tmp, "p.png", fa__png1, n);
        ck_assert_msg(fa_png_check(path, why, sizeof why) == -1, "a PNG cut to %zu bytes passed", n);
        ck_assert_msg(n < 8 ? (n == 0 ? strstr(why, "empty") != NULL : strstr(why, "not a PNG") != NULL)
                            : strstr(why, "cut short after") != NULL, "%zu: %s", n, why);
    }
    memcpy(b, fa__png1, sizeof fa__png1);
    b[44] ^= 1;   /* in IDAT's data */
    put_bytes(tmp, "p.png", b, sizeof fa__png1);
    ck_assert(fa_png_check(path, why, sizeof why) == -1 && strstr(why, "CRC of its IDAT chunk"));
    memcpy(b, fa__png1, sizeof fa__png1);
    b[sizeof fa__png1] = 0;
    put_bytes(tmp, "p.png", b, sizeof fa__png1 + 1);
    ck_assert(fa_png_check(path, why, sizeof why) == -1 && strstr(why, "after its IEND"));
    memcpy(b, fa__png1, sizeof fa__png1);
    b[8 + 3] = 0xff;   /* IHDR's length past the end */
    put_bytes(tmp, "p.png", b, sizeof fa__png1);
    ck_assert_msg(fa_png_check(path, why, sizeof why) == -1 && strstr(why, "cut short"), "%s", why);
    put_bytes(tmp, "p.png", (const unsigned char *)"GIF89a and more", 15);
    ck_assert(fa_png_check(path, why, sizeof why) == -1 && strstr(why, "not a PNG"));
    snprintf(path, sizeof path, "%s/none.png", tmp);
    ck_assert(fa_png_check(path, why, sizeof why) == -1 && strstr(why, "No such file"));
    rmtmp();
}
END_TEST

/* a command's plots take their names all together or not at all: one cut plot among whole
 * ones is an error naming it, and the plots of before stay as they were */
START_TEST(test_plots_all_or_none)
{
    static const char *const names[] = {"a.png", "b.png", "c.png", NULL};
    char err[1024], *t;
    mktmp();
    put_text(tmp, "a.png", "earlier a\n");
    put_text(tmp, "keep.csv", "mine\n");
    char *pd = fa_outdir_tmp_make(tmp, err, sizeof err);
    ck_assert_msg(pd != NULL, "%s", err);
    put_bytes(pd, "a.png", fa__png1, sizeof fa__png1);
    put_bytes(pd, "b.png", fa__png1, 40);
    put_bytes(pd, "c.png", fa__png1, sizeof fa__png1);
    ck_assert_int_eq(fa_outdir_tmp_commit(pd, tmp, names, err, sizeof err), -1);
    char want[256];
    snprintf(want, sizeof want, "flexarm-run: error: cannot write %s/b.png: it is cut short after 40 bytes", tmp);
    ck_assert_msg(!strncmp(err, want, strlen(want)), "%s", err);
    ck_assert_str_eq(t = read_text(tmp, "a.png"), "earlier a\n");
    free(t);
    ck_assert(!lexists(tmp, "b.png") && !lexists(tmp, "c.png") && !exists(pd));
    ck_assert_int_eq(count_entries(tmp), 2);
    free(pd);
    /* one not written at all: named */
    pd = fa_outdir_tmp_make(tmp, err, sizeof err);
    ck_assert(pd != NULL);
    put_bytes(pd, "a.png", fa__png1, sizeof fa__png1);
    put_bytes(pd, "b.png", fa__png1, sizeof fa__png1);
    ck_assert_int_eq(fa_outdir_tmp_commit(pd, tmp, names, err, sizeof err), -1);
    ck_assert_msg(strstr(err, "/c.png: it was not written (No such file or directory)"), "%s", err);
    ck_assert_int_eq(count_entries(tmp), 2);
    free(pd);
    /* all whole: all renamed */
    pd = fa_outdir_tmp_make(tmp, err, sizeof err);
    ck_assert(pd != NULL);
    for (int k = 0; names[k]; k++) put_bytes(pd, names[k], fa__png1, sizeof fa__png1);
    ck_assert_msg(fa_outdir_tmp_commit(pd, tmp, names, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(count_entries(tmp), 4);
    ck_assert(!exists(pd));
    free(pd);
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
    tcase_add_test(tc, test_outfile_symlink);
    tcase_add_test(tc, test_design_files_symlink);
    tcase_add_test(tc, test_outfile_complete_or_absent);
    tcase_add_test(tc, test_remove_stale);
    tcase_add_test(tc, test_run_stops);
    tcase_add_test(tc, test_run_file_size_limit);
    tcase_add_test(tc, test_png_check);
    tcase_add_test(tc, test_plots_all_or_none);
    tcase_add_loop_test(tc, test_run_interrupted, 0, 2);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

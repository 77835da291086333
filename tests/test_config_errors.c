/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_config_errors.c - a table of bad configs and command lines: each must exit 2 with
 * "FILE:LINE: error: ..." (or "--set: error: ...") on stderr, and create no output. */
#include <check.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "config/config.h"
#include "support_run.h"

/* A valid single-mass config, one key per line; cases replace one line (1-based). */
static const char *const base[] = {
    "[beam]",                    /* 1 */
    "M = 0.12136",               /* 2 */
    "A = -5.3095",               /* 3 */
    "B = 5.3095",                /* 4 */
    "tip_damping = 0.06",        /* 5 */
    "[motor]",                   /* 6 */
    "K = 0.112985",              /* 7 */
    "J = 2.861311e-4",           /* 8 */
    "V = 6.322469e-4",           /* 9 */
    "current_limit = 6",         /* 10 */
    "[inner]",                   /* 11 */
    "period = 0.003",            /* 12 */
    "a = 17.442 -2.442",         /* 13 */
    "b = 6.667 -5.667",          /* 14 */
    "[scheme]",                  /* 15 */
    "R_num = 100 -197 97.02",    /* 16 */
    "R_den = 1 -1.61 0.61",      /* 17 */
    "[trajectory]",              /* 18 */
    "start = -0.1",              /* 19 */
    "end = 0.1",                 /* 20 */
    "acceleration = 8.75",       /* 21 */
    "[sim]",                     /* 22 */
    "duration = 1.0",            /* 23 */
    "substeps = 10",             /* 24 */
};
#define N_BASE ((int)(sizeof base / sizeof base[0]))

typedef struct {
    int line;             /* line to replace (0: none) */
    const char *text;     /* replacement ("" deletes the key, leaving an empty line) */
    const char *set;      /* --set argument, or NULL */
    int want_line;        /* expected line in the message; 0: "FILE: error:"; -1: "--set: error:" */
    const char *want;     /* substring of the message */
} bad_case;

static const bad_case cases[] = {
    {6, "[motr]", NULL, 6, "unknown section [motr] (did you mean [motor]?)"},
    {8, "Jm = 2.861311e-4", NULL, 8, "unknown key 'Jm' in [motor] (did you mean 'J'?)"},
    {7, "", NULL, 24, "missing required key 'K' in [motor]"},
    {8, "J = abc", NULL, 8, "[motor] J: 'abc' is not a number"},
    {13, "a = 17.442 x", NULL, 13, "[inner] a: malformed list"},
    {2, "M = 0.1 0; 0 0.1", NULL, 2, "[beam] M must be 1×1"},
    {2, "M = -0.12136", NULL, 2, "mass 1 must be > 0"},
    {12, "period = 0", NULL, 12, "[inner] period must be >= 1e-05 (got 0)"},
    {24, "substeps = 0", NULL, 24, "[sim] substeps must be >= 1"},
    {10, "current_limit = 0", NULL, 10, "[motor] current_limit must be > 0"},
    {23, "duration = 0.2", NULL, 23, "the move ends at"},
    {21, "acceleration = -1", NULL, 21, "[trajectory] acceleration must be > 0"},
    {5, "tip_damping = nan", NULL, 5, "is not a number"},
    {0, NULL, "motor.J=-1", -1, "[motor] J must be > 0"},
    {0, NULL, "motor.J", -1, "is not section.key=value"},
    {0, NULL, "moto.J=1", -1, "unknown section [moto]"},
    {0, NULL, "inner.decoupling=full", -1, "is not one of none|constant|exact"},
    {4, "B = 5.3095 1", NULL, 2, "[beam] M must be 2×2"},
    {3, "A = -5.3095 1", NULL, 3, "[beam] A must be 1×1 for 1 mass (got 2 values in 1 row)"},
    {3, "A = -5.3095 1; 2", NULL, 3, "[beam] A: malformed matrix: row 2 has 1 values, row 1 has 2"},
    {20, "end", NULL, 20, "malformed line"},
    /* what is read is what was written: duplicates, stray indentation, continuation lines */
    {8, "J = 2.861311e-4\nJ = 1", NULL, 9, "duplicate key 'J' in [motor] (first given at line 8)"},
    {11, "[motor]", NULL, 11, "duplicate section [motor] (first at line 6)"},
    {7, "  K = 0.112985", NULL, 7, "indented line continues no value"},
    {5, "\n  tip_damping = 0.06", NULL, 6, "indented line continues no value"},
    {20, "end = 0.1\n  0.2", NULL, 20, "[trajectory] end: '0.1 0.2' is not a number"},
    {14, "b = 6.667\n   -5.667\nbogus = 1", NULL, 16, "unknown key 'bogus' in [inner]"},
    {20, "end = 0.1 ; a comment\n  ; a commented-out continuation\nstart = 0", NULL, 22, "duplicate key 'start'"},
    /* bounded periods, sample counts, period ratio, trace size, model scale */
    {12, "period = 1e-300", NULL, 12, "[inner] period must be >= 1e-05 (got 1e-300)"},
    {12, "period = 1e-10", NULL, 12, "[inner] period must be >= 1e-05"},
    {12, "period = 1e-5", "scheme.period=1", -1, "[scheme] period (1 s) is 100000 inner periods; at most 10000"},
    {12, "period = 1e-5", "sim.duration=2000", -1, "200000001 samples; at most 100000000"},
    {0, NULL, "output.max_trace_bytes=10000", 23, "above [output] max_trace_bytes = 10000"},
    {0, NULL, "output.max_trace_bytes=100000", 23, "write it compact ([output] trace_format = compact"},
    {0, NULL, "sensors.encoder_cpr=1e300", -1, "[sensors] encoder_cpr must be <= 1.07374e+09"},
    {2, "M = 1e300", NULL, 2, "[beam] M"},
    {3, "A = -1e300", NULL, 3, "[beam] A"},
    {3, "A = 5.3095", NULL, 3, "design failed ([beam] A): design: the beam is unstable"},
    /* the serial line must carry a SAMPLE every period: 38 bytes in 3 ms need 140741 bit/s */
    {24, "substeps = 10\n[rig]\nbaud = 115200", NULL, 26, "[rig] baud = 115200 bit/s cannot carry a 38-byte SAMPLE every 3 ms (1 mass): that needs 140741 bit/s"},
    {24, "substeps = 10\n[experiment]\ntarget = rig", "inner.period=0.0005", 0, "[rig] baud = 460800 bit/s cannot carry a 38-byte SAMPLE every 0.5 ms"},
    /* closed-loop sizing that would need a move ending after the simulation: refused at [sim]
     * duration without simulating ever longer moves */
    {21, "sizing = closed_loop", "motor.current_limit=0.5", 23,
     "[trajectory] sizing = closed_loop: every move that ends by the end of the simulation ([sim] duration = 1 s) exceeds"},
    {21, "sizing = closed_loop\ntype = parabolic", "inner.current_limit=0.5", 24,
     "[trajectory] sizing = closed_loop: every move that ends by the end of the simulation ([sim] duration = 1 s) exceeds"},
    /* what a newcomer writes: milliseconds as a bare number, a decimal comma, no [motor] at all,
     * given a(z), b(z) beside a design that computes them */
    {12, "period = 3", NULL, 12, "[inner] period must be <= 1 s (got 3 s; a bare number is in s: did you mean '3 ms'?)"},
    {0, NULL, "scheme.period=6", -1, "did you mean '6 ms'?"},
    {12, "period = 3 ms", "sim.duration=5000", -1, "[sim] duration must be"},
    {8, "J = 8,61e-4", NULL, 8, "[motor] J: '8,61e-4' has a decimal comma; the decimal point is '.' (write 8.61e-4)"},
    {13, "a = 17.442 -2.442\ndesign = paper", NULL, 13,
     "[inner] a and [inner] design = paper (line 14) conflict: the design computes a(z), b(z) for this motor"},
    {13, "design = lead", NULL, 14, "[inner] b and [inner] design = lead (line 13) conflict"},
    {13, "a = 17.442 -2.442\ndesign = paper", "'inner.a=17 -2'", -1, "[inner] a and [inner] design = paper (line 14) conflict"},
    /* a move of 1e13 rad: refused at once (its deflection peak is not searched over 1e15 steps) */
    {0, NULL, "trajectory.end=1e13", 23, "the move ends at"},
    {0, NULL, "trajectory.end=-1e30", 23, "the move ends at"},
    /* no accepted input hangs: numbers as users mean them, values and what they derive within
     * 1e150 (a product of two stays finite; beyond, GSL's balancing spun for minutes) */
    {7, "K = 0x1p-3", NULL, 7, "[motor] K: '0x1p-3' is a hex float; write a decimal number"},
    {13, "a = 17.442 -0x1.2p3", NULL, 13, "[inner] a: malformed list: '-0x1.2p3' is a hex float; write a decimal number"},
    {8, "J = inf", NULL, 8, "[motor] J: 'inf' is not a number (a value must be finite)"},
    {8, "J = -Infinity", NULL, 8, "[motor] J: '-Infinity' is not a number (a value must be finite)"},
    {13, "a = 17.442 NaN", NULL, 13, "[inner] a: malformed list: 'NaN' is not a number (a value must be finite)"},
    {8, "J = 1e999", NULL, 8, "[motor] J: '1e999' is beyond the range of a double"},
    {8, "J = 4.9e-324", NULL, 8, "[motor] J: '4.9e-324' is below the smallest normal double"},
    {0, NULL, "coupling.h=1e308", -1, "[coupling] h: 1e+308 is beyond 1e+150 in magnitude"},
    {0, NULL, "coupling.h=1e305", -1, "[coupling] h: 1e+305 is beyond 1e+150 in magnitude"},
    {0, NULL, "inner.c0=1e308", -1, "[inner] c0: 1e+308 is beyond 1e+150 in magnitude"},
    {0, NULL, "'inner.a=17.442 -1e308'", -1, "[inner] a: -1e+308 is beyond 1e+150 in magnitude"},
    {20, "end = 1e150 rev", NULL, 20, "[trajectory] end: 6.28319e+150 is beyond"},   /* in range as typed, not in rad */
    /* derived: each value typed is in range, what the plant or the loop makes of it is not */
    {0, NULL, "coupling.h=1e149", -1, "[coupling] h = 1e+149: the plant's state matrix derived from it has an entry of"},
    {8, "J = 3e-308", NULL, 8, "[motor] J = 3e-308: the plant's state matrix derived from it has an entry of"},
    {0, NULL, "motor.K=3e-308", -1, "[motor] K = 3e-308: the inner controller derived from it"},
    {0, NULL, "'inner.a=17.442 -1e149'", -1, "[inner] a: the loop's model (as it runs) derived from it has an entry of"},
    {0, NULL, "experiment.stiffness_scale=1e149", -1, "[experiment] stiffness_scale = 1e+149: the simulated plant's state matrix"},
    /* the general case of a move far beyond the simulation, with the longest simulation there is */
    {0, NULL, "trajectory.end=-1e13 --set sim.duration=3600", -1, "the move ends at"},
    /* a key given twice by --set: neither wins silently (the words go through the shell) */
    {0, NULL, "motor.K=0.2 --set sim.duration=2 --set motor.K=0.3", -1,
     "[motor] K is given twice: 'motor.K=0.2' (--set 1) and 'motor.K=0.3' (--set 3); give it once"},
};

/* The base with c's line replaced and lines c->line + 1 .. upto dropped. */
static const char *write_case(const bad_case *c, const char *dir, int upto)
{
    static char path[512];
    snprintf(path, sizeof path, "%s/bad.ini", dir);
    FILE *f = fopen(path, "w");
    ck_assert(f != NULL);
    for (int i = 1; i <= N_BASE; i++)
        if (!(i > c->line && i <= upto)) fprintf(f, "%s\n", i == c->line ? c->text : base[i - 1]);
    fclose(f);
    return path;
}

/* run CONFIG: exit 2, the message at its place, no output directory */
static void check_refused(const bad_case *c, int upto, int _i)
{
    char dir[] = "/tmp/flexarm-cfgerr-XXXXXX";
    ck_assert(mkdtemp(dir) != NULL);
    const char *path = write_case(c, dir, upto);
    char cmd[2048], out[4096] = "", outdir[600];
    snprintf(outdir, sizeof outdir, "%s/out", dir);
    snprintf(cmd, sizeof cmd, "%s run %s --out %s %s%s 2>&1 >/dev/null", fa_test_bin(), path, outdir,
             c->set ? "--set " : "", c->set ? c->set : "");
    FILE *p = popen(cmd, "r");
    ck_assert(p != NULL);
    size_t n = fread(out, 1, sizeof out - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 2, "case %d: exit status %d, output: %s", _i, WEXITSTATUS(st), out);
    char prefix[700];
    if (c->want_line > 0) snprintf(prefix, sizeof prefix, "%s:%d: error: ", path, c->want_line);
    else if (c->want_line == 0) snprintf(prefix, sizeof prefix, "%s: error: ", path);
    else snprintf(prefix, sizeof prefix, "--set: error: ");
    const char *msg = out;   /* warnings ("FILE:LINE: warning: ...") may come first */
    for (const char *nl; (nl = strchr(msg, '\n')) && strstr(msg, ": warning: ") && strstr(msg, ": warning: ") < nl;) msg = nl + 1;
    ck_assert_msg(strncmp(msg, prefix, strlen(prefix)) == 0, "case %d: expected '%s...', got: %s", _i, prefix, out);
    ck_assert_msg(strstr(out, c->want) != NULL, "case %d: expected '%s' in: %s", _i, c->want, out);
    struct stat sb;
    ck_assert_msg(stat(outdir, &sb) != 0, "case %d: output directory was created", _i);
    unlink(path);
    rmdir(dir);
}

START_TEST(test_bad_config)
{
    check_refused(&cases[_i], 0, _i);
}
END_TEST

/* a config without its [motor] section: the section is named, not its first key at the end */
START_TEST(test_missing_section)
{
    static const bad_case no_motor = {6, "", NULL, 0, "no [motor] section: it must give K, J and current_limit"};
    check_refused(&no_motor, 10, 0);
}
END_TEST

START_TEST(test_base_is_valid)
{
    bad_case ok = {0, NULL, NULL, 0, NULL};
    char dir[] = "/tmp/flexarm-cfgok-XXXXXX";
    ck_assert(mkdtemp(dir) != NULL);
    const char *path = write_case(&ok, dir, 0);
    fa_config cfg;
    char err[512];
    ck_assert_msg(fa_config_load_designed(&cfg, path, NULL, 0, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(fa_config_n_masses(&cfg), 1);
    ck_assert_double_eq_tol(cfg.motor_J, 2.861311e-4, 1e-15);
    /* a design asked for on the command line replaces the file's a and b (no conflict) */
    const char *sets[] = {"inner.design=paper"};
    ck_assert_msg(fa_config_load_designed(&cfg, path, sets, 1, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(cfg.inner_design, 1);
    ck_assert(cfg.inner_a.v[0] != 17.442);
    /* the trace bound at the compact trace's width: 334 rows of 256 bytes fit 100 000 bytes
     * (at the full trace's 368 bytes they do not: the table above) */
    const char *compact[] = {"output.max_trace_bytes=100000", "output.trace_format=compact"};
    ck_assert_msg(fa_config_load_designed(&cfg, path, compact, 2, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(cfg.trace_format, FA_TRACE_COMPACT);
    unlink(path);
    rmdir(dir);
}
END_TEST

START_TEST(test_unreadable_and_usage)
{
    char out[2048] = "";
    FILE *p = popen("${FLEXARM_RUN:-build/flexarm-run} run /nonexistent/x.ini 2>&1 >/dev/null", "r");
    size_t n = fread(out, 1, sizeof out - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    ck_assert_int_eq(WEXITSTATUS(st), 2);
    ck_assert_msg(strstr(out, "/nonexistent/x.ini: error: cannot read config") != NULL, "%s", out);
    p = popen("${FLEXARM_RUN:-build/flexarm-run} run data/single_mass_scheme1.ini --bogus 2>&1 >/dev/null", "r");
    n = fread(out, 1, sizeof out - 1, p);
    out[n] = '\0';
    st = pclose(p);
    ck_assert_int_eq(WEXITSTATUS(st), 2);
    ck_assert_msg(strstr(out, "unknown option '--bogus'") != NULL, "%s", out);
    ck_assert_int_eq(WEXITSTATUS(system("${FLEXARM_RUN:-build/flexarm-run} --help >/dev/null")), 0);
    ck_assert_int_eq(WEXITSTATUS(system("${FLEXARM_RUN:-build/flexarm-run} --version >/dev/null")), 0);
}
END_TEST

/* docs/config.md and the man page's key summary are generated from the key table: both current. */
/* a config that is not a regular file, or longer than 1 MiB, is refused at once: /dev/zero has
 * no newline to end its first line, a FIFO without a writer blocks in open */
static void refused_at_once(const char *path, const char *want)
{
    char cmd[1024], out[2048] = "";
    snprintf(cmd, sizeof cmd, "timeout 60 %s run %s --out /tmp/flexarm-notregular 2>&1 >/dev/null", fa_test_bin(), path);
    FILE *p = popen(cmd, "r");
    ck_assert(p != NULL);
    size_t n = fread(out, 1, sizeof out - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 2, "%s: exit status %d (124: hung), output: %s", path, WEXITSTATUS(st), out);
    ck_assert_msg(strstr(out, want) != NULL, "%s: expected '%s' in: %s", path, want, out);
}

START_TEST(test_not_a_regular_file)
{
    char dir[] = "/tmp/flexarm-cfgfile-XXXXXX", path[600];
    ck_assert(mkdtemp(dir) != NULL);
    refused_at_once("/dev/zero", "/dev/zero: error: is a character device, not a config file (a config is a regular file)");
    snprintf(path, sizeof path, "%s/fifo.ini", dir);
    ck_assert_int_eq(mkfifo(path, 0600), 0);
    refused_at_once(path, "fifo.ini: error: is a FIFO, not a config file");
    unlink(path);
    snprintf(path, sizeof path, "%s/big.ini", dir);
    FILE *f = fopen(path, "w");
    ck_assert(f != NULL);
    for (int i = 0; i < 70000; i++) fputs("; a comment line\n", f);   /* 1.19 MB */
    fclose(f);
    refused_at_once(path, "big.ini: error: the config is 1190000 bytes; at most 1048576 (1 MiB)");
    unlink(path);
    rmdir(dir);
}
END_TEST

START_TEST(test_config_doc_current)
{
    ck_assert_msg(WEXITSTATUS(system("scripts/gen-docs --check")) == 0,
                  "docs/config.md or docs/flexarm-run.1 is stale: run scripts/gen-docs");
}
END_TEST

int main(void)
{
    Suite *su = suite_create("config_errors");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_base_is_valid);
    tcase_add_loop_test(tc, test_bad_config, 0, (int)(sizeof cases / sizeof cases[0]));
    tcase_add_test(tc, test_missing_section);
    tcase_add_test(tc, test_unreadable_and_usage);
    tcase_add_test(tc, test_not_a_regular_file);
    tcase_add_test(tc, test_config_doc_current);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

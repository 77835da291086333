/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_rig_session.c - rig sessions over pseudo-terminals: the virtual rig (the rig logic
 * of firmware/common on the simulator) against the host session, both as the built
 * flexarm-run.  Lockstep sessions must reproduce the offline reference simulation to
 * 1e-9 in every traced column; injected faults must produce their reaction, exit code,
 * message and a CSV of exactly the samples received. */
#define _GNU_SOURCE
#include <check.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include "flexarm/protocol.h"
#include "rig/rig_session.h"
#include "rig/serial.h"
#include "support_run.h"
#include "rig/virtual_rig.h"

/* the normal build even under make check-sanitize: these sessions are timed, and a sanitized
 * host is several times slower */
#define BIN fa_test_bin()   /* $FLEXARM_RUN (make check-sanitize), else build/flexarm-run */
#define MAX_ARGS 48
#define MAX_COLS 40
#define MAX_ROWS 4000

/* ---------- processes ---------- */

typedef struct {
    pid_t pid;
    char pty[128];
    char err_path[64];
} vrig_proc;

/* a name of this run's own: the pid alone repeats (pids are reused, and the names of
 * earlier runs stay in /tmp), so the start time in µs goes with it */
static void tmpname(char *buf, size_t n, const char *what)
{
    static int k;
    static long long t0;
    if (!t0) t0 = (long long)(fa_now_ns() / 1000);
    snprintf(buf, n, "/tmp/flexarm-rigtest-%d-%lld-%d-%s", (int)getpid(), t0, k++, what);
}

/* rig_time_us is the rig's µs clock modulo 2^32 (it wraps every 71.6 minutes): the
 * interval from a to b, both as traced */
static double rig_us_diff(double b, double a)
{
    return (double)(uint32_t)((uint32_t)b - (uint32_t)a);
}

static void build_argv(const char **argv, int *argc, const char *const *extra)
{
    for (int i = 0; extra && extra[i]; i++) {
        ck_assert(*argc + 2 < MAX_ARGS);
        argv[(*argc)++] = extra[i];
    }
    argv[*argc] = NULL;
}

/* Start `flexarm-run virtual-rig CONFIG --pty ARGS...`; read the pty path from its stdout. */
static void vrig_start(vrig_proc *v, const char *config, const char *const *args)
{
    const char *argv[MAX_ARGS];
    int argc = 0, out[2];
    argv[argc++] = BIN;
    argv[argc++] = "virtual-rig";
    argv[argc++] = config;
    argv[argc++] = "--pty";
    build_argv(argv, &argc, args);
    tmpname(v->err_path, sizeof v->err_path, "vrig.err");
    ck_assert_int_eq(pipe(out), 0);
    v->pid = fork();
    ck_assert(v->pid >= 0);
    if (v->pid == 0) {
        int e = open(v->err_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(out[1], 1);
        dup2(e, 2);
        close(out[0]);
        execv(BIN, (char *const *)argv);
        _exit(127);
    }
    close(out[1]);
    size_t len = 0;
    struct pollfd p = {out[0], POLLIN, 0};
    while (len + 1 < sizeof v->pty && poll(&p, 1, 3000) == 1) {
        char c;
        if (read(out[0], &c, 1) != 1) break;
        if (c == '\n') break;
        v->pty[len++] = c;
    }
    v->pty[len] = '\0';
    close(out[0]);
    ck_assert_msg(len > 0 && !strncmp(v->pty, "/dev/", 5), "virtual rig printed no pty path");
}

/* Wait for a child up to timeout_s; kill it after that.  Returns its exit code (-1 killed). */
static int wait_child(pid_t pid, double timeout_s)
{
    int st = 0;
    int64_t deadline = fa_now_ns() + (int64_t)(timeout_s * 1e9);
    while (waitpid(pid, &st, WNOHANG) == 0) {
        if (fa_now_ns() > deadline) {
            kill(pid, SIGKILL);
            waitpid(pid, &st, 0);
            return -1;
        }
        usleep(2000);
    }
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

typedef struct {
    int rc;
    double seconds;
    char err[4096];
    char dir[96];
} host_result;

static void slurp_into(const char *path, char *buf, size_t cap)
{
    long n = 0;
    char *s = fa_test_slurp(path, &n);
    snprintf(buf, cap, "%s", s ? s : "");
    free(s);
}

/* the next host_start's output directory when set (once), and its file size limit in bytes */
static const char *next_out_dir;
static long next_fsize_limit;

/* Start `flexarm-run rig CONFIG --device DEV --out DIR ARGS...` (not waited for). */
static pid_t host_start(host_result *h, const char *config, const char *device, const char *const *args)
{
    const char *argv[MAX_ARGS];
    int argc = 0;
    char errp[160];
    long fsize = next_fsize_limit;
    if (next_out_dir) snprintf(h->dir, sizeof h->dir, "%s", next_out_dir);
    else tmpname(h->dir, sizeof h->dir, "out");
    next_out_dir = NULL;
    next_fsize_limit = 0;
    argv[argc++] = BIN;
    argv[argc++] = "rig";
    argv[argc++] = config;
    argv[argc++] = "--device";
    argv[argc++] = device;
    argv[argc++] = "--out";
    argv[argc++] = h->dir;
    argv[argc++] = "--quiet";
    build_argv(argv, &argc, args);
    snprintf(errp, sizeof errp, "%s.err", h->dir);
    pid_t pid = fork();
    ck_assert(pid >= 0);
    if (pid == 0) {
        int e = open(errp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(e, 2);
        if (fsize > 0) {
            struct rlimit rl = {(rlim_t)fsize, (rlim_t)fsize};
            setrlimit(RLIMIT_FSIZE, &rl);
        }
        execv(BIN, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

static void host_finish(host_result *h, pid_t pid, int64_t t0, double timeout_s)
{
    char errp[128];
    h->rc = wait_child(pid, timeout_s);
    h->seconds = 1e-9 * (double)(fa_now_ns() - t0);
    snprintf(errp, sizeof errp, "%s.err", h->dir);
    slurp_into(errp, h->err, sizeof h->err);
}

static void host_run(host_result *h, const char *config, const char *device, const char *const *args)
{
    int64_t t0 = fa_now_ns();
    pid_t pid = host_start(h, config, device, args);
    host_finish(h, pid, t0, 20.0);
}

/* ---------- CSV ---------- */

typedef struct {
    int n_cols;
    long n_rows;
    char names[MAX_COLS][40];
    double *v;   /* n_rows x MAX_COLS */
} csv;

static int csv_load(csv *c, const char *path)
{
    long len;
    char *text = fa_test_slurp(path, &len), *line, *save = NULL;
    memset(c, 0, sizeof *c);
    if (!text) return -1;
    c->v = calloc((size_t)MAX_ROWS * MAX_COLS, sizeof *c->v);
    line = strtok_r(text, "\n", &save);
    for (char *p = line, *q; p && c->n_cols < MAX_COLS; p = q) {
        q = strchr(p, ',');
        if (q) *q++ = '\0';
        snprintf(c->names[c->n_cols++], 40, "%s", p);
    }
    while ((line = strtok_r(NULL, "\n", &save)) && c->n_rows < MAX_ROWS) {
        char *p = line;
        for (int k = 0; k < c->n_cols; k++) {
            c->v[c->n_rows * MAX_COLS + k] = strtod(p, &p);
            if (*p == ',') p++;
        }
        c->n_rows++;
    }
    free(text);
    return 0;
}

static int csv_col(const csv *c, const char *name)
{
    for (int k = 0; k < c->n_cols; k++)
        if (!strcmp(c->names[k], name)) return k;
    return -1;
}

static double csv_at(const csv *c, long row, int col) { return c->v[row * MAX_COLS + col]; }

static long csv_rows_of(const char *dir)
{
    char p[160];
    csv c;
    snprintf(p, sizeof p, "%s/trace.csv", dir);
    if (csv_load(&c, p)) return -1;
    free(c.v);
    return c.n_rows;
}

/* Every column of the reference must be in the session's trace and agree to tol. */
static double csv_max_diff(const csv *ref, const csv *got, long *rows_compared)
{
    double worst = 0;
    ck_assert_int_eq(got->n_rows, ref->n_rows);
    for (int k = 0; k < ref->n_cols; k++) {
        int g = csv_col(got, ref->names[k]);
        ck_assert_msg(g >= 0, "column %s missing from the rig trace", ref->names[k]);
        for (long r = 0; r < ref->n_rows; r++) {
            double d = fabs(csv_at(ref, r, k) - csv_at(got, r, g));
            ck_assert_msg(d <= 1e-9, "column %s row %ld: reference %.17g, rig %.17g", ref->names[k], r, csv_at(ref, r, k),
                          csv_at(got, r, g));
            if (d > worst) worst = d;
        }
    }
    *rows_compared = ref->n_rows;
    return worst;
}

static double summary_value(const char *dir, const char *key)
{
    char p[160], *s, *hit;
    long len;
    double v = NAN;
    snprintf(p, sizeof p, "%s/summary.ini", dir);
    s = fa_test_slurp(p, &len);
    if (!s) return NAN;
    char pat[80];
    snprintf(pat, sizeof pat, "\n%s = ", key);
    if ((hit = strstr(s, pat))) v = strtod(hit + strlen(pat), NULL);
    free(s);
    return v;
}

/* ---------- the reference simulation ---------- */

static void reference_trace(const char *config, const char *const *sets, int n_sets, const char *path)
{
    fa_config *cfg = malloc(sizeof *cfg);
    fa_controllers ctl;
    fa_arm arm;
    fa_metrics m;
    char err[1024];
    fa_test_load(cfg, config, sets, n_sets);
    fa_config_arm(cfg, &arm);
    ck_assert_msg(fa_controllers_build(cfg, &arm, &ctl, err, sizeof err) == 0, "%s", err);
    FILE *f = fopen(path, "w");
    ck_assert(f != NULL);
    ck_assert_msg(fa_vrig_reference_run(cfg, &ctl, f, &m, err, sizeof err) == 0, "%s", err);
    fclose(f);
    free(cfg);
}

/* the --set list as command-line arguments */
static int set_args(const char **argv, const char *const *sets, int n_sets)
{
    int k = 0;
    for (int i = 0; i < n_sets; i++) { argv[k++] = "--set"; argv[k++] = sets[i]; }
    argv[k] = NULL;
    return k;
}

/* One lockstep session against the virtual rig; host result in h.  Unless the sets give
 * [rig] watchdog, it is 2 s: the rig's watchdog runs on the wall clock even in lockstep,
 * and a loaded machine without real-time privileges can hold a process off for more than
 * the default 50 ms.  The watchdog itself is tested in real time (test_host_killed_watchdog). */
static void lockstep_session(host_result *h, const char *config, const char *const *sets, int n_sets,
                             const char *const *faults, int *vrig_rc)
{
    const char *vargs[MAX_ARGS], *hargs[MAX_ARGS], *all[MAX_ARGS / 2];
    int k, given = 0;
    ck_assert(n_sets + 1 < MAX_ARGS / 2);
    for (k = 0; k < n_sets; k++) {
        all[k] = sets[k];
        if (!strncmp(sets[k], "rig.watchdog=", 13)) given = 1;
    }
    if (!given) all[n_sets++] = "rig.watchdog=2";
    sets = all;
    k = set_args(vargs, sets, n_sets);
    vargs[k++] = "--lockstep";
    for (int i = 0; faults && faults[i]; i++) { vargs[k++] = "--fault"; vargs[k++] = faults[i]; }
    vargs[k] = NULL;
    set_args(hargs, sets, n_sets);
    vrig_proc v;
    vrig_start(&v, config, vargs);
    host_run(h, config, v.pty, hargs);
    *vrig_rc = wait_child(v.pid, 3.0);
}

static void compare_with_reference(const char *config, const char *const *sets, int n_sets)
{
    host_result h;
    int vrc;
    char ref_path[96], got_path[160];
    csv ref, got;
    long rows;
    lockstep_session(&h, config, sets, n_sets, NULL, &vrc);
    ck_assert_msg(h.rc == 0, "rig session failed (%d): %s", h.rc, h.err);
    ck_assert_int_eq(vrc, 0);
    tmpname(ref_path, sizeof ref_path, "ref.csv");
    reference_trace(config, sets, n_sets, ref_path);
    snprintf(got_path, sizeof got_path, "%s/trace.csv", h.dir);
    ck_assert_int_eq(csv_load(&ref, ref_path), 0);
    ck_assert_int_eq(csv_load(&got, got_path), 0);
    ck_assert(ref.n_rows > 100);
    double worst = csv_max_diff(&ref, &got, &rows);
    /* the rig columns: seq counts the periods, rig_time_us increases */
    int seq = csv_col(&got, "seq"), rt = csv_col(&got, "rig_time_us");
    ck_assert(seq >= 0 && rt >= 0);
    for (long r = 0; r < got.n_rows; r++) {
        ck_assert_double_eq(csv_at(&got, r, seq), (double)r);
        if (r) ck_assert(rig_us_diff(csv_at(&got, r, rt), csv_at(&got, r - 1, rt)) < 2147483648.0);
    }
    fprintf(stderr, "  %s: %ld rows, %d columns, largest difference %.3g\n", config, rows, ref.n_cols, worst);
    free(ref.v);
    free(got.v);
}

/* ---------- tests ---------- */

static int read_msg(int fd, fa_proto_decoder *d, int type, fa_msg *m, double timeout_s)
{
    int64_t deadline = fa_now_ns() + (int64_t)(timeout_s * 1e9);
    uint8_t b;
    while (fa_now_ns() < deadline && fa_wait_readable(fd, deadline, NULL) == 1) {
        ssize_t r;
        while ((r = read(fd, &b, 1)) == 1)
            if (fa_proto_decoder_push(d, b, m) && (type < 0 || m->type == type)) return 1;
        if ((r == 0 && fa_hung_up(fd)) || (r < 0 && errno != EAGAIN)) return 0;   /* hung up */
    }
    return 0;
}

static void send_msg(int fd, fa_msg *m, uint16_t seq)
{
    uint8_t f[FA_PROTO_MAX_FRAME];
    m->seq = seq;
    size_t n = fa_proto_encode(m, f, sizeof f);
    ck_assert(n > 0);
    ck_assert_int_eq(fa_write_all(fd, f, n, fa_now_ns() + 1000000000), 0);
}

START_TEST(test_handshake)
{
    /* a watchdog longer than the test's pauses: in lockstep it would otherwise run a period */
    const char *args[] = {"--lockstep", "--set", "rig.watchdog=2", NULL};
    vrig_proc v;
    char err[256];
    int nf, fd;
    fa_proto_decoder d;
    fa_msg m;
    vrig_start(&v, FA_TEST_DATA("two_mass_scheme1.ini"), args);
    fd = fa_serial_open(v.pty, 115200, &nf, err, sizeof err);
    ck_assert_msg(fd >= 0, "%s", err);
    fa_proto_decoder_init(&d);
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_HELLO_REQ;
    send_msg(fd, &m, 0);
    ck_assert(read_msg(fd, &d, FA_MSG_HELLO, &m, 2.0));
    ck_assert_str_eq(m.u.hello.name, "flexarm-virtual");
    ck_assert_int_eq(m.u.hello.n_intermediate, 1);   /* two masses: θ1 and the tip */
    ck_assert_uint_eq(m.u.hello.counts_per_rev, FA_RIG_DEFAULT_CPR);
    ck_assert_uint_eq(m.u.hello.sensors & (FA_SENSOR_ENCODER | FA_SENSOR_TIP), FA_SENSOR_ENCODER | FA_SENSOR_TIP);
    ck_assert_uint_eq(m.u.hello.modes, 3u);
    ck_assert_uint_eq(m.u.hello.min_period_us, 3000u);
    ck_assert_uint_eq(m.u.hello.watchdog_us, 2000000u);
    /* a period the simulator does not run is refused */
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_START;
    m.u.start.period_us = 1000;
    send_msg(fd, &m, 1);
    ck_assert(read_msg(fd, &d, FA_MSG_ACK, &m, 2.0));
    ck_assert_int_eq(m.u.ack.result, FA_FAULT_BAD_START);
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_START;
    m.u.start.period_us = 3000;
    send_msg(fd, &m, 2);
    ck_assert(read_msg(fd, &d, FA_MSG_ACK, &m, 2.0));
    ck_assert_int_eq(m.u.ack.result, 0);
    ck_assert_int_eq(m.u.ack.seq, 2);
    /* lockstep: SAMPLE 0 at once, then exactly one per COMMAND */
    ck_assert(read_msg(fd, &d, FA_MSG_SAMPLE, &m, 2.0));
    ck_assert_uint_eq(m.u.sample.index, 0);
    ck_assert(m.u.sample.status & FA_STATUS_CMD_STALE);
    ck_assert_int_eq(m.u.sample.n_inter, 1);
    /* the two-mass config starts at rest at -0.1 rad: the encoder and both masses say so */
    ck_assert_double_eq_tol(m.u.sample.encoder * 2 * M_PI / FA_RIG_DEFAULT_CPR, -0.1, 2e-6);
    ck_assert_double_eq_tol(m.u.sample.tip, -0.1, 1e-6);
    ck_assert_double_eq_tol(m.u.sample.inter[0], -0.1, 1e-6);
    ck_assert(!read_msg(fd, &d, FA_MSG_SAMPLE, &m, 0.1));
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_COMMAND;
    m.u.command.value = 0.25f;
    send_msg(fd, &m, 3);
    ck_assert(read_msg(fd, &d, FA_MSG_SAMPLE, &m, 2.0));
    ck_assert_uint_eq(m.u.sample.index, 1);
    ck_assert_int_eq(m.u.sample.cmd_seq, 3);
    ck_assert(m.u.sample.current_cmd == 0.25f);
    ck_assert(!(m.u.sample.status & FA_STATUS_CMD_STALE));
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_STOP;
    send_msg(fd, &m, 4);
    ck_assert(read_msg(fd, &d, FA_MSG_ACK, &m, 2.0));
    ck_assert_int_eq(m.u.ack.type, FA_MSG_STOP);
    close(fd);
    ck_assert_int_eq(wait_child(v.pid, 2.0), 0);   /* the virtual rig ends with STOP */
}
END_TEST

static const char *const lock_sets[] = {"rig.max_deflection=1", "sensors.encoder_cpr=40000", "sensors.tip_noise_std=2e-5",
                                        "sensors.seed=7"};

START_TEST(test_lockstep_current_single)
{
    compare_with_reference(FA_TEST_DATA("single_mass_scheme1.ini"), lock_sets, 4);
}
END_TEST

START_TEST(test_lockstep_current_two_mass)
{
    compare_with_reference(FA_TEST_DATA("two_mass_scheme1.ini"), lock_sets, 4);
}
END_TEST

START_TEST(test_lockstep_inner)
{
    const char *sets[] = {"rig.max_deflection=1", "sensors.encoder_cpr=40000", "sensors.tip_noise_std=2e-5",
                          "sensors.seed=7", "rig.mode=inner"};
    compare_with_reference(FA_TEST_DATA("single_mass_scheme1.ini"), sets, 5);
}
END_TEST

/* the rig closes the inner loop while the host runs scheme 3 at 6 ms over both masses */
START_TEST(test_lockstep_inner_scheme3)
{
    const char *sets[] = {"rig.max_deflection=1", "rig.max_motor_angle=10", "sensors.encoder_cpr=40000", "rig.mode=inner"};
    compare_with_reference(FA_TEST_DATA("two_mass_scheme3.ini"), sets, 4);
}
END_TEST

/* the feedforward corrected for the inner loop reads the move ahead in the rig session as in
 * the reference run (the rig closing the inner loop, and the host closing it) */
START_TEST(test_lockstep_inner_aware)
{
    const char *sets[] = {"rig.max_deflection=1", "sensors.encoder_cpr=40000", "scheme.feedforward=inner_aware", "rig.mode=inner"};
    compare_with_reference(FA_TEST_DATA("two_mass_scheme1.ini"), sets, 4);
    compare_with_reference(FA_TEST_DATA("two_mass_scheme1.ini"), sets, 3);
}
END_TEST

START_TEST(test_lockstep_inner_motor_step)
{
    const char *sets[] = {"rig.max_deflection=1", "rig.mode=inner"};
    compare_with_reference(FA_TEST_DATA("single_mass_motor_step.ini"), sets, 2);
}
END_TEST

/* The wire's binary32 rounding is the only thing between the reference and the plain
 * simulation of the config: they agree to float precision, not better.  With the encoder a
 * rounding can move a sample across a count (157 µrad on the motor), so how close they stay
 * depends on the move: the bound is for the paper's feedforward (feedforward = design); with
 * the shipped inner_aware one they differ by up to 1.8e-5 rad late in the run (6e-5 without
 * friction), a count's effect rather than the rounding's (test_lockstep_inner_aware checks that
 * path against its reference bit for bit). */
START_TEST(test_reference_is_the_simulation)
{
    fa_config *cfg = malloc(sizeof *cfg);
    const char *sets[] = {"sensors.encoder_cpr=40000", "scheme.feedforward=design"};
    char ref_path[96], sim_path[96];
    csv ref, sim;
    fa_metrics m;
    tmpname(ref_path, sizeof ref_path, "ref.csv");
    tmpname(sim_path, sizeof sim_path, "sim.csv");
    reference_trace(FA_TEST_DATA("single_mass_scheme1.ini"), sets, 2, ref_path);
    fa_test_load(cfg, FA_TEST_DATA("single_mass_scheme1.ini"), sets, 2);
    ck_assert_int_eq(fa_test_simulate(cfg, &m, sim_path), 0);
    ck_assert_int_eq(csv_load(&ref, ref_path), 0);
    ck_assert_int_eq(csv_load(&sim, sim_path), 0);
    ck_assert_int_eq(ref.n_rows, sim.n_rows);
    int tip = csv_col(&ref, "tip_rad");
    double worst = 0;
    for (long r = 0; r < ref.n_rows; r++) worst = fmax(worst, fabs(csv_at(&ref, r, tip) - csv_at(&sim, r, tip)));
    ck_assert_msg(worst < 1e-5 && worst > 0, "tip: wire reference vs simulation differ by %g", worst);
    free(ref.v);
    free(sim.v);
    free(cfg);
}
END_TEST

static const char *const fault_sets[] = {"rig.max_deflection=1"};

static const char *const loss_sets[] = {"rig.max_deflection=1", "rig.max_loss_rate=0.2"};

START_TEST(test_fault_drop)
{
    const char *faults[] = {"drop:10", NULL};
    host_result h;
    int vrc;
    char p[160];
    csv c;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), loss_sets, 2, faults, &vrc);
    /* lost samples are counted, not fatal: every 10th SAMPLE (indices 9, 19, ...) is missing */
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    snprintf(p, sizeof p, "%s/trace.csv", h.dir);
    ck_assert_int_eq(csv_load(&c, p), 0);
    int seq = csv_col(&c, "seq");
    long steps = 668, expect_missing = 66;   /* 2 s at 3 ms: indices 0..667 */
    ck_assert_int_eq(c.n_rows, steps - expect_missing);
    for (long r = 0; r < c.n_rows; r++) ck_assert((long)csv_at(&c, r, seq) % 10 != 9);
    ck_assert_double_eq(summary_value(h.dir, "samples_missed"), (double)expect_missing);
    ck_assert_double_eq_tol(summary_value(h.dir, "loss_rate"), 66.0 / 668.0, 1e-6);
    free(c.v);
}
END_TEST

/* A third (or half) of the SAMPLEs lost: above the default 5 % budget, the session stops. */
START_TEST(test_fault_drop_budget)
{
    const char *faults[] = {_i ? "drop:2" : "drop:3", NULL};
    host_result h;
    int vrc;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), fault_sets, 1, faults, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "lost SAMPLEs at ") && strstr(h.err, "above [rig] max_loss_rate = 5 %"), "%s", h.err);
    /* once the window holds 20 SAMPLEs (answered + lost) */
    long rows = csv_rows_of(h.dir);
    ck_assert_msg(rows >= 10 && rows <= 15, "rows %ld", rows);
    ck_assert(summary_value(h.dir, "loss_rate") > 0.3);
    ck_assert_int_eq(vrc, 0);
}
END_TEST

START_TEST(test_fault_drop_random)
{
    const char *faults[] = {"drop:0.05", NULL};
    host_result h;
    int vrc;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), loss_sets, 2, faults, &vrc);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    long rows = csv_rows_of(h.dir);
    double missed = summary_value(h.dir, "samples_missed");
    ck_assert_double_eq((double)rows + missed, 668.0);
    ck_assert(missed >= 12 && missed <= 56);   /* 5 % of 668 = 33.4; 1e-4 tails */
}
END_TEST

START_TEST(test_fault_corrupt)
{
    const char *faults[] = {"corrupt:2", NULL};
    host_result h;
    int vrc;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), fault_sets, 1, faults, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "corrupt frames") && strstr(h.err, "max_corrupt_rate"), "%s", h.err);
    /* half the SAMPLEs corrupt: the 5 % limit trips once 20 frames are in the window */
    long rows = csv_rows_of(h.dir);
    ck_assert_msg(rows >= 5 && rows <= 12, "rows %ld", rows);
    /* every corrupt frame was a SAMPLE; the last one may have tripped the limit before a gap showed */
    double missed = summary_value(h.dir, "samples_missed"), corrupt = summary_value(h.dir, "frames_corrupt");
    ck_assert_msg(corrupt - missed >= 0 && corrupt - missed <= 1, "missed %g, corrupt %g", missed, corrupt);
    ck_assert_int_eq(vrc, 0);
}
END_TEST

/* A fault at period 30: exactly the samples 0..29 reach the CSV. */
static void fault_at_30_sets(const char *fault, const char *msg1, const char *msg2, double max_seconds,
                             const char *const *sets, int n_sets)
{
    const char *faults[] = {fault, NULL};
    host_result h;
    int vrc;
    char p[160];
    csv c;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), sets, n_sets, faults, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, msg1) && (!msg2 || strstr(h.err, msg2)), "%s: %s", fault, h.err);
    ck_assert_msg(h.seconds < max_seconds, "%s: host took %.2f s", fault, h.seconds);
    snprintf(p, sizeof p, "%s/trace.csv", h.dir);
    ck_assert_int_eq(csv_load(&c, p), 0);
    ck_assert_int_eq(c.n_rows, 30);
    for (long r = 0; r < c.n_rows; r++) ck_assert_double_eq(csv_at(&c, r, csv_col(&c, "seq")), (double)r);
    free(c.v);
    ck_assert_double_eq(summary_value(h.dir, "periods"), 30.0);
    ck_assert_int_eq(vrc, 0);
}

static void fault_at_30(const char *fault, const char *msg1, const char *msg2, double max_seconds)
{
    fault_at_30_sets(fault, msg1, msg2, max_seconds, fault_sets, 1);
}

START_TEST(test_fault_stall)
{
    /* 100 periods of 3 ms without a SAMPLE, then a STOP that goes unanswered for 0.3 s: the
     * host gives up on its own timeouts, well before the rig's 2 s stall would end.  The bound
     * counts from the host's start, so it also holds its design (0.2 s for this config's
     * closed-loop sizing in the sanitizer build) and the 30 periods before the stall.  The
     * timeout is 0.3 s, not 15 ms: a loaded machine can hold the rig off for tens of ms before
     * the stall, and that must not end the session early. */
    static const char *const sets[] = {"rig.max_deflection=1", "rig.sample_timeout_periods=100"};
    fault_at_30_sets("stall:2@30", "no SAMPLE from the rig for 100 periods", NULL, 1.5, sets, 2);
}
END_TEST

/* A stall, as the scheduling bursts of a loaded machine (docs/rig.md): within the default
 * timeout (the watchdog in periods, here 2 s), so the session carries on.  At 0.6 s of the
 * 2 s, it is the 30 ms of the 50 ms default watchdog with room for the test's own machine. */
START_TEST(test_fault_short_stall)
{
    const char *faults[] = {"stall:0.6@30", NULL};
    host_result h;
    int vrc;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), fault_sets, 1, faults, &vrc);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_double_eq(summary_value(h.dir, "periods"), 668.0);
    ck_assert_int_eq(vrc, 0);
}
END_TEST

START_TEST(test_fault_disconnect)
{
    fault_at_30("disconnect@30", "vanished", NULL, 1.0);
}
END_TEST

START_TEST(test_fault_sensor)
{
    fault_at_30("fault@30", "FAULT: sensor", NULL, 1.0);
}
END_TEST

START_TEST(test_fault_estop)
{
    /* the rig's local e-stop input, pressed at period 30: the rig says so before its FAULT
     * ESTOP, and the host names the input, not just "emergency stop" */
    fault_at_30("fault:estop@30", "the rig stopped the drive on its own at period 30: its local e-stop input is active",
                "until the input is released", 1.0);
}
END_TEST

START_TEST(test_fault_ignore)
{
    const char *faults[] = {"ignore@30", NULL};
    /* the default sample_timeout_periods of the 50 ms watchdog, 17 periods of 3 ms, given with
     * the lockstep sessions' 2 s watchdog */
    static const char *const sets[] = {"rig.max_deflection=1", "rig.sample_timeout_periods=17"};
    host_result h;
    int vrc;
    fa_config *cfg = malloc(sizeof *cfg);
    fa_test_load(cfg, FA_TEST_DATA("single_mass_scheme1.ini"), fault_sets, 1);
    ck_assert_int_eq(cfg->rig_sample_timeout_periods, 17);
    free(cfg);
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), sets, 2, faults, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "ignores COMMANDs"), "%s", h.err);
    /* COMMAND 29 is the first withheld; SAMPLEs 31..47 show it missing, the 18th trips */
    ck_assert_int_eq(csv_rows_of(h.dir), 48);
    ck_assert_double_eq(summary_value(h.dir, "sample_timeout_periods"), 17.0);
}
END_TEST

/* Safety limits: the session stops at the first sample beyond the limit, found in the
 * reference trace; that sample is the CSV's last row. */
static void limit_case(const char *set, const char *column, double limit, const char *msg)
{
    /* max_deflection = 1 rad unless the case sets it (a key is given once) */
    const char *sets[] = {strncmp(set, "rig.max_deflection=", 19) ? "rig.max_deflection=1" : set, set};
    int n_sets = strncmp(set, "rig.max_deflection=", 19) ? 2 : 1;
    char ref_path[96];
    csv ref;
    host_result h;
    int vrc;
    tmpname(ref_path, sizeof ref_path, "ref.csv");
    reference_trace(FA_TEST_DATA("single_mass_scheme1.ini"), sets, n_sets, ref_path);
    ck_assert_int_eq(csv_load(&ref, ref_path), 0);
    long first = -1;
    for (long r = 0; r < ref.n_rows && first < 0; r++) {
        if (!strcmp(column, "current")) {
            if (fabs(csv_at(&ref, r, csv_col(&ref, "current_cmd_A"))) > limit ||
                fabs(csv_at(&ref, r, csv_col(&ref, "current_A"))) > limit)
                first = r;
        } else if (fabs(csv_at(&ref, r, csv_col(&ref, column))) > limit) first = r;
    }
    ck_assert_msg(first > 0, "the reference never crosses %s = %g", column, limit);
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), sets, n_sets, NULL, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, msg), "%s", h.err);
    ck_assert_int_eq(csv_rows_of(h.dir), first + 1);
    free(ref.v);
}

START_TEST(test_limit_current)
{
    limit_case("rig.max_current=1.5", "current", 1.5, "max_current");
}
END_TEST

START_TEST(test_limit_angle)
{
    limit_case("rig.max_motor_angle=0.11", "theta_m_rad", 0.11, "max_motor_angle");
}
END_TEST

START_TEST(test_limit_deflection)
{
    limit_case("rig.max_deflection=0.3", "deflection_rad", 0.3, "max_deflection");
}
END_TEST

static pid_t play_rig_start(host_result *h, int *master, int *slave, fa_proto_decoder *d, const char *const *args);
static void play_sample(int master, uint32_t k, uint16_t echo);

/* SIGTERM to the host mid-session: exit 143, status = interrupted, ESTOP and STOP sent, CSV
 * of all samples answered.  The test plays the rig in step and signals the host once it has
 * answered 100 SAMPLEs, so the count is exact on a machine of any load (a null move: the
 * played arm stays at rest). */
START_TEST(test_signal)
{
    const char *args[] = {"--set", "rig.realtime=false", "--set", "rig.sample_timeout_periods=2000", "--set", "sim.duration=5",
                          "--set", "trajectory.end=-0.1", "--set", "rig.resend_periods=0", "--accept-design-mismatch", NULL};
    int master, slave, estop = 0, stop = 0;
    host_result h;
    fa_proto_decoder d;
    fa_msg m;
    uint16_t echo = 0;
    int64_t t0 = fa_now_ns();
    pid_t pid = play_rig_start(&h, &master, &slave, &d, args);
    for (uint32_t k = 0; k < 100; k++) {
        play_sample(master, k, echo);
        ck_assert_msg(read_msg(master, &d, FA_MSG_COMMAND, &m, 5.0), "no COMMAND for SAMPLE %u", (unsigned)k);
        echo = m.seq;
    }
    kill(pid, SIGTERM);
    while (!stop && read_msg(master, &d, -1, &m, 3.0)) {
        if (m.type == FA_MSG_ESTOP) estop = 1;
        if (m.type == FA_MSG_STOP) stop = 1;
    }
    ck_assert_msg(estop && stop, "ESTOP %d, STOP %d", estop, stop);
    uint16_t stop_seq = m.seq;
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_ACK;
    m.u.ack.type = FA_MSG_STOP;
    m.u.ack.seq = stop_seq;
    send_msg(master, &m, 200);
    host_finish(&h, pid, t0, 5.0);
    close(master);
    close(slave);
    ck_assert_int_eq(h.rc, 143);
    ck_assert_msg(strstr(h.err, "signal 15"), "%s", h.err);
    char sp[160], *sum;
    snprintf(sp, sizeof sp, "%s/summary.ini", h.dir);
    ck_assert((sum = fa_test_slurp(sp, NULL)) != NULL);
    ck_assert_msg(strstr(sum, "\nstatus = interrupted\n"), "%s", sum);
    free(sum);
    ck_assert_int_eq(csv_rows_of(h.dir), 100);
    ck_assert_double_eq(summary_value(h.dir, "periods"), 100.0);
}
END_TEST

static void put(const char *dir, const char *name, const char *text)
{
    char p[256];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    ck_assert(f != NULL);
    fputs(text, f);
    fclose(f);
}

static int kind_of(const char *dir, const char *name)   /* 'f' regular, 'l' symlink, 0 absent */
{
    char p[256];
    struct stat sb;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return lstat(p, &sb) ? 0 : S_ISLNK(sb.st_mode) ? 'l' : S_ISREG(sb.st_mode) ? 'f' : '?';
}

/* The rig session's outputs as a simulation's: the earlier run's own files removed (with
 * trace = false no old trace.csv stays), planted symlinks replaced and never written
 * through, other files untouched; a trace over the file size limit stops the session with
 * exit 1 naming trace.csv, and no cut trace.csv remains. */
START_TEST(test_rig_outputs)
{
    const char *notrace[] = {"--set", "output.trace=false", NULL};
    char dir[96], victim[160], *v;
    host_result h;
    vrig_proc vp;
    tmpname(dir, sizeof dir, "planted");
    ck_assert_int_eq(mkdir(dir, 0755), 0);
    put(dir, "victim", "precious\n");
    put(dir, "keep.txt", "mine\n");
    put(dir, "tip.png", "old\n");
    put(dir, ".summary.ini.aB3dE5", "cut\n");
    ck_assert_int_eq(symlink("victim", (snprintf(victim, sizeof victim, "%s/trace.csv", dir), victim)), 0);
    vrig_start(&vp, FA_TEST_DATA("single_mass_scheme1.ini"), (const char *const[]){"--lockstep", NULL});
    next_out_dir = dir;
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), vp.pty, notrace);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_int_eq(wait_child(vp.pid, 3.0), 0);
    ck_assert(kind_of(dir, "summary.ini") == 'f' && !kind_of(dir, "trace.csv") && !kind_of(dir, "tip.png"));
    ck_assert(!kind_of(dir, ".summary.ini.aB3dE5") && kind_of(dir, "keep.txt") == 'f');
    /* summary.ini and trace.csv planted as links to the victim */
    snprintf(victim, sizeof victim, "%s/summary.ini", dir);
    ck_assert_int_eq(unlink(victim), 0);
    ck_assert_int_eq(symlink("victim", victim), 0);
    ck_assert_int_eq(symlink("victim", (snprintf(victim, sizeof victim, "%s/trace.csv", dir), victim)), 0);
    vrig_start(&vp, FA_TEST_DATA("single_mass_scheme1.ini"), (const char *const[]){"--lockstep", NULL});
    next_out_dir = dir;
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), vp.pty, NULL);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_int_eq(wait_child(vp.pid, 3.0), 0);
    ck_assert(kind_of(dir, "summary.ini") == 'f' && kind_of(dir, "trace.csv") == 'f');
    ck_assert_int_eq(csv_rows_of(dir), 668);
    snprintf(victim, sizeof victim, "%s/victim", dir);
    ck_assert_str_eq(v = fa_test_slurp(victim, NULL), "precious\n");
    free(v);
    /* a trace over 12 kB (of about 200 kB): the write fails in the session's first sixteenth, so
     * that its stop before the end shows even when a loaded machine runs the writer late */
    vrig_start(&vp, FA_TEST_DATA("single_mass_scheme1.ini"), (const char *const[]){"--lockstep", NULL});
    next_out_dir = dir;
    next_fsize_limit = 12000;
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), vp.pty, NULL);
    ck_assert_msg(h.rc == 1 && strstr(h.err, "flexarm-run: error: cannot write ") && strstr(h.err, "/trace.csv: File too large"), "rc %d: %s", h.rc, h.err);
    wait_child(vp.pid, 3.0);
    ck_assert(!kind_of(dir, "trace.csv") && kind_of(dir, "summary.ini") == 'f');
    ck_assert_msg(summary_value(dir, "periods") < 668, "the session went on after the write error");
    char sp[160], *sum;
    snprintf(sp, sizeof sp, "%s/summary.ini", dir);
    ck_assert((sum = fa_test_slurp(sp, NULL)) != NULL);
    ck_assert_msg(strstr(sum, "\nstatus = failed\n") && strstr(sum, "trace.csv: File too large"), "%s", sum);
    free(sum);
}
END_TEST

/* 1 once the session in dir has traced rows: its trace's temporary file (run/outfile.h)
 * has data, i.e. the writer thread has written its first buffer; 0 after timeout_s. */
static int wait_trace_rows(const char *dir, double timeout_s)
{
    int64_t deadline = fa_now_ns() + (int64_t)(timeout_s * 1e9);
    while (fa_now_ns() < deadline) {
        DIR *d = opendir(dir);
        struct dirent *e;
        int found = 0;
        while (d && (e = readdir(d)) && !found) {
            char p[512];
            struct stat st;
            if (strncmp(e->d_name, ".trace.csv.", 11)) continue;
            snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
            found = stat(p, &st) == 0 && st.st_size > 0;
        }
        if (d) closedir(d);
        if (found) return 1;
        usleep(2000);
    }
    return 0;
}

/* The host killed outright: the rig's watchdog zeroes the current on its own.  Killed once
 * the session runs (its trace has rows), not at a fixed time: a loaded machine may still be
 * designing then. */
START_TEST(test_host_killed_watchdog)
{
    const char *vargs[] = {"--set", "rig.max_deflection=1", "--set", "sim.duration=5", NULL};
    vrig_proc v;
    host_result h;
    char err[256];
    int nf;
    fa_msg m;
    fa_proto_decoder d;
    vrig_start(&v, FA_TEST_DATA("single_mass_scheme1.ini"), vargs);
    int64_t t0 = fa_now_ns();
    pid_t pid = host_start(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, vargs);
    ck_assert_msg(wait_trace_rows(h.dir, 10.0), "the session did not start");
    kill(pid, SIGKILL);
    int64_t t_kill = fa_now_ns();
    host_finish(&h, pid, t0, 2.0);
    int fd = fa_serial_open(v.pty, 115200, &nf, err, sizeof err);
    ck_assert_msg(fd >= 0, "%s", err);
    usleep(80000);   /* watchdog 50 ms (+ a period) after the last COMMAND */
    tcflush(fd, TCIFLUSH);
    fa_proto_decoder_init(&d);
    /* asked again while the rig has not latched yet: a loaded machine without real-time
     * privileges may hold the rig off past the 80 ms; the 0.5 s bound below still holds */
    for (uint16_t k = 0;; k++) {
        memset(&m, 0, sizeof m);
        m.type = FA_MSG_STATUS_REQ;
        send_msg(fd, &m, k);
        ck_assert(read_msg(fd, &d, FA_MSG_STATUS, &m, 1.0));
        if (m.u.status.fault == FA_FAULT_WATCHDOG || 1e-9 * (double)(fa_now_ns() - t_kill) > 0.45) break;
        usleep(10000);
    }
    ck_assert_int_eq(m.u.status.fault, FA_FAULT_WATCHDOG);
    ck_assert(read_msg(fd, &d, FA_MSG_SAMPLE, &m, 1.0));
    ck_assert(m.u.sample.status & FA_STATUS_FAULT);
    ck_assert(m.u.sample.current_cmd == 0.0f);
    ck_assert(m.u.sample.current == 0.0f);   /* a period at zero current already passed */
    ck_assert(1e-9 * (double)(fa_now_ns() - t_kill) < 0.5);
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_STOP;
    send_msg(fd, &m, 1);
    close(fd);
    ck_assert_int_eq(wait_child(v.pid, 2.0), 0);
}
END_TEST

/* The test plays the rig: a SAMPLE with a NaN tip stops the session with exit 1, the
 * message names it, and the trace holds exactly the good samples before it. */
START_TEST(test_nan_sample)
{
    int master, slave;
    char name[128], err[256];
    host_result h;
    /* the test's HELLO has no design; it answers at its own pace, COMMANDs are not sent again */
    const char *args[] = {"--set", "rig.realtime=false", "--set", "rig.resend_periods=0", "--accept-design-mismatch", NULL};
    fa_proto_decoder d;
    fa_msg m;
    ck_assert_int_eq(fa_pty_open(&master, &slave, name, sizeof name, err, sizeof err), 0);
    int64_t t0 = fa_now_ns();
    pid_t pid = host_start(&h, FA_TEST_DATA("single_mass_scheme1.ini"), name, args);
    fa_proto_decoder_init(&d);
    ck_assert(read_msg(master, &d, FA_MSG_HELLO_REQ, &m, 3.0));
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_HELLO;
    snprintf(m.u.hello.name, sizeof m.u.hello.name, "test-rig");
    m.u.hello.sensors = FA_SENSOR_ENCODER | FA_SENSOR_TIP;
    m.u.hello.modes = 3;
    m.u.hello.counts_per_rev = FA_RIG_DEFAULT_CPR;
    m.u.hello.current_limit = 10.0f;
    m.u.hello.angle_limit = 10.0f;
    m.u.hello.min_period_us = 1000;
    m.u.hello.max_period_us = 20000;
    m.u.hello.watchdog_us = 100000;
    send_msg(master, &m, 0);
    ck_assert(read_msg(master, &d, FA_MSG_START, &m, 3.0));
    uint16_t start_seq = m.seq;
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_ACK;
    m.u.ack.type = FA_MSG_START;
    m.u.ack.seq = start_seq;
    send_msg(master, &m, 1);
    /* at rest at the start of the move (-0.1 rad); the 6th sample's tip is NaN */
    for (uint32_t k = 0; k < 6; k++) {
        memset(&m, 0, sizeof m);
        m.type = FA_MSG_SAMPLE;
        m.u.sample.index = k;
        m.u.sample.t_us = 3000u * k;
        m.u.sample.encoder = (int32_t)lround(-0.1 / (2 * M_PI) * FA_RIG_DEFAULT_CPR);
        m.u.sample.tip = k == 5 ? NAN : -0.1f;
        send_msg(master, &m, (uint16_t)(2 + k));
        if (k < 5) ck_assert(read_msg(master, &d, FA_MSG_COMMAND, &m, 2.0));
    }
    host_finish(&h, pid, t0, 5.0);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "non-finite tip angle") && strstr(h.err, "SAMPLE 5"), "%s", h.err);
    ck_assert_int_eq(csv_rows_of(h.dir), 5);
    /* the abort after START: zero current, ESTOP, STOP, in that order */
    ck_assert(read_msg(master, &d, -1, &m, 1.0));
    ck_assert_int_eq(m.type, FA_MSG_COMMAND);
    ck_assert(m.u.command.value == 0.0f);
    ck_assert(read_msg(master, &d, -1, &m, 1.0));
    ck_assert_int_eq(m.type, FA_MSG_ESTOP);
    ck_assert(read_msg(master, &d, -1, &m, 1.0));
    ck_assert_int_eq(m.type, FA_MSG_STOP);
    close(master);
    close(slave);
}
END_TEST

/* The test plays the rig: HELLO and the ACK of START; returns the host's pid. */
static const char *play_rig_name = "test-rig";
static pid_t play_rig_start(host_result *h, int *master, int *slave, fa_proto_decoder *d, const char *const *args)
{
    char name[128], err[256];
    fa_msg m;
    ck_assert_int_eq(fa_pty_open(master, slave, name, sizeof name, err, sizeof err), 0);
    pid_t pid = host_start(h, FA_TEST_DATA("single_mass_scheme1.ini"), name, args);
    fa_proto_decoder_init(d);
    ck_assert(read_msg(*master, d, FA_MSG_HELLO_REQ, &m, 3.0));
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_HELLO;
    snprintf(m.u.hello.name, sizeof m.u.hello.name, "%s", play_rig_name);
    m.u.hello.sensors = FA_SENSOR_ENCODER | FA_SENSOR_TIP;
    m.u.hello.modes = 3;
    m.u.hello.counts_per_rev = FA_RIG_DEFAULT_CPR;
    m.u.hello.current_limit = 10.0f;
    m.u.hello.angle_limit = 10.0f;
    m.u.hello.min_period_us = 1000;
    m.u.hello.max_period_us = 100000;
    m.u.hello.watchdog_us = 100000;
    send_msg(*master, &m, 0);
    ck_assert(read_msg(*master, d, FA_MSG_START, &m, 3.0));
    uint16_t start_seq = m.seq;
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_ACK;
    m.u.ack.type = FA_MSG_START;
    m.u.ack.seq = start_seq;
    send_msg(*master, &m, 1);
    return pid;
}

static size_t sample_frame(uint8_t *f, size_t cap, uint32_t k, uint16_t echo)
{
    fa_msg m;
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_SAMPLE;
    m.seq = (uint16_t)(2 + k);
    m.u.sample.index = k;
    m.u.sample.t_us = 3000u * k;
    m.u.sample.cmd_seq = echo;
    m.u.sample.encoder = (int32_t)lround(-0.1 / (2 * M_PI) * FA_RIG_DEFAULT_CPR);
    m.u.sample.tip = -0.1f;
    return fa_proto_encode(&m, f, cap);
}

static void play_sample(int master, uint32_t k, uint16_t echo)
{
    fa_msg m;
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_SAMPLE;
    m.u.sample.index = k;
    m.u.sample.t_us = 3000u * k;
    m.u.sample.cmd_seq = echo;
    m.u.sample.encoder = (int32_t)lround(-0.1 / (2 * M_PI) * FA_RIG_DEFAULT_CPR);
    m.u.sample.tip = -0.1f;
    send_msg(master, &m, (uint16_t)(2 + k));
}

/* A host that did not run for a while finds the rig's SAMPLEs queued: none of them can echo
 * the COMMANDs it sends while catching up.  That is "the host fell N commands behind", not
 * "the rig ignores COMMANDs"; a burst within the timeout does not abort.  Periods of 50 ms,
 * so that the 5-period timeout (250 ms) holds a loaded machine's stalls of the test itself;
 * the played arm does not move, so the loop's stability at that period does not matter. */
START_TEST(test_host_behind)
{
    int master, slave, n_burst = _i ? 5 : 9;
    host_result h;
    const char *args[] = {"--set", "rig.realtime=false", "--set", "rig.sample_timeout_periods=5", "--set", "inner.period=0.05",
                          "--set", "sim.duration=1", "--set", "scheme.allow_unstable=true", "--set", "trajectory.end=-0.1",
                          "--set", "rig.resend_periods=0", "--accept-design-mismatch", NULL};
    fa_proto_decoder d;
    fa_msg m;
    int64_t t0 = fa_now_ns();
    pid_t pid = play_rig_start(&h, &master, &slave, &d, args);
    uint16_t echo = 0;
    uint32_t k = 0;
    for (; k < 3; k++) {   /* in step: each SAMPLE echoes the COMMAND answering the one before */
        play_sample(master, k, echo);
        ck_assert(read_msg(master, &d, FA_MSG_COMMAND, &m, 2.0));
        echo = m.seq;
    }
    /* the burst: n_burst SAMPLEs at once, generated while the host's answers were not yet there */
    {   /* in one write, so that all of them are there when the host reads the first */
        uint8_t burst[16 * FA_PROTO_MAX_FRAME];
        size_t len = 0;
        for (int b = 0; b < n_burst; b++, k++) len += sample_frame(burst + len, sizeof burst - len, k, echo);
        ck_assert_int_eq(fa_write_all(master, burst, len, fa_now_ns() + 1000000000), 0);
    }
    for (int b = 0; b < n_burst; b++) {
        if (!read_msg(master, &d, FA_MSG_COMMAND, &m, 2.0)) break;
        echo = m.seq;
    }
    /* back in step until the end (1 s at 50 ms: SAMPLEs 0..20) */
    for (; k <= 20 && kill(pid, 0) == 0; k++) {
        play_sample(master, k, echo);
        if (k < 20 && !read_msg(master, &d, FA_MSG_COMMAND, &m, 1.0)) break;
        echo = m.seq;
    }
    host_finish(&h, pid, t0, 5.0);
    if (n_burst > 5) {
        ck_assert_int_eq(h.rc, 1);
        ck_assert_msg(strstr(h.err, "the host fell 6 commands behind") && !strstr(h.err, "ignores"), "%s", h.err);
    } else {
        ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
        ck_assert_double_eq(summary_value(h.dir, "host_behind_max"), 4.0);
        ck_assert_double_eq(summary_value(h.dir, "periods"), 21.0);
    }
    close(master);
    close(slave);
}
END_TEST

/* The rig names itself: a newline in its HELLO name adds no key to summary.ini. */
START_TEST(test_hello_name_injection)
{
    int master, slave;
    host_result h;
    /* the test's HELLO has no design; it answers at its own pace, COMMANDs are not sent again */
    const char *args[] = {"--set", "rig.realtime=false", "--set", "rig.resend_periods=0", "--accept-design-mismatch", NULL};
    fa_proto_decoder d;
    fa_msg m;
    char p[256], line[512];
    int64_t t0 = fa_now_ns();
    play_rig_name = "x\nstatus = ok";
    pid_t pid = play_rig_start(&h, &master, &slave, &d, args);
    play_rig_name = "test-rig";
    play_sample(master, 0, 0);
    ck_assert(read_msg(master, &d, FA_MSG_COMMAND, &m, 2.0));
    usleep(100000);   /* then silence: the host times out */
    host_finish(&h, pid, t0, 5.0);
    ck_assert_int_eq(h.rc, 1);
    snprintf(p, sizeof p, "%s/summary.ini", h.dir);
    FILE *f = fopen(p, "r");
    ck_assert(f != NULL);
    int status_lines = 0, rig_line = 0;
    while (fgets(line, sizeof line, f)) {
        if (!strncmp(line, "status = ", 9)) status_lines++;
        if (!strcmp(line, "rig = x\\x0astatus = ok\n")) rig_line = 1;
    }
    fclose(f);
    ck_assert_int_eq(status_lines, 1);
    ck_assert(rig_line);
    close(master);
    close(slave);
}
END_TEST

/* A pty with nobody on the other end: the handshake times out, naming device and time. */
START_TEST(test_silent_device)
{
    int master, slave;
    char name[128], err[256];
    host_result h;
    const char *args[] = {"--set", "rig.hello_timeout=0.4", NULL};
    ck_assert_int_eq(fa_pty_open(&master, &slave, name, sizeof name, err, sizeof err), 0);
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), name, args);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, name) && strstr(h.err, "no HELLO") && strstr(h.err, "0.4 s"), "%s", h.err);
    ck_assert_msg(h.seconds > 0.35 && h.seconds < 1.5, "took %.2f s", h.seconds);
    close(master);
    close(slave);
}
END_TEST

START_TEST(test_wrong_device)
{
    host_result h;
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), "/dev/flexarm-no-such-rig", NULL);
    ck_assert_int_eq(h.rc, 2);
    ck_assert_msg(strstr(h.err, "/dev/flexarm-no-such-rig"), "%s", h.err);
    ck_assert(h.seconds < 1.0);
}
END_TEST

/* A real-time session: the rig's clock sets the pace (not the COMMANDs, as in lockstep),
 * every period is answered and the timings are reported.  How closely the machine keeps
 * that pace is measured by make bench-rig, not here: the move is null and without Coulomb
 * compensation (its dither, held over late periods, is what set the arm swinging on a
 * loaded machine), so the arm stays at rest whatever the delays, and the timeouts are long, because a loaded machine without
 * real-time privileges can hold either process off for tens of milliseconds. */
START_TEST(test_realtime_session)
{
    const char *vargs[] = {"--set", "rig.max_deflection=1", "--set", "sim.duration=0.6", "--set", "trajectory.end=-0.1",
                           "--set", "inner.coulomb_comp=0", "--set", "rig.watchdog=5", "--set", "rig.sample_timeout_periods=1000",
                           NULL};
    vrig_proc v;
    host_result h;
    char p[160];
    csv c;
    vrig_start(&v, FA_TEST_DATA("single_mass_scheme1.ini"), vargs);
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, vargs);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_int_eq(wait_child(v.pid, 2.0), 0);
    ck_assert_double_eq(summary_value(h.dir, "periods"), 201.0);
    ck_assert_double_eq(summary_value(h.dir, "samples_missed"), 0.0);
    /* the rig's ticks: an absolute schedule of 3 ms (a late tick shifts the later ones, never
     * earlier), so 200 intervals span more than 199 periods, however late any was */
    snprintf(p, sizeof p, "%s/trace.csv", h.dir);
    ck_assert_int_eq(csv_load(&c, p), 0);
    ck_assert_int_eq(c.n_rows, 201);
    int rt = csv_col(&c, "rig_time_us");
    for (long r = 1; r < c.n_rows; r++) ck_assert(rig_us_diff(csv_at(&c, r, rt), csv_at(&c, r - 1, rt)) < 2147483648.0);
    double span = rig_us_diff(csv_at(&c, c.n_rows - 1, rt), csv_at(&c, 0, rt));
    ck_assert_msg(span > 199 * 3000.0, "rig ticks span %g us", span);
    free(c.v);
    /* every timing reported; a COMMAND can only show in a later SAMPLE */
    static const char *const keys[] = {"jitter", "rig_jitter", "latency", "reaction"};
    for (int k = 0; k < 4; k++) {
        char key[40];
        double p50, p99, max;
        snprintf(key, sizeof key, "%s_p50_us", keys[k]);
        p50 = summary_value(h.dir, key);
        snprintf(key, sizeof key, "%s_p99_us", keys[k]);
        p99 = summary_value(h.dir, key);
        snprintf(key, sizeof key, "%s_max_us", keys[k]);
        max = summary_value(h.dir, key);
        ck_assert_msg(p50 >= 0 && p50 <= p99 && p99 <= max && isfinite(max), "%s: %g %g %g", keys[k], p50, p99, max);
    }
    ck_assert(summary_value(h.dir, "latency_p50_us") > 0);
}
END_TEST

/* ---------- design identity, recovery, noise, encoder, sequence wrap ---------- */

static const char *const s3_sets[] = {"rig.mode=inner", "rig.max_deflection=1", "rig.max_motor_angle=10"};

static char *summary_text(const char *dir)
{
    char p[160];
    snprintf(p, sizeof p, "%s/summary.ini", dir);
    return fa_test_slurp(p, NULL);
}

/* One lockstep session, the host with extra --set words and options after the rig's. */
static void lockstep_session2(host_result *h, const char *config, const char *const *sets, int n_sets,
                              const char *const *faults, const char *const *host_extra, int *vrig_rc)
{
    const char *vargs[MAX_ARGS], *hargs[MAX_ARGS];
    int k = set_args(vargs, sets, n_sets), j;
    vargs[k++] = "--lockstep";
    for (int i = 0; faults && faults[i]; i++) { vargs[k++] = "--fault"; vargs[k++] = faults[i]; }
    vargs[k] = NULL;
    j = set_args(hargs, sets, n_sets);
    for (int i = 0; host_extra && host_extra[i]; i++) hargs[j++] = host_extra[i];
    hargs[j] = NULL;
    vrig_proc v;
    vrig_start(&v, config, vargs);
    host_run(h, config, v.pty, hargs);
    *vrig_rc = wait_child(v.pid, 3.0);
}

/* A rig built from two_mass_scheme3 and a host whose config differs only in the
 * decoupling: START refused, naming both configs and what differs; the override runs it. */
START_TEST(test_design_mismatch_refused)
{
    const char *nodec[] = {"--set", "inner.decoupling=none", NULL};
    const char *accept[] = {"--set", "inner.decoupling=none", "--accept-design-mismatch", NULL};
    host_result h;
    int vrc;
    char *sum;
    lockstep_session2(&h, FA_TEST_DATA("two_mass_scheme3.ini"), s3_sets, 3, NULL, nodec, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "refused START: it runs the design of 'two_mass_scheme3'") &&
                  strstr(h.err, "this host's config two_mass_scheme3 expects") &&
                  strstr(h.err, "they differ in decoupling: host none, rig constant") && !strstr(h.err, "Coulomb") &&
                  strstr(h.err, "--accept-design-mismatch"), "%s", h.err);
    ck_assert_int_le(csv_rows_of(h.dir), 0);
    ck_assert_int_eq(vrc, 0);
    fprintf(stderr, "  mismatch: %s\n", h.err);
    /* Coulomb compensation off as well: both named */
    const char *both[] = {"--set", "inner.decoupling=none", "--set", "inner.coulomb_comp=0", NULL};
    lockstep_session2(&h, FA_TEST_DATA("two_mass_scheme3.ini"), s3_sets, 3, NULL, both, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "Coulomb compensation: host off, rig on; decoupling: host none, rig constant"), "%s", h.err);
    /* the override */
    lockstep_session2(&h, FA_TEST_DATA("two_mass_scheme3.ini"), s3_sets, 3, NULL, accept, &vrc);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert((sum = summary_text(h.dir)) != NULL);
    ck_assert_msg(strstr(sum, "\ndesign_match = no (--accept-design-mismatch)\n") &&
                  strstr(sum, "\ndesign_diff = decoupling: host none, rig constant\n"), "%s", sum);
    free(sum);
    /* the same config: the same identity on both sides */
    lockstep_session2(&h, FA_TEST_DATA("two_mass_scheme3.ini"), s3_sets, 3, NULL, NULL, &vrc);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert((sum = summary_text(h.dir)) != NULL);
    ck_assert_msg(strstr(sum, "\ndesign_match = yes\n") && strstr(sum, "\nrig_design = two_mass_scheme3\n") &&
                  strstr(sum, "\nrig_clock = host\n"), "%s", sum);
    ck_assert_double_eq(summary_value(h.dir, "design_hash"), summary_value(h.dir, "rig_design_hash"));
    ck_assert_double_eq(summary_value(h.dir, "rig_identity"), summary_value(h.dir, "expected_identity"));
    free(sum);
}
END_TEST

/* Talk to the virtual rig's pty as a host would: one message, no answer awaited. */
static void poke(const char *pty, int type)
{
    char err[256];
    int nf, fd = fa_serial_open(pty, 115200, &nf, err, sizeof err);
    fa_msg m;
    ck_assert_msg(fd >= 0, "%s", err);
    memset(&m, 0, sizeof m);
    m.type = (uint8_t)type;
    send_msg(fd, &m, 0);
    usleep(50000);
    close(fd);
}

/* The host killed mid-session: the rig latches WATCHDOG.  The next host clears it (says
 * which) and runs at the first try.  An emergency stop is not cleared without --clear-fault,
 * and the refusal names the flag. */
START_TEST(test_recover_after_host_killed)
{
    const char *vargs[] = {"--lockstep", "--sessions", "2", "--set", "rig.max_deflection=1", NULL};
    /* the killed session holds the arm at its start (no move): the next one then starts from rest,
     * as homing assumes, whenever the kill comes */
    const char *long_run[] = {"--set", "rig.max_deflection=1", "--set", "sim.duration=20", "--set", "trajectory.end=-0.1", NULL};
    const char *hargs[] = {"--set", "rig.max_deflection=1", NULL};
    vrig_proc v;
    host_result h;
    char *sum;
    vrig_start(&v, FA_TEST_DATA("single_mass_scheme1.ini"), vargs);
    int64_t t0 = fa_now_ns();
    pid_t pid = host_start(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, long_run);
    ck_assert_msg(wait_trace_rows(h.dir, 20.0), "the session did not start");
    kill(pid, SIGKILL);
    host_finish(&h, pid, t0, 2.0);
    usleep(500000);   /* the 50 ms watchdog latches (the lockstep rig runs a period without COMMANDs) */
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, hargs);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_double_eq(summary_value(h.dir, "periods"), 668.0);
    ck_assert((sum = summary_text(h.dir)) != NULL);
    ck_assert_msg(strstr(sum, "\nfault_cleared = watchdog "), "%s", sum);
    free(sum);
    ck_assert_int_eq(wait_child(v.pid, 3.0), 0);   /* the second session's STOP */

    /* an emergency stop latched on the rig before the session */
    const char *vargs3[] = {"--lockstep", "--sessions", "2", "--set", "rig.max_deflection=1", NULL};
    const char *clear[] = {"--set", "rig.max_deflection=1", "--clear-fault", NULL};
    vrig_start(&v, FA_TEST_DATA("single_mass_scheme1.ini"), vargs3);
    poke(v.pty, FA_MSG_ESTOP);
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, hargs);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "latched emergency stop fault from before this session, which needs a person") &&
                  strstr(h.err, "--clear-fault"), "%s", h.err);
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, hargs);   /* still latched: not cleared by the refusal */
    ck_assert_msg(h.rc == 1 && strstr(h.err, "needs a person"), "rc %d: %s", h.rc, h.err);
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, clear);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert((sum = summary_text(h.dir)) != NULL);
    ck_assert_msg(strstr(sum, "\nfault_cleared = emergency stop "), "%s", sum);
    free(sum);
    kill(v.pid, SIGTERM);
    ck_assert_int_eq(wait_child(v.pid, 3.0), 0);

    /* the next host comes before the rig's watchdog (5 s) fires: the rig still runs the dead
     * host's session (START refused as BAD_START); the host stops it, says so, and runs */
    const char *wd2[] = {"--lockstep", "--sessions", "2", "--set", "rig.max_deflection=1", "--set", "rig.watchdog=5", NULL};
    const char *long2[] = {"--set", "rig.max_deflection=1", "--set", "rig.watchdog=5", "--set", "sim.duration=20",
                           "--set", "trajectory.end=-0.1", NULL};
    const char *h2[] = {"--set", "rig.max_deflection=1", "--set", "rig.watchdog=5", NULL};
    vrig_start(&v, FA_TEST_DATA("single_mass_scheme1.ini"), wd2);
    t0 = fa_now_ns();
    pid = host_start(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, long2);
    ck_assert_msg(wait_trace_rows(h.dir, 20.0), "the session did not start");
    kill(pid, SIGKILL);
    host_finish(&h, pid, t0, 2.0);
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, h2);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_double_eq(summary_value(h.dir, "periods"), 668.0);
    ck_assert((sum = summary_text(h.dir)) != NULL);
    ck_assert_msg(strstr(sum, "\nfault_cleared = session left running "), "%s", sum);
    free(sum);
    ck_assert_int_eq(wait_child(v.pid, 3.0), 0);
}
END_TEST

/* Line noise in lockstep: bursts of 60 random bytes on the line both ways (into SAMPLE P
 * and into the next COMMAND frame), and single corrupted bytes.  Each lost COMMAND or
 * SAMPLE is recovered by sending the COMMAND again: the session ends ok with every
 * period answered and the corrupt frames counted.  Without the repeats (_i = 1:
 * resend_periods = 0) the first burst stalls lockstep until the rig's watchdog. */
START_TEST(test_noise_lockstep)
{
    const char *bursts[] = {"noise:60@100", "noise:60@150", "noise:60@200", "noise:1@250", "noise:1@260", NULL};
    const char *sets[] = {"rig.max_deflection=1", _i ? "rig.resend_periods=0" : "rig.resend_periods=3"};
    host_result h;
    int vrc;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), sets, 2, bursts, &vrc);
    if (_i) {
        ck_assert_int_eq(h.rc, 1);
        ck_assert_msg(strstr(h.err, "watchdog") || strstr(h.err, "no SAMPLE"), "%s", h.err);
        ck_assert(csv_rows_of(h.dir) <= 101);
        return;
    }
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_double_eq(summary_value(h.dir, "periods"), 668.0);
    ck_assert_double_eq(summary_value(h.dir, "samples_missed"), 0.0);
    ck_assert_int_eq(csv_rows_of(h.dir), 668);
    double corrupt = summary_value(h.dir, "frames_corrupt"), resends = summary_value(h.dir, "resends");
    ck_assert_msg(corrupt >= 5, "corrupt %g", corrupt);
    ck_assert_msg(resends >= 10 && resends <= 40, "resends %g", resends);   /* two per burst on the quiet run */
    ck_assert_double_eq(summary_value(h.dir, "cmd_seq_gaps"), 0.0);
    ck_assert_int_eq(vrc, 0);
    fprintf(stderr, "  noise, lockstep: ok, 668 periods, %g corrupt frames, %g COMMANDs sent again\n", corrupt, resends);
}
END_TEST

/* Past the budget: a burst every period for a while, the corrupt share above [rig]
 * max_corrupt_rate: the session stops cleanly with that reason. */
START_TEST(test_noise_budget)
{
    const char *bursts[] = {"noise:60@100", "noise:60@101", "noise:60@102", "noise:60@103",
                            "noise:60@104", "noise:60@105", "noise:60@106", "noise:60@107", NULL};
    host_result h;
    int vrc;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), fault_sets, 1, bursts, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "corrupt frames at ") && strstr(h.err, "above [rig] max_corrupt_rate = 5 %"), "%s", h.err);
    long rows = csv_rows_of(h.dir);
    ck_assert_msg(rows >= 100 && rows <= 108, "rows %ld", rows);
    ck_assert_int_eq(vrc, 0);
}
END_TEST

/* Line noise in clock pacing (the rig's clock runs the periods): the same bursts; a lost
 * SAMPLE is a missed one, a lost COMMAND leaves the last one applied for a period. */
START_TEST(test_noise_clock)
{
    const char *vargs[] = {"--set", "rig.max_deflection=1", "--set", "rig.max_loss_rate=0.2", "--fault", "noise:60@100",
                           "--fault", "noise:60@150", "--fault", "noise:60@200", "--fault", "noise:1@250", NULL};
    const char *hargs[] = {"--set", "rig.max_deflection=1", "--set", "rig.max_loss_rate=0.2", NULL};
    vrig_proc v;
    host_result h;
    vrig_start(&v, FA_TEST_DATA("single_mass_scheme1.ini"), vargs);
    host_run(&h, FA_TEST_DATA("single_mass_scheme1.ini"), v.pty, hargs);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_int_eq(wait_child(v.pid, 3.0), 0);
    double periods = summary_value(h.dir, "periods"), missed = summary_value(h.dir, "samples_missed");
    double corrupt = summary_value(h.dir, "frames_corrupt");
    ck_assert_double_eq(periods + missed, 668.0);
    ck_assert_msg(corrupt >= 4, "corrupt %g", corrupt);
    fprintf(stderr, "  noise, clock pacing: ok, %g periods, %g missed, %g corrupt frames, %g COMMANDs sent again\n", periods,
            missed, corrupt, summary_value(h.dir, "resends"));
}
END_TEST

/* The encoder reads 0.15 rad less from SAMPLE 150 on (the arm did not move): a change the
 * motor cannot make in a period.  The host stops (zero current, ESTOP, STOP) and says so;
 * the trace ends before that SAMPLE. */
START_TEST(test_encoder_jump)
{
    const char *faults[] = {_i ? "encoder:0.15@150" : "encoder:-0.15@150", NULL};
    host_result h;
    int vrc;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), fault_sets, 1, faults, &vrc);
    ck_assert_int_eq(h.rc, 1);
    ck_assert_msg(strstr(h.err, "the motor encoder jumped at SAMPLE 150") && strstr(h.err, "emergency stop"), "%s", h.err);
    ck_assert_int_eq(csv_rows_of(h.dir), 150);
    ck_assert_int_eq(vrc, 0);
    if (!_i) fprintf(stderr, "  encoder jump: %s\n", h.err);
}
END_TEST

/* The host's COMMAND sequence starts at 0xFFF8 and wraps within the session: no gap on the
 * rig's side (cmd_seq_gaps, read from the SAMPLEs' gap flags), and the host still sees its
 * COMMANDs echoed across the wrap. */
START_TEST(test_seq_wrap_session)
{
    const char *sets[] = {"rig.max_deflection=1", "rig.first_seq=65528"};
    host_result h;
    int vrc;
    lockstep_session(&h, FA_TEST_DATA("single_mass_scheme1.ini"), sets, 2, NULL, &vrc);
    ck_assert_msg(h.rc == 0, "rc %d: %s", h.rc, h.err);
    ck_assert_double_eq(summary_value(h.dir, "periods"), 668.0);
    ck_assert_double_eq(summary_value(h.dir, "cmd_seq_gaps"), 0.0);
    ck_assert_double_eq(summary_value(h.dir, "samples_missed"), 0.0);
    /* every SAMPLE echoed the COMMAND before it, across the wrap too: none stale on the rig's
     * side (a host slow to react on a loaded machine is overruns_host, not the wrap's doing) */
    ck_assert_double_eq(summary_value(h.dir, "overruns_rig") + summary_value(h.dir, "overruns_transport"), 0.0);
    ck_assert_int_eq(vrc, 0);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("rig_session");
    TCase *tc = tcase_create("lockstep");
    tcase_set_timeout(tc, 30);
    tcase_add_test(tc, test_handshake);
    tcase_add_test(tc, test_lockstep_current_single);
    tcase_add_test(tc, test_lockstep_current_two_mass);
    tcase_add_test(tc, test_lockstep_inner);
    tcase_add_test(tc, test_lockstep_inner_motor_step);
    tcase_add_test(tc, test_lockstep_inner_scheme3);
    tcase_add_test(tc, test_lockstep_inner_aware);
    tcase_add_test(tc, test_reference_is_the_simulation);
    suite_add_tcase(s, tc);
    TCase *tf = tcase_create("faults");
    tcase_set_timeout(tf, 30);
    tcase_add_test(tf, test_fault_drop);
    tcase_add_test(tf, test_fault_drop_random);
    tcase_add_loop_test(tf, test_fault_drop_budget, 0, 2);
    tcase_add_loop_test(tf, test_host_behind, 0, 2);
    tcase_add_test(tf, test_hello_name_injection);
    tcase_add_test(tf, test_fault_corrupt);
    tcase_add_test(tf, test_fault_stall);
    tcase_add_test(tf, test_fault_short_stall);
    tcase_add_test(tf, test_fault_disconnect);
    tcase_add_test(tf, test_fault_sensor);
    tcase_add_test(tf, test_fault_estop);
    tcase_add_test(tf, test_fault_ignore);
    tcase_add_test(tf, test_limit_current);
    tcase_add_test(tf, test_limit_angle);
    tcase_add_test(tf, test_limit_deflection);
    tcase_add_test(tf, test_signal);
    tcase_add_test(tf, test_rig_outputs);
    tcase_add_test(tf, test_host_killed_watchdog);
    tcase_add_test(tf, test_silent_device);
    tcase_add_test(tf, test_nan_sample);
    tcase_add_test(tf, test_wrong_device);
    tcase_add_test(tf, test_realtime_session);
    suite_add_tcase(s, tf);
    TCase *ts = tcase_create("safety");   /* CK_RUN_CASE=safety: identity, recovery, noise, encoder, wrap */
    tcase_set_timeout(ts, 30);
    tf = ts;
    tcase_add_test(tf, test_design_mismatch_refused);
    tcase_add_test(tf, test_recover_after_host_killed);
    tcase_add_loop_test(tf, test_noise_lockstep, 0, 2);
    tcase_add_test(tf, test_noise_budget);
    tcase_add_test(tf, test_noise_clock);
    tcase_add_loop_test(tf, test_encoder_jump, 0, 2);
    tcase_add_test(tf, test_seq_wrap_session);
    suite_add_tcase(s, tf);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed ? 1 : 0;
}

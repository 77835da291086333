/* SPDX-License-Identifier: GPL-3.0-or-later */
/* rig_session.c - see rig_session.h and docs/rig.md */
#define _GNU_SOURCE   /* ppoll, sched_setscheduler, mlockall, fmemopen */
#include "rig/rig_session.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <termios.h>
#include <unistd.h>

#include "config/ini.h"
#include "emit/emit.h"
#include "flexarm/design_hash.h"
#include "rig/live_view.h"
#include "rig/serial.h"
#include "base/outfile.h"

#define FA__TRACE_RING 16384       /* rows buffered between the loop and the writer (16 s at 1 kHz) */
#define FA__HELLO_RETRY_NS 250000000LL
#define FA__ACK_TIMEOUT_NS 1000000000LL
#define FA__STOP_TIMEOUT_NS 300000000LL
#define FA__CORRUPT_BINS 10         /* the corrupt-frame rate is taken over the last second */
#define FA__CORRUPT_MIN_FRAMES 20   /* ... once it holds this many frames */
#define FA__CLOCK_WINDOW 1024       /* the rig's schedule on the host's clock: a minimum over 1024..2048 SAMPLEs */
#define FA__CLOCK_WARMUP 64         /* SAMPLEs before the host sleeps to the schedule */
#define FA__WAKE_GUARD_NS 200000LL  /* it wakes this long (at most T/4) before a SAMPLE is due */

uint32_t fa_rig_counts_per_rev(const fa_config *cfg)
{
    return cfg->encoder_cpr > 0 ? (uint32_t)floor(cfg->encoder_cpr + 0.5) : FA_RIG_DEFAULT_CPR;
}

void fa_rig_sample_convert(const fa_msg_sample *m, uint32_t cpr, int n, double T, fa_sample *out)
{
    double q = 2.0 * M_PI / (double)cpr;   /* the simulator's quantum, the same product */
    memset(out, 0, sizeof *out);
    out->t = (double)m->index * T;
    out->theta_m = q * (double)m->encoder;
    for (int k = 0; k + 1 < n && k < m->n_inter; k++) out->theta[k] = (double)m->inter[k];
    out->theta[n - 1] = (double)m->tip;
    out->current = (double)m->current;
}

/* ---------- trace with rig columns ---------- */

/* fa_trace_header/fa_trace_write end their line; print into a buffer, cut the newline,
 * append the rig columns. */
static size_t fa__line(char *buf, size_t cap, void (*fn)(FILE *, const void *, int), const void *arg, int n)
{
    FILE *m = fmemopen(buf, cap, "w");
    long len;
    if (!m) return 0;
    fn(m, arg, n);
    fflush(m);
    len = ftell(m);
    fclose(m);
    if (len <= 0 || (size_t)len >= cap) return 0;
    if (buf[len - 1] == '\n') len--;
    buf[len] = '\0';
    return (size_t)len;
}

static void fa__hdr(FILE *f, const void *arg, int n) { (void)arg; fa_trace_header(f, n); }
static void fa__row(FILE *f, const void *arg, int n) { fa_trace_write(f, (const fa_trace_row *)arg, n); }

void fa_rig_trace_header(FILE *f, int n)
{
    char buf[2048];
    if (fa__line(buf, sizeof buf, fa__hdr, NULL, n)) fprintf(f, "%s,rig_time_us,seq\n", buf);
}

void fa_rig_trace_write(FILE *f, const fa_trace_row *r, int n, uint32_t rig_time_us, uint32_t seq)
{
    char buf[2048];
    if (fa__line(buf, sizeof buf, fa__row, r, n)) fprintf(f, "%s,%lu,%lu\n", buf, (unsigned long)rig_time_us, (unsigned long)seq);
}

/* ---------- the trace writer thread ---------- */

typedef struct {
    fa_trace_row row;
    uint32_t rig_time_us, seq;
} fa__trace_entry;

typedef struct {
    fa__trace_entry *ring;
    unsigned long head, tail;    /* head: written by the loop, tail: by the writer (atomics) */
    int done;
    long lost;
    FILE *f;
    int werr;                    /* errno of the first failed write (atomics); nothing is written after it */
    int n_masses;
    pthread_t thread;
    int started;
} fa__writer;

static void *fa__writer_main(void *arg)
{
    fa__writer *w = (fa__writer *)arg;
    for (;;) {
        unsigned long head = __atomic_load_n(&w->head, __ATOMIC_ACQUIRE);
        unsigned long tail = w->tail;
        if (tail == head) {
            if (__atomic_load_n(&w->done, __ATOMIC_ACQUIRE) && tail == __atomic_load_n(&w->head, __ATOMIC_ACQUIRE)) break;
            struct timespec ts = {0, 5000000};
            nanosleep(&ts, NULL);
            continue;
        }
        while (tail != head) {
            const fa__trace_entry *e = &w->ring[tail % FA__TRACE_RING];
            if (w->f && !w->werr) {
                fa_rig_trace_write(w->f, &e->row, w->n_masses, e->rig_time_us, e->seq);
                if (ferror(w->f)) __atomic_store_n(&w->werr, errno ? errno : EIO, __ATOMIC_RELEASE);
            }
            tail++;
            __atomic_store_n(&w->tail, tail, __ATOMIC_RELEASE);
        }
    }
    return NULL;
}

/* Real-time side: never blocks; a full ring loses the row (counted). */
static void fa__writer_push(fa__writer *w, const fa_trace_row *r, uint32_t t_us, uint32_t seq)
{
    unsigned long head = w->head, tail = __atomic_load_n(&w->tail, __ATOMIC_ACQUIRE);
    if (head - tail >= FA__TRACE_RING) { w->lost++; return; }
    fa__trace_entry *e = &w->ring[head % FA__TRACE_RING];
    e->row = *r;
    e->rig_time_us = t_us;
    e->seq = seq;
    __atomic_store_n(&w->head, head + 1, __ATOMIC_RELEASE);
}

/* ---------- the session ---------- */

static volatile sig_atomic_t fa__signal;
static void fa__on_signal(int sig) { fa__signal = sig; }

/* A share over the last second, in 100 ms bins (corrupt frames, lost SAMPLEs). */
typedef struct {
    long ok[FA__CORRUPT_BINS], bad[FA__CORRUPT_BINS];
    int64_t epoch;
} fa__window;

static void fa__window_add(fa__window *w, long ok, long bad)
{
    int64_t bin_ns = 1000000000LL / FA__CORRUPT_BINS, epoch = fa_now_ns() / bin_ns;
    if (epoch != w->epoch) {
        for (int64_t e = w->epoch + 1; e <= epoch && e <= w->epoch + FA__CORRUPT_BINS; e++) {
            w->ok[e % FA__CORRUPT_BINS] = 0;
            w->bad[e % FA__CORRUPT_BINS] = 0;
        }
        w->epoch = epoch;
    }
    w->ok[epoch % FA__CORRUPT_BINS] += ok;
    w->bad[epoch % FA__CORRUPT_BINS] += bad;
}

/* 1 when the window holds enough events and the bad share exceeds limit */
static int fa__window_exceeds(const fa__window *w, double limit, double *rate)
{
    long ok = 0, bad = 0;
    for (int k = 0; k < FA__CORRUPT_BINS; k++) { ok += w->ok[k]; bad += w->bad[k]; }
    *rate = ok + bad > 0 ? (double)bad / (double)(ok + bad) : 0.0;
    return ok + bad >= FA__CORRUPT_MIN_FRAMES && bad > 0 && *rate > limit;
}

/* Why an answer went out late (the overruns' attribution). */
enum { FA__LATE_NONE = 0, FA__LATE_HOST, FA__LATE_TRANSPORT };

/* The control loop's own state between samples. */
typedef struct {
    int first, stale_run, behind_run, latency_open, queued_at_send, timeout_periods;
    uint32_t last_index, last_t_us, last_corrupt_seen, cpr;
    uint16_t last_cmd_seq;
    int64_t last_rx, last_tx;
    /* the host's clock: the rig's schedule, SAMPLE k due at base + k T (the earliest arrival
     * seen, a minimum over the last window), and how the last COMMAND went out */
    int64_t base, base_cur, base_prev;
    long base_n;
    int64_t due;                 /* when the SAMPLE being waited for is due (0: not known yet) */
    int64_t ready;               /* when the host was ready for it (back from its COMMAND or its sleep) */
    int ready_queued;            /* bytes were waiting when it was ready */
    int slept;                   /* it slept to the schedule for this SAMPLE */
    int cause, prev_cause;       /* why this / the last answer was late: FA__LATE_* */
    int prev_tx_late;            /* the last COMMAND went out after the next SAMPLE was due */
    int64_t home_counts;         /* homing: the rig's encoder reading of the move's start */
    double home_rad;             /* the same in rad: rig frame = trajectory frame + home_rad */
    int64_t last_send;           /* when the last COMMAND (or its repeat) was written */
    int resends_run;             /* repeats of the current COMMAND */
    /* the encoder-jump check: the last two SAMPLEs in a row */
    int enc_have;
    uint32_t enc_index;
    int32_t enc[2];              /* counts at enc_index - 1, enc_index */
    double enc_ct;               /* |coupling torque| at enc_index [N m] */
} fa__loop;

typedef struct {
    const fa_config *cfg;
    const fa_controllers *ctl;
    const fa_rig_session_opts *o;
    fa_rig_session_result *res;
    const char *device;
    int fd, dead;
    fa_proto_decoder dec;
    uint8_t rx[512];
    size_t rx_pos, rx_len;
    uint16_t tx_seq;
    sigset_t wait_mask, old_mask; /* during waits: SIGINT/SIGTERM unblocked; and the caller's */
    struct sigaction old_int, old_term;
    int n, mode, started, frames_counted;
    int keep_latch;              /* a latched fault that needs a person: no STOP (it would clear it) */
    long steps;
    uint32_t period_us;
    double T;
    int64_t T_ns;
    fa_msg_hello hello;
    /* corrupt frames and lost SAMPLEs over the last second */
    fa__window corrupt, loss;
    uint32_t seen_ok, seen_bad;
    /* preallocated before START */
    fa__writer w;
    fa_outfile trace;            /* w.f's file: renamed to trace.csv when complete */
    fa_runner *runner;
    fa_metrics_acc *acc;
    double *jit, *lat, *rea, *rjit;
    long n_jit, n_lat, n_rea, n_rjit;
    char path[FA_PATH_MAX + 32];
    char failure[512];
    int rc;
    uint8_t last_cmd[FA_PROTO_MAX_FRAME];   /* the last COMMAND as written: sent again as it was */
    size_t last_cmd_len;
    fa_arm arm;                  /* the encoder-jump bound's motor, friction and coupling */
    fa_live *live;               /* the status line and --live (rig/live_view.h), NULL none */
} fa__sess;

static void fa__fail(fa__sess *s, int rc, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void fa__fail(fa__sess *s, int rc, const char *fmt, ...)
{
    va_list ap;
    if (s->rc) return;   /* the first reason is the one reported */
    va_start(ap, fmt);
    vsnprintf(s->failure, sizeof s->failure, fmt, ap);
    va_end(ap);
    s->rc = rc;
}

static void fa__corrupt_account(fa__sess *s)
{
    uint32_t ok = s->dec.stats.frames_ok, bad = fa_proto_dropped(&s->dec.stats);
    fa__window_add(&s->corrupt, (long)(ok - s->seen_ok), (long)(bad - s->seen_bad));
    s->seen_ok = ok;
    s->seen_bad = bad;
}

/* 1 when bytes of a further frame have already arrived (the host is behind the rig).  By
 * FIONREAD, not poll: a tty's poll waits for the kernel's flip-buffer work to finish, and
 * that work runs at normal priority, so on a loaded machine a zero-timeout poll could hold
 * the control loop for milliseconds (bytes still in the flip buffer have not arrived yet). */
static int fa__queued(fa__sess *s)
{
    int n = 0;
    if (s->rx_pos < s->rx_len || s->dec.len > 0) return 1;
    if (ioctl(s->fd, FIONREAD, &n) == 0) return n > 0;
    struct pollfd pf = {s->fd, POLLIN, 0};
    return poll(&pf, 1, 0) == 1 && (pf.revents & POLLIN);
}

/* Next message before the absolute deadline: 1 got one, 0 deadline, -1 device gone,
 * -2 signal. */
static int fa__next_msg(fa__sess *s, int64_t deadline, fa_msg *m)
{
    for (;;) {
        while (s->rx_pos < s->rx_len) {
            size_t used = 0;
            int got = fa_proto_decoder_feed(&s->dec, s->rx + s->rx_pos, s->rx_len - s->rx_pos, &used, m);
            s->rx_pos += used;
            if (got) return 1;
        }
        if (fa__signal) return -2;
        if (s->dead) return -1;
        int r = fa_wait_readable(s->fd, deadline, &s->wait_mask);
        if (r == -2) return -2;
        if (r < 0) { s->dead = 1; return -1; }
        if (r == 0) return 0;
        ssize_t got = read(s->fd, s->rx, sizeof s->rx);
        if (got > 0) { s->rx_pos = 0; s->rx_len = (size_t)got; }
        else if (got < 0 && errno != EAGAIN && errno != EINTR) { s->dead = 1; return -1; }
        else if ((got == 0 && fa_hung_up(s->fd)) || (got < 0 && errno == EIO)) { s->dead = 1; return -1; }
    }
}

static int fa__send(fa__sess *s, fa_msg *m)
{
    uint8_t f[FA_PROTO_MAX_FRAME];
    size_t n;
    if (s->dead) return -1;
    m->seq = s->tx_seq++;
    n = fa_proto_encode(m, f, sizeof f);
    if (m->type == FA_MSG_COMMAND) { memcpy(s->last_cmd, f, n); s->last_cmd_len = n; }
    if (fa_write_all(s->fd, f, n, fa_now_ns() + 4 * s->T_ns + 10000000) != 0) {
        if (errno != ETIMEDOUT) s->dead = 1;
        return -1;
    }
    return 0;
}

static int fa__send_simple(fa__sess *s, int type)
{
    fa_msg m;
    memset(&m, 0, sizeof m);
    m.type = (uint8_t)type;
    return fa__send(s, &m);
}

static int fa__send_command(fa__sess *s, int mode, double value)
{
    fa_msg m;
    memset(&m, 0, sizeof m);
    m.type = FA_MSG_COMMAND;
    m.u.command.mode = (uint8_t)mode;
    m.u.command.value = (float)value;
    return fa__send(s, &m);
}

static const char *fa__fault_name(int code)
{
    switch (code) {
    case FA_FAULT_WATCHDOG: return "watchdog";
    case FA_FAULT_CURRENT_LIMIT: return "current limit";
    case FA_FAULT_ANGLE_LIMIT: return "angle limit";
    case FA_FAULT_ESTOP: return "emergency stop";
    case FA_FAULT_BAD_COMMAND: return "bad command";
    case FA_FAULT_BAD_START: return "bad start";
    case FA_FAULT_LATCHED: return "fault latched";
    case FA_FAULT_SENSOR: return "sensor";
    case FA_FAULT_CONFIG: return "firmware built for another arm";
    case FA_FAULT_DESIGN: return "another design";
    case FA_FAULT_CLOCK: return "crystal failed (clock security system)";
    default: return "unknown";
    }
}

static const char *fa__exception_name(int n)
{
    switch (n) {
    case 2: return "NMI";
    case 3: return "HardFault";
    case 4: return "MemManage fault";
    case 5: return "BusFault";
    case 6: return "UsageFault";
    default: return "unexpected interrupt";
    }
}

/* A RIG_STOP (the rig cut the drive on its own) as the session's reason, naming the cause. */
static void fa__fail_rig_stop(fa__sess *s, const fa_msg_rig_stop *st)
{
    switch (st->reason) {
    case FA_STOP_LOCAL_ESTOP:
        fa__fail(s, 1, "the rig stopped the drive on its own at period %lu: its local e-stop input is active "
                 "(ESTOP latched, drive enable off; the rig refuses START until the input is released and a STOP "
                 "clears it)", (unsigned long)st->where);
        break;
    case FA_STOP_CLOCK:
        fa__fail(s, 1, "the rig stopped the drive on its own at period %lu: its crystal failed and it runs on the "
                 "internal %.0f MHz clock (FAULT clock)", (unsigned long)st->where, 1e-6 * (double)st->detail);
        break;
    case FA_STOP_CPU_FAULT:
        fa__fail(s, 1, "the rig reset after a CPU fault (%s, exception %u, at PC 0x%08lx): its fault handler cut "
                 "the drive; the session is lost", fa__exception_name(st->code), (unsigned)st->code,
                 (unsigned long)st->where);
        break;
    default:
        fa__fail(s, 1, "the rig stopped the drive on its own at period %lu: FAULT %s (detail %g)",
                 (unsigned long)st->where, fa__fault_name(st->code), (double)st->detail);
        break;
    }
}

/* Wait for HELLO, asking again every 250 ms (a board may reset when the port opens). */
static int fa__handshake(fa__sess *s, fa_msg_hello *h)
{
    int64_t t0 = fa_now_ns(), deadline = t0 + (int64_t)(s->cfg->rig_hello_timeout * 1e9), next_req = t0;
    fa_msg m;
    for (;;) {
        int64_t now = fa_now_ns();
        if (now >= next_req) {
            fa__send_simple(s, FA_MSG_HELLO_REQ);
            next_req = now + FA__HELLO_RETRY_NS;
        }
        int r = fa__next_msg(s, next_req < deadline ? next_req : deadline, &m);
        if (r == 1 && m.type == FA_MSG_HELLO) { *h = m.u.hello; return 0; }
        if (r == -1) { fa__fail(s, 1, "rig device %s vanished during the handshake", s->device); return -1; }
        if (r == -2) { fa__fail(s, FA_RUN_INTERRUPTED, "interrupted by signal %d during the handshake", (int)fa__signal); return -1; }
        if (fa_now_ns() >= deadline) {
            if (s->dec.stats.bad_version)
                fa__fail(s, 1, "the rig on %s speaks protocol version %d, this host version %d", s->device,
                         s->dec.last_bad_version, FA_PROTO_VERSION);
            else
                fa__fail(s, 1, "no HELLO from a rig on %s within %g s ([rig] hello_timeout)", s->device,
                         s->cfg->rig_hello_timeout);
            return -1;
        }
    }
}

static int fa__check_hello(fa__sess *s, const fa_msg_hello *h, uint32_t period_us, int mode)
{
    uint32_t cpr = fa_rig_counts_per_rev(s->cfg);
    char name[4 * FA_PROTO_NAME_LEN];   /* the rig's name is the rig's to choose: shown escaped */
    fa_ini_escape(h->name, name, sizeof name);
    if ((h->sensors & (FA_SENSOR_ENCODER | FA_SENSOR_TIP)) != (FA_SENSOR_ENCODER | FA_SENSOR_TIP)) {
        fa__fail(s, 1, "rig '%s' on %s lacks a motor encoder or tip sensor (sensors 0x%02x)", name, s->device, h->sensors);
        return -1;
    }
    if (h->n_intermediate + 1 != s->n) {
        fa__fail(s, 1, "rig '%s' on %s measures %d mass%s (HELLO: %d intermediate sensors and the tip), the config has %d",
                 name, s->device, h->n_intermediate + 1, h->n_intermediate ? "es" : "", h->n_intermediate, s->n);
        return -1;
    }
    if (s->cfg->encoder_cpr > 0 && h->counts_per_rev != cpr) {
        fa__fail(s, 1, "rig '%s' on %s has %lu encoder counts per revolution, the config says %lu", name, s->device,
                 (unsigned long)h->counts_per_rev, (unsigned long)cpr);
        return -1;
    }
    if (!(h->modes & (1u << mode))) {
        fa__fail(s, 1, "rig '%s' on %s does not offer %s mode", name, s->device, mode == FA_MODE_INNER ? "inner" : "current");
        return -1;
    }
    if (period_us < h->min_period_us || period_us > h->max_period_us) {
        fa__fail(s, 1, "rig '%s' on %s accepts periods %lu..%lu us, the config needs %lu us", name, s->device,
                 (unsigned long)h->min_period_us, (unsigned long)h->max_period_us, (unsigned long)period_us);
        return -1;
    }
    return 0;
}

static const char *fa__decoupling_name(unsigned kind)
{
    return kind == FA_DECOUPLE_CONSTANT ? "constant" : kind == FA_DECOUPLE_EXACT ? "exact" : "none";
}

/* The design the config expects against the one the rig reports (flexarm/design_hash.h):
 * the blocks 0-3 from the config's inner loop, the rig block from HELLO's own fields, the
 * link from this protocol version and [rig] baud.  Fills res's identity fields, and
 * res->design_diff with what differs, named from both sides where HELLO tells. */
static void fa__design_check(fa__sess *s, const fa_msg_hello *h)
{
    fa_rig_session_result *res = s->res;
    uint32_t b[FA_DESIGN_BLOCKS];
    uint8_t flags = fa_design_flags(&s->ctl->inner);
    size_t len = 0;
    fa_design_hash_inner(&s->ctl->inner, b);
    res->design_hash = fa_design_hash_coeffs(b);
    b[FA_DESIGN_BLOCK_RIG] = fa_design_hash_rig(h->sensors, h->n_intermediate, h->modes, h->counts_per_rev, h->current_limit,
                                                h->angle_limit, h->min_period_us, h->max_period_us, h->watchdog_us);
    b[FA_DESIGN_BLOCK_LINK] = fa_design_hash_link(FA_PROTO_VERSION, (uint32_t)s->cfg->rig_baud);
    res->expected_hash = fa_design_hash_total(b);
    res->rig_design_hash = h->design_hash;
    res->rig_coeff_hash = fa_design_hash_coeffs(h->block_hash);
    memcpy(res->rig_design_name, h->design_name, sizeof res->rig_design_name);
    res->rig_clock = h->clock;
    res->design_mismatch = res->expected_hash != h->design_hash;
    res->design_diff[0] = '\0';
    if (!res->design_mismatch) return;
    for (int k = 0; k < FA_DESIGN_BLOCKS; k++) {
        char item[128];
        if (b[k] == h->block_hash[k]) continue;
        if (k == FA_DESIGN_BLOCK_COULOMB && (flags & FA_DESIGN_COULOMB) != (h->design_flags & FA_DESIGN_COULOMB))
            snprintf(item, sizeof item, "Coulomb compensation: host %s, rig %s", flags & FA_DESIGN_COULOMB ? "on" : "off",
                     h->design_flags & FA_DESIGN_COULOMB ? "on" : "off");
        else if (k == FA_DESIGN_BLOCK_DECOUPLING &&
                 (flags & FA_DESIGN_DECOUPLING_MASK) != (h->design_flags & FA_DESIGN_DECOUPLING_MASK))
            snprintf(item, sizeof item, "decoupling: host %s, rig %s", fa__decoupling_name(flags & FA_DESIGN_DECOUPLING_MASK),
                     fa__decoupling_name(h->design_flags & FA_DESIGN_DECOUPLING_MASK));
        else if (k <= FA_DESIGN_BLOCK_CLAMP && (flags & FA_DESIGN_DIRECT) != (h->design_flags & FA_DESIGN_DIRECT))
            snprintf(item, sizeof item, "%s: host %s, rig %s", fa_design_block_name(k),
                     flags & FA_DESIGN_DIRECT ? "no inner loop" : "inner loop", h->design_flags & FA_DESIGN_DIRECT ? "no inner loop" : "inner loop");
        else if (k == FA_DESIGN_BLOCK_LINK && h->baud != (uint32_t)s->cfg->rig_baud)
            snprintf(item, sizeof item, "baud: host %d, rig %lu bit/s", s->cfg->rig_baud, (unsigned long)h->baud);
        else if (k == FA_DESIGN_BLOCK_RIG)
            snprintf(item, sizeof item, "rig parameters (its HELLO fields are not what its hash covers)");
        else snprintf(item, sizeof item, "%s (coefficients)", fa_design_block_name(k));
        len += (size_t)snprintf(res->design_diff + len, len < sizeof res->design_diff ? sizeof res->design_diff - len : 0, "%s%s",
                                len ? "; " : "", item);
        if (len >= sizeof res->design_diff) break;
    }
}

/* The mismatch as an error: both configs, both hashes, what differs, the way out. */
static void fa__design_fail(fa__sess *s, const char *how)
{
    const fa_rig_session_result *res = s->res;
    char name[4 * FA_PROTO_NAME_LEN], dname[4 * FA_PROTO_DESIGN_NAME_LEN];
    fa_ini_escape(s->hello.name, name, sizeof name);
    fa_ini_escape(res->rig_design_name, dname, sizeof dname);
    fa__fail(s, 1, "rig '%s' on %s %s: it runs the design of %s%s%s (design hash 0x%08lx), this host's config %s expects "
             "0x%08lx; they differ in %s.  Build the firmware with this config's emitted header (flexarm-run design %s "
             "--emit-header FILE), or run with --accept-design-mismatch", name, s->device, how, dname[0] ? "'" : "",
             dname[0] ? dname : "an unnamed config", dname[0] ? "'" : "", (unsigned long)res->rig_design_hash, s->cfg->name,
             (unsigned long)res->expected_hash, res->design_diff, s->cfg->path);
}

/* Make the motor safe and end the session: zero command, ESTOP when the session was
 * aborted, STOP, wait for its ACK. */
static void fa__shutdown(fa__sess *s)
{
    fa_msg m;
    int64_t deadline = fa_now_ns() + FA__STOP_TIMEOUT_NS;
    if (s->dead || s->keep_latch) return;   /* keep_latch: START was refused, nothing of ours runs */
    if (s->started && s->mode == FA_MODE_CURRENT) fa__send_command(s, s->mode, 0.0);
    if (s->started && s->rc) fa__send_simple(s, FA_MSG_ESTOP);   /* latched at zero current until the STOP */
    if (fa__send_simple(s, FA_MSG_STOP)) return;
    for (;;) {
        int r = fa__next_msg(s, deadline, &m);
        if (r != 1) return;
        if (m.type == FA_MSG_ACK && m.u.ack.type == FA_MSG_STOP) return;
    }
}

static int fa__cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* nearest-rank percentiles of v[0..n) (sorted in place) */
static void fa__percentiles(double *v, long n, double *p50, double *p99, double *max)
{
    if (n <= 0) { *p50 = *p99 = *max = 0.0; return; }
    qsort(v, (size_t)n, sizeof *v, fa__cmp_double);
    long i50 = (long)ceil(0.50 * (double)n) - 1, i99 = (long)ceil(0.99 * (double)n) - 1;
    *p50 = v[i50 < 0 ? 0 : i50];
    *p99 = v[i99 < 0 ? 0 : i99];
    *max = v[n - 1];
}

static void fa__realtime(fa__sess *s, fa_rig_session_result *res, int quiet)
{
    struct sched_param sp;
    (void)s;
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);   /* the absolute sleeps end on time */
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) res->mlocked = 1;
    else if (!quiet) fprintf(stderr, "flexarm-run: note: mlockall not permitted (%s); page faults may delay the loop\n", strerror(errno));
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = sched_get_priority_max(SCHED_FIFO) - 10;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0) res->sched_fifo = 1;
    else if (!quiet) fprintf(stderr, "flexarm-run: note: SCHED_FIFO not permitted; the control loop runs at normal priority\n");
}

static void fa__write_summary(FILE *f, const fa_config *cfg, const fa_controllers *ctl, const fa_rig_session_result *res,
                              int rc)
{
    fa_metrics_write_ini(f, cfg, ctl, &res->metrics);
    fa_verdict_write_ini(f, &res->metrics.verdict, rc);
    char esc[4 * sizeof res->failure], name[4 * FA_PROTO_NAME_LEN];   /* as INI values (ini.h) */
    if (rc) fprintf(f, "failure = %s\n", fa_ini_escape(res->failure, esc, sizeof esc));
    fprintf(f, "\n[rig]\nrig = %s\nmode = %s\nperiods = %ld\nsamples_missed = %ld\noverruns = %ld\n"
               "frames_ok = %ld\nframes_corrupt = %ld\ntrace_rows_lost = %ld\nsched_fifo = %s\nmlockall = %s\n",
            fa_ini_escape(res->rig_name, name, sizeof name), cfg->rig_mode == FA_RIG_MODE_INNER ? "inner" : "current",
            res->periods, res->samples_missed, res->overruns, res->frames_ok, res->frames_corrupt, res->trace_rows_lost,
            res->sched_fifo ? "yes" : "no", res->mlocked ? "yes" : "no");
    {
        char dn[4 * FA_PROTO_DESIGN_NAME_LEN], fc[4 * sizeof res->fault_cleared], dd[4 * sizeof res->design_diff];
        static const char *const clocks[] = {"unknown", "host", "crystal", "internal RC (crystal failed)"};
        fprintf(f, "design_hash = 0x%08lx   ; this config's coefficients (flexarm-run design, the emitted header)\n"
                   "rig_design_hash = 0x%08lx   ; the rig's coefficients (HELLO)\n"
                   "rig_design = %s\nrig_identity = 0x%08lx   ; HELLO's design hash (with the rig's parameters and link)\n"
                   "expected_identity = 0x%08lx\ndesign_match = %s\n",
                (unsigned long)res->design_hash, (unsigned long)res->rig_coeff_hash,
                fa_ini_escape(res->rig_design_name, dn, sizeof dn), (unsigned long)res->rig_design_hash,
                (unsigned long)res->expected_hash, !res->design_mismatch ? "yes" : "no (--accept-design-mismatch)");
        if (res->design_mismatch) fprintf(f, "design_diff = %s\n", fa_ini_escape(res->design_diff, dd, sizeof dd));
        fprintf(f, "rig_clock = %s\nfault_cleared = %s   ; a latched fault from before the session, cleared with STOP\n"
                   "resends = %ld   ; COMMANDs sent again: no SAMPLE within [rig] resend_periods\n"
                   "cmd_seq_gaps = %ld   ; SAMPLEs whose rig saw a gap in the COMMAND sequence numbers\n",
                clocks[res->rig_clock >= 0 && res->rig_clock <= 3 ? res->rig_clock : 0],
                res->fault_cleared[0] ? fa_ini_escape(res->fault_cleared, fc, sizeof fc) : "none", res->resends, res->cmd_gap_flags);
    }
    fprintf(f, "home_offset_rad = %.9g   ; homing: the rig's motor angle at the first SAMPLE minus the move's start\nhome_offset_counts = %ld\n",
            res->home_offset_rad, res->home_offset_counts);
    fprintf(f, "; overruns by cause: the rig's tick late (OVERRUN), the host late (woke or answered after the next "
               "SAMPLE was due), the transport (a SAMPLE or COMMAND on its way)\noverruns_rig = %ld\noverruns_host = %ld\n"
               "overruns_transport = %ld\ncpu = ", res->overruns_rig, res->overruns_host, res->overruns_transport);
    if (res->cpu >= 0) fprintf(f, "%d\n", res->cpu);
    else fprintf(f, "any\n");
    fprintf(f, "loss_rate = %.6g   ; SAMPLEs missed / (answered + missed)\nhost_behind_max = %ld   ; most SAMPLEs queued "
               "unanswered at once\nsample_timeout_periods = %d\n",
            res->periods + res->samples_missed > 0 ? (double)res->samples_missed / (double)(res->periods + res->samples_missed)
                                                   : 0.0,
            res->host_behind_max, cfg->rig_sample_timeout_periods);
    fprintf(f, "; |SAMPLE interval - T| at the host [us]\njitter_p50_us = %.1f\njitter_p99_us = %.1f\njitter_max_us = %.1f\n",
            res->jitter_p50_us, res->jitter_p99_us, res->jitter_max_us);
    fprintf(f, "; |interval between SAMPLE timestamps - T| on the rig's clock [us]\nrig_jitter_p50_us = %.1f\n"
               "rig_jitter_p99_us = %.1f\nrig_jitter_max_us = %.1f\n", res->rig_jitter_p50_us, res->rig_jitter_p99_us,
            res->rig_jitter_max_us);
    fprintf(f, "; COMMAND written -> first SAMPLE that echoes it [us]\nlatency_p50_us = %.1f\nlatency_p99_us = %.1f\n"
               "latency_max_us = %.1f\n", res->latency_p50_us, res->latency_p99_us, res->latency_max_us);
    fprintf(f, "; SAMPLE received -> its COMMAND written [us]\nreaction_p50_us = %.1f\nreaction_p99_us = %.1f\n"
               "reaction_max_us = %.1f\n", res->reaction_p50_us, res->reaction_p99_us, res->reaction_max_us);
}

/* ---------- the session, phase by phase ---------- */

/* SIGINT/SIGTERM: blocked except while waiting (ppoll), so none is lost between a check and a wait */
static void fa__signals_take(fa__sess *s)
{
    struct sigaction sa;
    sigset_t block;
    fa__signal = 0;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = fa__on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &s->old_int);
    sigaction(SIGTERM, &sa, &s->old_term);
    sigemptyset(&block);
    sigaddset(&block, SIGINT);
    sigaddset(&block, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &block, &s->old_mask);
    s->wait_mask = s->old_mask;
    sigdelset(&s->wait_mask, SIGINT);
    sigdelset(&s->wait_mask, SIGTERM);
}

static void fa__signals_restore(fa__sess *s)
{
    pthread_sigmask(SIG_SETMASK, &s->old_mask, NULL);
    sigaction(SIGINT, &s->old_int, NULL);
    sigaction(SIGTERM, &s->old_term, NULL);
}

/* Phase 1: the device and the rig's HELLO. */
static int fa__phase_open(fa__sess *s)
{
    char operr[512];
    int not_found = 0;
    s->fd = fa_serial_open(s->device, s->cfg->rig_baud, &not_found, operr, sizeof operr);
    if (s->fd < 0) { fa__fail(s, not_found ? 2 : 1, "%s", operr); return -1; }
    if (fa__handshake(s, &s->hello) || fa__check_hello(s, &s->hello, s->period_us, s->mode)) return -1;
    memcpy(s->res->rig_name, s->hello.name, sizeof s->res->rig_name);
    fa__design_check(s, &s->hello);
    if (s->res->design_mismatch && s->o->accept_design_mismatch && !s->o->quiet) {
        char name[4 * FA_PROTO_NAME_LEN];
        fprintf(stderr, "flexarm-run: note: rig '%s' runs another design than %s (design hash 0x%08lx, expected 0x%08lx; %s): "
                "running it anyway (--accept-design-mismatch)\n", fa_ini_escape(s->hello.name, name, sizeof name), s->cfg->name,
                (unsigned long)s->res->rig_design_hash, (unsigned long)s->res->expected_hash, s->res->design_diff);
    }
    return 0;
}

/* Phase 2: everything the loop needs, allocated before it starts; the trace writer. */
static int fa__phase_prepare(fa__sess *s)
{
    size_t steps = (size_t)s->steps;   /* bounded by fa_rig_session_run against max_trace_bytes */
    s->runner = calloc(1, sizeof *s->runner);
    s->acc = calloc(1, sizeof *s->acc);
    s->jit = calloc(steps, sizeof *s->jit);
    s->lat = calloc(steps, sizeof *s->lat);
    s->rea = calloc(steps, sizeof *s->rea);
    s->rjit = calloc(steps, sizeof *s->rjit);
    s->w.ring = calloc(FA__TRACE_RING, sizeof *s->w.ring);
    if (!s->runner || !s->acc || !s->jit || !s->lat || !s->rea || !s->rjit || !s->w.ring) {
        fa__fail(s, 1, "out of memory");
        return -1;
    }
    fa_metrics_init(s->acc, s->cfg);
    snprintf(s->path, sizeof s->path, "%s/trace.csv", s->o->out_dir);
    s->w.n_masses = s->n;
    /* the earlier run's files go; each output is written to a temporary file and renamed
     * when complete (base/outfile.h) */
    if (fa_outfile_remove_stale(s->o->out_dir, fa_run_output_names, s->failure, sizeof s->failure) ||
        (s->cfg->write_trace && fa_outfile_open(&s->trace, s->o->out_dir, "trace.csv", s->failure, sizeof s->failure))) {
        s->rc = 1;
        return -1;
    }
    if (s->cfg->write_trace) {
        s->w.f = s->trace.f;
        fa_rig_trace_header(s->w.f, s->n);
    }
    if (pthread_create(&s->w.thread, NULL, fa__writer_main, &s->w)) { fa__fail(s, 1, "cannot start the trace writer"); return -1; }
    s->w.started = 1;
    if (s->o->cpu >= 0) {   /* the loop's thread only: the writer keeps the process's CPUs */
        cpu_set_t set;
        int e;
        CPU_ZERO(&set);
        CPU_SET(s->o->cpu, &set);
        if ((e = pthread_setaffinity_np(pthread_self(), sizeof set, &set))) {
            fa__fail(s, 2, "--cpu %d: %s", s->o->cpu, strerror(e));
            return -1;
        }
        s->res->cpu = s->o->cpu;
    }
    if (s->cfg->rig_realtime) fa__realtime(s, s->res, s->o->quiet);
    return 0;
}

/* A latched fault a host can clear: one a host left behind (its watchdog, its bad COMMAND),
 * not one that needs a person to look at the arm first. */
static int fa__fault_clearable(int code)
{
    return code == FA_FAULT_WATCHDOG || code == FA_FAULT_BAD_COMMAND;
}

/* START was refused as latched (or as a second session): ask the rig why, and clear what
 * this host may clear with STOP.  0 cleared (START again), 1 nothing to clear (the refusal
 * stands), -1 failed (message set). */
static int fa__recover(fa__sess *s, int refusal)
{
    fa_msg m;
    char name[4 * FA_PROTO_NAME_LEN];
    int64_t deadline = fa_now_ns() + FA__ACK_TIMEOUT_NS;
    int r, code, was_running;
    fa_ini_escape(s->hello.name, name, sizeof name);
    if (fa__send_simple(s, FA_MSG_STATUS_REQ)) return 1;
    for (;;) {   /* a latched session's SAMPLEs keep coming meanwhile */
        r = fa__next_msg(s, deadline, &m);
        if (r != 1) return 1;
        if (m.type == FA_MSG_STATUS) break;
    }
    code = m.u.status.fault;
    was_running = m.u.status.state == FA_RIG_RUNNING;
    if (refusal == FA_FAULT_LATCHED && code == FA_FAULT_NONE) return 1;
    if (refusal == FA_FAULT_BAD_START && (code != FA_FAULT_NONE || !was_running)) return 1;
    if (code != FA_FAULT_NONE && !fa__fault_clearable(code) && !s->o->clear_fault) {
        s->keep_latch = 1;
        fa__fail(s, 1, "rig '%s' on %s refused START: it holds a latched %s fault from before this session, which needs a "
                 "person: check the arm, the drive and the sensors, then run with --clear-fault to clear it", name, s->device,
                 fa__fault_name(code));
        return -1;
    }
    snprintf(s->res->fault_cleared, sizeof s->res->fault_cleared, "%s", code ? fa__fault_name(code) : "session left running");
    if (!s->o->quiet)
        fprintf(stderr, "flexarm-run: note: rig '%s' on %s %s%s%s; clearing it with STOP%s\n", name, s->device,
                code ? "holds a latched " : "still runs a session (its host gone?)", code ? fa__fault_name(code) : "",
                code ? " fault from before this session" : "", code && !fa__fault_clearable(code) ? " (--clear-fault)" : "");
    if (fa__send_simple(s, FA_MSG_STOP)) return 1;
    deadline = fa_now_ns() + FA__ACK_TIMEOUT_NS;
    for (;;) {
        r = fa__next_msg(s, deadline, &m);
        if (r != 1) {
            fa__fail(s, 1, "rig '%s' on %s did not acknowledge the STOP that clears its latched %s fault", name, s->device,
                     fa__fault_name(code));
            return -1;
        }
        if (m.type == FA_MSG_ACK && m.u.ack.type == FA_MSG_STOP) return 0;
    }
}

/* Phase 3: START and its ACK; a latched fault left by an earlier session cleared first. */
static int fa__phase_start(fa__sess *s)
{
    fa_msg m;
    for (int attempt = 0;; attempt++) {
        memset(&m, 0, sizeof m);
        m.type = FA_MSG_START;
        m.u.start.period_us = s->period_us;
        m.u.start.mode = (uint8_t)s->mode;
        m.u.start.watchdog_us = (uint32_t)floor(s->cfg->rig_watchdog * 1e6 + 0.5);   /* <= 60 s */
        m.u.start.design_hash = s->o->accept_design_mismatch ? 0u : s->res->expected_hash;   /* the rig refuses another */
        uint16_t start_seq = s->tx_seq;
        double config_masses = 0.0;   /* FAULT CONFIG: the masses the rig's inner loop is for */
        int estop_input = 0;          /* RIG_STOP LOCAL_ESTOP: the rig's e-stop input is active */
        if (fa__send(s, &m)) { fa__fail(s, 1, "rig device %s: cannot send START", s->device); return -1; }
        s->started = 1;
        int64_t deadline = fa_now_ns() + FA__ACK_TIMEOUT_NS;
        for (;;) {
            int r = fa__next_msg(s, deadline, &m);
            if (r == 0) { fa__fail(s, 1, "rig on %s did not acknowledge START within 1 s", s->device); return -1; }
            if (r == -1) { fa__fail(s, 1, "rig device %s vanished", s->device); return -1; }
            if (r == -2) { fa__fail(s, FA_RUN_INTERRUPTED, "interrupted by signal %d", (int)fa__signal); return -1; }
            if (m.type == FA_MSG_FAULT && m.u.fault.code == FA_FAULT_CONFIG) config_masses = (double)m.u.fault.detail;
            if (m.type == FA_MSG_CLOCK && !s->o->quiet)
                fprintf(stderr, "flexarm-run: warning: rig on %s runs on its internal %.0f MHz clock: its crystal %s; its "
                        "period is only as accurate as that oscillator (about 1 %%)\n", s->device, 1e-6 * (double)m.u.clock.sysclk_hz,
                        m.u.clock.event == FA_CLOCK_AT_BOOT ? "(or its PLL) did not come up at boot" : "failed");
            if (m.type == FA_MSG_RIG_STOP && m.u.rig_stop.reason == FA_STOP_LOCAL_ESTOP) estop_input = 1;
            if (m.type == FA_MSG_RIG_STOP && m.u.rig_stop.reason == FA_STOP_CPU_FAULT && !s->o->quiet)
                fprintf(stderr, "flexarm-run: note: rig on %s was reset after a CPU fault (%s at PC 0x%08lx); its fault handler "
                        "cut the drive\n", s->device, fa__exception_name(m.u.rig_stop.code), (unsigned long)m.u.rig_stop.where);
            if (m.type == FA_MSG_ACK && m.u.ack.type == FA_MSG_START && m.u.ack.seq == start_seq) break;
        }
        if (m.u.ack.result == FA_FAULT_CONFIG) {
            char name[4 * FA_PROTO_NAME_LEN];
            fa_ini_escape(s->hello.name, name, sizeof name);
            fa__fail(s, 1, "rig '%s' on %s refused START: its firmware's inner loop is for %g mass%s, but it measures %d "
                     "(FAULT CONFIG); build the firmware with the emitted header of a config for this arm", name, s->device,
                     config_masses, config_masses == 1.0 ? "" : "es", s->hello.n_intermediate + 1);
            return -1;
        }
        if (m.u.ack.result == FA_FAULT_DESIGN || (m.u.ack.result == FA_FAULT_NONE && s->res->design_mismatch &&
                                                  !s->o->accept_design_mismatch)) {
            fa__design_fail(s, "refused START");
            return -1;
        }
        if (m.u.ack.result == FA_FAULT_LATCHED && estop_input) {   /* a person must release it first */
            fa__fail(s, 1, "rig on %s refused START: its local e-stop input is active (release it, then run with "
                     "--clear-fault to clear the latched ESTOP)", s->device);
            return -1;
        }
        if (attempt == 0 && (m.u.ack.result == FA_FAULT_LATCHED || m.u.ack.result == FA_FAULT_BAD_START)) {
            int rr = fa__recover(s, m.u.ack.result);
            if (rr == 0) continue;   /* cleared: START at once */
            if (rr < 0) return -1;
        }
        if (m.u.ack.result != FA_FAULT_NONE) {
            fa__fail(s, 1, "rig on %s refused START (%s)", s->device, fa__fault_name(m.u.ack.result));
            return -1;
        }
        return 0;
    }
}

/* The loop, per message: corrupt-frame rate and FAULT.  1: stop. */
static int fa__loop_frame(fa__sess *s, fa__loop *L, const fa_msg *m)
{
    if (fa_proto_dropped(&s->dec.stats) != L->last_corrupt_seen || m->type == FA_MSG_SAMPLE) {
        double rate;
        L->last_corrupt_seen = fa_proto_dropped(&s->dec.stats);
        fa__corrupt_account(s);
        if (fa__window_exceeds(&s->corrupt, s->cfg->rig_max_corrupt_rate, &rate)) {
            fa__fail(s, 1, "corrupt frames at %.1f %% over the last second, above [rig] max_corrupt_rate = %g %%", 100.0 * rate,
                     100.0 * s->cfg->rig_max_corrupt_rate);
            return 1;
        }
    }
    if (m->type == FA_MSG_FAULT) {
        fa__fail(s, 1, "the rig reported FAULT: %s (detail %g)", fa__fault_name(m->u.fault.code), (double)m->u.fault.detail);
        return 1;
    }
    if (m->type == FA_MSG_RIG_STOP) { fa__fail_rig_stop(s, &m->u.rig_stop); return 1; }
    return 0;
}

/* Per SAMPLE: losses, the rig's status, timings, whether the rig takes the COMMANDs.  1: stop. */
static int fa__loop_account(fa__sess *s, fa__loop *L, const fa_msg_sample *sm, int64_t t_rx)
{
    fa_rig_session_result *res = s->res;
    long gap = L->first ? (long)sm->index : (long)(sm->index - L->last_index - 1);
    double rate;
    res->samples_missed += gap;
    fa__window_add(&s->loss, 1, gap);
    if (fa__window_exceeds(&s->loss, s->cfg->rig_max_loss_rate, &rate)) {
        fa__fail(s, 1, "lost SAMPLEs at %.1f %% over the last second, above [rig] max_loss_rate = %g %% (SAMPLE %lu)",
                 100.0 * rate, 100.0 * s->cfg->rig_max_loss_rate, (unsigned long)sm->index);
        return 1;
    }
    if (sm->status & (FA_STATUS_FAULT | FA_STATUS_ESTOP)) {
        fa__fail(s, 1, "the rig reports a latched %s (SAMPLE %lu)", (sm->status & FA_STATUS_ESTOP) ? "emergency stop" : "fault",
                 (unsigned long)sm->index);
        return 1;
    }
    if (L->first) return 0;
    double dt_us = 1e-3 * (double)(t_rx - L->last_rx) - 1e-3 * (double)s->T_ns * (double)(sm->index - L->last_index);
    s->jit[s->n_jit++] = fabs(dt_us);
    s->rjit[s->n_rjit++] = fabs((double)(uint32_t)(sm->t_us - L->last_t_us) -
                                1e-3 * (double)s->T_ns * (double)(sm->index - L->last_index));
    if (gap == 0 && (sm->status & (FA_STATUS_CMD_STALE | FA_STATUS_OVERRUN))) {
        res->overruns++;
        /* the cause: the rig's tick was late; or the last COMMAND went out after this SAMPLE
         * was due, by the host's doing (it woke or answered late) or the transport's (the
         * last SAMPLE came late); or it went out in time and reached the rig too late */
        if (sm->status & FA_STATUS_OVERRUN) res->overruns_rig++;
        else if (L->prev_tx_late && L->prev_cause == FA__LATE_HOST) res->overruns_host++;
        else res->overruns_transport++;
    }
    if (sm->status & FA_STATUS_CMD_GAP) res->cmd_gap_flags++;
    if (sm->cmd_seq == L->last_cmd_seq) {
        L->stale_run = L->behind_run = 0;
        if (L->latency_open) { s->lat[s->n_lat++] = 1e-3 * (double)(t_rx - L->last_tx); L->latency_open = 0; }
    } else if (L->queued_at_send) {
        /* this SAMPLE was already waiting when the last COMMAND went out: it cannot echo it.
         * The host is behind (it did not run for a while), not the rig deaf. */
        L->behind_run++;
        if (L->behind_run > res->host_behind_max) res->host_behind_max = L->behind_run;
    } else L->stale_run++;
    return 0;
}

/* Homing (docs/rig.md): an incremental encoder reads 0 wherever the arm was at power-up,
 * while the move starts at, say, -0.1 rad.  At the first SAMPLE (the arm at rest) the host
 * takes the measured motor angle as the move's start: the offset, a whole number of
 * encoder counts, is taken off every measured angle and added to every θmr sent, so the
 * controllers see the arm where the move starts and the rig moves it relative to where it
 * is.  An arm within half a count of the start gets no offset. */
static void fa__home(fa__sess *s, fa__loop *L, const fa_msg_sample *sm)
{
    const fa_config *cfg = s->cfg;
    double q = 2.0 * M_PI / (double)L->cpr;
    double start = cfg->exp_kind == FA_EXP_TIP_TRAJECTORY ? cfg->traj_start : 0.0;
    L->home_counts = (int64_t)llround((double)sm->encoder - start / q);
    L->home_rad = q * (double)L->home_counts;
    s->res->home_offset_counts = (long)L->home_counts;
    s->res->home_offset_rad = L->home_rad;
}

/* A SAMPLE in the trajectory's frame. */
static void fa__convert(const fa__sess *s, const fa__loop *L, const fa_msg_sample *sm, fa_sample *smp)
{
    fa_rig_sample_convert(sm, L->cpr, s->n, s->T, smp);
    if (L->home_counts == 0) return;
    smp->theta_m = 2.0 * M_PI / (double)L->cpr * (double)((int64_t)sm->encoder - L->home_counts);
    for (int i = 0; i < s->n; i++) smp->theta[i] -= L->home_rad;
}

/* Per SAMPLE: a sensor that reads NaN or Inf leaves the controllers blind: stop, and keep
 * the trace to the last good sample.  1: stop. */
static int fa__loop_nonfinite(fa__sess *s, const fa_sample *smp, uint32_t index)
{
    int bad = !isfinite(smp->current) ? -2 : -1;
    for (int i = 0; i < s->n && bad == -1; i++)
        if (!isfinite(smp->theta[i])) bad = i;
    if (bad == -1) return 0;
    fa__fail(s, 1, "the rig sent a non-finite %s%s (SAMPLE %lu)", bad == -2 ? "current" : bad == s->n - 1 ? "tip angle" : "mass angle",
             bad >= 0 && bad < s->n - 1 ? " of an intermediate mass" : "", (unsigned long)index);
    return 1;
}

/* Per SAMPLE: safety limits on what the rig measured and what would be commanded.  1: stop. */
static int fa__loop_limits(fa__sess *s, const fa_sample *smp, const fa_msg_sample *sm, double value)
{
    const fa_config *cfg = s->cfg;
    double defl = smp->theta_m - smp->theta[s->n - 1];
    if (fabs(smp->theta_m) > cfg->rig_max_motor_angle) {
        fa__fail(s, 1, "motor angle %.4f rad beyond [rig] max_motor_angle = %g rad (SAMPLE %lu)", smp->theta_m,
                 cfg->rig_max_motor_angle, (unsigned long)sm->index);
        return 1;
    }
    if (fabs(defl) > cfg->rig_max_deflection) {
        fa__fail(s, 1, "deflection %.4f rad beyond [rig] max_deflection = %g rad (SAMPLE %lu)", defl, cfg->rig_max_deflection,
                 (unsigned long)sm->index);
        return 1;
    }
    double i_check = s->mode == FA_MODE_CURRENT ? value : (double)sm->current_cmd;
    if (fabs(smp->current) > cfg->rig_max_current || fabs(i_check) > cfg->rig_max_current || !isfinite(value)) {
        fa__fail(s, 1, "current %.4f A beyond [rig] max_current = %g A (SAMPLE %lu)",
                 fabs(smp->current) > fabs(i_check) ? smp->current : i_check, cfg->rig_max_current, (unsigned long)sm->index);
        return 1;
    }
    return 0;
}

/* Per SAMPLE: an encoder jump the motor cannot make (docs/rig.md, "Encoder jumps").  Over
 * two periods the second difference of the motor angle is the acceleration integrated
 * twice, |θ[k] - 2θ[k-1] + θ[k-2]| <= a_max T², with J a_max = K I_max + Ĉ_F + V |ω| + |C_t|:
 * I_max the larger of the rig's current limit and [rig] max_current, Ĉ_F the larger
 * Coulomb torque, V the viscous friction at the last speed, C_t = ℋΘ + h θm the coupling
 * torque at the last sample.  The bound is twice that (the speed and the coupling change
 * within the two periods, K and J are estimates) plus 4 counts (each reading is within
 * half a count).  1: stop. */
static int fa__loop_encoder(fa__sess *s, fa__loop *L, const fa_msg_sample *sm, const fa_sample *smp)
{
    const fa_arm *a = &s->arm;
    double q = 2.0 * M_PI / (double)L->cpr, T = s->T;
    /* three SAMPLEs in a row, one period apart: a lost period (OVERRUN) starts again */
    int in_row = L->enc_have && sm->index == L->enc_index + 1 && !(sm->status & FA_STATUS_OVERRUN);
    double ct = a->coupling.h * smp->theta_m;
    for (int i = 0; i < s->n; i++) ct += a->coupling.H[i] * smp->theta[i];
    if (in_row && L->enc_have >= 2 && a->motor.J > 0) {
        int64_t d2 = (int64_t)sm->encoder - 2 * (int64_t)L->enc[1] + (int64_t)L->enc[0];
        double w = q * fabs((double)((int64_t)L->enc[1] - L->enc[0])) / T;
        double i_max = fmax((double)s->hello.current_limit, s->cfg->rig_max_current);
        double cf = fmax(a->friction.coulomb_pos, a->friction.coulomb_neg);
        double acc = (a->motor.K * i_max + cf + (a->motor.V + a->friction.viscous) * w + fabs(L->enc_ct)) / a->motor.J;
        double bound = 2.0 * acc * T * T + 4.0 * q;
        if (q * fabs((double)d2) > bound) {
            fa__fail(s, 1, "the motor encoder jumped at SAMPLE %lu: the motor angle's change per period changed by %.4f rad "
                     "(%lld counts) where the motor can change it by %.4f rad at most (current %.3g A, J %.3g kg m^2, friction "
                     "and coupling, T %g ms; docs/rig.md): a miscount or a slipping encoder, emergency stop",
                     (unsigned long)sm->index, q * (double)d2, (long long)d2, bound, i_max, a->motor.J, 1e3 * T);
            return 1;
        }
    }
    if (!in_row) L->enc_have = 0;
    L->enc[0] = L->enc[1];
    L->enc[1] = sm->encoder;
    L->enc_ct = ct;
    L->enc_index = sm->index;
    if (L->enc_have < 2) L->enc_have++;
    return 0;
}

/* Phase 4: the control loop.  Nothing here allocates or prints. */
static void fa__phase_loop(fa__sess *s)
{
    const fa_config *cfg = s->cfg;
    fa__loop L;
    fa_msg m;
    fa_sample smp;
    fa_trace_row row;
    memset(&L, 0, sizeof L);
    L.first = 1;
    L.last_rx = fa_now_ns();
    L.cpr = s->hello.counts_per_rev ? s->hello.counts_per_rev : fa_rig_counts_per_rev(cfg);
    L.timeout_periods = cfg->rig_sample_timeout_periods;
    int64_t resend_ns = (int64_t)cfg->rig_resend_periods * s->T_ns;
    L.ready = L.last_rx;
    for (;;) {
        int64_t deadline = L.last_rx + (int64_t)L.timeout_periods * s->T_ns, wake = deadline;
        /* no SAMPLE since the last COMMAND for resend_periods: it or its SAMPLE was lost (line
         * noise); the same COMMAND again, same seq (the rig answers with its latest SAMPLE) */
        if (resend_ns > 0 && !L.first && s->last_cmd_len && L.last_send + resend_ns < wake) wake = L.last_send + resend_ns;
        /* on the host's clock: sleep (absolute) until shortly before the next SAMPLE is due,
         * never past a repeat, then wait for it; whether it was already there says whose
         * delay it was */
        L.slept = 0;
        if (L.due && s->res->periods >= FA__CLOCK_WARMUP && !fa__queued(s)) {
            int64_t guard = s->T_ns / 4 < FA__WAKE_GUARD_NS ? s->T_ns / 4 : FA__WAKE_GUARD_NS;
            int64_t until = L.due - guard < wake ? L.due - guard : wake;
            if (fa_now_ns() < until) {
                fa_sleep_until_ns(until);
                L.slept = 1;
            }
            L.ready = fa_now_ns();
        }
        L.ready_queued = fa__queued(s);
        int r = fa__next_msg(s, wake, &m);
        if (r == 0 && wake < deadline) {
            L.last_send = fa_now_ns();
            if (fa_write_all(s->fd, s->last_cmd, s->last_cmd_len, L.last_send + 4 * s->T_ns + 10000000) != 0 && errno != ETIMEDOUT)
                s->dead = 1;
            s->res->resends++;
            L.resends_run++;
            continue;
        }
        if (r == 0) {
            fa__fail(s, 1, "no SAMPLE from the rig for %d periods (%.1f ms; the last COMMAND written %d time%s)", L.timeout_periods,
                     1e-6 * (double)((int64_t)L.timeout_periods * s->T_ns), 1 + L.resends_run, L.resends_run ? "s" : "");
            return;
        }
        if (r == -1) { fa__fail(s, 1, "rig device %s vanished (read error or hang-up)", s->device); return; }
        if (r == -2) { fa__fail(s, FA_RUN_INTERRUPTED, "stopped by signal %d", (int)fa__signal); return; }
        if (fa__loop_frame(s, &L, &m)) return;
        int werr = __atomic_load_n(&s->w.werr, __ATOMIC_ACQUIRE);
        if (werr) { fa__fail(s, 1, "flexarm-run: error: cannot write %s: %s", s->path, strerror(werr)); return; }
        if (m.type != FA_MSG_SAMPLE) continue;
        const fa_msg_sample *sm = &m.u.sample;
        int64_t t_rx = fa_now_ns();
        if (!L.first && sm->index <= L.last_index) continue;   /* stale or repeated */
        if (fa__loop_account(s, &L, sm, t_rx)) return;
        if (L.first) fa__home(s, &L, sm);
        fa__convert(s, &L, sm, &smp);
        if (fa__loop_nonfinite(s, &smp, sm->index)) return;
        if (fa__loop_encoder(s, &L, sm, &smp)) return;
        double value;
        if (L.first) fa_runner_init(s->runner, cfg, s->ctl, &smp);
        s->runner->k = (long)sm->index;   /* the time base follows the rig across lost samples */
        if (s->mode == FA_MODE_CURRENT) value = fa_runner_step(s->runner, &smp, &row);
        else {
            value = fa_runner_outer_step(s->runner, &smp, &row);
            row.current_cmd = (double)sm->current_cmd;   /* chosen by the rig's inner loop */
        }
        L.first = 0;
        L.last_index = sm->index;
        L.last_t_us = sm->t_us;
        L.last_rx = t_rx;
        {   /* the rig's schedule on the host's clock, and this SAMPLE's lateness against it */
            int64_t at0 = t_rx - (int64_t)sm->index * s->T_ns, due = L.base + (int64_t)sm->index * s->T_ns;
            /* the host's doing: it woke from its sleep after the SAMPLE was due and found it
             * there; it was back from the last answer only after it, which carries that
             * answer's cause (a backlog), or none that was the transport's; the transport's:
             * the SAMPLE came more than half a period after it was due */
            L.cause = FA__LATE_NONE;
            if (L.due && L.ready_queued && L.ready > due)
                L.cause = L.slept || L.prev_cause == FA__LATE_NONE ? FA__LATE_HOST : L.prev_cause;
            else if (L.due && t_rx - due > s->T_ns / 2) L.cause = FA__LATE_TRANSPORT;
            if (L.base_n == 0 || at0 < L.base_cur) L.base_cur = at0;
            if (L.base_n == 0) L.base_prev = at0;
            if (++L.base_n % FA__CLOCK_WINDOW == 0) { L.base_prev = L.base_cur; L.base_cur = INT64_MAX; }
            L.base = L.base_cur < L.base_prev ? L.base_cur : L.base_prev;
            L.due = L.base + (int64_t)(sm->index + 1) * s->T_ns;
        }
        fa_metrics_add(s->acc, &row, s->n);
        fa_live_push(s->live, &row, s->n, s->res->overruns, (long)fa_proto_dropped(&s->dec.stats));
        if (sm->index % (uint32_t)(cfg->trace_decimate > 0 ? cfg->trace_decimate : 1) == 0)
            fa__writer_push(&s->w, &row, sm->t_us, sm->index);
        s->res->periods++;
        /* SAMPLEs without the last COMMAND's echo: the cause is what most of them show */
        if (L.stale_run + L.behind_run > L.timeout_periods && L.behind_run > L.stale_run) {
            fa__fail(s, 1, "the host fell %d commands behind the rig (SAMPLEs queued while it did not run; "
                     "[rig] sample_timeout_periods = %d)", L.behind_run, L.timeout_periods);
            return;
        }
        if (L.stale_run + L.behind_run > L.timeout_periods) {
            fa__fail(s, 1, "the rig ignores COMMANDs: none taken for %d periods", L.stale_run + L.behind_run);
            return;
        }
        if (fa__loop_limits(s, &smp, sm, value)) return;
        if ((long)sm->index >= s->steps - 1) return;   /* the experiment is complete */
        L.last_cmd_seq = s->tx_seq;
        /* looked at before the write: a SAMPLE that arrives after it may be the rig's answer
         * to it (in lockstep at once), and is not one the host left waiting */
        L.queued_at_send = fa__queued(s);
        if (fa__send_command(s, s->mode, s->mode == FA_MODE_INNER ? value + L.home_rad : value)) {
            fa__fail(s, 1, "rig device %s: writing a COMMAND failed (%s)", s->device, s->dead ? "device gone" : "timed out");
            return;
        }
        L.last_tx = L.last_send = fa_now_ns();
        L.ready = L.last_tx;
        L.resends_run = 0;
        L.latency_open = 1;
        if (L.last_tx - t_rx > s->T_ns / 2) L.cause = FA__LATE_HOST;   /* its own reaction */
        L.prev_cause = L.cause;
        L.prev_tx_late = L.queued_at_send || L.last_tx >= L.due;
        s->rea[s->n_rea] = 1e-3 * (double)(L.last_tx - t_rx);
        if (s->rea[s->n_rea] > 1e-3 * (double)s->T_ns) { s->res->overruns++; s->res->overruns_host++; }
        s->n_rea++;
    }
}

/* The live view's counts into the result (summary.ini's [rig] live_frames, live_dropped). */
static void fa__live_stop(fa__sess *s)
{
    fa_live_stats st;
    fa_live_stop(s->live, &st);
    s->live = NULL;
    s->res->live_frames = st.frames;
    s->res->live_dropped = st.dropped;
    s->res->live_samples_lost = st.samples_lost;
}

/* Phase 5: the writer drained, timings summarised, summary.ini written, the caller's
 * scheduling and signals back. */
static void fa__phase_finish(fa__sess *s)
{
    fa_rig_session_result *res = s->res;
    if (s->w.started) {
        __atomic_store_n(&s->w.done, 1, __ATOMIC_RELEASE);
        pthread_join(s->w.thread, NULL);
    }
    if (res->sched_fifo) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
    }
    if (res->mlocked) munlockall();
    res->trace_rows_lost = s->w.lost;
    if (!s->frames_counted) {   /* no session: the counts so far */
        res->frames_ok = (long)s->dec.stats.frames_ok;
        res->frames_corrupt = (long)fa_proto_dropped(&s->dec.stats);
    }
    if (s->acc) fa_metrics_finish(s->acc, &res->metrics);
    fa__percentiles(s->jit, s->n_jit, &res->jitter_p50_us, &res->jitter_p99_us, &res->jitter_max_us);
    fa__percentiles(s->lat, s->n_lat, &res->latency_p50_us, &res->latency_p99_us, &res->latency_max_us);
    fa__percentiles(s->rjit, s->n_rjit, &res->rig_jitter_p50_us, &res->rig_jitter_p99_us, &res->rig_jitter_max_us);
    fa__percentiles(s->rea, s->n_rea, &res->reaction_p50_us, &res->reaction_p99_us, &res->reaction_max_us);
    if (s->fd >= 0) close(s->fd);
    if (s->trace.f) {   /* a trace cut by a write error is removed: complete or absent */
        char why[sizeof s->failure];
        if (s->w.werr) {
            fa__fail(s, 1, "flexarm-run: error: cannot write %s: %s", s->path, strerror(s->w.werr));
            fa_outfile_discard(&s->trace);
        } else if (fa_outfile_commit(&s->trace, why, sizeof why)) fa__fail(s, 1, "%s", why);
        s->w.f = NULL;
    }
    if (s->rc != 2 && s->acc) {
        fa_outfile sm;
        char why[sizeof s->failure];
        snprintf(res->failure, sizeof res->failure, "%s", s->failure);
        if (fa_outfile_open(&sm, s->o->out_dir, "summary.ini", why, sizeof why)) fa__fail(s, 1, "%s", why);
        else {
            fa__write_summary(sm.f, s->cfg, s->ctl, res, s->rc);
            if (s->o->live)
                fprintf(sm.f, "live_frames = %ld   ; the live view's frames drawn\nlive_dropped = %ld   ; frames due while gnuplot "
                              "was behind, not drawn\nlive_samples_lost = %ld\n", res->live_frames, res->live_dropped, res->live_samples_lost);
            if (fa_outfile_commit(&sm, why, sizeof why)) fa__fail(s, 1, "%s", why);
        }
    }
    snprintf(res->failure, sizeof res->failure, "%s", s->failure);
}

int fa_rig_session_run(const fa_config *cfg, const fa_controllers *ctl, const fa_rig_session_opts *o,
                       fa_rig_session_result *res, char *err, size_t errlen)
{
    long steps = fa_config_samples(cfg);
    fa__sess *s;
    int rc;
    memset(res, 0, sizeof *res);
    res->cpu = -1;
    /* the four timing arrays are preallocated: bounded like the trace */
    if (steps < 0 || 4.0 * sizeof(double) * (double)steps > cfg->max_trace_bytes)
        return fa_config_error_at(cfg, "sim", "duration", err, errlen, "[sim] duration (%g s): the rig session's timing arrays "
                                  "would take %.4g bytes (32 per period), above [output] max_trace_bytes = %.10g",
                                  cfg->sim_duration, 4.0 * sizeof(double) * (double)(steps < 0 ? FA_MAX_SAMPLES : steps),
                                  cfg->max_trace_bytes);
    if (fa_config_check_rig_baud(cfg, err, errlen)) return 2;   /* the line cannot carry a SAMPLE per period */
    if (!(s = calloc(1, sizeof *s))) { snprintf(err, errlen, "error: out of memory"); return 1; }
    s->cfg = cfg;
    s->ctl = ctl;
    s->o = o;
    s->res = res;
    s->device = o->device ? o->device : cfg->rig_device;
    s->n = ctl->n_masses;
    s->mode = cfg->rig_mode == FA_RIG_MODE_INNER ? FA_MODE_INNER : FA_MODE_CURRENT;
    s->steps = steps;
    s->period_us = (uint32_t)floor(cfg->inner_period * 1e6 + 0.5);   /* [inner] period is 10 us..1 s (config.h) */
    s->T = cfg->inner_period;
    s->T_ns = (int64_t)s->period_us * 1000;
    s->fd = -1;
    s->tx_seq = (uint16_t)cfg->rig_first_seq;
    fa_config_arm(cfg, &s->arm);
    fa_proto_decoder_init(&s->dec);
    fa__signals_take(s);
    if (fa__phase_open(s) == 0 && fa__phase_prepare(s) == 0) {
        s->live = fa_live_start(cfg, o->live, o->quiet);
        if (fa__phase_start(s) == 0) fa__phase_loop(s);
        /* the frame counts cover the same SAMPLEs as samples_missed: not those read while stopping */
        res->frames_ok = (long)s->dec.stats.frames_ok;
        res->frames_corrupt = (long)fa_proto_dropped(&s->dec.stats);
        s->frames_counted = 1;
        fa__shutdown(s);
        fa__live_stop(s);
    }
    fa__phase_finish(s);
    if (s->rc && !strncmp(s->failure, "flexarm-run: error: ", 20)) snprintf(err, errlen, "%s", s->failure);   /* an output */
    else if (s->rc) snprintf(err, errlen, "%s: %s%s", cfg->path, s->rc == FA_RUN_INTERRUPTED ? "" : "error: ", s->failure);
    fa__signals_restore(s);
    rc = s->rc == FA_RUN_INTERRUPTED ? 128 + (int)fa__signal : s->rc;   /* 130 SIGINT, 143 SIGTERM */
    free(s->runner); free(s->acc); free(s->jit); free(s->lat); free(s->rea); free(s->rjit); free(s->w.ring);
    free(s);
    return rc;
}

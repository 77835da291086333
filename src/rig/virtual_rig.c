/* SPDX-License-Identifier: GPL-3.0-or-later */
/* virtual_rig.c - see virtual_rig.h and docs/rig.md */
#define _GNU_SOURCE   /* ppoll, prctl, sched_setscheduler */
#include "rig/virtual_rig.h"

#include <errno.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <sched.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

#include "rig.h"
#include "rig/rig_session.h"
#include "rig/serial.h"
#include "emit/emit.h"

/* ---------- fault specifications ---------- */

int fa_vfault_parse(const char *spec, fa_vfault *f, char *err, size_t errlen)
{
    char kind[32], arg[64] = "";
    const char *colon = strchr(spec, ':'), *at = strchr(spec, '@'), *end = at ? at : spec + strlen(spec);
    size_t klen = (size_t)((colon && colon < end ? colon : end) - spec);
    char *e;
    memset(f, 0, sizeof *f);
    if (klen == 0 || klen >= sizeof kind) goto bad;
    memcpy(kind, spec, klen);
    kind[klen] = '\0';
    if (colon && colon < end) {
        size_t alen = (size_t)(end - colon - 1);
        if (alen == 0 || alen >= sizeof arg) goto bad;
        memcpy(arg, colon + 1, alen);
        arg[alen] = '\0';
    }
    f->at = 50;
    if (!strcmp(kind, "drop") || !strcmp(kind, "corrupt")) {
        f->kind = kind[0] == 'd' ? FA_VFAULT_DROP : FA_VFAULT_CORRUPT;
        f->at = 0;
        double v = strtod(arg, &e);
        if (!arg[0] || *e || !(v > 0)) goto bad;
        if (v < 1) f->prob = v;
        else if (v == floor(v) && v >= 2 && v <= 1e9) f->every = (long)v;
        else goto bad;
    } else if (!strcmp(kind, "stall")) {
        f->kind = FA_VFAULT_STALL;
        f->seconds = arg[0] ? strtod(arg, &e) : 1.0;
        if ((arg[0] && *e) || !(f->seconds > 0 && f->seconds <= 3600)) goto bad;
    } else if (!strcmp(kind, "disconnect") || !strcmp(kind, "ignore")) {
        f->kind = kind[0] == 'd' ? FA_VFAULT_DISCONNECT : FA_VFAULT_IGNORE;
        if (arg[0]) goto bad;
    } else if (!strcmp(kind, "noise")) {
        f->kind = FA_VFAULT_NOISE;
        double v = strtod(arg, &e);
        if (!arg[0] || *e || !(v >= 1 && v <= 4096) || v != floor(v)) goto bad;
        f->bytes = (long)v;
    } else if (!strcmp(kind, "encoder")) {
        f->kind = FA_VFAULT_ENCODER;
        f->shift = strtod(arg, &e);
        if (!arg[0] || *e || !(fabs(f->shift) <= 100.0)) goto bad;
    } else if (!strcmp(kind, "fault")) {
        f->kind = FA_VFAULT_FAULT;
        if (!strcmp(arg, "estop")) f->estop = 1;
        else if (arg[0] && strcmp(arg, "sensor")) goto bad;
    } else goto bad;
    if (at) {
        long p;
        errno = 0;
        p = strtol(at + 1, &e, 10);
        if (!at[1] || *e || p < 0 || errno == ERANGE) goto bad;
        f->at = p;
    }
    return 0;
bad:
    snprintf(err, errlen, "virtual-rig: error: bad --fault '%s' (drop:N|P, corrupt:N|P, stall:SECONDS, disconnect, "
             "fault[:sensor|estop], ignore, noise:BYTES, encoder:RAD; optional @PERIOD; N an integer 2..1e9, 0 < P < 1, "
             "0 < SECONDS <= 3600, BYTES 1..4096, |RAD| <= 100)", spec);
    return -1;
}

/* ---------- the simulated plant as sensors and wire ---------- */

void fa_vrig_sim_opts(const fa_config *cfg, int rig_applies_delay, fa_sim_opts *o)
{
    fa_config_sim_opts(cfg, o);
    o->encoder_cpr = (double)fa_rig_counts_per_rev(cfg);
    if (rig_applies_delay) o->delay = 0;   /* the rig applies each command at the next period itself */
}

void fa_vrig_measure(fa_sim *sim, uint32_t cpr, fa_sample *raw, int32_t *counts, float *tip, float *inter,
                     float *current)
{
    double q = 2.0 * M_PI / (double)cpr;
    int n = sim->n;
    fa_sim_measure(sim, raw);   /* θm already quantised to cpr: recover the integer count */
    *counts = (int32_t)lround(raw->theta_m / q);
    *tip = (float)raw->theta[n - 1];
    for (int k = 0; k + 1 < n; k++) inter[k] = (float)raw->theta[k];
    *current = (float)raw->current;
}

static int fa__wire_read(void *ctx, fa_sample *out)
{
    fa_wire_io_ctx *w = (fa_wire_io_ctx *)ctx;
    fa_msg_sample m;
    fa_sample raw;
    memset(&m, 0, sizeof m);
    fa_vrig_measure(w->sim, w->cpr, &raw, &m.encoder, &m.tip, m.inter, &m.current);
    m.n_inter = (uint8_t)(w->sim->n - 1);
    m.index = (uint32_t)floor(raw.t / w->T + 0.5);
    fa_rig_sample_convert(&m, w->cpr, w->sim->n, w->T, out);
    return 0;
}

static int fa__wire_command(void *ctx, double current)
{
    fa_wire_io_ctx *w = (fa_wire_io_ctx *)ctx;
    fa_sim_step(w->sim, (double)(float)current);   /* a COMMAND carries binary32 */
    return 0;
}

fa_plant_io fa_wire_plant_io(fa_wire_io_ctx *w)
{
    fa_plant_io io;
    io.ctx = w;
    io.n_masses = w->sim->n;
    io.read = fa__wire_read;
    io.command = fa__wire_command;
    return io;
}

/* Inner loop on the rig: at sample k the rig steps the inner loop with the θmr of the
 * COMMAND answering sample k-1 (seeded at its first COMMAND) and applies the result from
 * sample k+1 on; the host's trace shows the current in force at each sample. */
static int fa__reference_inner(const fa_config *cfg, const fa_controllers *ctl, fa_sim *sim, fa_wire_io_ctx *w,
                               FILE *trace, fa_metrics *m)
{
    int n = ctl->n_masses, have_cmd = 0, started = 0;
    long steps = fa_config_samples(cfg);
    fa_runner *outer = steps > 0 ? malloc(sizeof *outer) : NULL;
    fa_metrics_acc *acc = malloc(sizeof *acc);
    fa_inner_state inner;
    fa_plant_io io = fa_wire_plant_io(w);
    double theta_mr_wire = 0.0, applied = 0.0;
    if (!outer || !acc) { free(outer); free(acc); return 1; }
    (void)sim;
    memset(&inner, 0, sizeof inner);
    fa_metrics_init(acc, cfg);
    if (trace) fa_trace_header(trace, n);
    for (long k = 0; k < steps; k++) {
        fa_sample smp;
        fa_trace_row row;
        fa_real th[FLEXARM_MAX_MASSES];
        double i_next = 0.0;
        io.read(io.ctx, &smp);
        for (int i = 0; i < n; i++) th[i] = (fa_real)smp.theta[i];
        if (have_cmd) {
            if (!started) { fa_inner_loop_reset(&ctl->inner, &inner, smp.theta_m); started = 1; }
            i_next = fa_inner_loop_step(&ctl->inner, &inner, theta_mr_wire, smp.theta_m, th);
        }
        if (k == 0) fa_runner_init(outer, cfg, ctl, &smp);
        double theta_mr = fa_runner_outer_step(outer, &smp, &row);
        row.current_cmd = (double)(float)applied;
        fa_metrics_add(acc, &row, n);
        if (trace && k % cfg->trace_decimate == 0) fa_trace_write_as(trace, &row, n, cfg->trace_format);
        theta_mr_wire = (double)(float)theta_mr;
        have_cmd = 1;
        fa_sim_step(w->sim, i_next);   /* delay 1: `applied` now, i_next from the next period */
        applied = i_next;
    }
    fa_metrics_finish(acc, m);
    free(outer);
    free(acc);
    return 0;
}

int fa_vrig_reference_run(const fa_config *cfg, const fa_controllers *ctl, FILE *trace, fa_metrics *m, char *err,
                          size_t errlen)
{
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts so;
    fa_wire_io_ctx w;
    int rc;
    fa_config_arm(cfg, &arm);
    fa_vrig_sim_opts(cfg, 0, &so);
    if (cfg->rig_mode == FA_RIG_MODE_INNER) so.delay = 1;   /* the rig's computation delay */
    if (fa_sim_init(&sim, &arm, &so, err, errlen)) return 1;
    w.sim = &sim;
    w.cpr = fa_rig_counts_per_rev(cfg);
    w.T = cfg->inner_period;
    if (cfg->rig_mode == FA_RIG_MODE_INNER) {
        rc = fa__reference_inner(cfg, ctl, &sim, &w, trace, m);
    } else {
        fa_plant_io io = fa_wire_plant_io(&w);
        fa_run_opts ro;
        memset(&ro, 0, sizeof ro);
        ro.trace = trace;
        ro.decimate = cfg->trace_decimate;
        ro.quiet = 1;
        rc = fa_run(cfg, ctl, &io, &ro, m, err, errlen);
    }
    fa_sim_free(&sim);
    return rc;
}

/* ---------- the virtual rig ---------- */

#define FA__VR_PASS 4096
#define FA__VR_OUT 65536

typedef struct {
    const fa_config *cfg;
    fa_vrig_opts o;
    fa_controllers ctl;
    fa_rig rig;
    fa_sim sim;
    uint32_t cpr;
    int fd, slave_fd, hup;
    int64_t T_ns;
    /* plant */
    int sampled;
    int64_t last_sample_ns;
    double i_now, i_interval;        /* the drive's current now / over the interval since the last sample */
    int enable;                      /* the drive enable line */
    int estop_input;                 /* the local e-stop input (fault:estop presses and holds it) */
    fa_sample raw;
    int32_t counts;
    float tip, inter[FA_PROTO_MAX_INTER], current;
    /* host -> rig */
    uint8_t rx_frame[FA_PROTO_MAX_FRAME + 1];
    size_t rx_frame_len;
    int rx_overflow;
    uint8_t pass[FA__VR_PASS];
    size_t pass_len, pass_pos;
    long owed;                       /* lockstep: periods to run */
    uint32_t commands_seen;          /* lockstep: the rig's accepted COMMANDs already paid a period */
    int noise_rx;                    /* a noise burst is due in the next COMMAND frame: its fault */
    long noise_bursts;
    int sessions_ended;
    int stop_seen, was_running;
    long commands_ignored;
    /* rig -> host */
    uint8_t tx_frame[FA_PROTO_MAX_FRAME + 1];
    size_t tx_frame_len;
    uint8_t out[FA__VR_OUT];
    size_t out_len;
    long samples, dropped, corrupted, out_overflow;
    gsl_rng *rng;
    char design_name[FA_PROTO_DESIGN_NAME_LEN];
    int fifo, mlocked;               /* granted by fa__vr_realtime */
    int fault_done[FA_VRIG_MAX_FAULTS];
    int64_t stall_until;
} fa__vrig;

static volatile sig_atomic_t fa__vr_signal;
static void fa__vr_on_signal(int sig) { fa__vr_signal = sig; }

static int fa__vr_active(const fa__vrig *v, int kind, int *which)
{
    for (int k = 0; k < v->o.n_faults; k++)
        if (v->o.faults[k].kind == kind && (long)v->rig.index >= v->o.faults[k].at) {
            if (which) *which = k;
            return 1;
        }
    return 0;
}

static uint32_t fa__vr_micros(void *c) { (void)c; return (uint32_t)(fa_now_ns() / 1000); }

static int32_t fa__vr_encoder(void *c)
{
    fa__vrig *v = (fa__vrig *)c;
    int64_t now = fa_now_ns();
    /* the sampling instant: advance the plant over the interval just ended */
    if (v->sampled) {
        long n = 1;
        if (!v->o.lockstep) {
            n = (long)floor((double)(now - v->last_sample_ns) / (double)v->T_ns + 0.5);
            if (n < 1) n = 1;
            if (n > 100000) n = 100000;
        }
        for (long k = 0; k < n; k++) fa_sim_step(&v->sim, v->i_interval);
    }
    v->sampled = 1;
    v->last_sample_ns = now;
    v->i_interval = v->i_now;
    fa_vrig_measure(&v->sim, v->cpr, &v->raw, &v->counts, &v->tip, v->inter, &v->current);
    for (int k = 0; k < v->o.n_faults; k++)   /* a miscount: the plant did not move, the reading did */
        if (v->o.faults[k].kind == FA_VFAULT_ENCODER && v->rig.running && (long)v->rig.index >= v->o.faults[k].at)
            return v->counts + (int32_t)lround(v->o.faults[k].shift / (2.0 * M_PI) * (double)v->cpr);
    return v->counts;
}

static int fa__vr_sensors(void *c, fa_real *tip, fa_real *inter, int n_inter)
{
    fa__vrig *v = (fa__vrig *)c;
    *tip = (fa_real)v->tip;
    for (int k = 0; k < n_inter; k++) inter[k] = (fa_real)v->inter[k];
    for (int k = 0; k < v->o.n_faults; k++)
        if (v->o.faults[k].kind == FA_VFAULT_FAULT && !v->o.faults[k].estop && (long)v->rig.index == v->o.faults[k].at)
            return 1;
    return 0;
}

static fa_real fa__vr_current(void *c) { return (fa_real)((fa__vrig *)c)->current; }

static void fa__vr_set_current(void *c, fa_real a)
{
    fa__vrig *v = (fa__vrig *)c;
    v->i_now = (double)a;
    if (v->rig.fault != FA_FAULT_NONE || v->rig.estop) v->i_interval = 0.0;   /* a latch cuts the drive at once */
}

/* The drive enable: off cuts the drive at once, whatever the current reference says. */
static void fa__vr_set_enable(void *c, int on)
{
    fa__vrig *v = (fa__vrig *)c;
    v->enable = on;
    if (!on) v->i_interval = 0.0;
}

static void fa__vr_flush(fa__vrig *v)
{
    size_t done = 0;
    while (done < v->out_len && !v->hup) {
        ssize_t w = write(v->fd, v->out + done, v->out_len - done);
        if (w > 0) done += (size_t)w;
        else {
            if (w < 0 && errno != EAGAIN && errno != EINTR) v->hup = 1;
            break;
        }
    }
    if (done) {
        memmove(v->out, v->out + done, v->out_len - done);
        v->out_len -= done;
    }
}

static void fa__vr_out(fa__vrig *v, const uint8_t *p, size_t n)
{
    if (n > FA__VR_OUT - v->out_len) { v->out_overflow++; return; }   /* nobody reads: lose whole frames */
    memcpy(v->out + v->out_len, p, n);
    v->out_len += n;
}

/* A burst of random bytes (any value, 0x00 too) on the line in the middle of a frame of n
 * bytes (with its delimiter): to the host, or into what the rig logic reads. */
static void fa__vr_noise_into(fa__vrig *v, const uint8_t *frame, size_t n, long bytes, int to_host)
{
    uint8_t burst[4096];
    size_t half = n / 2;
    for (long b = 0; b < bytes; b++) burst[b] = (uint8_t)gsl_rng_uniform_int(v->rng, 256);
    v->noise_bursts++;
    if (to_host) {
        fa__vr_out(v, frame, half);
        fa__vr_out(v, burst, (size_t)bytes);
        fa__vr_out(v, frame + half, n - half);
        return;
    }
    if (v->pass_len + n + (size_t)bytes > FA__VR_PASS) return;
    memcpy(v->pass + v->pass_len, frame, half);
    memcpy(v->pass + v->pass_len + half, burst, (size_t)bytes);
    memcpy(v->pass + v->pass_len + half + (size_t)bytes, frame + half, n - half);
    v->pass_len += n + (size_t)bytes;
}

/* one frame from the rig logic, with the injected faults */
static void fa__vr_tx_frame(fa__vrig *v)
{
    fa_msg m;
    size_t n = v->tx_frame_len;   /* includes the delimiter */
    v->tx_frame_len = 0;
    if (n > 1 && fa_proto_decode_frame(v->tx_frame, n - 1, &m) == FA_PROTO_OK && m.type == FA_MSG_SAMPLE) {
        v->samples++;
        for (int k = 0; k < v->o.n_faults; k++)
            if (v->o.faults[k].kind == FA_VFAULT_NOISE && !v->fault_done[k] && (long)m.u.sample.index == v->o.faults[k].at) {
                v->fault_done[k] = 1;
                v->noise_rx = k + 1;   /* the host's next COMMAND frame gets the same */
                fa__vr_noise_into(v, v->tx_frame, n, v->o.faults[k].bytes, 1);
                return;
            }
        for (int k = 0; k < v->o.n_faults; k++) {
            const fa_vfault *f = &v->o.faults[k];
            long i = (long)m.u.sample.index - f->at;
            int hit;
            if ((f->kind != FA_VFAULT_DROP && f->kind != FA_VFAULT_CORRUPT) || i < 0) continue;
            hit = f->every ? (i + 1) % f->every == 0 : gsl_rng_uniform(v->rng) < f->prob;
            if (!hit) continue;
            if (v->o.lockstep) v->owed++;   /* the host will not answer it: the rig moves on, as in real time */
            if (f->kind == FA_VFAULT_DROP) { v->dropped++; return; }
            {
                size_t pos = 1 + (size_t)m.u.sample.index % (n - 2);
                uint8_t b = (uint8_t)(v->tx_frame[pos] ^ 0x5A);
                v->tx_frame[pos] = b ? b : 0xA5;
                v->corrupted++;
                break;
            }
        }
    }
    fa__vr_out(v, v->tx_frame, n);
}

static size_t fa__vr_uart_write(void *c, const uint8_t *buf, size_t n)
{
    fa__vrig *v = (fa__vrig *)c;
    for (size_t k = 0; k < n; k++) {
        if (v->tx_frame_len < sizeof v->tx_frame) v->tx_frame[v->tx_frame_len++] = buf[k];
        if (buf[k] == 0x00) fa__vr_tx_frame(v);
    }
    fa__vr_flush(v);
    return n;
}

/* one frame from the host: learn its type (lockstep pacing, STOP), maybe withhold it */
static void fa__vr_rx_frame(fa__vrig *v)
{
    fa_msg m;
    size_t n = v->rx_frame_len;
    v->rx_frame_len = 0;
    if (v->rx_overflow) { v->rx_overflow = 0; return; }
    if (n > 0 && fa_proto_decode_frame(v->rx_frame, n, &m) == FA_PROTO_OK) {
        if (m.type == FA_MSG_COMMAND) {
            /* lockstep: a period per COMMAND the rig accepts (fa__vr_poll), as the board runs it;
             * a withheld one still runs its period (the rig runs on, deaf) */
            if (fa__vr_active(v, FA_VFAULT_IGNORE, NULL)) {
                if (v->o.lockstep && v->rig.running) v->owed++;
                v->commands_ignored++;
                return;
            }
            if (v->noise_rx) {
                uint8_t f[FA_PROTO_MAX_FRAME + 1];
                memcpy(f, v->rx_frame, n);
                f[n] = 0x00;
                fa__vr_noise_into(v, f, n + 1, v->o.faults[v->noise_rx - 1].bytes, 0);
                v->noise_rx = 0;
                return;
            }
        }
        if (m.type == FA_MSG_STOP) {   /* --sessions N: the N-th STOP that ends a session; else any STOP */
            if (v->rig.running) v->sessions_ended++;
            if (v->o.sessions <= 0 || v->sessions_ended >= v->o.sessions) v->stop_seen = 1;
        }
    }
    if (v->pass_len + n + 1 > FA__VR_PASS) return;
    memcpy(v->pass + v->pass_len, v->rx_frame, n);
    v->pass[v->pass_len + n] = 0x00;
    v->pass_len += n + 1;
}

/* A pty with nothing to read, told by FIONREAD: a read (or poll) of an empty tty waits for
 * the kernel's flip-buffer work, which runs at normal priority, and would hold the tick up
 * on a loaded machine.  Only while the period's COMMAND is missing is the pty read anyway:
 * the host wrote it, and it may be in the flip buffer still, not yet pushed; the tick waits
 * for it then, rather than run without it (a real UART would have it).  A serial device is
 * read as it is (a hang-up shows there as a read error). */
static int fa__vr_empty(fa__vrig *v)
{
    int n = 0;
    if (v->o.device || (v->rig.running && !v->o.lockstep && !v->rig.cmd_fresh)) return 0;
    return ioctl(v->fd, FIONREAD, &n) == 0 && n == 0;
}

static size_t fa__vr_uart_read(void *c, uint8_t *buf, size_t cap)
{
    fa__vrig *v = (fa__vrig *)c;
    size_t give;
    if (v->pass_pos == v->pass_len) {
        uint8_t tmp[512];
        ssize_t got;
        v->pass_pos = v->pass_len = 0;
        got = v->hup || fa__vr_empty(v) ? 0 : read(v->fd, tmp, sizeof tmp);
        if (got < 0 && errno != EAGAIN && errno != EINTR) v->hup = 1;
        for (ssize_t k = 0; k < got; k++) {
            if (tmp[k] == 0x00) fa__vr_rx_frame(v);
            else if (v->rx_frame_len < sizeof v->rx_frame) v->rx_frame[v->rx_frame_len++] = tmp[k];
            else v->rx_overflow = 1;
        }
    }
    give = v->pass_len - v->pass_pos;
    if (give > cap) give = cap;
    memcpy(buf, v->pass + v->pass_pos, give);
    v->pass_pos += give;
    return give;
}

static void fa__vr_poll(fa__vrig *v)
{
    fa_rig_estop_input(&v->rig, v->estop_input);   /* as a board's main loop gives its debounced input */
    fa_rig_poll(&v->rig);
    if (v->rig.running && !v->was_running && v->o.lockstep) v->owed++;   /* START: the first period at once */
    if (v->o.lockstep && v->rig.running) v->owed += (long)(v->rig.count.commands - v->commands_seen);
    v->commands_seen = v->rig.count.commands;
    v->was_running = v->rig.running;
}

/* Wait (up to 200 ms) until the other end has read everything sent. */
static void fa__vr_drain(fa__vrig *v)
{
    int64_t until = fa_now_ns() + 200000000;
    int pending = 1;
    /* written bytes reach the slave's input queue through the tty flip buffer a little later:
     * an empty queue right after the write does not mean they were read */
    fa__vr_flush(v);
    fa_sleep_until_ns(fa_now_ns() + 5000000);
    while (fa_now_ns() < until && (v->out_len || pending) && !v->hup) {
        fa__vr_flush(v);
        pending = 0;
        if (v->slave_fd >= 0 && ioctl(v->slave_fd, FIONREAD, &pending) < 0) pending = 0;
        if (v->out_len || pending) fa_sleep_until_ns(fa_now_ns() + 1000000);
    }
}

/* SCHED_FIFO and mlockall when permitted; otherwise SCHED_OTHER, silently: the closing
 * summary line says which the periods ran at. */
static void fa__vr_realtime(fa__vrig *v)
{
    struct sched_param sp;
    prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = sched_get_priority_max(SCHED_FIFO) - 20;   /* below the host's loop */
    v->mlocked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    v->fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
}

/* ---- the serve loop, one pass at a time ---- */

/* Signals, hang-ups and the injected faults due now: 1 exit, 2 stalled (skip this pass), 0 go on. */
static int fa__vr_events(fa__vrig *v, int64_t now)
{
    const fa_vrig_opts *o = &v->o;
    int k;
    if (fa__vr_signal) {
        if (!o->quiet) fprintf(stderr, "virtual-rig: signal %d: current 0, exiting\n", (int)fa__vr_signal);
        return 1;
    }
    if (v->hup) {
        if (!o->quiet) fprintf(stderr, "virtual-rig: the line hung up: current 0, exiting\n");
        return 1;
    }
    if (v->rig.running && fa__vr_active(v, FA_VFAULT_DISCONNECT, NULL)) {
        fa__vr_drain(v);   /* the SAMPLEs sent so far arrive; a hang-up discards unread input */
        if (!o->quiet) fprintf(stderr, "virtual-rig: injected disconnect at period %lu\n", (unsigned long)v->rig.index);
        return 1;
    }
    if (v->rig.running && fa__vr_active(v, FA_VFAULT_STALL, &k) && !v->fault_done[k]) {
        v->fault_done[k] = 1;
        v->stall_until = now + (int64_t)(v->o.faults[k].seconds * 1e9);
        if (!o->quiet) fprintf(stderr, "virtual-rig: injected stall of %g s at period %lu\n", v->o.faults[k].seconds,
                               (unsigned long)v->rig.index);
    }
    if (now < v->stall_until) {
        fa_sleep_until_ns(now + 5000000 < v->stall_until ? now + 5000000 : v->stall_until);
        return 2;
    }
    for (k = 0; k < o->n_faults; k++)
        if (v->rig.running && o->faults[k].kind == FA_VFAULT_FAULT && o->faults[k].estop && !v->fault_done[k] &&
            (long)v->rig.index >= o->faults[k].at) {
            v->fault_done[k] = 1;
            v->estop_input = 1;   /* the local e-stop input, pressed and held */
        }
    return 0;
}

/* Wait for input, or for the next period (clock mode: an absolute sleep to the tick). */
static void fa__vr_wait(fa__vrig *v, int64_t now)
{
    const fa_vrig_opts *o = &v->o;
    int64_t wake;
    wake = now + 20000000;
    if (v->rig.running && !o->lockstep) {
        /* the tick on CLOCK_MONOTONIC: the rig's µs clock is now / 1000 (mod 2^32), so the
         * tick is next_tick_us whole µs after the µs now falls in.  No wait for input: the
         * COMMANDs that came in the period are read at the tick, before it runs, as the
         * rig applies a COMMAND at its next tick anyway; and a poll of the pty could hold
         * the tick up (fa__vr_empty).  At most 20 ms at a time, for signals and STOP. */
        int32_t until_us = (int32_t)(v->rig.next_tick_us - (uint32_t)(now / 1000));
        int64_t tick = now / 1000 * 1000 + (int64_t)until_us * 1000;
        if (tick > now) fa_sleep_until_ns(tick < wake ? tick : wake);
    } else {
        if (v->rig.running && o->lockstep && v->sampled) {
            int64_t wd = v->last_sample_ns + (int64_t)v->rig.watchdog_us * 1000;
            if (wd < wake) wake = wd;
        }
        if (v->out_len) wake = now + 1000000;
        if (fa_wait_readable(v->fd, wake, NULL) < 0 && o->device) v->hup = 1;
    }
}

/* Act on what arrived, run the owed lockstep periods, send; 1 when STOP ended the session. */
static int fa__vr_work(fa__vrig *v)
{
    const fa_vrig_opts *o = &v->o;
    fa__vr_poll(v);
    if (o->lockstep) {
        /* no COMMAND for longer than the watchdog: run a period, so the rig's own watchdog acts.
         * Not when one just came (a period is owed): late, as from a host or rig that did not
         * run for a while, it still paces the next period alone */
        if (v->rig.running && v->sampled && v->owed == 0 &&
            fa_now_ns() - v->last_sample_ns > (int64_t)v->rig.watchdog_us * 1000)
            v->owed++;
        while (v->owed > 0 && !v->hup) {
            v->owed--;
            fa_rig_step_period(&v->rig);
            fa__vr_poll(v);
        }
    }
    fa__vr_flush(v);
    if (v->stop_seen && !v->rig.running) {
        fa__vr_drain(v);   /* let the host read the ACK before the line goes away */
        if (!o->quiet) fprintf(stderr, "virtual-rig: STOP after %lu periods\n", (unsigned long)v->rig.count.samples);
        return 1;
    }
    return 0;
}

/* Serve until STOP, a signal, a hang-up or an injected disconnect. */
static void fa__vr_loop(fa__vrig *v)
{
    for (;;) {
        int64_t now = fa_now_ns();
        int e = fa__vr_events(v, now);
        if (e == 1) return;
        if (e == 2) continue;
        fa__vr_wait(v, now);
        if (fa__vr_work(v)) return;
    }
}

int fa_vrig_serve(const fa_config *cfg, const fa_vrig_opts *o, char *err, size_t errlen)
{
    fa__vrig *v = calloc(1, sizeof *v);
    fa_arm arm;
    fa_sim_opts so;
    fa_rig_config rc;
    fa_rig_hal hal;
    char name[256];
    int rcode = 0;
    struct sigaction sa;
    if (!v) { snprintf(err, errlen, "virtual-rig: error: out of memory"); return 1; }
    v->cfg = cfg;
    v->o = *o;
    v->fd = v->slave_fd = -1;
    v->T_ns = (int64_t)floor(cfg->inner_period * 1e6 + 0.5) * 1000;
    v->cpr = fa_rig_counts_per_rev(cfg);
    fa_config_arm(cfg, &arm);
    if (fa_controllers_build(cfg, &arm, &v->ctl, err, errlen)) { free(v); return 2; }
    fa_vrig_sim_opts(cfg, 1, &so);
    if (o->has_start_angle) so.theta_m0 = o->start_angle;   /* e.g. 0: where an incremental encoder reads 0 */
    if (cfg->inner_delay != 1 && !o->quiet)
        fprintf(stderr, "virtual-rig: note: [inner] delay = %d, but a rig always applies a command one period after its "
                        "sample (delay 1)\n", cfg->inner_delay);
    if (fa_sim_init(&v->sim, &arm, &so, err, errlen)) { free(v); return 1; }
    v->rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(v->rng, cfg->seed ^ 0x5eedUL);   /* a stream of its own: the sensor noise stays the simulation's */

    memset(&rc, 0, sizeof rc);
    rc.name = "flexarm-virtual";
    rc.sensors = (uint8_t)(FA_SENSOR_ENCODER | FA_SENSOR_TIP | FA_SENSOR_CURRENT |
                           (v->ctl.n_masses > 1 ? FA_SENSOR_INTERMEDIATE : 0));
    rc.n_intermediate = v->ctl.n_masses - 1;
    rc.counts_per_rev = v->cpr;
    /* the rig's own limits sit above the host's, so that the host's safety stops are what a test sees */
    rc.current_limit = 1.25 * fmax(cfg->inner_current_limit, fmax(cfg->motor_current_limit, cfg->rig_max_current));
    rc.angle_limit = 1.25 * cfg->rig_max_motor_angle;
    rc.min_period_us = rc.max_period_us = (uint32_t)(v->T_ns / 1000);   /* the simulator's period */
    rc.watchdog_us = (uint32_t)floor(cfg->rig_watchdog * 1e6 + 0.5);
    rc.inner = &v->ctl.inner;
    rc.lockstep = o->lockstep;
    rc.baud = (uint32_t)cfg->rig_baud;
    rc.clock_source = FA_CLOCK_HOST;
    fa_design_name(cfg, v->design_name);
    rc.design_name = v->design_name;
    hal.ctx = v;
    hal.micros = fa__vr_micros;
    hal.read_encoder = fa__vr_encoder;
    hal.read_sensors = fa__vr_sensors;
    hal.read_current = fa__vr_current;
    hal.set_current = fa__vr_set_current;
    hal.uart_read = fa__vr_uart_read;
    hal.uart_write = fa__vr_uart_write;
    hal.set_enable = fa__vr_set_enable;

    if (o->device) {
        int not_found;
        v->fd = fa_serial_open(o->device, cfg->rig_baud, &not_found, err, errlen);
        if (v->fd < 0) { rcode = not_found ? 2 : 1; goto out; }
    } else if (fa_pty_open(&v->fd, &v->slave_fd, name, sizeof name, err, errlen)) {
        rcode = 1;
        goto out;
    }
    if (fa_rig_init(&v->rig, &rc, &hal) != FA_OK) {
        snprintf(err, errlen, "virtual-rig: error: the rig configuration for %s is invalid", cfg->path);
        rcode = 2;
        goto out;
    }
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = fa__vr_on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    if (o->cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(o->cpu, &set);
        if (sched_setaffinity(0, sizeof set, &set)) {
            snprintf(err, errlen, "virtual-rig: error: --cpu %d: %s", o->cpu, strerror(errno));
            rcode = 2;
            goto out;
        }
    }
    if (cfg->rig_realtime && !o->lockstep) fa__vr_realtime(v);
    if (!o->device) {
        printf("%s\n", name);
        fflush(stdout);
    }

    fa__vr_loop(v);
    hal.set_current(v, 0.0);
    if (!o->quiet)
        fprintf(stderr, "virtual-rig: %ld SAMPLEs, %ld dropped, %ld corrupted, %ld noise bursts, %ld COMMANDs withheld, "
                        "%ld frames lost unread; rig: %lu COMMANDs, %lu sent again, %lu sequence gaps, %lu overruns, fault %u; "
                        "periods at %s%s\n",
                v->samples, v->dropped, v->corrupted, v->noise_bursts, v->commands_ignored, v->out_overflow,
                (unsigned long)v->rig.count.commands, (unsigned long)v->rig.count.cmd_repeats,
                (unsigned long)v->rig.count.cmd_seq_gaps, (unsigned long)v->rig.count.overruns, (unsigned)v->rig.fault,
                o->lockstep ? "lockstep" : v->fifo ? "SCHED_FIFO" : cfg->rig_realtime ? "SCHED_OTHER (SCHED_FIFO not permitted)" : "SCHED_OTHER",
                o->lockstep || !cfg->rig_realtime ? "" : v->mlocked ? ", memory locked" : ", mlockall not permitted");
out:
    if (v->fd >= 0) close(v->fd);
    if (v->slave_fd >= 0) close(v->slave_fd);
    if (v->rng) gsl_rng_free(v->rng);
    fa_sim_free(&v->sim);
    free(v);
    return rcode;
}

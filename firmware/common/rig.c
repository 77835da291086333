/* SPDX-License-Identifier: MIT */
/* rig.c - the portable rig logic (see rig.h for the per-period sequence). */
#include "rig.h"

#include <string.h>

#define FA__TWO_PI FA_R(6.283185307179586477)

/* A firmware image built with its config's emitted header (put first in every unit with
 * -include, firmware/Makefile) steps that header's inner loop, a compile-time constant:
 * the compiler folds its section counts and coefficients in.  fa_rig_init checks that
 * cfg.inner holds the same coefficients. */
#ifdef FLEXARM_CONTROLLERS_H
#define FA__RIG_INNER(r) (&flexarm_inner)
#else
#define FA__RIG_INNER(r) ((r)->cfg.inner)
#endif
#define FA__RX_CHUNK 64
#define FA__RX_MAX_PER_POLL 512   /* bound the work of one poll so a flood cannot starve the periods */

fa_real fa_rig_counts_to_rad(const fa_rig *rig, int32_t counts)
{
    return (fa_real)counts * (FA__TWO_PI / (fa_real)rig->cfg.counts_per_rev);
}

/* ---- output -------------------------------------------------------------------------- */

static void rig_queue_bytes(fa_rig *r, const uint8_t *p, size_t n)
{
    size_t tail, first;
    if (n > FA_RIG_TX_QUEUE - r->tx_len) { r->count.tx_dropped++; return; }  /* whole frames only */
    tail = (r->tx_head + r->tx_len) % FA_RIG_TX_QUEUE;
    first = FA_RIG_TX_QUEUE - tail < n ? FA_RIG_TX_QUEUE - tail : n;
    memcpy(r->tx + tail, p, first);
    memcpy(r->tx, p + first, n - first);
    r->tx_len += n;
}

/* Encode straight into the queue when the longest frame fits there in one piece (the
 * usual case: the queue is nearly empty between periods); otherwise through a buffer. */
static void rig_send(fa_rig *r, fa_msg *m)
{
    uint8_t f[FA_PROTO_MAX_FRAME];
    size_t n, tail = (r->tx_head + r->tx_len) % FA_RIG_TX_QUEUE;
    m->seq = r->tx_seq;
    if (FA_RIG_TX_QUEUE - r->tx_len >= FA_PROTO_MAX_FRAME && FA_RIG_TX_QUEUE - tail >= FA_PROTO_MAX_FRAME) {
        n = fa_proto_encode(m, r->tx + tail, FA_PROTO_MAX_FRAME);
        if (n == 0) return;   /* cannot happen for messages built here */
        r->tx_seq++;
        r->tx_len += n;
        return;
    }
    n = fa_proto_encode(m, f, sizeof f);
    if (n == 0) return;
    r->tx_seq++;
    rig_queue_bytes(r, f, n);
}

static void rig_flush(fa_rig *r)
{
    while (r->tx_len > 0) {
        size_t chunk = FA_RIG_TX_QUEUE - r->tx_head, w;
        if (chunk > r->tx_len) chunk = r->tx_len;
        w = r->hal.uart_write(r->hal.ctx, r->tx + r->tx_head, chunk);
        if (w > chunk) w = chunk;
        r->tx_head = (r->tx_head + w) % FA_RIG_TX_QUEUE;
        r->tx_len -= w;
        if (w < chunk) break;   /* UART busy: the rest goes next poll */
    }
}

static void rig_msg(fa_msg *m, uint8_t type)
{
    memset(m, 0, sizeof *m);
    m->type = type;
}

static void rig_send_fault(fa_rig *r, int code, fa_real detail);
static void rig_send_boot_notes(fa_rig *r);

static void rig_send_hello(fa_rig *r)
{
    fa_msg m;
    const fa_rig_config *c = &r->cfg;
    size_t k;
    rig_msg(&m, FA_MSG_HELLO);
    for (k = 0; k + 1 < FA_PROTO_NAME_LEN && c->name[k] != '\0'; k++) m.u.hello.name[k] = c->name[k];
    m.u.hello.sensors = c->sensors;
    m.u.hello.n_intermediate = (uint8_t)c->n_intermediate;
    m.u.hello.modes = (uint8_t)((1u << FA_MODE_CURRENT) | (c->inner ? (1u << FA_MODE_INNER) : 0u));
    m.u.hello.counts_per_rev = c->counts_per_rev;
    m.u.hello.current_limit = (float)c->current_limit;
    m.u.hello.angle_limit = (float)c->angle_limit;
    m.u.hello.min_period_us = c->min_period_us;
    m.u.hello.max_period_us = c->max_period_us;
    m.u.hello.watchdog_us = c->watchdog_us;
    m.u.hello.design_hash = r->design_hash;
    for (k = 0; k < FA_DESIGN_BLOCKS; k++) m.u.hello.block_hash[k] = r->block_hash[k];
    m.u.hello.baud = c->baud;
    m.u.hello.clock = c->clock_source;
    m.u.hello.design_flags = r->design_flags;
    for (k = 0; c->design_name && k + 1 < FA_PROTO_DESIGN_NAME_LEN && c->design_name[k] != '\0'; k++)
        m.u.hello.design_name[k] = c->design_name[k];
    rig_send(r, &m);
    if (r->config_fault) rig_send_fault(r, FA_FAULT_CONFIG, r->config_detail);
    rig_send_boot_notes(r);   /* CLOCK on the fallback clock, RIG_STOP after a CPU fault */
}

static void rig_send_status(fa_rig *r)
{
    fa_msg m;
    rig_msg(&m, FA_MSG_STATUS);
    m.u.status.state = (uint8_t)(r->running ? FA_RIG_RUNNING : FA_RIG_IDLE);
    m.u.status.fault = r->estop ? (uint16_t)FA_FAULT_ESTOP : r->fault;
    m.u.status.frames_ok = r->dec.stats.frames_ok;
    m.u.status.frames_dropped = fa_proto_dropped(&r->dec.stats);
    m.u.status.tx_dropped = r->count.tx_dropped;
    rig_send(r, &m);
}

static void rig_send_ack(fa_rig *r, uint8_t type, uint16_t seq, int result)
{
    fa_msg m;
    rig_msg(&m, FA_MSG_ACK);
    m.u.ack.type = type;
    m.u.ack.seq = seq;
    m.u.ack.result = (uint8_t)result;
    rig_send(r, &m);
}

static void rig_send_fault(fa_rig *r, int code, fa_real detail)
{
    fa_msg m;
    rig_msg(&m, FA_MSG_FAULT);
    m.u.fault.code = (uint16_t)code;
    m.u.fault.detail = (float)detail;
    rig_send(r, &m);
}

/* ---- safety -------------------------------------------------------------------------- */

static void rig_enable(fa_rig *r, int on)
{
    if (r->hal.set_enable) r->hal.set_enable(r->hal.ctx, on);
}

/* The power goes first: drive enable off, then the current to 0. */
static void rig_zero_current(fa_rig *r)
{
    rig_enable(r, 0);
    r->hal.set_current(r->hal.ctx, FA_R(0.0));
    r->applied_current = FA_R(0.0);
    r->next_current = FA_R(0.0);
}

static int rig_latched(const fa_rig *r) { return r->fault != FA_FAULT_NONE || r->estop || r->estop_input; }

static void rig_send_stop(fa_rig *r, int reason, int code, fa_real detail, uint32_t where);

/* Zero the current now and latch the first fault; later ones are not reported. */
static void rig_latch(fa_rig *r, int code, fa_real detail)
{
    rig_zero_current(r);
    if (r->fault != FA_FAULT_NONE) return;
    r->fault = (uint16_t)code;
    rig_send_fault(r, code, detail);
    if (r->running) rig_send_stop(r, FA_STOP_FAULT, code, detail, r->index);
}

void fa_rig_estop(fa_rig *rig)
{
    rig_zero_current(rig);
    if (rig->estop) return;
    rig->estop = 1;
    rig_send_fault(rig, FA_FAULT_ESTOP, FA_R(0.0));
}

/* ---- rig-side stops and the clock ---------------------------------------------------- */

static void rig_send_stop(fa_rig *r, int reason, int code, fa_real detail, uint32_t where)
{
    fa_msg m;
    rig_msg(&m, FA_MSG_RIG_STOP);
    m.u.rig_stop.reason = (uint8_t)reason;
    m.u.rig_stop.code = (uint16_t)code;
    m.u.rig_stop.detail = (float)detail;
    m.u.rig_stop.where = where;
    rig_send(r, &m);
}

static void rig_send_clock(fa_rig *r)
{
    fa_msg m;
    rig_msg(&m, FA_MSG_CLOCK);
    m.u.clock.source = FA_CLOCK_HSI;
    m.u.clock.event = r->clock_event;
    m.u.clock.sysclk_hz = r->clock_hz;
    rig_send(r, &m);
}

static void rig_send_boot_notes(fa_rig *r)
{
    if (r->clock_fallback) rig_send_clock(r);
    if (r->cpu_fault) rig_send_stop(r, FA_STOP_CPU_FAULT, r->cpu_fault, FA_R(0.0), r->cpu_fault_pc);
}

void fa_rig_estop_input(fa_rig *rig, int active)
{
    rig->estop_input = active != 0;
    if (!active) return;
    rig_zero_current(rig);
    if (rig->estop) return;
    rig->estop = 1;
    rig_send_stop(rig, FA_STOP_LOCAL_ESTOP, FA_FAULT_ESTOP, FA_R(0.0), rig->index);
    rig_send_fault(rig, FA_FAULT_ESTOP, FA_R(0.0));
}

void fa_rig_clock_fallback(fa_rig *rig, uint32_t sysclk_hz, int event)
{
    int stop = rig->running;
    if (stop) rig_zero_current(rig);
    rig->clock_fallback = 1;
    rig->clock_event = (uint8_t)event;
    rig->clock_hz = sysclk_hz;
    if (stop && rig->fault == FA_FAULT_NONE) {
        rig->fault = FA_FAULT_CLOCK;
        rig_send_fault(rig, FA_FAULT_CLOCK, (fa_real)sysclk_hz);
    }
    rig_send_clock(rig);
    if (stop) rig_send_stop(rig, FA_STOP_CLOCK, FA_FAULT_CLOCK, (fa_real)sysclk_hz, rig->index);
}

void fa_rig_cpu_fault_report(fa_rig *rig, int exception, uint32_t pc)
{
    rig->cpu_fault = (uint16_t)exception;
    rig->cpu_fault_pc = pc;
    if (exception) rig_send_stop(rig, FA_STOP_CPU_FAULT, exception, FA_R(0.0), pc);
}

/* ---- received messages --------------------------------------------------------------- */

static void rig_on_start(fa_rig *r, const fa_msg *m)
{
    const fa_msg_start *s = &m->u.start;
    uint32_t now;
    if (r->config_fault) {   /* built for another arm: the reason, then the refusal */
        rig_send_fault(r, FA_FAULT_CONFIG, r->config_detail);
        rig_send_ack(r, m->type, m->seq, FA_FAULT_CONFIG);
        return;
    }
    if (rig_latched(r)) {
        if (r->estop_input) rig_send_stop(r, FA_STOP_LOCAL_ESTOP, FA_FAULT_ESTOP, FA_R(0.0), r->index);   /* why */
        rig_send_ack(r, m->type, m->seq, FA_FAULT_LATCHED);
        return;
    }
    if (s->design_hash != 0u && s->design_hash != r->design_hash) {   /* another design than the host's */
        rig_send_ack(r, m->type, m->seq, FA_FAULT_DESIGN);
        return;
    }
    if (r->running || s->period_us < r->cfg.min_period_us || s->period_us > r->cfg.max_period_us ||
        !(s->mode == FA_MODE_CURRENT || (s->mode == FA_MODE_INNER && r->cfg.inner))) {
        rig_send_ack(r, m->type, m->seq, FA_FAULT_BAD_START);
        return;
    }
    now = r->hal.micros(r->hal.ctx);
    r->running = 1;
    r->mode = s->mode;
    r->period_us = s->period_us;
    r->watchdog_us = s->watchdog_us ? s->watchdog_us : r->cfg.watchdog_us;
    r->next_tick_us = now;   /* first period at once */
    r->last_cmd_us = now;    /* the first COMMAND is due within one watchdog time */
    r->index = 0;
    r->have_cmd = r->cmd_fresh = r->cmd_gap = r->inner_started = r->overrun = r->have_sample = 0;
    r->cmd_value = FA_R(0.0);
    r->cpu_fault = 0;        /* reported until a session starts */
    rig_zero_current(r);
    rig_enable(r, 1);        /* the drive on, at 0 A */
    rig_send_ack(r, m->type, m->seq, FA_FAULT_NONE);
}

static void rig_on_stop(fa_rig *r, const fa_msg *m)
{
    rig_zero_current(r);
    r->running = 0;
    r->fault = FA_FAULT_NONE;
    r->estop = 0;
    rig_send_ack(r, m->type, m->seq, FA_FAULT_NONE);
}

static void rig_on_command(fa_rig *r, const fa_msg *m)
{
    fa_real v = (fa_real)m->u.command.value;
    if (!r->running || rig_latched(r)) { r->count.ignored++; return; }
    if (r->have_cmd && m->seq == r->cmd_seq) {
        /* the host sent its COMMAND again: it lost the SAMPLE, or this COMMAND's first copy
         * reached the rig after all.  Nothing changes; the host gets the latest SAMPLE again
         * (in lockstep pacing no period runs: the driver counts accepted COMMANDs) */
        r->count.cmd_repeats++;
        if (r->have_sample) {
            fa_msg again = r->last_sample;
            rig_send(r, &again);
        }
        return;
    }
    if (m->u.command.mode != r->mode || !fa__is_finite(v)) { rig_latch(r, FA_FAULT_BAD_COMMAND, v); return; }
    if (r->mode == FA_MODE_INNER && FA__FABS(v) > r->cfg.angle_limit) {
        rig_latch(r, FA_FAULT_ANGLE_LIMIT, v);
        return;
    }
    if (r->have_cmd && m->seq != (uint16_t)(r->cmd_seq + 1u)) { r->count.cmd_seq_gaps++; r->cmd_gap = 1; }
    r->cmd_value = v;
    r->cmd_seq = m->seq;
    r->have_cmd = 1;
    r->cmd_fresh = 1;
    r->last_cmd_us = r->hal.micros(r->hal.ctx);
    r->count.commands++;
}

static void rig_handle(fa_rig *r, const fa_msg *m)
{
    switch (m->type) {
    case FA_MSG_HELLO_REQ: rig_send_hello(r); break;   /* and FAULT CONFIG after it, if any */
    case FA_MSG_STATUS_REQ: rig_send_status(r); break;
    case FA_MSG_START: rig_on_start(r, m); break;
    case FA_MSG_STOP: rig_on_stop(r, m); break;
    case FA_MSG_ESTOP: fa_rig_estop(r); break;
    case FA_MSG_COMMAND: rig_on_command(r, m); break;
    default: r->count.ignored++; break;   /* rig-to-host messages echoed back, etc. */
    }
}

/* ---- the period ---------------------------------------------------------------------- */

void fa_rig_step_period(fa_rig *rig)
{
    fa_rig *r = rig;
    fa_real tip = FA_R(0.0), inter[FA_PROTO_MAX_INTER], theta_m, i_meas, next = FA_R(0.0);
    fa_real masses[FA_PROTO_MAX_INTER + 1];
    int32_t counts;
    int k, n_inter = r->cfg.n_intermediate, sensor_bad;
    uint32_t now;
    uint16_t status;
    fa_msg *m = &r->last_sample;   /* built in place: kept for a repeated COMMAND */
    if (!r->running) return;

    /* 1. apply: in current mode the latest COMMAND (the host's computation is the delay);
     *    in inner mode the current the loop chose at the previous tick */
    if (!rig_latched(r) && r->mode == FA_MODE_CURRENT) {
        fa_real i = r->have_cmd ? r->cmd_value : FA_R(0.0);
        if (FA__FABS(i) > r->cfg.current_limit) rig_latch(r, FA_FAULT_CURRENT_LIMIT, i);
        else r->next_current = i;
    }
    if (rig_latched(r)) rig_zero_current(r);
    else {
        r->hal.set_current(r->hal.ctx, r->next_current);
        r->applied_current = r->next_current;
    }

    /* 2. the sampling instant */
    now = r->hal.micros(r->hal.ctx);
    counts = r->hal.read_encoder(r->hal.ctx);
    for (k = 0; k < FA_PROTO_MAX_INTER; k++) inter[k] = FA_R(0.0);
    sensor_bad = r->hal.read_sensors(r->hal.ctx, &tip, inter, n_inter) != 0;
    if (!fa__is_finite(tip)) sensor_bad = 1;   /* a NaN reading is a failed one */
    for (k = 0; k < n_inter; k++)
        if (!fa__is_finite(inter[k])) sensor_bad = 1;
    i_meas = r->hal.read_current(r->hal.ctx);
    theta_m = fa_rig_counts_to_rad(r, counts);

    /* 3. angle limit and watchdog */
    if (!rig_latched(r)) {
        /* a signed modulo-2^32 difference: a clock that steps back a little reads as a
         * negative gap, not as 4295 s (watchdogs are below 2^31 µs) */
        int32_t since_cmd = (int32_t)(now - r->last_cmd_us);
        if (sensor_bad) rig_latch(r, FA_FAULT_SENSOR, FA_R(0.0));
        else if (FA__FABS(theta_m) > r->cfg.angle_limit) rig_latch(r, FA_FAULT_ANGLE_LIMIT, theta_m);
        else if (since_cmd > (int32_t)r->watchdog_us) rig_latch(r, FA_FAULT_WATCHDOG, (fa_real)since_cmd);
    }

    /* 4. inner mode: the current for the next tick */
    if (!rig_latched(r) && r->mode == FA_MODE_INNER) {
        if (r->have_cmd) {
            const fa_real *mp = NULL;
            if (r->cfg.sensors & FA_SENSOR_TIP) {
                for (k = 0; k < n_inter; k++) masses[k] = inter[k];
                masses[n_inter] = tip;   /* θ1..θn, θn the tip */
                mp = masses;
            }
            if (!r->inner_started) {
                fa_inner_loop_reset(FA__RIG_INNER(r), &r->inner_state, theta_m);
                r->inner_started = 1;
            }
            next = fa_inner_loop_step(FA__RIG_INNER(r), &r->inner_state, r->cmd_value, theta_m, mp);
        }
        if (!fa__is_finite(next) || FA__FABS(next) > r->cfg.current_limit) rig_latch(r, FA_FAULT_CURRENT_LIMIT, next);
        else r->next_current = next;
    }

    /* 5. report */
    status = FA_STATUS_RUNNING;
    if (r->fault != FA_FAULT_NONE) status |= FA_STATUS_FAULT;
    if (r->estop) status |= FA_STATUS_ESTOP;
    if (!r->cmd_fresh) status |= FA_STATUS_CMD_STALE;
    if (sensor_bad) status |= FA_STATUS_SENSOR_BAD;
    if (r->overrun) status |= FA_STATUS_OVERRUN;
    if (r->cmd_gap) status |= FA_STATUS_CMD_GAP;
    r->cmd_fresh = r->cmd_gap = r->overrun = 0;

    m->type = FA_MSG_SAMPLE;   /* every field of the SAMPLE is set below; nothing else is read */
    m->u.sample.index = r->index++;
    m->u.sample.t_us = now;
    m->u.sample.encoder = counts;
    m->u.sample.tip = (float)tip;
    m->u.sample.current = (float)i_meas;
    m->u.sample.current_cmd = (float)r->applied_current;
    m->u.sample.status = status;
    m->u.sample.cmd_seq = r->cmd_seq;
    m->u.sample.n_inter = (uint8_t)n_inter;
    for (k = 0; k < n_inter; k++) m->u.sample.inter[k] = (float)inter[k];
    rig_send(r, m);
    r->have_sample = 1;
    r->count.samples++;
}

/* ---- main loop ----------------------------------------------------------------------- */

void fa_rig_poll(fa_rig *rig)
{
    uint8_t buf[FA__RX_CHUNK];
    size_t total = 0, n, k, used;
    fa_msg m;
    while (total < FA__RX_MAX_PER_POLL && (n = rig->hal.uart_read(rig->hal.ctx, buf, sizeof buf)) > 0) {
        if (n > sizeof buf) n = sizeof buf;
        for (k = 0; k < n; k += used)
            if (fa_proto_decoder_feed(&rig->dec, buf + k, n - k, &used, &m)) rig_handle(rig, &m);
        total += n;
    }
    if (rig->running && !rig->cfg.lockstep) {
        uint32_t now = rig->hal.micros(rig->hal.ctx);
        uint32_t late = now - rig->next_tick_us;
        if (late < 0x80000000u) {   /* the tick is due (modulo-2^32 comparison) */
            if (late >= rig->period_us) {   /* a period was lost: resynchronise, don't burst */
                rig->count.overruns++;
                rig->overrun = 1;
                rig->next_tick_us = now;
            }
            rig->next_tick_us += rig->period_us;
            fa_rig_step_period(rig);
        }
    }
    rig_flush(rig);
}

/* ---- set-up -------------------------------------------------------------------------- */

static int rig_config_ok(const fa_rig_config *c, const fa_rig_hal *h)
{
    if (!c || !h || !c->name) return 0;
    if (!h->micros || !h->read_encoder || !h->read_sensors || !h->read_current || !h->set_current ||
        !h->uart_read || !h->uart_write)
        return 0;
    if (c->n_intermediate < 0 || c->n_intermediate > FA_PROTO_MAX_INTER || c->counts_per_rev == 0) return 0;
    if (!(c->current_limit > FA_R(0.0)) || !fa__is_finite(c->current_limit)) return 0;
    if (!(c->angle_limit > FA_R(0.0)) || !fa__is_finite(c->angle_limit)) return 0;
    if (c->min_period_us == 0 || c->min_period_us > c->max_period_us || c->watchdog_us == 0) return 0;
#ifdef FLEXARM_CONTROLLERS_H
    /* the period steps the header's inner loop (FA__RIG_INNER): cfg.inner must be it */
    if (c->inner && memcmp(c->inner, &flexarm_inner, sizeof flexarm_inner) != 0) return 0;
#endif
    return 1;
}

/* The inner loop against the sensors: decoupling needs every mass angle, the intermediate
 * sensors and the tip.  Returns the masses the loop is for when they differ, else 0. */
static int rig_inner_mismatch(const fa_rig_config *c)
{
    const fa_inner_coeffs *in = c->inner;
    if (!in || in->decoupling == FA_DECOUPLE_NONE || in->n_masses <= 0) return 0;
    if ((c->sensors & FA_SENSOR_TIP) && in->n_masses == c->n_intermediate + 1) return 0;
    return in->n_masses;
}

/* The design's identity (flexarm/design_hash.h).  An image built with its config's emitted
 * header reports the block hashes the host computed when it emitted them (the header's
 * FLEXARM_DESIGN_BLOCK_HASH_*); otherwise they are computed from cfg.inner here. */
static void rig_design_identity(fa_rig *r)
{
    const fa_rig_config *c = &r->cfg;
    uint8_t modes = (uint8_t)((1u << FA_MODE_CURRENT) | (c->inner ? (1u << FA_MODE_INNER) : 0u));
    fa_design_hash_inner(c->inner, r->block_hash);
    r->design_flags = fa_design_flags(c->inner);
#if defined(FLEXARM_CONTROLLERS_H) && defined(FLEXARM_DESIGN_BLOCK_HASH_INNER)
    if (c->inner) {
        r->block_hash[FA_DESIGN_BLOCK_INNER] = FLEXARM_DESIGN_BLOCK_HASH_INNER;
        r->block_hash[FA_DESIGN_BLOCK_COULOMB] = FLEXARM_DESIGN_BLOCK_HASH_COULOMB;
        r->block_hash[FA_DESIGN_BLOCK_DECOUPLING] = FLEXARM_DESIGN_BLOCK_HASH_DECOUPLING;
        r->block_hash[FA_DESIGN_BLOCK_CLAMP] = FLEXARM_DESIGN_BLOCK_HASH_CLAMP;
    }
    if (!r->cfg.design_name) r->cfg.design_name = FLEXARM_DESIGN_NAME;
#endif
    r->block_hash[FA_DESIGN_BLOCK_RIG] =
        fa_design_hash_rig(c->sensors, (uint8_t)c->n_intermediate, modes, c->counts_per_rev, (float)c->current_limit,
                           (float)c->angle_limit, c->min_period_us, c->max_period_us, c->watchdog_us);
    r->block_hash[FA_DESIGN_BLOCK_LINK] = fa_design_hash_link(FA_PROTO_VERSION, c->baud);
    r->design_hash = fa_design_hash_total(r->block_hash);
}

int fa_rig_init(fa_rig *rig, const fa_rig_config *cfg, const fa_rig_hal *hal)
{
    static const uint8_t flush = 0x00;   /* ends whatever partial frame the host holds */
    if (!rig_config_ok(cfg, hal)) return FA_EINVAL;
    memset(rig, 0, sizeof *rig);
    rig->cfg = *cfg;
    rig->hal = *hal;
    fa_proto_decoder_init(&rig->dec);
    rig_zero_current(rig);
    rig->config_detail = (fa_real)rig_inner_mismatch(cfg);
    rig_design_identity(rig);
    rig->config_fault = rig->config_detail != FA_R(0.0);
    rig_queue_bytes(rig, &flush, 1);
    rig_send_hello(rig);   /* with FAULT CONFIG after it when the inner loop is for another arm */
    return FA_OK;
}

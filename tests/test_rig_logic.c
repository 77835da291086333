/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_rig_logic.c - the portable rig logic (firmware/common/rig.c) against a mock HAL:
 * a simulated clock, a motor plant integrated exactly between polls, and byte queues
 * standing in for the UART.  The host side uses the protocol header's own decoder. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "flexarm/inner.h"
#include "flexarm/protocol.h"
#include "rig.h"
#include "rig_clock.h"
#include "rig_encoder.h"
#include "rig_estop.h"

#define CPR (1L << 24)          /* fine encoder: quantisation 3.7e-7 rad */
#define POLL_US 100u            /* main-loop poll interval of the mock */
#define MAX_MSGS 4096

/* motor of the paper's inner loop (docs/paper-numbers.md: K/J, V/J from eq. 64) */
#define KJ 394.8715
#define VJ 2.209641

typedef struct {
    uint32_t t_us;
    double theta, omega;        /* motor angle [rad], speed [rad/s] */
    double i_set;               /* current the drive was last told [A] */
    uint32_t i_set_t;           /* when it last changed */
    double max_abs_i;
    long set_calls;
    int sensor_fail;
    double tip_scale;           /* tip = tip_scale * theta, intermediates = k/10 * theta */

    uint8_t to_rig[1 << 16];
    size_t to_rig_len, to_rig_pos;
    size_t write_limit;         /* bytes the UART accepts per write (0 = all) */

    int enable;                 /* the drive enable line (set_enable) */
    long enable_calls;
    int live_at_report;         /* a FAULT or RIG_STOP left the rig with the enable on or a current */
    int on_without_enable;      /* a non-zero current was commanded with the enable off */
    int enc16;                  /* the encoder is a 16-bit counter extended by rig_encoder.h */
    fa_enc16 e16;

    fa_proto_decoder host;      /* host side */
    fa_msg msgs[MAX_MSGS];
    uint32_t msg_t[MAX_MSGS];   /* mock time each message arrived */
    int n_msgs;
    uint16_t host_seq;
} mock;

static uint32_t m_micros(void *c) { return ((mock *)c)->t_us; }
static int32_t m_counts(const mock *m) { return (int32_t)lround(m->theta * (double)CPR / (2.0 * M_PI)); }
static int32_t m_encoder(void *c)
{
    mock *m = (mock *)c;
    if (m->enc16) return fa_enc16_update(&m->e16, (uint16_t)(uint32_t)m_counts(m));   /* the 16-bit TIM4 count */
    return m_counts(m);
}
static void m_set_enable(void *c, int on)
{
    mock *m = (mock *)c;
    m->enable = on;
    m->enable_calls++;
}
static int m_sensors(void *c, fa_real *tip, fa_real *inter, int n)
{
    mock *m = (mock *)c;
    int k;
    *tip = (fa_real)(m->tip_scale * m->theta);
    for (k = 0; k < n; k++) inter[k] = (fa_real)(0.1 * (k + 1) * m->theta);
    return m->sensor_fail;
}
static fa_real m_current(void *c) { return (fa_real)(((mock *)c)->i_set * 0.99); }
static void m_set_current(void *c, fa_real a)
{
    mock *m = (mock *)c;
    if (a != m->i_set) m->i_set_t = m->t_us;
    m->i_set = a;
    m->set_calls++;
    if (a != 0 && !m->enable) m->on_without_enable = 1;
    if (fabs(a) > m->max_abs_i) m->max_abs_i = fabs(a);
}
static size_t m_read(void *c, uint8_t *buf, size_t cap)
{
    mock *m = (mock *)c;
    size_t n = m->to_rig_len - m->to_rig_pos;
    if (n > cap) n = cap;
    memcpy(buf, m->to_rig + m->to_rig_pos, n);
    m->to_rig_pos += n;
    return n;
}
static size_t m_write(void *c, const uint8_t *buf, size_t n)
{
    mock *m = (mock *)c;
    size_t k;
    if (m->write_limit && n > m->write_limit) n = m->write_limit;
    for (k = 0; k < n; k++) {
        fa_msg out;
        if (fa_proto_decoder_push(&m->host, buf[k], &out) && m->n_msgs < MAX_MSGS) {
            if ((out.type == FA_MSG_FAULT || out.type == FA_MSG_RIG_STOP) && (m->enable || m->i_set != 0.0))
                m->live_at_report = 1;
            m->msg_t[m->n_msgs] = m->t_us;
            m->msgs[m->n_msgs++] = out;
        }
    }
    return n;
}

static fa_rig_hal mock_hal(mock *m)
{
    fa_rig_hal h;
    h.ctx = m;
    h.micros = m_micros;
    h.read_encoder = m_encoder;
    h.read_sensors = m_sensors;
    h.read_current = m_current;
    h.set_current = m_set_current;
    h.uart_read = m_read;
    h.uart_write = m_write;
    h.set_enable = m_set_enable;
    return h;
}

static void mock_init(mock *m)
{
    memset(m, 0, sizeof *m);
    m->t_us = 5000000u;   /* not zero: the rig must only use differences */
    m->tip_scale = 0.9;
    fa_proto_decoder_init(&m->host);
}

/* the motor K/J / (s (s + V/J)) under a current held over dt, integrated exactly */
static void plant_advance(mock *m, double dt)
{
    double e = exp(-VJ * dt), w_inf = KJ * m->i_set / VJ;
    m->theta += w_inf * dt + (m->omega - w_inf) * (1.0 - e) / VJ;
    m->omega = w_inf + (m->omega - w_inf) * e;
}

static void host_send_bytes(mock *m, const uint8_t *p, size_t n)
{
    ck_assert_uint_le(m->to_rig_len + n, sizeof m->to_rig);
    memcpy(m->to_rig + m->to_rig_len, p, n);
    m->to_rig_len += n;
}

static void host_send(mock *m, fa_msg *msg)
{
    uint8_t f[FA_PROTO_MAX_FRAME];
    size_t n;
    msg->seq = m->host_seq++;
    n = fa_proto_encode(msg, f, sizeof f);
    ck_assert_uint_gt(n, 0);
    host_send_bytes(m, f, n);
}

static fa_msg msg0(uint8_t type)
{
    fa_msg x;
    memset(&x, 0, sizeof x);
    x.type = type;
    return x;
}

static void send_start(mock *m, uint32_t period, int mode, uint32_t watchdog)
{
    fa_msg x = msg0(FA_MSG_START);
    x.u.start.period_us = period;
    x.u.start.mode = (uint8_t)mode;
    x.u.start.watchdog_us = watchdog;
    host_send(m, &x);
}

static void send_cmd(mock *m, int mode, float v)
{
    fa_msg x = msg0(FA_MSG_COMMAND);
    x.u.command.mode = (uint8_t)mode;
    x.u.command.value = v;
    host_send(m, &x);
}

static void send_simple(mock *m, uint8_t type)
{
    fa_msg x = msg0(type);
    host_send(m, &x);
}

/* advance the mock by us microseconds, polling the rig every POLL_US */
static void run(fa_rig *r, mock *m, uint32_t us)
{
    uint32_t t;
    for (t = 0; t < us; t += POLL_US) {
        plant_advance(m, POLL_US * 1e-6);
        m->t_us += POLL_US;
        fa_rig_poll(r);
    }
}

static int count_type(const mock *m, int from, uint8_t type)
{
    int k, n = 0;
    for (k = from; k < m->n_msgs; k++) n += m->msgs[k].type == type;
    return n;
}

static int find_type(const mock *m, int from, uint8_t type)
{
    int k;
    for (k = from; k < m->n_msgs; k++)
        if (m->msgs[k].type == type) return k;
    return -1;
}

static fa_rig_config base_config(void)
{
    fa_rig_config c;
    memset(&c, 0, sizeof c);
    c.name = "mock-rig";
    c.sensors = FA_SENSOR_ENCODER | FA_SENSOR_TIP | FA_SENSOR_CURRENT;
    c.n_intermediate = 0;
    c.counts_per_rev = (uint32_t)CPR;
    c.current_limit = FA_R(5.0);
    c.angle_limit = FA_R(1.5);
    c.min_period_us = 1000;
    c.max_period_us = 20000;
    c.watchdog_us = 10000;
    return c;
}

static mock M;   /* large: keep it off the stack */
static fa_rig R;

static void boot(const fa_rig_config *c)
{
    fa_rig_hal h;
    mock_init(&M);
    h = mock_hal(&M);
    ck_assert_int_eq(fa_rig_init(&R, c, &h), FA_OK);
    ck_assert_int_eq(M.i_set, 0.0);
    ck_assert_int_ge(M.set_calls, 1);
}

/* ---- tests --------------------------------------------------------------------------- */

START_TEST(test_init_rejects_bad_config)
{
    fa_rig_config c = base_config();
    fa_rig_hal h;
    mock_init(&M);
    h = mock_hal(&M);
    c.counts_per_rev = 0;
    ck_assert_int_eq(fa_rig_init(&R, &c, &h), FA_EINVAL);
    c = base_config(); c.n_intermediate = FA_PROTO_MAX_INTER + 1;
    ck_assert_int_eq(fa_rig_init(&R, &c, &h), FA_EINVAL);
    c = base_config(); c.current_limit = FA_R(0.0);
    ck_assert_int_eq(fa_rig_init(&R, &c, &h), FA_EINVAL);
    c = base_config(); c.min_period_us = 5000; c.max_period_us = 4000;
    ck_assert_int_eq(fa_rig_init(&R, &c, &h), FA_EINVAL);
    c = base_config(); h.uart_write = NULL;
    ck_assert_int_eq(fa_rig_init(&R, &c, &h), FA_EINVAL);
    h = mock_hal(&M);
    ck_assert_int_eq(fa_rig_init(&R, &c, &h), FA_OK);
}
END_TEST

START_TEST(test_handshake)
{
    fa_rig_config c = base_config();
    const fa_msg_hello *h;
    int k;
    c.n_intermediate = 2;
    c.sensors |= FA_SENSOR_INTERMEDIATE;
    boot(&c);
    run(&R, &M, 1000);
    ck_assert_int_eq(M.n_msgs, 1);                          /* HELLO on boot, unasked */
    ck_assert_uint_eq(M.msgs[0].type, FA_MSG_HELLO);
    ck_assert_uint_eq(fa_proto_dropped(&M.host.stats), 0);  /* the leading 0x00 is not an error */
    h = &M.msgs[0].u.hello;
    ck_assert_str_eq(h->name, "mock-rig");
    ck_assert_uint_eq(h->sensors, c.sensors);
    ck_assert_uint_eq(h->n_intermediate, 2);
    ck_assert_uint_eq(h->modes, 1u << FA_MODE_CURRENT);     /* no inner coefficients */
    ck_assert_uint_eq(h->counts_per_rev, (uint32_t)CPR);
    ck_assert_float_eq(h->current_limit, 5.0f);
    ck_assert_float_eq(h->angle_limit, 1.5f);
    ck_assert_uint_eq(h->min_period_us, 1000);
    ck_assert_uint_eq(h->max_period_us, 20000);
    ck_assert_uint_eq(h->watchdog_us, 10000);
    /* on request, again; STATUS reports the frames seen */
    send_simple(&M, FA_MSG_HELLO_REQ);
    send_simple(&M, FA_MSG_STATUS_REQ);
    run(&R, &M, 1000);
    ck_assert_int_eq(M.n_msgs, 3);
    ck_assert_uint_eq(M.msgs[1].type, FA_MSG_HELLO);
    ck_assert_uint_eq(M.msgs[2].type, FA_MSG_STATUS);
    ck_assert_uint_eq(M.msgs[2].u.status.state, FA_RIG_IDLE);
    ck_assert_uint_eq(M.msgs[2].u.status.frames_ok, 2);
    ck_assert_uint_eq(M.msgs[2].u.status.frames_dropped, 0);
    /* the rig numbers its frames */
    for (k = 0; k < 3; k++) ck_assert_uint_eq(M.msgs[k].seq, k);
    /* idle: no samples, current untouched at zero */
    ck_assert_int_eq(count_type(&M, 0, FA_MSG_SAMPLE), 0);
    ck_assert(M.i_set == 0.0);
}
END_TEST

START_TEST(test_start_command_sample)
{
    fa_rig_config c = base_config();
    int k, first, n_samples = 0, last_seen = 0;
    uint32_t t_start;
    boot(&c);
    run(&R, &M, 500);
    /* refused STARTs: period out of range, inner mode without coefficients */
    send_start(&M, 500, FA_MODE_CURRENT, 0);
    send_start(&M, 3000, FA_MODE_INNER, 0);
    run(&R, &M, 500);
    ck_assert_int_eq(M.n_msgs, 3);
    ck_assert_uint_eq(M.msgs[1].u.ack.result, FA_FAULT_BAD_START);
    ck_assert_uint_eq(M.msgs[2].u.ack.result, FA_FAULT_BAD_START);
    ck_assert_uint_eq(M.msgs[2].u.ack.seq, 1);
    /* accepted */
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    first = M.n_msgs;
    t_start = M.t_us + POLL_US;
    /* host loop: answer every SAMPLE k with a COMMAND of value 0.1 (k + 1) A */
    while (n_samples < 20) {
        run(&R, &M, POLL_US);
        for (k = last_seen; k < M.n_msgs; k++)
            if (M.msgs[k].type == FA_MSG_SAMPLE) {
                send_cmd(&M, FA_MODE_CURRENT, 0.1f * (float)(M.msgs[k].u.sample.index + 1));
                n_samples++;
            }
        last_seen = M.n_msgs;
    }
    ck_assert_uint_eq(M.msgs[first].type, FA_MSG_ACK);
    ck_assert_uint_eq(M.msgs[first].u.ack.type, FA_MSG_START);
    ck_assert_uint_eq(M.msgs[first].u.ack.result, FA_FAULT_NONE);
    for (k = first + 1, n_samples = 0; k < M.n_msgs; k++) {
        const fa_msg_sample *s = &M.msgs[k].u.sample;
        ck_assert_uint_eq(M.msgs[k].type, FA_MSG_SAMPLE);
        ck_assert_uint_eq(s->index, (uint32_t)n_samples);
        ck_assert_uint_eq(s->t_us, t_start + 3000u * s->index);      /* exactly periodic */
        ck_assert(s->status & FA_STATUS_RUNNING);
        ck_assert(!(s->status & (FA_STATUS_FAULT | FA_STATUS_ESTOP | FA_STATUS_CMD_GAP)));
        if (s->index == 0) {
            ck_assert(s->current_cmd == 0.0f);
        } else {
            /* the answer to SAMPLE k-1 is applied at tick k: one period of delay */
            ck_assert_float_eq_tol(s->current_cmd, 0.1f * (float)s->index, 1e-6);
            ck_assert_uint_eq(s->cmd_seq, (uint16_t)(3 + s->index - 1));
            ck_assert(!(s->status & FA_STATUS_CMD_STALE));
            ck_assert_float_eq_tol(s->current, 0.99f * s->current_cmd, 1e-5);
        }
        n_samples++;
    }
    ck_assert_int_eq(n_samples, 20);
    run(&R, &M, POLL_US);                       /* the rig reads the last answer */
    ck_assert_int_eq(R.count.commands, 20);
    ck_assert_int_eq(R.count.cmd_seq_gaps, 0);
    /* the plant moved forwards, and the encoder reports it */
    ck_assert_int_gt(M.msgs[M.n_msgs - 1].u.sample.encoder, M.msgs[first + 2].u.sample.encoder);
    /* STOP: zero current, ACK, no more samples */
    send_simple(&M, FA_MSG_STOP);
    run(&R, &M, 300);
    k = M.n_msgs;
    ck_assert(M.i_set == 0.0);
    ck_assert_int_ge(find_type(&M, k - 2, FA_MSG_ACK), 0);
    run(&R, &M, 30000);
    ck_assert_int_eq(M.n_msgs, k);
}
END_TEST

/* host loop: a constant command now and in answer to the next n-1 SAMPLEs, then silence;
 * returns the time the rig took the last one */
static uint32_t command_for(int n, float v, uint32_t period, int mode)
{
    int k, last_seen = M.n_msgs, answered = 1;
    uint32_t t_last = M.t_us + POLL_US;
    send_cmd(&M, mode, v);
    while (answered < n) {
        run(&R, &M, POLL_US);
        for (k = last_seen; k < M.n_msgs; k++)
            if (M.msgs[k].type == FA_MSG_SAMPLE && answered < n) {
                send_cmd(&M, mode, v);
                t_last = M.t_us + POLL_US;   /* the rig reads it at the next poll */
                answered++;
            }
        last_seen = M.n_msgs;
    }
    (void)period;
    return t_last;
}

START_TEST(test_watchdog_trips_and_latches_until_stop)
{
    fa_rig_config c = base_config();
    int k, f, after;
    uint32_t t_last, t_trip, t0;
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 10000);
    run(&R, &M, POLL_US);
    t0 = M.t_us;                                   /* tick 0 */
    t_last = command_for(5, 1.0f, 3000, FA_MODE_CURRENT);
    ck_assert_int_eq(count_type(&M, 0, FA_MSG_FAULT), 0);
    run(&R, &M, 30000);
    f = find_type(&M, 0, FA_MSG_FAULT);
    ck_assert_int_ge(f, 0);
    ck_assert_uint_eq(M.msgs[f].u.fault.code, FA_FAULT_WATCHDOG);
    /* trips at the first tick more than 10 ms after the last COMMAND */
    t_trip = t0 + 3000u * ((t_last + 10000u - t0) / 3000u + 1u);
    ck_assert_uint_eq(M.msg_t[f], t_trip);
    ck_assert_float_eq_tol(M.msgs[f].u.fault.detail, (float)(t_trip - t_last), 0.5);
    ck_assert_int_gt(t_trip - t_last, 10000);
    ck_assert_int_le(t_trip - t_last, 13000);
    ck_assert(M.i_set == 0.0);
    ck_assert_uint_eq(M.i_set_t, t_trip);           /* zeroed at that very tick */
    /* the ticks before had the 1 A applied */
    for (k = 0; k < f; k++)
        if (M.msgs[k].type == FA_MSG_SAMPLE && M.msgs[k].u.sample.index >= 1 && M.msg_t[k] < t_trip)
            ck_assert_float_eq(M.msgs[k].u.sample.current_cmd, 1.0f);
    /* latched: samples go on flagged, COMMANDs change nothing, START is refused */
    after = M.n_msgs;
    send_cmd(&M, FA_MODE_CURRENT, 1.0f);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    run(&R, &M, 20000);
    for (k = after; k < M.n_msgs; k++) {
        if (M.msgs[k].type == FA_MSG_SAMPLE) {
            ck_assert(M.msgs[k].u.sample.status & FA_STATUS_FAULT);
            ck_assert(M.msgs[k].u.sample.current_cmd == 0.0f);
        }
        if (M.msgs[k].type == FA_MSG_ACK) ck_assert_uint_eq(M.msgs[k].u.ack.result, FA_FAULT_LATCHED);
    }
    ck_assert_int_ge(count_type(&M, after, FA_MSG_SAMPLE), 6);
    ck_assert_int_eq(count_type(&M, after, FA_MSG_FAULT), 0);   /* reported once */
    ck_assert(M.max_abs_i <= 1.0);
    ck_assert(M.i_set == 0.0);
    /* STOP clears it; a new session drives current again */
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    run(&R, &M, POLL_US);
    after = M.n_msgs;
    ck_assert_int_eq(count_type(&M, after - 3, FA_MSG_ACK), 2);
    ck_assert_uint_eq(M.msgs[find_type(&M, after - 3, FA_MSG_ACK) + 1].u.ack.result, FA_FAULT_NONE);
    command_for(3, 0.5f, 3000, FA_MODE_CURRENT);
    ck_assert(M.i_set == 0.5);
    ck_assert_int_eq(R.fault, FA_FAULT_NONE);
}
END_TEST

START_TEST(test_current_limit)
{
    fa_rig_config c = base_config();
    int f;
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(3, 4.9f, 3000, FA_MODE_CURRENT);
    run(&R, &M, 3000);
    ck_assert(fabs(M.i_set - 4.9) < 1e-6);
    command_for(1, -5.1f, 3000, FA_MODE_CURRENT);
    run(&R, &M, 3000);
    f = find_type(&M, 0, FA_MSG_FAULT);
    ck_assert_int_ge(f, 0);
    ck_assert_uint_eq(M.msgs[f].u.fault.code, FA_FAULT_CURRENT_LIMIT);
    ck_assert_float_eq_tol(M.msgs[f].u.fault.detail, -5.1f, 1e-6);
    ck_assert(M.i_set == 0.0);
    ck_assert(M.max_abs_i < 4.9 + 1e-6);           /* the over-limit value never reached the drive */
}
END_TEST

START_TEST(test_angle_limit)
{
    fa_rig_config c = base_config();
    int f, k, prev = -1;
    double lim = 0.5;
    c.angle_limit = FA_R(0.5);
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(200, 0.2f, 3000, FA_MODE_CURRENT);   /* accelerates past 0.5 rad */
    f = find_type(&M, 0, FA_MSG_FAULT);
    ck_assert_int_ge(f, 0);
    ck_assert_uint_eq(M.msgs[f].u.fault.code, FA_FAULT_ANGLE_LIMIT);
    ck_assert_float_gt(M.msgs[f].u.fault.detail, lim);
    ck_assert_float_lt(M.msgs[f].u.fault.detail, lim + 0.05);
    ck_assert_uint_eq(M.i_set_t, M.msg_t[f]);
    /* the sample before the fault was within the limit, the one of the fault beyond it */
    for (k = 0; k < f; k++)
        if (M.msgs[k].type == FA_MSG_SAMPLE) prev = k;
    ck_assert_int_ge(prev, 0);
    ck_assert_float_le(fa_rig_counts_to_rad(&R, M.msgs[prev].u.sample.encoder), lim);
    ck_assert_uint_eq(M.msgs[f + 1].type, FA_MSG_RIG_STOP);   /* the rig-side stop, then that period's SAMPLE */
    ck_assert_uint_eq(M.msgs[f + 2].type, FA_MSG_SAMPLE);
    ck_assert_uint_eq(M.msgs[f + 1].u.rig_stop.where, M.msgs[f + 2].u.sample.index);
    ck_assert_float_gt(fa_rig_counts_to_rad(&R, M.msgs[f + 2].u.sample.encoder), lim);
    ck_assert(M.msgs[f + 2].u.sample.status & FA_STATUS_FAULT);
    ck_assert(M.i_set == 0.0);
}
END_TEST

START_TEST(test_estop)
{
    fa_rig_config c = base_config();
    int f, k, after;
    uint32_t t;
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(4, 2.0f, 3000, FA_MODE_CURRENT);
    run(&R, &M, 1000);
    ck_assert(M.i_set == 2.0);
    /* ESTOP mid-period: current zero at the very next poll, not at the next tick */
    send_simple(&M, FA_MSG_ESTOP);
    run(&R, &M, POLL_US);
    t = M.t_us;
    ck_assert(M.i_set == 0.0);
    ck_assert_uint_eq(M.i_set_t, t);
    f = find_type(&M, 0, FA_MSG_FAULT);
    ck_assert_int_ge(f, 0);
    ck_assert_uint_eq(M.msgs[f].u.fault.code, FA_FAULT_ESTOP);
    /* latched: commands ignored, START refused, samples flagged */
    after = M.n_msgs;
    send_cmd(&M, FA_MODE_CURRENT, 2.0f);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    run(&R, &M, 15000);
    ck_assert(M.i_set == 0.0);
    for (k = after; k < M.n_msgs; k++) {
        if (M.msgs[k].type == FA_MSG_SAMPLE) {
            ck_assert(M.msgs[k].u.sample.status & FA_STATUS_ESTOP);
            ck_assert(M.msgs[k].u.sample.current_cmd == 0.0f);
        }
        if (M.msgs[k].type == FA_MSG_ACK) ck_assert_uint_eq(M.msgs[k].u.ack.result, FA_FAULT_LATCHED);
    }
    ck_assert_int_eq(count_type(&M, after, FA_MSG_ACK), 1);
    /* STOP clears; ESTOP while idle latches as well; the rig-side button does the same */
    send_simple(&M, FA_MSG_STOP);
    send_simple(&M, FA_MSG_ESTOP);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    run(&R, &M, 1000);
    ck_assert_uint_eq(M.msgs[M.n_msgs - 1].type, FA_MSG_ACK);
    ck_assert_uint_eq(M.msgs[M.n_msgs - 1].u.ack.result, FA_FAULT_LATCHED);
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    run(&R, &M, POLL_US);
    command_for(2, 1.0f, 3000, FA_MODE_CURRENT);
    ck_assert(M.i_set == 1.0);
    fa_rig_estop(&R);
    ck_assert(M.i_set == 0.0);
    ck_assert(R.estop);
}
END_TEST

/* ---- the drive enable, rig-side stops, the e-stop input, the clock, the encoder ---------- */

START_TEST(test_enable_follows_the_session)
{
    fa_rig_config c = base_config();
    fa_rig_hal h;
    int f;
    boot(&c);
    ck_assert_int_eq(M.enable, 0);
    ck_assert_int_ge(M.enable_calls, 1);                /* dropped at init */
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    run(&R, &M, POLL_US);
    ck_assert_int_eq(M.enable, 1);                      /* on at START, at 0 A */
    ck_assert(M.i_set == 0.0);
    command_for(3, 2.0f, 3000, FA_MODE_CURRENT);
    run(&R, &M, 3000);
    ck_assert(M.i_set == 2.0 && M.enable == 1);
    send_simple(&M, FA_MSG_STOP);                       /* STOP: off */
    run(&R, &M, POLL_US);
    ck_assert(M.i_set == 0.0 && M.enable == 0);
    /* a fault: off before the FAULT leaves, and a RIG_STOP after it with the code and period */
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(3, 9.0f, 3000, FA_MODE_CURRENT);        /* over the 5 A limit */
    run(&R, &M, 6000);
    ck_assert(M.i_set == 0.0 && M.enable == 0);
    f = find_type(&M, 0, FA_MSG_FAULT);
    ck_assert_int_ge(f, 0);
    ck_assert_uint_eq(M.msgs[f].u.fault.code, FA_FAULT_CURRENT_LIMIT);
    ck_assert_uint_eq(M.msgs[f + 1].type, FA_MSG_RIG_STOP);
    ck_assert_uint_eq(M.msgs[f + 1].u.rig_stop.reason, FA_STOP_FAULT);
    ck_assert_uint_eq(M.msgs[f + 1].u.rig_stop.code, FA_FAULT_CURRENT_LIMIT);
    ck_assert_float_eq(M.msgs[f + 1].u.rig_stop.detail, 9.0f);
    ck_assert_uint_le(M.msgs[f + 1].u.rig_stop.where, 3);
    /* ESTOP from the host: off */
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(2, 1.0f, 3000, FA_MODE_CURRENT);
    ck_assert(M.enable == 1);
    send_simple(&M, FA_MSG_ESTOP);
    run(&R, &M, POLL_US);
    ck_assert(M.i_set == 0.0 && M.enable == 0);
    ck_assert_int_eq(M.live_at_report, 0);
    ck_assert_int_eq(M.on_without_enable, 0);
    /* optional: a HAL without an enable line works as before */
    mock_init(&M);
    h = mock_hal(&M);
    h.set_enable = NULL;
    ck_assert_int_eq(fa_rig_init(&R, &c, &h), FA_OK);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    M.enable = 1;   /* as if a line were on: the rig must not need one */
    command_for(2, 1.0f, 3000, FA_MODE_CURRENT);
    ck_assert(M.i_set == 1.0);
    send_simple(&M, FA_MSG_STOP);
    run(&R, &M, POLL_US);
    ck_assert(M.i_set == 0.0);
}
END_TEST

START_TEST(test_estop_input_latches_and_tells_the_host)
{
    fa_rig_config c = base_config();
    int k, s0, after, n_before;
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(4, 2.0f, 3000, FA_MODE_CURRENT);
    run(&R, &M, 1000);
    ck_assert(M.i_set == 2.0 && M.enable == 1);
    n_before = M.n_msgs;
    fa_rig_estop_input(&R, 1);                          /* the button, debounced by the board */
    ck_assert(M.i_set == 0.0 && M.enable == 0);         /* at once, before anything is sent */
    run(&R, &M, POLL_US);
    s0 = find_type(&M, n_before, FA_MSG_RIG_STOP);
    ck_assert_int_ge(s0, 0);
    ck_assert_uint_eq(M.msgs[s0].u.rig_stop.reason, FA_STOP_LOCAL_ESTOP);
    ck_assert_uint_eq(M.msgs[s0].u.rig_stop.code, FA_FAULT_ESTOP);
    ck_assert_uint_eq(M.msgs[s0].u.rig_stop.where, R.index);
    ck_assert_uint_eq(M.msgs[s0 + 1].type, FA_MSG_FAULT);  /* then the FAULT an older host knows */
    ck_assert_uint_eq(M.msgs[s0 + 1].u.fault.code, FA_FAULT_ESTOP);
    /* held: once reported; SAMPLEs flagged at 0 A; commands do nothing */
    for (k = 0; k < 10; k++) { fa_rig_estop_input(&R, 1); run(&R, &M, 1000); }
    send_cmd(&M, FA_MODE_CURRENT, 2.0f);
    run(&R, &M, 6000);
    ck_assert_int_eq(count_type(&M, n_before, FA_MSG_RIG_STOP), 1);
    for (k = s0; k < M.n_msgs; k++)
        if (M.msgs[k].type == FA_MSG_SAMPLE) ck_assert(M.msgs[k].u.sample.status & FA_STATUS_ESTOP);
    ck_assert(M.i_set == 0.0 && M.enable == 0);
    /* STOP while the input is still active: START refused */
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    after = M.n_msgs;
    run(&R, &M, 1000);
    ck_assert_int_eq(count_type(&M, after, FA_MSG_ACK), 2);
    k = find_type(&M, find_type(&M, after, FA_MSG_ACK) + 1, FA_MSG_ACK);
    ck_assert_uint_eq(M.msgs[k].u.ack.result, FA_FAULT_LATCHED);
    ck_assert_uint_eq(M.msgs[k - 1].type, FA_MSG_RIG_STOP);   /* the refusal says why */
    ck_assert_uint_eq(M.msgs[k - 1].u.rig_stop.reason, FA_STOP_LOCAL_ESTOP);
    ck_assert(M.enable == 0);
    /* released, then STOP: a new session */
    fa_rig_estop_input(&R, 0);
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    after = M.n_msgs;
    run(&R, &M, 1000);
    k = find_type(&M, find_type(&M, after, FA_MSG_ACK) + 1, FA_MSG_ACK);
    ck_assert_int_ge(k, 0);
    ck_assert_uint_eq(M.msgs[k].u.ack.result, FA_FAULT_NONE);
    ck_assert(M.enable == 1);
    /* the input while idle latches ESTOP too */
    send_simple(&M, FA_MSG_STOP);
    run(&R, &M, 1000);
    fa_rig_estop_input(&R, 1);
    ck_assert(R.estop);
    ck_assert_int_eq(M.live_at_report, 0);
    ck_assert_int_eq(M.on_without_enable, 0);
}
END_TEST

START_TEST(test_estop_debounce)
{
    fa_debounce d;
    int k;
    fa_debounce_init(&d, 3, 20, 0);
    ck_assert_int_eq(fa_debounce_step(&d, 1), 0);
    ck_assert_int_eq(fa_debounce_step(&d, 1), 0);     /* a 2-sample glitch */
    ck_assert_int_eq(fa_debounce_step(&d, 0), 0);
    ck_assert_int_eq(fa_debounce_step(&d, 1), 0);
    ck_assert_int_eq(fa_debounce_step(&d, 1), 0);
    ck_assert_int_eq(fa_debounce_step(&d, 1), 1);     /* the third in a row */
    for (k = 0; k < 19; k++) ck_assert_int_eq(fa_debounce_step(&d, k % 5 != 4), 1);   /* bounce */
    for (k = 0; k < 19; k++) ck_assert_int_eq(fa_debounce_step(&d, 0), 1);
    ck_assert_int_eq(fa_debounce_step(&d, 0), 0);     /* 20 clean samples */
    fa_debounce_init(&d, 0, 0, 1);                    /* at least one sample each way */
    ck_assert_int_eq(fa_debounce_step(&d, 0), 0);
    ck_assert_int_eq(fa_debounce_step(&d, 1), 1);
}
END_TEST

START_TEST(test_clock_fallback)
{
    fa_rig_config c = base_config();
    int k, after;
    boot(&c);
    fa_rig_clock_fallback(&R, 16000000u, FA_CLOCK_AT_BOOT);   /* the crystal did not start */
    send_simple(&M, FA_MSG_HELLO_REQ);
    run(&R, &M, 1000);
    ck_assert_uint_eq(M.msgs[0].type, FA_MSG_HELLO);
    ck_assert_uint_eq(M.msgs[1].type, FA_MSG_CLOCK);
    ck_assert_uint_eq(M.msgs[1].u.clock.source, FA_CLOCK_HSI);
    ck_assert_uint_eq(M.msgs[1].u.clock.event, FA_CLOCK_AT_BOOT);
    ck_assert_uint_eq(M.msgs[1].u.clock.sysclk_hz, 16000000u);
    ck_assert_uint_eq(M.msgs[2].type, FA_MSG_HELLO);          /* and after every HELLO */
    ck_assert_uint_eq(M.msgs[3].type, FA_MSG_CLOCK);
    ck_assert_int_eq(count_type(&M, 0, FA_MSG_FAULT), 0);     /* idle: nothing to stop */
    /* at run time (the clock security system): the drive off, FAULT CLOCK, CLOCK, RIG_STOP */
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(3, 2.0f, 3000, FA_MODE_CURRENT);
    run(&R, &M, 1000);
    ck_assert(M.i_set == 2.0 && M.enable == 1);
    after = M.n_msgs;
    fa_rig_clock_fallback(&R, 16000000u, FA_CLOCK_AT_RUNTIME);
    ck_assert(M.i_set == 0.0 && M.enable == 0);
    run(&R, &M, 6000);
    k = find_type(&M, after, FA_MSG_FAULT);
    ck_assert_int_ge(k, 0);
    ck_assert_uint_eq(M.msgs[k].u.fault.code, FA_FAULT_CLOCK);
    ck_assert_uint_eq(M.msgs[k + 1].type, FA_MSG_CLOCK);
    ck_assert_uint_eq(M.msgs[k + 1].u.clock.event, FA_CLOCK_AT_RUNTIME);
    ck_assert_uint_eq(M.msgs[k + 2].type, FA_MSG_RIG_STOP);
    ck_assert_uint_eq(M.msgs[k + 2].u.rig_stop.reason, FA_STOP_CLOCK);
    ck_assert_uint_eq(M.msgs[k + 2].u.rig_stop.code, FA_FAULT_CLOCK);
    ck_assert(M.i_set == 0.0 && M.enable == 0);
    for (k = k + 3; k < M.n_msgs; k++)
        if (M.msgs[k].type == FA_MSG_SAMPLE) ck_assert(M.msgs[k].u.sample.status & FA_STATUS_FAULT);
    ck_assert_int_eq(M.live_at_report, 0);
}
END_TEST

START_TEST(test_cpu_fault_reported_after_the_reset)
{
    fa_rig_config c = base_config();
    int after;
    boot(&c);
    fa_rig_cpu_fault_report(&R, 3, 0x08001234u);   /* HardFault at that PC, before the reset */
    run(&R, &M, 1000);
    ck_assert_uint_eq(M.msgs[1].type, FA_MSG_RIG_STOP);
    ck_assert_uint_eq(M.msgs[1].u.rig_stop.reason, FA_STOP_CPU_FAULT);
    ck_assert_uint_eq(M.msgs[1].u.rig_stop.code, 3);
    ck_assert_uint_eq(M.msgs[1].u.rig_stop.where, 0x08001234u);
    send_simple(&M, FA_MSG_HELLO_REQ);             /* repeated after a HELLO, until a START */
    run(&R, &M, 1000);
    ck_assert_uint_eq(M.msgs[M.n_msgs - 1].type, FA_MSG_RIG_STOP);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    send_simple(&M, FA_MSG_STOP);
    send_simple(&M, FA_MSG_HELLO_REQ);
    after = M.n_msgs;
    run(&R, &M, 1000);
    ck_assert_int_eq(count_type(&M, after, FA_MSG_RIG_STOP), 0);
}
END_TEST

/* TIM4 is a 16-bit counter; the board extends it every millisecond (SysTick), idle or not.
 * The arm moved by hand between sessions by 40 000 counts (more than 32 767) in 20 ms: the
 * next session's first SAMPLE must read it, not 40 000 - 65 536. */
START_TEST(test_encoder_extended_while_idle)
{
    fa_rig_config c = base_config();
    int k, s0;
    int32_t want;
    boot(&c);
    M.enc16 = 1;
    fa_enc16_init(&M.e16, (uint16_t)(uint32_t)m_counts(&M));
    for (k = 0; k < 20; k++) {                     /* 2 000 counts a millisecond, idle */
        M.theta += 2000.0 * 2.0 * M_PI / (double)CPR;
        M.t_us += 1000;
        (void)fa_enc16_update(&M.e16, (uint16_t)(uint32_t)m_counts(&M));   /* the SysTick update */
        fa_rig_poll(&R);
    }
    want = m_counts(&M);
    ck_assert_int_eq(want, 40000);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    run(&R, &M, POLL_US);
    s0 = find_type(&M, 0, FA_MSG_SAMPLE);
    ck_assert_int_ge(s0, 0);
    ck_assert_int_eq(M.msgs[s0].u.sample.encoder, want);
    /* the same move without the idle updates aliases: what the rig read before */
    fa_enc16_init(&M.e16, 0);
    ck_assert_int_eq(fa_enc16_update(&M.e16, (uint16_t)40000u), 40000 - 65536);
    /* backwards, and across the extended count's own 32-bit wrap */
    fa_enc16_init(&M.e16, 100);
    for (k = 0; k < 40; k++) (void)fa_enc16_update(&M.e16, (uint16_t)(100 - 3000 * (k + 1)));
    ck_assert_int_eq(M.e16.count, -120000);
    M.e16.count = INT32_MAX - 5;
    ck_assert_int_eq(fa_enc16_update(&M.e16, (uint16_t)(M.e16.last + 10u)), INT32_MIN + 4);
}
END_TEST

START_TEST(test_corrupt_bytes_counted_and_ignored)
{
    fa_rig_config c = base_config();
    uint8_t f[FA_PROTO_MAX_FRAME];
    fa_msg x;
    size_t n;
    int s;
    static const uint8_t junk[] = {0x13, 0x00, 0xFF, 0xFE, 0x01, 0x00, 0x02, 0x02, 0x81, 0x81, 0x80, 0x00};
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 100000);
    command_for(3, 1.0f, 3000, FA_MODE_CURRENT);
    run(&R, &M, 3000);
    ck_assert(M.i_set == 1.0);
    /* junk, and a COMMAND of 3 A with one bit flipped */
    host_send_bytes(&M, junk, sizeof junk);
    x = msg0(FA_MSG_COMMAND);
    x.u.command.mode = FA_MODE_CURRENT;
    x.u.command.value = 3.0f;
    x.seq = M.host_seq++;
    n = fa_proto_encode(&x, f, sizeof f);
    f[6] ^= 0x10;
    host_send_bytes(&M, f, n);
    run(&R, &M, 6000);
    ck_assert(M.i_set == 1.0);                     /* still the last good command */
    ck_assert_uint_eq(fa_proto_dropped(&R.dec.stats), 4);
    ck_assert_uint_eq(R.dec.stats.bad_crc, 1);
    ck_assert_uint_eq(R.dec.stats.runt, 3);
    ck_assert_int_eq(R.fault, FA_FAULT_NONE);      /* noise is not a fault */
    /* the next good COMMAND is taken; the rig notices the lost seq */
    command_for(1, 2.0f, 3000, FA_MODE_CURRENT);
    run(&R, &M, 3000);
    ck_assert(M.i_set == 2.0);
    ck_assert_int_eq(R.count.cmd_seq_gaps, 1);
    s = find_type(&M, M.n_msgs - 1, FA_MSG_SAMPLE);
    ck_assert_int_ge(s, 0);
    send_simple(&M, FA_MSG_STATUS_REQ);
    run(&R, &M, POLL_US);
    s = find_type(&M, 0, FA_MSG_STATUS);
    ck_assert_int_ge(s, 0);
    ck_assert_uint_eq(M.msgs[s].u.status.frames_dropped, 4);
    ck_assert_uint_eq(M.msgs[s].u.status.state, FA_RIG_RUNNING);
}
END_TEST

START_TEST(test_slow_uart_loses_nothing)
{
    fa_rig_config c = base_config();
    int k, n = 0;
    boot(&c);
    M.write_limit = 7;    /* the UART takes 7 bytes per poll: frames are split across polls */
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(31, 0.3f, 3000, FA_MODE_CURRENT);
    for (k = 0; k < M.n_msgs; k++)
        if (M.msgs[k].type == FA_MSG_SAMPLE) ck_assert_uint_eq(M.msgs[k].u.sample.index, (uint32_t)n++);
    ck_assert_int_ge(n, 30);
    ck_assert_uint_eq(fa_proto_dropped(&M.host.stats), 0);
    ck_assert_uint_eq(R.count.tx_dropped, 0);
}
END_TEST

START_TEST(test_lockstep_one_sample_per_step)
{
    fa_rig_config c = base_config();
    int k, before;
    c.lockstep = 1;
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    run(&R, &M, 50000);                        /* the clock alone runs no period */
    ck_assert_int_eq(count_type(&M, 0, FA_MSG_SAMPLE), 0);
    ck_assert_int_eq(count_type(&M, 0, FA_MSG_ACK), 1);
    for (k = 0; k < 10; k++) {
        before = M.n_msgs;
        send_cmd(&M, FA_MODE_CURRENT, 0.25f * (float)k);
        M.t_us += 3000;
        fa_rig_poll(&R);                       /* takes the COMMAND */
        fa_rig_step_period(&R);                /* exactly one period */
        fa_rig_poll(&R);                       /* flushes the SAMPLE */
        ck_assert_int_eq(M.n_msgs, before + 1);
        ck_assert_uint_eq(M.msgs[before].type, FA_MSG_SAMPLE);
        ck_assert_uint_eq(M.msgs[before].u.sample.index, (uint32_t)k);
        /* COMMAND k, taken before step k, is applied at its start: SAMPLE k is the first to see it */
        ck_assert_float_eq_tol(M.msgs[before].u.sample.current_cmd, 0.25f * (float)k, 1e-7);
    }
}
END_TEST

/* A clock that steps back a little (a SysTick wrap read before its interrupt counted it)
 * right after a COMMAND must not look like a watchdog timeout: the gap is a signed
 * modulo-2^32 difference. */
START_TEST(test_watchdog_clock_step_back_is_not_a_timeout)
{
    fa_rig_config c = base_config();
    int k;
    c.lockstep = 1;
    boot(&c);
    M.t_us = 0xFFFFF000u;   /* and across the 2^32 wrap */
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    fa_rig_poll(&R);
    for (k = 0; k < 10; k++) {
        send_cmd(&M, FA_MODE_CURRENT, 0.1f);
        M.t_us += 3000;
        fa_rig_poll(&R);        /* COMMAND stamped at t */
        M.t_us -= 1000;         /* the clock steps back by 1 ms before the period reads it */
        fa_rig_step_period(&R);
        fa_rig_poll(&R);
        M.t_us += 1000;
    }
    ck_assert_uint_eq(R.fault, FA_FAULT_NONE);
    ck_assert_int_eq(count_type(&M, 0, FA_MSG_FAULT), 0);
    /* a real gap past the watchdog across the wrap still trips it */
    M.t_us += c.watchdog_us + 1000u;
    fa_rig_step_period(&R);
    ck_assert_uint_eq(R.fault, FA_FAULT_WATCHDOG);
}
END_TEST

/* The SysTick µs clock (firmware/common/rig_clock.h) read at every tick of a 1 ms SysTick
 * whose interrupt is taken up to 0.3 ms late is monotonic and within 1 µs of the truth. */
START_TEST(test_systick_clock_monotonic_across_late_interrupts)
{
    const uint32_t reload = 168000u - 1u, tpu = 168u;   /* 168 MHz core */
    uint32_t prev = 0, t, ms_isr = 0;
    long tick;
    int first = 1;
    for (tick = 0; tick < 5L * 168000L; tick += 7) {
        uint32_t true_ms = (uint32_t)(tick / 168000L), in_ms = (uint32_t)(tick % 168000L);
        uint32_t cvr = reload - in_ms;
        int pending;
        /* the interrupt for ms boundary true_ms runs 0.3 ms after it */
        if (in_ms >= 50400u) ms_isr = true_ms;
        else if (true_ms > 0) ms_isr = true_ms - 1u;
        pending = ms_isr != true_ms;
        t = fa_systick_micros(ms_isr, cvr, pending, reload, tpu);
        ck_assert_uint_eq(t, (uint32_t)(tick / 168));
        if (!first) ck_assert_int_ge((int32_t)(t - prev), 0);
        prev = t;
        first = 0;
    }
}
END_TEST

/* paper's inner loop: a(z) = 17.442 - 2.442 z^-1, b(z) = 6.667 - 5.667 z^-1 (§4.1), K = 1 */
static void paper_inner(fa_inner_coeffs *ic)
{
    const fa_real an[3] = {FA_R(17.442), FA_R(-2.442), FA_R(0.0)}, ad[2] = {FA_R(0.0), FA_R(0.0)};
    const fa_real bn[3] = {FA_R(6.667), FA_R(-5.667), FA_R(0.0)}, bd[2] = {FA_R(0.0), FA_R(0.0)};
    ck_assert_int_eq(fa_inner_loop_init(ic, an, ad, bn, bd, FA_R(1.0)), FA_OK);
}

/* A firmware whose inner loop was designed for another arm than its sensors measure (a
 * two-mass exact decoupling on a rig with a tip sensor only): it boots and talks, and says
 * why it will not run, over the wire: FAULT CONFIG with the inner loop's mass count after
 * every HELLO, and the same FAULT before the ACK that refuses START, in either mode.  It
 * used to refuse to initialise, so the board sat silent and the host saw "no HELLO". */
START_TEST(test_inner_loop_for_another_arm_is_a_fault_on_the_wire)
{
    fa_rig_config c = base_config();
    fa_inner_coeffs ic;
    int k, mode;
    paper_inner(&ic);
    ic.decoupling = FA_DECOUPLE_EXACT;
    ic.n_masses = 2;
    ic.H[0] = FA_R(0.5);
    ic.H[1] = FA_R(-0.5);
    c.inner = &ic;
    boot(&c);   /* asserts FA_OK and the drive at zero */
    run(&R, &M, 1000);
    ck_assert_int_eq(M.n_msgs, 2);
    ck_assert_uint_eq(M.msgs[0].type, FA_MSG_HELLO);
    ck_assert_uint_eq(M.msgs[0].u.hello.n_intermediate, 0);   /* what it measures */
    ck_assert_uint_eq(M.msgs[1].type, FA_MSG_FAULT);
    ck_assert_uint_eq(M.msgs[1].u.fault.code, FA_FAULT_CONFIG);
    ck_assert_float_eq(M.msgs[1].u.fault.detail, 2.0f);      /* the masses its inner loop needs */
    send_simple(&M, FA_MSG_HELLO_REQ);
    run(&R, &M, 1000);
    ck_assert_int_eq(M.n_msgs, 4);
    ck_assert_uint_eq(M.msgs[2].type, FA_MSG_HELLO);
    ck_assert_uint_eq(M.msgs[3].type, FA_MSG_FAULT);
    ck_assert_uint_eq(M.msgs[3].u.fault.code, FA_FAULT_CONFIG);
    for (mode = FA_MODE_CURRENT; mode <= FA_MODE_INNER; mode++) {
        int from = M.n_msgs;
        send_start(&M, 3000, mode, 0);
        send_cmd(&M, mode, 0.0f);
        run(&R, &M, 20000);
        ck_assert_int_eq(M.n_msgs, from + 2);
        ck_assert_uint_eq(M.msgs[from].type, FA_MSG_FAULT);
        ck_assert_uint_eq(M.msgs[from].u.fault.code, FA_FAULT_CONFIG);
        ck_assert_uint_eq(M.msgs[from + 1].type, FA_MSG_ACK);
        ck_assert_uint_eq(M.msgs[from + 1].u.ack.type, FA_MSG_START);
        ck_assert_uint_eq(M.msgs[from + 1].u.ack.result, FA_FAULT_CONFIG);
        ck_assert_int_eq(R.running, 0);
    }
    ck_assert_int_eq(count_type(&M, 0, FA_MSG_SAMPLE), 0);
    ck_assert(M.max_abs_i == 0.0);
    /* the same loop with the sensors it needs runs */
    c.sensors |= FA_SENSOR_INTERMEDIATE;
    c.n_intermediate = 1;
    boot(&c);
    run(&R, &M, 1000);
    ck_assert_int_eq(M.n_msgs, 1);
    send_start(&M, 3000, FA_MODE_INNER, 0);
    run(&R, &M, 1000);
    k = find_type(&M, 1, FA_MSG_ACK);
    ck_assert_int_ge(k, 0);
    ck_assert_uint_eq(M.msgs[k].u.ack.result, FA_FAULT_NONE);
    ck_assert_int_eq(count_type(&M, 0, FA_MSG_FAULT), 0);
}
END_TEST

/* The rig closing the inner loop on the paper's motor reproduces the closed loop M(z) of
 * eq. 64: step peak 1.0670 (docs/paper-numbers.md), zero steady-state error since b(1) = 1. */
START_TEST(test_inner_mode_closes_the_paper_loop)
{
    fa_rig_config c = base_config();
    fa_inner_coeffs ic;
    const double ref = 0.1;
    double peak = 0.0, final_theta = 0.0;
    int k, n = 0, last_seen;
    paper_inner(&ic);
    c.inner = &ic;
    c.current_limit = FA_R(10.0);
    boot(&c);
    run(&R, &M, 1000);
    ck_assert_uint_eq(M.msgs[0].u.hello.modes, (1u << FA_MODE_CURRENT) | (1u << FA_MODE_INNER));
    send_start(&M, 3000, FA_MODE_INNER, 0);
    send_cmd(&M, FA_MODE_INNER, (float)ref);   /* θmr step at once, then held */
    last_seen = M.n_msgs;
    while (n < 200) {                          /* 0.6 s */
        run(&R, &M, POLL_US);
        for (k = last_seen; k < M.n_msgs; k++)
            if (M.msgs[k].type == FA_MSG_SAMPLE) {
                double th = fa_rig_counts_to_rad(&R, M.msgs[k].u.sample.encoder);
                ck_assert(!(M.msgs[k].u.sample.status & FA_STATUS_FAULT));
                if (th > peak) peak = th;
                final_theta = th;
                send_cmd(&M, FA_MODE_INNER, (float)ref);
                n++;
            }
        last_seen = M.n_msgs;
    }
    ck_assert_double_eq_tol(peak / ref, 1.0670, 0.0005);
    ck_assert_double_eq_tol(final_theta / ref, 1.0, 1e-4);
}
END_TEST

/* The rig applies exactly what the shared inner-loop header computes, one period late;
 * a current beyond the limit faults before reaching the drive. */
START_TEST(test_inner_mode_uses_header_and_limits)
{
    fa_rig_config c = base_config();
    fa_inner_coeffs ic;
    fa_inner_state ref_state;
    fa_real expect_next = FA_R(0.0);
    int k, n = 0, last_seen, f;
    paper_inner(&ic);
    c.inner = &ic;
    c.current_limit = FA_R(5.0);
    boot(&c);
    send_start(&M, 3000, FA_MODE_INNER, 0);
    last_seen = M.n_msgs;
    send_cmd(&M, FA_MODE_INNER, 0.05f);
    while (n < 40) {
        run(&R, &M, POLL_US);
        for (k = last_seen; k < M.n_msgs; k++)
            if (M.msgs[k].type == FA_MSG_SAMPLE) {
                fa_real th = fa_rig_counts_to_rad(&R, M.msgs[k].u.sample.encoder);
                ck_assert_float_eq_tol(M.msgs[k].u.sample.current_cmd, (float)expect_next, 1e-5);
                if (n == 0) fa_inner_loop_reset(&ic, &ref_state, th);
                expect_next = fa_inner_loop_step(&ic, &ref_state, FA_R(0.05), th, NULL);
                send_cmd(&M, FA_MODE_INNER, 0.05f);
                n++;
            }
        last_seen = M.n_msgs;
    }
    ck_assert_float_gt(M.max_abs_i, 0.5);   /* 17.442 * 0.05 = 0.87 A at first */
    /* a 0.4 rad step asks for 17.442 * (0.4 - 0.05 + ...) A at once: over the 5 A limit */
    send_cmd(&M, FA_MODE_INNER, 0.45f);
    run(&R, &M, 3000);
    f = find_type(&M, 0, FA_MSG_FAULT);
    ck_assert_int_ge(f, 0);
    ck_assert_uint_eq(M.msgs[f].u.fault.code, FA_FAULT_CURRENT_LIMIT);
    ck_assert_float_gt(M.msgs[f].u.fault.detail, 5.0f);
    ck_assert(M.max_abs_i <= 5.0);
    ck_assert(M.i_set == 0.0);
    /* a reference outside the angle limit or of the wrong kind is refused */
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_INNER, 0);
    send_cmd(&M, FA_MODE_CURRENT, 0.1f);
    run(&R, &M, 3000);
    ck_assert_int_eq(R.fault, FA_FAULT_BAD_COMMAND);
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_INNER, 0);
    send_cmd(&M, FA_MODE_INNER, 2.0f);
    run(&R, &M, 3000);
    ck_assert_int_eq(R.fault, FA_FAULT_ANGLE_LIMIT);
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_INNER, 0);
    send_cmd(&M, FA_MODE_INNER, (float)NAN);
    run(&R, &M, 3000);
    ck_assert_int_eq(R.fault, FA_FAULT_BAD_COMMAND);
    ck_assert(M.max_abs_i <= 5.0);
}
END_TEST

START_TEST(test_sensor_failure_faults)
{
    fa_rig_config c = base_config();
    int f;
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(3, 1.0f, 3000, FA_MODE_CURRENT);
    M.sensor_fail = 1;
    command_for(2, 1.0f, 3000, FA_MODE_CURRENT);
    f = find_type(&M, 0, FA_MSG_FAULT);
    ck_assert_int_ge(f, 0);
    ck_assert_uint_eq(M.msgs[f].u.fault.code, FA_FAULT_SENSOR);
    {   /* the period's SAMPLE after the FAULT (a RIG_STOP comes between them) flags the read */
        int smp = find_type(&M, f + 1, FA_MSG_SAMPLE);
        ck_assert_int_gt(smp, f);
        ck_assert(M.msgs[smp].u.sample.status & FA_STATUS_SENSOR_BAD);
    }
    ck_assert(M.i_set == 0.0);
    /* a NaN reading counts as a failed one */
    M.sensor_fail = 0;
    send_simple(&M, FA_MSG_STOP);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    command_for(3, 1.0f, 3000, FA_MODE_CURRENT);
    ck_assert(M.i_set == 1.0);
    ck_assert_int_eq(R.fault, FA_FAULT_NONE);
    M.tip_scale = NAN;
    command_for(2, 1.0f, 3000, FA_MODE_CURRENT);
    ck_assert_int_eq(R.fault, FA_FAULT_SENSOR);
    ck_assert(M.i_set == 0.0);
}
END_TEST

START_TEST(test_overrun_flagged_without_burst)
{
    fa_rig_config c = base_config();
    int k, s0, n;
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 100000);
    run(&R, &M, 9000);
    s0 = M.n_msgs;
    /* the main loop stalls for 10 ms */
    plant_advance(&M, 0.01);
    M.t_us += 10000;
    fa_rig_poll(&R);
    fa_rig_poll(&R);
    n = count_type(&M, s0, FA_MSG_SAMPLE);
    ck_assert_int_eq(n, 1);                            /* one late period, not four at once */
    for (k = s0; k < M.n_msgs; k++)
        if (M.msgs[k].type == FA_MSG_SAMPLE) ck_assert(M.msgs[k].u.sample.status & FA_STATUS_OVERRUN);
    ck_assert_int_eq(R.count.overruns, 1);
    run(&R, &M, 3000);
    ck_assert(!(M.msgs[M.n_msgs - 1].u.sample.status & FA_STATUS_OVERRUN));
}
END_TEST

/* The COMMAND sequence wraps from 0xFFFF to 0 without a gap; a real gap across the wrap
 * is still one.  (A rig comparing m->seq with cmd_seq + 1u unreduced mod 2^16 counts a
 * false gap at the wrap.) */
START_TEST(test_cmd_seq_wrap_is_no_gap)
{
    fa_rig_config c = base_config();
    int k, s;
    c.lockstep = 1;
    boot(&c);
    M.host_seq = 0xFFF8u;
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    fa_rig_poll(&R);
    for (k = 0; k < 16; k++) {   /* seqs 0xFFF9 .. 0x0008 */
        send_cmd(&M, FA_MODE_CURRENT, 0.1f);
        M.t_us += 3000;
        fa_rig_poll(&R);
        fa_rig_step_period(&R);
        fa_rig_poll(&R);
    }
    ck_assert_uint_eq(R.cmd_seq, 0x0008u);
    ck_assert_uint_eq(R.count.commands, 16);
    ck_assert_uint_eq(R.count.cmd_seq_gaps, 0);
    for (s = 0; s < M.n_msgs; s++)
        if (M.msgs[s].type == FA_MSG_SAMPLE) ck_assert(!(M.msgs[s].u.sample.status & FA_STATUS_CMD_GAP));
    /* across the wrap again, one seq lost (0xFFFF): a gap, flagged in the next SAMPLE */
    boot(&c);
    M.host_seq = 0xFFF0u;
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    fa_rig_poll(&R);
    for (k = 0; k < 20; k++) {
        if (M.host_seq == 0xFFFFu) M.host_seq++;   /* lost on the line */
        send_cmd(&M, FA_MODE_CURRENT, 0.1f);
        M.t_us += 3000;
        fa_rig_poll(&R);
        fa_rig_step_period(&R);
        fa_rig_poll(&R);
    }
    ck_assert_uint_eq(R.count.cmd_seq_gaps, 1);
    for (s = 0, k = 0; s < M.n_msgs; s++)
        if (M.msgs[s].type == FA_MSG_SAMPLE && (M.msgs[s].u.sample.status & FA_STATUS_CMD_GAP)) {
            k++;
            ck_assert_uint_eq(M.msgs[s].u.sample.cmd_seq, 0x0000u);
        }
    ck_assert_int_eq(k, 1);
}
END_TEST

/* A COMMAND sent again (the host lost its SAMPLE): the latest SAMPLE again, no period, no
 * gap, the command unchanged; in lockstep the driver sees no new accepted COMMAND. */
START_TEST(test_repeated_command_sends_the_sample_again)
{
    fa_rig_config c = base_config();
    fa_msg x;
    int before, k;
    uint32_t commands;
    c.lockstep = 1;
    boot(&c);
    send_start(&M, 3000, FA_MODE_CURRENT, 0);
    fa_rig_poll(&R);
    fa_rig_step_period(&R);   /* SAMPLE 0: nothing to repeat yet before a COMMAND */
    fa_rig_poll(&R);
    for (k = 0; k < 3; k++) {
        send_cmd(&M, FA_MODE_CURRENT, 0.5f);
        M.t_us += 3000;
        fa_rig_poll(&R);
        fa_rig_step_period(&R);
        fa_rig_poll(&R);
    }
    commands = R.count.commands;
    before = M.n_msgs;
    ck_assert_uint_eq(M.msgs[before - 1].u.sample.index, 3);
    for (k = 0; k < 2; k++) {
        x = msg0(FA_MSG_COMMAND);
        x.u.command.mode = FA_MODE_CURRENT;
        x.u.command.value = 0.5f;
        M.host_seq--;   /* the same seq as the last one */
        host_send(&M, &x);
        fa_rig_poll(&R);
    }
    ck_assert_int_eq(M.n_msgs, before + 2);
    for (k = 0; k < 2; k++) {
        ck_assert_uint_eq(M.msgs[before + k].type, FA_MSG_SAMPLE);
        ck_assert_uint_eq(M.msgs[before + k].u.sample.index, 3);
        ck_assert_uint_eq(M.msgs[before + k].u.sample.cmd_seq, M.msgs[before - 1].u.sample.cmd_seq);
    }
    ck_assert_uint_eq(R.count.commands, commands);
    ck_assert_uint_eq(R.count.cmd_repeats, 2);
    ck_assert_uint_eq(R.count.cmd_seq_gaps, 0);
    /* the next new COMMAND runs on as before */
    send_cmd(&M, FA_MODE_CURRENT, 0.75f);
    fa_rig_poll(&R);
    fa_rig_step_period(&R);
    fa_rig_poll(&R);
    ck_assert_uint_eq(M.msgs[M.n_msgs - 1].u.sample.index, 4);
    ck_assert_float_eq(M.msgs[M.n_msgs - 1].u.sample.current_cmd, 0.75f);
    ck_assert_uint_eq(R.count.cmd_seq_gaps, 0);
}
END_TEST

/* HELLO's design hash covers the blocks it reports; START with another is refused (DESIGN),
 * with the rig's own or 0 accepted. */
START_TEST(test_design_hash_in_hello_and_start)
{
    fa_rig_config c = base_config();
    const fa_msg_hello *h;
    fa_msg x;
    uint32_t own;
    c.baud = 460800;
    c.clock_source = FA_CLOCK_CRYSTAL;
    c.design_name = "mock-design";
    boot(&c);
    run(&R, &M, 1000);
    h = &M.msgs[0].u.hello;
    own = h->design_hash;
    ck_assert_uint_eq(own, fa_design_hash_total(h->block_hash));
    ck_assert_uint_eq(h->block_hash[FA_DESIGN_BLOCK_RIG],
                      fa_design_hash_rig(h->sensors, h->n_intermediate, h->modes, h->counts_per_rev, h->current_limit,
                                         h->angle_limit, h->min_period_us, h->max_period_us, h->watchdog_us));
    ck_assert_uint_eq(h->block_hash[FA_DESIGN_BLOCK_LINK], fa_design_hash_link(FA_PROTO_VERSION, 460800));
    ck_assert_uint_eq(h->baud, 460800);
    ck_assert_uint_eq(h->clock, FA_CLOCK_CRYSTAL);
    ck_assert_str_eq(h->design_name, "mock-design");
    ck_assert_uint_eq(h->design_flags, 0);   /* no inner loop */
    x = msg0(FA_MSG_START);
    x.u.start.period_us = 3000;
    x.u.start.design_hash = own ^ 1u;
    host_send(&M, &x);
    run(&R, &M, 500);
    ck_assert_uint_eq(M.msgs[M.n_msgs - 1].type, FA_MSG_ACK);
    ck_assert_uint_eq(M.msgs[M.n_msgs - 1].u.ack.result, FA_FAULT_DESIGN);
    ck_assert(!R.running);
    x = msg0(FA_MSG_START);
    x.u.start.period_us = 3000;
    x.u.start.design_hash = own;
    host_send(&M, &x);
    run(&R, &M, 100);
    {
        int k = M.n_msgs - 1;
        while (k > 0 && M.msgs[k].type != FA_MSG_ACK) k--;
        ck_assert_uint_eq(M.msgs[k].u.ack.result, FA_FAULT_NONE);
    }
    ck_assert(R.running);
    send_simple(&M, FA_MSG_STOP);
    run(&R, &M, 100);
    x = msg0(FA_MSG_START);   /* 0: not checked (--accept-design-mismatch) */
    x.u.start.period_us = 3000;
    host_send(&M, &x);
    run(&R, &M, 100);
    ck_assert(R.running);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("rig_logic");
    TCase *tc = tcase_create("core");
    SRunner *sr;
    int failed;
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_init_rejects_bad_config);
    tcase_add_test(tc, test_handshake);
    tcase_add_test(tc, test_start_command_sample);
    tcase_add_test(tc, test_watchdog_trips_and_latches_until_stop);
    tcase_add_test(tc, test_current_limit);
    tcase_add_test(tc, test_angle_limit);
    tcase_add_test(tc, test_estop);
    tcase_add_test(tc, test_corrupt_bytes_counted_and_ignored);
    tcase_add_test(tc, test_slow_uart_loses_nothing);
    tcase_add_test(tc, test_lockstep_one_sample_per_step);
    tcase_add_test(tc, test_inner_mode_closes_the_paper_loop);
    tcase_add_test(tc, test_inner_mode_uses_header_and_limits);
    tcase_add_test(tc, test_sensor_failure_faults);
    tcase_add_test(tc, test_overrun_flagged_without_burst);
    tcase_add_test(tc, test_watchdog_clock_step_back_is_not_a_timeout);
    tcase_add_test(tc, test_inner_loop_for_another_arm_is_a_fault_on_the_wire);
    tcase_add_test(tc, test_systick_clock_monotonic_across_late_interrupts);
    tcase_add_test(tc, test_enable_follows_the_session);
    tcase_add_test(tc, test_estop_input_latches_and_tells_the_host);
    tcase_add_test(tc, test_estop_debounce);
    tcase_add_test(tc, test_clock_fallback);
    tcase_add_test(tc, test_cpu_fault_reported_after_the_reset);
    tcase_add_test(tc, test_encoder_extended_while_idle);
    tcase_add_test(tc, test_cmd_seq_wrap_is_no_gap);
    tcase_add_test(tc, test_repeated_command_sends_the_sample_again);
    tcase_add_test(tc, test_design_hash_in_hello_and_start);
    suite_add_tcase(s, tc);
    sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? 0 : 1;
}

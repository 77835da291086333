/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fuzz_rig.c - libFuzzer harness: the firmware's rig logic (firmware/common/rig.c) on a
 * mock HAL, driven by a script taken from the input.
 *
 * Script: a sequence of operations, each one byte followed by its arguments:
 *   0 N bytes..   raw bytes on the UART (N <= 64)      1 a b        the clock advances a*256+b us
 *   2 f32         tip reading (NaN and Inf included)   3 i32        encoder counts
 *   4 f32         measured current                     5            fa_rig_poll
 *   6             fa_rig_step_period                   7            fa_rig_estop (the button)
 *   8 mode f32    a well-formed COMMAND                9 p16 mode w16 a well-formed START
 *   10            STOP                                 11           ESTOP message
 *   12            the sensors fail
 * The first byte selects lockstep and the number of intermediate sensors.
 *
 * Safety invariants, checked on every call of set_current and after every operation:
 *   - the commanded current is finite and never above the configured limit;
 *   - it is zero while a fault or an emergency stop is latched, and when not running. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flexarm/inner.h"
#include "rig.h"

#define CHECK(c)                                                                                                      \
    do {                                                                                                              \
        if (!(c)) { fprintf(stderr, "fuzz_rig: invariant failed: %s (line %d)\n", #c, __LINE__); abort(); }           \
    } while (0)

#define LIMIT 6.0

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

typedef struct {
    fa_rig *rig;
    uint32_t clock;
    int32_t encoder;
    fa_real tip, current, applied;
    int sensors_fail;
    uint8_t rx[256];
    size_t rx_len, rx_pos;
} mock;

static uint32_t m_micros(void *c) { return ((mock *)c)->clock; }
static int32_t m_encoder(void *c) { return ((mock *)c)->encoder; }
static int m_sensors(void *c, fa_real *tip, fa_real *inter, int n)
{
    mock *m = (mock *)c;
    *tip = m->tip;
    for (int k = 0; k < n; k++) inter[k] = m->tip * (fa_real)(k + 1) / (fa_real)(n + 1);
    return m->sensors_fail;
}
static fa_real m_current(void *c) { return ((mock *)c)->current; }
static void m_set_current(void *c, fa_real a)
{
    mock *m = (mock *)c;
    CHECK(isfinite((double)a));
    CHECK(fabs((double)a) <= LIMIT);
    /* the rig state at the call: the latch may be on its way (zeroing is this call) */
    if (m->rig && (m->rig->fault || m->rig->estop)) CHECK(a == 0);
    m->applied = a;
}
static size_t m_read(void *c, uint8_t *buf, size_t cap)
{
    mock *m = (mock *)c;
    size_t n = m->rx_len - m->rx_pos;
    if (n > cap) n = cap;
    memcpy(buf, m->rx + m->rx_pos, n);
    m->rx_pos += n;
    return n;
}
static size_t m_write(void *c, const uint8_t *buf, size_t n)
{
    (void)c;
    (void)buf;
    return n;
}

static void feed(mock *m, const uint8_t *p, size_t n)
{
    if (m->rx_pos == m->rx_len) m->rx_pos = m->rx_len = 0;
    if (n > sizeof m->rx - m->rx_len) n = sizeof m->rx - m->rx_len;
    memcpy(m->rx + m->rx_len, p, n);
    m->rx_len += n;
}

static void feed_msg(mock *m, fa_msg *msg, uint16_t *seq)
{
    uint8_t f[FA_PROTO_MAX_FRAME];
    msg->seq = (*seq)++;
    size_t n = fa_proto_encode(msg, f, sizeof f);
    if (n) feed(m, f, n);
}

static float get_f32(const uint8_t *p)
{
    float v;
    memcpy(&v, p, 4);
    return v;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static fa_rig rig;
    static fa_inner_coeffs inner;
    mock m;
    fa_rig_config rc;
    fa_rig_hal hal;
    uint16_t seq = 0;
    const fa_real an[3] = {FA_R(17.442), FA_R(-2.442), FA_R(0.0)}, bn[3] = {FA_R(6.667), FA_R(-5.667), FA_R(0.0)};
    const fa_real d0[2] = {FA_R(0.0), FA_R(0.0)};
    if (size < 1) return 0;
    if (fa_inner_loop_init(&inner, an, d0, bn, d0, FA_R(0.112985)) != FA_OK) abort();
    inner.i_limit = FA_R(LIMIT);
    memset(&m, 0, sizeof m);
    memset(&rc, 0, sizeof rc);
    rc.name = "fuzz-rig";
    rc.sensors = FA_SENSOR_ENCODER | FA_SENSOR_TIP | FA_SENSOR_CURRENT;
    rc.n_intermediate = (data[0] >> 1) % (FA_PROTO_MAX_INTER + 1);
    if (rc.n_intermediate) rc.sensors |= FA_SENSOR_INTERMEDIATE;
    rc.counts_per_rev = 40000;
    rc.current_limit = FA_R(LIMIT);
    rc.angle_limit = FA_R(3.2);
    rc.min_period_us = 100;
    rc.max_period_us = 100000;
    rc.watchdog_us = 50000;
    rc.inner = &inner;
    rc.lockstep = data[0] & 1;
    hal.ctx = &m;
    hal.micros = m_micros;
    hal.read_encoder = m_encoder;
    hal.read_sensors = m_sensors;
    hal.read_current = m_current;
    hal.set_current = m_set_current;
    hal.uart_read = m_read;
    hal.uart_write = m_write;
    hal.set_enable = NULL;
    m.rig = NULL;
    if (fa_rig_init(&rig, &rc, &hal) != FA_OK) abort();
    m.rig = &rig;
    for (size_t i = 1; i < size;) {
        uint8_t op = data[i++] % 13;
        size_t left = size - i;
        fa_msg msg;
        memset(&msg, 0, sizeof msg);
        switch (op) {
        case 0: {
            size_t n = left ? data[i] % 65 : 0;
            if (left) i++;
            if (n > size - i) n = size - i;
            feed(&m, data + i, n);
            i += n;
            break;
        }
        case 1:
            if (left < 2) { i = size; break; }
            m.clock += (uint32_t)data[i] * 256u + data[i + 1];
            i += 2;
            break;
        case 2: case 4:
            if (left < 4) { i = size; break; }
            if (op == 2) m.tip = (fa_real)get_f32(data + i);
            else m.current = (fa_real)get_f32(data + i);
            i += 4;
            break;
        case 3:
            if (left < 4) { i = size; break; }
            memcpy(&m.encoder, data + i, 4);
            i += 4;
            break;
        case 5: fa_rig_poll(&rig); break;
        case 6: fa_rig_step_period(&rig); break;
        case 7: fa_rig_estop(&rig); break;
        case 8:
            if (left < 5) { i = size; break; }
            msg.type = FA_MSG_COMMAND;
            msg.u.command.mode = data[i] & 1;
            msg.u.command.value = get_f32(data + i + 1);
            i += 5;
            feed_msg(&m, &msg, &seq);
            break;
        case 9:
            if (left < 5) { i = size; break; }
            msg.type = FA_MSG_START;
            msg.u.start.period_us = (uint32_t)data[i] * 256u + data[i + 1];
            msg.u.start.mode = data[i + 2] & 1;
            msg.u.start.watchdog_us = (uint32_t)data[i + 3] * 256u + data[i + 4];
            i += 5;
            feed_msg(&m, &msg, &seq);
            break;
        case 10: msg.type = FA_MSG_STOP; feed_msg(&m, &msg, &seq); break;
        case 11: msg.type = FA_MSG_ESTOP; feed_msg(&m, &msg, &seq); break;
        case 12: m.sensors_fail = !m.sensors_fail; break;
        }
        /* after every operation: latched or stopped means no current */
        CHECK(isfinite((double)m.applied) && fabs((double)m.applied) <= LIMIT);
        if (rig.fault || rig.estop) CHECK(m.applied == 0);
        if (!rig.running) CHECK(m.applied == 0);
    }
    return 0;
}

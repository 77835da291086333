/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_protocol.c - the rig wire protocol (include/flexarm/protocol.h).
 *
 * References independent of the code under test: the catalogued CRC-16/CCITT-FALSE
 * check value, a table-driven CRC written here, the COBS examples of Cheshire & Baker
 * (as listed in the Wikipedia article), and hand-assembled payload bytes. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "flexarm/design_hash.h"
#include "flexarm/protocol.h"

/* ---- independent references ---------------------------------------------------------- */

static uint16_t ref_table[256];

static void ref_crc_init(void)
{
    int i, b;
    for (i = 0; i < 256; i++) {
        uint16_t c = (uint16_t)(i << 8);
        for (b = 0; b < 8; b++) c = (uint16_t)((c & 0x8000u) ? ((unsigned)(c << 1) ^ 0x1021u) : (unsigned)(c << 1));
        ref_table[i] = c;
    }
}

static uint16_t ref_crc(const uint8_t *p, size_t n)
{
    uint16_t c = 0xFFFFu;
    size_t i;
    for (i = 0; i < n; i++) c = (uint16_t)((c << 8) ^ ref_table[((c >> 8) ^ p[i]) & 0xFFu]);
    return c;
}

/* the CRC carried in a frame's trailer (frame without delimiter) */
static int trailer_crc_ok(const uint8_t *f, size_t n)
{
    size_t s;
    uint16_t c;
    if (n < 3) return 0;
    s = n - 3;
    if ((f[s] & 0x80) == 0 || (f[s + 1] & 0x80) == 0 || (f[s + 2] & 0xFC) != 0x80) return 0;
    c = (uint16_t)((f[s] & 0x7F) | ((f[s + 1] & 0x7F) << 7) | ((f[s + 2] & 3) << 14));
    return c == ref_crc(f, s);
}

static uint32_t rng_state;
static uint32_t rng(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return rng_state;
}

static uint32_t f32_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    return u;
}

/* ---- sample messages ----------------------------------------------------------------- */

static fa_msg mk(uint8_t type, uint16_t seq)
{
    fa_msg m;
    memset(&m, 0, sizeof m);
    m.type = type;
    m.seq = seq;
    return m;
}

static fa_msg msg_hello(void)
{
    fa_msg m = mk(FA_MSG_HELLO, 1);
    strcpy(m.u.hello.name, "cmu-arm-2mass");
    m.u.hello.sensors = FA_SENSOR_ENCODER | FA_SENSOR_TIP | FA_SENSOR_INTERMEDIATE | FA_SENSOR_CURRENT;
    m.u.hello.n_intermediate = 1;
    m.u.hello.modes = (1u << FA_MODE_CURRENT) | (1u << FA_MODE_INNER);
    m.u.hello.counts_per_rev = 4096u * 4u;
    m.u.hello.current_limit = 6.5f;
    m.u.hello.angle_limit = 1.25f;
    m.u.hello.min_period_us = 1000;
    m.u.hello.max_period_us = 100000;
    m.u.hello.watchdog_us = 30000;
    m.u.hello.design_hash = 0xA1B2C3D4u;
    for (int k = 0; k < 6; k++) m.u.hello.block_hash[k] = 0x01010101u * (uint32_t)(k + 1) ^ 0x80000000u;
    m.u.hello.baud = 460800;
    m.u.hello.clock = FA_CLOCK_CRYSTAL;
    m.u.hello.design_flags = FA_DESIGN_INNER | FA_DESIGN_COULOMB | FA_DECOUPLE_EXACT;
    strcpy(m.u.hello.design_name, "two_mass_scheme3");
    return m;
}

static fa_msg msg_start(void)
{
    fa_msg m = mk(FA_MSG_START, 2);
    m.u.start.period_us = 3000;
    m.u.start.mode = FA_MODE_INNER;
    m.u.start.watchdog_us = 0x01020304u;
    m.u.start.design_hash = 0xFEDCBA98u;
    return m;
}

static fa_msg msg_command(uint16_t seq, float v)
{
    fa_msg m = mk(FA_MSG_COMMAND, seq);
    m.u.command.mode = FA_MODE_CURRENT;
    m.u.command.value = v;
    return m;
}

static fa_msg msg_sample(int n_inter)
{
    fa_msg m = mk(FA_MSG_SAMPLE, 0xBEEF);
    int k;
    m.u.sample.index = 123456u;
    m.u.sample.t_us = 0xFFFFFF00u;
    m.u.sample.encoder = -70000;
    m.u.sample.tip = -0.3125f;
    m.u.sample.current = 2.75f;
    m.u.sample.current_cmd = -6.0f;
    m.u.sample.status = FA_STATUS_RUNNING | FA_STATUS_CMD_STALE;
    m.u.sample.cmd_seq = 65535;
    m.u.sample.n_inter = (uint8_t)n_inter;
    for (k = 0; k < n_inter; k++) m.u.sample.inter[k] = 0.01f * (float)(k + 1) - 0.02f;
    return m;
}

/* a SAMPLE full of zero bytes: many COBS code bytes */
static fa_msg msg_sample_zeros(void)
{
    fa_msg m = mk(FA_MSG_SAMPLE, 0);
    m.u.sample.n_inter = 2;
    return m;
}

static fa_msg msg_fault(void)
{
    fa_msg m = mk(FA_MSG_FAULT, 9);
    m.u.fault.code = FA_FAULT_WATCHDOG;
    m.u.fault.detail = 30001.0f;
    return m;
}

static fa_msg msg_ack(void)
{
    fa_msg m = mk(FA_MSG_ACK, 10);
    m.u.ack.type = FA_MSG_START;
    m.u.ack.result = FA_FAULT_BAD_START;
    m.u.ack.seq = 2;
    return m;
}

static fa_msg msg_status(void)
{
    fa_msg m = mk(FA_MSG_STATUS, 11);
    m.u.status.state = FA_RIG_RUNNING;
    m.u.status.fault = FA_FAULT_ANGLE_LIMIT;
    m.u.status.frames_ok = 1000000u;
    m.u.status.frames_dropped = 17;
    m.u.status.tx_dropped = 3;
    return m;
}

static fa_msg msg_rig_stop(void)
{
    fa_msg m = mk(FA_MSG_RIG_STOP, 13);
    m.u.rig_stop.reason = FA_STOP_LOCAL_ESTOP;
    m.u.rig_stop.code = FA_FAULT_ESTOP;
    m.u.rig_stop.detail = -0.25f;
    m.u.rig_stop.where = 0x80000001u;
    return m;
}

static fa_msg msg_clock(void)
{
    fa_msg m = mk(FA_MSG_CLOCK, 14);
    m.u.clock.source = FA_CLOCK_HSI;
    m.u.clock.event = FA_CLOCK_AT_RUNTIME;
    m.u.clock.sysclk_hz = 16000000u;
    return m;
}

/* field-by-field equality (floats by bit pattern) */
static int msg_equal(const fa_msg *a, const fa_msg *b)
{
    int k;
    if (a->type != b->type || a->seq != b->seq) return 0;
    switch (a->type) {
    case FA_MSG_HELLO: {
        const fa_msg_hello *x = &a->u.hello, *y = &b->u.hello;
        return strcmp(x->name, y->name) == 0 && x->sensors == y->sensors &&
               x->n_intermediate == y->n_intermediate && x->modes == y->modes &&
               x->counts_per_rev == y->counts_per_rev &&
               f32_bits(x->current_limit) == f32_bits(y->current_limit) &&
               f32_bits(x->angle_limit) == f32_bits(y->angle_limit) && x->min_period_us == y->min_period_us &&
               x->max_period_us == y->max_period_us && x->watchdog_us == y->watchdog_us &&
               x->design_hash == y->design_hash && memcmp(x->block_hash, y->block_hash, sizeof x->block_hash) == 0 &&
               x->baud == y->baud && x->clock == y->clock && x->design_flags == y->design_flags &&
               strcmp(x->design_name, y->design_name) == 0;
    }
    case FA_MSG_START:
        return a->u.start.period_us == b->u.start.period_us && a->u.start.mode == b->u.start.mode &&
               a->u.start.watchdog_us == b->u.start.watchdog_us && a->u.start.design_hash == b->u.start.design_hash;
    case FA_MSG_COMMAND:
        return a->u.command.mode == b->u.command.mode &&
               f32_bits(a->u.command.value) == f32_bits(b->u.command.value);
    case FA_MSG_SAMPLE: {
        const fa_msg_sample *x = &a->u.sample, *y = &b->u.sample;
        if (x->index != y->index || x->t_us != y->t_us || x->encoder != y->encoder ||
            f32_bits(x->tip) != f32_bits(y->tip) || f32_bits(x->current) != f32_bits(y->current) ||
            f32_bits(x->current_cmd) != f32_bits(y->current_cmd) || x->status != y->status ||
            x->cmd_seq != y->cmd_seq || x->n_inter != y->n_inter)
            return 0;
        for (k = 0; k < x->n_inter; k++)
            if (f32_bits(x->inter[k]) != f32_bits(y->inter[k])) return 0;
        return 1;
    }
    case FA_MSG_FAULT:
        return a->u.fault.code == b->u.fault.code && f32_bits(a->u.fault.detail) == f32_bits(b->u.fault.detail);
    case FA_MSG_ACK:
        return a->u.ack.type == b->u.ack.type && a->u.ack.result == b->u.ack.result && a->u.ack.seq == b->u.ack.seq;
    case FA_MSG_STATUS:
        return a->u.status.state == b->u.status.state && a->u.status.fault == b->u.status.fault &&
               a->u.status.frames_ok == b->u.status.frames_ok &&
               a->u.status.frames_dropped == b->u.status.frames_dropped &&
               a->u.status.tx_dropped == b->u.status.tx_dropped;
    case FA_MSG_RIG_STOP:
        return a->u.rig_stop.reason == b->u.rig_stop.reason && a->u.rig_stop.code == b->u.rig_stop.code &&
               f32_bits(a->u.rig_stop.detail) == f32_bits(b->u.rig_stop.detail) &&
               a->u.rig_stop.where == b->u.rig_stop.where;
    case FA_MSG_CLOCK:
        return a->u.clock.source == b->u.clock.source && a->u.clock.event == b->u.clock.event &&
               a->u.clock.sysclk_hz == b->u.clock.sysclk_hz;
    default:
        return 1;
    }
}

/* wrap an arbitrary payload in a frame the way the encoder does (for malformed payloads) */
static size_t frame_from_payload(const uint8_t *payload, size_t n, uint8_t *out)
{
    size_t s = fa_cobs_encode(payload, n, out);
    uint16_t c = ref_crc(out, s);
    out[s] = (uint8_t)(0x80 | (c & 0x7F));
    out[s + 1] = (uint8_t)(0x80 | ((c >> 7) & 0x7F));
    out[s + 2] = (uint8_t)(0x80 | (c >> 14));
    out[s + 3] = 0;
    return s + 4;
}

/* ---- CRC and COBS -------------------------------------------------------------------- */

START_TEST(test_crc_check_value)
{
    const uint8_t check[] = "123456789";
    uint8_t buf[300];
    int i;
    ck_assert_uint_eq(fa_crc16(check, 9), 0x29B1u);
    ck_assert_uint_eq(ref_crc(check, 9), 0x29B1u);
    for (i = 0; i < 300; i++) buf[i] = (uint8_t)(rng() >> 7);
    ck_assert_uint_eq(fa_crc16(buf, 300), ref_crc(buf, 300));
    /* incremental update equals one pass */
    ck_assert_uint_eq(fa_crc16_update(fa_crc16(buf, 100), buf + 100, 200), fa_crc16(buf, 300));
}
END_TEST

static void cobs_case(const uint8_t *in, size_t n, const uint8_t *expect, size_t m)
{
    uint8_t out[300], back[300];
    size_t s = fa_cobs_encode(in, n, out);
    long d;
    ck_assert_uint_eq(s, m);
    ck_assert_int_eq(memcmp(out, expect, m), 0);
    d = fa_cobs_decode(out, s, back, sizeof back);
    ck_assert_int_eq(d, (long)n);
    ck_assert_int_eq(memcmp(back, in, n), 0);
}

START_TEST(test_cobs_reference_examples)
{
    uint8_t in[300], ex[300];
    int i;
    { const uint8_t a[] = {0x00}, e[] = {0x01, 0x01}; cobs_case(a, 1, e, 2); }
    { const uint8_t a[] = {0x00, 0x00}, e[] = {0x01, 0x01, 0x01}; cobs_case(a, 2, e, 3); }
    { const uint8_t a[] = {0x00, 0x11, 0x00}, e[] = {0x01, 0x02, 0x11, 0x01}; cobs_case(a, 3, e, 4); }
    { const uint8_t a[] = {0x11, 0x22, 0x00, 0x33}, e[] = {0x03, 0x11, 0x22, 0x02, 0x33}; cobs_case(a, 4, e, 5); }
    { const uint8_t a[] = {0x11, 0x22, 0x33, 0x44}, e[] = {0x05, 0x11, 0x22, 0x33, 0x44}; cobs_case(a, 4, e, 5); }
    { const uint8_t a[] = {0x11, 0x00, 0x00, 0x00}, e[] = {0x02, 0x11, 0x01, 0x01, 0x01}; cobs_case(a, 4, e, 5); }
    /* 01..FE (254 bytes) -> FF 01..FE */
    for (i = 0; i < 254; i++) { in[i] = (uint8_t)(i + 1); ex[i + 1] = (uint8_t)(i + 1); }
    ex[0] = 0xFF;
    cobs_case(in, 254, ex, 255);
    /* 00..FE (255 bytes) -> 01 FF 01..FE */
    for (i = 0; i < 255; i++) in[i] = (uint8_t)i;
    ex[0] = 0x01; ex[1] = 0xFF;
    for (i = 1; i < 255; i++) ex[i + 1] = (uint8_t)i;
    cobs_case(in, 255, ex, 256);
    /* 01..FF (255 bytes) -> FF 01..FE 02 FF */
    for (i = 0; i < 255; i++) in[i] = (uint8_t)(i + 1);
    ex[0] = 0xFF;
    for (i = 0; i < 254; i++) ex[i + 1] = (uint8_t)(i + 1);
    ex[255] = 0x02; ex[256] = 0xFF;
    cobs_case(in, 255, ex, 257);
}
END_TEST

START_TEST(test_cobs_decode_rejects_malformed)
{
    uint8_t out[16];
    { const uint8_t a[] = {0x03, 0x11}; ck_assert_int_eq(fa_cobs_decode(a, 2, out, 16), -1); }     /* overrun */
    { const uint8_t a[] = {0x02, 0x00}; ck_assert_int_eq(fa_cobs_decode(a, 2, out, 16), -1); }     /* zero inside */
    { const uint8_t a[] = {0x00}; ck_assert_int_eq(fa_cobs_decode(a, 1, out, 16), -1); }           /* zero code */
    { const uint8_t a[] = {0x05, 1, 2, 3, 4}; ck_assert_int_eq(fa_cobs_decode(a, 5, out, 3), -1); } /* cap */
}
END_TEST

/* ---- encode / decode ----------------------------------------------------------------- */

static fa_msg all_msgs[16];
static int n_all_msgs;

static void build_all(void)
{
    n_all_msgs = 0;
    all_msgs[n_all_msgs++] = mk(FA_MSG_HELLO_REQ, 0);
    all_msgs[n_all_msgs++] = msg_hello();
    all_msgs[n_all_msgs++] = msg_start();
    all_msgs[n_all_msgs++] = msg_command(7, 1.5f);
    all_msgs[n_all_msgs++] = msg_sample(0);
    all_msgs[n_all_msgs++] = msg_sample(1);
    all_msgs[n_all_msgs++] = msg_sample(FA_PROTO_MAX_INTER);
    all_msgs[n_all_msgs++] = msg_sample_zeros();
    all_msgs[n_all_msgs++] = mk(FA_MSG_STOP, 0xFFFF);
    all_msgs[n_all_msgs++] = mk(FA_MSG_ESTOP, 0x0100);
    all_msgs[n_all_msgs++] = msg_fault();
    all_msgs[n_all_msgs++] = msg_ack();
    all_msgs[n_all_msgs++] = mk(FA_MSG_STATUS_REQ, 12);
    all_msgs[n_all_msgs++] = msg_status();
    all_msgs[n_all_msgs++] = msg_rig_stop();
    all_msgs[n_all_msgs++] = msg_clock();
}

START_TEST(test_round_trip_every_message)
{
    uint8_t f[FA_PROTO_MAX_FRAME];
    int i, seen_types = 0;
    build_all();
    for (i = 0; i < n_all_msgs; i++) {
        fa_proto_decoder d;
        fa_msg out;
        size_t n = fa_proto_encode(&all_msgs[i], f, sizeof f), k;
        int got = 0;
        ck_assert_uint_gt(n, 0);
        ck_assert_uint_eq(f[n - 1], 0);
        for (k = 0; k + 1 < n; k++) ck_assert_uint_ne(f[k], 0);    /* no delimiter inside */
        ck_assert(trailer_crc_ok(f, n - 1));
        fa_proto_decoder_init(&d);
        for (k = 0; k < n; k++) got += fa_proto_decoder_push(&d, f[k], &out);
        ck_assert_int_eq(got, 1);
        ck_assert_msg(msg_equal(&all_msgs[i], &out), "message %d (type %d) differs", i, all_msgs[i].type);
        seen_types |= 1 << all_msgs[i].type;
    }
    ck_assert_int_eq(seen_types, 0xFFE | 1 << FA_MSG_RIG_STOP | 1 << FA_MSG_CLOCK);   /* types 1..11, 0x10, 0x11 */
}
END_TEST

START_TEST(test_special_values_and_limits)
{
    uint8_t f[FA_PROTO_MAX_FRAME];
    fa_msg m = msg_hello(), out;
    size_t n;
    /* the longest message (a HELLO) is exactly the maximum frame */
    ck_assert_uint_eq(fa_proto_encode(&m, f, sizeof f), FA_PROTO_MAX_FRAME);
    ck_assert_uint_eq(fa_proto_encode(&m, f, FA_PROTO_MAX_FRAME - 1), 0);
    m = msg_sample(FA_PROTO_MAX_INTER);
    ck_assert_uint_eq(fa_proto_encode(&m, f, sizeof f), FA_PROTO_HEADER_LEN + FA_PROTO_SAMPLE_LEN + 4 * FA_PROTO_MAX_INTER + 5);
    /* NaN, infinities, -0 and INT32_MIN travel bit-exactly */
    m.u.sample.tip = (float)NAN;
    m.u.sample.current = -(float)INFINITY;
    m.u.sample.current_cmd = -0.0f;
    m.u.sample.encoder = INT32_MIN;
    m.u.sample.inter[5] = 1e-45f;      /* subnormal */
    n = fa_proto_encode(&m, f, sizeof f);
    ck_assert_int_eq(fa_proto_decode_frame(f, n - 1, &out), FA_PROTO_OK);
    ck_assert(msg_equal(&m, &out));
    ck_assert_int_eq(out.u.sample.encoder, INT32_MIN);
    /* invalid messages are not encoded */
    m.u.sample.n_inter = FA_PROTO_MAX_INTER + 1;
    ck_assert_uint_eq(fa_proto_encode(&m, f, sizeof f), 0);
    m = mk(0x42, 0);
    ck_assert_uint_eq(fa_proto_encode(&m, f, sizeof f), 0);
    /* names: 15 characters kept, the 16th byte is always the terminator */
    m = msg_hello();
    memcpy(m.u.hello.name, "0123456789abcdefXYZ", FA_PROTO_NAME_LEN);
    n = fa_proto_encode(&m, f, sizeof f);
    ck_assert_int_eq(fa_proto_decode_frame(f, n - 1, &out), FA_PROTO_OK);
    ck_assert_str_eq(out.u.hello.name, "0123456789abcde");
    /* design names: 23 characters kept */
    m = msg_hello();
    memcpy(m.u.hello.design_name, "0123456789abcdefghijklmnopq", FA_PROTO_DESIGN_NAME_LEN);
    n = fa_proto_encode(&m, f, sizeof f);
    ck_assert_int_eq(fa_proto_decode_frame(f, n - 1, &out), FA_PROTO_OK);
    ck_assert_str_eq(out.u.hello.design_name, "0123456789abcdefghijklm");
}
END_TEST

/* RIG_STOP and CLOCK: their bodies byte by byte (docs/protocol.md), the exact length
 * enforced, and the types between STATUS and RIG_STOP still unknown. */
START_TEST(test_rig_stop_and_clock_frames)
{
    static const uint8_t stop_payload[] = {0x02, 0x10, 0x0D, 0x00, 0x01, 0x04, 0x00, 0x00, 0x00, 0x80, 0xBE,
                                           0x01, 0x00, 0x00, 0x80};
    static const uint8_t clock_payload[] = {0x02, 0x11, 0x0E, 0x00, 0x01, 0x01, 0x00, 0x24, 0xF4, 0x00};
    uint8_t raw[FA_PROTO_MAX_PAYLOAD + 8], f[FA_PROTO_MAX_FRAME + 16];
    fa_msg m = msg_rig_stop(), c = msg_clock(), out;
    size_t n;
    int t;
    ck_assert_uint_eq(fa_proto_serialise(&m, raw), sizeof stop_payload);
    ck_assert_int_eq(memcmp(raw, stop_payload, sizeof stop_payload), 0);
    ck_assert_int_eq(fa_proto_parse(raw, sizeof stop_payload, &out), FA_PROTO_OK);
    ck_assert(msg_equal(&m, &out));
    ck_assert_int_eq(fa_proto_parse(raw, sizeof stop_payload - 1, &out), FA_PROTO_ELENGTH);
    ck_assert_uint_eq(fa_proto_serialise(&c, raw), sizeof clock_payload);
    ck_assert_int_eq(memcmp(raw, clock_payload, sizeof clock_payload), 0);
    ck_assert_int_eq(fa_proto_parse(raw, sizeof clock_payload, &out), FA_PROTO_OK);
    ck_assert(msg_equal(&c, &out));
    raw[sizeof clock_payload] = 0;
    ck_assert_int_eq(fa_proto_parse(raw, sizeof clock_payload + 1, &out), FA_PROTO_ELENGTH);
    n = fa_proto_encode(&m, f, sizeof f);
    ck_assert_uint_eq(n, sizeof stop_payload + 1 + FA_PROTO_TRAILER_LEN + 1);
    ck_assert_int_eq(fa_proto_decode_frame(f, n - 1, &out), FA_PROTO_OK);
    ck_assert(msg_equal(&m, &out));
    for (t = FA_MSG_STATUS + 1; t < FA_MSG_RIG_STOP; t++) ck_assert_int_eq(fa_proto_body_len(t, 0), -1);
    ck_assert_int_eq(fa_proto_body_len(FA_MSG_CLOCK + 1, 0), -1);
}
END_TEST

/* The example in docs/protocol.md: COMMAND seq 7, current mode, 1.5 A. */
START_TEST(test_documented_command_frame)
{
    static const uint8_t payload[] = {0x02, 0x04, 0x07, 0x00, 0x00, 0x00, 0x00, 0xC0, 0x3F};
    static const uint8_t expect[] = {0x04, 0x02, 0x04, 0x07, 0x01, 0x01, 0x01, 0x03, 0xC0, 0x3F,
                                     0xBF, 0x9B, 0x82, 0x00};
    uint8_t f[FA_PROTO_MAX_FRAME], raw[FA_PROTO_MAX_PAYLOAD];
    fa_msg m = msg_command(7, 1.5f);
    size_t n = fa_proto_encode(&m, f, sizeof f);
    ck_assert_uint_eq(fa_proto_serialise(&m, raw), sizeof payload);
    ck_assert_int_eq(memcmp(raw, payload, sizeof payload), 0);
    ck_assert_uint_eq(n, sizeof expect);
    ck_assert_int_eq(memcmp(f, expect, n), 0);
    ck_assert(trailer_crc_ok(expect, sizeof expect - 1));
}
END_TEST

START_TEST(test_rejects_bad_version_type_length)
{
    uint8_t raw[FA_PROTO_MAX_PAYLOAD + 8], f[FA_PROTO_MAX_FRAME + 16];
    fa_msg m = msg_command(3, -2.0f), out;
    fa_proto_decoder d;
    size_t n, k;
    int got = 0;
    fa_proto_decoder_init(&d);
    n = fa_proto_serialise(&m, raw);
    raw[0] = 3;                                             /* future version */
    n = frame_from_payload(raw, n, f);
    for (k = 0; k < n; k++) got += fa_proto_decoder_push(&d, f[k], &out);
    ck_assert_uint_eq(d.stats.bad_version, 1);
    ck_assert_uint_eq(d.last_bad_version, 3);
    n = fa_proto_serialise(&m, raw);
    raw[1] = 0x7E;                                          /* unknown type */
    n = frame_from_payload(raw, n, f);
    for (k = 0; k < n; k++) got += fa_proto_decoder_push(&d, f[k], &out);
    ck_assert_uint_eq(d.stats.bad_type, 1);
    n = fa_proto_serialise(&m, raw);
    raw[n] = 0x55;                                          /* one byte too long */
    n = frame_from_payload(raw, n + 1, f);
    for (k = 0; k < n; k++) got += fa_proto_decoder_push(&d, f[k], &out);
    m = msg_sample(2);
    n = fa_proto_serialise(&m, raw);
    raw[FA_PROTO_HEADER_LEN + 28] = 3;                      /* claims one more sensor than sent */
    n = frame_from_payload(raw, n, f);
    for (k = 0; k < n; k++) got += fa_proto_decoder_push(&d, f[k], &out);
    raw[FA_PROTO_HEADER_LEN + 28] = 7;                      /* more than the maximum */
    n = frame_from_payload(raw, FA_PROTO_HEADER_LEN + FA_PROTO_SAMPLE_LEN + 8, f);
    for (k = 0; k < n; k++) got += fa_proto_decoder_push(&d, f[k], &out);
    ck_assert_msg(d.stats.bad_length == 3, "bad_length %u crc %u cobs %u runt %u over %u", (unsigned)d.stats.bad_length,
                  (unsigned)d.stats.bad_crc, (unsigned)d.stats.bad_cobs, (unsigned)d.stats.runt, (unsigned)d.stats.oversize);
    /* a runt and an oversize frame */
    { const uint8_t r[] = {0x02, 0x01, 0x81, 0x00}; for (k = 0; k < 4; k++) got += fa_proto_decoder_push(&d, r[k], &out); }
    ck_assert_uint_eq(d.stats.runt, 1);
    for (k = 0; k < 3 * FA_PROTO_MAX_FRAME; k++) got += fa_proto_decoder_push(&d, 0x33, &out);
    got += fa_proto_decoder_push(&d, 0x00, &out);
    ck_assert_uint_eq(d.stats.oversize, 1);
    ck_assert_int_eq(got, 0);
    ck_assert_uint_eq(d.stats.frames_ok, 0);
    /* and the decoder is in sync again */
    m = msg_fault();
    n = fa_proto_encode(&m, f, sizeof f);
    for (k = 0; k < n; k++) got += fa_proto_decoder_push(&d, f[k], &out);
    ck_assert_int_eq(got, 1);
    ck_assert(msg_equal(&m, &out));
}
END_TEST

/* ---- corruption ---------------------------------------------------------------------- */

/* Every substitution of every byte (delimiter included) of a frame, followed by a valid
 * sentinel frame: the corrupted frame is never delivered.  With a flush 0x00 between
 * them the sentinel must arrive; without it, the sentinel may be swallowed by a frame
 * whose delimiter was hit, but nothing else may come out. */
static void exhaustive_corruption(const fa_msg *m)
{
    uint8_t f[FA_PROTO_MAX_FRAME], sf[FA_PROTO_MAX_FRAME];
    fa_msg sentinel = msg_status(), out;
    size_t n = fa_proto_encode(m, f, sizeof f), ns = fa_proto_encode(&sentinel, sf, sizeof sf), p, k;
    int v, flush;
    long cases = 0;
    ck_assert_uint_gt(n, 0);
    for (flush = 0; flush <= 1; flush++)
        for (p = 0; p < n; p++)
            for (v = 0; v < 256; v++) {
                fa_proto_decoder d;
                int got_sentinel = 0, got_other = 0;
                if (v == f[p]) continue;
                fa_proto_decoder_init(&d);
                fa_proto_decoder_push(&d, 0x00, &out);
                for (k = 0; k < n; k++) {
                    uint8_t b = (k == p) ? (uint8_t)v : f[k];
                    if (fa_proto_decoder_push(&d, b, &out)) got_other++;
                }
                if (flush && fa_proto_decoder_push(&d, 0x00, &out)) got_other++;
                for (k = 0; k < ns; k++)
                    if (fa_proto_decoder_push(&d, sf[k], &out)) {
                        if (msg_equal(&out, &sentinel)) got_sentinel++;
                        else got_other++;
                    }
                ck_assert_msg(got_other == 0, "type %d: byte %u := 0x%02x accepted", m->type, (unsigned)p, v);
                if (flush) {
                    ck_assert_int_eq(got_sentinel, 1);
                    ck_assert_uint_ge(fa_proto_dropped(&d.stats), 1);
                }
                cases++;
            }
    ck_assert_int_eq(cases, 2L * 255L * (long)n);
}

START_TEST(test_every_single_byte_corruption_rejected)
{
    fa_msg m;
    m = msg_command(7, 1.5f);
    exhaustive_corruption(&m);
    m = msg_sample(FA_PROTO_MAX_INTER);
    exhaustive_corruption(&m);
    m = msg_sample_zeros();                   /* mostly COBS code bytes */
    exhaustive_corruption(&m);
    m = msg_hello();
    exhaustive_corruption(&m);
    m = mk(FA_MSG_ESTOP, 0);                  /* the shortest frame, payload 01 07 00 00 */
    exhaustive_corruption(&m);
    m = msg_start();
    exhaustive_corruption(&m);
}
END_TEST

/* Random streams never crash the decoder, every delivered frame has a good CRC, and
 * every delimited frame is accounted for exactly once (delivered or dropped). */
static void random_stream(uint32_t seed, unsigned zero_one_in, long n_bytes)
{
    fa_proto_decoder d;
    fa_msg out;
    long i, delimited = 0, delivered = 0, run = 0;
    rng_state = seed;
    fa_proto_decoder_init(&d);
    for (i = 0; i < n_bytes; i++) {
        uint32_t r = rng();
        uint8_t b = (r % zero_one_in == 0) ? 0 : (uint8_t)(1 + (r >> 8) % 255);
        if (b == 0) {
            if (run > 0) delimited++;
            run = 0;
        } else run++;
        if (fa_proto_decoder_push(&d, b, &out)) {
            delivered++;
            ck_assert(trailer_crc_ok(d.buf, d.frame_len));
            ck_assert(out.type <= FA_MSG_STATUS || out.type == FA_MSG_RIG_STOP || out.type == FA_MSG_CLOCK);
        }
    }
    ck_assert_int_eq((long)d.stats.frames_ok, delivered);
    ck_assert_int_eq((long)(d.stats.frames_ok + fa_proto_dropped(&d.stats)), delimited);
    ck_assert_int_gt(delimited, 100);
}

START_TEST(test_random_streams)
{
    random_stream(0x12345678u, 256, 200000);   /* uniform bytes: long frames, mostly oversize */
    random_stream(0x9E3779B9u, 12, 200000);    /* short frames: CRC, COBS, runt paths */
    random_stream(0xC0FFEEu, 40, 200000);
}
END_TEST

/* Valid frames interleaved with noise: every delivered message is one that was sent,
 * in order, and every frame not touched by noise arrives. */
START_TEST(test_random_noise_between_frames)
{
    uint8_t stream[400000], f[FA_PROTO_MAX_FRAME];
    static uint16_t sent_seq[20000];
    static int clean[20000];
    size_t len = 0, n, k;
    int n_sent = 0, i, j = 0, delivered = 0, n_clean = 0, clean_delivered = 0;
    fa_proto_decoder d;
    fa_msg out;
    rng_state = 0xA5A5A5A5u;
    build_all();
    while (len + 2 * FA_PROTO_MAX_FRAME + 64 < sizeof stream && n_sent < 20000) {
        fa_msg m = all_msgs[rng() % (uint32_t)n_all_msgs];
        int noisy = (rng() % 4 == 0);
        m.seq = (uint16_t)n_sent;
        n = fa_proto_encode(&m, f, sizeof f);
        if (noisy) {   /* garbage first, possibly with zeros, then the frame (maybe damaged) */
            int g = (int)(rng() % 40);
            for (i = 0; i < g; i++) stream[len++] = (uint8_t)(rng() % 7 == 0 ? 0 : rng());
            if (rng() % 2) f[rng() % (n - 1)] ^= (uint8_t)(1u << (rng() % 8));
        }
        memcpy(stream + len, f, n);
        len += n;
        sent_seq[n_sent] = m.seq;
        clean[n_sent] = !noisy;
        n_clean += !noisy;
        n_sent++;
    }
    fa_proto_decoder_init(&d);
    for (k = 0; k < len; k++)
        if (fa_proto_decoder_push(&d, stream[k], &out)) {
            ck_assert(trailer_crc_ok(d.buf, d.frame_len));
            /* in order: find it at or after the last delivered one */
            while (j < n_sent && sent_seq[j] != out.seq) j++;
            ck_assert_int_lt(j, n_sent);
            if (clean[j]) clean_delivered++;
            delivered++;
            j++;
        }
    ck_assert_int_ge(len, 300000);
    ck_assert_int_eq(clean_delivered, n_clean);
    ck_assert_int_le(delivered, n_sent);
}
END_TEST

START_TEST(test_resync_after_garbage_within_frame)
{
    uint8_t f1[FA_PROTO_MAX_FRAME], f2[FA_PROTO_MAX_FRAME];
    fa_msg a = msg_command(20, 0.25f), b = msg_command(21, -0.5f), out;
    fa_proto_decoder d;
    size_t n1 = fa_proto_encode(&a, f1, sizeof f1), n2 = fa_proto_encode(&b, f2, sizeof f2), k;
    int got = 0;
    fa_proto_decoder_init(&d);
    /* half of frame 1, then frame 2 starts (the sender restarted mid-frame) */
    for (k = 0; k < n1 / 2; k++) got += fa_proto_decoder_push(&d, f1[k], &out);
    for (k = 0; k < n2; k++) got += fa_proto_decoder_push(&d, f2[k], &out);
    ck_assert_int_eq(got, 0);                /* the merged frame is rejected */
    ck_assert_uint_eq(fa_proto_dropped(&d.stats), 1);
    /* the next whole frame decodes */
    for (k = 0; k < n1; k++) got += fa_proto_decoder_push(&d, f1[k], &out);
    ck_assert_int_eq(got, 1);
    ck_assert(msg_equal(&a, &out));
    /* garbage with its own delimiters in the middle of a frame */
    got = 0;
    for (k = 0; k < 5; k++) got += fa_proto_decoder_push(&d, f2[k], &out);
    { const uint8_t g[] = {0xFF, 0x00, 0x13, 0x37, 0x00, 0x00, 0x42}; for (k = 0; k < sizeof g; k++) got += fa_proto_decoder_push(&d, g[k], &out); }
    for (k = 5; k < n2; k++) got += fa_proto_decoder_push(&d, f2[k], &out);
    for (k = 0; k < n2; k++) got += fa_proto_decoder_push(&d, f2[k], &out);
    ck_assert_int_eq(got, 1);
    ck_assert(msg_equal(&b, &out));
    ck_assert_uint_eq(d.stats.frames_ok, 2);
}
END_TEST

/* The encoder serialises in place and stuffs four bytes at a time, the CRC reads four at
 * a time, and feed() copies runs of bytes: each against the plain construction, on
 * messages whose fields are random bytes, zeros often, at every length and alignment. */
static uint8_t zero_heavy_byte(void) { uint32_t r = rng(); return (r & 3u) ? 0 : (uint8_t)(r >> 8); }

START_TEST(test_fast_paths_match_reference_construction)
{
    static const uint8_t types[] = {FA_MSG_HELLO_REQ, FA_MSG_HELLO, FA_MSG_START, FA_MSG_COMMAND, FA_MSG_SAMPLE,
                                    FA_MSG_STOP, FA_MSG_ESTOP, FA_MSG_FAULT, FA_MSG_ACK, FA_MSG_STATUS_REQ,
                                    FA_MSG_STATUS, FA_MSG_RIG_STOP, FA_MSG_CLOCK};
    uint8_t buf[300 + 4], payload[FA_PROTO_MAX_PAYLOAD], ref[FA_PROTO_MAX_FRAME + 8], enc[FA_PROTO_MAX_FRAME + 8];
    int i, k;
    size_t n, off, len;
    rng_state = 2024;
    for (i = 0; i < (int)sizeof buf; i++) buf[i] = zero_heavy_byte();
    for (off = 0; off < 4; off++)
        for (len = 0; len <= 300; len++) ck_assert_uint_eq(fa_crc16(buf + off, len), ref_crc(buf + off, len));
    for (i = 0; i < 20000; i++) {
        fa_msg m, back;
        uint8_t *raw = (uint8_t *)&m;
        for (k = 0; k < (int)sizeof m; k++) raw[k] = zero_heavy_byte();
        m.type = types[i % (int)sizeof types];
        if (m.type == FA_MSG_SAMPLE) m.u.sample.n_inter = (uint8_t)(rng() % (FA_PROTO_MAX_INTER + 1));
        if (m.type == FA_MSG_HELLO) m.u.hello.name[rng() % FA_PROTO_NAME_LEN] = '\0';
        n = fa_proto_serialise(&m, payload);
        ck_assert_uint_gt(n, 0);
        len = frame_from_payload(payload, n, ref);
        memset(enc, 0xAA, sizeof enc);
        ck_assert_uint_eq(fa_proto_encode(&m, enc, len), len);   /* exactly the room it needs */
        ck_assert_int_eq(memcmp(enc, ref, len), 0);
        ck_assert_uint_eq(enc[len], 0xAA);                         /* and not a byte more */
        ck_assert_uint_eq(fa_proto_encode(&m, enc, len - 1), 0);
        ck_assert_int_eq(fa_proto_decode_frame(enc, len - 1, &back), FA_PROTO_OK);
        ck_assert(msg_equal(&m, &back));
    }
}
END_TEST

/* feed() in random chunks counts and delivers exactly what push() does, on noise */
START_TEST(test_feed_equals_push_on_noise)
{
    static uint8_t stream[100000];
    fa_proto_decoder a, b;
    fa_msg ma, mb;
    size_t i, pos, used;
    long got_a = 0, got_b = 0;
    int mode;
    for (mode = 0; mode < 3; mode++) {
        rng_state = 99u + (uint32_t)mode;
        for (i = 0; i < sizeof stream; i++) {
            uint32_t r = rng();
            stream[i] = (r % (mode == 0 ? 12u : mode == 1 ? 40u : 256u) == 0) ? 0 : (uint8_t)(1 + (r >> 8) % 255);
        }
        for (i = 0; i + FA_PROTO_MAX_FRAME < sizeof stream; i += 200) {   /* and some valid frames */
            fa_msg m = msg_sample((int)(i / 200) % (FA_PROTO_MAX_INTER + 1));
            i += fa_proto_encode(&m, stream + i, FA_PROTO_MAX_FRAME);
        }
        fa_proto_decoder_init(&a);
        fa_proto_decoder_init(&b);
        for (i = 0; i < sizeof stream; i++)
            if (fa_proto_decoder_push(&a, stream[i], &ma)) got_a++;
        for (pos = 0; pos < sizeof stream;) {
            size_t chunk = 1 + rng() % 300;
            if (chunk > sizeof stream - pos) chunk = sizeof stream - pos;
            if (fa_proto_decoder_feed(&b, stream + pos, chunk, &used, &mb)) {
                got_b++;
                ck_assert(trailer_crc_ok(b.buf, b.frame_len));
            }
            pos += used;
        }
        ck_assert_int_eq(got_a, got_b);
        ck_assert_int_gt(got_a, 0);
        ck_assert_int_eq(memcmp(&a.stats, &b.stats, sizeof a.stats), 0);
        ck_assert_uint_eq(a.len, b.len);
        ck_assert_int_eq(a.overflow, b.overflow);
    }
}
END_TEST

START_TEST(test_partial_reads)
{
    static uint8_t stream[64 * FA_PROTO_MAX_FRAME];
    fa_msg sent[64], out;
    size_t len = 0, pos, used;
    int i, n, got;
    fa_proto_decoder d;
    build_all();
    for (i = 0; i < 64; i++) {
        sent[i] = all_msgs[i % n_all_msgs];
        sent[i].seq = (uint16_t)(1000 + i);
        len += fa_proto_encode(&sent[i], stream + len, sizeof stream - len);
    }
    /* byte at a time */
    fa_proto_decoder_init(&d);
    for (pos = 0, n = 0; pos < len; pos++)
        if (fa_proto_decoder_push(&d, stream[pos], &out)) {
            ck_assert_int_lt(n, 64);
            ck_assert(msg_equal(&sent[n], &out));
            n++;
        }
    ck_assert_int_eq(n, 64);
    /* random chunks through feed(), including chunks that end mid-frame and chunks of several frames */
    rng_state = 77;
    fa_proto_decoder_init(&d);
    for (pos = 0, n = 0; pos < len;) {
        size_t chunk = 1 + rng() % 150, off = 0;
        if (chunk > len - pos) chunk = len - pos;
        while (off < chunk) {
            got = fa_proto_decoder_feed(&d, stream + pos + off, chunk - off, &used, &out);
            off += used;
            if (got) {
                ck_assert_int_lt(n, 64);
                ck_assert(msg_equal(&sent[n], &out));
                n++;
            }
        }
        pos += chunk;
    }
    ck_assert_int_eq(n, 64);
    ck_assert_uint_eq(fa_proto_dropped(&d.stats), 0);
}
END_TEST

/* ---- the design hash (flexarm/design_hash.h) ---------------------------------------- */

static fa_inner_coeffs dh_inner(void)
{
    fa_inner_coeffs c;
    const fa_real an[3] = {FA_R(17.442), FA_R(-2.442), FA_R(0.1)}, ad[2] = {FA_R(-0.3), FA_R(0.02)};
    const fa_real bn[3] = {FA_R(6.667), FA_R(-5.667), FA_R(0.0)}, bd[2] = {FA_R(0.1), FA_R(0.0)};
    memset(&c, 0, sizeof c);
    ck_assert_int_eq(fa_inner_loop_init(&c, an, ad, bn, bd, FA_R(0.112985)), FA_OK);
    ck_assert_int_eq(fa_sos_set_section(&c.a, 1, FA_R(1.5), FA_R(-0.5), FA_R(0.25), FA_R(-0.75), FA_R(0.125)), FA_OK);
    c.a.n_sections = 2;
    c.coulomb_pos_A = FA_R(0.132);
    c.coulomb_neg_A = FA_R(0.128);
    c.sign_limit = FA_R(0.002);
    c.decoupling = FA_DECOUPLE_EXACT;
    c.n_masses = 3;
    c.H[0] = FA_R(1.25); c.H[1] = FA_R(-2.5); c.H[2] = FA_R(0.75);
    c.h = FA_R(0.5);
    c.c0 = FA_R(3.0);
    c.i_limit = FA_R(6.0);
    return c;
}

/* which blocks differ between two inner loops: a bit per block */
static unsigned dh_diff(const fa_inner_coeffs *x, const fa_inner_coeffs *y)
{
    uint32_t a[FA_DESIGN_BLOCKS], b[FA_DESIGN_BLOCKS];
    unsigned d = 0;
    memset(a, 0, sizeof a);
    memset(b, 0, sizeof b);
    fa_design_hash_inner(x, a);
    fa_design_hash_inner(y, b);
    for (int k = 0; k < FA_DESIGN_BLOCKS; k++)
        if (a[k] != b[k]) d |= 1u << k;
    if (d) ck_assert_uint_ne(fa_design_hash_total(a), fa_design_hash_total(b));
    if (d) ck_assert_uint_ne(fa_design_hash_coeffs(a), fa_design_hash_coeffs(b));
    return d;
}

/* Property: changing any one coefficient the rig uses changes its block's hash (and only
 * that block's), and the design hash; every field of fa_inner_coeffs is visited. */
START_TEST(test_design_hash_every_coefficient)
{
    const fa_inner_coeffs base = dh_inner();
    fa_inner_coeffs c;
    /* a(z), b(z): gain and every coefficient of every used section */
    for (int which = 0; which < 2; which++) {
        for (int k = -1; k < (which ? base.b.n_sections : base.a.n_sections); k++)
            for (int j = 0; j < (k < 0 ? 1 : 5); j++) {
                c = base;
                fa_sos_coeffs *sos = which ? &c.b : &c.a;
                fa_real *v = k < 0 ? &sos->gain : (&sos->sec[k].b0) + j;
                *v = *v * FA_R(1.001) + FA_R(1e-3);
                ck_assert_msg(dh_diff(&base, &c) == 1u << FA_DESIGN_BLOCK_INNER, "%c section %d coefficient %d", which ? 'b' : 'a', k, j);
            }
        c = base;
        (which ? &c.b : &c.a)->n_sections++;
        ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_INNER);
    }
    c = base; c.inv_K *= FA_R(1.01);
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_INNER);
    c = base; c.coulomb_pos_A += FA_R(1e-4);
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_COULOMB);
    c = base; c.coulomb_neg_A += FA_R(1e-4);
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_COULOMB);
    c = base; c.sign_limit *= FA_R(2.0);
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_COULOMB);
    for (int k = 0; k < base.n_masses; k++) {
        c = base; c.H[k] += FA_R(0.01);
        ck_assert_msg(dh_diff(&base, &c) == 1u << FA_DESIGN_BLOCK_DECOUPLING, "H[%d]", k);
    }
    c = base; c.h += FA_R(0.01);
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_DECOUPLING);
    c = base; c.n_masses = 2;
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_DECOUPLING);
    c = base; c.decoupling = FA_DECOUPLE_NONE;
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_DECOUPLING);
    c = base; c.decoupling = FA_DECOUPLE_CONSTANT;
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_DECOUPLING);
    {   /* constant decoupling: C0 and the tip's index count */
        fa_inner_coeffs k0 = base;
        k0.decoupling = FA_DECOUPLE_CONSTANT;
        c = k0; c.c0 += FA_R(0.1);
        ck_assert_uint_eq(dh_diff(&k0, &c), 1u << FA_DESIGN_BLOCK_DECOUPLING);
        c = k0; c.n_masses = 2;
        ck_assert_uint_eq(dh_diff(&k0, &c), 1u << FA_DESIGN_BLOCK_DECOUPLING);
        c = k0; c.H[0] += FA_R(1.0);   /* not used by constant decoupling */
        ck_assert_uint_eq(dh_diff(&k0, &c), 0u);
    }
    c = base; c.i_limit += FA_R(0.5);
    ck_assert_uint_eq(dh_diff(&base, &c), 1u << FA_DESIGN_BLOCK_CLAMP);
    c = base; c.direct = 1;
    ck_assert(dh_diff(&base, &c) & (1u << FA_DESIGN_BLOCK_CLAMP));
    ck_assert(dh_diff(&base, NULL) != 0u);
    /* what the rig does not use does not count: decoupling none ignores ℋ, h and C0; no
     * Coulomb compensation ignores the sign limit; -0 is +0; sections beyond n_sections */
    {
        fa_inner_coeffs n0 = base;
        n0.decoupling = FA_DECOUPLE_NONE;
        c = n0; c.H[1] = FA_R(9.0); c.h = FA_R(-1.0); c.c0 = FA_R(7.0); c.n_masses = 1;
        ck_assert_uint_eq(dh_diff(&n0, &c), 0u);
        n0.coulomb_pos_A = n0.coulomb_neg_A = FA_R(0.0);
        c = n0; c.sign_limit = FA_R(0.5); c.coulomb_pos_A = -FA_R(0.0);
        ck_assert_uint_eq(dh_diff(&n0, &c), 0u);
        c = n0; c.a.sec[FLEXARM_SOS_MAX - 1].b0 = FA_R(42.0);
        if (c.a.n_sections < FLEXARM_SOS_MAX) ck_assert_uint_eq(dh_diff(&n0, &c), 0u);
    }
    /* the flags name what differs */
    c = base;
    ck_assert_uint_eq(fa_design_flags(&c), FA_DESIGN_INNER | FA_DESIGN_COULOMB | FA_DECOUPLE_EXACT);
    c.decoupling = FA_DECOUPLE_NONE; c.coulomb_pos_A = c.coulomb_neg_A = FA_R(0.0);
    ck_assert_uint_eq(fa_design_flags(&c), FA_DESIGN_INNER);
    ck_assert_uint_eq(fa_design_flags(NULL), 0u);
}
END_TEST

/* The rig and link blocks: every HELLO field, the version and the baud. */
START_TEST(test_design_hash_rig_and_link)
{
    uint32_t b0 = fa_design_hash_rig(0x0F, 1, 3, 16384, 6.5f, 1.5f, 1000, 20000, 30000);
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0B, 1, 3, 16384, 6.5f, 1.5f, 1000, 20000, 30000));
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0F, 2, 3, 16384, 6.5f, 1.5f, 1000, 20000, 30000));
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0F, 1, 1, 16384, 6.5f, 1.5f, 1000, 20000, 30000));
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0F, 1, 3, 16385, 6.5f, 1.5f, 1000, 20000, 30000));
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0F, 1, 3, 16384, 6.25f, 1.5f, 1000, 20000, 30000));
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0F, 1, 3, 16384, 6.5f, 1.25f, 1000, 20000, 30000));
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0F, 1, 3, 16384, 6.5f, 1.5f, 1001, 20000, 30000));
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0F, 1, 3, 16384, 6.5f, 1.5f, 1000, 20001, 30000));
    ck_assert_uint_ne(b0, fa_design_hash_rig(0x0F, 1, 3, 16384, 6.5f, 1.5f, 1000, 20000, 30001));
    ck_assert_uint_ne(fa_design_hash_link(2, 460800), fa_design_hash_link(2, 115200));
    ck_assert_uint_ne(fa_design_hash_link(2, 460800), fa_design_hash_link(1, 460800));
    /* FNV-1a's published vectors: "" and "a" */
    ck_assert_uint_eq(fa_fnv1a(FA_FNV1A_INIT, (const uint8_t *)"", 0), 0x811C9DC5u);
    ck_assert_uint_eq(fa_fnv1a(FA_FNV1A_INIT, (const uint8_t *)"a", 1), 0xE40C292Cu);
    /* a double host and a float firmware hash the same binary32 value alike */
    ck_assert_uint_eq(fa_dh_real(FA_FNV1A_INIT, 0.1), fa_dh_real(FA_FNV1A_INIT, (double)0.1f));
}
END_TEST

int main(void)
{
    Suite *s = suite_create("protocol");
    TCase *tc = tcase_create("core");
    SRunner *sr;
    int failed;
    ref_crc_init();
    rng_state = 1;
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_crc_check_value);
    tcase_add_test(tc, test_cobs_reference_examples);
    tcase_add_test(tc, test_cobs_decode_rejects_malformed);
    tcase_add_test(tc, test_round_trip_every_message);
    tcase_add_test(tc, test_special_values_and_limits);
    tcase_add_test(tc, test_documented_command_frame);
    tcase_add_test(tc, test_rig_stop_and_clock_frames);
    tcase_add_test(tc, test_rejects_bad_version_type_length);
    tcase_add_test(tc, test_every_single_byte_corruption_rejected);
    tcase_add_test(tc, test_random_streams);
    tcase_add_test(tc, test_random_noise_between_frames);
    tcase_add_test(tc, test_resync_after_garbage_within_frame);
    tcase_add_test(tc, test_partial_reads);
    tcase_add_test(tc, test_fast_paths_match_reference_construction);
    tcase_add_test(tc, test_feed_equals_push_on_noise);
    tcase_add_test(tc, test_design_hash_every_coefficient);
    tcase_add_test(tc, test_design_hash_rig_and_link);
    suite_add_tcase(s, tc);
    sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? 0 : 1;
}

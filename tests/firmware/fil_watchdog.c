/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fil_watchdog - fault injection against a rig on a serial device: a host that stops
 * sending COMMANDs.  HELLO, START (inner period, current mode, watchdog W), answer N
 * SAMPLEs with COMMAND 0.1 A, then go silent.  Passes when the rig sends FAULT WATCHDOG
 * with a gap of at least W, its next SAMPLE shows the fault latched with the drive at 0,
 * STATUS reports the latched fault and a new START is refused until STOP.
 *   fil_watchdog DEVICE [PERIOD_US [WATCHDOG_US [N]]] */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "flexarm/protocol.h"
#include "rig/serial.h"

static int fd;
static uint16_t seq;
static fa_proto_decoder dec;

static int send_msg(fa_msg *m)
{
    uint8_t f[FA_PROTO_MAX_FRAME];
    size_t n;
    m->seq = seq++;
    n = fa_proto_encode(m, f, sizeof f);
    return n && fa_write_all(fd, f, n, fa_now_ns() + 1000000000) == 0 ? 0 : -1;
}

/* next message within timeout_ms: 1, or 0 on timeout */
static int next_msg(fa_msg *m, int timeout_ms)
{
    int64_t deadline = fa_now_ns() + (int64_t)timeout_ms * 1000000;
    static uint8_t buf[512];
    static size_t len, pos;
    for (;;) {
        while (pos < len)
            if (fa_proto_decoder_push(&dec, buf[pos++], m)) return 1;
        if (fa_wait_readable(fd, deadline, NULL) <= 0) return 0;
        ssize_t r = read(fd, buf, sizeof buf);
        len = r > 0 ? (size_t)r : 0;
        pos = 0;
    }
}

static void msg(fa_msg *m, int type)
{
    memset(m, 0, sizeof *m);
    m->type = (uint8_t)type;
}

#define FAIL(...) do { fprintf(stderr, "fil_watchdog: FAIL: " __VA_ARGS__); fputc('\n', stderr); return 1; } while (0)

int main(int argc, char **argv)
{
    char err[256];
    int nf, k, got = 0;
    uint32_t period = argc > 2 ? (uint32_t)atol(argv[2]) : 3000u;
    uint32_t wd = argc > 3 ? (uint32_t)atol(argv[3]) : 50000u;
    long n = argc > 4 ? atol(argv[4]) : 50, answered = 0;
    fa_msg m;
    if (argc < 2) { fprintf(stderr, "usage: fil_watchdog DEVICE [PERIOD_US [WATCHDOG_US [N]]]\n"); return 2; }
    fd = fa_serial_open(argv[1], 0, &nf, err, sizeof err);
    if (fd < 0) { fprintf(stderr, "%s\n", err); return 2; }
    fa_proto_decoder_init(&dec);
    for (k = 0; k < 40 && !got; k++) {   /* the emulator's pty connects within a second */
        msg(&m, FA_MSG_HELLO_REQ);
        send_msg(&m);
        while (next_msg(&m, 250))
            if (m.type == FA_MSG_HELLO) { got = 1; break; }
    }
    if (!got) FAIL("no HELLO");
    msg(&m, FA_MSG_START);
    m.u.start.period_us = period;
    m.u.start.mode = FA_MODE_CURRENT;
    m.u.start.watchdog_us = wd;
    send_msg(&m);
    for (;;) {
        if (!next_msg(&m, 2000)) FAIL("no ACK to START");
        if (m.type == FA_MSG_ACK) break;
    }
    if (m.u.ack.result != FA_FAULT_NONE) FAIL("START refused (%d)", m.u.ack.result);
    while (answered < n) {
        if (!next_msg(&m, 2000)) FAIL("no SAMPLE after %ld answered", answered);
        if (m.type == FA_MSG_FAULT) FAIL("early FAULT %d after %ld periods", m.u.fault.code, answered);
        if (m.type != FA_MSG_SAMPLE) continue;
        if (m.u.sample.status & FA_STATUS_FAULT) FAIL("fault latched at SAMPLE %lu", (unsigned long)m.u.sample.index);
        msg(&m, FA_MSG_COMMAND);
        m.u.command.mode = FA_MODE_CURRENT;
        m.u.command.value = 0.1f;
        send_msg(&m);
        answered++;
    }
    /* silence: the rig must latch WATCHDOG on its own */
    for (;;) {
        if (!next_msg(&m, (int)(wd / 1000u) * 20 + 2000)) FAIL("no FAULT after the host went silent");
        if (m.type == FA_MSG_FAULT) break;
    }
    if (m.u.fault.code != FA_FAULT_WATCHDOG) FAIL("FAULT %d, not WATCHDOG", m.u.fault.code);
    if (!(m.u.fault.detail >= (float)wd)) FAIL("watchdog gap %g us below %u us", (double)m.u.fault.detail, (unsigned)wd);
    printf("fil_watchdog: FAULT WATCHDOG after %ld answered periods, gap %.0f us (watchdog %u us)\n", answered,
           (double)m.u.fault.detail, (unsigned)wd);
    for (;;) {
        if (!next_msg(&m, 2000)) FAIL("no SAMPLE after the FAULT");
        if (m.type == FA_MSG_SAMPLE) break;
    }
    if (!(m.u.sample.status & FA_STATUS_FAULT) || m.u.sample.current_cmd != 0.0f)
        FAIL("SAMPLE after the FAULT: status 0x%x, current_cmd %g", m.u.sample.status, (double)m.u.sample.current_cmd);
    printf("fil_watchdog: SAMPLE %lu: fault latched, drive at %g A\n", (unsigned long)m.u.sample.index,
           (double)m.u.sample.current_cmd);
    msg(&m, FA_MSG_STATUS_REQ);
    send_msg(&m);
    for (;;) {
        if (!next_msg(&m, 2000)) FAIL("no STATUS");
        if (m.type == FA_MSG_STATUS) break;
    }
    if (m.u.status.fault != FA_FAULT_WATCHDOG) FAIL("STATUS fault %d", m.u.status.fault);
    msg(&m, FA_MSG_START);
    m.u.start.period_us = period;
    m.u.start.mode = FA_MODE_CURRENT;
    send_msg(&m);
    for (;;) {
        if (!next_msg(&m, 2000)) FAIL("no ACK to the second START");
        if (m.type == FA_MSG_ACK) break;
    }
    if (m.u.ack.result != FA_FAULT_LATCHED) FAIL("second START: result %d, not LATCHED", m.u.ack.result);
    msg(&m, FA_MSG_STOP);
    send_msg(&m);
    printf("fil_watchdog: ok (STATUS: WATCHDOG latched; START refused while latched)\n");
    close(fd);
    return 0;
}

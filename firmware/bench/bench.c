/* SPDX-License-Identifier: MIT */
/* bench.c - instruction counts of the real-time code on the Cortex-M4F, under QEMU with
 * the insn_count plugin (bench/qemu/insn_count.c, `make bench-firmware`).
 *
 * Each measurement is one segment between two calls of bench_mark(): REPS calls of one
 * operation.  The plugin counts the instructions of every segment; the first segment
 * (REPS calls of an empty function) is the loop and call overhead that the script
 * subtracts.  After the last mark the segment names go out through semihosting, in order,
 * and the program exits through semihosting.  Needs FLEXARM_RIG_CONTROLLERS (an emitted
 * header). */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include FLEXARM_RIG_CONTROLLERS
#include "flexarm/protocol.h"
#include "rig.h"

#define REPS 32

/* noipa: neither inlined nor folded with the other (identical code folding at -O2) */
void bench_mark(void) __attribute__((noipa));
void bench_mark(void) { __asm__ volatile("" ::: "memory"); }
static void empty(void) __attribute__((noipa));
static void empty(void) { __asm__ volatile("nop" ::: "memory"); }

static void semihost(int op, const void *arg)
{
    __asm__ volatile("mov r0, %0\n\tmov r1, %1\n\tbkpt 0xab" : : "r"(op), "r"(arg) : "r0", "r1", "memory");
}

/* Each measured operation is a function of its own (noipa), compiled apart from main: its
 * count does not depend on how the compiler fits it into the loop around it.  The call is
 * counted and the baseline (the same loop calling an empty function) taken off. */
#define BENCH_OP __attribute__((noipa))
static fa_real op_inner(fa_inner_state *is, fa_real ref, fa_real thm, const fa_real *theta) BENCH_OP;
static fa_real op_inner(fa_inner_state *is, fa_real ref, fa_real thm, const fa_real *theta)
{
    return fa_inner_loop_step(&flexarm_inner, is, ref, thm, theta);
}
static void op_traj(fa_traj_sample *p, fa_real t) BENCH_OP;
static void op_traj(fa_traj_sample *p, fa_real t) { *p = flexarm_trajectory(t); }
static fa_real op_outer_inner(fa_outer_state *os, fa_inner_state *is, const fa_traj_sample *p, const fa_real *theta) BENCH_OP;
static fa_real op_outer_inner(fa_outer_state *os, fa_inner_state *is, const fa_traj_sample *p, const fa_real *theta)
{
    fa_real thmr = fa_outer_step(&flexarm_outer, os, p, theta);
    return fa_inner_loop_step(&flexarm_inner, is, thmr, theta[0], theta);
}
static size_t op_encode(const fa_msg *m, uint8_t *f, size_t cap) BENCH_OP;
static size_t op_encode(const fa_msg *m, uint8_t *f, size_t cap) { return fa_proto_encode(m, f, cap); }
/* a whole frame through fa_proto_decoder_feed, as the host and the rig take their bytes */
static void op_decode(fa_proto_decoder *d, const uint8_t *f, size_t n, fa_msg *out) BENCH_OP;
static void op_decode(fa_proto_decoder *d, const uint8_t *f, size_t n, fa_msg *out)
{
    size_t k, used;
    for (k = 0; k < n; k += used) (void)fa_proto_decoder_feed(d, f + k, n - k, &used, out);
}

static const char *names[16];
static int n_names;
static void seg(const char *name)
{
    bench_mark();
    names[n_names++] = name;
}

/* ---- a HAL for a whole rig period: constant sensors, bytes in from a buffer, out to a sink */
static uint8_t in_buf[64];
static size_t in_len, in_pos;
static uint32_t now_us;
static uint32_t h_micros(void *c) { (void)c; return now_us; }
static int32_t h_enc(void *c) { (void)c; return (int32_t)(now_us & 0xFFu); }
static int h_sens(void *c, fa_real *tip, fa_real *inter, int n)
{
    int k;
    (void)c;
    *tip = FA_R(0.001);
    for (k = 0; k < n; k++) inter[k] = FA_R(0.0005);
    return 0;
}
static fa_real h_cur(void *c) { (void)c; return FA_R(0.1); }
static void h_set(void *c, fa_real a) { (void)c; (void)a; }
/* the UART as the board's HAL has it (firmware/stm32f405/board.c): rings shared with an
 * interrupt, each index read once and published once */
static uint8_t tx_ring[512];
static volatile uint32_t tx_head;
static size_t h_read(void *c, uint8_t *b, size_t cap)
{
    size_t k = 0, pos = in_pos;
    (void)c;
    while (k < cap && pos < in_len) b[k++] = in_buf[pos++];
    in_pos = pos;
    return k;
}
static size_t h_write(void *c, const uint8_t *b, size_t n)
{
    uint32_t head = tx_head;
    size_t k = 512u - head % 512u;
    (void)c;
    if (n > 512u) n = 512u;   /* the bench has no interrupt to drain it: the ring just wraps */
    if (k > n) k = n;
    memcpy(tx_ring + head % 512u, b, k);
    memcpy(tx_ring, b + k, n - k);
    __asm__ volatile("" ::: "memory");
    tx_head = head + (uint32_t)n;
    return n;
}

int main(void)
{
    static fa_inner_state is;
    static fa_outer_state os;
    static fa_rig rig;
    static fa_proto_decoder dec;
    static fa_msg sample, command, out;
    static uint8_t frame[FA_PROTO_MAX_FRAME], cframe[FA_PROTO_MAX_FRAME];
    static fa_rig_config rc;
    static fa_rig_hal hal;
    fa_real theta[FLEXARM_N_MASSES], t = FA_R(0.0);
    volatile fa_real ref = FA_R(0.05), sink_r = FA_R(0.0);
    size_t flen, clen;
    int r, i;
    fa_traj_sample p = flexarm_trajectory(FA_R(0.0));

    for (i = 0; i < FLEXARM_N_MASSES; i++) theta[i] = p.pos;
    fa_inner_loop_reset(&flexarm_inner, &is, p.pos);
    fa_outer_reset(&flexarm_outer, &os, &p, theta);
    sample.type = FA_MSG_SAMPLE;
    sample.u.sample.index = 1234;
    sample.u.sample.t_us = 3702000u;
    sample.u.sample.encoder = -70000;
    sample.u.sample.tip = -0.0987f;
    sample.u.sample.current = 0.51f;
    sample.u.sample.current_cmd = 0.52f;
    sample.u.sample.status = 1;
    sample.u.sample.cmd_seq = 1233;
    sample.u.sample.n_inter = (uint8_t)(FLEXARM_N_MASSES - 1);
    for (i = 0; i + 1 < FLEXARM_N_MASSES; i++) sample.u.sample.inter[i] = -0.099f;
    command.type = FA_MSG_COMMAND;
    command.u.command.mode = FA_MODE_INNER;
    command.u.command.value = -0.0991f;
    flen = fa_proto_encode(&sample, frame, sizeof frame);
    clen = fa_proto_encode(&command, cframe, sizeof cframe);
    fa_proto_decoder_init(&dec);

    seg("baseline");
    for (r = 0; r < REPS; r++) empty();
    seg("inner loop");
    for (r = 0; r < REPS; r++) sink_r = op_inner(&is, ref, theta[0] + FA_R(0.001) * (fa_real)r, theta);
    seg("trajectory sample");
    for (r = 0; r < REPS; r++) {
        op_traj(&p, t);
        t += FLEXARM_INNER_PERIOD;
    }
    seg("outer + inner");
    for (r = 0; r < REPS; r++) sink_r = op_outer_inner(&os, &is, &p, theta);
    seg("SAMPLE encode");
    for (r = 0; r < REPS; r++) {
        sample.u.sample.index++;
        flen = op_encode(&sample, frame, sizeof frame);
    }
    seg("SAMPLE decode");
    for (r = 0; r < REPS; r++) op_decode(&dec, frame, flen, &out);
    seg("COMMAND encode");
    for (r = 0; r < REPS; r++) {
        command.seq++;
        clen = op_encode(&command, cframe, sizeof cframe);
    }
    seg("COMMAND decode");
    for (r = 0; r < REPS; r++) op_decode(&dec, cframe, clen, &out);
    /* a whole rig period in inner mode: take a COMMAND, run the period, send the SAMPLE */
    hal.ctx = NULL;
    hal.micros = h_micros;
    hal.read_encoder = h_enc;
    hal.read_sensors = h_sens;
    hal.read_current = h_cur;
    hal.set_current = h_set;
    hal.uart_read = h_read;
    hal.uart_write = h_write;
    hal.set_enable = NULL;
    rc.name = "bench";
    rc.sensors = (uint8_t)(FA_SENSOR_ENCODER | FA_SENSOR_TIP | (FLEXARM_N_MASSES > 1 ? FA_SENSOR_INTERMEDIATE : 0u));
    rc.n_intermediate = FLEXARM_N_MASSES - 1;
    rc.counts_per_rev = 4194304u;
    rc.current_limit = FA_R(100.0);
    rc.angle_limit = FA_R(100.0);
    rc.min_period_us = 1000u;
    rc.max_period_us = 20000u;
    rc.watchdog_us = 1000000u;
    rc.inner = &flexarm_inner;
    rc.lockstep = 1;
    (void)fa_rig_init(&rig, &rc, &hal);
    {
        fa_msg st;
        st.type = FA_MSG_START;
        st.seq = 0;
        st.u.start.period_us = 3000u;
        st.u.start.mode = FA_MODE_INNER;
        st.u.start.watchdog_us = 0;
        in_len = fa_proto_encode(&st, in_buf, sizeof in_buf);
        in_pos = 0;
        fa_rig_poll(&rig);
        fa_rig_step_period(&rig);
        fa_rig_poll(&rig);
    }
    command.seq = 1;
    seg("rig period");
    for (r = 0; r < REPS; r++) {
        command.seq++;
        in_len = fa_proto_encode(&command, in_buf, sizeof in_buf);   /* the host's bytes, not counted below */
        in_pos = 0;
        now_us += 3000u;
        bench_mark();
        fa_rig_poll(&rig);          /* COMMAND in */
        bench_mark();
        fa_rig_step_period(&rig);   /* the period: sample, checks, inner loop, SAMPLE encoded */
        bench_mark();
        fa_rig_poll(&rig);          /* SAMPLE out to the UART */
        bench_mark();
    }
    bench_mark();
    (void)sink_r;
    for (i = 0; i < n_names; i++) {
        semihost(0x04, names[i]);   /* SYS_WRITE0 */
        semihost(0x04, "\n");
    }
    semihost(0x18, (const void *)0x20026u);   /* SYS_EXIT, ADP_Stopped_ApplicationExit */
    for (;;) {
    }
}

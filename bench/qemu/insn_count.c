/* SPDX-License-Identifier: GPL-3.0-or-later */
/* insn_count.c - a QEMU TCG plugin: instructions (and estimated Cortex-M4 cycles)
 * executed between consecutive entries of a marker function.
 *
 *   qemu-system-arm ... -plugin build/bench/insn_count.so,mark=0xADDR[,out=FILE]
 *
 * ADDR is the marker's address (its symbol without the Thumb bit).  Every execution of
 * the marker's first instruction closes a segment; at exit one line per segment,
 * "SEGMENT INSNS CYCLES", goes to FILE (default: QEMU's log via qemu_plugin_outs).
 *
 * Cycles are an estimate from the Cortex-M4 instruction timings (ARM DDI 0439, §3.3):
 * 1 for data processing, multiply and single-precision add/sub/mul/convert/move; 2 for
 * a single load or store (LDR, STR, VLDR, VSTR); 1 + N for LDM/STM/PUSH/POP and their
 * FPU forms; 3 for VMLA/VMLS/VFMA/VFMS/VNMLA; 14 for VDIV and VSQRT; 7 for SDIV/UDIV
 * (2..12); 3 for B, BL, BX, BLX and POP {..pc} (1 + pipeline refill), 2 for
 * conditional branches, CBZ and CBNZ (taken or not).  No wait states, no bus contention.
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plugin_api.h"

FA_QEMU_PLUGIN_EXPORT int qemu_plugin_version = FA_QEMU_PLUGIN_VERSION;
FA_QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv);

#define MAX_SEG 4096

static uint64_t insns, cycles;             /* running totals (one vCPU) */
static uint64_t last_insns, last_cycles;
static uint64_t seg_insns[MAX_SEG], seg_cycles[MAX_SEG];
static int n_seg, seen_mark;
static uint64_t mark_addr;
static char out_path[512];

static int count_regs(const char *s)
{
    const char *o = strchr(s, '{'), *c = o ? strchr(o, '}') : NULL, *p;
    int n = 1;
    if (!o || !c) return 1;
    for (p = o; p < c; p++) {
        if (*p == ',') n++;
        if (*p == '-') {   /* a range r4-r7 / s16-s31 */
            int a = atoi(p - 1 - (p[-2] >= '0' && p[-2] <= '9')), b = 0;
            const char *q = p + 1;
            while (*q && (*q < '0' || *q > '9')) q++;
            b = atoi(q);
            n += b > a ? b - a : 0;
        }
    }
    return n;
}

static unsigned estimate_cycles(const char *d)
{
    char m[16];
    size_t k = 0;
    while (d[k] && d[k] != ' ' && k + 1 < sizeof m) { m[k] = d[k]; k++; }
    m[k] = '\0';
    if (!strncmp(m, "vdiv", 4) || !strncmp(m, "vsqrt", 5)) return 14;
    if (!strncmp(m, "vmla", 4) || !strncmp(m, "vmls", 4) || !strncmp(m, "vfm", 3) || !strncmp(m, "vfnm", 4) ||
        !strncmp(m, "vnml", 4))
        return 3;
    if (!strncmp(m, "vpush", 5) || !strncmp(m, "vpop", 4) || !strncmp(m, "vldm", 4) || !strncmp(m, "vstm", 4))
        return 1u + (unsigned)count_regs(d);
    if (!strncmp(m, "vldr", 4) || !strncmp(m, "vstr", 4)) return 2;
    if (!strncmp(m, "push", 4) || !strncmp(m, "stm", 3)) return 1u + (unsigned)count_regs(d);
    if (!strncmp(m, "pop", 3) || !strncmp(m, "ldm", 3))
        return 1u + (unsigned)count_regs(d) + (strstr(d, "pc") ? 2u : 0u);
    if (!strncmp(m, "ldr", 3) || !strncmp(m, "str", 3)) return 2;
    if (!strncmp(m, "sdiv", 4) || !strncmp(m, "udiv", 4)) return 7;
    if (!strcmp(m, "b") || !strcmp(m, "b.w") || !strcmp(m, "b.n") || !strncmp(m, "bl", 2) || !strncmp(m, "bx", 2))
        return 3;
    if (m[0] == 'b' && m[1] != 'i' && strlen(m) <= 5 && strncmp(m, "bfc", 3) && strncmp(m, "bfi", 3)) return 2;
    if (!strncmp(m, "cbz", 3) || !strncmp(m, "cbnz", 4)) return 2;
    return 1;
}

static void on_mark(unsigned int vcpu, void *udata)
{
    (void)vcpu;
    (void)udata;
    if (seen_mark && n_seg < MAX_SEG) {
        seg_insns[n_seg] = insns - last_insns;
        seg_cycles[n_seg] = cycles - last_cycles;
        n_seg++;
    }
    seen_mark = 1;
    last_insns = insns;
    last_cycles = cycles;
}

static void on_tb(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    size_t n = qemu_plugin_tb_n_insns(tb), i;
    (void)id;
    for (i = 0; i < n; i++) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        char *d = qemu_plugin_insn_disas(insn);
        unsigned c = d ? estimate_cycles(d) : 1u;
        free(d);
        if (qemu_plugin_insn_vaddr(insn) == mark_addr)
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_mark, QEMU_PLUGIN_CB_NO_REGS, NULL);
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64, &insns, 1);
        qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64, &cycles, c);
    }
}

static void on_exit(qemu_plugin_id_t id, void *udata)
{
    char line[128];
    FILE *f = out_path[0] ? fopen(out_path, "w") : NULL;
    int k;
    (void)id;
    (void)udata;
    for (k = 0; k < n_seg; k++) {
        snprintf(line, sizeof line, "%d %" PRIu64 " %" PRIu64 "\n", k, seg_insns[k], seg_cycles[k]);
        if (f) fputs(line, f);
        else qemu_plugin_outs(line);
    }
    if (f) fclose(f);
}

int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv)
{
    int k;
    (void)info;
    for (k = 0; k < argc; k++) {
        if (!strncmp(argv[k], "mark=", 5)) mark_addr = strtoull(argv[k] + 5, NULL, 0) & ~(uint64_t)1;
        else if (!strncmp(argv[k], "out=", 4)) snprintf(out_path, sizeof out_path, "%s", argv[k] + 4);
        else {
            fprintf(stderr, "insn_count: unknown argument %s (mark=ADDR, out=FILE)\n", argv[k]);
            return -1;
        }
    }
    if (!mark_addr) {
        fprintf(stderr, "insn_count: mark=ADDR is required\n");
        return -1;
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_tb);
    qemu_plugin_register_atexit_cb(id, on_exit, NULL);
    return 0;
}

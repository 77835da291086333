/* SPDX-License-Identifier: MIT */
/* golden.c - golden vectors of an emitted header: the outer and inner loops of the config
 * closed around a small float plant for 400 inner periods, every θmr and current printed
 * as its binary32 bit pattern.  Built for the Cortex-M4F (output through semihosting) and
 * for the host (-DFA_GOLDEN_HOST, stdout), both in float with -ffp-contract=off; the two
 * outputs must be identical (scripts/check-firmware).  Compile with -include HEADER. */
#include <stdint.h>
#include <string.h>

#ifdef FA_GOLDEN_HOST
#include <stdio.h>
static void out(const char *s) { fputs(s, stdout); }
static void finish(void) {}
#else
static void semihost(int op, const void *arg)
{
    __asm__ volatile("mov r0, %0\n\tmov r1, %1\n\tbkpt 0xab" : : "r"(op), "r"(arg) : "r0", "r1", "memory");
}
static void out(const char *s) { semihost(0x04, s); }                  /* SYS_WRITE0 */
static void finish(void) { semihost(0x18, (const void *)0x20026u); }   /* SYS_EXIT */
#endif

static void hex(char *p, fa_real v)
{
    float f = (float)v;
    uint32_t u;
    int k;
    memcpy(&u, &f, sizeof u);
    for (k = 7; k >= 0; k--) {
        p[k] = "0123456789abcdef"[u & 0xFu];
        u >>= 4;
    }
}

int main(void)
{
    static fa_inner_state in;
    static fa_outer_state os;
    fa_real th[FLEXARM_N_MASSES], thm, w = FA_R(0.0), theta_mr = FA_R(0.0), i = FA_R(0.0);
    fa_traj_sample p = flexarm_trajectory(FA_R(0.0));
    char line[32];
    long k;
    int j;
    thm = p.pos;
    for (j = 0; j < FLEXARM_N_MASSES; j++) th[j] = p.pos;
    fa_inner_loop_reset(&flexarm_inner, &in, thm);
    fa_outer_reset(&flexarm_outer, &os, &p, th);
    for (k = 0; k < 400; k++) {
        fa_real t = (fa_real)k * FLEXARM_INNER_PERIOD;
#if FLEXARM_EXPERIMENT_MOTOR_STEP
        theta_mr = t >= FLEXARM_STEP_TIME ? FLEXARM_STEP_AMPLITUDE : FA_R(0.0);
#else
        if (k % FLEXARM_OUTER_RATIO == 0) {
            fa_traj_sample pa = flexarm_trajectory(t + FLEXARM_FF_PREVIEW);   /* 0 unless inner_aware */
            p = flexarm_trajectory(t);
            theta_mr = fa_outer_step_ahead(&flexarm_outer, &os, &p, &pa, th);
        }
#endif
        i = fa_inner_loop_step(&flexarm_inner, &in, theta_mr, thm, th);
        /* a crude plant, only to close the loop with data that moves: the motor integrates
         * the current, each mass lags the one before it */
        w = FA_R(0.98) * w + FA_R(0.02) * i;
        thm = thm + FA_R(0.004) * w;
        th[0] = th[0] + FA_R(0.3) * (thm - th[0]);
        for (j = 1; j < FLEXARM_N_MASSES; j++) th[j] = th[j] + FA_R(0.3) * (th[j - 1] - th[j]);
        hex(line, theta_mr);
        line[8] = ' ';
        hex(line + 9, i);
        line[17] = '\n';
        line[18] = '\0';
        out(line);
    }
    finish();
    return 0;
}

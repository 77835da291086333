/* SPDX-License-Identifier: GPL-3.0-or-later */
/* cmsis_replay.c - built with -include of an emitted header (--emit-header FILE --cmsis) and
 * -DFLEXARM_REAL_FLOAT: runs one input through each CMSIS-convention coefficient array with
 * a reference of CMSIS-DSP's arm_biquad_cascade_df2T_f32, and through the same cascade with
 * flexarm's fa_sos_step.  Prints "NAME max|diff| max|y| a_nonzero" per cascade. */
#include <math.h>
#include <stdio.h>

/* arm_biquad_cascade_df2T_f32, per sample: the loop of CMSIS-DSP 1.x written out
 * (pCoeffs: b0 b1 b2 a1 a2 per stage, state d1 d2 per stage):
 *   acc = b0 * Xn + d1;  d1 = b1 * Xn + a1 * acc + d2;  d2 = b2 * Xn + a2 * acc;  Xn = acc */
static float cmsis_df2T(const float *pCoeffs, int numStages, float *pState, float Xn)
{
    for (int s = 0; s < numStages; s++) {
        const float b0 = pCoeffs[5 * s], b1 = pCoeffs[5 * s + 1], b2 = pCoeffs[5 * s + 2];
        const float a1 = pCoeffs[5 * s + 3], a2 = pCoeffs[5 * s + 4];
        float d1 = pState[2 * s], d2 = pState[2 * s + 1];
        float acc = b0 * Xn + d1;
        d1 = b1 * Xn + a1 * acc + d2;
        d2 = b2 * Xn + a2 * acc;
        pState[2 * s] = d1;
        pState[2 * s + 1] = d2;
        Xn = acc;
    }
    return Xn;
}

static void compare(const char *name, const float *cm, int stages, const fa_sos_coeffs *sos)
{
    float st[2 * FLEXARM_SOS_MAX + 2] = {0};
    fa_sos_state fs;
    unsigned long x = 12345;
    double worst = 0.0, ymax = 0.0;
    int a_nonzero = 0;
    for (int s = 0; s < stages; s++) a_nonzero |= cm[5 * s + 3] != 0.0f || cm[5 * s + 4] != 0.0f;
    fa_sos_reset(sos, &fs, FA_R(0.0));
    for (int k = 0; k < 3000; k++) {
        x = x * 6364136223846793005UL + 1442695040888963407UL;
        float u = (float)((double)(x >> 33) / 2147483648.0 * 2.0 - 1.0);
        if (k > 1500) u = 0.25f;   /* a step after the noise */
        float yc = cmsis_df2T(cm, stages, st, u);
        float yf = fa_sos_step(sos, &fs, u);
        worst = fmax(worst, fabs((double)yc - (double)yf));
        ymax = fmax(ymax, fabs((double)yf));
    }
    printf("%s %.3g %.3g %d\n", name, worst, ymax, a_nonzero);
}

int main(void)
{
    compare("inner_a", flexarm_cmsis_inner_a, FLEXARM_CMSIS_INNER_A_STAGES, &flexarm_inner.a);
    compare("inner_b", flexarm_cmsis_inner_b, FLEXARM_CMSIS_INNER_B_STAGES, &flexarm_inner.b);
#ifdef FLEXARM_CMSIS_SCHEME1_R_STAGES
    compare("scheme1_r", flexarm_cmsis_scheme1_r, FLEXARM_CMSIS_SCHEME1_R_STAGES, &flexarm_outer.scheme1.r);
#endif
#ifdef FLEXARM_CMSIS_SCHEME2_LOOP_STAGES
    compare("scheme2_loop", flexarm_cmsis_scheme2_loop, FLEXARM_CMSIS_SCHEME2_LOOP_STAGES, &flexarm_outer.scheme2.loop);
#endif
    return 0;
}

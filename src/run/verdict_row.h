/* SPDX-License-Identifier: GPL-3.0-or-later */
/* verdict_row.h - the verdict's per-row work (verdict.h's fa_verdict_add and fa_verdict_add_row),
 * inline: run.c's fa_metrics_add feeds every row of a run through it, and a call across
 * translation units is not inlined at -O2.  verdict.c defines the exported functions through
 * the same code: one implementation of each rule.  Internal to src/run. */
#ifndef FLEXARM_VERDICT_ROW_H
#define FLEXARM_VERDICT_ROW_H

#include <math.h>

#include "run/verdict.h"

#if defined(__GNUC__)
#define FA__VERDICT_INLINE static inline __attribute__((always_inline))
#else
#define FA__VERDICT_INLINE static inline
#endif

/* The block of time t when t is outside [blk_lo, blk_hi) (verdict.c): sets blk_k and the
 * interval of times in it. */
int fa__verdict_block_locate(fa_verdict_acc *a, double t);

/* The block of time t, floor(t / duration x FA_VERDICT_BLOCKS) clamped: the last row's
 * block for every t in its interval (the common case, no division), else located. */
FA__VERDICT_INLINE int fa__verdict_block(fa_verdict_acc *a, double t)
{
    if (t >= a->blk_lo && t < a->blk_hi) return a->blk_k;
    return fa__verdict_block_locate(a, t);
}

/* max |x| of the block; a non-finite x as HUGE_VAL */
FA__VERDICT_INLINE void fa__verdict_record(double *blk, int k, double x)
{
    double e = fabs(x);
    if (!(e <= blk[k])) blk[k] = e == e ? e : HUGE_VAL;   /* above it, or NaN */
}

/* The two tests a row's caller may share with its own (fa_metrics_add computes both for the
 * same reference and output): the reference not yet at its end, and the output's distance
 * from its target. */
FA__VERDICT_INLINE int fa__verdict_away(const fa_verdict_acc *a, double theta_ref)
{
    return fabs(theta_ref - a->end_ref) > a->arrive_tol;
}
FA__VERDICT_INLINE double fa__verdict_dev(const fa_verdict_acc *a, double y)
{
    return fabs(y - a->target);
}

/* One row (fa_verdict_add) with away = fa__verdict_away(a, theta_ref) and
 * dev = fa__verdict_dev(a, y) already computed. */
FA__VERDICT_INLINE void fa__verdict_add_tested(fa_verdict_acc *a, double t, int away, double dev, double err, double current)
{
    if (away || t < a->t_start) {
        a->t_arrive = t;
        a->move_done = 0;
        a->n_cross = 0;
        a->sign = 0;
    } else if (!a->move_done && dev <= a->band_tol) {
        a->move_done = 1;
        a->t_move_end = t;
    }
    if (t >= a->sat_from && !a->move_done && fabs(current) >= a->sat_level) a->t_sat += a->T;
    int k = fa__verdict_block(a, t);
    fa__verdict_record(a->blk, k, err);
    if (err < a->bmin[k]) a->bmin[k] = err;
    if (err > a->bmax[k]) a->bmax[k] = err;
    fa__verdict_record(a->sblk[FA_VSIG_CURRENT], k, current);
    /* the error's turning points after the move and the last disturbance: a maximum once it
     * has fallen half the growth floor below it, a minimum once it has risen as much (noise,
     * rounding and a steady offset do not count); the first one only sets the direction */
    if (t < a->t_quiet) a->n_cross = 0, a->sign = 0;
    else if (!a->sign) a->sign = 2, a->ext = err, a->t_ext = t;
    else {
        double h = a->half_floor;
        int rising = a->sign > 0;
        if (rising ? err > a->ext : err < a->ext) a->ext = err, a->t_ext = t;
        else if (rising ? a->ext - err > h : err - a->ext > h) {
            if (a->sign != 2) a->cross[a->n_cross++ % FA_VERDICT_CROSSINGS] = a->t_ext;
            a->sign = rising ? -1 : 1;
            a->ext = err;
            a->t_ext = t;
        }
    }
    if (t >= a->t_start && !(dev <= a->settle_band)) a->t_out = t;
    a->t_last = t;
    a->n++;
}

/* the states of the last row (fa_verdict_add_states): x[j] - x0 for the n masses */
FA__VERDICT_INLINE void fa__verdict_states(fa_verdict_acc *a, double motor_err, const double *x, double x0, int n)
{
    int k = a->blk_k;   /* the last row's, fa__verdict_block(a, a->t_last) */
    if (n < 0) n = 0;
    if (n > FA_MAX_MASSES) n = FA_MAX_MASSES;
    if (!a->motor_step) fa__verdict_record(a->sblk[FA_VSIG_MOTOR], k, motor_err);   /* a motor step's error already */
    for (int j = 0; j < n; j++) fa__verdict_record(a->sblk[FA_VSIG_DEFL + j], k, x[j] - x0);
    if (FA_VSIG_DEFL + n > a->n_sig) a->n_sig = FA_VSIG_DEFL + n;
}

#endif

/* SPDX-License-Identifier: MIT */
/* shaper.h - input shapers (Singer & Seering 1990): ZV, ZVD and EI impulse sequences for a
 * mode of natural frequency ω [rad/s] and damping ratio ζ, their convolution for several
 * modes, the shaped value of a reference given at shifted times, and the residual
 * vibration left by a shaper on a mode (the robustness curve).
 *
 *   ZV   A = (1, K)/(1 + K),              t = (0, Td/2)
 *   ZVD  A = (1, 2K, K^2)/(1 + K)^2,      t = (0, Td/2, Td)
 *   EI   A = ((1 + V)/4, (1 - V)/2, (1 + V)/4), t = (0, Td/2, Td)  (undamped form, V = 5 %)
 * with K = exp(-ζπ/√(1 - ζ²)), Td = 2π/(ω√(1 - ζ²)).  Residual vibration of a mode (ω', ζ')
 * after the shaped unit step, relative to the unshaped one:
 *   V(ω', ζ') = e^{-ζ'ω' t_N} |Σ A_i e^{ζ'ω' t_i} e^{j ω'√(1-ζ'^2) t_i}|.
 * Setup-time functions compute in double; libm only, no heap. */
#ifndef FLEXARM_SHAPER_H
#define FLEXARM_SHAPER_H

#include <math.h>

#include "trajectory.h"
#include "types.h"

#define FLEXARM_SHAPER_MAX 27   /* 3 impulses per mode, 3 modes */

typedef enum { FA_SHAPER_NONE = 0, FA_SHAPER_ZV = 1, FA_SHAPER_ZVD = 2, FA_SHAPER_EI = 3 } fa_shaper_kind;

typedef struct {
    int n;                              /* impulses; 0 = no shaper (the identity) */
    fa_real amp[FLEXARM_SHAPER_MAX];    /* sum 1 */
    fa_real t[FLEXARM_SHAPER_MAX];      /* [s], ascending, t[0] = 0 */
} fa_shaper_coeffs;

#define FA_SHAPER_EI_V 0.05

/* One mode.  FA_EINVAL for ω <= 0, ζ outside [0, 1) or an unknown kind. */
static inline int fa_shaper_design(fa_shaper_coeffs *c, fa_shaper_kind kind, double omega, double zeta)
{
    double wd, K, Td, V = FA_SHAPER_EI_V;
    c->n = 0;
    if (kind == FA_SHAPER_NONE) return FA_OK;
    if (!(omega > 0.0) || !(zeta >= 0.0 && zeta < 1.0)) return FA_EINVAL;
    wd = sqrt(1.0 - zeta * zeta);
    K = exp(-zeta * 3.14159265358979323846 / wd);
    Td = 2.0 * 3.14159265358979323846 / (omega * wd);
    if (kind == FA_SHAPER_ZV) {
        c->n = 2;
        c->amp[0] = (fa_real)(1.0 / (1.0 + K)); c->amp[1] = (fa_real)(K / (1.0 + K));
    } else if (kind == FA_SHAPER_ZVD) {
        double s = (1.0 + K) * (1.0 + K);
        c->n = 3;
        c->amp[0] = (fa_real)(1.0 / s); c->amp[1] = (fa_real)(2.0 * K / s); c->amp[2] = (fa_real)(K * K / s);
    } else if (kind == FA_SHAPER_EI) {
        c->n = 3;
        c->amp[0] = (fa_real)((1.0 + V) / 4.0); c->amp[1] = (fa_real)((1.0 - V) / 2.0); c->amp[2] = (fa_real)((1.0 + V) / 4.0);
    } else return FA_EINVAL;
    c->t[0] = FA_R(0.0);
    c->t[1] = (fa_real)(Td / 2.0);
    if (c->n == 3) c->t[2] = (fa_real)Td;
    return FA_OK;
}

/* out = a * b (the shaper of two modes in series); FA_EINVAL when it would exceed
 * FLEXARM_SHAPER_MAX impulses.  out may not alias a or b. */
static inline int fa_shaper_convolve(const fa_shaper_coeffs *a, const fa_shaper_coeffs *b, fa_shaper_coeffs *out)
{
    int i, j, k, m = 0;
    if (a->n == 0) { *out = *b; return FA_OK; }
    if (b->n == 0) { *out = *a; return FA_OK; }
    if (a->n * b->n > FLEXARM_SHAPER_MAX) return FA_EINVAL;
    for (i = 0; i < a->n; i++)
        for (j = 0; j < b->n; j++) {
            fa_real t = a->t[i] + b->t[j], v = a->amp[i] * b->amp[j];
            for (k = m; k > 0 && out->t[k - 1] > t; k--) { out->t[k] = out->t[k - 1]; out->amp[k] = out->amp[k - 1]; }
            out->t[k] = t;
            out->amp[k] = v;
            m++;
        }
    out->n = m;
    return FA_OK;
}

/* The shaper's duration [s]. */
static inline fa_real fa_shaper_duration(const fa_shaper_coeffs *c)
{
    return c->n > 0 ? c->t[c->n - 1] : FA_R(0.0);
}

/* The shaped trajectory at time t: sum_i A_i p(t - t_i), every derivative alike, from the raw
 * trajectory `raw` (ctx its coefficients).  No shaper (n = 0): p(t) itself. */
typedef fa_traj_sample (*fa_shaper_raw_fn)(const void *ctx, fa_real t);
static inline fa_traj_sample fa_shaper_traj(const fa_shaper_coeffs *c, fa_shaper_raw_fn raw, const void *ctx, fa_real t)
{
    fa_traj_sample s, p;
    int i;
    if (c->n == 0) return raw(ctx, t);
    s.pos = s.vel = s.acc = s.jerk = s.snap = FA_R(0.0);
    for (i = 0; i < c->n; i++) {
        p = raw(ctx, t - c->t[i]);
        s.pos += c->amp[i] * p.pos;
        s.vel += c->amp[i] * p.vel;
        s.acc += c->amp[i] * p.acc;
        s.jerk += c->amp[i] * p.jerk;
        s.snap += c->amp[i] * p.snap;
    }
    return s;
}

/* Residual vibration of mode (omega, zeta) left by the shaper, relative to no shaper. */
static inline double fa_shaper_residual(const fa_shaper_coeffs *c, double omega, double zeta)
{
    double re = 0.0, im = 0.0, wd = omega * sqrt(1.0 - zeta * zeta), tn;
    int i;
    if (c->n == 0) return 1.0;
    tn = (double)c->t[c->n - 1];
    for (i = 0; i < c->n; i++) {
        double ti = (double)c->t[i], e = exp(zeta * omega * (ti - tn)) * (double)c->amp[i];
        re += e * cos(wd * ti);
        im += e * sin(wd * ti);
    }
    return sqrt(re * re + im * im);
}

#endif /* FLEXARM_SHAPER_H */

/* SPDX-License-Identifier: MIT */
/* flexarm/types.h - scalar type and shared conventions of the header library.
 *
 * fa_real is double unless FLEXARM_REAL_FLOAT is defined (then float, for
 * Cortex-M4F and similar single-precision FPUs).  Every function in
 * include/flexarm is static inline, allocation-free, and needs libm at most.
 *
 * Conventions (written once, here):
 *  - difference equations are in powers of z^-1, denominators monic:
 *      y[k] = b0 x[k] + b1 x[k-1] + ... - a1 y[k-1] - a2 y[k-2] ...
 *    i.e. the SciPy/MATLAB order b = {b0, b1, ...}, a = {1, a1, a2, ...}.
 *  - coefficients and state are separate structs; coefficients may be const
 *    and live in flash, state is owned by the caller.
 *  - *_init validates and returns 0 (FA_OK) or a negative FA_E* code;
 *    *_reset seeds a steady state; *_step never fails.
 *  - angles in rad, time in s, current in A, torque in N m.
 */
#ifndef FLEXARM_TYPES_H
#define FLEXARM_TYPES_H

#include <math.h>

#ifdef FLEXARM_REAL_FLOAT
typedef float fa_real;
#define FA_R(x) ((fa_real)(x##f))
#define FA__FABS(x) fabsf(x)
#define FA__SQRT(x) sqrtf(x)
#else
typedef double fa_real;
#define FA_R(x) ((fa_real)(x))
#define FA__FABS(x) fabs(x)
#define FA__SQRT(x) sqrt(x)
#endif

#define FLEXARM_VERSION_MAJOR 0
#define FLEXARM_VERSION_MINOR 1
#define FLEXARM_VERSION_PATCH 0
#define FLEXARM_VERSION_STRING "0.1.0"

/* return codes of *_init functions */
#define FA_OK 0
#define FA_EINVAL (-1)   /* an argument is out of range or not finite */
#define FA_EORDER (-2)   /* a filter order exceeds the compile-time maximum */

/* C99 has isfinite() in math.h; keep one spelling for the whole library. */
static inline int fa__is_finite(fa_real x) { return isfinite(x) ? 1 : 0; }

static inline fa_real fa__clamp(fa_real x, fa_real lo, fa_real hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static inline fa_real fa__sign(fa_real x)
{
    return x > FA_R(0.0) ? FA_R(1.0) : (x < FA_R(0.0) ? FA_R(-1.0) : FA_R(0.0));
}

#endif /* FLEXARM_TYPES_H */

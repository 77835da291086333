/* SPDX-License-Identifier: MIT */
/* flexarm/trajectory.h - parabolic (bang-bang acceleration) tip trajectories, analytic.
 *
 * A move from p0 to p1 with acceleration magnitude A: +A for the first half of the
 * time, -A for the second, total time tf = 2 sqrt(|p1 - p0| / A) (paper §5.2.2).
 * fa_traj_sample carries position and derivatives up to the 4th; the parabola's
 * jerk and snap are zero except for impulses at the switching instants, which are
 * not represented (the quasi-parabola of qparabola.h bounds them).
 */
#ifndef FLEXARM_TRAJECTORY_H
#define FLEXARM_TRAJECTORY_H

#include "types.h"

typedef struct {
    fa_real pos;   /* [rad] */
    fa_real vel;   /* [rad/s] */
    fa_real acc;   /* [rad/s^2] */
    fa_real jerk;  /* [rad/s^3] */
    fa_real snap;  /* [rad/s^4] */
} fa_traj_sample;

typedef struct {
    fa_real t0;      /* start time [s] */
    fa_real p0, p1;  /* start and end positions [rad] */
    fa_real acc;     /* signed acceleration of the first half [rad/s^2] */
    fa_real t_half;  /* duration of each half [s] */
} fa_parabola_coeffs;

/* acc_mag > 0 [rad/s^2].  p0 == p1 gives a zero-length move (holds p0). */
static inline int fa_parabola_init(fa_parabola_coeffs *c, fa_real t0, fa_real p0, fa_real p1,
                                   fa_real acc_mag)
{
    fa_real d = p1 - p0;
    if (!fa__is_finite(t0) || !fa__is_finite(p0) || !fa__is_finite(p1) || !fa__is_finite(acc_mag) ||
        !(acc_mag > FA_R(0.0)))
        return FA_EINVAL;
    c->t0 = t0; c->p0 = p0; c->p1 = p1;
    c->acc = d >= FA_R(0.0) ? acc_mag : -acc_mag;
    c->t_half = FA__SQRT(FA__FABS(d) / acc_mag);
    return FA_OK;
}

static inline fa_real fa_parabola_duration(const fa_parabola_coeffs *c) { return FA_R(2.0) * c->t_half; }

/* Evaluate at absolute time t (before t0: p0 at rest; after the end: p1 at rest). */
static inline fa_traj_sample fa_parabola_eval(const fa_parabola_coeffs *c, fa_real t)
{
    fa_traj_sample s;
    fa_real tau = t - c->t0, th = c->t_half;
    s.jerk = FA_R(0.0); s.snap = FA_R(0.0);
    if (tau <= FA_R(0.0)) { s.pos = c->p0; s.vel = FA_R(0.0); s.acc = FA_R(0.0); }
    else if (tau < th) {
        s.acc = c->acc; s.vel = c->acc * tau; s.pos = c->p0 + FA_R(0.5) * c->acc * tau * tau;
    } else if (tau < FA_R(2.0) * th) {
        fa_real r = FA_R(2.0) * th - tau;   /* time left */
        s.acc = -c->acc; s.vel = c->acc * r; s.pos = c->p1 - FA_R(0.5) * c->acc * r * r;
    } else { s.pos = c->p1; s.vel = FA_R(0.0); s.acc = FA_R(0.0); }
    return s;
}

/* Breakpoints of the move: the acceleration (the derivative of order 2, piecewise
 * constant) jumps by jump[b] at absolute time t[b].  Returns their number (0..3); the
 * arrays need room for 3.  The feedforward schedule is built from these
 * (include/flexarm/feedforward.h). */
#define FLEXARM_PARABOLA_ORDER 2
static inline int fa_parabola_breaks(const fa_parabola_coeffs *c, fa_real *t, fa_real *jump)
{
    if (!(c->t_half > FA_R(0.0))) return 0;
    t[0] = c->t0;                            jump[0] = c->acc;
    t[1] = c->t0 + c->t_half;                jump[1] = -FA_R(2.0) * c->acc;
    t[2] = c->t0 + FA_R(2.0) * c->t_half;    jump[2] = c->acc;
    return 3;
}

/* A step from p0 to p1 at t0: the position (order 0) jumps once. */
#define FLEXARM_STEP_ORDER 0

#endif /* FLEXARM_TRAJECTORY_H */

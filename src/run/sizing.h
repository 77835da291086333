/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sizing.h - the size of a move, checked or chosen by simulating the whole designed loop
 * (docs/model.md, "Sizing a move").
 *
 * [trajectory] sizing = feedforward keeps eq. 52: the acceleration (and, for a quasi-parabola,
 * the snap) that keeps the feedforward's own deflection within max_deflection.  sizing =
 * closed_loop starts from that guess and bisects on the acceleration, with the quasi-parabola's
 * snap in the ratio eq. 52 gives it, running the real runner (fa_run) on the simulator: the
 * largest move whose peak |θm − θn| stays within the limit and whose current never reaches the
 * current limit.  Friction, the inner loop, the computation delay, the outer period and the
 * amplifier are therefore all in.  With feedforward = inner_aware the first search holds the
 * f(z) designed on the guess move, and a second, narrow one designs f(z) for each candidate,
 * warm-started (docs/model.md).
 */
#ifndef FLEXARM_SIZING_H
#define FLEXARM_SIZING_H

#include <stddef.h>

#include "config/config.h"
#include "model/arm.h"

typedef struct {
    int method;                    /* fa_sizing_kind; -1: the move was given (acceleration) */
    double defl_limit;             /* the deflection the move is sized for [rad] (0: none) */
    double i_limit;                /* current limit [A] */
    double acc_guess, snap_guess;  /* eq. 52 [rad/s^2], [rad/s^4] (0: not sized) */
    int evaluations;               /* simulations run by the bisection */
    int ff_designs, ff_iter;       /* feedforward = inner_aware: f(z) minimisations run by the sizing
                                    * (after the one on the eq. 52 guess move) and their simplex
                                    * iterations */
    double acc_held;               /* the move the search with the guess's f(z) held found [rad/s^2] */
    int bound;                     /* what stops a faster move: 1 deflection, 2 current, 0 neither/unknown;
                                    * -1: the loop is unstable (loop model), the eq. 52 guess is kept */
    /* the simulation of the chosen move (every method) */
    int predicted;                 /* 1 when the figures below were simulated */
    double peak_deflection;        /* max |θm − θn| [rad] */
    double peak_current;           /* max |applied current| [A] */
    double sim_duration;           /* the simulated horizon [s] */
} fa_sizing;

/* The functions (they take fa_controllers) are declared in run/run.h. */

#endif

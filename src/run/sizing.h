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

#include "design/controllers.h"   /* fa_sizing, fa_controllers */


/* fa_sizing is declared in design/controllers.h (fa_controllers carries one); the functions
 * in run/run.h. */

#endif

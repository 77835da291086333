/* SPDX-License-Identifier: GPL-3.0-or-later */
/* breaks.h - the loop's margins at each of its breaks, under the one set of names `design` and
 * `analyze` both print (docs/analysis.md, "Loop breaks"):
 *
 *   current break, whole loop       the current command with the outer loop closed: the real
 *                                   loop as it runs, cut where the inner controller drives the
 *                                   amplifier (the loop model's margins, at the outer period);
 *   current break, inner loop alone the current command with θmr held: the inner loop by itself
 *                                   (its Bode curve at the inner period; negative gain margins
 *                                   when it is unstable alone and the outer loop stabilises it);
 *   θmr break                       θmr with the real inner loop inside (Bode curve and model).
 */
#ifndef FLEXARM_BREAKS_H
#define FLEXARM_BREAKS_H

#include <stdio.h>

#include "analysis/analysis.h"
#include "analysis/loop_model.h"

#define FA_BREAK_NAME_CURRENT_WHOLE "current break, whole loop"
#define FA_BREAK_NAME_CURRENT_ALONE "current break, inner loop alone"
#define FA_BREAK_NAME_THETA_MR "θmr break"

typedef struct {
    fa_loop_margins whole[FA_N_BREAKS];   /* the loop model's (whole loop) at the current and θmr */
    int has_outer;
    int has_alone, has_theta_curve;
    fa_an_margins alone;                   /* from the curve of the inner loop alone */
    fa_an_margins theta_curve;             /* from the θmr curve */
    double T_inner, T_outer, rho_inner;
} fa_breaks;

/* The margins of the loop the config runs: 0, or -1 with a message. */
int fa_breaks_compute(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_breaks *b, char *err,
                      size_t errlen);
/* The three breaks, one line each, with what each is. */
void fa_breaks_print(FILE *f, const fa_breaks *b);

#endif

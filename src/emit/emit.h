/* SPDX-License-Identifier: GPL-3.0-or-later */
/* emit.h - the controllers of a run as a C header for the header library (firmware use).
 *
 * `flexarm-run design CONFIG --emit-header FILE` writes every real-time coefficient the
 * run uses (inner loop, outer scheme, feedforward, tip reference filter, trajectory, mass
 * references) as static const structs, so firmware needs no design code at run time.
 * tests/test_emit.c replays a CLI trace through the emitted header and checks it. */
#ifndef FLEXARM_EMIT_H
#define FLEXARM_EMIT_H

#include <stdio.h>

#include "run/run.h"

/* The config's name as a design name (HELLO, FLEXARM_DESIGN_NAME): at most 23 characters,
 * anything but letters, digits, '_', '-', '.' as '_'. */
void fa_design_name(const fa_config *cfg, char out[24]);

int fa_controllers_emit_header(const fa_config *cfg, const fa_controllers *ctl, const fa_design *d, FILE *f);

/* `--emit-header FILE --cmsis` (src/emit/cmsis.c): every SOS cascade of the run again as
 * float arrays for CMSIS-DSP arm_biquad_cascade_df2T_f32, {b0, b1, b2, -a1, -a2} per stage,
 * the cascade gain folded into the first stage's b (convention: include/flexarm/filter.h). */
int fa_controllers_emit_cmsis(const fa_controllers *ctl, FILE *f);

#endif

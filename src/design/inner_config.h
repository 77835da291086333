/* SPDX-License-Identifier: GPL-3.0-or-later */
/* inner_config.h - the inner-loop design a config asks for ([inner] design = paper | lead,
 * design_step, max_overshoot, settling_time: plain data in the config), done here, after the
 * config is loaded: a(z), b(z) from the motor (inner_design.h) become the config's [inner] a,
 * a_den, b, b_den, so everything downstream uses the designed loop.
 */
#ifndef FLEXARM_INNER_CONFIG_H
#define FLEXARM_INNER_CONFIG_H

#include <stddef.h>

#include "config/config.h"
#include "design/inner_design.h"

/* Design a(z), b(z) for a loaded config with [inner] design (nothing without): 0, or 2 with
 * "FILE:LINE: error: [inner] design: ..." at that key in err.  Sets cfg->inner_design_met and
 * inner_design_note. */
int fa_config_design_inner(fa_config *cfg, char *err, size_t errlen);

/* fa_config_load, then fa_config_design_inner: a config loaded for use.  0, or 2 with the
 * error in err. */
int fa_config_load_designed(fa_config *cfg, const char *path, const char *const *sets, int n_sets, char *err,
                            size_t errlen);

/* Step figures of the configured (or designed) inner loop for a θmr step of `step` rad
 * (inner_design.c: linear loop, friction and coupling compensated). */
int fa_config_inner_figures(const fa_config *cfg, double step, fa_inner_step_figures *f);

#endif

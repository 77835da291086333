/* SPDX-License-Identifier: GPL-3.0-or-later */
/* derived.h - what a config derives stays in range: every array computed from a loaded
 * config before anything iterates on it (the plant's state matrix and its exact
 * discretisation over the inner period, the inner loop's M(z), the coupling compensation,
 * then the built controllers) must be finite and within FA_NUM_MAX (base/numeric.h) in
 * magnitude.  Each value typed is within that bound already; their products and quotients
 * (1e149 / 3e-4) may not be, and a matrix with such entries makes GSL's balancing loop without
 * end.  A failure is a config error naming the key that is likeliest the cause, at its line
 * (fa_config_check_derived, config/config.h). */
#ifndef FLEXARM_DERIVED_H
#define FLEXARM_DERIVED_H

#include <stddef.h>

#include "config/config.h"
#include "design/controllers.h"

/* The plant (nominal and as simulated: payload and stiffness scales), its discretisation, the
 * inner loop and the coupling compensation of a loaded config ([inner] design done): 0, or 2
 * with "FILE:LINE: error: ..." in err. */
int fa_config_check_plant(const fa_config *cfg, char *err, size_t errlen);

/* The built controllers' coefficients: 0, or 2 with "FILE:LINE: error: ..." in err. */
int fa_controllers_check(const fa_config *cfg, const fa_controllers *ctl, char *err, size_t errlen);

#endif

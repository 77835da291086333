/* SPDX-License-Identifier: GPL-3.0-or-later */
/* plant_emit.h - the simulated arm of a config as a C header for the firmware's `sim`
 * HAL variant (firmware/stm32f405/sim_plant.h): the simulator's closed-form substep
 * matrices in binary32, the rest state, the encoder resolution and the rig limits the
 * virtual rig would use (docs/firmware.md). */
#ifndef FLEXARM_PLANT_EMIT_H
#define FLEXARM_PLANT_EMIT_H

#include <stdio.h>

#include "config/config.h"

/* Returns 0, or 1/2 with a message in err (2: the config cannot be simulated). */
int fa_rig_emit_plant_header(const fa_config *cfg, FILE *f, char *err, size_t errlen);

#endif

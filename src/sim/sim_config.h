/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sim_config.h - the simulator (sim.h) as a config describes it: period, integration,
 * delay, sensors, the experiment's mismatches and disturbances. */
#ifndef FLEXARM_SIM_CONFIG_H
#define FLEXARM_SIM_CONFIG_H

#include "config/config.h"
#include "sim/sim.h"

/* The simulator options a config implies. */
void fa_config_sim_opts(const fa_config *cfg, fa_sim_opts *o);

#endif

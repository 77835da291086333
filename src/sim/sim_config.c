/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sim_config.c - the simulator options a config implies (see sim_config.h). */
#include "sim/sim_config.h"

#include <string.h>

void fa_config_sim_opts(const fa_config *cfg, fa_sim_opts *o)
{
    memset(o, 0, sizeof *o);
    o->T = cfg->inner_period;
    o->substeps = cfg->sim_substeps;
    o->method = cfg->sim_method;
    o->delay = cfg->inner_delay;
    o->clamp_tip = cfg->exp_kind == FA_EXP_MOTOR_STEP && cfg->clamp_tip;
    o->encoder_cpr = cfg->encoder_cpr;
    o->tip_noise_std = cfg->tip_noise_std;
    o->seed = cfg->seed;
    o->payload_scale = cfg->payload_scale;
    o->stiffness_scale = cfg->stiffness_scale;
    o->theta_m0 = cfg->exp_kind == FA_EXP_TIP_TRAJECTORY ? cfg->traj_start : 0.0;
    o->tip_perturb = cfg->tip_disturbance;
    o->tip_perturb_time = cfg->tip_disturbance_time;
}

/* SPDX-License-Identifier: MIT */
/* rig_params.h - the rig's identity, limits and inner-loop coefficients.
 *
 * In a real build this file is generated at design time from the run configuration;
 * this example holds the paper's inner loop (§4.1: a(z) = 17.442 - 2.442 z^-1,
 * b(z) = 6.667 - 5.667 z^-1 at T = 3 ms) with the documented motor assumption
 * K = 0.112985 N m/A and the identified Coulomb compensation of 0.132 A.
 * Board-specific: the encoder resolution, limits and sensors.
 */
#ifndef FLEXARM_M4F_RIG_PARAMS_H
#define FLEXARM_M4F_RIG_PARAMS_H

#include <string.h>

#include "flexarm/inner.h"
#include "rig.h"

/* `make firmware CONFIG=data/x.ini` generates the controllers of that config with
 * `flexarm-run design --emit-header` and passes the header here as FLEXARM_RIG_CONTROLLERS:
 * the rig's inner loop is then exactly the host's. */
#ifdef FLEXARM_RIG_CONTROLLERS
#include FLEXARM_RIG_CONTROLLERS
#endif

static inline int rig_params(fa_rig_config *c, fa_inner_coeffs *inner)
{
#ifdef FLEXARM_RIG_CONTROLLERS
    memcpy(inner, &flexarm_inner, sizeof *inner);   /* padding too: fa_rig_init compares the bytes */
#else
    const fa_real a_num[3] = {FA_R(17.442), FA_R(-2.442), FA_R(0.0)};
    const fa_real b_num[3] = {FA_R(6.667), FA_R(-5.667), FA_R(0.0)};
    const fa_real den[2] = {FA_R(0.0), FA_R(0.0)};
    int r = fa_inner_loop_init(inner, a_num, den, b_num, den, FA_R(0.112985));
    if (r != FA_OK) return r;
    inner->coulomb_pos_A = FA_R(0.132);
    inner->coulomb_neg_A = FA_R(0.132);
    inner->sign_limit = FA_R(0.002);       /* 2 mrad rule */
#endif

    c->name = "m4f-example";
#ifdef FLEXARM_N_MASSES
    /* the sensor layout the config's inner loop needs: every mass angle */
    c->sensors = (uint8_t)(FA_SENSOR_ENCODER | FA_SENSOR_TIP | (FLEXARM_N_MASSES > 1 ? FA_SENSOR_INTERMEDIATE : 0u));
    c->n_intermediate = FLEXARM_N_MASSES - 1;
#else
    c->sensors = FA_SENSOR_ENCODER | FA_SENSOR_TIP;
    c->n_intermediate = 0;
#endif
    c->counts_per_rev = 4000u;             /* 1000-line encoder, quadrature */
    c->current_limit = FA_R(6.5);          /* paper: 6 A peak for a 400 mrad step */
    c->angle_limit = FA_R(1.5);
    c->min_period_us = 1000u;
    c->max_period_us = 20000u;
    c->watchdog_us = 30000u;               /* ten periods at 3 ms */
    c->inner = inner;
    c->lockstep = 0;
    return FA_OK;
}

#endif /* FLEXARM_M4F_RIG_PARAMS_H */

/* SPDX-License-Identifier: MIT */
/* rig_params.h - the STM32F405 rig's identity, limits and inner loop.
 *
 * With FLEXARM_RIG_CONTROLLERS (`make firmware BOARD=stm32f405 CONFIG=...`) the inner
 * loop and the number of masses come from the config's emitted header, so the sensor
 * layout the rig reports (n_intermediate = masses - 1, unless BOARD_N_INTERMEDIATE says
 * otherwise) is the one its inner loop needs.
 * With FLEXARM_SIM_PLANT (the `sim` variant) the encoder resolution and the limits come
 * from the generated plant header too.  Without either: the paper's inner loop (§4.1).
 */
#ifndef FLEXARM_STM32F405_RIG_PARAMS_H
#define FLEXARM_STM32F405_RIG_PARAMS_H

#include "flexarm/inner.h"
#include "board.h"
#include "rig.h"

#ifdef FLEXARM_RIG_CONTROLLERS
#include FLEXARM_RIG_CONTROLLERS
#endif
#ifdef FLEXARM_SIM_PLANT
#include FLEXARM_SIM_PLANT
#endif

#ifndef FLEXARM_N_MASSES
#define FLEXARM_N_MASSES 1
#endif
/* The intermediate sensors wired to the board (ADC1 IN12 onwards, docs/firmware.md): by
 * default the ones the config's inner loop needs.  A board with fewer or more boots all the
 * same and reports the mismatch as FAULT CONFIG (firmware/common/rig.c). */
#ifndef BOARD_N_INTERMEDIATE
#define BOARD_N_INTERMEDIATE (FLEXARM_N_MASSES - 1)
#endif
#ifndef FLEXARM_RIG_CPR
#define FLEXARM_RIG_CPR BOARD_ENCODER_CPR
#endif
#ifndef FLEXARM_RIG_CURRENT_LIMIT
#define FLEXARM_RIG_CURRENT_LIMIT FA_R(6.5)   /* paper: 6 A peak for a 400 mrad step */
#endif
#ifndef FLEXARM_RIG_ANGLE_LIMIT
#define FLEXARM_RIG_ANGLE_LIMIT FA_R(1.5)
#endif
#ifndef FLEXARM_RIG_WATCHDOG_US
#define FLEXARM_RIG_WATCHDOG_US 30000u        /* ten periods at 3 ms */
#endif

static inline int rig_params(fa_rig_config *c, fa_inner_coeffs *inner)
{
#ifdef FLEXARM_RIG_CONTROLLERS
    /* the header's constant, in flash: the rig steps it as a compile-time constant and
     * only checks that cfg.inner holds the same bytes (firmware/common/rig.c) */
    (void)inner;
    c->inner = &flexarm_inner;
#else
    const fa_real a_num[3] = {FA_R(17.442), FA_R(-2.442), FA_R(0.0)};
    const fa_real b_num[3] = {FA_R(6.667), FA_R(-5.667), FA_R(0.0)};
    const fa_real den[2] = {FA_R(0.0), FA_R(0.0)};
    int r = fa_inner_loop_init(inner, a_num, den, b_num, den, FA_R(0.112985));
    if (r != FA_OK) return r;
    inner->coulomb_pos_A = FA_R(0.132);
    inner->coulomb_neg_A = FA_R(0.132);
    inner->sign_limit = FA_R(0.002);
#endif
    c->name = "flexarm-f405";
    c->sensors = (uint8_t)(FA_SENSOR_ENCODER | FA_SENSOR_TIP | FA_SENSOR_CURRENT |
                           (BOARD_N_INTERMEDIATE > 0 ? FA_SENSOR_INTERMEDIATE : 0u));
    c->n_intermediate = BOARD_N_INTERMEDIATE;
    c->counts_per_rev = FLEXARM_RIG_CPR;
    c->current_limit = FLEXARM_RIG_CURRENT_LIMIT;
    c->angle_limit = FLEXARM_RIG_ANGLE_LIMIT;
    c->min_period_us = 1000u;
    c->max_period_us = 20000u;
    c->watchdog_us = FLEXARM_RIG_WATCHDOG_US;
#ifndef FLEXARM_RIG_CONTROLLERS
    c->inner = inner;
#endif
    c->lockstep = 1;   /* the board paces the periods (main.c) */
    return FA_OK;
}

#endif /* FLEXARM_STM32F405_RIG_PARAMS_H */

/* SPDX-License-Identifier: MIT */
/* sim_plant.h - the `sim` HAL variant: a simulated arm on the MCU in place of the encoder,
 * the ADC and the DAC, so that the real firmware (main loop, protocol, watchdog, UART,
 * timers) controls a plant under an emulator or on a bare board.
 *
 * The plant is a float port of the simulator's closed-form step (src/sim/sim.c): over
 * each RK4 substep with a constant Coulomb force, x+ = P x + q u with u = K i - F_c,
 * x = (θm, ωm, θ1..θn, θ'1..θ'n); while the motor is stuck (ω = 0, drive within the
 * Coulomb level) x+ = Ps x.  P, q, Ps and the rest state come from the host simulator
 * of the same config (a generated header, FLEXARM_SIM_PLANT).  Its limits against the
 * host simulator: binary32 arithmetic; the Coulomb force is decided once per substep
 * (the host falls back to a full RK4 substep where the friction changes inside one);
 * no sensor noise and no tip perturbation; the encoder is the config's resolution.
 * The current holds over each period (zero-order hold), as it does on a real drive.
 */
#ifndef FLEXARM_SIM_PLANT_H
#define FLEXARM_SIM_PLANT_H

#include <stdint.h>

#include "rig_hal.h"

#define FA_SIM_PLANT_MAX_NX 14   /* 2 + 2 * 6 masses */

typedef struct {
    int n, nx, substeps;
    uint32_t cpr;                           /* encoder counts per revolution */
    float K, i_max, coulomb_pos, coulomb_neg, window;
    const float *P, *q, *Ps, *drive_row;    /* nx x nx row-major, nx, nx x nx, nx */
    const float *x0;                        /* rest state at the trajectory's start */
} fa_sim_plant_coeffs;

typedef struct {
    const fa_sim_plant_coeffs *c;
    float x[FA_SIM_PLANT_MAX_NX];
    float origin;                           /* the sensors' zero: 0, or with BOARD_SIM_ZERO_AT_BOOT
                                               the motor angle at power-up, where an incremental
                                               encoder reads 0 (the host then homes) */
    float i_now, i_interval;                /* the drive's current now / over the interval ending */
    int sampled;
    int (*latched)(const void *ctx);        /* optional: a latched rig cuts the drive at once */
    const void *latched_ctx;
    long steps;
} fa_sim_plant;

void fa_sim_plant_init(fa_sim_plant *p, const fa_sim_plant_coeffs *c);
/* One control period with current i held (saturated at ±i_max). */
void fa_sim_plant_step(fa_sim_plant *p, float i);
/* Replace the encoder, sensor, current-sense and drive functions of h with the plant's;
 * the clock and the UART stay the board's. */
void fa_sim_plant_attach(fa_sim_plant *p, fa_rig_hal *h);

#endif /* FLEXARM_SIM_PLANT_H */

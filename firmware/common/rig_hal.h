/* SPDX-License-Identifier: MIT */
/* rig_hal.h - what the portable rig logic needs from the hardware.
 *
 * A struct of function pointers plus a context pointer, so the same rig logic runs on
 * a microcontroller (firmware/stm32f405/), against a mock in a host test, or against the
 * simulated plant as a virtual rig.  Every function must return promptly: the rig
 * logic is polled from a main loop and never waits.
 */
#ifndef FLEXARM_RIG_HAL_H
#define FLEXARM_RIG_HAL_H

#include <stddef.h>
#include <stdint.h>

#include "flexarm/types.h"

typedef struct fa_rig_hal {
    void *ctx;   /* passed to every call */

    /* Free-running microsecond clock; wraps modulo 2^32 (the rig only uses differences). */
    uint32_t (*micros)(void *ctx);

    /* Motor encoder position in counts (quadrature edges), signed, zero where the rig booted. */
    int32_t (*read_encoder)(void *ctx);

    /* Tip sensor and n_inter intermediate sensors [rad]; returns 0 on success, non-zero
     * when a reading failed (the rig then flags the sample and, while running, faults). */
    int (*read_sensors)(void *ctx, fa_real *tip, fa_real *inter, int n_inter);

    /* Measured motor current [A] (0 when the rig has no current sensor). */
    fa_real (*read_current)(void *ctx);

    /* Command the motor current [A].  Called with 0 to make the drive safe. */
    void (*set_current)(void *ctx, fa_real amps);

    /* Non-blocking UART: read up to cap received bytes (returns how many, 0 if none);
     * write up to n bytes (returns how many were accepted, possibly fewer). */
    size_t (*uart_read)(void *ctx, uint8_t *buf, size_t cap);
    size_t (*uart_write)(void *ctx, const uint8_t *buf, size_t n);

    /* Drive enable (the amplifier's enable input): on = 1 at START, after the current is
     * zeroed; off = 0 first of all on every stop and fault, before the current is zeroed and
     * before anything is reported.  Optional: NULL for a rig without an enable line (the
     * host's virtual rig, a mock). */
    void (*set_enable)(void *ctx, int on);
} fa_rig_hal;

#endif /* FLEXARM_RIG_HAL_H */

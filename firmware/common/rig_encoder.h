/* SPDX-License-Identifier: MIT */
/* rig_encoder.h - a 16-bit hardware encoder count extended to 32 bits in software.
 *
 * Each update adds the modular 16-bit difference since the previous one, so the count is
 * right as long as the counter moves less than 32768 counts between two updates.  The rig
 * reads the encoder once per period while running; between sessions nothing did, and a move
 * of more than 32767 counts while idle aliased by 65536.  The board therefore also updates it
 * from a timer (the STM32F405: SysTick, every 1 ms, with the period's read under the same
 * interrupt mask), whether a session runs or not. */
#ifndef FLEXARM_RIG_ENCODER_H
#define FLEXARM_RIG_ENCODER_H

#include <stdint.h>

typedef struct {
    uint16_t last;   /* the counter at the previous update */
    int32_t count;   /* the extended count */
} fa_enc16;

static inline void fa_enc16_init(fa_enc16 *e, uint16_t raw)
{
    e->last = raw;
    e->count = 0;
}

/* Take the counter's value now; returns the extended count. */
static inline int32_t fa_enc16_update(fa_enc16 *e, uint16_t raw)
{
    /* the difference in 32 bits modulo 2^32: the count itself wraps like a 32-bit counter */
    e->count = (int32_t)((uint32_t)e->count + (uint32_t)(int32_t)(int16_t)(uint16_t)(raw - e->last));
    e->last = raw;
    return e->count;
}

#endif /* FLEXARM_RIG_ENCODER_H */

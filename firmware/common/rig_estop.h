/* SPDX-License-Identifier: MIT */
/* rig_estop.h - debouncing the local e-stop input (docs/firmware.md).
 *
 * The board samples the raw input at a fixed rate (the STM32F405: every SysTick, 1 ms) and
 * gives fa_rig_estop_input the debounced state.  Asymmetric on purpose: the stop is taken
 * after n_on consecutive active samples (a short glitch is ignored, a real press acts within
 * n_on ms), the release only after n_off consecutive inactive ones (contact bounce on release
 * does not re-arm the rig). */
#ifndef FLEXARM_RIG_ESTOP_H
#define FLEXARM_RIG_ESTOP_H

#include <stdint.h>

typedef struct {
    uint8_t n_on, n_off;   /* consecutive samples to assert / to release, >= 1 */
    uint8_t run;           /* consecutive samples that disagree with the state */
    uint8_t state;         /* the debounced input: 1 = e-stop active */
} fa_debounce;

static inline void fa_debounce_init(fa_debounce *d, uint8_t n_on, uint8_t n_off, int state)
{
    d->n_on = n_on ? n_on : 1u;
    d->n_off = n_off ? n_off : 1u;
    d->run = 0;
    d->state = (uint8_t)(state != 0);
}

/* One raw sample (non-zero: active); returns the debounced state. */
static inline int fa_debounce_step(fa_debounce *d, int raw)
{
    if ((raw != 0) == (d->state != 0)) d->run = 0;
    else if (++d->run >= (d->state ? d->n_off : d->n_on)) {
        d->state = (uint8_t)!d->state;
        d->run = 0;
    }
    return d->state;
}

#endif /* FLEXARM_RIG_ESTOP_H */

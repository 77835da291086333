/* SPDX-License-Identifier: MIT */
/* rig_clock.h - a monotonic microsecond clock from a 1 ms SysTick interrupt.
 *
 * The SysTick down-counter reloads every millisecond and its interrupt counts the
 * milliseconds.  Between the reload and the interrupt (interrupts masked, a handler of
 * equal or higher priority running, or the emulator taking the interrupt late) the
 * counter already shows the new millisecond while the count still holds the old one:
 * ms * 1000 + elapsed then steps back by about 1 ms.  The pending bit of the SysTick
 * exception (ICSR.PENDSTSET) says that a reload has not been counted yet; with the
 * counter in the first half of its millisecond the reload came before the read and is
 * counted here.  Valid while the interrupt is never held off for half a millisecond.
 */
#ifndef FLEXARM_RIG_CLOCK_H
#define FLEXARM_RIG_CLOCK_H

#include <stdint.h>

/* ms: milliseconds counted by the interrupt; cvr: the counter (reload .. 0, counting
 * down); pending: the SysTick exception is pending; reload: the reload value (ticks per
 * ms - 1); ticks_per_us: counter ticks per µs. */
static inline uint32_t fa_systick_micros(uint32_t ms, uint32_t cvr, int pending, uint32_t reload,
                                         uint32_t ticks_per_us)
{
    uint32_t elapsed = reload - cvr;   /* ticks since the last reload */
    if (pending && elapsed < (reload + 1u) / 2u) ms++;   /* reloaded before the read, not yet counted */
    return ms * 1000u + elapsed / ticks_per_us;
}

#endif /* FLEXARM_RIG_CLOCK_H */

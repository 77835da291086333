/* SPDX-License-Identifier: MIT */
/* startup.h - what the shared Cortex-M4F start-up (startup.c) offers the boards. */
#ifndef FLEXARM_CM4_STARTUP_H
#define FLEXARM_CM4_STARTUP_H

#include <stdint.h>

/* The record the fault handler left before the reset: returns 1 with the exception number
 * (3 HardFault, 4 MemManage, 5 BusFault, 6 UsageFault, 2 NMI, 16 + n interrupt n) and the
 * stacked PC (0 when the stack pointer was not in RAM), then clears it; 0 after a normal
 * reset. */
int fa_fault_record_take(int *exception, uint32_t *pc);

#endif /* FLEXARM_CM4_STARTUP_H */

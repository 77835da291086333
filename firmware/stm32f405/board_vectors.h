/* SPDX-License-Identifier: MIT */
/* board_vectors.h - the STM32F405's 82 external interrupt slots for the shared start-up
 * (firmware/cm4/startup.c).  The rig uses two: TIM3 (the period) and USART2 (the host
 * link); every other slot is Default_Handler. */
#ifndef FLEXARM_STM32F405_BOARD_VECTORS_H
#define FLEXARM_STM32F405_BOARD_VECTORS_H

#include "board.h"

#define BOARD_N_IRQ 82

/* The board's safe state for the fault handlers: straight-line stores, nothing read but
 * constants, no call.  First the drive enable PB12 low (GPIOB_BSRR = BR12), then the DAC
 * at 0 A (DAC_DHR12R1 = board_dac_zero_code, the drive's own 0 A code).  r2, r3 only. */
#define BOARD_SAFE_STATE_ASM                                                          \
    "ldr r2, =0x40020418\n\t"      /* GPIOB_BSRR */                                   \
    "mov r3, #0x10000000\n\t"      /* BR12 */                                         \
    "str r3, [r2]\n\t"             /* drive enable off */                             \
    "ldr r2, =0x40007408\n\t"      /* DAC_DHR12R1 */                                  \
    "ldr r3, =board_dac_zero_code\n\t"                                                \
    "ldr r3, [r3]\n\t"                                                                \
    "str r3, [r2]\n\t"             /* 0 A */

#define FA__D FA_VEC_DEFAULT
#define FA__D8 FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D
#define BOARD_IRQ_VECTORS                                                   \
    FA__D8, FA__D8, FA__D8, FA__D, FA__D, FA__D, FA__D, FA__D, /* 0..28 */  \
    FA_VEC(TIM3_IRQHandler),                         /* 29 TIM3: the period */  \
    FA__D8,                                          /* 30..37 */           \
    FA_VEC(USART2_IRQHandler),                       /* 38 USART2: the host link */ \
    FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D, FA__D, FA__D /* 39..81 */

#endif /* FLEXARM_STM32F405_BOARD_VECTORS_H */

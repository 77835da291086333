/* SPDX-License-Identifier: MIT */
/* board_vectors.h - the STM32F405's 82 external interrupt slots for the shared start-up
 * (firmware/cm4/startup.c).  The rig uses two: TIM3 (the period) and USART2 (the host
 * link); every other slot is Default_Handler. */
#ifndef FLEXARM_STM32F405_BOARD_VECTORS_H
#define FLEXARM_STM32F405_BOARD_VECTORS_H

#include "board.h"

#define BOARD_N_IRQ 82

#define FA__D FA_VEC_DEFAULT
#define FA__D8 FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D
#define BOARD_IRQ_VECTORS                                                   \
    FA__D8, FA__D8, FA__D8, FA__D, FA__D, FA__D, FA__D, FA__D, /* 0..28 */  \
    FA_VEC(TIM3_IRQHandler),                         /* 29 TIM3: the period */  \
    FA__D8,                                          /* 30..37 */           \
    FA_VEC(USART2_IRQHandler),                       /* 38 USART2: the host link */ \
    FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D, FA__D, FA__D /* 39..81 */

#endif /* FLEXARM_STM32F405_BOARD_VECTORS_H */

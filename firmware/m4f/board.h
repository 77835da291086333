/* SPDX-License-Identifier: MIT */
/* board.h - the example Cortex-M4F board: SysTick clock and the rig HAL.
 *
 * Everything here except SysTick and the FPU is a BOARD-SPECIFIC PLACEHOLDER.  By
 * default the UART, encoder, sensors and current drive are stubs (no bytes in, bytes
 * out discarded, encoder 0, current commands recorded only), so the image links and
 * runs anywhere.  Define the BOARD_* macros below (see docs/firmware.md) to use the
 * register-level examples, or replace board.c with your board's drivers.
 */
#ifndef FLEXARM_M4F_BOARD_H
#define FLEXARM_M4F_BOARD_H

#include <stdint.h>

#include "rig_hal.h"

#ifndef BOARD_CORE_HZ
#define BOARD_CORE_HZ 16000000u   /* core clock after reset (e.g. a 16 MHz internal RC) */
#endif

/* Optional register-level examples (addresses of an STM32F4-style part; verify for yours):
 *   BOARD_UART_BASE     USART with SR at +0x00 (RXNE bit 5, TXE bit 7) and DR at +0x04,
 *                       already clocked, pinned and set to the baud rate; its RX interrupt
 *                       must call board_uart_rx_irq().
 *   BOARD_ENC_CNT_ADDR  16-bit timer counter in quadrature-encoder mode, extended to 32 bits
 *                       in software (poll at least once per 32768 counts). */

typedef struct {
    volatile uint8_t rx[256];         /* RX ring, written by the interrupt */
    volatile uint8_t rx_head, rx_tail;
    uint16_t enc_last;
    int32_t enc_count;
    fa_real current_cmd;              /* last current command [A] (stub drive) */
} board_ctx;

void board_init(board_ctx *b);
fa_rig_hal board_hal(board_ctx *b);
void board_uart_rx_irq(void);

#endif /* FLEXARM_M4F_BOARD_H */

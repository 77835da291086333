/* SPDX-License-Identifier: MIT */
/* board.h - STM32F405 board support for the rig firmware (pin map: docs/firmware.md).
 *
 *   clocks    HSE (BOARD_HSE_HZ) -> PLL -> 168 MHz core, APB1 42 MHz (timers 84 MHz),
 *             APB2 84 MHz; HSI 16 MHz when the crystal does not start
 *   USART2    PA2 TX / PA3 RX, 8N1 at the configured baud, interrupt-driven RX and TX rings
 *   SysTick   1 ms interrupt: the rig's microsecond clock (firmware/common/rig_clock.h)
 *   TIM3      update interrupt at the inner period: the sampling instant
 *   TIM4      quadrature encoder on PB6 / PB7 (theta_m), extended to 32 bits in software
 *   ADC1      current sense PC0 (IN10), tip / strain PC1 (IN11), intermediate sensors
 *             PC2..PC5 (IN12..IN15), PB0, PB1 (IN8, IN9)
 *   DAC1      PA4: the current amplifier's reference; PB12 drive enable (high = on, low
 *             from reset until a START, and again first of all on every stop and fault)
 *   PB13      local e-stop input (pull-up; a normally-closed contact to ground: open, pressed
 *             or a broken wire reads high = stop), debounced every SysTick
 *   IWDG      independent watchdog, ~50 ms, refreshed by the main loop
 *   CSS       clock security system on the HSE: its NMI cuts the drive, the main loop moves
 *             the clocks to the HSI and tells the rig (fa_rig_clock_fallback)
 *
 * QEMU's netduinoplus2 (7.2) models the USART, SysTick and, partly, TIM2..TIM5, but not
 * RCC, GPIO, DAC or IWDG (reads 0, writes ignored); board_init detects it (RCC_CR reads
 * 0, which real silicon never does: HSIRDY is set while the core runs from the HSI
 * after reset) and takes the machine's fixed clocks (168 MHz core, timers at 48 MHz).
 * Its timer model neither applies the prescaler to CNT nor wraps CNT at ARR, so its
 * update interrupts are not periodic: the emulated sessions are paced in lockstep.  The encoder, ADC and
 * DAC sit behind the rig HAL, so the `sim` variant (sim_plant.h) can replace them.
 */
#ifndef FLEXARM_STM32F405_BOARD_H
#define FLEXARM_STM32F405_BOARD_H

#include <stdint.h>

#include "rig_encoder.h"
#include "rig_hal.h"

#ifndef BOARD_HSE_HZ
#define BOARD_HSE_HZ 12000000u   /* Feather STM32F405 and pyboard crystals */
#endif
#ifndef BOARD_ENCODER_CPR
#define BOARD_ENCODER_CPR 4000u  /* 1000-line encoder, four edges per line */
#endif
/* current command: DAC volts = BOARD_DAC_ZERO_V + amps * BOARD_DAC_V_PER_A (0..3.3 V) */
#ifndef BOARD_DAC_ZERO_V
#define BOARD_DAC_ZERO_V 1.65f
#endif
#ifndef BOARD_DAC_V_PER_A
#define BOARD_DAC_V_PER_A 0.2f
#endif
/* current sense: amps = (ADC volts - BOARD_ISENSE_ZERO_V) * BOARD_ISENSE_A_PER_V */
#ifndef BOARD_ISENSE_ZERO_V
#define BOARD_ISENSE_ZERO_V 1.65f
#endif
#ifndef BOARD_ISENSE_A_PER_V
#define BOARD_ISENSE_A_PER_V 5.0f
#endif
/* tip and intermediate sensors: rad = (ADC volts - 1.65 V) * BOARD_ANGLE_RAD_PER_V */
#ifndef BOARD_ANGLE_RAD_PER_V
#define BOARD_ANGLE_RAD_PER_V 0.5f
#endif

/* the DAC code of 0 A: the same expression the drive and the fault handlers use */
#define BOARD_DAC_ZERO_CODE ((uint32_t)(BOARD_DAC_ZERO_V * (4095.0f / 3.3f) + 0.5f))
/* the e-stop input's debounce, in SysTick samples (1 ms): asserted after BOARD_ESTOP_ON_MS
 * samples high in a row, released after BOARD_ESTOP_OFF_MS low in a row */
#ifndef BOARD_ESTOP_ON_MS
#define BOARD_ESTOP_ON_MS 3u
#endif
#ifndef BOARD_ESTOP_OFF_MS
#define BOARD_ESTOP_OFF_MS 50u
#endif

#define BOARD_UART_RX_RING 256u   /* powers of two */
#define BOARD_UART_TX_RING 512u

typedef struct {
    uint32_t sysclk_hz, apb1_hz, tim_hz;  /* the clock tree as set up */
    int emulated;                         /* RCC reads as 0: QEMU's model */
    int clock_fallback;                   /* HSE or PLL did not come up: HSI 16 MHz */
    int iwdg_reset;                       /* the last reset came from the independent watchdog */
    fa_enc16 enc;                         /* TIM4 extended to 32 bits: every period and every SysTick */
    fa_real current_cmd;                  /* last command given to the drive [A] */
} board_ctx;

/* Clocks, pins, USART2 at baud, the µs clock, encoder, ADC, DAC (at 0 A), drive enable. */
void board_init(board_ctx *b, uint32_t baud);
/* The rig HAL on the real peripherals. */
fa_rig_hal board_hal(board_ctx *b);
/* The µs clock (SysTick): monotonic, wraps only modulo 2^32. */
uint32_t board_micros(void);
/* Period timer (TIM3): an update interrupt every period_us, counted for board_ticks_take. */
void board_tick_start(uint32_t period_us);
void board_tick_stop(void);
/* Timer interrupts since the last call (more than one: periods were lost). */
uint32_t board_ticks_take(void);
/* Independent watchdog: start (about 50 ms) and refresh. */
void board_iwdg_start(void);
void board_iwdg_refresh(void);
/* The local e-stop input, debounced (1 = stop). */
int board_estop_active(void);
/* 1 once after the clock security system saw the HSE fail (the NMI has cut the drive). */
int board_clock_failed_take(void);
/* After a clock failure: the buses to the HSI without prescalers, SysTick and USART2 retimed. */
void board_clock_retime(board_ctx *b, uint32_t baud);
/* Test builds only (FW_TEST_*): the e-stop input reads active / a clock failure is injected. */
void board_test_estop(int active);
void board_test_clock_fail(void);
/* Sleep until the next interrupt. */
void board_idle(void);
/* Received bytes not yet read / period interrupts not yet taken. */
int board_rx_pending(void);
int board_ticks_pending(void);

void USART2_IRQHandler(void);
void TIM3_IRQHandler(void);
void SysTick_Handler(void);
void NMI_Handler(void);

#endif /* FLEXARM_STM32F405_BOARD_H */

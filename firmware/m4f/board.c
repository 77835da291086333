/* SPDX-License-Identifier: MIT */
/* board.c - example HAL for a Cortex-M4F board (see board.h for what is a placeholder). */
#include "board.h"
#include "rig_clock.h"

#include <stddef.h>

/* SysTick (core peripheral, identical on every Cortex-M4) */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define TICKS_PER_US (BOARD_CORE_HZ / 1000000u)

/* Interrupt handlers have no context argument: the two pieces of state they touch live
 * here and nowhere else. */
static volatile uint32_t board_ms;
static board_ctx *board_irq_ctx;

void SysTick_Handler(void) { board_ms++; }

#define SCB_ICSR (*(volatile uint32_t *)0xE000ED04u)
#define SCB_ICSR_PENDSTSET (1u << 26)

static uint32_t hal_micros(void *ctx)
{
    uint32_t ms, cvr;
    int pending;
    (void)ctx;
    /* a millisecond boundary between the reads shows as a changed board_ms: retry; a reload
     * not yet counted by the interrupt shows as the pending bit (rig_clock.h) */
    do {
        ms = board_ms;
        cvr = SYST_CVR;
        pending = (SCB_ICSR & SCB_ICSR_PENDSTSET) != 0;
    } while (ms != board_ms);
    return fa_systick_micros(ms, cvr, pending, SYST_RVR, TICKS_PER_US);
}

static int32_t hal_read_encoder(void *ctx)
{
    board_ctx *b = (board_ctx *)ctx;
#ifdef BOARD_ENC_CNT_ADDR
    uint16_t now = (uint16_t)(*(volatile uint32_t *)(BOARD_ENC_CNT_ADDR));
    b->enc_count += (int16_t)(uint16_t)(now - b->enc_last);   /* modular 16-bit difference */
    b->enc_last = now;
#endif
    return b->enc_count;
}

/* PLACEHOLDER: tip and intermediate sensors (strain gauges, camera, accelerometers...). */
static int hal_read_sensors(void *ctx, fa_real *tip, fa_real *inter, int n_inter)
{
    int k;
    (void)ctx;
    *tip = FA_R(0.0);
    for (k = 0; k < n_inter; k++) inter[k] = FA_R(0.0);
    return 0;
}

/* PLACEHOLDER: current-sense ADC. */
static fa_real hal_read_current(void *ctx)
{
    (void)ctx;
    return FA_R(0.0);
}

/* PLACEHOLDER: the current amplifier's reference (DAC or PWM).  Must be safe at 0. */
static void hal_set_current(void *ctx, fa_real amps)
{
    ((board_ctx *)ctx)->current_cmd = amps;
}

#ifdef BOARD_UART_BASE
#define UART_SR (*(volatile uint32_t *)(BOARD_UART_BASE + 0x00u))
#define UART_DR (*(volatile uint32_t *)(BOARD_UART_BASE + 0x04u))
#define UART_SR_RXNE (1u << 5)
#define UART_SR_TXE (1u << 7)

void board_uart_rx_irq(void)
{
    board_ctx *b = board_irq_ctx;
    while (UART_SR & UART_SR_RXNE) {
        uint8_t byte = (uint8_t)UART_DR;
        uint8_t next = (uint8_t)(b->rx_head + 1u);
        if (next != b->rx_tail) {   /* full: drop, the CRC will reject the frame */
            b->rx[b->rx_head] = byte;
            b->rx_head = next;
        }
    }
}

static size_t hal_uart_write(void *ctx, const uint8_t *buf, size_t n)
{
    size_t k = 0;
    (void)ctx;
    while (k < n && (UART_SR & UART_SR_TXE)) UART_DR = buf[k++];
    return k;
}
#else
void board_uart_rx_irq(void) {}

/* PLACEHOLDER: no UART wired up; output is discarded. */
static size_t hal_uart_write(void *ctx, const uint8_t *buf, size_t n)
{
    (void)ctx;
    (void)buf;
    return n;
}
#endif

static size_t hal_uart_read(void *ctx, uint8_t *buf, size_t cap)
{
    board_ctx *b = (board_ctx *)ctx;
    size_t k = 0;
    while (k < cap && b->rx_tail != b->rx_head) {
        buf[k++] = b->rx[b->rx_tail];
        b->rx_tail = (uint8_t)(b->rx_tail + 1u);
    }
    return k;
}

void board_init(board_ctx *b)
{
    size_t k;
    for (k = 0; k < sizeof b->rx; k++) b->rx[k] = 0;
    b->rx_head = b->rx_tail = 0;
    b->enc_count = 0;
    b->current_cmd = FA_R(0.0);
#ifdef BOARD_ENC_CNT_ADDR
    b->enc_last = (uint16_t)(*(volatile uint32_t *)(BOARD_ENC_CNT_ADDR));
#else
    b->enc_last = 0;
#endif
    board_irq_ctx = b;
    SYST_RVR = BOARD_CORE_HZ / 1000u - 1u;   /* 1 ms interrupt */
    SYST_CVR = 0;
    SYST_CSR = 0x7u;                         /* core clock, interrupt, enable */
}

fa_rig_hal board_hal(board_ctx *b)
{
    fa_rig_hal h;
    h.ctx = b;
    h.micros = hal_micros;
    h.read_encoder = hal_read_encoder;
    h.read_sensors = hal_read_sensors;
    h.read_current = hal_read_current;
    h.set_current = hal_set_current;
    h.uart_read = hal_uart_read;
    h.uart_write = hal_uart_write;
    return h;
}

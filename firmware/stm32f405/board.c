/* SPDX-License-Identifier: MIT */
/* board.c - STM32F405 board support, register level (see board.h for the pin map). */
#include "board.h"

#include <stddef.h>
#include <string.h>

#include "rig_clock.h"
#include "rig_estop.h"
#include "stm32f405.h"

#define BOARD_WAIT_LOOPS 200000u   /* bound on every wait for a ready flag */

/* Interrupt handlers have no context argument: the rings and the tick counter live here. */
static volatile uint8_t rx_ring[BOARD_UART_RX_RING];
static volatile uint32_t rx_head, rx_tail;   /* head written by the ISR, tail by the main loop */
static uint8_t tx_ring[BOARD_UART_TX_RING];       /* filled before tx_head moves (compiler barrier) */
static volatile uint32_t tx_head, tx_tail;   /* head written by the main loop, tail by the ISR */
static volatile uint32_t rx_overruns;
static volatile uint32_t ticks;
static board_ctx *the_board;                 /* for SysTick's encoder update */
static fa_debounce estop_db;                 /* written by SysTick only */
static volatile int estop_test;              /* test builds: the input forced active */
static volatile int clock_failed, clock_test;

/* 0 A on the DAC: the drive's code, read by the fault handlers too (firmware/cm4/startup.c) */
const uint32_t board_dac_zero_code = BOARD_DAC_ZERO_CODE;

/* ---- clocks ------------------------------------------------------------------------ */

static int wait_set(volatile uint32_t *reg, uint32_t mask, uint32_t want)
{
    uint32_t k;
    for (k = 0; k < BOARD_WAIT_LOOPS; k++)
        if ((*reg & mask) == want) return 1;
    return 0;
}

static void clock_init(board_ctx *b)
{
    const uint32_t pllm = BOARD_HSE_HZ / 2000000u;   /* 2 MHz into the VCO */
    const uint32_t plln = 168u, pllp = 2u, pllq = 7u; /* VCO 336 MHz: 168 MHz core, 48 MHz USB */
    b->emulated = RCC_CR == 0u;
    if (b->emulated) {
        /* QEMU: the core runs at the machine's 168 MHz, TIM2..5 at a fixed 48 MHz; the
         * USART has no baud clock */
        b->sysclk_hz = 168000000u;
        b->apb1_hz = 42000000u;
        b->tim_hz = 48000000u;
        return;
    }
    b->sysclk_hz = 16000000u;   /* HSI after reset */
    b->apb1_hz = 16000000u;
    b->tim_hz = 16000000u;
    RCC_CR |= RCC_CR_HSEON;
    if (!wait_set(&RCC_CR, RCC_CR_HSERDY, RCC_CR_HSERDY)) { b->clock_fallback = 1; return; }
    RCC_APB1ENR |= RCC_APB1ENR_PWR;
    PWR_CR |= PWR_CR_VOS;   /* scale 1: needed for 168 MHz */
    FLASH_ACR = FLASH_ACR_LATENCY_5WS | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    RCC_PLLCFGR = pllm | (plln << 6) | (((pllp >> 1) - 1u) << 16) | RCC_PLLCFGR_SRC_HSE | (pllq << 24);
    RCC_CR |= RCC_CR_PLLON;
    if (!wait_set(&RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY)) { b->clock_fallback = 1; return; }
    RCC_CFGR = RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2 | RCC_CFGR_SW_PLL;
    if (!wait_set(&RCC_CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL)) { b->clock_fallback = 1; return; }
    RCC_CR |= RCC_CR_CSSON;   /* from now on a failing crystal raises the NMI (NMI_Handler) */
    b->sysclk_hz = 168000000u;
    b->apb1_hz = 42000000u;
    b->tim_hz = 84000000u;   /* APB1 prescaler > 1: timers at twice PCLK1 */
}

/* ---- pins -------------------------------------------------------------------------- */

static void pin_mode(uint32_t port, unsigned pin, uint32_t mode, uint32_t af)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2 * pin))) | (mode << (2 * pin));
    if (mode == GPIO_MODE_AF) {
        volatile uint32_t *afr = pin < 8 ? &GPIO_AFRL(port) : &GPIO_AFRH(port);
        unsigned sh = 4 * (pin & 7u);
        *afr = (*afr & ~(0xFu << sh)) | (af << sh);
        GPIO_OSPEEDR(port) |= 2u << (2 * pin);
    }
}

/* ---- USART2 ------------------------------------------------------------------------ */

void USART2_IRQHandler(void)
{
    uint32_t sr = USART_SR(USART2_BASE);
    if (sr & (USART_SR_RXNE | USART_SR_ORE)) {
        uint8_t byte = (uint8_t)USART_DR(USART2_BASE);   /* reading DR clears RXNE and ORE */
        if (sr & USART_SR_ORE) rx_overruns++;
        if (rx_head - rx_tail < BOARD_UART_RX_RING) {
            rx_ring[rx_head % BOARD_UART_RX_RING] = byte;
            rx_head++;
        } else rx_overruns++;   /* ring full: the frame's CRC will reject what is left */
    }
    /* send while the data register is free: one byte on silicon (TXE drops until the shift
     * register takes it), the whole ring under QEMU, whose USART sends synchronously */
    while ((USART_CR1(USART2_BASE) & USART_CR1_TXEIE) && (USART_SR(USART2_BASE) & USART_SR_TXE)) {
        if (tx_tail == tx_head) {
            USART_CR1(USART2_BASE) &= ~USART_CR1_TXEIE;   /* ring empty */
            break;
        }
        USART_DR(USART2_BASE) = tx_ring[tx_tail % BOARD_UART_TX_RING];
        tx_tail++;
    }
}

static void usart2_init(const board_ctx *b, uint32_t baud)
{
    RCC_APB1ENR |= RCC_APB1ENR_USART2;
    pin_mode(GPIOA_BASE, 2, GPIO_MODE_AF, 7u);
    pin_mode(GPIOA_BASE, 3, GPIO_MODE_AF, 7u);
    GPIO_PUPDR(GPIOA_BASE) |= 1u << (2 * 3);   /* pull-up on RX: an open line reads idle */
    USART_CR1(USART2_BASE) = 0;
    USART_BRR(USART2_BASE) = (b->apb1_hz + baud / 2u) / baud;   /* 16x oversampling: DIV = f / baud */
    USART_CR2(USART2_BASE) = 0;
    USART_CR3(USART2_BASE) = 0;
    USART_CR1(USART2_BASE) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    NVIC_IPR8(USART2_IRQn) = 0x40;   /* above the period timer: a byte must not wait a period */
    NVIC_ISER(USART2_IRQn / 32) = 1u << (USART2_IRQn % 32);
}

/* Each index is read once and published once, after the bytes: the ISR moves only the
 * other one, and volatile accesses keep their order. */
static size_t hal_uart_read(void *ctx, uint8_t *buf, size_t cap)
{
    uint32_t tail = rx_tail, head = rx_head;
    size_t k = 0;
    (void)ctx;
    while (k < cap && tail != head) buf[k++] = rx_ring[tail++ % BOARD_UART_RX_RING];
    rx_tail = tail;
    return k;
}

static size_t hal_uart_write(void *ctx, const uint8_t *buf, size_t n)
{
    uint32_t head = tx_head, room = BOARD_UART_TX_RING - (head - tx_tail);
    size_t k;
    (void)ctx;
    if (n > room) n = room;
    k = BOARD_UART_TX_RING - head % BOARD_UART_TX_RING;   /* bytes up to the ring's end */
    if (k > n) k = n;
    memcpy(tx_ring + head % BOARD_UART_TX_RING, buf, k);
    memcpy(tx_ring, buf + k, n - k);
    __asm__ volatile("" ::: "memory");   /* the bytes are in the ring before the ISR may see them */
    tx_head = head + (uint32_t)n;
    if (n) {
        /* the ISR drains the ring.  Setting TXEIE with TXE set raises the interrupt on
         * silicon; QEMU 7.2's USART raises it for RXNE only, so pend it by hand as well
         * (harmless on silicon: the handler finds TXE and sends) */
        USART_CR1(USART2_BASE) |= USART_CR1_TXEIE;
        NVIC_ISPR(USART2_IRQn / 32) = 1u << (USART2_IRQn % 32);
    }
    return n;
}

/* ---- clocks: µs (SysTick) and the period (TIM3) ----------------------------------------- */

static volatile uint32_t systick_ms;
static uint32_t systick_reload, systick_ticks_per_us;

/* The ms count; the encoder extended whether a session runs or not (a move of more than
 * 32767 counts between two periods, or while idle, would alias); the e-stop input sampled. */
void SysTick_Handler(void)
{
    systick_ms++;
    if (the_board) (void)fa_enc16_update(&the_board->enc, (uint16_t)TIM_CNT(TIM4_BASE));
    (void)fa_debounce_step(&estop_db, ((GPIO_IDR(GPIOB_BASE) >> 13) & 1u) || estop_test);
}

uint32_t board_micros(void)
{
    static uint32_t last;
    uint32_t ms, cvr, t;
    int pending;
    do {   /* a count between the reads changes systick_ms: read again */
        ms = systick_ms;
        cvr = SYST_CVR;
        pending = (SCB_ICSR & SCB_ICSR_PENDSTSET) != 0;
    } while (ms != systick_ms);
    t = fa_systick_micros(ms, cvr, pending, systick_reload, systick_ticks_per_us);
    /* never behind an earlier reading (an emulator may report the counter and the
     * pending bit inconsistently for a moment) */
    if ((int32_t)(t - last) < 0) t = last;
    last = t;
    return t;
}

static uint32_t hal_micros(void *ctx)
{
    (void)ctx;
    return board_micros();
}

/* SysTick at 1 ms from the core clock: the µs clock, and the wake-up between sessions */
static void micros_init(const board_ctx *b)
{
    systick_ticks_per_us = b->sysclk_hz / 1000000u;
    systick_reload = b->sysclk_hz / 1000u - 1u;
    SYST_RVR = systick_reload;
    SYST_CVR = 0;
    SYST_CSR = 0x7u;   /* core clock, interrupt, enable */
}

static uint32_t tick_tim_hz;

void TIM3_IRQHandler(void)
{
    if (TIM_SR(TIM3_BASE) & TIM_SR_UIF) {
        TIM_SR(TIM3_BASE) = ~TIM_SR_UIF;   /* rc_w0: write 0 to clear */
        ticks++;
    }
}

void board_tick_start(uint32_t period_us)
{
    RCC_APB1ENR |= RCC_APB1ENR_TIM3;
    TIM_CR1(TIM3_BASE) = 0;
    TIM_PSC(TIM3_BASE) = tick_tim_hz / 1000000u - 1u;   /* 1 MHz */
    TIM_ARR(TIM3_BASE) = period_us - 1u;                 /* 16 bits: periods up to 65.5 ms */
    TIM_CNT(TIM3_BASE) = 0;
    TIM_CR1(TIM3_BASE) = TIM_CR1_URS;
    TIM_EGR(TIM3_BASE) = TIM_EGR_UG;   /* load PSC; URS keeps this from raising UIF */
    TIM_SR(TIM3_BASE) = 0;
    ticks = 0;
    TIM_DIER(TIM3_BASE) = TIM_DIER_UIE;
    NVIC_IPR8(TIM3_IRQn) = 0x80;
    NVIC_ISER(TIM3_IRQn / 32) = 1u << (TIM3_IRQn % 32);
    TIM_CR1(TIM3_BASE) = TIM_CR1_URS | TIM_CR1_CEN;
}

void board_tick_stop(void)
{
    TIM_CR1(TIM3_BASE) = 0;
    TIM_DIER(TIM3_BASE) = 0;
    ticks = 0;
}

uint32_t board_ticks_take(void)
{
    uint32_t n;
    __asm__ volatile("cpsid i" ::: "memory");
    n = ticks;
    ticks = 0;
    __asm__ volatile("cpsie i" ::: "memory");
    return n;
}

/* ---- encoder (TIM4) ------------------------------------------------------------------ */

static void encoder_init(board_ctx *b)
{
    RCC_APB1ENR |= RCC_APB1ENR_TIM4;
    pin_mode(GPIOB_BASE, 6, GPIO_MODE_AF, 2u);
    pin_mode(GPIOB_BASE, 7, GPIO_MODE_AF, 2u);
    TIM_CR1(TIM4_BASE) = 0;
    TIM_CCMR1(TIM4_BASE) = TIM_CCMR1_CC1S_TI1 | TIM_CCMR1_CC2S_TI2 | TIM_CCMR1_IC1F_8 | TIM_CCMR1_IC2F_8;
    TIM_CCER(TIM4_BASE) = 0;
    TIM_SMCR(TIM4_BASE) = TIM_SMCR_SMS_ENC3;
    TIM_ARR(TIM4_BASE) = 0xFFFFu;
    TIM_CNT(TIM4_BASE) = 0;
    TIM_CR1(TIM4_BASE) = TIM_CR1_CEN;
    fa_enc16_init(&b->enc, 0);
    the_board = b;
}

/* The period's read, under the interrupt mask: SysTick updates the same count. */
static int32_t hal_read_encoder(void *ctx)
{
    board_ctx *b = (board_ctx *)ctx;
    uint32_t primask;
    int32_t n;
    __asm__ volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask) :: "memory");
    n = fa_enc16_update(&b->enc, (uint16_t)TIM_CNT(TIM4_BASE));
    __asm__ volatile("msr primask, %0" :: "r"(primask) : "memory");
    return n;
}

/* ---- ADC1 ---------------------------------------------------------------------------- */

static const uint8_t adc_channel[8] = {10, 11, 12, 13, 14, 15, 8, 9};   /* current, tip, inter 1..6 */

static void adc_init(void)
{
    unsigned k;
    RCC_APB2ENR |= RCC_APB2ENR_ADC1;
    for (k = 0; k < 6; k++) pin_mode(GPIOC_BASE, k, GPIO_MODE_ANALOG, 0);
    pin_mode(GPIOB_BASE, 0, GPIO_MODE_ANALOG, 0);
    pin_mode(GPIOB_BASE, 1, GPIO_MODE_ANALOG, 0);
    ADC_CCR = ADC_CCR_ADCPRE_DIV4;      /* 84 MHz / 4 = 21 MHz ADC clock */
    ADC_SMPR1(ADC1_BASE) = 0x00012492u; /* 28 cycles on channels 10..15 */
    ADC_SMPR2(ADC1_BASE) = 0x12u << 24; /* and on channels 8, 9 */
    ADC_SQR1(ADC1_BASE) = 0;            /* one conversion per start */
    ADC_CR1(ADC1_BASE) = 0;
    ADC_CR2(ADC1_BASE) = ADC_CR2_ADON | ADC_CR2_EOCS;
}

/* One conversion of a channel [V]; returns -1 when it does not finish in time. */
static float adc_read_volts(unsigned channel)
{
    uint32_t k;
    ADC_SQR3(ADC1_BASE) = channel;
    ADC_CR2(ADC1_BASE) |= ADC_CR2_SWSTART;
    for (k = 0; k < 2000u; k++)
        if (ADC_SR(ADC1_BASE) & ADC_SR_EOC) return (float)(ADC_DR(ADC1_BASE) & 0xFFFu) * (3.3f / 4095.0f);
    return -1.0f;
}

static int hal_read_sensors(void *ctx, fa_real *tip, fa_real *inter, int n_inter)
{
    int k, bad = 0;
    float v = adc_read_volts(adc_channel[1]);
    (void)ctx;
    if (v < 0.0f) bad = 1;
    *tip = (fa_real)((v - 1.65f) * BOARD_ANGLE_RAD_PER_V);
    for (k = 0; k < n_inter && k < 6; k++) {
        v = adc_read_volts(adc_channel[2 + k]);
        if (v < 0.0f) bad = 1;
        inter[k] = (fa_real)((v - 1.65f) * BOARD_ANGLE_RAD_PER_V);
    }
    return bad;
}

static fa_real hal_read_current(void *ctx)
{
    float v = adc_read_volts(adc_channel[0]);
    (void)ctx;
    return v < 0.0f ? FA_R(0.0) : (fa_real)((v - BOARD_ISENSE_ZERO_V) * BOARD_ISENSE_A_PER_V);
}

/* ---- DAC1 and the drive enable --------------------------------------------------------- */

static void hal_set_current(void *ctx, fa_real amps)
{
    board_ctx *b = (board_ctx *)ctx;
    float v = BOARD_DAC_ZERO_V + (float)amps * BOARD_DAC_V_PER_A;
    float code = v * (4095.0f / 3.3f) + 0.5f;
    if (!(code >= 0.0f)) code = 0.0f;   /* NaN too */
    if (code > 4095.0f) code = 4095.0f;
    DAC_DHR12R1 = (uint32_t)code;
    b->current_cmd = amps;
}

/* Drive enable PB12: the rig raises it at START (the DAC at 0 A) and drops it first on every
 * stop and fault; the fault handlers drop it with the same store. */
static void hal_set_enable(void *ctx, int on)
{
    (void)ctx;
    GPIO_BSRR(GPIOB_BASE) = on ? 1u << 12 : 1u << (12 + 16);
}

static void dac_init(void)
{
    RCC_APB1ENR |= RCC_APB1ENR_DAC;
    pin_mode(GPIOA_BASE, 4, GPIO_MODE_ANALOG, 0);
    DAC_DHR12R1 = BOARD_DAC_ZERO_CODE;   /* 0 A before it is enabled */
    DAC_CR = DAC_CR_EN1;
    /* drive enable PB12: low before the pin becomes an output, and low until a START */
    GPIO_BSRR(GPIOB_BASE) = 1u << (12 + 16);
    pin_mode(GPIOB_BASE, 12, GPIO_MODE_OUT, 0);
}

/* ---- the local e-stop input (PB13) and the clock security system ------------------------ */

static void estop_init(void)
{
    pin_mode(GPIOB_BASE, 13, GPIO_MODE_IN, 0);
    GPIO_PUPDR(GPIOB_BASE) = (GPIO_PUPDR(GPIOB_BASE) & ~(3u << (2 * 13))) | (1u << (2 * 13));   /* pull-up */
    fa_debounce_init(&estop_db, BOARD_ESTOP_ON_MS, BOARD_ESTOP_OFF_MS, 0);
}

int board_estop_active(void) { return estop_db.state; }

void board_test_estop(int active) { estop_test = active; }

/* The crystal failed (CSSF; or a test build's injection): the drive off first, in stores, then
 * the flag for the main loop.  The hardware has already switched SYSCLK to the HSI.  Any other
 * NMI is a fault (Default_Handler). */
void NMI_Handler(void)
{
    if ((RCC_CIR & RCC_CIR_CSSF) || clock_test) {
        GPIO_BSRR(GPIOB_BASE) = 1u << (12 + 16);
        DAC_DHR12R1 = BOARD_DAC_ZERO_CODE;
        RCC_CIR = RCC_CIR_CSSC;
        clock_test = 0;
        clock_failed = 1;
        return;
    }
    __asm__ volatile("b Default_Handler");
}

void board_test_clock_fail(void)
{
    clock_test = 1;
    SCB_ICSR = SCB_ICSR_NMIPENDSET;
}

int board_clock_failed_take(void)
{
    int f = clock_failed;
    clock_failed = 0;
    return f;
}

/* ---- independent watchdog ---------------------------------------------------------------- */

void board_iwdg_start(void)
{
    IWDG_KR = IWDG_KEY_START;
    IWDG_KR = IWDG_KEY_UNLOCK;
    IWDG_PR = 0;      /* LSI 32 kHz / 4: 125 µs per count */
    IWDG_RLR = 400u;  /* 50 ms */
    IWDG_KR = IWDG_KEY_RELOAD;
}

void board_iwdg_refresh(void) { IWDG_KR = IWDG_KEY_RELOAD; }

void board_idle(void) { __asm__ volatile("wfi"); }

int board_rx_pending(void) { return rx_head != rx_tail; }

int board_ticks_pending(void) { return ticks != 0; }

/* ---- set-up ---------------------------------------------------------------------------- */

void board_init(board_ctx *b, uint32_t baud)
{
    b->clock_fallback = 0;
    b->current_cmd = FA_R(0.0);
    b->iwdg_reset = (RCC_CSR & RCC_CSR_IWDGRSTF) != 0;
    RCC_CSR |= RCC_CSR_RMVF;
    clock_init(b);
    tick_tim_hz = b->tim_hz;
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOA | RCC_AHB1ENR_GPIOB | RCC_AHB1ENR_GPIOC;
    dac_init();
    systick_ms = 0;
    estop_init();
    micros_init(b);
    encoder_init(b);
    adc_init();
    rx_head = rx_tail = tx_head = tx_tail = 0;
    usart2_init(b, baud);
}

/* After the clock security system moved SYSCLK to the HSI (the PLL is off, the prescalers
 * stay): the buses without prescalers (16 MHz each; /4 would leave USART2 below its baud),
 * SysTick at 16 MHz (its ms count continues) and the USART's divider.  QEMU models none of
 * it: there the clocks have not changed. */
void board_clock_retime(board_ctx *b, uint32_t baud)
{
    b->clock_fallback = 1;
    b->sysclk_hz = b->apb1_hz = b->tim_hz = 16000000u;
    if (b->emulated) return;   /* (the µs clock keeps the machine's fixed rate) */
    RCC_CFGR &= ~(RCC_CFGR_PPRE1_MASK | RCC_CFGR_PPRE2_MASK);
    tick_tim_hz = b->tim_hz;
    micros_init(b);
    USART_BRR(USART2_BASE) = (b->apb1_hz + baud / 2u) / baud;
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
    h.set_enable = hal_set_enable;
    return h;
}

/* SPDX-License-Identifier: MIT */
/* startup.c - STM32F405 start-up: vector table (16 core exceptions, 82 interrupts),
 * reset handler, default handlers.  The rig uses two interrupts: TIM3 (the period)
 * and USART2 (the host link); every other slot is Default_Handler. */
#include <stdint.h>

#include "board.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)

void Reset_Handler(void)
{
    uint32_t *src = &_sidata, *dst;
    SCB_CPACR |= (0xFu << 20);   /* FPU on (CP10, CP11) before any floating-point instruction */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    (void)main();
    for (;;) {
    }
}

/* An unexpected interrupt or fault: stop here.  The independent watchdog then resets
 * the part, and the drive enable (PB12) drops with the reset. */
void Default_Handler(void)
{
    for (;;) {
    }
}

typedef union {
    void (*handler)(void);
    const void *stack;
} vector_entry;

#define FA__D {.handler = Default_Handler}

__attribute__((section(".isr_vector"), used)) const vector_entry vector_table[16 + 82] = {
    {.stack = &_estack},
    {.handler = Reset_Handler},
    {.handler = NMI_Handler},
    {.handler = HardFault_Handler},
    {.handler = MemManage_Handler},
    {.handler = BusFault_Handler},
    {.handler = UsageFault_Handler},
    {.handler = 0}, {.handler = 0}, {.handler = 0}, {.handler = 0},   /* reserved */
    {.handler = SVC_Handler},
    {.handler = DebugMon_Handler},
    {.handler = 0},                                                   /* reserved */
    {.handler = PendSV_Handler},
    {.handler = SysTick_Handler},
    FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D,
    FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D,
    FA__D, FA__D, FA__D, FA__D, FA__D,
    {.handler = TIM3_IRQHandler},      /* 29 TIM3: the period */
    FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D,
    {.handler = USART2_IRQHandler},    /* 38 USART2: the host link */
    FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D,
    FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D,
    FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D,
    FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D,
};

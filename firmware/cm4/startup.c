/* SPDX-License-Identifier: MIT */
/* startup.c - Cortex-M4F start-up shared by the boards: vector table, reset handler,
 * default handlers.
 *
 * The 16 core exceptions are the same on every Cortex-M4; the external interrupts that
 * follow them are the part's.  The board directory (on the include path) supplies them in
 * board_vectors.h: BOARD_N_IRQ slots, and BOARD_IRQ_VECTORS, their initialisers, written
 * with FA_VEC_DEFAULT for an unused slot and FA_VEC(handler) for one the board serves.
 * Core handlers are weak aliases of Default_Handler: a board defines one with the same
 * name to serve it (SysTick_Handler, for instance).
 */
#include <stdint.h>

#include "board_vectors.h"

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

/* The table holds the initial stack pointer (data) and handlers (code): a union keeps
 * both without converting between object and function pointers. */
typedef union {
    void (*handler)(void);
    const void *stack;
} vector_entry;

#define FA_VEC(h) {.handler = h}
#define FA_VEC_DEFAULT FA_VEC(Default_Handler)

__attribute__((section(".isr_vector"), used)) const vector_entry vector_table[16 + BOARD_N_IRQ] = {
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
    BOARD_IRQ_VECTORS
};

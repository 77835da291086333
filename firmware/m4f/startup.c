/* SPDX-License-Identifier: MIT */
/* startup.c - generic Cortex-M4F start-up: vector table, reset handler, default handlers.
 *
 * Core exceptions are the same on every Cortex-M4; the external interrupt slots that
 * follow them are vendor-specific: 96 slots here, all Default_Handler (enough for most
 * parts; board-specific: name a handler in its slot when the firmware enables an IRQ).
 * Core handlers are weak: define one with the same name to override it.
 */
#include <stdint.h>

#define BOARD_N_IRQ 96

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
    /* FPU on (CP10, CP11 full access) before any floating-point instruction */
    SCB_CPACR |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    (void)main();
    for (;;) {
    }
}

/* An unexpected interrupt or fault: stop here, where a debugger will find it.  The
 * drive's own hardware watchdog/enable line must make the motor safe in this case. */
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
#define FA__D {.handler = Default_Handler}
#define FA__D8 FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D, FA__D
    FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D8, FA__D8
};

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
 *
 * Faults.  HardFault, MemManage, BusFault, UsageFault, an unserved NMI and every unexpected
 * interrupt enter Default_Handler, which first puts the board in its safe state
 * (BOARD_SAFE_STATE_ASM from board_vectors.h: the drive enable off, the current reference at
 * 0 A) in straight-line stores, before it reads anything but constants and without a call
 * into code that may be what failed.  Then it records the exception, the stacked PC and the
 * CFSR in a RAM word the start-up does not clear (.noinit), and resets the part
 * (AIRCR.SYSRESETREQ).  If even that faults the core locks up with the drive already off,
 * and the independent watchdog resets it.  After the reset, board_fault_record_take hands
 * the record to the rig, which reports it to the host.
 */
#include <stdint.h>

#include "board_vectors.h"
#include "startup.h"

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
#define SCB_AIRCR (*(volatile uint32_t *)0xE000ED0Cu)
#define SCB_CFSR (*(volatile uint32_t *)0xE000ED28u)
#define FA_FAULT_MAGIC 0xFA17C0DEu

/* magic, exception number, stacked PC, CFSR: kept across the reset */
__attribute__((section(".noinit"))) volatile uint32_t fa_fault_record[4];
void fa_fault_record_and_reset(const uint32_t *frame, uint32_t ipsr) __attribute__((used, noreturn));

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

/* An unexpected interrupt or a fault: the safe state first, then the record and a reset
 * (see the top).  Naked: no prologue runs before the stores. */
__attribute__((naked)) void Default_Handler(void)
{
    __asm__ volatile(
        BOARD_SAFE_STATE_ASM
        "tst lr, #4\n\t"           /* the frame: on the main or the process stack */
        "ite eq\n\t"
        "mrseq r0, msp\n\t"
        "mrsne r0, psp\n\t"
        "mrs r1, ipsr\n\t"
        "b fa_fault_record_and_reset\n\t"
        ".ltorg\n\t");
}

void fa_fault_record_and_reset(const uint32_t *frame, uint32_t ipsr)
{
    uint32_t f = (uint32_t)(uintptr_t)frame;
    /* the stacked PC, if the frame lies in RAM (a corrupt stack pointer is not followed) */
    int ok = f >= (uint32_t)(uintptr_t)&_sdata && f + 32u <= (uint32_t)(uintptr_t)&_estack && (f & 3u) == 0;
    fa_fault_record[1] = ipsr & 0x1FFu;
    fa_fault_record[2] = ok ? frame[6] : 0u;
    fa_fault_record[3] = SCB_CFSR;
    fa_fault_record[0] = FA_FAULT_MAGIC;
    __asm__ volatile("dsb" ::: "memory");
    SCB_AIRCR = 0x05FA0004u;   /* VECTKEY | SYSRESETREQ */
    __asm__ volatile("dsb" ::: "memory");
    for (;;) {
    }
}

int fa_fault_record_take(int *exception, uint32_t *pc)
{
    int had = fa_fault_record[0] == FA_FAULT_MAGIC;
    *exception = had ? (int)fa_fault_record[1] : 0;
    *pc = had ? fa_fault_record[2] : 0u;
    fa_fault_record[0] = 0;
    return had;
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

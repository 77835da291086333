/* SPDX-License-Identifier: MIT */
/* main.c - STM32F405 rig firmware: board set-up, then the main loop.
 *
 * The board paces the periods; the rig logic runs with cfg.lockstep = 1 and is told when
 * a period starts.  Two pacings:
 *   clock     (default on a real board) every TIM3 interrupt is a sampling instant; more
 *             than one interrupt between two services is an overrun;
 *   lockstep  (BOARD_PACE_LOCKSTEP=1, the default of the sim variant) a period per
 *             COMMAND the rig accepts, the first at START, so an emulator's timing does
 *             not matter; when no COMMAND comes for the watchdog time a period runs
 *             anyway, and the rig's watchdog latches in it (SysTick wakes the loop every
 *             millisecond for that check).
 * The independent watchdog is refreshed once per loop: a hung loop resets the part.
 * Each loop also gives the rig the debounced e-stop input and a clock failure the NMI saw.
 * At boot the rig learns whether the crystal started and whether the last reset followed a
 * CPU fault (the record the fault handler left), and tells the host after every HELLO.
 *
 * Test builds (firmware-in-the-loop, scripts/check-firmware): FW_TEST_HARDFAULT=N executes an
 * undefined instruction at period N of a session; FW_TEST_ESTOP_AT=N holds the e-stop input
 * active from period N; FW_TEST_CLOCK_FAIL_AT=N raises the clock-failure NMI at period N.
 */
#include "board.h"
#include "rig.h"
#include "rig_params.h"
#include "startup.h"
#ifdef FLEXARM_SIM_PLANT
#include "sim_plant.h"
#endif

#ifndef BOARD_BAUD
#define BOARD_BAUD 460800u
#endif
#ifndef BOARD_PACE_LOCKSTEP
#ifdef FLEXARM_SIM_PLANT
#define BOARD_PACE_LOCKSTEP 1
#else
#define BOARD_PACE_LOCKSTEP 0
#endif
#endif

static int rig_is_latched(const void *ctx)
{
    const fa_rig *r = (const fa_rig *)ctx;
    return r->fault != FA_FAULT_NONE || r->estop;
}

int main(void)
{
    /* static: kept off the stack */
    static board_ctx board;
    static fa_inner_coeffs inner;
    static fa_rig rig;
#ifdef FLEXARM_SIM_PLANT
    static fa_sim_plant plant;
#endif
    fa_rig_config cfg;
    fa_rig_hal hal;
    int was_running = 0;
    uint32_t owed = 0, commands = 0, last_period_us = 0;

    board_init(&board, BOARD_BAUD);
    hal = board_hal(&board);
#ifdef FLEXARM_SIM_PLANT
    fa_sim_plant_init(&plant, &flexarm_plant);
    plant.latched = rig_is_latched;
    plant.latched_ctx = &rig;
    fa_sim_plant_attach(&plant, &hal);
#else
    (void)rig_is_latched;
#endif
    hal.set_current(hal.ctx, FA_R(0.0));
    memset(&cfg, 0, sizeof cfg);
    cfg.baud = BOARD_BAUD;   /* the link and the clock: in HELLO and the design hash */
    cfg.clock_source = (uint8_t)(board.clock_fallback ? FA_CLOCK_INTERNAL : FA_CLOCK_CRYSTAL);
    if (rig_params(&cfg, &inner) != FA_OK || fa_rig_init(&rig, &cfg, &hal) != FA_OK)
        for (;;) {
            /* bad build-time parameters: current at zero; the IWDG is not started */
        }
    {
        int exc;
        uint32_t pc;
        if (fa_fault_record_take(&exc, &pc)) fa_rig_cpu_fault_report(&rig, exc, pc);
    }
    if (board.clock_fallback) fa_rig_clock_fallback(&rig, board.sysclk_hz, FA_CLOCK_AT_BOOT);
    board_iwdg_start();
    for (;;) {
        if (board_clock_failed_take()) {
            board_clock_retime(&board, BOARD_BAUD);
            fa_rig_clock_fallback(&rig, board.sysclk_hz, FA_CLOCK_AT_RUNTIME);
        }
        fa_rig_estop_input(&rig, board_estop_active());
        fa_rig_poll(&rig);
        if (rig.running && !was_running) {
            if (!BOARD_PACE_LOCKSTEP) board_tick_start(rig.period_us);
            owed = 1;   /* the first period at once */
            commands = rig.count.commands;
        } else if (!rig.running && was_running) {
            board_tick_stop();
            owed = 0;
        }
        was_running = rig.running;
        if (rig.running) {
            uint32_t n = board_ticks_take();
            if (BOARD_PACE_LOCKSTEP) {
                owed += rig.count.commands - commands;
                commands = rig.count.commands;
                /* wrap-safe: a signed difference of two readings of a modulo-2^32 clock */
                if (owed == 0 && (int32_t)(board_micros() - last_period_us) > (int32_t)rig.watchdog_us) owed = 1;
            } else if (n > 0) {
                if (n > 1) {   /* interrupts were missed: one period, flagged, no burst */
                    rig.overrun = 1;
                    rig.count.overruns++;
                }
                owed++;
            }
            while (owed > 0) {
                owed--;
#ifdef FW_TEST_HARDFAULT
                if (rig.index == (uint32_t)(FW_TEST_HARDFAULT)) __asm__ volatile("udf #0");
#endif
#ifdef FW_TEST_ESTOP_AT
                if (rig.index == (uint32_t)(FW_TEST_ESTOP_AT)) board_test_estop(1);
#endif
#ifdef FW_TEST_CLOCK_FAIL_AT
                if (rig.index == (uint32_t)(FW_TEST_CLOCK_FAIL_AT)) board_test_clock_fail();
#endif
                last_period_us = board_micros();
                fa_rig_step_period(&rig);
                fa_rig_poll(&rig);
            }
        }
        board_iwdg_refresh();
        /* sleep unless a byte or a tick came in since the poll.  SysTick wakes the loop every
         * millisecond, so a byte that lands between this check and the WFI waits at most that
         * long.  (The architecture lets WFI wake on a pending interrupt with PRIMASK set,
         * which would close the gap; QEMU's NVIC does not wake it, so it is not relied on.) */
        if (!board_rx_pending() && !board_ticks_pending()) board_idle();
    }
}

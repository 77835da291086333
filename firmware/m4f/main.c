/* SPDX-License-Identifier: MIT */
/* main.c - rig firmware entry point: set up the board, then poll the rig forever. */
#include "board.h"
#include "rig.h"
#include "rig_params.h"

int main(void)
{
    /* static: kept off the 4 KiB-minimum stack */
    static board_ctx board;
    static fa_inner_coeffs inner;
    static fa_rig rig;
    fa_rig_config cfg;
    fa_rig_hal hal;

    board_init(&board);
    hal = board_hal(&board);
    hal.set_current(hal.ctx, FA_R(0.0));
    memset(&cfg, 0, sizeof cfg);   /* baud, clock, design name: none known here */
    if (rig_params(&cfg, &inner) != FA_OK || fa_rig_init(&rig, &cfg, &hal) != FA_OK)
        for (;;) {
            /* bad build-time parameters: stay here with the current at zero */
        }
    for (;;) fa_rig_poll(&rig);
}

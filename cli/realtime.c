/* SPDX-License-Identifier: GPL-3.0-or-later */
/* realtime.c - run --realtime: a simulation at the speed of the clock, watched with --live
 * (docs/rig.md, "Watching a session"); --live's checks, shared with rig. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "rig/live_view.h"

int fa_cli_live_check(const char *live)
{
    int mode;
    const char *png;
    char err[512];
    if (fa_live_parse(live, &mode, &png, err, sizeof err)) { fprintf(stderr, "flexarm-run: error: %s\n", err); return 2; }
    if (mode == FA_LIVE_WINDOW && !getenv("DISPLAY")) {
        fprintf(stderr, "flexarm-run: error: --live opens a window and there is no display (DISPLAY is not set); "
                        "--live=png:FILE or --live=term draw without one\n");
        return 2;
    }
    return 0;
}

static long long fa__mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* after the row of period k (t = k T): wait until (k + 1) T from the start, as a rig would */
static void fa__on_row(void *ctx, const fa_trace_row *r)
{
    fa_cli_realtime *rt = (fa_cli_realtime *)ctx;
    fa_live_push(rt->live, r, rt->n_masses, 0, 0);
    long long due = rt->t0_ns + (long long)((r->t + rt->T) * 1e9 + 0.5);
    struct timespec ts = {(time_t)(due / 1000000000LL), (long)(due % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) != 0 && !fa_run_stop) {}
}

void fa_cli_realtime_start(fa_cli_realtime *rt, const fa_config *cfg, int n_masses, const char *live, int quiet, fa_run_opts *ro)
{
    memset(rt, 0, sizeof *rt);
    rt->n_masses = n_masses;
    rt->T = cfg->inner_period;
    rt->live = fa_live_start(cfg, live, quiet);
    rt->t0_ns = fa__mono_ns();
    ro->on_row = fa__on_row;
    ro->on_row_ctx = rt;
    ro->progress = 0;   /* the status line says it */
}

void fa_cli_realtime_stop(fa_cli_realtime *rt)
{
    fa_live_stop(rt->live, NULL);
    rt->live = NULL;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* live_view.h - watching a rig session while it runs (docs/rig.md, "Watching a session").
 *
 * The control loop pushes one sample per period into a bounded lock-free ring
 * (rig/spsc_ring.h) and never waits.  A monitor thread at normal priority drains it and
 *  - prints the status line on stderr (period, elapsed/remaining, overruns, corrupt
 *    frames, peak deflection and current), at most 4 times a second, when stderr is a
 *    terminal and the session is not --quiet;
 *  - with --live, feeds a decimated scrolling window to gnuplot over a non-blocking pipe:
 *    tip and reference, motor angle, deflection and its limit, current and its limit.  A
 *    frame due while gnuplot has not acknowledged the last one is dropped (counted).  A
 *    gnuplot that dies or stops answering ends the view with one warning; the session
 *    goes on.  Closing the window, or q in it, stops the session as SIGINT does. */
#ifndef FLEXARM_LIVE_VIEW_H
#define FLEXARM_LIVE_VIEW_H

#include <stddef.h>

#include "config/config.h"
#include "run/run.h"

enum { FA_LIVE_OFF = 0, FA_LIVE_WINDOW, FA_LIVE_PNG, FA_LIVE_TERM };

/* What --live[=MODE] asks for: "" or NULL (no --live), "window" (the bare --live),
 * "png:FILE", "term".  0, or -1 with the message in err. */
int fa_live_parse(const char *arg, int *mode, const char **png_path, char *err, size_t errlen);

typedef struct fa_live fa_live;

typedef struct {
    long frames;                 /* frames gnuplot drew */
    long dropped;                /* frames due while gnuplot was behind, not drawn */
    long samples_lost;           /* samples the ring had no room for */
    int stopped_view;            /* the view ended early (gnuplot died or hung) */
} fa_live_stats;

/* Start the monitor thread (from the session's thread, before the loop).  live: the
 * --live argument (NULL none).  Returns NULL when there is nothing to show (no --live
 * and no status line) or on a failure, which is warned about once: the session runs
 * without the view. */
fa_live *fa_live_start(const fa_config *cfg, const char *live, int quiet);

/* Real-time side, once per period: never blocks, never allocates.  v may be NULL. */
void fa_live_push(fa_live *v, const fa_trace_row *r, int n_masses, long overruns, long corrupt);

/* Stop the thread and gnuplot, clear the status line, free v (may be NULL). */
void fa_live_stop(fa_live *v, fa_live_stats *st);

#endif

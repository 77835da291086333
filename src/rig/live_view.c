/* SPDX-License-Identifier: GPL-3.0-or-later */
/* live_view.c - see live_view.h and docs/rig.md */
#define _GNU_SOURCE   /* F_SETPIPE_SZ, pipe2 */
#include "rig/live_view.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "base/png.h"
#include "rig/serial.h"
#include "rig/spsc_ring.h"

extern char **environ;

#define FA__LIVE_RING 8192             /* samples between the loop and the thread (8 s at 1 kHz) */
#define FA__LIVE_POINTS 1000           /* points in the scrolling window */
#define FA__LIVE_WINDOW_S 5.0          /* its span */
#define FA__LIVE_TICK_NS 10000000LL    /* the thread wakes every 10 ms */
#define FA__STATUS_NS 250000000LL      /* status line: at most 4 Hz */
#define FA__HANG_NS 3000000000LL       /* a frame unanswered this long: gnuplot hangs */
#define FA__FRAME_MAX (FA__LIVE_POINTS * 96 + 4096)

typedef struct {
    double t, ref, tip, motor, defl, current;
    long overruns, corrupt;
} fa__live_sample;

struct fa_live {
    fa_spsc_ring ring;
    fa__live_sample slots[FA__LIVE_RING];
    long lost;                   /* written by the loop only */
    int done;                    /* atomics */
    pthread_t thread;
    int started;
    struct sigaction old_pipe;
    int pipe_taken;
    /* what to show */
    int mode, status;
    char name[64];
    char png[FA_PATH_MAX], png_tmp[FA_PATH_MAX + 8];
    double T, duration, max_defl, max_current;
    int64_t frame_ns;
    /* the thread's own */
    fa__live_sample win[FA__LIVE_POINTS];
    int win_n, win_head;
    double next_pt;
    fa__live_sample last;
    int have_last;
    double peak_defl, peak_current;
    int64_t next_status, next_frame, frame_sent_at;
    int status_shown;
    pid_t pid;
    int cmd_fd, ack_fd;
    int awaiting;                /* a frame written (or being written), its ack not read */
    char *out;                   /* the frame being written */
    size_t out_len, out_pos;
    char ackbuf[256];
    size_t ack_len;
    long frames, dropped;
    int stopped_view;
    int interrupted;
};

int fa_live_parse(const char *arg, int *mode, const char **png_path, char *err, size_t errlen)
{
    *mode = FA_LIVE_OFF;
    *png_path = NULL;
    if (!arg) return 0;
    if (!strcmp(arg, "window")) *mode = FA_LIVE_WINDOW;
    else if (!strcmp(arg, "term")) *mode = FA_LIVE_TERM;
    else if (!strncmp(arg, "png:", 4) && arg[4]) {
        if (strlen(arg + 4) >= FA_PATH_MAX) { snprintf(err, errlen, "--live=png:FILE: the file name is too long"); return -1; }
        *mode = FA_LIVE_PNG;
        *png_path = arg + 4;
    } else {
        snprintf(err, errlen, "--live=%s: the mode is window (the bare --live), png:FILE or term", arg);
        return -1;
    }
    return 0;
}

static void fa__warn(const fa_live *v, const char *fmt, const char *what)
{
    if (v->status_shown) fputs("\r\033[K", stderr);
    fprintf(stderr, "flexarm-run: warning: the live view ");
    fprintf(stderr, fmt, what);
    fprintf(stderr, "; the view stops, the session goes on\n");
}

/* gnuplot with its commands on a pipe (stdin), its acknowledgements on fd 3 (`set print`),
 * its own process group (a ^C at the terminal is the session's, not gnuplot's) */
static int fa__spawn(fa_live *v)
{
    int cmd[2] = {-1, -1}, ack[2] = {-1, -1}, rc = -1;
    posix_spawn_file_actions_t fa;
    posix_spawnattr_t at;
    sigset_t none, def;
    char *argv[] = {"gnuplot", NULL};
    if (pipe(cmd) || pipe(ack)) goto out;
    posix_spawn_file_actions_init(&fa);
    posix_spawnattr_init(&at);
    posix_spawn_file_actions_adddup2(&fa, cmd[0], 0);
    posix_spawn_file_actions_adddup2(&fa, ack[1], 3);
    if (v->mode != FA_LIVE_TERM) posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    for (int i = 0; i < 2; i++) {
        if (cmd[i] != 0) posix_spawn_file_actions_addclose(&fa, cmd[i]);
        if (ack[i] != 3) posix_spawn_file_actions_addclose(&fa, ack[i]);
    }
    sigemptyset(&none);
    sigemptyset(&def);
    sigaddset(&def, SIGPIPE);
    sigaddset(&def, SIGINT);
    sigaddset(&def, SIGTERM);
    posix_spawnattr_setsigmask(&at, &none);
    posix_spawnattr_setsigdefault(&at, &def);
    posix_spawnattr_setpgroup(&at, 0);
    /* normal priority: the session's thread may run SCHED_FIFO by now, and a child inherits it */
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    posix_spawnattr_setschedpolicy(&at, SCHED_OTHER);
    posix_spawnattr_setschedparam(&at, &sp);
    posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSCHEDULER);
    rc = posix_spawnp(&v->pid, "gnuplot", &fa, &at, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&at);
    if (rc) { errno = rc; rc = -1; v->pid = 0; goto out; }
    v->cmd_fd = cmd[1];
    v->ack_fd = ack[0];
    cmd[1] = ack[0] = -1;
    fcntl(v->cmd_fd, F_SETFL, fcntl(v->cmd_fd, F_GETFL) | O_NONBLOCK);
    fcntl(v->ack_fd, F_SETFL, fcntl(v->ack_fd, F_GETFL) | O_NONBLOCK);
    fcntl(v->cmd_fd, F_SETFD, FD_CLOEXEC);
    fcntl(v->ack_fd, F_SETFD, FD_CLOEXEC);
#ifdef F_SETPIPE_SZ
    fcntl(v->cmd_fd, F_SETPIPE_SZ, 1 << 18);   /* a whole frame fits (Linux; elsewhere it is written in parts) */
#endif
    rc = 0;
out:
    for (int i = 0; i < 2; i++) {
        if (cmd[i] >= 0) close(cmd[i]);
        if (ack[i] >= 0) close(ack[i]);
    }
    return rc;
}

static void fa__view_end(fa_live *v)
{
    if (v->cmd_fd >= 0) close(v->cmd_fd);
    if (v->ack_fd >= 0) close(v->ack_fd);
    v->cmd_fd = v->ack_fd = -1;
    if (v->pid > 0) {   /* gnuplot's group: gnuplot and its window's driver */
        kill(-v->pid, SIGKILL);
        kill(v->pid, SIGKILL);
        waitpid(v->pid, NULL, 0);
        v->pid = 0;
    }
    v->mode = FA_LIVE_OFF;
}

static void fa__view_fail(fa_live *v, const char *fmt, const char *what)
{
    fa__warn(v, fmt, what);
    v->stopped_view = 1;
    fa__view_end(v);
}

/* the set-up, queued before the first frame */
static size_t fa__setup(const fa_live *v, char *b, size_t cap)
{
    size_t n = 0;
    n += (size_t)snprintf(b + n, cap - n, "set print '/dev/fd/3'\n");
    switch (v->mode) {
    case FA_LIVE_WINDOW:
        n += (size_t)snprintf(b + n, cap - n,
                              "if (strstrt(GPVAL_TERMINALS, ' qt ') > 0) { set terminal qt size 900,760 noraise title 'flexarm %s' } "
                              "else { if (strstrt(GPVAL_TERMINALS, ' x11 ') > 0) { set terminal x11 size 900,760 noraise ctrlq title 'flexarm %s' } "
                              "else { set terminal wxt size 900,760 noraise ctrlq title 'flexarm %s' } }\n"
                              "set mouse\nbind 'q' 'print \"stop\"'\nbind all 'Close' 'print \"stop\"'\n", v->name, v->name, v->name);
        break;
    case FA_LIVE_PNG:
        n += (size_t)snprintf(b + n, cap - n, "set terminal pngcairo size 900,760\n");
        break;
    case FA_LIVE_TERM:
        n += (size_t)snprintf(b + n, cap - n, "set terminal dumb size 100,48\n");
        break;
    }
    n += (size_t)snprintf(b + n, cap - n, "set termoption noenhanced\nset grid\nset key top right\nset lmargin 10\nset style data lines\n");
    return n;
}

static int64_t fa__frame_ns(int mode) { return mode == FA_LIVE_PNG ? 500000000LL : mode == FA_LIVE_TERM ? 200000000LL : 66666667LL; }

/* one frame: the window as a datablock, four panels, then the acknowledgement */
static void fa__frame(fa_live *v)
{
    char *b = v->out;
    size_t n = 0, cap = FA__FRAME_MAX;
    double t1 = v->have_last ? v->last.t : 0.0, t0 = t1 - FA__LIVE_WINDOW_S;
    if (t0 < 0) { t0 = 0; t1 = FA__LIVE_WINDOW_S < v->duration ? FA__LIVE_WINDOW_S : v->duration; }
    if (!(t1 > t0)) t1 = t0 + 1.0;
    if (v->mode == FA_LIVE_PNG) n += (size_t)snprintf(b + n, cap - n, "set output '%s'\n", v->png_tmp);
    n += (size_t)snprintf(b + n, cap - n, "$d << EOD\n");
    for (int k = 0; k < v->win_n && n < cap - 4096; k++) {   /* a row is under 96 bytes: the room is there */
        const fa__live_sample *p = &v->win[(v->win_head - v->win_n + k + FA__LIVE_POINTS) % FA__LIVE_POINTS];
        n += (size_t)snprintf(b + n, cap - n, "%.4f %.6g %.6g %.6g %.6g %.6g\n", p->t, p->ref, p->tip, p->motor, p->defl, p->current);
    }
    if (!v->win_n) n += (size_t)snprintf(b + n, cap - n, "0 0 0 0 0 0\n");
    /* the angles' ranges span at least 10 mrad: a settled arm is not drawn as encoder noise */
    double lo1 = HUGE_VAL, hi1 = -HUGE_VAL, lo2 = HUGE_VAL, hi2 = -HUGE_VAL;
    for (int k = 0; k < v->win_n; k++) {
        const fa__live_sample *p = &v->win[k];
        lo1 = fmin(lo1, fmin(p->ref, p->tip)); hi1 = fmax(hi1, fmax(p->ref, p->tip));
        lo2 = fmin(lo2, p->motor); hi2 = fmax(hi2, p->motor);
    }
    if (!v->win_n) lo1 = hi1 = lo2 = hi2 = 0;
    if (hi1 - lo1 < 0.01) { double c = 0.5 * (hi1 + lo1); lo1 = c - 0.005; hi1 = c + 0.005; }
    if (hi2 - lo2 < 0.01) { double c = 0.5 * (hi2 + lo2); lo2 = c - 0.005; hi2 = c + 0.005; }
    double m1 = 0.08 * (hi1 - lo1), m2 = 0.08 * (hi2 - lo2);
    n += (size_t)snprintf(b + n, cap - n,
                          "EOD\nset multiplot layout 4,1 title sprintf('%s  t = %%.2f s', %.4f)\nset xrange [%.4f:%.4f]\n"
                          "set ylabel 'tip [rad]'\nset yrange [%.6g:%.6g]\nplot $d u 1:2 t 'reference' lw 2, $d u 1:3 t 'tip' lw 2\n"
                          "set ylabel 'motor [rad]'\nset yrange [%.6g:%.6g]\nplot $d u 1:4 t 'motor angle' lw 2\n"
                          "set ylabel 'deflection [rad]'\nset yrange [%.6g:%.6g]\n"
                          "plot $d u 1:5 t 'deflection' lw 2, %.6g t 'limit' dt 2 lc 'red', %.6g notitle dt 2 lc 'red'\n"
                          "set ylabel 'current [A]'\nset yrange [%.6g:%.6g]\nset xlabel 't [s]'\n"
                          "plot $d u 1:6 t 'current' lw 2, %.6g t 'limit' dt 2 lc 'red', %.6g notitle dt 2 lc 'red'\n"
                          "unset xlabel\nset yrange [*:*]\nunset multiplot\n",
                          v->name, v->have_last ? v->last.t : 0.0, t0, t1, lo1 - m1, hi1 + m1, lo2 - m2, hi2 + m2, -1.1 * v->max_defl, 1.1 * v->max_defl, v->max_defl, -v->max_defl,
                          -1.1 * v->max_current, 1.1 * v->max_current, v->max_current, -v->max_current);
    if (v->mode == FA_LIVE_PNG) n += (size_t)snprintf(b + n, cap - n, "unset output\n");
    n += (size_t)snprintf(b + n, cap - n, "print 'ack'\n");
    v->out_len = n < cap ? n : cap - 1;
    v->out_pos = 0;
    v->awaiting = 1;
    if (v->mode == FA_LIVE_TERM && isatty(STDOUT_FILENO)) fputs("\033[H\033[J", stdout), fflush(stdout);
    v->frame_sent_at = fa_now_ns();
}

/* write what the pipe takes now; never waits */
static void fa__flush(fa_live *v)
{
    while (v->cmd_fd >= 0 && v->out_pos < v->out_len) {
        ssize_t w = write(v->cmd_fd, v->out + v->out_pos, v->out_len - v->out_pos);
        if (w > 0) { v->out_pos += (size_t)w; continue; }
        if (w < 0 && (errno == EAGAIN || errno == EINTR)) return;
        fa__view_fail(v, "%s", "lost its gnuplot (the pipe closed)");
        return;
    }
}

static void fa__read_acks(fa_live *v)
{
    for (;;) {
        if (v->ack_fd < 0) return;
        ssize_t r = read(v->ack_fd, v->ackbuf + v->ack_len, sizeof v->ackbuf - 1 - v->ack_len);
        if (r == 0) { fa__view_fail(v, "%s", "lost its gnuplot (it exited)"); return; }
        if (r < 0) {
            if (errno == EAGAIN || errno == EINTR) return;
            fa__view_fail(v, "lost its gnuplot (%s)", strerror(errno));
            return;
        }
        v->ack_len += (size_t)r;
        v->ackbuf[v->ack_len] = '\0';
        char *nl;
        while ((nl = strchr(v->ackbuf, '\n'))) {
            *nl = '\0';
            if (!strcmp(v->ackbuf, "ack") && v->awaiting && v->out_pos == v->out_len) {
                v->awaiting = 0;
                char cut[192];
                if (v->mode == FA_LIVE_PNG && fa_png_check(v->png_tmp, cut, sizeof cut)) {
                    /* a frame not written whole (a full disk) never takes the name: the last whole one stays */
                    char why[FA_PATH_MAX + 320], dir[FA_PATH_MAX];
                    const char *slash = strrchr(v->png, '/'), *guess;
                    snprintf(dir, sizeof dir, "%.*s", slash ? (int)(slash - v->png) : 1, slash ? v->png : ".");
                    struct stat sb;
                    guess = fa_write_failure_guess(slash == v->png ? "/" : dir, stat(v->png_tmp, &sb) ? -1 : (long long)sb.st_size);
                    snprintf(why, sizeof why, "%s: %s%s%s", v->png, cut, guess ? ": " : "", guess ? guess : "");
                    unlink(v->png_tmp);
                    fa__view_fail(v, "cannot write %s", why);
                    return;
                }
                if (v->mode == FA_LIVE_PNG && rename(v->png_tmp, v->png)) {
                    char why[FA_PATH_MAX + 64];
                    snprintf(why, sizeof why, "%s: %s", v->png, strerror(errno));
                    fa__view_fail(v, "cannot write %s", why);
                    return;
                }
                v->frames++;   /* drawn, and for png:FILE written whole */
            } else if (!strcmp(v->ackbuf, "stop") && !v->interrupted) {
                /* the window closed or q: the session stops as on ^C (the loop's thread takes it) */
                v->interrupted = 1;
                if (v->status_shown) fputs("\r\033[K", stderr);
                fprintf(stderr, "flexarm-run: the live view was closed: stopping the session\n");
                kill(getpid(), SIGINT);
            }
            size_t used = (size_t)(nl + 1 - v->ackbuf);
            memmove(v->ackbuf, nl + 1, v->ack_len - used + 1);
            v->ack_len -= used;
        }
        if (v->ack_len >= sizeof v->ackbuf - 1) v->ack_len = 0;   /* a line this long is not ours */
    }
}

static void fa__status(fa_live *v)
{
    const fa__live_sample *s = &v->last;
    double t = v->have_last ? s->t : 0.0, left = v->duration - t;
    if (left < 0) left = 0;
    fprintf(stderr, "\r%s: T %g ms  %.2f s, %.2f s left  overruns %ld  corrupt %ld  peak deflection %.4g rad  peak current %.3g A\033[K",
            v->name, 1e3 * v->T, t, left, v->have_last ? s->overruns : 0L, v->have_last ? s->corrupt : 0L, v->peak_defl,
            v->peak_current);
    v->status_shown = 1;
}

static void fa__take(fa_live *v, const fa__live_sample *s)
{
    if (fabs(s->defl) > v->peak_defl) v->peak_defl = fabs(s->defl);
    if (fabs(s->current) > v->peak_current) v->peak_current = fabs(s->current);
    v->last = *s;
    v->have_last = 1;
    if (s->t + 1e-9 < v->next_pt) return;
    v->win[v->win_head] = *s;
    v->win_head = (v->win_head + 1) % FA__LIVE_POINTS;
    if (v->win_n < FA__LIVE_POINTS) v->win_n++;
    v->next_pt = s->t + FA__LIVE_WINDOW_S / FA__LIVE_POINTS;
}

static void *fa__live_main(void *arg)
{
    fa_live *v = (fa_live *)arg;
    fa__live_sample s;
    for (;;) {
        int done = __atomic_load_n(&v->done, __ATOMIC_ACQUIRE);
        while (fa_spsc_pop(&v->ring, &s)) fa__take(v, &s);
        int64_t now = fa_now_ns();
        if (v->mode != FA_LIVE_OFF && v->pid > 0 && waitpid(v->pid, NULL, WNOHANG) == v->pid) {
            kill(-v->pid, SIGKILL);   /* its window's driver */
            v->pid = 0;
            fa__view_fail(v, "%s", "lost its gnuplot (it exited)");
        }
        if (v->mode != FA_LIVE_OFF) {
            fa__read_acks(v);
            if (v->mode != FA_LIVE_OFF) fa__flush(v);
            if (v->mode != FA_LIVE_OFF && v->awaiting && now - v->frame_sent_at > FA__HANG_NS)
                fa__view_fail(v, "%s", "gets no answer from its gnuplot for 3 s");
            if (v->mode != FA_LIVE_OFF && now >= v->next_frame && v->have_last) {
                if (v->awaiting || v->out_pos < v->out_len) v->dropped++;   /* gnuplot still on the last one */
                else {
                    fa__frame(v);
                    fa__flush(v);
                }
                v->next_frame += v->frame_ns;
                if (v->next_frame < now) v->next_frame = now + v->frame_ns;
            }
        }
        if (v->status && now >= v->next_status) {
            fa__status(v);
            v->next_status = now + FA__STATUS_NS;
        }
        if (done) break;
        struct timespec ts = {0, FA__LIVE_TICK_NS};
        nanosleep(&ts, NULL);
    }
    /* the session is over: its last frame, waited for up to 2 s (the loop has ended) */
    int64_t until = fa_now_ns() + 2000000000LL;
    int sent = 0;
    while (v->mode != FA_LIVE_OFF && v->have_last && fa_now_ns() < until) {
        if (!v->awaiting && v->out_pos == v->out_len) {
            if (sent) break;
            fa__frame(v);
            sent = 1;
        }
        fa__flush(v);
        if (v->mode != FA_LIVE_OFF) fa__read_acks(v);
        struct timespec ts = {0, 5000000};
        nanosleep(&ts, NULL);
    }
    if (v->status_shown) fputs("\r\033[K", stderr);
    return NULL;
}

fa_live *fa_live_start(const fa_config *cfg, const char *live, int quiet)
{
    int mode;
    const char *png;
    char err[256];
    if (fa_live_parse(live, &mode, &png, err, sizeof err)) { fprintf(stderr, "flexarm-run: warning: %s\n", err); mode = FA_LIVE_OFF; }
    int status = !quiet && isatty(STDERR_FILENO);
    if (mode == FA_LIVE_OFF && !status) return NULL;
    fa_live *v = calloc(1, sizeof *v);
    if (!v) return NULL;
    fa_spsc_init(&v->ring, v->slots, sizeof v->slots[0], FA__LIVE_RING);
    v->mode = mode;
    v->status = status;
    snprintf(v->name, sizeof v->name, "%.60s", cfg->name);
    for (char *p = v->name; *p; p++) if (*p == '\'' || *p == '"' || *p == '\\' || (unsigned char)*p < 32) *p = '_';
    v->T = cfg->inner_period;
    v->duration = cfg->sim_duration;
    v->max_defl = cfg->rig_max_deflection;
    v->max_current = cfg->rig_max_current;
    v->cmd_fd = v->ack_fd = -1;
    v->frame_ns = fa__frame_ns(mode);
    if (mode == FA_LIVE_PNG) {
        snprintf(v->png, sizeof v->png, "%s", png);
        snprintf(v->png_tmp, sizeof v->png_tmp, "%s.part", png);
        if (strchr(png, '\'')) { fprintf(stderr, "flexarm-run: warning: --live=png:FILE: a file name with ' is not supported; no live view\n"); v->mode = mode = FA_LIVE_OFF; }
    }
    if (mode != FA_LIVE_OFF) {
        struct sigaction ign;   /* a gnuplot gone is a write error (EPIPE), not the end of the session */
        memset(&ign, 0, sizeof ign);
        ign.sa_handler = SIG_IGN;
        sigemptyset(&ign.sa_mask);
        v->pipe_taken = sigaction(SIGPIPE, &ign, &v->old_pipe) == 0;
        if (!(v->out = malloc(FA__FRAME_MAX)) || fa__spawn(v)) {
            fprintf(stderr, "flexarm-run: warning: cannot start gnuplot for the live view (%s); the session runs without it\n",
                    v->out ? strerror(errno) : "out of memory");
            v->mode = FA_LIVE_OFF;
            v->stopped_view = 1;
        } else {
            v->out_len = fa__setup(v, v->out, FA__FRAME_MAX);
            v->out_pos = 0;
            fa__flush(v);
        }
    }
    if (v->mode == FA_LIVE_OFF && !v->status) { fa_live_stop(v, NULL); return NULL; }
    v->next_frame = v->next_status = fa_now_ns();
    /* normal priority, whatever the session's thread runs at (SCHED_FIFO is not inherited) */
    pthread_attr_t at;
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    pthread_attr_init(&at);
    pthread_attr_setinheritsched(&at, PTHREAD_EXPLICIT_SCHED);
    pthread_attr_setschedpolicy(&at, SCHED_OTHER);
    pthread_attr_setschedparam(&at, &sp);
    int rc = pthread_create(&v->thread, &at, fa__live_main, v);
    pthread_attr_destroy(&at);
    if (rc) {
        fprintf(stderr, "flexarm-run: warning: cannot start the live view's thread (%s)\n", strerror(rc));
        fa_live_stop(v, NULL);
        return NULL;
    }
    v->started = 1;
    return v;
}

void fa_live_push(fa_live *v, const fa_trace_row *r, int n_masses, long overruns, long corrupt)
{
    if (!v) return;
    fa__live_sample s;
    s.t = r->t;
    s.ref = r->theta_ref;
    s.tip = r->theta[n_masses - 1];
    s.motor = r->theta_m;
    s.defl = r->deflection;
    s.current = r->current;
    s.overruns = overruns;
    s.corrupt = corrupt;
    if (fa_spsc_push(&v->ring, &s)) v->lost++;
}

void fa_live_stop(fa_live *v, fa_live_stats *st)
{
    if (st) memset(st, 0, sizeof *st);
    if (!v) return;
    if (v->started) {
        __atomic_store_n(&v->done, 1, __ATOMIC_RELEASE);
        pthread_join(v->thread, NULL);
    }
    if (v->mode == FA_LIVE_PNG && v->awaiting) {   /* the frame gnuplot was on: not renamed over the file */
        fa__view_end(v);
        unlink(v->png_tmp);
    }
    fa__view_end(v);
    if (v->pipe_taken) sigaction(SIGPIPE, &v->old_pipe, NULL);
    if (st) {
        st->frames = v->frames;
        st->dropped = v->dropped;
        st->samples_lost = v->lost;
        st->stopped_view = v->stopped_view;
    }
    free(v->out);
    free(v);
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* exec.c - running a sweep's samples: in this process, or in `jobs` forked processes that
 * each send their results through a pipe; the results are stored by sample index, so the
 * aggregate does not depend on the number of processes (sweep.h). */
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "sweep/sweep.h"

#define FA__MAX_JOBS 256

/* Sample i: run it or read its run. */
static int fa__one(const fa_sweep *s, long i, const char *merge_dir, fa_sweep_point *p, fa_sweep_result *r, char *err,
                   size_t errlen)
{
    if (fa_sweep_point_make(s, i, p, err, errlen)) return -1;
    if (merge_dir) {
        char dir[FA_PATH_MAX + 32];
        snprintf(dir, sizeof dir, "%s/runs/%06ld", merge_dir, i);
        return fa_sweep_merge_point(s, p, dir, r) ? (snprintf(err, errlen, "sweep: error: out of memory"), -1) : 0;
    }
    return fa_sweep_run_point(s, p, r) ? (snprintf(err, errlen, "sweep: error: out of memory"), -1) : 0;
}

static int fa__write_all(int fd, const void *buf, size_t len)
{
    const char *b = buf;
    while (len) {
        ssize_t k = write(fd, b, len);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) return -1;
        b += k;
        len -= (size_t)k;
    }
    return 0;
}

int fa_sweep_execute(const fa_sweep *s, int jobs, const char *merge_dir, fa_sweep_result *res,
                     fa_sweep_progress_fn progress, void *user, char *err, size_t errlen)
{
    long n = s->n_samples, done = 0;
    fa_sweep_point *p = malloc(sizeof *p);
    if (!p) { snprintf(err, errlen, "sweep: error: out of memory"); return 1; }
    if (jobs < 1) jobs = 1;
    if (jobs > FA__MAX_JOBS) jobs = FA__MAX_JOBS;
    if (jobs > n) jobs = n > 0 ? (int)n : 1;
    for (long i = 0; i < n; i++) res[i].index = -1;
    if (jobs == 1) {
        for (long i = 0; i < n; i++) {
            if (fa__one(s, i, merge_dir, p, &res[i], err, errlen)) { free(p); return 1; }
            if (progress) progress(user, i + 1, n);
        }
        free(p);
        return 0;
    }
    /* worker w runs samples w, w + jobs, ...; each result is one fixed-size record */
    pid_t pid[FA__MAX_JOBS];
    int fd[FA__MAX_JOBS], nw = 0, rc = 0;
    fflush(NULL);
    for (int w = 0; w < jobs; w++) {
        int pfd[2];
        if (pipe(pfd)) { snprintf(err, errlen, "sweep: error: pipe: %s", strerror(errno)); rc = 1; break; }
        pid_t c = fork();
        if (c < 0) {
            snprintf(err, errlen, "sweep: error: fork: %s", strerror(errno));
            close(pfd[0]);
            close(pfd[1]);
            rc = 1;
            break;
        }
        if (c == 0) {
            close(pfd[0]);
            for (int q = 0; q < nw; q++) close(fd[q]);
            fa_sweep_result *r = malloc(sizeof *r);
            char e[512];
            int st = r ? 0 : 1;
            for (long i = w; i < n && !st; i += jobs) {
                if (fa__one(s, i, merge_dir, p, r, e, sizeof e)) { fprintf(stderr, "%s\n", e); st = 1; break; }
                if (fa__write_all(pfd[1], r, sizeof *r)) st = 1;
            }
            close(pfd[1]);
            free(r);
            free(p);
            _exit(st);
        }
        close(pfd[1]);
        pid[nw] = c;
        fd[nw++] = pfd[0];
    }
    /* gather, by index */
    fa_sweep_result *buf = malloc((size_t)nw * sizeof *buf);
    size_t *have = calloc((size_t)nw, sizeof *have);
    int open_fds = nw;
    if (!buf || !have) { snprintf(err, errlen, "sweep: error: out of memory"); rc = 1; }
    while (!rc && open_fds > 0) {
        struct pollfd pf[FA__MAX_JOBS];
        int map[FA__MAX_JOBS], m = 0;
        for (int w = 0; w < nw; w++)
            if (fd[w] >= 0) { pf[m].fd = fd[w]; pf[m].events = POLLIN; pf[m].revents = 0; map[m++] = w; }
        if (poll(pf, (nfds_t)m, -1) < 0) {
            if (errno == EINTR) continue;
            snprintf(err, errlen, "sweep: error: poll: %s", strerror(errno));
            rc = 1;
            break;
        }
        for (int q = 0; q < m; q++) {
            if (!(pf[q].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            int w = map[q];
            ssize_t k = read(fd[w], (char *)&buf[w] + have[w], sizeof buf[w] - have[w]);
            if (k < 0 && errno == EINTR) continue;
            if (k <= 0) { close(fd[w]); fd[w] = -1; open_fds--; continue; }
            have[w] += (size_t)k;
            if (have[w] < sizeof buf[w]) continue;
            have[w] = 0;
            long i = buf[w].index;
            if (i < 0 || i >= n || i % jobs != w || res[i].index >= 0) {
                snprintf(err, errlen, "sweep: error: worker %d sent a bad record", w);
                rc = 1;
                break;
            }
            res[i] = buf[w];
            done++;
            if (progress) progress(user, done, n);
        }
    }
    for (int w = 0; w < nw; w++) {
        if (fd[w] >= 0) close(fd[w]);
        if (rc) kill(pid[w], SIGTERM);
    }
    for (int w = 0; w < nw; w++) {
        int st;
        while (waitpid(pid[w], &st, 0) < 0 && errno == EINTR) {}
        if (!rc && !(WIFEXITED(st) && WEXITSTATUS(st) == 0)) {
            snprintf(err, errlen, "sweep: error: worker %d %s", w, WIFSIGNALED(st) ? "was killed" : "failed");
            rc = 1;
        }
    }
    if (!rc && done != n) { snprintf(err, errlen, "sweep: error: %ld of %ld samples came back", done, n); rc = 1; }
    free(buf);
    free(have);
    free(p);
    return rc;
}

void fa_sweep_progress_line(char *buf, size_t len, long done, long total, double elapsed_s)
{
    enum { W = 30 };
    char bar[W + 1];
    double frac = total > 0 ? (double)done / (double)total : 1.0;
    int fill = (int)(frac * W);
    for (int i = 0; i < W; i++) bar[i] = i < fill ? '#' : '.';
    bar[W] = '\0';
    double rate = elapsed_s > 0 ? (double)done / elapsed_s : 0.0;
    if (rate > 0 && done < total) {
        long left = (long)((double)(total - done) / rate + 0.5);
        snprintf(buf, len, "[%s] %ld/%ld %5.1f %%  %.4g samples/s  %ld:%02ld:%02ld left", bar, done, total, 100 * frac,
                 rate, left / 3600, left / 60 % 60, left % 60);
    } else {
        long t = (long)(elapsed_s + 0.5);
        snprintf(buf, len, "[%s] %ld/%ld %5.1f %%  %.4g samples/s  %ld:%02ld:%02ld", bar, done, total, 100 * frac, rate,
                 t / 3600, t / 60 % 60, t % 60);
    }
}

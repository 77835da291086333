/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fil_proxy - line noise between a host and a rig on a serial device (firmware in the
 * loop): a pseudo-terminal for the host (its path printed on stdout), every byte passed
 * on both ways, and for each --noise BYTES@INDEX a burst of BYTES random bytes (any
 * value, 0x00 too) in the middle of the rig's SAMPLE INDEX and in the middle of the
 * host's next frame after it.  Runs until SIGTERM/SIGINT or the device hangs up; then
 * prints "fil_proxy: N bursts, F frames rig->host, G host->rig" on stderr.
 *   fil_proxy DEVICE [--noise BYTES@INDEX]... */
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "flexarm/protocol.h"
#include "rig/serial.h"

#define MAX_NOISE 16

static volatile sig_atomic_t stop;
static void on_signal(int sig) { (void)sig; stop = 1; }

static uint32_t rng_state = 0x9E3779B9u;
static uint8_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return (uint8_t)(rng_state >> 24);
}

typedef struct {
    uint8_t buf[4 * FA_PROTO_MAX_FRAME];
    size_t len;
    long frames;
} stream;

static int n_noise, pending_rx = -1;
static long noise_bytes[MAX_NOISE], noise_at[MAX_NOISE], bursts;
static int noise_done[MAX_NOISE];

/* the frame with a burst in its middle */
static void put_noisy(int fd, const uint8_t *f, size_t n, long bytes)
{
    uint8_t burst[4096];
    size_t half = n / 2;
    for (long k = 0; k < bytes; k++) burst[k] = rnd();
    fa_write_all(fd, f, half, fa_now_ns() + 1000000000);
    fa_write_all(fd, burst, (size_t)bytes, fa_now_ns() + 1000000000);
    fa_write_all(fd, f + half, n - half, fa_now_ns() + 1000000000);
    bursts++;
}

/* one complete frame (with its delimiter) from the rig */
static void rig_frame(int host, const uint8_t *f, size_t n)
{
    fa_msg m;
    if (n > 1 && fa_proto_decode_frame(f, n - 1, &m) == FA_PROTO_OK && m.type == FA_MSG_SAMPLE)
        for (int k = 0; k < n_noise; k++)
            if (!noise_done[k] && (long)m.u.sample.index == noise_at[k]) {
                noise_done[k] = 1;
                pending_rx = k;
                put_noisy(host, f, n, noise_bytes[k]);
                return;
            }
    fa_write_all(host, f, n, fa_now_ns() + 1000000000);
}

static void host_frame(int rig, const uint8_t *f, size_t n)
{
    if (pending_rx >= 0 && n > 1) {
        put_noisy(rig, f, n, noise_bytes[pending_rx]);
        pending_rx = -1;
        return;
    }
    fa_write_all(rig, f, n, fa_now_ns() + 1000000000);
}

/* bytes in; whole frames out through fn */
static int pump(int from, int to, stream *s, void (*fn)(int, const uint8_t *, size_t))
{
    uint8_t tmp[512];
    ssize_t got = read(from, tmp, sizeof tmp);
    if (got < 0) return errno == EAGAIN || errno == EINTR ? 0 : -1;
    if (got == 0) return fa_hung_up(from) ? -1 : 0;
    for (ssize_t k = 0; k < got; k++) {
        if (s->len < sizeof s->buf) s->buf[s->len++] = tmp[k];
        if (tmp[k] == 0x00 || s->len == sizeof s->buf) {
            fn(to, s->buf, s->len);
            s->len = 0;
            s->frames++;
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    char err[256], name[128];
    int nf, dev, master, slave;
    stream up, down;
    struct sigaction sa;
    if (argc < 2) { fprintf(stderr, "usage: fil_proxy DEVICE [--noise BYTES@INDEX]...\n"); return 2; }
    for (int i = 2; i < argc; i++) {
        char *at;
        if (strcmp(argv[i], "--noise") || i + 1 >= argc || n_noise >= MAX_NOISE || !(at = strchr(argv[i + 1], '@'))) {
            fprintf(stderr, "fil_proxy: bad argument '%s'\n", argv[i]);
            return 2;
        }
        noise_bytes[n_noise] = atol(argv[i + 1]);
        noise_at[n_noise] = atol(at + 1);
        if (noise_bytes[n_noise] < 1 || noise_bytes[n_noise] > 4096) { fprintf(stderr, "fil_proxy: bad burst\n"); return 2; }
        n_noise++;
        i++;
    }
    dev = fa_serial_open(argv[1], 0, &nf, err, sizeof err);
    if (dev < 0) { fprintf(stderr, "%s\n", err); return 2; }
    if (fa_pty_open(&master, &slave, name, sizeof name, err, sizeof err)) { fprintf(stderr, "%s\n", err); return 1; }
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    memset(&up, 0, sizeof up);
    memset(&down, 0, sizeof down);
    printf("%s\n", name);
    fflush(stdout);
    while (!stop) {
        struct pollfd p[2] = {{master, POLLIN, 0}, {dev, POLLIN, 0}};
        if (poll(p, 2, 100) < 0) continue;
        if ((p[0].revents & POLLIN) && pump(master, dev, &up, host_frame)) break;
        if ((p[1].revents & (POLLIN | POLLHUP)) && pump(dev, master, &down, rig_frame)) break;
    }
    fprintf(stderr, "fil_proxy: %ld bursts, %ld frames rig->host, %ld host->rig\n", bursts, down.frames, up.frames);
    close(slave);
    close(master);
    close(dev);
    return 0;
}

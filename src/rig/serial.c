/* SPDX-License-Identifier: GPL-3.0-or-later */
/* serial.c - see serial.h */
/* posix_openpt/ptsname (XSI) and ppoll (Linux) */
#define _GNU_SOURCE
#include "rig/serial.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

int64_t fa_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

struct timespec fa_ns_to_timespec(int64_t ns)
{
    struct timespec ts;
    if (ns < 0) ns = 0;
    ts.tv_sec = (time_t)(ns / 1000000000);
    ts.tv_nsec = (long)(ns % 1000000000);
    return ts;
}

void fa_sleep_until_ns(int64_t deadline_ns)
{
    struct timespec ts = fa_ns_to_timespec(deadline_ns);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {}
}

static speed_t fa__speed(int baud)
{
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
#ifdef B460800
    case 460800: return B460800;
#endif
#ifdef B921600
    case 921600: return B921600;
#endif
#ifdef B1000000
    case 1000000: return B1000000;
#endif
#ifdef B2000000
    case 2000000: return B2000000;
#endif
#ifdef B3000000
    case 3000000: return B3000000;
#endif
#ifdef B4000000
    case 4000000: return B4000000;
#endif
    default: return B115200;   /* USB CDC ignores it; a real UART needs a standard rate */
    }
}

int fa_serial_make_raw(int fd, int baud)
{
    struct termios t;
    if (tcgetattr(fd, &t)) return -1;
    /* cfmakeraw() without relying on it being declared under strict POSIX */
    t.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF | IXANY);
    t.c_oflag &= ~(tcflag_t)OPOST;
    t.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    t.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB);
#ifdef CRTSCTS
    t.c_cflag &= ~(tcflag_t)CRTSCTS;
#endif
    t.c_cflag |= CS8 | CLOCAL | CREAD;
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    if (baud > 0) {
        cfsetispeed(&t, fa__speed(baud));
        cfsetospeed(&t, fa__speed(baud));
    }
    return tcsetattr(fd, TCSANOW, &t);
}

int fa_serial_open(const char *path, int baud, int *not_found, char *err, size_t errlen)
{
    int fd, e;
    *not_found = 0;
    /* O_NONBLOCK: a modem line without carrier must not block the open */
    fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        e = errno;
        *not_found = e == ENOENT || e == ENOTDIR || e == ENXIO || e == ENODEV;
        snprintf(err, errlen, "cannot open rig device %s: %s", path, strerror(e));
        return -1;
    }
    if (!isatty(fd)) {
        *not_found = 1;
        snprintf(err, errlen, "rig device %s is not a serial port or terminal", path);
        close(fd);
        return -1;
    }
    if (fa_serial_make_raw(fd, baud)) {
        e = errno;
        snprintf(err, errlen, "cannot configure rig device %s: %s", path, strerror(e));
        close(fd);
        return -1;
    }
    tcflush(fd, TCIOFLUSH);   /* stale bytes from before the session */
    return fd;
}

int fa_pty_open(int *master, int *slave, char *name, size_t namelen, char *err, size_t errlen)
{
    const char *sn;
    int m = posix_openpt(O_RDWR | O_NOCTTY), s;
    if (m < 0 || grantpt(m) || unlockpt(m) || !(sn = ptsname(m))) {
        snprintf(err, errlen, "cannot create a pseudo-terminal: %s", strerror(errno));
        if (m >= 0) close(m);
        return -1;
    }
    snprintf(name, namelen, "%s", sn);
    s = open(name, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (s < 0 || fa_serial_make_raw(s, 0) || fa_serial_make_raw(m, 0)) {
        snprintf(err, errlen, "cannot configure pseudo-terminal %s: %s", name, strerror(errno));
        if (s >= 0) close(s);
        close(m);
        return -1;
    }
    fcntl(m, F_SETFL, fcntl(m, F_GETFL) | O_NONBLOCK);
    *master = m;
    *slave = s;
    return 0;
}

int fa_wait_readable(int fd, int64_t deadline_ns, const void *sigmask)
{
    for (;;) {
        struct pollfd p;
        int64_t left = deadline_ns - fa_now_ns();
        struct timespec ts;
        int r;
        if (left < 0) left = 0;
        ts = fa_ns_to_timespec(left);
        p.fd = fd;
        p.events = POLLIN;
        p.revents = 0;
        r = ppoll(&p, 1, &ts, (const sigset_t *)sigmask);
        if (r < 0) {
            if (errno == EINTR) {
                if (sigmask) return -2;
                continue;
            }
            return -1;
        }
        if (r == 0) return 0;
        if (p.revents & POLLIN) return 1;
        if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) { errno = EIO; return -1; }
    }
}

int fa_write_all(int fd, const uint8_t *buf, size_t n, int64_t deadline_ns)
{
    while (n > 0) {
        ssize_t w = write(fd, buf, n);
        if (w > 0) { buf += w; n -= (size_t)w; continue; }
        if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return -1;
        {
            struct pollfd p;
            int64_t left = deadline_ns - fa_now_ns();
            struct timespec ts;
            if (left <= 0) { errno = ETIMEDOUT; return -1; }
            ts = fa_ns_to_timespec(left);
            p.fd = fd;
            p.events = POLLOUT;
            p.revents = 0;
            if (ppoll(&p, 1, &ts, NULL) < 0 && errno != EINTR) return -1;
            if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) { errno = EIO; return -1; }
        }
    }
    return 0;
}

int fa_hung_up(int fd)
{
    struct pollfd p;
    p.fd = fd;
    p.events = POLLIN;
    p.revents = 0;
    if (poll(&p, 1, 0) < 0) return 0;
    return (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0;
}

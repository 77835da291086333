/* SPDX-License-Identifier: GPL-3.0-or-later */
/* serial.h - raw serial ports and pseudo-terminals for rig sessions.
 *
 * Both ends are configured the same way: no echo, no canonical mode, no signals, no
 * flow control, 8N1, CLOCAL|CREAD, VMIN = VTIME = 0, descriptor non-blocking; callers
 * wait with poll().  A wrong path or an unusable device is reported with its name. */
#ifndef FLEXARM_SERIAL_H
#define FLEXARM_SERIAL_H

#include <stddef.h>
#include <stdint.h>
#include <time.h>

/* Open a serial device for a rig session.  Returns the descriptor, or -1 with a message
 * naming the device in err (*not_found = 1 when the path does not exist or is not a tty). */
int fa_serial_open(const char *path, int baud, int *not_found, char *err, size_t errlen);

/* Raw mode on an open terminal descriptor (the cfmakeraw settings, CLOCAL|CREAD, VMIN =
 * VTIME = 0) at the given speed (0 = leave the speed).  Returns 0 or -1 (errno set). */
int fa_serial_make_raw(int fd, int baud);

/* A pseudo-terminal pair for a virtual rig: *master (non-blocking, raw) and *slave (kept
 * open so that the line stays up while no client is connected); the slave's path goes to
 * name.  Returns 0 or -1 with a message in err. */
int fa_pty_open(int *master, int *slave, char *name, size_t namelen, char *err, size_t errlen);

/* CLOCK_MONOTONIC in nanoseconds. */
int64_t fa_now_ns(void);
/* Absolute CLOCK_MONOTONIC nanoseconds as a timespec (for clock_nanosleep TIMER_ABSTIME). */
struct timespec fa_ns_to_timespec(int64_t ns);
/* Sleep until the absolute CLOCK_MONOTONIC time (clock_nanosleep TIMER_ABSTIME, EINTR resumed). */
void fa_sleep_until_ns(int64_t deadline_ns);

/* Wait until fd is readable or the absolute deadline passes.  The timeout is recomputed
 * from the deadline on every wake-up, so interruptions never stretch it.  With sigmask
 * non-NULL the wait uses it atomically (ppoll), so a blocked signal arriving just before
 * the wait still ends it.  Returns 1 readable, 0 deadline, -1 hang-up or error
 * (errno: EIO for a hang-up), -2 interrupted by a signal. */
int fa_wait_readable(int fd, int64_t deadline_ns, const void *sigmask);

/* 1 when the line has hung up (POLLHUP/POLLERR).  A raw tty with VMIN = VTIME = 0 reads 0
 * bytes both when it is empty and after a hang-up: this tells the two apart. */
int fa_hung_up(int fd);

/* Write all n bytes to a non-blocking descriptor, waiting for room until the absolute
 * deadline.  Returns 0, or -1 (errno: ETIMEDOUT when the deadline passed). */
int fa_write_all(int fd, const uint8_t *buf, size_t n, int64_t deadline_ns);

#endif

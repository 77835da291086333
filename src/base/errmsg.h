/* SPDX-License-Identifier: GPL-3.0-or-later */
/* errmsg.h - the one way host functions report an error: format into the caller's
 * buffer (which may be NULL) and return -1. */
#ifndef FLEXARM_ERRMSG_H
#define FLEXARM_ERRMSG_H

#include <stddef.h>

int fa_errf(char *err, size_t errlen, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* ini.h - the INI reader of the config loader.
 *
 * What it accepts (docs/config.md, "File format"):
 *   [section]                 a section header; a section may appear only once
 *   key = value               (or key: value); a key may appear only once per section
 *       more value            an indented line continues the value above it (as Python's
 *                             configparser): the parts are joined with '\n'
 *   ; comment  # comment      whole-line comments, indented or not
 *   key = value ; comment     an inline comment starts at ';' after a space or tab
 * Blank lines end a value.  Everything else is an error at its own FILE:LINE, never a
 * silent change: a physical line longer than FA_INI_LINE_MAX bytes, a NUL byte, an
 * indented line that continues no value, a line that is neither header nor key = value,
 * a key outside a section, a duplicate section or key (the message names the first
 * occurrence), a value longer than FA_INI_VALUE_MAX bytes, a file longer than FA_INI_FILE_MAX
 * bytes (the reader reads no further, whatever the stream). */
#ifndef FLEXARM_INI_H
#define FLEXARM_INI_H

#include <stddef.h>
#include <stdio.h>

#define FA_INI_LINE_MAX 4096    /* bytes per physical line, line ending excluded */
#define FA_INI_VALUE_MAX 65536  /* bytes of one value with its continuation lines */
#define FA_INI_FILE_MAX 1048576 /* bytes of a whole file (1 MiB): the reader stops there */

typedef struct {
    void *user;
    /* a section header at `line`; return 0 to go on, non-zero to stop (error already set) */
    int (*section)(void *user, const char *name, int line);
    /* one complete key = value (continuations joined), at the key's line */
    int (*entry)(void *user, const char *section, const char *key, const char *value, int line);
    /* the physical line being read (for messages of the caller) */
    int *line;
} fa_ini_handler;

/* Read f to the end.  Returns 0; 1 when a handler stopped; 2 on a format error (message
 * "ORIGIN:LINE: error: ..." in err); -1 on a read error or out of memory (message in err). */
int fa_ini_parse(FILE *f, const char *origin, const fa_ini_handler *h, char *err, size_t errlen);

/* A string as an INI value that reads back as one line, the same text: control bytes, DEL,
 * '\\', ';', '#' and leading or trailing spaces become \xHH (a backslash as \\).  Used for
 * every string flexarm writes into summary.ini (config names and paths, the rig's name,
 * failure messages) and for showing such strings on a terminal.  Returns buf (cut to len,
 * which 4 * strlen(s) + 1 always holds). */
const char *fa_ini_escape(const char *s, char *buf, size_t len);
/* The same as C comment text: no "* /" (becomes "*\/"), no control or non-ASCII bytes. */
const char *fa_c_comment_escape(const char *s, char *buf, size_t len);

#endif

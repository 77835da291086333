/* SPDX-License-Identifier: GPL-3.0-or-later */
/* png.h - whether a file is a whole PNG: the one check of every plot flexarm renames into
 * place (analyze, sweep, identify, the live view).  gnuplot does not always say when it could
 * not write a plot (a full disk, `ulimit -f`: it exits 0 with the file cut), so each PNG is
 * read back before it takes its name. */
#ifndef FLEXARM_PNG_H
#define FLEXARM_PNG_H

#include <stddef.h>

/* 0 when path holds the PNG signature, then chunks whose lengths and CRCs are valid, the
 * first IHDR, up to an IEND chunk that ends the file.  -1 otherwise, with why it is not in
 * why ("No such file or directory", "cut short after 61440 bytes (no IEND chunk)", ...). */
int fa_png_check(const char *path, char *why, size_t whylen);

/* After a file was found cut or missing though its writer (gnuplot) gave no reason: the
 * likeliest one for a file of size bytes in dir, "File too large" when it reached the
 * process's file size limit (ulimit -f), "No space left on device" when dir's file system is
 * full, else NULL. */
const char *fa_write_failure_guess(const char *dir, long long size);

#endif

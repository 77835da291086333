/* SPDX-License-Identifier: GPL-3.0-or-later */
/* outfile.h - output files that are complete or absent.
 *
 * Every file flexarm writes into an output directory goes first to a new temporary file in
 * that directory (".NAME.XXXXXX", created with O_EXCL, so a planted symlink or file is never
 * followed or written through) and is renamed over NAME only when it is complete.  A run that
 * is killed leaves the previous NAME or none, never a cut one; a leftover temporary file of a
 * killed run is removed by the next run (fa_outfile_remove_stale). */
#ifndef FLEXARM_OUTFILE_H
#define FLEXARM_OUTFILE_H

#include <stddef.h>
#include <stdio.h>

typedef struct {
    FILE *f;      /* write here */
    char *path;   /* DIR/NAME, what it becomes */
    char *tmp;    /* DIR/.NAME.XXXXXX while it is written */
    int closed;   /* fa_outfile_close succeeded: whole, waiting for its rename */
} fa_outfile;

/* Every failure to write an output is one message in err, naming the file and the reason:
 * "flexarm-run: error: cannot write PATH: REASON" (REASON: strerror's, e.g. "No space left on
 * device", or what is wrong with the file).  A file that was not written whole never takes
 * its name, and the file of that name before it stays as it was. */

/* Create the temporary file for dir/name.  0, or -1 with the message in err. */
int fa_outfile_open(fa_outfile *o, const char *dir, const char *name, char *err, size_t errlen);
/* The same for a file named by the user (design --emit-header, --json): beside it, in its
 * directory; a device, pipe or terminal there (/dev/stdout, /dev/null) is written as it is. */
int fa_outfile_open_path(fa_outfile *o, const char *path, char *err, size_t errlen);
/* A file written in place, for a program that appends to it as it goes (gnuplot's log): a
 * symlink at path is removed, never followed (O_NOFOLLOW).  The stream, or NULL with the
 * message in err. */
FILE *fa_outfile_open_in_place(const char *path, char *err, size_t errlen);
/* Flush and close it, then rename it over its name.  0, or -1 with the message in err
 * (the temporary file is removed then: a file that could not be written whole is absent). */
int fa_outfile_commit(fa_outfile *o, char *err, size_t errlen);
/* The first half of fa_outfile_commit: flush and close it, whole, without renaming it yet
 * (fa_outfile_commit does that), so a set of files takes its names only when all of them were
 * written whole.  0, or -1 with the message in err and the temporary file removed. */
int fa_outfile_close(fa_outfile *o, char *err, size_t errlen);
/* Close and remove the temporary file (a failed or abandoned output). */
void fa_outfile_discard(fa_outfile *o);
/* 1 when a write to it has failed so far (the stream's error flag) */
int fa_outfile_failed(const fa_outfile *o);

/* Remove dir/NAME and any temporary dir/.NAME.XXXXXX left by a killed run, for each NAME of
 * names (NULL-terminated): the files of an earlier run that this one would not replace.
 * Only these names are touched; a symlink is removed itself, never its target; a
 * directory of such a name is an error.  0, or -1 with "PATH: error: ..." in err. */
int fa_outfile_remove_stale(const char *dir, const char *const *names, char *err, size_t errlen);

/* For a program that writes several files by name (gnuplot): a new private directory
 * dir/.plots.XXXXXX (malloc'd path, NULL with "DIR: error: ..." in err); then
 * fa_outdir_tmp_commit checks that each of names is there and whole (a .png: a whole PNG,
 * base/png.h; else a regular file) and only then renames all of them into dir (0), or renames
 * none and says which one is missing or cut (-1, "flexarm-run: error: cannot write DIR/NAME:
 * REASON" in err); either way the directory is removed.  fa_outdir_tmp_discard removes it
 * (only the listed names are removed from it; a directory holding others stays).
 * fa_outfile_remove_stale also discards the .plots.XXXXXX directories of killed runs. */
char *fa_outdir_tmp_make(const char *dir, char *err, size_t errlen);
int fa_outdir_tmp_commit(const char *tmpdir, const char *dir, const char *const *names, char *err, size_t errlen);
/* Only the check of fa_outdir_tmp_commit: 0 when each of names is there and whole, else -1
 * with the message for the first that is not; nothing renamed or removed. */
int fa_outdir_tmp_check(const char *tmpdir, const char *dir, const char *const *names, char *err, size_t errlen);
void fa_outdir_tmp_discard(const char *tmpdir, const char *const *names);

/* The names flexarm-run run and rig write into their output directory: trace.csv,
 * summary.ini and the plots of plot-trace (tip, error, motor, current, deflection, parts,
 * overview as .png and .svg). */
extern const char *const fa_run_output_names[];

#endif

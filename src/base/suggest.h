/* SPDX-License-Identifier: GPL-3.0-or-later */
/* suggest.h - "did you mean" for every message that names an unknown word: config keys and
 * sections, --set and --vary keys, subcommands.  One edit distance for all of them. */
#ifndef FLEXARM_BASE_SUGGEST_H
#define FLEXARM_BASE_SUGGEST_H

#include <stddef.h>

/* Levenshtein distance, case-insensitive; 99 for words longer than 63 characters. */
int fa_edit_distance(const char *a, const char *b);

/* The candidate nearest to word (the first of equals), or NULL when none is within max_dist
 * edits.  candidates: n words, each at stride bytes from the previous one, so that a table of
 * structs can be searched by a pointer to its first name field; stride 0 means an array of
 * const char *. */
const char *fa_suggest(const char *word, const void *candidates, size_t n, size_t stride, int max_dist);

#endif

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* keys.h - inside config/ only (not an interface): the key table every file of config/ reads,
 * the parse context and the helpers the files share.
 *   keys.c      the key table (type, unit, default, range, documentation of every key), lookup
 *   parse.c     diagnostics, value parsing and units, the INI reader's handlers
 *   validate.c  validation of the loaded values
 *   arm.c       the beam from the physical data ([beam] model) and the arm (fa_config_arm)
 *   doc.c       docs/config.md and the man page's key summary from the table
 *   config.c    fa_config_load and the other entry points of config.h */
#ifndef FLEXARM_CONFIG_KEYS_H
#define FLEXARM_CONFIG_KEYS_H

#include <math.h>
#include <stdarg.h>
#include <stddef.h>

#include "config/config.h"

typedef enum { KT_REAL, KT_INT, KT_ULONG, KT_BOOL, KT_ENUM, KT_LIST, KT_MATRIX, KT_STRING } fa_key_type;

/* range kinds */
enum { R_ANY = 0, R_GT = 1, R_GE = 2 };

typedef struct {
    const char *section, *name;
    fa_key_type type;
    size_t off;
    const char *def;      /* default as text (parsed like a value); NULL: required or derived */
    int lo_kind;          /* R_ANY / R_GT lo / R_GE lo */
    double lo, hi;        /* hi: inclusive upper bound when finite */
    const char *unit;
    const char *enums;    /* "a|b|c" for KT_ENUM, index = stored value */
    const char *doc;
} fa_key;

#define OFF(f) offsetof(fa_config, f)
#define INF HUGE_VAL

/* The one reference of every key (keys.c).  Order: as documented. */
extern const fa_key fa_keys[];
extern const int fa__n_keys;

/* What loading carries from line to line. */
typedef struct {
    fa_config *cfg;
    const char *origin;   /* file path, or "--set" */
    int line;             /* current line (0 for --set) */
    char *err;
    size_t errlen;
    int failed;
    int section_line;     /* line of the latest [section] header */
    int had_unit;         /* the value just set carried a unit */
} fa_parse_ctx;

/* keys.c: the key table and its lookup */
const char *fa__nearest_section(const char *s);
const fa_key *fa__nearest_key(const char *section, const char *name, int *same_section);
int fa__section_exists(const char *s);
int fa__find_key(const char *section, const char *name);

/* parse.c: diagnostics, values, units and the INI reader's handlers */
void fa__diag(char *err, size_t errlen, const char *origin, int line, const char *fmt, va_list ap);
void fa__warn_key(fa_parse_ctx *p, const char *section, const char *name, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
int fa__given(const fa_config *c, const char *section, const char *name);
int fa__fail(fa_parse_ctx *p, int line, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
int fa__fail_key(fa_parse_ctx *p, const char *section, const char *name, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
int fa__set_value(fa_parse_ctx *p, int ki, const char *value, int line);
int fa__assign(fa_parse_ctx *p, const char *section_raw, const char *name_raw, const char *value, int line);
int fa__on_section(void *user, const char *name, int line);
int fa__on_entry(void *user, const char *section, const char *name, const char *value, int line);

/* validate.c: validation */
int fa__validate(fa_parse_ctx *p);

/* arm.c: the beam and the arm from the physical data */
int fa__build_beam(fa_parse_ctx *p);

#endif

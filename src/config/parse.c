/* SPDX-License-Identifier: GPL-3.0-or-later */
/* parse.c - diagnostics, value parsing and units, and the INI reader's handlers (see keys.h). */
#include "config/keys.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "base/numeric.h"
#include "config/ini.h"
#include "config/units.h"

void fa__diag(char *err, size_t errlen, const char *origin, int line, const char *fmt, va_list ap)
{
    size_t k;
    if (line > 0) k = (size_t)snprintf(err, errlen, "%s:%d: error: ", origin, line);
    else k = (size_t)snprintf(err, errlen, "%s: error: ", origin);
    if (k < errlen) vsnprintf(err + k, errlen - k, fmt, ap);
}

int fa__fail(fa_parse_ctx *p, int line, const char *fmt, ...)
{
    va_list ap;
    if (p->failed) return 0;
    va_start(ap, fmt);
    fa__diag(p->err, p->errlen, p->origin, line, fmt, ap);
    va_end(ap);
    p->failed = 1;
    return 0;
}

/* A warning "FILE:LINE: warning: ..." appended to cfg->warnings (one per line). */
static void fa__warn(fa_parse_ctx *p, int line, const char *fmt, ...)
{
    char *w = p->cfg->warnings;
    size_t used = strlen(w), cap = sizeof p->cfg->warnings;
    va_list ap;
    if (used + 2 >= cap) return;
    if (line > 0) used += (size_t)snprintf(w + used, cap - used, "%s:%d: warning: ", p->origin, line);
    else used += (size_t)snprintf(w + used, cap - used, "%s: warning: ", p->origin);
    if (used >= cap - 2) { w[cap - 2] = '\n'; w[cap - 1] = '\0'; return; }
    va_start(ap, fmt);
    used += (size_t)vsnprintf(w + used, cap - used, fmt, ap);
    va_end(ap);
    if (used >= cap - 2) used = cap - 2;
    w[used] = '\n';
    w[used + 1] = '\0';
}

static int fa__key_index(const char *section, const char *name)
{
    int k = fa__find_key(section, name);
    return k;
}

int fa__given(const fa_config *c, const char *section, const char *name)
{
    int k = fa__key_index(section, name);
    return k >= 0 && c->given[k];
}

/* Error about a key: at its line, or (if it came from --set) as --set. */
int fa__fail_key(fa_parse_ctx *p, const char *section, const char *name, const char *fmt, ...)
{
    va_list ap;
    int k = fa__key_index(section, name);
    int line = k >= 0 ? p->cfg->line_of[k] : 0;
    const char *origin = p->origin;
    if (k >= 0 && p->cfg->given[k] == 2) { origin = "--set"; line = 0; }
    if (p->failed) return -1;
    va_start(ap, fmt);
    fa__diag(p->err, p->errlen, origin, line, fmt, ap);
    va_end(ap);
    p->failed = 1;
    return -1;
}

/* A warning at the line of section.key (as --set when it came from there). */
void fa__warn_key(fa_parse_ctx *p, const char *section, const char *name, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    int k = fa__key_index(section, name), line = k >= 0 ? p->cfg->line_of[k] : 0;
    const char *origin = p->origin;
    if (k >= 0 && p->cfg->given[k] == 2) { p->origin = "--set"; line = 0; }
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    fa__warn(p, line, "%s", msg);
    p->origin = origin;
}

/* ---------- value parsing ---------- */

/* Every number of a value goes through fa_number_scan (base/numeric.h): decimal only, finite,
 * in the range of a double and not subnormal. */
static int fa__parse_real(const char *s, double *out, char *why, size_t whylen)
{
    return fa_number_parse(s, out, why, whylen);
}

/* |v| <= FA_NUM_MAX: a product of two values stays finite */
static int fa__check_magnitude(fa_parse_ctx *p, int line, const char *lab, double v)
{
    if (fabs(v) <= FA_NUM_MAX) return 0;
    return fa__fail(p, line, "%s: %g is beyond %g in magnitude, the range of a config value (products of values must "
                    "stay finite)", lab, v, FA_NUM_MAX), -1;
}

static int fa__parse_list(const char *s, fa_list *out, int allow_rows, char *why, size_t whylen)
{
    int rows = 1, in_row = 0, row_len = -1, cur = 0;
    out->n = 0;
    const char *p = s;
    for (;;) {
        /* a line break (continuation lines, ini.h) ends a matrix row; elsewhere it is a space */
        while (*p == ' ' || *p == '\t' || *p == ',' || (*p == '\n' && !(allow_rows && in_row))) p++;
        if (*p == ';' || *p == '|' || *p == '\n' || *p == '\0') {
            if (*p && !allow_rows) { snprintf(why, whylen, "expected a list of numbers, not a matrix"); return -1; }
            if (in_row || *p) {
                if (row_len >= 0 && cur != row_len) {
                    snprintf(why, whylen, "row %d has %d values, row 1 has %d", rows, cur, row_len);
                    return -1;
                }
                if (cur == 0) { snprintf(why, whylen, "empty row %d", rows); return -1; }
                row_len = cur;
            }
            if (!*p) break;
            rows++;
            cur = 0;
            in_row = 0;
            p++;
            continue;
        }
        const char *end;
        double v;
        int got = fa_number_scan(p, &end, &v, why, whylen);
        if (got == FA_NUM_REFUSED) return -1;
        if (got == FA_NUM_NONE || (*end && !strchr(" \t\n,;|", *end))) {
            snprintf(why, whylen, "'%.*s' is not a number", (int)strcspn(p, " \t\n,;|"), p);
            return -1;
        }
        if (out->n >= FA_LIST_MAX) { snprintf(why, whylen, "more than %d values", FA_LIST_MAX); return -1; }
        out->v[out->n++] = v;
        cur++;
        in_row = 1;
        p = end;
    }
    if (out->n == 0) { snprintf(why, whylen, "empty list"); return -1; }
    out->rows = rows;
    return 0;
}

static void fa__key_label(const fa_key *k, char *buf, size_t len)
{
    snprintf(buf, len, "[%s] %s", k->section, k->name);
}

static int fa__check_range(fa_parse_ctx *p, int line, const fa_key *k, double v)
{
    char lab[96];
    fa__key_label(k, lab, sizeof lab);
    if (k->lo_kind == R_GT && !(v > k->lo)) return fa__fail(p, line, "%s must be > %g (got %g)", lab, k->lo, v), -1;
    if (k->lo_kind == R_GE && !(v >= k->lo)) return fa__fail(p, line, "%s must be >= %g (got %g)", lab, k->lo, v), -1;
    if (isfinite(k->hi) && v > k->hi) {
        /* a bare number where milliseconds were meant: say so */
        if (!p->had_unit && k->unit && !strcmp(k->unit, "s") && v * 1e-3 <= k->hi &&
            !(k->lo_kind == R_GT && !(v * 1e-3 > k->lo)) && !(k->lo_kind == R_GE && !(v * 1e-3 >= k->lo)))
            return fa__fail(p, line, "%s must be <= %g s (got %g s; a bare number is in s: did you mean '%g ms'?)", lab,
                            k->hi, v, v), -1;
        return fa__fail(p, line, "%s must be <= %g (got %g)", lab, k->hi, v), -1;
    }
    return 0;
}

/* Split "30 deg" / "30deg" (real) or "1 2 3 N*m" (list: the last token) into the number
 * text and the unit (NULL when there is none). */
static const char *fa__split_unit(const char *value, int is_list, char *num, size_t numlen)
{
    size_t n = strlen(value);
    while (n > 0 && isspace((unsigned char)value[n - 1])) n--;
    if (!is_list) {
        const char *end;
        const char *s = value;
        double v;
        while (isspace((unsigned char)*s)) s++;
        /* no number, or one refused (a hex float, inf): no unit, the value's parser says why */
        if (fa_number_scan(s, &end, &v, NULL, 0) != FA_NUM_OK) return NULL;
        const char *u = end;
        while (isspace((unsigned char)*u)) u++;
        if (!*u || (size_t)(u - value) >= n || strchr("+-.0123456789", *u)) return NULL;
        snprintf(num, numlen, "%.*s", (int)(end - value), value);
        return u;
    }
    size_t b = n;
    while (b > 0 && !isspace((unsigned char)value[b - 1]) && !strchr(",;|", value[b - 1])) b--;
    if (b == 0 || b == n) return NULL;
    {
        const char *end;
        double v;
        if (fa_number_scan(value + b, &end, &v, NULL, 0) != FA_NUM_NONE) return NULL;   /* a number (or refused: the list parser says so) */
        if (strchr("+-.0123456789", value[b])) return NULL;
    }
    snprintf(num, numlen, "%.*s", (int)b, value);
    return value + b;
}

/* The factor from a value's unit to the key's unit, or a message. */
static int fa__unit_factor(const fa_key *k, const char *value, const char *unit_text, double *factor, char *why, size_t whylen)
{
    fa_unit ku, vu;
    char tmp[160], kf[64], vf[64];
    size_t ul = strcspn(unit_text, " \t");
    if (unit_text[ul]) { snprintf(why, whylen, "'%s' is not a unit (join units with * or /, no spaces)", unit_text); return -1; }
    if (!k->unit || fa_unit_parse(k->unit, &ku, tmp, sizeof tmp)) {
        snprintf(why, whylen, "takes no unit (got '%s')", unit_text);
        return -1;
    }
    if (fa_unit_parse(unit_text, &vu, tmp, sizeof tmp)) { snprintf(why, whylen, "%s", tmp); return -1; }
    if (!fa_unit_same_dim(&ku, &vu)) {
        fa_unit_family(&ku, kf, sizeof kf);
        fa_unit_family(&vu, vf, sizeof vf);
        snprintf(why, whylen, "'%s' is %s %s, but the key takes %s %s (%s)", value, strchr("aeiou", vf[0]) ? "an" : "a", vf,
                 strchr("aeiou", kf[0]) ? "an" : "a", kf, k->unit);
        return -1;
    }
    *factor = vu.scale / ku.scale;
    return 0;
}

int fa__set_value(fa_parse_ctx *p, int ki, const char *value, int line)
{
    const fa_key *k = &fa_keys[ki];
    char *base = (char *)p->cfg + k->off;
    char lab[96], why[256], numbuf[1024];
    const char *unit = NULL;
    double v, factor = 1.0;
    fa__key_label(k, lab, sizeof lab);
    p->had_unit = 0;
    if (k->type == KT_REAL || k->type == KT_LIST || k->type == KT_MATRIX) {
        unit = fa__split_unit(value, k->type != KT_REAL, numbuf, sizeof numbuf);
        if (unit && k->type == KT_REAL && unit[0] == ',' && isdigit((unsigned char)unit[1])) {
            char fixed[sizeof numbuf + 8];
            snprintf(fixed, sizeof fixed, "%s.%s", numbuf, unit + 1);
            return fa__fail(p, line, "%s: '%s' has a decimal comma; the decimal point is '.' (write %s)", lab, value, fixed);
        }
        if (unit) {
            if (fa__unit_factor(k, value, unit, &factor, why, sizeof why)) {
                if (k->type != KT_REAL && !strncmp(why, "unknown unit", 12))
                    return fa__fail(p, line, "%s: malformed %s: '%s' is neither a number nor a unit", lab,
                                    k->type == KT_MATRIX ? "matrix" : "list", unit);
                return fa__fail(p, line, "%s: %s", lab, why);
            }
            value = numbuf;
            p->had_unit = 1;
        }
    }
    switch (k->type) {
    case KT_REAL:
        if (fa__parse_real(value, &v, why, sizeof why)) return fa__fail(p, line, "%s: %s", lab, why);
        v *= factor;
        if (fa__check_range(p, line, k, v)) return 0;
        if (fa__check_magnitude(p, line, lab, v)) return 0;
        *(double *)base = v;
        break;
    case KT_INT:
    case KT_ULONG: {
        char *end;
        errno = 0;
        while (isspace((unsigned char)*value)) value++;
        /* an integer key may name one more value, stored as 0 ([scheme] type = standard) */
        if (k->type == KT_INT && k->enums && !strcmp(value, k->enums)) { *(int *)base = 0; break; }
        long long iv = strtoll(value, &end, 10);
        while (isspace((unsigned char)*end)) end++;
        if (end == value || *end || errno == ERANGE)
            return fa__fail(p, line, "%s: '%s' is not an integer", lab, value);
        if (k->type == KT_ULONG) {
            if (iv < 0) return fa__fail(p, line, "%s must be >= 0 (got %lld)", lab, iv);
            *(unsigned long *)base = (unsigned long)iv;
        } else {
            if (fa__check_range(p, line, k, (double)iv)) return 0;
            *(int *)base = (int)iv;
        }
        break;
    }
    case KT_BOOL:
        if (!strcmp(value, "true") || !strcmp(value, "yes") || !strcmp(value, "1") || !strcmp(value, "on"))
            *(int *)base = 1;
        else if (!strcmp(value, "false") || !strcmp(value, "no") || !strcmp(value, "0") || !strcmp(value, "off"))
            *(int *)base = 0;
        else return fa__fail(p, line, "%s: '%s' is not a boolean (true/false)", lab, value);
        break;
    case KT_ENUM: {
        const char *e = k->enums;
        int idx = 0;
        size_t vl = strlen(value);
        while (e && *e) {
            size_t l = strcspn(e, "|");
            if (l == vl && !strncmp(e, value, l)) { *(int *)base = idx; return 1; }
            e += l + (e[l] ? 1 : 0);
            idx++;
        }
        return fa__fail(p, line, "%s: '%s' is not one of %s", lab, value, k->enums);
    }
    case KT_STRING:
        if (strlen(value) >= FA_NAME_MAX) return fa__fail(p, line, "%s: value longer than %d characters", lab, FA_NAME_MAX - 1);
        snprintf(base, FA_NAME_MAX, "%s", value);
        break;
    case KT_LIST:
    case KT_MATRIX:
        if (fa__parse_list(value, (fa_list *)base, k->type == KT_MATRIX, why, sizeof why))
            return fa__fail(p, line, "%s: malformed %s: %s", lab, k->type == KT_MATRIX ? "matrix" : "list", why);
        for (int i = 0; i < ((fa_list *)base)->n; i++) {
            ((fa_list *)base)->v[i] *= factor;
            if (fa__check_magnitude(p, line, lab, ((fa_list *)base)->v[i])) return 0;
        }
        break;
    }
    return 1;
}

/* Copy for a message: non-ASCII and control bytes become '?' and long names are cut, so a binary
 * file yields a readable error. */
static const char *fa__printable(const char *s, char *buf, size_t len)
{
    size_t k = 0;
    for (; s[k] && k + 1 < len; k++) buf[k] = s[k] >= 32 && s[k] < 127 ? s[k] : '?';
    buf[k] = '\0';
    if (s[k] && len > 4) memcpy(buf + len - 4, "...", 4);
    return buf;
}

int fa__assign(fa_parse_ctx *p, const char *section_raw, const char *name_raw, const char *value, int line)
{
    char sec_buf[48], name_buf[48];
    const char *section = section_raw, *name = name_raw;
    if (!fa__section_exists(section_raw)) section = fa__printable(section_raw, sec_buf, sizeof sec_buf);
    if (fa__find_key(section_raw, name_raw) < 0) name = fa__printable(name_raw, name_buf, sizeof name_buf);
    if (!fa__section_exists(section)) {
        if (p->section_line > 0) line = p->section_line;   /* report at the [section] header */
        const char *near = fa__nearest_section(section);
        if (near) return fa__fail(p, line, "unknown section [%s] (did you mean [%s]?)", section, near);
        return fa__fail(p, line, "unknown section [%s]", section);
    }
    int ki = fa__find_key(section_raw, name_raw);
    if (ki < 0) {
        int same;
        const fa_key *near = fa__nearest_key(section, name, &same);
        if (near && same) return fa__fail(p, line, "unknown key '%s' in [%s] (did you mean '%s'?)", name, section, near->name);
        if (near) return fa__fail(p, line, "unknown key '%s' in [%s] (did you mean '%s' in [%s]?)", name, section,
                                  near->name, near->section);
        return fa__fail(p, line, "unknown key '%s' in [%s]", name, section);
    }
    if (!fa__set_value(p, ki, value, line)) return 0;
    p->cfg->given[ki] = 1;
    p->cfg->line_of[ki] = line;
    p->cfg->unit_given[ki] = (unsigned char)p->had_unit;
    return 1;
}

/* ---------- the INI reader's handlers (src/config/ini.c) ---------- */

int fa__on_section(void *user, const char *name, int line)
{
    fa_parse_ctx *p = (fa_parse_ctx *)user;
    char buf[48];
    p->section_line = line;
    if (fa__section_exists(name)) return 0;
    name = fa__printable(name, buf, sizeof buf);
    const char *near = fa__nearest_section(name);
    if (near) return !fa__fail(p, line, "unknown section [%s] (did you mean [%s]?)", name, near);
    return !fa__fail(p, line, "unknown section [%s]", name);
}

int fa__on_entry(void *user, const char *section, const char *name, const char *value, int line)
{
    fa_parse_ctx *p = (fa_parse_ctx *)user;
    int ki = fa__find_key(section, name);
    if (ki >= 0 && fa_keys[ki].type != KT_LIST && fa_keys[ki].type != KT_MATRIX && strchr(value, '\n')) {
        /* continuation lines of a single value: one line of text */
        char *v = strdup(value);
        if (!v) return !fa__fail(p, line, "out of memory");
        for (char *q = v; *q; q++) if (*q == '\n') *q = ' ';
        int ok = fa__assign(p, section, name, v, line);
        free(v);
        return !ok;
    }
    return !fa__assign(p, section, name, value, line);
}

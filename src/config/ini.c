/* SPDX-License-Identifier: GPL-3.0-or-later */
/* ini.c - see ini.h */
#include "config/ini.h"

#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char *name;      /* "section" or "section\nkey" */
    int line;
} fa__ini_seen;

typedef struct {
    FILE *f;
    const char *origin;
    const fa_ini_handler *h;
    char *err;
    size_t errlen;
    int line;
    long bytes;      /* read so far: at most FA_INI_FILE_MAX */
    char buf[FA_INI_LINE_MAX + 2];
    char section[FA_INI_LINE_MAX + 1];
    int have_section;
    /* the value being collected */
    char key[FA_INI_LINE_MAX + 1];
    char *value;
    size_t value_len;
    int key_line, open;
    fa__ini_seen *seen;
    size_t n_seen, cap_seen;
} fa__ini;

static int fa__ini_fail(fa__ini *r, int line, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static int fa__ini_fail(fa__ini *r, int line, const char *fmt, ...)
{
    va_list ap;
    size_t k = (size_t)snprintf(r->err, r->errlen, "%s:%d: error: ", r->origin, line);
    va_start(ap, fmt);
    if (k < r->errlen) vsnprintf(r->err + k, r->errlen - k, fmt, ap);
    va_end(ap);
    return 2;
}

/* Read one physical line into r->buf without its line ending.  Returns 1 for a line, 0 at
 * the end of the file, 2 for an error (too long, NUL byte), -1 on a read error. */
static int fa__ini_read_line(fa__ini *r, size_t *len)
{
    size_t n = 0;
    int c, nul = 0, too_long = 0, any = 0;
    while ((c = getc(r->f)) != EOF) {
        any = 1;
        if (++r->bytes > FA_INI_FILE_MAX) {
            snprintf(r->err, r->errlen, "%s:%d: error: the config is longer than %d bytes (1 MiB)", r->origin, r->line + 1,
                     FA_INI_FILE_MAX);
            return 2;
        }
        if (c == '\n') break;
        if (c == '\0') nul = 1;
        if (n < FA_INI_LINE_MAX + 1) r->buf[n++] = (char)c;
        else too_long = 1;
    }
    if (ferror(r->f)) {
        snprintf(r->err, r->errlen, "%s: error: read error: %s", r->origin, strerror(errno));
        return -1;
    }
    if (!any) return 0;
    r->line++;
    if (r->h->line) *r->h->line = r->line;
    if (n > 0 && r->buf[n - 1] == '\r') n--;
    if (too_long || n > FA_INI_LINE_MAX)
        return fa__ini_fail(r, r->line, "line longer than %d bytes (continue a long value on indented lines)", FA_INI_LINE_MAX);
    if (nul) return fa__ini_fail(r, r->line, "NUL byte in the line (is this a text file?)");
    r->buf[n] = '\0';
    if (r->line == 1 && !strncmp(r->buf, "\xEF\xBB\xBF", 3)) {   /* UTF-8 byte-order mark */
        memmove(r->buf, r->buf + 3, n - 2);
        n -= 3;
    }
    *len = n;
    return 1;
}

static int fa__ini_space(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }

/* trim in place; cut an inline comment (';' after a space or tab) */
static char *fa__ini_trim(char *s, int cut_comment)
{
    char *e;
    while (fa__ini_space(*s)) s++;
    if (cut_comment)
        for (char *p = s + 1; *s && *p; p++)
            if (*p == ';' && fa__ini_space(p[-1])) { *p = '\0'; break; }
    e = s + strlen(s);
    while (e > s && fa__ini_space(e[-1])) *--e = '\0';
    return s;
}

/* Remember name at line; a second occurrence is an error naming the first. */
static int fa__ini_once(fa__ini *r, const char *section, const char *key, int line)
{
    size_t ls = strlen(section), lk = key ? strlen(key) : 0;
    char *name = malloc(ls + lk + 2);
    if (!name) { snprintf(r->err, r->errlen, "%s: error: out of memory", r->origin); return -1; }
    memcpy(name, section, ls);
    name[ls] = '\0';
    if (key) { name[ls] = '\n'; memcpy(name + ls + 1, key, lk + 1); }
    for (size_t k = 0; k < r->n_seen; k++)
        if (!strcmp(r->seen[k].name, name)) {
            int first = r->seen[k].line;
            free(name);
            if (key) return fa__ini_fail(r, line, "duplicate key '%s' in [%s] (first given at line %d)", key, section, first);
            return fa__ini_fail(r, line, "duplicate section [%s] (first at line %d); give each section once", section, first);
        }
    if (r->n_seen == r->cap_seen) {
        size_t cap = r->cap_seen ? 2 * r->cap_seen : 32;
        fa__ini_seen *s = realloc(r->seen, cap * sizeof *s);
        if (!s) { free(name); snprintf(r->err, r->errlen, "%s: error: out of memory", r->origin); return -1; }
        r->seen = s;
        r->cap_seen = cap;
    }
    r->seen[r->n_seen].name = name;
    r->seen[r->n_seen].line = line;
    r->n_seen++;
    return 0;
}

/* the collected key = value is complete: hand it over */
static int fa__ini_flush(fa__ini *r)
{
    int rc;
    if (!r->open) return 0;
    r->open = 0;
    r->value[r->value_len] = '\0';
    if ((rc = fa__ini_once(r, r->section, r->key, r->key_line))) return rc;
    return r->h->entry(r->h->user, r->section, r->key, r->value, r->key_line) ? 1 : 0;
}

static int fa__ini_append(fa__ini *r, const char *s, int sep)
{
    size_t l = strlen(s);
    if (r->value_len + l + 1 > FA_INI_VALUE_MAX)
        return fa__ini_fail(r, r->key_line, "the value of '%s' is longer than %d bytes", r->key, FA_INI_VALUE_MAX);
    if (sep && r->value_len) r->value[r->value_len++] = '\n';
    memcpy(r->value + r->value_len, s, l);
    r->value_len += l;
    return 0;
}

static int fa__ini_line(fa__ini *r)
{
    char *raw = r->buf, *s;
    int rc, indented = fa__ini_space(raw[0]);
    s = fa__ini_trim(raw, 0);
    if (!*s) return fa__ini_flush(r);                    /* blank: ends a value */
    if (*s == ';' || *s == '#') return 0;                /* comment */
    if (indented) {
        if (!r->open)
            return fa__ini_fail(r, r->line, "indented line continues no value (only the lines after a key = value may "
                                            "be indented)");
        return fa__ini_append(r, fa__ini_trim(s, 1), 1);
    }
    if ((rc = fa__ini_flush(r))) return rc;
    if (*s == '[') {
        char *end;
        s = fa__ini_trim(s, 1);
        end = s + strlen(s) - 1;
        if (*end != ']') return fa__ini_fail(r, r->line, "malformed section header (expected [section])");
        *end = '\0';
        s = fa__ini_trim(s + 1, 0);
        snprintf(r->section, sizeof r->section, "%s", s);
        r->have_section = 1;
        if (r->h->section && r->h->section(r->h->user, r->section, r->line)) return 1;
        return fa__ini_once(r, r->section, NULL, r->line);
    }
    {
        size_t eq = strcspn(s, "=:");
        char *key, *val;
        if (!s[eq]) return fa__ini_fail(r, r->line, "malformed line (expected [section] or key = value)");
        s[eq] = '\0';
        key = fa__ini_trim(s, 0);
        val = fa__ini_trim(s + eq + 1, 1);
        if (!*key) return fa__ini_fail(r, r->line, "malformed line (expected [section] or key = value)");
        if (!r->have_section) {
            char shown[48];
            size_t k = 0;
            for (; key[k] && k + 1 < sizeof shown; k++) shown[k] = key[k] >= 32 && key[k] < 127 ? key[k] : '?';
            shown[k] = '\0';
            return fa__ini_fail(r, r->line, "key '%s' outside any [section]", shown);
        }
        snprintf(r->key, sizeof r->key, "%s", key);
        r->key_line = r->line;
        r->value_len = 0;
        r->open = 1;
        return fa__ini_append(r, val, 0);
    }
}

int fa_ini_parse(FILE *f, const char *origin, const fa_ini_handler *h, char *err, size_t errlen)
{
    fa__ini *r = calloc(1, sizeof *r);
    int rc = 0;
    if (!r || !(r->value = malloc(FA_INI_VALUE_MAX + 1))) {
        snprintf(err, errlen, "%s: error: out of memory", origin);
        free(r);
        return -1;
    }
    r->f = f;
    r->origin = origin;
    r->h = h;
    r->err = err;
    r->errlen = errlen;
    for (;;) {
        size_t len = 0;
        int got = fa__ini_read_line(r, &len);
        if (got <= 0 || got == 2) { rc = got; break; }
        if ((rc = fa__ini_line(r))) break;
    }
    if (rc == 0) rc = fa__ini_flush(r);
    for (size_t k = 0; k < r->n_seen; k++) free(r->seen[k].name);
    free(r->seen);
    free(r->value);
    free(r);
    return rc;
}

const char *fa_ini_escape(const char *s, char *buf, size_t len)
{
    size_t k = 0, n = strlen(s);
    if (!len) return buf;
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)s[i];
        char e[5];
        if (c == '\\') snprintf(e, sizeof e, "\\\\");
        else if (c < 0x20 || c == 0x7f || c == ';' || c == '#' || (c == ' ' && (i == 0 || i + 1 == n)))
            snprintf(e, sizeof e, "\\x%02x", c);
        else { e[0] = (char)c; e[1] = '\0'; }
        size_t l = strlen(e);
        if (k + l + 1 > len) break;
        memcpy(buf + k, e, l);
        k += l;
    }
    buf[k] = '\0';
    return buf;
}

const char *fa_c_comment_escape(const char *s, char *buf, size_t len)
{
    size_t k = 0;
    if (!len) return buf;
    for (size_t i = 0; s[i] && k + 3 < len; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c == '*' && s[i + 1] == '/') { buf[k++] = '*'; buf[k++] = '\\'; }
        else if (c == '/' && s[i + 1] == '*') { buf[k++] = '/'; buf[k++] = '\\'; }
        else buf[k++] = (char)(c >= 0x20 && c < 0x7f ? c : '?');
    }
    buf[k] = '\0';
    return buf;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* config.c - loading a config: the file's names, defaults, the file, --set, validation;
 * and the entry points of config.h that read a loaded one. */
#include "config/keys.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/numeric.h"
#include "config/ini.h"

static void fa__config_name(const char *path, char *name, size_t len)
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    snprintf(name, len, "%s", b);
    char *dot = strrchr(name, '.');
    if (dot && !strcmp(dot, ".ini")) *dot = '\0';
}

/* The file's path and the config name it gives (the default output directory out/<name>):
 * whole, and one directory below out/. */
static int fa__load_names(fa_config *cfg, const char *path, char *err, size_t errlen)
{
    if (strlen(path) >= sizeof cfg->path) {
        snprintf(err, errlen, "%.64s...: error: config path longer than %d characters", path, FA_PATH_MAX - 1);
        return 2;
    }
    snprintf(cfg->path, sizeof cfg->path, "%s", path);
    fa__config_name(path, cfg->name, sizeof cfg->name);
    if (!cfg->name[0] || !strcmp(cfg->name, ".") || !strcmp(cfg->name, "..") || strchr(cfg->name, '\\')) {
        char shown[64];
        snprintf(err, errlen, "%s: error: the config's name '%s' (its file name without .ini) cannot name an output "
                 "directory; rename the file", path, fa_ini_escape(cfg->name, shown, sizeof shown));
        return 2;
    }
    return 0;
}

/* What a path that is not a regular file is, for the message. */
static const char *fa__file_kind(mode_t m)
{
    if (S_ISDIR(m)) return "a directory";
    if (S_ISCHR(m)) return "a character device";
    if (S_ISBLK(m)) return "a block device";
    if (S_ISFIFO(m)) return "a FIFO";
    if (S_ISSOCK(m)) return "a socket";
    return "not a regular file";
}

/* The file, through the INI reader (src/config/ini.c) and the key table.  Only a regular file
 * of at most FA_INI_FILE_MAX bytes: a device (/dev/zero) or a FIFO may never end, or block in
 * open; it is opened without blocking and refused. */
static int fa__load_file(fa_parse_ctx *p, const char *path)
{
    struct stat sb;
    p->origin = path;
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY);
    if (fd < 0) {
        snprintf(p->err, p->errlen, "%s: error: cannot read config: %s", path, strerror(errno));
        return 2;
    }
    if (fstat(fd, &sb) != 0) {
        snprintf(p->err, p->errlen, "%s: error: cannot read config: %s", path, strerror(errno));
        close(fd);
        return 2;
    }
    if (!S_ISREG(sb.st_mode)) {
        snprintf(p->err, p->errlen, "%s: error: is %s, not a config file (a config is a regular file)", path,
                 fa__file_kind(sb.st_mode));
        close(fd);
        return 2;
    }
    if (sb.st_size > FA_INI_FILE_MAX) {
        snprintf(p->err, p->errlen, "%s: error: the config is %lld bytes; at most %d (1 MiB)", path, (long long)sb.st_size,
                 FA_INI_FILE_MAX);
        close(fd);
        return 2;
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl >= 0) fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    FILE *f = fdopen(fd, "r");
    if (!f) {
        snprintf(p->err, p->errlen, "%s: error: cannot read config: %s", path, strerror(errno));
        close(fd);
        return 2;
    }
    fa_ini_handler h = {p, fa__on_section, fa__on_entry, &p->line};
    int r = fa_ini_parse(f, path, &h, p->err, p->errlen);
    fclose(f);
    return p->failed || r ? 2 : 0;
}

/* --set section.key=value overrides, after the file (errors name --set). */
static int fa__apply_sets(fa_parse_ctx *p, const char *const *sets, int n_sets)
{
    for (int i = 0; i < n_sets; i++) {
        const char *s = sets[i];
        const char *dot = strchr(s, '.'), *eq = strchr(s, '=');
        char sec[64], key[64];
        fa_parse_ctx q = *p;
        q.origin = "--set";
        q.line = 0;
        q.section_line = 0;
        if (!dot || !eq || dot > eq || dot == s || eq == dot + 1 || (size_t)(dot - s) >= sizeof sec ||
            (size_t)(eq - dot - 1) >= sizeof key) {
            char shown[256];
            snprintf(p->err, p->errlen, "--set: error: '%s' is not section.key=value", fa_ini_escape(s, shown, sizeof shown));
            return 2;
        }
        snprintf(sec, sizeof sec, "%.*s", (int)(dot - s), s);
        snprintf(key, sizeof key, "%.*s", (int)(eq - dot - 1), dot + 1);
        if (!fa__assign(&q, sec, key, eq + 1, 0)) return 2;
        int ki = fa__find_key(sec, key);
        if (ki >= 0) p->cfg->given[ki] = 2;   /* 2: from --set (errors then name --set) */
    }
    return 0;
}

int fa_config_load(fa_config *cfg, const char *path, const char *const *sets, int n_sets, char *err, size_t errlen)
{
    fa_parse_ctx p;
    memset(cfg, 0, sizeof *cfg);
    memset(&p, 0, sizeof p);
    p.cfg = cfg;
    p.err = err;
    p.errlen = errlen;
    if (errlen) err[0] = '\0';
    if (fa__load_names(cfg, path, err, errlen)) return 2;
    /* defaults through the same parser */
    p.origin = "(defaults)";
    for (int k = 0; k < fa__n_keys; k++)
        if (fa_keys[k].def && !fa__set_value(&p, k, fa_keys[k].def, 0)) return 2;
    if (fa__load_file(&p, path)) return 2;
    int last_line = p.line;
    if (fa__apply_sets(&p, sets, n_sets)) return 2;
    p.line = last_line;
    p.origin = path;
    if (fa__validate(&p)) return 2;
    if (p.failed) return 2;
    return 0;
}

double fa_config_inner_design_current(const fa_config *c)
{
    /* the Coulomb compensation current comes on top of a(z) e: design within what is left */
    return fmin(c->inner_current_limit, c->motor_current_limit) - fmax(c->inner_coulomb_comp_pos, c->inner_coulomb_comp_neg);
}

long fa_config_samples(const fa_config *c)
{
    double s = floor(c->sim_duration / c->inner_period + 0.5) + 1.0;
    if (!(s >= 1.0 && s <= (double)FA_MAX_SAMPLES)) return -1;
    return (long)s;
}

int fa_config_error_at(const fa_config *cfg, const char *section, const char *key, char *err, size_t errlen,
                       const char *fmt, ...)
{
    va_list ap;
    int k = fa__find_key(section, key), line = k >= 0 ? cfg->line_of[k] : 0;
    const char *origin = (k >= 0 && cfg->given[k] == 2) ? "--set" : cfg->path;
    if (k >= 0 && cfg->given[k] == 2) line = 0;
    va_start(ap, fmt);
    fa__diag(err, errlen, origin, line, fmt, ap);
    va_end(ap);
    return 2;
}

int fa_config_given(const fa_config *cfg, const char *section, const char *key)
{
    int k = fa__find_key(section, key);
    return k >= 0 && cfg->given[k];
}

int fa_config_key_value(const fa_config *cfg, const char *section, const char *key, fa_key_value *out)
{
    int k = fa__find_key(section, key);
    memset(out, 0, sizeof *out);
    if (k < 0) return -1;
    const fa_key *d = &fa_keys[k];
    const char *base = (const char *)cfg + d->off;
    out->unit = d->unit;
    out->list.rows = 1;
    switch (d->type) {
    case KT_REAL: out->kind = FA_KEYV_REAL; out->list.n = 1; out->list.v[0] = *(const double *)base; break;
    case KT_INT: out->kind = FA_KEYV_INT; out->list.n = 1; out->list.v[0] = *(const int *)base; break;
    case KT_ULONG: out->kind = FA_KEYV_INT; out->list.n = 1; out->list.v[0] = (double)*(const unsigned long *)base; break;
    case KT_LIST: out->kind = FA_KEYV_LIST; out->list = *(const fa_list *)base; break;
    case KT_MATRIX: out->kind = FA_KEYV_MATRIX; out->list = *(const fa_list *)base; break;
    default: out->kind = FA_KEYV_TEXT; break;
    }
    if ((d->type == KT_LIST || d->type == KT_MATRIX) && out->list.rows < 1) out->list.rows = 1;
    return 0;
}

/* The key among keys ("section.key" or "section.*", space-separated) whose numbers lie farthest
 * from 1 (a decade scale), of the keys the config gives; -1 when it gives none of them. */
static int fa__likeliest_key(const fa_config *cfg, const char *keys)
{
    int best = -1;
    double best_score = -1.0;
    for (const char *p = keys; *p;) {
        size_t l = strcspn(p, " ");
        const char *dot = memchr(p, '.', l);
        if (dot) {
            size_t ls = (size_t)(dot - p);
            int all = l - ls == 2 && dot[1] == '*';
            for (int k = 0; k < fa__n_keys; k++) {
                const fa_key *d = &fa_keys[k];
                if (strlen(d->section) != ls || strncmp(d->section, p, ls)) continue;
                if (!all && (strlen(d->name) != l - ls - 1 || strncmp(d->name, dot + 1, l - ls - 1))) continue;
                if (!cfg->given[k]) continue;
                fa_key_value kv;
                if (fa_config_key_value(cfg, d->section, d->name, &kv) || kv.kind == FA_KEYV_TEXT) continue;
                double score = 0.0;
                for (int i = 0; i < kv.list.n; i++)
                    if (kv.list.v[i] != 0.0) score = fmax(score, fabs(log10(fabs(kv.list.v[i]))));
                if (score > best_score) { best_score = score; best = k; }
            }
        }
        p += l;
        while (*p == ' ') p++;
    }
    return best;
}

int fa_config_check_derived(const fa_config *cfg, const char *what, const double *v, size_t n, const char *keys,
                            char *err, size_t errlen)
{
    size_t bad = 0;
    if (fa_array_in_range(v, n, &bad)) return 0;
    return fa_config_refuse_derived(cfg, what, v[bad], keys, err, errlen);
}

const char *fa_config_extreme_note(const fa_config *cfg, const char *keys, char *buf, size_t len)
{
    int k = fa__likeliest_key(cfg, keys);
    fa_key_value kv;
    double worst = 0.0, score = 0.0;
    buf[0] = '\0';
    if (k < 0 || fa_config_key_value(cfg, fa_keys[k].section, fa_keys[k].name, &kv)) return buf;
    for (int i = 0; i < kv.list.n; i++)
        if (kv.list.v[i] != 0.0 && fabs(log10(fabs(kv.list.v[i]))) > score) {
            score = fabs(log10(fabs(kv.list.v[i])));
            worst = kv.list.v[i];
        }
    if (score >= 100.0)
        snprintf(buf, len, " ([%s] %s holds %g, far from any physical value)", fa_keys[k].section, fa_keys[k].name, worst);
    return buf;
}

/* keys ("beam.* motor.K motor.J") as text: "[beam], [motor] K, J" */
static void fa__keys_text(const char *keys, char *buf, size_t len)
{
    char sec[64] = "";
    size_t k = 0;
    buf[0] = '\0';
    for (const char *p = keys; *p && k + 1 < len;) {
        size_t l = strcspn(p, " ");
        const char *dot = memchr(p, '.', l);
        if (dot) {
            size_t ls = (size_t)(dot - p);
            int same = strlen(sec) == ls && !strncmp(sec, p, ls);
            const char *name = dot + 1;
            size_t ln = l - ls - 1;
            if (!same) {
                snprintf(sec, sizeof sec, "%.*s", (int)ls, p);
                if (ln == 1 && *name == '*') k += (size_t)snprintf(buf + k, len - k, "%s[%s]", k ? ", " : "", sec);
                else k += (size_t)snprintf(buf + k, len - k, "%s[%s] %.*s", k ? ", " : "", sec, (int)ln, name);
            } else
                k += (size_t)snprintf(buf + k, len - k, ", %.*s", (int)ln, name);
        }
        p += l;
        while (*p == ' ') p++;
    }
    if (k >= len) buf[len - 1] = '\0';
}

int fa_config_refuse_derived(const fa_config *cfg, const char *what, double x, const char *keys, char *err,
                             size_t errlen)
{
    int k = fa__likeliest_key(cfg, keys);
    char shown[64], from[256];
    fa__keys_text(keys, from, sizeof from);
    if (isfinite(x)) snprintf(shown, sizeof shown, "an entry of %g, beyond %g in magnitude", x, FA_NUM_MAX);
    else snprintf(shown, sizeof shown, "a non-finite entry (%g)", x);
    if (k < 0)
        return fa_config_error_at(cfg, "", "", err, errlen, "%s has %s (derived from %s); refused so that its products "
                                  "stay finite", what, shown, from);
    fa_key_value kv;
    char val[48] = "";
    if (fa_config_key_value(cfg, fa_keys[k].section, fa_keys[k].name, &kv) == 0 && kv.list.n == 1)
        snprintf(val, sizeof val, " = %g", kv.list.v[0]);
    return fa_config_error_at(cfg, fa_keys[k].section, fa_keys[k].name, err, errlen,
                              "[%s] %s%s: %s derived from it has %s (it derives from %s); refused so that its products "
                              "stay finite", fa_keys[k].section, fa_keys[k].name, val, what, shown, from);
}

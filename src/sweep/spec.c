/* SPDX-License-Identifier: GPL-3.0-or-later */
/* spec.c - --vary KEY=SPEC: parsing, resolving against the nominal config, and the samples'
 * --set texts (sweep.h). */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "base/numeric.h"
#include "sweep/sweep.h"

static int fa__err(char *err, size_t errlen, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static int fa__err(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
    return -1;
}

/* a number of a SPEC, read as a config value is (base/numeric.h: decimal only, finite) */
static int fa__num(const char *s, size_t len, double *out)
{
    char buf[80];
    if (len == 0 || len >= sizeof buf) return -1;
    memcpy(buf, s, len);
    buf[len] = '\0';
    return fa_number_parse(buf, out, NULL, 0);
}

static const struct { const char *name; int kind; } fa__kinds[] = {
    {"list", FA_SPEC_LIST}, {"lin", FA_SPEC_LIN}, {"log", FA_SPEC_LOG}, {"uniform", FA_SPEC_UNIFORM},
    {"normal", FA_SPEC_NORMAL},
};

int fa_vary_parse(const char *arg, fa_vary *v, char *err, size_t errlen)
{
    memset(v, 0, sizeof *v);
    if (strlen(arg) >= sizeof v->text) return fa__err(err, errlen, "--vary: error: longer than %d characters", (int)sizeof v->text - 1);
    snprintf(v->text, sizeof v->text, "%s", arg);
    const char *eq = strchr(arg, '=');
    if (!eq || eq == arg || !eq[1])
        return fa__err(err, errlen, "--vary: error: '%s' is not KEY=SPEC (e.g. friction.coulomb=rel-uniform:0:3)", arg);
    /* the keys: section.key[+section.key...] */
    for (const char *k = arg; k < eq;) {
        const char *plus = memchr(k, '+', (size_t)(eq - k));
        const char *e = plus ? plus : eq, *dot = memchr(k, '.', (size_t)(e - k));
        if (v->n_keys >= FA_SWEEP_MAX_LINKED)
            return fa__err(err, errlen, "--vary: error: '%s': more than %d keys joined by '+'", arg, FA_SWEEP_MAX_LINKED);
        if (!dot || dot == k || dot + 1 == e || (size_t)(dot - k) >= sizeof v->section[0] ||
            (size_t)(e - dot - 1) >= sizeof v->key[0])
            return fa__err(err, errlen, "--vary: error: '%.*s' is not section.key", (int)(e - k), k);
        snprintf(v->section[v->n_keys], sizeof v->section[0], "%.*s", (int)(dot - k), k);
        snprintf(v->key[v->n_keys], sizeof v->key[0], "%.*s", (int)(e - dot - 1), dot + 1);
        v->n_keys++;
        k = plus ? plus + 1 : eq;
        if (plus && k == eq) return fa__err(err, errlen, "--vary: error: '%s': a key is missing after '+'", arg);
    }
    const char *spec = eq + 1, *colon = strchr(spec, ':');
    const char *kname = spec;
    size_t klen = colon ? (size_t)(colon - spec) : 0;
    v->kind = FA_SPEC_LIST;
    if (colon) {
        if (klen > 4 && !strncmp(kname, "rel-", 4)) { v->rel = 1; kname += 4; klen -= 4; }
        int found = 0;
        for (size_t i = 0; i < sizeof fa__kinds / sizeof fa__kinds[0]; i++)
            if (strlen(fa__kinds[i].name) == klen && !strncmp(kname, fa__kinds[i].name, klen)) {
                v->kind = fa__kinds[i].kind;
                found = 1;
            }
        if (!found && (v->rel || isalpha((unsigned char)*spec)))
            return fa__err(err, errlen, "--vary: error: '%.*s' is not a SPEC kind (list, lin, log, uniform, normal, "
                           "each also with rel-)", (int)(colon - spec), spec);
        if (!found) colon = NULL;   /* a value that holds a ':' */
    }
    const char *body = colon ? colon + 1 : spec;
    if (v->kind == FA_SPEC_LIST) {
        if (!colon && !strncmp(spec, "rel-", 4)) return fa__err(err, errlen, "--vary: error: '%s' needs a ':'", spec);
        for (const char *p = body;;) {
            size_t l = strcspn(p, ",");
            while (l && isspace((unsigned char)*p)) { p++; l--; }
            size_t t = l;
            while (t && isspace((unsigned char)p[t - 1])) t--;
            if (t == 0) return fa__err(err, errlen, "--vary: error: '%s': an empty value in the list", arg);
            if (v->n >= FA_SWEEP_MAX_VALUES) return fa__err(err, errlen, "--vary: error: '%s': more than %d values", arg, FA_SWEEP_MAX_VALUES);
            if (t >= sizeof v->values[0]) return fa__err(err, errlen, "--vary: error: '%.*s...': a value longer than %d characters", 20, p, (int)sizeof v->values[0] - 1);
            for (size_t c = 0; c < t; c++)
                if (p[c] == '"' || p[c] == '\'' || p[c] == '\\' || (unsigned char)p[c] < 32)
                    return fa__err(err, errlen, "--vary: error: '%s': quotes, backslashes and control characters are not values", arg);
            memcpy(v->values[v->n], p, t);
            v->values[v->n][t] = '\0';
            if (v->rel && fa__num(p, t, &v->factor[v->n]))
                return fa__err(err, errlen, "--vary: error: '%s': factor '%s' is not a number", arg, v->values[v->n]);
            v->n++;
            p += l;
            if (!*p) break;
            p++;
        }
        return 0;
    }
    /* a:b[:n] */
    const char *c1 = strchr(body, ':');
    const char *c2 = c1 ? strchr(c1 + 1, ':') : NULL;
    int ranged = v->kind == FA_SPEC_LIN || v->kind == FA_SPEC_LOG;
    const char *form = v->kind == FA_SPEC_LIN ? "lin:FROM:TO:N" : v->kind == FA_SPEC_LOG ? "log:FROM:TO:N"
                       : v->kind == FA_SPEC_UNIFORM ? "uniform:LO:HI" : "normal:MU:SIGMA";
    if (!c1 || (ranged ? !c2 || strchr(c2 + 1, ':') : c2 != NULL))
        return fa__err(err, errlen, "--vary: error: '%s': expected %s%s", arg, v->rel ? "rel-" : "", form);
    if (fa__num(body, (size_t)(c1 - body), &v->a) ||
        fa__num(c1 + 1, ranged ? (size_t)(c2 - c1 - 1) : strlen(c1 + 1), &v->b))
        return fa__err(err, errlen, "--vary: error: '%s': expected %s%s with numbers", arg, v->rel ? "rel-" : "", form);
    if (ranged) {
        char *end;
        errno = 0;
        long n = strtol(c2 + 1, &end, 10);
        if (end == c2 + 1 || *end || errno || n < 1 || n > 1000000)
            return fa__err(err, errlen, "--vary: error: '%s': N must be an integer from 1 to 1000000", arg);
        v->n = (int)n;
        if (v->kind == FA_SPEC_LOG && !(v->a > 0 && v->b > 0))
            return fa__err(err, errlen, "--vary: error: '%s': a log range needs FROM, TO > 0", arg);
    }
    if (v->kind == FA_SPEC_UNIFORM && !(v->b > v->a))
        return fa__err(err, errlen, "--vary: error: '%s': uniform needs LO < HI", arg);
    if (v->kind == FA_SPEC_NORMAL && !(v->b >= 0))
        return fa__err(err, errlen, "--vary: error: '%s': normal needs SIGMA >= 0", arg);
    return 0;
}

int fa_vary_grid_size(const fa_vary *v)
{
    return v->kind == FA_SPEC_LIST || v->kind == FA_SPEC_LIN || v->kind == FA_SPEC_LOG ? v->n : 1;
}

/* Point k of a range. */
static double fa__range_value(const fa_vary *v, int k)
{
    if (v->n == 1) return v->a;
    double t = (double)k / (double)(v->n - 1);
    if (k == v->n - 1) return v->b;
    if (v->kind == FA_SPEC_LOG) return exp(log(v->a) + t * (log(v->b) - log(v->a)));
    return v->a + t * (v->b - v->a);
}

/* ---------- the samples ---------- */

uint32_t fa_sweep_sample_seed(unsigned long seed, long index)
{
    /* splitmix64 of the pair: a new stream for every (seed, index) */
    uint64_t z = (uint64_t)seed * 0x9E3779B97F4A7C15ull + (uint64_t)index + 0x632BE59BD9B4E019ull;
    for (int r = 0; r < 2; r++) {
        z += 0x9E3779B97F4A7C15ull;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
    }
    uint32_t s = (uint32_t)(z ^ (z >> 32));
    return s ? s : 1u;
}

/* The shortest %g text that reads back as v. */
static void fa__fmt(char *buf, size_t len, double v)
{
    for (int p = 1; p <= 17; p++) {
        snprintf(buf, len, "%.*g", p, v);
        if (strtod(buf, NULL) == v) return;
    }
}

static const char *fa__put(fa_sweep_point *p, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
static const char *fa__put(fa_sweep_point *p, const char *fmt, ...)
{
    va_list ap;
    size_t room = sizeof p->text - p->used;
    char *at = p->text + p->used;
    va_start(ap, fmt);
    int n = vsnprintf(at, room, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= room) return NULL;
    p->used += (size_t)n + 1;
    return at;
}

/* The value text of key j of v for a number x (absolute) or factor f (relative). */
static const char *fa__value_text(fa_sweep_point *p, const fa_vary *v, int j, double x, int rel)
{
    const fa_key_value *kv = &v->nominal[j];
    char num[40];
    if (kv->kind == FA_KEYV_LIST || kv->kind == FA_KEYV_MATRIX) {
        /* each element scaled; rows joined by '|' */
        int cols = kv->list.rows > 0 ? kv->list.n / kv->list.rows : kv->list.n;
        char *start = p->text + p->used;
        size_t room = sizeof p->text - p->used, o = 0;
        for (int i = 0; i < kv->list.n; i++) {
            fa__fmt(num, sizeof num, kv->list.v[i] * x);
            int n = snprintf(start + o, room - o, "%s%s", i == 0 ? "" : (cols > 0 && i % cols == 0) ? "|" : " ", num);
            if (n < 0 || (size_t)n >= room - o) return NULL;
            o += (size_t)n;
        }
        p->used += o + 1;
        return start;
    }
    double val = rel ? kv->list.v[0] * x : x;
    if (kv->kind == FA_KEYV_INT) return fa__put(p, "%.0f", floor(val + 0.5));
    fa__fmt(num, sizeof num, val);
    return fa__put(p, "%s", num);
}

int fa_sweep_point_make(const fa_sweep *s, long index, fa_sweep_point *p, char *err, size_t errlen)
{
    gsl_rng *rng = NULL;
    p->index = index;
    p->seed = fa_sweep_sample_seed(s->seed, index);
    p->n_sets = 0;
    p->used = 0;
    /* the user's overrides, but for the keys varied: the sample's value replaces theirs (a key
     * given twice is refused by `run`), and a relative SPEC scales theirs */
    for (int i = 0; i < s->n_sets; i++) {
        int varied = 0;
        for (int k = 0; k < s->n_vary && !varied; k++)
            for (int j = 0; j < s->vary[k].n_keys && !varied; j++) {
                size_t ls = strlen(s->vary[k].section[j]), lk = strlen(s->vary[k].key[j]);
                const char *t = s->sets[i];
                varied = !strncmp(t, s->vary[k].section[j], ls) && t[ls] == '.' && !strncmp(t + ls + 1, s->vary[k].key[j], lk) &&
                         t[ls + 1 + lk] == '=';
            }
        if (!varied) p->sets[p->n_sets++] = s->sets[i];
    }
    long g = index % (s->grid > 0 ? s->grid : 1), stride = s->grid;
    for (int k = 0; k < s->n_vary; k++) {
        const fa_vary *v = &s->vary[k];
        int gk = fa_vary_grid_size(v), pt = 0;
        stride /= gk;
        if (!fa_vary_random(v)) pt = (int)((g / stride) % gk);
        double x = NAN;
        const char *verbatim = NULL;
        switch (v->kind) {
        case FA_SPEC_LIST:
            if (v->rel) x = v->factor[pt];
            else verbatim = v->values[pt];
            break;
        case FA_SPEC_LIN: case FA_SPEC_LOG: x = fa__range_value(v, pt); break;
        case FA_SPEC_UNIFORM: case FA_SPEC_NORMAL:
            if (!rng) {
                rng = gsl_rng_alloc(gsl_rng_mt19937);
                if (!rng) { snprintf(err, errlen, "sweep: error: out of memory"); return -1; }
                gsl_rng_set(rng, p->seed);
            }
            x = v->kind == FA_SPEC_UNIFORM ? v->a + (v->b - v->a) * gsl_rng_uniform(rng) : v->a + gsl_ran_gaussian(rng, v->b);
            break;
        }
        char num[40];
        if (verbatim) {
            double d;
            p->value[k] = fa_number_parse(verbatim, &d, NULL, 0) == 0 ? d : NAN;
            p->column[k] = verbatim;
        } else {
            p->value[k] = x;
            fa__fmt(num, sizeof num, x);
            if (v->nominal[0].kind == FA_KEYV_INT && !v->rel) snprintf(num, sizeof num, "%.0f", floor(x + 0.5));
            p->column[k] = fa__put(p, "%s", num);
            if (!p->column[k]) goto full;
        }
        for (int j = 0; j < v->n_keys; j++) {
            const char *val = verbatim ? verbatim : fa__value_text(p, v, j, x, v->rel);
            if (!val) goto full;
            const char *set = fa__put(p, "%s.%s=%s", v->section[j], v->key[j], val);
            if (!set) goto full;
            p->sets[p->n_sets++] = set;
        }
    }
    if (s->seed_sensors) {
        const char *set = fa__put(p, "sensors.seed=%lu", (unsigned long)p->seed);
        if (!set) goto full;
        p->sets[p->n_sets++] = set;
    }
    gsl_rng_free(rng);
    return 0;
full:
    gsl_rng_free(rng);
    snprintf(err, errlen, "sweep: error: the --set texts of sample %ld exceed %d characters", index, FA_SWEEP_POINT_TEXT);
    return -1;
}

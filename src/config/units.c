/* SPDX-License-Identifier: GPL-3.0-or-later */
/* units.c - see units.h */
#include "config/units.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

typedef struct {
    const char *name;
    double scale;
    int dim[FA_UNIT_DIMS];   /* kg m s A rad */
    int prefixable;
} fa_named_unit;

static const fa_named_unit fa_units[] = {
    {"1", 1.0, {0, 0, 0, 0, 0}, 0},
    {"rad", 1.0, {0, 0, 0, 0, 1}, 1},
    {"deg", M_PI / 180.0, {0, 0, 0, 0, 1}, 0},
    {"°", M_PI / 180.0, {0, 0, 0, 0, 1}, 0},
    {"rev", 2.0 * M_PI, {0, 0, 0, 0, 1}, 0},
    {"turn", 2.0 * M_PI, {0, 0, 0, 0, 1}, 0},
    {"s", 1.0, {0, 0, 1, 0, 0}, 1},
    {"min", 60.0, {0, 0, 1, 0, 0}, 0},
    {"Hz", 1.0, {0, 0, -1, 0, 0}, 1},
    {"rpm", 2.0 * M_PI / 60.0, {0, 0, -1, 0, 1}, 0},
    {"A", 1.0, {0, 0, 0, 1, 0}, 1},
    {"N", 1.0, {1, 1, -2, 0, 0}, 1},
    {"m", 1.0, {0, 1, 0, 0, 0}, 1},
    {"g", 1e-3, {1, 0, 0, 0, 0}, 1},
    {"in", 0.0254, {0, 1, 0, 0, 0}, 0},
    {"lbf", 4.4482216152605, {1, 1, -2, 0, 0}, 0},
    {"lb", 0.45359237, {1, 0, 0, 0, 0}, 0},
    {"counts", 1.0, {0, 0, 0, 0, 0}, 0},
    {"bit", 1.0, {0, 0, 0, 0, 0}, 0},
};

static const struct {
    const char *p;
    double f;
} fa_prefixes[] = {{"k", 1e3}, {"c", 1e-2}, {"m", 1e-3}, {"u", 1e-6}, {"µ", 1e-6}, {"n", 1e-9}};

static int fa__lookup(const char *name, size_t len, double *scale, int *dim)
{
    for (size_t k = 0; k < sizeof fa_units / sizeof fa_units[0]; k++)
        if (strlen(fa_units[k].name) == len && !strncmp(fa_units[k].name, name, len)) {
            *scale = fa_units[k].scale;
            memcpy(dim, fa_units[k].dim, sizeof fa_units[k].dim);
            return 0;
        }
    for (size_t q = 0; q < sizeof fa_prefixes / sizeof fa_prefixes[0]; q++) {
        size_t pl = strlen(fa_prefixes[q].p);
        if (len <= pl || strncmp(name, fa_prefixes[q].p, pl)) continue;
        for (size_t k = 0; k < sizeof fa_units / sizeof fa_units[0]; k++)
            if (fa_units[k].prefixable && strlen(fa_units[k].name) == len - pl && !strncmp(fa_units[k].name, name + pl, len - pl)) {
                *scale = fa_prefixes[q].f * fa_units[k].scale;
                memcpy(dim, fa_units[k].dim, sizeof fa_units[k].dim);
                return 0;
            }
    }
    return -1;
}

/* superscript digits and minus (UTF-8) */
static int fa__superscript(const char *s, int *digit, int *minus)
{
    static const char *const sup[] = {"⁰", "¹", "²", "³", "⁴", "⁵", "⁶", "⁷", "⁸", "⁹"};
    *minus = 0;
    if (!strncmp(s, "⁻", strlen("⁻"))) { *minus = 1; return (int)strlen("⁻"); }
    for (int d = 0; d < 10; d++)
        if (!strncmp(s, sup[d], strlen(sup[d]))) { *digit = d; return (int)strlen(sup[d]); }
    return 0;
}

int fa_unit_parse(const char *text, fa_unit *u, char *why, size_t whylen)
{
    const char *s = text;
    int sign = 1;
    u->scale = 1.0;
    memset(u->dim, 0, sizeof u->dim);
    if (!*s) { snprintf(why, whylen, "empty unit"); return -1; }
    for (;;) {
        size_t len = 0;
        double sc;
        int dim[FA_UNIT_DIMS], e = 1;
        while (s[len] && !strchr("*/^ \t", s[len]) && strncmp(s + len, "·", strlen("·"))) {
            int dg, mn;
            if (fa__superscript(s + len, &dg, &mn)) break;
            len++;
        }
        if (len == 0) { snprintf(why, whylen, "'%s' is not a unit", text); return -1; }
        if (fa__lookup(s, len, &sc, dim)) { snprintf(why, whylen, "unknown unit '%.*s'", (int)len, s); return -1; }
        s += len;
        /* exponent */
        if (*s == '^') {
            int neg = 0, v = 0, nd = 0;
            s++;
            if (*s == '-') { neg = 1; s++; }
            while (*s >= '0' && *s <= '9' && nd < 2) { v = 10 * v + (*s - '0'); s++; nd++; }
            if (!nd) { snprintf(why, whylen, "'%s': '^' needs an integer power", text); return -1; }
            e = neg ? -v : v;
        } else {
            int dg = 0, mn = 0, k, neg = 0, v = 0, nd = 0;
            while ((k = fa__superscript(s, &dg, &mn)) > 0) {
                if (mn) { if (nd || neg) break; neg = 1; }
                else { v = 10 * v + dg; nd++; }
                s += k;
            }
            if (neg && !nd) { snprintf(why, whylen, "'%s': '⁻' needs a power", text); return -1; }
            if (nd) e = neg ? -v : v;
        }
        u->scale *= pow(sc, sign * e);
        for (int d = 0; d < FA_UNIT_DIMS; d++) u->dim[d] += sign * e * dim[d];
        if (!*s) return 0;
        if (*s == '*') { sign = 1; s++; }
        else if (*s == '/') { sign = -1; s++; }
        else if (!strncmp(s, "·", strlen("·"))) { sign = 1; s += strlen("·"); }
        else { snprintf(why, whylen, "'%s' is not a unit (join units with * or /, no spaces)", text); return -1; }
    }
}

int fa_unit_same_dim(const fa_unit *a, const fa_unit *b)
{
    return !memcmp(a->dim, b->dim, sizeof a->dim);
}

static const struct {
    int dim[FA_UNIT_DIMS];
    const char *name, *examples;
} fa_families[] = {
    {{0, 0, 0, 0, 0}, "dimensionless", ""},
    {{0, 0, 0, 0, 1}, "angle", "rad, mrad, deg, rev"},
    {{0, 0, 1, 0, 0}, "time", "s, ms, us, min"},
    {{0, 0, -1, 0, 0}, "rate", "1/s, Hz"},
    {{0, 0, 0, 1, 0}, "current", "A, mA"},
    {{1, 2, -2, 0, 0}, "torque", "N*m, mN*m, lbf*in"},
    {{0, 1, 0, 0, 0}, "length", "m, mm, cm, in"},
    {{1, 0, 0, 0, 0}, "mass", "kg, g, lb"},
    {{0, 0, -1, 0, 1}, "angular velocity", "rad/s, deg/s, rpm"},
    {{0, 0, -2, 0, 1}, "angular acceleration", "rad/s^2, mrad/s^2, deg/s^2"},
    {{0, 0, -4, 0, 1}, "angle / time⁴", "rad/s^4, mrad/s^4"},
    {{1, 2, 0, 0, 0}, "inertia", "kg*m^2, g*cm^2"},
    {{1, 2, -2, -1, 0}, "torque constant", "N*m/A, mN*m/A"},
    {{1, 2, -2, 0, -1}, "rotational stiffness", "N*m/rad, lbf*in/rad"},
    {{1, 2, -1, 0, -1}, "rotational damping", "N*m*s/rad"},
    {{1, 3, -2, 0, 0}, "bending stiffness", "N*m^2"},
    {{0, 0, 0, 1, -1}, "current per angle", "A/rad, mA/mrad"},
    {{0, 0, 0, 0, -1}, "per angle", "counts/rev, 1/rad"},
};

void fa_unit_family(const fa_unit *u, char *buf, size_t len)
{
    static const char *const base[] = {"kg", "m", "s", "A", "rad"};
    size_t k = 0;
    for (size_t f = 0; f < sizeof fa_families / sizeof fa_families[0]; f++)
        if (!memcmp(fa_families[f].dim, u->dim, sizeof u->dim)) { snprintf(buf, len, "%s", fa_families[f].name); return; }
    buf[0] = '\0';
    for (int d = 0; d < FA_UNIT_DIMS && k < len; d++) {
        if (!u->dim[d]) continue;
        k += (size_t)snprintf(buf + k, len - k, "%s%s", k ? "*" : "", base[d]);
        if (u->dim[d] != 1 && k < len) k += (size_t)snprintf(buf + k, len - k, "^%d", u->dim[d]);
    }
}

const char *fa_unit_examples(const fa_unit *u)
{
    for (size_t f = 0; f < sizeof fa_families / sizeof fa_families[0]; f++)
        if (!memcmp(fa_families[f].dim, u->dim, sizeof u->dim)) return fa_families[f].examples;
    return "";
}

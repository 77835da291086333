/* SPDX-License-Identifier: GPL-3.0-or-later */
/* units.h - units in config values: `30 deg`, `200 mrad`, `3 ms`, `0.8 N*m`, `6 A`.
 *
 * A unit is a product of named units with SI prefixes and integer powers, joined by `*`,
 * `·` or `/` (which divides by the next factor): `N*m/rad`, `kg·m²`, `rad/s^2`, `mrad/s²`.
 * It reduces to a scale and the powers of five base dimensions (kg, m, s, A, rad; the
 * radian counts as a dimension, so an angle is never taken for a number).  A key's unit
 * family is the dimension of the unit the key table gives for it; a value's unit must
 * have the same dimension, and the value is converted to the key's unit. */
#ifndef FLEXARM_UNITS_H
#define FLEXARM_UNITS_H

#include <stddef.h>

#define FA_UNIT_DIMS 5   /* kg, m, s, A, rad */

typedef struct {
    double scale;              /* value in SI base units per unit */
    int dim[FA_UNIT_DIMS];
} fa_unit;

/* 0, or -1 with the reason in why. */
int fa_unit_parse(const char *text, fa_unit *u, char *why, size_t whylen);
int fa_unit_same_dim(const fa_unit *a, const fa_unit *b);
/* The family's name ("time", "angle", "torque", ...) or the dimension written in base units. */
void fa_unit_family(const fa_unit *u, char *buf, size_t len);
/* A few units of the family for the documentation ("s, ms, µs, min"), or "" when none is listed. */
const char *fa_unit_examples(const fa_unit *u);

#endif

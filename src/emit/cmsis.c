/* SPDX-License-Identifier: GPL-3.0-or-later */
/* cmsis.c - the run's SOS cascades in CMSIS-DSP arm_biquad_cascade_df2T_f32 order and sign
 * (emit.h; convention in include/flexarm/filter.h).  The feedforward blocks are state-space
 * realisations (include/flexarm/feedforward.h), not cascades, and are not repeated here. */
#include <stdio.h>
#include <string.h>

#include "emit/emit.h"

/* a float literal: 1 -> 1.0f, 1e-05 -> 1e-05f */
static void fa__flit(FILE *f, double x, const char *sep)
{
    char buf[40];
    snprintf(buf, sizeof buf, "%.9g", x == 0.0 ? 0.0 : x);
    fprintf(f, "%s%sf%s", buf, strpbrk(buf, ".e") ? "" : ".0", sep);
}

/* flexarm: y = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2; CMSIS: ... + a1 y1 + a2 y2, so the
 * stored a's change sign.  A cascade without sections is one pass-through stage. */
static void fa__cmsis_one(FILE *f, const char *name, const char *what, const fa_sos_coeffs *c)
{
    int n = c->n_sections > 0 ? c->n_sections : 1;
    fprintf(f, "/* %s */\n#define FLEXARM_CMSIS_%s_STAGES %d\n", what, name, n);
    fprintf(f, "static const float flexarm_cmsis_");
    for (const char *p = name; *p; p++) fputc(*p >= 'A' && *p <= 'Z' ? *p - 'A' + 'a' : *p, f);
    fprintf(f, "[5 * %d] = {\n", n);
    for (int k = 0; k < n; k++) {
        double g = k == 0 ? (double)c->gain : 1.0;
        double b0 = 1.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;
        if (c->n_sections > 0) {
            const fa_biquad_coeffs *q = &c->sec[k];
            b0 = q->b0; b1 = q->b1; b2 = q->b2; a1 = q->a1; a2 = q->a2;
        }
        fprintf(f, "    ");
        fa__flit(f, g * b0, ", ");
        fa__flit(f, g * b1, ", ");
        fa__flit(f, g * b2, ", ");
        fa__flit(f, -a1, ", ");
        fa__flit(f, -a2, k + 1 < n ? ",\n" : "\n");
    }
    fprintf(f, "};\n\n");
}

int fa_controllers_emit_cmsis(const fa_controllers *ctl, FILE *f)
{
    const fa_outer_coeffs *o = &ctl->outer;
    fprintf(f, "/* ---- CMSIS-DSP (flexarm-run design --emit-header FILE --cmsis) ----\n"
               " * Each SOS cascade above again, for arm_biquad_cascade_df2T_init_f32(&S, STAGES, coeffs, state)\n"
               " * with float state[2 * STAGES]: per stage {b0, b1, b2, -a1, -a2} (CMSIS adds +a1 y[n-1],\n"
               " * flexarm's fa_biquad_coeffs hold the MATLAB/SciPy a1 of 1 + a1 z^-1 + a2 z^-2), and the\n"
               " * cascade gain folded into the first stage's b0, b1, b2. */\n\n");
    fa__cmsis_one(f, "INNER_A", "inner loop a(z) [A/rad]", &ctl->inner.a);
    fa__cmsis_one(f, "INNER_B", "inner loop b(z)", &ctl->inner.b);
    if (o->scheme == 1 && o->scheme1.kind == FA_R_SOS) fa__cmsis_one(f, "SCHEME1_R", "scheme 1 R(z) [rad/rad]", &o->scheme1.r);
    if (o->scheme == 2) fa__cmsis_one(f, "SCHEME2_LOOP", "scheme 2 C(z) R2(z) [rad/rad]", &o->scheme2.loop);
    return ferror(f) ? -1 : 0;
}

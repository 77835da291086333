/* SPDX-License-Identifier: GPL-3.0-or-later */
/* breaks.c - see breaks.h. */
#include "analysis/breaks.h"

#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "design/design.h"

/* the analysis's grid (analysis.c): 400 points from 0.02 x the first mode to Nyquist */
#define FA__NW 400

static void fa__curve(const fa_loop_ss *ss, double w1, fa_an_margins *m)
{
    double w[FA__NW];
    double complex L[FA__NW];
    double lo = 0.02 * w1, hi = M_PI / ss->T * 0.999;
    fa_loop_freq fr;
    int have = fa_loop_freq_ss(&fr, ss) == 0;   /* else a complex LU per point */
    for (int k = 0; k < FA__NW; k++) {
        w[k] = lo * pow(hi / lo, (double)k / (FA__NW - 1));
        if (have ? fa_an_loop_gain_fr(&fr, w[k], &L[k]) : fa_an_loop_gain(ss, w[k], &L[k])) L[k] = NAN;
    }
    if (have) fa_loop_freq_free(&fr);
    fa_an_margins_from_curve(w, L, FA__NW, m);
}

int fa_breaks_compute(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, fa_breaks *b, char *err,
                      size_t errlen)
{
    memset(b, 0, sizeof *b);
    fa_loop_model *m = malloc(sizeof *m);
    fa_loop_ss *ss = malloc(sizeof *ss);
    fa_design *d = malloc(sizeof *d);
    int rc = -1;
    if (!m || !ss || !d) { snprintf(err, errlen, "margins: out of memory"); goto out; }
    if (fa_loop_model_build(c, arm, ctl, m, err, errlen)) goto out;
    memcpy(b->whole, m->margins, sizeof b->whole);
    b->has_outer = m->has_outer;
    b->T_inner = m->T_inner;
    b->T_outer = m->T_outer;
    b->rho_inner = m->rho_inner;
    double w1 = 1.0;
    if (fa_config_design(c, arm, d, err, errlen) == 0 && d->n_modes > 0) w1 = d->omega[0];
    if (m->has_outer && fa_loop_model_cut(c, arm, ctl, FA_BREAK_CURRENT, 1, ss, err, errlen) == 0) {
        fa__curve(ss, w1, &b->alone);
        b->has_alone = 1;
    }
    if (m->has_outer && fa_loop_model_cut(c, arm, ctl, FA_BREAK_THETA_MR, 0, ss, err, errlen) == 0) {
        fa__curve(ss, w1, &b->theta_curve);
        b->has_theta_curve = 1;
    }
    rc = 0;
out:
    free(m);
    free(ss);
    free(d);
    return rc;
}

static void fa__model_line(FILE *f, const fa_loop_margins *g)
{
    fprintf(f, "gain ×%.4g (%+.2f dB) up", g->gm_up, isfinite(g->gm_up) ? 20.0 * log10(g->gm_up) : INFINITY);
    if (g->gm_down > 0.0) fprintf(f, ", ×%.4g (%+.2f dB) down", g->gm_down, 20.0 * log10(g->gm_down));
    else fprintf(f, ", none down to ×0.001");
    fprintf(f, "; phase %.1f°; peak sensitivity %.3g (%.2f dB) at %.4g rad/s\n", g->pm_deg, g->ms, 20.0 * log10(g->ms),
            g->ms_omega);
}

static void fa__curve_line(FILE *f, const fa_an_margins *m)
{
    if (isfinite(m->gm_db)) fprintf(f, "gain %+.2f dB at %.4g rad/s", m->gm_db, m->gm_omega);
    else fprintf(f, "no phase crossover");
    if (isfinite(m->pm_deg)) fprintf(f, "; phase %.1f° at %.4g rad/s\n", m->pm_deg, m->pm_omega);
    else fprintf(f, "; no gain crossover\n");
}

void fa_breaks_print(FILE *f, const fa_breaks *b)
{
    fprintf(f, "Margins at the loop's breaks (docs/analysis.md, \"Loop breaks\"):\n");
    if (b->whole[FA_BREAK_CURRENT].valid) {
        fprintf(f, "  %s (the current command, the outer loop closed; loop model, %g ms):\n    ",
                FA_BREAK_NAME_CURRENT_WHOLE, 1e3 * b->T_outer);
        fa__model_line(f, &b->whole[FA_BREAK_CURRENT]);
    }
    if (b->has_alone) {
        fprintf(f, "  %s (the current command, θmr held; Bode curve, %g ms%s):\n    ", FA_BREAK_NAME_CURRENT_ALONE,
                1e3 * b->T_inner, b->rho_inner >= 1.0 ? "; unstable alone: the outer loop stabilises it" : "");
        fa__curve_line(f, &b->alone);
    }
    if (b->whole[FA_BREAK_THETA_MR].valid) {
        fprintf(f, "  %s (θmr, the real inner loop inside; loop model, %g ms):\n    ", FA_BREAK_NAME_THETA_MR,
                1e3 * b->T_outer);
        fa__model_line(f, &b->whole[FA_BREAK_THETA_MR]);
        if (b->has_theta_curve) {
            fprintf(f, "    from its Bode curve: ");
            fa__curve_line(f, &b->theta_curve);
        }
    }
}

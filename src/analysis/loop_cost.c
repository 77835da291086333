/* SPDX-License-Identifier: GPL-3.0-or-later */
/* loop_cost.c - the closed loop's linear model as the cost of feedforward = inner_aware's
 * f(z) (fa_loop_model_inner_ff_loop, for fa_controllers_design; see loop_model.h). */
#include "analysis/loop_model.h"

#include <stdlib.h>
#include <string.h>

/* The tracking error's ISE for an inner-loop correction u (added to θmr like δ1) with the
 * reference θnr, through the closed loop's linear model; both from rest. */
typedef struct {
    fa_loop_ss *ss;
    const double *thnr;
    int n;
    int minus_ref;             /* scheme 2: θmr = θn + (ĝ_n P_p - θnr) + C R2 (θnr - θn) */
    int ratio;                 /* design_on = real: the current through the loop (Ci, Di) */
    const double *Ci, *Di;
} fa__ia_ctx;

static double fa__ia_loop_ise(void *ctx, const double *u, int n)
{
    const fa__ia_ctx *q = ctx;
    const fa_loop_ss *ss = q->ss;
    int nz = ss->nz, nu = ss->nu;
    double z[FA_LOOP_MAX_STATE] = {0}, zn[FA_LOOP_MAX_STATE], ise = 0.0;
    for (int k = 0; k < n && k < q->n; k++) {
        double r = q->thnr[k] - q->thnr[0], tip = 0.0;
        for (int i = 0; i < nz; i++) tip += ss->C[FA_LOUT_TIP * nz + i] * z[i];
        ise += (r - tip) * (r - tip);
        if (!(ise < 1e200)) return INFINITY;   /* a diverging model: no need to run it out */
        for (int i = 0; i < nz; i++) {
            double a = ss->B[i * nu + FA_LIN_REF] * r + ss->B[i * nu + FA_LIN_MOTOR_DIST] * (u[k] - (q->minus_ref ? r : 0.0));
            for (int j = 0; j < nz; j++) a += ss->A[i * nz + j] * z[j];
            zn[i] = a;
        }
        memcpy(z, zn, (size_t)nz * sizeof *z);
    }
    return ise * ss->T;
}

/* The same error sequence, e[k] = θnr − tip (fa_inner_ff_problem.loop_err) */
static void fa__ia_loop_err(void *ctx, const double *u, double *e, int n)
{
    const fa__ia_ctx *q = ctx;
    const fa_loop_ss *ss = q->ss;
    int nz = ss->nz, nu = ss->nu;
    double z[FA_LOOP_MAX_STATE] = {0}, zn[FA_LOOP_MAX_STATE];
    for (int k = 0; k < n; k++) {
        double r = k < q->n ? q->thnr[k] - q->thnr[0] : 0.0, tip = 0.0;
        for (int i = 0; i < nz; i++) tip += ss->C[FA_LOUT_TIP * nz + i] * z[i];
        e[k] = r - tip;
        for (int i = 0; i < nz; i++) {
            double a = ss->B[i * nu + FA_LIN_REF] * r + ss->B[i * nu + FA_LIN_MOTOR_DIST] * (u[k] - (q->minus_ref ? r : 0.0));
            for (int j = 0; j < nz; j++) a += ss->A[i * nz + j] * z[j];
            zn[i] = a;
        }
        memcpy(z, zn, (size_t)nz * sizeof *z);
    }
}

/* The current commanded in every inner period, cur[k ratio + j] (fa_inner_ff_problem.loop_cur) */
static void fa__ia_loop_cur(void *ctx, const double *u, double *cur, int n)
{
    const fa__ia_ctx *q = ctx;
    const fa_loop_ss *ss = q->ss;
    int nz = ss->nz, nu = ss->nu, r = q->ratio;
    double z[FA_LOOP_MAX_STATE] = {0}, zn[FA_LOOP_MAX_STATE];
    for (int k = 0; k < n; k++) {
        double ref = k < q->n ? q->thnr[k] - q->thnr[0] : 0.0, md = u[k] - (q->minus_ref ? ref : 0.0);
        for (int j = 0; j < r; j++) {
            double a = q->Di[j * FA_LIN_N_IN + FA_LIN_REF] * ref + q->Di[j * FA_LIN_N_IN + FA_LIN_MOTOR_DIST] * md;
            for (int i = 0; i < nz; i++) a += q->Ci[j * nz + i] * z[i];
            cur[k * r + j] = a;
        }
        for (int i = 0; i < nz; i++) {
            double a = ss->B[i * nu + FA_LIN_REF] * ref + ss->B[i * nu + FA_LIN_MOTOR_DIST] * md;
            for (int j = 0; j < nz; j++) a += ss->A[i * nz + j] * z[j];
            zn[i] = a;
        }
        memcpy(z, zn, (size_t)nz * sizeof *z);
    }
}

void *fa_loop_model_inner_ff_loop(const fa_config *c, const fa_controllers *ctl, const double *thnr, int n,
                                  fa_inner_ff_problem *pr)
{
    struct {
        fa__ia_ctx lc;
        fa_loop_ss ss;
        double Ci[FA_LOOP_MAX_STATE * FA_LOOP_MAX_STATE], Di[FA_LOOP_MAX_STATE * FA_LIN_N_IN];
    } *q;
    fa_arm arm;
    fa_config_arm(c, &arm);
    /* scheme 3's model takes the rigid shape as every mass's reference, not Υ θnr: there
     * the feedforward's own error (1 - U) θnr is the cost */
    q = ctl->outer.scheme != 3 ? malloc(sizeof *q) : NULL;
    if (!q) return NULL;
    q->lc.ss = &q->ss;
    q->lc.thnr = thnr;
    q->lc.n = n;
    q->lc.minus_ref = ctl->outer.scheme2_ff_minus_ref;
    q->lc.ratio = ctl->outer_ratio > 0 ? ctl->outer_ratio : 1;
    q->lc.Ci = q->Ci;
    q->lc.Di = q->Di;
    char e2[256];
    /* designed on the loop as it runs (design_on = real): the current bound through it too */
    int real = c->design_on == FA_DESIGN_ON_REAL && ctl->real_method != 0;
    if ((real ? fa_loop_model_closed_io_current(c, &arm, ctl, &q->ss, q->Ci, q->Di, e2, sizeof e2)
              : fa_loop_model_closed_io(c, &arm, ctl, 0, &q->ss, e2, sizeof e2)) == 0) {
        pr->loop_ise = fa__ia_loop_ise;
        pr->loop_err = fa__ia_loop_err;
        pr->loop_ctx = &q->lc;
        if (real) pr->loop_cur = fa__ia_loop_cur;
    }
    return q;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sizing.c - moves sized by simulating the whole designed loop (see sizing.h, docs/model.md). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/loop_model.h"
#include "run/run.h"
#include "run/verdict.h"
#include "sim/sim.h"

#define FA_SIZING_REL_TOL 1e-3   /* bisection stops when hi / lo < 1 + this */
#define FA_SIZING_MAX_STEPS 24   /* doublings / halvings from the eq. 52 guess */

/* The horizon after the move: a period of the slowest mode (its first overshoot after the stop
 * comes within half of one) and 0.1 s. */
static double fa__settle(const fa_design *d)
{
    double w = d->n_modes > 0 && d->omega[0] > 0.0 ? d->omega[0] : 1.0;
    return 2.0 * M_PI / w + 0.1;
}

/* Simulate ctl's move to t_end + settle on the plant the controllers were designed for: the
 * configured arm without the experiment's deliberate mismatches (payload_scale / tip_mass,
 * [friction] viscous), without its disturbances and without sensor noise (neither is part of
 * the move; the noise's peaks would bound every move alike).
 * Returns 0 when the run completed, 1 when it failed (diverged), -1 on an error. */
static int fa__simulate(const fa_config *c, const fa_arm *arm, const fa_design *d, const fa_controllers *ctl,
                        fa_sizing *out, char *err, size_t errlen)
{
    fa_config *cc = malloc(sizeof *cc);
    fa_controllers *cl = malloc(sizeof *cl);
    fa_sim sim;
    fa_sim_opts so;
    fa_metrics m;
    char why[512];
    int rc;
    if (!cc || !cl) { free(cc); free(cl); snprintf(err, errlen, "error: out of memory"); return -1; }
    *cc = *c;
    *cl = *ctl;
    /* the move and its settling only: a long hold after it adds nothing to the move's peaks
     * but its simulation time, for every candidate */
    cc->sim_duration = ctl->traj_t0 + fa_controllers_trajectory_duration(ctl) + fa__settle(d);
    cc->motor_disturbance = cc->tip_disturbance = 0.0;
    cl->motor_disturbance = 0.0;
    if (!ctl->payload_retuned) cc->payload_scale = 1.0;   /* retuned: the feedforward is for that payload */
    cc->stiffness_scale = 1.0;
    cc->tip_noise_std = 0.0;
    fa_arm nominal = *arm;
    nominal.friction.viscous = 0.0;
    fa_config_sim_opts(cc, &so);
    if (fa_sim_init(&sim, &nominal, &so, why, sizeof why)) {
        snprintf(err, errlen, "%s: error: sizing simulation: %s", c->path, why);
        free(cc); free(cl);
        return -1;
    }
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {NULL, 1, 1, 0, NULL, NULL};
    rc = fa_run(cc, cl, &io, &ro, &m, why, sizeof why);
    fa_sim_free(&sim);
    out->predicted = 1;
    out->peak_deflection = rc ? HUGE_VAL : m.max_deflection;
    out->peak_current = m.peak_current;
    out->sim_duration = cc->sim_duration;
    free(cc);
    free(cl);
    return rc ? 1 : 0;
}

static double fa__i_limit(const fa_config *c)
{
    return c->inner_current_limit < c->motor_current_limit ? c->inner_current_limit : c->motor_current_limit;
}

int fa_sizing_predict(const fa_config *c, const fa_arm *arm, const fa_design *d, fa_controllers *ctl, char *err,
                      size_t errlen)
{
    if (c->exp_kind != FA_EXP_TIP_TRAJECTORY) return 0;
    ctl->sizing.i_limit = fa__i_limit(c);
    return fa__simulate(c, arm, d, ctl, &ctl->sizing, err, errlen) < 0 ? -1 : 0;
}

/* 1: within the limits, 0: not, -1: error.  *why: 1 deflection, 2 current. */
static int fa__feasible(const fa_config *c, const fa_arm *arm, const fa_design *d, const fa_design *dff,
                        fa_controllers *ctl, double acc, double ratio, fa_sizing *s, int *why, char *err, size_t errlen)
{
    if (fa_controllers_resize(c, dff, ctl, acc, acc * ratio))
        return fa_config_error_at(c, "trajectory", "sizing", err, errlen, "[trajectory] sizing: invalid move at "
                                  "acceleration %g rad/s^2", acc), -1;
    if (ctl->inner_ff_mode == 2) {   /* f(z) designed for this move */
        s->ff_designs++;
        s->ff_iter += ctl->inner_ff.minimiser_iter;
    }
    int r = fa__simulate(c, arm, d, ctl, s, err, errlen);
    if (r < 0) return -1;
    s->evaluations++;
    *why = 0;
    if (r || !(s->peak_deflection <= s->defl_limit)) *why = 1;
    else if (!(s->peak_current < FA_VERDICT_SAT_LEVEL * s->i_limit)) *why = 2;
    return *why == 0;
}

/* A candidate within the limits in mode 2: later candidates start from its f(z); *anchor keeps
 * what its own started from */
static void fa__took(fa_controllers *ctl, fa_ztf *anchor)
{
    if (ctl->inner_ff_mode != 2) return;
    *anchor = ctl->inner_ff_warm;
    ctl->inner_ff_warm = ctl->inner_ff.f;
}

/* One search from a_0: up (or down) by the factor step until a move crosses a limit (gallop:
 * the step's excess over 1 doubles after each move, up to a factor 2), then a bisection to
 * FA_SIZING_REL_TOL.  1: *lo is the largest move within the limits found (best its
 * simulation), 0: none down to step^-24 a_0 (*late: the search stopped at a move that would end
 * after the simulation), -1: error.  *why_hi: what the smallest move beyond *lo exceeds. */
static int fa__search(const fa_config *c, const fa_arm *arm, const fa_design *d, const fa_design *dff,
                      fa_controllers *ctl, double a_0, double step, int gallop, double ratio, fa_sizing *s,
                      fa_sizing *best, double *lo_out, int *why_hi, int *late, char *err, size_t errlen)
{
    double lo, hi;
    int why = 0, f, k;
    fa_ztf anchor = ctl->inner_ff_warm;   /* mode 2: what the best candidate's f(z) started from */
    *late = 0;
    f = fa__feasible(c, arm, d, dff, ctl, a_0, ratio, s, &why, err, errlen);
    if (f < 0) return -1;
    *best = *s;
    if (f) fa__took(ctl, &anchor);
    if (f) {
        lo = a_0;
        hi = step * a_0;
        for (k = 0; k < FA_SIZING_MAX_STEPS; k++) {
            f = fa__feasible(c, arm, d, dff, ctl, hi, ratio, s, &why, err, errlen);
            if (f < 0) return -1;
            if (!f) { *why_hi = why; break; }
            *best = *s;
            fa__took(ctl, &anchor);
            lo = hi;
            if (gallop) step = fmin(2.0, 2.0 * step - 1.0);
            hi *= step;
        }
        if (f) hi = lo;   /* nothing bounds it within step^24 x a_0: keep the largest tried */
    } else {
        *why_hi = why;
        hi = a_0;
        lo = a_0 / step;
        for (k = 0; k < FA_SIZING_MAX_STEPS; k++) {
            /* a gentler move only ends later: once it ends after the simulation, no move that fits
             * is within the limits (and each candidate would be simulated for longer).  The move
             * alone is set for that check: its feedforward is not designed for it */
            if (fa_controllers_set_move(ctl, lo, lo * ratio) == FA_OK &&
                ctl->traj_t0 + fa_controllers_trajectory_duration(ctl) > c->sim_duration) {
                *late = 1;
                break;
            }
            f = fa__feasible(c, arm, d, dff, ctl, lo, ratio, s, &why, err, errlen);
            if (f < 0) return -1;
            if (f) { *best = *s; fa__took(ctl, &anchor); break; }
            *why_hi = why;
            hi = lo;
            if (gallop) step = fmin(2.0, 2.0 * step - 1.0);
            lo /= step;
        }
        if (!f) { *lo_out = lo; ctl->inner_ff_warm = anchor; return 0; }
    }
    /* geometric bisection: about 30 halvings from step^24 apart; the bound holds for any lo, hi */
    for (int it = 0; it < 200 && hi > lo * (1.0 + FA_SIZING_REL_TOL); it++) {
        double mid = sqrt(lo * hi);
        f = fa__feasible(c, arm, d, dff, ctl, mid, ratio, s, &why, err, errlen);
        if (f < 0) return -1;
        if (f) { lo = mid; *best = *s; fa__took(ctl, &anchor); }
        else { hi = mid; *why_hi = why; }
    }
    *lo_out = lo;
    ctl->inner_ff_warm = anchor;   /* resizing to *lo_out in mode 2 gives the f(z) it was tried with */
    return 1;
}

int fa_sizing_closed_loop(const fa_config *c, const fa_arm *arm, const fa_design *d, const fa_design *dff,
                          fa_controllers *ctl, char *err, size_t errlen)
{
    fa_sizing s, best;
    double a_g = ctl->acceleration, snap_g = ctl->acc_dd, ratio = 0.0, lo;
    int why_hi = 0, late = 0, r;
    /* feedforward = inner_aware: f(z) is held while the first search runs (fa_controllers_build
     * designed it on the guess move), then designed for each candidate of a narrow second
     * search (docs/model.md) */
    int ia = ctl->has_inner_ff && ctl->outer.use_inner_comp;
    memset(&s, 0, sizeof s);
    s.method = FA_SIZING_CLOSED_LOOP;
    s.defl_limit = fa_config_given(c, "trajectory", "max_deflection") ? c->traj_max_deflection : c->beam_max_deflection;
    s.i_limit = fa__i_limit(c);
    /* the eq. 52 guess as built (for a quasi-parabola its nominal plateau acceleration) */
    if (ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC) {
        a_g = d->qp_acc > 0.0 ? d->qp_acc : ctl->acceleration;
        ratio = snap_g / a_g;
    }
    s.acc_guess = a_g;
    s.snap_guess = ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? snap_g : 0.0;
    if (!(a_g > 0.0) || !isfinite(a_g))
        return fa_config_error_at(c, "trajectory", "sizing", err, errlen, "[trajectory] sizing = closed_loop: eq. 52 "
                                  "gives no first guess for this arm"), -1;
    ctl->inner_ff_mode = ia ? 1 : 0;
    s.acc_held = ia ? a_g : 0.0;
    r = fa__search(c, arm, d, dff, ctl, a_g, 2.0, 0, ratio, &s, &best, &lo, &why_hi, &late, err, errlen);
    ctl->inner_ff_mode = 0;
    if (r < 0) return -1;
    /* the limit that bounds every move, named by its key (and a value far from any physical one) */
    char lim[320], note[160];
    fa_config_extreme_note(c, "inner.* scheme.* motor.* beam.* coupling.* friction.* sensors.* experiment.*", note, sizeof note);
    if (why_hi == 2) {
        int inner = fa_config_given(c, "inner", "current_limit") && c->inner_current_limit < c->motor_current_limit;
        snprintf(lim, sizeof lim, "the current limit ([%s] current_limit = %g A)%s", inner ? "inner" : "motor",
                 inner ? c->inner_current_limit : c->motor_current_limit, note);
    } else
        snprintf(lim, sizeof lim, "the deflection limit (%g rad, [%s] max_deflection)%s", s.defl_limit,
                 fa_config_given(c, "trajectory", "max_deflection") ? "trajectory" : "beam", note);
    if (r == 0) {
        ctl->inner_ff_mode = ia ? 1 : 0;   /* the guess move with the f designed for it */
        fa_controllers_resize(c, dff, ctl, a_g, a_g * ratio);
        ctl->inner_ff_mode = 0;
        /* an unstable loop bounds no move: keep the guess, so that the loop model refuses it (or
         * it runs on purpose, [scheme] allow_unstable, and its verdict says what happened) */
        fa_loop_model *lm = malloc(sizeof *lm);
        char why_lm[512];
        int unstable = lm && fa_loop_model_build(c, arm, ctl, lm, why_lm, sizeof why_lm) == 0 && lm->rho >= 1.0;
        free(lm);
        if (unstable) {
            s.bound = -1;
            ctl->sizing = s;
            return 0;
        }
        if (late)
            return fa_config_error_at(c, "sim", "duration", err, errlen,
                                      "[trajectory] sizing = closed_loop: every move that ends by the end of the "
                                      "simulation ([sim] duration = %.4g s) exceeds %s; at %.3g rad/s^2 (%.3g x the "
                                      "eq. 52 guess) the move would end after it", c->sim_duration,
                                      lim, lo, lo / a_g), -1;
        return fa_config_error_at(c, "trajectory", "sizing", err, errlen,
                                  "[trajectory] sizing = closed_loop: no move within the limits down to %.3g "
                                  "rad/s^2 (%.3g x the eq. 52 guess): the loop exceeds %s even then; is it stable?",
                                  lo, lo / a_g, lim), -1;
    }
    if (ia) {
        /* the search again from the move found, in a narrow galloping bracket, each candidate
         * with f(z) designed on it: warm-started from the f(z) of the last candidate within the
         * limits (the guess's at first); the move kept is run with the f(z) it was tried with */
        double held = lo;
        s.acc_held = held;
        ctl->inner_ff_warm = ctl->inner_ff.f;
        ctl->inner_ff_mode = 2;
        r = fa__search(c, arm, d, dff, ctl, held, 1.02, 1, ratio, &s, &best, &lo, &why_hi, &late, err, errlen);
        if (r == 0)
            fa_config_error_at(c, "trajectory", "sizing", err, errlen, "[trajectory] sizing = closed_loop: with f(z) "
                               "designed for each move, no move within the limits down to %.3g rad/s^2 (with f(z) "
                               "held: %.4g rad/s^2)", lo, held);
        if (r == 1 && fa_controllers_resize(c, dff, ctl, lo, lo * ratio)) {
            fa_config_error_at(c, "trajectory", "sizing", err, errlen, "[trajectory] sizing: invalid move");
            r = -1;
        }
        ctl->inner_ff_mode = 0;
        if (r != 1) return -1;
        best.ff_designs = s.ff_designs;
        best.ff_iter = s.ff_iter;
        best.acc_held = s.acc_held;
        best.evaluations = s.evaluations;
        best.bound = why_hi;
        ctl->sizing = best;
        return 0;
    }
    best.evaluations = s.evaluations;
    best.bound = why_hi;
    if (fa_controllers_resize(c, dff, ctl, lo, lo * ratio))
        return fa_config_error_at(c, "trajectory", "sizing", err, errlen, "[trajectory] sizing: invalid move"), -1;
    ctl->sizing = best;
    return 0;
}

void fa_sizing_print(FILE *f, const fa_config *c, const fa_sizing *s)
{
    if (c->exp_kind != FA_EXP_TIP_TRAJECTORY) return;
    char ff[160] = "";
    if (s->ff_designs > 0)
        snprintf(ff, sizeof ff, ", f(z) held while searching from the guess to %.6g rad/s^2, then designed for each "
                 "of %d moves near it", s->acc_held, s->ff_designs);
    if (s->method == FA_SIZING_CLOSED_LOOP)
        fprintf(f, "  sized by simulating the closed loop: largest move with peak deflection <= %.4g mrad and current "
                   "< %.4g A (eq. 52 guess %.6g rad/s^2, %d simulations%s; %s)\n", 1e3 * s->defl_limit,
                FA_VERDICT_SAT_LEVEL * s->i_limit, s->acc_guess, s->evaluations, ff,
                s->bound == 1 ? "the deflection limits it" : s->bound == 2 ? "the current limits it"
                : s->bound < 0 ? "the loop is unstable, no move is within the limits: eq. 52's guess kept" : "nothing limits it");
    else if (s->method == FA_SIZING_FEEDFORWARD && s->defl_limit > 0.0)
        fprintf(f, "  sized by eq. 52: the feedforward alone deflects the beam by %.4g mrad\n", 1e3 * s->defl_limit);
    else fprintf(f, "  acceleration as given\n");
    if (s->predicted)
        fprintf(f, "  predicted by the simulated loop (to t = %.4g s): peak deflection %.4g mrad ([beam] max_deflection "
                   "%.4g mrad), peak current %.4g A (limit %.4g A)\n", s->sim_duration, 1e3 * s->peak_deflection,
                1e3 * c->beam_max_deflection, s->peak_current, s->i_limit);
}

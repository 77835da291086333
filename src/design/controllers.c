/* SPDX-License-Identifier: GPL-3.0-or-later */
/* controllers.c - every real-time coefficient struct of a run, designed from a config (see
 * controllers.h): inner loop, outer scheme, feedforward, tip reference filter, trajectory. */
#include "design/controllers.h"
#include "design/derived.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "design/schemes.h"
#include "model/discretize.h"

static int fa__build_inner(const fa_config *c, fa_inner_coeffs *in, char *err, size_t errlen)
{
    if (c->scheme_type == FA_SCHEME_STANDARD) {   /* no inner loop: the outer output is the current */
        const fa_real one[3] = {1, 0, 0}, none[2] = {0, 0};
        if (fa_inner_loop_init(in, one, none, one, none, c->motor_K) != FA_OK) {
            snprintf(err, errlen, "%s: error: [motor] K is invalid", c->path);
            return -1;
        }
        in->n_masses = c->beam_B.n;
        in->i_limit = c->inner_current_limit;
        in->direct = 1;
        return 0;
    }
    fa_real an[3] = {0, 0, 0}, ad[2] = {0, 0}, bn[3] = {0, 0, 0}, bd[2] = {0, 0};
    double a0 = c->inner_a_den.v[0], b0 = c->inner_b_den.v[0];
    for (int k = 0; k < c->inner_a.n; k++) an[k] = c->inner_a.v[k] / a0;
    for (int k = 1; k < c->inner_a_den.n; k++) ad[k - 1] = c->inner_a_den.v[k] / a0;
    for (int k = 0; k < c->inner_b.n; k++) bn[k] = c->inner_b.v[k] / b0;
    for (int k = 1; k < c->inner_b_den.n; k++) bd[k - 1] = c->inner_b_den.v[k] / b0;
    if (fa_inner_loop_init(in, an, ad, bn, bd, c->motor_K) != FA_OK) {
        snprintf(err, errlen, "%s: error: inner-loop controller a(z)/b(z) is invalid", c->path);
        return -1;
    }
    in->coulomb_pos_A = c->inner_coulomb_comp_pos;
    in->coulomb_neg_A = c->inner_coulomb_comp_neg;
    in->sign_limit = c->inner_sign_limit;
    in->decoupling = (fa_decoupling)c->inner_decoupling;
    in->c0 = c->inner_c0;
    in->n_masses = c->beam_B.n;
    for (int k = 0; k < c->beam_B.n; k++) in->H[k] = c->inner_H.v[k];
    in->h = c->inner_h;
    in->i_limit = c->inner_current_limit;
    return 0;
}

static int fa__build_scheme1(const fa_config *c, fa_scheme1_coeffs *s1, char *err, size_t errlen)
{
    memset(s1, 0, sizeof *s1);
    fa_sos_init(&s1->r, 0.0);
    if (c->scheme_R_num.n > 0) {
        s1->kind = FA_R_SOS;
        int r = fa_tf_to_sos(c->scheme_R_num.v, c->scheme_R_num.n, c->scheme_R_den.v, c->scheme_R_den.n, &s1->r);
        if (r) {
            return fa_config_error_at(c, "scheme", "R_num", err, errlen, "[scheme] R(z) = R_num / R_den cannot be factored "
                                      "into second-order sections (%s)", r == -2 ? "order too high" : "root finding failed"), -1;
        }
    } else {
        s1->kind = FA_R_PID;
        if (fa_pid_init(&s1->pid, c->pid_kp, c->pid_ki, c->pid_kd, c->pid_tf, c->outer_period, c->pid_out_min,
                        c->pid_out_max, (fa_antiwindup)c->pid_antiwindup, c->pid_kt) != FA_OK) {
            snprintf(err, errlen, "%s: error: [scheme] PID gains are invalid", c->path);
            return -1;
        }
    }
    return 0;
}

/* ---------- controllers from the config ---------- */

/* The config key a design error is about, from its message: {substring, section, key}. */
static const char *const *fa__design_key(const char *why)
{
    static const char *const map[][3] = {
        {"beam B", "beam", "B"},          {"beam M or A", "beam", "M"},    {"beam M", "beam", "M"},
        {"is M singular", "beam", "M"},   {"A singular", "beam", "A"},     {"A must", "beam", "A"},
        {"tip damping", "beam", "tip_damping"}, {"sample period", "scheme", "period"}, {"motor K", "motor", "K"},
        {"inner a(z)", "inner", "a"},     {"inner loop M(z)", "inner", "b"}, {"tip numerator", "beam", "A"},
        {"discretisation of g_n", "scheme", "period"}, {"tip mass scale", "experiment", "payload_scale"},
    };
    for (size_t k = 0; k < sizeof map / sizeof map[0]; k++)
        if (strstr(why, map[k][0])) return map[k];
    return NULL;
}

/* Design the feedforward, the tip reference filter and the trajectory sizing for the
 * arm as configured (the controllers are designed for the nominal payload). */
int fa_config_design(const fa_config *c, const fa_arm *arm, fa_design *d, char *err, size_t errlen)
{
    fa_design_opts o;
    char why[512];
    fa_design_opts_default(&o);
    o.T = c->outer_period;
    o.T_inner = c->inner_period;
    o.inner_model = c->scheme_type != FA_SCHEME_STANDARD;   /* the standard scheme has no M(z) */
    for (int k = 0; k < c->inner_a.n; k++) o.inner_a[k] = c->inner_a.v[k];
    for (int k = 0; k < c->inner_a_den.n; k++) o.inner_a_den[k] = c->inner_a_den.v[k];
    for (int k = 0; k < c->inner_b.n; k++) o.inner_b[k] = c->inner_b.v[k];
    for (int k = 0; k < c->inner_b_den.n; k++) o.inner_b_den[k] = c->inner_b_den.v[k];
    o.n_inner_a = c->inner_a.n; o.n_inner_a_den = c->inner_a_den.n;
    o.n_inner_b = c->inner_b.n; o.n_inner_b_den = c->inner_b_den.n;
    o.inner_delay = c->inner_delay;
    if (fa_config_given(c, "trajectory", "max_deflection")) o.deflection_limit = c->traj_max_deflection;
    else if (c->traj_sizing == FA_SIZING_CLOSED_LOOP) o.deflection_limit = c->beam_max_deflection;   /* first guess */
    /* blocks for the configured move; a motor step has none, so the arm picks */
    o.traj_order = c->exp_kind == FA_EXP_TIP_TRAJECTORY ? fa_traj_kind_order(c->traj_kind) : -1;
    if (fa_design_arm(arm, &o, d, why, sizeof why)) {
        const char *const *k = fa__design_key(why);
        char note[160];
        fa_config_extreme_note(c, "beam.* motor.* coupling.* inner.* scheme.period", note, sizeof note);
        if (k) return fa_config_error_at(c, k[1], k[2], err, errlen, "design failed ([%s] %s): %s%s", k[1], k[2], why, note), -1;
        snprintf(err, errlen, "%s: error: design failed: %s%s", c->path, why, note);
        return -1;
    }
    return 0;
}

static int fa__schedule_feedforward(const fa_config *c, const fa_design *dff, const fa_controllers_loop *loop,
                                   fa_controllers *ctl);
static int fa__build_shaper(const fa_config *c, const fa_design *d, fa_controllers *ctl, char *err, size_t errlen);

int fa_controllers_design(const fa_config *c, const fa_arm *arm, const fa_controllers_loop *loop, fa_controllers *ctl,
                          char *err, size_t errlen)
{
    memset(ctl, 0, sizeof *ctl);
    ctl->n_masses = arm->beam.n;
    ctl->outer.n_masses = arm->beam.n;
    {
        double ratio = floor(c->outer_period / c->inner_period + 0.5);
        if (!(ratio >= 1.0 && ratio <= FA_MAX_PERIOD_RATIO))   /* fa_config_load bounds it; never cast out of range */
            return fa_config_error_at(c, "scheme", "period", err, errlen, "[scheme] period: ratio to [inner] period out of "
                                      "bounds"), -1;
        ctl->outer_ratio = (int)ratio;
    }
    if (fa__build_inner(c, &ctl->inner, err, errlen)) return -1;
    if (fa__build_scheme1(c, &ctl->outer.scheme1, err, errlen)) return -1;
    fa_design *d = malloc(2 * sizeof *d);   /* nominal, and payload-retuned */
    if (!d) { snprintf(err, errlen, "error: out of memory"); return -1; }
    if (fa_config_design(c, arm, d, err, errlen)) { free(d); return -1; }
    if (fa_config_given(c, "trajectory", "acceleration")) ctl->acceleration = c->traj_acceleration;
    else if (c->traj_end == c->traj_start || c->traj_kind == FA_TRAJ_STEP) ctl->acceleration = 1.0;   /* no parabola */
    else if (d->acc_max > 0) ctl->acceleration = d->acc_max;
    else {
        free(d);
        return fa_config_error_at(c, "trajectory", "max_deflection", err, errlen,
                                  "[trajectory] max_deflection: the design cannot size the move from start = %g to end "
                                  "= %g rad for this arm", c->traj_start, c->traj_end), -1;
    }
    ctl->traj_kind = c->traj_kind;
    ctl->traj_t0 = c->traj_t0;
    ctl->traj_start = c->traj_start;
    ctl->traj_end = c->traj_end;
    if (c->traj_kind == FA_TRAJ_QUASI_PARABOLIC) {
        if (fa_config_given(c, "trajectory", "acc_dd")) ctl->acc_dd = c->traj_acc_dd;
        else if (d->qp_snap > 0) {
            ctl->acc_dd = d->qp_snap;
            if (!fa_config_given(c, "trajectory", "acceleration") && d->qp_acc > 0) ctl->acceleration = d->qp_acc;
        } else {
            free(d);
            return fa_config_error_at(c, "trajectory", "type", err, errlen,
                                      "[trajectory] quasi_parabolic needs acc_dd (the design could not size it)"), -1;
        }
    }
    ctl->sizing.method = fa_config_given(c, "trajectory", "acceleration") ? -1 : c->traj_sizing;
    ctl->sizing.defl_limit = d->deflection_limit;
    ctl->sizing.acc_guess = d->acc_max;
    ctl->sizing.snap_guess = d->qp_snap;
    if (fa_controllers_set_move(ctl, ctl->acceleration, ctl->acc_dd) != FA_OK) {
        free(d);
        return fa_config_error_at(c, "trajectory", "end", err, errlen, "[trajectory] invalid move"), -1;
    }
    if (fa__build_shaper(c, d, ctl, err, errlen)) { free(d); return -1; }
    ctl->design_deflection = NAN;
    if (c->exp_kind == FA_EXP_TIP_TRAJECTORY && c->traj_end != c->traj_start && ctl->shaper.n == 0) {
        double dist = fabs(c->traj_end - c->traj_start);
        if (c->traj_kind == FA_TRAJ_QUASI_PARABOLIC)
            ctl->design_deflection = fa_design_qparabola_peak_deflection(d, dist, ctl->acceleration, ctl->acc_dd);
        else if (c->traj_kind == FA_TRAJ_PARABOLIC)
            ctl->design_deflection = fa_design_parabola_peak_deflection(d, dist, ctl->acceleration);
    }
    if (c->exp_kind == FA_EXP_TIP_TRAJECTORY) {
        double t_end = c->traj_t0 + fa_controllers_trajectory_duration(ctl);
        if (t_end > c->sim_duration) {
            free(d);
            return fa_config_error_at(c, "sim", "duration", err, errlen,
                                      "[trajectory] the move ends at %.4g s, after the end of the simulation "
                                      "([sim] duration = %.4g s); [trajectory] t0, start, end and %s set it", t_end,
                                      c->sim_duration, fa_config_given(c, "trajectory", "acceleration") ? "acceleration"
                                      : "max_deflection"), -1;
        }
    }
    /* the feedforward parts for the simulated payload (eq. 67): only the tip mass in d(s)
     * changes; the feedback keeps the nominal design */
    const fa_design *dff = d;
    if (c->retune_payload && c->payload_scale != 1.0) {
        if (fa_design_retune_payload(d, c->payload_scale, d + 1, err, errlen)) {
            free(d);
            return fa_config_error_at(c, "scheme", "retune_payload", err, errlen, "[scheme] payload retuning failed"), -1;
        }
        dff = d + 1;
        ctl->payload_retuned = 1;
    }
    ctl->motor_disturbance = c->motor_disturbance;
    ctl->motor_disturbance_time = c->motor_disturbance_time;
    /* feedforward */
    int standard = c->scheme_type == FA_SCHEME_STANDARD;   /* no feedforward (§2.2) */
    ctl->outer.use_feedforward = c->ff_kind != FA_FF_NONE && !standard;
    if (c->ff_kind == FA_FF_EXPLICIT) {
        fa_real poly[FLEXARM_FF_NPOLY];
        for (int k = 0; k < c->ff_coeffs.n; k++) poly[k] = c->ff_coeffs.v[k];
        fa_feedforward_init(&ctl->outer.ff, poly, c->ff_coeffs.n);
    } else if (FA_FF_IS_DESIGNED(c->ff_kind) && !standard) {
        if (!d->has_ff) {
            int move = d->ff_min_order > d->traj_order && d->n_imag == 0;
            int rc = fa_config_error_at(c, move ? "trajectory" : "scheme", move ? "type" : "feedforward", err, errlen,
                                        "[scheme] feedforward = design: %s%s", d->ff_note,
                                        move ? "" : "; give feedforward = explicit or none");
            free(d);
            return rc;
        }
        ctl->outer.ff = dff->ff;
    }
    /* a non-minimum-phase arm cannot follow P_p itself: the feedback compares the tip with
     * the achievable reference θnr = f̂ P_p (eq. 45) */
    ctl->outer.use_tip_filter = FA_FF_IS_DESIGNED(c->ff_kind) && dff->n_nmp > 0 && dff->has_ff;
    if (ctl->outer.use_tip_filter) ctl->outer.tip_filter = dff->tipref;
    /* §5.2.3: the feedforward corrected for M(z), designed on the move (fa__schedule_feedforward) */
    ctl->outer.use_inner_comp = c->ff_kind == FA_FF_INNER_AWARE && c->exp_kind == FA_EXP_TIP_TRAJECTORY && !standard;
    if (ctl->outer.use_inner_comp && !dff->has_inner) {
        free(d);
        return fa_config_error_at(c, "scheme", "feedforward", err, errlen,
                                  "[scheme] feedforward = inner_aware needs the inner loop's model M(z)"), -1;
    }
    int rc = fa_schemes_build(c, d, dff, ctl, err, errlen);
    /* the coefficients in range before the loop model or a simulation iterates on them (derived.h) */
    if (rc == 0 && fa_controllers_check(c, ctl, err, errlen)) rc = -1;
    if (rc == 0 && c->design_on == FA_DESIGN_ON_REAL && c->exp_kind == FA_EXP_TIP_TRAJECTORY) {
        if (!loop || !loop->design_real)
            rc = fa_config_error_at(c, "scheme", "design_on", err, errlen,
                                    "[scheme] design_on = real needs the loop model (fa_controllers_build)");
        else
            rc = loop->design_real(c, arm, ctl, err, errlen);
        if (rc == 0 && fa_controllers_check(c, ctl, err, errlen)) rc = -1;
    }
    if (rc == 0 && c->exp_kind == FA_EXP_TIP_TRAJECTORY && (rc = fa__schedule_feedforward(c, dff, loop, ctl)) != 0) {
        if (rc == -2)
            rc = fa_config_error_at(c, "trajectory", "t0", err, errlen,
                                    "[trajectory] t0 = %g s: feedforward = inner_aware reads the move %g s ahead (D = %d "
                                    "periods of M(z)), so the move must start at t0 >= %g s", c->traj_t0,
                                    ctl->inner_ff.preview, ctl->inner_ff.D, ctl->inner_ff.preview);
        else if (rc == -3)
            rc = fa_config_error_at(c, "scheme", "feedforward", err, errlen, "[scheme] feedforward = inner_aware: %s",
                                    ctl->inner_ff_note);
        else
            rc = fa_config_error_at(c, "trajectory", "type", err, errlen,
                                    "[trajectory] the feedforward cannot be scheduled for this move (more than %d "
                                    "breakpoints, or a move starting before t = 0)", FLEXARM_FF_MAX_EVENTS);
    }
    /* the whole loop sizes the move (loop->size_closed_loop: src/run/sizing.c) */
    if (rc == 0 && c->traj_sizing == FA_SIZING_CLOSED_LOOP && c->exp_kind == FA_EXP_TIP_TRAJECTORY &&
        c->traj_kind != FA_TRAJ_STEP && c->traj_end != c->traj_start) {
        rc = loop->size_closed_loop(c, arm, d, dff, ctl, err, errlen);
        double t_end = c->traj_t0 + fa_controllers_trajectory_duration(ctl);
        if (rc == 0 && t_end > c->sim_duration) {
            fa_config_error_at(c, "sim", "duration", err, errlen, "[trajectory] the move sized by the closed loop ends "
                               "at %.4g s, after the end of the simulation ([sim] duration = %.4g s)", t_end, c->sim_duration);
            rc = -1;
        }
    }
    free(d);
    return rc;
}

int fa_traj_kind_order(int kind)
{
    return kind == FA_TRAJ_QUASI_PARABOLIC ? FLEXARM_QPARABOLA_ORDER
         : kind == FA_TRAJ_STEP            ? FLEXARM_STEP_ORDER
                                           : FLEXARM_PARABOLA_ORDER;
}

static int fa__raw_breaks(const fa_controllers *ctl, double *t, double *jump)
{
    fa_real tb[FLEXARM_QPARABOLA_MAX_BREAKS], jb[FLEXARM_QPARABOLA_MAX_BREAKS];
    int n;
    if (ctl->traj_kind == FA_TRAJ_STEP) {
        if (ctl->traj_end == ctl->traj_start) return 0;
        t[0] = ctl->traj_t0;
        jump[0] = ctl->traj_end - ctl->traj_start;
        return 1;
    }
    n = ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? fa_qparabola_breaks(&ctl->qparabola, tb, jb)
                                                   : fa_parabola_breaks(&ctl->parabola, tb, jb);
    for (int b = 0; b < n; b++) { t[b] = tb[b]; jump[b] = jb[b]; }
    return n;
}

int fa_controllers_trajectory_breaks(const fa_controllers *ctl, double *t, double *jump)
{
    double tr[FLEXARM_QPARABOLA_MAX_BREAKS], jr[FLEXARM_QPARABOLA_MAX_BREAKS];
    int n = fa__raw_breaks(ctl, tr, jr), m = 0;
    const fa_shaper_coeffs *sh = &ctl->shaper;
    if (sh->n == 0) {
        for (int b = 0; b < n; b++) { t[b] = tr[b]; jump[b] = jr[b]; }
        return n;
    }
    /* every impulse delays a scaled copy of every breakpoint; kept in time order */
    for (int i = 0; i < sh->n; i++)
        for (int b = 0; b < n; b++) {
            double tt = tr[b] + (double)sh->t[i], jj = (double)sh->amp[i] * jr[b];
            int k = m++;
            for (; k > 0 && t[k - 1] > tt; k--) { t[k] = t[k - 1]; jump[k] = jump[k - 1]; }
            t[k] = tt;
            jump[k] = jj;
        }
    return m;
}

/* The feedforward block of an inner-loop correction reads the move `preview` ahead: its
 * breakpoints come that much earlier.  0, -2 when one would fall before t = 0, -1. */
static int fa__schedule_ahead(fa_outer_coeffs *o, const fa_design *dff, double T, int order, int n, const double *t,
                              const double *jump)
{
    double ts[FA_TRAJ_MAX_BREAKS];
    for (int b = 0; b < n; b++) {
        ts[b] = t[b] - o->preview;
        if (ts[b] < -1e-12) return -2;
        if (ts[b] < 0.0) ts[b] = 0.0;
    }
    return fa_feedforward_schedule(&o->ff, &dff->ff_rem, T, order, n, ts, jump) ? -1 : 0;
}

/* The breakpoint taps of every trajectory-fed block for the configured move: the blocks
 * step at the outer period from t = 0 (fa_runner_outer_step). */
static int fa__schedule_feedforward(const fa_config *c, const fa_design *dff, const fa_controllers_loop *loop,
                                   fa_controllers *ctl)
{
    double t[FA_TRAJ_MAX_BREAKS], jump[FA_TRAJ_MAX_BREAKS];
    double T = ctl->outer_ratio * c->inner_period;
    int order = fa_traj_kind_order(ctl->traj_kind);
    int n = fa_controllers_trajectory_breaks(ctl, t, jump);
    fa_outer_coeffs *o = &ctl->outer;
    if (o->use_feedforward && o->use_inner_comp && ctl->has_inner_ff && ctl->inner_ff_mode == 1) {
        /* sizing holds f(z) (sizing.c): C(z) does not depend on the move, only the taps move */
        int rc = fa__schedule_ahead(o, dff, T, order, n, t, jump);
        if (rc) return rc;
    } else if (o->use_feedforward && o->use_inner_comp) {
        /* f(z) by the ISE of the feedforward's error on this move (§5.2.3), then the
         * feedforward block reads the move D periods ahead: its breakpoints come earlier */
        int ns = (int)ceil((ctl->traj_t0 + fa_controllers_trajectory_duration(ctl) + 0.3) / T) + 1;
        double *pm = malloc(2 * (size_t)ns * sizeof *pm), *xm = pm + ns;
        if (!pm) return -1;
        /* θnr and ĝ_n P_p on the move: the blocks as scheduled for it, stepped from rest */
        fa_feedforward_coeffs bf = o->ff, bt = o->tip_filter;
        if (fa_feedforward_schedule(&bf, &dff->ff_rem, T, order, n, t, jump) ||
            (o->use_tip_filter && fa_feedforward_schedule(&bt, &dff->tipref_rem, T, order, n, t, jump))) {
            free(pm);
            return -1;
        }
        fa_feedforward_state sf, st_;
        fa_traj_sample p0 = fa_controllers_trajectory(ctl, 0.0);
        fa_feedforward_reset(&bf, &sf, &p0);
        fa_feedforward_reset(&bt, &st_, &p0);
        for (int k = 0; k < ns; k++) {
            fa_traj_sample pk = fa_controllers_trajectory(ctl, k * T);
            xm[k] = fa_feedforward_step(&bf, &sf, &pk);
            pm[k] = o->use_tip_filter ? fa_feedforward_step(&bt, &st_, &pk) : pk.pos;
        }
        fa_ztf za, zb;
        const fa_design_opts *dop = &dff->opts;
        za.b = fa_poly_from_coeffs(dop->inner_a, dop->n_inner_a - 1);
        za.a = dop->n_inner_a_den ? fa_poly_from_coeffs(dop->inner_a_den, dop->n_inner_a_den - 1) : fa_poly_const(1.0);
        zb.b = fa_poly_from_coeffs(dop->inner_b, dop->n_inner_b - 1);
        zb.a = dop->n_inner_b_den ? fa_poly_from_coeffs(dop->inner_b_den, dop->n_inner_b_den - 1) : fa_poly_const(1.0);
        /* the current a(z) e may use: the limit less the Coulomb compensation added on top, with
         * 1 % left (the verdict and closed-loop sizing call 99.5 % of the limit "at the limit": an
         * f that spends the whole limit would fail every sized move on current) */
        double i_av = 0.99 * fmin(c->inner_current_limit, c->motor_current_limit) -
                      fmax(c->inner_coulomb_comp_pos, c->inner_coulomb_comp_neg);
        fa_inner_ff_problem pr = {&dff->Mz, dff->T_inner, ctl->outer_ratio, pm, xm, ns, &za, &zb, fmax(i_av, 0.0), -1, NULL, NULL, NULL, NULL, NULL};
        /* the ISE through the whole linear loop as it runs (eq. 41: the feedback, the real inner
         * loop with its coupling and decoupling, the periods): the correction enters as δ1
         * (loop->inner_ff_loop: the loop model, src/analysis/loop_cost.c) */
        void *lc = loop->inner_ff_loop(c, ctl, pm, ns, &pr);
        if (ctl->inner_ff_mode == 2) pr.warm = &ctl->inner_ff_warm;   /* sizing: from the f of a nearby move */
        int st = fa_inner_ff_design(&pr, &ctl->inner_ff, ctl->inner_ff_note, sizeof ctl->inner_ff_note);
        free(lc);
        free(pm);
        if (st != 0) return -3;
        ctl->has_inner_ff = 1;
        o->inner_comp = ctl->inner_ff.sos;
        o->preview = ctl->inner_ff.preview;
        int rc = fa__schedule_ahead(o, dff, T, order, n, t, jump);
        if (rc) return rc;
    } else if (o->use_feedforward && c->ff_kind != FA_FF_EXPLICIT &&   /* an explicit polynomial has no remainder */
               fa_feedforward_schedule(&o->ff, &dff->ff_rem, T, order, n, t, jump))
        return -1;
    if (o->use_tip_filter && fa_feedforward_schedule(&o->tip_filter, &dff->tipref_rem, T, order, n, t, jump)) return -1;
    if (o->scheme == 3)
        for (int i = 0; i < ctl->n_masses; i++)
            if (fa_feedforward_schedule(&o->mass_ref[i], &dff->mass_ref_rem[i], T, order, n, t, jump)) return -1;
    return 0;
}

int fa_controllers_reschedule(const fa_config *c, const fa_design *dff, const fa_controllers_loop *loop,
                              fa_controllers *ctl, double acc, double snap)
{
    if (fa_controllers_set_move(ctl, acc, snap) != FA_OK) return -1;
    return c->exp_kind == FA_EXP_TIP_TRAJECTORY ? fa__schedule_feedforward(c, dff, loop, ctl) : 0;
}

static fa_traj_sample fa__traj_raw(const void *ctx, fa_real t)
{
    const fa_controllers *ctl = ctx;
    if (ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC) return fa_qparabola_eval(&ctl->qparabola, t);
    if (ctl->traj_kind == FA_TRAJ_STEP) {
        fa_traj_sample s;
        memset(&s, 0, sizeof s);
        s.pos = t >= ctl->traj_t0 ? ctl->traj_end : ctl->traj_start;
        return s;
    }
    return fa_parabola_eval(&ctl->parabola, t);
}

fa_traj_sample fa_controllers_trajectory(const fa_controllers *ctl, double t)
{
    return fa_shaper_traj(&ctl->shaper, fa__traj_raw, ctl, (fa_real)t);
}

double fa_controllers_trajectory_duration(const fa_controllers *ctl)
{
    double d = ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? fa_qparabola_duration(&ctl->qparabola)
             : ctl->traj_kind == FA_TRAJ_STEP            ? 0.0
                                                         : fa_parabola_duration(&ctl->parabola);
    return d + fa_shaper_duration(&ctl->shaper);
}

/* The shaper of [trajectory] shaper from the design's modes (lowest first) */
static int fa__build_shaper(const fa_config *c, const fa_design *d, fa_controllers *ctl, char *err, size_t errlen)
{
    memset(&ctl->shaper, 0, sizeof ctl->shaper);
    ctl->shaper_kind = c->traj_shaper;
    ctl->shaper_n_modes = 0;
    if (c->traj_shaper == FA_SHAPER_NONE || c->exp_kind != FA_EXP_TIP_TRAJECTORY) return 0;
    int nm = c->traj_shaper_modes > 0 && c->traj_shaper_modes < d->n_modes ? c->traj_shaper_modes : d->n_modes;
    if (nm == 0)
        return fa_config_error_at(c, "trajectory", "shaper", err, errlen, "[trajectory] shaper: the arm has no "
                                  "oscillatory mode to cancel"), -1;
    if (c->traj_shaper_modes > d->n_modes)
        return fa_config_error_at(c, "trajectory", "shaper_modes", err, errlen, "[trajectory] shaper_modes = %d: the arm "
                                  "has %d mode%s", c->traj_shaper_modes, d->n_modes, d->n_modes == 1 ? "" : "s"), -1;
    for (int k = 0; k < nm; k++) {
        fa_shaper_coeffs one, acc = ctl->shaper;
        double zeta = d->zeta[k] > 0.0 ? d->zeta[k] : 0.0;   /* an undamped mode's ζ may round below 0 */
        if (fa_shaper_design(&one, (fa_shaper_kind)c->traj_shaper, d->omega[k], zeta) != FA_OK ||
            fa_shaper_convolve(&acc, &one, &ctl->shaper) != FA_OK)
            return fa_config_error_at(c, "trajectory", k ? "shaper_modes" : "shaper", err, errlen,
                                      "[trajectory] shaper: %d modes need more than %d impulses; set shaper_modes lower",
                                      nm, FLEXARM_SHAPER_MAX), -1;
        ctl->shaper_omega[k] = d->omega[k];
        ctl->shaper_zeta[k] = zeta;
    }
    ctl->shaper_n_modes = nm;
    return 0;
}

int fa_controllers_set_move(fa_controllers *ctl, double acc, double snap)
{
    if (fa_parabola_init(&ctl->parabola, ctl->traj_t0, ctl->traj_start, ctl->traj_end, acc) != FA_OK) return FA_EINVAL;
    ctl->acceleration = acc;
    if (ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC) {
        if (fa_qparabola_init(&ctl->qparabola, ctl->traj_t0, ctl->traj_start, ctl->traj_end, acc, snap) != FA_OK)
            return FA_EINVAL;
        ctl->acc_dd = snap;
        /* a move too short for a plateau peaks lower (qparabola.h): report what it reaches */
        if (ctl->traj_end != ctl->traj_start) ctl->acceleration = (double)ctl->qparabola.acc_peak;
    }
    return FA_OK;
}

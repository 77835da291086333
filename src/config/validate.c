/* SPDX-License-Identifier: GPL-3.0-or-later */
/* validate.c - validation of a loaded config: shapes, ranges across keys, derived defaults,
 * warnings (see keys.h). */
#include "config/keys.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "config/units.h"
#include "flexarm/inner.h"

static int fa__det_sign_ok(const fa_list *m, int n)
{
    /* Gaussian elimination with partial pivoting: non-singular if all pivots are
     * well away from zero relative to the matrix scale. */
    double a[FA_MAX_MASSES][FA_MAX_MASSES], scale = 0.0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) { a[i][j] = m->v[i * n + j]; scale = fmax(scale, fabs(a[i][j])); }
    if (scale == 0.0) return 0;
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++) if (fabs(a[r][c]) > fabs(a[piv][c])) piv = r;
        if (fabs(a[piv][c]) <= 1e-12 * scale) return 0;
        for (int j = 0; j < n; j++) { double t = a[c][j]; a[c][j] = a[piv][j]; a[piv][j] = t; }
        for (int r = c + 1; r < n; r++) {
            double f = a[r][c] / a[c][c];
            for (int j = c; j < n; j++) a[r][j] -= f * a[c][j];
        }
    }
    return 1;
}

/* The outer-loop controller choice ([scheme] type, controller and their keys). */
static int fa__validate_outer(fa_parse_ctx *p, int n)
{
    fa_config *c = p->cfg;
    int ty = c->scheme_type;
    if (ty == FA_SCHEME_STANDARD) {
        if (c->exp_kind == FA_EXP_MOTOR_STEP)
            return fa__fail_key(p, "scheme", "type", "[scheme] type = standard has no inner loop, so a motor_step "
                                "experiment (the inner loop alone) cannot run it");
        if (c->rig_mode == FA_RIG_MODE_INNER)
            return fa__fail_key(p, "rig", "mode", "[rig] mode = inner: the rig would close an inner loop, which "
                                "[scheme] type = standard does not have; use mode = current");
        if (fa__given(c, "scheme", "period") && fabs(c->outer_period - c->inner_period) > 1e-9 * c->inner_period)
            return fa__fail_key(p, "scheme", "period", "[scheme] type = standard commands the current every [inner] "
                                "period (%g s): its period must equal it", c->inner_period);
    }
    if (c->controller == FA_CTRL_POLE_PLACEMENT && ty == 3)
        return fa__fail_key(p, "scheme", "controller", "[scheme] controller = pole_placement is for schemes 1 and 2; "
                            "scheme 3 takes lqr or given (lambda)");
    if (c->controller == FA_CTRL_LQR && ty != 3)
        return fa__fail_key(p, "scheme", "controller", "[scheme] controller = lqr is for scheme 3 (type = 3)");
    if (c->controller == FA_CTRL_POLE_PLACEMENT) {
        int np = 0;
        if (!fa__given(c, "scheme", "poles"))
            return fa__fail_key(p, "scheme", "controller", "[scheme] controller = pole_placement needs poles");
        if (c->pp_poles.n != 2 * c->pp_poles.rows)
            return fa__fail_key(p, "scheme", "poles", "[scheme] poles: each row is 're im' (got %d value%s in %d row%s)",
                                c->pp_poles.n, c->pp_poles.n == 1 ? "" : "s", c->pp_poles.rows, c->pp_poles.rows == 1 ? "" : "s");
        for (int r = 0; r < c->pp_poles.rows; r++) np += c->pp_poles.v[2 * r + 1] != 0.0 ? 2 : 1;
        int want = c->pp_num_deg + 1 + c->pp_den_deg;
        if (np != want)
            return fa__fail_key(p, "scheme", "poles", "[scheme] poles: %d pole%s given, the form (pp_num_deg = %d, "
                                "pp_den_deg = %d) places %d", np, np == 1 ? "" : "s", c->pp_num_deg, c->pp_den_deg, want);
    }
    if (ty == 3 && c->exp_kind == FA_EXP_TIP_TRAJECTORY) {
        if (c->controller == FA_CTRL_GIVEN) {
            if (!fa__given(c, "scheme", "lambda"))
                return fa__fail_key(p, "scheme", "type", "[scheme] type = 3 needs lambda (controller = given) or controller = lqr");
            if (c->lambda.n != 2 * n)
                return fa__fail_key(p, "scheme", "lambda", "[scheme] lambda needs %d values (Λ1 then Λ2), got %d", 2 * n, c->lambda.n);
        } else {
            if (!fa__given(c, "scheme", "lqr_R1"))
                return fa__fail_key(p, "scheme", "controller", "[scheme] controller = lqr needs lqr_R1");
            if (!(c->lqr_R1.n == 2 * n && c->lqr_R1.rows == 1) && !(c->lqr_R1.n == 4 * n * n && c->lqr_R1.rows == 2 * n))
                return fa__fail_key(p, "scheme", "lqr_R1", "[scheme] lqr_R1 must be %d diagonal values or a %d×%d matrix", 2 * n,
                                    2 * n, 2 * n);
        }
    }
    if (fa__given(c, "experiment", "tip_mass")) {
        if (fa__given(c, "experiment", "payload_scale"))
            return fa__fail_key(p, "experiment", "tip_mass", "[experiment] give tip_mass or payload_scale, not both");
        c->payload_scale = c->tip_mass / c->beam_M.v[n * n - 1];
    }
    if (c->motor_disturbance != 0.0 && c->motor_disturbance_time >= c->sim_duration)
        return fa__fail_key(p, "experiment", "motor_disturbance_time",
                            "[experiment] motor_disturbance_time (%g s) is not before the end of the simulation ([sim] duration = %g s)",
                            c->motor_disturbance_time, c->sim_duration);
    if (c->tip_disturbance != 0.0 && c->tip_disturbance_time >= c->sim_duration)
        return fa__fail_key(p, "experiment", "tip_disturbance_time",
                            "[experiment] tip_disturbance_time (%g s) is not before the end of the simulation ([sim] duration = %g s)",
                            c->tip_disturbance_time, c->sim_duration);
    return 0;
}

/* The model's numbers within what the design's double-precision polynomial algebra carries:
 * products of the entries (characteristic polynomials up to degree 2n) must neither
 * overflow nor underflow. */
#define FA__SCALE_MAX 1e12
static int fa__check_scale(fa_parse_ctx *p, const char *section, const char *key, const fa_list *l)
{
    if (!fa__given(p->cfg, section, key)) return 0;
    for (int k = 0; k < l->n; k++) {
        double a = fabs(l->v[k]);
        if (a != 0.0 && (a > FA__SCALE_MAX || a < 1.0 / FA__SCALE_MAX))
            return fa__fail_key(p, section, key, "[%s] %s: entry %d (%g) is outside the supported magnitudes %g..%g (rescale "
                                "the model units)", section, key, k + 1, l->v[k], 1.0 / FA__SCALE_MAX, FA__SCALE_MAX);
    }
    return 0;
}

/* Samples of the run and the size of what it writes, before anything runs. */
static int fa__validate_size(fa_parse_ctx *p)
{
    const fa_config *c = p->cfg;
    double samples = floor(c->sim_duration / c->inner_period + 0.5) + 1.0;
    if (!(samples <= (double)FA_MAX_SAMPLES))
        return fa__fail_key(p, "sim", "duration", "[sim] duration (%g s) at [inner] period %g s is %.0f samples; at most %ld",
                            c->sim_duration, c->inner_period, samples, FA_MAX_SAMPLES);
    if (c->write_trace) {
        /* every column at its widest: t (%.6f), 13 + n reals (%.17g full, 9 significant digits
         * compact: a comma and at most 16 characters), outer_update, and the rig's rig_time_us
         * and seq (a rig session writes the full trace) */
        int n = c->beam_B.n, rig = c->target == FA_TARGET_RIG, compact = c->trace_format == FA_TRACE_COMPACT && !rig;
        double rows = floor((samples - 1.0) / c->trace_decimate) + 1.0;
        double row_bytes = 16.0 + (13.0 + n) * (compact ? 17.0 : 25.0) + 2.0 + (rig ? 22.0 : 0.0);
        double bytes = rows * row_bytes;
        if (bytes > c->max_trace_bytes)
            return fa__fail_key(p, "sim", "duration", "[sim] duration (%g s): trace.csv could take %.4g bytes (%.0f rows of up to "
                                "%.0f bytes), above [output] max_trace_bytes = %.10g; raise it, write every k-th sample "
                                "([output] decimate)%s or set [output] trace = false", c->sim_duration, bytes, rows, row_bytes,
                                c->max_trace_bytes, compact || rig ? "" : ", write it compact ([output] trace_format = compact, about half the bytes)");
    }
    return 0;
}

/* Values given without a unit that are very likely in another unit: a warning at their line. */
static void fa__check_plausible(fa_parse_ctx *p)
{
    static const struct {
        const char *section, *name;
        double above;       /* |value| above this (in the key's unit) is suspicious */
        const char *what;   /* why, printf'd with the value */
    } rules[] = {
        {"trajectory", "max_deflection", 1.0, "a deflection of %s is not a beam"},
        {"beam", "max_deflection", 1.0, "a deflection of %s is not a beam"},
        {"rig", "max_deflection", 1.0, "a deflection of %s is not a beam"},
        {"experiment", "step_amplitude", 2.0 * M_PI, "a step of %s is more than a turn"},
        {"experiment", "motor_disturbance", 1.0, "a disturbance of %s"},
        {"experiment", "tip_disturbance", 1.0, "a disturbance of %s"},
        {"inner", "sign_limit", 0.1, "a sign limit of %s per sample"},
        {"sensors", "tip_noise_std", 0.1, "a noise of %s"},
        {"rig", "max_motor_angle", 4.0 * M_PI, "%s is more than two turns"},
        {"trajectory", "acceleration", 1000.0, "%s is a violent move for a flexible arm"},
        {"motor", "current_limit", 100.0, "%s is a large amplifier for a flexible arm"},
        {"trajectory", "t0", 100.0, "the move starts after %s"},
        {"sim", "duration", 300.0, "%s of simulated time"},
    };
    fa_config *c = p->cfg;
    char sugg[96], shown[64], what[160];
    for (size_t r = 0; r < sizeof rules / sizeof rules[0]; r++) {
        int k = fa__find_key(rules[r].section, rules[r].name);
        if (k < 0 || !c->given[k] || c->unit_given[k] || fa_keys[k].type != KT_REAL) continue;
        double v = *(const double *)((const char *)c + fa_keys[k].off);
        const char *u = fa_keys[k].unit;
        int angle = !strncmp(u, "rad", 3);
        if (!(fabs(v) > rules[r].above)) continue;
        if (angle) snprintf(shown, sizeof shown, "%g %s (%.0f deg%s)", v, u, v * 180.0 / M_PI, u + 3);
        else snprintf(shown, sizeof shown, "%g %s", v, u);
        snprintf(what, sizeof what, rules[r].what, shown);
        if (angle) snprintf(sugg, sizeof sugg, "%g m%s or %g deg%s", v, u, v, u + 3);
        else snprintf(sugg, sizeof sugg, "%g m%s", v, u);
        fa__warn_key(p, rules[r].section, rules[r].name, "[%s] %s = %g is in %s: %s; write the unit if you meant another (%s)",
                     rules[r].section, rules[r].name, v, u, what, sugg);
    }
    /* the move: start and end in rad */
    {
        int ks = fa__find_key("trajectory", "start"), ke = fa__find_key("trajectory", "end");
        int bare = (c->given[ks] && !c->unit_given[ks]) || (c->given[ke] && !c->unit_given[ke]);
        double turns = fabs(c->traj_end - c->traj_start) / (2.0 * M_PI);
        if (bare && turns > 1.0 && c->exp_kind == FA_EXP_TIP_TRAJECTORY) {
            const char *key = c->given[ke] && !c->unit_given[ke] ? "end" : "start";
            double v = key[0] == 'e' ? c->traj_end : c->traj_start;
            char tn[32];   /* 4.8, or 1.59e+12 when %.1f would print 13 digits or more */
            snprintf(tn, sizeof tn, turns < 1e9 ? "%.1f" : "%.3g", turns);
            fa__warn_key(p, "trajectory", key, "[trajectory] %s = %g is in rad: a %s-turn move (%g -> %g rad); write the unit "
                         "if you meant another (%g deg, %g mrad)", key, v, tn, c->traj_start, c->traj_end, v, v);
        }
    }
}

/* The rig sends a SAMPLE every inner period (29 + 4 (n - 1) body bytes, 4 header, COBS 1,
 * CRC 3, delimiter 1); at 10 bits a byte it must take at most 90 % of the line. */
double fa_config_rig_min_baud(const fa_config *c)
{
    double bytes = 4.0 + 29.0 + 4.0 * (fa_config_n_masses(c) - 1) + 1.0 + 3.0 + 1.0;
    return 10.0 * bytes / (0.9 * c->inner_period);
}

static const char *fa__baud_message(const fa_config *c)
{
    static char msg[256];
    int n = fa_config_n_masses(c);
    snprintf(msg, sizeof msg,
             "[rig] baud = %d bit/s cannot carry a %d-byte SAMPLE every %g ms (%d mass%s): that needs %.0f bit/s "
             "(10 bits a byte, at most 90 %% of the line)",
             c->rig_baud, 38 + 4 * (n - 1), 1e3 * c->inner_period, n, n > 1 ? "es" : "", fa_config_rig_min_baud(c));
    return msg;
}

int fa_config_check_rig_baud(const fa_config *c, char *err, size_t errlen)
{
    if (fa_config_rig_min_baud(c) <= (double)c->rig_baud) return 0;
    return fa_config_error_at(c, "rig", "baud", err, errlen, "%s", fa__baud_message(c));
}

/* [beam], [coupling] and [friction]: 1 to FA_MAX_MASSES masses ([beam] B), the matrices'
 * shapes and scale, the coupling's and the friction's defaults. */
static int fa__validate_beam(fa_parse_ctx *p)
{
    fa_config *c = p->cfg;
    int n = c->beam_B.n;
    if (n < 1 || n > FA_MAX_MASSES)
        return fa__fail_key(p, "beam", "B", "[beam] B has %d values; 1 to %d masses are supported", n, FA_MAX_MASSES);
    if (c->beam_M.n != n * n || c->beam_M.rows != n)
        return fa__fail_key(p, "beam", "M", "[beam] M must be %d×%d for %d mass%s (got %d value%s in %d row%s)", n, n, n,
                            n > 1 ? "es" : "", c->beam_M.n, c->beam_M.n == 1 ? "" : "s", c->beam_M.rows,
                            c->beam_M.rows == 1 ? "" : "s");
    if (c->beam_A.n != n * n || c->beam_A.rows != n)
        return fa__fail_key(p, "beam", "A", "[beam] A must be %d×%d for %d mass%s (got %d value%s in %d row%s)", n, n, n,
                            n > 1 ? "es" : "", c->beam_A.n, c->beam_A.n == 1 ? "" : "s", c->beam_A.rows,
                            c->beam_A.rows == 1 ? "" : "s");
    for (int i = 0; i < n; i++)
        if (!(c->beam_M.v[i * n + i] > 0.0))
            return fa__fail_key(p, "beam", "M", "[beam] M: mass %d must be > 0 (got %g)", i + 1, c->beam_M.v[i * n + i]);
    if (fa__check_scale(p, "beam", "M", &c->beam_M) || fa__check_scale(p, "beam", "A", &c->beam_A) ||
        fa__check_scale(p, "beam", "B", &c->beam_B) || fa__check_scale(p, "coupling", "H", &c->coupling_H))
        return -1;
    if (!fa__det_sign_ok(&c->beam_M, n)) return fa__fail_key(p, "beam", "M", "[beam] M is singular");
    if (c->beam_modal_damping.n > n)
        return fa__fail_key(p, "beam", "modal_damping", "[beam] modal_damping has %d values for %d mode%s",
                            c->beam_modal_damping.n, n, n > 1 ? "s" : "");
    for (int k = 0; k < c->beam_modal_damping.n; k++)
        if (!(c->beam_modal_damping.v[k] >= 0.0 && c->beam_modal_damping.v[k] < 1.0))
            return fa__fail_key(p, "beam", "modal_damping", "[beam] modal_damping: ratio %d must be in [0, 1) (got %g)", k + 1,
                                c->beam_modal_damping.v[k]);
    if (!fa__det_sign_ok(&c->beam_A, n)) return fa__fail_key(p, "beam", "A", "[beam] A is singular (the beam has no static stiffness)");

    if (fa__given(c, "coupling", "H")) {
        if (c->coupling_H.n != n)
            return fa__fail_key(p, "coupling", "H", "[coupling] H needs %d value%s (one per mass), got %d", n, n > 1 ? "s" : "",
                                c->coupling_H.n);
    } else if (c->beam_model != FA_BEAM_LUMPED_CANTILEVER) {
        c->coupling_H.n = n; c->coupling_H.rows = 1;
        for (int i = 0; i < n; i++) c->coupling_H.v[i] = 0.0;
    }
    {
        int zero = c->coupling_h == 0.0;
        for (int i = 0; i < n; i++) zero = zero && c->coupling_H.v[i] == 0.0;
        if (zero)
            fa__warn_key(p, "beam", c->beam_model == FA_BEAM_MATRIX ? "B" : "model",
                         "[coupling] H and h are zero: the beam puts no torque on the motor (C_t = 0, eq. 15); give "
                         "them, or describe the beam with [beam] model = lumped_cantilever, which computes them");
    }
    if (!fa__given(c, "friction", "coulomb_pos")) c->coulomb_pos = c->coulomb;
    if (!fa__given(c, "friction", "coulomb_neg")) c->coulomb_neg = c->coulomb;
    return 0;
}

/* [inner] and the defaults that follow the motor: the rig's limits, the decoupling estimate. */
static int fa__validate_inner(fa_parse_ctx *p, int n)
{
    fa_config *c = p->cfg;
    if (c->inner_a.n > 3 || c->inner_b.n > 3 || c->inner_a_den.n > 3 || c->inner_b_den.n > 3)
        return fa__fail_key(p, "inner", c->inner_a.n > 3 ? "a" : c->inner_b.n > 3 ? "b" : c->inner_a_den.n > 3 ? "a_den" : "b_den",
                            "[inner] a(z) and b(z) are limited to second order (3 coefficients)");
    if (c->inner_a_den.v[0] == 0.0) return fa__fail_key(p, "inner", "a_den", "[inner] a_den must start with a non-zero coefficient");
    if (c->inner_b_den.v[0] == 0.0) return fa__fail_key(p, "inner", "b_den", "[inner] b_den must start with a non-zero coefficient");
    if (!fa__given(c, "inner", "coulomb_comp_pos")) c->inner_coulomb_comp_pos = c->inner_coulomb_comp;
    if (!fa__given(c, "inner", "coulomb_comp_neg")) c->inner_coulomb_comp_neg = c->inner_coulomb_comp;
    if (!fa__given(c, "inner", "current_limit")) c->inner_current_limit = c->motor_current_limit;
    if (!fa__given(c, "rig", "max_current")) c->rig_max_current = c->motor_current_limit;
    if ((c->target == FA_TARGET_RIG || fa__given(c, "rig", "baud")) && fa_config_rig_min_baud(c) > (double)c->rig_baud)
        return fa__fail_key(p, "rig", "baud", "%s", fa__baud_message(c));
    if (!fa__given(c, "rig", "max_deflection")) c->rig_max_deflection = c->beam_max_deflection;
    if (!fa__given(c, "rig", "sample_timeout_periods")) {
        double periods = ceil(c->rig_watchdog / c->inner_period - 1e-9);   /* watchdog <= 60 s, period >= 10 us */
        c->rig_sample_timeout_periods = periods < 5 ? 5 : periods > 100000 ? 100000 : (int)periods;
    }
    if (fa__given(c, "inner", "H")) {
        if (c->inner_H.n != n)
            return fa__fail_key(p, "inner", "H", "[inner] H needs %d value%s (one per mass), got %d", n, n > 1 ? "s" : "", c->inner_H.n);
    } else c->inner_H = c->coupling_H;
    if (!fa__given(c, "inner", "h")) c->inner_h = c->coupling_h;
    /* [inner] design: a(z), b(z) are designed after loading (design/inner_config.h); here
     * only that the design has a current to work with */
    if (c->inner_design && !(fa_config_inner_design_current(c) > 0.0))
        return fa__fail_key(p, "inner", "design", "[inner] design: the Coulomb compensation (%g A) leaves no current "
                            "within the limit (%g A)", fmax(c->inner_coulomb_comp_pos, c->inner_coulomb_comp_neg),
                            fmin(c->inner_current_limit, c->motor_current_limit));
    return 0;
}

/* [scheme]: the outer period, R(z), the controller choice, the PID's range, the feedforward. */
static int fa__validate_scheme(fa_parse_ctx *p, int n)
{
    fa_config *c = p->cfg;
    if (!fa__given(c, "scheme", "period")) c->outer_period = c->inner_period;
    {
        double ratio = c->outer_period / c->inner_period;
        if (fabs(ratio - floor(ratio + 0.5)) > 1e-9 * ratio || ratio < 0.5)
            return fa__fail_key(p, "scheme", "period", "[scheme] period (%g s) must be an integer multiple of [inner] period (%g s)",
                                c->outer_period, c->inner_period);
        if (ratio > FA_MAX_PERIOD_RATIO + 0.5)
            return fa__fail_key(p, "scheme", "period", "[scheme] period (%g s) is %.0f inner periods; at most %d", c->outer_period,
                                ratio, FA_MAX_PERIOD_RATIO);
    }
    if (fa__validate_size(p)) return -1;
    if (fa__given(c, "scheme", "R_num")) {
        if (c->scheme_R_den.v[0] == 0.0)
            return fa__fail_key(p, "scheme", "R_den", "[scheme] R_den must start with a non-zero coefficient");
        if (c->scheme_R_num.n > 17 || c->scheme_R_den.n > 17)
            return fa__fail_key(p, "scheme", "R_num", "[scheme] R(z) is limited to order 16");
    } else if (fa__given(c, "scheme", "R_den")) {
        return fa__fail_key(p, "scheme", "R_den", "[scheme] R_den given without R_num");
    }
    if (fa__validate_outer(p, n)) return -1;
    if (!(c->pid_out_min < c->pid_out_max))
        return fa__fail_key(p, "scheme", "out_max", "[scheme] out_max (%g) must be > out_min (%g)", c->pid_out_max, c->pid_out_min);
    if (c->ff_kind == FA_FF_EXPLICIT) {
        if (!fa__given(c, "scheme", "ff_coeffs"))
            return fa__fail_key(p, "scheme", "feedforward", "[scheme] feedforward = explicit needs ff_coeffs");
        if (c->ff_coeffs.n > 5)
            return fa__fail_key(p, "scheme", "ff_coeffs", "[scheme] ff_coeffs has %d values; at most 5 (θ..θ'''')", c->ff_coeffs.n);
    }
    return 0;
}

/* [trajectory]: the move's size, its sizing, the shaper. */
static int fa__validate_trajectory(fa_parse_ctx *p)
{
    fa_config *c = p->cfg;
    if (c->exp_kind == FA_EXP_TIP_TRAJECTORY && c->traj_kind != FA_TRAJ_STEP) {
        int ga = fa__given(c, "trajectory", "acceleration"), gd = fa__given(c, "trajectory", "max_deflection");
        if (c->traj_sizing == FA_SIZING_CLOSED_LOOP) {
            if (ga || fa__given(c, "trajectory", "acc_dd"))
                return fa__fail_key(p, "trajectory", ga ? "acceleration" : "acc_dd",
                                    "[trajectory] sizing = closed_loop sizes the move itself; remove %s",
                                    ga ? "acceleration" : "acc_dd");
            gd = 1;   /* the limit defaults to [beam] max_deflection */
        }
        if (ga && gd)
            return fa__fail_key(p, "trajectory", "max_deflection",
                                "[trajectory] give acceleration or max_deflection, not both");
        if (!ga && !gd && c->traj_end != c->traj_start)
            return fa__fail(p, p->line, "missing required key 'acceleration' (or 'max_deflection') in [trajectory]"), -1;
        if (c->traj_kind == FA_TRAJ_QUASI_PARABOLIC && !fa__given(c, "trajectory", "acc_dd") && !gd)
            return fa__fail(p, p->line, "missing required key 'acc_dd' (or 'max_deflection') in [trajectory] (type = quasi_parabolic)"), -1;
    }
    if (c->traj_shaper != 0) {
        if (c->exp_kind != FA_EXP_TIP_TRAJECTORY)
            return fa__fail_key(p, "trajectory", "shaper", "[trajectory] shaper shapes the tip trajectory; a motor_step "
                                "experiment has none");
        if (c->ff_kind != FA_FF_NONE && c->ff_kind != FA_FF_EXPLICIT)
            return fa__fail_key(p, "trajectory", "shaper", "[trajectory] shaper replaces the inverse-dynamics feedforward: "
                                "give [scheme] feedforward = explicit (ff_coeffs = 1: the motor follows the shaped "
                                "reference) or none");
        if (c->scheme_type == 3)
            return fa__fail_key(p, "trajectory", "shaper", "[trajectory] shaper: scheme 3 takes its mass references from "
                                "the designed feedforward; use scheme 1, 2 or standard");
    }
    return 0;
}

/* Any key of the section given (in the file or by --set). */
static int fa__section_given(const fa_config *c, const char *section)
{
    for (int k = 0; k < fa__n_keys; k++)
        if (!strcmp(fa_keys[k].section, section) && c->given[k]) return 1;
    return 0;
}

/* [inner] design computes a(z), b(z): given ones as well would be silently replaced.  Only a
 * design from --set overrides the file's a and b (the command line names what it changes). */
static int fa__validate_inner_design_conflict(fa_parse_ctx *p)
{
    const fa_config *c = p->cfg;
    if (!c->inner_design) return 0;
    int kd = fa__find_key("inner", "design");
    for (int j = 0; j < 2; j++) {
        const char *name = j ? "b" : "a";
        int kk = fa__find_key("inner", name);
        if (!c->given[kk] || (c->given[kd] == 2 && c->given[kk] != 2)) continue;
        char where[64];
        if (c->given[kd] == 2) snprintf(where, sizeof where, "--set");
        else snprintf(where, sizeof where, "line %d", c->line_of[kd]);
        return fa__fail_key(p, "inner", name, "[inner] %s and [inner] design = %s (%s) conflict: the design computes a(z), "
                            "b(z) for this motor; remove a and b, or remove design", name,
                            c->inner_design == 1 ? "paper" : "lead", where);
    }
    return 0;
}

int fa__validate(fa_parse_ctx *p)
{
    fa_config *c = p->cfg;
    static const char *const req[][2] = {{"motor", "K"}, {"motor", "J"}, {"motor", "current_limit"},
                                         {"inner", "a"}, {"inner", "b"}};
    if (!fa__section_given(c, "motor"))   /* the whole section, not its first key, is what is missing */
        return fa__fail(p, 0, "no [motor] section: it must give K, J and current_limit (docs/config.md)"), -1;
    if (fa__build_beam(p) || fa__validate_inner_design_conflict(p)) return -1;
    for (size_t r = 0; r < sizeof req / sizeof req[0]; r++)
        if (!fa__given(c, req[r][0], req[r][1]) &&
            !((c->inner_design || c->scheme_type == FA_SCHEME_STANDARD) && !strcmp(req[r][0], "inner")))
            return fa__fail(p, p->line, "missing required key '%s' in [%s]", req[r][1], req[r][0]), -1;
    if (fa__validate_beam(p) || fa__validate_inner(p, c->beam_B.n) || fa__validate_scheme(p, c->beam_B.n) ||
        fa__validate_trajectory(p))
        return -1;
    fa__check_plausible(p);
    if (c->exp_kind == FA_EXP_MOTOR_STEP && c->step_time >= c->sim_duration)
        return fa__fail_key(p, "experiment", "step_time", "[experiment] step_time (%g s) is not before the end of the simulation ([sim] duration = %g s)",
                            c->step_time, c->sim_duration);
    return 0;
}

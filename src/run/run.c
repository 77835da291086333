/* SPDX-License-Identifier: GPL-3.0-or-later */
/* run.c - the experiment loop, trace and summary; controllers with the closed loop. */
#include "run/run.h"
#include "run/verdict_row.h"

#include <errno.h>
#include <stdint.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config/ini.h"
#include "design/design.h"
#include "model/damping.h"
#include "model/discretize.h"
#include "design/schemes.h"
#include "analysis/loop_model.h"
#include "analysis/real_design.h"

/* ---------- trace ---------- */

void fa_trace_header(FILE *f, int n)
{
    fprintf(f, "t_s,theta_ref_rad,theta_nr_rad,theta_mr_rad,theta_m_rad");
    for (int i = 0; i < n; i++) fprintf(f, ",theta_%d_rad", i + 1);
    fprintf(f, ",tip_rad,current_cmd_A,current_A,i_comp_A,feedforward_rad,feedback_rad,deflection_rad,outer_update,motor_disturbance_rad\n");
}

void fa_trace_write(FILE *f, const fa_trace_row *r, int n)
{
    fprintf(f, "%.6f,%.17g,%.17g,%.17g,%.17g", r->t, r->theta_ref, r->theta_nr, r->theta_mr, r->theta_m);
    for (int i = 0; i < n; i++) fprintf(f, ",%.17g", r->theta[i]);
    fprintf(f, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%.17g\n", r->theta[n - 1], r->current_cmd, r->current,
            r->i_comp, r->feedforward, r->feedback, r->deflection, r->outer_update, r->motor_disturbance);
}

/* x with 9 significant digits, as %.9g writes it but for the last digit, which may be off by
 * one where x lies within about 1e-16 of halfway (the scaling by a power of ten rounds): the
 * value read back is within 5e-9 of x, relative (5.0000001e-9 at most).  Trailing zeros
 * dropped; the exponent form (d.ddde-05) below 1e-4 and from 1e9 on, as %g.  Zero, values
 * outside [1e-30, 1e30) and non-finite ones through printf.  Returns the end of what it
 * wrote (at most 16 chars). */
static const double fa__p10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
static char *fa__fmt9(char *p, double x)
{
    double ax = fabs(x);
    if (ax == 0.0) {   /* as printf: 0 and -0 */
        if (signbit(x)) *p++ = '-';
        *p++ = '0';
        return p;
    }
    if (!(ax >= 1e-290 && ax < 1e290)) return p + sprintf(p, "%.9g", x);
    if (x < 0.0) *p++ = '-';
    uint64_t bits;
    memcpy(&bits, &ax, sizeof bits);
    int b = (int)(bits >> 52) - 1022;   /* 2^(b-1) <= ax < 2^b (ax normal) */
    int e = (int)floor((double)(b - 1) * 0.30102999566398120);   /* 10^e <= ax < 10^(e+2) */
    double m = 0.0;
    for (int pass = 0; pass < 3; pass++) {
        int sc = 8 - e;   /* m = ax 10^sc in [1e8, 1e9) */
        double y = ax;
        for (; sc > 22; sc -= 22) y *= fa__p10[22];
        for (; sc < -22; sc += 22) y /= fa__p10[22];
        y = sc >= 0 ? y * fa__p10[sc] : y / fa__p10[-sc];
        m = (y + 0x1p52) - 0x1p52;   /* to the nearest integer (y < 2^52) */
        if (m >= 1e9) e++;
        else if (m < 1e8) e--;
        else break;
    }
    if (!(m >= 1e8 && m < 1e9)) return p + sprintf(p - (x < 0.0), "%.9g", x) - (x < 0.0);   /* not found (cannot happen) */
    char d[9];
    uint32_t v = (uint32_t)m;
    for (int i = 7; i >= 1; i -= 2) {   /* two digits at a time */
        uint32_t q = v / 100, r2 = v - 100 * q;
        d[i] = (char)('0' + r2 / 10), d[i + 1] = (char)('0' + r2 % 10), v = q;
    }
    d[0] = (char)('0' + v);
    int nd = 9;
    while (nd > 1 && d[nd - 1] == '0') nd--;
    if (e < -4 || e >= 9) {
        *p++ = d[0];
        if (nd > 1) { *p++ = '.'; for (int i = 1; i < nd; i++) *p++ = d[i]; }
        *p++ = 'e';
        *p++ = e < 0 ? '-' : '+';
        int ae = e < 0 ? -e : e;
        if (ae >= 100) *p++ = (char)('0' + ae / 100);
        *p++ = (char)('0' + ae / 10 % 10);
        *p++ = (char)('0' + ae % 10);
    } else if (e < 0) {
        *p++ = '0';
        *p++ = '.';
        for (int i = 0; i < -e - 1; i++) *p++ = '0';
        for (int i = 0; i < nd; i++) *p++ = d[i];
    } else {
        for (int i = 0; i <= e; i++) *p++ = i < nd ? d[i] : '0';
        if (nd > e + 1) { *p++ = '.'; for (int i = e + 1; i < nd; i++) *p++ = d[i]; }
    }
    return p;
}

/* t as %.6f writes it, without its trailing zeros (and the point when nothing follows it):
 * from the whole microseconds when t 1e6 is not near halfway between two (printf rounds the
 * exact value; the product is within 1e-6 of it here), else through printf. */
static char *fa__fmt_time(char *p, double t)
{
    double u = t * 1e6, w = (u + 0x1p52) - 0x1p52;
    if (t >= 0.0 && u < 1e15 && fabs(fabs(u - w) - 0.5) > 1e-3) {
        long us = (long)w, sec = us / 1000000, frac = us % 1000000;
        char tmp[24];
        int n = 0;
        do tmp[n++] = (char)('0' + sec % 10), sec /= 10; while (sec);
        while (n) *p++ = tmp[--n];
        if (frac) {
            int nd = 6;
            char d[6];
            for (int i = 5; i >= 0; i--) d[i] = (char)('0' + frac % 10), frac /= 10;
            while (d[nd - 1] == '0') nd--;
            *p++ = '.';
            for (int i = 0; i < nd; i++) *p++ = d[i];
        }
        return p;
    }
    char *q = p + sprintf(p, "%.6f", t);
    if (memchr(p, '.', (size_t)(q - p)) && isfinite(t)) {
        while (q[-1] == '0') q--;
        if (q[-1] == '.') q--;
    }
    return q;
}

char *fa_trace_format_compact(char *p, const fa_trace_row *r, int n)
{
    const double v[] = {r->theta_ref, r->theta_nr, r->theta_mr, r->theta_m};
    const double w[] = {r->current_cmd, r->current, r->i_comp, r->feedforward, r->feedback, r->deflection};
    p = fa__fmt_time(p, r->t);
    for (int i = 0; i < 4; i++) *p++ = ',', p = fa__fmt9(p, v[i]);
    for (int i = 0; i < n; i++) *p++ = ',', p = fa__fmt9(p, r->theta[i]);
    *p++ = ',';
    p = fa__fmt9(p, r->theta[n - 1]);
    for (int i = 0; i < 6; i++) *p++ = ',', p = fa__fmt9(p, w[i]);
    if (r->outer_update == 0 || r->outer_update == 1) *p++ = ',', *p++ = (char)('0' + r->outer_update), *p++ = ',';
    else p += sprintf(p, ",%d,", r->outer_update);
    p = fa__fmt9(p, r->motor_disturbance);
    *p++ = '\n';
    return p;
}

void fa_trace_write_as(FILE *f, const fa_trace_row *r, int n, int format)
{
    if (format != FA_TRACE_COMPACT) { fa_trace_write(f, r, n); return; }
    char buf[FA_TRACE_COMPACT_MAX];
    fwrite(buf, 1, (size_t)(fa_trace_format_compact(buf, r, n) - buf), f);
}

/* ---------- metrics (incremental: no history needed, usable in a real-time loop) ---------- */

/* The natural frequencies of the beam ascending (fa_beam_modes); their number, 0 when a mode is
 * not oscillatory or the modes are not independent. */
static int fa__modal_omega(const fa_config *c, double *omega)
{
    fa_arm arm;
    double Phi[FA_MAX_MASSES][FA_MAX_MASSES], Phi_inv[FA_MAX_MASSES][FA_MAX_MASSES];
    char err[200];
    fa_config_arm(c, &arm);
    return fa_beam_modes(&arm.beam, omega, Phi, Phi_inv, err, sizeof err) == 0 ? arm.beam.n : 0;
}

/* The modal split of the residual (fa_metrics): least squares over the kept samples. */
static void fa__residual_fit(const fa_metrics_acc *a, fa_metrics *m)
{
    int nm = a->n_modes, np = 1 + 2 * nm;
    double dt = a->T * (double)a->res_stride;
    m->n_modes = nm;
    for (int k = 0; k < nm; k++) m->tip_residual_omega[k] = a->modal_omega[k];
    m->tip_residual_fit_pct = -1.0;
    for (int k = 0; k < nm; k++) m->tip_residual_mode_pct[k] = -1.0;
    if (nm == 0 || a->n_res < 4 * np) return;
    gsl_matrix *X = gsl_matrix_alloc((size_t)a->n_res, (size_t)np), *V = gsl_matrix_alloc((size_t)np, (size_t)np);
    gsl_vector *y = gsl_vector_alloc((size_t)a->n_res), *c = gsl_vector_alloc((size_t)np), *S = gsl_vector_alloc((size_t)np);
    gsl_vector *work = gsl_vector_alloc((size_t)np);
    if (X && V && y && c && S && work) {
        for (long i = 0; i < a->n_res; i++) {
            double tau = (double)i * dt;
            gsl_matrix_set(X, (size_t)i, 0, 1.0);
            for (int k = 0; k < nm; k++) {
                gsl_matrix_set(X, (size_t)i, (size_t)(1 + 2 * k), cos(a->modal_omega[k] * tau));
                gsl_matrix_set(X, (size_t)i, (size_t)(2 + 2 * k), sin(a->modal_omega[k] * tau));
            }
            gsl_vector_set(y, (size_t)i, a->res_v[i]);
        }
        gsl_matrix *U = gsl_matrix_alloc((size_t)a->n_res, (size_t)np);
        if (U) {
            gsl_matrix_memcpy(U, X);
            gsl_error_handler_t *old = gsl_set_error_handler_off();
            if (gsl_linalg_SV_decomp(U, V, S, work) == 0) {
                /* drop directions within 1e-10 of the largest (modes too close to tell apart) */
                double smax = gsl_vector_get(S, 0);
                for (int j = 0; j < np; j++)
                    if (gsl_vector_get(S, (size_t)j) < 1e-10 * smax) gsl_vector_set(S, (size_t)j, 0.0);
                if (gsl_linalg_SV_solve(U, V, S, y, c) == 0) {
                    double misfit = 0.0;
                    for (int k = 0; k < nm; k++) m->tip_residual_mode_pct[k] = 0.0;
                    for (long i = 0; i < a->n_res; i++) {
                        double tau = (double)i * dt, fit = gsl_vector_get(c, 0);
                        for (int k = 0; k < nm; k++) {
                            double ac = gsl_vector_get(c, (size_t)(1 + 2 * k)), as = gsl_vector_get(c, (size_t)(2 + 2 * k));
                            double env = 100.0 * hypot(ac, as) / a->scale;
                            if (env > m->tip_residual_mode_pct[k]) m->tip_residual_mode_pct[k] = env;
                            fit += ac * cos(a->modal_omega[k] * tau) + as * sin(a->modal_omega[k] * tau);
                        }
                        misfit = fmax(misfit, fabs(a->res_v[i] - fit));
                    }
                    m->tip_residual_fit_pct = 100.0 * misfit / a->scale;
                }
            }
            gsl_set_error_handler(old);
            gsl_matrix_free(U);
        }
    }
    if (X) gsl_matrix_free(X);
    if (V) gsl_matrix_free(V);
    if (y) gsl_vector_free(y);
    if (c) gsl_vector_free(c);
    if (S) gsl_vector_free(S);
    if (work) gsl_vector_free(work);
}

void fa_metrics_init(fa_metrics_acc *a, const fa_config *c)
{
    memset(a, 0, sizeof *a);
    if (c->exp_kind != FA_EXP_MOTOR_STEP) a->n_modes = fa__modal_omega(c, a->modal_omega);
    /* residual samples after arrival: every stride-th, so the rest of the run fits the buffer */
    a->res_stride = 1 + (long)(c->sim_duration / c->inner_period / FA_METRICS_WINDOW);
    a->T = c->inner_period;
    a->motor_step = c->exp_kind == FA_EXP_MOTOR_STEP;
    if (a->motor_step) {
        a->target = c->step_amplitude;
        a->scale = fabs(c->step_amplitude) > 0 ? fabs(c->step_amplitude) : 1.0;
        a->t_start = c->step_time;
    } else {
        a->target = c->traj_end;
        a->scale = fabs(c->traj_end - c->traj_start) > 0 ? fabs(c->traj_end - c->traj_start) : 1.0;
        a->t_start = c->traj_t0;
    }
    a->dir = a->target >= (a->motor_step ? 0.0 : c->traj_start) ? 1.0 : -1.0;
    a->window = (int)(0.05 / a->T);
    if (a->window < 1) a->window = 1;
    if (a->window > FA_METRICS_WINDOW) a->window = FA_METRICS_WINDOW;
    a->last_out_2 = a->last_out_5 = a->last_out_1 = -1.0;
    a->end_ref = c->traj_end;
    a->err_check = a->t_arrive = -1.0;
    a->t_check = c->tip_error_check_time > 0.0 ? a->t_start + c->tip_error_check_time : -1.0;   /* -1: on arrival */
    a->allowance = c->settling_allowance;
    a->t_dist = INFINITY;
    if (c->motor_disturbance != 0.0) a->t_dist = c->motor_disturbance_time;
    if (c->tip_disturbance != 0.0 && c->tip_disturbance_time < a->t_dist) a->t_dist = c->tip_disturbance_time;
    a->dist_peak = a->dist_ise = -1.0;
    a->band_1 = 0.01 * a->scale;
    a->band_2 = 0.02 * a->scale;
    a->band_5 = 0.05 * a->scale;
    a->arrive_tol = 1e-9 * a->scale;
    a->half_T = 0.5 * a->T;
    fa_verdict_init(&a->verdict, c);
}

/* fa_metrics_add's body, forced inline into fa_run's loop (the exported function wraps it):
 * the call, its prologue and epilogue were a share of the period.  (The control period,
 * fa_runner_step, stays a call: forced inline into the loop too it cost more than it saved,
 * by instruction count, the loop's registers spilling.) */
#if defined(__GNUC__)
#define FA__RUN_INLINE static inline __attribute__((always_inline))
#else
#define FA__RUN_INLINE static inline
#endif

FA__RUN_INLINE void fa__metrics_add(fa_metrics_acc *a, const fa_trace_row *r, int n_masses)
{
    /* the row's values once (the stores below could alias them) */
    const double t = r->t, tip = r->theta[n_masses - 1], theta_m = r->theta_m, theta_ref = r->theta_ref,
                 theta_nr = r->theta_nr, theta_mr = r->theta_mr, current = r->current, defl = fabs(r->deflection);
    const int motor_step = a->motor_step;
    const double y = motor_step ? theta_m : tip, e = motor_step ? 0.0 : tip - theta_ref;
    fa_verdict_acc *v = &a->verdict;
    /* The verdict's two tests of the row, made once for both: the output's distance from its
     * target (the same target, the step or the move's end, in both), and whether the reference
     * is still away from its end (for a move, the same end and tolerance as a->end_ref and
     * a->arrive_tol: both 1e-9 of the same scale). */
    const double dev = fa__verdict_dev(v, y);
    const int away = fa__verdict_away(v, theta_ref);
    a->ise += e * e * a->T;
    if (defl > a->max_defl) a->max_defl = defl;
    if (fabs(current) > a->peak_current) a->peak_current = fabs(current);
    if (t >= a->t_start) {
        if (dev > a->band_1) a->last_out_1 = t;
        if (dev > a->band_2) a->last_out_2 = t;
        if (dev > a->band_5) a->last_out_5 = t;
        double o = (y - a->target) * a->dir;
        if (o > a->peak_over) a->peak_over = o;
    }
    if (!motor_step) {
        /* dev is |tip - end| here (y is the tip, the target the move's end) */
        double track = fabs(tip - theta_nr);
        if (track > a->max_track) a->max_track = track;
        /* ripple: the largest deviation once the reference has arrived */
        if (away) a->ripple = 0.0, a->t_arrive = -1.0, a->n_res = 0;
        else {
            if (dev > a->ripple) a->ripple = dev;
            if (a->t_arrive < 0.0) a->t_arrive = t, a->res_t0 = t;
            /* kept for the modal split of the residual (fa__residual_fit): every res_stride-th
             * period since arrival, j = floor((t - t0) / T + 0.5) */
            if (a->n_res < FA_METRICS_WINDOW) {
                int keep = a->res_stride == 1;
                if (!keep) {
                    double u = (t - a->res_t0) / a->T + 0.5;
                    long j = u >= 0.0 ? (long)u : (long)floor(u);
                    keep = j % a->res_stride == 0;
                }
                if (keep) a->res_v[a->n_res++] = tip - a->end_ref;
            }
        }
        if (a->err_check < 0.0) {
            double tc = a->t_check >= 0.0 ? a->t_check : a->t_arrive >= 0.0 ? a->t_arrive + a->allowance : INFINITY;
            if (t >= tc - a->half_T) a->err_check = dev;
        }
        if (t >= a->t_dist - a->half_T) {
            if (a->dist_peak < 0.0) a->dist_peak = a->dist_ise = 0.0;
            if (track > a->dist_peak) a->dist_peak = track;
            a->dist_ise += (tip - theta_nr) * (tip - theta_nr) * a->T;
        }
    }
    /* the verdict's row (fa_verdict_add_row), inline with the tests above */
    fa__verdict_add_tested(v, t, away, dev, motor_step ? theta_m - theta_mr : tip - theta_nr, current);
    fa__verdict_states(v, theta_m - theta_mr, r->theta, theta_m, n_masses);
    a->ring_tip[a->ring_i] = tip;
    a->ring_motor[a->ring_i] = theta_m;
    if (++a->ring_i >= a->window) a->ring_i = 0;
    a->t_last = t;
    a->n++;
}

void fa_metrics_add(fa_metrics_acc *a, const fa_trace_row *r, int n_masses)
{
    fa__metrics_add(a, r, n_masses);
}

/* settling: time from the start after which the signal stays in its band; -1 if it was
 * not in it for the dwell (one period of the first mode) before the last sample */
static double fa__settled(const fa_metrics_acc *a, double last_out)
{
    double from = last_out < 0 ? a->t_start : last_out + a->T;
    if (last_out >= a->t_last || a->t_last - from < a->verdict.dwell - 0.5 * a->T) return -1.0;
    return from - a->t_start;
}

void fa_metrics_finish(const fa_metrics_acc *a, fa_metrics *m)
{
    memset(m, 0, sizeof *m);
    m->n_rows = a->n;
    m->tip_ise = a->ise;
    m->max_deflection = a->max_defl;
    m->peak_current = a->peak_current;
    long w = a->n < a->window ? a->n : a->window;
    for (long k = 0; k < w; k++) { m->final_tip += a->ring_tip[k] / (double)w; m->final_motor += a->ring_motor[k] / (double)w; }
    if (a->motor_step) {
        m->motor_settling_1pct = fa__settled(a, a->last_out_1);
        m->motor_settling_5pct = fa__settled(a, a->last_out_5);
        m->motor_sse = a->target - m->final_motor;
        m->motor_overshoot_pct = 100.0 * a->peak_over / a->scale;
        m->tip_settling_2pct = m->tip_settling_5pct = -1;
    } else {
        m->motor_settling_1pct = -1;
        m->tip_settling_2pct = fa__settled(a, a->last_out_2);
        m->tip_settling_5pct = fa__settled(a, a->last_out_5);
        m->tip_overshoot_pct = 100.0 * a->peak_over / a->scale;
        m->tip_sse = a->target - m->final_tip;
    }
    m->tip_error_at_check = a->err_check;
    m->tip_error_check_time = a->t_check >= 0.0 ? a->t_check - a->t_start
                              : a->t_arrive >= 0.0 ? a->t_arrive + a->allowance - a->t_start : -1.0;
    m->tip_ripple_pct = 100.0 * a->ripple / a->scale;
    fa__residual_fit(a, m);
    m->tip_max_tracking_error = a->max_track;
    m->dist_peak = a->dist_peak;
    m->dist_ise = a->dist_ise;
    fa_verdict_finish(&a->verdict, a->max_defl, &m->verdict);
}

static void fa__kv(FILE *f, const char *k, double v, const char *unit_comment)
{
    fprintf(f, "%s = %.6g%s%s\n", k, v, unit_comment ? "   ; " : "", unit_comment ? unit_comment : "");
}

/* What the experiment was and its limits, for readers of the summary such as plot-trace. */
static void fa__write_context(FILE *f, const fa_config *c, const fa_controllers *ctl)
{
    static const char *const traj[] = {"parabolic", "quasi_parabolic", "step"};
    fprintf(f, "n_masses = %d\n", c->beam_B.n);
    if (c->exp_kind == FA_EXP_MOTOR_STEP) {
        fa__kv(f, "step_amplitude_rad", c->step_amplitude, "rad, the motor reference step");
        fa__kv(f, "step_time_s", c->step_time, "s");
    } else {
        fprintf(f, "trajectory = %s\n", c->traj_kind >= 0 && c->traj_kind <= 2 ? traj[c->traj_kind] : "?");
        fa__kv(f, "move_start_rad", c->traj_start, "rad");
        fa__kv(f, "move_end_rad", c->traj_end, "rad");
        fa__kv(f, "move_t0_s", c->traj_t0, "s, the move starts");
        if (ctl->shaper.n > 0) {
            static const char *const sk[] = {"none", "zv", "zvd", "ei"};
            fprintf(f, "shaper = %s\nshaper_impulses = %d\n", sk[ctl->shaper_kind & 3], ctl->shaper.n);
            fa__kv(f, "shaper_duration_s", (double)fa_shaper_duration(&ctl->shaper), "s, added to the move");
            fprintf(f, "shaper_modes_rad_s =");
            for (int k = 0; k < ctl->shaper_n_modes; k++) fprintf(f, " %.6g", ctl->shaper_omega[k]);
            fprintf(f, "\n");
        }
        if (isfinite(ctl->design_deflection))
            fa__kv(f, "design_deflection_rad", ctl->design_deflection, "rad, peak |theta_m - tip| the design predicts for the move");
    }
    fa__kv(f, "current_limit_A", c->motor_current_limit, "A, amplifier saturation");
    /* deflection_limit_rad ([beam] max_deflection) is written once, with the verdicts */
}

void fa_metrics_write_ini(FILE *f, const fa_config *c, const fa_controllers *ctl, const fa_metrics *m)
{
    fprintf(f, "; flexarm-run summary (times from the start of the move or step; -1 = did not settle)\n");
    char *esc = malloc(8 * FA_PATH_MAX);   /* strings as INI values (ini.h): no key can be added */
    if (!esc) return;
    fprintf(f, "[summary]\nconfig = %s\n", fa_ini_escape(c->name, esc, 8 * FA_PATH_MAX));
    fprintf(f, "config_file = %s\nexperiment = %s\nsamples = %ld\n", fa_ini_escape(c->path, esc, 8 * FA_PATH_MAX),
            c->exp_kind == FA_EXP_MOTOR_STEP ? "motor_step" : "tip_trajectory", m->n_rows);
    free(esc);
    fa__kv(f, "inner_period_s", c->inner_period, "s");
    fa__kv(f, "outer_period_s", c->outer_period, "s");
    fa__write_context(f, c, ctl);
    if (c->exp_kind == FA_EXP_MOTOR_STEP) {
        fa__kv(f, "motor_settling_time_1pct_s", m->motor_settling_1pct, "s, within 1 % of the step");
        fa__kv(f, "motor_settling_time_5pct_s", m->motor_settling_5pct, "s, within 5 % of the step");
        fa__kv(f, "motor_steady_state_error_rad", m->motor_sse, "rad, step - mean of the last 50 ms");
        fa__kv(f, "motor_overshoot_pct", m->motor_overshoot_pct, "% of the step");
        fa__kv(f, "final_motor_rad", m->final_motor, "rad");
    } else {
        fa__kv(f, "trajectory_acceleration_rad_s2", ctl->acceleration, "rad/s^2");
        fa__kv(f, "trajectory_duration_s", fa_controllers_trajectory_duration(ctl), "s");
        if (ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC) fa__kv(f, "trajectory_acc_dd_rad_s4", ctl->acc_dd, "rad/s^4");
        fa__kv(f, "tip_settling_time_2pct_s", m->tip_settling_2pct, "s, within 2 % of the move");
        fa__kv(f, "tip_settling_time_5pct_s", m->tip_settling_5pct, "s, within 5 % of the move");
        fa__kv(f, "tip_overshoot_pct", m->tip_overshoot_pct, "% of the move");
        fa__kv(f, "tip_steady_state_error_rad", m->tip_sse, "rad, end - mean of the last 50 ms");
        fa__kv(f, "final_tip_rad", m->final_tip, "rad");
        fa__kv(f, "tip_error_check_time_s", m->tip_error_check_time,
               c->tip_error_check_time > 0.0 ? "s after the move started ([experiment] tip_error_check_time)"
                                             : "s after the move started (end of the move + settling_allowance)");
        fa__kv(f, "tip_error_at_check_rad", m->tip_error_at_check, "rad, |tip - end| at tip_error_check_time_s (-1: not reached)");
        fa__kv(f, "tip_error_at_check_pct", m->tip_error_at_check < 0 ? -1.0 : 100.0 * m->tip_error_at_check / fabs(c->traj_end - c->traj_start),
               "% of the move");
        fa__kv(f, "tip_ripple_pct", m->tip_ripple_pct, "% of the move, largest |tip - end| after the reference arrived");
        for (int k = 0; k < m->n_modes; k++) {
            char key[48], cm[160];
            snprintf(key, sizeof key, "tip_residual_mode%d_pct", k + 1);
            snprintf(cm, sizeof cm, "%% of the move, mode %d's part of tip - end after the reference arrived (amplitude "
                     "of a least-squares sinusoid at %.4g rad/s)", k + 1, m->tip_residual_omega[k]);
            fa__kv(f, key, m->tip_residual_mode_pct[k], cm);
        }
        if (m->n_modes > 0)
            fa__kv(f, "tip_residual_fit_pct", m->tip_residual_fit_pct, "% of the move, largest misfit of that modal fit");
        fa__kv(f, "tip_max_tracking_error_rad", m->tip_max_tracking_error, "rad, max |tip - theta_nr|");
        if (m->dist_peak >= 0) {
            fa__kv(f, "disturbance_peak_error_rad", m->dist_peak, "rad, max |tip - theta_nr| from the first disturbance on");
            fa__kv(f, "disturbance_ise", m->dist_ise, "rad^2 s, integral of (tip - theta_nr)^2 from the first disturbance on");
        }
        if (ctl->outer.scheme == FA_SCHEME_STANDARD) fprintf(f, "scheme = standard\n");
        else fprintf(f, "scheme = %d\n", ctl->outer.scheme);
        if (ctl->outer_note[0]) fprintf(f, "outer_design = %s\n", ctl->outer_note);
        if (ctl->n_cl_poles) {
            fprintf(f, "closed_loop_poles =");
            for (int i = 0; i < ctl->n_cl_poles; i++)
                fprintf(f, " %.6g%+.6gj", ctl->cl_pole_re[i], ctl->cl_pole_im[i]);
            fprintf(f, "   ; rad/s, designed loop with M(s) = 1\n");
        }
        if (ctl->outer.scheme == 3) {
            fprintf(f, "lambda =");
            for (int i = 0; i < 2 * ctl->n_masses; i++) fprintf(f, " %.7g", ctl->lambda[i]);
            fprintf(f, "   ; Lambda1 then Lambda2\n");
        }
        fprintf(f, "payload_scale = %.6g\npayload_retuned = %s\n", c->payload_scale, ctl->payload_retuned ? "true" : "false");
        if (c->stiffness_scale != 1.0) fprintf(f, "stiffness_scale = %.6g   ; the simulated beam's stiffness\n", c->stiffness_scale);
    }
    fa__kv(f, "tip_ise", m->tip_ise, "rad^2 s, integral of (tip - desired)^2");
    fa__kv(f, "max_deflection_rad", m->max_deflection, "rad, max |theta_m - tip|");
    fa__kv(f, "peak_current_A", m->peak_current, "A, applied");
}

void fa_metrics_print(FILE *f, const fa_config *c, const fa_metrics *m)
{
    char name[4 * FA_NAME_MAX];
    fprintf(f, "%s: %ld samples\n", fa_ini_escape(c->name, name, sizeof name), m->n_rows);
    if (c->exp_kind == FA_EXP_MOTOR_STEP) {
        fprintf(f, "  motor settling (1 %%)      %.4f s\n", m->motor_settling_1pct);
        fprintf(f, "  motor steady-state error  %.3g mrad\n", 1e3 * m->motor_sse);
        fprintf(f, "  motor overshoot           %.2f %%\n", m->motor_overshoot_pct);
    } else {
        fprintf(f, "  tip settling (2 %% / 5 %%)  %.4f s / %.4f s\n", m->tip_settling_2pct, m->tip_settling_5pct);
        fprintf(f, "  tip overshoot             %.2f %%\n", m->tip_overshoot_pct);
        fprintf(f, "  tip steady-state error    %.3g mrad\n", 1e3 * m->tip_sse);
    }
    fprintf(f, "  tip ISE                   %.4g rad^2 s\n", m->tip_ise);
    fprintf(f, "  max deflection            %.1f mrad", 1e3 * m->max_deflection);
    if (c->exp_kind == FA_EXP_TIP_TRAJECTORY && fa_config_given(c, "trajectory", "max_deflection") &&
        m->max_deflection > c->traj_max_deflection)
        fprintf(f, "  (%.2f x the %.0f mrad the move was sized for: feedback and the inner loop's lag add to it)",
                m->max_deflection / c->traj_max_deflection, 1e3 * c->traj_max_deflection);
    fprintf(f, "\n");
    fprintf(f, "  peak current              %.3f A\n", m->peak_current);
}

/* ---------- one control period ---------- */

void fa_runner_init(fa_runner *r, const fa_config *c, const fa_controllers *ctl, const fa_sample *first)
{
    int n = ctl->n_masses;
    fa_real th[FLEXARM_MAX_MASSES];
    memset(r, 0, sizeof *r);
    r->cfg = c;
    r->ctl = ctl;
    fa_inner_loop_reset(&ctl->inner, &r->inner, first->theta_m);
    for (int i = 0; i < n; i++) th[i] = (fa_real)first->theta[i];
    fa_traj_sample p0 = fa_controllers_trajectory(ctl, 0.0);
    fa_outer_reset(&ctl->outer, &r->outer, &p0, th);
    r->theta_mr = first->theta_m;
    /* the motor disturbance's start, once: half a period early, so that the sample nearest it applies it */
    r->dist_from = ctl->motor_disturbance != 0.0 ? ctl->motor_disturbance_time - 0.5 * c->inner_period : INFINITY;
}

/* The sample's angles as the blocks' fa_real: the sample's own array when fa_real is double. */
#define FA__THETA(smp, buf, n) \
    (sizeof(fa_real) == sizeof(double) ? (const fa_real *)(const void *)(smp)->theta : fa__theta_copy((smp), (buf), (n)))
static inline const fa_real *fa__theta_copy(const fa_sample *smp, fa_real *buf, int n)
{
    for (int i = 0; i < n; i++) buf[i] = (fa_real)smp->theta[i];
    return buf;
}

static inline double fa__runner_outer(fa_runner *r, const fa_sample *smp, fa_trace_row *row)
{
    const fa_config *c = r->cfg;
    const fa_controllers *ctl = r->ctl;
    int n = ctl->n_masses;
    double t = r->k * c->inner_period, theta_ref;
    int outer = ctl->outer_ratio == 1 || r->k % ctl->outer_ratio == 0;   /* no division when every period is one */
    if (c->exp_kind == FA_EXP_MOTOR_STEP) {
        theta_ref = t >= c->step_time ? c->step_amplitude : 0.0;
        r->theta_mr = theta_ref;
        r->theta_nr = 0.0;
        r->ff = theta_ref;
        r->fb = 0.0;
    } else {
        fa_traj_sample p = fa_controllers_trajectory_inline(ctl, t);
        theta_ref = p.pos;
        if (outer) {
            fa_real buf[FLEXARM_MAX_MASSES];
            const fa_real *th = FA__THETA(smp, buf, n);
            /* the inner-loop compensation reads the move `preview` ahead (outer.h) */
            fa_traj_sample ahead;
            const fa_traj_sample *pa = &p;
            if (ctl->outer.preview > 0.0) ahead = fa_controllers_trajectory_inline(ctl, t + ctl->outer.preview), pa = &ahead;
            r->theta_mr = fa_outer_step_ahead(&ctl->outer, &r->outer, &p, pa, th);
            r->theta_nr = r->outer.theta_nr;
            r->ff = r->outer.ff;
            r->fb = r->outer.fb;
        }
    }
    /* δ1 (eq. 74): the motor settles at θmr + δ1, an error the outer loop must remove */
    double dist = t >= r->dist_from ? ctl->motor_disturbance : 0.0;
    /* every field, the unused masses' angles 0 (as a cleared row) */
    row->t = t;
    row->theta_ref = theta_ref;
    row->theta_nr = r->theta_nr;
    row->theta_mr = r->theta_mr + dist;
    row->theta_m = smp->theta_m;
    static const double zero[FA_MAX_MASSES];
    memcpy(row->theta, zero, sizeof row->theta);
    for (int i = 0; i < n; i++) row->theta[i] = smp->theta[i];
    row->current_cmd = 0.0;
    row->current = smp->current;
    row->i_comp = 0.0;
    row->feedforward = r->ff;
    row->feedback = r->fb;
    row->deflection = smp->theta_m - smp->theta[n - 1];
    row->outer_update = outer;
    row->motor_disturbance = dist;
    r->k++;
    return row->theta_mr;
}

double fa_runner_outer_step(fa_runner *r, const fa_sample *smp, fa_trace_row *row)
{
    return fa__runner_outer(r, smp, row);
}

double fa_runner_step(fa_runner *r, const fa_sample *smp, fa_trace_row *row)
{
    const fa_controllers *ctl = r->ctl;
    double theta_mr = fa__runner_outer(r, smp, row);
    fa_real buf[FLEXARM_MAX_MASSES];
    double i_cmd = fa_inner_loop_step(&ctl->inner, &r->inner, theta_mr, smp->theta_m, FA__THETA(smp, buf, ctl->n_masses));
    row->current_cmd = i_cmd;
    row->i_comp = r->inner.i_comp;
    return i_cmd;
}

/* ---------- the simulation loop ---------- */

volatile sig_atomic_t fa_run_stop;

int fa_run(const fa_config *c, const fa_controllers *ctl, fa_plant_io *io, const fa_run_opts *o, fa_metrics *m,
           char *err, size_t errlen)
{
    int n = ctl->n_masses, rc = 0;
    long steps = fa_config_samples(c), k, next_progress = steps / 10;
    fa_runner *r = malloc(sizeof *r);
    fa_metrics_acc *acc = malloc(sizeof *acc);
    fa_sample smp;
    fa_trace_row row;
    /* (the mass count's bounds also tell the compiler the loop's per-mass clamps never bind) */
    if (steps < 0 || ctl->outer_ratio < 1 || n < 1 || n > FA_MAX_MASSES) {
        free(r); free(acc);
        snprintf(err, errlen, "error: the run's sample count, period ratio or mass count is out of bounds");
        return 1;
    }
    if (!r || !acc) { free(r); free(acc); snprintf(err, errlen, "error: out of memory"); return 1; }
    memset(&smp, 0, sizeof smp);
    memset(&row, 0, sizeof row);
    fa_metrics_init(acc, c);
    if (o->trace) fa_trace_header(o->trace, n);
    /* the options are fixed for the run: read once, not reloaded after every call in the loop;
     * without progress no period is the next one to report */
    FILE *const trace = o->trace;
    void (*const on_row)(void *, const fa_trace_row *) = o->on_row;
    if (!o->progress) next_progress = -1;
    for (k = 0; k < steps; k++) {
        if (io->read(io->ctx, &smp)) { snprintf(err, errlen, "error: plant read failed at t = %.4f s", k * c->inner_period); rc = 1; break; }
        if (k == 0) fa_runner_init(r, c, ctl, &smp);
        double i_cmd = fa_runner_step(r, &smp, &row);
        fa__metrics_add(acc, &row, n);
        if (on_row) on_row(o->on_row_ctx, &row);
        if (trace && k % o->decimate == 0) {
            fa_trace_write_as(trace, &row, n, c->trace_format);
            if (ferror(trace)) {   /* the first failed write ends the run: no row is lost unseen */
                snprintf(err, errlen, "error: cannot write the trace: %s (the run stopped at t = %.4f s)", strerror(errno), row.t);
                rc = 1;
                break;
            }
        }
        /* |θm| <= 1e3 and a finite tip: with θm bounded so, the tip is finite exactly when the
         * row's deflection θm - tip is (computed already) */
        if (!(fabs(smp.theta_m) <= 1e3) || !isfinite(row.deflection)) {   /* also a non-finite θm */
            snprintf(err, errlen, "error: the simulation diverged at t = %.4f s (theta_m = %g rad)", row.t, smp.theta_m);
            rc = 1;
            break;
        }
        if (k == next_progress) {
            fprintf(stderr, "\r%3ld %%", 100 * k / steps);
            next_progress += steps / 10;
        }
        if (io->command(io->ctx, i_cmd)) { snprintf(err, errlen, "error: plant command failed at t = %.4f s", row.t); rc = 1; break; }
        if (fa_run_stop) {   /* the row is complete: stop here */
            snprintf(err, errlen, "interrupted by signal %d at t = %.4f s", (int)fa_run_stop, row.t);
            rc = FA_RUN_INTERRUPTED;
            break;
        }
    }
    if (o->progress) fprintf(stderr, "\r      \r");
    fa_metrics_finish(acc, m);
    free(r);
    free(acc);
    return rc;
}


/* ---------- controllers with the closed loop ---------- */

const fa_controllers_loop fa_run_loop = {fa_loop_model_inner_ff_loop, fa_sizing_closed_loop, fa_real_design};

int fa_controllers_build(const fa_config *c, const fa_arm *arm, fa_controllers *ctl, char *err, size_t errlen)
{
    return fa_controllers_design(c, arm, &fa_run_loop, ctl, err, errlen);
}

int fa_controllers_resize(const fa_config *c, const fa_design *dff, fa_controllers *ctl, double acc, double snap)
{
    return fa_controllers_reschedule(c, dff, &fa_run_loop, ctl, acc, snap);
}

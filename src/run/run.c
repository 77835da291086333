/* SPDX-License-Identifier: GPL-3.0-or-later */
/* run.c - controllers from a config, the experiment loop, trace and summary. */
#include "run/run.h"

#include <errno.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config/ini.h"
#include "design/design.h"
#include "model/discretize.h"
#include "design/schemes.h"
#include "analysis/loop_model.h"

void fa_config_sim_opts(const fa_config *cfg, fa_sim_opts *o)
{
    memset(o, 0, sizeof *o);
    o->T = cfg->inner_period;
    o->substeps = cfg->sim_substeps;
    o->method = cfg->sim_method;
    o->delay = cfg->inner_delay;
    o->clamp_tip = cfg->exp_kind == FA_EXP_MOTOR_STEP && cfg->clamp_tip;
    o->encoder_cpr = cfg->encoder_cpr;
    o->tip_noise_std = cfg->tip_noise_std;
    o->seed = cfg->seed;
    o->payload_scale = cfg->payload_scale;
    o->stiffness_scale = cfg->stiffness_scale;
    o->theta_m0 = cfg->exp_kind == FA_EXP_TIP_TRAJECTORY ? cfg->traj_start : 0.0;
    o->tip_perturb = cfg->tip_disturbance;
    o->tip_perturb_time = cfg->tip_disturbance_time;
}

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
            snprintf(err, errlen, "%s: error: [scheme] R(z) cannot be factored into second-order sections (%s)", c->path,
                     r == -2 ? "order too high" : "root finding failed");
            return -1;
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

/* ---------- metrics (incremental: no history needed, usable in a real-time loop) ---------- */

/* The natural frequencies of the beam, sqrt(-eig(M^-1 A)) ascending; their number (0 when
 * the eigenproblem fails or a mode is not oscillatory). */
static int fa__modal_omega(const fa_config *c, double *omega)
{
    fa_arm arm;
    fa_config_arm(c, &arm);
    const fa_beam *b = &arm.beam;
    int n = b->n, ok = 0, sg;
    if (n < 1 || n > FA_MAX_MASSES) return 0;
    gsl_matrix *Mm = gsl_matrix_alloc((size_t)n, (size_t)n), *K = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_matrix *Ri = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_permutation *perm = gsl_permutation_alloc((size_t)n);
    gsl_vector_complex *ev = gsl_vector_complex_alloc((size_t)n);
    gsl_eigen_nonsymm_workspace *ws = gsl_eigen_nonsymm_alloc((size_t)n);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    if (Mm && K && Ri && perm && ev && ws) {
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) gsl_matrix_set(Mm, (size_t)i, (size_t)j, b->M[i][j]);
        if (gsl_linalg_LU_decomp(Mm, perm, &sg) == 0 && gsl_linalg_LU_invert(Mm, perm, Ri) == 0) {
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    double v = 0.0;
                    for (int k = 0; k < n; k++) v += gsl_matrix_get(Ri, (size_t)i, (size_t)k) * b->A[k][j];
                    gsl_matrix_set(K, (size_t)i, (size_t)j, v);
                }
            if (gsl_eigen_nonsymm(K, ev, ws) == 0) {
                ok = 1;
                for (int i = 0; i < n; i++) {
                    double lr = GSL_REAL(gsl_vector_complex_get(ev, (size_t)i));
                    if (!(lr < 0.0)) ok = 0;
                    omega[i] = sqrt(fabs(lr));
                }
                for (int i = 1; i < n; i++)
                    for (int j = i; j > 0 && omega[j] < omega[j - 1]; j--) {
                        double t = omega[j]; omega[j] = omega[j - 1]; omega[j - 1] = t;
                    }
            }
        }
    }
    gsl_set_error_handler(old);
    if (Mm) gsl_matrix_free(Mm);
    if (K) gsl_matrix_free(K);
    if (Ri) gsl_matrix_free(Ri);
    if (perm) gsl_permutation_free(perm);
    if (ev) gsl_vector_complex_free(ev);
    if (ws) gsl_eigen_nonsymm_free(ws);
    return ok ? n : 0;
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
    fa_verdict_init(&a->verdict, c);
}

void fa_metrics_add(fa_metrics_acc *a, const fa_trace_row *r, int n_masses)
{
    double tip = r->theta[n_masses - 1], y = a->motor_step ? r->theta_m : tip;
    double e = a->motor_step ? 0.0 : tip - r->theta_ref;
    a->ise += e * e * a->T;
    if (fabs(r->deflection) > a->max_defl) a->max_defl = fabs(r->deflection);
    if (fabs(r->current) > a->peak_current) a->peak_current = fabs(r->current);
    if (r->t >= a->t_start) {
        double dev = fabs(y - a->target);
        if (dev > 0.01 * a->scale) a->last_out_1 = r->t;
        if (dev > 0.02 * a->scale) a->last_out_2 = r->t;
        if (dev > 0.05 * a->scale) a->last_out_5 = r->t;
        double o = (y - a->target) * a->dir;
        if (o > a->peak_over) a->peak_over = o;
    }
    if (!a->motor_step) {
        double track = fabs(tip - r->theta_nr), dev = fabs(tip - a->end_ref);
        if (track > a->max_track) a->max_track = track;
        /* ripple: the largest deviation once the reference has arrived */
        if (fabs(r->theta_ref - a->end_ref) > 1e-9 * a->scale) a->ripple = 0.0, a->t_arrive = -1.0, a->n_res = 0;
        else {
            if (dev > a->ripple) a->ripple = dev;
            if (a->t_arrive < 0.0) a->t_arrive = r->t, a->res_t0 = r->t;
            /* kept for the modal split of the residual (fa__residual_fit) */
            long j = (long)floor((r->t - a->res_t0) / a->T + 0.5);
            if (j % a->res_stride == 0 && a->n_res < FA_METRICS_WINDOW) a->res_v[a->n_res++] = tip - a->end_ref;
        }
        double tc = a->t_check >= 0.0 ? a->t_check : a->t_arrive >= 0.0 ? a->t_arrive + a->allowance : INFINITY;
        if (a->err_check < 0.0 && r->t >= tc - 0.5 * a->T) a->err_check = dev;
        if (r->t >= a->t_dist - 0.5 * a->T) {
            if (a->dist_peak < 0.0) a->dist_peak = a->dist_ise = 0.0;
            if (track > a->dist_peak) a->dist_peak = track;
            a->dist_ise += (tip - r->theta_nr) * (tip - r->theta_nr) * a->T;
        }
    }
    fa_verdict_add(&a->verdict, r->t, r->theta_ref, a->motor_step ? r->theta_m - r->theta_mr : tip - r->theta_nr, y,
                   r->current);
    double defl[FA_MAX_MASSES];
    for (int k = 0; k < n_masses && k < FA_MAX_MASSES; k++) defl[k] = r->theta[k] - r->theta_m;
    fa_verdict_add_states(&a->verdict, r->theta_m - r->theta_mr, defl, n_masses);
    a->ring_tip[a->n % a->window] = tip;
    a->ring_motor[a->n % a->window] = r->theta_m;
    a->t_last = r->t;
    a->n++;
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
}

double fa_runner_outer_step(fa_runner *r, const fa_sample *smp, fa_trace_row *row)
{
    const fa_config *c = r->cfg;
    const fa_controllers *ctl = r->ctl;
    int n = ctl->n_masses;
    double t = r->k * c->inner_period, theta_ref;
    int outer = (r->k % ctl->outer_ratio) == 0;
    if (c->exp_kind == FA_EXP_MOTOR_STEP) {
        theta_ref = t >= c->step_time ? c->step_amplitude : 0.0;
        r->theta_mr = theta_ref;
        r->theta_nr = 0.0;
        r->ff = theta_ref;
        r->fb = 0.0;
    } else {
        fa_traj_sample p = fa_controllers_trajectory(ctl, t);
        theta_ref = p.pos;
        if (outer) {
            fa_real th[FLEXARM_MAX_MASSES];
            for (int i = 0; i < n; i++) th[i] = (fa_real)smp->theta[i];
            /* the inner-loop compensation reads the move `preview` ahead (outer.h) */
            fa_traj_sample pa = ctl->outer.preview > 0.0 ? fa_controllers_trajectory(ctl, t + ctl->outer.preview) : p;
            r->theta_mr = fa_outer_step_ahead(&ctl->outer, &r->outer, &p, &pa, th);
            r->theta_nr = r->outer.theta_nr;
            r->ff = r->outer.ff;
            r->fb = r->outer.fb;
        }
    }
    /* δ1 (eq. 74): the motor settles at θmr + δ1, an error the outer loop must remove */
    double dist = ctl->motor_disturbance != 0.0 && t >= ctl->motor_disturbance_time - 0.5 * c->inner_period
                      ? ctl->motor_disturbance : 0.0;
    memset(row, 0, sizeof *row);
    row->t = t;
    row->theta_ref = theta_ref;
    row->theta_nr = r->theta_nr;
    row->theta_mr = r->theta_mr + dist;
    row->theta_m = smp->theta_m;
    for (int i = 0; i < n; i++) row->theta[i] = smp->theta[i];
    row->current = smp->current;
    row->feedforward = r->ff;
    row->feedback = r->fb;
    row->deflection = smp->theta_m - smp->theta[n - 1];
    row->outer_update = outer;
    row->motor_disturbance = dist;
    r->k++;
    return row->theta_mr;
}

double fa_runner_step(fa_runner *r, const fa_sample *smp, fa_trace_row *row)
{
    const fa_controllers *ctl = r->ctl;
    int n = ctl->n_masses;
    double theta_mr = fa_runner_outer_step(r, smp, row);
    fa_real th[FLEXARM_MAX_MASSES];
    for (int i = 0; i < n; i++) th[i] = (fa_real)smp->theta[i];
    double i_cmd = fa_inner_loop_step(&ctl->inner, &r->inner, theta_mr, smp->theta_m, th);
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
    if (steps < 0 || ctl->outer_ratio < 1) {
        free(r); free(acc);
        snprintf(err, errlen, "error: the run's sample count or period ratio is out of bounds");
        return 1;
    }
    if (!r || !acc) { free(r); free(acc); snprintf(err, errlen, "error: out of memory"); return 1; }
    memset(&smp, 0, sizeof smp);
    memset(&row, 0, sizeof row);
    fa_metrics_init(acc, c);
    if (o->trace) fa_trace_header(o->trace, n);
    for (k = 0; k < steps; k++) {
        if (io->read(io->ctx, &smp)) { snprintf(err, errlen, "error: plant read failed at t = %.4f s", k * c->inner_period); rc = 1; break; }
        if (k == 0) fa_runner_init(r, c, ctl, &smp);
        double i_cmd = fa_runner_step(r, &smp, &row);
        fa_metrics_add(acc, &row, n);
        if (o->trace && k % o->decimate == 0) {
            fa_trace_write(o->trace, &row, n);
            if (ferror(o->trace)) {   /* the first failed write ends the run: no row is lost unseen */
                snprintf(err, errlen, "error: write failed at t = %.4f s: %s", row.t, strerror(errno));
                rc = 1;
                break;
            }
        }
        if (!isfinite(smp.theta_m) || !isfinite(smp.theta[n - 1]) || fabs(smp.theta_m) > 1e3) {
            snprintf(err, errlen, "error: the simulation diverged at t = %.4f s (theta_m = %g rad)", row.t, smp.theta_m);
            rc = 1;
            break;
        }
        if (o->progress && k == next_progress) {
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
        if (k) return fa_config_error_at(c, k[1], k[2], err, errlen, "design failed ([%s] %s): %s", k[1], k[2], why), -1;
        snprintf(err, errlen, "%s: error: design failed: %s", c->path, why);
        return -1;
    }
    return 0;
}

static int fa__schedule_feedforward(const fa_config *c, const fa_design *dff, fa_controllers *ctl);
static int fa__build_shaper(const fa_config *c, const fa_design *d, fa_controllers *ctl, char *err, size_t errlen);

int fa_controllers_build(const fa_config *c, const fa_arm *arm, fa_controllers *ctl, char *err, size_t errlen)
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
                                  "[trajectory] max_deflection: the design cannot size the move for this arm"), -1;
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
                                      "([sim] duration = %.4g s)", t_end, c->sim_duration), -1;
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
    if (rc == 0 && c->exp_kind == FA_EXP_TIP_TRAJECTORY && (rc = fa__schedule_feedforward(c, dff, ctl)) != 0) {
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
    /* the whole loop sizes the move (src/run/sizing.c) */
    if (rc == 0 && c->traj_sizing == FA_SIZING_CLOSED_LOOP && c->exp_kind == FA_EXP_TIP_TRAJECTORY &&
        c->traj_kind != FA_TRAJ_STEP && c->traj_end != c->traj_start) {
        rc = fa_sizing_closed_loop(c, arm, d, dff, ctl, err, errlen);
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

/* The tracking error's ISE for an inner-loop correction u (added to θmr like δ1) with the
 * reference θnr, through the closed loop's linear model; both from rest. */
typedef struct {
    fa_loop_ss *ss;
    const double *thnr;
    int n;
    int minus_ref;             /* scheme 2: θmr = θn + (ĝ_n P_p - θnr) + C R2 (θnr - θn) */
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
static int fa__schedule_feedforward(const fa_config *c, const fa_design *dff, fa_controllers *ctl)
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
        fa_inner_ff_problem pr = {&dff->Mz, dff->T_inner, ctl->outer_ratio, pm, xm, ns, &za, &zb, fmax(i_av, 0.0), -1, NULL, NULL, NULL, NULL};
        /* the ISE through the whole linear loop as it runs (eq. 41: the feedback, the real inner
         * loop with its coupling and decoupling, the periods): the correction enters as δ1 */
        fa__ia_ctx lc = {NULL, pm, ns, o->scheme2_ff_minus_ref};
        fa_arm arm;
        fa_config_arm(c, &arm);
        /* scheme 3's model takes the rigid shape as every mass's reference, not Υ θnr: there
         * the feedforward's own error (1 - U) θnr is the cost */
        lc.ss = o->scheme != 3 ? malloc(sizeof *lc.ss) : NULL;
        char e2[256];
        if (lc.ss && fa_loop_model_closed_io(c, &arm, ctl, 0, lc.ss, e2, sizeof e2) == 0) {
            pr.loop_ise = fa__ia_loop_ise;
            pr.loop_err = fa__ia_loop_err;
            pr.loop_ctx = &lc;
        }
        if (ctl->inner_ff_mode == 2) pr.warm = &ctl->inner_ff_warm;   /* sizing: from the f of a nearby move */
        int st = fa_inner_ff_design(&pr, &ctl->inner_ff, ctl->inner_ff_note, sizeof ctl->inner_ff_note);
        free(lc.ss);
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

int fa_controllers_resize(const fa_config *c, const fa_design *dff, fa_controllers *ctl, double acc, double snap)
{
    if (fa_controllers_set_move(ctl, acc, snap) != FA_OK) return -1;
    return c->exp_kind == FA_EXP_TIP_TRAJECTORY ? fa__schedule_feedforward(c, dff, ctl) : 0;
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

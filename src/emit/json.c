/* SPDX-License-Identifier: GPL-3.0-or-later */
/* json.c - see json.h and docs/json.md */
#include "emit/json.h"

#include <complex.h>
#include <math.h>
#include <string.h>

#include "flexarm/types.h"

typedef struct {
    FILE *f;
    int depth;
    int first[32];   /* no member written yet at this depth */
} fa_jw;

static void fa__jw_sep(fa_jw *w, const char *key)
{
    if (w->depth > 0) {
        if (!w->first[w->depth]) fputc(',', w->f);
        fputc('\n', w->f);
        for (int i = 0; i < w->depth; i++) fputs("  ", w->f);
        w->first[w->depth] = 0;
    }
    if (key) fprintf(w->f, "\"%s\": ", key);
}

static void fa__jw_str_raw(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') fprintf(f, "\\%c", ch);
        else if (ch < 0x20) fprintf(f, "\\u%04x", ch);
        else fputc(ch, f);
    }
    fputc('"', f);
}

static void fa__jw_open(fa_jw *w, const char *key, char brace)
{
    fa__jw_sep(w, key);
    fputc(brace, w->f);
    w->depth++;
    w->first[w->depth] = 1;
}

static void fa__jw_close(fa_jw *w, char brace)
{
    int empty = w->first[w->depth];
    w->depth--;
    if (!empty) {
        fputc('\n', w->f);
        for (int i = 0; i < w->depth; i++) fputs("  ", w->f);
    }
    fputc(brace, w->f);
}

static void fa__jw_numv(FILE *f, double x)
{
    if (isfinite(x)) fprintf(f, "%.17g", x == 0.0 ? 0.0 : x);   /* no -0 */
    else fputs("null", f);
}

static void fa__jw_num(fa_jw *w, const char *key, double x) { fa__jw_sep(w, key); fa__jw_numv(w->f, x); }
static void fa__jw_int(fa_jw *w, const char *key, long x) { fa__jw_sep(w, key); fprintf(w->f, "%ld", x); }
static void fa__jw_bool(fa_jw *w, const char *key, int x) { fa__jw_sep(w, key); fputs(x ? "true" : "false", w->f); }
static void fa__jw_str(fa_jw *w, const char *key, const char *s) { fa__jw_sep(w, key); fa__jw_str_raw(w->f, s); }

/* a flat array of numbers on one line */
static void fa__jw_arr(fa_jw *w, const char *key, const double *x, int n)
{
    fa__jw_sep(w, key);
    fputc('[', w->f);
    for (int i = 0; i < n; i++) {
        if (i) fputs(", ", w->f);
        fa__jw_numv(w->f, x[i]);
    }
    fputc(']', w->f);
}

static void fa__jw_real_arr(fa_jw *w, const char *key, const fa_real *x, int n)
{
    double v[64];
    if (n > 64) n = 64;
    for (int i = 0; i < n; i++) v[i] = (double)x[i];
    fa__jw_arr(w, key, v, n);
}

/* complex numbers as [re, im] pairs */
static void fa__jw_carr(fa_jw *w, const char *key, const double complex *z, int n)
{
    fa__jw_sep(w, key);
    fputc('[', w->f);
    for (int i = 0; i < n; i++) {
        fputs(i ? ", [" : "[", w->f);
        fa__jw_numv(w->f, creal(z[i]));
        fputs(", ", w->f);
        fa__jw_numv(w->f, cimag(z[i]));
        fputc(']', w->f);
    }
    fputc(']', w->f);
}

/* descending coefficients of an ascending fa_poly */
static void fa__jw_poly_desc(fa_jw *w, const char *key, const fa_poly *p)
{
    double v[FA_POLY_MAX + 1];
    for (int k = 0; k <= p->deg; k++) v[k] = p->c[p->deg - k];
    fa__jw_arr(w, key, v, p->deg + 1);
}

/* G(s) = num/den: {"variable": "s", "num": [...], "den": [...]} in descending powers */
static void fa__jw_tf_s(fa_jw *w, const char *key, const fa_poly *num, const fa_poly *den)
{
    fa__jw_open(w, key, '{');
    fa__jw_str(w, "variable", "s");
    fa__jw_poly_desc(w, "num", num);
    fa__jw_poly_desc(w, "den", den);
    fa__jw_close(w, '}');
}

/* G(z) = b(z^-1)/a(z^-1), written in descending powers of z: both padded to one length */
static void fa__jw_tf_z(fa_jw *w, const char *key, const fa_ztf *g, double T)
{
    double b[FA_POLY_MAX + 1], a[FA_POLY_MAX + 1];
    int n = (g->b.deg > g->a.deg ? g->b.deg : g->a.deg) + 1;
    for (int k = 0; k < n; k++) {
        b[k] = k <= g->b.deg ? g->b.c[k] : 0.0;
        a[k] = k <= g->a.deg ? g->a.c[k] : 0.0;
    }
    fa__jw_open(w, key, '{');
    fa__jw_str(w, "variable", "z");
    fa__jw_num(w, "dt", T);
    fa__jw_arr(w, "num", b, n);
    fa__jw_arr(w, "den", a, n);
    fa__jw_close(w, '}');
}

/* an SOS cascade: gain, sections [b0 b1 b2 a1 a2], and the SciPy sos rows (gain folded in) */
static void fa__jw_sos(fa_jw *w, const char *key, const fa_sos_coeffs *c)
{
    fa__jw_open(w, key, '{');
    fa__jw_num(w, "gain", (double)c->gain);
    fa__jw_open(w, "sections", '[');
    for (int k = 0; k < c->n_sections; k++) {
        const fa_biquad_coeffs *q = &c->sec[k];
        double s[5] = {q->b0, q->b1, q->b2, q->a1, q->a2};
        fa__jw_arr(w, NULL, s, 5);
    }
    fa__jw_close(w, ']');
    fa__jw_open(w, "sos", '[');
    for (int k = 0; k < (c->n_sections ? c->n_sections : 1); k++) {
        double g = k == 0 ? (double)c->gain : 1.0;
        if (c->n_sections == 0) {
            double s[6] = {g, 0, 0, 1, 0, 0};
            fa__jw_arr(w, NULL, s, 6);
        } else {
            const fa_biquad_coeffs *q = &c->sec[k];
            double s[6] = {g * q->b0, g * q->b1, g * q->b2, 1.0, q->a1, q->a2};
            fa__jw_arr(w, NULL, s, 6);
        }
    }
    fa__jw_close(w, ']');
    fa__jw_close(w, '}');
}

static void fa__jw_ff(fa_jw *w, const char *key, const fa_feedforward_coeffs *c)
{
    int n = c->n_state;
    fa__jw_open(w, key, '{');
    fa__jw_real_arr(w, "c", c->c, FLEXARM_FF_NPOLY);
    fa__jw_int(w, "order", c->order);
    fa__jw_int(w, "n_state", n);
    fa__jw_open(w, "phi", '[');
    for (int i = 0; i < n; i++) fa__jw_real_arr(w, NULL, c->phi[i], n);
    fa__jw_close(w, ']');
    fa__jw_real_arr(w, "out", c->out, n);
    fa__jw_open(w, "events", '[');
    for (int b = 0; b < c->n_events; b++) {
        fa__jw_open(w, NULL, '{');
        fa__jw_int(w, "k", c->event_k[b]);
        fa__jw_num(w, "jump", (double)c->event_jump[b]);
        fa__jw_real_arr(w, "x", c->event_x[b], n);
        fa__jw_close(w, '}');
    }
    fa__jw_close(w, ']');
    fa__jw_close(w, '}');
}

static void fa__jw_matrix(fa_jw *w, const char *key, const double m[FA_MAX_MASSES][FA_MAX_MASSES], int n)
{
    fa__jw_open(w, key, '[');
    for (int i = 0; i < n; i++) fa__jw_arr(w, NULL, m[i], n);
    fa__jw_close(w, ']');
}

static void fa__jw_arm(fa_jw *w, const fa_arm *arm)
{
    int n = arm->beam.n;
    fa__jw_open(w, "arm", '{');
    fa__jw_open(w, "beam", '{');
    fa__jw_matrix(w, "M", arm->beam.M, n);
    fa__jw_matrix(w, "A", arm->beam.A, n);
    fa__jw_arr(w, "B", arm->beam.B, n);
    fa__jw_num(w, "tip_damping", arm->beam.tip_damping);
    fa__jw_close(w, '}');
    fa__jw_open(w, "coupling", '{');
    fa__jw_arr(w, "H", arm->coupling.H, n);
    fa__jw_num(w, "h", arm->coupling.h);
    fa__jw_close(w, '}');
    fa__jw_open(w, "motor", '{');
    fa__jw_num(w, "K", arm->motor.K);
    fa__jw_num(w, "J", arm->motor.J);
    fa__jw_num(w, "V", arm->motor.V);
    fa__jw_num(w, "current_limit", arm->motor.i_max);
    fa__jw_close(w, '}');
    fa__jw_open(w, "friction", '{');
    fa__jw_num(w, "coulomb_pos", arm->friction.coulomb_pos);
    fa__jw_num(w, "coulomb_neg", arm->friction.coulomb_neg);
    fa__jw_num(w, "viscous", arm->friction.viscous);
    fa__jw_num(w, "stiction_window", arm->friction.stiction_window);
    fa__jw_close(w, '}');
    fa__jw_close(w, '}');
}

static void fa__jw_design(fa_jw *w, const fa_design *d)
{
    char name[32];
    int n = d->n;
    fa__jw_open(w, "transfer_functions", '{');
    for (int i = 0; i < n; i++) {
        snprintf(name, sizeof name, "g_%d", i + 1);
        fa__jw_tf_s(w, name, &d->num[i], &d->den);
    }
    fa__jw_tf_z(w, "g_tip_z", &d->gz, d->T);
    if (d->has_inner) fa__jw_tf_z(w, "M_z", &d->Mz, d->opts.T_inner > 0.0 ? d->opts.T_inner : d->T);
    if (d->has_ff) {
        fa__jw_tf_s(w, "ghat", &d->ghat.num, &d->ghat.den);
        fa__jw_tf_s(w, "fhat", &d->fhat.num, &d->fhat.den);
        for (int i = 0; i < n; i++) {
            snprintf(name, sizeof name, "upsilon_%d", i + 1);
            fa__jw_tf_s(w, name, &d->upsilon[i].num, &d->upsilon[i].den);
        }
    }
    fa__jw_close(w, '}');
    fa__jw_arr(w, "dc_gain", d->dc_gain, n);
    fa__jw_carr(w, "poles", d->poles, d->n_poles);
    fa__jw_open(w, "modes", '[');
    for (int i = 0; i < d->n_modes; i++) {
        fa__jw_open(w, NULL, '{');
        fa__jw_num(w, "omega", d->omega[i]);
        fa__jw_num(w, "zeta", d->zeta[i]);
        fa__jw_close(w, '}');
    }
    fa__jw_close(w, ']');
    fa__jw_open(w, "tip_zeros", '{');
    fa__jw_carr(w, "all", d->zeros, d->n_zeros);
    fa__jw_carr(w, "minimum_phase", d->zeros_mp, d->n_mp);
    fa__jw_carr(w, "non_minimum_phase", d->zeros_nmp, d->n_nmp);
    fa__jw_carr(w, "imaginary_axis", d->zeros_imag, d->n_imag);
    fa__jw_close(w, '}');
    fa__jw_num(w, "Kbar", d->Kbar);
    if (d->has_inner) {
        fa__jw_int(w, "M_z_delay", d->Mz_delay);
        fa__jw_carr(w, "M_z_zeros_cancelled", d->rho, d->n_rho);
    }
    fa__jw_bool(w, "has_feedforward", d->has_ff);
    if (!d->has_ff) fa__jw_str(w, "feedforward_note", d->ff_note);
}

static void fa__jw_loop(fa_jw *w, const fa_loop_model *lm)
{
    static const char *const brk[FA_N_BREAKS] = {"current", "theta_mr"};
    fa__jw_open(w, "loop", '{');
    fa__jw_str(w, "eigenvalue_plane", "z");
    fa__jw_num(w, "T_outer", lm->T_outer);
    fa__jw_num(w, "T_inner", lm->T_inner);
    fa__jw_bool(w, "has_outer", lm->has_outer);
    fa__jw_num(w, "spectral_radius", lm->rho);
    fa__jw_carr(w, "eigenvalues", lm->eig, lm->nz);
    fa__jw_num(w, "inner_spectral_radius", lm->rho_inner);
    fa__jw_carr(w, "inner_eigenvalues", lm->eig_inner, lm->nzi);
    fa__jw_open(w, "margins", '[');
    for (int b = 0; b < FA_N_BREAKS; b++) {
        const fa_loop_margins *m = &lm->margins[b];
        if (!m->valid) continue;
        fa__jw_open(w, NULL, '{');
        fa__jw_str(w, "break", brk[b]);
        fa__jw_num(w, "gain_margin_up", m->gm_up);
        fa__jw_num(w, "gain_margin_down", m->gm_down);
        fa__jw_num(w, "phase_margin_deg", m->pm_deg);
        fa__jw_num(w, "peak_sensitivity", m->ms);
        fa__jw_num(w, "peak_sensitivity_omega", m->ms_omega);
        fa__jw_close(w, '}');
    }
    fa__jw_close(w, ']');
    fa__jw_close(w, '}');
}

static void fa__jw_controllers(fa_jw *w, const fa_config *cfg, const fa_controllers *ctl)
{
    static const char *const dec[] = {"none", "constant", "exact"};
    static const char *const aw[] = {"none", "conditional", "back_calc"};
    const fa_inner_coeffs *ic = &ctl->inner;
    const fa_outer_coeffs *oc = &ctl->outer;
    int n = ctl->n_masses;
    fa__jw_open(w, "coefficients", '{');
    fa__jw_open(w, "inner", '{');
    fa__jw_sos(w, "a", &ic->a);
    fa__jw_sos(w, "b", &ic->b);
    fa__jw_num(w, "inv_K", (double)ic->inv_K);
    fa__jw_num(w, "coulomb_pos_A", (double)ic->coulomb_pos_A);
    fa__jw_num(w, "coulomb_neg_A", (double)ic->coulomb_neg_A);
    fa__jw_num(w, "sign_limit", (double)ic->sign_limit);
    fa__jw_str(w, "decoupling", dec[ic->decoupling]);
    fa__jw_num(w, "c0", (double)ic->c0);
    fa__jw_int(w, "n_masses", ic->n_masses);
    fa__jw_real_arr(w, "H", ic->H, ic->n_masses > 0 ? ic->n_masses : 0);
    fa__jw_num(w, "h", (double)ic->h);
    fa__jw_num(w, "i_limit", (double)ic->i_limit);
    fa__jw_close(w, '}');
    fa__jw_open(w, "outer", '{');
    fa__jw_int(w, "scheme", oc->scheme);
    fa__jw_int(w, "n_masses", oc->n_masses);
    fa__jw_bool(w, "use_feedforward", oc->use_feedforward);
    fa__jw_bool(w, "use_tip_filter", oc->use_tip_filter);
    fa__jw_bool(w, "scheme2_ff_minus_ref", oc->scheme2_ff_minus_ref);
    fa__jw_ff(w, "ff", &oc->ff);
    fa__jw_ff(w, "tip_filter", &oc->tip_filter);
    fa__jw_open(w, "scheme1", '{');
    fa__jw_str(w, "kind", oc->scheme1.kind == FA_R_PID ? "pid" : "sos");
    fa__jw_sos(w, "r", &oc->scheme1.r);
    fa__jw_open(w, "pid", '{');
    fa__jw_num(w, "kp", (double)oc->scheme1.pid.kp);
    fa__jw_num(w, "ki_T", (double)oc->scheme1.pid.ki_T);
    fa__jw_num(w, "d_a", (double)oc->scheme1.pid.d_a);
    fa__jw_num(w, "d_b", (double)oc->scheme1.pid.d_b);
    fa__jw_num(w, "u_min", (double)oc->scheme1.pid.u_min);
    fa__jw_num(w, "u_max", (double)oc->scheme1.pid.u_max);
    fa__jw_str(w, "aw", aw[oc->scheme1.pid.aw]);
    fa__jw_num(w, "kt_T", (double)oc->scheme1.pid.kt_T);
    fa__jw_close(w, '}');
    fa__jw_close(w, '}');
    fa__jw_open(w, "scheme2", '{');
    fa__jw_sos(w, "loop", &oc->scheme2.loop);
    fa__jw_close(w, '}');
    fa__jw_open(w, "state_fb", '{');
    fa__jw_int(w, "n", oc->state_fb.n);
    fa__jw_real_arr(w, "lambda1", oc->state_fb.lambda1, n);
    fa__jw_real_arr(w, "lambda2_T", oc->state_fb.lambda2_T, n);
    fa__jw_close(w, '}');
    fa__jw_open(w, "mass_ref", '[');
    if (oc->scheme == 3)
        for (int i = 0; i < n; i++) fa__jw_ff(w, NULL, &oc->mass_ref[i]);
    fa__jw_close(w, ']');
    fa__jw_close(w, '}');
    fa__jw_close(w, '}');
    fa__jw_open(w, "controller", '{');
    fa__jw_str(w, "outer_note", ctl->outer_note);
    fa__jw_int(w, "outer_ratio", ctl->outer_ratio);
    if (oc->scheme == 3) fa__jw_arr(w, "lambda", ctl->lambda, 2 * n);
    {
        double complex p[FA_POLY_MAX];
        for (int i = 0; i < ctl->n_cl_poles && i < FA_POLY_MAX; i++) p[i] = ctl->cl_pole_re[i] + I * ctl->cl_pole_im[i];
        fa__jw_carr(w, "closed_loop_poles_s", p, ctl->n_cl_poles);
    }
    fa__jw_close(w, '}');
    fa__jw_open(w, "trajectory", '{');
    fa__jw_str(w, "type", cfg->traj_kind == FA_TRAJ_PARABOLIC ? "parabolic"
                          : cfg->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? "quasi_parabolic" : "step");
    fa__jw_num(w, "start", ctl->traj_start);
    fa__jw_num(w, "end", ctl->traj_end);
    fa__jw_num(w, "t0", ctl->traj_t0);
    fa__jw_num(w, "acceleration", ctl->acceleration);
    if (ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC) fa__jw_num(w, "acc_dd", ctl->acc_dd);
    fa__jw_num(w, "duration", fa_controllers_trajectory_duration(ctl));
    fa__jw_close(w, '}');
}

static void fa__jw_margins6(fa_jw *w, const char *key, const double m[2][6])
{
    static const char *const brk[2] = {"current", "theta_mr"};
    fa__jw_open(w, key, '[');
    for (int b = 0; b < 2; b++) {
        if (!(m[b][0] > 0.0)) continue;
        fa__jw_open(w, NULL, '{');
        fa__jw_str(w, "break", brk[b]);
        fa__jw_num(w, "gain_margin_up", m[b][1]);
        fa__jw_num(w, "gain_margin_down", m[b][2]);
        fa__jw_num(w, "phase_margin_deg", m[b][3]);
        fa__jw_num(w, "peak_sensitivity", m[b][4]);
        fa__jw_num(w, "peak_sensitivity_omega", m[b][5]);
        fa__jw_close(w, '}');
    }
    fa__jw_close(w, ']');
}

/* [scheme] design_on = real: what the design on the loop as it runs did (only then: the JSON of
 * design_on = ideal is unchanged) */
static void fa__jw_design_on(fa_jw *w, const fa_config *cfg, const fa_controllers *ctl, const fa_loop_model *lm)
{
    if (cfg->design_on != FA_DESIGN_ON_REAL || cfg->exp_kind != FA_EXP_TIP_TRAJECTORY) return;
    fa__jw_open(w, "design_on", '{');
    fa__jw_str(w, "design_on", "real");
    fa__jw_str(w, "method", ctl->real_method == 1 ? "output_feedback_lqr"
                            : ctl->real_method == 2 ? (!strncmp(ctl->real_how, "pp+C", 4) ? "pole_placement_with_compensator"
                                                                                          : "pole_placement")
                                                    : "none");
    if (ctl->real_method == 2) {
        fa__jw_bool(w, "continuation", strstr(ctl->real_how, "cont") != NULL);
        fa__jw_bool(w, "partial", ctl->real_pp_partial);
    }
    fa__jw_str(w, "note", ctl->real_note);
    fa__jw_int(w, "evaluations", ctl->real_evals);
    if (ctl->real_method == 2) {
        double complex req[2 * FA_POLY_MAX];
        int nr = 0;
        for (int r = 0; r < cfg->pp_poles.rows && nr < 2 * FA_POLY_MAX - 1; r++) {
            double re = cfg->pp_poles.v[2 * r], im = fabs(cfg->pp_poles.v[2 * r + 1]);
            req[nr++] = re + I * im;
            if (im != 0.0) req[nr++] = re - I * im;
        }
        fa__jw_carr(w, "requested_poles_s", req, nr);
        fa__jw_num(w, "requested_poles_miss", ctl->real_pp_miss);
    }
    if (lm) {
        double complex s[FA_LOOP_MAX_STATE];
        int ns = 0;
        for (int i = 0; i < lm->nz; i++)
            if (cabs(lm->eig[i]) > 1e-9) s[ns++] = fa_loop_s_plane(lm->eig[i], lm->T_outer);   /* not the deadbeat states */
        fa__jw_carr(w, "eigenvalues_as_run_z", lm->eig, lm->nz);
        fa__jw_carr(w, "eigenvalues_as_run_s", s, ns);
    }
    fa__jw_open(w, "spectral_radius", '{');
    fa__jw_num(w, "ideal", ctl->real_rho_ideal);
    fa__jw_num(w, "real", lm ? lm->rho : ctl->real_rho);
    fa__jw_close(w, '}');
    fa__jw_open(w, "cost", '{');
    if (ctl->real_method == 1) {
        fa__jw_num(w, "ideal_on_ideal_model", ctl->real_cost_model);
        fa__jw_num(w, "ideal", ctl->real_cost_ideal);
        fa__jw_num(w, "real", ctl->real_cost);
    } else {
        fa__jw_num(w, "ideal", NAN);
        fa__jw_num(w, "real", NAN);
    }
    fa__jw_close(w, '}');
    if (ctl->real_method == 1) {
        fa__jw_arr(w, "lambda_ideal", ctl->lambda_ideal, 2 * ctl->n_masses);
        fa__jw_arr(w, "lambda_real", ctl->lambda, 2 * ctl->n_masses);
    }
    fa__jw_open(w, "margins", '{');
    fa__jw_margins6(w, "ideal", ctl->real_margins_ideal);
    if (lm) {
        double m[2][6];
        for (int b = 0; b < 2; b++) {
            m[b][0] = lm->margins[b].valid;
            m[b][1] = lm->margins[b].gm_up;
            m[b][2] = lm->margins[b].gm_down;
            m[b][3] = lm->margins[b].pm_deg;
            m[b][4] = lm->margins[b].ms;
            m[b][5] = lm->margins[b].ms_omega;
        }
        fa__jw_margins6(w, "real", (const double (*)[6])m);
    }
    fa__jw_close(w, '}');
    fa__jw_close(w, '}');
}

int fa_design_write_json(const fa_config *cfg, const fa_arm *arm, const fa_design *d, const fa_controllers *ctl,
                         const fa_loop_model *lm, FILE *f)
{
    fa_jw w;
    memset(&w, 0, sizeof w);
    w.f = f;
    fa__jw_open(&w, NULL, '{');
    fa__jw_str(&w, "schema", "flexarm-design");
    fa__jw_int(&w, "schema_version", 1);
    fa__jw_str(&w, "flexarm_version", FLEXARM_VERSION_STRING);
    fa__jw_str(&w, "config", cfg->path);
    fa__jw_str(&w, "name", cfg->name);
    fa__jw_int(&w, "n_masses", d->n);
    fa__jw_num(&w, "T_inner", cfg->inner_period);
    fa__jw_num(&w, "T_outer", cfg->outer_period);
    fa__jw_int(&w, "inner_delay", cfg->inner_delay);
    fa__jw_arm(&w, arm);
    fa__jw_design(&w, d);
    if (lm) fa__jw_loop(&w, lm);
    fa__jw_controllers(&w, cfg, ctl);
    fa__jw_design_on(&w, cfg, ctl, lm);
    fa__jw_close(&w, '}');
    fputc('\n', f);
    return ferror(f) ? -1 : 0;
}

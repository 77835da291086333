/* SPDX-License-Identifier: GPL-3.0-or-later */
/* schemes.c - see schemes.h */
#include "design/schemes.h"

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "design/lqr.h"

static void fa__add_poles(fa_controllers *ctl, const double complex *p, int n)
{
    for (int i = 0; i < n && ctl->n_cl_poles < FA_POLY_MAX; i++) {
        ctl->cl_pole_re[ctl->n_cl_poles] = creal(p[i]);
        ctl->cl_pole_im[ctl->n_cl_poles] = cimag(p[i]);
        ctl->n_cl_poles++;
    }
}

static void fa__poles_text(const double complex *p, int n, char *buf, size_t len)
{
    size_t k = 0;
    buf[0] = '\0';
    for (int i = 0; i < n && k < len; i++)
        k += (size_t)snprintf(buf + k, len - k, "%s%.5g%+.5gj", i ? ", " : "", creal(p[i]), cimag(p[i]));
}

static int fa__trimmed_deg(const fa_poly *p)
{
    double m = 0.0;
    int d = p->deg;
    for (int i = 0; i <= p->deg; i++) m = fmax(m, fabs(p->c[i]));
    while (d > 0 && fabs(p->c[d]) <= 1e-12 * m) d--;
    return d;
}

/* T > 0: g and R in δ = (z - 1)/T, the poles mapped to δ */
static int fa__pole_placement(const fa_config *c, const fa_rat *g, int extra_improper, double T, fa_pp_result *out,
                              char *err, size_t errlen)
{
    double complex poles[FA_POLY_MAX];
    int np = 0;
    for (int r = 0; r < c->pp_poles.rows && np < FA_POLY_MAX - 1; r++) {
        double re = c->pp_poles.v[2 * r], im = fabs(c->pp_poles.v[2 * r + 1]);
        poles[np++] = re + I * im;
        if (im != 0.0) poles[np++] = re - I * im;
    }
    if (T > 0.0)
        for (int i = 0; i < np; i++) {
            poles[i] = fa_delta_of_s(poles[i], T);
            if (fabs(cimag(poles[i])) < 1e-300) poles[i] = creal(poles[i]);
        }
    int k = c->pp_filter_order;
    int den_deg = (c->pp_integral ? 1 : 0) + c->pp_den_deg;
    int need = c->pp_num_deg + extra_improper - den_deg;   /* filter order for a proper C R */
    if (k < 0) k = need > 0 ? need : 0;
    if (k < need)
        return fa_config_error_at(c, "scheme", "pp_filter_order", err, errlen,
                                  "[scheme] pole placement: C(s) R(s) is improper with pp_filter_order = %d; the "
                                  "realised loop needs at least %d", k, need), -1;
    if (k > 0 && !(c->pp_filter_tau > 0.0))
        return fa_config_error_at(c, "scheme", "poles", err, errlen,
                                  "[scheme] pole placement: the realised loop needs a filter 1/(1 + τ s)^%d "
                                  "(Tustin needs a proper transfer function): give pp_filter_tau > 0", k), -1;
    fa_pp_form form;
    form.num_deg = c->pp_num_deg;
    form.den_free_deg = c->pp_den_deg;
    form.den_fixed = fa_poly_const(1.0);
    if (c->pp_integral) {
        const double s1[2] = {0.0, 1.0};
        fa_poly p = fa_poly_from_coeffs(s1, 1);
        form.den_fixed = fa_poly_mul(&form.den_fixed, &p);
    }
    for (int j = 0; j < k; j++) {
        const double f[2] = {1.0, c->pp_filter_tau};
        fa_poly p = fa_poly_from_coeffs(f, 1);
        form.den_fixed = fa_poly_mul(&form.den_fixed, &p);
    }
    char why[512], txt[512];
    memset(out, 0, sizeof *out);
    if (T > 0.0 ? fa_pp_design_delta(g, &form, poles, np, T, out, why, sizeof why)
                : fa_pp_design(g, &form, poles, np, out, why, sizeof why)) {
        if (T > 0.0)
            for (int i = 0; i < out->n_poles; i++) out->poles[i] = fa_s_of_delta(out->poles[i], T);
        fa__poles_text(out->poles, out->n_poles, txt, sizeof txt);
        char note[160];
        fa_config_extreme_note(c, "scheme.* beam.* motor.* coupling.* inner.*", note, sizeof note);
        return fa_config_error_at(c, "scheme", "poles", err, errlen,
                                  "[scheme] pole placement refused: %s (closed-loop poles: %s)%s", why,
                                  out->n_poles ? txt : "none", note), -1;
    }
    out->form = form;
    return 0;
}

int fa_scheme_pole_placement(const fa_config *c, const fa_rat *g, int extra_improper, fa_pp_result *out, char *err,
                             size_t errlen)
{
    return fa__pole_placement(c, g, extra_improper, 0.0, out, err, errlen);
}

fa_rat fa_scheme2_feedforward_s(const fa_design *d, const fa_scheme2_plant *sp)
{
    fa_rat r;
    r.num = fa_poly_mul(&d->fhat.num, &sp->reduced.den);
    r.den = fa_poly_mul(&d->fhat.den, &sp->reduced.num);
    return r;
}

/* L(s) -> Tustin at T -> SOS */
static int fa__tustin_sos(const fa_config *c, const fa_rat *L, fa_sos_coeffs *sos, char *err, size_t errlen)
{
    fa_ztf z;
    if (fa_c2d_tustin(L, c->outer_period, &z) ||
        fa_tf_to_sos(z.b.c, z.b.deg + 1, z.a.c, z.a.deg + 1, sos))
        return fa_config_error_at(c, "scheme", "poles", err, errlen,
                                  "[scheme] the designed loop cannot be discretised into second-order sections"), -1;
    return 0;
}

static int fa__scheme1(const fa_config *c, const fa_design *d, fa_controllers *ctl, char *err, size_t errlen)
{
    if (c->controller != FA_CTRL_POLE_PLACEMENT) {
        snprintf(ctl->outer_note, sizeof ctl->outer_note, "scheme 1: given R(z)");
        return 0;
    }
    fa_rat g = {d->num[d->n - 1], d->den};
    fa_pp_result pp;
    if (fa_scheme_pole_placement(c, &g, 0, &pp, err, errlen)) return -1;
    memset(&ctl->outer.scheme1, 0, sizeof ctl->outer.scheme1);
    ctl->outer.scheme1.kind = FA_R_SOS;
    if (fa__tustin_sos(c, &pp.R, &ctl->outer.scheme1.r, err, errlen)) return -1;
    fa__add_poles(ctl, pp.poles, pp.n_poles);
    ctl->pp = pp;
    ctl->pp_pre.num = ctl->pp_pre.den = fa_poly_const(1.0);
    snprintf(ctl->outer_note, sizeof ctl->outer_note, "scheme 1: R(s) by pole placement on g_n, Tustin at %g s",
             c->outer_period);
    return 0;
}

static int fa__scheme2(const fa_config *c, const fa_design *d, const fa_design *dff, fa_controllers *ctl, char *err,
                       size_t errlen)
{
    fa_rat g = {d->num[d->n - 1], d->den};
    fa_scheme2_plant sp;
    char why[512];
    if (fa_scheme2_reduce(&g, &sp, why, sizeof why))
        return fa_config_error_at(c, "scheme", "type", err, errlen, "[scheme] type = 2: %s", why), -1;
    /* Scheme 2 cannot move its fixed poles (the zeros of 1 - g_n).  For an undamped beam they
     * lie on the imaginary axis; with the exact decoupling the motor no longer feels the
     * beam, nothing damps them, and the inner loop's lag drives them unstable (the two-mass
     * arm: a 6.5 Hz oscillation that grows to the current limit; docs/reproduction.md). */
    if (c->inner_decoupling == FA_DECOUPLE_EXACT && c->exp_kind == FA_EXP_TIP_TRAJECTORY)
        for (int i = 0; i < sp.n_fixed; i++)
            if (cimag(sp.fixed[i]) != 0.0 && fabs(creal(sp.fixed[i])) <= 1e-9 * cabs(sp.fixed[i]))
                return fa_config_error_at(c, "inner", "decoupling", err, errlen,
                                          "[inner] decoupling = exact with [scheme] type = 2: the scheme's fixed poles "
                                          "(±j%.4g rad/s) are undamped, and without the coupling to the motor the inner "
                                          "loop's lag makes them unstable; use decoupling = constant or another scheme",
                                          fabs(cimag(sp.fixed[i]))), -1;
    int cn = fa__trimmed_deg(&sp.comp.num), cd = fa__trimmed_deg(&sp.comp.den);
    int static_comp = cn == 0 && cd == 0;
    double c0 = sp.comp.num.c[0] / sp.comp.den.c[0];
    fa_sos_coeffs loop;
    if (c->controller == FA_CTRL_POLE_PLACEMENT) {
        fa_pp_result pp;
        if (fa_scheme_pole_placement(c, &sp.reduced, cn - cd, &pp, err, errlen)) return -1;
        fa_rat L;
        L.num = fa_poly_mul(&sp.comp.num, &pp.R.num);
        L.den = fa_poly_mul(&sp.comp.den, &pp.R.den);
        if (fa__tustin_sos(c, &L, &loop, err, errlen)) return -1;
        fa__add_poles(ctl, pp.poles, pp.n_poles);
        ctl->pp = pp;
        ctl->pp_pre = sp.comp;
        snprintf(ctl->outer_note, sizeof ctl->outer_note,
                 "scheme 2: R2(s) by pole placement on g'', C(s) R2(s) Tustin at %g s", c->outer_period);
    } else {
        if (!static_comp)
            return fa_config_error_at(c, "scheme", "type", err, errlen,
                                      "[scheme] type = 2 with a given R(z) needs a static compensator, but this arm's "
                                      "C(s) is of order %d/%d (improper for more than one mode, §6.2.3): use "
                                      "controller = pole_placement with pp_filter_tau", cn, cd), -1;
        if (c->scheme_R_num.n == 0)
            return fa_config_error_at(c, "scheme", "type", err, errlen,
                                      "[scheme] type = 2 needs R_num/R_den (the PD R2(z)) or controller = pole_placement"), -1;
        double num[17];
        for (int k = 0; k < c->scheme_R_num.n; k++) num[k] = c0 * c->scheme_R_num.v[k];
        if (fa_tf_to_sos(num, c->scheme_R_num.n, c->scheme_R_den.v, c->scheme_R_den.n, &loop))
            return fa_config_error_at(c, "scheme", "R_num", err, errlen,
                                      "[scheme] R(z) cannot be factored into second-order sections"), -1;
        snprintf(ctl->outer_note, sizeof ctl->outer_note, "scheme 2: given R2(z) behind the compensator C = %.6g", c0);
    }
    fa__add_poles(ctl, sp.fixed, sp.n_fixed);
    if (fa_scheme2_init(&ctl->outer.scheme2, &loop) != FA_OK)
        return fa_config_error_at(c, "scheme", "type", err, errlen, "[scheme] scheme-2 loop coefficients are invalid"), -1;
    /* feedforward C ĝ'' P_p */
    if (FA_FF_IS_DESIGNED(c->ff_kind)) {
        ctl->outer.scheme2_ff_minus_ref = 1;   /* C ĝ'' = ĝ_n - f̂: the scheme-1 blocks */
        (void)dff;
    } else if (c->ff_kind == FA_FF_EXPLICIT) {
        if (!static_comp)
            return fa_config_error_at(c, "scheme", "ff_coeffs", err, errlen,
                                      "[scheme] type = 2: explicit ff_coeffs (ĝ'' on the reduced plant) need a static "
                                      "compensator; use feedforward = design"), -1;
        for (int k = 0; k < FLEXARM_FF_NPOLY; k++) ctl->outer.ff.c[k] *= c0;
    }
    return 0;
}

static int fa__scheme3(const fa_config *c, const fa_design *d, const fa_design *dff, fa_controllers *ctl, char *err,
                       size_t errlen)
{
    int n = d->n;
    double complex poles[2 * FA_MAX_MASSES];
    char why[512];
    if (c->exp_kind != FA_EXP_TIP_TRAJECTORY) return 0;
    if (!dff->has_ff)
        return fa_config_error_at(c, "scheme", "type", err, errlen, "[scheme] type = 3 needs the designed references: %s",
                                  dff->ff_note), -1;
    for (int i = 0; i < n; i++) {
        if (!dff->mass_ref_ok[i])
            return fa_config_error_at(c, "scheme", "type", err, errlen,
                                      "[scheme] type = 3: the reference of mass %d does not fit the real-time block", i + 1), -1;
        ctl->outer.mass_ref[i] = dff->mass_ref_rt[i];
    }
    if (c->controller == FA_CTRL_LQR) {
        double R1[4 * FA_MAX_MASSES * FA_MAX_MASSES];
        int m = 2 * n;
        memset(R1, 0, sizeof R1);
        if (c->lqr_R1.rows == 1) for (int i = 0; i < m; i++) R1[i * m + i] = c->lqr_R1.v[i];
        else for (int i = 0; i < m * m; i++) R1[i] = c->lqr_R1.v[i];
        if (fa_scheme3_lqr(&d->arm.beam, R1, c->lqr_R2, ctl->lambda, poles, &ctl->lqr_residual, why, sizeof why))
            return fa_config_error_at(c, "scheme", "lqr_R1", err, errlen, "[scheme] LQR failed (lqr_R1, lqr_R2): %s", why), -1;
        snprintf(ctl->outer_note, sizeof ctl->outer_note, "scheme 3: Λ by LQR (eq. 58), Riccati residual %.2g",
                 ctl->lqr_residual);
    } else {
        double A[4 * FA_MAX_MASSES * FA_MAX_MASSES], B[2 * FA_MAX_MASSES];
        for (int i = 0; i < 2 * n; i++) ctl->lambda[i] = c->lambda.v[i];
        if (fa_scheme3_model(&d->arm.beam, A, B, why, sizeof why) ||
            fa_state_fb_poles(2 * n, 1, A, B, ctl->lambda, poles, why, sizeof why))
            return fa_config_error_at(c, "scheme", "lambda", err, errlen, "[scheme] lambda: %s", why), -1;
        for (int i = 0; i < 2 * n; i++)
            if (creal(poles[i]) >= 0.0) {
                char txt[512];
                fa__poles_text(poles, 2 * n, txt, sizeof txt);
                return fa_config_error_at(c, "scheme", "lambda", err, errlen,
                                          "[scheme] lambda gives an unstable closed loop (poles: %s)", txt), -1;
            }
        snprintf(ctl->outer_note, sizeof ctl->outer_note, "scheme 3: given Λ");
    }
    fa__add_poles(ctl, poles, 2 * n);
    fa_real l1[FLEXARM_MAX_MASSES], l2[FLEXARM_MAX_MASSES];
    for (int i = 0; i < n; i++) { l1[i] = (fa_real)ctl->lambda[i]; l2[i] = (fa_real)ctl->lambda[n + i]; }
    if (fa_state_feedback_init(&ctl->outer.state_fb, n, l1, l2, (fa_real)c->outer_period) != FA_OK)
        return fa_config_error_at(c, "scheme", "lambda", err, errlen, "[scheme] Λ is invalid"), -1;
    return 0;
}

int fa_scheme_pp_realise(const fa_config *c, fa_controllers *ctl, const fa_rat *R, char *err, size_t errlen)
{
    fa_rat L;
    L.num = fa_poly_mul(&ctl->pp_pre.num, &R->num);
    L.den = fa_poly_mul(&ctl->pp_pre.den, &R->den);
    if (ctl->outer.scheme == 2) {
        fa_sos_coeffs loop;
        if (fa__tustin_sos(c, &L, &loop, err, errlen)) return -1;
        if (fa_scheme2_init(&ctl->outer.scheme2, &loop) != FA_OK)
            return fa_config_error_at(c, "scheme", "type", err, errlen, "[scheme] scheme-2 loop coefficients are invalid"), -1;
        return 0;
    }
    return fa__tustin_sos(c, &L, &ctl->outer.scheme1.r, err, errlen);
}

fa_rat fa_standard_plant(const fa_design *d)
{
    const fa_arm *a = &d->arm;
    const double m[3] = {a->coupling.h, a->motor.V, a->motor.J};
    fa_poly motor = fa_poly_from_coeffs(m, 2), den = fa_poly_mul(&motor, &d->den);
    for (int i = 0; i < d->n; i++) {
        fa_poly t = fa_poly_scale(&d->num[i], a->coupling.H[i]);
        den = fa_poly_add(&den, &t);
    }
    fa_rat P;
    P.num = fa_poly_scale(&d->num[d->n - 1], a->motor.K);
    P.den = den;
    fa_poly_trim(&P.num, 0.0);
    fa_poly_trim(&P.den, 0.0);
    return P;
}

/* §2.2's standard loop: R̂(s) by pole placement on the current-to-tip plant, Tustin; or R as given */
static int fa__standard(const fa_config *c, const fa_design *d, fa_controllers *ctl, char *err, size_t errlen)
{
    fa_rat P = fa_standard_plant(d);
    ctl->outer.use_feedforward = 0;
    if (c->controller != FA_CTRL_POLE_PLACEMENT) {
        snprintf(ctl->outer_note, sizeof ctl->outer_note, "standard: given R(z) from the tip error to the current");
        return 0;
    }
    /* designed in discrete time on the loop as it runs: the ZOH plant with the computation
     * delay, in δ = (z - 1)/T, so the loop's poles are the requested ones exactly */
    double T = c->outer_period;
    fa_rat Pd;
    if (fa_c2d_zoh_delta(&P, T, c->inner_delay, &Pd))
        return fa_config_error_at(c, "scheme", "type", err, errlen,
                                  "[scheme] type = standard: the current-to-tip plant cannot be discretised"), -1;
    fa_pp_result pp;
    if (fa__pole_placement(c, &Pd, 0, T, &pp, err, errlen)) return -1;
    /* R(δ) -> R(z): roots z = 1 + T δ, gain (lead_n / lead_d) T^(deg d - deg n), delay deg d - deg n */
    fa_poly rn = pp.R.num, rd = pp.R.den;
    fa_poly_trim(&rn, 0.0);
    fa_poly_trim(&rd, 0.0);
    double complex zz[FA_POLY_MAX], zp[FA_POLY_MAX];
    int nz = rn.deg > 0 ? fa_poly_roots(&rn, zz) : 0, npl = rd.deg > 0 ? fa_poly_roots(&rd, zp) : 0;
    if (nz < 0 || npl < 0 || rn.deg > rd.deg)
        return fa_config_error_at(c, "scheme", "poles", err, errlen,
                                  "[scheme] type = standard: the designed R is improper or its roots failed"), -1;
    for (int i = 0; i < nz; i++) zz[i] = 1.0 + T * zz[i];
    for (int i = 0; i < npl; i++) zp[i] = 1.0 + T * zp[i];
    double gain = rn.c[rn.deg] / rd.c[rd.deg] * pow(T, rd.deg - rn.deg);
    memset(&ctl->outer.scheme1, 0, sizeof ctl->outer.scheme1);
    ctl->outer.scheme1.kind = FA_R_SOS;
    if (fa_zpk_to_sos(zz, nz, zp, npl, gain, rd.deg - rn.deg, &ctl->outer.scheme1.r))
        return fa_config_error_at(c, "scheme", "poles", err, errlen,
                                  "[scheme] type = standard: the designed R(z) does not fit %d second-order sections",
                                  FLEXARM_SOS_MAX), -1;
    for (int i = 0; i < pp.n_poles; i++) pp.poles[i] = fa_s_of_delta(pp.poles[i], T);
    fa__add_poles(ctl, pp.poles, pp.n_poles);
    snprintf(ctl->outer_note, sizeof ctl->outer_note,
             "standard: R(z) by pole placement on the current-to-tip plant m g_n (ZOH, delay %d, δ form) at %g s",
             c->inner_delay, T);
    return 0;
}

int fa_schemes_build(const fa_config *c, const fa_design *d, const fa_design *dff, fa_controllers *ctl, char *err,
                     size_t errlen)
{
    ctl->outer.scheme = c->scheme_type;
    ctl->n_cl_poles = 0;
    if (c->exp_kind != FA_EXP_TIP_TRAJECTORY) return 0;
    switch (c->scheme_type) {
    case FA_SCHEME_STANDARD: return fa__standard(c, d, ctl, err, errlen);
    case 2: return fa__scheme2(c, d, dff, ctl, err, errlen);
    case 3: return fa__scheme3(c, d, dff, ctl, err, errlen);
    default: return fa__scheme1(c, d, ctl, err, errlen);
    }
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* design_report.c - human-readable design report and the C header emitter (design.h). */
#include <math.h>
#include <string.h>

#include "design/design.h"

/* every coefficient, to 13 digits: what the design holds (and design --json writes) */
#define FA__PRINT_DIGITS 13

static void fa__print_poly(FILE *f, const fa_poly *p, const char *var)
{
    fa_poly_fprint_all(f, p->c, p->deg + 1, var, 1, 1, FA__PRINT_DIGITS);
}

static void fa__print_rat(FILE *f, const char *name, const fa_rat *g)
{
    fprintf(f, "  %s = (", name);
    fa__print_poly(f, &g->num, "s");
    fprintf(f, ") / (");
    fa__print_poly(f, &g->den, "s");
    fprintf(f, ")\n");
}

static void fa__print_ztf(FILE *f, const char *name, const fa_ztf *g, double T)
{
    fprintf(f, "  %s = (", name);
    fa_poly_fprint_all(f, g->b.c, g->b.deg + 1, "z", -1, 0, FA__PRINT_DIGITS);
    fprintf(f, ")\n      / (");
    fa_poly_fprint_all(f, g->a.c, g->a.deg + 1, "z", -1, 0, FA__PRINT_DIGITS);
    fprintf(f, ")   [T = %g ms]\n", 1e3 * T);
}

static void fa__print_c(FILE *f, double complex z)
{
    double tiny = 1e-12 * cabs(z), re = fa_print_clean(creal(z), tiny), im = fa_print_clean(cimag(z), tiny);
    if (im == 0.0) fprintf(f, "%.8g", re);
    else fprintf(f, "%.8g %s j%.8g", re, im < 0 ? "−" : "+", fabs(im));
}

/* unit: "rad/s" for s-plane roots, "z-plane" for roots in z */
static void fa__print_zeros(FILE *f, const char *what, const double complex *z, int n, const char *unit)
{
    fprintf(f, "  %-28s", what);
    if (n == 0) fprintf(f, "none");
    for (int i = 0; i < n; i++) {
        if (i) fprintf(f, ", ");
        fa__print_c(f, z[i]);
    }
    fprintf(f, "  [%s]\n", unit);
}

static void fa__print_block(FILE *f, const char *name, const fa_feedforward_coeffs *c)
{
    static const char *const dp[FLEXARM_FF_NPOLY] = {"p", "p'", "p''", "p'''", "p''''"};
    double scale = 0.0;
    int first = 1;
    for (int k = 0; k < FLEXARM_FF_NPOLY; k++) scale = fmax(scale, fabs((double)c->c[k]));
    fprintf(f, "  %s: ", name);
    for (int k = 0; k < FLEXARM_FF_NPOLY; k++) {
        double v = fa_print_clean(c->c[k], 1e-12 * scale);
        if (v == 0.0) continue;
        fprintf(f, "%s%.10g %s", first ? (v < 0 ? "−" : "") : (v < 0 ? " − " : " + "), fabs(v), dp[k]);
        first = 0;
    }
    if (first) fprintf(f, "0");
    if (c->order < FLEXARM_FF_NPOLY) fprintf(f, "  (p^(%d) tracked from the move's jumps)", c->order);
    if (c->n_state > 0)
        fprintf(f, "\n      + remainder R(s) on p^(%d): balanced realisation of order %d", c->order + 1, c->n_state);
    if (c->n_events > 0) fprintf(f, "\n      scheduled breakpoints: %d", c->n_events);
    fprintf(f, "\n");
}

void fa_design_print(const fa_design *d, FILE *f)
{
    int n = d->n;
    char name[64];
    fprintf(f, "flexarm design: %d mass%s, outer period %g ms", n, n == 1 ? "" : "es", 1e3 * d->T);
    if (d->has_inner) fprintf(f, ", inner period %g ms", 1e3 * d->T_inner);
    fprintf(f, "\n\n");
    fprintf(f, "Beam (motor angle -> masses), d(s) monic:\n");
    fprintf(f, "  d(s) = ");
    fa__print_poly(f, &d->den, "s");
    fprintf(f, "\n");
    for (int i = 0; i < n; i++) {
        fa_rat g = {d->num[i], d->den};
        snprintf(name, sizeof name, "g_%d(s)%s", i + 1, i == n - 1 ? " [tip]" : "");
        fa__print_rat(f, name, &g);
    }
    for (int i = 0; i < n; i++)
        fprintf(f, "  g_%d(0) = %.9f%s\n", i + 1, d->dc_gain[i],
                fabs(d->dc_gain[i] - 1.0) > 1e-6 ? "   WARNING: not 1 (rows of A should sum to -B)" : "");
    fprintf(f, "\nVibration modes:\n");
    for (int k = 0; k < d->n_modes; k++)
        fprintf(f, "  omega_%d = %.8g rad/s (%.5g Hz), damping ratio %.4g\n", k + 1, d->omega[k],
                d->omega[k] / (2 * M_PI), fa_print_clean(d->zeta[k], 1e-12));
    fprintf(f, "\nZeros of the tip g_n(s):\n");
    fa__print_zeros(f, "minimum phase a_i:", d->zeros_mp, d->n_mp, "rad/s");
    fa__print_zeros(f, "non-minimum phase b_j:", d->zeros_nmp, d->n_nmp, "rad/s");
    fa__print_zeros(f, "on the imaginary axis:", d->zeros_imag, d->n_imag, "rad/s");
    fprintf(f, "  K-bar = %.8g (eq. 48)\n", d->Kbar);
    fprintf(f, "\nDiscrete tip model (triangle hold, eq. 34):\n");
    fa__print_ztf(f, "g_n(z)", &d->gz, d->T);
    if (d->has_inner) {
        fprintf(f, "\nInner loop (eq. 36), delay D = %d:\n", d->Mz_delay);
        fa__print_ztf(f, "M(z)", &d->Mz, d->T_inner);
        fprintf(f, "  DC gain %.9f\n", fa_ztf_dc(&d->Mz));
        fa__print_zeros(f, "zeros to cancel (rho_i):", d->rho, d->n_rho, "z-plane");
        fa__print_ztf(f, "prod(1 - rho z⁻¹)/(1 - rho)", &d->rho_factor, d->T_inner);
    }
    if (!d->has_ff) {
        fprintf(f, "\nNo feedforward: %s.\n", d->ff_note);
        return;
    }
    fprintf(f, "\nOptimal feedforward for parabolas (eqs. 47-50):\n");
    fprintf(f, "  P(s) = ");
    fa_poly_fprint_all(f, d->P, 3, "s", 1, 0, FA__PRINT_DIGITS);
    fprintf(f, "\n");
    fa__print_rat(f, "g^_n(s)", &d->ghat);
    fprintf(f, "  polynomial part (eq. 50): ");
    fa__print_poly(f, &d->ghat_split.poly, "s");
    fprintf(f, "\n");
    fa__print_rat(f, "proper part", &d->ghat_split.proper);
    fprintf(f, "  real-time form: Taylor terms to p^(%d) + remainder on p^(%d) (feedforward.h)\n", d->traj_order,
            d->traj_order + 1);
    fa__print_rat(f, "remainder R(s)", &d->ff_rem);
    fa__print_rat(f, "f^(s) = g_n g^_n", &d->fhat);
    fprintf(f, "  derivatives of the trajectory needed: up to %d\n", d->ghat_split.poly.deg);
    if (d->has_Nz) fa__print_ztf(f, "z⁻¹ N(z) (eq. 46)", &d->Nz, d->T);
    fprintf(f, "\nReferences of the masses, Upsilon(s) (eq. 61):\n");
    for (int i = 0; i < n; i++) {
        snprintf(name, sizeof name, "Upsilon_%d(s)", i + 1);
        fa__print_rat(f, name, &d->upsilon[i]);
    }
    fprintf(f, "\nPayload (eq. 67), tip mass m_n = %g:\n  det(M) d(s) = ", d->tip_mass);
    fa__print_poly(f, &d->d_fixed, "s");
    fprintf(f, " + m_n (");
    fa__print_poly(f, &d->d_mass, "s");
    fprintf(f, ")\n");
    fprintf(f, "\nTrajectory sizing (eqs. 51-52): deflection =");
    {
        double scale = 0.0;
        int first = 1;
        for (int k = 1; k <= 4; k++) scale = fmax(scale, fabs(d->defl_taylor[k]));
        for (int k = 1; k <= 4; k++) {
            double v = fa_print_clean(d->defl_taylor[k], 1e-12 * scale);
            if (v == 0.0) continue;
            fprintf(f, " %s%.6g p^(%d)", first ? (v < 0 ? "−" : "") : (v < 0 ? "− " : "+ "), fabs(v), k);
            first = 0;
        }
        fprintf(f, "%s + ...\n", first ? " 0" : "");
    }
    if (d->acc_max > 0.0) {
        fprintf(f, "  deflection limit %.4g mrad -> parabola acceleration %.6g mrad/s^2\n", 1e3 * d->deflection_limit,
                1e3 * d->acc_max);
        if (d->ghat_split.poly.deg > 2)
            fprintf(f, "  quasi-parabola: acceleration %.6g mrad/s^2, d^2acc/dt^2 <= %.6g mrad/s^4\n", 1e3 * d->qp_acc,
                    1e3 * d->qp_snap);
    }
    fprintf(f, "\nReal-time blocks (include/flexarm/feedforward.h):\n");
    fa__print_block(f, "feedforward", &d->ff);
    fa__print_block(f, "tip reference", &d->tipref);
}

void fa_emit_real(FILE *f, double x)
{
    fprintf(f, "FA_R(%.17e)", x);
}

void fa_emit_sos(FILE *f, const fa_sos_coeffs *c)
{
    fprintf(f, "{%d, ", c->n_sections);
    fa_emit_real(f, c->gain);
    fprintf(f, ", {");
    for (int k = 0; k < c->n_sections; k++) {
        const fa_biquad_coeffs *q = &c->sec[k];
        fprintf(f, "%s\n        {", k ? "," : "");
        fa_emit_real(f, q->b0); fprintf(f, ", ");
        fa_emit_real(f, q->b1); fprintf(f, ", ");
        fa_emit_real(f, q->b2); fprintf(f, ", ");
        fa_emit_real(f, q->a1); fprintf(f, ", ");
        fa_emit_real(f, q->a2); fprintf(f, "}");
    }
    if (c->n_sections == 0) fprintf(f, "{FA_R(1.0), FA_R(0.0), FA_R(0.0), FA_R(0.0), FA_R(0.0)}");
    fprintf(f, "}}");
}

/* a row of n reals, or one 0 when n = 0 (C89-style initialisers need an element) */
static void fa__emit_reals(FILE *f, const fa_real *v, int n)
{
    fprintf(f, "{");
    for (int j = 0; j < n; j++) {
        if (j) fprintf(f, ", ");
        fa_emit_real(f, v[j]);
    }
    if (n == 0) fprintf(f, "FA_R(0.0)");
    fprintf(f, "}");
}

void fa_emit_ff_init(FILE *f, const fa_feedforward_coeffs *c)
{
    int n = c->n_state;
    fprintf(f, "{\n    ");
    fa__emit_reals(f, c->c, FLEXARM_FF_NPOLY);
    fprintf(f, ",\n    %d, %d,\n    {", c->order, n);
    for (int i = 0; i < n; i++) {
        fprintf(f, "%s\n        ", i ? "," : "");
        fa__emit_reals(f, c->phi[i], n);
    }
    if (n == 0) fprintf(f, "{FA_R(0.0)}");
    fprintf(f, "},\n    ");
    fa__emit_reals(f, c->out, n);
    fprintf(f, ",\n    %d,\n    {", c->n_events);
    for (int b = 0; b < c->n_events; b++) fprintf(f, "%s%ld", b ? ", " : "", c->event_k[b]);
    if (c->n_events == 0) fprintf(f, "0");
    fprintf(f, "},\n    ");
    fa__emit_reals(f, c->event_jump, c->n_events);
    fprintf(f, ",\n    {");
    for (int b = 0; b < c->n_events; b++) {
        fprintf(f, "%s\n        ", b ? "," : "");
        fa__emit_reals(f, c->event_x[b], n);
    }
    if (c->n_events == 0) fprintf(f, "{FA_R(0.0)}");
    fprintf(f, "}\n}");
}

void fa_emit_ff_block(FILE *f, const char *name, const char *type, const fa_feedforward_coeffs *c)
{
    fprintf(f, "static const %s %s = ", type, name);
    fa_emit_ff_init(f, c);
    fprintf(f, ";\n\n");
}

int fa_design_emit_header(const fa_design *d, FILE *f)
{
    if (!d->has_ff) return -1;
    int maxst = d->ff.n_state > d->tipref.n_state ? d->ff.n_state : d->tipref.n_state;
    for (int i = 0; i < d->n; i++)
        if (d->mass_ref_ok[i] && d->mass_ref_rt[i].n_state > maxst) maxst = d->mass_ref_rt[i].n_state;
    fprintf(f, "/* SPDX-License-Identifier: MIT */\n/* Generated by flexarm-run design: feedforward coefficients for the header library.\n"
               " * %d mass%s, T = %.17g s.  Do not edit; regenerate from the configuration. */\n",
            d->n, d->n == 1 ? "" : "es", d->T);
    fprintf(f, "#ifndef FLEXARM_DESIGN_COEFFS_H\n#define FLEXARM_DESIGN_COEFFS_H\n\n");
    fprintf(f, "#include \"flexarm/feedforward.h\"\n\n");
    fprintf(f, "#if FLEXARM_FF_MAX_STATE < %d\n#error \"these coefficients need FLEXARM_FF_MAX_STATE >= %d\"\n#endif\n\n", maxst,
            maxst);
    fprintf(f, "#define FLEXARM_DESIGN_N_MASSES %d\n#define FLEXARM_DESIGN_PERIOD ", d->n);
    fa_emit_real(f, d->T);
    fprintf(f, "\n\n/* theta_mr = g^_n(s) P_p (eqs. 48, 50) */\n");
    fa_emit_ff_block(f, "flexarm_design_feedforward", "fa_feedforward_coeffs", &d->ff);
    fprintf(f, "/* theta_nr = f^(s) P_p (eqs. 45, 49) */\n");
    fa_emit_ff_block(f, "flexarm_design_tip_reference", "fa_tip_reference_coeffs", &d->tipref);
    for (int i = 0; i < d->n; i++) {
        char nm[64];
        if (!d->mass_ref_ok[i]) {
            fprintf(f, "/* mass %d reference: needs derivatives above the 4th, not emitted */\n\n", i + 1);
            continue;
        }
        snprintf(nm, sizeof nm, "flexarm_design_mass_reference_%d", i + 1);
        fprintf(f, "/* theta_%dr = g_%d(s) g^_n(s) P_p = Upsilon_%d f^ P_p (eqs. 60-61) */\n", i + 1, i + 1, i + 1);
        fa_emit_ff_block(f, nm, "fa_feedforward_coeffs", &d->mass_ref_rt[i]);
    }
    fprintf(f, "#endif\n");
    return ferror(f) ? -1 : 0;
}

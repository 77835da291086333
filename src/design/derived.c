/* SPDX-License-Identifier: GPL-3.0-or-later */
/* derived.c - see derived.h */
#include "design/derived.h"

#include <complex.h>
#include <math.h>
#include <string.h>

#include "base/numeric.h"
#include "model/discretize.h"

#define FA__NX (2 * FA_MAX_MASSES + 2)

static const char fa__plant_keys[] = "beam.* motor.K motor.J motor.V friction.viscous coupling.H coupling.h "
                                     "experiment.payload_scale experiment.tip_mass experiment.stiffness_scale";
static const char fa__zoh_keys[] = "beam.* motor.K motor.J motor.V friction.viscous coupling.H coupling.h "
                                   "experiment.payload_scale experiment.tip_mass experiment.stiffness_scale inner.period";

/* M^-1 of the beam's n x n mass matrix by Gauss-Jordan with partial pivoting: 0, or -1 when
 * singular (the config's validation refuses that first). */
static int fa__inverse(int n, const double (*M)[FA_MAX_MASSES], double (*Mi)[FA_MAX_MASSES])
{
    double a[FA_MAX_MASSES][2 * FA_MAX_MASSES];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < 2 * n; j++) a[i][j] = j < n ? M[i][j] : (j - n == i ? 1.0 : 0.0);
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(a[r][c]) > fabs(a[p][c])) p = r;
        if (!(fabs(a[p][c]) > 0.0)) return -1;
        if (p != c)
            for (int j = 0; j < 2 * n; j++) { double t = a[p][j]; a[p][j] = a[c][j]; a[c][j] = t; }
        double d = a[c][c];
        for (int j = 0; j < 2 * n; j++) a[c][j] /= d;
        for (int r = 0; r < n; r++)
            if (r != c && a[r][c] != 0.0) {
                double f = a[r][c];
                for (int j = 0; j < 2 * n; j++) a[r][j] -= f * a[c][j];
            }
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) Mi[i][j] = a[i][j + n];
    return 0;
}

/* The linear plant x' = G x + g i, x = (Θ, Θ', θm, θm'), of arm (the motor's Coulomb friction
 * left out): 0, or -1 when the mass matrix is singular. */
static int fa__plant(const fa_arm *arm, double viscous, double *G, double *g, int *nx)
{
    int n = arm->beam.n, N = 2 * n + 2;
    double Mi[FA_MAX_MASSES][FA_MAX_MASSES];
    if (fa__inverse(n, arm->beam.M, Mi)) return -1;
    memset(G, 0, sizeof(double) * (size_t)(N * N));
    memset(g, 0, sizeof(double) * (size_t)N);
    for (int i = 0; i < n; i++) {
        G[i * N + n + i] = 1.0;
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += Mi[i][k] * arm->beam.A[k][j];
            G[(n + i) * N + j] = s;
        }
        double sb = 0.0;
        for (int k = 0; k < n; k++) sb += Mi[i][k] * arm->beam.B[k];
        G[(n + i) * N + 2 * n] = sb;
        /* the tip's damping: M^-1 e_n d M_nn */
        G[(n + i) * N + 2 * n - 1] -= Mi[i][n - 1] * arm->beam.tip_damping * arm->beam.M[n - 1][n - 1];
    }
    double J = arm->motor.J;
    G[(2 * n) * N + 2 * n + 1] = 1.0;
    for (int j = 0; j < n; j++) G[(2 * n + 1) * N + j] = -arm->coupling.H[j] / J;
    G[(2 * n + 1) * N + 2 * n] = -arm->coupling.h / J;
    G[(2 * n + 1) * N + 2 * n + 1] = -(arm->motor.V + viscous) / J;
    g[2 * n + 1] = arm->motor.K / J;
    *nx = N;
    return 0;
}

/* One arm's plant, and its exact discretisation over T */
static int fa__check_arm(const fa_config *c, const fa_arm *arm, const char *which, char *err, size_t errlen)
{
    double G[FA__NX * FA__NX], g[FA__NX], Phi[FA__NX * FA__NX], Gam[FA__NX];
    char what[96];
    int nx;
    if (fa__plant(arm, c->friction_viscous, G, g, &nx)) return 0;   /* singular: validation says so */
    snprintf(what, sizeof what, "the %splant's state matrix", which);
    if (fa_config_check_derived(c, what, G, (size_t)(nx * nx), fa__plant_keys, err, errlen)) return 2;
    if (fa_config_check_derived(c, what, g, (size_t)nx, fa__plant_keys, err, errlen)) return 2;
    /* its characteristic polynomial (the design's denominators): products of its eigenvalues */
    {
        gsl_matrix_view Gv = gsl_matrix_view_array(G, (size_t)nx, (size_t)nx);
        gsl_matrix *W = gsl_matrix_alloc((size_t)nx, (size_t)nx);
        gsl_vector_complex *ev = gsl_vector_complex_alloc((size_t)nx);
        gsl_eigen_nonsymm_workspace *ws = gsl_eigen_nonsymm_alloc((size_t)nx);
        int st = -1;
        double complex r[FA__NX];
        if (W && ev && ws) {
            gsl_matrix_memcpy(W, &Gv.matrix);
            st = fa_gsl_eigen_nonsymm(W, ev, ws);
            for (int i = 0; st == 0 && i < nx; i++) {
                gsl_complex z = gsl_vector_complex_get(ev, (size_t)i);
                r[i] = GSL_REAL(z) + I * GSL_IMAG(z);
            }
        }
        if (W) gsl_matrix_free(W);
        if (ev) gsl_vector_complex_free(ev);
        if (ws) gsl_eigen_nonsymm_free(ws);
        snprintf(what, sizeof what, "the %splant's characteristic polynomial", which);
        if (st) return fa_config_refuse_derived(c, what, INFINITY, fa__plant_keys, err, errlen);
        fa_poly p = fa_poly_from_roots(r, nx);
        if (fa_config_check_derived(c, what, p.c, (size_t)(p.deg + 1), fa__plant_keys, err, errlen)) return 2;
    }
    snprintf(what, sizeof what, "the %splant discretised over [inner] period", which);
    if (fa_c2d_ss_zoh(nx, 1, G, g, c->inner_period, Phi, Gam))
        return fa_config_refuse_derived(c, what, INFINITY, fa__zoh_keys, err, errlen);
    if (fa_config_check_derived(c, what, Phi, (size_t)(nx * nx), fa__zoh_keys, err, errlen)) return 2;
    if (fa_config_check_derived(c, what, Gam, (size_t)nx, fa__zoh_keys, err, errlen)) return 2;
    return 0;
}

static int fa__check_poly(const fa_config *c, const char *what, const fa_poly *p, const char *keys, char *err, size_t errlen)
{
    return fa_config_check_derived(c, what, p->c, (size_t)(p->deg + 1), keys, err, errlen);
}

int fa_config_check_plant(const fa_config *c, char *err, size_t errlen)
{
    fa_arm arm, sim;
    fa_config_arm(c, &arm);
    int n = arm.beam.n;
    if (fa__check_arm(c, &arm, "", err, errlen)) return 2;
    /* as simulated: the tip mass scaled, the beam's springs scaled (sim/sim_setup.c) */
    sim = arm;
    if (c->payload_scale > 0.0 && c->payload_scale != 1.0)
        for (int j = 0; j < n; j++) sim.beam.M[n - 1][j] *= c->payload_scale;
    if (c->stiffness_scale > 0.0 && c->stiffness_scale != 1.0) {
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) sim.beam.A[i][j] *= c->stiffness_scale;
            sim.beam.B[i] *= c->stiffness_scale;
            sim.coupling.H[i] *= c->stiffness_scale;
        }
        sim.coupling.h *= c->stiffness_scale;
    }
    if (memcmp(&sim, &arm, sizeof arm) && fa__check_arm(c, &sim, "simulated ", err, errlen)) return 2;
    /* the friction's accelerations, the encoder's quantum */
    double fr[4] = {c->coulomb_pos / c->motor_J, c->coulomb_neg / c->motor_J, c->coulomb_pos / c->stiction_window,
                    c->encoder_cpr > 0.0 ? 2.0 * M_PI / c->encoder_cpr : 0.0};
    if (fa_config_check_derived(c, "the friction's acceleration", fr, 3,
                                "friction.coulomb friction.coulomb_pos friction.coulomb_neg friction.stiction_window motor.J",
                                err, errlen) ||
        fa_config_check_derived(c, "the encoder's quantum", fr + 3, 1, "sensors.encoder_cpr", err, errlen))
        return 2;
    /* the outer controller as given: R(z) normalised by its denominator's leading coefficient,
     * and the LQR weights relative to each other */
    if (c->scheme_R_num.n > 0 && c->scheme_R_den.n > 0 && c->scheme_R_den.v[0] != 0.0) {
        double rz[2 * FA_LIST_MAX];
        int nr = 0;
        for (int i = 0; i < c->scheme_R_num.n && nr < 2 * FA_LIST_MAX; i++) rz[nr++] = c->scheme_R_num.v[i] / c->scheme_R_den.v[0];
        for (int i = 0; i < c->scheme_R_den.n && nr < 2 * FA_LIST_MAX; i++) rz[nr++] = c->scheme_R_den.v[i] / c->scheme_R_den.v[0];
        if (fa_config_check_derived(c, "R(z) normalised", rz, (size_t)nr, "scheme.R_num scheme.R_den", err, errlen)) return 2;
    }
    if (c->pp_filter_tau > 0.0 && c->controller == FA_CTRL_POLE_PLACEMENT) {
        double pole = 1.0 / c->pp_filter_tau;
        if (fa_config_check_derived(c, "the pole-placement filter's pole 1/tau", &pole, 1, "scheme.pp_filter_tau", err, errlen))
            return 2;
    }
    if (c->scheme_type == 3 && c->controller == FA_CTRL_LQR) {
        double w[FA_LIST_MAX + 1];
        int nw = 0;
        w[nw++] = 1.0 / c->lqr_R2;
        for (int i = 0; i < c->lqr_R1.n && nw < FA_LIST_MAX + 1; i++) w[nw++] = c->lqr_R1.v[i] / c->lqr_R2;
        if (fa_config_check_derived(c, "the LQR weights R1 / R2", w, (size_t)nw, "scheme.lqr_R1 scheme.lqr_R2", err, errlen))
            return 2;
    }
    if (c->scheme_type == 0) return 0;   /* standard: no inner loop, no decoupling */
    /* the compensation: the decoupling current C0 / K, ℋ / K, h / K, the Coulomb current's acceleration */
    double comp[FA_MAX_MASSES + 3];
    int nc = 0;
    comp[nc++] = c->inner_c0 / c->motor_K;
    comp[nc++] = c->inner_h / c->motor_K;
    for (int i = 0; i < c->inner_H.n && i < FA_MAX_MASSES; i++) comp[nc++] = c->inner_H.v[i] / c->motor_K;
    comp[nc++] = fmax(c->inner_coulomb_comp_pos, c->inner_coulomb_comp_neg) * c->motor_K / c->motor_J;
    if (fa_config_check_derived(c, "the coupling and Coulomb compensation", comp, (size_t)nc,
                                "inner.c0 inner.h inner.H inner.coulomb_comp inner.coulomb_comp_pos inner.coulomb_comp_neg "
                                "motor.K motor.J", err, errlen))
        return 2;
    /* the inner loop M(z) (eq. 36) with a(z), b(z) as given or designed */
    static const char inner_keys[] = "inner.a inner.a_den inner.b inner.b_den inner.period inner.delay motor.K motor.J motor.V";
    fa_ztf a, b, M;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    a.b.deg = c->inner_a.n - 1;
    a.a.deg = c->inner_a_den.n - 1;
    b.b.deg = c->inner_b.n - 1;
    b.a.deg = c->inner_b_den.n - 1;
    for (int k = 0; k < c->inner_a.n && k <= FA_POLY_MAX; k++) a.b.c[k] = c->inner_a.v[k];
    for (int k = 0; k < c->inner_a_den.n && k <= FA_POLY_MAX; k++) a.a.c[k] = c->inner_a_den.v[k];
    for (int k = 0; k < c->inner_b.n && k <= FA_POLY_MAX; k++) b.b.c[k] = c->inner_b.v[k];
    for (int k = 0; k < c->inner_b_den.n && k <= FA_POLY_MAX; k++) b.a.c[k] = c->inner_b_den.v[k];
    if (a.b.deg < 0 || b.b.deg < 0 || a.a.deg < 0 || b.a.deg < 0 || !(a.a.c[0] != 0.0) || !(b.a.c[0] != 0.0)) return 0;
    if (fa_inner_loop_ztf_iir(c->motor_K / c->motor_J, c->motor_V / c->motor_J, &a, &b, c->inner_period, c->inner_delay,
                              &M) == 0) {
        if (fa__check_poly(c, "the inner loop M(z)", &M.b, inner_keys, err, errlen) ||
            fa__check_poly(c, "the inner loop M(z)", &M.a, inner_keys, err, errlen))
            return 2;
    }
    return 0;
}

int fa_controllers_check(const fa_config *c, const fa_controllers *ctl, char *err, size_t errlen)
{
    static const char inner_keys[] = "inner.a inner.a_den inner.b inner.b_den inner.c0 inner.H inner.h inner.coulomb_comp "
                                     "inner.coulomb_comp_pos inner.coulomb_comp_neg motor.K";
    static const char outer_keys[] = "scheme.* beam.* motor.* coupling.* inner.* trajectory.*";
    const fa_inner_coeffs *in = &ctl->inner;
    double v[8 * FLEXARM_SOS_MAX + 16];
    int k = 0;
    const fa_sos_coeffs *s2[2] = {&in->a, &in->b};
    for (int q = 0; q < 2; q++) {
        v[k++] = s2[q]->gain;
        for (int i = 0; i < s2[q]->n_sections && i < FLEXARM_SOS_MAX; i++) {
            v[k++] = s2[q]->sec[i].b0; v[k++] = s2[q]->sec[i].b1; v[k++] = s2[q]->sec[i].b2;
            v[k++] = s2[q]->sec[i].a1; v[k++] = s2[q]->sec[i].a2;
        }
    }
    v[k++] = in->inv_K; v[k++] = in->coulomb_pos_A; v[k++] = in->coulomb_neg_A; v[k++] = in->c0; v[k++] = in->h;
    for (int i = 0; i < in->n_masses && i < FLEXARM_MAX_MASSES; i++) v[k++] = in->H[i];
    if (fa_config_check_derived(c, "the inner controller", v, (size_t)k, inner_keys, err, errlen)) return 2;
    double o[2 * FA_MAX_MASSES + 2];
    int m = 0;
    for (int i = 0; i < 2 * ctl->n_masses && i < 2 * FA_MAX_MASSES; i++) o[m++] = ctl->lambda[i];
    o[m++] = ctl->acceleration;
    if (fa_config_check_derived(c, "the outer controller", o, (size_t)m, outer_keys, err, errlen)) return 2;
    if (fa_config_check_derived(c, "the outer controller's closed-loop poles", ctl->cl_pole_re, (size_t)ctl->n_cl_poles,
                                outer_keys, err, errlen) ||
        fa_config_check_derived(c, "the outer controller's closed-loop poles", ctl->cl_pole_im, (size_t)ctl->n_cl_poles,
                                outer_keys, err, errlen))
        return 2;
    return 0;
}

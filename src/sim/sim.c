/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sim.c - see sim.h */
#include "sim/sim.h"
#include "model/damping.h"

#include <gsl/gsl_linalg.h>
#include <gsl/gsl_randist.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* Solve M x = rhs for a row-major matrix with row stride FA_MAX_MASSES. */
static int fa__solve(int n, const double *M, const double *rhs, double *x)
{
    gsl_matrix *m = gsl_matrix_alloc((size_t)n, (size_t)n);
    gsl_permutation *p = gsl_permutation_alloc((size_t)n);
    gsl_vector *b = gsl_vector_alloc((size_t)n), *xv = gsl_vector_alloc((size_t)n);
    int sgn, st;
    for (int i = 0; i < n; i++) {
        gsl_vector_set(b, (size_t)i, rhs[i]);
        for (int j = 0; j < n; j++) gsl_matrix_set(m, (size_t)i, (size_t)j, M[i * FA_MAX_MASSES + j]);
    }
    st = gsl_linalg_LU_decomp(m, p, &sgn);
    if (!st && fabs(gsl_linalg_LU_det(m, sgn)) > 0) st = gsl_linalg_LU_solve(m, p, b, xv);
    else st = -1;
    if (!st) for (int i = 0; i < n; i++) x[i] = gsl_vector_get(xv, (size_t)i);
    gsl_matrix_free(m); gsl_permutation_free(p); gsl_vector_free(b); gsl_vector_free(xv);
    return st;
}

int fa_beam_deflection_per_acceleration(const fa_beam *b, double *out)
{
    double m1[FA_MAX_MASSES], d[FA_MAX_MASSES];
    for (int i = 0; i < b->n; i++) {
        m1[i] = 0.0;
        for (int j = 0; j < b->n; j++) m1[i] += b->M[i][j];
    }
    if (fa__solve(b->n, &b->A[0][0], m1, d)) return -1;
    for (int i = 0; i < b->n; i++) out[i] = -d[i];
    return 0;
}

void fa_sim_linear_model(const fa_sim *s, double *A, int lda, double *b)
{
    int n = s->n, nx = s->nx;
    for (int i = 0; i < nx; i++) {
        b[i] = 0.0;
        for (int j = 0; j < nx; j++) A[i * lda + j] = 0.0;
    }
    A[0 * lda + 1] = 1.0;
    for (int j = 0; j < nx; j++) A[1 * lda + j] = s->drive_row[j] * s->inv_J;
    b[1] = s->inv_J;
    for (int r = 0; r < n; r++) {
        A[(2 + r) * lda + 2 + n + r] = 1.0;
        for (int j = 0; j < nx; j++) A[(2 + n + r) * lda + j] = s->acc_rows[r][j];
    }
    if (s->clamp_tip)
        for (int j = 0; j < nx; j++) { A[(1 + n) * lda + j] = 0.0; A[(1 + 2 * n) * lda + j] = 0.0; }
}

/* One RK4 substep of x' = A x + b u (u constant) is exactly x+ = P x + q u.  Build the
 * stages t_j = T_j x + tau_j u:  T_1 = I, T_j = I + c_j h A T_{j-1}, tau_j = c_j h (A tau_{j-1} + b),
 * c = (1/2, 1/2, 1), and P = I + h/6 A (T_1 + 2 T_2 + 2 T_3 + T_4), q = h/6 sum w_j (A tau_j + b). */
static void fa__rk4_closed_form(fa_sim *s, double h, int stuck)
{
    enum { NX = FA_SIM_NX };
    int nx = s->nx;
    double A[NX][NX], b[NX], T[4][NX][NX], tau[4][NX];
    static const double c[4] = {0.0, 0.5, 0.5, 1.0}, w[4] = {1.0, 2.0, 2.0, 1.0};
    fa_sim_linear_model(s, &A[0][0], NX, b);
    if (stuck) {   /* static friction balances the drive: ω' = 0, and ω = 0 keeps θm still */
        for (int j = 0; j < nx; j++) A[1][j] = 0.0;
        A[0][1] = 0.0;
        b[1] = 0.0;
    }
    memset(T, 0, sizeof T);
    memset(tau, 0, sizeof tau);
    for (int i = 0; i < nx; i++) T[0][i][i] = 1.0;
    for (int st = 1; st < 4; st++)
        for (int i = 0; i < nx; i++) {
            double at = 0.0;
            for (int k = 0; k < nx; k++) at += A[i][k] * tau[st - 1][k];
            tau[st][i] = c[st] * h * (at + b[i]);
            for (int j = 0; j < nx; j++) {
                double a = 0.0;
                for (int k = 0; k < nx; k++) a += A[i][k] * T[st - 1][k][j];
                T[st][i][j] = (i == j ? 1.0 : 0.0) + c[st] * h * a;
            }
        }
    if (stuck) {
        for (int st = 0; st < 4; st++)
            for (int j = 0; j < nx; j++) {
                double d = 0.0;
                for (int k = 0; k < nx; k++) d += s->drive_row[k] * T[st][k][j];
                s->stuck_drive_row[st][j] = d;
            }
        for (int i = 0; i < nx; i++)
            for (int j = 0; j < nx; j++) {
                double a = 0.0;
                for (int k = 0; k < nx; k++)
                    a += A[i][k] * (T[0][k][j] + 2.0 * T[1][k][j] + 2.0 * T[2][k][j] + T[3][k][j]);
                s->Ps[i][j] = (i == j ? 1.0 : 0.0) + h / 6.0 * a;
            }
        return;
    }
    for (int i = 0; i < nx; i++) {
        double qi = 0.0;
        for (int st = 0; st < 4; st++) {
            double at = 0.0;
            for (int k = 0; k < nx; k++) at += A[i][k] * tau[st][k];
            qi += w[st] * (at + b[i]);
        }
        s->q[i] = h / 6.0 * qi;
        for (int j = 0; j < nx; j++) {
            double a = 0.0;
            for (int k = 0; k < nx; k++)
                a += A[i][k] * (T[0][k][j] + 2.0 * T[1][k][j] + 2.0 * T[2][k][j] + T[3][k][j]);
            s->P[i][j] = (i == j ? 1.0 : 0.0) + h / 6.0 * a;
        }
    }
    for (int st = 1; st < 4; st++) {
        for (int j = 0; j < nx; j++) s->stage_row[st - 1][j] = T[st][1][j];
        s->stage_u[st - 1] = tau[st][1];
    }
    for (int st = 0; st < 4; st++) {
        double du = 0.0;
        for (int j = 0; j < nx; j++) {
            double d = 0.0;
            for (int k = 0; k < nx; k++) d += s->drive_row[k] * T[st][k][j];
            s->stage_drive_row[st][j] = d;
        }
        for (int k = 0; k < nx; k++) du += s->drive_row[k] * tau[st][k];
        s->stage_drive_u[st] = du;
    }
}

int fa_sim_init(fa_sim *s, const fa_arm *arm, const fa_sim_opts *o, char *err, size_t errlen)
{
    memset(s, 0, sizeof *s);
    s->arm = *arm;
    s->n = arm->beam.n;
    s->T = o->T;
    s->substeps = o->substeps;
    s->delay = o->delay;
    s->clamp_tip = o->clamp_tip;
    s->encoder_cpr = o->encoder_cpr;
    s->tip_noise_std = o->tip_noise_std;
    s->tip_perturb = o->tip_perturb;
    s->tip_perturb_time = o->tip_perturb_time;
    int n = s->n;
    if (o->payload_scale > 0 && o->payload_scale != 1.0)
        for (int j = 0; j < n; j++) s->arm.beam.M[n - 1][j] *= o->payload_scale;
    for (int j = 0; j < n; j++) {
        double col[FA_MAX_MASSES], x[FA_MAX_MASSES];
        for (int i = 0; i < n; i++) col[i] = s->arm.beam.A[i][j];
        if (fa__solve(n, &s->arm.beam.M[0][0], col, x)) { snprintf(err, errlen, "simulator: mass matrix is singular"); return -1; }
        for (int i = 0; i < n; i++) s->MinvA[i][j] = x[i];
    }
    {
        double x[FA_MAX_MASSES], e[FA_MAX_MASSES] = {0};
        fa__solve(n, &s->arm.beam.M[0][0], s->arm.beam.B, s->MinvB);
        e[n - 1] = s->arm.beam.tip_damping * s->arm.beam.M[n - 1][n - 1];
        fa__solve(n, &s->arm.beam.M[0][0], e, x);
        for (int i = 0; i < n; i++) s->Minv_damp[i] = x[i];
    }
    s->nx = 2 + 2 * n;
    s->inv_J = 1.0 / s->arm.motor.J;
    memset(s->drive_row, 0, sizeof s->drive_row);
    memset(s->acc_rows, 0, sizeof s->acc_rows);
    s->drive_row[0] = -s->arm.coupling.h;
    s->drive_row[1] = -(s->arm.motor.V + s->arm.friction.viscous);
    for (int k = 0; k < n; k++) s->drive_row[2 + k] = -s->arm.coupling.H[k];
    for (int r = 0; r < n; r++) {
        s->acc_rows[r][0] = s->MinvB[r];
        for (int k = 0; k < n; k++) s->acc_rows[r][2 + k] = s->MinvA[r][k];
        s->acc_rows[r][2 + 2 * n - 1] = -s->Minv_damp[r];
    }
    if (s->arm.beam.n_modal_zeta > 0) {   /* structural damping (model/damping.h) */
        double G[FA_MAX_MASSES][FA_MAX_MASSES];
        if (fa_beam_damping_matrix(&s->arm.beam, s->arm.beam.modal_zeta, s->arm.beam.n_modal_zeta, G, err, errlen))
            return -1;
        for (int k = 0; k < n; k++) {
            double hg = 0.0;
            for (int j = 0; j < n; j++) hg += s->arm.coupling.H[j] * G[j][k];
            s->drive_row[2 + n + k] -= hg;
            s->drive_row[1] += hg;
            for (int r = 0; r < n; r++) {
                double ag = 0.0;
                for (int j = 0; j < n; j++) ag += s->MinvA[r][j] * G[j][k];
                s->acc_rows[r][2 + n + k] += ag;
                s->acc_rows[r][1] -= ag;
            }
        }
    }
    s->closed_form = 1;
    fa__rk4_closed_form(s, s->T / s->substeps, 0);
    fa__rk4_closed_form(s, s->T / s->substeps, 1);
    s->rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!s->rng) { snprintf(err, errlen, "simulator: out of memory"); return -1; }
    gsl_rng_set(s->rng, o->seed);
    fa_sim_set_rest(s, o->theta_m0);
    return 0;
}

void fa_sim_free(fa_sim *s)
{
    if (s->rng) gsl_rng_free(s->rng);
    s->rng = NULL;
}

void fa_sim_set_rest(fa_sim *s, double theta_m0)
{
    /* rows of A sum to -B for a physical beam, so the rest state is Θ = θm 1; solve it anyway */
    double rhs[FA_MAX_MASSES] = {0}, x[FA_MAX_MASSES] = {0};
    int n = s->n;
    for (int i = 0; i < n; i++) rhs[i] = -s->arm.beam.B[i] * theta_m0;
    if (fa__solve(n, &s->arm.beam.A[0][0], rhs, x)) for (int i = 0; i < n; i++) x[i] = theta_m0;
    s->theta_m = theta_m0;
    s->omega_m = 0.0;
    for (int i = 0; i < n; i++) { s->theta[i] = x[i]; s->dtheta[i] = 0.0; }
    if (s->clamp_tip) s->theta[n - 1] = 0.0;
    s->stuck = 1;
}

/* x = (θm, ωm, θ1..θn, θ'1..θ'n).  The step functions take n as an argument that the
 * specialisations below make a compile-time constant, so the small loops unroll. */
#if defined(__GNUC__)
#define FA__HOT static inline __attribute__((always_inline))
#else
#define FA__HOT static inline
#endif

FA__HOT double fa__dot(const double *a, const double *x, int nx)
{
    double d = 0.0;
    for (int k = 0; k < nx; k++) d += a[k] * x[k];
    return d;
}

/* torque on the motor from everything but Coulomb friction */
FA__HOT double fa__drive_torque(const fa_sim *s, const double *x, double i, int nx)
{
    return fa__dot(s->drive_row, x, nx) + s->arm.motor.K * i;
}

/* Karnopp: inside the window, stick while |drive| <= Coulomb level of its direction. */
FA__HOT int fa__sticks(const fa_sim *s, const double *x, double drive)
{
    const fa_friction *f = &s->arm.friction;
    if (fabs(x[1]) >= f->stiction_window) return 0;
    double lvl = drive >= 0 ? f->coulomb_pos : f->coulomb_neg;
    return fabs(drive) <= lvl;
}

FA__HOT void fa__deriv(const fa_sim *s, const double *x, double i, double *dx, int n)
{
    const fa_friction *f = &s->arm.friction;
    int nx = 2 + 2 * n;
    double drive = fa__drive_torque(s, x, i, nx), fr;
    if (fabs(x[1]) < f->stiction_window) {
        /* inside the window: static friction cancels the drive up to the Coulomb level */
        double lvl = drive >= 0 ? f->coulomb_pos : f->coulomb_neg;
        fr = fabs(drive) <= lvl ? drive : (drive >= 0 ? lvl : -lvl);
    } else fr = x[1] > 0 ? f->coulomb_pos : -f->coulomb_neg;
    dx[0] = x[1];
    dx[1] = (drive - fr) * s->inv_J;
    for (int r = 0; r < n; r++) {
        dx[2 + r] = x[2 + n + r];
        dx[2 + n + r] = fa__dot(s->acc_rows[r], x, nx);
    }
    if (s->clamp_tip) { dx[1 + n] = 0.0; dx[1 + 2 * n] = 0.0; }
}

FA__HOT void fa__rk4(const fa_sim *s, double *x, double i, double h, int n)
{
    double k1[FA_SIM_NX], k2[FA_SIM_NX], k3[FA_SIM_NX], k4[FA_SIM_NX], t[FA_SIM_NX];
    int nx = 2 + 2 * n;
    fa__deriv(s, x, i, k1, n);
    for (int k = 0; k < nx; k++) t[k] = x[k] + 0.5 * h * k1[k];
    fa__deriv(s, t, i, k2, n);
    for (int k = 0; k < nx; k++) t[k] = x[k] + 0.5 * h * k2[k];
    fa__deriv(s, t, i, k3, n);
    for (int k = 0; k < nx; k++) t[k] = x[k] + h * k3[k];
    fa__deriv(s, t, i, k4, n);
    for (int k = 0; k < nx; k++) x[k] += h / 6 * (k1[k] + 2 * k2[k] + 2 * k3[k] + k4[k]);
}

/* The closed-form substep, when the Coulomb force is the same at all four RK4 stages (then
 * it is the same arithmetic as fa__rk4, up to rounding); returns 0 when it does not apply. */
FA__HOT int fa__rk4_fast(const fa_sim *s, double *x, double i, int n)
{
    const fa_friction *f = &s->arm.friction;
    int nx = 2 + 2 * n;
    double w = x[1], y[FA_SIM_NX];
    if (w == 0.0) {   /* stuck: stays stuck while every stage's drive is within the Coulomb level */
        double ki = s->arm.motor.K * i;
        for (int st = 0; st < 4; st++) {
            double d = fa__dot(s->stuck_drive_row[st], x, nx) + ki;
            if (!(fabs(d) <= (d >= 0 ? f->coulomb_pos : f->coulomb_neg))) return 0;
        }
        if (!(f->stiction_window > 0)) return 0;
        for (int r = 0; r < nx; r++) y[r] = fa__dot(s->Ps[r], x, nx);
        for (int r = 0; r < nx; r++) x[r] = y[r];
        return 1;
    }
    double ki = s->arm.motor.K * i, u;
    if (fabs(w) >= f->stiction_window) {
        /* sliding: F = ±F_c by the sign of ω, at every stage */
        u = ki - (w > 0 ? f->coulomb_pos : -f->coulomb_neg);
        for (int st = 0; st < 3; st++) {
            double ws = fa__dot(s->stage_row[st], x, nx) + s->stage_u[st] * u;
            if (fabs(ws) < f->stiction_window || (ws > 0) != (w > 0)) return 0;
        }
    } else {
        /* breaking away inside the window: F = ±F_c by the sign of the drive, at every stage */
        double d0 = fa__dot(s->drive_row, x, nx) + ki;
        double lvl = d0 >= 0 ? f->coulomb_pos : f->coulomb_neg;
        if (!(fabs(d0) > lvl)) return 0;
        u = ki - (d0 >= 0 ? lvl : -lvl);
        for (int st = 0; st < 3; st++) {
            double ws = fa__dot(s->stage_row[st], x, nx) + s->stage_u[st] * u;
            double ds = fa__dot(s->stage_drive_row[st + 1], x, nx) + s->stage_drive_u[st + 1] * u + ki;
            if (!(fabs(ws) < f->stiction_window) || (ds >= 0) != (d0 >= 0) || !(fabs(ds) > lvl)) return 0;
        }
    }
    for (int r = 0; r < nx; r++) y[r] = fa__dot(s->P[r], x, nx) + s->q[r] * u;
    for (int r = 0; r < nx; r++) x[r] = y[r];
    return 1;
}

/* All substeps of one period. */
FA__HOT void fa__period(fa_sim *s, double *x, double i, double h, int n)
{
    for (int k = 0; k < s->substeps; k++) {
        if (s->closed_form && fa__rk4_fast(s, x, i, n)) s->fast_substeps++;
        else { fa__rk4(s, x, i, h, n); s->slow_substeps++; }
        /* hold a stuck motor exactly still (no creep inside the window) */
        if (fabs(x[1]) < s->arm.friction.stiction_window && fa__sticks(s, x, fa__drive_torque(s, x, i, 2 + 2 * n)))
            x[1] = 0.0;
    }
}

#define FA__PERIOD_N(N) \
    static void fa__period_##N(fa_sim *s, double *x, double i, double h) { fa__period(s, x, i, h, N); }
FA__PERIOD_N(1)
FA__PERIOD_N(2)
FA__PERIOD_N(3)
FA__PERIOD_N(4)
FA__PERIOD_N(5)
FA__PERIOD_N(6)
typedef char fa__period_covers_all[FA_MAX_MASSES == 6 ? 1 : -1];

void fa_sim_step(fa_sim *s, double i_cmd)
{
    double i = s->delay ? s->i_pending : i_cmd;
    double lim = s->arm.motor.i_max;
    if (!isfinite(i)) i = 0.0;             /* a NaN command is never applied */
    if (i > lim) i = lim;
    if (i < -lim) i = -lim;
    s->i_pending = i_cmd;
    s->i_applied = i;
    int n = s->n;
    double x[FA_SIM_NX];
    x[0] = s->theta_m;
    x[1] = s->omega_m;
    for (int k = 0; k < n; k++) { x[2 + k] = s->theta[k]; x[2 + n + k] = s->dtheta[k]; }
    double h = s->T / s->substeps;
    switch (n) {
    case 1: fa__period_1(s, x, i, h); break;
    case 2: fa__period_2(s, x, i, h); break;
    case 3: fa__period_3(s, x, i, h); break;
    case 4: fa__period_4(s, x, i, h); break;
    case 5: fa__period_5(s, x, i, h); break;
    default: fa__period_6(s, x, i, h); break;
    }
    s->theta_m = x[0];
    s->omega_m = x[1];
    for (int k = 0; k < n; k++) { s->theta[k] = x[2 + k]; s->dtheta[k] = x[2 + n + k]; }
    s->stuck = x[1] == 0.0;
    s->t += s->T;
    if (s->tip_perturb != 0.0 && !s->tip_perturbed && s->t >= s->tip_perturb_time - 0.5 * s->T) {
        fa_sim_perturb(s, s->n - 1, s->tip_perturb);
        s->tip_perturbed = 1;
    }
}

void fa_sim_perturb(fa_sim *s, int mass, double dtheta)
{
    if (mass >= 0 && mass < s->n && !s->clamp_tip) s->theta[mass] += dtheta;
}

void fa_sim_measure(fa_sim *s, fa_sample *out)
{
    out->t = s->t;
    if (s->encoder_cpr > 0) {
        double q = 2.0 * M_PI / s->encoder_cpr;
        out->theta_m = q * floor(s->theta_m / q + 0.5);
    } else out->theta_m = s->theta_m;
    for (int k = 0; k < s->n; k++) {
        double noise = s->tip_noise_std > 0 ? gsl_ran_gaussian(s->rng, s->tip_noise_std) : 0.0;
        out->theta[k] = s->theta[k] + noise;
    }
    out->current = s->i_applied;
}

double fa_sim_beam_energy(const fa_sim *s)
{
    /* E = 1/2 J wm^2 + 1/2 dΘ' M dΘ - 1/2 Θ' A Θ - θm B'Θ + 1/2 h θm^2: the Hamiltonian of
     * the model when A is symmetric and the coupling is the beam's own reaction (H = -B'). */
    int n = s->n;
    double e = 0.5 * s->arm.motor.J * s->omega_m * s->omega_m + 0.5 * s->arm.coupling.h * s->theta_m * s->theta_m;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            e += 0.5 * s->dtheta[i] * s->arm.beam.M[i][j] * s->dtheta[j];
            e -= 0.5 * s->theta[i] * s->arm.beam.A[i][j] * s->theta[j];
        }
        e -= s->theta[i] * s->arm.beam.B[i] * s->theta_m;
    }
    return e;
}

static int fa__sim_read(void *ctx, fa_sample *out)
{
    fa_sim_measure((fa_sim *)ctx, out);
    return 0;
}

static int fa__sim_command(void *ctx, double current)
{
    fa_sim_step((fa_sim *)ctx, current);
    return 0;
}

fa_plant_io fa_sim_plant_io(fa_sim *s)
{
    fa_plant_io io;
    io.ctx = s;
    io.n_masses = s->n;
    io.read = fa__sim_read;
    io.command = fa__sim_command;
    return io;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sim.c - see sim.h */
#include "sim/sim.h"
#include "model/damping.h"

#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_randist.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model/discretize.h"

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

/* The exact method's matrices: the generators Az (sliding) and Azs (stuck) over
 * z = (x, u), their exponentials over a period and over a search step, and the rows of
 * the event functions' derivatives. */
static int fa__exact_init(fa_sim *s)
{
    enum { NX = FA_SIM_NX, NZ = FA_SIM_NX + 1 };
    int n = s->n, nx = s->nx, nz = nx + 1;
    double A[NX * NX], As[NX * NX], b[NX], zero[NX], P[NX * NX], G[NX];
    memset(s->Az, 0, sizeof s->Az);
    s->Az[0][1] = 1.0;
    for (int j = 0; j < nx; j++) s->Az[1][j] = s->drive_row[j] * s->inv_J;
    s->Az[1][nx] = s->inv_J;
    for (int r = 0; r < n; r++) {
        s->Az[2 + r][2 + n + r] = 1.0;
        for (int j = 0; j < nx; j++) s->Az[2 + n + r][j] = s->acc_rows[r][j];
    }
    if (s->clamp_tip)
        for (int j = 0; j < nz; j++) { s->Az[1 + n][j] = 0.0; s->Az[1 + 2 * n][j] = 0.0; }
    memcpy(s->Azs, s->Az, sizeof s->Az);
    for (int j = 0; j < nz; j++) { s->Azs[0][j] = 0.0; s->Azs[1][j] = 0.0; }
    for (int i = 0; i < nx; i++) {
        for (int j = 0; j < nx; j++) { A[i * nx + j] = s->Az[i][j]; As[i * nx + j] = s->Azs[i][j]; }
        b[i] = s->Az[i][nx];
        zero[i] = 0.0;
    }
    /* spectral radius of the sliding and stuck dynamics sets the step of the event search */
    double rho = 0.0;
    {
        gsl_matrix *m = gsl_matrix_alloc((size_t)nx, (size_t)nx);
        gsl_vector_complex *ev = gsl_vector_complex_alloc((size_t)nx);
        gsl_eigen_nonsymm_workspace *w = gsl_eigen_nonsymm_alloc((size_t)nx);
        if (!m || !ev || !w) rho = -1.0;
        for (int pass = 0; pass < 2 && rho >= 0.0; pass++) {
            for (int i = 0; i < nx; i++)
                for (int j = 0; j < nx; j++) gsl_matrix_set(m, (size_t)i, (size_t)j, pass ? As[i * nx + j] : A[i * nx + j]);
            gsl_error_handler_t *old = gsl_set_error_handler_off();
            int st = gsl_eigen_nonsymm(m, ev, w);
            gsl_set_error_handler(old);
            if (st) { rho = -1.0; break; }
            for (int i = 0; i < nx; i++) rho = fmax(rho, gsl_complex_abs(gsl_vector_complex_get(ev, (size_t)i)));
        }
        if (w) gsl_eigen_nonsymm_free(w);
        if (ev) gsl_vector_complex_free(ev);
        if (m) gsl_matrix_free(m);
        if (rho < 0.0) return -1;
    }
    /* a whole period in one step when ρ T <= 1; else search segments with ρ h <= 1 */
    s->ev_fast = rho * s->T <= 1.0;
    double ne = ceil(rho * s->T);
    s->n_ev = ne < 1 ? 1 : ne > 100000 ? 100000 : (int)ne;
    s->h_ev = s->T / s->n_ev;
    if (fa_c2d_ss_zoh(nx, 1, A, b, s->T, P, G)) return -1;
    for (int i = 0; i < nx; i++) { s->Gam[i] = G[i]; for (int j = 0; j < nx; j++) s->Phi[i][j] = P[i * nx + j]; }
    if (fa_c2d_ss_zoh(nx, 1, As, zero, s->T, P, G)) return -1;
    for (int i = 0; i < nx; i++) for (int j = 0; j < nx; j++) s->PhiS[i][j] = P[i * nx + j];
    /* a stuck motor does not move: rows 0 and 1 of the stuck maps exactly (1 0 ...), (0 ...) */
    for (int j = 0; j < nx; j++) {
        s->PhiS[0][j] = j == 0 ? 1.0 : 0.0;
        s->PhiS[1][j] = 0.0;
    }
    /* derivative rows: r_{k+1} = r_k M (ω, the drive sliding, the drive stuck) */
    double r[NZ], t[NZ];
    for (int pass = 0; pass < 3; pass++) {
        double (*M)[NZ] = pass == 2 ? s->Azs : s->Az;
        double *r1 = pass == 0 ? s->w1 : pass == 1 ? s->dd1 : s->d1, *r4 = pass == 0 ? s->w4 : pass == 1 ? s->dd4 : s->d4;
        memset(r, 0, sizeof r);
        if (pass) for (int j = 0; j < nx; j++) r[j] = s->drive_row[j];
        else r[1] = 1.0;
        for (int k = 1; k <= 4; k++) {
            for (int j = 0; j < nz; j++) {
                double a = 0.0;
                for (int q = 0; q < nz; q++) a += r[q] * M[q][j];
                t[j] = a;
            }
            memcpy(r, t, sizeof r);
            if (k == 1) memcpy(r1, r, sizeof r);
            if (k == 4) memcpy(r4, r, sizeof r);
        }
    }
    return 0;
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
    s->method = o->method;
    if (s->substeps < 1) s->substeps = 1;
    /* the RK4 closed form is built for either method: the firmware's sim plant is made of it */
    fa__rk4_closed_form(s, s->T / s->substeps, 0);
    fa__rk4_closed_form(s, s->T / s->substeps, 1);
    if (s->method != FA_SIM_RK4 && fa__exact_init(s)) {
        snprintf(err, errlen, "simulator: the plant's matrix exponential failed");
        return -1;
    }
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

/* unroll the short fixed-length loops of the specialised step functions */
#if defined(__clang__)
#define FA__UNROLL                   /* clang unrolls these itself; forcing it makes sanitizer builds crawl */
#elif defined(__GNUC__) && __GNUC__ >= 8
#define FA__UNROLL _Pragma("GCC unroll 16")
#else
#define FA__UNROLL
#endif

FA__HOT double fa__dot(const double *a, const double *x, int nx)
{
    double d = 0.0;
    FA__UNROLL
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

/* cls (may be NULL): the friction at x, +1 for +F_c, -1 for -F_c, 0 static (balancing the drive) */
FA__HOT void fa__deriv_cls(const fa_sim *s, const double *x, double i, double *dx, int n, int *cls)
{
    const fa_friction *f = &s->arm.friction;
    int nx = 2 + 2 * n;
    double drive = fa__drive_torque(s, x, i, nx), fr;
    if (fabs(x[1]) < f->stiction_window) {
        /* inside the window: static friction cancels the drive up to the Coulomb level */
        double lvl = drive >= 0 ? f->coulomb_pos : f->coulomb_neg;
        fr = fabs(drive) <= lvl ? drive : (drive >= 0 ? lvl : -lvl);
        if (cls) *cls = fabs(drive) <= lvl ? 0 : drive >= 0 ? 1 : -1;
    } else {
        fr = x[1] > 0 ? f->coulomb_pos : -f->coulomb_neg;
        if (cls) *cls = x[1] > 0 ? 1 : -1;
    }
    dx[0] = x[1];
    dx[1] = (drive - fr) * s->inv_J;
    for (int r = 0; r < n; r++) {
        dx[2 + r] = x[2 + n + r];
        dx[2 + n + r] = fa__dot(s->acc_rows[r], x, nx);
    }
    if (s->clamp_tip) { dx[1 + n] = 0.0; dx[1 + 2 * n] = 0.0; }
}

/* One classical RK4 step; returns 1 when the four stages saw the same friction. */
FA__HOT int fa__rk4_cls(const fa_sim *s, double *x, double i, double h, int n)
{
    double k1[FA_SIM_NX], k2[FA_SIM_NX], k3[FA_SIM_NX], k4[FA_SIM_NX], t[FA_SIM_NX];
    int nx = 2 + 2 * n, c1, c2, c3, c4;
    fa__deriv_cls(s, x, i, k1, n, &c1);
    for (int k = 0; k < nx; k++) t[k] = x[k] + 0.5 * h * k1[k];
    fa__deriv_cls(s, t, i, k2, n, &c2);
    for (int k = 0; k < nx; k++) t[k] = x[k] + 0.5 * h * k2[k];
    fa__deriv_cls(s, t, i, k3, n, &c3);
    for (int k = 0; k < nx; k++) t[k] = x[k] + h * k3[k];
    fa__deriv_cls(s, t, i, k4, n, &c4);
    for (int k = 0; k < nx; k++) x[k] += h / 6 * (k1[k] + 2 * k2[k] + 2 * k3[k] + k4[k]);
    if (c1 == c2 && c2 == c3 && c3 == c4) return 1;
    /* +F_c and -F_c are one law when both are 0 */
    return s->arm.friction.coulomb_pos == 0.0 && s->arm.friction.coulomb_neg == 0.0 && c1 && c2 && c3 && c4;
}

/* hold a stuck motor exactly still (no creep inside the window) */
FA__HOT void fa__hold(const fa_sim *s, double *x, double i, int n)
{
    if (fabs(x[1]) < s->arm.friction.stiction_window && fa__sticks(s, x, fa__drive_torque(s, x, i, 2 + 2 * n)))
        x[1] = 0.0;
}

/* An RK4 step across a friction switch (its stages see different friction) is only first
 * order; it is halved, down to h / 2^FA__SPLIT_DEPTH, so the switch costs an error of that
 * step rather than of the whole substep. */
#define FA__SPLIT_DEPTH 20
#define FA__SPLIT_BUDGET 256         /* halvings per substep: a chattering step stops splitting */
static void fa__rk4_split(const fa_sim *s, double *x, double i, double h, int n, int depth, int *budget)
{
    double y[FA_SIM_NX];
    memcpy(y, x, sizeof y);
    if (fa__rk4_cls(s, y, i, h, n) || depth == 0 || *budget <= 0) { memcpy(x, y, sizeof y); return; }
    (*budget)--;
    fa__rk4_split(s, x, i, 0.5 * h, n, depth - 1, budget);
    fa__hold(s, x, i, n);
    fa__rk4_split(s, x, i, 0.5 * h, n, depth - 1, budget);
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
        else {
            int budget = FA__SPLIT_BUDGET;
            fa__rk4_split(s, x, i, h, n, FA__SPLIT_DEPTH, &budget);
            s->slow_substeps++;
        }
        fa__hold(s, x, i, n);
    }
}

/* ---- the exact method ---- */

#define FA__MAX(a, b) ((a) > (b) ? (a) : (b))

/* Friction regimes of the Karnopp law: stuck; Coulomb torque +F_c outside the window
 * (ω >= w) or inside it (|ω| < w, drive > F_c+); and the same for -F_c. */
enum { FA__STUCK = 0, FA__POS_OUT = 1, FA__POS_IN = 2, FA__NEG_OUT = -1, FA__NEG_IN = -2 };

/* An event function g = c·(ω or drive torque) + e, >= 0 while the regime holds; on
 * reaching zero the regime becomes `next` (FA__DECIDE: by the drive, inside the window). */
#define FA__DECIDE 9
typedef struct { int drive; double c, e; int next; } fa__ev;

FA__HOT int fa__events_of(const fa_sim *s, int r, fa__ev *ev)
{
    const fa_friction *f = &s->arm.friction;
    double w = f->stiction_window;
    /* a drive leaving +F_c or -F_c inside the window enters the static band [-F_c-, F_c+],
     * and sticks, unless the band is a point (no Coulomb friction): then it goes on through */
    int band = f->coulomb_pos + f->coulomb_neg > 0.0;
    switch (r) {
    case FA__STUCK:
        ev[0] = (fa__ev){1, -1.0, f->coulomb_pos, FA__POS_IN};
        ev[1] = (fa__ev){1, 1.0, f->coulomb_neg, FA__NEG_IN};
        return 2;
    case FA__POS_OUT: ev[0] = (fa__ev){0, 1.0, -w, FA__DECIDE}; return 1;
    case FA__NEG_OUT: ev[0] = (fa__ev){0, -1.0, -w, FA__DECIDE}; return 1;
    case FA__POS_IN:
        ev[0] = (fa__ev){1, 1.0, -f->coulomb_pos, band ? FA__STUCK : FA__NEG_IN};
        ev[1] = (fa__ev){0, -1.0, w, FA__POS_OUT};
        ev[2] = (fa__ev){0, 1.0, w, FA__NEG_OUT};
        return 3;
    default: /* FA__NEG_IN */
        ev[0] = (fa__ev){1, -1.0, -f->coulomb_neg, band ? FA__STUCK : FA__POS_IN};
        ev[1] = (fa__ev){0, 1.0, w, FA__NEG_OUT};
        ev[2] = (fa__ev){0, -1.0, w, FA__POS_OUT};
        return 3;
    }
}

/* Inside the window (or at rest): +F_c or -F_c by the drive, else stuck. */
FA__HOT int fa__window_regime(const fa_sim *s, double d)
{
    if (d > s->arm.friction.coulomb_pos) return FA__POS_IN;
    if (d < -s->arm.friction.coulomb_neg) return FA__NEG_IN;
    return FA__STUCK;
}

/* The regime of a state, as the RK4 reference reads it. */
FA__HOT int fa__regime(const fa_sim *s, const double *x, double ki, int nx)
{
    double w = s->arm.friction.stiction_window;
    if (x[1] >= w) return FA__POS_OUT;
    if (x[1] <= -w) return FA__NEG_OUT;
    return fa__window_regime(s, fa__dot(s->drive_row, x, nx) + ki);
}

/* The torque input u = K i - F of a sliding regime (0 when stuck). */
FA__HOT double fa__input(const fa_sim *s, int r, double ki)
{
    return r > 0 ? ki - s->arm.friction.coulomb_pos : r < 0 ? ki + s->arm.friction.coulomb_neg : 0.0;
}

/* The cubic Hermite interpolant of an event function g over [0, L] from its values and
 * slopes at both ends.  Returns 0 when g ends below zero, 1 when the interpolant stays
 * above margin inside the step, else 2 with *s_min its interior minimum (a fraction of L)
 * to check on the exact solution.  An end value near zero is exact: the next step starts
 * from it. */
FA__HOT int fa__hermite_clear(double g0, double d0, double g1, double d1, double L, double margin, double *s_min)
{
    if (g1 < 0.0) return 0;
    /* quick exit: h00 + h01 = 1 with both >= 0, and |h10|, |h11| <= 4/27 on [0, 1] */
    if ((g0 < g1 ? g0 : g1) - (4.0 / 27.0) * L * (fabs(d0) + fabs(d1)) > margin) return 1;
    double a1 = L * d0, a2 = -3.0 * g0 - 2.0 * L * d0 + 3.0 * g1 - L * d1, a3 = 2.0 * g0 + L * d0 - 2.0 * g1 + L * d1;
    /* quick exit: both ends above the margin and the interpolant convex or monotone there */
    double qa = 3.0 * a3, qb = 2.0 * a2, qc = a1, best = HUGE_VAL, sb = 0.0, roots[2];
    int nr = 0;
    if (fabs(qa) > 1e-300) {
        double disc = qb * qb - 4.0 * qa * qc;
        if (disc >= 0.0) {
            double sq = sqrt(disc), q = -0.5 * (qb + (qb >= 0 ? sq : -sq));
            roots[nr++] = q / qa;
            if (q != 0.0) roots[nr++] = qc / q;
        }
    } else if (fabs(qb) > 1e-300) roots[nr++] = -qc / qb;
    for (int k = 0; k < nr; k++) {
        double sr = roots[k];
        if (sr > 0.0 && sr < 1.0) {
            double p = ((a3 * sr + a2) * sr + a1) * sr + g0;
            if (p < best) { best = p; sb = sr; }
        }
    }
    if (best < margin) { *s_min = sb; return 2; }
    return 1;
}

/* The margin the Hermite interpolant must keep: 4 x its error bound L^4/384 max|g''''|
 * (from the ends), plus rounding relative to scale. */
FA__HOT double fa__margin(double L, double q0, double q1, double scale)
{
    double L2 = L * L, q = FA__MAX(fabs(q0), fabs(q1));
    return 4.0 * L2 * L2 / 384.0 * q + 1e-13 * scale;
}

/* The quantities the event functions are made of, at z: ω and the drive torque, each with
 * its first and fourth derivative (b[0..2] ω, b[3..5] drive); only those regime r uses. */
FA__HOT void fa__event_base(const fa_sim *s, int r, const double *z, double ki, double *b, int nx)
{
    if (r) {
        b[0] = z[1];
        b[1] = fa__dot(s->w1, z, nx + 1);
        b[2] = fa__dot(s->w4, z, nx + 1);
        if (r == FA__POS_IN || r == FA__NEG_IN) {   /* outside the window only ω matters */
            b[3] = fa__dot(s->drive_row, z, nx) + ki;
            b[4] = fa__dot(s->dd1, z, nx + 1);
            b[5] = fa__dot(s->dd4, z, nx + 1);
        }
    } else {
        b[3] = fa__dot(s->drive_row, z, nx) + ki;
        b[4] = fa__dot(s->d1, z, nx);
        b[5] = fa__dot(s->d4, z, nx);
    }
}

/* Event function ev from the base quantities: value g, first derivative d, fourth q. */
FA__HOT void fa__event_fn(const fa__ev *ev, const double *b, double *g, double *d, double *q)
{
    const double *v = ev->drive ? b + 3 : b;
    *g = ev->c * v[0] + ev->e;
    *d = ev->c * v[1];
    *q = ev->c * v[2];
}

FA__HOT double fa__ev_scale(const fa_sim *s, const fa__ev *ev, double w0, double w1, double d0, double L)
{
    const fa_friction *f = &s->arm.friction;
    double base = ev->drive ? FA__MAX(f->coulomb_pos, f->coulomb_neg) : FA__MAX(FA__MAX(fabs(w0), fabs(w1)), f->stiction_window);
    return base + fabs(d0) * L;
}

/* The exact flow of one regime over a segment as its Taylor series z(t) = sum V_k t^k
 * (V_k = M^k z / k!), summed until the terms over the segment fall below 1e-18 of the
 * state: exact to rounding, since ρ L <= 1. */
#define FA__KMAX 60
typedef struct {
    int K;
    double V[FA__KMAX + 1][FA_SIM_NX + 1];
} fa__series;

FA__HOT void fa__series_build(const fa_sim *s, int r, const double *z, double L, fa__series *S, int nz)
{
    enum { NZ = FA_SIM_NX + 1 };
    const double (*M)[NZ] = r ? (const double (*)[NZ])s->Az : (const double (*)[NZ])s->Azs;
    int k;
    double big = 0.0, Lk = 1.0;
    memcpy(S->V[0], z, sizeof(double) * (size_t)nz);
    for (int i = 0; i < nz; i++) big = FA__MAX(big, fabs(z[i]));
    double prev = big;
    for (k = 1; k <= FA__KMAX; k++) {
        double mx = 0.0;
        Lk *= L;
        double rk = 1.0 / k;
        FA__UNROLL
        for (int i = 0; i < nz; i++) {
            double a = fa__dot(M[i], S->V[k - 1], nz) * rk;
            S->V[k][i] = a;
            mx = FA__MAX(mx, fabs(a));
        }
        mx *= Lk;
        big = FA__MAX(big, mx);
        if (k >= 3 && mx <= 1e-18 * big && prev <= 1e-17 * big) break;
        prev = mx;
    }
    S->K = k > FA__KMAX ? FA__KMAX : k;
}

FA__HOT void fa__series_state(const fa__series *S, int r, double t, double *out, int nz)
{
    memcpy(out, S->V[S->K], sizeof(double) * (size_t)nz);
    for (int k = S->K - 1; k >= 0; k--) {
        FA__UNROLL
        for (int i = 0; i < nz; i++) out[i] = out[i] * t + S->V[k][i];
    }
    if (!r) { out[0] = S->V[0][0]; out[1] = 0.0; }
}

/* Coefficients of event function ev along the series: g(t) = sum cf[k] t^k. */
static void fa__series_event(const fa_sim *s, const fa__series *S, const fa__ev *ev, double ki, double *cf)
{
    int nx = s->nx;
    for (int k = 0; k <= S->K; k++) cf[k] = ev->c * (ev->drive ? fa__dot(s->drive_row, S->V[k], nx) : S->V[k][1]);
    cf[0] += ev->c * (ev->drive ? ki : 0.0) + ev->e;
}

/* g(t) and its first and fourth derivatives from the coefficients */
static void fa__poly_eval(const double *cf, int K, double t, double *g, double *d, double *q)
{
    double v = cf[K], dv = 0.0, qv = 0.0;
    for (int k = K - 1; k >= 0; k--) v = v * t + cf[k];
    if (d) { for (int k = K; k >= 1; k--) dv = dv * t + k * cf[k]; *d = dv; }
    if (q) { for (int k = K; k >= 4; k--) qv = qv * t + (double)k * (k - 1) * (k - 2) * (k - 3) * cf[k]; *q = qv; }
    *g = v;
}

/* Checks regime r over the segment [0, L] of series S for an event.  Returns the earliest
 * located event time in (0, L] with *to the regime after it (on the far side: g < 0,
 * within FA_SIM_EVENT_TOL of time), or a negative value when there is none. */
FA__HOT double fa__find_event(const fa_sim *s, int r, const fa__series *S, const double *z1, double L, double ki, int *to,
                              int nx)
{
    fa__ev evs[3];
    int ne = fa__events_of(s, r, evs);
    double best = -1.0, cf[FA__KMAX + 1];
    double b0[6], b1[6];
    fa__event_base(s, r, S->V[0], ki, b0, nx);
    fa__event_base(s, r, z1, ki, b1, nx);
    for (int k = 0; k < ne; k++) {
        double g0, d0, q0, g1, d1, q1, sm, gb, a = 0.0, b;
        fa__event_fn(&evs[k], b0, &g0, &d0, &q0);
        fa__event_fn(&evs[k], b1, &g1, &d1, &q1);
        int c = fa__hermite_clear(g0, d0, g1, d1, L, fa__margin(L, q0, q1, fa__ev_scale(s, &evs[k], g0, g1, d0, L)), &sm);
        if (c == 1) continue;
        fa__series_event(s, S, &evs[k], ki, cf);
        if (c == 0) { b = L; gb = g1; }
        else {
            b = sm * L;
            if (b <= FA_SIM_EVENT_TOL) continue;
            fa__poly_eval(cf, S->K, b, &gb, NULL, NULL);
            if (!(gb < 0.0)) continue;
        }
        if (best >= 0.0 && best <= a) continue;
        /* Illinois regula falsi on [a, b], g(a) >= 0 > g(b); bisection if it stalls */
        double ga = g0 > 0.0 ? g0 : 0.0;
        int side = 0;
        for (int it = 0; it < 200 && b - a > FA_SIM_EVENT_TOL; it++) {
            double m = ga - gb > 0.0 ? a + (b - a) * ga / (ga - gb) : 0.5 * (a + b);
            if (!(m > a && m < b) || it >= 60) m = 0.5 * (a + b);
            double gm;
            fa__poly_eval(cf, S->K, m, &gm, NULL, NULL);
            if (gm < 0.0) {
                b = m; gb = gm;
                if (side == -1) ga *= 0.5;
                side = -1;
            } else {
                a = m; ga = gm;
                if (side == 1) gb *= 0.5;
                side = 1;
            }
        }
        if (best < 0.0 || b < best) { best = b; *to = evs[k].next; }
    }
    return best;
}

/* One period of the exact method; returns 1 if the period was one step (no event near). */
FA__HOT int fa__exact_period(fa_sim *s, double *x, double i, int n)
{
    enum { NZ = FA_SIM_NX + 1 };
    int nx = 2 + 2 * n;
    double ki = s->arm.motor.K * i, z[NZ];
    int r = fa__regime(s, x, ki, nx);
    memcpy(z, x, sizeof(double) * (size_t)nx);
    if (r == FA__STUCK) z[1] = 0.0;   /* inside the window with the drive within the level: stuck */
    z[nx] = fa__input(s, r, ki);
    if (s->ev_fast) {
        /* the whole period in one step by its exponential, when no event function can reach zero */
        double z1[NZ];
        fa__ev evs[3];
        int ne = fa__events_of(s, r, evs), clear = 1;
        if (r) for (int k = 0; k < nx; k++) z1[k] = fa__dot(s->Phi[k], z, nx) + s->Gam[k] * z[nx];
        else {
            for (int k = 2; k < nx; k++) z1[k] = fa__dot(s->PhiS[k], z, nx);
            z1[0] = z[0];
            z1[1] = 0.0;
        }
        z1[nx] = z[nx];
        double b0[6], b1[6];
        fa__event_base(s, r, z, ki, b0, nx);
        fa__event_base(s, r, z1, ki, b1, nx);
        for (int k = 0; k < ne && clear; k++) {
            double g0, d0, q0, g1, d1, q1, sm;
            fa__event_fn(&evs[k], b0, &g0, &d0, &q0);
            fa__event_fn(&evs[k], b1, &g1, &d1, &q1);
            clear = fa__hermite_clear(g0, d0, g1, d1, s->T,
                                      fa__margin(s->T, q0, q1, fa__ev_scale(s, &evs[k], z[1], z1[1], d0, s->T)), &sm) == 1;
        }
        if (clear) {
            memcpy(x, z1, sizeof(double) * (size_t)nx);
            return 1;
        }
    }
    /* segments to the period's end (or to the next search step when ρ T > 1); locate the
     * earliest event in each, switch the regime there, go on */
    fa__series S;
    double tau = 0.0;
    int nev = 0;
    while (s->T - tau > FA_SIM_EVENT_TOL) {
        double next = s->T;
        if (!s->ev_fast) {
            next = (floor(tau / s->h_ev + 1e-9) + 1.0) * s->h_ev;
            if (next > s->T - 1e-9 * s->h_ev) next = s->T;
        }
        double L = next - tau, te = -1.0, z1[NZ];
        int to = 0;
        fa__series_build(s, r, z, L, &S, nx + 1);
        fa__series_state(&S, r, L, z1, nx + 1);
        if (nev < 1000) te = fa__find_event(s, r, &S, z1, L, ki, &to, nx);
        else s->event_overflow++;   /* Zeno guard: the period finishes in its regime */
        if (te < 0.0) {
            memcpy(z, z1, sizeof z1);
            tau = next;
            continue;
        }
        fa__series_state(&S, r, te, z, nx + 1);
        tau += te;
        if (to == FA__DECIDE) to = fa__window_regime(s, fa__dot(s->drive_row, z, nx) + ki);
        r = to;
        if (r == FA__STUCK) z[1] = 0.0;
        z[nx] = fa__input(s, r, ki);
        nev++;
        s->events++;
    }
    memcpy(x, z, sizeof(double) * (size_t)nx);
    return 0;
}

#define FA__PERIOD_N(N) \
    static void fa__period_##N(fa_sim *s, double *x, double i, double h) \
    { \
        if (s->method == FA_SIM_RK4) fa__period(s, x, i, h, N); \
        else if (fa__exact_period(s, x, i, N)) s->fast_substeps++; \
        else s->slow_substeps++; \
    }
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

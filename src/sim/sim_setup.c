/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sim_setup.c - setting the simulator up (see sim.h): the linear model, RK4's closed form on
 * linear stretches, the exact integration's matrix exponential and Taylor rows, rest states. */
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
#include "sim/sim_taylor.h"
#include "base/numeric.h"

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

/* ‖D⁻¹ M D‖∞ with D the balancing of M (gsl_linalg_balance_matrix): the rate the flow's
 * Taylor terms fall off at, in balanced units; negative on failure. */
static double fa__balanced_norm(const double (*M)[FA_SIM_NX + 1], int nz)
{
    gsl_matrix *m = gsl_matrix_alloc((size_t)nz, (size_t)nz);
    gsl_vector *d = gsl_vector_alloc((size_t)nz);
    double nb = -1.0;
    if (m && d) {
        for (int i = 0; i < nz; i++)
            for (int j = 0; j < nz; j++) gsl_matrix_set(m, (size_t)i, (size_t)j, M[i][j]);
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int st = fa_gsl_balance_matrix(m, d);
        gsl_set_error_handler(old);
        if (!st) {
            nb = 0.0;
            for (int i = 0; i < nz; i++) {
                double r = 0.0;
                for (int j = 0; j < nz; j++) r += fabs(gsl_matrix_get(m, (size_t)i, (size_t)j));
                nb = r > nb ? r : nb;
            }
            if (!isfinite(nb)) nb = -1.0;
        }
    }
    if (d) gsl_vector_free(d);
    if (m) gsl_matrix_free(m);
    return nb;
}

/* The rows of the whole period in one product (sim.h: per_p, per_s, ZT, ZTs), from the
 * sub-step's maps on z = (x, u): sliding [Phi Gam; 0 1], stuck [PhiS 0; 0 1]. */
static void fa__period_rows(fa_sim *s)
{
    enum { NZ = FA_SIM_NX + 1 };
    int nx = s->nx, nz = nx + 1;
    double E[NZ][NZ], Es[NZ][NZ], Z[NZ][NZ], Zs[NZ][NZ], Y[NZ][NZ];
    s->per_n = 0;
    if (s->n_sub < 3 || s->n_sub > FA_SIM_PER_MAX) return;   /* two sub-steps cost about the rows */
    memset(E, 0, sizeof E);
    memset(Es, 0, sizeof Es);
    memset(Z, 0, sizeof Z);
    memset(Zs, 0, sizeof Zs);
    for (int i = 0; i < nx; i++) {
        for (int j = 0; j < nx; j++) { E[i][j] = s->Phi[i][j]; Es[i][j] = s->PhiS[i][j]; }
        E[i][nx] = s->Gam[i];
    }
    E[nx][nx] = Es[nx][nx] = 1.0;
    for (int i = 0; i < nz; i++) Z[i][i] = Zs[i][i] = 1.0;
    for (int st = 0; st < s->n_sub; st++) {
        for (int j = 0; j < nz; j++) {
            for (int k = 0; k < 4; k++) {
                double a = 0.0, as = 0.0;
                for (int l = 0; l < nz; l++) { a += s->ev_cub[1][k][l] * Z[l][j]; as += s->ev_cub[2][k][l] * Zs[l][j]; }
                s->per_p[st][k][j] = a;
                s->per_s[st][k][j] = as;
            }
            double m = 0.0, ms = 0.0;
            for (int l = 0; l < nz; l++) { m += s->ev_marg[1][l] * fabs(Z[l][j]); ms += s->ev_marg[2][l] * fabs(Zs[l][j]); }
            /* one margin row for every sub-step: the largest of theirs, element by element */
            if (st == 0 || m > s->per_marg[0][j]) s->per_marg[0][j] = m;
            if (st == 0 || ms > s->per_marg[1][j]) s->per_marg[1][j] = ms;
            s->per_p[st][4][j] = Z[1][j];
        }
        for (int i = 0; i < nz; i++)
            for (int j = 0; j < nz; j++) {
                double a = 0.0;
                for (int l = 0; l < nz; l++) a += E[i][l] * Z[l][j];
                Y[i][j] = a;
            }
        memcpy(Z, Y, sizeof Z);
        for (int i = 0; i < nz; i++)
            for (int j = 0; j < nz; j++) {
                double a = 0.0;
                for (int l = 0; l < nz; l++) a += Es[i][l] * Zs[l][j];
                Y[i][j] = a;
            }
        memcpy(Zs, Y, sizeof Zs);
        for (int j = 0; j < nz; j++) s->per_p[st][5][j] = Z[1][j];
    }
    for (int i = 0; i < nx; i++)
        for (int j = 0; j < nz; j++) {
            s->ZT[i][j] = s->ZTc[j][i] = Z[i][j];
            s->ZTs[i][j] = s->ZTsc[j][i] = Zs[i][j];
        }
    for (int st = 0; st < s->n_sub; st++)
        for (int j = 0; j < nz; j++) {
            for (int k = 0; k < 6; k++) s->per_pc[st][j][k] = s->per_p[st][k][j];
            for (int k = 0; k < 4; k++) s->per_sc[st][j][k] = s->per_s[st][k][j];
        }
    s->per_n = s->n_sub;
}

/* The exact method's matrices: the generators Az (sliding) and Azs (stuck) over
 * z = (x, u), the sub-step, their exponentials over it, and the event quantities' rows. */
#define FA__NORM_H 0.5               /* ‖B‖ h_sub at most this */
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
    double nb = fa__balanced_norm((const double (*)[NZ])s->Az, nz), nbs = fa__balanced_norm((const double (*)[NZ])s->Azs, nz);
    if (nb < 0.0 || nbs < 0.0) return -1;
    nb = nb > nbs ? nb : nbs;
    s->gen_norm = nb;
    double m = ceil(nb * s->T / FA__NORM_H);
    if (!(m <= FA_SIM_MAX_SUBSTEPS)) {   /* more would be slow, and the cap would void the bound */
        s->n_sub = m < 2e9 ? (int)m : 2000000000;
        return -2;
    }
    s->n_sub = m < 1 ? 1 : (int)m;
    s->h_sub = s->T / s->n_sub;
    s->K = fa__taylor_order(nb * s->h_sub, FA_SIM_KMAX);
    if (s->K < 4) s->K = 4;
    if (fa_c2d_ss_zoh(nx, 1, A, b, s->h_sub, P, G)) return -1;
    for (int i = 0; i < nx; i++) { s->Gam[i] = G[i]; for (int j = 0; j < nx; j++) s->Phi[i][j] = P[i * nx + j]; }
    if (fa_c2d_ss_zoh(nx, 1, As, zero, s->h_sub, P, G)) return -1;
    for (int i = 0; i < nx; i++) for (int j = 0; j < nx; j++) s->PhiS[i][j] = P[i * nx + j];
    /* a stuck motor does not move: rows 0 and 1 of the stuck maps exactly (1 0 ...), (0 ...) */
    for (int j = 0; j < nx; j++) {
        s->PhiS[0][j] = j == 0 ? 1.0 : 0.0;
        s->PhiS[1][j] = 0.0;
    }
    /* the event quantities' rows: r_k = r_{k-1} M / k */
    memset(s->ev_row, 0, sizeof s->ev_row);
    memset(s->ev_cub, 0, sizeof s->ev_cub);
    memset(s->ev_rem, 0, sizeof s->ev_rem);
    memset(s->ev_abs, 0, sizeof s->ev_abs);
    memset(s->ev_marg, 0, sizeof s->ev_marg);
    for (int q = 0; q < 3; q++) {
        double (*M)[NZ] = q == 2 ? s->Azs : s->Az, (*R)[NZ] = s->ev_row[q], hk = 1.0;
        if (q) for (int j = 0; j < nx; j++) R[0][j] = s->drive_row[j];
        else R[0][1] = 1.0;
        for (int k = 0; k <= s->K; k++) {
            if (k > 0) {
                hk *= s->h_sub;
                for (int j = 0; j < nz; j++) {
                    double a = 0.0;
                    for (int l = 0; l < nz; l++) a += R[k - 1][l] * M[l][j];
                    R[k][j] = a / k;
                }
            }
            for (int j = 0; j < nz; j++) {
                if (k <= 3) {
                    s->ev_cub[q][k][j] = R[k][j] * hk;
                    s->ev_abs[q][j] += fabs(R[k][j]) * hk;
                } else s->ev_rem[q][j] += fabs(R[k][j]) * hk;
            }
        }
        for (int j = 0; j < nz; j++) s->ev_marg[q][j] = s->ev_rem[q][j] + 1e-12 * s->ev_abs[q][j];
    }
    /* the quick sub-steps' products, by columns of z */
    memset(s->Fs, 0, sizeof s->Fs);
    memset(s->Fp, 0, sizeof s->Fp);
    for (int j = 0; j < nz; j++) {
        for (int o = 0; o < nx; o++) {
            if (o >= 2) s->Fs[j][o - 2] = j < nx ? s->PhiS[o][j] : 0.0;
            s->Fp[j][o] = j < nx ? s->Phi[o][j] : s->Gam[o];
        }
        for (int k = 0; k < 4; k++) {
            s->Fs[j][nx - 2 + k] = s->ev_cub[2][k][j];
            s->Fp[j][nx + k] = s->ev_cub[1][k][j];
        }
    }
    fa__period_rows(s);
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
    if (o->stiffness_scale > 0 && o->stiffness_scale != 1.0) {   /* the beam's springs: A, B and their hub torque */
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) s->arm.beam.A[i][j] *= o->stiffness_scale;
            s->arm.beam.B[i] *= o->stiffness_scale;
            s->arm.coupling.H[i] *= o->stiffness_scale;
        }
        s->arm.coupling.h *= o->stiffness_scale;
    }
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
    int ex = s->method != FA_SIM_RK4 ? fa__exact_init(s) : 0;
    if (ex == -2) {
        snprintf(err, errlen, "simulator: the plant is too stiff for the exact method: its generator's norm %.3g 1/s "
                 "needs %d sub-steps of the %.4g ms period (at most %d); check the units of [motor] J and V "
                 "(V/J = %.3g 1/s) and of the beam's matrices, or set [sim] method = rk4 with enough substeps",
                 s->gen_norm, s->n_sub, 1e3 * s->T, FA_SIM_MAX_SUBSTEPS, s->arm.motor.V / s->arm.motor.J);
        return -1;
    }
    if (ex) {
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

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* design.c - see design.h.  Printing and header emission are in design_report.c. */
#include "base/errmsg.h"
#include "design/design.h"
#include "config/config.h"

#include "flexarm/qparabola.h"
#include "base/numeric.h"

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_matrix.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <string.h>


void fa_design_opts_default(fa_design_opts *o)
{
    memset(o, 0, sizeof *o);
    o->T = 0.003;
    o->inner_delay = 1;
    o->traj_order = -1;
}


/* Characteristic polynomial (monic, real) of a square matrix, from its eigenvalues. */
static int fa__charpoly(const gsl_matrix *A, fa_poly *p, double complex *eig)
{
    size_t N = A->size1;
    gsl_matrix *W = gsl_matrix_alloc(N, N);
    gsl_vector_complex *ev = gsl_vector_complex_alloc(N);
    gsl_eigen_nonsymm_workspace *ws = gsl_eigen_nonsymm_alloc(N);
    int rc = -1;
    if (W && ev && ws) {
        gsl_matrix_memcpy(W, A);
        gsl_eigen_nonsymm_params(0, 1, ws);   /* balance: the beam's entries spread widely */
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        int st = fa_gsl_eigen_nonsymm(W, ev, ws);
        gsl_set_error_handler(old);
        if (st == GSL_SUCCESS) {
            double complex r[FA_POLY_MAX];
            for (size_t i = 0; i < N; i++) {
                gsl_complex z = gsl_vector_complex_get(ev, i);
                r[i] = GSL_REAL(z) + I * GSL_IMAG(z);
                if (eig) eig[i] = r[i];
            }
            *p = fa_poly_from_roots(r, (int)N);
            rc = 0;
        }
    }
    if (W) gsl_matrix_free(W);
    if (ev) gsl_vector_complex_free(ev);
    if (ws) gsl_eigen_nonsymm_free(ws);
    return rc;
}

/* State matrices of the first m masses of the beam: x = (Θ, Θ'),
 * x' = [[0, I], [M^-1 A, -M^-1 Dmp]] x + [0; M^-1 B] θm, with the tip damping on mass m
 * only when damp is set.  Returns Minv B in mb and det(M_m) in detM. */
static int fa__beam_ss(const fa_beam *b, int m, int damp, gsl_matrix *Ass, double *mb, double *detM)
{
    gsl_matrix *Mm = gsl_matrix_alloc((size_t)m, (size_t)m), *Mi = gsl_matrix_alloc((size_t)m, (size_t)m);
    gsl_permutation *perm = gsl_permutation_alloc((size_t)m);
    int rc = -1, sgn;
    if (!Mm || !Mi || !perm) goto out;
    for (int i = 0; i < m; i++)
        for (int j = 0; j < m; j++) gsl_matrix_set(Mm, (size_t)i, (size_t)j, b->M[i][j]);
    if (gsl_linalg_LU_decomp(Mm, perm, &sgn) != GSL_SUCCESS) goto out;
    *detM = gsl_linalg_LU_det(Mm, sgn);
    if (!(fabs(*detM) > 0.0)) goto out;
    if (gsl_linalg_LU_invert(Mm, perm, Mi) != GSL_SUCCESS) goto out;
    gsl_matrix_set_zero(Ass);
    for (int i = 0; i < m; i++) {
        gsl_matrix_set(Ass, (size_t)i, (size_t)(m + i), 1.0);
        double s = 0.0;
        for (int k = 0; k < m; k++) s += gsl_matrix_get(Mi, (size_t)i, (size_t)k) * b->B[k];
        mb[i] = s;
        for (int j = 0; j < m; j++) {
            double a = 0.0;
            for (int k = 0; k < m; k++) a += gsl_matrix_get(Mi, (size_t)i, (size_t)k) * b->A[k][j];
            gsl_matrix_set(Ass, (size_t)(m + i), (size_t)j, a);
        }
        if (damp) {
            /* -M^-1 (d M_mm e_m e_m^T) */
            double c = b->tip_damping * b->M[m - 1][m - 1];
            gsl_matrix_set(Ass, (size_t)(m + i), (size_t)(2 * m - 1),
                           -gsl_matrix_get(Mi, (size_t)i, (size_t)(m - 1)) * c);
        }
    }
    rc = 0;
out:
    if (Mm) gsl_matrix_free(Mm);
    if (Mi) gsl_matrix_free(Mi);
    if (perm) gsl_permutation_free(perm);
    return rc;
}

/* Zero the coefficients that are rounding residue (the odd powers of an undamped beam):
 * those below 1e-11 of the largest once the argument is scaled by the root scale rho. */
static void fa__clean(fa_poly *p, double rho)
{
    double m = 0.0, f = 1.0;
    for (int k = 0; k <= p->deg; k++, f *= rho) m = fmax(m, fabs(p->c[k]) * f);
    f = 1.0;
    for (int k = 0; k <= p->deg; k++, f *= rho)
        if (fabs(p->c[k]) * f <= 1e-11 * m) p->c[k] = 0.0;
    fa_poly_trim(p, 0.0);
}

/* Transfer functions motor angle -> every mass: d(s) = det(sI - A), and
 * num_i = det(sI - A + B C_i) - det(sI - A) (SISO determinant identity). */
static int fa__beam_tfs(const fa_beam *b, fa_design *d)
{
    int n = b->n, N = 2 * n;
    double mb[FA_MAX_MASSES], detM;
    gsl_matrix *A = gsl_matrix_alloc((size_t)N, (size_t)N), *Ab = gsl_matrix_alloc((size_t)N, (size_t)N);
    int rc = -1;
    if (!A || !Ab) goto out;
    if (fa__beam_ss(b, n, 1, A, mb, &detM) != 0) goto out;
    d->detM = detM;
    if (fa__charpoly(A, &d->den, d->poles) != 0) goto out;
    d->n_poles = N;
    /* root scale of d(s): coefficients are judged on p(rho x), where every power counts */
    double rho = pow(fabs(d->den.c[0]), 1.0 / N);
    if (!(rho > 0.0) || !isfinite(rho)) rho = 1.0;
    fa__clean(&d->den, rho);
    for (int i = 0; i < n; i++) {
        gsl_matrix_memcpy(Ab, A);
        /* A - B C_i: C_i picks θ_i; B = (0, M^-1 B) */
        for (int r = 0; r < n; r++)
            gsl_matrix_set(Ab, (size_t)(n + r), (size_t)i, gsl_matrix_get(Ab, (size_t)(n + r), (size_t)i) - mb[r]);
        fa_poly cp;
        if (fa__charpoly(Ab, &cp, NULL) != 0) goto out;
        fa_poly num = fa_poly_sub(&cp, &d->den);
        /* relative degree 2 (C_i B = 0): the top two coefficients are rounding; so is any
         * coefficient far below the two polynomials' own at that power */
        num.deg = N - 2 >= 0 ? N - 2 : 0;
        for (int k = N - 1; k <= N && k <= FA_POLY_MAX; k++) num.c[k] = 0.0;
        fa__clean(&num, rho);
        d->num[i] = num;
        d->dc_gain[i] = d->den.c[0] != 0.0 ? num.c[0] / d->den.c[0] : NAN;
    }
    rc = 0;
out:
    if (A) gsl_matrix_free(A);
    if (Ab) gsl_matrix_free(Ab);
    return rc;
}

/* det(M s^2 + D s - A) split into d_fixed + m_nn d_mass (eq. 67): the tip mass enters
 * only the (n,n) entry, m_nn (s^2 + c s), so d_mass = (s^2 + c s) det(P'(s)) with P'
 * the beam without its tip. */
static int fa__payload_split(const fa_beam *b, fa_design *d)
{
    int n = b->n;
    double mnn = b->M[n - 1][n - 1];
    fa_poly cof = fa_poly_const(1.0);
    if (n > 1) {
        int m = n - 1;
        double mb[FA_MAX_MASSES], detMp;
        gsl_matrix *A = gsl_matrix_alloc((size_t)(2 * m), (size_t)(2 * m));
        if (!A) return -1;
        int st = fa__beam_ss(b, m, 0, A, mb, &detMp);
        if (st == 0) st = fa__charpoly(A, &cof, NULL);
        gsl_matrix_free(A);
        if (st != 0) return -1;
        cof = fa_poly_scale(&cof, detMp);
    }
    const double sc[3] = {0.0, b->tip_damping, 1.0};
    fa_poly s2 = fa_poly_from_coeffs(sc, 2);
    d->d_mass = fa_poly_mul(&s2, &cof);
    fa_poly full = fa_poly_scale(&d->den, d->detM);
    fa_poly mm = fa_poly_scale(&d->d_mass, mnn);
    d->d_fixed = fa_poly_sub(&full, &mm);
    /* the top coefficients of d_fixed cancel exactly in theory */
    for (int k = 0; k <= d->d_fixed.deg; k++)
        if (fabs(d->d_fixed.c[k]) <= 1e-12 * fabs(full.c[k])) d->d_fixed.c[k] = 0.0;
    fa_poly_trim(&d->d_fixed, 0.0);
    d->tip_mass = mnn;
    return 0;
}

fa_poly fa_design_payload_den(const fa_design *d, double k)
{
    fa_poly mm = fa_poly_scale(&d->d_mass, k * d->tip_mass);
    fa_poly p = fa_poly_add(&d->d_fixed, &mm);
    return fa_poly_scale(&p, 1.0 / p.c[p.deg]);
}

int fa_rat_taylor(const fa_rat *g, int order, double *c)
{
    if (g->den.c[0] == 0.0 || order < 0) return -1;
    for (int k = 0; k <= order; k++) {
        double s = k <= g->num.deg ? g->num.c[k] : 0.0;
        for (int j = 1; j <= k && j <= g->den.deg; j++) s -= g->den.c[j] * c[k - j];
        c[k] = s / g->den.c[0];
    }
    return 0;
}

fa_rat_split fa_rat_split_proper(const fa_rat *g)
{
    fa_rat_split s;
    fa_poly r;
    fa_poly_divmod(&g->num, &g->den, &s.poly, &r);
    s.proper.num = r;
    s.proper.den = g->den;
    return s;
}

/* Real-time block of a rational G for trajectories whose derivative `order` is
 * piecewise constant (include/flexarm/feedforward.h): the Taylor coefficients c_0..c_m
 * of G at 0 and the remainder R = (G - sum c_k s^k)/s^(m+1), strictly proper, in a
 * balanced discrete realisation (fa_c2d_balanced).  The breakpoint injections come later
 * from fa_feedforward_schedule.  -1 when G needs derivatives above
 * `order` (its relative degree exceeds it) or R does not fit the block. */
static int fa__rt_block(const fa_rat *g, double T, int order, fa_rat *rem, fa_feedforward_coeffs *rt)
{
    fa_poly num = g->num, den = g->den;
    fa_poly_trim(&num, 0.0);
    fa_poly_trim(&den, 0.0);
    if (order < 0 || order >= FLEXARM_FF_NPOLY || den.c[0] == 0.0 || num.deg - den.deg > order) return -1;
    double c[FLEXARM_FF_NPOLY] = {0};
    if (fa_rat_taylor(g, order, c) != 0) return -1;
    fa_poly tm = fa_poly_from_coeffs(c, order);
    fa_poly dt = fa_poly_mul(&den, &tm);
    fa_poly r = fa_poly_sub(&num, &dt);
    /* r vanishes to order m (rounding aside) by the Taylor construction: divide by s^(m+1) */
    fa_rat R;
    R.den = den;
    R.num = fa_poly_const(0.0);
    R.num.deg = r.deg > order ? r.deg - order - 1 : 0;
    for (int k = 0; k <= R.num.deg && k + order + 1 <= r.deg; k++) R.num.c[k] = r.c[k + order + 1];
    if (R.num.deg >= den.deg) R.num.deg = den.deg > 0 ? den.deg - 1 : 0;   /* cancelled top terms */
    double big = 0.0;
    for (int k = 0; k <= R.num.deg; k++) big = fmax(big, fabs(R.num.c[k]));
    if (den.deg == 0 || big == 0.0) {
        R.num = fa_poly_const(0.0);
        R.den = fa_poly_const(1.0);
    }
    if (rem) *rem = R;
    if (fa_feedforward_init(rt, c, FLEXARM_FF_NPOLY) != FA_OK) return -1;
    rt->order = order;
    if (R.den.deg == 0) return 0;
    double phi[FLEXARM_FF_MAX_STATE * FLEXARM_FF_MAX_STATE], out[FLEXARM_FF_MAX_STATE];
    int ns = fa_c2d_balanced(&R, T, -1.0, phi, FLEXARM_FF_MAX_STATE, out, NULL);
    if (ns <= 0) return -1;
    rt->n_state = ns;
    for (int i = 0; i < ns; i++) {
        rt->out[i] = out[i];
        for (int j = 0; j < ns; j++) rt->phi[i][j] = phi[i * FLEXARM_FF_MAX_STATE + j];
    }
    return 0;
}

int fa_feedforward_schedule(fa_feedforward_coeffs *rt, const fa_rat *rem, double T, int order, int n_breaks,
                            const double *t_b, const double *jump)
{
    rt->n_events = 0;
    if (rt->order == FLEXARM_FF_NPOLY) return 0;   /* polynomial only: nothing to schedule */
    if (rt->order != order || n_breaks < 0 || n_breaks > FLEXARM_FF_MAX_EVENTS || !(T > 0.0)) return -1;
    for (int b = 0; b < n_breaks; b++) {
        if (!(t_b[b] >= 0.0) || !isfinite(jump[b])) return -1;
        /* the first sample at or after the breakpoint (a breakpoint within rounding of a
         * sample belongs to it), and how long before it the jump happened */
        double kb = ceil(t_b[b] / T - 1e-9);
        if (kb > (double)LONG_MAX / 2) return -1;
        double theta = fmax(0.0, kb * T - t_b[b]);
        if (b > 0 && (long)kb < rt->event_k[b - 1]) return -1;   /* the block enters them in time order */
        rt->event_k[b] = (long)kb;
        rt->event_jump[b] = jump[b];
        for (int j = 0; j < FLEXARM_FF_MAX_STATE; j++) rt->event_x[b][j] = 0.0;
        if (rt->n_state > 0) {
            double w[FLEXARM_FF_MAX_STATE];
            if (fa_c2d_balanced(rem, T, theta, NULL, FLEXARM_FF_MAX_STATE, NULL, w) != rt->n_state) return -1;
            for (int j = 0; j < rt->n_state; j++) rt->event_x[b][j] = jump[b] * w[j];
        }
        rt->n_events++;
    }
    return 0;
}

/* eq. 46: N(z) = Z[ĝ/s^3] / Z[1/s^3], via Z[G/s^3] = ZOH(G/s^2)/(1 - z^-1).  Stored
 * delayed by one sample (z^-1 N(z)) because N is non-causal by one when ĝ has an s^2
 * term. */
static int fa__eq46(const fa_design *d, double T, fa_ztf *out)
{
    fa_rat g2 = d->ghat;
    const double s2[3] = {0.0, 0.0, 1.0};
    fa_poly ps2 = fa_poly_from_coeffs(s2, 2);
    g2.den = fa_poly_mul(&d->ghat.den, &ps2);
    if (g2.num.deg > g2.den.deg) return -1;
    fa_ztf zh;
    if (fa_c2d_zoh(&g2, T, &zh) != 0) return -1;
    /* ZOH(G/s^2) has the double pole z = 1 of 1/s^2: divide it out of a(z^-1) */
    const double om[3] = {1.0, -2.0, 1.0};
    fa_poly q, r, dz = fa_poly_from_coeffs(om, 2);
    fa_poly_divmod(&zh.a, &dz, &q, &r);
    /* z^-1 N = 2 (1 - z^-1)^2 ZOH / (T^2 (1 + z^-1)) / ((1 - z^-1)^2 q) */
    const double op[2] = {1.0, 1.0};
    fa_poly p1 = fa_poly_from_coeffs(op, 1);
    out->b = fa_poly_scale(&zh.b, 2.0 / (T * T));
    out->a = fa_poly_mul(&q, &p1);
    double a0 = out->a.c[0];
    out->b = fa_poly_scale(&out->b, 1.0 / a0);
    out->a = fa_poly_scale(&out->a, 1.0 / a0);
    return 0;
}

static int fa__classify_zeros(fa_design *d)
{
    fa_poly *nn = &d->num[d->n - 1];
    d->n_zeros = d->n_mp = d->n_nmp = d->n_imag = 0;
    d->num_lead = nn->c[nn->deg];
    if (nn->deg == 0) return 0;
    int nz = fa_poly_roots(nn, d->zeros);
    if (nz != nn->deg) return -1;
    d->n_zeros = nz;
    for (int i = 0; i < nz; i++) {
        double complex z = d->zeros[i];
        double tol = 1e-7 * fmax(1.0, cabs(z));
        /* snap rounding: real zeros get a zero imaginary part */
        if (fabs(cimag(z)) <= tol) z = creal(z);
        if (fabs(creal(z)) <= tol) d->zeros_imag[d->n_imag++] = I * cimag(z);
        else if (creal(z) < 0) d->zeros_mp[d->n_mp++] = z;
        else d->zeros_nmp[d->n_nmp++] = z;
    }
    return 0;
}

/* ĝ_n (eq. 48), f̂ (eq. 49) for the parabola u = 2/s^3. */
static void fa__feedforward(fa_design *d)
{
    int n2 = d->n_nmp;
    double sgn = (n2 % 2) ? -1.0 : 1.0;
    double complex mb[FA_DESIGN_MAX_POLES];
    for (int j = 0; j < n2; j++) mb[j] = -d->zeros_nmp[j];
    fa_poly Nh = fa_poly_from_roots(mb, n2);                 /* prod (s + b_j) */
    fa_poly Dh = fa_poly_from_roots(d->zeros_nmp, n2);
    Dh = fa_poly_scale(&Dh, sgn);                            /* prod (b_j - s) */
    fa_rat h = {Nh, Dh};
    double P[3];
    fa_rat_taylor(&h, 2, P);
    memcpy(d->P, P, sizeof P);
    fa_poly Pp = fa_poly_from_coeffs(P, 2);
    fa_poly_trim(&Pp, 0.0);
    d->Kbar = sgn * d->num_lead;
    d->fhat.num = fa_poly_mul(&Pp, &Dh);
    d->fhat.den = Nh;
    fa_poly pa = fa_poly_from_roots(d->zeros_mp, d->n_mp);
    fa_poly den = fa_poly_mul(&pa, &Nh);
    d->ghat.den = fa_poly_scale(&den, d->Kbar);
    d->ghat.num = fa_poly_mul(&Pp, &d->den);
}

/* deflection θm - θ_i per unit P_p: ĝ (1 - g_i) = (P (d - num_i)) / ĝ.den (no d poles) */
static fa_rat fa__deflection_tf(const fa_design *d, int i)
{
    fa_rat r;
    fa_poly Pp = fa_poly_from_coeffs(d->P, 2);
    fa_poly dm = fa_poly_sub(&d->den, &d->num[i]);
    r.num = fa_poly_mul(&Pp, &dm);
    r.den = d->ghat.den;
    return r;
}

int fa_design_arm(const fa_arm *arm, const fa_design_opts *o, fa_design *d, char *err, size_t errlen)
{
    const fa_beam *b = &arm->beam;
    memset(d, 0, sizeof *d);
    if (b->n < 1 || b->n > FA_MAX_MASSES) return fa_errf(err, errlen, "design: number of masses %d not in 1..%d", b->n, FA_MAX_MASSES);
    if (!(o->T > 0.0) || !isfinite(o->T)) return fa_errf(err, errlen, "design: sample period T must be > 0 (got %g)", o->T);
    for (int i = 0; i < b->n; i++) {
        if (!isfinite(b->B[i])) return fa_errf(err, errlen, "design: beam B[%d] is not finite", i + 1);
        for (int j = 0; j < b->n; j++)
            if (!isfinite(b->M[i][j]) || !isfinite(b->A[i][j]))
                return fa_errf(err, errlen, "design: beam M or A (%d,%d) is not finite", i + 1, j + 1);
        if (!(b->M[i][i] > 0.0)) return fa_errf(err, errlen, "design: beam M(%d,%d) must be > 0", i + 1, i + 1);
    }
    if (!(b->tip_damping >= 0.0)) return fa_errf(err, errlen, "design: tip damping must be >= 0 (got %g)", b->tip_damping);
    d->n = b->n;
    d->T = o->T;
    int n = b->n;
    if (fa__beam_tfs(b, d) != 0) return fa_errf(err, errlen, "design: eigenproblem of the beam failed (is M singular?)");
    for (int i = 0; i < d->n_poles; i++)
        if (creal(d->poles[i]) > 1e-9 * fmax(1.0, cabs(d->poles[i])))
            return fa_errf(err, errlen, "design: the beam is unstable (pole %g%+gj); A must be negative definite",
                            creal(d->poles[i]), cimag(d->poles[i]));
    if (d->den.c[0] == 0.0) return fa_errf(err, errlen, "design: the beam has a pole at s = 0 (A singular)");
    /* modes: one per conjugate pair, ascending natural frequency */
    for (int i = 0; i < d->n_poles; i++) {
        double complex p = d->poles[i];
        if (cimag(p) > 0.0 && d->n_modes < FA_MAX_MASSES) {
            int k = d->n_modes++;
            double w = cabs(p), z = -creal(p) / w;
            while (k > 0 && d->omega[k - 1] > w) { d->omega[k] = d->omega[k - 1]; d->zeta[k] = d->zeta[k - 1]; k--; }
            d->omega[k] = w;
            d->zeta[k] = z;
        }
    }
    if (fa__classify_zeros(d) != 0) return fa_errf(err, errlen, "design: root finding of the tip numerator failed");
    fa_rat gn = {d->num[n - 1], d->den};
    if (fa_c2d_triangle(&gn, o->T, &d->gz) != 0) return fa_errf(err, errlen, "design: discretisation of g_n failed");
    if (fa__payload_split(b, d) != 0) return fa_errf(err, errlen, "design: payload split failed");

    if (o->inner_model) {
        const fa_motor *m = &arm->motor;
        if (!(m->J > 0.0) || !(m->K > 0.0) || !(m->V >= 0.0))
            return fa_errf(err, errlen, "design: inner model needs motor K > 0, J > 0, V >= 0");
        if (o->n_inner_a < 1 || o->n_inner_b < 1 || o->n_inner_a > FA_DESIGN_MAX_INNER ||
            o->n_inner_b > FA_DESIGN_MAX_INNER || o->n_inner_a_den > FA_DESIGN_MAX_INNER ||
            o->n_inner_b_den > FA_DESIGN_MAX_INNER)
            return fa_errf(err, errlen, "design: inner a(z), b(z) need 1..%d coefficients", FA_DESIGN_MAX_INNER);
        fa_ztf za, zb;
        za.b = fa_poly_from_coeffs(o->inner_a, o->n_inner_a - 1);
        za.a = o->n_inner_a_den ? fa_poly_from_coeffs(o->inner_a_den, o->n_inner_a_den - 1) : fa_poly_const(1.0);
        zb.b = fa_poly_from_coeffs(o->inner_b, o->n_inner_b - 1);
        zb.a = o->n_inner_b_den ? fa_poly_from_coeffs(o->inner_b_den, o->n_inner_b_den - 1) : fa_poly_const(1.0);
        double Ti = o->T_inner > 0.0 ? o->T_inner : o->T;
        if (fa_inner_loop_ztf_iir(m->K / m->J, m->V / m->J, &za, &zb, Ti, o->inner_delay, &d->Mz) != 0)
            return fa_errf(err, errlen, "design: inner loop M(z) failed (check a(z), b(z), delay)");
        d->has_inner = 1;
        d->T_inner = Ti;
        d->Mz_delay = fa_ztf_delay(&d->Mz, 1e-12);
        /* zeros of M that cannot be inverted smoothly: Re < 0 or outside the unit circle */
        fa_poly rev = fa_poly_const(0.0);
        int nb = d->Mz.b.deg - d->Mz_delay;
        rev.deg = nb;
        for (int j = 0; j <= nb; j++) rev.c[j] = d->Mz.b.c[d->Mz.b.deg - j];
        double complex zr[FA_POLY_MAX];
        int nz = nb > 0 ? fa_poly_roots(&rev, zr) : 0;
        d->rho_factor.b = fa_poly_const(1.0);
        d->rho_factor.a = fa_poly_const(1.0);
        double complex gain = 1.0;
        for (int j = 0; j < nz && d->n_rho < FA_DESIGN_MAX_POLES; j++)
            if (creal(zr[j]) < 0.0 || cabs(zr[j]) > 1.0) {
                d->rho[d->n_rho++] = zr[j];
                gain *= 1.0 - zr[j];
            }
        d->rho_factor.b = fa_poly_from_roots(d->rho, d->n_rho);   /* prod (x - rho), read in z^-1 reversed */
        {
            fa_poly rb = fa_poly_const(0.0);
            rb.deg = d->n_rho;
            for (int j = 0; j <= d->n_rho; j++) rb.c[j] = d->rho_factor.b.c[d->n_rho - j];
            d->rho_factor.b = fa_poly_scale(&rb, 1.0 / creal(gain));
        }
    }

    /* feedforward */
    if (d->n_imag > 0) {
        d->has_ff = 0;
        snprintf(d->ff_note, sizeof d->ff_note,
                 "the tip has %d zero(s) on the imaginary axis, which no stable feedforward can invert", d->n_imag);
    } else {
        d->has_ff = 1;
        fa__feedforward(d);
        d->ghat_split = fa_rat_split_proper(&d->ghat);
        d->fhat_split = fa_rat_split_proper(&d->fhat);
        d->ff_min_order = d->ghat_split.poly.deg > 0 ? d->ghat_split.poly.deg : 0;
        d->traj_order = o->traj_order >= 0 ? o->traj_order : (d->ff_min_order <= 2 ? 2 : 4);
        if (d->ff_min_order > d->traj_order) {
            d->has_ff = 0;
            snprintf(d->ff_note, sizeof d->ff_note,
                     d->ff_min_order < FLEXARM_FF_NPOLY
                         ? "the feedforward needs derivative %d of the trajectory, and a move of order %d has "
                           "impulses there (Lemma 1): use a quasi-parabolic move"
                         : "the feedforward needs derivative %d of the trajectory (the header block takes up to "
                           "the 4th; order %d)",
                     d->ff_min_order, d->traj_order);
        } else if (fa__rt_block(&d->ghat, o->T, d->traj_order, &d->ff_rem, &d->ff) != 0) {
            d->has_ff = 0;
            snprintf(d->ff_note, sizeof d->ff_note, "the feedforward does not fit the real-time block (more than %d states)",
                     FLEXARM_FF_MAX_STATE);
        } else if (fa__rt_block(&d->fhat, o->T, d->traj_order, &d->tipref_rem, &d->tipref) != 0) {
            d->has_ff = 0;
            snprintf(d->ff_note, sizeof d->ff_note, "tip reference filter does not fit the real-time block");
        }
    }
    if (d->has_ff) {
        d->has_Nz = d->ghat_split.poly.deg <= 2 && fa__eq46(d, o->T, &d->Nz) == 0;
        for (int i = 0; i < n; i++) {
            d->upsilon[i].num = d->num[i];
            d->upsilon[i].den = d->num[n - 1];
            fa_poly Pp = fa_poly_from_coeffs(d->P, 2);
            d->mass_ref[i].num = fa_poly_mul(&Pp, &d->num[i]);
            d->mass_ref[i].den = d->ghat.den;
            d->mass_ref_ok[i] =
                fa__rt_block(&d->mass_ref[i], o->T, d->traj_order, &d->mass_ref_rem[i], &d->mass_ref_rt[i]) == 0;
        }
        /* trajectory sizing (eq. 52): deflection ~ sum c_k P_p^(k) */
        int im = o->deflection_mass >= 1 && o->deflection_mass <= n ? o->deflection_mass - 1 : n - 1;
        fa_rat dt = fa__deflection_tf(d, im);
        fa_rat_taylor(&dt, 4, d->defl_taylor);
        d->deflection_limit = o->deflection_limit;
        if (o->deflection_limit > 0.0 && fabs(d->defl_taylor[2]) > 0.0) {
            double cf = o->corner_fraction > 0.0 && o->corner_fraction < 1.0 ? o->corner_fraction : 0.1;
            d->acc_max = o->deflection_limit / fabs(d->defl_taylor[2]);
            d->qp_acc = (1.0 - cf) * d->acc_max;
            if (fabs(d->defl_taylor[4]) > 0.0) d->qp_snap = cf * o->deflection_limit / fabs(d->defl_taylor[4]);
        }
    }
    d->arm = *arm;
    d->opts = *o;
    return 0;
}

int fa_design_retune_payload(const fa_design *base, double k, fa_design *out, char *err, size_t errlen)
{
    if (!(k > 0.0) || !isfinite(k)) return fa_errf(err, errlen, "design: tip mass scale must be > 0 (got %g)", k);
    fa_arm arm = base->arm;
    fa_design_opts o = base->opts;
    arm.beam.M[arm.beam.n - 1][arm.beam.n - 1] *= k;
    return fa_design_arm(&arm, &o, out, err, errlen);
}

/* Peak |deflection| along a trajectory (a parabola when qc is NULL): the deflection
 * transfer function run as a real-time block at T/10 on the trajectory's derivatives. */
static double fa__peak_deflection(const fa_design *d, const fa_parabola_coeffs *pc, const fa_qparabola_coeffs *qc)
{
    const fa_design_opts *o = &d->opts;
    int im = o->deflection_mass >= 1 && o->deflection_mass <= d->n ? o->deflection_mass - 1 : d->n - 1;
    fa_rat dt = fa__deflection_tf(d, im);
    double Tf = d->T / 10.0, tb[FLEXARM_FF_MAX_EVENTS], jb[FLEXARM_FF_MAX_EVENTS];
    fa_feedforward_coeffs rt;
    fa_rat rem;
    int order = qc ? FLEXARM_QPARABOLA_ORDER : FLEXARM_PARABOLA_ORDER;
    int nb = qc ? fa_qparabola_breaks(qc, tb, jb) : fa_parabola_breaks(pc, tb, jb);
    if (fa__rt_block(&dt, Tf, order, &rem, &rt) != 0 || fa_feedforward_schedule(&rt, &rem, Tf, order, nb, tb, jb) != 0)
        return NAN;
    fa_feedforward_state st;
    fa_traj_sample p0 = qc ? fa_qparabola_eval(qc, 0.0) : fa_parabola_eval(pc, 0.0);
    fa_feedforward_reset(&rt, &st, &p0);
    double dur = qc ? fa_qparabola_duration(qc) : fa_parabola_duration(pc);
    double tend = dur + 10.0 / fmax(d->omega[0], 1e-3), peak = 0.0;
    /* a move longer than any run has no peak worth finding (and its count would overflow) */
    if (!(tend / Tf < (double)FA_MAX_SAMPLES)) return NAN;
    long steps = (long)(tend / Tf) + 1;
    for (long k = 0; k <= steps; k++) {
        double t = (double)k * Tf;
        fa_traj_sample p = qc ? fa_qparabola_eval(qc, t) : fa_parabola_eval(pc, t);
        peak = fmax(peak, fabs(fa_feedforward_step(&rt, &st, &p)));
    }
    return peak;
}

double fa_design_parabola_peak_deflection(const fa_design *d, double distance, double acc)
{
    /* a parabola's jerk and snap are impulses: only arms needing derivatives up to the
     * 2nd (minimum phase) have a bounded deflection for it */
    if (!d->has_ff || !(acc > 0.0) || d->ghat_split.poly.deg > 2) return NAN;
    fa_parabola_coeffs pc;
    if (fa_parabola_init(&pc, 0.0, 0.0, distance, acc) != FA_OK) return NAN;
    return fa__peak_deflection(d, &pc, NULL);
}

double fa_design_qparabola_peak_deflection(const fa_design *d, double distance, double acc, double snap)
{
    if (!d->has_ff || !(acc > 0.0) || !(snap > 0.0)) return NAN;
    fa_qparabola_coeffs qc;
    if (fa_qparabola_init(&qc, 0.0, 0.0, distance, acc, snap) != FA_OK) return NAN;
    return fa__peak_deflection(d, NULL, &qc);
}

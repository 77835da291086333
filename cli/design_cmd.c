/* SPDX-License-Identifier: GPL-3.0-or-later */
/* flexarm-run design: print the designed transfer functions and controller coefficients;
 * --emit-header writes them as a C header for the header library. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/loop_model.h"
#include "analysis/real_design.h"
#include "cli.h"
#include "base/outfile.h"
#include "design/design.h"
#include "emit/emit.h"
#include "emit/json.h"
#include "flexarm/design_hash.h"
#include "flexarm/protocol.h"
#include "run/run.h"

static void print_sos(FILE *f, const char *name, const fa_sos_coeffs *c)
{
    fprintf(f, "  %s: gain %.10g, %d section%s\n", name, (double)c->gain, c->n_sections, c->n_sections == 1 ? "" : "s");
    for (int k = 0; k < c->n_sections; k++) {
        const fa_biquad_coeffs *q = &c->sec[k];
        double b[3] = {q->b0, q->b1, q->b2}, a[3] = {1.0, q->a1, q->a2};
        fprintf(f, "    (");
        fa_poly_fprint(f, b, 3, "z", -1, 0, 10);
        fprintf(f, ") / (");
        fa_poly_fprint(f, a, 3, "z", -1, 0, 10);
        fprintf(f, ")\n");
    }
}

/* [scheme] design_on: what the design on the loop as it runs did, and the cost of both designs */
static void print_design_on(FILE *f, const fa_config *c, const fa_arm *arm, const fa_controllers *ctl)
{
    if (c->exp_kind != FA_EXP_TIP_TRAJECTORY) return;
    if (ctl->real_method == 1) {
        fprintf(f, "  design_on = real: %s\n", ctl->real_note);
        fprintf(f, "    ideal Λ:");
        for (int i = 0; i < 2 * ctl->n_masses; i++) fprintf(f, "%s %.7g", i == ctl->n_masses ? " |" : "", ctl->lambda_ideal[i]);
        fprintf(f, "\n    LQR cost (eq. 58, unit initial (Θ, Θ')): ideal Λ on the ideal model %.6g, as it runs %.6g "
                   "(spectral radius %.6f); real Λ as it runs %.6g (spectral radius %.6f)\n",
                ctl->real_cost_model, ctl->real_cost_ideal, ctl->real_rho_ideal, ctl->real_cost, ctl->real_rho);
    } else if (ctl->real_method == 2) {
        fprintf(f, "  design_on = real: %s\n", ctl->real_note);
    } else if (c->design_on == FA_DESIGN_ON_REAL) {
        fprintf(f, "  design_on = real: %s\n", ctl->real_note);
    } else if (c->scheme_type == 3 && c->controller == FA_CTRL_LQR) {
        double rho = NAN, J = fa_real_lqr_cost(c, arm, ctl, ctl->lambda, &rho);
        fprintf(f, "  LQR cost (eq. 58, unit initial (Θ, Θ')) of Λ as it runs: %.6g (spectral radius %.6f; "
                   "design_on = real minimises it)\n", J, rho);
    }
}

static void print_controllers(FILE *f, const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, const fa_design *d)
{
    fprintf(f, "\nController coefficients\n");
    fprintf(f, "  inner period T = %.6g s, outer period = %.6g s (ratio %d), computation delay %d sample(s)\n",
            c->inner_period, c->outer_period, ctl->outer_ratio, c->inner_delay);
    if (ctl->inner.direct)
        fprintf(f, "  no inner loop ([scheme] type = standard): the outer loop commands the current, clamped to %.6g A\n",
                (double)ctl->inner.i_limit);
    else {
    print_sos(f, "a(z) [A/rad]", &ctl->inner.a);
    print_sos(f, "b(z)", &ctl->inner.b);
    if (c->inner_design)
        fprintf(f, "  a(z), b(z) designed ([inner] design = %s): %s\n", c->inner_design == 1 ? "paper" : "lead",
                c->inner_design_note);
    fa_inner_step_figures fig;
    if (fa_config_inner_figures(c, c->inner_design_step, &fig) == 0) fa_inner_figures_print(f, &fig, c->inner_current_limit, c->inner_accept_overshoot);
    fprintf(f, "  Coulomb compensation +%.6g A / -%.6g A, sign limit %.6g rad\n", (double)ctl->inner.coulomb_pos_A,
            (double)ctl->inner.coulomb_neg_A, (double)ctl->inner.sign_limit);
    fprintf(f, "  decoupling: %s", ctl->inner.decoupling == FA_DECOUPLE_NONE ? "none"
                                     : ctl->inner.decoupling == FA_DECOUPLE_CONSTANT ? "constant" : "exact");
    if (ctl->inner.decoupling == FA_DECOUPLE_CONSTANT) fprintf(f, ", C0 = %.6g N m/rad", (double)ctl->inner.c0);
    if (ctl->inner.decoupling == FA_DECOUPLE_EXACT) {
        fprintf(f, ", H =");
        for (int k = 0; k < ctl->inner.n_masses; k++) fprintf(f, " %.6g", (double)ctl->inner.H[k]);
        fprintf(f, ", h = %.6g N m/rad", (double)ctl->inner.h);
    }
    fprintf(f, "\n");
    }
    {   /* what a rig built from this design reports in HELLO (flexarm/design_hash.h) */
        uint32_t h[FA_DESIGN_BLOCKS];
        char name[FA_PROTO_DESIGN_NAME_LEN];
        fa_design_hash_inner(&ctl->inner, h);
        fa_design_name(c, name);
        fprintf(f, "  design hash 0x%08lx (%s: inner 0x%08lx, Coulomb 0x%08lx, decoupling 0x%08lx, clamp 0x%08lx)\n",
                (unsigned long)fa_design_hash_coeffs(h), name, (unsigned long)h[0], (unsigned long)h[1], (unsigned long)h[2],
                (unsigned long)h[3]);
    }
    fprintf(f, "  outer loop: %s\n", ctl->outer_note[0] ? ctl->outer_note : "scheme 1");
    if (ctl->outer.scheme == 3) {
        fprintf(f, "  Λ = (Λ1 | Λ2):");
        for (int i = 0; i < 2 * ctl->n_masses; i++) fprintf(f, "%s %.7g", i == ctl->n_masses ? " |" : "", ctl->lambda[i]);
        fprintf(f, "  [rad/rad | rad s/rad]\n");
    }
    print_design_on(f, c, arm, ctl);
    if (ctl->n_cl_poles > 0) {
        fprintf(f, "  closed-loop poles of the designed outer loop (%s) [rad/s]:\n   ",
                ctl->inner.direct ? "the sampled loop with its delay, s = ln z / T" : "inner loop ideal, M = 1");
        for (int i = 0; i < ctl->n_cl_poles; i++)
            fprintf(f, " %.6g%+.6gj", ctl->cl_pole_re[i], ctl->cl_pole_im[i]);
        fprintf(f, "\n");
    }
    if (ctl->outer.scheme == 2) print_sos(f, "scheme 2 loop C(z) R2(z) [rad/rad]", &ctl->outer.scheme2.loop);
    else if (ctl->outer.scheme == 3) { /* Λ printed above */
    } else if (ctl->outer.scheme1.kind == FA_R_SOS)
        print_sos(f, ctl->inner.direct ? "R(z) [A/rad]" : "R(z) [rad/rad]", &ctl->outer.scheme1.r);
    else
        fprintf(f, "  R: PID kp = %.6g, ki*T = %.6g, derivative pole %.6g gain %.6g, limits [%g, %g] rad\n",
                (double)ctl->outer.scheme1.pid.kp, (double)ctl->outer.scheme1.pid.ki_T, (double)ctl->outer.scheme1.pid.d_a,
                (double)ctl->outer.scheme1.pid.d_b, (double)ctl->outer.scheme1.pid.u_min, (double)ctl->outer.scheme1.pid.u_max);
    if (ctl->outer.use_feedforward) {
        fprintf(f, "  feedforward polynomial part (on θ, θ', θ'', θ''', θ''''):");
        for (int k = 0; k < FLEXARM_FF_NPOLY; k++) fprintf(f, " %.10g", (double)ctl->outer.ff.c[k]);
        fprintf(f, "\n");
        if (ctl->outer.ff.n_state > 0)
            fprintf(f, "  feedforward remainder: balanced realisation of order %d\n", ctl->outer.ff.n_state);
        if (ctl->outer.ff.n_events > 0)
            fprintf(f, "  feedforward breakpoints of the move: %d (taps exact at the samples)\n", ctl->outer.ff.n_events);
        if (c->ff_kind == FA_FF_EXPLICIT && d->has_ff) {
            int differs = d->ff.n_state > 0;
            for (int k = 0; k < FLEXARM_FF_NPOLY; k++)
                if (fabs((double)ctl->outer.ff.c[k] - (double)d->ff.c[k]) > 1e-9 * (fabs((double)d->ff.c[k]) + 1e-12)) differs = 1;
            if (differs) {
                fprintf(f, "  note: the explicit [scheme] ff_coeffs (used) differ from the designed feedforward:\n    designed:");
                for (int k = 0; k < FLEXARM_FF_NPOLY; k++) fprintf(f, " %.10g", (double)d->ff.c[k]);
                fprintf(f, "\n");
                if (d->ff.n_state > 0) fprintf(f, "    and a remainder of order %d\n", d->ff.n_state);
            }
        }
    } else fprintf(f, "  feedforward: none\n");
    if (ctl->has_inner_ff) {
        const fa_inner_ff *q = &ctl->inner_ff;
        fprintf(f, "  inner-loop correction (§5.2.3, eq. 53; [scheme] feedforward = inner_aware), at %.6g s:\n", q->T);
        fprintf(f, "    M(z) delay D = %d, the move read %.6g s ahead; %d zero(s) cancelled by Π(1 − ρ z⁻¹)/(1 − ρ):",
                q->D, q->preview, q->n_rho);
        for (int k = 0; k < q->n_rho; k++) fprintf(f, " %.7g%+.7gj", creal(q->rho[k]), cimag(q->rho[k]));
        fprintf(f, "\n    f(z) = (");
        fa_poly_fprint(f, q->f.b.c, q->f.b.deg + 1, "z", -1, 0, 8);
        fprintf(f, ") / (");
        fa_poly_fprint(f, q->f.a.c, q->f.a.deg + 1, "z", -1, 0, 8);
        fprintf(f, ")   [denominator order %d by eq. 56]\n", q->fd_order);
        fprintf(f, "    U(1) = %.9g, dU/dz⁻¹(1) = %.3g (eq. 54); ISE of (1 − U) P_p %.4g rad² s (uncompensated 1 − M: %.4g)\n",
                fa_ztf_deriv_at_1(&q->U, 0), fa_ztf_deriv_at_1(&q->U, 1), q->ise, q->ise_uncompensated);
        if (q->i_max > 0.0)
            fprintf(f, "    current of the linear inner loop on the move: peak %.4g A, excess over %.4g A %.3g A² s "
                       "(uncompensated: %.4g A, %.3g A² s)\n", q->i_peak, q->i_max, q->excess, q->i_peak_uncompensated,
                    q->excess_uncompensated);
        print_sos(f, "  C(z) = z^D M⁻¹ Π f [rad/rad]", &ctl->outer.inner_comp);
    }
    if (ctl->outer.use_tip_filter) {
        fprintf(f, "  tip reference filter f̂ polynomial part:");
        for (int k = 0; k < FLEXARM_FF_NPOLY; k++) fprintf(f, " %.10g", (double)ctl->outer.tip_filter.c[k]);
        fprintf(f, "\n");
        if (ctl->outer.tip_filter.n_state > 0)
            fprintf(f, "  tip reference remainder: balanced realisation of order %d\n", ctl->outer.tip_filter.n_state);
    }
    fprintf(f, "\nTrajectory\n  %s move %.6g -> %.6g rad from t = %.6g s: acceleration %.6g rad/s^2, duration %.6g s\n",
            c->traj_kind == FA_TRAJ_PARABOLIC ? "parabolic" : c->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? "quasi-parabolic" : "step",
            c->traj_start, c->traj_end, c->traj_t0, ctl->acceleration, fa_controllers_trajectory_duration(ctl));
    if (ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC) fprintf(f, "  bound on the acceleration's second derivative %.6g rad/s^4\n", ctl->acc_dd);
    fa_sizing_print(f, c, &ctl->sizing);
}

/* design --json FILE (- = stdout): with the loop's eigenvalues and margins when it is modelled */
static int write_json(const fa_cli_args *a, const fa_config *cfg, const fa_arm *arm, const fa_design *d,
                      const fa_controllers *ctl)
{
    char err[1024];
    int to_stdout = !strcmp(a->json, "-");
    fa_loop_model *lm = malloc(sizeof *lm);
    if (lm && fa_loop_model_build(cfg, arm, ctl, lm, err, sizeof err)) { free(lm); lm = NULL; }
    fa_outfile o;   /* complete or absent, never through a planted symlink (base/outfile.h) */
    if (!to_stdout && fa_outfile_open_path(&o, a->json, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        free(lm);
        return 1;
    }
    FILE *f = to_stdout ? stdout : o.f;
    int e = fa_design_write_json(cfg, arm, d, ctl, lm, f);
    if (to_stdout) {
        int e0 = errno;
        if (fflush(f) || e || ferror(f)) {
            int why = errno ? errno : e0;
            fprintf(stderr, "flexarm-run: error: cannot write the JSON to standard output: %s\n", why ? strerror(why) : "a write failed");
            free(lm);
            return 1;
        }
    } else if (e && !fa_outfile_failed(&o)) {   /* not a write that failed: memory */
        fa_outfile_discard(&o);
        fprintf(stderr, "flexarm-run: error: cannot write %s: out of memory\n", a->json);
        free(lm);
        return 1;
    } else if (fa_outfile_commit(&o, err, sizeof err)) {   /* the file and the reason (base/outfile.h) */
        fprintf(stderr, "%s\n", err);
        free(lm);
        return 1;
    }
    free(lm);
    if (!a->quiet && !to_stdout) printf("\nwrote %s\n", a->json);
    return 0;
}

int fa_cli_design(int argc, char **argv)
{
    fa_cli_args a;
    fa_config *cfg = malloc(sizeof *cfg);
    fa_design *d = malloc(sizeof *d);
    fa_controllers ctl;
    fa_arm arm;
    char err[1024];
    int rc = 0;
    if (!cfg || !d) { free(cfg); free(d); return 1; }
    if ((rc = fa_cli_parse_common(argc, argv, "design", FA_OPT_CONFIG | FA_OPT_EMIT_HEADER | FA_OPT_SET | FA_OPT_QUIET | FA_OPT_JSON | FA_OPT_CMSIS, &a)) || (rc = fa_cli_load(&a, cfg))) goto out;
    if (a.cmsis && !a.emit_header) {
        fprintf(stderr, "flexarm-run: error: --cmsis needs --emit-header FILE\n");
        rc = 2;
        goto out;
    }
    fa_config_arm(cfg, &arm);
    if (fa_config_design(cfg, &arm, d, err, sizeof err) || fa_controllers_build(cfg, &arm, &ctl, err, sizeof err) ||
        fa_sizing_predict(cfg, &arm, d, &ctl, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        rc = 2;
        goto out;
    }
    if (a.json && !strcmp(a.json, "-")) a.quiet = 1;   /* stdout carries the JSON alone */
    if (!a.quiet) {
        printf("flexarm design of %s\n\n", cfg->path);
        fa_design_print(d, stdout);
        print_controllers(stdout, cfg, &arm, &ctl, d);
        fa_loop_model *lm = malloc(sizeof *lm);
        int built = lm ? fa_loop_model_build(cfg, &arm, &ctl, lm, err, sizeof err) : -1;
        if (built == 2) {   /* out of range: a config error */
            fprintf(stderr, "%s\n", err);
            free(lm);
            rc = 2;
            goto out;
        }
        if (lm && built == 0) {
            fa_loop_model_print(lm, stdout);
            if (lm->rho >= 1.0)
                fprintf(stderr, "%s: warning: the loop as it runs is unstable (spectral radius %.6f); `run` refuses it "
                                "unless [scheme] allow_unstable = true\n", cfg->path, lm->rho);
            if (lm->rho >= 1.0) fa_cli_real_hint(cfg, &arm, stderr);
        } else if (lm)
            printf("\nThe loop as it runs: not modelled (%s)\n", err);
        free(lm);
    }
    if (a.emit_header) {
        fa_outfile o;   /* complete or absent, never through a planted symlink (base/outfile.h) */
        if (fa_outfile_open_path(&o, a.emit_header, err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 1; goto out; }
        int e = fa_controllers_emit_header(cfg, &ctl, d, o.f);
        if (!e && a.cmsis) e = fa_controllers_emit_cmsis(&ctl, o.f);
        if (e && !fa_outfile_failed(&o)) {   /* not a write that failed: memory */
            fa_outfile_discard(&o);
            fprintf(stderr, "flexarm-run: error: cannot write %s: out of memory\n", a.emit_header);
            rc = 1;
            goto out;
        }
        /* whole, or the file and the reason (base/outfile.h); a previous header stays */
        if (fa_outfile_commit(&o, err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 1; goto out; }
        if (!a.quiet) printf("\nwrote %s\n", a.emit_header);
    }
    if (a.json && (rc = write_json(&a, cfg, &arm, d, &ctl))) goto out;
out:
    free(cfg);
    free(d);
    return rc;
}

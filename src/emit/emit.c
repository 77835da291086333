/* SPDX-License-Identifier: GPL-3.0-or-later */
/* emit.c - see emit.h */
#include "emit/emit.h"

#include <stdlib.h>
#include <string.h>

#include "config/ini.h"
#include "flexarm/design_hash.h"
#include "flexarm/protocol.h"

static void fa__r(FILE *f, const char *name, double x, const char *sep)
{
    fprintf(f, "FLEXARM_F(%s) ", name);
    fa_emit_real(f, x);
    fprintf(f, "%s", sep);
}

static void fa__real_array(FILE *f, const fa_real *x, int n)
{
    fprintf(f, "{");
    for (int k = 0; k < n; k++) {
        if (k) fprintf(f, ", ");
        fa_emit_real(f, x[k]);
    }
    fprintf(f, "}");
}

static void fa__emit_inner(FILE *f, const fa_inner_coeffs *c)
{
    static const char *const dec[] = {"FA_DECOUPLE_NONE", "FA_DECOUPLE_CONSTANT", "FA_DECOUPLE_EXACT"};
    fprintf(f, "/* inner motor loop (Fig. 4, eq. 22) */\nstatic const fa_inner_coeffs flexarm_inner = {\n    FLEXARM_F(a) ");
    fa_emit_sos(f, &c->a);
    fprintf(f, ",\n    FLEXARM_F(b) ");
    fa_emit_sos(f, &c->b);
    fprintf(f, ",\n    ");
    fa__r(f, "inv_K", c->inv_K, ", ");
    fa__r(f, "coulomb_pos_A", c->coulomb_pos_A, ", ");
    fa__r(f, "coulomb_neg_A", c->coulomb_neg_A, ",\n    ");
    fa__r(f, "sign_limit", c->sign_limit, ", ");
    fprintf(f, "FLEXARM_F(decoupling) %s, ", dec[c->decoupling]);
    fa__r(f, "c0", c->c0, ",\n    ");
    fprintf(f, "FLEXARM_F(n_masses) %d, FLEXARM_F(H) ", c->n_masses);
    fa__real_array(f, c->H, c->n_masses > 0 ? c->n_masses : 1);
    fprintf(f, ", ");
    fa__r(f, "h", c->h, ", ");
    fa__r(f, "i_limit", c->i_limit, ",\n    ");
    fprintf(f, "FLEXARM_F(direct) %d /* 1: no inner loop, theta_mr is the current (standard scheme) */\n};\n\n", c->direct);
}

/* The design's identity (flexarm/design_hash.h): the rig reports these in HELLO, the
 * host compares them with its own config's before START. */
static void fa__emit_identity(FILE *f, const fa_config *c, const fa_inner_coeffs *in)
{
    uint32_t h[FA_DESIGN_BLOCKS];
    char name[FA_PROTO_DESIGN_NAME_LEN];
    static const char *const macro[] = {"INNER", "COULOMB", "DECOUPLING", "CLAMP"};
    fa_design_hash_inner(in, h);
    fa_design_name(c, name);
    fprintf(f, "/* design identity (flexarm/design_hash.h, docs/protocol.md): the rig reports it in HELLO with the\n"
               " * hashes of its own parameters and link; the host refuses START when it is not its config's */\n"
               "#define FLEXARM_DESIGN_NAME \"%s\"\n#define FLEXARM_DESIGN_HASH 0x%08lxu /* the coefficients' hash */\n",
            name, (unsigned long)fa_design_hash_coeffs(h));
    for (int k = 0; k < 4; k++)
        fprintf(f, "#define FLEXARM_DESIGN_BLOCK_HASH_%s 0x%08lxu /* %s */\n", macro[k], (unsigned long)h[k],
                fa_design_block_name(k));
    fprintf(f, "\n");
}

static void fa__emit_scheme1(FILE *f, const fa_scheme1_coeffs *c)
{
    static const char *const aw[] = {"FA_AW_NONE", "FA_AW_CONDITIONAL", "FA_AW_BACK_CALC"};
    fprintf(f, "{\n    FLEXARM_F(kind) %s,\n    FLEXARM_F(r) ", c->kind == FA_R_PID ? "FA_R_PID" : "FA_R_SOS");
    fa_emit_sos(f, &c->r);
    fprintf(f, ",\n    FLEXARM_F(pid) {");
    fa__r(f, "kp", c->pid.kp, ", ");
    fa__r(f, "ki_T", c->pid.ki_T, ", ");
    fa__r(f, "d_a", c->pid.d_a, ", ");
    fa__r(f, "d_b", c->pid.d_b, ", ");
    fa__r(f, "u_min", c->pid.u_min, ", ");
    fa__r(f, "u_max", c->pid.u_max, ", ");
    fprintf(f, "FLEXARM_F(aw) %s, ", aw[c->pid.aw]);
    fa__r(f, "kt_T", c->pid.kt_T, "}}");
}

/* The whole outer loop (include/flexarm/outer.h) as one static const struct. */
static void fa__emit_outer(FILE *f, const fa_outer_coeffs *c)
{
    int n = c->n_masses;
    fprintf(f, "/* outer loop, scheme %d (include/flexarm/outer.h) */\nstatic const fa_outer_coeffs flexarm_outer = {\n", c->scheme);
    fprintf(f, "FLEXARM_F(scheme) %d, FLEXARM_F(n_masses) %d, FLEXARM_F(use_feedforward) %d, FLEXARM_F(use_tip_filter) %d, FLEXARM_F(scheme2_ff_minus_ref) %d,\n",
            c->scheme, n, c->use_feedforward, c->use_tip_filter, c->scheme2_ff_minus_ref);
    fprintf(f, "/* feedforward g^_n(s) P_p (eqs. 48, 50), or the explicit one of the config */\nFLEXARM_F(ff) ");
    fa_emit_ff_init(f, &c->ff);
    fprintf(f, ",\n/* tip reference theta_nr = f^(s) P_p (eq. 45) */\nFLEXARM_F(tip_filter) ");
    fa_emit_ff_init(f, &c->tip_filter);
    fprintf(f, ",\n/* scheme 1: R(z) */\nFLEXARM_F(scheme1) ");
    fa__emit_scheme1(f, &c->scheme1);
    fprintf(f, ",\n/* scheme 2: C(z) R2(z) */\nFLEXARM_F(scheme2) {FLEXARM_F(loop) ");
    fa_emit_sos(f, &c->scheme2.loop);
    fprintf(f, "},\n/* scheme 3: Lambda1, Lambda2 / T_outer */\nFLEXARM_F(state_fb) {FLEXARM_F(n) %d, FLEXARM_F(lambda1) ", c->state_fb.n > 0 ? c->state_fb.n : n);
    fa__real_array(f, c->state_fb.lambda1, n);
    fprintf(f, ", FLEXARM_F(lambda2_T) ");
    fa__real_array(f, c->state_fb.lambda2_T, n);
    fprintf(f, "},\n/* scheme 3: mass references Theta_ir = Upsilon_i theta_nr (eq. 61) */\nFLEXARM_F(mass_ref) {");
    for (int i = 0; i < n; i++) {
        fprintf(f, "%s", i ? ",\n" : "\n");
        fa_emit_ff_init(f, &c->mass_ref[i]);
    }
    fprintf(f, "},\n/* inner-loop correction C(z) (eq. 53): the feedforward reads the move FLEXARM_FF_PREVIEW ahead */\n"
               "FLEXARM_F(use_inner_comp) %d, FLEXARM_F(preview) ", c->use_inner_comp);
    fa_emit_real(f, c->preview);
    fprintf(f, ", FLEXARM_F(inner_comp) ");
    fa_emit_sos(f, &c->inner_comp);
    fprintf(f, "\n};\n");
    fprintf(f, "/* seconds ahead of t at which to evaluate the trajectory for fa_outer_step_ahead (0: none) */\n"
               "#define FLEXARM_FF_PREVIEW ");
    fa_emit_real(f, c->preview);
    fprintf(f, "\n\n");
}

static void fa__emit_trajectory(FILE *f, const fa_controllers *ctl)
{
    const fa_parabola_coeffs *p = &ctl->parabola;
    const fa_qparabola_coeffs *q = &ctl->qparabola;
    fprintf(f, "/* trajectory: %s */\n#define FLEXARM_TRAJECTORY_KIND %d /* 0 parabolic, 1 quasi-parabolic, 2 step */\n",
            ctl->traj_kind == FA_TRAJ_QUASI_PARABOLIC ? "quasi-parabolic" : ctl->traj_kind == FA_TRAJ_STEP ? "step" : "parabolic",
            ctl->traj_kind);
    fprintf(f, "static const fa_parabola_coeffs flexarm_parabola = {");
    fa__r(f, "t0", p->t0, ", ");
    fa__r(f, "p0", p->p0, ", ");
    fa__r(f, "p1", p->p1, ", ");
    fa__r(f, "acc", p->acc, ", ");
    fa__r(f, "t_half", p->t_half, "};\n");
    fprintf(f, "static const fa_qparabola_coeffs flexarm_qparabola = {\n    ");
    fa__r(f, "t0", q->t0, ", ");
    fa__r(f, "p0", q->p0, ", ");
    fa__r(f, "p1", q->p1, ", ");
    fa__r(f, "dir", q->dir, ",\n    ");
    fa__r(f, "dist", q->dist, ", ");
    fa__r(f, "acc_peak", q->acc_peak, ", ");
    fa__r(f, "snap", q->snap, ", ");
    fa__r(f, "t_end", q->t_end, ",\n");
    const struct { const char *n; const fa_real *v; } segs[] = {{"seg_t", q->seg_t}, {"seg_x", q->seg_x}, {"seg_v", q->seg_v},
                                                               {"seg_a", q->seg_a}, {"seg_j", q->seg_j}, {"seg_s", q->seg_s}};
    for (size_t k = 0; k < sizeof segs / sizeof segs[0]; k++) {
        fprintf(f, "    FLEXARM_F(%s) ", segs[k].n);
        fa__real_array(f, segs[k].v, 4);
        fprintf(f, "%s\n", k + 1 < sizeof segs / sizeof segs[0] ? "," : "");
    }
    fprintf(f, "};\n");
    /* [trajectory] shaper: the move is the sum of the impulses' delayed copies (flexarm/shaper.h) */
    const fa_shaper_coeffs *sh = &ctl->shaper;
    fprintf(f, "/* input shaper on the move (%d impulses; 0: none) */\nstatic const fa_shaper_coeffs flexarm_shaper = {FLEXARM_F(n) %d, "
               "FLEXARM_F(amp) ", sh->n, sh->n);
    fa__real_array(f, sh->amp, sh->n > 0 ? sh->n : 1);
    fprintf(f, ", FLEXARM_F(t) ");
    fa__real_array(f, sh->t, sh->n > 0 ? sh->n : 1);
    fprintf(f, "};\n");
    fprintf(f, "static inline fa_traj_sample flexarm_trajectory_raw(const void *ctx, fa_real t)\n{\n    (void)ctx;\n"
               "#if FLEXARM_TRAJECTORY_KIND == 1\n    return fa_qparabola_eval(&flexarm_qparabola, t);\n"
               "#elif FLEXARM_TRAJECTORY_KIND == 2\n    fa_traj_sample s = {0, 0, 0, 0, 0};\n"
               "    s.pos = t >= flexarm_parabola.t0 ? flexarm_parabola.p1 : flexarm_parabola.p0;\n    return s;\n"
               "#else\n    return fa_parabola_eval(&flexarm_parabola, t);\n#endif\n}\n"
               "static inline fa_traj_sample flexarm_trajectory(fa_real t)\n{\n"
               "    return fa_shaper_traj(&flexarm_shaper, flexarm_trajectory_raw, 0, t);\n}\n\n");
}

void fa_design_name(const fa_config *c, char out[FA_PROTO_DESIGN_NAME_LEN])
{
    size_t k;
    for (k = 0; k + 1 < FA_PROTO_DESIGN_NAME_LEN && c->name[k]; k++) {
        char ch = c->name[k];
        int ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' ||
                 ch == '.';
        out[k] = ok ? ch : '_';
    }
    out[k] = '\0';
}

int fa_controllers_emit_header(const fa_config *c, const fa_controllers *ctl, const fa_design *d, FILE *f)
{
    int maxsec = ctl->inner.a.n_sections;
    const fa_sos_coeffs *all[] = {&ctl->inner.b, &ctl->outer.scheme1.r, &ctl->outer.scheme2.loop, &ctl->outer.inner_comp};
    for (size_t k = 0; k < sizeof all / sizeof all[0]; k++)
        if (all[k]->n_sections > maxsec) maxsec = all[k]->n_sections;
    int maxst = ctl->outer.ff.n_state > ctl->outer.tip_filter.n_state ? ctl->outer.ff.n_state : ctl->outer.tip_filter.n_state;
    for (int i = 0; i < ctl->n_masses; i++)
        if (ctl->outer.mass_ref[i].n_state > maxst) maxst = ctl->outer.mass_ref[i].n_state;
    if (maxst < 1) maxst = 1;
    int maxev = 1;   /* breakpoints of the scheduled move, over every feedforward block */
    if (ctl->outer.ff.n_events > maxev) maxev = ctl->outer.ff.n_events;
    if (ctl->outer.tip_filter.n_events > maxev) maxev = ctl->outer.tip_filter.n_events;
    for (int i = 0; i < ctl->n_masses; i++)
        if (ctl->outer.mass_ref[i].n_events > maxev) maxev = ctl->outer.mass_ref[i].n_events;
    (void)d;
    if (maxsec < 1) maxsec = 1;
    /* the header goes into firmware: MIT, like include/flexarm (LICENSE) */
    char *from = malloc(4 * FA_PATH_MAX);   /* the config path as comment text: no way out of the comment */
    if (!from) return -1;
    fprintf(f, "/* SPDX-License-Identifier: MIT */\n"
               "/* Generated by flexarm-run design from %s: every real-time coefficient of the run,\n"
               " * for the header library (include/flexarm).  Do not edit; regenerate from the config. */\n",
            fa_c_comment_escape(c->path, from, 4 * FA_PATH_MAX));
    free(from);
    fprintf(f, "#ifndef FLEXARM_CONTROLLERS_H\n#define FLEXARM_CONTROLLERS_H\n\n");
    /* RAM sized to this controller: the blocks take their array maxima from these macros when
     * they are defined first (docs/firmware.md) */
    fprintf(f, "/* Array maxima sized to this controller; the block headers use them when they are defined\n"
               " * before the first flexarm header.  Every translation unit of a program must see the same\n"
               " * values: include this header first (or compile with -include it), or define them all alike. */\n"
               "#ifndef FLEXARM_SOS_MAX\n#define FLEXARM_SOS_MAX %d\n#endif\n"
               "#ifndef FLEXARM_MAX_MASSES\n#define FLEXARM_MAX_MASSES %d\n#endif\n"
               "#ifndef FLEXARM_FF_MAX_EVENTS\n#define FLEXARM_FF_MAX_EVENTS %d\n#endif\n"
               "#ifndef FLEXARM_FF_MAX_STATE\n#define FLEXARM_FF_MAX_STATE %d\n#endif\n\n",
            maxsec, ctl->n_masses, maxev, maxst);
    fprintf(f, "#include \"flexarm/inner.h\"\n#include \"flexarm/outer.h\"\n#include \"flexarm/qparabola.h\"\n"
               "#include \"flexarm/shaper.h\"\n#include \"flexarm/trajectory.h\"\n\n");
    fprintf(f, "#if FLEXARM_SOS_MAX < %d\n#error \"these coefficients need FLEXARM_SOS_MAX >= %d\"\n#endif\n", maxsec, maxsec);
    fprintf(f, "#if FLEXARM_FF_MAX_STATE < %d\n#error \"these coefficients need FLEXARM_FF_MAX_STATE >= %d\"\n#endif\n",
            maxst, maxst);
    fprintf(f, "#if FLEXARM_MAX_MASSES < %d\n#error \"these coefficients need FLEXARM_MAX_MASSES >= %d\"\n#endif\n",
            ctl->n_masses, ctl->n_masses);
    fprintf(f, "#if FLEXARM_FF_MAX_EVENTS < %d\n#error \"these coefficients need FLEXARM_FF_MAX_EVENTS >= %d\"\n#endif\n\n",
            maxev, maxev);
    /* C: designated initialisers, so the compiler checks every field name; C++ (C++11 on):
     * the same values positionally, written here in declaration order */
    fprintf(f, "#ifdef __cplusplus\n#define FLEXARM_F(field)\n#else\n#define FLEXARM_F(field) .field =\n#endif\n\n");
    fprintf(f, "#define FLEXARM_N_MASSES %d\n#define FLEXARM_INNER_PERIOD ", ctl->n_masses);
    fa_emit_real(f, c->inner_period);
    fprintf(f, " /* s */\n#define FLEXARM_OUTER_RATIO %d /* outer period / inner period */\n", ctl->outer_ratio);
    fprintf(f, "#define FLEXARM_EXPERIMENT_MOTOR_STEP %d\n#define FLEXARM_STEP_AMPLITUDE ", c->exp_kind == FA_EXP_MOTOR_STEP);
    fa_emit_real(f, c->step_amplitude);
    fprintf(f, " /* rad */\n#define FLEXARM_STEP_TIME ");
    fa_emit_real(f, c->step_time);
    fprintf(f, " /* s */\n\n");
    fa__emit_inner(f, &ctl->inner);
    fa__emit_identity(f, c, &ctl->inner);
    fa__emit_outer(f, &ctl->outer);
    fprintf(f, "/* the motor-angle disturbance delta_1 of the experiment (eq. 74), added to theta_mr */\n"
               "#define FLEXARM_MOTOR_DISTURBANCE ");
    fa_emit_real(f, ctl->motor_disturbance);
    fprintf(f, " /* rad */\n#define FLEXARM_MOTOR_DISTURBANCE_TIME ");
    fa_emit_real(f, ctl->motor_disturbance_time);
    fprintf(f, " /* s */\n\n");
    fa__emit_trajectory(f, ctl);
    fprintf(f, "#undef FLEXARM_F\n\n#endif /* FLEXARM_CONTROLLERS_H */\n");
    return ferror(f) ? -1 : 0;
}

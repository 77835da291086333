/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_feedforward.c - the real-time feedforward / tip reference block
 * (include/flexarm/feedforward.h): exactness against the continuous ĝ_n, float against
 * double over 1e5 steps (through the emitted header), NaN handling. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "design/design.h"

static fa_design D;

static fa_arm two_mass_arm(void)
{
    fa_arm a;
    const double A[2][2] = {{-176.6032, 110.377}, {27.59425, -22.0754}};
    memset(&a, 0, sizeof a);
    a.beam.n = 2;
    a.beam.M[0][0] = a.beam.M[1][1] = 0.12136;
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) a.beam.A[i][j] = A[i][j];
    a.beam.B[0] = 66.2262;
    a.beam.B[1] = -5.51885;
    return a;
}

static fa_arm single_mass_arm(void)
{
    fa_arm a;
    memset(&a, 0, sizeof a);
    a.beam.n = 1;
    a.beam.M[0][0] = 0.12136;
    a.beam.A[0][0] = -5.3095;
    a.beam.B[0] = 5.3095;
    a.beam.tip_damping = 0.06;
    return a;
}

static void design(const fa_arm *a)
{
    fa_design_opts o;
    char err[256];
    fa_design_opts_default(&o);
    o.T = 0.003;
    ck_assert_msg(fa_design_arm(a, &o, &D, err, sizeof err) == 0, "%s", err);
}

/* smooth test trajectory: two sines, analytic derivatives */
static const double AMP[2] = {0.1, 0.05}, W[2] = {2.0, 5.3}, PH[2] = {0.0, 0.3};

static fa_traj_sample traj(double t)
{
    fa_traj_sample p = {0, 0, 0, 0, 0};
    for (int i = 0; i < 2; i++) {
        double a = AMP[i], w = W[i], x = w * t + PH[i];
        p.pos += a * sin(x);
        p.vel += a * w * cos(x);
        p.acc -= a * w * w * sin(x);
        p.jerk -= a * w * w * w * cos(x);
        p.snap += a * w * w * w * w * sin(x);
    }
    return p;
}

/* steady-state continuous response of a rational G to the trajectory */
static double exact(const fa_rat *g, double t)
{
    double y = 0.0;
    for (int i = 0; i < 2; i++) {
        double complex h = fa_rat_eval(g, I * W[i]);
        y += AMP[i] * cabs(h) * sin(W[i] * t + PH[i] + carg(h));
    }
    return y;
}

/* the block reproduces the continuous ĝ_n, f^ and g_i ĝ_n at the samples (triangle hold:
 * O((ωT)^2) error) */
START_TEST(block_matches_continuous)
{
    fa_arm arms[2] = {single_mass_arm(), two_mass_arm()};
    for (int ia = 0; ia < 2; ia++) {
        design(&arms[ia]);
        const fa_feedforward_coeffs *blk[2] = {&D.ff, &D.tipref};
        const fa_rat *g[2] = {&D.ghat, &D.fhat};
        for (int b = 0; b < 2; b++) {
            fa_feedforward_state st;
            fa_traj_sample p0 = traj(0.0);
            fa_feedforward_reset(blk[b], &st, &p0);
            double e = 0.0, m = 0.0;
            for (long k = 0; k < 4000; k++) {
                double t = 0.003 * (double)k;
                fa_traj_sample p = traj(t);
                double y = fa_feedforward_step(blk[b], &st, &p);
                if (t < 3.0) continue;   /* transient of the proper part */
                double ye = exact(g[b], t);
                e = fmax(e, fabs(y - ye));
                m = fmax(m, fabs(ye));
            }
            /* triangle hold on a sine: O((ωT)^2) = 2.5e-4 at 5.3 rad/s, 3 ms */
            ck_assert_msg(e <= 5e-4 * m, "arm %d block %d: err %g of %g", ia, b, e, m);
        }
    }
}
END_TEST

/* Run blocks from the emitted header in a separate program, in double and in float,
 * 1e5 steps at T = 3 ms, and compare. */
static int run_emitted(const char *hdr, int use_float, const char *out)
{
    char prog[] = "/tmp/flexarm_ff_XXXXXX.c";
    int fd = mkstemps(prog, 2);
    if (fd < 0) return -1;
    FILE *f = fdopen(fd, "w");
    fprintf(f, "#include \"%s\"\n#include <stdio.h>\n#include <math.h>\n", hdr);
    fprintf(f, "static const double AMP[2] = {0.1, 0.05}, W[2] = {2.0, 5.3}, PH[2] = {0.0, 0.3};\n"
               "int main(void) {\n"
               "  fa_feedforward_state a, b, c;\n"
               "  long k;\n"
               "  for (k = 0; k < 100000; k++) {\n"
               "    double t = 0.003 * (double)k, s[5] = {0, 0, 0, 0, 0};\n"
               "    int i;\n"
               "    fa_traj_sample p;\n"
               "    for (i = 0; i < 2; i++) {\n"
               "      double x = W[i] * t + PH[i], w = W[i];\n"
               "      s[0] += AMP[i] * sin(x); s[1] += AMP[i] * w * cos(x); s[2] -= AMP[i] * w * w * sin(x);\n"
               "      s[3] -= AMP[i] * w * w * w * cos(x); s[4] += AMP[i] * w * w * w * w * sin(x);\n"
               "    }\n"
               "    p.pos = (fa_real)s[0]; p.vel = (fa_real)s[1]; p.acc = (fa_real)s[2]; p.jerk = (fa_real)s[3]; p.snap = (fa_real)s[4];\n"
               "    if (k == 0) {\n"
               "      fa_feedforward_reset(&flexarm_design_feedforward, &a, &p);\n"
               "      fa_tip_reference_reset(&flexarm_design_tip_reference, &b, &p);\n"
               "      fa_feedforward_reset(&flexarm_design_mass_reference_1, &c, &p);\n"
               "    }\n"
               "    printf(\"%%.9e %%.9e %%.9e\\n\", (double)fa_feedforward_step(&flexarm_design_feedforward, &a, &p),\n"
               "           (double)fa_tip_reference_step(&flexarm_design_tip_reference, &b, &p),\n"
               "           (double)fa_feedforward_step(&flexarm_design_mass_reference_1, &c, &p));\n"
               "  }\n  return 0;\n}\n");
    fclose(f);
    char cmd[1024];
    const char *cc = getenv("CC") ? getenv("CC") : "cc";
    snprintf(cmd, sizeof cmd,
             "%s -std=c99 -pedantic -Wall -Wextra -Werror %s -Iinclude -O2 -o %s.bin %s -lm && %s.bin > %s",
             cc, use_float ? "-DFLEXARM_REAL_FLOAT -Wdouble-promotion" : "", prog, prog, prog, out);
    int rc = system(cmd);
    snprintf(cmd, sizeof cmd, "%s.bin", prog);
    remove(cmd);
    remove(prog);
    return rc;
}

START_TEST(float_against_double_1e5_steps)
{
    fa_arm a = two_mass_arm();
    design(&a);
    char hdr[] = "/tmp/flexarm_ffh_XXXXXX.h";
    int fd = mkstemps(hdr, 2);
    ck_assert_int_ge(fd, 0);
    FILE *f = fdopen(fd, "w");
    ck_assert_int_eq(fa_design_emit_header(&D, f), 0);
    fclose(f);
    char od[] = "/tmp/flexarm_ffd_XXXXXX", of[] = "/tmp/flexarm_fff_XXXXXX";
    close(mkstemp(od));
    close(mkstemp(of));
    ck_assert_int_eq(run_emitted(hdr, 0, od), 0);
    ck_assert_int_eq(run_emitted(hdr, 1, of), 0);
    FILE *fd_ = fopen(od, "r"), *ff_ = fopen(of, "r");
    double emax[3] = {0}, ymax[3] = {0};
    long n = 0;
    /* the emitted double program equals the in-process block exactly (%.17e round trip) */
    fa_feedforward_state st;
    fa_traj_sample p0 = traj(0.0);
    fa_feedforward_reset(&D.ff, &st, &p0);
    double edd = 0.0;
    for (;;) {
        double d[3], s[3];
        if (fscanf(fd_, "%lf %lf %lf", &d[0], &d[1], &d[2]) != 3) break;
        ck_assert_int_eq(fscanf(ff_, "%lf %lf %lf", &s[0], &s[1], &s[2]), 3);
        for (int i = 0; i < 3; i++) {
            emax[i] = fmax(emax[i], fabs(d[i] - s[i]));
            ymax[i] = fmax(ymax[i], fabs(d[i]));
        }
        fa_traj_sample p = traj(0.003 * (double)n);
        edd = fmax(edd, fabs(fa_feedforward_step(&D.ff, &st, &p) - d[0]));
        n++;
    }
    fclose(fd_);
    fclose(ff_);
    remove(od);
    remove(of);
    remove(hdr);
    ck_assert_int_eq(n, 100000);
    ck_assert_msg(edd <= 1e-8 * ymax[0], "emitted double vs in-process: %g", edd);
    /* stated bound: float within 3e-4 of the output range over 1e5 steps (no drift).
     * The error (1.5e-4 measured for ĝ_n) comes from the proper part's double pole at
     * z = exp(-αz T) = 0.898, whose float rounding is amplified ~1/(1 - 0.898)^2. */
    for (int i = 0; i < 3; i++)
        ck_assert_msg(emax[i] <= 3e-4 * ymax[i], "block %d: float err %g of %g (%g)", i, emax[i], ymax[i],
                      emax[i] / ymax[i]);
}
END_TEST

START_TEST(nan_sample_is_held)
{
    fa_arm a = two_mass_arm();
    design(&a);
    fa_feedforward_state st;
    fa_traj_sample p = traj(0.0);
    fa_feedforward_reset(&D.ff, &st, &p);
    double y1 = 0.0;
    for (int k = 0; k < 10; k++) { p = traj(0.003 * k); y1 = fa_feedforward_step(&D.ff, &st, &p); }
    fa_traj_sample bad = p;
    bad.snap = NAN;
    ck_assert(fa_feedforward_step(&D.ff, &st, &bad) == y1);
    ck_assert_int_eq((int)st.bad_inputs, 1);
    /* and the state was not poisoned */
    p = traj(0.003 * 10);
    ck_assert(isfinite(fa_feedforward_step(&D.ff, &st, &p)));
    /* init refuses bad coefficients */
    fa_feedforward_coeffs c;
    double poly[2] = {1.0, NAN};
    ck_assert_int_ne(fa_feedforward_init(&c, poly, 2, NULL), FA_OK);
    ck_assert_int_ne(fa_feedforward_init(&c, poly, 6, NULL), FA_OK);
    ck_assert_int_ne(fa_feedforward_init_ex(&c, poly, 1, NULL, 5), FA_OK);
    /* the minimum-phase single-mode case: c0..c2 only, p + (c/p) p' + (m/p) p'' */
    fa_arm s = single_mass_arm();
    design(&s);
    fa_traj_sample q = {0.1, 0.2, 3.0, 7.0, 11.0};
    fa_feedforward_reset(&D.ff, &st, &q);
    ck_assert_double_eq_tol(fa_feedforward_step(&D.ff, &st, &q), 0.1 + 0.2 * 0.06 / 43.75 + 3.0 / 43.75, 1e-12);
}
END_TEST

int main(void)
{
    Suite *s = suite_create("feedforward");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, block_matches_continuous);
    tcase_add_test(tc, float_against_double_1e5_steps);
    tcase_add_test(tc, nan_sample_is_held);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

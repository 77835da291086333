/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_emit.c - `flexarm-run design --emit-header` writes a header that compiles (C99
 * pedantic, float, C++11, Cortex-M4F when the cross compiler exists) and that, linked into a tiny
 * program with only the header library, reproduces the CLI's own trace. */
#include <check.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

static int sh(const char *cmd)
{
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static const char *const configs[] = {"data/single_mass_scheme1.ini", "data/single_mass_motor_step.ini",
                                      "data/single_mass_scheme2.ini", "data/two_mass_scheme1.ini",
                                      "data/two_mass_scheme2.ini", "data/two_mass_scheme3.ini", "data/two_mass_scheme1.ini",
                                      "data/two_mass_scheme1.ini", "data/two_mass_scheme3.ini", "data/two_mass_scheme2.ini",
                                      "data/two_mass_scheme1.ini", "data/two_mass_scheme1.ini"};
/* overrides per config (a disturbance, so δ1 is replayed too; a designed IIR inner loop) */
static const char *const extra[] = {"", "", "", "--set experiment.motor_disturbance=0.01 --set experiment.motor_disturbance_time=0.6",
                                    "", "", "--set inner.design=lead",
                                    /* the inner-loop correction, read ahead: scheme 1, multirate scheme 3, scheme 2 */
                                    "--set scheme.feedforward=inner_aware --set inner.design=lead",
                                    "--set scheme.feedforward=inner_aware",
                                    "--set scheme.feedforward=inner_aware",
                                    /* the standard loop: R(z) gives the current, the inner block is direct */
                                    "--set scheme.type=standard --set scheme.controller=pole_placement --set "
                                    "'scheme.poles=-3.79 7.375|-8 20|-10 35|-20 0|-25 0|-30 0|-35 0|-40 0' --set "
                                    "scheme.pp_num_deg=5 --set scheme.pp_den_deg=5",
                                    /* a ZVD-shaped step on both modes (the header's flexarm_trajectory shapes it) */
                                    "--set scheme.feedforward=explicit --set scheme.ff_coeffs=1 --set trajectory.type=step "
                                    "--set trajectory.shaper=zvd --set sim.duration=2"};

START_TEST(test_emit_replay)
{
    const char *cfg = configs[_i];
    char cmd[2048], out[256] = "";
    snprintf(cmd, sizeof cmd,
             "set -e; d=/tmp/flexarm-emit-%d-%d; rm -rf $d; mkdir -p $d; "
             "${FLEXARM_RUN:-build/flexarm-run} design %s %s --emit-header $d/c.h --quiet; "
             "${FLEXARM_RUN:-build/flexarm-run} run %s %s --out $d --quiet; "
             "cc -std=c99 -pedantic -Wall -Wextra -Werror -Iinclude -include $d/c.h tests/emit_replay.c -o $d/replay -lm; "
             "$d/replay < $d/trace.csv > $d/result",
             (int)getpid(), _i, cfg, extra[_i], cfg, extra[_i]);
    ck_assert_msg(sh(cmd) == 0, "emit/compile/replay failed for %s", cfg);
    snprintf(cmd, sizeof cmd, "/tmp/flexarm-emit-%d-%d/result", (int)getpid(), _i);
    FILE *f = fopen(cmd, "r");
    ck_assert(f && fgets(out, sizeof out, f));
    fclose(f);
    long rows;
    double dmr, di;
    ck_assert_int_eq(sscanf(out, "%ld %lf %lf", &rows, &dmr, &di), 3);
    ck_assert_msg(rows > 50, "%s: only %ld rows", cfg, rows);
    /* %.17g traces round-trip doubles exactly, and the same header code runs on both sides */
    ck_assert_msg(dmr < 1e-9 && di < 1e-9, "%s: replay differs: theta_mr %g rad, current %g A", cfg, dmr, di);

    /* the same header in single precision and for Cortex-M4F */
    snprintf(cmd, sizeof cmd,
             "d=/tmp/flexarm-emit-%d-%d; cc -std=c99 -pedantic -Wall -Wextra -Werror -DFLEXARM_REAL_FLOAT -Iinclude "
             "-include $d/c.h tests/emit_replay.c -o $d/replay_f -lm && $d/replay_f < $d/trace.csv > $d/result_f",
             (int)getpid(), _i);
    ck_assert_msg(sh(cmd) == 0, "float build of the emitted header failed for %s", cfg);
    /* the same header in C++11 (when a C++ compiler exists), pedantic: it must build and
     * replay the trace as exactly as the C build (positional initialisers in the right order) */
    if (sh("command -v c++ >/dev/null") == 0) {
        snprintf(cmd, sizeof cmd,
                 "d=/tmp/flexarm-emit-%d-%d; c++ -std=c++11 -pedantic-errors -Wall -Wextra -Werror -Iinclude -include $d/c.h "
                 "-x c++ tests/emit_replay.c -o $d/replay_cxx -lm && $d/replay_cxx < $d/trace.csv > $d/result_cxx",
                 (int)getpid(), _i);
        ck_assert_msg(sh(cmd) == 0, "C++11 build of the emitted header failed for %s", cfg);
        snprintf(cmd, sizeof cmd, "/tmp/flexarm-emit-%d-%d/result_cxx", (int)getpid(), _i);
        f = fopen(cmd, "r");
        ck_assert(f && fgets(out, sizeof out, f));
        fclose(f);
        ck_assert_int_eq(sscanf(out, "%ld %lf %lf", &rows, &dmr, &di), 3);
        ck_assert_msg(rows > 50 && dmr < 1e-9 && di < 1e-9, "%s: C++ replay differs: theta_mr %g rad, current %g A", cfg,
                      dmr, di);
    }
    if (sh("command -v arm-none-eabi-gcc >/dev/null") == 0) {
        snprintf(cmd, sizeof cmd,
                 "arm-none-eabi-gcc -std=c99 -pedantic -Wall -Wextra -Werror -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 "
                 "-mfloat-abi=hard -DFLEXARM_REAL_FLOAT -Iinclude -fsyntax-only -x c /tmp/flexarm-emit-%d-%d/c.h",
                 (int)getpid(), _i);
        ck_assert_msg(sh(cmd) == 0, "Cortex-M4F build of the emitted header failed for %s", cfg);
    }
}
END_TEST

int main(void)
{
    Suite *su = suite_create("emit");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_loop_test(tc, test_emit_replay, 0, (int)(sizeof configs / sizeof configs[0]));
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

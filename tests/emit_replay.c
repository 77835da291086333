/* SPDX-License-Identifier: GPL-3.0-or-later */
/* emit_replay.c - a firmware-style program built only from the header library and a header
 * emitted by `flexarm-run design --emit-header`.  It reads a trace.csv written by
 * `flexarm-run run` for the same config on stdin, feeds each row's measurements through the
 * emitted controllers, and prints the largest difference from the traced θmr and current
 * command.  Compiled and run by tests/test_emit.c with -include the emitted header. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int column(const char *header, const char *name)
{
    char buf[4096];
    int k = 0;
    snprintf(buf, sizeof buf, "%s", header);
    for (char *tok = strtok(buf, ",\n"); tok; tok = strtok(NULL, ",\n"), k++)
        if (!strcmp(tok, name)) return k;
    return -1;
}

int main(void)
{
    char line[8192], header[8192];
    double v[64];
    int c_thm, c_mr, c_cmd, c_th[FLEXARM_N_MASSES];
    if (!fgets(header, sizeof header, stdin)) return 2;
    c_thm = column(header, "theta_m_rad");
    c_mr = column(header, "theta_mr_rad");
    c_cmd = column(header, "current_cmd_A");
    for (int i = 0; i < FLEXARM_N_MASSES; i++) {
        char nm[32];
        snprintf(nm, sizeof nm, "theta_%d_rad", i + 1);
        c_th[i] = column(header, nm);
        if (c_th[i] < 0) return 2;
    }
    if (c_thm < 0 || c_mr < 0 || c_cmd < 0) return 2;

    fa_inner_state in;
    fa_outer_state out;
    fa_real theta_mr = 0;
    double worst_mr = 0, worst_i = 0;
    long k = 0;
    while (fgets(line, sizeof line, stdin)) {
        int n = 0;
        for (char *tok = strtok(line, ",\n"); tok && n < 64; tok = strtok(NULL, ",\n")) v[n++] = strtod(tok, NULL);
        fa_real thm = (fa_real)v[c_thm], th[FLEXARM_N_MASSES];
        for (int i = 0; i < FLEXARM_N_MASSES; i++) th[i] = (fa_real)v[c_th[i]];
        fa_real t = (fa_real)k * FLEXARM_INNER_PERIOD;
        if (k == 0) {
            fa_traj_sample p0 = flexarm_trajectory(FA_R(0.0));
            fa_inner_loop_reset(&flexarm_inner, &in, thm);
            fa_outer_reset(&flexarm_outer, &out, &p0, th);
        }
#if FLEXARM_EXPERIMENT_MOTOR_STEP
        theta_mr = t >= FLEXARM_STEP_TIME ? FLEXARM_STEP_AMPLITUDE : FA_R(0.0);
#else
        if (k % FLEXARM_OUTER_RATIO == 0) {
            fa_traj_sample p = flexarm_trajectory(t), pa = flexarm_trajectory(t + FLEXARM_FF_PREVIEW);
            theta_mr = fa_outer_step_ahead(&flexarm_outer, &out, &p, &pa, th);
        }
#endif
        fa_real dist = FLEXARM_MOTOR_DISTURBANCE != FA_R(0.0) &&
                               t >= FLEXARM_MOTOR_DISTURBANCE_TIME - FA_R(0.5) * FLEXARM_INNER_PERIOD
                           ? FLEXARM_MOTOR_DISTURBANCE
                           : FA_R(0.0);
        fa_real i = fa_inner_loop_step(&flexarm_inner, &in, theta_mr + dist, thm, th);
        worst_mr = fmax(worst_mr, fabs((double)(theta_mr + dist) - v[c_mr]));
        worst_i = fmax(worst_i, fabs((double)i - v[c_cmd]));
        k++;
    }
    printf("%ld %.3e %.3e\n", k, worst_mr, worst_i);
    return 0;
}

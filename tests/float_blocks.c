/* SPDX-License-Identifier: GPL-3.0-or-later */
/* float_blocks.c - drives every header block with the same deterministic inputs for 1e5
 * steps at T = 3 ms and prints the outputs, one line per step.  tests/test_float.c builds
 * it twice (double, and -DFLEXARM_REAL_FLOAT) and compares the two runs. */
#include <math.h>
#include <stdio.h>

#include "flexarm/feedforward.h"
#include "flexarm/filter.h"
#include "flexarm/inner.h"
#include "flexarm/pid.h"
#include "flexarm/qparabola.h"
#include "flexarm/scheme1.h"
#include "flexarm/state_feedback.h"
#include "flexarm/trajectory.h"

#define STEPS 100000
#define T 0.003

int main(void)
{
    /* g1(z) of eq. 63 (triangle hold, poles at z = 0.99971 ± j0.0198: the hard case) */
    fa_sos_coeffs g;
    fa_sos_state gs;
    fa_sos_init(&g, FA_R(6.562075508e-05));
    fa_sos_set_section(&g, 0, FA_R(1.0), FA_R(3.999741), FA_R(0.999910), FA_R(-1.999426315), FA_R(0.9998200162));
    fa_sos_reset(&g, &gs, FA_R(0.0));
    /* inner loop of eqs. 27-28 with Coulomb and constant decoupling */
    const fa_real an[3] = {FA_R(17.442), FA_R(-2.442), FA_R(0.0)}, bn[3] = {FA_R(6.667), FA_R(-5.667), FA_R(0.0)};
    const fa_real dz[2] = {FA_R(0.0), FA_R(0.0)};
    fa_inner_coeffs in;
    fa_inner_state ins;
    fa_inner_loop_init(&in, an, dz, bn, dz, FA_R(0.112985));
    in.coulomb_pos_A = in.coulomb_neg_A = FA_R(0.132);
    in.sign_limit = FA_R(0.002);
    in.decoupling = FA_DECOUPLE_CONSTANT;
    in.c0 = FA_R(0.0761519);
    in.n_masses = 1;
    fa_inner_loop_reset(&in, &ins, FA_R(0.0));
    /* scheme 1 with the PID R(z) of §6.1.3 (a pole at z = 1) */
    fa_scheme1_coeffs s1;
    fa_scheme1_state s1s;
    s1.kind = FA_R_SOS;
    fa_sos_init(&s1.r, FA_R(100.0));
    fa_sos_set_section(&s1.r, 0, FA_R(1.0), FA_R(-1.97), FA_R(0.9702), FA_R(-1.61), FA_R(0.61));
    fa_scheme1_reset(&s1, &s1s);
    /* PID with anti-windup */
    fa_pid_coeffs pid;
    fa_pid_state pids;
    fa_pid_init(&pid, FA_R(2.0), FA_R(5.0), FA_R(0.05), FA_R(0.01), (fa_real)T, FA_R(-1.0), FA_R(1.0), FA_AW_CONDITIONAL, FA_R(0.0));
    fa_pid_reset(&pid, &pids, FA_R(0.0), FA_R(0.0));
    /* feedforward of the single-mass arm: 1 + 0.06/43.75 s + s^2/43.75 */
    const fa_real ffc[3] = {FA_R(1.0), FA_R(0.001371428571), FA_R(0.02285714286)};
    fa_feedforward_coeffs ff;
    fa_feedforward_state ffs;
    fa_feedforward_init(&ff, ffc, 3);
    /* trajectories, repeated back and forth every 2 s (time kept small so float t stays exact-ish) */
    fa_parabola_coeffs par;
    fa_qparabola_coeffs qp;
    fa_parabola_init(&par, FA_R(0.0), FA_R(-0.1), FA_R(0.1), FA_R(8.75));
    fa_qparabola_init(&qp, FA_R(0.0), FA_R(-0.1), FA_R(0.1), FA_R(7.875), FA_R(8648.646));
    fa_traj_sample p0 = fa_parabola_eval(&par, FA_R(0.0));
    fa_feedforward_reset(&ff, &ffs, &p0);
    /* scheme-3 state feedback, eq. 71 gains */
    const fa_real l1[2] = {FA_R(0.4428055), FA_R(0.5571945)}, l2[2] = {FA_R(0.0533503), FA_R(0.1828296)};
    fa_state_feedback_coeffs sf;
    fa_state_feedback_state sfs;
    fa_state_feedback_init(&sf, 2, l1, l2, FA_R(0.006));
    fa_state_feedback_reset(&sf, &sfs, NULL, NULL);

    double motor = 0.0;   /* a synthetic motor: first-order lag of the reference (double on both sides) */
    for (long k = 0; k < STEPS; k++) {
        double t = (double)(k % 667) * T;           /* 2.001 s cycle */
        int back = (k / 667) % 2;
        fa_traj_sample p = fa_parabola_eval(&par, (fa_real)t);
        fa_traj_sample q = fa_qparabola_eval(&qp, (fa_real)t);
        if (back) { p.pos = -p.pos; p.vel = -p.vel; p.acc = -p.acc; q.pos = -q.pos; q.vel = -q.vel; q.acc = -q.acc; }
        fa_real y_g = fa_sos_step(&g, &gs, p.pos);
        fa_real y_ff = fa_feedforward_step(&ff, &ffs, &p);
        double e = 0.01 * sin(0.7 * k * T) + 0.002 * sin(13.0 * k * T);
        fa_real y_r = fa_scheme1_feedback(&s1, &s1s, (fa_real)e, FA_R(0.0));
        fa_real y_pid = fa_pid_step(&pid, &pids, (fa_real)(3.0 * e));
        motor += 0.05 * ((double)y_ff - motor);
        /* measured motor angle: the lag plus a 1 mrad wobble, so the position error stays well
         * above float resolution (an error of exactly 0 in float but 1e-17 in double would
         * flip the Coulomb sign, which says nothing about the block) */
        double meas = motor + 1e-3 * sin(2.3 * k * T);
        fa_real tip[1] = {(fa_real)(0.5 * meas)};
        fa_real y_in = fa_inner_loop_step(&in, &ins, y_ff, (fa_real)meas, tip);
        fa_real thr[2] = {(fa_real)(0.9 * q.pos), q.pos}, th[2] = {(fa_real)(0.9 * motor), (fa_real)motor};
        fa_real y_sf = fa_state_feedback_step(&sf, &sfs, thr, th);
        printf("%.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", (double)y_g, (double)y_ff, (double)y_r, (double)y_pid,
               (double)y_in, (double)y_sf, (double)q.pos, (double)q.acc);
    }
    return 0;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* keys.c - the one reference of every key: type, unit, default, range and documentation,
 * and looking keys up (with "did you mean"). */
#include "config/keys.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "base/suggest.h"

#include "flexarm/inner.h"
#include "flexarm/pid.h"
#include "model/beam_build.h"

/* The one reference of every key.  Order: as documented. */
const fa_key fa_keys[] = {
    {"beam", "model", KT_ENUM, OFF(beam_model), "matrix", R_ANY, 0, INF, NULL,
     "matrix|lumped_cantilever|transfer_function|state_space", "Where ℳ, 𝒜, ℬ come from: matrix (M, A, B as "
     "given), lumped_cantilever (built from EI, length, positions, masses, hub_radius, with the coupling ℋ, h; "
     "docs/model.md), transfer_function (num, den) or state_space (ss_A, ss_B, ss_C) for arms identified elsewhere."},
    {"beam", "M", KT_MATRIX, OFF(beam_M), NULL, R_ANY, 0, INF, "(model units)",
     NULL, "Mass matrix ℳ (eq. 72), n×n, rows separated by ';'. Must be non-singular. Required with model = matrix."},
    {"beam", "A", KT_MATRIX, OFF(beam_A), NULL, R_ANY, 0, INF, "(model units)",
     NULL, "Stiffness matrix 𝒜 (eq. 72), n×n. Required with model = matrix."},
    {"beam", "B", KT_LIST, OFF(beam_B), NULL, R_ANY, 0, INF, "(model units)",
     NULL, "Motor-angle input vector ℬ (eq. 72); its length sets the number of masses n (1..6). Required with model = matrix."},
    {"beam", "tip_damping", KT_REAL, OFF(tip_damping), "0", R_GE, 0, INF, "1/s",
     NULL, "Damping of the tip's absolute velocity per unit tip mass (the 0.06 s of the single-mass g1)."},
    {"beam", "modal_damping", KT_LIST, OFF(beam_modal_damping), NULL, R_GE, 0, 1.0, "1",
     NULL, "Structural damping ratio of each beam mode with the motor held, ascending frequency (missing modes: 0). "
           "A plant assumption: the paper's models have none; the designs keep the undamped model. See docs/model.md."},
    {"beam", "EI", KT_REAL, OFF(beam_EI), NULL, R_GT, 0, INF, "N·m²",
     NULL, "lumped_cantilever: bending stiffness E·I of the beam (E Young's modulus, I the section's second moment)."},
    {"beam", "length", KT_REAL, OFF(beam_length), NULL, R_GT, 0, INF, "m",
     NULL, "lumped_cantilever: length of the beam from the clamp on the hub."},
    {"beam", "hub_radius", KT_REAL, OFF(beam_hub_radius), "0", R_GE, 0, INF, "m",
     NULL, "lumped_cantilever: distance of the clamp from the motor axis."},
    {"beam", "positions", KT_LIST, OFF(beam_positions), NULL, R_ANY, 0, INF, "m",
     NULL, "lumped_cantilever: distance of each mass from the clamp, increasing, the last one the tip (default: "
           "equally spaced, the last at length)."},
    {"beam", "masses", KT_LIST, OFF(beam_masses), NULL, R_ANY, 0, INF, "kg",
     NULL, "lumped_cantilever: the point masses, clamp to tip; their number sets n (1..6). Lump the beam's own mass "
           "into them (33/140 of it at the tip of a single-mass arm)."},
    {"beam", "num", KT_MATRIX, OFF(beam_num), NULL, R_ANY, 0, INF, "(coefficients of s)",
     NULL, "transfer_function: numerators of g_1(s) … g_n(s) (motor angle → mass i), one row each, descending powers of "
           "s, rows padded with leading zeros to the same length; the last row is the tip."},
    {"beam", "den", KT_LIST, OFF(beam_den), NULL, R_ANY, 0, INF, "(coefficients of s)",
     NULL, "transfer_function: the common denominator, descending powers of s, degree 2n, even in s (undamped; "
           "a single mass may have the s term, which becomes tip_damping)."},
    {"beam", "ss_A", KT_MATRIX, OFF(beam_ss_A), NULL, R_ANY, 0, INF, "(model units)",
     NULL, "state_space: A of x' = A x + B θm, 2n×2n."},
    {"beam", "ss_B", KT_LIST, OFF(beam_ss_B), NULL, R_ANY, 0, INF, "(model units)",
     NULL, "state_space: B, 2n values."},
    {"beam", "ss_C", KT_MATRIX, OFF(beam_ss_C), NULL, R_ANY, 0, INF, "(model units)",
     NULL, "state_space: C of Θ = C x, n×2n (row i: mass i, the last the tip)."},
    {"beam", "max_deflection", KT_REAL, OFF(beam_max_deflection), "0.4", R_GT, 0, INF, "rad",
     NULL, "The beam's physical limit on the deflection θm − θn (the paper's beam: 400 mrad, §6.1.2.1). A run whose "
           "peak deflection exceeds it has status `limit`; closed-loop sizing and [rig] max_deflection default to it."},

    {"motor", "K", KT_REAL, OFF(motor_K), NULL, R_GT, 0, INF, "N·m/A", NULL, "Torque constant. Required."},
    {"motor", "J", KT_REAL, OFF(motor_J), NULL, R_GT, 0, INF, "kg·m²", NULL, "Rotor and hub inertia. Required."},
    {"motor", "V", KT_REAL, OFF(motor_V), "0", R_GE, 0, INF, "N·m·s/rad", NULL, "Viscous friction of the motor."},
    {"motor", "current_limit", KT_REAL, OFF(motor_current_limit), NULL, R_GT, 0, INF, "A",
     NULL, "Amplifier saturation (symmetric). Required."},

    {"friction", "coulomb", KT_REAL, OFF(coulomb), "0", R_GE, 0, INF, "N·m",
     NULL, "Symmetric Coulomb friction torque; sets both coulomb_pos and coulomb_neg unless they are given."},
    {"friction", "coulomb_pos", KT_REAL, OFF(coulomb_pos), NULL, R_GE, 0, INF, "N·m",
     NULL, "Coulomb torque for positive motor velocity (default: coulomb)."},
    {"friction", "coulomb_neg", KT_REAL, OFF(coulomb_neg), NULL, R_GE, 0, INF, "N·m",
     NULL, "Coulomb torque magnitude for negative motor velocity (default: coulomb)."},
    {"friction", "viscous", KT_REAL, OFF(friction_viscous), "0", R_GE, 0, INF, "N·m·s/rad",
     NULL, "Viscous friction in addition to [motor] V (e.g. to model a mismatch the controller does not know)."},
    {"friction", "stiction_window", KT_REAL, OFF(stiction_window), "1e-3", R_GT, 0, INF, "rad/s",
     NULL, "Karnopp zero-velocity window: inside it the motor sticks while the applied torque is below the Coulomb level."},

    {"coupling", "H", KT_LIST, OFF(coupling_H), NULL, R_ANY, 0, INF, "N·m/rad",
     NULL, "Coupling row ℋ of C_t = ℋΘ + h θm (eq. 15), one value per mass (default: zeros)."},
    {"coupling", "h", KT_REAL, OFF(coupling_h), "0", R_ANY, 0, INF, "N·m/rad", NULL, "Coupling coefficient h_{n+1} (eq. 15)."},

    {"inner", "period", KT_REAL, OFF(inner_period), "0.003", R_GE, FA_MIN_PERIOD, 1.0, "s", NULL,
     "Inner-loop sampling period T; at least 10 µs (the floor keeps the sample count and the rig's microsecond "
     "periods bounded), at most 100 000 000 samples per run."},
    {"inner", "a", KT_LIST, OFF(inner_a), NULL, R_ANY, 0, INF, "A/rad",
     NULL, "Numerator of a(z) in powers of z⁻¹ (eq. 27: 17.442 -2.442). Required unless design is given (which replaces it)."},
    {"inner", "a_den", KT_LIST, OFF(inner_a_den), "1", R_ANY, 0, INF, "1",
     NULL, "Denominator of a(z) in powers of z⁻¹, leading 1."},
    {"inner", "b", KT_LIST, OFF(inner_b), NULL, R_ANY, 0, INF, "1",
     NULL, "Numerator of b(z) in powers of z⁻¹ (eq. 28: 6.667 -5.667); b(1) should be 1. Required unless design is given (which replaces it)."},
    {"inner", "b_den", KT_LIST, OFF(inner_b_den), "1", R_ANY, 0, INF, "1",
     NULL, "Denominator of b(z) in powers of z⁻¹, leading 1."},
    {"inner", "delay", KT_INT, OFF(inner_delay), "1", R_GE, 0, 1, "samples",
     NULL, "Computation delay between measurement and applied current (0 or 1)."},
    {"inner", "coulomb_comp", KT_REAL, OFF(inner_coulomb_comp), "0", R_GE, 0, INF, "A",
     NULL, "Coulomb compensation current Ĉ_F/K (§4.1: 0.132 A); sets both signs unless given."},
    {"inner", "coulomb_comp_pos", KT_REAL, OFF(inner_coulomb_comp_pos), NULL, R_GE, 0, INF, "A",
     NULL, "Compensation current for positive sign (default: coulomb_comp)."},
    {"inner", "coulomb_comp_neg", KT_REAL, OFF(inner_coulomb_comp_neg), NULL, R_GE, 0, INF, "A",
     NULL, "Compensation current magnitude for negative sign (default: coulomb_comp)."},
    {"inner", "sign_limit", KT_REAL, OFF(inner_sign_limit), "0.002", R_GE, 0, INF, "rad",
     NULL, "Below this |Δθm| per sample the Coulomb sign is the sign of the position error (§4.1: 2 mrad)."},
    {"inner", "decoupling", KT_ENUM, OFF(inner_decoupling), "none", R_ANY, 0, INF, NULL,
     "none|constant|exact", "Coupling compensation: none, constant C0 (θm − θn) (eqs. 29, 32), or exact ℋΘ + h θm (eq. 30)."},
    {"inner", "c0", KT_REAL, OFF(inner_c0), "0", R_ANY, 0, INF, "N·m/rad", NULL, "C0 of the constant decoupling."},
    {"inner", "H", KT_LIST, OFF(inner_H), NULL, R_ANY, 0, INF, "N·m/rad",
     NULL, "ℋ used by the exact decoupling (default: [coupling] H)."},
    {"inner", "h", KT_REAL, OFF(inner_h), NULL, R_ANY, 0, INF, "N·m/rad",
     NULL, "h used by the exact decoupling (default: [coupling] h)."},
    {"inner", "current_limit", KT_REAL, OFF(inner_current_limit), NULL, R_GT, 0, INF, "A",
     NULL, "Clamp on the commanded current (default: [motor] current_limit)."},
    {"inner", "design", KT_ENUM, OFF(inner_design), "none", R_ANY, 0, INF, NULL, "none|paper|lead",
     "Design a(z), b(z) from K, J, V, period and delay (§4.1): minimum 1 % settling of a step in θmr with at most "
     "max_overshoot and the current within the limit for design_step. paper: a0 + a1 z⁻¹, b0 + b1 z⁻¹ (eqs. 27-28); "
     "lead: a pole in each (first-order phase-lead sections). none: a, b as given. See docs/design.md."},
    {"inner", "design_step", KT_REAL, OFF(inner_design_step), "0.2", R_GT, 0, INF, "rad",
     NULL, "design: the θmr step whose peak current must stay within [inner] current_limit; the step figures are printed for it."},
    {"inner", "max_overshoot", KT_REAL, OFF(inner_max_overshoot), "0", R_GE, 0, INF, "%",
     NULL, "design: overshoot bound of the motor step (0: none)."},
    {"inner", "accept_overshoot", KT_REAL, OFF(inner_accept_overshoot), "0", R_GE, 0, INF, "%",
     NULL, "The inner loop's step overshoot (for design_step) that this config knows of and keeps: `run` and `design` "
           "warn of an overshoot above 5 % only when it is also above this. The shipped configs set 7 % for the paper's "
           "own a(z), b(z), which overshoot 6.71 % on its motor (§4.1) and are kept to reproduce the paper."},
    {"inner", "settling_time", KT_REAL, OFF(inner_settling_target), "0", R_GE, 0, INF, "s",
     NULL, "design: required 1 % settling time of the motor step; 0 = minimise only. A target the design cannot reach is reported with the reason."},

    {"scheme", "type", KT_INT, OFF(scheme_type), "1", R_GE, 1, 3, NULL,
     "standard", "Outer-loop scheme: 1 = tip feedback R(z) plus feedforward (§5.3.1, Fig. 26); 2 = positive unity tip "
           "feedback, compensator and PD on the reduced plant (§5.3.2, Figs. 27, 34); 3 = state feedback on every "
           "mass (§5.3.3, Fig. 28); standard = the single loop of §2.2 (Fig. 3) as a baseline: R(z) on the tip error "
           "gives the motor current directly [A/rad], with no inner loop, no friction or coupling compensation and no "
           "feedforward (R by pole placement on the current-to-tip plant, or R_num/R_den or PID gains as given; "
           "the [inner] loop keys are ignored; simulator and rig mode = current only)."},
    {"scheme", "period", KT_REAL, OFF(outer_period), NULL, R_GE, FA_MIN_PERIOD, 1.0, "s",
     NULL, "Outer-loop period; an integer multiple of [inner] period, at most 10000 of them (default: the inner period)."},
    {"scheme", "R_num", KT_LIST, OFF(scheme_R_num), NULL, R_ANY, 0, INF, "1",
     NULL, "Numerator of R(z) in powers of z⁻¹ (with R_den); wins over the PID gains."},
    {"scheme", "R_den", KT_LIST, OFF(scheme_R_den), "1", R_ANY, 0, INF, "1",
     NULL, "Denominator of R(z) in powers of z⁻¹, leading coefficient non-zero."},
    {"scheme", "kp", KT_REAL, OFF(pid_kp), "0", R_ANY, 0, INF, "1", NULL, "PID proportional gain (when R_num is not given)."},
    {"scheme", "ki", KT_REAL, OFF(pid_ki), "0", R_ANY, 0, INF, "1/s", NULL, "PID integral gain."},
    {"scheme", "kd", KT_REAL, OFF(pid_kd), "0", R_ANY, 0, INF, "s", NULL, "PID derivative gain."},
    {"scheme", "tf", KT_REAL, OFF(pid_tf), "0", R_GE, 0, INF, "s", NULL, "PID derivative filter time constant."},
    {"scheme", "out_min", KT_REAL, OFF(pid_out_min), "-1e3", R_ANY, 0, INF, "rad", NULL, "PID output lower limit."},
    {"scheme", "out_max", KT_REAL, OFF(pid_out_max), "1e3", R_ANY, 0, INF, "rad", NULL, "PID output upper limit."},
    {"scheme", "antiwindup", KT_ENUM, OFF(pid_antiwindup), "conditional", R_ANY, 0, INF, NULL,
     "none|conditional|back_calc", "PID anti-windup: none, conditional integration, or back-calculation (gain kt)."},
    {"scheme", "kt", KT_REAL, OFF(pid_kt), "0", R_GE, 0, INF, "1/s", NULL, "Back-calculation tracking gain."},
    {"scheme", "feedforward", KT_ENUM, OFF(ff_kind), "design", R_ANY, 0, INF, NULL,
     "design|none|explicit|inner_aware", "Feedforward: designed from the arm (inverse dynamics / ISE-optimal), none, "
     "explicit ff_coeffs, or inner_aware: the designed one corrected for the inner loop's M(z) (§5.2.3, eq. 53: "
     "C(z) = z^D M⁻¹ Π(1 − ρ z⁻¹)/(1 − ρ) f(z), the move read D periods ahead)."},
    {"scheme", "ff_coeffs", KT_LIST, OFF(ff_coeffs), NULL, R_ANY, 0, INF, "s^k",
     NULL, "Explicit feedforward polynomial c0 c1 c2 … applied to θ, θ', θ'' … of the trajectory (up to 5)."},

    {"scheme", "controller", KT_ENUM, OFF(controller), "given", R_ANY, 0, INF, NULL,
     "given|pole_placement|lqr", "Outer feedback: given (R_num/R_den or PID gains; scheme 3: lambda), pole_placement "
     "(schemes 1, 2: R(s) from poles, Tustin at [scheme] period, §7.4) or lqr (scheme 3: eq. 58 with lqr_R1, lqr_R2)."},
    {"scheme", "poles", KT_MATRIX, OFF(pp_poles), NULL, R_ANY, 0, INF, "rad/s",
     NULL, "pole_placement: closed-loop poles to place, one per matrix row `re im`. A row with im ≠ 0 is the pair "
           "re ± j im and counts as two poles, a row with im = 0 as one: `-3.79 7.375; -20 0` is three. As many as the form designs: pp_num_deg + 1 + pp_den_deg."},
    {"scheme", "pp_num_deg", KT_INT, OFF(pp_num_deg), "1", R_GE, 0, 12, NULL,
     NULL, "pole_placement: degree of the numerator r0 + r1 s + … of R(s) (1 = PD, 2 with pp_integral = PID)."},
    {"scheme", "pp_den_deg", KT_INT, OFF(pp_den_deg), "0", R_GE, 0, 12, NULL,
     NULL, "pole_placement: degree of the designed denominator 1 + d1 s + … (e.g. 1 for the §7.4.2 R1)."},
    {"scheme", "pp_integral", KT_BOOL, OFF(pp_integral), "false", R_ANY, 0, INF, NULL,
     NULL, "pole_placement: integral action (a fixed 1/s in R(s))."},
    {"scheme", "pp_filter_tau", KT_REAL, OFF(pp_filter_tau), "0", R_GE, 0, INF, "s",
     NULL, "pole_placement: time constant of the fixed filter 1/(1 + τ s)^k that makes the realised loop proper "
           "(Tustin needs it); 0 = none."},
    {"scheme", "pp_filter_order", KT_INT, OFF(pp_filter_order), "-1", R_GE, -1, 4, NULL,
     NULL, "pole_placement: k of the fixed filter; -1 = the least that makes the realised loop proper."},
    {"scheme", "lambda", KT_LIST, OFF(lambda), NULL, R_ANY, 0, INF, "rad/rad, rad·s/rad",
     NULL, "Scheme 3, controller = given: Λ1 (n gains on the position errors) then Λ2 (n on their derivatives), eq. 71."},
    {"scheme", "lqr_R1", KT_MATRIX, OFF(lqr_R1), NULL, R_ANY, 0, INF, "1",
     NULL, "Scheme 3, lqr: state weight R1 of eq. 58 on (Θ, Θ'): 2n diagonal values, or a 2n×2n matrix."},
    {"scheme", "lqr_R2", KT_REAL, OFF(lqr_R2), "1", R_GT, 0, INF, "1", NULL, "Scheme 3, lqr: weight R2 on γ (eq. 58)."},
    {"scheme", "retune_payload", KT_BOOL, OFF(retune_payload), "false", R_ANY, 0, INF, NULL,
     NULL, "Retune the designed feedforward, tip filter and mass references to the simulated tip mass through its "
           "payload coefficient (eq. 67, Fig. 39); the feedback keeps the nominal design."},
    {"scheme", "allow_unstable", KT_BOOL, OFF(allow_unstable), "false", R_ANY, 0, INF, NULL,
     NULL, "Run a config whose loop as it runs (inner loop, delay, sampling; `design` prints it) is unstable, on "
           "purpose; without it `run` refuses such a config."},
    {"scheme", "design_on", KT_ENUM, OFF(design_on), "ideal", R_ANY, 0, INF, NULL, "ideal|real",
     "The loop the outer controller is designed on: ideal (the paper: inner loop M = 1, continuous time) or real "
     "(the linear model of the loop as it runs: inner loop, delay, decoupling, multirate; scheme 3 lqr: "
     "output-feedback LQR of the same cost, Van Loan sampled; schemes 1, 2 pole_placement: the poles placed "
     "as eigenvalues of that loop). docs/design.md."},

    {"trajectory", "type", KT_ENUM, OFF(traj_kind), "parabolic", R_ANY, 0, INF, NULL,
     "parabolic|quasi_parabolic|step", "Tip trajectory shape (§5.2.2)."},
    {"trajectory", "start", KT_REAL, OFF(traj_start), "0", R_ANY, 0, INF, "rad", NULL, "Start position."},
    {"trajectory", "end", KT_REAL, OFF(traj_end), "0", R_ANY, 0, INF, "rad", NULL, "End position."},
    {"trajectory", "t0", KT_REAL, OFF(traj_t0), "0.05", R_GE, 0, INF, "s", NULL, "Time the move starts."},
    {"trajectory", "acceleration", KT_REAL, OFF(traj_acceleration), NULL, R_GT, 0, INF, "rad/s²",
     NULL, "Acceleration magnitude; give this or max_deflection."},
    {"trajectory", "max_deflection", KT_REAL, OFF(traj_max_deflection), NULL, R_GT, 0, INF, "rad",
     NULL, "Deflection limit θm − θn from which the acceleration follows (eqs. 52, 65)."},
    {"trajectory", "acc_dd", KT_REAL, OFF(traj_acc_dd), NULL, R_GT, 0, INF, "rad/s⁴",
     NULL, "Quasi-parabola: bound on the second derivative of the acceleration."},
    {"trajectory", "sizing", KT_ENUM, OFF(traj_sizing), "feedforward", R_ANY, 0, INF, NULL,
     "feedforward|closed_loop", "How max_deflection sizes the move: feedforward (eq. 52: the feedforward's deflection "
     "alone) or closed_loop (eq. 52 as the first guess, then bisection on simulations of the designed loop, friction, "
     "inner loop, delay and saturation included: the largest move whose peak deflection stays within max_deflection, "
     "default [beam] max_deflection, and whose commanded current stays within the current limit; see docs/model.md)."},

    {"trajectory", "shaper", KT_ENUM, OFF(traj_shaper), "none", R_ANY, 0, INF, NULL, "none|zv|zvd|ei",
     "Input shaper (Singer & Seering; include/flexarm/shaper.h) applied to the tip trajectory, designed from the arm's "
     "modes (ω, ζ of g_n): zv, zvd or ei (5 % vibration allowed at the design frequency), convolved over the "
     "shaped modes. The shaped move feeds the same outer and inner loops in place of the inverse-dynamics "
     "feedforward, so it needs [scheme] feedforward = explicit (ff_coeffs = 1: the motor follows the shaped "
     "reference) or none; the move lasts the shaper's duration longer."},
    {"trajectory", "shaper_modes", KT_INT, OFF(traj_shaper_modes), "0", R_GE, 0, 6, NULL,
     NULL, "shaper: how many of the arm's modes, lowest first, the shaper cancels; 0 = all (at most 3 for zvd and ei, "
           "4 for zv: 27 impulses)."},

    {"experiment", "type", KT_ENUM, OFF(exp_kind), "tip_trajectory", R_ANY, 0, INF, NULL,
     "tip_trajectory|motor_step", "tip_trajectory: outer scheme follows [trajectory]; motor_step: inner loop alone, step in θmr (Figs. 5–15)."},
    {"experiment", "step_amplitude", KT_REAL, OFF(step_amplitude), "0.2", R_ANY, 0, INF, "rad",
     NULL, "motor_step: size of the θmr step."},
    {"experiment", "step_time", KT_REAL, OFF(step_time), "0.01", R_GE, 0, INF, "s", NULL, "motor_step: time of the step."},
    {"experiment", "clamp_tip", KT_BOOL, OFF(clamp_tip), "true", R_ANY, 0, INF, NULL,
     NULL, "motor_step: hold the tip at zero as in the paper's motor experiments."},
    {"experiment", "payload_scale", KT_REAL, OFF(payload_scale), "1", R_GT, 0, INF, "1",
     NULL, "Scale of the simulated tip mass relative to the designed one (controllers keep the design)."},
    {"experiment", "stiffness_scale", KT_REAL, OFF(stiffness_scale), "1", R_GT, 0, INF, "1",
     NULL, "Scales the simulated beam's stiffness: 𝒜, ℬ and the coupling ℋ, h (a beam stiffer or softer than the "
           "config says; the controllers keep the configured arm). For robustness studies (docs/robustness.md)."},
    {"experiment", "tip_mass", KT_REAL, OFF(tip_mass), NULL, R_GT, 0, INF, "(model units)",
     NULL, "Simulated tip mass (the last diagonal entry of ℳ); instead of payload_scale."},
    {"experiment", "motor_disturbance", KT_REAL, OFF(motor_disturbance), "0", R_ANY, 0, INF, "rad",
     NULL, "Step δ1 added to the motor-angle reference θmr from motor_disturbance_time on (eq. 74, §5.1.2): a "
           "persistent motor positioning error that the outer loop does not see directly."},
    {"experiment", "motor_disturbance_time", KT_REAL, OFF(motor_disturbance_time), "0.6", R_GE, 0, INF, "s",
     NULL, "Time of the motor-angle step δ1."},
    {"experiment", "tip_disturbance", KT_REAL, OFF(tip_disturbance), "0", R_ANY, 0, INF, "rad",
     NULL, "Perturbation δ2 of the tip (§5.1.2: erroneous initial conditions): the simulated tip angle is displaced "
           "by this much at tip_disturbance_time (simulation only)."},
    {"experiment", "tip_disturbance_time", KT_REAL, OFF(tip_disturbance_time), "0.6", R_GE, 0, INF, "s",
     NULL, "Time of the tip perturbation δ2."},
    {"experiment", "tip_error_check_time", KT_REAL, OFF(tip_error_check_time), NULL, R_GT, 0, INF, "s",
     NULL, "Time after the start of the move at which the summary reads the tip's distance from the target, "
           "tip_error_at_check (the paper's §6.2.4 figure is at 0.4 s); default: the end of the move plus "
           "settling_allowance."},
    {"experiment", "settling_allowance", KT_REAL, OFF(settling_allowance), "0.1", R_GE, 0, INF, "s",
     NULL, "Time allowed after the end of the move before tip_error_at_check is read (when tip_error_check_time "
           "is not given)."},
    {"experiment", "target", KT_ENUM, OFF(target), "sim", R_ANY, 0, INF, NULL,
     "sim|rig", "Run against the simulator or a rig over a serial port."},

    {"sensors", "encoder_cpr", KT_REAL, OFF(encoder_cpr), "0", R_GE, 0, FA_MAX_ENCODER_CPR, "counts/rev",
     NULL, "Motor encoder resolution; 0 = ideal (no quantisation)."},
    {"sensors", "tip_noise_std", KT_REAL, OFF(tip_noise_std), "0", R_GE, 0, INF, "rad",
     NULL, "Standard deviation of Gaussian noise on the tip (and mass) measurements."},
    {"sensors", "seed", KT_ULONG, OFF(seed), "1", R_ANY, 0, INF, NULL, NULL, "Seed of the noise generator."},

    {"sim", "duration", KT_REAL, OFF(sim_duration), "1.0", R_GT, 0, 3600, "s", NULL, "Simulated time."},
    {"sim", "method", KT_ENUM, OFF(sim_method), "exact", R_ANY, 0, INF, NULL, "exact|rk4",
     "Plant integrator: exact (matrix exponential between located stick/slip events) or rk4 (fixed-step reference)."},
    {"sim", "substeps", KT_INT, OFF(sim_substeps), "10", R_GE, 1, 10000, NULL,
     NULL, "RK4 steps per inner period (method = rk4)."},

    {"rig", "device", KT_STRING, OFF(rig_device), "/dev/ttyACM0", R_ANY, 0, INF, NULL,
     NULL, "Serial device of the rig (USB CDC or UART), or a pseudo-terminal of the virtual rig."},
    {"rig", "baud", KT_INT, OFF(rig_baud), "460800", R_GT, 0, 4000000, "bit/s", NULL, "Serial line speed (ignored by USB CDC). A SAMPLE every inner period must fit in 90 % of it (10 bits a byte): a rig session refuses a slower line."},
    {"rig", "mode", KT_ENUM, OFF(rig_mode), "current", R_ANY, 0, INF, NULL,
     "current|inner", "current: the host closes both loops and sends currents; inner: the rig closes the inner loop and the host sends θmr."},
    {"rig", "hello_timeout", KT_REAL, OFF(rig_hello_timeout), "3", R_GT, 0, 600, "s",
     NULL, "How long to wait for the rig's HELLO after opening the port (boards may reset on open)."},
    {"rig", "sample_timeout_periods", KT_INT, OFF(rig_sample_timeout_periods), NULL, R_GE, 1, 100000, "periods",
     NULL, "Abort when no SAMPLE arrives for this many periods, when the rig takes no COMMAND for this many SAMPLEs, or "
           "when the host falls this many COMMANDs behind (default: [rig] watchdog in periods, at least 5: the "
           "host's stalls of up to 20 ms measured in docs/rig.md do not abort a session, and the rig's watchdog "
           "cuts the current before the host gives up)."},
    {"rig", "max_corrupt_rate", KT_REAL, OFF(rig_max_corrupt_rate), "0.05", R_GE, 0, 1, "1",
     NULL, "Abort when the share of corrupt frames over the last second exceeds this."},
    {"rig", "max_loss_rate", KT_REAL, OFF(rig_max_loss_rate), "0.05", R_GE, 0, 1, "1",
     NULL, "Abort when the share of lost SAMPLEs (gaps in their index) over the last second exceeds this."},
    {"rig", "max_motor_angle", KT_REAL, OFF(rig_max_motor_angle), "3.2", R_GT, 0, INF, "rad",
     NULL, "Abort (zero current, STOP) when |θm| exceeds this."},
    {"rig", "max_deflection", KT_REAL, OFF(rig_max_deflection), NULL, R_GT, 0, INF, "rad",
     NULL, "Abort when |θm − θn| exceeds this (default: [beam] max_deflection)."},
    {"rig", "max_current", KT_REAL, OFF(rig_max_current), NULL, R_GT, 0, INF, "A",
     NULL, "Abort when the measured current exceeds this (default: [motor] current_limit)."},
    {"rig", "watchdog", KT_REAL, OFF(rig_watchdog), "0.05", R_GT, 0, 60, "s",
     NULL, "Rig side: no valid COMMAND for this long gives zero current and a latched fault."},
    {"rig", "realtime", KT_BOOL, OFF(rig_realtime), "true", R_ANY, 0, INF, NULL,
     NULL, "Try SCHED_FIFO and mlockall for the control loop (reports when not permitted)."},
    {"rig", "resend_periods", KT_INT, OFF(rig_resend_periods), "3", R_GE, 0, 100000, "periods",
     NULL, "Send the last COMMAND again (same sequence number) when no new SAMPLE has come for this many periods "
           "after it: a COMMAND or SAMPLE lost to line noise is recovered well inside the watchdog, in lockstep and "
           "clock pacing (the rig answers a repeated COMMAND with its latest SAMPLE and runs no period for it). Again "
           "every as many periods, until [rig] sample_timeout_periods; 0: never."},
    {"rig", "first_seq", KT_INT, OFF(rig_first_seq), "0", R_GE, 0, 65535, NULL,
     NULL, "Sequence number of the host's first frame; the 16-bit sequence wraps from 65535 to 0 (e.g. 65528 "
           "tests the wrap within the first periods)."},

    {"output", "trace", KT_BOOL, OFF(write_trace), "true", R_ANY, 0, INF, NULL, NULL, "Write trace.csv."},
    {"output", "decimate", KT_INT, OFF(trace_decimate), "1", R_GE, 1, 1000000, NULL,
     NULL, "Write every k-th inner sample to the trace."},
    {"output", "trace_format", KT_ENUM, OFF(trace_format), "full", R_ANY, 0, INF, NULL, "full|compact",
     "The trace's numbers. full: every value round-trip (%.17g; t as %.6f). compact: 9 significant digits "
     "(each value within 5e-9 of itself, relative), trailing zeros dropped: the same columns, rows and times in "
     "about half the bytes, written about 8x faster (docs/benchmarks.md). A rig session's trace is always full."},
    {"output", "max_trace_bytes", KT_REAL, OFF(max_trace_bytes), "1073741824", R_GT, 0, INF, "bytes",
     NULL, "Refuse a run whose trace.csv could grow beyond this (estimated from the duration, period, decimate and "
           "columns, at the widest row of its trace_format, before the run), or whose rig timing arrays (32 bytes per period) would; default 1 GiB."},
};
const int fa__n_keys = (int)(sizeof fa_keys / sizeof fa_keys[0]);
typedef char fa__keys_fit[(sizeof fa_keys / sizeof fa_keys[0]) <= sizeof(((fa_config *)0)->given) ? 1 : -1];

const char *fa__nearest_section(const char *s)
{
    const char *best = NULL;
    int bd = 99;
    for (int k = 0; k < fa__n_keys; k++) {
        int d = fa_edit_distance(s, fa_keys[k].section);
        if (d < bd) { bd = d; best = fa_keys[k].section; }
    }
    return bd <= 3 ? best : NULL;
}

const fa_key *fa__nearest_key(const char *section, const char *name, int *same_section)
{
    const fa_key *best = NULL;
    int bd = 99;
    for (int k = 0; k < fa__n_keys; k++) {
        int d = fa_edit_distance(name, fa_keys[k].name) + (strcmp(section, fa_keys[k].section) ? 2 : 0);
        if (d < bd) { bd = d; best = &fa_keys[k]; }
    }
    *same_section = best && !strcmp(best->section, section);
    return bd <= 4 ? best : NULL;
}

int fa_config_key_suggest(const char *section, const char *key, char *buf, size_t len)
{
    int same;
    const fa_key *near = fa__nearest_key(section, key, &same);
    if (!near) return -1;
    snprintf(buf, len, "%s.%s", near->section, near->name);
    return 0;
}

int fa__section_exists(const char *s)
{
    for (int k = 0; k < fa__n_keys; k++)
        if (!strcmp(s, fa_keys[k].section)) return 1;
    return 0;
}

int fa__find_key(const char *section, const char *name)
{
    for (int k = 0; k < fa__n_keys; k++)
        if (!strcmp(section, fa_keys[k].section) && !strcmp(name, fa_keys[k].name)) return k;
    return -1;
}

/* The stages that read a key (config.h: design, loop model, closed-loop sizing, plant), where
 * fewer than all do; every other key is read by every stage.  A sweep reuses the design and the
 * loop model across samples that differ only in keys neither reads, so a key goes here only when
 * src/design, src/analysis/loop_model.c and src/run/sizing.c do not read it (nor the arm's field
 * it sets).  Sizing simulates the nominal arm without [friction] viscous, without disturbances
 * and without sensor noise; the loop model is linear (no Coulomb friction, no sensors). */
static const struct {
    const char *section, *name;   /* name NULL: every key of the section */
    int readers;
} fa__readers[] = {
    {"friction", "coulomb", FA_READ_SIZING | FA_READ_PLANT},
    {"friction", "coulomb_pos", FA_READ_SIZING | FA_READ_PLANT},
    {"friction", "coulomb_neg", FA_READ_SIZING | FA_READ_PLANT},
    {"friction", "stiction_window", FA_READ_SIZING | FA_READ_PLANT},
    {"friction", "viscous", FA_READ_LOOP | FA_READ_PLANT},
    {"experiment", "step_amplitude", FA_READ_SIZING | FA_READ_PLANT},
    {"experiment", "step_time", FA_READ_SIZING | FA_READ_PLANT},
    {"experiment", "clamp_tip", FA_READ_LOOP | FA_READ_SIZING | FA_READ_PLANT},
    {"experiment", "stiffness_scale", FA_READ_LOOP | FA_READ_PLANT},
    {"experiment", "tip_disturbance", FA_READ_PLANT},
    {"experiment", "tip_disturbance_time", FA_READ_SIZING | FA_READ_PLANT},
    {"experiment", "tip_error_check_time", FA_READ_SIZING | FA_READ_PLANT},
    {"experiment", "settling_allowance", FA_READ_SIZING | FA_READ_PLANT},
    {"sensors", "encoder_cpr", FA_READ_SIZING | FA_READ_PLANT},
    {"sensors", "tip_noise_std", FA_READ_PLANT},
    {"sensors", "seed", FA_READ_PLANT},
    {"sim", "method", FA_READ_LOOP | FA_READ_SIZING | FA_READ_PLANT},
    {"sim", "substeps", FA_READ_LOOP | FA_READ_SIZING | FA_READ_PLANT},
    {"rig", NULL, FA_READ_PLANT},
    {"output", NULL, FA_READ_PLANT},
};

int fa_config_key_readers(const char *section, const char *name)
{
    if (fa__find_key(section, name) < 0) return FA_READ_ALL;
    for (size_t i = 0; i < sizeof fa__readers / sizeof fa__readers[0]; i++)
        if (!strcmp(section, fa__readers[i].section) && (!fa__readers[i].name || !strcmp(name, fa__readers[i].name)))
            return fa__readers[i].readers;
    return FA_READ_ALL;
}

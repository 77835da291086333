/* SPDX-License-Identifier: GPL-3.0-or-later */
/* config.c - INI loading, defaults, validation and the single key reference. */
#include "config/config.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "config/ini.h"
#include "flexarm/inner.h"
#include "design/inner_design.h"
#include "flexarm/pid.h"
#include "config/units.h"
#include "model/beam_build.h"

typedef enum { KT_REAL, KT_INT, KT_ULONG, KT_BOOL, KT_ENUM, KT_LIST, KT_MATRIX, KT_STRING } fa_key_type;

/* range kinds */
enum { R_ANY = 0, R_GT = 1, R_GE = 2 };

typedef struct {
    const char *section, *name;
    fa_key_type type;
    size_t off;
    const char *def;      /* default as text (parsed like a value); NULL: required or derived */
    int lo_kind;          /* R_ANY / R_GT lo / R_GE lo */
    double lo, hi;        /* hi: inclusive upper bound when finite */
    const char *unit;
    const char *enums;    /* "a|b|c" for KT_ENUM, index = stored value */
    const char *doc;
} fa_key;

#define OFF(f) offsetof(fa_config, f)
#define INF HUGE_VAL

/* The one reference of every key.  Order: as documented. */
static const fa_key fa_keys[] = {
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
    {"output", "max_trace_bytes", KT_REAL, OFF(max_trace_bytes), "1073741824", R_GT, 0, INF, "bytes",
     NULL, "Refuse a run whose trace.csv could grow beyond this (estimated from the duration, period, decimate and "
           "columns before the run), or whose rig timing arrays (32 bytes per period) would; default 1 GiB."},
};
#define N_KEYS ((int)(sizeof fa_keys / sizeof fa_keys[0]))
typedef char fa__keys_fit[(sizeof fa_keys / sizeof fa_keys[0]) <= sizeof(((fa_config *)0)->given) ? 1 : -1];

/* ---------- diagnostics ---------- */

typedef struct {
    fa_config *cfg;
    const char *origin;   /* file path, or "--set" */
    int line;             /* current line (0 for --set) */
    char *err;
    size_t errlen;
    int failed;
    int section_line;     /* line of the latest [section] header */
    int had_unit;         /* the value just set carried a unit */
} fa_parse_ctx;

static void fa__diag(char *err, size_t errlen, const char *origin, int line, const char *fmt, va_list ap)
{
    size_t k;
    if (line > 0) k = (size_t)snprintf(err, errlen, "%s:%d: error: ", origin, line);
    else k = (size_t)snprintf(err, errlen, "%s: error: ", origin);
    if (k < errlen) vsnprintf(err + k, errlen - k, fmt, ap);
}

static int fa__fail(fa_parse_ctx *p, int line, const char *fmt, ...)
{
    va_list ap;
    if (p->failed) return 0;
    va_start(ap, fmt);
    fa__diag(p->err, p->errlen, p->origin, line, fmt, ap);
    va_end(ap);
    p->failed = 1;
    return 0;
}

/* A warning "FILE:LINE: warning: ..." appended to cfg->warnings (one per line). */
static void fa__warn(fa_parse_ctx *p, int line, const char *fmt, ...)
{
    char *w = p->cfg->warnings;
    size_t used = strlen(w), cap = sizeof p->cfg->warnings;
    va_list ap;
    if (used + 2 >= cap) return;
    if (line > 0) used += (size_t)snprintf(w + used, cap - used, "%s:%d: warning: ", p->origin, line);
    else used += (size_t)snprintf(w + used, cap - used, "%s: warning: ", p->origin);
    if (used >= cap - 2) { w[cap - 2] = '\n'; w[cap - 1] = '\0'; return; }
    va_start(ap, fmt);
    used += (size_t)vsnprintf(w + used, cap - used, fmt, ap);
    va_end(ap);
    if (used >= cap - 2) used = cap - 2;
    w[used] = '\n';
    w[used + 1] = '\0';
}

/* Levenshtein distance for "did you mean" (short strings only). */
static int fa__edit_distance(const char *a, const char *b)
{
    int la = (int)strlen(a), lb = (int)strlen(b), i, j;
    int d[64][64];
    if (la > 63 || lb > 63) return 99;
    for (i = 0; i <= la; i++) d[i][0] = i;
    for (j = 0; j <= lb; j++) d[0][j] = j;
    for (i = 1; i <= la; i++)
        for (j = 1; j <= lb; j++) {
            int c = tolower((unsigned char)a[i - 1]) == tolower((unsigned char)b[j - 1]) ? 0 : 1;
            int m = d[i - 1][j] + 1;
            if (d[i][j - 1] + 1 < m) m = d[i][j - 1] + 1;
            if (d[i - 1][j - 1] + c < m) m = d[i - 1][j - 1] + c;
            d[i][j] = m;
        }
    return d[la][lb];
}

static const char *fa__nearest_section(const char *s)
{
    const char *best = NULL;
    int bd = 99;
    for (int k = 0; k < N_KEYS; k++) {
        int d = fa__edit_distance(s, fa_keys[k].section);
        if (d < bd) { bd = d; best = fa_keys[k].section; }
    }
    return bd <= 3 ? best : NULL;
}

static const fa_key *fa__nearest_key(const char *section, const char *name, int *same_section)
{
    const fa_key *best = NULL;
    int bd = 99;
    for (int k = 0; k < N_KEYS; k++) {
        int d = fa__edit_distance(name, fa_keys[k].name) + (strcmp(section, fa_keys[k].section) ? 2 : 0);
        if (d < bd) { bd = d; best = &fa_keys[k]; }
    }
    *same_section = best && !strcmp(best->section, section);
    return bd <= 4 ? best : NULL;
}

static int fa__section_exists(const char *s)
{
    for (int k = 0; k < N_KEYS; k++)
        if (!strcmp(s, fa_keys[k].section)) return 1;
    return 0;
}

static int fa__find_key(const char *section, const char *name)
{
    for (int k = 0; k < N_KEYS; k++)
        if (!strcmp(section, fa_keys[k].section) && !strcmp(name, fa_keys[k].name)) return k;
    return -1;
}

/* ---------- value parsing ---------- */

static int fa__parse_real(const char *s, double *out)
{
    char *end;
    errno = 0;
    while (isspace((unsigned char)*s)) s++;
    if (!*s) return -1;
    double v = strtod(s, &end);
    if (end == s || errno == ERANGE) return -1;
    while (isspace((unsigned char)*end)) end++;
    if (*end || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

static int fa__parse_list(const char *s, fa_list *out, int allow_rows, char *why, size_t whylen)
{
    int rows = 1, in_row = 0, row_len = -1, cur = 0;
    out->n = 0;
    const char *p = s;
    for (;;) {
        /* a line break (continuation lines, ini.h) ends a matrix row; elsewhere it is a space */
        while (*p == ' ' || *p == '\t' || *p == ',' || (*p == '\n' && !(allow_rows && in_row))) p++;
        if (*p == ';' || *p == '|' || *p == '\n' || *p == '\0') {
            if (*p && !allow_rows) { snprintf(why, whylen, "expected a list of numbers, not a matrix"); return -1; }
            if (in_row || *p) {
                if (row_len >= 0 && cur != row_len) {
                    snprintf(why, whylen, "row %d has %d values, row 1 has %d", rows, cur, row_len);
                    return -1;
                }
                if (cur == 0) { snprintf(why, whylen, "empty row %d", rows); return -1; }
                row_len = cur;
            }
            if (!*p) break;
            rows++;
            cur = 0;
            in_row = 0;
            p++;
            continue;
        }
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(v)) {
            snprintf(why, whylen, "'%.*s' is not a number", (int)strcspn(p, " \t\n,;|"), p);
            return -1;
        }
        if (*end && !strchr(" \t\n,;|", *end)) {
            snprintf(why, whylen, "'%.*s' is not a number", (int)strcspn(p, " \t\n,;|"), p);
            return -1;
        }
        if (out->n >= FA_LIST_MAX) { snprintf(why, whylen, "more than %d values", FA_LIST_MAX); return -1; }
        out->v[out->n++] = v;
        cur++;
        in_row = 1;
        p = end;
    }
    if (out->n == 0) { snprintf(why, whylen, "empty list"); return -1; }
    out->rows = rows;
    return 0;
}

static void fa__key_label(const fa_key *k, char *buf, size_t len)
{
    snprintf(buf, len, "[%s] %s", k->section, k->name);
}

static int fa__check_range(fa_parse_ctx *p, int line, const fa_key *k, double v)
{
    char lab[96];
    fa__key_label(k, lab, sizeof lab);
    if (k->lo_kind == R_GT && !(v > k->lo)) return fa__fail(p, line, "%s must be > %g (got %g)", lab, k->lo, v), -1;
    if (k->lo_kind == R_GE && !(v >= k->lo)) return fa__fail(p, line, "%s must be >= %g (got %g)", lab, k->lo, v), -1;
    if (isfinite(k->hi) && v > k->hi) return fa__fail(p, line, "%s must be <= %g (got %g)", lab, k->hi, v), -1;
    return 0;
}

/* Split "30 deg" / "30deg" (real) or "1 2 3 N*m" (list: the last token) into the number
 * text and the unit (NULL when there is none). */
static const char *fa__split_unit(const char *value, int is_list, char *num, size_t numlen)
{
    size_t n = strlen(value);
    while (n > 0 && isspace((unsigned char)value[n - 1])) n--;
    if (!is_list) {
        char *end;
        const char *s = value;
        while (isspace((unsigned char)*s)) s++;
        strtod(s, &end);
        if (end == s) return NULL;
        const char *u = end;
        while (isspace((unsigned char)*u)) u++;
        if (!*u || (size_t)(u - value) >= n || strchr("+-.0123456789", *u)) return NULL;
        snprintf(num, numlen, "%.*s", (int)(end - value), value);
        return u;
    }
    size_t b = n;
    while (b > 0 && !isspace((unsigned char)value[b - 1]) && !strchr(",;|", value[b - 1])) b--;
    if (b == 0 || b == n) return NULL;
    {
        char *end;
        strtod(value + b, &end);
        if (end != value + b) return NULL;   /* a number (or malformed: the list parser says so) */
        if (strchr("+-.0123456789", value[b])) return NULL;
    }
    snprintf(num, numlen, "%.*s", (int)b, value);
    return value + b;
}

/* The factor from a value's unit to the key's unit, or a message. */
static int fa__unit_factor(const fa_key *k, const char *value, const char *unit_text, double *factor, char *why, size_t whylen)
{
    fa_unit ku, vu;
    char tmp[160], kf[64], vf[64];
    size_t ul = strcspn(unit_text, " \t");
    if (unit_text[ul]) { snprintf(why, whylen, "'%s' is not a unit (join units with * or /, no spaces)", unit_text); return -1; }
    if (!k->unit || fa_unit_parse(k->unit, &ku, tmp, sizeof tmp)) {
        snprintf(why, whylen, "takes no unit (got '%s')", unit_text);
        return -1;
    }
    if (fa_unit_parse(unit_text, &vu, tmp, sizeof tmp)) { snprintf(why, whylen, "%s", tmp); return -1; }
    if (!fa_unit_same_dim(&ku, &vu)) {
        fa_unit_family(&ku, kf, sizeof kf);
        fa_unit_family(&vu, vf, sizeof vf);
        snprintf(why, whylen, "'%s' is %s %s, but the key takes %s %s (%s)", value, strchr("aeiou", vf[0]) ? "an" : "a", vf,
                 strchr("aeiou", kf[0]) ? "an" : "a", kf, k->unit);
        return -1;
    }
    *factor = vu.scale / ku.scale;
    return 0;
}

static int fa__set_value(fa_parse_ctx *p, int ki, const char *value, int line)
{
    const fa_key *k = &fa_keys[ki];
    char *base = (char *)p->cfg + k->off;
    char lab[96], why[256], numbuf[1024];
    const char *unit = NULL;
    double v, factor = 1.0;
    fa__key_label(k, lab, sizeof lab);
    p->had_unit = 0;
    if (k->type == KT_REAL || k->type == KT_LIST || k->type == KT_MATRIX) {
        unit = fa__split_unit(value, k->type != KT_REAL, numbuf, sizeof numbuf);
        if (unit) {
            if (fa__unit_factor(k, value, unit, &factor, why, sizeof why)) {
                if (k->type != KT_REAL && !strncmp(why, "unknown unit", 12))
                    return fa__fail(p, line, "%s: malformed %s: '%s' is neither a number nor a unit", lab,
                                    k->type == KT_MATRIX ? "matrix" : "list", unit);
                return fa__fail(p, line, "%s: %s", lab, why);
            }
            value = numbuf;
            p->had_unit = 1;
        }
    }
    switch (k->type) {
    case KT_REAL:
        if (fa__parse_real(value, &v)) return fa__fail(p, line, "%s: '%s' is not a number", lab, value);
        v *= factor;
        if (fa__check_range(p, line, k, v)) return 0;
        *(double *)base = v;
        break;
    case KT_INT:
    case KT_ULONG: {
        char *end;
        errno = 0;
        while (isspace((unsigned char)*value)) value++;
        /* an integer key may name one more value, stored as 0 ([scheme] type = standard) */
        if (k->type == KT_INT && k->enums && !strcmp(value, k->enums)) { *(int *)base = 0; break; }
        long long iv = strtoll(value, &end, 10);
        while (isspace((unsigned char)*end)) end++;
        if (end == value || *end || errno == ERANGE)
            return fa__fail(p, line, "%s: '%s' is not an integer", lab, value);
        if (k->type == KT_ULONG) {
            if (iv < 0) return fa__fail(p, line, "%s must be >= 0 (got %lld)", lab, iv);
            *(unsigned long *)base = (unsigned long)iv;
        } else {
            if (fa__check_range(p, line, k, (double)iv)) return 0;
            *(int *)base = (int)iv;
        }
        break;
    }
    case KT_BOOL:
        if (!strcmp(value, "true") || !strcmp(value, "yes") || !strcmp(value, "1") || !strcmp(value, "on"))
            *(int *)base = 1;
        else if (!strcmp(value, "false") || !strcmp(value, "no") || !strcmp(value, "0") || !strcmp(value, "off"))
            *(int *)base = 0;
        else return fa__fail(p, line, "%s: '%s' is not a boolean (true/false)", lab, value);
        break;
    case KT_ENUM: {
        const char *e = k->enums;
        int idx = 0;
        size_t vl = strlen(value);
        while (e && *e) {
            size_t l = strcspn(e, "|");
            if (l == vl && !strncmp(e, value, l)) { *(int *)base = idx; return 1; }
            e += l + (e[l] ? 1 : 0);
            idx++;
        }
        return fa__fail(p, line, "%s: '%s' is not one of %s", lab, value, k->enums);
    }
    case KT_STRING:
        if (strlen(value) >= FA_NAME_MAX) return fa__fail(p, line, "%s: value longer than %d characters", lab, FA_NAME_MAX - 1);
        snprintf(base, FA_NAME_MAX, "%s", value);
        break;
    case KT_LIST:
    case KT_MATRIX:
        if (fa__parse_list(value, (fa_list *)base, k->type == KT_MATRIX, why, sizeof why))
            return fa__fail(p, line, "%s: malformed %s: %s", lab, k->type == KT_MATRIX ? "matrix" : "list", why);
        for (int i = 0; i < ((fa_list *)base)->n; i++) ((fa_list *)base)->v[i] *= factor;
        break;
    }
    return 1;
}

/* Copy for a message: non-ASCII and control bytes become '?' and long names are cut, so a binary
 * file yields a readable error. */
static const char *fa__printable(const char *s, char *buf, size_t len)
{
    size_t k = 0;
    for (; s[k] && k + 1 < len; k++) buf[k] = s[k] >= 32 && s[k] < 127 ? s[k] : '?';
    buf[k] = '\0';
    if (s[k] && len > 4) memcpy(buf + len - 4, "...", 4);
    return buf;
}

static int fa__assign(fa_parse_ctx *p, const char *section_raw, const char *name_raw, const char *value, int line)
{
    char sec_buf[48], name_buf[48];
    const char *section = section_raw, *name = name_raw;
    if (!fa__section_exists(section_raw)) section = fa__printable(section_raw, sec_buf, sizeof sec_buf);
    if (fa__find_key(section_raw, name_raw) < 0) name = fa__printable(name_raw, name_buf, sizeof name_buf);
    if (!fa__section_exists(section)) {
        if (p->section_line > 0) line = p->section_line;   /* report at the [section] header */
        const char *near = fa__nearest_section(section);
        if (near) return fa__fail(p, line, "unknown section [%s] (did you mean [%s]?)", section, near);
        return fa__fail(p, line, "unknown section [%s]", section);
    }
    int ki = fa__find_key(section_raw, name_raw);
    if (ki < 0) {
        int same;
        const fa_key *near = fa__nearest_key(section, name, &same);
        if (near && same) return fa__fail(p, line, "unknown key '%s' in [%s] (did you mean '%s'?)", name, section, near->name);
        if (near) return fa__fail(p, line, "unknown key '%s' in [%s] (did you mean '%s' in [%s]?)", name, section,
                                  near->name, near->section);
        return fa__fail(p, line, "unknown key '%s' in [%s]", name, section);
    }
    if (!fa__set_value(p, ki, value, line)) return 0;
    p->cfg->given[ki] = 1;
    p->cfg->line_of[ki] = line;
    p->cfg->unit_given[ki] = (unsigned char)p->had_unit;
    return 1;
}

/* ---------- the INI reader's handlers (src/config/ini.c) ---------- */

static int fa__on_section(void *user, const char *name, int line)
{
    fa_parse_ctx *p = (fa_parse_ctx *)user;
    char buf[48];
    p->section_line = line;
    if (fa__section_exists(name)) return 0;
    name = fa__printable(name, buf, sizeof buf);
    const char *near = fa__nearest_section(name);
    if (near) return !fa__fail(p, line, "unknown section [%s] (did you mean [%s]?)", name, near);
    return !fa__fail(p, line, "unknown section [%s]", name);
}

static int fa__on_entry(void *user, const char *section, const char *name, const char *value, int line)
{
    fa_parse_ctx *p = (fa_parse_ctx *)user;
    int ki = fa__find_key(section, name);
    if (ki >= 0 && fa_keys[ki].type != KT_LIST && fa_keys[ki].type != KT_MATRIX && strchr(value, '\n')) {
        /* continuation lines of a single value: one line of text */
        char *v = strdup(value);
        if (!v) return !fa__fail(p, line, "out of memory");
        for (char *q = v; *q; q++) if (*q == '\n') *q = ' ';
        int ok = fa__assign(p, section, name, v, line);
        free(v);
        return !ok;
    }
    return !fa__assign(p, section, name, value, line);
}

/* ---------- validation ---------- */

static int fa__key_index(const char *section, const char *name)
{
    int k = fa__find_key(section, name);
    return k;
}

static int fa__given(const fa_config *c, const char *section, const char *name)
{
    int k = fa__key_index(section, name);
    return k >= 0 && c->given[k];
}

/* Error about a key: at its line, or (if it came from --set) as --set. */
static int fa__fail_key(fa_parse_ctx *p, const char *section, const char *name, const char *fmt, ...)
{
    va_list ap;
    int k = fa__key_index(section, name);
    int line = k >= 0 ? p->cfg->line_of[k] : 0;
    const char *origin = p->origin;
    if (k >= 0 && p->cfg->given[k] == 2) { origin = "--set"; line = 0; }
    if (p->failed) return -1;
    va_start(ap, fmt);
    fa__diag(p->err, p->errlen, origin, line, fmt, ap);
    va_end(ap);
    p->failed = 1;
    return -1;
}

static int fa__det_sign_ok(const fa_list *m, int n)
{
    /* Gaussian elimination with partial pivoting: non-singular if all pivots are
     * well away from zero relative to the matrix scale. */
    double a[FA_MAX_MASSES][FA_MAX_MASSES], scale = 0.0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) { a[i][j] = m->v[i * n + j]; scale = fmax(scale, fabs(a[i][j])); }
    if (scale == 0.0) return 0;
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++) if (fabs(a[r][c]) > fabs(a[piv][c])) piv = r;
        if (fabs(a[piv][c]) <= 1e-12 * scale) return 0;
        for (int j = 0; j < n; j++) { double t = a[c][j]; a[c][j] = a[piv][j]; a[piv][j] = t; }
        for (int r = c + 1; r < n; r++) {
            double f = a[r][c] / a[c][c];
            for (int j = c; j < n; j++) a[r][j] -= f * a[c][j];
        }
    }
    return 1;
}

/* The outer-loop controller choice ([scheme] type, controller and their keys). */
static int fa__validate_outer(fa_parse_ctx *p, int n)
{
    fa_config *c = p->cfg;
    int ty = c->scheme_type;
    if (ty == FA_SCHEME_STANDARD) {
        if (c->exp_kind == FA_EXP_MOTOR_STEP)
            return fa__fail_key(p, "scheme", "type", "[scheme] type = standard has no inner loop, so a motor_step "
                                "experiment (the inner loop alone) cannot run it");
        if (c->rig_mode == FA_RIG_MODE_INNER)
            return fa__fail_key(p, "rig", "mode", "[rig] mode = inner: the rig would close an inner loop, which "
                                "[scheme] type = standard does not have; use mode = current");
        if (fa__given(c, "scheme", "period") && fabs(c->outer_period - c->inner_period) > 1e-9 * c->inner_period)
            return fa__fail_key(p, "scheme", "period", "[scheme] type = standard commands the current every [inner] "
                                "period (%g s): its period must equal it", c->inner_period);
    }
    if (c->controller == FA_CTRL_POLE_PLACEMENT && ty == 3)
        return fa__fail_key(p, "scheme", "controller", "[scheme] controller = pole_placement is for schemes 1 and 2; "
                            "scheme 3 takes lqr or given (lambda)");
    if (c->controller == FA_CTRL_LQR && ty != 3)
        return fa__fail_key(p, "scheme", "controller", "[scheme] controller = lqr is for scheme 3 (type = 3)");
    if (c->controller == FA_CTRL_POLE_PLACEMENT) {
        int np = 0;
        if (!fa__given(c, "scheme", "poles"))
            return fa__fail_key(p, "scheme", "controller", "[scheme] controller = pole_placement needs poles");
        if (c->pp_poles.n != 2 * c->pp_poles.rows)
            return fa__fail_key(p, "scheme", "poles", "[scheme] poles: each row is 're im' (got %d value%s in %d row%s)",
                                c->pp_poles.n, c->pp_poles.n == 1 ? "" : "s", c->pp_poles.rows, c->pp_poles.rows == 1 ? "" : "s");
        for (int r = 0; r < c->pp_poles.rows; r++) np += c->pp_poles.v[2 * r + 1] != 0.0 ? 2 : 1;
        int want = c->pp_num_deg + 1 + c->pp_den_deg;
        if (np != want)
            return fa__fail_key(p, "scheme", "poles", "[scheme] poles: %d pole%s given, the form (pp_num_deg = %d, "
                                "pp_den_deg = %d) places %d", np, np == 1 ? "" : "s", c->pp_num_deg, c->pp_den_deg, want);
    }
    if (ty == 3 && c->exp_kind == FA_EXP_TIP_TRAJECTORY) {
        if (c->controller == FA_CTRL_GIVEN) {
            if (!fa__given(c, "scheme", "lambda"))
                return fa__fail_key(p, "scheme", "type", "[scheme] type = 3 needs lambda (controller = given) or controller = lqr");
            if (c->lambda.n != 2 * n)
                return fa__fail_key(p, "scheme", "lambda", "[scheme] lambda needs %d values (Λ1 then Λ2), got %d", 2 * n, c->lambda.n);
        } else {
            if (!fa__given(c, "scheme", "lqr_R1"))
                return fa__fail_key(p, "scheme", "controller", "[scheme] controller = lqr needs lqr_R1");
            if (!(c->lqr_R1.n == 2 * n && c->lqr_R1.rows == 1) && !(c->lqr_R1.n == 4 * n * n && c->lqr_R1.rows == 2 * n))
                return fa__fail_key(p, "scheme", "lqr_R1", "[scheme] lqr_R1 must be %d diagonal values or a %d×%d matrix", 2 * n,
                                    2 * n, 2 * n);
        }
    }
    if (fa__given(c, "experiment", "tip_mass")) {
        if (fa__given(c, "experiment", "payload_scale"))
            return fa__fail_key(p, "experiment", "tip_mass", "[experiment] give tip_mass or payload_scale, not both");
        c->payload_scale = c->tip_mass / c->beam_M.v[n * n - 1];
    }
    if (c->motor_disturbance != 0.0 && c->motor_disturbance_time >= c->sim_duration)
        return fa__fail_key(p, "experiment", "motor_disturbance_time",
                            "[experiment] motor_disturbance_time (%g s) is not before the end of the simulation (%g s)",
                            c->motor_disturbance_time, c->sim_duration);
    if (c->tip_disturbance != 0.0 && c->tip_disturbance_time >= c->sim_duration)
        return fa__fail_key(p, "experiment", "tip_disturbance_time",
                            "[experiment] tip_disturbance_time (%g s) is not before the end of the simulation (%g s)",
                            c->tip_disturbance_time, c->sim_duration);
    return 0;
}

/* A warning at the line of section.key (as --set when it came from there). */
static void fa__warn_key(fa_parse_ctx *p, const char *section, const char *name, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    int k = fa__key_index(section, name), line = k >= 0 ? p->cfg->line_of[k] : 0;
    const char *origin = p->origin;
    if (k >= 0 && p->cfg->given[k] == 2) { p->origin = "--set"; line = 0; }
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    fa__warn(p, line, "%s", msg);
    p->origin = origin;
}

/* Copy a beam into the config's [beam] M, A, B (and the coupling when cpl is given). */
static void fa__store_beam(fa_config *c, const fa_beam *b, const fa_coupling *cpl)
{
    int n = b->n;
    c->beam_M.n = c->beam_A.n = n * n;
    c->beam_M.rows = c->beam_A.rows = n;
    c->beam_B.n = n;
    c->beam_B.rows = 1;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            c->beam_M.v[i * n + j] = b->M[i][j];
            c->beam_A.v[i * n + j] = b->A[i][j];
        }
        c->beam_B.v[i] = b->B[i];
    }
    if (cpl) {
        c->coupling_H.n = n;
        c->coupling_H.rows = 1;
        for (int i = 0; i < n; i++) c->coupling_H.v[i] = cpl->H[i];
        c->coupling_h = cpl->h;
    }
}

/* [beam] model: build ℳ, 𝒜, ℬ (and for the cantilever ℋ, h) from the physical data or an
 * imported model (src/model/beam_build.c). */
static int fa__build_beam(fa_parse_ctx *p)
{
    fa_config *c = p->cfg;
    static const char *const per_model[][6] = {
        {"M", "A", "B", NULL},
        {"EI", "length", "hub_radius", "positions", "masses", NULL},
        {"num", "den", NULL},
        {"ss_A", "ss_B", "ss_C", NULL},
    };
    static const char *const model_name[] = {"matrix", "lumped_cantilever", "transfer_function", "state_space"};
    char why[256];
    fa_beam b;
    memset(&b, 0, sizeof b);
    /* a key of another model is a mistake (and would be ignored) */
    for (int m = 0; m < 4; m++) {
        if (m == c->beam_model) continue;
        for (int k = 0; per_model[m][k]; k++)
            if (fa__given(c, "beam", per_model[m][k]))
                return fa__fail_key(p, "beam", per_model[m][k], "[beam] %s belongs to model = %s, but model = %s",
                                    per_model[m][k], model_name[m], model_name[c->beam_model]);
    }
    for (int k = 0; per_model[c->beam_model][k]; k++) {
        const char *key = per_model[c->beam_model][k];
        if (!strcmp(key, "hub_radius") || !strcmp(key, "positions")) continue;
        if (!fa__given(c, "beam", key))
            return fa__fail(p, p->line, "missing required key '%s' in [beam] (model = %s)", key, model_name[c->beam_model]), -1;
    }
    if (c->beam_model == FA_BEAM_MATRIX) return 0;
    if (c->beam_model == FA_BEAM_LUMPED_CANTILEVER) {
        fa_cantilever cl;
        fa_coupling cpl;
        int n = c->beam_masses.n;
        if (fa__given(c, "coupling", "H") || fa__given(c, "coupling", "h"))
            return fa__fail_key(p, "coupling", fa__given(c, "coupling", "H") ? "H" : "h",
                                "[coupling] H and h follow from [beam] model = lumped_cantilever (the hub torque from the "
                                "same stiffness); remove them");
        if (n < 1 || n > FA_MAX_MASSES || c->beam_masses.rows != 1)
            return fa__fail_key(p, "beam", "masses", "[beam] masses has %d values; 1 to %d masses are supported", n, FA_MAX_MASSES);
        memset(&cl, 0, sizeof cl);
        cl.EI = c->beam_EI;
        cl.length = c->beam_length;
        cl.hub_radius = c->beam_hub_radius;
        cl.n = n;
        if (fa__given(c, "beam", "positions") && c->beam_positions.n != n)
            return fa__fail_key(p, "beam", "positions", "[beam] positions needs %d value%s (one per mass), got %d", n,
                                n > 1 ? "s" : "", c->beam_positions.n);
        for (int i = 0; i < n; i++) {
            cl.m[i] = c->beam_masses.v[i];
            cl.x[i] = fa__given(c, "beam", "positions") ? c->beam_positions.v[i] : c->beam_length * (i + 1) / n;
        }
        if (fa_beam_lumped_cantilever(&cl, &b, &cpl, why, sizeof why))
            return fa__fail_key(p, "beam", strstr(why, "mass ") ? "masses" : strstr(why, "position") ? "positions" : "EI",
                                "[beam] %s", why);
        fa__store_beam(c, &b, &cpl);
        return 0;
    }
    {
        fa_poly num[FA_MAX_MASSES], den;
        int n;
        const char *at = c->beam_model == FA_BEAM_STATE_SPACE ? "ss_A" : "num";
        if (c->beam_model == FA_BEAM_TRANSFER_FUNCTION) {
            int w = c->beam_num.n / c->beam_num.rows;
            n = c->beam_num.rows;
            if (n > FA_MAX_MASSES)
                return fa__fail_key(p, "beam", "num", "[beam] num has %d rows; 1 to %d masses are supported", n, FA_MAX_MASSES);
            if (c->beam_den.n > FA_POLY_MAX + 1 || w > FA_POLY_MAX + 1)
                return fa__fail_key(p, "beam", "den", "[beam] den and num are limited to degree %d", FA_POLY_MAX);
            den = fa_poly_const(0.0);
            den.deg = c->beam_den.n - 1;
            for (int k = 0; k < c->beam_den.n; k++) den.c[den.deg - k] = c->beam_den.v[k];
            for (int i = 0; i < n; i++) {
                num[i] = fa_poly_const(0.0);
                num[i].deg = w - 1;
                for (int k = 0; k < w; k++) num[i].c[w - 1 - k] = c->beam_num.v[i * w + k];
                fa_poly_trim(&num[i], 0.0);
            }
            fa_poly_trim(&den, 0.0);
            if (den.c[den.deg] == 0.0) return fa__fail_key(p, "beam", "den", "[beam] den is zero");
        } else {
            int ns = c->beam_ss_B.n;
            n = c->beam_ss_C.rows;
            if (c->beam_ss_A.rows != ns || c->beam_ss_A.n != ns * ns)
                return fa__fail_key(p, "beam", "ss_A", "[beam] ss_A must be %d×%d (as many states as ss_B has values)", ns, ns);
            if (c->beam_ss_C.n != n * ns)
                return fa__fail_key(p, "beam", "ss_C", "[beam] ss_C must have %d columns (one per state)", ns);
            if (ns != 2 * n || n > FA_MAX_MASSES)
                return fa__fail_key(p, "beam", "ss_C", "[beam] ss_C has %d rows (masses) for %d states; a beam of n masses "
                                    "(1..%d) has 2n states", n, ns, FA_MAX_MASSES);
            if (fa_ss_to_tf(ns, n, c->beam_ss_A.v, c->beam_ss_B.v, c->beam_ss_C.v, num, &den, why, sizeof why))
                return fa__fail_key(p, "beam", "ss_A", "[beam] %s", why);
        }
        if (fa_beam_from_tf(n, num, &den, &b, why, sizeof why)) return fa__fail_key(p, "beam", at, "[beam] %s", why);
        if (b.tip_damping != 0.0) {
            if (fa__given(c, "beam", "tip_damping"))
                return fa__fail_key(p, "beam", "tip_damping", "[beam] tip_damping given, but the denominator already "
                                    "has the damping term (%g 1/s)", b.tip_damping);
            c->tip_damping = b.tip_damping;
        }
        fa__store_beam(c, &b, NULL);
    }
    return 0;
}

/* [inner] design: a(z), b(z) from the motor (src/design/inner_design.c) replace a, b */
static int fa__design_inner(fa_parse_ctx *p)
{
    fa_config *c = p->cfg;
    /* the Coulomb compensation current comes on top of a(z) e: design within what is left */
    double i_lim = fmin(c->inner_current_limit, c->motor_current_limit) -
                   fmax(c->inner_coulomb_comp_pos, c->inner_coulomb_comp_neg);
    fa_inner_plant pl = {c->motor_K, c->motor_J, c->motor_V, c->inner_period, c->inner_delay, i_lim};
    if (!(i_lim > 0.0))
        return fa__fail_key(p, "inner", "design", "[inner] design: the Coulomb compensation (%g A) leaves no current "
                            "within the limit (%g A)", fmax(c->inner_coulomb_comp_pos, c->inner_coulomb_comp_neg),
                            fmin(c->inner_current_limit, c->motor_current_limit));
    fa_inner_design_opts o = {c->inner_design - 1, c->inner_design_step, c->inner_max_overshoot, c->inner_settling_target};
    fa_inner_design_result *r = malloc(sizeof *r);
    char why[256];
    if (!r) return fa__fail_key(p, "inner", "design", "[inner] design: out of memory");
    if (fa_inner_design(&pl, &o, r, why, sizeof why)) {
        free(r);
        return fa__fail_key(p, "inner", "design", "[inner] design: %s", why);
    }
    c->inner_a.n = c->inner_a_den.n = c->inner_b.n = c->inner_b_den.n = 2;
    c->inner_a.rows = c->inner_a_den.rows = c->inner_b.rows = c->inner_b_den.rows = 1;
    for (int k = 0; k < 2; k++) {
        c->inner_a.v[k] = r->ctrl.an[k];
        c->inner_a_den.v[k] = r->ctrl.n_ad > k ? r->ctrl.ad[k] : 0.0;
        c->inner_b.v[k] = r->ctrl.bn[k];
        c->inner_b_den.v[k] = r->ctrl.n_bd > k ? r->ctrl.bd[k] : 0.0;
    }
    c->inner_design_met = r->met;
    snprintf(c->inner_design_note, sizeof c->inner_design_note, "%s", r->note);
    free(r);
    return 0;
}

int fa_config_inner_figures(const fa_config *c, double step, fa_inner_step_figures *f)
{
    fa_inner_plant pl = {c->motor_K, c->motor_J, c->motor_V, c->inner_period, c->inner_delay,
                         fmin(c->inner_current_limit, c->motor_current_limit)};
    fa_inner_ctrl ic;
    memset(&ic, 0, sizeof ic);
    ic.n_an = c->inner_a.n; ic.n_ad = c->inner_a_den.n; ic.n_bn = c->inner_b.n; ic.n_bd = c->inner_b_den.n;
    for (int k = 0; k < 3; k++) {
        ic.an[k] = c->inner_a.v[k]; ic.ad[k] = c->inner_a_den.v[k];
        ic.bn[k] = c->inner_b.v[k]; ic.bd[k] = c->inner_b_den.v[k];
    }
    return fa_inner_step_eval(&pl, &ic, step, 0.0, f);
}

/* The model's numbers within what the design's double-precision polynomial algebra carries:
 * products of the entries (characteristic polynomials up to degree 2n) must neither
 * overflow nor underflow. */
#define FA__SCALE_MAX 1e12
static int fa__check_scale(fa_parse_ctx *p, const char *section, const char *key, const fa_list *l)
{
    if (!fa__given(p->cfg, section, key)) return 0;
    for (int k = 0; k < l->n; k++) {
        double a = fabs(l->v[k]);
        if (a != 0.0 && (a > FA__SCALE_MAX || a < 1.0 / FA__SCALE_MAX))
            return fa__fail_key(p, section, key, "[%s] %s: entry %d (%g) is outside the supported magnitudes %g..%g (rescale "
                                "the model units)", section, key, k + 1, l->v[k], 1.0 / FA__SCALE_MAX, FA__SCALE_MAX);
    }
    return 0;
}

/* Samples of the run and the size of what it writes, before anything runs. */
static int fa__validate_size(fa_parse_ctx *p)
{
    const fa_config *c = p->cfg;
    double samples = floor(c->sim_duration / c->inner_period + 0.5) + 1.0;
    if (!(samples <= (double)FA_MAX_SAMPLES))
        return fa__fail_key(p, "sim", "duration", "[sim] duration (%g s) at [inner] period %g s is %.0f samples; at most %ld",
                            c->sim_duration, c->inner_period, samples, FA_MAX_SAMPLES);
    if (c->write_trace) {
        /* every column at its widest: t (%.6f), 13 + n reals (%.17g), outer_update, and the
         * rig's rig_time_us and seq */
        int n = c->beam_B.n;
        double rows = floor((samples - 1.0) / c->trace_decimate) + 1.0;
        double row_bytes = 16.0 + (13.0 + n) * 25.0 + 2.0 + (c->target == FA_TARGET_RIG ? 22.0 : 0.0);
        double bytes = rows * row_bytes;
        if (bytes > c->max_trace_bytes)
            return fa__fail_key(p, "sim", "duration", "[sim] duration (%g s): trace.csv could take %.4g bytes (%.0f rows of up to "
                                "%.0f bytes), above [output] max_trace_bytes = %.10g; raise it, write every k-th sample "
                                "([output] decimate) or set [output] trace = false", c->sim_duration, bytes, rows, row_bytes,
                                c->max_trace_bytes);
    }
    return 0;
}

/* Values given without a unit that are very likely in another unit: a warning at their line. */
static void fa__check_plausible(fa_parse_ctx *p)
{
    static const struct {
        const char *section, *name;
        double above;       /* |value| above this (in the key's unit) is suspicious */
        const char *what;   /* why, printf'd with the value */
    } rules[] = {
        {"trajectory", "max_deflection", 1.0, "a deflection of %s is not a beam"},
        {"beam", "max_deflection", 1.0, "a deflection of %s is not a beam"},
        {"rig", "max_deflection", 1.0, "a deflection of %s is not a beam"},
        {"experiment", "step_amplitude", 2.0 * M_PI, "a step of %s is more than a turn"},
        {"experiment", "motor_disturbance", 1.0, "a disturbance of %s"},
        {"experiment", "tip_disturbance", 1.0, "a disturbance of %s"},
        {"inner", "sign_limit", 0.1, "a sign limit of %s per sample"},
        {"sensors", "tip_noise_std", 0.1, "a noise of %s"},
        {"rig", "max_motor_angle", 4.0 * M_PI, "%s is more than two turns"},
        {"trajectory", "acceleration", 1000.0, "%s is a violent move for a flexible arm"},
        {"motor", "current_limit", 100.0, "%s is a large amplifier for a flexible arm"},
        {"trajectory", "t0", 100.0, "the move starts after %s"},
        {"sim", "duration", 300.0, "%s of simulated time"},
    };
    fa_config *c = p->cfg;
    char sugg[96], shown[64], what[160];
    for (size_t r = 0; r < sizeof rules / sizeof rules[0]; r++) {
        int k = fa__find_key(rules[r].section, rules[r].name);
        if (k < 0 || !c->given[k] || c->unit_given[k] || fa_keys[k].type != KT_REAL) continue;
        double v = *(const double *)((const char *)c + fa_keys[k].off);
        const char *u = fa_keys[k].unit;
        int angle = !strncmp(u, "rad", 3);
        if (!(fabs(v) > rules[r].above)) continue;
        if (angle) snprintf(shown, sizeof shown, "%g %s (%.0f deg%s)", v, u, v * 180.0 / M_PI, u + 3);
        else snprintf(shown, sizeof shown, "%g %s", v, u);
        snprintf(what, sizeof what, rules[r].what, shown);
        if (angle) snprintf(sugg, sizeof sugg, "%g m%s or %g deg%s", v, u, v, u + 3);
        else snprintf(sugg, sizeof sugg, "%g m%s", v, u);
        fa__warn_key(p, rules[r].section, rules[r].name, "[%s] %s = %g is in %s: %s; write the unit if you meant another (%s)",
                     rules[r].section, rules[r].name, v, u, what, sugg);
    }
    /* the move: start and end in rad */
    {
        int ks = fa__find_key("trajectory", "start"), ke = fa__find_key("trajectory", "end");
        int bare = (c->given[ks] && !c->unit_given[ks]) || (c->given[ke] && !c->unit_given[ke]);
        double turns = fabs(c->traj_end - c->traj_start) / (2.0 * M_PI);
        if (bare && turns > 1.0 && c->exp_kind == FA_EXP_TIP_TRAJECTORY) {
            const char *key = c->given[ke] && !c->unit_given[ke] ? "end" : "start";
            double v = key[0] == 'e' ? c->traj_end : c->traj_start;
            fa__warn_key(p, "trajectory", key, "[trajectory] %s = %g is in rad: a %.1f-turn move (%g -> %g rad); write the unit "
                         "if you meant another (%g deg, %g mrad)", key, v, turns, c->traj_start, c->traj_end, v, v);
        }
    }
}

/* The rig sends a SAMPLE every inner period (29 + 4 (n - 1) body bytes, 4 header, COBS 1,
 * CRC 3, delimiter 1); at 10 bits a byte it must take at most 90 % of the line. */
double fa_config_rig_min_baud(const fa_config *c)
{
    double bytes = 4.0 + 29.0 + 4.0 * (fa_config_n_masses(c) - 1) + 1.0 + 3.0 + 1.0;
    return 10.0 * bytes / (0.9 * c->inner_period);
}

static const char *fa__baud_message(const fa_config *c)
{
    static char msg[256];
    int n = fa_config_n_masses(c);
    snprintf(msg, sizeof msg,
             "[rig] baud = %d bit/s cannot carry a %d-byte SAMPLE every %g ms (%d mass%s): that needs %.0f bit/s "
             "(10 bits a byte, at most 90 %% of the line)",
             c->rig_baud, 38 + 4 * (n - 1), 1e3 * c->inner_period, n, n > 1 ? "es" : "", fa_config_rig_min_baud(c));
    return msg;
}

int fa_config_check_rig_baud(const fa_config *c, char *err, size_t errlen)
{
    if (fa_config_rig_min_baud(c) <= (double)c->rig_baud) return 0;
    return fa_config_error_at(c, "rig", "baud", err, errlen, "%s", fa__baud_message(c));
}

static int fa__validate(fa_parse_ctx *p)
{
    fa_config *c = p->cfg;
    int n;
    static const char *const req[][2] = {{"motor", "K"}, {"motor", "J"}, {"motor", "current_limit"},
                                         {"inner", "a"}, {"inner", "b"}};
    if (fa__build_beam(p)) return -1;
    for (size_t r = 0; r < sizeof req / sizeof req[0]; r++)
        if (!fa__given(c, req[r][0], req[r][1]) &&
            !((c->inner_design || c->scheme_type == FA_SCHEME_STANDARD) && !strcmp(req[r][0], "inner")))
            return fa__fail(p, p->line, "missing required key '%s' in [%s]", req[r][1], req[r][0]), -1;

    n = c->beam_B.n;
    if (n < 1 || n > FA_MAX_MASSES)
        return fa__fail_key(p, "beam", "B", "[beam] B has %d values; 1 to %d masses are supported", n, FA_MAX_MASSES);
    if (c->beam_M.n != n * n || c->beam_M.rows != n)
        return fa__fail_key(p, "beam", "M", "[beam] M must be %d×%d for %d mass%s (got %d value%s in %d row%s)", n, n, n,
                            n > 1 ? "es" : "", c->beam_M.n, c->beam_M.n == 1 ? "" : "s", c->beam_M.rows,
                            c->beam_M.rows == 1 ? "" : "s");
    if (c->beam_A.n != n * n || c->beam_A.rows != n)
        return fa__fail_key(p, "beam", "A", "[beam] A must be %d×%d for %d mass%s (got %d value%s in %d row%s)", n, n, n,
                            n > 1 ? "es" : "", c->beam_A.n, c->beam_A.n == 1 ? "" : "s", c->beam_A.rows,
                            c->beam_A.rows == 1 ? "" : "s");
    for (int i = 0; i < n; i++)
        if (!(c->beam_M.v[i * n + i] > 0.0))
            return fa__fail_key(p, "beam", "M", "[beam] M: mass %d must be > 0 (got %g)", i + 1, c->beam_M.v[i * n + i]);
    if (fa__check_scale(p, "beam", "M", &c->beam_M) || fa__check_scale(p, "beam", "A", &c->beam_A) ||
        fa__check_scale(p, "beam", "B", &c->beam_B) || fa__check_scale(p, "coupling", "H", &c->coupling_H))
        return -1;
    if (!fa__det_sign_ok(&c->beam_M, n)) return fa__fail_key(p, "beam", "M", "[beam] M is singular");
    if (c->beam_modal_damping.n > n)
        return fa__fail_key(p, "beam", "modal_damping", "[beam] modal_damping has %d values for %d mode%s",
                            c->beam_modal_damping.n, n, n > 1 ? "s" : "");
    for (int k = 0; k < c->beam_modal_damping.n; k++)
        if (!(c->beam_modal_damping.v[k] >= 0.0 && c->beam_modal_damping.v[k] < 1.0))
            return fa__fail_key(p, "beam", "modal_damping", "[beam] modal_damping: ratio %d must be in [0, 1) (got %g)", k + 1,
                                c->beam_modal_damping.v[k]);
    if (!fa__det_sign_ok(&c->beam_A, n)) return fa__fail_key(p, "beam", "A", "[beam] A is singular (the beam has no static stiffness)");

    if (fa__given(c, "coupling", "H")) {
        if (c->coupling_H.n != n)
            return fa__fail_key(p, "coupling", "H", "[coupling] H needs %d value%s (one per mass), got %d", n, n > 1 ? "s" : "",
                                c->coupling_H.n);
    } else if (c->beam_model != FA_BEAM_LUMPED_CANTILEVER) {
        c->coupling_H.n = n; c->coupling_H.rows = 1;
        for (int i = 0; i < n; i++) c->coupling_H.v[i] = 0.0;
    }
    {
        int zero = c->coupling_h == 0.0;
        for (int i = 0; i < n; i++) zero = zero && c->coupling_H.v[i] == 0.0;
        if (zero)
            fa__warn_key(p, "beam", c->beam_model == FA_BEAM_MATRIX ? "B" : "model",
                         "[coupling] H and h are zero: the beam puts no torque on the motor (C_t = 0, eq. 15); give "
                         "them, or describe the beam with [beam] model = lumped_cantilever, which computes them");
    }
    if (!fa__given(c, "friction", "coulomb_pos")) c->coulomb_pos = c->coulomb;
    if (!fa__given(c, "friction", "coulomb_neg")) c->coulomb_neg = c->coulomb;

    /* inner loop */
    if (c->inner_a.n > 3 || c->inner_b.n > 3 || c->inner_a_den.n > 3 || c->inner_b_den.n > 3)
        return fa__fail_key(p, "inner", c->inner_a.n > 3 ? "a" : c->inner_b.n > 3 ? "b" : c->inner_a_den.n > 3 ? "a_den" : "b_den",
                            "[inner] a(z) and b(z) are limited to second order (3 coefficients)");
    if (c->inner_a_den.v[0] == 0.0) return fa__fail_key(p, "inner", "a_den", "[inner] a_den must start with a non-zero coefficient");
    if (c->inner_b_den.v[0] == 0.0) return fa__fail_key(p, "inner", "b_den", "[inner] b_den must start with a non-zero coefficient");
    if (!fa__given(c, "inner", "coulomb_comp_pos")) c->inner_coulomb_comp_pos = c->inner_coulomb_comp;
    if (!fa__given(c, "inner", "coulomb_comp_neg")) c->inner_coulomb_comp_neg = c->inner_coulomb_comp;
    if (!fa__given(c, "inner", "current_limit")) c->inner_current_limit = c->motor_current_limit;
    if (!fa__given(c, "rig", "max_current")) c->rig_max_current = c->motor_current_limit;
    if ((c->target == FA_TARGET_RIG || fa__given(c, "rig", "baud")) && fa_config_rig_min_baud(c) > (double)c->rig_baud)
        return fa__fail_key(p, "rig", "baud", "%s", fa__baud_message(c));
    if (!fa__given(c, "rig", "max_deflection")) c->rig_max_deflection = c->beam_max_deflection;
    if (!fa__given(c, "rig", "sample_timeout_periods")) {
        double periods = ceil(c->rig_watchdog / c->inner_period - 1e-9);   /* watchdog <= 60 s, period >= 10 us */
        c->rig_sample_timeout_periods = periods < 5 ? 5 : periods > 100000 ? 100000 : (int)periods;
    }
    if (fa__given(c, "inner", "H")) {
        if (c->inner_H.n != n)
            return fa__fail_key(p, "inner", "H", "[inner] H needs %d value%s (one per mass), got %d", n, n > 1 ? "s" : "", c->inner_H.n);
    } else c->inner_H = c->coupling_H;
    if (!fa__given(c, "inner", "h")) c->inner_h = c->coupling_h;
    if (c->inner_design && fa__design_inner(p)) return -1;

    /* outer loop */
    if (!fa__given(c, "scheme", "period")) c->outer_period = c->inner_period;
    {
        double ratio = c->outer_period / c->inner_period;
        if (fabs(ratio - floor(ratio + 0.5)) > 1e-9 * ratio || ratio < 0.5)
            return fa__fail_key(p, "scheme", "period", "[scheme] period (%g s) must be an integer multiple of [inner] period (%g s)",
                                c->outer_period, c->inner_period);
        if (ratio > FA_MAX_PERIOD_RATIO + 0.5)
            return fa__fail_key(p, "scheme", "period", "[scheme] period (%g s) is %.0f inner periods; at most %d", c->outer_period,
                                ratio, FA_MAX_PERIOD_RATIO);
    }
    if (fa__validate_size(p)) return -1;
    if (fa__given(c, "scheme", "R_num")) {
        if (c->scheme_R_den.v[0] == 0.0)
            return fa__fail_key(p, "scheme", "R_den", "[scheme] R_den must start with a non-zero coefficient");
        if (c->scheme_R_num.n > 17 || c->scheme_R_den.n > 17)
            return fa__fail_key(p, "scheme", "R_num", "[scheme] R(z) is limited to order 16");
    } else if (fa__given(c, "scheme", "R_den")) {
        return fa__fail_key(p, "scheme", "R_den", "[scheme] R_den given without R_num");
    }
    if (fa__validate_outer(p, n)) return -1;
    if (!(c->pid_out_min < c->pid_out_max))
        return fa__fail_key(p, "scheme", "out_max", "[scheme] out_max (%g) must be > out_min (%g)", c->pid_out_max, c->pid_out_min);
    if (c->ff_kind == FA_FF_EXPLICIT) {
        if (!fa__given(c, "scheme", "ff_coeffs"))
            return fa__fail_key(p, "scheme", "feedforward", "[scheme] feedforward = explicit needs ff_coeffs");
        if (c->ff_coeffs.n > 5)
            return fa__fail_key(p, "scheme", "ff_coeffs", "[scheme] ff_coeffs has %d values; at most 5 (θ..θ'''')", c->ff_coeffs.n);
    }

    /* trajectory */
    if (c->exp_kind == FA_EXP_TIP_TRAJECTORY && c->traj_kind != FA_TRAJ_STEP) {
        int ga = fa__given(c, "trajectory", "acceleration"), gd = fa__given(c, "trajectory", "max_deflection");
        if (c->traj_sizing == FA_SIZING_CLOSED_LOOP) {
            if (ga || fa__given(c, "trajectory", "acc_dd"))
                return fa__fail_key(p, "trajectory", ga ? "acceleration" : "acc_dd",
                                    "[trajectory] sizing = closed_loop sizes the move itself; remove %s",
                                    ga ? "acceleration" : "acc_dd");
            gd = 1;   /* the limit defaults to [beam] max_deflection */
        }
        if (ga && gd)
            return fa__fail_key(p, "trajectory", "max_deflection",
                                "[trajectory] give acceleration or max_deflection, not both");
        if (!ga && !gd && c->traj_end != c->traj_start)
            return fa__fail(p, p->line, "missing required key 'acceleration' (or 'max_deflection') in [trajectory]"), -1;
        if (c->traj_kind == FA_TRAJ_QUASI_PARABOLIC && !fa__given(c, "trajectory", "acc_dd") && !gd)
            return fa__fail(p, p->line, "missing required key 'acc_dd' (or 'max_deflection') in [trajectory] (type = quasi_parabolic)"), -1;
    }
    if (c->traj_shaper != 0) {
        if (c->exp_kind != FA_EXP_TIP_TRAJECTORY)
            return fa__fail_key(p, "trajectory", "shaper", "[trajectory] shaper shapes the tip trajectory; a motor_step "
                                "experiment has none");
        if (c->ff_kind != FA_FF_NONE && c->ff_kind != FA_FF_EXPLICIT)
            return fa__fail_key(p, "trajectory", "shaper", "[trajectory] shaper replaces the inverse-dynamics feedforward: "
                                "give [scheme] feedforward = explicit (ff_coeffs = 1: the motor follows the shaped "
                                "reference) or none");
        if (c->scheme_type == 3)
            return fa__fail_key(p, "trajectory", "shaper", "[trajectory] shaper: scheme 3 takes its mass references from "
                                "the designed feedforward; use scheme 1, 2 or standard");
    }
    fa__check_plausible(p);
    if (c->exp_kind == FA_EXP_MOTOR_STEP && c->step_time >= c->sim_duration)
        return fa__fail_key(p, "experiment", "step_time", "[experiment] step_time (%g s) is not before the end of the simulation (%g s)",
                            c->step_time, c->sim_duration);
    return 0;
}

/* ---------- entry points ---------- */

static void fa__config_name(const char *path, char *name, size_t len)
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    snprintf(name, len, "%s", b);
    char *dot = strrchr(name, '.');
    if (dot && !strcmp(dot, ".ini")) *dot = '\0';
}

/* The file's path and the config name it gives (the default output directory out/<name>):
 * whole, and one directory below out/. */
static int fa__load_names(fa_config *cfg, const char *path, char *err, size_t errlen)
{
    if (strlen(path) >= sizeof cfg->path) {
        snprintf(err, errlen, "%.64s...: error: config path longer than %d characters", path, FA_PATH_MAX - 1);
        return 2;
    }
    snprintf(cfg->path, sizeof cfg->path, "%s", path);
    fa__config_name(path, cfg->name, sizeof cfg->name);
    if (!cfg->name[0] || !strcmp(cfg->name, ".") || !strcmp(cfg->name, "..") || strchr(cfg->name, '\\')) {
        char shown[64];
        snprintf(err, errlen, "%s: error: the config's name '%s' (its file name without .ini) cannot name an output "
                 "directory; rename the file", path, fa_ini_escape(cfg->name, shown, sizeof shown));
        return 2;
    }
    return 0;
}

/* The file, through the INI reader (src/config/ini.c) and the key table. */
static int fa__load_file(fa_parse_ctx *p, const char *path)
{
    p->origin = path;
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(p->err, p->errlen, "%s: error: cannot read config: %s", path, strerror(errno));
        return 2;
    }
    fa_ini_handler h = {p, fa__on_section, fa__on_entry, &p->line};
    int r = fa_ini_parse(f, path, &h, p->err, p->errlen);
    fclose(f);
    return p->failed || r ? 2 : 0;
}

/* --set section.key=value overrides, after the file (errors name --set). */
static int fa__apply_sets(fa_parse_ctx *p, const char *const *sets, int n_sets)
{
    for (int i = 0; i < n_sets; i++) {
        const char *s = sets[i];
        const char *dot = strchr(s, '.'), *eq = strchr(s, '=');
        char sec[64], key[64];
        fa_parse_ctx q = *p;
        q.origin = "--set";
        q.line = 0;
        q.section_line = 0;
        if (!dot || !eq || dot > eq || dot == s || eq == dot + 1 || (size_t)(dot - s) >= sizeof sec ||
            (size_t)(eq - dot - 1) >= sizeof key) {
            char shown[256];
            snprintf(p->err, p->errlen, "--set: error: '%s' is not section.key=value", fa_ini_escape(s, shown, sizeof shown));
            return 2;
        }
        snprintf(sec, sizeof sec, "%.*s", (int)(dot - s), s);
        snprintf(key, sizeof key, "%.*s", (int)(eq - dot - 1), dot + 1);
        if (!fa__assign(&q, sec, key, eq + 1, 0)) return 2;
        int ki = fa__find_key(sec, key);
        if (ki >= 0) p->cfg->given[ki] = 2;   /* 2: from --set (errors then name --set) */
    }
    return 0;
}

int fa_config_load(fa_config *cfg, const char *path, const char *const *sets, int n_sets, char *err, size_t errlen)
{
    fa_parse_ctx p;
    memset(cfg, 0, sizeof *cfg);
    memset(&p, 0, sizeof p);
    p.cfg = cfg;
    p.err = err;
    p.errlen = errlen;
    if (errlen) err[0] = '\0';
    if (fa__load_names(cfg, path, err, errlen)) return 2;
    /* defaults through the same parser */
    p.origin = "(defaults)";
    for (int k = 0; k < N_KEYS; k++)
        if (fa_keys[k].def && !fa__set_value(&p, k, fa_keys[k].def, 0)) return 2;
    if (fa__load_file(&p, path)) return 2;
    int last_line = p.line;
    if (fa__apply_sets(&p, sets, n_sets)) return 2;
    p.line = last_line;
    p.origin = path;
    if (fa__validate(&p)) return 2;
    if (p.failed) return 2;
    return 0;
}

long fa_config_samples(const fa_config *c)
{
    double s = floor(c->sim_duration / c->inner_period + 0.5) + 1.0;
    if (!(s >= 1.0 && s <= (double)FA_MAX_SAMPLES)) return -1;
    return (long)s;
}

void fa_config_arm(const fa_config *c, fa_arm *arm)
{
    int n = c->beam_B.n;
    memset(arm, 0, sizeof *arm);
    arm->beam.n = n;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            arm->beam.M[i][j] = c->beam_M.v[i * n + j];
            arm->beam.A[i][j] = c->beam_A.v[i * n + j];
        }
        arm->beam.B[i] = c->beam_B.v[i];
        arm->coupling.H[i] = c->coupling_H.v[i];
    }
    arm->beam.tip_damping = c->tip_damping;
    arm->beam.n_modal_zeta = c->beam_modal_damping.n;
    for (int k = 0; k < c->beam_modal_damping.n && k < FA_MAX_MASSES; k++) arm->beam.modal_zeta[k] = c->beam_modal_damping.v[k];
    arm->coupling.h = c->coupling_h;
    arm->motor.K = c->motor_K;
    arm->motor.J = c->motor_J;
    arm->motor.V = c->motor_V;
    arm->motor.i_max = c->motor_current_limit;
    arm->friction.coulomb_pos = c->coulomb_pos;
    arm->friction.coulomb_neg = c->coulomb_neg;
    arm->friction.viscous = c->friction_viscous;
    arm->friction.stiction_window = c->stiction_window;
}

/* ---------- documentation from the table ---------- */

static void fa__range_text(const fa_key *k, char *buf, size_t len)
{
    if (k->type == KT_ENUM) { snprintf(buf, len, "%s", k->enums); return; }
    if (k->type == KT_BOOL) { snprintf(buf, len, "true|false"); return; }
    if (k->type == KT_STRING) { snprintf(buf, len, "text"); return; }
    if (k->type == KT_MATRIX && !strcmp(k->name, "poles")) { snprintf(buf, len, "rows `re im`"); return; }
    if (k->type == KT_MATRIX && !strcmp(k->name, "lqr_R1")) { snprintf(buf, len, "2n values or 2n×2n matrix"); return; }
    if (k->type == KT_LIST || k->type == KT_MATRIX) { snprintf(buf, len, k->type == KT_MATRIX ? "n×n matrix" : "list"); return; }
    if (k->lo_kind == R_ANY && !isfinite(k->hi)) { snprintf(buf, len, "any"); return; }
    char lo[32] = "", hi[32] = "";
    if (k->lo_kind == R_GT) snprintf(lo, sizeof lo, "> %g", k->lo);
    if (k->lo_kind == R_GE) snprintf(lo, sizeof lo, "≥ %g", k->lo);
    if (isfinite(k->hi)) snprintf(hi, sizeof hi, "≤ %g", k->hi);
    snprintf(buf, len, "%s%s%s%s%s", lo, (*lo && *hi) ? ", " : "", hi, k->enums ? ", or " : "", k->enums ? k->enums : "");
}

/* The walkthrough at the end of docs/config.md (tests/cli/run-cli-tests runs its config). */
static const char fa__doc_example[] =
    "\n"
    "## Worked example: a new single-mass arm\n"
    "\n"
    "A 0.6 m steel strip with bending stiffness EI = 0.0175 N·m² carries a 5 g tip mass (the\n"
    "strip's own mass lumped into it) and is driven by the paper's motor. `[beam] model =\n"
    "lumped_cantilever` builds the model from these physical data (docs/model.md):\n"
    "\n"
    "- Beam, ℳ Θ'' = 𝒜 Θ + ℬ θm. A tip displacement L (θm − θ1) takes the force 3EI/L³ times it,\n"
    "  whose moment about the hub is k (θm − θ1) with k = 3EI/L = 0.0875 N·m/rad, so\n"
    "  m L² θ1'' = −k θ1 + k θm: ℳ = m L² = 0.0018 kg·m², 𝒜 = −k, ℬ = k. The mode is\n"
    "  ω = √(k / m L²) = 6.97 rad/s (1.11 Hz), and `design` prints g_1(0) = 1 (the beam is at rest\n"
    "  when straight).\n"
    "- Coupling, the beam's torque on the hub, from the same stiffness: C_t = k (θm − θ1), so\n"
    "  ℋ = −0.0875 and h = 0.0875 N·m/rad; `design` prints them on its decoupling line, which the\n"
    "  inner loop's exact decoupling uses.\n"
    "- `tip_damping` adds a little structural damping.\n"
    "- The inner loop a(z), b(z) is designed for this motor's K, J and V (`[inner] design = paper`,\n"
    "  the form of eqs. 27–28).\n"
    "- The outer loop is scheme 1 with R(s) by pole placement: a PD (`pp_num_deg = 1`,\n"
    "  `pp_den_deg = 0`) places pp_num_deg + 1 + pp_den_deg = 2 poles. One `poles` row `re im`\n"
    "  with im ≠ 0 is the pair re ± j im and counts as two, a row with im = 0 as one, so `-6 6`\n"
    "  places −6 ± j6. `pp_filter_tau` makes the realised loop proper; its pole is extra (printed\n"
    "  among the closed-loop poles).\n"
    "- The move, 0 → 0.5 rad, is sized by the 50 mrad deflection it may cause (eq. 52).\n"
    "\n"
    "```ini\n"
    "; new_arm.ini - a 0.6 m strip (EI = 0.0175 N·m²), 5 g tip mass, the paper's motor\n"
    "[beam]\n"
    "model = lumped_cantilever\n"
    "EI = 0.0175\n"
    "length = 0.6\n"
    "masses = 0.005\n"
    "tip_damping = 0.05\n"
    "\n"
    "[motor]\n"
    "K = 0.112985\n"
    "J = 2.861311e-4\n"
    "V = 6.322469e-4\n"
    "current_limit = 6\n"
    "\n"
    "[friction]\n"
    "coulomb = 0.014914\n"
    "\n"
    "[inner]\n"
    "period = 0.003\n"
    "design = paper\n"
    "coulomb_comp = 0.132\n"
    "decoupling = exact\n"
    "\n"
    "[scheme]\n"
    "type = 1\n"
    "controller = pole_placement\n"
    "pp_num_deg = 1\n"
    "poles = -6 6\n"
    "pp_filter_tau = 0.005\n"
    "\n"
    "[trajectory]\n"
    "type = parabolic\n"
    "start = 0\n"
    "end = 0.5\n"
    "max_deflection = 0.05\n"
    "\n"
    "[sim]\n"
    "duration = 2.0\n"
    "```\n"
    "\n"
    "Then `flexarm-run design new_arm.ini` prints the model (ω, g_1(0) = 1, ℋ and h, the\n"
    "closed-loop poles −6 ± j6 and the filter's) and the controllers, `flexarm-run new_arm.ini`\n"
    "simulates the move (out/new_arm/summary.ini: the tip settles within 2 % about 0.86 s after the\n"
    "move starts, the 0.91 s move included; the peak deflection is about 1.4 times the 50 mrad the\n"
    "move was sized for, as the feedback adds to it) and `flexarm-plot-trace out/new_arm/trace.csv`\n"
    "(`scripts/plot-trace` in the source tree) plots it. The CLI tests run this config from this\n"
    "page and check these figures.\n";

static const char fa__units_doc[] =
    "## Units\n\n"
    "A number may carry a unit: `30 deg`, `200 mrad`, `3 ms`, `0.8 N*m`, `6 A`, `8750 mrad/s^2`\n"
    "(for a list, one unit at the end applies to every value: `H = -0.07 0.02 N*m/rad`). Units join with `*`,\n"
    "`·` or `/`, take powers as `^2` or `²`, and SI prefixes k, c, m, u/µ, n; also deg, rev, min, Hz, rpm, in,\n"
    "lbf, lb. Each key's unit family (the dimension of its unit below) is checked: `period = 3 A` is an error\n"
    "at its line. The value is converted to the key's unit, so the summary and the design output stay SI.\n"
    "A number without a unit is in the key's unit; one that is very likely meant in another unit gets a\n"
    "warning at its line (`end = 30` is a 4.8-turn move, `max_deflection = 5` rad is not a beam).\n\n"
    "## A new arm from physical data\n\n"
    "`[beam] model = lumped_cantilever` builds ℳ, 𝒜, ℬ and the coupling\n"
    "ℋ, h from EI, length, hub_radius and the lumped masses (equations in docs/model.md);\n"
    "the worked example at the end of this page sets up a single-mass arm with it.\n";

/* The unit column: the key's unit and, when it is a unit, its family and a few of its units. */
static void fa__unit_text(const fa_key *k, char *buf, size_t len)
{
    fa_unit u;
    char why[96], fam[64];
    if (!k->unit) { buf[0] = '\0'; return; }
    if ((k->type != KT_REAL && k->type != KT_LIST && k->type != KT_MATRIX) || fa_unit_parse(k->unit, &u, why, sizeof why)) {
        snprintf(buf, len, "%s", k->unit);
        return;
    }
    fa_unit_family(&u, fam, sizeof fam);
    if (*fa_unit_examples(&u)) snprintf(buf, len, "%s (%s: %s)", k->unit, fam, fa_unit_examples(&u));
    else snprintf(buf, len, "%s (%s)", k->unit, fam);
}

void fa_config_write_doc_markdown(FILE *f)
{
    const char *sec = "";
    fprintf(f, "# flexarm configuration reference\n\n"
               "Generated from the key table in `src/config/config.c` by `flexarm-run config-doc`; do not edit by hand.\n\n"
               "A config is an INI file. SI units (rad, s, A, N·m) unless a key says otherwise. Lists are\n"
               "space-separated numbers; matrix rows are separated by `;` written *without* a space before it\n"
               "(`1 0; 0 1` — in INI, ` ;` starts a comment), by `|`, or by putting each row on its own line.\n"
               "`--set section.key=value` overrides a key.\n"
               "Errors name the file and line: `data/x.ini:12: error: [motor] J must be > 0 (got -1)`.\n\n"
               "## File format\n\n"
               "- `[section]` headers and `key = value` lines; `;` or `#` starts a comment line, and ` ;` (after a\n"
               "  space or tab) an inline comment.\n"
               "- A value continues on the following indented lines, as in Python's configparser; a blank line\n"
               "  ends it. In a matrix each line is a row:\n\n"
               "  ```ini\n  M = 0.12136 0\n      0 0.12136\n  ```\n\n"
               "- Errors, each at its own `FILE:LINE`: a line longer than 4096 bytes, a NUL byte, a section or\n"
               "  key given twice (the message names the first), an indented line that continues no value, a\n"
               "  key outside a section.\n"
               "- Model entries ([beam] M, A, B, [coupling] H) must lie within 1e-12..1e12 in magnitude (or be 0),\n"
               "  periods at least 10 µs, a run at most 100 000 000 samples, the outer period at most 10000 inner\n"
               "  periods, and the estimated trace at most `[output] max_trace_bytes`.\n");
    fprintf(f, "\n%s", fa__units_doc);
    for (int i = 0; i < N_KEYS; i++) {
        const fa_key *k = &fa_keys[i];
        char range[96], unit[160];
        if (strcmp(sec, k->section)) {
            sec = k->section;
            fprintf(f, "\n## [%s]\n\n| key | unit | default | range | meaning |\n|---|---|---|---|---|\n", sec);
        }
        fa__range_text(k, range, sizeof range);
        fa__unit_text(k, unit, sizeof unit);
        fprintf(f, "| `%s` | %s | %s | %s | %s |\n", k->name, unit, k->def ? k->def : "—", range, k->doc);
    }
    fputs(fa__doc_example, f);
}

void fa_config_write_doc_man(FILE *f)
{
    const char *sec = "";
    for (int i = 0; i < N_KEYS; i++) {
        const fa_key *k = &fa_keys[i];
        if (strcmp(sec, k->section)) {
            sec = k->section;
            fprintf(f, ".SS [%s]\n", sec);
        }
        char unit[160];
        fa__unit_text(k, unit, sizeof unit);
        fprintf(f, ".TP\n.B %s\n%s%s%s%s%s\n", k->name, k->unit ? "(" : "", unit, k->unit ? ") " : "",
                k->def ? "default " : "", k->def ? k->def : "");
        fprintf(f, "%s\n", k->doc);
    }
}

void fa_config_write_key_list(FILE *f)
{
    for (int i = 0; i < N_KEYS; i++) fprintf(f, "%s.%s\n", fa_keys[i].section, fa_keys[i].name);
}

int fa_config_error_at(const fa_config *cfg, const char *section, const char *key, char *err, size_t errlen,
                       const char *fmt, ...)
{
    va_list ap;
    int k = fa__find_key(section, key), line = k >= 0 ? cfg->line_of[k] : 0;
    const char *origin = (k >= 0 && cfg->given[k] == 2) ? "--set" : cfg->path;
    if (k >= 0 && cfg->given[k] == 2) line = 0;
    va_start(ap, fmt);
    fa__diag(err, errlen, origin, line, fmt, ap);
    va_end(ap);
    return 2;
}

int fa_config_given(const fa_config *cfg, const char *section, const char *key)
{
    int k = fa__find_key(section, key);
    return k >= 0 && cfg->given[k];
}

int fa_config_key_value(const fa_config *cfg, const char *section, const char *key, fa_key_value *out)
{
    int k = fa__find_key(section, key);
    memset(out, 0, sizeof *out);
    if (k < 0) return -1;
    const fa_key *d = &fa_keys[k];
    const char *base = (const char *)cfg + d->off;
    out->unit = d->unit;
    out->list.rows = 1;
    switch (d->type) {
    case KT_REAL: out->kind = FA_KEYV_REAL; out->list.n = 1; out->list.v[0] = *(const double *)base; break;
    case KT_INT: out->kind = FA_KEYV_INT; out->list.n = 1; out->list.v[0] = *(const int *)base; break;
    case KT_ULONG: out->kind = FA_KEYV_INT; out->list.n = 1; out->list.v[0] = (double)*(const unsigned long *)base; break;
    case KT_LIST: out->kind = FA_KEYV_LIST; out->list = *(const fa_list *)base; break;
    case KT_MATRIX: out->kind = FA_KEYV_MATRIX; out->list = *(const fa_list *)base; break;
    default: out->kind = FA_KEYV_TEXT; break;
    }
    if ((d->type == KT_LIST || d->type == KT_MATRIX) && out->list.rows < 1) out->list.rows = 1;
    return 0;
}

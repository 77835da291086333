/* SPDX-License-Identifier: GPL-3.0-or-later */
/* config.h - the flexarm run configuration (INI, read by src/config/ini.c) and its validation.
 *
 * Every key is described once, in the key table of keys.c (type, unit, default,
 * range, documentation); docs/config.md and the man page's key summary are generated
 * from that table (`flexarm-run config-doc`), and a test checks they are current.
 */
#ifndef FLEXARM_CONFIG_H
#define FLEXARM_CONFIG_H

#include <stddef.h>
#include <stdio.h>

#include "model/arm.h"

#define FA_LIST_MAX (4 * FA_MAX_MASSES * FA_MAX_MASSES)   /* a 2n x 2n state-space matrix */
#define FA_NAME_MAX 256
#define FA_PATH_MAX 4096           /* longest config path and output directory */

/* Bounds on what a config may ask for (docs/config.md): the shortest period, the most
 * samples of one run, the largest outer/inner period ratio.  They keep every computed count
 * far inside int/long/uint32 (samples, microsecond periods, FLEXARM_OUTER_RATIO). */
#define FA_MIN_PERIOD 1e-5
#define FA_MAX_SAMPLES 100000000L
#define FA_MAX_PERIOD_RATIO 10000
/* the largest encoder resolution (counts/rev) a rig's uint32 counters carry with room */
#define FA_MAX_ENCODER_CPR 1073741824.0
/* [output] trace_format's values (the writers are run/run.c's fa_trace_write_as) */
enum { FA_TRACE_FULL = 0, FA_TRACE_COMPACT = 1 };

typedef struct {
    int n;                     /* number of values */
    int rows;                  /* number of ';'-separated rows (1 for a plain list) */
    double v[FA_LIST_MAX];
} fa_list;

typedef enum { FA_EXP_TIP_TRAJECTORY = 0, FA_EXP_MOTOR_STEP = 1 } fa_experiment_kind;
typedef enum { FA_TRAJ_PARABOLIC = 0, FA_TRAJ_QUASI_PARABOLIC = 1, FA_TRAJ_STEP = 2 } fa_traj_kind;
typedef enum { FA_FF_DESIGN = 0, FA_FF_NONE = 1, FA_FF_EXPLICIT = 2, FA_FF_INNER_AWARE = 3 } fa_ff_kind;
/* the designed feedforward, with or without the inner-loop correction */
#define FA_FF_IS_DESIGNED(k) ((k) == FA_FF_DESIGN || (k) == FA_FF_INNER_AWARE)
typedef enum { FA_TARGET_SIM = 0, FA_TARGET_RIG = 1 } fa_target_kind;
typedef enum { FA_SIZING_FEEDFORWARD = 0, FA_SIZING_CLOSED_LOOP = 1 } fa_sizing_kind;
/* how the outer-loop feedback is obtained */
typedef enum { FA_CTRL_GIVEN = 0, FA_CTRL_POLE_PLACEMENT = 1, FA_CTRL_LQR = 2 } fa_controller_kind;
typedef enum { FA_DESIGN_ON_IDEAL = 0, FA_DESIGN_ON_REAL = 1 } fa_design_on;
/* [scheme] type = standard: the single loop of §2.2 on the motor current, no inner loop */
#define FA_SCHEME_STANDARD 0
typedef enum { FA_RIG_MODE_CURRENT = 0, FA_RIG_MODE_INNER = 1 } fa_rig_mode_kind;
/* where [beam] M, A, B come from */
typedef enum { FA_BEAM_MATRIX = 0, FA_BEAM_LUMPED_CANTILEVER = 1, FA_BEAM_TRANSFER_FUNCTION = 2, FA_BEAM_STATE_SPACE = 3 } fa_beam_model_kind;

typedef struct {
    char path[FA_PATH_MAX];    /* the file it came from */
    char name[FA_NAME_MAX];    /* config name: file name without directory and .ini */

    /* [beam] */
    fa_list beam_M, beam_A, beam_B;
    double tip_damping;
    fa_list beam_modal_damping;    /* per-mode damping ratios (plant assumption) */
    int beam_model;                /* fa_beam_model_kind */
    double beam_EI, beam_length, beam_hub_radius;   /* lumped_cantilever [N m^2, m, m] */
    fa_list beam_positions, beam_masses;            /* lumped_cantilever [m, kg] */
    fa_list beam_num, beam_den;    /* transfer_function: rows of g_i numerators, common den (descending s) */
    fa_list beam_ss_A, beam_ss_B, beam_ss_C;        /* state_space: x' = A x + B θm, Θ = C x */
    double beam_max_deflection;    /* physical limit on |θm − θn| [rad] */
    /* [motor] */
    double motor_K, motor_J, motor_V, motor_current_limit;
    /* [friction] */
    double coulomb, coulomb_pos, coulomb_neg, friction_viscous, stiction_window;
    /* [coupling] */
    fa_list coupling_H;
    double coupling_h;
    /* [inner] */
    double inner_period;
    fa_list inner_a, inner_a_den, inner_b, inner_b_den;
    int inner_delay;
    double inner_coulomb_comp, inner_coulomb_comp_pos, inner_coulomb_comp_neg, inner_sign_limit;
    int inner_decoupling;          /* fa_decoupling */
    double inner_c0;
    fa_list inner_H;               /* exact decoupling estimate (default: [coupling] H) */
    double inner_h;
    double inner_current_limit;
    /* [inner] design's options; the design (design/inner_config.h, after loading) replaces
     * a, a_den, b, b_den and fills inner_design_met and inner_design_note */
    int inner_design;              /* 0 none, else fa_inner_structure + 1 (design/inner_design.h) */
    double inner_design_step, inner_max_overshoot, inner_settling_target;
    double inner_accept_overshoot;  /* [inner] accept_overshoot [%]: a known overshoot that is not warned of */
    int inner_design_met;          /* design: every target reached */
    char inner_design_note[512];   /* design: what was reached, and why a target was missed */
    /* [scheme] */
    int scheme_type;               /* 1, 2, 3, or FA_SCHEME_STANDARD */
    double outer_period;
    fa_list scheme_R_num, scheme_R_den;
    double pid_kp, pid_ki, pid_kd, pid_tf, pid_out_min, pid_out_max, pid_kt;
    int pid_antiwindup;            /* fa_antiwindup */
    int ff_kind;                   /* fa_ff_kind */
    fa_list ff_coeffs;             /* explicit: c0 c1 c2 .. on θ, θ', θ'' .. */
    int controller;                /* fa_controller_kind */
    fa_list pp_poles;              /* rows (re, im) [rad/s]; im != 0: the conjugate pair */
    int pp_num_deg, pp_den_deg, pp_integral, pp_filter_order;
    double pp_filter_tau;
    fa_list lambda;                /* scheme 3: Λ1 then Λ2 (2n) */
    fa_list lqr_R1;                /* 2n diagonal values or a 2n×2n matrix */
    double lqr_R2;
    int retune_payload;
    int allow_unstable;            /* run an unstable loop anyway */
    int design_on;                 /* fa_design_on: the loop the outer controller is designed on */
    /* [trajectory] */
    int traj_kind;
    double traj_start, traj_end, traj_t0, traj_acceleration, traj_max_deflection, traj_acc_dd;
    int traj_sizing;               /* fa_sizing_kind */
    int traj_shaper;               /* fa_shaper_kind (flexarm/shaper.h) */
    int traj_shaper_modes;         /* modes the shaper cancels, lowest first; 0 = all */
    /* [experiment] */
    int exp_kind;
    double step_amplitude, step_time;
    int clamp_tip;
    double payload_scale;
    double stiffness_scale;        /* the simulated beam's stiffness, x the configured one */
    double tip_mass;               /* simulated tip mass (model units); 0 = payload_scale */
    double motor_disturbance, motor_disturbance_time, tip_disturbance, tip_disturbance_time;
    double tip_error_check_time, settling_allowance;   /* summary's tip_error_at_check (run.c) */
    int target;
    /* [sensors] */
    double encoder_cpr, tip_noise_std;
    unsigned long seed;
    /* [sim] */
    double sim_duration;
    int sim_method;                /* FA_SIM_EXACT / FA_SIM_RK4 (sim/sim.h) */
    int sim_substeps;
    /* [rig] */
    char rig_device[FA_NAME_MAX];
    int rig_baud, rig_mode, rig_sample_timeout_periods, rig_realtime;
    double rig_hello_timeout, rig_max_corrupt_rate, rig_max_motor_angle, rig_max_deflection, rig_max_current,
        rig_watchdog;
    double rig_max_loss_rate;      /* lost SAMPLEs over the last second, share */
    int rig_resend_periods;        /* COMMAND sent again after this many periods without a SAMPLE (0: never) */
    int rig_first_seq;             /* the host's first frame's sequence number */
    /* [output] */
    int write_trace;
    int trace_decimate;
    int trace_format;              /* [output] trace_format: FA_TRACE_FULL or FA_TRACE_COMPACT */
    double max_trace_bytes;        /* refuse a run whose trace (or rig timing arrays) would exceed this */

    /* which keys were given explicitly (index = key table index) */
    unsigned char given[192];
    int line_of[192];
    unsigned char unit_given[192];   /* the value carried a unit (`30 deg`) */
    /* "FILE:LINE: warning: ..." lines found while loading (printed by the CLI) */
    char warnings[2048];
} fa_config;

/* Parse and validate a config: the description only, nothing designed ([inner] design: see
 * fa_config_load_designed, design/inner_config.h, for a config loaded for use).
 * Diagnostics: errors are formatted "FILE:LINE: error: ..." (or "--set: error: ...")
 * into err; the return value is 0 on success, 2 for a configuration error.  sets are
 * section.key=value overrides applied in order (a later one of the same key overrides an
 * earlier, for layered callers; the command line refuses a key given twice, cli/common.c). */
int fa_config_load(fa_config *cfg, const char *path, const char *const *sets, int n_sets, char *err,
                   size_t errlen);

/* Format "FILE:LINE: error: ..." for the line where section.key was set (or "--set: error:"
 * when it came from --set, or "FILE: error:" when it was not given); returns 2. */
int fa_config_error_at(const fa_config *cfg, const char *section, const char *key, char *err, size_t errlen,
                       const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 6, 7)))
#endif
    ;
/* What is derived from the config (the discretised plant, the inner loop's polynomials, the
 * coupling compensation, the controllers, the loop model) must be finite and within
 * FA_NUM_MAX (base/numeric.h) in magnitude, so that its products cannot overflow: 0 when the n
 * values v are; else 2 with "FILE:LINE: error: [section] key = x: WHAT derived from it has an
 * entry of ..." at the line of the key, among keys ("section.key" or "section.*",
 * space-separated: what v derives from), whose numbers lie farthest from 1 (the likeliest cause).
 * fa_config_refuse_derived formats the same for a value x known to be out of range. */
int fa_config_check_derived(const fa_config *cfg, const char *what, const double *v, size_t n, const char *keys,
                            char *err, size_t errlen);
int fa_config_refuse_derived(const fa_config *cfg, const char *what, double x, const char *keys, char *err,
                             size_t errlen);
/* For a failure whose cause the message cannot name: " ([section] key holds x, far from any
 * physical value)" when the likeliest key among keys (as above) holds a number beyond 1e100 or
 * below 1e-100 in magnitude, else "" (into buf, returned). */
const char *fa_config_extreme_note(const fa_config *cfg, const char *keys, char *buf, size_t len);
/* 1 when section.key was given in the file or by --set */
int fa_config_given(const fa_config *cfg, const char *section, const char *key);

/* Inner samples of the run, floor(duration / period + 0.5) + 1, or -1 when outside
 * 1..FA_MAX_SAMPLES (never for a loaded config): the one conversion of that count. */
long fa_config_samples(const fa_config *cfg);

/* Build the physical arm (beam, motor, friction, coupling) from a validated config. */
void fa_config_arm(const fa_config *cfg, fa_arm *arm);

/* Write the key reference as Markdown (docs/config.md) or as man-page roff rows. */
void fa_config_write_doc_markdown(FILE *f);
void fa_config_write_doc_man(FILE *f);
/* Every key as section.key, one per line (shell completion of --set). */
void fa_config_write_key_list(FILE *f);

/* The current [inner] design may give a(z) e: the limit less the Coulomb compensation on top
 * (fa_config_load refuses a design with none; the design itself: design/inner_config.h). */
double fa_config_inner_design_current(const fa_config *cfg);

/* The slowest [rig] baud that carries a SAMPLE every inner period (bit/s), and the check a
 * rig session makes: 0, or 2 with "FILE:LINE: error:" at [rig] baud in err. */
double fa_config_rig_min_baud(const fa_config *cfg);
int fa_config_check_rig_baud(const fa_config *cfg, char *err, size_t errlen);

/* The value of section.key in a loaded config, for tools that vary keys (src/sweep): its
 * kind, its unit (NULL: none) and, for numeric kinds, its values (one for a scalar; a list or
 * a matrix of list.rows rows).  0, or -1 for an unknown key. */
typedef enum { FA_KEYV_REAL, FA_KEYV_INT, FA_KEYV_LIST, FA_KEYV_MATRIX, FA_KEYV_TEXT } fa_key_value_kind;
typedef struct {
    int kind;                      /* fa_key_value_kind; TEXT: a bool, enum or string key */
    const char *unit;
    fa_list list;
} fa_key_value;
int fa_config_key_value(const fa_config *cfg, const char *section, const char *key, fa_key_value *out);
/* The config key nearest to section.key, as "section.key" into buf ("did you mean"); 0, or -1
 * when none is near. */
int fa_config_key_suggest(const char *section, const char *key, char *buf, size_t len);

/* The stages of a run that read a key, as the key table records them (keys.c): the design
 * (fa_config_design_inner and fa_controllers_design without the closed loop), the loop model
 * (src/analysis: the stability check and feedforward = inner_aware's cost), the closed-loop
 * sizing (the runner on the simulator) and the plant with the run (simulator, sensors,
 * metrics, trace).  A key the table does not narrow is read by every stage; an unknown key
 * too.  A sweep builds the design and the loop model once per distinct value of the keys they
 * read (src/sweep). */
enum { FA_READ_DESIGN = 1, FA_READ_LOOP = 2, FA_READ_SIZING = 4, FA_READ_PLANT = 8, FA_READ_ALL = 15 };
int fa_config_key_readers(const char *section, const char *key);

/* Number of masses of a loaded config. */
static inline int fa_config_n_masses(const fa_config *cfg) { return cfg->beam_B.n; }

#endif

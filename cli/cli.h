/* SPDX-License-Identifier: GPL-3.0-or-later */
/* cli.h - shared pieces of the flexarm-run subcommands. */
#ifndef FLEXARM_CLI_H
#define FLEXARM_CLI_H

#include <stddef.h>
#include <sys/types.h>

#include "config/config.h"
#include "run/run.h"

#define FA_CLI_MAX_SETS 64
#define FA_CLI_MAX_FAULTS 16

typedef struct {
    const char *config, *out, *emit_header, *device, *json;
    const char *id_modes, *id_friction, *id_step;   /* identify: the traces */
    const char *start_angle;                        /* virtual-rig: the plant's initial motor angle */
    const char *sessions;                           /* virtual-rig: sessions to serve */
    int accept_design_mismatch, clear_fault;        /* rig */
    const char *live;                               /* rig, run: --live[=MODE] ("window" for the bare --live) */
    int realtime;                                   /* run: at the speed of the clock */
    const char *cpu;                                /* rig, virtual-rig: the CPU to run the loop on */
    const char *sets[FA_CLI_MAX_SETS];
    const char *faults[FA_CLI_MAX_FAULTS];
    int n_sets, n_faults, quiet, man, pty, lockstep, list_keys, cmsis;
} fa_cli_args;

/* what a subcommand accepts (fa_cli_parse_common's `allowed`) */
enum {
    FA_OPT_CONFIG = 1u << 0, FA_OPT_OUT = 1u << 1, FA_OPT_SET = 1u << 2, FA_OPT_QUIET = 1u << 3,
    FA_OPT_EMIT_HEADER = 1u << 4, FA_OPT_DEVICE = 1u << 5, FA_OPT_MAN = 1u << 6, FA_OPT_PTY = 1u << 7,
    FA_OPT_LOCKSTEP = 1u << 8, FA_OPT_FAULT = 1u << 9, FA_OPT_LIST_KEYS = 1u << 10,
    FA_OPT_JSON = 1u << 11, FA_OPT_CMSIS = 1u << 12, FA_OPT_IDENTIFY = 1u << 13, FA_OPT_START_ANGLE = 1u << 14,
    FA_OPT_RIG_SAFETY = 1u << 15, FA_OPT_SESSIONS = 1u << 16, FA_OPT_CPU = 1u << 17, FA_OPT_LIVE = 1u << 18,
    FA_OPT_REALTIME = 1u << 19
};

/* Parse a subcommand's words (those after its name) with getopt_long; an option outside
 * `allowed` is an error naming cmd.  Returns 0 or the exit code 2. */
int fa_cli_parse_common(int argc, char **argv, const char *cmd, unsigned allowed, fa_cli_args *a);
/* Load and validate the config named by the arguments; prints FILE:LINE errors; 0 or 2. */
int fa_cli_load(const fa_cli_args *a, fa_config *cfg);

/* on: SIGINT and SIGTERM set fa_run_stop (run/run.h) instead of ending the program, once;
 * off: their default action again */
void fa_cli_catch_stop(int on);

/* --live[=MODE] for rig and run: a known mode, and a display for the window.  0, or 2 with
 * the message printed (cli/realtime.c). */
int fa_cli_live_check(const char *live);

/* run --realtime (cli/realtime.c): each period's row waits for the clock (t = k T from the
 * start) and goes to the live view and status line (rig/live_view.h) */
typedef struct {
    struct fa_live *live;
    long long t0_ns;
    int n_masses;
    double T;
} fa_cli_realtime;
void fa_cli_realtime_start(fa_cli_realtime *rt, const fa_config *cfg, int n_masses, const char *live, int quiet, fa_run_opts *ro);
void fa_cli_realtime_stop(fa_cli_realtime *rt);

/* mkdir -p; 0 or -1 with errno set (cli/common.c, like the two above) */
int fa_cli_mkdir_p(const char *path);
/* The output directory: --out, or out/<config name>; 0, or 2 with a message when it does not
 * fit dir (len >= FA_PATH_MAX: never cut, so the output never lands elsewhere). */
int fa_cli_out_dir(const fa_cli_args *a, const fa_config *cfg, char *dir, size_t len);

/* Refuse a loop that is unstable as it runs (src/analysis/loop_model.h): 0, or 2 with the
 * FILE:LINE error printed. */
int fa_cli_check_loop(const fa_config *cfg, const fa_arm *arm, const fa_controllers *ctl);
/* The same, giving the model's spectral radius and its period when it was built (else untouched). */
int fa_cli_check_loop_rho(const fa_config *cfg, const fa_arm *arm, const fa_controllers *ctl, double *rho, double *T);
/* After a refusal as unstable: whether [scheme] design_on = real finds a stable loop (one note to f). */
void fa_cli_real_hint(const fa_config *cfg, const fa_arm *arm, FILE *f);

/* NAME from $FLEXARM_SCRIPTS, next to the binary (build/../scripts) or installed
 * (../share/flexarm/scripts) into path; 0 when found and readable, -1 otherwise */
int fa_cli_find_script(const char *name, char *path, size_t len);
/* gnuplot -e "NAME='VALUE'; ..." SCRIPT (vars: NULL-terminated name/value pairs), its
 * messages to log unless NULL; 0, 1 when gnuplot failed, -1 when it is not installed */
int fa_cli_gnuplot(const char *script, const char *const *vars, const char *log);
/* The same in two halves, to run several at once: the child's pid (-1: not started), and its
 * outcome as fa_cli_gnuplot's. */
pid_t fa_cli_gnuplot_start(const char *script, const char *const *vars, const char *log);
int fa_cli_gnuplot_wait(pid_t pid);
/* After gnuplot (outcome g, as fa_cli_gnuplot's) wrote into the private directory pd of dir
 * (base/outfile.h fa_outdir_tmp_make): the plots of expected are renamed into dir when gnuplot
 * exited 0 and each is whole (base/png.h), else none is and the message names the plot that
 * is missing or cut, or says gnuplot failed on script.  pd is removed (with any of also, the
 * other names it may hold).  0: plotted; 1: the error printed; -1: gnuplot is not installed
 * (nothing printed). */
int fa_cli_plots_commit(const char *pd, const char *dir, int g, const char *script, const char *const *expected,
                        const char *const *also);

/* The subcommands; each takes the arguments after its name. */
int fa_cli_run(int argc, char **argv);        /* cli/run_cmd.c */
int fa_cli_config_doc(int argc, char **argv); /* cli/run_cmd.c */
int fa_cli_design(int argc, char **argv);     /* cli/design_cmd.c */
int fa_cli_analyze(int argc, char **argv);    /* cli/analyze_cmd.c */
int fa_cli_identify(int argc, char **argv);   /* cli/identify_cmd.c */
int fa_cli_sweep(int argc, char **argv);      /* cli/sweep_cmd.c */
int fa_cli_virtual_rig(int argc, char **argv); /* cli/rig_cmd.c */

/* flexarm-run rig (cli/rig_cmd.c): also what `run` does when [experiment] target = rig */
int fa_cli_rig(int argc, char **argv);

#endif

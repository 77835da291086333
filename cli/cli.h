/* SPDX-License-Identifier: GPL-3.0-or-later */
/* cli.h - shared pieces of the flexarm-run subcommands. */
#ifndef FLEXARM_CLI_H
#define FLEXARM_CLI_H

#include <stddef.h>

#include "config/config.h"

#define FA_CLI_MAX_SETS 64

typedef struct {
    const char *config, *out, *emit_header, *device;
    const char *sets[FA_CLI_MAX_SETS];
    int n_sets, quiet, man;
} fa_cli_args;

/* Parse the options shared by the subcommands; returns 0 or the exit code 2. */
int fa_cli_parse_common(int argc, char **argv, fa_cli_args *a);
/* Load and validate the config named by the arguments; prints FILE:LINE errors; 0 or 2. */
int fa_cli_load(const fa_cli_args *a, fa_config *cfg);

/* mkdir -p; 0 or -1 with errno set (cli/common.c, like the two above) */
int fa_cli_mkdir_p(const char *path);

/* The subcommands; each takes the arguments after its name. */
int fa_cli_run(int argc, char **argv);        /* cli/run_cmd.c */
int fa_cli_config_doc(int argc, char **argv); /* cli/run_cmd.c */
int fa_cli_design(int argc, char **argv);     /* cli/design_cmd.c */
int fa_cli_virtual_rig(int argc, char **argv); /* cli/rig_cmd.c */

/* one subcommand of main.c's table */
typedef struct {
    const char *name;
    int (*fn)(int argc, char **argv);
} fa_cli_command;

/* flexarm-run rig (cli/rig_cmd.c): also what `run` does when [experiment] target = rig */
int fa_cli_rig(int argc, char **argv);

#endif

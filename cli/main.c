/* SPDX-License-Identifier: GPL-3.0-or-later */
/* flexarm-run - command-line front end over the flexarm host library. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "flexarm/types.h"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: flexarm-run [run] CONFIG [--out DIR] [--set section.key=value]... [--quiet]\n"
            "       flexarm-run design CONFIG [--emit-header FILE [--cmsis]] [--json FILE] [--set ...] [--quiet]\n"
            "       flexarm-run config-doc [--man]\n"
            "       flexarm-run analyze CONFIG [--out DIR] [--set ...] [--quiet]\n"
            "       flexarm-run identify CONFIG [--modes FILE] [--friction FILE] [--current-step FILE] [--out DIR]\n"
            "       flexarm-run sweep CONFIG --vary KEY=SPEC... [--samples N] [--jobs J] [--seed S] [--out DIR | --plan DIR] [--set ...]\n"
            "       flexarm-run sweep --merge DIR [--jobs J] [--out DIR]\n"
            "       flexarm-run rig CONFIG [--device PATH] [--out DIR] [--cpu N] [--set ...] [--quiet]\n"
            "       flexarm-run virtual-rig CONFIG [--pty | --device PATH] [--lockstep] [--fault KIND[:ARG][@PERIOD]]...\n"
            "                               [--start-angle RAD] [--cpu N]\n"
            "       flexarm-run help | version | --help | --version\n"
            "\n"
            "Designs the controllers of a single-link flexible arm described by CONFIG (INI),\n"
            "runs the configured experiment in simulation and writes DIR/trace.csv and\n"
            "DIR/summary.ini (DIR defaults to out/<config name>/).\n"
            "\n"
            "commands:\n"
            "  run          simulate the experiment (the default command)\n"
            "  design       print the designed transfer functions and controller coefficients;\n"
            "               --emit-header FILE writes them as a C header for the header library\n"
            "  config-doc   print the reference of every config key (Markdown, or man-page roff)\n"
            "  identify     fit the beam's modes (--modes: a free oscillation, column tip_rad),\n"
            "               Coulomb and viscous friction (--friction: velocity steps or a slow ramp)\n"
            "               and K/J (--current-step) from trace CSVs (t_s, theta_m_rad, current_A);\n"
            "               report, suggested config lines and gnuplot plots in DIR (docs/identify.md)\n"
            "  help         print this text;  version: print the version\n"
            "  analyze      frequency responses, margins, pole-zero maps, §2.2 and §7 comparisons\n"
            "  sweep        run CONFIG many times, each sample the config plus --set KEY=value for every\n"
            "               --vary KEY=SPEC; DIR/sweep.csv (a row per sample), sweep.json (p5/p50/p95,\n"
            "               failures by verdict, the worst cases and their commands), PNG plots.\n"
            "               SPEC: a,b,c | lin:A:B:N | log:A:B:N | uniform:LO:HI | normal:MU:SIGMA, each\n"
            "               also rel-... as factors of the nominal value (rel-list:F1,F2; list and\n"
            "               matrix keys: rel- only, every element scaled); KEY1+KEY2 share a draw.\n"
            "               --jobs J processes (same results for any J); --plan DIR writes the samples\n"
            "               as flexarm-run calls for GNU parallel or a Slurm array, --merge DIR\n"
            "               aggregates them (docs/robustness.md)\n"
            "  rig          run the experiment in real time against a rig on a serial port\n"
            "               ([rig] device, mode = current | inner); same trace.csv, plus timing\n"
            "               figures in summary.ini (docs/rig.md)\n"
            "  virtual-rig  serve the rig firmware logic on the simulator over a pseudo-terminal\n"
            "               (--pty prints its path), for sessions without hardware; --lockstep\n"
            "               advances one period per COMMAND; --fault drop:N|P, corrupt:N|P,\n"
            "               stall:S, disconnect, fault[:sensor|estop], ignore (@PERIOD: from then);\n"
            "               --start-angle RAD: the plant at rest there, not at the move's start\n"
            "\n");
    fprintf(f,
            "options (--opt VALUE or --opt=VALUE; `--` ends the options):\n"
            "  --out DIR               output directory\n"
            "  --device PATH           serial device (rig, virtual-rig)\n"
            "  --cpu N                 run the real-time loop on CPU N only (rig, virtual-rig)\n"
            "  --set section.key=value override a config key (repeatable)\n"
            "  --emit-header FILE      write the design as a C header (design)\n"
            "  --cmsis                 with --emit-header: also the SOS in CMSIS-DSP biquad order and sign\n"
            "  --json FILE             write the whole design as JSON, - for stdout (design; docs/json.md)\n"
            "  --quiet, -q             print nothing on success\n"
            "  --help, --version\n"
            "\n"
            "exit status: 0 success, 1 runtime failure, 2 bad command line or config,\n"
            "130/143 run stopped by SIGINT/SIGTERM (summary.ini: status = interrupted).\n"
            "See flexarm-run(1) and docs/config.md.\n");
}

int main(int argc, char **argv)
{
    signal(SIGXFSZ, SIG_IGN);   /* a file over `ulimit -f` is a write error (EFBIG), reported, not a kill */
    if (argc < 2) { usage(stderr); return 2; }
    for (int i = 1; i < argc && strcmp(argv[i], "--"); i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h") || (i == 1 && !strcmp(argv[i], "help"))) { usage(stdout); return 0; }
        if (!strcmp(argv[i], "--version") || (i == 1 && !strcmp(argv[i], "version"))) {
            printf("flexarm-run %s\n", FLEXARM_VERSION_STRING);
            return 0;
        }
    }
    static const fa_cli_command commands[] = {
        {"run", fa_cli_run},       {"design", fa_cli_design}, {"config-doc", fa_cli_config_doc},
        {"rig", fa_cli_rig},       {"virtual-rig", fa_cli_virtual_rig},
        {"analyze", fa_cli_analyze},
        {"identify", fa_cli_identify},
        {"sweep", fa_cli_sweep},
    };
    for (size_t k = 0; k < sizeof commands / sizeof commands[0]; k++)
        if (!strcmp(argv[1], commands[k].name)) return commands[k].fn(argc - 2, argv + 2);
    return fa_cli_run(argc - 1, argv + 1);   /* `flexarm-run CONFIG` means run */
}

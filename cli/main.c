/* SPDX-License-Identifier: GPL-3.0-or-later */
/* flexarm-run - command-line front end over the flexarm host library. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "base/suggest.h"
#include "cli.h"
#include "flexarm/types.h"

/* One subcommand: its function, and what `flexarm-run NAME --help` prints of it. */
typedef struct {
    const char *name;
    int (*fn)(int argc, char **argv);
    const char *synopsis;   /* usage lines, without "usage: " */
    const char *summary;    /* one line for the command list */
    const char *help;       /* what it does, its options, an example */
} fa__command;

static const fa__command fa__commands[] = {
    {"run", fa_cli_run,
     "flexarm-run [run] CONFIG [--out DIR] [--set section.key=value]... [--device PATH] [--realtime [--live[=MODE]]] [--quiet]",
     "simulate the experiment (the default command)",
     "Designs the controllers of the arm that CONFIG (INI) describes, simulates the configured\n"
     "experiment and writes DIR/trace.csv and DIR/summary.ini (DIR: out/<config name>/).\n"
     "With [experiment] target = rig it runs on the rig instead (as `rig`).\n"
     "\noptions:\n"
     "  --out DIR               output directory\n"
     "  --set section.key=value override a config key (repeatable)\n"
     "  --device PATH           serial device, when the experiment runs on a rig\n"
     "  --realtime              run at the speed of the clock (one period per T), a preview\n"
     "  --live[=MODE]           with --realtime: watch it as a rig session (see rig --help)\n"
     "  --quiet, -q             print nothing on success\n"
     "\nexample:\n"
     "  flexarm-run run data/single_mass_scheme1.ini --set trajectory.end=0.2 --out out/short\n"},
    {"design", fa_cli_design,
     "flexarm-run design CONFIG [--emit-header FILE [--cmsis]] [--json FILE] [--set ...] [--quiet]",
     "print the designed transfer functions and controller coefficients",
     "Prints the designed transfer functions, zeros, trajectory and every controller coefficient.\n"
     "\noptions:\n"
     "  --emit-header FILE      write the design as a C header for the header library (firmware)\n"
     "  --cmsis                 with --emit-header: also the SOS in CMSIS-DSP biquad order and sign\n"
     "  --json FILE             the whole design as JSON, - for stdout (docs/json.md)\n"
     "  --set section.key=value override a config key (repeatable)\n"
     "  --quiet, -q             print nothing on success\n"
     "\nexample:\n"
     "  flexarm-run design data/two_mass_scheme3.ini --emit-header controllers.h\n"},
    {"config-doc", fa_cli_config_doc,
     "flexarm-run config-doc [--man | --list-keys]",
     "print the reference of every config key",
     "Prints the reference of every config key: section, name, unit, default, range and meaning.\n"
     "\noptions:\n"
     "  --man                   as man-page roff instead of Markdown\n"
     "  --list-keys             the keys alone, one section.key per line\n"
     "\nexample:\n"
     "  flexarm-run config-doc > docs/config.md\n"},
    {"analyze", fa_cli_analyze,
     "flexarm-run analyze CONFIG [--out DIR] [--set ...] [--quiet]",
     "frequency responses, margins, pole-zero maps, §2.2 and §7 comparisons",
     "Studies the designed loop: frequency responses, gain and phase margins, pole-zero maps,\n"
     "the loop model's eigenvalues, and the paper's §2.2 and §7 comparisons; CSVs, analysis.ini\n"
     "and (with gnuplot) PNG plots in DIR (out/<config name>-analysis/; docs/analysis.md).\n"
     "\noptions:\n"
     "  --out DIR               output directory\n"
     "  --set section.key=value override a config key (repeatable)\n"
     "  --quiet, -q             print nothing on success\n"
     "\nexample:\n"
     "  flexarm-run analyze data/two_mass_scheme1.ini --out out/analysis\n"},
    {"identify", fa_cli_identify,
     "flexarm-run identify CONFIG [--modes FILE] [--friction FILE] [--current-step FILE] [--out DIR] [--set ...] [--quiet]",
     "fit modes, friction and K/J from measured traces",
     "Fits the beam's modes (--modes: a free oscillation, column tip_rad), Coulomb and viscous\n"
     "friction (--friction: velocity steps or a slow ramp) and K/J (--current-step) from trace\n"
     "CSVs (t_s, theta_m_rad, current_A); writes a report, suggested config lines and gnuplot\n"
     "plots in DIR (docs/identify.md).\n"
     "\noptions:\n"
     "  --modes FILE            a free oscillation of the tip\n"
     "  --friction FILE         velocity steps or a slow ramp of the motor\n"
     "  --current-step FILE     a current step of the motor\n"
     "  --out DIR               output directory\n"
     "  --set section.key=value override a config key (repeatable)\n"
     "  --quiet, -q             print nothing on success\n"
     "\nexample:\n"
     "  flexarm-run identify data/single_mass_scheme1.ini --modes free.csv --out out/id\n"},
    {"sweep", fa_cli_sweep,
     "flexarm-run sweep CONFIG --vary KEY=SPEC... [--samples N] [--jobs J] [--seed S] [--out DIR | --plan DIR [--program PATH]] [--set ...] [--quiet]\n"
     "       flexarm-run sweep --merge DIR [--jobs J] [--out DIR]",
     "parameter sweeps and Monte Carlo over a config",
     "Runs CONFIG many times, each sample the config plus --set KEY=value for every --vary\n"
     "KEY=SPEC; DIR/sweep.csv (a row per sample), sweep.json (p5/p50/p95, failures by verdict,\n"
     "the worst cases and their commands), PNG plots (docs/robustness.md).\n"
     "SPEC: a,b,c | lin:A:B:N | log:A:B:N | uniform:LO:HI | normal:MU:SIGMA, each also rel-...\n"
     "as factors of the nominal value (rel-list:F1,F2; list and matrix keys: rel- only, every\n"
     "element scaled); KEY1+KEY2 share a draw.\n"
     "\noptions:\n"
     "  --vary KEY=SPEC         a varied key (repeatable)\n"
     "  --samples N             samples of random SPECs (lists and ranges give their own count)\n"
     "  --jobs J, -j J          processes (the same results for any J)\n"
     "  --seed S                the sweep's seed; each sample's seed comes from (S, index)\n"
     "  --out DIR               output directory (out/<config name>-sweep/)\n"
     "  --plan DIR              write the samples as flexarm-run calls for GNU parallel (jobs.txt)\n"
     "                          or a Slurm array (slurm.sh) instead of running them\n"
     "  --program PATH          with --plan: the flexarm-run the jobs call (default: the absolute\n"
     "                          path of this one; give another for a cluster whose path differs)\n"
     "  --merge DIR             aggregate a plan's runs into sweep.csv and sweep.json\n"
     "  --set section.key=value override a config key in every sample (repeatable)\n"
     "  --quiet, -q             print nothing on success\n"
     "\nexample:\n"
     "  flexarm-run sweep data/two_mass_scheme1.ini --vary friction.coulomb=rel-uniform:0:3 --samples 200 --jobs 2\n"},
    {"rig", fa_cli_rig,
     "flexarm-run rig CONFIG [--device PATH] [--out DIR] [--set ...] [--accept-design-mismatch] [--clear-fault] [--cpu N] [--live[=MODE]] [--quiet]",
     "run the experiment in real time against a rig on a serial port",
     "Runs the experiment in real time against a rig on a serial port ([rig] device, mode =\n"
     "current | inner); the same trace.csv as a simulation, plus timing figures in summary.ini\n"
     "(docs/rig.md). START is refused when the rig's design hash (in its HELLO) is not the\n"
     "config's; a latched watchdog fault left by an earlier session is cleared (and said), one\n"
     "that needs a person (e-stop, limits, sensor) is not. A status line on stderr (a terminal,\n"
     "not --quiet) shows the period, the time left, overruns, corrupt frames and the peaks.\n"
     "\noptions:\n"
     "  --device PATH           serial device (default: [rig] device)\n"
     "  --live[=MODE]           watch the session in gnuplot: a window (the bare --live; q or\n"
     "                          closing it stops the session as ^C), png:FILE (rewritten at\n"
     "                          2 Hz) or term (gnuplot's dumb terminal)\n"
     "  --accept-design-mismatch  run a rig whose design hash is not the config's\n"
     "  --clear-fault           clear a latched fault that needs a person: e-stop, limits, sensor\n"
     "  --cpu N                 run the real-time loop on CPU N only\n"
     "  --out DIR               output directory\n"
     "  --set section.key=value override a config key (repeatable)\n"
     "  --quiet, -q             print nothing on success\n"
     "\nexample:\n"
     "  flexarm-run rig data/two_mass_scheme3.ini --device /dev/ttyACM0\n"},
    {"virtual-rig", fa_cli_virtual_rig,
     "flexarm-run virtual-rig CONFIG [--pty | --device PATH] [--lockstep] [--fault KIND[:ARG][@PERIOD]]... [--start-angle RAD] [--sessions N] [--cpu N]",
     "serve the rig firmware logic on the simulator over a pseudo-terminal",
     "Serves the rig firmware's logic on the simulated arm over a pseudo-terminal, for rig\n"
     "sessions without hardware (docs/rig.md).\n"
     "\noptions:\n"
     "  --pty                   open a pseudo-terminal and print its path\n"
     "  --device PATH           serve on this serial device instead\n"
     "  --lockstep              advance one period per COMMAND (deterministic pacing)\n"
     "  --fault KIND[:ARG][@PERIOD]  inject a fault from PERIOD on: drop:N|P, corrupt:N|P,\n"
     "                          stall:S, disconnect, fault[:sensor|estop], ignore, noise:BYTES,\n"
     "                          encoder:RAD (repeatable)\n"
     "  --start-angle RAD       the plant at rest at this motor angle, not at the move's start\n"
     "  --sessions N            exit at the N-th STOP that ends a session\n"
     "  --cpu N                 run the rig's periods on CPU N only\n"
     "  --set section.key=value override a config key (repeatable)\n"
     "\nexample:\n"
     "  flexarm-run virtual-rig data/two_mass_scheme3.ini --pty &\n"},
};
#define FA__N_COMMANDS (sizeof fa__commands / sizeof fa__commands[0])

static void usage(FILE *f)
{
    fprintf(f, "usage:");
    for (size_t k = 0; k < FA__N_COMMANDS; k++) fprintf(f, "%s%s\n", k ? "       " : " ", fa__commands[k].synopsis);
    fprintf(f, "       flexarm-run help [COMMAND] | version | --help | --version\n"
               "\n"
               "Designs the controllers of a single-link flexible arm described by CONFIG (INI),\n"
               "runs the configured experiment in simulation and writes DIR/trace.csv and\n"
               "DIR/summary.ini (DIR defaults to out/<config name>/).\n"
               "\ncommands (flexarm-run COMMAND --help for each one's options and an example):\n");
    for (size_t k = 0; k < FA__N_COMMANDS; k++) fprintf(f, "  %-12s %s\n", fa__commands[k].name, fa__commands[k].summary);
    fprintf(f, "  %-12s %s\n", "help", "print this text, or a command's help");
    fprintf(f, "  %-12s %s\n", "version", "print the version");
    fprintf(f, "\n"
               "options common to most commands (--opt VALUE or --opt=VALUE; `--` ends the options):\n"
               "  --out DIR               output directory\n"
               "  --set section.key=value override a config key (repeatable)\n"
               "  --quiet, -q             print nothing on success\n"
               "  --help, --version\n"
               "\n"
               "exit status: 0 success, 1 runtime failure, 2 bad command line or config,\n"
               "130/143 run stopped by SIGINT/SIGTERM (summary.ini: status = interrupted).\n"
               "See flexarm-run(1) and docs/config.md.\n");
}

static void command_usage(FILE *f, const fa__command *c)
{
    fprintf(f, "usage: %s\n\n%s\nexit status: 0 success, 1 runtime failure, 2 bad command line or config.\n"
               "See flexarm-run(1).\n", c->synopsis, c->help);
}

static const fa__command *find_command(const char *name)
{
    for (size_t k = 0; k < FA__N_COMMANDS; k++)
        if (!strcmp(name, fa__commands[k].name)) return &fa__commands[k];
    return NULL;
}

/* `flexarm-run WORD` runs WORD as a config; a WORD that is no file and looks like a command
 * (no '/', no '.ini') is a mistyped command, said as such. */
static int unknown_command(const char *word)
{
    struct stat st;
    if (stat(word, &st) == 0 || strchr(word, '/') || strchr(word, '.') || word[0] == '-') return 0;
    const char *near = fa_suggest(word, &fa__commands[0].name, FA__N_COMMANDS, sizeof fa__commands[0], 3);
    if (near) fprintf(stderr, "flexarm-run: error: unknown command '%s' (did you mean '%s'?); see flexarm-run --help\n", word, near);
    else fprintf(stderr, "flexarm-run: error: unknown command '%s', and no file of that name; see flexarm-run --help\n", word);
    return 1;
}

int main(int argc, char **argv)
{
    signal(SIGXFSZ, SIG_IGN);   /* a file over `ulimit -f` is a write error (EFBIG), reported, not a kill */
    if (argc < 2) { usage(stderr); return 2; }
    const fa__command *cmd = find_command(argv[1]);
    if (!strcmp(argv[1], "help")) {
        const fa__command *c = argc > 2 ? find_command(argv[2]) : NULL;
        if (argc > 2 && !c) { unknown_command(argv[2]); return 2; }
        if (c) command_usage(stdout, c); else usage(stdout);
        return 0;
    }
    for (int i = 1; i < argc && strcmp(argv[i], "--"); i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            if (cmd) command_usage(stdout, cmd); else usage(stdout);
            return 0;
        }
        if (!strcmp(argv[i], "--version") || (i == 1 && !strcmp(argv[i], "version"))) {
            printf("flexarm-run %s\n", FLEXARM_VERSION_STRING);
            return 0;
        }
    }
    if (cmd) return cmd->fn(argc - 2, argv + 2);
    if (unknown_command(argv[1])) return 2;
    return fa_cli_run(argc - 1, argv + 1);   /* `flexarm-run CONFIG` means run */
}

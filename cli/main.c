/* flexarm-run - command-line front end over the flexarm host library. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "config/config.h"
#include "flexarm/types.h"
#include "run/run.h"
#include "sim/sim.h"

#define MAX_SETS 64

static void usage(FILE *f)
{
    fprintf(f,
            "usage: flexarm-run [run] CONFIG [--out DIR] [--set section.key=value]... [--quiet]\n"
            "       flexarm-run design CONFIG [--emit-header FILE] [--set ...]\n"
            "       flexarm-run config-doc [--man]\n"
            "       flexarm-run rig CONFIG [--device PATH] [--out DIR] [--set ...] [--quiet]\n"
            "       flexarm-run virtual-rig CONFIG [--pty | --device PATH] [--lockstep] [--fault KIND[:ARG][@PERIOD]]...\n"
            "       flexarm-run --help | --version\n"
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
            "  rig          run the experiment in real time against a rig on a serial port\n"
            "               ([rig] device, mode = current | inner); same trace.csv, plus timing\n"
            "               figures in summary.ini (docs/rig.md)\n"
            "  virtual-rig  serve the rig firmware logic on the simulator over a pseudo-terminal\n"
            "               (--pty prints its path), for sessions without hardware; --lockstep\n"
            "               advances one period per COMMAND; --fault drop:N|P, corrupt:N|P,\n"
            "               stall:S, disconnect, fault[:sensor|estop], ignore (@PERIOD: from then)\n"
            "\n"
            "options:\n"
            "  --out DIR               output directory\n"
            "  --device PATH           serial device (rig, virtual-rig)\n"
            "  --set section.key=value override a config key (repeatable)\n"
            "  --quiet                 print nothing on success\n"
            "  --help, --version\n"
            "\n"
            "exit status: 0 success, 1 runtime failure, 2 bad command line or config.\n"
            "See flexarm-run(1) and docs/config.md.\n");
}

int fa_cli_mkdir_p(const char *path)
{
    char tmp[FA_NAME_MAX * 2];
    snprintf(tmp, sizeof tmp, "%s", path);
    for (char *p = tmp + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(tmp, 0777) && errno != EEXIST) return -1;
        *p = '/';
    }
    return mkdir(tmp, 0777) && errno != EEXIST ? -1 : 0;
}

int fa_cli_parse_common(int argc, char **argv, fa_cli_args *a)
{
    memset(a, 0, sizeof *a);
    for (int i = 0; i < argc; i++) {
        const char *s = argv[i];
        if (!strcmp(s, "--out") || !strcmp(s, "--set") || !strcmp(s, "--emit-header") || !strcmp(s, "--device")) {
            if (i + 1 >= argc) { fprintf(stderr, "flexarm-run: error: %s needs a value\n", s); return 2; }
            const char *v = argv[++i];
            if (!strcmp(s, "--out")) a->out = v;
            else if (!strcmp(s, "--device")) a->device = v;
            else if (!strcmp(s, "--emit-header")) a->emit_header = v;
            else {
                if (a->n_sets >= FA_CLI_MAX_SETS) { fprintf(stderr, "--set: error: more than %d overrides\n", FA_CLI_MAX_SETS); return 2; }
                a->sets[a->n_sets++] = v;
            }
        } else if (!strncmp(s, "--out=", 6)) a->out = s + 6;
        else if (!strncmp(s, "--set=", 6)) {
            if (a->n_sets >= FA_CLI_MAX_SETS) { fprintf(stderr, "--set: error: more than %d overrides\n", FA_CLI_MAX_SETS); return 2; }
            a->sets[a->n_sets++] = s + 6;
        } else if (!strcmp(s, "--quiet") || !strcmp(s, "-q")) a->quiet = 1;
        else if (!strcmp(s, "--man")) a->man = 1;
        else if (s[0] == '-' && s[1]) {
            fprintf(stderr, "flexarm-run: error: unknown option '%s' (see --help)\n", s);
            return 2;
        } else if (!a->config) a->config = s;
        else { fprintf(stderr, "flexarm-run: error: unexpected argument '%s' (one CONFIG only)\n", s); return 2; }
    }
    return 0;
}

int fa_cli_load(const fa_cli_args *a, fa_config *cfg)
{
    char err[1024];
    struct stat sb;
    if (!a->config) { fprintf(stderr, "flexarm-run: error: no CONFIG given (see --help)\n"); return 2; }
    if (stat(a->config, &sb) == 0 && S_ISDIR(sb.st_mode)) {
        fprintf(stderr, "%s: error: is a directory, not a config file\n", a->config);
        return 2;
    }
    if (fa_config_load(cfg, a->config, a->sets, a->n_sets, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    return 0;
}

static int cmd_run(int argc, char **argv)
{
    fa_cli_args a;
    fa_config *cfg = malloc(sizeof *cfg);
    fa_controllers ctl;
    fa_arm arm;
    fa_sim sim;
    fa_sim_opts so;
    fa_metrics m;
    char err[1024], dir[FA_NAME_MAX * 2], path[FA_NAME_MAX * 3];
    int rc;
    if (!cfg) return 1;
    if ((rc = fa_cli_parse_common(argc, argv, &a)) || (rc = fa_cli_load(&a, cfg))) { free(cfg); return rc; }
    if (a.emit_header) { fprintf(stderr, "flexarm-run: error: --emit-header belongs to 'design'\n"); free(cfg); return 2; }
    fa_config_arm(cfg, &arm);
    if (fa_controllers_build(cfg, &arm, &ctl, err, sizeof err)) { fprintf(stderr, "%s\n", err); free(cfg); return 2; }
    if (cfg->target == FA_TARGET_RIG) {   /* the same experiment against the rig of [rig] device */
        free(cfg);
        return fa_cli_rig(argc, argv);
    }
    if (a.device) {
        fprintf(stderr, "flexarm-run: error: --device needs [experiment] target = rig (or 'flexarm-run rig')\n");
        free(cfg);
        return 2;
    }
    fa_config_sim_opts(cfg, &so);
    if (fa_sim_init(&sim, &arm, &so, err, sizeof err)) { fprintf(stderr, "%s: %s\n", cfg->path, err); free(cfg); return 1; }
    if (a.out) snprintf(dir, sizeof dir, "%s", a.out);
    else snprintf(dir, sizeof dir, "out/%s", cfg->name);
    if (fa_cli_mkdir_p(dir)) {
        fprintf(stderr, "flexarm-run: error: cannot create output directory '%s': %s\n", dir, strerror(errno));
        fa_sim_free(&sim);
        free(cfg);
        return 1;
    }
    FILE *trace = NULL;
    if (cfg->write_trace) {
        snprintf(path, sizeof path, "%s/trace.csv", dir);
        trace = fopen(path, "w");
        if (!trace) { fprintf(stderr, "flexarm-run: error: cannot write %s: %s\n", path, strerror(errno)); fa_sim_free(&sim); free(cfg); return 1; }
    }
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {trace, cfg->trace_decimate, a.quiet, !a.quiet && isatty(2) && cfg->sim_duration > 20.0};
    rc = fa_run(cfg, &ctl, &io, &ro, &m, err, sizeof err);
    if (trace && fclose(trace)) { fprintf(stderr, "flexarm-run: error: writing %s failed\n", path); rc = 1; }
    snprintf(path, sizeof path, "%s/summary.ini", dir);
    FILE *sf = fopen(path, "w");
    if (!sf) { fprintf(stderr, "flexarm-run: error: cannot write %s: %s\n", path, strerror(errno)); rc = 1; }
    else {
        fa_metrics_write_ini(sf, cfg, &ctl, &m);
        fprintf(sf, "status = %s\n", rc ? "failed" : "ok");
        if (fclose(sf)) { fprintf(stderr, "flexarm-run: error: writing %s failed\n", path); rc = 1; }
    }
    if (rc) fprintf(stderr, "%s: %s\n", cfg->path, err);
    else if (!a.quiet) {
        fa_metrics_print(stdout, cfg, &m);
        printf("  wrote %s/trace.csv and %s/summary.ini\n", dir, dir);
    }
    fa_sim_free(&sim);
    free(cfg);
    return rc;
}

static int cmd_config_doc(int argc, char **argv)
{
    fa_cli_args a;
    int rc = fa_cli_parse_common(argc, argv, &a);
    if (rc) return rc;
    if (a.man) fa_config_write_doc_man(stdout);
    else fa_config_write_doc_markdown(stdout);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) { usage(stderr); return 2; }
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) { usage(stdout); return 0; }
        if (!strcmp(argv[i], "--version")) { printf("flexarm-run %s\n", FLEXARM_VERSION_STRING); return 0; }
    }
    const char *cmd = argv[1];
    if (!strcmp(cmd, "run")) return cmd_run(argc - 2, argv + 2);
    if (!strcmp(cmd, "design")) return fa_cli_design(argc - 2, argv + 2);
    if (!strcmp(cmd, "config-doc")) return cmd_config_doc(argc - 2, argv + 2);
    for (size_t k = 0; k < fa_cli_n_extra; k++)
        if (!strcmp(cmd, fa_cli_extra[k].name)) return fa_cli_extra[k].fn(argc - 2, argv + 2);
    return cmd_run(argc - 1, argv + 1);
}

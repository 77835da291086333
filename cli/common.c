/* SPDX-License-Identifier: GPL-3.0-or-later */
/* common.c - what every flexarm-run subcommand shares: option parsing, config loading,
 * output directories.  Options follow getopt_long: --opt VALUE, --opt=VALUE, unique prefixes,
 * `--` ends the options. The subcommands depend on this file and main.c on them, never back. */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "analysis/loop_model.h"
#include "cli.h"
#include "config/config.h"
#include "config/ini.h"
#include "base/outfile.h"
#include "run/run.h"
#include "sim/sim.h"

int fa_cli_out_dir(const fa_cli_args *a, const fa_config *cfg, char *dir, size_t len)
{
    int n = a->out ? snprintf(dir, len, "%s", a->out) : snprintf(dir, len, "out/%s", cfg->name);
    if (n < 0 || (size_t)n >= len || (size_t)n + 32 > FA_PATH_MAX) {
        fprintf(stderr, "flexarm-run: error: the output directory is longer than %d characters\n", FA_PATH_MAX - 32);
        return 2;
    }
    if (!dir[0]) { fprintf(stderr, "flexarm-run: error: --out is empty\n"); return 2; }
    return 0;
}

static void fa__on_stop(int sig) { fa_run_stop = sig; }

void fa_cli_catch_stop(int on)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sigemptyset(&sa.sa_mask);
    sa.sa_handler = on ? fa__on_stop : SIG_DFL;
    sa.sa_flags = on ? SA_RESETHAND : 0;   /* a second signal ends the program at once */
    if (on) fa_run_stop = 0;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

int fa_cli_mkdir_p(const char *path)
{
    char *tmp = strdup(path);
    int rc;
    if (!tmp) return -1;
    for (char *p = tmp + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(tmp, 0777) && errno != EEXIST) { free(tmp); return -1; }
        *p = '/';
    }
    rc = mkdir(tmp, 0777) && errno != EEXIST ? -1 : 0;
    free(tmp);
    return rc;
}

static const struct option fa__long_opts[] = {
    {"out", required_argument, NULL, 'o'},         {"set", required_argument, NULL, 's'},
    {"emit-header", required_argument, NULL, 'e'}, {"device", required_argument, NULL, 'd'},
    {"quiet", no_argument, NULL, 'q'},             {"man", no_argument, NULL, 'm'},
    {"pty", no_argument, NULL, 'p'},               {"lockstep", no_argument, NULL, 'l'},
    {"fault", required_argument, NULL, 'f'},       {"list-keys", no_argument, NULL, 'k'},
    {"json", required_argument, NULL, 'j'},        {"cmsis", no_argument, NULL, 'c'},
    {"modes", required_argument, NULL, 'M'},       {"friction", required_argument, NULL, 'F'},
    {"current-step", required_argument, NULL, 'C'},  {"start-angle", required_argument, NULL, 'A'},
    {"accept-design-mismatch", no_argument, NULL, 'D'}, {"clear-fault", no_argument, NULL, 'X'},
    {"sessions", required_argument, NULL, 'S'},    {"live", optional_argument, NULL, 'L'},
    {"realtime", no_argument, NULL, 'R'},
    {"cpu", required_argument, NULL, 'U'},
    {NULL, 0, NULL, 0},
};

static unsigned fa__opt_bit(int c)
{
    switch (c) {
    case 'o': return FA_OPT_OUT;
    case 's': return FA_OPT_SET;
    case 'e': return FA_OPT_EMIT_HEADER;
    case 'd': return FA_OPT_DEVICE;
    case 'q': return FA_OPT_QUIET;
    case 'm': return FA_OPT_MAN;
    case 'p': return FA_OPT_PTY;
    case 'l': return FA_OPT_LOCKSTEP;
    case 'f': return FA_OPT_FAULT;
    case 'k': return FA_OPT_LIST_KEYS;
    case 'j': return FA_OPT_JSON;
    case 'c': return FA_OPT_CMSIS;
    case 'M': case 'F': case 'C': return FA_OPT_IDENTIFY;
    case 'A': return FA_OPT_START_ANGLE;
    case 'D': case 'X': return FA_OPT_RIG_SAFETY;
    case 'S': return FA_OPT_SESSIONS;
    case 'L': return FA_OPT_LIVE;
    case 'R': return FA_OPT_REALTIME;
    case 'U': return FA_OPT_CPU;
    default: return 0;
    }
}

/* The option as the user wrote it, without any =VALUE, for messages. */
static const char *fa__opt_text(const char *arg, char *buf, size_t len)
{
    snprintf(buf, len, "%.*s", (int)strcspn(arg, "="), arg);
    return buf;
}

int fa_cli_parse_common(int argc, char **argv, const char *cmd, unsigned allowed, fa_cli_args *a)
{
    char name[64];
    memset(a, 0, sizeof *a);
    /* getopt_long wants argv[0] to be a program name: argv[-1] is the command word (or the
     * program itself for the implicit `run`) */
    char **av = argv - 1;
    int ac = argc + 1, c;
    optind = 0;   /* full re-initialisation: `run` may hand the same words to `rig` */
    opterr = 0;
    while ((c = getopt_long(ac, av, ":q", fa__long_opts, NULL)) != -1) {
        const char *word = av[optind - 1];
        if (c == '?') {
            fprintf(stderr, "flexarm-run: error: unknown option '%s' (see --help)\n",
                    optopt && optopt != '?' ? (snprintf(name, sizeof name, "-%c", optopt), name) : fa__opt_text(word, name, sizeof name));
            return 2;
        }
        if (c == ':') {
            fprintf(stderr, "flexarm-run: error: %s needs a value\n", fa__opt_text(word, name, sizeof name));
            return 2;
        }
        if (!(allowed & fa__opt_bit(c))) {
            fprintf(stderr, "flexarm-run: error: %s does not apply to '%s' (see --help)\n", fa__opt_text(word, name, sizeof name), cmd);
            return 2;
        }
        if (optarg && !*optarg && c != 's') {   /* --opt= or --opt '': the option is the word before '' */
            const char *opt = word == optarg && optind >= 2 ? av[optind - 2] : word;
            fprintf(stderr, "flexarm-run: error: %s needs a value\n", fa__opt_text(opt, name, sizeof name));
            return 2;
        }
        switch (c) {
        case 'o': a->out = optarg; break;
        case 'e': a->emit_header = optarg; break;
        case 'd': a->device = optarg; break;
        case 'q': a->quiet = 1; break;
        case 'm': a->man = 1; break;
        case 'p': a->pty = 1; break;
        case 'l': a->lockstep = 1; break;
        case 'k': a->list_keys = 1; break;
        case 'j': a->json = optarg; break;
        case 'c': a->cmsis = 1; break;
        case 'M': a->id_modes = optarg; break;
        case 'F': a->id_friction = optarg; break;
        case 'C': a->id_step = optarg; break;
        case 'A': a->start_angle = optarg; break;
        case 'D': a->accept_design_mismatch = 1; break;
        case 'X': a->clear_fault = 1; break;
        case 'S': a->sessions = optarg; break;
        case 'L': a->live = optarg ? optarg : "window"; break;
        case 'R': a->realtime = 1; break;
        case 'U': a->cpu = optarg; break;
        case 's':
            if (a->n_sets >= FA_CLI_MAX_SETS) { fprintf(stderr, "--set: error: more than %d overrides\n", FA_CLI_MAX_SETS); return 2; }
            a->sets[a->n_sets++] = optarg;
            break;
        case 'f':
            if (a->n_faults >= FA_CLI_MAX_FAULTS) { fprintf(stderr, "--fault: error: at most %d faults\n", FA_CLI_MAX_FAULTS); return 2; }
            a->faults[a->n_faults++] = optarg;
            break;
        }
    }
    for (int i = optind; i < ac; i++) {
        if (!(allowed & FA_OPT_CONFIG)) {
            fprintf(stderr, "flexarm-run: error: '%s' takes no CONFIG (unexpected argument '%s')\n", cmd, av[i]);
            return 2;
        }
        if (!a->config) a->config = av[i];
        else { fprintf(stderr, "flexarm-run: error: unexpected argument '%s' (one CONFIG only)\n", av[i]); return 2; }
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
    for (int i = 0; i < a->n_sets; i++) {   /* the same key twice on the command line: neither silently wins */
        const char *s = a->sets[i], *dot = strchr(s, '.'), *eq = strchr(s, '=');
        if (!dot || !eq || dot > eq) continue;   /* malformed: fa_config_load says so */
        for (int j = 0; j < i; j++)
            if (!strncmp(a->sets[j], s, (size_t)(eq - s) + 1)) {
                char x[256], y[256];
                fprintf(stderr, "--set: error: [%.*s] %.*s is given twice: '%s' (--set %d) and '%s' (--set %d); give it once\n",
                        (int)(dot - s), s, (int)(eq - dot - 1), dot + 1, fa_ini_escape(a->sets[j], x, sizeof x), j + 1,
                        fa_ini_escape(s, y, sizeof y), i + 1);
                return 2;
            }
    }
    if (fa_config_load_designed(cfg, a->config, a->sets, a->n_sets, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    fputs(cfg->warnings, stderr);
    /* a plant the exact simulator refuses (sim/sim.h FA_SIM_MAX_SUBSTEPS) is a config error
     * at its likeliest line, before any design simulates it */
    if (cfg->sim_method == FA_SIM_EXACT) {
        fa_arm arm;
        fa_sim sim;
        fa_sim_opts so;
        char why[768];
        fa_config_arm(cfg, &arm);
        fa_config_sim_opts(cfg, &so);
        if (fa_sim_init(&sim, &arm, &so, why, sizeof why) == 0) fa_sim_free(&sim);
        else if (strstr(why, "too stiff")) {
            const char *w = strncmp(why, "simulator: ", 11) ? why : why + 11;
            int by_v = arm.motor.J > 0.0 && arm.motor.V / arm.motor.J >= 0.5 * sim.gen_norm;
            fa_config_error_at(cfg, by_v ? "motor" : "beam", by_v ? "V" : "A", err, sizeof err, "%s", w);
            fprintf(stderr, "%s\n", err);
            return 2;
        }
    }
    return 0;
}


/* An ideal design refused as unstable as it runs: whether [scheme] design_on = real finds a
 * stable loop, one line to f. */
void fa_cli_real_hint(const fa_config *cfg, const fa_arm *arm, FILE *f)
{
    int designed = (cfg->scheme_type == 3 && cfg->controller == FA_CTRL_LQR) ||
                   ((cfg->scheme_type == 1 || cfg->scheme_type == 2) && cfg->controller == FA_CTRL_POLE_PLACEMENT);
    if (cfg->design_on != FA_DESIGN_ON_IDEAL || cfg->exp_kind != FA_EXP_TIP_TRAJECTORY) return;
    if (!designed) {
        fprintf(f, "%s: note: [scheme] design_on = real designs on the loop as it runs, for controller = lqr (scheme 3) "
                   "or pole_placement (schemes 1, 2); this controller is given\n", cfg->path);
        return;
    }
    fa_config *c = malloc(sizeof *c);
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_loop_model *m = malloc(sizeof *m);
    char err[1024];
    if (c && ctl && m) {
        *c = *cfg;
        c->design_on = FA_DESIGN_ON_REAL;
        c->allow_unstable = 1;
        if (fa_controllers_build(c, arm, ctl, err, sizeof err) == 0 && fa_loop_model_build(c, arm, ctl, m, err, sizeof err) == 0)
            fprintf(f, "%s: note: [scheme] design_on = real %s (spectral radius %.6f as it runs)\n", cfg->path,
                    m->rho < 1.0 ? "finds a stable loop" : "finds no stable loop either", m->rho);
        else
            fprintf(f, "%s: note: [scheme] design_on = real finds no stable loop either: %s\n", cfg->path, err);
    }
    free(c);
    free(ctl);
    free(m);
}

int fa_cli_check_loop(const fa_config *cfg, const fa_arm *arm, const fa_controllers *ctl)
{
    return fa_cli_check_loop_rho(cfg, arm, ctl, NULL, NULL);
}

int fa_cli_check_loop_rho(const fa_config *cfg, const fa_arm *arm, const fa_controllers *ctl, double *rho, double *T)
{
    char err[1024];
    fa_loop_model *m = malloc(sizeof *m);
    int rc = 0;
    if (!m) return 1;
    int built = fa_loop_model_build(cfg, arm, ctl, m, err, sizeof err);
    if (built == 2) {   /* out of range: a config error */
        fprintf(stderr, "%s\n", err);
        rc = 2;
    } else if (built) {
        fprintf(stderr, "%s: warning: the loop could not be modelled, so its stability is not checked: %s\n", cfg->path, err);
    } else if (fa_loop_model_check(cfg, m, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        fa_cli_real_hint(cfg, arm, stderr);
        rc = 2;
    } else if (rho && T) {
        *rho = m->rho;
        *T = m->T_outer;
    }
    free(m);
    return rc;
}

/* a plot script NAME: $FLEXARM_SCRIPTS, next to the binary (build/../scripts), or installed */
int fa_cli_find_script(const char *name, char *path, size_t len)
{
    const char *env = getenv("FLEXARM_SCRIPTS");
    if (env && *env) {
        snprintf(path, len, "%s/%s", env, name);
        return access(path, R_OK);
    }
    char exe[PATH_MAX];
    ssize_t k = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (k <= 0) return -1;
    exe[k] = 0;
    char *slash = strrchr(exe, '/');
    if (!slash) return -1;
    *slash = 0;
    static const char *const rel[] = {"../scripts", "../share/flexarm/scripts"};
    for (size_t i = 0; i < sizeof rel / sizeof rel[0]; i++) {
        snprintf(path, len, "%s/%s/%s", exe, rel[i], name);
        if (access(path, R_OK) == 0) return 0;
    }
    return -1;
}

/* gnuplot -e "NAME='VALUE'; ..." SCRIPT for the NULL-terminated name/value pairs of vars
 * (quotes doubled); its messages to log when log is not NULL (never through a symlink).
 * 0, 1 when gnuplot failed, -1 when it is not there. */
pid_t fa_cli_gnuplot_start(const char *script, const char *const *vars, const char *log)
{
    size_t n = 1;
    for (const char *const *v = vars; *v; v++) n += 2 * strlen(*v) + 8;
    char *expr = malloc(n), *o = expr;
    if (!expr) return -1;
    for (const char *const *v = vars; v[0] && v[1]; v += 2) {
        o += sprintf(o, "%s%s='", v == vars ? "" : "; ", v[0]);
        for (const char *s = v[1]; *s; s++) {
            if (*s == '\'') *o++ = '\'';
            *o++ = *s;
        }
        *o++ = '\'';
    }
    *o = 0;
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) { free(expr); return -1; }
    if (pid == 0) {
        if (log) {
            char e[256];
            FILE *lf = fa_outfile_open_in_place(log, e, sizeof e);
            if (lf) dup2(fileno(lf), 2);
        }
        execlp("gnuplot", "gnuplot", "-e", expr, script, (char *)NULL);
        _exit(127);
    }
    free(expr);
    return pid;
}

int fa_cli_gnuplot_wait(pid_t pid)
{
    int st;
    if (pid < 0 || waitpid(pid, &st, 0) < 0) return 1;
    if (WIFEXITED(st) && WEXITSTATUS(st) == 127) return -1;
    return WIFEXITED(st) && WEXITSTATUS(st) == 0 ? 0 : 1;
}

int fa_cli_gnuplot(const char *script, const char *const *vars, const char *log)
{
    return fa_cli_gnuplot_wait(fa_cli_gnuplot_start(script, vars, log));
}

int fa_cli_plots_commit(const char *pd, const char *dir, int g, const char *script, const char *const *expected,
                        const char *const *also)
{
    char err[2 * FA_PATH_MAX + 512];
    int rc = 0;
    if (g < 0) rc = -1;
    else if (g > 0) {   /* the plot it did not write whole, if one; else that it failed */
        if (fa_outdir_tmp_check(pd, dir, expected, err, sizeof err) == 0)
            snprintf(err, sizeof err, "flexarm-run: error: cannot write the plots in %s: gnuplot failed on %s", dir, script);
        else {
            size_t l = strlen(err);
            snprintf(err + l, sizeof err - l, " (gnuplot failed on %s)", script);
        }
        fprintf(stderr, "%s\n", err);
        rc = 1;
    } else if (fa_outdir_tmp_commit(pd, dir, expected, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        rc = 1;
    }
    fa_outdir_tmp_discard(pd, expected);   /* (gone already after a commit: then a no-op) */
    if (also) fa_outdir_tmp_discard(pd, also);
    return rc;
}

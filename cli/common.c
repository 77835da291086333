/* SPDX-License-Identifier: GPL-3.0-or-later */
/* common.c - what every flexarm-run subcommand shares: option parsing, config loading,
 * output directories. The subcommands depend on this file and main.c on them, never back. */
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "config/config.h"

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


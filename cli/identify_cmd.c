/* SPDX-License-Identifier: GPL-3.0-or-later */
/* flexarm-run identify CONFIG [--modes FILE] [--friction FILE] [--current-step FILE] [--out DIR]:
 * fit the arm's modes, friction and K/J from measured CSV traces (src/identify), write a report,
 * suggested config lines and gnuplot plots of fit against data. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <sys/wait.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "config/ini.h"
#include "base/outfile.h"
#include "design/design.h"
#include "identify/identify.h"
#include "run/run.h"

typedef struct {
    int n;
    double *t, *a, *b;   /* time and up to two columns */
} fa__series;

static void fa__series_free(fa__series *s) { free(s->t); free(s->a); free(s->b); memset(s, 0, sizeof *s); }

/* Read columns t_s and ca (and cb) of a CSV with a header line (a flexarm trace.csv, or any
 * CSV with these column names).  0, or 2 with a FILE:LINE message. */
static int fa__read_csv(const char *path, const char *ca, const char *cb, fa__series *s)
{
    FILE *f = fopen(path, "r");
    char line[8192];
    int it = -1, ia = -1, ib = -1, cap = 0, lineno = 1;
    memset(s, 0, sizeof *s);
    if (!f) { fprintf(stderr, "%s: error: cannot read: %s\n", path, strerror(errno)); return 2; }
    if (!fgets(line, sizeof line, f)) { fprintf(stderr, "%s: error: empty file\n", path); fclose(f); return 2; }
    {
        int col = 0;
        for (char *tok = strtok(line, ",\r\n"); tok; tok = strtok(NULL, ",\r\n"), col++) {
            if (!strcmp(tok, "t_s")) it = col;
            if (!strcmp(tok, ca)) ia = col;
            if (cb && !strcmp(tok, cb)) ib = col;
        }
    }
    if (it < 0 || ia < 0 || (cb && ib < 0)) {
        fprintf(stderr, "%s:1: error: needs the columns t_s, %s%s%s (a flexarm trace.csv header)\n", path, ca, cb ? ", " : "",
                cb ? cb : "");
        fclose(f);
        return 2;
    }
    while (fgets(line, sizeof line, f)) {
        double v[64];
        int col = 0;
        char *p = line, *end;
        lineno++;
        if (line[0] == '\n' || line[0] == '#') continue;
        while (col < 64) {
            v[col++] = strtod(p, &end);
            if (end == p) { col = -1; break; }
            p = end;
            if (*p != ',') break;
            p++;
        }
        if (col < 0 || col <= it || col <= ia || (cb && col <= ib) || !isfinite(v[it]) || !isfinite(v[ia]) || (cb && !isfinite(v[ib]))) {
            fprintf(stderr, "%s:%d: error: not a row of numbers\n", path, lineno);
            fclose(f);
            fa__series_free(s);
            return 2;
        }
        if (s->n == cap) {
            cap = cap ? 2 * cap : 4096;
            double *nt = realloc(s->t, sizeof(double) * (size_t)cap), *na = realloc(s->a, sizeof(double) * (size_t)cap),
                   *nb = realloc(s->b, sizeof(double) * (size_t)cap);
            if (nt) s->t = nt;
            if (na) s->a = na;
            if (nb) s->b = nb;
            if (!nt || !na || !nb) { fprintf(stderr, "%s: error: out of memory\n", path); fclose(f); fa__series_free(s); return 1; }
        }
        s->t[s->n] = v[it];
        s->a[s->n] = v[ia];
        s->b[s->n] = cb ? v[ib] : 0.0;
        s->n++;
    }
    fclose(f);
    return 0;
}

/* what identify writes in its directory; each file complete or absent (base/outfile.h) */
static const char *const fa__id_names[] = {
    "identify.txt", "identify.ini", "identify.gp", "friction.dat", "current_step.dat", "modes.dat", NULL,
};
static const char *const fa__id_plots[] = {"friction.png", "current_step.png", "modes.png", NULL};

/* t, data, fit for gnuplot; -1 with the message printed */
static int fa__write_dat(const char *dir, const char *name, const fa__series *s, const double *data, const double *fit)
{
    char file[64], err[FA_PATH_MAX + 256];
    fa_outfile o;
    snprintf(file, sizeof file, "%s.dat", name);
    if (fa_outfile_open(&o, dir, file, err, sizeof err)) { fprintf(stderr, "%s\n", err); return -1; }
    fprintf(o.f, "# t_s data fit\n");
    for (int i = 0; i < s->n; i++) fprintf(o.f, "%.9g %.12g %.12g\n", s->t[i], data[i], fit[i]);
    if (fa_outfile_commit(&o, err, sizeof err)) { fprintf(stderr, "%s\n", err); return -1; }
    return 0;
}

/* The fits, each from its CSV: a paragraph of the report (rep), config lines (ini), a .dat of
 * fit against data and its plot (gp).  Each sets *rc and returns 1 when identify stops there
 * (the CSV or the fit failed), 0 to go on (*rc = 1 when a .dat could not be written). */
static int fa__id_friction(const fa_cli_args *a, const fa_config *cfg, const char *dir, FILE *rep, FILE *ini, FILE *gp,
                           double *coulomb_A, int *rc)
{
    char err[FA_PATH_MAX + 256];
    fa__series s;
    fa_friction_fit f;
    if ((*rc = fa__read_csv(a->id_friction, "theta_m_rad", "current_A", &s))) return 1;
    if (fa_identify_friction(s.t, s.a, s.b, s.n, &f, err, sizeof err)) {
        fprintf(stderr, "%s: error: %s\n", a->id_friction, err);
        fa__series_free(&s);
        *rc = 1;
        return 1;
    }
    *coulomb_A = 0.5 * (f.coulomb_pos_A + f.coulomb_neg_A);
    double K = cfg->motor_K;
    fprintf(rep, "\nFriction (%s, %d samples in motion at a constant current, residual %.3g A):\n", a->id_friction, f.n_used, f.rms);
    fprintf(rep, "  Coulomb  +%.6g A / -%.6g A  = %.6g / %.6g N m with K = %g N m/A   (config: %.6g / %.6g N m)\n",
            f.coulomb_pos_A, f.coulomb_neg_A, K * f.coulomb_pos_A, K * f.coulomb_neg_A, K, cfg->coulomb_pos, cfg->coulomb_neg);
    fprintf(rep, "  viscous  %.6g A s/rad = %.6g N m s/rad   (config: V + viscous = %.6g)\n", f.viscous_A, K * f.viscous_A,
            cfg->motor_V + cfg->friction_viscous);
    fprintf(rep, "  inertia  %.6g A s^2/rad: K/J = %.6g rad/(A s^2)   (config: %.6g)\n", f.inertia_A,
            f.inertia_A > 0 ? 1.0 / f.inertia_A : NAN, cfg->motor_K / cfg->motor_J);
    fprintf(ini, "[friction]\ncoulomb_pos = %.6g\ncoulomb_neg = %.6g\n[motor]\nV = %.6g\n", K * f.coulomb_pos_A,
            K * f.coulomb_neg_A, K * f.viscous_A);
    /* the model's current along the trace: the plot compares it with the measured one */
    {
        double *w = calloc((size_t)s.n, sizeof(double)), *fit = calloc((size_t)s.n, sizeof(double));
        for (int i = 1; i + 1 < s.n && w && fit; i++) w[i] = (s.a[i + 1] - s.a[i - 1]) / (s.t[i + 1] - s.t[i - 1]);
        for (int i = 2; i + 2 < s.n && w && fit; i++) {
            double acc = (w[i + 1] - w[i - 1]) / (s.t[i + 1] - s.t[i - 1]);
            fit[i] = (w[i] > 0 ? f.coulomb_pos_A : w[i] < 0 ? -f.coulomb_neg_A : 0.0) + f.viscous_A * w[i] + f.inertia_A * acc;
        }
        if (w && fit && fa__write_dat(dir, "friction", &s, s.b, fit)) *rc = 1;
        free(w);
        free(fit);
    }
    fprintf(gp, "set output outdir.'/friction.png'\nset title 'friction: measured current and the fitted model'\nset xlabel 't [s]'\n"
                "set ylabel 'current [A]'\nplot 'friction.dat' u 1:2 w l t 'measured', '' u 1:3 w l t 'fit: F/K sign(w) + (V/K) w + (J/K) dw/dt'\n");
    fa__series_free(&s);
    return 0;
}

static int fa__id_step(const fa_cli_args *a, const fa_config *cfg, const char *dir, FILE *rep, FILE *ini, FILE *gp,
                           double *coulomb_A, int *rc)
{
    char err[FA_PATH_MAX + 256];
    fa__series s;
    fa_step_fit f;
    if ((*rc = fa__read_csv(a->id_step, "theta_m_rad", "current_A", &s))) return 1;
    if (!a->id_friction) *coulomb_A = 0.5 * (cfg->coulomb_pos + cfg->coulomb_neg) / cfg->motor_K;
    if (fa_identify_current_step(s.t, s.a, s.b, s.n, *coulomb_A, &f, err, sizeof err)) {
        fprintf(stderr, "%s: error: %s\n", a->id_step, err);
        fa__series_free(&s);
        *rc = 1;
        return 1;
    }
    fprintf(rep, "\nCurrent step (%s: %.6g A, Coulomb %.6g A %s, residual %.3g rad):\n", a->id_step, f.i0, *coulomb_A,
            a->id_friction ? "from the friction fit" : "from the config", f.rms);
    fprintf(rep, "  K/J = %.6g rad/(A s^2)   (config: %.6g)\n  V/J = %.6g 1/s   (config: %.6g)\n", f.K_over_J,
            cfg->motor_K / cfg->motor_J, f.V_over_J, (cfg->motor_V + cfg->friction_viscous) / cfg->motor_J);
    fprintf(rep, "  with K = %g N m/A: J = %.6g kg m^2, V = %.6g N m s/rad\n", cfg->motor_K, cfg->motor_K / f.K_over_J,
            cfg->motor_K / f.K_over_J * f.V_over_J);
    fprintf(ini, "[motor]\nJ = %.6g\n; V from the step: %.6g\n", cfg->motor_K / f.K_over_J, cfg->motor_K / f.K_over_J * f.V_over_J);
    double *fit = malloc(sizeof(double) * (size_t)s.n);
    if (fit) {
        for (int i = 0; i < s.n; i++) fit[i] = fa_step_eval(&f, s.t[i]);
        if (fa__write_dat(dir, "current_step", &s, s.a, fit)) *rc = 1;
        free(fit);
    }
    fprintf(gp, "set output outdir.'/current_step.png'\nset title 'current step: motor angle and the fitted first-order motor'\n"
                "set xlabel 't [s]'\nset ylabel 'motor angle [rad]'\n"
                "plot 'current_step.dat' u 1:2 w p pt 7 ps 0.3 t 'measured', '' u 1:3 w l t 'fit'\n");
    fa__series_free(&s);
    return 0;
}

static int fa__id_modes(const fa_cli_args *a, const fa_config *cfg, const char *dir, FILE *rep, FILE *ini, FILE *gp,
                           int have_d, const fa_design *d, int *rc)
{
    char err[FA_PATH_MAX + 256];
    fa__series s;
    fa_modes_fit f;
    int n = fa_config_n_masses(cfg);
    if ((*rc = fa__read_csv(a->id_modes, "tip_rad", NULL, &s))) return 1;
    if (fa_identify_modes(s.t, s.a, s.n, n, &f, err, sizeof err)) {
        fprintf(stderr, "%s: error: %s\n", a->id_modes, err);
        fa__series_free(&s);
        *rc = 1;
        return 1;
    }
    fprintf(rep, "\nModes of the beam (%s, tip, %d mode%s, residual %.3g rad of %.3g rad RMS):\n", a->id_modes, n, n > 1 ? "s" : "",
            f.rms, f.rms_data);
    int unsupported = 0;
    for (int k = 0; k < n; k++) {
        fprintf(rep, "  omega_%d = %.6g ± %.3g rad/s (%.5g Hz), damping ratio %.4g ± %.3g (95 %%); its part %.3g rad RMS%s"
                     "   (FFT start %.5g rad/s", k + 1, f.omega[k], 1.96 * f.omega_se[k], f.omega[k] / (2 * M_PI), f.zeta[k],
                1.96 * f.zeta_se[k], f.part_rms[k], f.supported[k] ? "" : ", NOT SUPPORTED by the data", f.omega_fft[k]);
        if (have_d && k < d->n_modes) fprintf(rep, "; config: %.6g rad/s, %.4g", d->omega[k], fa_print_clean(d->zeta[k], 1e-12));
        fprintf(rep, ")\n");
        if (!f.supported[k]) {
            fprintf(stderr, "%s: warning: mode %d (%.5g rad/s) is not supported by the data: its part of the trace is "
                            "%.3g rad RMS against a residual of %.3g rad RMS, its frequency ± %.3g rad/s (95 %%); the trace "
                            "may hold fewer modes than the config's %d\n", a->id_modes, k + 1, f.omega[k], f.part_rms[k],
                    f.rms, 1.96 * f.omega_se[k], n);
            unsupported++;
        }
    }
    if (unsupported)
        fprintf(rep, "  %d of the %d modes are not supported (a part of the trace below %.3g x the residual, or a "
                     "95 %% interval of the frequency wider than %.3g of it)\n", unsupported, n,
                (double)FA_ID_MODE_PART, (double)FA_ID_MODE_CI);
    fprintf(ini, "; residual %.6g rad RMS of %.6g rad RMS\n", f.rms, f.rms_data);
    if (n == 1) {
        double w2 = f.omega[0] * f.omega[0];
        fprintf(ini, "[beam]\nmodel = transfer_function\nnum = %.6g\nden = 1 %.6g %.6g\n", w2, 2 * f.zeta[0] * f.omega[0], w2);
    } else {
        fprintf(ini, "; beam modes [rad/s]:");
        for (int k = 0; k < n; k++) fprintf(ini, " %.6g (zeta %.4g)", f.omega[k], f.zeta[k]);
        fprintf(ini, "\n");
    }
    double *fit = malloc(sizeof(double) * (size_t)s.n);
    if (fit) {
        for (int i = 0; i < s.n; i++) fit[i] = fa_modes_eval(&f, s.t[i]);
        if (fa__write_dat(dir, "modes", &s, s.a, fit)) *rc = 1;
        free(fit);
    }
    fprintf(gp, "set output outdir.'/modes.png'\nset title 'free oscillation: tip angle and the fitted modes'\nset xlabel 't [s]'\n"
                "set ylabel 'tip angle [rad]'\nplot 'modes.dat' u 1:2 w p pt 7 ps 0.3 t 'measured', '' u 1:3 w l t 'fit'\n");
    fa__series_free(&s);
    return 0;
}

/* The PNGs, when gnuplot is there, and the closing line: 0, or 1 with the message printed
 * when one of them is not written whole (base/png.h) or gnuplot failed. */
static int fa__id_plots_render(const char *dir, size_t dirsize, const fa_cli_args *a)
{
    char err[FA_PATH_MAX + 256];
    int rc = 0;
    const char *expected[4];
    int ne = 0;
    if (a->id_friction) expected[ne++] = "friction.png";
    if (a->id_step) expected[ne++] = "current_step.png";
    if (a->id_modes) expected[ne++] = "modes.png";
    expected[ne] = NULL;
    /* the PNGs, when gnuplot is there, into a private directory and renamed out of it: the
     * directory goes to the shell as $1, quoted; the private one's name as $2 */
    char *pd = fa_outdir_tmp_make(dir, err, sizeof err);
    char *q = malloc(4 * dirsize), *sh = malloc(4 * dirsize + 256);
    int g = -1;
    if (pd && q && sh) {
        size_t k = 0;
        for (const char *p = dir; *p; p++) {
            if (*p == '\'') { memcpy(q + k, "'\\''", 4); k += 4; }
            else q[k++] = *p;
        }
        q[k] = '\0';
        snprintf(sh, 4 * dirsize + 256, "sh -c '{ command -v gnuplot >/dev/null 2>&1 || exit 127; } && cd \"$1\" && "
                 "gnuplot -e \"outdir=\\\"$2\\\"\" identify.gp' sh '%s' '%s'", q, strrchr(pd, '/') + 1);
        int st = system(sh);
        g = st != -1 && WIFEXITED(st) && WEXITSTATUS(st) == 127 ? -1 : st == 0 ? 0 : 1;
        g = fa_cli_plots_commit(pd, dir, g, "identify.gp", expected, fa__id_plots);
        if (g > 0) rc = 1;
    } else {
        fprintf(stderr, "%s\n", pd ? "flexarm-run: error: out of memory" : err);
        if (pd) fa_outdir_tmp_discard(pd, fa__id_plots);
        rc = 1;
    }
    free(pd); free(q); free(sh);
    if (!a->quiet && !rc)
        printf("\nwrote %s/: identify.txt, identify.ini, the fits as .dat, identify.gp%s\n", dir,
               g == 0 ? " and its PNGs" : " (no PNGs: gnuplot is not installed)");
    return rc;
}

int fa_cli_identify(int argc, char **argv)
{
    fa_cli_args a;
    fa_config *cfg = malloc(sizeof *cfg);
    fa_design *d = malloc(sizeof *d);
    fa_arm arm;
    char dir[FA_PATH_MAX], err[FA_PATH_MAX + 256];
    int rc = 0, have_d = 0;
    double coulomb_A = 0.0;
    FILE *rep = NULL, *ini = NULL, *gp = NULL;
    fa_outfile ro, io, go;
    memset(&ro, 0, sizeof ro); memset(&io, 0, sizeof io); memset(&go, 0, sizeof go);
    if (!cfg || !d) { free(cfg); free(d); return 1; }
    if ((rc = fa_cli_parse_common(argc, argv, "identify", FA_OPT_CONFIG | FA_OPT_OUT | FA_OPT_SET | FA_OPT_QUIET | FA_OPT_IDENTIFY, &a)) ||
        (rc = fa_cli_load(&a, cfg)))
        goto out;
    if (!a.id_modes && !a.id_friction && !a.id_step) {
        fprintf(stderr, "flexarm-run: error: identify needs --modes FILE, --friction FILE or --current-step FILE\n");
        rc = 2;
        goto out;
    }
    fa_config_arm(cfg, &arm);
    have_d = fa_config_design(cfg, &arm, d, err, sizeof err) == 0;
    {   /* never cut: an --out that does not fit is refused (the output would land elsewhere) */
        int n = a.out ? snprintf(dir, sizeof dir, "%s", a.out) : snprintf(dir, sizeof dir, "out/%s/identify", cfg->name);
        if (n < 0 || (size_t)n + 32 > sizeof dir) {
            fprintf(stderr, "flexarm-run: error: the output directory is longer than %d characters\n", FA_PATH_MAX - 32);
            rc = 2;
            goto out;
        }
    }
    if (fa_cli_mkdir_p(dir)) { fprintf(stderr, "flexarm-run: error: cannot create %s: %s\n", dir, strerror(errno)); rc = 1; goto out; }
    if (fa_outfile_remove_stale(dir, fa__id_names, err, sizeof err) || fa_outfile_remove_stale(dir, fa__id_plots, err, sizeof err) ||
        fa_outfile_open(&ro, dir, "identify.txt", err, sizeof err) || fa_outfile_open(&io, dir, "identify.ini", err, sizeof err) ||
        fa_outfile_open(&go, dir, "identify.gp", err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        rc = 1;
        goto out;
    }
    rep = ro.f; ini = io.f; gp = go.f;
    fprintf(rep, "flexarm identify for %s\n", cfg->path);
    {
        char name[4 * FA_NAME_MAX];   /* as an INI value (ini.h): a newline in the name adds no key */
        fprintf(ini, "; flexarm-run identify: fitted values for %s (SI); merge into the config by hand\n",
                fa_ini_escape(cfg->name, name, sizeof name));
    }
    fprintf(gp, "# gnuplot script of flexarm-run identify: fit against data\nset terminal pngcairo size 900,500 noenhanced\n"
                "set grid\nset key outside right top\nif (!exists(\"outdir\")) outdir = '.'\n");

    if (a.id_friction && fa__id_friction(&a, cfg, dir, rep, ini, gp, &coulomb_A, &rc)) goto out;
    if (a.id_step && fa__id_step(&a, cfg, dir, rep, ini, gp, &coulomb_A, &rc)) goto out;
    if (a.id_modes && fa__id_modes(&a, cfg, dir, rep, ini, gp, have_d, d, &rc)) goto out;
out:
    if (rc == 0) {   /* the report, its config lines and the plot script: each whole, or none */
        fa_outfile *o[3] = {&ro, &io, &go};
        for (int k = 0; k < 3 && rc == 0; k++)
            if (fa_outfile_commit(o[k], err, sizeof err)) { fprintf(stderr, "%s\n", err); rc = 1; }
    }
    fa_outfile_discard(&ro); fa_outfile_discard(&io); fa_outfile_discard(&go);
    if (rc == 0) {
        char path[FA_PATH_MAX + 32];
        snprintf(path, sizeof path, "%s/identify.txt", dir);
        if (!a.quiet) {
            FILE *f = fopen(path, "r");
            int ch;
            while (f && (ch = fgetc(f)) != EOF) putchar(ch);
            if (f) fclose(f);
        }
        if (fa__id_plots_render(dir, sizeof dir, &a)) rc = 1;
    }
    free(cfg);
    free(d);
    return rc;
}

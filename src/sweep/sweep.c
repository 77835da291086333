/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sweep.c - a sweep against its nominal config, one sample run as `run` runs it, and the
 * aggregate: sweep.csv, sweep.json and the plot labels (sweep.h, docs/robustness.md). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

#include "analysis/loop_model.h"
#include "run/run.h"
#include "sim/sim.h"
#include "run/verdict.h"
#include "sweep/sweep.h"

/* ---------- the figures ---------- */

static const fa_sweep_fig fa__figs_tip[] = {
    {"tip_settling_time_2pct_s", "tip_settling_time_2pct_s", "s", "tip settling time (2 %) [s]", 1, 1},
    {"tip_settling_time_5pct_s", "tip_settling_time_5pct_s", "s", "tip settling time (5 %) [s]", 1, 1},
    {"tip_overshoot_pct", "tip_overshoot_pct", "%", "tip overshoot [% of the move]", 1, 0},
    {"tip_steady_state_error_rad", "tip_steady_state_error_rad", "rad", "tip steady-state error [rad]", 1, 0},
    {"tip_error_at_check_rad", "tip_error_at_check_rad", "rad", "|tip - end| at the check time [rad]", 1, 1},
    {"tip_ripple_pct", "tip_ripple_pct", "%", "tip ripple after arrival [% of the move]", 1, 0},
    {"tip_max_tracking_error_rad", "tip_max_tracking_error_rad", "rad", "max |tip - {/Symbol q}_{nr}| [rad]", 1, 0},
    {"tip_ise", "tip_ise_rad2s", "rad^2 s", "tip ISE [rad^2 s]", 1, 0},
    {"max_deflection_rad", "max_deflection_rad", "rad", "max deflection |{/Symbol q}_m - tip| [rad]", 1, 0},
    {"peak_current_A", "peak_current_A", "A", "peak current [A]", 1, 0},
    {"saturation_share_pct", "saturation_share_pct", "%", "time at the current limit [% of the move]", 1, 0},
    {"envelope_growth", "envelope_growth", "1", "late / early tip-error envelope [1]", 1, 0},
};
static const fa_sweep_fig fa__figs_motor[] = {
    {"motor_settling_time_1pct_s", "motor_settling_time_1pct_s", "s", "motor settling time (1 %) [s]", 1, 1},
    {"motor_settling_time_5pct_s", "motor_settling_time_5pct_s", "s", "motor settling time (5 %) [s]", 1, 1},
    {"motor_overshoot_pct", "motor_overshoot_pct", "%", "motor overshoot [% of the step]", 1, 0},
    {"motor_steady_state_error_rad", "motor_steady_state_error_rad", "rad", "motor steady-state error [rad]", 1, 0},
    {"final_motor_rad", "final_motor_rad", "rad", "final motor angle [rad]", 0, 0},
    {"tip_ise", "tip_ise_rad2s", "rad^2 s", "tip ISE [rad^2 s]", 1, 0},
    {"max_deflection_rad", "max_deflection_rad", "rad", "max deflection |{/Symbol q}_m - tip| [rad]", 1, 0},
    {"peak_current_A", "peak_current_A", "A", "peak current [A]", 1, 0},
    {"saturation_share_pct", "saturation_share_pct", "%", "time at the current limit [% of the step]", 1, 0},
    {"envelope_growth", "envelope_growth", "1", "late / early envelope of the motor error [1]", 1, 0},
};
static const fa_sweep_fig fa__figs_dist[] = {
    {"disturbance_peak_error_rad", "disturbance_peak_error_rad", "rad", "peak |tip - {/Symbol q}_{nr}| after the disturbance [rad]", 1, 0},
    {"disturbance_ise", "disturbance_ise_rad2s", "rad^2 s", "ISE after the disturbance [rad^2 s]", 1, 0},
};

const char *const fa_sweep_limit_keys[FA_SWEEP_N_LIMITS] = {"deflection_limit_rad", "current_limit_A", "tip_error_check_time_s"};

const char *fa_sweep_status_name(int status)
{
    switch (status) {
    case FA_SWEEP_INVALID: return "invalid";
    case FA_SWEEP_REFUSED: return "refused";
    case FA_SWEEP_MISSING: return "missing";
    default: return fa_status_name(status);
    }
}

/* ---------- the sweep against its nominal config ---------- */

static void fa__reuse_clear(void);

int fa_sweep_init(fa_sweep *s, const char *config, const char *const *sets, int n_sets, const fa_vary *vary,
                  int n_vary, long samples, unsigned long seed, char *err, size_t errlen)
{
    fa_config *cfg = malloc(sizeof *cfg);
    int rc = 2;
    memset(s, 0, sizeof *s);
    if (!cfg) { snprintf(err, errlen, "sweep: error: out of memory"); return 1; }
    if (strlen(config) >= sizeof s->config) { snprintf(err, errlen, "sweep: error: the config path is too long"); goto done; }
    snprintf(s->config, sizeof s->config, "%s", config);
    if (n_sets > FA_SWEEP_MAX_SETS) { snprintf(err, errlen, "--set: error: more than %d overrides", FA_SWEEP_MAX_SETS); goto done; }
    if (n_vary < 1) { snprintf(err, errlen, "sweep: error: no --vary KEY=SPEC given (see --help)"); goto done; }
    if (n_vary > FA_SWEEP_MAX_VARY) { snprintf(err, errlen, "--vary: error: more than %d given", FA_SWEEP_MAX_VARY); goto done; }
    for (int i = 0; i < n_sets; i++) {
        size_t kl = strcspn(sets[i], "=");
        for (int j = 0; j < i && sets[i][kl]; j++)
            if (!strncmp(sets[j], sets[i], kl + 1)) {
                snprintf(err, errlen, "--set: error: %.*s is given twice: '%s' (--set %d) and '%s' (--set %d); give it once",
                         (int)kl, sets[i], sets[j], j + 1, sets[i], i + 1);
                goto done;
            }
        if (strlen(sets[i]) >= sizeof s->sets[0]) { snprintf(err, errlen, "--set: error: longer than %d characters", (int)sizeof s->sets[0] - 1); goto done; }
        snprintf(s->sets[i], sizeof s->sets[0], "%s", sets[i]);
    }
    s->n_sets = n_sets;
    if (fa_config_load_designed(cfg, config, sets, n_sets, err, errlen)) goto done;
    if (cfg->target == FA_TARGET_RIG) {
        snprintf(err, errlen, "%s: error: sweep runs in simulation; [experiment] target = rig is not swept", config);
        goto done;
    }
    snprintf(s->config_name, sizeof s->config_name, "%s", cfg->name);
    s->exp_kind = cfg->exp_kind;
    s->seed = seed;
    s->seed_sensors = 1;
    for (int i = 0; i < n_sets; i++)
        if (!strncmp(sets[i], "sensors.seed=", 13)) s->seed_sensors = 0;
    s->grid = 1;
    int random = 0;
    for (int k = 0; k < n_vary; k++) {
        fa_vary *v = &s->vary[k];
        *v = vary[k];
        char *c = v->column;
        size_t o = 0;
        for (int j = 0; j < v->n_keys; j++) {
            fa_key_value *kv = &v->nominal[j];
            if (!strcmp(v->section[j], "sensors") && !strcmp(v->key[j], "seed")) s->seed_sensors = 0;
            if (fa_config_key_value(cfg, v->section[j], v->key[j], kv)) {
                char near[160];
                if (fa_config_key_suggest(v->section[j], v->key[j], near, sizeof near) == 0)
                    snprintf(err, errlen, "--vary: error: '%s.%s' is not a config key (did you mean '%s'?)", v->section[j],
                             v->key[j], near);
                else
                    snprintf(err, errlen, "--vary: error: '%s.%s' is not a config key (flexarm-run config-doc lists them)",
                             v->section[j], v->key[j]);
                goto done;
            }
            for (int q = 0; q < k; q++)
                for (int r = 0; r < s->vary[q].n_keys; r++)
                    if (!strcmp(s->vary[q].section[r], v->section[j]) && !strcmp(s->vary[q].key[r], v->key[j])) {
                        snprintf(err, errlen, "--vary: error: %s.%s is varied twice", v->section[j], v->key[j]);
                        goto done;
                    }
            int listy = kv->kind == FA_KEYV_LIST || kv->kind == FA_KEYV_MATRIX;
            if (kv->kind == FA_KEYV_TEXT && !(v->kind == FA_SPEC_LIST && !v->rel)) {
                snprintf(err, errlen, "--vary: error: %s.%s is not a number: give its values as a list (a,b,c)",
                         v->section[j], v->key[j]);
                goto done;
            }
            if (listy && !v->rel) {
                snprintf(err, errlen, "--vary: error: %s.%s is a %s: vary it with a rel- SPEC (each element scaled), "
                         "e.g. %s.%s=rel-uniform:0.8:1.2", v->section[j], v->key[j],
                         kv->kind == FA_KEYV_MATRIX ? "matrix" : "list", v->section[j], v->key[j]);
                goto done;
            }
            if (v->rel && listy && kv->list.n == 0) {
                snprintf(err, errlen, "--vary: error: %s.%s has no value in %s to scale", v->section[j], v->key[j], config);
                goto done;
            }
            if (v->n_keys > 1 && !v->rel && v->kind != FA_SPEC_LIST && kv->kind != v->nominal[0].kind) {
                snprintf(err, errlen, "--vary: error: '%s': keys joined by '+' must be of one kind", v->text);
                goto done;
            }
            char part[96];
            snprintf(part, sizeof part, "%s%s.%s", j ? "+" : "", v->section[j], v->key[j]);
            size_t pl = strlen(part);
            if (o + pl >= sizeof v->column) { snprintf(err, errlen, "--vary: error: '%s': too many keys", v->text); goto done; }
            memcpy(c + o, part, pl + 1);
            o += pl;
        }
        const char *unit = v->nominal[0].unit;
        if (v->rel) snprintf(c + o, sizeof v->column - o, "[rel]");
        else if (unit && *unit && v->n_keys == 1) snprintf(c + o, sizeof v->column - o, "[%s]", unit);
        if (fa_vary_random(v)) random = 1;
        long g = fa_vary_grid_size(v);
        if (s->grid > FA_SWEEP_MAX_SAMPLES / g) { snprintf(err, errlen, "--vary: error: the grid has more than %ld points", FA_SWEEP_MAX_SAMPLES); goto done; }
        s->grid *= g;
    }
    s->n_vary = n_vary;
    if (samples > 0) s->n_samples = samples;
    else if (random) { snprintf(err, errlen, "sweep: error: a distribution SPEC needs --samples N"); goto done; }
    else s->n_samples = s->grid;
    if (s->n_samples > FA_SWEEP_MAX_SAMPLES) { snprintf(err, errlen, "sweep: error: more than %ld samples", FA_SWEEP_MAX_SAMPLES); goto done; }
    /* the figures */
    const fa_sweep_fig *f = cfg->exp_kind == FA_EXP_MOTOR_STEP ? fa__figs_motor : fa__figs_tip;
    int nf = cfg->exp_kind == FA_EXP_MOTOR_STEP ? (int)(sizeof fa__figs_motor / sizeof fa__figs_motor[0])
                                                : (int)(sizeof fa__figs_tip / sizeof fa__figs_tip[0]);
    for (int i = 0; i < nf; i++) s->figs[s->n_figs++] = f[i];
    if (cfg->exp_kind == FA_EXP_TIP_TRAJECTORY && (cfg->motor_disturbance != 0.0 || cfg->tip_disturbance != 0.0))
        for (size_t i = 0; i < sizeof fa__figs_dist / sizeof fa__figs_dist[0]; i++) s->figs[s->n_figs++] = fa__figs_dist[i];
    s->closed_loop_sizing = cfg->exp_kind == FA_EXP_TIP_TRAJECTORY && cfg->traj_sizing == FA_SIZING_CLOSED_LOOP;
    fa__reuse_clear();
    {
        const char *e = getenv("FLEXARM_SWEEP_NO_REUSE");
        s->no_reuse = e && *e && strcmp(e, "0");
    }
    rc = 0;
done:
    free(cfg);
    return rc;
}

/* ---------- one sample ---------- */

/* The first line of a message, without tabs, into r->msg. */
static void fa__msg(fa_sweep_result *r, const char *m)
{
    size_t k = 0;
    for (; m[k] && m[k] != '\n' && k + 1 < sizeof r->msg; k++) r->msg[k] = m[k] == '\t' ? ' ' : m[k];
    r->msg[k] = '\0';
}

static void fa__result_init(const fa_sweep_point *p, fa_sweep_result *r)
{
    memset(r, 0, sizeof *r);
    r->index = p->index;
    r->seed = p->seed;
    r->settled = -1;
}

void fa_sweep_count_settled(const fa_sweep_result *res, long n, long *settled, long *not_settled)
{
    *settled = *not_settled = 0;
    for (long i = 0; i < n; i++) {
        if (res[i].settled == 1) ++*settled;
        else if (res[i].settled == 0) ++*not_settled;
    }
}

/* ---------- what the samples reuse ---------- */

/* The design, its loop model and the check's outcome for one set of the inputs they read: the
 * sample's --set texts of the keys read by the design or the loop model, and by the closed-loop
 * sizing when the sample sizes its move so (fa_config_key_readers).  The other keys are read by
 * the plant alone: samples that differ only in them share the entry. */
#define FA__REUSE_SLOTS 8
typedef struct {
    int used;
    unsigned long last;            /* the latest use, for replacing the oldest */
    char key[FA_SWEEP_POINT_TEXT];
    int status;                    /* 0, FA_SWEEP_INVALID or FA_SWEEP_REFUSED */
    char msg[240];
    fa_controllers ctl;
    fa_loop_model lm;
} fa__reuse;

static fa__reuse *fa__reuse_slots;
static unsigned long fa__reuse_clock;

/* A new sweep starts with none (its config file may have changed since the last one). */
static void fa__reuse_clear(void)
{
    if (fa__reuse_slots)
        for (int i = 0; i < FA__REUSE_SLOTS; i++) fa__reuse_slots[i].used = 0;
}

static int fa__sizes_closed_loop(const fa_config *cfg)
{
    return cfg->exp_kind == FA_EXP_TIP_TRAJECTORY && cfg->traj_sizing == FA_SIZING_CLOSED_LOOP;
}

/* The inputs of the design and the loop model: the config's path, then those among p's --set
 * texts, into key: 0, or -1 (too long). */
static int fa__reuse_key(const fa_sweep *sw, const fa_sweep_point *p, const fa_config *cfg, char *key, size_t len)
{
    int mask = FA_READ_DESIGN | FA_READ_LOOP | (fa__sizes_closed_loop(cfg) ? FA_READ_SIZING : 0);
    size_t o = strlen(sw->config) + 1;
    if (o + 1 > len) return -1;
    memcpy(key, sw->config, o - 1);
    key[o - 1] = '\n';
    key[o] = '\0';
    for (int i = 0; i < p->n_sets; i++) {
        const char *t = p->sets[i];
        char section[64], name[64];
        size_t ls = strcspn(t, "."), lk = ls + 1 < strlen(t) ? strcspn(t + ls + 1, "=") : 0;
        int readers = FA_READ_ALL;
        if (t[ls] == '.' && ls < sizeof section && lk < sizeof name) {
            memcpy(section, t, ls);
            section[ls] = '\0';
            memcpy(name, t + ls + 1, lk);
            name[lk] = '\0';
            readers = fa_config_key_readers(section, name);
        }
        if (!(readers & mask)) continue;
        size_t l = strlen(t);
        if (o + l + 2 > len) return -1;
        memcpy(key + o, t, l);
        key[o + l] = '\n';
        o += l + 1;
        key[o] = '\0';
    }
    return 0;
}

/* The entry of key, or a free or the oldest one (its used flag clear) to fill; NULL: none. */
static fa__reuse *fa__reuse_find(const char *key)
{
    if (!fa__reuse_slots && !(fa__reuse_slots = calloc(FA__REUSE_SLOTS, sizeof *fa__reuse_slots))) return NULL;
    fa__reuse *old = &fa__reuse_slots[0];
    for (int i = 0; i < FA__REUSE_SLOTS; i++) {
        fa__reuse *e = &fa__reuse_slots[i];
        if (e->used && !strcmp(e->key, key)) { e->last = ++fa__reuse_clock; return e; }
        if (!e->used || (old->used && e->last < old->last)) old = e;
    }
    old->used = 0;
    snprintf(old->key, sizeof old->key, "%s", key);
    return old;
}

/* Load, build and check the loop as `run` does: 0 (ready), or the status that stops the sample.
 * The build and the check come from the reuse entry of the sample's inputs when there is one. */
static int fa__prepare(const fa_sweep *s, const fa_sweep_point *p, fa_config *cfg, fa_arm *arm, fa_controllers *ctl,
                       fa_loop_model *lm, fa_sweep_result *r)
{
    char err[1024], key[FA_SWEEP_POINT_TEXT];
    if (fa_config_load_designed(cfg, s->config, p->sets, p->n_sets, err, sizeof err)) { fa__msg(r, err); return FA_SWEEP_INVALID; }
    fa_config_arm(cfg, arm);
    fa__reuse *e = s->no_reuse || fa__reuse_key(s, p, cfg, key, sizeof key) ? NULL : fa__reuse_find(key);
    if (e && e->used) {
        *ctl = e->ctl;
        *lm = e->lm;
        if (e->status) snprintf(r->msg, sizeof r->msg, "%s", e->msg);
        return e->status;
    }
    int st = 0;
    r->built = 1;
    /* with [scheme] allow_unstable the check passes whatever the model: it is not built
     * (rho -1: the verdict is not compared with it either) */
    lm->rho = -1.0;
    if (fa_controllers_build(cfg, arm, ctl, err, sizeof err)) { fa__msg(r, err); st = FA_SWEEP_INVALID; }
    else if (!cfg->allow_unstable) {
        int built = fa_loop_model_build(cfg, arm, ctl, lm, err, sizeof err);
        if (built == 2) { fa__msg(r, err); lm->rho = -1.0; st = FA_SWEEP_INVALID; }   /* out of range */
        else if (built) lm->rho = -1.0;
        else if (fa_loop_model_check(cfg, lm, err, sizeof err)) {
            fa__msg(r, err);
            st = FA_SWEEP_REFUSED;
        }
    }
    if (e) {
        e->ctl = *ctl;
        e->lm = *lm;
        e->status = st;
        snprintf(e->msg, sizeof e->msg, "%s", st ? r->msg : "");
        e->last = ++fa__reuse_clock;
        e->used = 1;
    }
    return st;
}

static const char *const fa__stage_names[] = {"the design", "the loop model", "the closed-loop sizing", "the plant"};

void fa_sweep_write_reuse(FILE *f, const fa_sweep *s, const fa_sweep_result *res)
{
    long built = 0;
    for (long i = 0; i < s->n_samples; i++) built += res[i].built;
    for (int k = 0; k < s->n_vary; k++)
        for (int j = 0; j < s->vary[k].n_keys; j++) {
            int rd = fa_config_key_readers(s->vary[k].section[j], s->vary[k].key[j]), n = 0;
            if (!s->closed_loop_sizing) rd &= ~FA_READ_SIZING;
            fprintf(f, "  %s.%s is read by", s->vary[k].section[j], s->vary[k].key[j]);
            for (int b = 0; b < 4; b++)
                if (rd & (1 << b)) {
                    int last = !(rd >> (b + 1));
                    fprintf(f, "%s %s", n == 0 ? "" : last ? " and" : ",", fa__stage_names[b]);
                    n++;
                }
            if (rd & FA_READ_SIZING)
                fprintf(f, " (sizing = closed_loop simulates the arm with it: each value sizes its own move)");
            fprintf(f, "\n");
        }
    fprintf(f, "  the design and the loop model: built by %ld of %ld samples%s\n", built, s->n_samples,
            s->no_reuse ? " (FLEXARM_SWEEP_NO_REUSE: none reused)" : built < s->n_samples ? ", reused by the others" : "");
}

typedef struct {
    fa_config cfg;
    fa_controllers ctl;
    fa_loop_model lm;
    fa_arm arm;
} fa__work;

void fa_sweep_result_from_summary(const fa_sweep *s, const char *text, fa_sweep_result *r)
{
    int in_summary = 0, have_status = 0;
    for (int i = 0; i < s->n_figs; i++) r->fig[i][0] = '\0';
    for (int i = 0; i < FA_SWEEP_N_LIMITS; i++) r->lim[i][0] = '\0';
    for (const char *l = text; *l;) {
        size_t len = strcspn(l, "\n");
        const char *e = l + len;
        if (*l == '[') in_summary = !strncmp(l, "[summary]", 9);
        else if (in_summary && *l != ';') {
            const char *eq = memchr(l, '=', len);
            if (eq) {
                size_t kl = (size_t)(eq - l);
                while (kl && l[kl - 1] == ' ') kl--;
                const char *v = eq + 1;
                while (v < e && *v == ' ') v++;
                size_t vl = 0;
                while (v + vl < e && v[vl] != ' ' && v[vl] != ';' && v[vl] != '\t') vl++;
                if (kl == 7 && !strncmp(l, "settled", 7)) r->settled = vl == 3 && !strncmp(v, "yes", 3) ? 1 : 0;
                if (kl == 6 && !strncmp(l, "status", 6)) {
                    have_status = 1;
                    r->status = FA_STATUS_FAILED;
                    for (int st = 0; st < FA_STATUS_N; st++)
                        if (strlen(fa_status_name(st)) == vl && !strncmp(v, fa_status_name(st), vl)) r->status = st;
                }
                for (int i = 0; i < s->n_figs; i++)
                    if (strlen(s->figs[i].key) == kl && !strncmp(l, s->figs[i].key, kl) && vl < FA_SWEEP_FIG_LEN) {
                        memcpy(r->fig[i], v, vl);
                        r->fig[i][vl] = '\0';
                    }
                for (int i = 0; i < FA_SWEEP_N_LIMITS; i++)
                    if (strlen(fa_sweep_limit_keys[i]) == kl && !strncmp(l, fa_sweep_limit_keys[i], kl) && vl < FA_SWEEP_FIG_LEN)
                    {
                        memcpy(r->lim[i], v, vl);
                        r->lim[i][vl] = '\0';
                    }
            }
        }
        l = *e ? e + 1 : e;
    }
    if (!have_status) { r->status = FA_STATUS_FAILED; fa__msg(r, "summary.ini has no status"); }
}

int fa_sweep_run_point(const fa_sweep *s, const fa_sweep_point *p, fa_sweep_result *r)
{
    fa__work *w = malloc(sizeof *w);
    fa_sim sim;
    fa_sim_opts so;
    fa_metrics m;
    char err[1024] = "";
    fa__result_init(p, r);
    if (!w) return -1;
    int st = fa__prepare(s, p, &w->cfg, &w->arm, &w->ctl, &w->lm, r);
    if (st) { r->status = st; free(w); return 0; }
    fa_config_sim_opts(&w->cfg, &so);
    if (fa_sim_init(&sim, &w->arm, &so, err, sizeof err)) {
        r->status = FA_STATUS_FAILED;
        fa__msg(r, err);
        free(w);
        return 0;
    }
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {NULL, 1, 1, 0, NULL, NULL};
    int rc = fa_run(&w->cfg, &w->ctl, &io, &ro, &m, err, sizeof err);
    if (!rc) fa_verdict_check_model(&m.verdict, &w->cfg, w->lm.rho, w->lm.T_outer, m.peak_current);
    /* the summary.ini `run` writes, read back as a separate run's is */
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    if (!f) { fa_sim_free(&sim); free(w); return -1; }
    fa_metrics_write_ini(f, &w->cfg, &w->ctl, &m);
    fa_verdict_write_ini(f, &m.verdict, rc);
    int bad = ferror(f);
    fclose(f);
    if (!bad && text) fa_sweep_result_from_summary(s, text, r);
    if (rc) fa__msg(r, err);
    free(text);
    fa_sim_free(&sim);
    free(w);
    return bad ? -1 : 0;
}

int fa_sweep_merge_point(const fa_sweep *s, const fa_sweep_point *p, const char *run_dir, fa_sweep_result *r)
{
    fa__work *w = malloc(sizeof *w);
    char path[FA_PATH_MAX + 64];
    fa__result_init(p, r);
    if (!w) return -1;
    int st = fa__prepare(s, p, &w->cfg, &w->arm, &w->ctl, &w->lm, r);
    free(w);
    if (st) { r->status = st; return 0; }
    snprintf(path, sizeof path, "%s/summary.ini", run_dir);
    FILE *f = fopen(path, "r");
    if (!f) {
        r->status = FA_SWEEP_MISSING;
        snprintf(r->msg, sizeof r->msg, "%.200s: %s", path, strerror(errno));
        return 0;
    }
    char *text = NULL;
    size_t cap = 0, len = 0;
    for (;;) {
        if (len + 4096 + 1 > cap) {
            char *t = realloc(text, cap = 2 * cap + 8192);
            if (!t) { free(text); fclose(f); return -1; }
            text = t;
        }
        size_t k = fread(text + len, 1, cap - len - 1, f);
        len += k;
        if (k == 0) break;
    }
    int bad = ferror(f);
    fclose(f);
    text[len] = '\0';
    if (bad) { r->status = FA_SWEEP_MISSING; snprintf(r->msg, sizeof r->msg, "%.200s: read error", path); }
    else fa_sweep_result_from_summary(s, text, r);
    free(text);
    return 0;
}

/* ---------- the reproducing command ---------- */

static size_t fa__quote(char *o, size_t room, const char *s)
{
    int plain = *s != '\0';
    for (const char *c = s; *c; c++)
        if (!strchr("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_./=+-:,@%", *c)) plain = 0;
    size_t k = 0;
#define PUT(ch) do { if (k + 1 < room) o[k] = (ch); k++; } while (0)
    if (!plain) PUT('\'');
    for (const char *c = s; *c; c++) {
        if (*c == '\'' && !plain) { PUT('\''); PUT('\\'); PUT('\''); PUT('\''); }
        else PUT(*c);
    }
    if (!plain) PUT('\'');
#undef PUT
    if (room) o[k < room ? k : room - 1] = '\0';
    return k;
}

int fa_sweep_command(const fa_sweep *s, const fa_sweep_point *p, const char *extra, char *buf, size_t len)
{
    size_t o = s->program[0] ? fa__quote(buf, len, s->program) : (size_t)snprintf(buf, len, "flexarm-run");
    if (o < len) o += (size_t)snprintf(buf + o, len - o, " run ");
    if (o >= len) return -1;
    o += fa__quote(buf + o, len - o, s->config);
    for (int i = 0; i < p->n_sets && o < len; i++) {
        o += (size_t)snprintf(buf + o, len - o, " --set ");
        if (o < len) o += fa__quote(buf + o, len - o, p->sets[i]);
    }
    if (extra && o < len) o += (size_t)snprintf(buf + o, len - o, " %s", extra);
    return o < len ? 0 : -1;
}

/* ---------- sweep.csv ---------- */

void fa_sweep_write_csv(FILE *f, const fa_sweep *s, const fa_sweep_result *res)
{
    fa_sweep_point *p = malloc(sizeof *p);
    char err[256];
    fprintf(f, "index,seed");
    for (int k = 0; k < s->n_vary; k++) fprintf(f, ",%s", s->vary[k].column);
    for (int i = 0; i < s->n_figs; i++) fprintf(f, ",%s", s->figs[i].column);
    fprintf(f, ",status\n");
    for (long i = 0; i < s->n_samples; i++) {
        const fa_sweep_result *r = &res[i];
        fprintf(f, "%ld,%lu", r->index, (unsigned long)r->seed);
        if (p && fa_sweep_point_make(s, i, p, err, sizeof err) == 0)
            for (int k = 0; k < s->n_vary; k++) fprintf(f, ",%s", p->column[k]);
        else
            for (int k = 0; k < s->n_vary; k++) fputc(',', f);
        for (int k = 0; k < s->n_figs; k++) fprintf(f, ",%s", r->fig[k]);
        fprintf(f, ",%s\n", fa_sweep_status_name(r->status));
    }
    free(p);
}

/* ---------- sweep.json ---------- */

static void fa__json_str(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') fprintf(f, "\\%c", c);
        else if (c == '\n') fputs("\\n", f);
        else if (c < 32) fprintf(f, "\\u%04x", c);
        else fputc(c, f);
    }
    fputc('"', f);
}

static void fa__json_num(FILE *f, double v)
{
    if (isfinite(v)) fprintf(f, "%.6g", v);
    else fputs("null", f);
}

/* a figure's number; 0 when there is none (or it means "not reached") */
static int fa__fig_value(const fa_sweep *s, const fa_sweep_result *r, int k, double *v, int *unset)
{
    char *end;
    *unset = 0;
    if (!r->fig[k][0]) return 0;
    double x = strtod(r->fig[k], &end);
    if (end == r->fig[k] || *end || !isfinite(x)) return 0;
    if (s->figs[k].minus1_unset && x == -1.0) { *unset = 1; return 0; }
    *v = x;
    return 1;
}

#define FA__FAILURES_LISTED 20

int fa_sweep_write_json(FILE *f, const fa_sweep *s, const fa_sweep_result *res)
{
    long n = s->n_samples, count[FA_SWEEP_N_STATUS] = {0};
    double *x = malloc((size_t)(n > 0 ? n : 1) * sizeof *x);
    fa_sweep_point *p = malloc(sizeof *p);
    char *cmd = malloc(FA_SWEEP_POINT_TEXT + FA_PATH_MAX + 1024), err[256];
    size_t cmdlen = FA_SWEEP_POINT_TEXT + FA_PATH_MAX + 1024;
    if (!x || !p || !cmd) { free(x); free(p); free(cmd); return -1; }
    for (long i = 0; i < n; i++) count[res[i].status < FA_SWEEP_N_STATUS ? res[i].status : FA_STATUS_FAILED]++;
    fprintf(f, "{\n  \"config\": ");
    fa__json_str(f, s->config);
    fprintf(f, ",\n  \"samples\": %ld,\n  \"seed\": %lu,\n  \"grid_points\": %ld,\n  \"set\": [", n, s->seed, s->grid);
    for (int i = 0; i < s->n_sets; i++) { fprintf(f, "%s", i ? ", " : ""); fa__json_str(f, s->sets[i]); }
    fprintf(f, "],\n  \"vary\": [");
    for (int k = 0; k < s->n_vary; k++) {
        fprintf(f, "%s\n    {\"vary\": ", k ? "," : "");
        fa__json_str(f, s->vary[k].text);
        fprintf(f, ", \"column\": ");
        fa__json_str(f, s->vary[k].column);
        fprintf(f, "}");
    }
    fprintf(f, "\n  ],\n  \"status\": {");
    for (int st = 0; st < FA_SWEEP_N_STATUS; st++) {
        if (st == FA_SWEEP_MISSING && !count[st]) continue;
        fprintf(f, "%s\"%s\": %ld", st ? ", " : "", fa_sweep_status_name(st), count[st]);
    }
    long n_settled, n_unsettled;
    fa_sweep_count_settled(res, n, &n_settled, &n_unsettled);
    fprintf(f, "},\n  \"settled\": %ld,\n  \"not_settled\": %ld,\n  \"figures\": {", n_settled, n_unsettled);
    for (int k = 0; k < s->n_figs; k++) {
        long m = 0, unset = 0;
        for (long i = 0; i < n; i++) {
            double v;
            int u;
            if (fa__fig_value(s, &res[i], k, &v, &u)) x[m++] = v;
            unset += u;
        }
        fprintf(f, "%s\n    \"%s\": {\"unit\": ", k ? "," : "", s->figs[k].column);
        fa__json_str(f, s->figs[k].unit);
        fprintf(f, ", \"n\": %ld", m);
        if (s->figs[k].minus1_unset) fprintf(f, ", \"not_reached\": %ld", unset);
        if (m > 0) {
            gsl_sort(x, 1, (size_t)m);
            fprintf(f, ", \"min\": "); fa__json_num(f, x[0]);
            fprintf(f, ", \"p5\": "); fa__json_num(f, gsl_stats_quantile_from_sorted_data(x, 1, (size_t)m, 0.05));
            fprintf(f, ", \"p50\": "); fa__json_num(f, gsl_stats_quantile_from_sorted_data(x, 1, (size_t)m, 0.50));
            fprintf(f, ", \"p95\": "); fa__json_num(f, gsl_stats_quantile_from_sorted_data(x, 1, (size_t)m, 0.95));
            fprintf(f, ", \"max\": "); fa__json_num(f, x[m - 1]);
            fprintf(f, ", \"mean\": "); fa__json_num(f, gsl_stats_mean(x, 1, (size_t)m));
        }
        fprintf(f, "}");
    }
    /* the worst case of each figure: the largest |value| (not settled counts as the worst) */
    fprintf(f, "\n  },\n  \"worst\": [");
    int first = 1;
    for (int k = 0; k < s->n_figs; k++) {
        if (!s->figs[k].worse) continue;
        long wi = -1;
        double wv = -1;
        int wunset = 0;
        for (long i = 0; i < n; i++) {
            double v;
            int u;
            int has = fa__fig_value(s, &res[i], k, &v, &u);
            if (u && !wunset) { wunset = 1; wi = i; }
            if (has && !wunset && fabs(v) > wv) { wv = fabs(v); wi = i; }
        }
        if (wi < 0 || fa_sweep_point_make(s, wi, p, err, sizeof err)) continue;
        fa_sweep_command(s, p, NULL, cmd, cmdlen);
        fprintf(f, "%s\n    {\"figure\": \"%s\", \"index\": %ld, \"value\": ", first ? "" : ",", s->figs[k].column, wi);
        fa__json_str(f, res[wi].fig[k]);
        if (wunset) fprintf(f, ", \"not_reached\": true");
        fprintf(f, ", \"status\": \"%s\", \"command\": ", fa_sweep_status_name(res[wi].status));
        fa__json_str(f, cmd);
        fprintf(f, "}");
        first = 0;
    }
    fprintf(f, "\n  ],\n  \"failures\": {\"count\": %ld, \"listed\": [", n - count[FA_STATUS_OK]);
    long listed = 0;
    for (long i = 0; i < n && listed < FA__FAILURES_LISTED; i++) {
        if (res[i].status == FA_STATUS_OK || fa_sweep_point_make(s, i, p, err, sizeof err)) continue;
        fa_sweep_command(s, p, NULL, cmd, cmdlen);
        fprintf(f, "%s\n    {\"index\": %ld, \"status\": \"%s\", \"message\": ", listed ? "," : "", i,
                fa_sweep_status_name(res[i].status));
        fa__json_str(f, res[i].msg);
        fprintf(f, ", \"command\": ");
        fa__json_str(f, cmd);
        fprintf(f, "}");
        listed++;
    }
    fprintf(f, "%s]}\n}\n", listed ? "\n  " : "");
    free(x);
    free(p);
    free(cmd);
    return 0;
}

/* ---------- the plot labels (scripts/plot-sweep.gp) ---------- */

/* a gnuplot string; literal: '_' and '^' are not sub/superscripts in enhanced text */
static void fa__gp_str(FILE *f, const char *s, int literal)
{
    fputc('\'', f);
    for (; *s; s++) {
        if (*s == '\'') fputs("''", f);
        else if (literal && (*s == '_' || *s == '^' || *s == '{' || *s == '}' || *s == '@' || *s == '&')) fprintf(f, "\\%c", *s);
        else fputc(*s, f);
    }
    fputc('\'', f);
}

void fa_sweep_write_plot_labels(FILE *f, const fa_sweep *s)
{
    fprintf(f, "# generated by flexarm-run sweep: what scripts/plot-sweep.gp plots\n");
    fprintf(f, "config_name = ");
    fa__gp_str(f, s->config_name, 1);
    fprintf(f, "\nn_samples = %ld\nn_params = %d\nn_figs = %d\n", s->n_samples, s->n_vary, s->n_figs);
    /* the verdicts' thresholds, drawn beside their figures (run/verdict.h) */
    fprintf(f, "verdict_saturation_share_pct = %.10g\nverdict_envelope_growth = %.10g\n", 100.0 * FA_VERDICT_SAT_SHARE,
            FA_VERDICT_GROWTH);
    for (int k = 0; k < s->n_vary; k++) {
        fprintf(f, "param_col_%d = %d\nparam_label_%d = ", k + 1, 3 + k, k + 1);
        const fa_vary *v = &s->vary[k];
        char lab[256];
        size_t o = 0;
        for (int j = 0; j < v->n_keys && o < sizeof lab; j++)
            o += (size_t)snprintf(lab + o, sizeof lab - o, "%s[%s] %s", j ? ", " : "", v->section[j], v->key[j]);
        if (o < sizeof lab) {
            if (v->rel) snprintf(lab + o, sizeof lab - o, " [x nominal]");
            else if (v->nominal[0].unit && *v->nominal[0].unit) snprintf(lab + o, sizeof lab - o, " [%s]", v->nominal[0].unit);
        }
        fa__gp_str(f, lab, 1);
        fprintf(f, "\n");
    }
    for (int k = 0; k < s->n_figs; k++) {
        fprintf(f, "fig_col_%d = %d\nfig_unset_%d = %d\nfig_name_%d = '%s'\nfig_label_%d = ", k + 1, 3 + s->n_vary + k, k + 1,
                s->figs[k].minus1_unset, k + 1, s->figs[k].column, k + 1);
        fa__gp_str(f, s->figs[k].label, 0);
        fprintf(f, "\n");
    }
    fprintf(f, "status_col = %d\n", 3 + s->n_vary + s->n_figs);
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* inner_config.c - [inner] design of a loaded config (see inner_config.h). */
#include "design/inner_config.h"
#include "design/derived.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int fa_config_design_inner(fa_config *c, char *err, size_t errlen)
{
    if (!c->inner_design) return 0;
    double i_lim = fa_config_inner_design_current(c);   /* > 0: fa_config_load checks it */
    fa_inner_plant pl = {c->motor_K, c->motor_J, c->motor_V, c->inner_period, c->inner_delay, i_lim};
    fa_inner_design_opts o = {c->inner_design - 1, c->inner_design_step, c->inner_max_overshoot, c->inner_settling_target};
    fa_inner_design_result *r = malloc(sizeof *r);
    char why[256];
    if (!r) return fa_config_error_at(c, "inner", "design", err, errlen, "[inner] design: out of memory");
    if (fa_inner_design(&pl, &o, r, why, sizeof why)) {
        free(r);
        return fa_config_error_at(c, "inner", "design", err, errlen, "[inner] design: %s", why);
    }
    c->inner_a.n = c->inner_a_den.n = c->inner_b.n = c->inner_b_den.n = 2;
    c->inner_a.rows = c->inner_a_den.rows = c->inner_b.rows = c->inner_b_den.rows = 1;
    for (int k = 0; k < 2; k++) {
        c->inner_a.v[k] = r->ctrl.an[k];
        c->inner_a_den.v[k] = r->ctrl.n_ad > k ? r->ctrl.ad[k] : 0.0;
        c->inner_b.v[k] = r->ctrl.bn[k];
        c->inner_b_den.v[k] = r->ctrl.n_bd > k ? r->ctrl.bd[k] : 0.0;
    }
    c->inner_design_met = r->met;
    snprintf(c->inner_design_note, sizeof c->inner_design_note, "%s", r->note);
    free(r);
    return 0;
}

int fa_config_load_designed(fa_config *cfg, const char *path, const char *const *sets, int n_sets, char *err,
                            size_t errlen)
{
    int rc = fa_config_load(cfg, path, sets, n_sets, err, errlen);
    if (!rc) rc = fa_config_design_inner(cfg, err, errlen);
    return rc ? rc : fa_config_check_plant(cfg, err, errlen);
}

int fa_config_inner_figures(const fa_config *c, double step, fa_inner_step_figures *f)
{
    fa_inner_plant pl = {c->motor_K, c->motor_J, c->motor_V, c->inner_period, c->inner_delay,
                         fmin(c->inner_current_limit, c->motor_current_limit)};
    fa_inner_ctrl ic;
    memset(&ic, 0, sizeof ic);
    ic.n_an = c->inner_a.n; ic.n_ad = c->inner_a_den.n; ic.n_bn = c->inner_b.n; ic.n_bd = c->inner_b_den.n;
    for (int k = 0; k < 3; k++) {
        ic.an[k] = c->inner_a.v[k]; ic.ad[k] = c->inner_a_den.v[k];
        ic.bn[k] = c->inner_b.v[k]; ic.bd[k] = c->inner_b_den.v[k];
    }
    return fa_inner_step_eval(&pl, &ic, step, 0.0, f);
}

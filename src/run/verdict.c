/* SPDX-License-Identifier: GPL-3.0-or-later */
/* verdict.c - see verdict.h; the rules are documented in docs/model.md ("Run verdicts"). */
#include "run/verdict.h"

#include <math.h>
#include <string.h>

void fa_verdict_init(fa_verdict_acc *a, const fa_config *c)
{
    memset(a, 0, sizeof *a);
    a->T = c->inner_period;
    a->duration = c->sim_duration;
    a->motor_step = c->exp_kind == FA_EXP_MOTOR_STEP;
    if (a->motor_step) {
        a->target = a->end_ref = c->step_amplitude;
        a->scale = fabs(c->step_amplitude);
        a->t_start = c->step_time;
    } else {
        a->target = a->end_ref = c->traj_end;
        a->scale = fabs(c->traj_end - c->traj_start);
        a->t_start = c->traj_t0;
    }
    if (!(a->scale > 0.0)) a->scale = 1.0;
    /* growth is counted only above 0.5 % of the move, six noise deviations and two encoder counts */
    a->floor = 0.01 * FA_VERDICT_FLOOR_PCT * a->scale;
    if (6.0 * c->tip_noise_std > a->floor) a->floor = 6.0 * c->tip_noise_std;
    if (c->encoder_cpr > 0.0 && 2.0 * 2.0 * M_PI / c->encoder_cpr > a->floor) a->floor = 4.0 * M_PI / c->encoder_cpr;
    a->i_limit = c->inner_current_limit < c->motor_current_limit ? c->inner_current_limit : c->motor_current_limit;
    a->defl_limit = c->beam_max_deflection;
    /* disturbances restart the transient: the compared windows start after the last one */
    a->t_quiet = 0.0;
    if (c->motor_disturbance != 0.0 && c->motor_disturbance_time > a->t_quiet) a->t_quiet = c->motor_disturbance_time;
    if (c->tip_disturbance != 0.0 && c->tip_disturbance_time > a->t_quiet) a->t_quiet = c->tip_disturbance_time;
    a->t_arrive = a->t_start;
    for (int k = 0; k < FA_VERDICT_BLOCKS; k++) a->blk[k] = -1.0;
}

void fa_verdict_add(fa_verdict_acc *a, double t, double theta_ref, double err, double y, double current)
{
    if (fabs(theta_ref - a->end_ref) > 1e-9 * a->scale || t < a->t_start) {
        a->t_arrive = t;
        a->move_done = 0;
    } else if (!a->move_done && fabs(y - a->target) <= 0.01 * FA_VERDICT_BAND_PCT * a->scale) {
        a->move_done = 1;
        a->t_move_end = t;
    }
    if (t >= a->t_start - 0.5 * a->T && !a->move_done && fabs(current) >= FA_VERDICT_SAT_LEVEL * a->i_limit)
        a->t_sat += a->T;
    int k = a->duration > 0.0 ? (int)floor(t / a->duration * FA_VERDICT_BLOCKS) : 0;
    if (k < 0) k = 0;
    if (k >= FA_VERDICT_BLOCKS) k = FA_VERDICT_BLOCKS - 1;
    double e = fabs(err);
    if (!isfinite(e)) e = HUGE_VAL;
    if (e > a->blk[k]) a->blk[k] = e;
    a->t_last = t;
    a->n++;
}

static double fa__env(const fa_verdict_acc *a, int k0, int k1)
{
    double m = -1.0;
    for (int k = k0; k <= k1; k++)
        if (a->blk[k] > m) m = a->blk[k];
    return m;
}

void fa_verdict_finish(const fa_verdict_acc *a, double max_deflection, fa_verdict *v)
{
    memset(v, 0, sizeof *v);
    v->floor = a->floor;
    v->i_limit = a->i_limit;
    v->defl_limit = a->defl_limit;
    v->max_deflection = max_deflection;
    v->env_early = v->env_late = v->growth = -1.0;
    v->window_start = v->window_mid = v->window_late = v->window_end = -1.0;
    /* limit */
    v->limit = !(max_deflection <= a->defl_limit);
    /* saturated: share of the move (start to the output's entry into the 5 % band after the
     * reference arrived, or to the end of the run) with the current at its limit */
    v->sat_time = a->t_sat;
    v->move_time = (a->move_done ? a->t_move_end : a->t_last) - a->t_start + a->T;
    if (v->move_time < a->T) v->move_time = a->T;
    v->sat_share = a->n > 0 ? v->sat_time / v->move_time : 0.0;
    v->saturated = v->sat_share >= FA_VERDICT_SAT_SHARE;
    /* unstable: after the reference arrived and the last disturbance, the blocks to the end
     * are cut in thirds; the envelope of the last third against the first one (a stable loop
     * has its post-move transient in the first) */
    if (a->n > 0 && a->duration > 0.0) {
        double bs = a->duration / FA_VERDICT_BLOCKS, tq = a->t_arrive > a->t_quiet ? a->t_arrive : a->t_quiet;
        int k0 = (int)ceil(tq / bs - 1e-9), kl = (int)floor(a->t_last / bs + 1e-9);
        if (kl >= FA_VERDICT_BLOCKS) kl = FA_VERDICT_BLOCKS - 1;
        int w = (kl - k0 + 1) / 3;
        if (k0 >= 0 && w >= FA_VERDICT_MIN_BLOCKS) {
            v->env_early = fa__env(a, k0, k0 + w - 1);
            v->env_late = fa__env(a, kl - w + 1, kl);
            v->window_start = k0 * bs;
            v->window_mid = (k0 + w) * bs;
            v->window_late = (kl - w + 1) * bs;
            v->window_end = a->t_last;
            v->growth = v->env_early > 0.0 ? v->env_late / v->env_early : (v->env_late > 0.0 ? HUGE_VAL : 1.0);
            /* growing; or, held by the current limit, still larger than the move itself */
            v->unstable = (v->env_late > FA_VERDICT_GROWTH * v->env_early && v->env_late > a->floor) ||
                          v->env_late > FA_VERDICT_SUSTAINED * a->scale;
        }
    }
    v->status = v->unstable ? FA_STATUS_UNSTABLE : v->limit ? FA_STATUS_LIMIT : v->saturated ? FA_STATUS_SATURATED : FA_STATUS_OK;
}

const char *fa_status_name(int s)
{
    switch (s) {
    case FA_STATUS_OK: return "ok";
    case FA_STATUS_SATURATED: return "saturated";
    case FA_STATUS_LIMIT: return "limit";
    case FA_STATUS_UNSTABLE: return "unstable";
    default: return "failed";
    }
}

void fa_verdict_write_ini(FILE *f, const fa_verdict *v, int failed)
{
    fprintf(f, "status = %s\n", failed == FA_RUN_INTERRUPTED ? "interrupted" : failed ? "failed" : fa_status_name(v->status));
    fprintf(f, "verdicts =%s%s%s%s   ; every rule that holds (docs/model.md)\n", v->unstable ? " unstable" : "",
            v->limit ? " limit" : "", v->saturated ? " saturated" : "",
            v->unstable || v->limit || v->saturated ? "" : " ok");
    fprintf(f, "envelope_growth = %.6g   ; max |tip error| over [%.4g, %.4g] s / over [%.4g, %.4g) s (-1: run too short "
               "after the move); unstable above %.3g\n", v->growth, v->window_late, v->window_end, v->window_start,
            v->window_mid, (double)FA_VERDICT_GROWTH);
    fprintf(f, "envelope_late_rad = %.6g   ; rad, counted as growth above %.6g\n", v->env_late, v->floor);
    fprintf(f, "deflection_limit_rad = %.6g   ; rad, [beam] max_deflection\n", v->defl_limit);
    fprintf(f, "saturation_share_pct = %.6g   ; %% of the move (%.4g s) with |current| >= %.4g x %.6g A; saturated "
               "from %.3g %%\n", 100.0 * v->sat_share, v->move_time, (double)FA_VERDICT_SAT_LEVEL, v->i_limit,
            100.0 * FA_VERDICT_SAT_SHARE);
}

int fa_verdict_warn(FILE *f, const char *name, const fa_verdict *v)
{
    int k = 0;
    if (v->unstable) {
        fprintf(f, "flexarm-run: warning: %s: unstable: the tip error's envelope grew %.3g x over the last %.3g s of "
                   "the run (%.4g -> %.4g mrad)\n", name, v->growth, v->window_end - v->window_start, 1e3 * v->env_early,
                1e3 * v->env_late);
        k++;
    }
    if (v->limit) {
        fprintf(f, "flexarm-run: warning: %s: limit: the peak deflection %.4g mrad exceeds [beam] max_deflection = "
                   "%.4g mrad\n", name, 1e3 * v->max_deflection, 1e3 * v->defl_limit);
        k++;
    }
    if (v->saturated) {
        fprintf(f, "flexarm-run: warning: %s: saturated: the current sat at its %.4g A limit for %.3g %% of the move\n",
                name, v->i_limit, 100.0 * v->sat_share);
        k++;
    }
    return k;
}

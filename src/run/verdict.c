/* SPDX-License-Identifier: GPL-3.0-or-later */
/* verdict.c - see verdict.h; the rules are documented in docs/model.md ("Run verdicts"). */
#include "run/verdict.h"
#include "run/verdict_row.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model/damping.h"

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
    for (int k = 0; k < FA_VERDICT_BLOCKS; k++) a->blk[k] = -1.0, a->bmin[k] = INFINITY, a->bmax[k] = -INFINITY;
    for (int j = 0; j < FA_VERDICT_SIGNALS; j++)
        for (int k = 0; k < FA_VERDICT_BLOCKS; k++) a->sblk[j][k] = -1.0;
    a->n_sig = FA_VSIG_CURRENT + 1;
    a->settle_band = 0.01 * (a->motor_step ? FA_VERDICT_SETTLE_MOTOR_PCT : FA_VERDICT_SETTLE_TIP_PCT) * a->scale;
    a->t_out = -1.0;
    a->arrive_tol = 1e-9 * a->scale;
    a->band_tol = 0.01 * FA_VERDICT_BAND_PCT * a->scale;
    a->sat_from = a->t_start - 0.5 * a->T;
    a->sat_level = FA_VERDICT_SAT_LEVEL * a->i_limit;
    a->half_floor = 0.5 * a->floor;
    fa_verdict_set_dwell(a, fa_verdict_first_mode_period(c));
}

double fa_verdict_first_mode_period(const fa_config *c)
{
    fa_arm arm;
    double w[FA_MAX_MASSES], Phi[FA_MAX_MASSES][FA_MAX_MASSES], Phi_inv[FA_MAX_MASSES][FA_MAX_MASSES];
    char err[200];
    fa_config_arm(c, &arm);
    fa_beam b = arm.beam;
    if (c->exp_kind == FA_EXP_MOTOR_STEP) b.n--;   /* a motor step clamps the tip: the free masses are the others */
    if (b.n < 1 || fa_beam_modes(&b, w, Phi, Phi_inv, err, sizeof err) || !(w[0] > 0.0)) return 0.0;
    return 2.0 * M_PI / w[0];
}

void fa_verdict_set_dwell(fa_verdict_acc *a, double dwell)
{
    a->dwell = isfinite(dwell) && dwell > 0.0 ? dwell : 0.0;
}

/* The block of time t: floor(t / duration x FA_VERDICT_BLOCKS), clamped to the blocks. */
static int fa__block_of(const fa_verdict_acc *a, double t)
{
    int k = a->duration > 0.0 ? (int)floor(t / a->duration * FA_VERDICT_BLOCKS) : 0;
    if (k < 0) k = 0;
    if (k >= FA_VERDICT_BLOCKS) k = FA_VERDICT_BLOCKS - 1;
    return k;
}

/* The smallest time whose block is k or later (fa__block_of is nondecreasing in t): from
 * k duration / FA_VERDICT_BLOCKS, a few ulps away at most; NAN when not found so. */
static double fa__block_start(const fa_verdict_acc *a, int k)
{
    double c = (double)k * a->duration / FA_VERDICT_BLOCKS;
    int i;
    for (i = 0; i < 64 && fa__block_of(a, c) < k; i++) c = nextafter(c, INFINITY);
    for (; i < 128 && fa__block_of(a, nextafter(c, -INFINITY)) >= k; i++) c = nextafter(c, -INFINITY);
    return i < 128 && fa__block_of(a, c) >= k ? c : NAN;
}

/* fa__block_of, through the interval of the last block (verdict_row.h's fa__verdict_block
 * returns blk_k for every t in it): locates t's block and that interval. */
int fa__verdict_block_locate(fa_verdict_acc *a, double t)
{
    int k = fa__block_of(a, t);
    a->blk_k = k;
    a->blk_lo = a->blk_hi = 0.0;   /* empty unless both ends are found */
    if (!(a->duration > 0.0)) a->blk_lo = -INFINITY, a->blk_hi = INFINITY;
    else if (isfinite(t)) {
        double lo = k == 0 ? -INFINITY : fa__block_start(a, k), hi = k == FA_VERDICT_BLOCKS - 1 ? INFINITY : fa__block_start(a, k + 1);
        if (lo <= t && t < hi) a->blk_lo = lo, a->blk_hi = hi;
    }
    return k;
}

void fa_verdict_add(fa_verdict_acc *a, double t, double theta_ref, double err, double y, double current)
{
    fa__verdict_add_tested(a, t, fa__verdict_away(a, theta_ref), fa__verdict_dev(a, y), err, current);
}

void fa_verdict_add_states(fa_verdict_acc *a, double motor_err, const double *defl, int n)
{
    fa__verdict_states(a, motor_err, defl, 0.0, n);   /* d - 0 is d */
}

void fa_verdict_add_row(fa_verdict_acc *a, double t, double theta_ref, double err, double y, double current,
                        double motor_err, const double *theta, double theta_m, int n)
{
    fa_verdict_add(a, t, theta_ref, err, y, current);
    fa__verdict_states(a, motor_err, theta, theta_m, n);
}

static double fa__env_of(const double *blk, int k0, int k1)
{
    double m = -1.0;
    for (int k = k0; k <= k1; k++)
        if (blk[k] > m) m = blk[k];
    return m;
}

static double fa__env(const fa_verdict_acc *a, int k0, int k1)
{
    return fa__env_of(a->blk, k0, k1);
}

const char *fa_verdict_signal_name(int sig, char *buf, size_t len)
{
    if (sig == FA_VSIG_ERROR) snprintf(buf, len, "error");
    else if (sig == FA_VSIG_MOTOR) snprintf(buf, len, "motor_error");
    else if (sig == FA_VSIG_CURRENT) snprintf(buf, len, "current");
    else if (sig >= FA_VSIG_DEFL && sig < FA_VERDICT_SIGNALS) snprintf(buf, len, "deflection%d", sig - FA_VSIG_DEFL + 1);
    else snprintf(buf, len, "none");
    return buf;
}

/* The crossings kept at or after t0: their number, the first and the last */
static long fa__crossings(const fa_verdict_acc *a, double t0, double *first, double *last)
{
    long n = a->n_cross < FA_VERDICT_CROSSINGS ? a->n_cross : FA_VERDICT_CROSSINGS, m = 0;
    for (long i = a->n_cross - n; i < a->n_cross; i++) {
        double t = a->cross[i % FA_VERDICT_CROSSINGS];
        if (t < t0 - 1e-12) continue;
        if (!m) *first = t;
        *last = t;
        m++;
    }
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
     * has its post-move transient in the first), for the error and every other state fed */
    v->unstable_signal = -1;
    v->period = v->cycle_amplitude = v->cycle_period = v->window_len = -1.0;
    v->n_sig = a->n_sig;
    for (int j = 0; j < FA_VERDICT_SIGNALS; j++) v->sig_growth[j] = -1.0;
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
            v->window_len = w * bs;
            v->growth = v->env_early > 0.0 ? v->env_late / v->env_early : (v->env_late > 0.0 ? HUGE_VAL : 1.0);
            v->sig_growth[FA_VSIG_ERROR] = v->growth;
            /* growing: the error, or any other state above its floor (the current's is 5 % of its
             * peak up to the late window: the amplifier's own scale) */
            int grew = v->env_late > FA_VERDICT_GROWTH * v->env_early && v->env_late > a->floor;
            if (grew) v->unstable_signal = FA_VSIG_ERROR;
            /* the other states from the output's arrival in its 5 % band on (not while they
             * still rise to their new rest), in thirds the same way */
            int j0 = a->move_done ? (int)ceil(fmax(tq, a->t_move_end) / bs - 1e-9) : kl + 1, ws = (kl - j0 + 1) / 3;
            for (int j = 1; j < a->n_sig && ws >= FA_VERDICT_MIN_BLOCKS; j++) {
                const double *b = a->sblk[j];
                double e0 = fa__env_of(b, j0, j0 + ws - 1), e1 = fa__env_of(b, kl - ws + 1, kl), fl = a->floor;
                /* a motor step's states start from rest at the step: against the larger of the
                 * first two thirds (growth past the rise) */
                if (a->motor_step) e0 = fmax(e0, fa__env_of(b, j0 + ws, kl - ws));
                if (e0 < 0.0 || e1 < 0.0) continue;   /* not fed */
                if (!(e0 > 0.0)) continue;   /* not yet moving in the early window (a step's first samples) */
                if (j == FA_VSIG_CURRENT) fl = FA_VERDICT_CURRENT_FLOOR * fa__env_of(b, 0, kl - w);
                v->sig_growth[j] = e0 > 0.0 ? e1 / e0 : (e1 > 0.0 ? HUGE_VAL : 1.0);
                if (e1 > FA_VERDICT_GROWTH * e0 && e1 > fl && !grew) grew = 1, v->unstable_signal = j;
            }
            /* the error's oscillation: its period from the sign changes after the move, and in the
             * late window */
            double c0 = 0.0, c1 = 0.0, l0 = 0.0, l1 = 0.0;
            long nc = fa__crossings(a, tq, &c0, &c1), nl = fa__crossings(a, v->window_late, &l0, &l1);
            if (nc >= 2) v->period = 2.0 * (c1 - c0) / (double)(nc - 1);
            if (nc == 2) v->period = fmax(v->period, 2.0 * (a->t_last - c0));   /* at least: one half seen */
            /* windows shorter than the oscillation's period cannot tell growth from a cycle */
            if (nl >= 2) v->period = 2.0 * (l1 - l0) / (double)(nl - 1);   /* the late one when seen */
            int short_w = v->period > 0.0 && v->window_len < v->period;
            double lo = INFINITY, hi = -INFINITY;
            for (int k = kl - w + 1; k <= kl; k++) lo = fmin(lo, a->bmin[k]), hi = fmax(hi, a->bmax[k]);
            v->swing_late = hi > lo ? hi - lo : 0.0;
            /* below the floor, decaying, or a steady offset (no swing above the floor) */
            int calm = v->env_late <= a->floor || v->growth < 1.0 / FA_VERDICT_GROWTH || !(v->swing_late > a->floor);
            int sustained = v->env_late > FA_VERDICT_SUSTAINED * a->scale;
            /* growing; or, held by the current limit, still larger than the move itself */
            v->unstable = sustained || (grew && !short_w);
            if (sustained && v->unstable_signal < 0) v->unstable_signal = FA_VSIG_ERROR;
            /* a state grew over windows too short for the error's oscillation, or the error swings
             * above the floor, not decaying, with no whole swing of it in the late window */
            if (!v->unstable && ((grew && short_w) || (!calm && (short_w || nl < 2)))) v->undetermined = 1;
            /* a bounded oscillation above the floor that neither grows nor decays, still there at the end */
            if (!v->unstable && !v->undetermined && !calm && nl >= 2) {
                v->limit_cycle = 1;
                v->cycle_amplitude = v->env_late;
                v->cycle_period = 2.0 * (l1 - l0) / (double)(nl - 1);
            }
            if (!v->unstable) v->unstable_signal = -1;
        }
    }
    /* not reached: the output never came within 5 % of the move of its target after the
     * reference arrived */
    v->not_reached = a->n > 0 && !a->move_done;
    /* settled: within the band from the last exit on, for the dwell before the end */
    v->settle_band = a->settle_band;
    v->dwell = a->dwell;
    v->settle_time = -1.0;
    if (a->n > 0) {
        double from = a->t_out >= 0.0 ? a->t_out + a->T : a->t_start;
        if (a->t_last - from >= a->dwell - 0.5 * a->T) v->settle_time = from - a->t_start;
    }
    v->not_settled = a->n > 0 && v->settle_time < 0.0;
    v->status = v->unstable ? FA_STATUS_UNSTABLE : v->limit ? FA_STATUS_LIMIT : v->not_reached ? FA_STATUS_NOT_REACHED
              : v->undetermined ? FA_STATUS_UNDETERMINED : v->limit_cycle ? FA_STATUS_LIMIT_CYCLE
              : v->saturated ? FA_STATUS_SATURATED : v->not_settled ? FA_STATUS_NOT_SETTLED : FA_STATUS_OK;
}

void fa_verdict_check_model(fa_verdict *v, const fa_config *c, double rho, double T, double peak_current)
{
    fa_arm arm;
    fa_config_arm(c, &arm);
    v->model_rho = rho;
    v->model_ratio = -1.0;
    int linear = arm.friction.coulomb_pos == 0.0 && arm.friction.coulomb_neg == 0.0 && c->inner_coulomb_comp == 0.0 &&
                 c->inner_coulomb_comp_pos == 0.0 && c->inner_coulomb_comp_neg == 0.0 && !(c->encoder_cpr > 0.0) &&
                 c->tip_noise_std == 0.0 && peak_current < FA_VERDICT_SAT_LEVEL * v->i_limit;
    if (!(rho >= 0.0) || !(T > 0.0)) { v->model_check = FA_MODEL_NOT_COMPARED; return; }
    if (!linear) { v->model_check = FA_MODEL_NOT_LINEAR; return; }
    if (v->window_start < 0.0) { v->model_check = FA_MODEL_MARGINAL; return; }
    /* from the early window's start to the late one's */
    double d = v->window_late - v->window_start, lam = log(rho) / T;
    v->model_ratio = exp(lam * d);
    if (fabs(lam) * d < log(FA_VERDICT_MODEL_MARGIN)) v->model_check = FA_MODEL_MARGINAL;
    else v->model_check = (rho > 1.0) == (v->unstable != 0) ? FA_MODEL_AGREES : FA_MODEL_DISAGREES;
}

const char *fa_status_name(int s)
{
    switch (s) {
    case FA_STATUS_OK: return "ok";
    case FA_STATUS_SATURATED: return "saturated";
    case FA_STATUS_LIMIT: return "limit";
    case FA_STATUS_UNSTABLE: return "unstable";
    case FA_STATUS_LIMIT_CYCLE: return "limit_cycle";
    case FA_STATUS_UNDETERMINED: return "undetermined";
    case FA_STATUS_NOT_REACHED: return "not_reached";
    case FA_STATUS_NOT_SETTLED: return "not_settled";
    default: return "failed";
    }
}

void fa_verdict_write_ini(FILE *f, const fa_verdict *v, int failed)
{
    char nm[32];
    fprintf(f, "status = %s\n", failed == FA_RUN_INTERRUPTED ? "interrupted" : failed ? "failed" : fa_status_name(v->status));
    int any = v->unstable || v->limit || v->saturated || v->limit_cycle || v->undetermined || v->not_reached || v->not_settled;
    fprintf(f, "verdicts =%s%s%s%s%s%s%s%s   ; every rule that holds (docs/model.md)\n", v->unstable ? " unstable" : "",
            v->limit ? " limit" : "", v->not_reached ? " not_reached" : "", v->undetermined ? " undetermined" : "",
            v->limit_cycle ? " limit_cycle" : "", v->saturated ? " saturated" : "", v->not_settled ? " not_settled" : "",
            any ? "" : " ok");
    fprintf(f, "envelope_growth = %.6g   ; max |tip error| over [%.4g, %.4g] s / over [%.4g, %.4g) s (-1: run too short "
               "after the move); unstable above %.3g\n", v->growth, v->window_late, v->window_end, v->window_start,
            v->window_mid, (double)FA_VERDICT_GROWTH);
    fprintf(f, "envelope_late_rad = %.6g   ; rad, counted as growth above %.6g\n", v->env_late, v->floor);
    fprintf(f, "envelope_growth_states =");
    for (int j = 0; j < v->n_sig; j++) fprintf(f, " %.6g", v->sig_growth[j]);
    fprintf(f, "   ; the same ratio for");
    for (int j = 0; j < v->n_sig; j++) fprintf(f, " %s", fa_verdict_signal_name(j, nm, sizeof nm));
    fprintf(f, " (-1: not assessed)\n");
    fprintf(f, "unstable_signal = %s   ; the state whose growth made the run unstable\n",
            v->unstable ? fa_verdict_signal_name(v->unstable_signal, nm, sizeof nm) : "none");
    fprintf(f, "oscillation_period_s = %.6g   ; s, from the error's turning points after the move (-1: none); each compared "
               "window lasts %.4g s\n", v->period, v->window_len);
    fprintf(f, "limit_cycle_amplitude_rad = %.6g   ; rad, the late envelope of a bounded oscillation (-1: no limit cycle)\n",
            v->limit_cycle ? v->cycle_amplitude : -1.0);
    fprintf(f, "limit_cycle_period_s = %.6g   ; s, its period in the late window\n", v->limit_cycle ? v->cycle_period : -1.0);
    fprintf(f, "reached = %s   ; the output came within %.3g %% of the move of its target\n", v->not_reached ? "no" : "yes",
            (double)FA_VERDICT_BAND_PCT);
    if (v->not_settled)
        fprintf(f, "settled = no   ; not within %.6g rad of the target for the dwell of %.4g s (one period of the first "
                   "mode) before the end\n", v->settle_band, v->dwell);
    else
        fprintf(f, "settled = yes   ; within %.6g rad of the target from %.6g s on, for at least the dwell of %.4g s (one "
                   "period of the first mode) before the end\n", v->settle_band, v->settle_time, v->dwell);
    if (v->model_check != FA_MODEL_NOT_COMPARED) {
        static const char *const mc[] = {"not_compared", "not_linear", "marginal", "agrees", "disagrees"};
        fprintf(f, "loop_spectral_radius = %.9g   ; the linear loop model's (src/analysis/loop_model.h)\n", v->model_rho);
        fprintf(f, "loop_model_check = %s   ; the verdict against it where the run is linear (growth across the windows "
                   "%.4g x predicted; marginal within %.3g x either way)\n", mc[v->model_check], v->model_ratio,
                (double)FA_VERDICT_MODEL_MARGIN);
    }
    fprintf(f, "deflection_limit_rad = %.6g   ; rad, [beam] max_deflection\n", v->defl_limit);
    fprintf(f, "saturation_share_pct = %.6g   ; %% of the move (%.4g s) with |current| >= %.4g x %.6g A; saturated "
               "from %.3g %%\n", 100.0 * v->sat_share, v->move_time, (double)FA_VERDICT_SAT_LEVEL, v->i_limit,
            100.0 * FA_VERDICT_SAT_SHARE);
}

int fa_verdict_warn(FILE *f, const char *name, const fa_verdict *v)
{
    int k = 0;
    char nm[32];
    if (v->unstable) {
        if (v->unstable_signal == FA_VSIG_ERROR)
            fprintf(f, "flexarm-run: warning: %s: unstable: the tip error's envelope grew %.3g x over the last %.3g s of "
                       "the run (%.4g -> %.4g mrad)\n", name, v->growth, v->window_end - v->window_start, 1e3 * v->env_early,
                    1e3 * v->env_late);
        else
            fprintf(f, "flexarm-run: warning: %s: unstable: the %s's envelope grew %.3g x over the last %.3g s of the run "
                       "(the tip error's %.3g x)\n", name, fa_verdict_signal_name(v->unstable_signal, nm, sizeof nm),
                    v->sig_growth[v->unstable_signal], v->window_end - v->window_start, v->growth);
        k++;
    }
    if (v->model_check == FA_MODEL_DISAGREES) {
        fprintf(f, "flexarm-run: warning: %s: the verdict (%s) disagrees with the linear loop model (spectral radius "
                   "%.6f) on this linear run\n", name, v->unstable ? "unstable" : "not unstable", v->model_rho);
        k++;
    }
    if (v->not_reached) {
        fprintf(f, "flexarm-run: warning: %s: not_reached: the output never came within %.3g %% of the move of its "
                   "target\n", name, (double)FA_VERDICT_BAND_PCT);
        k++;
    }
    if (v->undetermined) {
        fprintf(f, "flexarm-run: warning: %s: undetermined: the error oscillates (period %.4g s, %.4g mrad late) and the "
                   "compared windows last %.4g s: run longer to tell growth from a limit cycle\n", name, v->period,
                1e3 * v->env_late, v->window_len);
        k++;
    }
    if (v->limit_cycle) {
        fprintf(f, "flexarm-run: warning: %s: limit_cycle: a bounded oscillation of +-%.4g mrad, period %.4g s, to the end "
                   "of the run\n", name, 1e3 * v->cycle_amplitude, v->cycle_period);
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
    if (v->not_settled) {
        fprintf(f, "flexarm-run: warning: %s: not_settled: the output did not stay within %.4g mrad of its target for "
                   "%.4g s (one period of the first mode) before the end of the run\n", name, 1e3 * v->settle_band, v->dwell);
        k++;
    }
    return k;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_metrics_incremental - the run metrics and the verdict's block envelopes, kept row by
 * row (fa_metrics_add, fa_verdict_add), equal a straightforward computation over the stored
 * rows: the same arithmetic, so exactly.  On synthetic rows (irregular times, gaps, times
 * before 0 and beyond the run, non-finite errors) and on the simulated runs of every shipped
 * config (and a longer one, whose residual samples are strided).  And a run's summary is
 * byte for byte the same with the trace on and off. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "run/run.h"
#include "support_run.h"

/* ---------- the reference: every figure from the whole array of rows ---------- */

typedef struct {
    double ise, max_defl, peak_current, peak_over, last_out_1, last_out_2, last_out_5;
    double ripple, t_arrive, max_track, err_check, dist_peak, dist_ise, ring_tip[FA_METRICS_WINDOW],
        ring_motor[FA_METRICS_WINDOW];
    long n_res;
    double res_v[FA_METRICS_WINDOW];
    double blk[FA_VERDICT_BLOCKS], bmin[FA_VERDICT_BLOCKS], bmax[FA_VERDICT_BLOCKS];
    double sblk[FA_VERDICT_SIGNALS][FA_VERDICT_BLOCKS];
} ref_t;

static int ref_block(double duration, double t)
{
    int k = duration > 0.0 ? (int)floor(t / duration * FA_VERDICT_BLOCKS) : 0;
    return k < 0 ? 0 : k >= FA_VERDICT_BLOCKS ? FA_VERDICT_BLOCKS - 1 : k;
}

static void ref_max(double *m, double x)
{
    double e = fabs(x);
    if (!isfinite(e)) e = HUGE_VAL;
    if (e > *m) *m = e;
}

/* a: an accumulator just initialised for the config (its constants only are read) */
static void reference(const fa_metrics_acc *a, const fa_trace_row *rows, long n, int nm, ref_t *r)
{
    const double T = a->T, sc = a->scale;
    memset(r, 0, sizeof *r);
    r->last_out_1 = r->last_out_2 = r->last_out_5 = -1.0;
    r->err_check = r->t_arrive = -1.0;
    r->dist_peak = r->dist_ise = -1.0;
    for (int k = 0; k < FA_VERDICT_BLOCKS; k++) r->blk[k] = -1.0, r->bmin[k] = INFINITY, r->bmax[k] = -INFINITY;
    for (int j = 0; j < FA_VERDICT_SIGNALS; j++)
        for (int k = 0; k < FA_VERDICT_BLOCKS; k++) r->sblk[j][k] = -1.0;
    double res_t0 = 0.0;
    for (long i = 0; i < n; i++) {
        const fa_trace_row *w = &rows[i];
        double tip = w->theta[nm - 1], y = a->motor_step ? w->theta_m : tip;
        double e = a->motor_step ? 0.0 : tip - w->theta_ref;
        r->ise += e * e * T;
        if (fabs(w->deflection) > r->max_defl) r->max_defl = fabs(w->deflection);
        if (fabs(w->current) > r->peak_current) r->peak_current = fabs(w->current);
        if (w->t >= a->t_start) {
            double dev = fabs(y - a->target);
            if (dev > 0.01 * sc) r->last_out_1 = w->t;
            if (dev > 0.02 * sc) r->last_out_2 = w->t;
            if (dev > 0.05 * sc) r->last_out_5 = w->t;
            if ((y - a->target) * a->dir > r->peak_over) r->peak_over = (y - a->target) * a->dir;
        }
        if (!a->motor_step) {
            double track = fabs(tip - w->theta_nr), dev = fabs(tip - a->end_ref);
            if (track > r->max_track) r->max_track = track;
            if (fabs(w->theta_ref - a->end_ref) > 1e-9 * sc) r->ripple = 0.0, r->t_arrive = -1.0, r->n_res = 0;
            else {
                if (dev > r->ripple) r->ripple = dev;
                if (r->t_arrive < 0.0) r->t_arrive = w->t, res_t0 = w->t;
                long j = (long)floor((w->t - res_t0) / T + 0.5);
                if (j % a->res_stride == 0 && r->n_res < FA_METRICS_WINDOW) r->res_v[r->n_res++] = tip - a->end_ref;
            }
            double tc = a->t_check >= 0.0 ? a->t_check : r->t_arrive >= 0.0 ? r->t_arrive + a->allowance : INFINITY;
            if (r->err_check < 0.0 && w->t >= tc - 0.5 * T) r->err_check = dev;
            if (w->t >= a->t_dist - 0.5 * T) {
                if (r->dist_peak < 0.0) r->dist_peak = r->dist_ise = 0.0;
                if (track > r->dist_peak) r->dist_peak = track;
                r->dist_ise += (tip - w->theta_nr) * (tip - w->theta_nr) * T;
            }
        }
        /* the verdict's blocks: the error, its extremes, the current, the motor error, the deflections */
        double err = a->motor_step ? w->theta_m - w->theta_mr : tip - w->theta_nr;
        int k = ref_block(a->verdict.duration, w->t);
        ref_max(&r->blk[k], err);
        if (err < r->bmin[k]) r->bmin[k] = err;
        if (err > r->bmax[k]) r->bmax[k] = err;
        ref_max(&r->sblk[FA_VSIG_CURRENT][k], w->current);
        if (!a->motor_step) ref_max(&r->sblk[FA_VSIG_MOTOR][k], w->theta_m - w->theta_mr);
        for (int q = 0; q < nm; q++) ref_max(&r->sblk[FA_VSIG_DEFL + q][k], w->theta[q] - w->theta_m);
        r->ring_tip[i % a->window] = tip;
        r->ring_motor[i % a->window] = w->theta_m;
    }
}

/* x and y the same double (NaN equal to NaN) */
#define SAME(x, y, what) ck_assert_msg((x) == (y) || (isnan(x) && isnan(y)), "%s: %.17g against the reference's %.17g", \
                                       what, (double)(x), (double)(y))

static void check_against_reference(const fa_config *c, const fa_trace_row *rows, long n, int nm, const char *what)
{
    fa_metrics_acc *a = malloc(sizeof *a), *a0 = malloc(sizeof *a0);
    ref_t *r = malloc(sizeof *r);
    ck_assert(a && a0 && r);
    fa_metrics_init(a0, c);
    fa_metrics_init(a, c);
    for (long i = 0; i < n; i++) fa_metrics_add(a, &rows[i], nm);
    reference(a0, rows, n, nm, r);
    char m[200];
#define S(field) (snprintf(m, sizeof m, "%s: %s", what, #field), m)
    SAME(a->ise, r->ise, S(ise));
    SAME(a->max_defl, r->max_defl, S(max_defl));
    SAME(a->peak_current, r->peak_current, S(peak_current));
    SAME(a->peak_over, r->peak_over, S(peak_over));
    SAME(a->last_out_1, r->last_out_1, S(last_out_1));
    SAME(a->last_out_2, r->last_out_2, S(last_out_2));
    SAME(a->last_out_5, r->last_out_5, S(last_out_5));
    SAME(a->ripple, r->ripple, S(ripple));
    SAME(a->t_arrive, r->t_arrive, S(t_arrive));
    SAME(a->max_track, r->max_track, S(max_track));
    SAME(a->err_check, r->err_check, S(err_check));
    SAME(a->dist_peak, r->dist_peak, S(dist_peak));
    SAME(a->dist_ise, r->dist_ise, S(dist_ise));
    ck_assert_msg(a->n_res == r->n_res, "%s: %ld residual samples, the reference %ld", what, a->n_res, r->n_res);
    for (long i = 0; i < r->n_res; i++) SAME(a->res_v[i], r->res_v[i], S(res_v));
    long w = n < a->window ? n : a->window;
    for (long k = 0; k < w; k++) {
        SAME(a->ring_tip[k], r->ring_tip[k], S(ring_tip));
        SAME(a->ring_motor[k], r->ring_motor[k], S(ring_motor));
    }
    for (int k = 0; k < FA_VERDICT_BLOCKS; k++) {
        SAME(a->verdict.blk[k], r->blk[k], S(verdict.blk));
        SAME(a->verdict.bmin[k], r->bmin[k], S(verdict.bmin));
        SAME(a->verdict.bmax[k], r->bmax[k], S(verdict.bmax));
        for (int j = 1; j < FA_VERDICT_SIGNALS; j++) SAME(a->verdict.sblk[j][k], r->sblk[j][k], S(verdict.sblk));
    }
#undef S
    ck_assert_int_eq(a->n, n);
    free(a);
    free(a0);
    free(r);
}

/* ---------- synthetic rows ---------- */

static double urand(unsigned long *s)
{
    *s = *s * 6364136223846793005UL + 1442695040888963407UL;
    return (double)(*s >> 11) / 9007199254740992.0;
}

START_TEST(synthetic_rows_equal_the_reference)
{
    static const char *const cfgs[] = {"two_mass_scheme1.ini", "single_mass_motor_step.ini"};
    unsigned long seed = 12345;
    for (int ci = 0; ci < 2; ci++) {
        fa_config c;
        char path[256];
        snprintf(path, sizeof path, "data/%s", cfgs[ci]);
        fa_test_load(&c, path, NULL, 0);
        int nm = c.beam_B.n;
        long n = 6000;
        fa_trace_row *rows = calloc((size_t)n, sizeof *rows);
        ck_assert(rows != NULL);
        double t = -0.01, end = c.exp_kind == FA_EXP_MOTOR_STEP ? c.step_amplitude : c.traj_end;
        for (long i = 0; i < n; i++) {
            fa_trace_row *w = &rows[i];
            /* mostly one period a row; now and then a gap (a lost rig sample) or a repeat */
            double u = urand(&seed);
            t += u < 0.9 ? c.inner_period : u < 0.97 ? c.inner_period * (1.0 + floor(20.0 * urand(&seed))) : 0.0;
            if (i == n - 300) t = c.sim_duration * (1.0 + 1e-3);   /* beyond the run's last block */
            w->t = t;
            int arrived = t > 0.4 * c.sim_duration;
            w->theta_ref = arrived ? end : end * t / (0.4 * c.sim_duration);
            w->theta_nr = w->theta_ref + 1e-4 * (urand(&seed) - 0.5);
            w->theta_mr = w->theta_ref;
            w->theta_m = w->theta_ref + 2e-3 * sin(37.0 * t) * exp(-t) + 1e-4 * (urand(&seed) - 0.5);
            for (int q = 0; q < nm; q++) w->theta[q] = w->theta_m + 0.01 * (q + 1) * sin(11.0 * t + q) * exp(-2.0 * t);
            w->current = 2.0 * sin(5.0 * t) * (urand(&seed) < 0.02 ? 10.0 : 1.0);
            if (i == 2500) w->theta[nm - 1] = NAN;   /* a non-finite error and deflection */
            if (i == 2600) w->current = INFINITY;
            w->deflection = w->theta_m - w->theta[nm - 1];
        }
        check_against_reference(&c, rows, n, nm, cfgs[ci]);
        free(rows);
    }
}
END_TEST

/* ---------- simulated rows ---------- */

static long simulate_rows(const fa_config *c, fa_trace_row **out)
{
    fa_arm arm;
    fa_controllers *ctl = malloc(sizeof *ctl);
    fa_runner *rn = malloc(sizeof *rn);
    fa_sim sim;
    fa_sim_opts so;
    char err[1024];
    ck_assert(ctl && rn);
    fa_config_arm(c, &arm);
    ck_assert_msg(fa_controllers_build(c, &arm, ctl, err, sizeof err) == 0, "%s", err);
    fa_config_sim_opts(c, &so);
    ck_assert_int_eq(fa_sim_init(&sim, &arm, &so, err, sizeof err), 0);
    fa_plant_io io = fa_sim_plant_io(&sim);
    long steps = fa_config_samples(c);
    fa_trace_row *rows = malloc(sizeof *rows * (size_t)steps);
    ck_assert(rows != NULL);
    for (long k = 0; k < steps; k++) {
        fa_sample smp;
        ck_assert_int_eq(io.read(io.ctx, &smp), 0);
        if (k == 0) fa_runner_init(rn, c, ctl, &smp);
        double i = fa_runner_step(rn, &smp, &rows[k]);
        ck_assert_int_eq(io.command(io.ctx, i), 0);
    }
    fa_sim_free(&sim);
    free(ctl);
    free(rn);
    *out = rows;
    return steps;
}

START_TEST(simulated_runs_equal_the_reference)
{
    for (int ci = 0; ci <= FA_TEST_N_SHIPPED; ci++) {
        fa_config c;
        char path[256];
        const char *set[] = {"sim.duration=40"};   /* the last: 40 s, residual samples every 4th period */
        snprintf(path, sizeof path, "data/%s", ci < FA_TEST_N_SHIPPED ? fa_test_shipped[ci] : "single_mass_scheme1.ini");
        fa_test_load(&c, path, set, ci < FA_TEST_N_SHIPPED ? 0 : 1);
        fa_trace_row *rows;
        long n = simulate_rows(&c, &rows);
        check_against_reference(&c, rows, n, c.beam_B.n, path);
        free(rows);
    }
}
END_TEST

/* ---------- the summary with the trace on and off ---------- */

static char *summary_of(const fa_config *c, const fa_controllers *ctl, const fa_arm *arm, FILE *trace, size_t *len)
{
    fa_sim sim;
    fa_sim_opts so;
    fa_metrics m;
    char err[1024], *buf = NULL;
    fa_config_sim_opts(c, &so);
    ck_assert_int_eq(fa_sim_init(&sim, arm, &so, err, sizeof err), 0);
    fa_plant_io io = fa_sim_plant_io(&sim);
    fa_run_opts ro = {trace, 1, 1, 0, NULL, NULL};
    ck_assert_msg(fa_run(c, ctl, &io, &ro, &m, err, sizeof err) == 0, "%s", err);
    fa_sim_free(&sim);
    FILE *f = open_memstream(&buf, len);
    ck_assert(f != NULL);
    fa_metrics_write_ini(f, c, ctl, &m);
    fa_verdict_write_ini(f, &m.verdict, 0);
    fclose(f);
    return buf;
}

START_TEST(summary_same_with_the_trace_on_and_off)
{
    for (int ci = 0; ci < FA_TEST_N_SHIPPED; ci++) {
        fa_config c;
        fa_arm arm;
        char path[256], err[1024];
        snprintf(path, sizeof path, "data/%s", fa_test_shipped[ci]);
        fa_test_load(&c, path, NULL, 0);
        fa_config_arm(&c, &arm);
        fa_controllers *ctl = malloc(sizeof *ctl);
        ck_assert(ctl != NULL);
        ck_assert_msg(fa_controllers_build(&c, &arm, ctl, err, sizeof err) == 0, "%s", err);
        char *tb = NULL;
        size_t tl = 0, l0 = 0, l1 = 0;
        FILE *tf = open_memstream(&tb, &tl);
        ck_assert(tf != NULL);
        char *s1 = summary_of(&c, ctl, &arm, tf, &l1), *s0 = summary_of(&c, ctl, &arm, NULL, &l0);
        fclose(tf);
        ck_assert_msg(tl > 1000, "%s: a trace of %zu bytes", path, tl);
        ck_assert_msg(l0 == l1 && memcmp(s0, s1, l0) == 0, "%s: the summary differs with the trace on", path);
        free(s0);
        free(s1);
        free(tb);
        free(ctl);
    }
}
END_TEST

int main(void)
{
    Suite *s = suite_create("metrics_incremental");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, synthetic_rows_equal_the_reference);
    tcase_add_test(tc, simulated_runs_equal_the_reference);
    tcase_add_test(tc, summary_same_with_the_trace_on_and_off);
    suite_add_tcase(s, tc);
    SRunner *sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? 1 : 0;
}

/* SPDX-License-Identifier: MIT */
/* sim_plant.c - the simulated arm of the `sim` HAL variant (see sim_plant.h). */
#include "sim_plant.h"

static float dot(const float *a, const float *x, int n)
{
    float d = 0.0f;
    int k;
    for (k = 0; k < n; k++) d += a[k] * x[k];
    return d;
}

static void mul(const float *M, float *x, int n)
{
    float y[FA_SIM_PLANT_MAX_NX];
    int r;
    for (r = 0; r < n; r++) y[r] = dot(M + r * n, x, n);
    for (r = 0; r < n; r++) x[r] = y[r];
}

static float fabs_f(float v) { return v < 0.0f ? -v : v; }

void fa_sim_plant_init(fa_sim_plant *p, const fa_sim_plant_coeffs *c)
{
    int k;
    p->c = c;
    for (k = 0; k < FA_SIM_PLANT_MAX_NX; k++) p->x[k] = k < c->nx ? c->x0[k] : 0.0f;
#ifdef BOARD_SIM_ZERO_AT_BOOT
    p->origin = p->x[0];
#else
    p->origin = 0.0f;
#endif
    p->i_now = p->i_interval = 0.0f;
    p->sampled = 0;
    p->latched = 0;
    p->latched_ctx = 0;
    p->steps = 0;
}

void fa_sim_plant_step(fa_sim_plant *p, float i)
{
    const fa_sim_plant_coeffs *c = p->c;
    int nx = c->nx, s, r;
    float *x = p->x;
    if (!(i <= c->i_max)) i = i > 0.0f ? c->i_max : 0.0f;   /* NaN is never applied */
    if (i < -c->i_max) i = -c->i_max;
    for (s = 0; s < c->substeps; s++) {
        float ki = c->K * i, drive = dot(c->drive_row, x, nx) + ki, u;
        float lvl = drive >= 0.0f ? c->coulomb_pos : c->coulomb_neg;
        if (fabs_f(x[1]) < c->window && fabs_f(drive) <= lvl) {
            x[1] = 0.0f;   /* static friction holds the motor */
            mul(c->Ps, x, nx);
            continue;
        }
        if (fabs_f(x[1]) >= c->window) u = ki - (x[1] > 0.0f ? c->coulomb_pos : -c->coulomb_neg);
        else u = ki - (drive >= 0.0f ? lvl : -lvl);   /* breaking away */
        {
            float y[FA_SIM_PLANT_MAX_NX];
            for (r = 0; r < nx; r++) y[r] = dot(c->P + r * nx, x, nx) + c->q[r] * u;
            for (r = 0; r < nx; r++) x[r] = y[r];
        }
    }
    p->steps++;
}

/* ---- the HAL functions ---------------------------------------------------------------- */

static int32_t plant_encoder(void *ctx)
{
    fa_sim_plant *p = (fa_sim_plant *)ctx;
    float counts;
    /* the sampling instant: advance over the period just ended with the current it held */
    if (p->sampled) fa_sim_plant_step(p, p->i_interval);
    p->sampled = 1;
    p->i_interval = p->i_now;
    counts = (p->x[0] - p->origin) * ((float)p->c->cpr / 6.28318530718f);
    return (int32_t)(counts >= 0.0f ? counts + 0.5f : counts - 0.5f);
}

static int plant_sensors(void *ctx, fa_real *tip, fa_real *inter, int n_inter)
{
    fa_sim_plant *p = (fa_sim_plant *)ctx;
    int n = p->c->n, k;
    *tip = (fa_real)(p->x[2 + n - 1] - p->origin);   /* in the encoder's frame */
    for (k = 0; k < n_inter && k < n - 1; k++) inter[k] = (fa_real)(p->x[2 + k] - p->origin);
    return 0;
}

static fa_real plant_current(void *ctx) { return (fa_real)((fa_sim_plant *)ctx)->i_interval; }

static void plant_set_current(void *ctx, fa_real amps)
{
    fa_sim_plant *p = (fa_sim_plant *)ctx;
    p->i_now = (float)amps;
    if (p->latched && p->latched(p->latched_ctx)) p->i_interval = 0.0f;   /* a latch cuts the drive at once */
}

/* The rig HAL has one context; the plant's functions find the board's through a
 * trampoline for the clock and the UART. */
static fa_rig_hal board_part;

static uint32_t tr_micros(void *ctx) { (void)ctx; return board_part.micros(board_part.ctx); }
static size_t tr_read(void *ctx, uint8_t *b, size_t n) { (void)ctx; return board_part.uart_read(board_part.ctx, b, n); }
static size_t tr_write(void *ctx, const uint8_t *b, size_t n) { (void)ctx; return board_part.uart_write(board_part.ctx, b, n); }
/* the board's enable line (PB12) as it is, and the plant's drive cut when it drops */
static void tr_set_enable(void *ctx, int on)
{
    if (board_part.set_enable) board_part.set_enable(board_part.ctx, on);
    if (!on) ((fa_sim_plant *)ctx)->i_interval = 0.0f;
}

void fa_sim_plant_attach(fa_sim_plant *p, fa_rig_hal *h)
{
    board_part = *h;
    h->ctx = p;
    h->micros = tr_micros;
    h->uart_read = tr_read;
    h->uart_write = tr_write;
    h->set_enable = tr_set_enable;
    h->read_encoder = plant_encoder;
    h->read_sensors = plant_sensors;
    h->read_current = plant_current;
    h->set_current = plant_set_current;
}

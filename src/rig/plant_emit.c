/* SPDX-License-Identifier: GPL-3.0-or-later */
/* plant_emit.c - see plant_emit.h */
#include "rig/plant_emit.h"

#include <math.h>

#include "emit/emit.h"
#include "rig/rig_session.h"
#include "rig/virtual_rig.h"
#include "sim/sim.h"

static void fa__f32(FILE *f, double v)
{
    /* %.9g round-trips binary32; %#.9g keeps a decimal point for the f suffix */
    fprintf(f, "%#.9gf", (double)(float)v);
}

static void fa__row(FILE *f, const double *v, int n)
{
    for (int k = 0; k < n; k++) {
        if (k) fprintf(f, ", ");
        fa__f32(f, v[k]);
    }
}

int fa_rig_emit_plant_header(const fa_config *cfg, FILE *f, char *err, size_t errlen)
{
    fa_arm arm;
    fa_sim_opts so;
    fa_sim s;
    fa_config_arm(cfg, &arm);
    fa_vrig_sim_opts(cfg, 1, &so);
    if (fa_sim_init(&s, &arm, &so, err, errlen)) return 2;
    int nx = s.nx;
    double x0[FA_SIM_NX];
    x0[0] = s.theta_m;
    x0[1] = s.omega_m;
    for (int k = 0; k < s.n; k++) { x0[2 + k] = s.theta[k]; x0[2 + s.n + k] = s.dtheta[k]; }
    /* the virtual rig's limits (src/rig/virtual_rig.c): above the host's, so that the host's
     * safety stops are what a session sees */
    double ilim = 1.25 * fmax(cfg->inner_current_limit, fmax(cfg->motor_current_limit, cfg->rig_max_current));
    fprintf(f, "/* SPDX-License-Identifier: MIT */\n"
               "/* Generated from %s: the simulated arm of the firmware's sim HAL variant\n"
               " * (firmware/stm32f405/sim_plant.h).  Do not edit; regenerate from the config. */\n"
               "#ifndef FLEXARM_SIM_PLANT_DATA_H\n#define FLEXARM_SIM_PLANT_DATA_H\n\n#include \"sim_plant.h\"\n\n",
            cfg->path);
    fprintf(f, "#define FLEXARM_RIG_CPR %uu\n", (unsigned)fa_rig_counts_per_rev(cfg));
    fprintf(f, "#define FLEXARM_RIG_CURRENT_LIMIT ((fa_real)");
    fa__f32(f, ilim);
    fprintf(f, ")\n#define FLEXARM_RIG_ANGLE_LIMIT ((fa_real)");
    fa__f32(f, 1.25 * cfg->rig_max_motor_angle);
    fprintf(f, ")\n#define FLEXARM_RIG_WATCHDOG_US %uu\n\n", (unsigned)floor(cfg->rig_watchdog * 1e6 + 0.5));
    fprintf(f, "static const float flexarm_plant_P[%d] = {\n", nx * nx);
    for (int r = 0; r < nx; r++) { fprintf(f, "    "); fa__row(f, s.P[r], nx); fprintf(f, ",\n"); }
    fprintf(f, "};\nstatic const float flexarm_plant_Ps[%d] = {\n", nx * nx);
    for (int r = 0; r < nx; r++) { fprintf(f, "    "); fa__row(f, s.Ps[r], nx); fprintf(f, ",\n"); }
    fprintf(f, "};\nstatic const float flexarm_plant_q[%d] = {", nx);
    fa__row(f, s.q, nx);
    fprintf(f, "};\nstatic const float flexarm_plant_drive_row[%d] = {", nx);
    fa__row(f, s.drive_row, nx);
    fprintf(f, "};\nstatic const float flexarm_plant_x0[%d] = {", nx);
    fa__row(f, x0, nx);
    fprintf(f, "};\n\n/* n, nx, substeps, cpr, K, i_max, Coulomb +/-, stiction window, P, q, Ps, drive row, x0 */\n"
               "static const fa_sim_plant_coeffs flexarm_plant = {%d, %d, %d, %uu, ", s.n, nx, s.substeps,
            (unsigned)fa_rig_counts_per_rev(cfg));
    fa__f32(f, s.arm.motor.K); fprintf(f, ", ");
    fa__f32(f, s.arm.motor.i_max); fprintf(f, ", ");
    fa__f32(f, s.arm.friction.coulomb_pos); fprintf(f, ", ");
    fa__f32(f, s.arm.friction.coulomb_neg); fprintf(f, ", ");
    fa__f32(f, s.arm.friction.stiction_window);
    fprintf(f, ",\n    flexarm_plant_P, flexarm_plant_q, flexarm_plant_Ps, flexarm_plant_drive_row, flexarm_plant_x0};\n\n"
               "#endif\n");
    fa_sim_free(&s);
    if (ferror(f)) { snprintf(err, errlen, "error: writing the plant header failed"); return 1; }
    return 0;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* arm.c - the beam's ℳ, 𝒜, ℬ from the physical data ([beam] model, src/model/beam_build.c)
 * and the physical arm of a validated config (fa_config_arm). */
#include "config/keys.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model/beam_build.h"

/* Copy a beam into the config's [beam] M, A, B (and the coupling when cpl is given). */
static void fa__store_beam(fa_config *c, const fa_beam *b, const fa_coupling *cpl)
{
    int n = b->n;
    c->beam_M.n = c->beam_A.n = n * n;
    c->beam_M.rows = c->beam_A.rows = n;
    c->beam_B.n = n;
    c->beam_B.rows = 1;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            c->beam_M.v[i * n + j] = b->M[i][j];
            c->beam_A.v[i * n + j] = b->A[i][j];
        }
        c->beam_B.v[i] = b->B[i];
    }
    if (cpl) {
        c->coupling_H.n = n;
        c->coupling_H.rows = 1;
        for (int i = 0; i < n; i++) c->coupling_H.v[i] = cpl->H[i];
        c->coupling_h = cpl->h;
    }
}

/* [beam] model: build ℳ, 𝒜, ℬ (and for the cantilever ℋ, h) from the physical data or an
 * imported model (src/model/beam_build.c). */
int fa__build_beam(fa_parse_ctx *p)
{
    fa_config *c = p->cfg;
    static const char *const per_model[][6] = {
        {"M", "A", "B", NULL},
        {"EI", "length", "hub_radius", "positions", "masses", NULL},
        {"num", "den", NULL},
        {"ss_A", "ss_B", "ss_C", NULL},
    };
    static const char *const model_name[] = {"matrix", "lumped_cantilever", "transfer_function", "state_space"};
    char why[256];
    fa_beam b;
    memset(&b, 0, sizeof b);
    /* a key of another model is a mistake (and would be ignored) */
    for (int m = 0; m < 4; m++) {
        if (m == c->beam_model) continue;
        for (int k = 0; per_model[m][k]; k++)
            if (fa__given(c, "beam", per_model[m][k]))
                return fa__fail_key(p, "beam", per_model[m][k], "[beam] %s belongs to model = %s, but model = %s",
                                    per_model[m][k], model_name[m], model_name[c->beam_model]);
    }
    for (int k = 0; per_model[c->beam_model][k]; k++) {
        const char *key = per_model[c->beam_model][k];
        if (!strcmp(key, "hub_radius") || !strcmp(key, "positions")) continue;
        if (!fa__given(c, "beam", key))
            return fa__fail(p, p->line, "missing required key '%s' in [beam] (model = %s)", key, model_name[c->beam_model]), -1;
    }
    if (c->beam_model == FA_BEAM_MATRIX) return 0;
    if (c->beam_model == FA_BEAM_LUMPED_CANTILEVER) {
        fa_cantilever cl;
        fa_coupling cpl;
        int n = c->beam_masses.n;
        if (fa__given(c, "coupling", "H") || fa__given(c, "coupling", "h"))
            return fa__fail_key(p, "coupling", fa__given(c, "coupling", "H") ? "H" : "h",
                                "[coupling] H and h follow from [beam] model = lumped_cantilever (the hub torque from the "
                                "same stiffness); remove them");
        if (n < 1 || n > FA_MAX_MASSES || c->beam_masses.rows != 1)
            return fa__fail_key(p, "beam", "masses", "[beam] masses has %d values; 1 to %d masses are supported", n, FA_MAX_MASSES);
        memset(&cl, 0, sizeof cl);
        cl.EI = c->beam_EI;
        cl.length = c->beam_length;
        cl.hub_radius = c->beam_hub_radius;
        cl.n = n;
        if (fa__given(c, "beam", "positions") && c->beam_positions.n != n)
            return fa__fail_key(p, "beam", "positions", "[beam] positions needs %d value%s (one per mass), got %d", n,
                                n > 1 ? "s" : "", c->beam_positions.n);
        for (int i = 0; i < n; i++) {
            cl.m[i] = c->beam_masses.v[i];
            cl.x[i] = fa__given(c, "beam", "positions") ? c->beam_positions.v[i] : c->beam_length * (i + 1) / n;
        }
        if (fa_beam_lumped_cantilever(&cl, &b, &cpl, why, sizeof why))
            return fa__fail_key(p, "beam", strstr(why, "mass ") ? "masses" : strstr(why, "position") ? "positions" : "EI",
                                "[beam] %s", why);
        fa__store_beam(c, &b, &cpl);
        return 0;
    }
    {
        fa_poly num[FA_MAX_MASSES], den;
        int n;
        const char *at = c->beam_model == FA_BEAM_STATE_SPACE ? "ss_A" : "num";
        if (c->beam_model == FA_BEAM_TRANSFER_FUNCTION) {
            int w = c->beam_num.n / c->beam_num.rows;
            n = c->beam_num.rows;
            if (n > FA_MAX_MASSES)
                return fa__fail_key(p, "beam", "num", "[beam] num has %d rows; 1 to %d masses are supported", n, FA_MAX_MASSES);
            if (c->beam_den.n > FA_POLY_MAX + 1 || w > FA_POLY_MAX + 1)
                return fa__fail_key(p, "beam", "den", "[beam] den and num are limited to degree %d", FA_POLY_MAX);
            den = fa_poly_const(0.0);
            den.deg = c->beam_den.n - 1;
            for (int k = 0; k < c->beam_den.n; k++) den.c[den.deg - k] = c->beam_den.v[k];
            for (int i = 0; i < n; i++) {
                num[i] = fa_poly_const(0.0);
                num[i].deg = w - 1;
                for (int k = 0; k < w; k++) num[i].c[w - 1 - k] = c->beam_num.v[i * w + k];
                fa_poly_trim(&num[i], 0.0);
            }
            fa_poly_trim(&den, 0.0);
            if (den.c[den.deg] == 0.0) return fa__fail_key(p, "beam", "den", "[beam] den is zero");
        } else {
            int ns = c->beam_ss_B.n;
            n = c->beam_ss_C.rows;
            if (c->beam_ss_A.rows != ns || c->beam_ss_A.n != ns * ns)
                return fa__fail_key(p, "beam", "ss_A", "[beam] ss_A must be %d×%d (as many states as ss_B has values)", ns, ns);
            if (c->beam_ss_C.n != n * ns)
                return fa__fail_key(p, "beam", "ss_C", "[beam] ss_C must have %d columns (one per state)", ns);
            if (ns != 2 * n || n > FA_MAX_MASSES)
                return fa__fail_key(p, "beam", "ss_C", "[beam] ss_C has %d rows (masses) for %d states; a beam of n masses "
                                    "(1..%d) has 2n states", n, ns, FA_MAX_MASSES);
            if (fa_ss_to_tf(ns, n, c->beam_ss_A.v, c->beam_ss_B.v, c->beam_ss_C.v, num, &den, why, sizeof why))
                return fa__fail_key(p, "beam", "ss_A", "[beam] %s", why);
        }
        if (fa_beam_from_tf(n, num, &den, &b, why, sizeof why)) return fa__fail_key(p, "beam", at, "[beam] %s", why);
        if (b.tip_damping != 0.0) {
            if (fa__given(c, "beam", "tip_damping"))
                return fa__fail_key(p, "beam", "tip_damping", "[beam] tip_damping given, but the denominator already "
                                    "has the damping term (%g 1/s)", b.tip_damping);
            c->tip_damping = b.tip_damping;
        }
        fa__store_beam(c, &b, NULL);
    }
    return 0;
}

void fa_config_arm(const fa_config *c, fa_arm *arm)
{
    int n = c->beam_B.n;
    memset(arm, 0, sizeof *arm);
    arm->beam.n = n;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            arm->beam.M[i][j] = c->beam_M.v[i * n + j];
            arm->beam.A[i][j] = c->beam_A.v[i * n + j];
        }
        arm->beam.B[i] = c->beam_B.v[i];
        arm->coupling.H[i] = c->coupling_H.v[i];
    }
    arm->beam.tip_damping = c->tip_damping;
    arm->beam.n_modal_zeta = c->beam_modal_damping.n;
    for (int k = 0; k < c->beam_modal_damping.n && k < FA_MAX_MASSES; k++) arm->beam.modal_zeta[k] = c->beam_modal_damping.v[k];
    arm->coupling.h = c->coupling_h;
    arm->motor.K = c->motor_K;
    arm->motor.J = c->motor_J;
    arm->motor.V = c->motor_V;
    arm->motor.i_max = c->motor_current_limit;
    arm->friction.coulomb_pos = c->coulomb_pos;
    arm->friction.coulomb_neg = c->coulomb_neg;
    arm->friction.viscous = c->friction_viscous;
    arm->friction.stiction_window = c->stiction_window;
}

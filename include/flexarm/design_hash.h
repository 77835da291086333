/* SPDX-License-Identifier: MIT */
/* flexarm/design_hash.h - the identity of a rig's design: which controller it runs, on
 * which rig parameters, over which link (docs/protocol.md, "Design hash").
 *
 * One implementation for the three places that compute it: `flexarm-run design
 * --emit-header` writes the coefficient blocks' hashes into the header, the rig firmware
 * (firmware/common/rig.c) reports them in HELLO together with the hashes of its own rig
 * parameters and link, and the host computes the same from its config before START.
 *
 * FNV-1a (32 bit) over a canonical byte serialisation, one hash per block:
 *
 *   0 inner    a(z), b(z) (sections, gain, b0 b1 b2 a1 a2 each), 1/K
 *   1 coulomb  Ĉ_F/K for + and - sign, the sign limit (nothing else when both are 0)
 *   2 decoupling  the kind; constant: C0 and the tip's index; exact: the masses, ℋ, h
 *   3 clamp    the command clamp i_limit and the direct flag
 *   4 rig      HELLO's sensors, intermediate sensors, modes, counts per revolution,
 *              current and angle limits, period range, watchdog
 *   5 link     the protocol version and the line's baud rate
 *
 * and the design hash = FNV-1a over the six block hashes (little-endian).  Reals enter
 * as the bit pattern of their binary32 rounding (what a float firmware holds, and what a
 * double host rounds to), -0 as +0; counts as u32, little-endian.  A block that is not
 * used is one marker byte: no inner loop at all (0xFF in blocks 0-3), the direct loop
 * (0xFE in blocks 0-2), decoupling none (its kind alone).  So two designs whose rig would
 * behave the same have the same hash, and any coefficient that changes what it does
 * changes its block's hash.
 */
#ifndef FLEXARM_DESIGN_HASH_H
#define FLEXARM_DESIGN_HASH_H

#include <stdint.h>
#include <string.h>

#include "inner.h"

#define FA_DESIGN_BLOCKS 6
enum {
    FA_DESIGN_BLOCK_INNER = 0,
    FA_DESIGN_BLOCK_COULOMB = 1,
    FA_DESIGN_BLOCK_DECOUPLING = 2,
    FA_DESIGN_BLOCK_CLAMP = 3,
    FA_DESIGN_BLOCK_RIG = 4,
    FA_DESIGN_BLOCK_LINK = 5
};

/* design flags (HELLO): what the inner loop does, so that a mismatch can be named */
#define FA_DESIGN_DECOUPLING_MASK 0x03u   /* fa_decoupling */
#define FA_DESIGN_COULOMB 0x04u           /* Coulomb compensation on */
#define FA_DESIGN_DIRECT 0x08u            /* the direct (single) loop */
#define FA_DESIGN_INNER 0x10u             /* an inner loop at all */

#define FA_FNV1A_INIT 2166136261u

static inline uint32_t fa_fnv1a(uint32_t h, const uint8_t *p, size_t n)
{
    size_t k;
    for (k = 0; k < n; k++) {
        h ^= p[k];
        h *= 16777619u;
    }
    return h;
}

static inline uint32_t fa_dh_u8(uint32_t h, uint8_t v) { return fa_fnv1a(h, &v, 1); }

static inline uint32_t fa_dh_u32(uint32_t h, uint32_t v)
{
    uint8_t b[4];
    b[0] = (uint8_t)(v & 0xFFu);
    b[1] = (uint8_t)((v >> 8) & 0xFFu);
    b[2] = (uint8_t)((v >> 16) & 0xFFu);
    b[3] = (uint8_t)(v >> 24);
    return fa_fnv1a(h, b, 4);
}

/* a real as its binary32 rounding */
static inline uint32_t fa_dh_real(uint32_t h, double x)
{
    float f = (float)x;
    uint32_t u;
    if (f == 0.0f) f = 0.0f;   /* -0 as +0 */
    memcpy(&u, &f, 4);
    return fa_dh_u32(h, u);
}

static inline uint32_t fa_dh_sos(uint32_t h, const fa_sos_coeffs *s)
{
    int k;
    h = fa_dh_u32(h, (uint32_t)s->n_sections);
    h = fa_dh_real(h, (double)s->gain);
    for (k = 0; k < s->n_sections && k < FLEXARM_SOS_MAX; k++) {
        const fa_biquad_coeffs *q = &s->sec[k];
        h = fa_dh_real(h, (double)q->b0);
        h = fa_dh_real(h, (double)q->b1);
        h = fa_dh_real(h, (double)q->b2);
        h = fa_dh_real(h, (double)q->a1);
        h = fa_dh_real(h, (double)q->a2);
    }
    return h;
}

/* Blocks 0-3 of an inner loop (NULL: none). */
static inline void fa_design_hash_inner(const fa_inner_coeffs *c, uint32_t out[FA_DESIGN_BLOCKS])
{
    uint32_t h;
    int k;
    if (!c) {
        for (k = FA_DESIGN_BLOCK_INNER; k <= FA_DESIGN_BLOCK_CLAMP; k++) out[k] = fa_dh_u8(FA_FNV1A_INIT, 0xFFu);
        return;
    }
    if (c->direct) {
        for (k = FA_DESIGN_BLOCK_INNER; k <= FA_DESIGN_BLOCK_DECOUPLING; k++) out[k] = fa_dh_u8(FA_FNV1A_INIT, 0xFEu);
    } else {
        h = fa_dh_sos(FA_FNV1A_INIT, &c->a);
        h = fa_dh_sos(h, &c->b);
        out[FA_DESIGN_BLOCK_INNER] = fa_dh_real(h, (double)c->inv_K);
        h = fa_dh_real(FA_FNV1A_INIT, (double)c->coulomb_pos_A);
        h = fa_dh_real(h, (double)c->coulomb_neg_A);
        if ((float)c->coulomb_pos_A != 0.0f || (float)c->coulomb_neg_A != 0.0f) h = fa_dh_real(h, (double)c->sign_limit);
        out[FA_DESIGN_BLOCK_COULOMB] = h;
        h = fa_dh_u8(FA_FNV1A_INIT, (uint8_t)c->decoupling);
        if (c->decoupling == FA_DECOUPLE_CONSTANT) {
            h = fa_dh_real(h, (double)c->c0);
            h = fa_dh_u32(h, (uint32_t)c->n_masses);
        } else if (c->decoupling == FA_DECOUPLE_EXACT) {
            h = fa_dh_u32(h, (uint32_t)c->n_masses);
            for (k = 0; k < c->n_masses && k < FLEXARM_MAX_MASSES; k++) h = fa_dh_real(h, (double)c->H[k]);
            h = fa_dh_real(h, (double)c->h);
        }
        out[FA_DESIGN_BLOCK_DECOUPLING] = h;
    }
    h = fa_dh_real(FA_FNV1A_INIT, (double)c->i_limit);
    out[FA_DESIGN_BLOCK_CLAMP] = fa_dh_u8(h, (uint8_t)(c->direct ? 1 : 0));
}

/* The design flags of an inner loop (NULL: none). */
static inline uint8_t fa_design_flags(const fa_inner_coeffs *c)
{
    uint8_t f;
    if (!c) return 0;
    if (c->direct) return (uint8_t)(FA_DESIGN_INNER | FA_DESIGN_DIRECT);
    f = (uint8_t)(FA_DESIGN_INNER | ((unsigned)c->decoupling & FA_DESIGN_DECOUPLING_MASK));
    if ((float)c->coulomb_pos_A != 0.0f || (float)c->coulomb_neg_A != 0.0f) f |= FA_DESIGN_COULOMB;
    return f;
}

/* Block 4: the rig parameters as HELLO carries them. */
static inline uint32_t fa_design_hash_rig(uint8_t sensors, uint8_t n_intermediate, uint8_t modes, uint32_t counts_per_rev,
                                          float current_limit, float angle_limit, uint32_t min_period_us,
                                          uint32_t max_period_us, uint32_t watchdog_us)
{
    uint32_t h = fa_dh_u8(FA_FNV1A_INIT, sensors);
    h = fa_dh_u8(h, n_intermediate);
    h = fa_dh_u8(h, modes);
    h = fa_dh_u32(h, counts_per_rev);
    h = fa_dh_real(h, (double)current_limit);
    h = fa_dh_real(h, (double)angle_limit);
    h = fa_dh_u32(h, min_period_us);
    h = fa_dh_u32(h, max_period_us);
    return fa_dh_u32(h, watchdog_us);
}

/* Block 5: the link. */
static inline uint32_t fa_design_hash_link(uint32_t proto_version, uint32_t baud)
{
    return fa_dh_u32(fa_dh_u32(FA_FNV1A_INIT, proto_version), baud);
}

/* The design hash over the six block hashes; never 0 (0 means "not checked" in START). */
static inline uint32_t fa_design_hash_total(const uint32_t blocks[FA_DESIGN_BLOCKS])
{
    uint32_t h = FA_FNV1A_INIT;
    int k;
    for (k = 0; k < FA_DESIGN_BLOCKS; k++) h = fa_dh_u32(h, blocks[k]);
    return h ? h : 1u;
}

/* The coefficients' hash: FNV-1a over blocks 0-3, what the emitted header and `design`
 * show (the rig adds its parameters and link for the design hash in HELLO). */
static inline uint32_t fa_design_hash_coeffs(const uint32_t blocks[FA_DESIGN_BLOCKS])
{
    uint32_t h = FA_FNV1A_INIT;
    int k;
    for (k = FA_DESIGN_BLOCK_INNER; k <= FA_DESIGN_BLOCK_CLAMP; k++) h = fa_dh_u32(h, blocks[k]);
    return h;
}

static inline const char *fa_design_block_name(int k)
{
    static const char *const names[FA_DESIGN_BLOCKS] = {"inner loop a(z), b(z), 1/K", "Coulomb compensation", "decoupling",
                                                        "command clamp", "rig parameters", "protocol version and baud"};
    return k >= 0 && k < FA_DESIGN_BLOCKS ? names[k] : "?";
}

#endif /* FLEXARM_DESIGN_HASH_H */

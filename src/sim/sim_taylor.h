/* SPDX-License-Identifier: GPL-3.0-or-later */
/* sim_taylor.h - inside sim/ only (not an interface): the Taylor order of the exact
 * integration, for its set-up (sim_setup.c) and for locating friction events (sim.c). */
#ifndef FLEXARM_SIM_TAYLOR_H
#define FLEXARM_SIM_TAYLOR_H

/* The smallest Taylor order K whose tail Σ_{k>K} a^k/k! (a = ‖B‖ L) is below 1e-17
 * (bounded by twice its first term once a/(K+2) <= 1/2). */
#define FA__TAIL 1e-17
static inline int fa__taylor_order(double a, int kmax)
{
    int k = 0;
    double t = a;   /* a^(k+1) / (k+1)! */
    while (k < kmax && (2.0 * t > FA__TAIL || a > 0.5 * (k + 2))) {
        k++;
        t *= a / (k + 1);
    }
    return k;
}

#endif

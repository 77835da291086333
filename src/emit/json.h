/* SPDX-License-Identifier: GPL-3.0-or-later */
/* json.h - the whole design as JSON (`flexarm-run design CONFIG --json FILE`), schema in
 * docs/json.md: the arm, every transfer function as coefficient arrays with its variable,
 * poles, zeros, modes, the loop's eigenvalues and margins, and every real-time coefficient
 * struct the run uses. */
#ifndef FLEXARM_JSON_H
#define FLEXARM_JSON_H

#include <stdio.h>

#include "analysis/loop_model.h"
#include "run/run.h"

/* lm may be NULL (no loop analysis); returns 0, or -1 on a write error. */
int fa_design_write_json(const fa_config *cfg, const fa_arm *arm, const fa_design *d, const fa_controllers *ctl,
                         const fa_loop_model *lm, FILE *f);

#endif

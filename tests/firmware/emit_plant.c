/* SPDX-License-Identifier: GPL-3.0-or-later */
/* emit_plant - write the sim HAL plant header of a config (src/rig/plant_emit.h).
 *   emit_plant CONFIG OUT.h [section.key=value]... */
#include <stdio.h>
#include <stdlib.h>

#include "config/config.h"
#include "design/inner_config.h"
#include "rig/plant_emit.h"

int main(int argc, char **argv)
{
    static fa_config cfg;
    char err[1024];
    FILE *f;
    int rc;
    if (argc < 3) {
        fprintf(stderr, "usage: emit_plant CONFIG OUT.h [section.key=value]...\n");
        return 2;
    }
    if (fa_config_load_designed(&cfg, argv[1], (const char *const *)(argv + 3), argc - 3, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    f = fopen(argv[2], "w");
    if (!f) { perror(argv[2]); return 1; }
    rc = fa_rig_emit_plant_header(&cfg, f, err, sizeof err);
    if (fclose(f) && !rc) rc = 1;
    if (rc) fprintf(stderr, "%s\n", err);
    return rc;
}

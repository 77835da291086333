/* SPDX-License-Identifier: GPL-3.0-or-later */
/* support_run.h - helpers shared by the test programs (linked into every test). */
#ifndef FLEXARM_TEST_SUPPORT_RUN_H
#define FLEXARM_TEST_SUPPORT_RUN_H

#include "config/config.h"
#include "run/run.h"

/* Path of a data file or built binary relative to the repository root (tests run from it). */
#define FA_TEST_DATA(name) ("data/" name)

/* The flexarm-run under test: $FLEXARM_RUN (make check-sanitize), else build/flexarm-run. */
const char *fa_test_bin(void);

/* Load `path` with --set overrides; fails the current test on error. */
void fa_test_load(fa_config *cfg, const char *path, const char *const *sets, int n_sets);

/* Simulate a loaded config; returns the run's exit code, metrics in m; if trace_path is
 * non-NULL the CSV goes there. */
int fa_test_simulate(const fa_config *cfg, fa_metrics *m, const char *trace_path);

/* Run built controllers on the simulator for `duration` seconds of c (no trace); returns
 * fa_run's code, metrics in m. */
int fa_test_simulate_ctl(const fa_config *c, const fa_arm *arm, const fa_controllers *ctl, double duration, fa_metrics *m);

/* A temporary copy of the config at path without the lines that start with one of prefixes
 * (NULL-terminated); its path (as fa_test_tmpfile). */
const char *fa_test_config_without(const char *path, const char *const *prefixes);

/* Write text to a fresh temporary file and return its path (static buffer per call slot). */
const char *fa_test_tmpfile(const char *text, const char *suffix);

/* Read a whole file into a malloc'd buffer (NUL-terminated); *len gets the size. */
char *fa_test_slurp(const char *path, long *len);

/* A random chain arm for the loop tests: n masses on springs from the motor, a negative
 * motor-tip spring below the chain's series stiffness (a stable beam with real
 * non-minimum-phase tip zeros), the hub torque from the same springs, and scheme 3's LQR
 * weights for n masses; the outer period 6 ms when outer_6ms, else 3 ms.  Writes the
 * --set lines (into t) to sets and returns their number (7). */
#include <gsl/gsl_rng.h>
typedef struct { char M[512], A[512], B[256], H[256], h[64], R1[128], T[64]; } fa_test_chain_text;
int fa_test_random_chain(gsl_rng *r, int n, int outer_6ms, fa_test_chain_text *t, const char **sets);

/* The shipped configs: data/NAME for each NAME, sorted as the .ini files of data/ list
 * (fa_test_shipped_is_data_ini checks that the list is every one of them). */
#define FA_TEST_N_SHIPPED 7
extern const char *const fa_test_shipped[FA_TEST_N_SHIPPED];
/* 1 when fa_test_shipped is exactly the sorted .ini files of data/, else 0 with the first difference on stderr */
int fa_test_shipped_is_data_ini(void);

#endif

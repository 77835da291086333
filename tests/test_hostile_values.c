/* SPDX-License-Identifier: GPL-3.0-or-later */
/* test_hostile_values.c - no accepted input hangs, as a property over the key table: every
 * numeric key of a shipped config, set to each hostile value (near DBL_MAX, -DBL_MAX, the
 * smallest normal, subnormal, and 1e149, in range as typed but not in what it derives), either
 * loads and designs (the controllers and the loop model, as `design` does) in a bounded time or
 * is refused with a message that names the key. */
#include <check.h>
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "analysis/loop_model.h"
#include "config/config.h"
#include "design/inner_config.h"
#include "run/run.h"
#include "support_run.h"

/* the shipped configs: every scheme, the motor step */
static const char *const configs[] = {"data/two_mass_scheme3.ini",   "data/single_mass_scheme1.ini", "data/single_mass_scheme2.ini",
                                      "data/two_mass_scheme1.ini",   "data/two_mass_scheme2.ini",    "data/two_mass_motor_step.ini",
                                      "data/single_mass_motor_step.ini"};
static const char *const hostile[] = {"1e305", "1e308", "-1e308", "1e-308", "4.9e-324", "2.3e-308", "-2.3e-308",
                                      "1e149", "-1e149"};
#define N_HOSTILE ((int)(sizeof hostile / sizeof hostile[0]))
/* per (key, value): a refusal comes at once, a design in well under a second; the bound only
 * catches a hang on a loaded machine */
#define CASE_SECONDS 20.0

static char keys[512][80];
static int n_keys;

static void read_keys(void)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&buf, &len);
    if (!f) { perror("open_memstream"); exit(EXIT_FAILURE); }
    fa_config_write_key_list(f);
    fclose(f);
    n_keys = 0;
    for (char *p = buf, *nl; p && *p && n_keys < 512; p = nl ? nl + 1 : NULL) {
        nl = strchr(p, '\n');
        snprintf(keys[n_keys], sizeof keys[0], "%.*s", (int)(nl ? nl - p : (long)strlen(p)), p);
        n_keys++;
    }
    free(buf);
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* the --set text of key = value: a list keeps its shape, its first entry replaced */
static void set_text(const fa_key_value *kv, const char *key, const char *value, char *out, size_t len)
{
    size_t k = (size_t)snprintf(out, len, "%s=%s", key, value);
    if (kv->kind != FA_KEYV_LIST && kv->kind != FA_KEYV_MATRIX) return;
    int cols = kv->list.rows > 0 ? kv->list.n / kv->list.rows : kv->list.n;
    for (int i = 1; i < kv->list.n && k + 40 < len; i++)
        k += (size_t)snprintf(out + k, len - k, "%s%.17g", cols > 0 && i % cols == 0 ? "; " : " ", kv->list.v[i]);
}

/* The message names the key: "[section] name", or "[section]" and the name as a word of its own
 * ("[trajectory] give acceleration or max_deflection, not both"). */
static int names_key(const char *msg, const char *sec, const char *name)
{
    char label[160];
    snprintf(label, sizeof label, "[%s] %s", sec, name);
    if (strstr(msg, label)) return 1;
    snprintf(label, sizeof label, "[%s]", sec);
    if (!strstr(msg, label)) return 0;
    size_t l = strlen(name);
    for (const char *p = strstr(msg, name); p; p = strstr(p + 1, name)) {
        int before = p == msg || !(isalnum((unsigned char)p[-1]) || p[-1] == '_');
        int after = !(isalnum((unsigned char)p[l]) || p[l] == '_');
        if (before && after) return 1;
    }
    return 0;
}

/* One key over every hostile value, on config cfgpath: 0 when each loaded and designed in time
 * or was refused naming the key; a message in why otherwise. */
static int check_key(const char *cfgpath, const char *key, char *why, size_t whylen)
{
    static fa_config nominal, c;
    static fa_controllers ctl;
    static fa_loop_model lm;
    char err[2048], sec[64], name[64], label[160], set[1024];
    const char *dot = strchr(key, '.');
    snprintf(sec, sizeof sec, "%.*s", (int)(dot - key), key);
    snprintf(name, sizeof name, "%s", dot + 1);
    snprintf(label, sizeof label, "[%s] %s", sec, name);
    if (fa_config_load(&nominal, cfgpath, NULL, 0, err, sizeof err)) { snprintf(why, whylen, "%s", err); return -1; }
    fa_key_value kv;
    if (fa_config_key_value(&nominal, sec, name, &kv) || kv.kind == FA_KEYV_TEXT) return 0;   /* not numeric */
    for (int h = 0; h < N_HOSTILE; h++) {
        set_text(&kv, key, hostile[h], set, sizeof set);
        const char *sets[] = {set};
        double t0 = now();
        int rc = fa_config_load_designed(&c, cfgpath, sets, 1, err, sizeof err);
        if (rc == 0) {
            fa_arm arm;
            fa_config_arm(&c, &arm);
            rc = fa_controllers_build(&c, &arm, &ctl, err, sizeof err);
            if (rc == 0) rc = fa_loop_model_build(&c, &arm, &ctl, &lm, err, sizeof err) == 2 ? 2 : 0;
        }
        double dt = now() - t0;
        if (dt > CASE_SECONDS) {
            snprintf(why, whylen, "%s --set '%s': %.1f s (more than %.0f s)", cfgpath, set, dt, CASE_SECONDS);
            return -1;
        }
        if (rc && !names_key(err, sec, name)) {
            snprintf(why, whylen, "%s --set '%s': refused without naming %s: %s", cfgpath, set, label, err);
            return -1;
        }
    }
    return 0;
}

START_TEST(test_hostile_key)
{
    char why[8192];
    for (size_t f = 0; f < sizeof configs / sizeof configs[0]; f++)
        ck_assert_msg(check_key(configs[f], keys[_i], why, sizeof why) == 0, "%s", why);
}
END_TEST

int main(void)
{
    read_keys();
    Suite *su = suite_create("hostile_values");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_loop_test(tc, test_hostile_key, 0, n_keys);
    suite_add_tcase(su, tc);
    SRunner *sr = srunner_create(su);
    srunner_run_all(sr, CK_NORMAL);
    int nf = srunner_ntests_failed(sr);
    srunner_free(sr);
    return nf ? EXIT_FAILURE : EXIT_SUCCESS;
}

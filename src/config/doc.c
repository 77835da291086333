/* SPDX-License-Identifier: GPL-3.0-or-later */
/* doc.c - docs/config.md, the man page's key summary and the key list, from the key table. */
#include "config/keys.h"

#include <stdio.h>
#include <string.h>

#include "config/units.h"

static void fa__range_text(const fa_key *k, char *buf, size_t len)
{
    if (k->type == KT_ENUM) { snprintf(buf, len, "%s", k->enums); return; }
    if (k->type == KT_BOOL) { snprintf(buf, len, "true|false"); return; }
    if (k->type == KT_STRING) { snprintf(buf, len, "text"); return; }
    if (k->type == KT_MATRIX && !strcmp(k->name, "poles")) { snprintf(buf, len, "rows `re im`"); return; }
    if (k->type == KT_MATRIX && !strcmp(k->name, "lqr_R1")) { snprintf(buf, len, "2n values or 2n×2n matrix"); return; }
    if (k->type == KT_LIST || k->type == KT_MATRIX) { snprintf(buf, len, k->type == KT_MATRIX ? "n×n matrix" : "list"); return; }
    if (k->lo_kind == R_ANY && !isfinite(k->hi)) { snprintf(buf, len, "any"); return; }
    char lo[32] = "", hi[32] = "";
    if (k->lo_kind == R_GT) snprintf(lo, sizeof lo, "> %g", k->lo);
    if (k->lo_kind == R_GE) snprintf(lo, sizeof lo, "≥ %g", k->lo);
    if (isfinite(k->hi)) snprintf(hi, sizeof hi, "≤ %g", k->hi);
    snprintf(buf, len, "%s%s%s%s%s", lo, (*lo && *hi) ? ", " : "", hi, k->enums ? ", or " : "", k->enums ? k->enums : "");
}

/* The walkthrough at the end of docs/config.md (tests/cli/run-cli-tests runs its config). */
static const char fa__doc_example[] =
    "\n"
    "## Worked example: a new single-mass arm\n"
    "\n"
    "A 0.6 m steel strip with bending stiffness EI = 0.0175 N·m² carries a 5 g tip mass (the\n"
    "strip's own mass lumped into it) and is driven by the paper's motor. `[beam] model =\n"
    "lumped_cantilever` builds the model from these physical data (docs/model.md):\n"
    "\n"
    "- Beam, ℳ Θ'' = 𝒜 Θ + ℬ θm. A tip displacement L (θm − θ1) takes the force 3EI/L³ times it,\n"
    "  whose moment about the hub is k (θm − θ1) with k = 3EI/L = 0.0875 N·m/rad, so\n"
    "  m L² θ1'' = −k θ1 + k θm: ℳ = m L² = 0.0018 kg·m², 𝒜 = −k, ℬ = k. The mode is\n"
    "  ω = √(k / m L²) = 6.97 rad/s (1.11 Hz), and `design` prints g_1(0) = 1 (the beam is at rest\n"
    "  when straight).\n"
    "- Coupling, the beam's torque on the hub, from the same stiffness: C_t = k (θm − θ1), so\n"
    "  ℋ = −0.0875 and h = 0.0875 N·m/rad; `design` prints them on its decoupling line, which the\n"
    "  inner loop's exact decoupling uses.\n"
    "- `tip_damping` adds a little structural damping.\n"
    "- The inner loop a(z), b(z) is designed for this motor's K, J and V (`[inner] design = paper`,\n"
    "  the form of eqs. 27–28).\n"
    "- The outer loop is scheme 1 with R(s) by pole placement: a PD (`pp_num_deg = 1`,\n"
    "  `pp_den_deg = 0`) places pp_num_deg + 1 + pp_den_deg = 2 poles. One `poles` row `re im`\n"
    "  with im ≠ 0 is the pair re ± j im and counts as two, a row with im = 0 as one, so `-6 6`\n"
    "  places −6 ± j6. `pp_filter_tau` makes the realised loop proper; its pole is extra (printed\n"
    "  among the closed-loop poles).\n"
    "- The move, 0 → 0.5 rad, is sized by the 50 mrad deflection it may cause (eq. 52).\n"
    "\n"
    "```ini\n"
    "; new_arm.ini - a 0.6 m strip (EI = 0.0175 N·m²), 5 g tip mass, the paper's motor\n"
    "[beam]\n"
    "model = lumped_cantilever\n"
    "EI = 0.0175\n"
    "length = 0.6\n"
    "masses = 0.005\n"
    "tip_damping = 0.05\n"
    "\n"
    "[motor]\n"
    "K = 0.112985\n"
    "J = 2.861311e-4\n"
    "V = 6.322469e-4\n"
    "current_limit = 6\n"
    "\n"
    "[friction]\n"
    "coulomb = 0.014914\n"
    "\n"
    "[inner]\n"
    "period = 0.003\n"
    "design = paper\n"
    "coulomb_comp = 0.132\n"
    "decoupling = exact\n"
    "\n"
    "[scheme]\n"
    "type = 1\n"
    "controller = pole_placement\n"
    "pp_num_deg = 1\n"
    "poles = -6 6\n"
    "pp_filter_tau = 0.005\n"
    "\n"
    "[trajectory]\n"
    "type = parabolic\n"
    "start = 0\n"
    "end = 0.5\n"
    "max_deflection = 0.05\n"
    "\n"
    "[sim]\n"
    "duration = 2.0\n"
    "```\n"
    "\n"
    "Then `flexarm-run design new_arm.ini` prints the model (ω, g_1(0) = 1, ℋ and h, the\n"
    "closed-loop poles −6 ± j6 and the filter's) and the controllers, `flexarm-run new_arm.ini`\n"
    "simulates the move (out/new_arm/summary.ini: the tip settles within 2 % about 0.86 s after the\n"
    "move starts, the 0.91 s move included; the peak deflection is about 1.4 times the 50 mrad the\n"
    "move was sized for, as the feedback adds to it) and `flexarm-plot-trace out/new_arm/trace.csv`\n"
    "(`scripts/plot-trace` in the source tree) plots it. The CLI tests run this config from this\n"
    "page and check these figures.\n";

static const char fa__numbers_doc[] =
    "## Numbers\n\n"
    "A number is decimal: `12`, `-0.5`, `.25`, `6.667e-3`. Every value goes through one reader, which\n"
    "refuses at the value's `FILE:LINE`, naming the key, what C's `strtod` would take but no one means:\n"
    "hex floats (`K = 0x1p-3`: `'0x1p-3' is a hex float; write a decimal number`), `inf`, `infinity` and\n"
    "`nan` in any case, a number beyond the range of a double (`1e999`) and a subnormal one (nonzero below\n"
    "2.2e-308: write 0 or a larger number).\n\n"
    "No value may exceed 1e150 in magnitude, after its unit is converted (`1e150 rev` is 6.3e150 rad):\n"
    "a product of two values then stays finite. What is derived from the values is held to the same\n"
    "bound, since a product or quotient of values in range may not be (`[coupling] h = 1e149` over\n"
    "`[motor] J = 3e-4`): after loading, the plant's state matrix (nominal and as simulated, with\n"
    "`[experiment]` payload_scale and stiffness_scale), its characteristic polynomial and its exact\n"
    "discretisation over `[inner] period`, the friction's accelerations, the encoder's quantum, the\n"
    "coupling compensation's current, the inner loop's M(z), R(z) normalised, the LQR weights' ratio\n"
    "and the pole-placement filter's pole; after the design, the controllers' coefficients and the\n"
    "loop model's matrices. A derived value out of range is an error at the line of the key that is\n"
    "likeliest its cause (of the keys it derives from, the given one whose numbers lie farthest from\n"
    "1), and the message lists what it derives from:\n\n"
    "```\n--set: error: [coupling] h = 1e+149: the plant's state matrix derived from it has an entry of\n"
    "-3.4949e+152, beyond 1e+150 in magnitude (it derives from [beam], [motor] K, J, V, ...); refused so\n"
    "that its products stay finite\n```\n\n"
    "Such matrices once reached the eigensolvers, whose balancing loops without end on entries near\n"
    "the largest double; the numerical library's iterative routines are also guarded in one place\n"
    "(input out of range is refused before they iterate), and the design's own iterations (root\n"
    "finding, minimisers, bisections) each have an iteration bound. A design that fails on a value\n"
    "far from any physical one (beyond 1e100 or below 1e-100) names it.\n";

static const char fa__units_doc[] =
    "## Units\n\n"
    "A number may carry a unit: `30 deg`, `200 mrad`, `3 ms`, `0.8 N*m`, `6 A`, `8750 mrad/s^2`\n"
    "(for a list, one unit at the end applies to every value: `H = -0.07 0.02 N*m/rad`). Units join with `*`,\n"
    "`·` or `/`, take powers as `^2` or `²`, and SI prefixes k, c, m, u/µ, n; also deg, rev, min, Hz, rpm, in,\n"
    "lbf, lb. Each key's unit family (the dimension of its unit below) is checked: `period = 3 A` is an error\n"
    "at its line. The value is converted to the key's unit, so the summary and the design output stay SI.\n"
    "A number without a unit is in the key's unit; one that is very likely meant in another unit gets a\n"
    "warning at its line (`end = 30` is a 4.8-turn move, `max_deflection = 5` rad is not a beam).\n\n"
    "## A new arm from physical data\n\n"
    "`[beam] model = lumped_cantilever` builds ℳ, 𝒜, ℬ and the coupling\n"
    "ℋ, h from EI, length, hub_radius and the lumped masses (equations in docs/model.md);\n"
    "the worked example at the end of this page sets up a single-mass arm with it.\n";

/* The unit column: the key's unit and, when it is a unit, its family and a few of its units. */
static void fa__unit_text(const fa_key *k, char *buf, size_t len)
{
    fa_unit u;
    char why[96], fam[64];
    if (!k->unit) { buf[0] = '\0'; return; }
    if ((k->type != KT_REAL && k->type != KT_LIST && k->type != KT_MATRIX) || fa_unit_parse(k->unit, &u, why, sizeof why)) {
        snprintf(buf, len, "%s", k->unit);
        return;
    }
    fa_unit_family(&u, fam, sizeof fam);
    if (*fa_unit_examples(&u)) snprintf(buf, len, "%s (%s: %s)", k->unit, fam, fa_unit_examples(&u));
    else snprintf(buf, len, "%s (%s)", k->unit, fam);
}

void fa_config_write_doc_markdown(FILE *f)
{
    const char *sec = "";
    fprintf(f, "# flexarm configuration reference\n\n"
               "Generated from the key table in `src/config/keys.c` by `flexarm-run config-doc`; do not edit by hand.\n\n"
               "A config is an INI file. SI units (rad, s, A, N·m) unless a key says otherwise. Lists are\n"
               "space-separated numbers; matrix rows are separated by `;` written *without* a space before it\n"
               "(`1 0; 0 1` — in INI, ` ;` starts a comment), by `|`, or by putting each row on its own line.\n"
               "`--set section.key=value` overrides a key.\n"
               "Errors name the file and line: `data/x.ini:12: error: [motor] J must be > 0 (got -1)`.\n\n"
               "## File format\n\n"
               "- `[section]` headers and `key = value` lines; `;` or `#` starts a comment line, and ` ;` (after a\n"
               "  space or tab) an inline comment.\n"
               "- A value continues on the following indented lines, as in Python's configparser; a blank line\n"
               "  ends it. In a matrix each line is a row:\n\n"
               "  ```ini\n  M = 0.12136 0\n      0 0.12136\n  ```\n\n"
               "- Errors, each at its own `FILE:LINE`: a line longer than 4096 bytes, a NUL byte, a section or\n"
               "  key given twice (the message names the first), an indented line that continues no value, a\n"
               "  key outside a section.\n"
               "- Model entries ([beam] M, A, B, [coupling] H) must lie within 1e-12..1e12 in magnitude (or be 0),\n"
               "  periods at least 10 µs, a run at most 100 000 000 samples, the outer period at most 10000 inner\n"
               "  periods, and the estimated trace at most `[output] max_trace_bytes`.\n"
               "- A config is a regular file of at most 1 MiB (1 048 576 bytes): a larger one is refused (`the\n"
               "  config is N bytes; at most 1048576`), and the reader stops there whatever the file. A device\n"
               "  (`/dev/zero`), a FIFO, a socket or a directory is refused at once (`is a character device, not a\n"
               "  config file`): such a file may never end, and a FIFO is opened without blocking, so one without a\n"
               "  writer does not hang the command. There is no standard input: write a generated config to a\n"
               "  file first.\n");
    fprintf(f, "\n%s", fa__numbers_doc);
    fprintf(f, "\n%s", fa__units_doc);
    for (int i = 0; i < fa__n_keys; i++) {
        const fa_key *k = &fa_keys[i];
        char range[96], unit[160];
        if (strcmp(sec, k->section)) {
            sec = k->section;
            fprintf(f, "\n## [%s]\n\n| key | unit | default | range | meaning |\n|---|---|---|---|---|\n", sec);
        }
        fa__range_text(k, range, sizeof range);
        fa__unit_text(k, unit, sizeof unit);
        fprintf(f, "| `%s` | %s | %s | %s | %s |\n", k->name, unit, k->def ? k->def : "—", range, k->doc);
    }
    fputs(fa__doc_example, f);
}

void fa_config_write_doc_man(FILE *f)
{
    const char *sec = "";
    for (int i = 0; i < fa__n_keys; i++) {
        const fa_key *k = &fa_keys[i];
        if (strcmp(sec, k->section)) {
            sec = k->section;
            fprintf(f, ".SS [%s]\n", sec);
        }
        char unit[160];
        fa__unit_text(k, unit, sizeof unit);
        fprintf(f, ".TP\n.B %s\n%s%s%s%s%s\n", k->name, k->unit ? "(" : "", unit, k->unit ? ") " : "",
                k->def ? "default " : "", k->def ? k->def : "");
        fprintf(f, "%s\n", k->doc);
    }
}

void fa_config_write_key_list(FILE *f)
{
    for (int i = 0; i < fa__n_keys; i++) fprintf(f, "%s.%s\n", fa_keys[i].section, fa_keys[i].name);
}

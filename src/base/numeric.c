/* SPDX-License-Identifier: GPL-3.0-or-later */
/* numeric.c - see numeric.h */
#include "base/numeric.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>

/* the token a refused number is shown as: up to a space, ',', ';', '|' or the end */
static size_t fa__token_len(const char *s)
{
    size_t n = 0;
    while (s[n] && !isspace((unsigned char)s[n]) && !strchr(",;|", s[n])) n++;
    return n;
}

static int fa__refuse(const char *s, size_t len, const char **end, char *why, size_t whylen, const char *fmt)
{
    char shown[64];
    size_t k = 0;
    for (; k < len && k + 4 < sizeof shown; k++) shown[k] = s[k] >= 32 && s[k] < 127 ? s[k] : '?';
    if (k < len) { memcpy(shown + k, "...", 3); k += 3; }
    shown[k] = '\0';
    if (why && whylen) snprintf(why, whylen, fmt, shown);
    if (end) *end = s + len;
    return FA_NUM_REFUSED;
}

int fa_number_scan(const char *s, const char **end, double *out, char *why, size_t whylen)
{
    const char *p = s;
    size_t digits = 0;
    if (end) *end = s;
    if (*p == '+' || *p == '-') p++;
    /* what strtod would read but no one means: hex floats, inf, infinity, nan */
    if (p[0] == '0' && (p[1] == 'x' || p[1] == 'X'))
        return fa__refuse(s, fa__token_len(s), end, why, whylen, "'%s' is a hex float; write a decimal number");
    if (!strncasecmp(p, "inf", 3) || !strncasecmp(p, "nan", 3)) {
        size_t n = (size_t)(p - s) + (!strncasecmp(p, "infinity", 8) ? 8 : 3);
        if (!strncasecmp(p, "nan", 3) && p[3] == '(') {
            const char *q = strchr(p, ')');
            if (q) n = (size_t)(q + 1 - s);
        }
        if (!isalnum((unsigned char)s[n]) && s[n] != '_')
            return fa__refuse(s, n, end, why, whylen, "'%s' is not a number (a value must be finite)");
        return FA_NUM_NONE;
    }
    /* digits [. digits] | . digits, then an exponent only when digits follow it */
    while (isdigit((unsigned char)*p)) { p++; digits++; }
    if (*p == '.') {
        p++;
        while (isdigit((unsigned char)*p)) { p++; digits++; }
    }
    if (!digits) return FA_NUM_NONE;
    if (*p == 'e' || *p == 'E') {
        const char *q = p + 1;
        if (*q == '+' || *q == '-') q++;
        if (isdigit((unsigned char)*q)) {
            while (isdigit((unsigned char)*q)) q++;
            p = q;
        }
    }
    /* the span is decimal: strtod reads exactly it */
    char *e;
    errno = 0;
    double v = strtod(s, &e);
    if (e != p) return fa__refuse(s, (size_t)(p - s), end, why, whylen, "'%s' is not a number");
    if (errno == ERANGE && fabs(v) > 1.0)
        return fa__refuse(s, (size_t)(p - s), end, why, whylen, "'%s' is beyond the range of a double");
    if (v != 0.0 && fabs(v) < DBL_MIN)
        return fa__refuse(s, (size_t)(p - s), end, why, whylen,
                          "'%s' is below the smallest normal double (2.2e-308); write 0 or a larger number");
    if (!isfinite(v)) return fa__refuse(s, (size_t)(p - s), end, why, whylen, "'%s' is not a number (a value must be finite)");
    *out = v;
    if (end) *end = p;
    return FA_NUM_OK;
}

int fa_number_parse(const char *s, double *out, char *why, size_t whylen)
{
    const char *e, *t = s;
    double v;
    while (isspace((unsigned char)*t)) t++;
    int rc = fa_number_scan(t, &e, &v, why, whylen);
    if (rc == FA_NUM_REFUSED) return -1;
    if (rc == FA_NUM_OK)
        while (isspace((unsigned char)*e)) e++;
    if (rc == FA_NUM_NONE || *e) {
        size_t n = strlen(t);
        while (n && isspace((unsigned char)t[n - 1])) n--;
        if (why && whylen) snprintf(why, whylen, "'%.*s' is not a number", (int)(n > 64 ? 64 : n), t);
        return -1;
    }
    *out = v;
    return 0;
}

int fa_array_in_range(const double *v, size_t n, size_t *bad)
{
    for (size_t i = 0; i < n; i++)
        if (!(fabs(v[i]) <= FA_NUM_MAX)) {   /* NaN fails too */
            if (bad) *bad = i;
            return 0;
        }
    return 1;
}

int fa_gsl_matrix_in_range(const gsl_matrix *m)
{
    for (size_t i = 0; i < m->size1; i++)
        for (size_t j = 0; j < m->size2; j++)
            if (!(fabs(gsl_matrix_get(m, i, j)) <= FA_NUM_MAX)) return 0;
    return 1;
}

static int fa__cmatrix_in_range(const gsl_matrix_complex *m)
{
    for (size_t i = 0; i < m->size1; i++)
        for (size_t j = 0; j < m->size2; j++) {
            gsl_complex z = gsl_matrix_complex_get(m, i, j);
            if (!(fabs(GSL_REAL(z)) <= FA_NUM_MAX) || !(fabs(GSL_IMAG(z)) <= FA_NUM_MAX)) return 0;
        }
    return 1;
}

/* GSL with its error handler off: its errors become return codes */
#define FA__GSL_CALL(call)                                        \
    do {                                                          \
        gsl_error_handler_t *old_ = gsl_set_error_handler_off(); \
        int st_ = (call);                                         \
        gsl_set_error_handler(old_);                              \
        return st_;                                               \
    } while (0)

int fa_gsl_eigen_nonsymm(gsl_matrix *A, gsl_vector_complex *eval, gsl_eigen_nonsymm_workspace *w)
{
    if (!fa_gsl_matrix_in_range(A)) return GSL_EDOM;
    FA__GSL_CALL(gsl_eigen_nonsymm(A, eval, w));
}

int fa_gsl_eigen_nonsymm_Z(gsl_matrix *A, gsl_vector_complex *eval, gsl_matrix *Z, gsl_eigen_nonsymm_workspace *w)
{
    if (!fa_gsl_matrix_in_range(A)) return GSL_EDOM;
    FA__GSL_CALL(gsl_eigen_nonsymm_Z(A, eval, Z, w));
}

int fa_gsl_eigen_nonsymmv(gsl_matrix *A, gsl_vector_complex *eval, gsl_matrix_complex *evec,
                          gsl_eigen_nonsymmv_workspace *w)
{
    if (!fa_gsl_matrix_in_range(A)) return GSL_EDOM;
    FA__GSL_CALL(gsl_eigen_nonsymmv(A, eval, evec, w));
}

int fa_gsl_eigen_gen(gsl_matrix *A, gsl_matrix *B, gsl_vector_complex *alpha, gsl_vector *beta,
                     gsl_eigen_gen_workspace *w)
{
    if (!fa_gsl_matrix_in_range(A) || !fa_gsl_matrix_in_range(B)) return GSL_EDOM;
    FA__GSL_CALL(gsl_eigen_gen(A, B, alpha, beta, w));
}

int fa_gsl_eigen_herm(gsl_matrix_complex *A, gsl_vector *eval, gsl_eigen_herm_workspace *w)
{
    if (!fa__cmatrix_in_range(A)) return GSL_EDOM;
    FA__GSL_CALL(gsl_eigen_herm(A, eval, w));
}

int fa_gsl_balance_matrix(gsl_matrix *A, gsl_vector *D)
{
    if (!fa_gsl_matrix_in_range(A)) return GSL_EDOM;
    FA__GSL_CALL(gsl_linalg_balance_matrix(A, D));
}

int fa_gsl_expm(const gsl_matrix *A, gsl_matrix *E)
{
    if (!fa_gsl_matrix_in_range(A)) return GSL_EDOM;
    FA__GSL_CALL(gsl_linalg_exponential_ss(A, E, GSL_PREC_DOUBLE));
}

int fa_gsl_poly_complex_solve(const double *a, size_t n, gsl_poly_complex_workspace *w, double *z)
{
    if (!fa_array_in_range(a, n, NULL) || n < 2 || a[n - 1] == 0.0) return GSL_EDOM;
    for (size_t i = 0; i + 1 < n; i++)   /* the companion matrix's entries, -a[i] / a[n - 1] */
        if (!(fabs(a[i] / a[n - 1]) <= FA_NUM_MAX)) return GSL_EDOM;
    FA__GSL_CALL(gsl_poly_complex_solve(a, n, w, z));
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* suggest.c - the edit distance behind every "did you mean". */
#include "base/suggest.h"

#include <ctype.h>
#include <string.h>

int fa_edit_distance(const char *a, const char *b)
{
    int la = (int)strlen(a), lb = (int)strlen(b), i, j;
    int d[64][64];
    if (la > 63 || lb > 63) return 99;
    for (i = 0; i <= la; i++) d[i][0] = i;
    for (j = 0; j <= lb; j++) d[0][j] = j;
    for (i = 1; i <= la; i++)
        for (j = 1; j <= lb; j++) {
            int c = tolower((unsigned char)a[i - 1]) == tolower((unsigned char)b[j - 1]) ? 0 : 1;
            int m = d[i - 1][j] + 1;
            if (d[i][j - 1] + 1 < m) m = d[i][j - 1] + 1;
            if (d[i - 1][j - 1] + c < m) m = d[i - 1][j - 1] + c;
            d[i][j] = m;
        }
    return d[la][lb];
}

const char *fa_suggest(const char *word, const void *candidates, size_t n, size_t stride, int max_dist)
{
    const char *best = NULL;
    int bd = max_dist + 1;
    for (size_t k = 0; k < n; k++) {
        const char *c = stride ? *(const char *const *)((const char *)candidates + k * stride)
                               : ((const char *const *)candidates)[k];
        if (!c) continue;
        int d = fa_edit_distance(word, c);
        if (d < bd) { bd = d; best = c; }
    }
    return best;
}

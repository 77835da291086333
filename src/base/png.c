/* SPDX-License-Identifier: GPL-3.0-or-later */
/* png.c - see png.h */
#include "base/png.h"

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>

static uint32_t fa__crc_table[256];

static void fa__crc_init(void)
{
    for (uint32_t n = 0; n < 256; n++) {
        uint32_t c = n;
        for (int k = 0; k < 8; k++) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
        fa__crc_table[n] = c;
    }
}

static uint32_t fa__crc(uint32_t c, const unsigned char *b, size_t n)
{
    for (size_t i = 0; i < n; i++) c = fa__crc_table[(c ^ b[i]) & 0xff] ^ (c >> 8);
    return c;
}

static uint32_t fa__be32(const unsigned char *b)
{
    return (uint32_t)b[0] << 24 | (uint32_t)b[1] << 16 | (uint32_t)b[2] << 8 | (uint32_t)b[3];
}

int fa_png_check(const char *path, char *why, size_t whylen)
{
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    unsigned char b[8192];
    long long at = 0;
    int rc = -1, chunks = 0;
    FILE *f = fopen(path, "rb");
    if (!f) { snprintf(why, whylen, "%s", strerror(errno)); return -1; }
    if (!fa__crc_table[1]) fa__crc_init();
    size_t n = fread(b, 1, 8, f);
    if (n == 0) { snprintf(why, whylen, "it is empty (0 bytes)"); goto done; }
    if (n < 8 || memcmp(b, sig, 8)) { snprintf(why, whylen, "it is not a PNG (no PNG signature)"); goto done; }
    at = 8;
    for (;;) {
        n = fread(b, 1, 8, f);
        if (n == 0 && feof(f)) { snprintf(why, whylen, "it is cut short after %lld bytes (no IEND chunk)", at); goto done; }
        if (n < 8) { snprintf(why, whylen, "it is cut short after %lld bytes (in a chunk's header)", at + (long long)n); goto done; }
        uint32_t len = fa__be32(b), crc = 0xffffffffu;
        unsigned char type[4];
        memcpy(type, b + 4, 4);
        if (len > 0x7fffffffu) { snprintf(why, whylen, "a chunk's length at byte %lld is not valid", at); goto done; }
        for (int k = 0; k < 4; k++)
            if (!((type[k] >= 'A' && type[k] <= 'Z') || (type[k] >= 'a' && type[k] <= 'z'))) {
                snprintf(why, whylen, "the chunk at byte %lld has no valid type", at);
                goto done;
            }
        if (chunks == 0 && memcmp(type, "IHDR", 4)) { snprintf(why, whylen, "it does not begin with an IHDR chunk"); goto done; }
        crc = fa__crc(crc, type, 4);
        for (uint32_t left = len; left > 0;) {
            size_t want = left < sizeof b ? left : sizeof b;
            size_t got = fread(b, 1, want, f);
            crc = fa__crc(crc, b, got);
            left -= (uint32_t)got;
            if (got < want) {
                snprintf(why, whylen, "it is cut short after %lld bytes (in its %.4s chunk)", at + 8 + (long long)(len - left), (const char *)type);
                goto done;
            }
        }
        if (fread(b, 1, 4, f) != 4) {
            snprintf(why, whylen, "it is cut short after %lld bytes (in its %.4s chunk)", at + 8 + (long long)len, (const char *)type);
            goto done;
        }
        if (fa__be32(b) != (crc ^ 0xffffffffu)) {
            snprintf(why, whylen, "the CRC of its %.4s chunk at byte %lld does not match", (const char *)type, at);
            goto done;
        }
        at += 12 + (long long)len;
        chunks++;
        if (!memcmp(type, "IEND", 4)) break;
    }
    if (fgetc(f) != EOF) { snprintf(why, whylen, "it has bytes after its IEND chunk (at byte %lld)", at); goto done; }
    if (ferror(f)) { snprintf(why, whylen, "%s", strerror(errno)); goto done; }
    rc = 0;
done:
    fclose(f);
    return rc;
}

const char *fa_write_failure_guess(const char *dir, long long size)
{
    struct rlimit rl;
    struct statvfs vs;
    if (getrlimit(RLIMIT_FSIZE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY && size >= 0 &&
        (unsigned long long)size + 4096 >= (unsigned long long)rl.rlim_cur)
        return strerror(EFBIG);
    /* full: less than 64 kB for an unprivileged writer */
    if (statvfs(dir, &vs) == 0 && (unsigned long long)vs.f_bavail * vs.f_frsize < 65536ull) return strerror(ENOSPC);
    return NULL;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* outfile.c - see outfile.h */
#include "base/outfile.h"
#include "base/png.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

const char *const fa_run_output_names[] = {
    "summary.ini", "trace.csv",
    "tip.png", "error.png", "motor.png", "current.png", "deflection.png", "parts.png", "overview.png",
    "tip.svg", "error.svg", "motor.svg", "current.svg", "deflection.svg", "parts.svg", "overview.svg",
    NULL,
};

static char *fa__join(const char *dir, const char *pre, const char *name, const char *post)
{
    size_t n = strlen(dir) + strlen(pre) + strlen(name) + strlen(post) + 2;
    char *p = malloc(n);
    if (p) snprintf(p, n, "%s/%s%s%s", dir, pre, name, post);
    return p;
}

FILE *fa_outfile_open_in_place(const char *path, char *err, size_t errlen)
{
    struct stat st;
    if (lstat(path, &st) == 0 && S_ISLNK(st.st_mode) && unlink(path)) {
        snprintf(err, errlen, "flexarm-run: error: cannot write %s: cannot remove the symlink in its place: %s", path, strerror(errno));
        return NULL;
    }
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW, 0666);
    FILE *f = fd < 0 ? NULL : fdopen(fd, "w");
    if (!f) {
        snprintf(err, errlen, "flexarm-run: error: cannot write %s: %s", path, strerror(errno));
        if (fd >= 0) close(fd);
    }
    return f;
}

int fa_outfile_open(fa_outfile *o, const char *dir, const char *name, char *err, size_t errlen)
{
    int fd;
    mode_t mask;
    memset(o, 0, sizeof *o);
    o->path = fa__join(dir, "", name, "");
    o->tmp = fa__join(dir, ".", name, ".XXXXXX");
    if (!o->path || !o->tmp) {
        snprintf(err, errlen, "%s/%s: error: out of memory", dir, name);
        fa_outfile_discard(o);
        return -1;
    }
    fd = mkstemp(o->tmp);   /* O_CREAT | O_EXCL: a new file, never through a symlink */
    if (fd < 0) {
        snprintf(err, errlen, "flexarm-run: error: cannot write %s: %s", o->path, strerror(errno));
        free(o->tmp);
        o->tmp = NULL;
        fa_outfile_discard(o);
        return -1;
    }
    mask = umask(0);   /* the mode fopen would give: 0666 less the umask (mkstemp gives 0600) */
    umask(mask);
    if (fchmod(fd, 0666 & ~mask) || !(o->f = fdopen(fd, "w"))) {
        snprintf(err, errlen, "flexarm-run: error: cannot write %s: %s", o->path, strerror(errno));
        close(fd);
        fa_outfile_discard(o);
        return -1;
    }
    return 0;
}

int fa_outfile_open_path(fa_outfile *o, const char *path, char *err, size_t errlen)
{
    struct stat sb;
    const char *slash = strrchr(path, '/');
    char *dir;
    int rc;
    memset(o, 0, sizeof *o);
    if (stat(path, &sb) == 0 && !S_ISREG(sb.st_mode) && !S_ISDIR(sb.st_mode)) {   /* /dev/stdout, a pipe, a device */
        o->path = strdup(path);
        if (!o->path || !(o->f = fopen(path, "w"))) {
            snprintf(err, errlen, "flexarm-run: error: cannot write %s: %s", path, o->path ? strerror(errno) : "out of memory");
            fa_outfile_discard(o);
            return -1;
        }
        return 0;
    }
    if (slash == path) dir = strdup("/");
    else if (slash) dir = strndup(path, (size_t)(slash - path));
    else dir = strdup(".");
    if (!dir) { snprintf(err, errlen, "%s: error: out of memory", path); return -1; }
    rc = fa_outfile_open(o, dir, slash ? slash + 1 : path, err, errlen);
    free(dir);
    if (rc == 0) {   /* messages name it as given */
        char *p = strdup(path);
        if (p) { free(o->path); o->path = p; }
    }
    return rc;
}

int fa_outfile_failed(const fa_outfile *o) { return !o->closed && (!o->f || ferror(o->f)); }

/* the directory of path, for fa_write_failure_guess */
static void fa__dir_of(const char *path, char *dir, size_t len)
{
    const char *slash = strrchr(path, '/');
    if (!slash) snprintf(dir, len, ".");
    else if (slash == path) snprintf(dir, len, "/");
    else snprintf(dir, len, "%.*s", (int)(slash - path), path);
}

int fa_outfile_close(fa_outfile *o, char *err, size_t errlen)
{
    int e0 = errno;   /* a failed fprintf's reason, when the caller comes straight from it */
    int had, bad, e;
    long long size = -1;
    struct stat sb;
    if (o->closed) return 0;
    if (!o->f) {
        snprintf(err, errlen, "flexarm-run: error: cannot write %s: it is not open", o->path ? o->path : "(unnamed)");
        fa_outfile_discard(o);
        return -1;
    }
    had = ferror(o->f);
    errno = 0;
    bad = fflush(o->f) != 0 || had;
    e = errno;
    if (bad && !e && e0 != EINTR && e0 != EAGAIN) e = e0;
    if (fstat(fileno(o->f), &sb) == 0) size = (long long)sb.st_size;
    errno = 0;
    if (fclose(o->f) != 0) { bad = 1; if (!e) e = errno; }
    o->f = NULL;
    if (bad) {
        char dir[4096];
        const char *why = e ? strerror(e) : NULL;
        if (!why) {   /* the stream lost its reason: the likeliest (a size limit, a full disk) */
            fa__dir_of(o->path, dir, sizeof dir);
            why = fa_write_failure_guess(dir, size);
        }
        snprintf(err, errlen, "flexarm-run: error: cannot write %s: %s", o->path, why ? why : "a write to it failed");
        fa_outfile_discard(o);
        return -1;
    }
    o->closed = 1;
    return 0;
}

int fa_outfile_commit(fa_outfile *o, char *err, size_t errlen)
{
    if (!o->closed && fa_outfile_close(o, err, errlen)) return -1;
    if (o->tmp && rename(o->tmp, o->path)) {   /* over a symlink: replaces the link, never its target */
        snprintf(err, errlen, "flexarm-run: error: cannot write %s: cannot put it in place: %s", o->path, strerror(errno));
        fa_outfile_discard(o);
        return -1;
    }
    free(o->tmp);
    free(o->path);
    memset(o, 0, sizeof *o);
    return 0;
}

void fa_outfile_discard(fa_outfile *o)
{
    if (o->f && !o->closed) fclose(o->f);
    if (o->tmp) unlink(o->tmp);
    free(o->tmp);
    free(o->path);
    memset(o, 0, sizeof *o);
}

/* ".NAME." followed by the 6 characters of mkstemp */
static int fa__is_temp_of(const char *entry, const char *name)
{
    size_t n = strlen(name);
    return entry[0] == '.' && !strncmp(entry + 1, name, n) && entry[n + 1] == '.' && strlen(entry + n + 2) == 6;
}

static int fa__remove(const char *dir, const char *entry, char *err, size_t errlen)
{
    char *p = fa__join(dir, "", entry, "");
    struct stat sb;
    int rc = 0;
    if (!p) { snprintf(err, errlen, "%s: error: out of memory", dir); return -1; }
    if (lstat(p, &sb) == 0) {
        if (S_ISDIR(sb.st_mode)) {
            snprintf(err, errlen, "%s: error: is a directory; it is in the way of an output file", p);
            rc = -1;
        } else if (unlink(p) && errno != ENOENT) {
            snprintf(err, errlen, "%s: error: cannot remove the earlier run's file: %s", p, strerror(errno));
            rc = -1;
        }
    }
    free(p);
    return rc;
}

static int fa__listed(const char *entry, const char *const *names)
{
    for (const char *const *n = names; *n; n++)
        if (!strcmp(entry, *n)) return 1;
    return 0;
}

char *fa_outdir_tmp_make(const char *dir, char *err, size_t errlen)
{
    char *t = fa__join(dir, "", ".plots.XXXXXX", "");
    if (!t) { snprintf(err, errlen, "%s: error: out of memory", dir); return NULL; }
    if (!mkdtemp(t)) {
        snprintf(err, errlen, "flexarm-run: error: cannot write the plots in %s: cannot create a temporary directory there: %s", dir, strerror(errno));
        free(t);
        return NULL;
    }
    return t;
}

void fa_outdir_tmp_discard(const char *tmpdir, const char *const *names)
{
    DIR *d = opendir(tmpdir);
    struct dirent *e;
    if (d) {
        while ((e = readdir(d)))
            if (fa__listed(e->d_name, names)) {
                char *p = fa__join(tmpdir, "", e->d_name, "");
                if (p) unlink(p);
                free(p);
            }
        closedir(d);
    }
    rmdir(tmpdir);
}

/* tmpdir/name is there and whole: 0, or -1 with the message (naming dir/name) in err */
static int fa__check_whole(const char *tmpdir, const char *dir, const char *name, char *err, size_t errlen)
{
    char *from = fa__join(tmpdir, "", name, ""), why[256];
    size_t n = strlen(name);
    struct stat sb;
    int rc = 0;
    if (!from) return snprintf(err, errlen, "%s: error: out of memory", dir), -1;
    if (lstat(from, &sb)) {
        snprintf(why, sizeof why, "it was not written (%s)", strerror(errno));
        rc = -1;
    } else if (!S_ISREG(sb.st_mode)) {
        snprintf(why, sizeof why, "it was not written as a regular file");
        rc = -1;
    } else if (n > 4 && !strcmp(name + n - 4, ".png") && fa_png_check(from, why, sizeof why)) {
        const char *guess = fa_write_failure_guess(dir, (long long)sb.st_size);
        if (guess) {
            size_t l = strlen(why);
            snprintf(why + l, sizeof why - l, ": %s", guess);
        }
        rc = -1;
    }
    if (rc) snprintf(err, errlen, "flexarm-run: error: cannot write %s/%s: %s", dir, name, why);
    free(from);
    return rc;
}

int fa_outdir_tmp_check(const char *tmpdir, const char *dir, const char *const *names, char *err, size_t errlen)
{
    for (const char *const *n = names; *n; n++)
        if (fa__check_whole(tmpdir, dir, *n, err, errlen)) return -1;
    return 0;
}

int fa_outdir_tmp_commit(const char *tmpdir, const char *dir, const char *const *names, char *err, size_t errlen)
{
    int rc = fa_outdir_tmp_check(tmpdir, dir, names, err, errlen);
    for (const char *const *n = names; *n && !rc; n++) {
        char *from = fa__join(tmpdir, "", *n, ""), *to = fa__join(dir, "", *n, "");
        if (!from || !to) rc = -1, snprintf(err, errlen, "%s: error: out of memory", dir);
        else if (rename(from, to)) {
            snprintf(err, errlen, "flexarm-run: error: cannot write %s: cannot put it in place: %s", to, strerror(errno));
            rc = -1;
        }
        free(from);
        free(to);
    }
    fa_outdir_tmp_discard(tmpdir, names);
    return rc;
}

int fa_outfile_remove_stale(const char *dir, const char *const *names, char *err, size_t errlen)
{
    DIR *d;
    struct dirent *e;
    for (const char *const *n = names; *n; n++)
        if (fa__remove(dir, *n, err, errlen)) return -1;
    if (!(d = opendir(dir))) {
        snprintf(err, errlen, "%s: error: cannot read the output directory: %s", dir, strerror(errno));
        return -1;
    }
    while ((e = readdir(d))) {
        if (!strncmp(e->d_name, ".plots.", 7) && strlen(e->d_name) == 13) {   /* a killed plot run's */
            char *t = fa__join(dir, "", e->d_name, "");
            struct stat sb;
            if (t && lstat(t, &sb) == 0 && S_ISDIR(sb.st_mode)) fa_outdir_tmp_discard(t, names);
            free(t);
            continue;
        }
        for (const char *const *n = names; *n; n++)
            if (fa__is_temp_of(e->d_name, *n)) {
                if (fa__remove(dir, e->d_name, err, errlen)) { closedir(d); return -1; }
                break;
            }
    }
    closedir(d);
    return 0;
}

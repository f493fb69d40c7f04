/* SPDX-License-Identifier: MIT */
/*
 * atomic.c -- putting a file image on disk: a temporary beside the path,
 * renamed over it once complete (or written in place where a rename cannot
 * work: a device, a pipe), so a failed write never loses the old file.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "file/file_int.h"

void mdpm_buffer_free(mdpm_ctx *ctx, void *buf, size_t len) { mdpm__free(ctx, buf, len); }

int mdpm__write_all(int fd, const uint8_t *p, size_t len)
{
    while (len) {
        ssize_t k = write(fd, p, len);
        if (k < 0) {
            if (errno == EINTR)
                continue;
            return -1;
        }
        p += k;
        len -= (size_t)k;
    }
    return 0;
}

/* A temporary file beside path, for an atomic replace: its name in *tmp
 * (free with mdpm__free(ctx, *tmp, strlen(path) + 16)) and its descriptor. */
int mdpm__tmp_beside(mdpm_ctx *ctx, const char *path, char **tmp, int *fd)
{
    size_t pl = strlen(path);
    *tmp = mdpm__alloc(ctx, pl + 16);
    if (!*tmp)
        return MDPM_ERR_NOMEM;
    memcpy(*tmp, path, pl);
    memcpy(*tmp + pl, ".tmp-XXXXXX", 12);
    *fd = mkstemp(*tmp);
    if (*fd < 0) {
        mdpm__diag(ctx, path, 0, 0, "cannot create a temporary file beside it: %s", strerror(errno));
        mdpm__free(ctx, *tmp, pl + 16);
        *tmp = NULL;
        return MDPM_ERR_IO;
    }
    return MDPM_OK;
}

/* Make the complete temporary file tmp (descriptor fd; ok: nothing failed
 * on it yet, else errno) the file at path, or remove it; closes fd and
 * frees tmp. */
int mdpm__tmp_commit(mdpm_ctx *ctx, const char *path, char *tmp, int fd, int ok, const char *what)
{
    if (ok) {
        what = "fchmod";
        ok = fchmod(fd, 0644) == 0;
    }
    if (ok) {
        what = "fsync";
        ok = fsync(fd) == 0 || errno == EINVAL; /* EINVAL: special files (e.g. pipes) */
    }
    int err = errno;
    if (close(fd) != 0 && ok) {
        ok = 0;
        err = errno;
        what = "close";
    }
    if (ok) {
        what = "rename";
        ok = rename(tmp, path) == 0;
        err = errno;
    }
    if (!ok) {
        unlink(tmp);
        mdpm__diag(ctx, path, 0, 0, "%s failed: %s (nothing was written)", what, strerror(err));
    }
    mdpm__free(ctx, tmp, strlen(path) + 16);
    return ok ? MDPM_OK : MDPM_ERR_IO;
}

/* Standard output ("-"), or a device or FIFO (say /dev/null, /dev/full),
 * which is written in place: renaming a temporary over it would replace
 * the device node with a regular file. */
int mdpm__in_place(const char *path)
{
    struct stat st;
    return strcmp(path, "-") == 0 || (stat(path, &st) == 0 && !S_ISREG(st.st_mode));
}

static int write_in_place(mdpm_ctx *ctx, const char *path, const void *buf, size_t len)
{
    if (strcmp(path, "-") == 0) {
        if (write_all(1, buf, len)) {
            mdpm__diag(ctx, "<stdout>", 0, 0, "write failed: %s", strerror(errno));
            return MDPM_ERR_IO;
        }
        return MDPM_OK;
    }
    int fd = open(path, O_WRONLY | O_TRUNC);
    int ok = fd >= 0 && write_all(fd, buf, len) == 0;
    int err = errno;
    if (fd >= 0 && close(fd) != 0 && ok) {
        ok = 0;
        err = errno;
    }
    if (!ok) {
        mdpm__diag(ctx, path, 0, 0, "write failed: %s", strerror(err));
        return MDPM_ERR_IO;
    }
    return MDPM_OK;
}

int mdpm_write_atomic(mdpm_ctx *ctx, const char *path, const void *buf, size_t len)
{
    if (in_place(path))
        return write_in_place(ctx, path, buf, len);
    char *tmp;
    int fd, rc = tmp_beside(ctx, path, &tmp, &fd);
    if (rc)
        return rc;
    return tmp_commit(ctx, path, tmp, fd, write_all(fd, buf, len) == 0, "write");
}

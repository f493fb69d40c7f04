/*
 * file.c -- encoding a compiled metric as a file image
 * (formats/mdpm-metric.md), and the atomic write that puts it on disk.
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

#include "internal.h"
#include "mdpm/mdpm_part.h"

static void st16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void st32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void st64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void stf32(uint8_t *p, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    st32(p, u);
}

static void stf64(uint8_t *p, double f)
{
    uint64_t u;
    memcpy(&u, &f, 8);
    st64(p, u);
}

static size_t pad8(size_t v) { return (v + 7u) & ~(size_t)7u; }

/* Smallest binary32 scale with scale * qmax >= mx (the largest value, or
 * 0), so nothing clips. */
static float scale_for(double mx, uint32_t qmax)
{
    if (mx <= 0.0)
        return 0.0f;
    float s = (float)(mx / qmax);
    while ((double)s * qmax < mx)
        s = nextafterf(s, INFINITY);
    return s;
}

static double max_of(const double *v, size_t n)
{
    double mx = 0.0;
    for (size_t i = 0; i < n; i++)
        mx = fmax(mx, v[i]);
    return mx;
}

static void put_values(uint8_t *dst, const double *v, size_t n, int prec, float scale)
{
    for (size_t i = 0; i < n; i++) {
        if (prec == MDPM_PREC_F32) {
            stf32(dst + 4 * i, (float)v[i]);
            continue;
        }
        uint32_t qmax = prec == MDPM_PREC_U16 ? MDPM_U16_MAX : MDPM_U8_MAX;
        double q = scale > 0 ? nearbyint(v[i] / scale) : 0.0;
        uint32_t qi = q <= 0 ? 0u : q >= qmax ? qmax : (uint32_t)q;
        if (prec == MDPM_PREC_U16)
            st16(dst + 2 * i, qi);
        else
            dst[i] = (uint8_t)qi;
    }
}

/* Name table: the model's names, or decimal indices where it gave a count. */
static size_t names_len(char **names, uint32_t k)
{
    size_t len = 0;
    char buf[16];
    for (uint32_t i = 0; i < k; i++)
        len += (names ? strlen(names[i]) : (size_t)snprintf(buf, sizeof buf, "%u", (unsigned)i)) + 1;
    return len;
}

static void put_names(uint8_t *dst, char **names, uint32_t k)
{
    for (uint32_t i = 0; i < k; i++) {
        if (names) {
            size_t l = strlen(names[i]);
            memcpy(dst, names[i], l + 1);
            dst += l + 1;
        } else {
            dst += snprintf((char *)dst, 16, "%u", (unsigned)i) + 1;
        }
    }
}

/* Where everything goes in a pairs-store file. */
typedef struct layout {
    uint32_t w;                 /* bytes per value */
    int with_names;
    size_t snl, anl;            /* name table lengths */
    uint64_t ns, np;            /* values of d and of D */
    uint64_t off_s, len_s, off_p, len_p, off_sn, off_an, total;
} layout;

static int layout_of(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *names, int precision, layout *L)
{
    memset(L, 0, sizeof *L);
    L->w = precision == MDPM_PREC_F32 ? 4 : precision == MDPM_PREC_U16 ? 2 : precision == MDPM_PREC_U8 ? 1 : 0;
    if (!L->w) {
        mdpm__diag(ctx, "", 0, 0, "unknown precision %d", precision);
        return MDPM_ERR_INVAL;
    }
    uint32_t n = mt->n_states, na = mt->n_actions;
    uint64_t N = (uint64_t)n * na;
    L->ns = (uint64_t)n * (n - 1) / 2, L->np = N * (N - 1) / 2;
    L->with_names = names && (names->state_names || names->action_names);
    if (names && (names->n_states != n || names->n_actions != na))
        return MDPM_ERR_INVAL;
    L->snl = L->with_names ? names_len(names->state_names, n) : 0;
    L->anl = L->with_names ? names_len(names->action_names, na) : 0;
    L->off_s = MDPM_HEADER_BYTES_V1, L->len_s = L->ns * L->w;
    L->off_p = L->off_s + pad8(L->len_s), L->len_p = L->np * L->w;
    L->off_sn = L->off_p + pad8(L->len_p), L->off_an = L->off_sn + pad8(L->snl);
    L->total = L->off_an + pad8(L->anl);
    if (L->total > 0xFFFFFFFFu) {
        mdpm__diag(ctx, "", 0, 0,
                   "metric file would be %llu bytes, over the format's 4 GiB limit; "
                   "try a lower --precision",
                   (unsigned long long)L->total);
        return MDPM_ERR_LIMIT;
    }
    return MDPM_OK;
}

/* Never write a file the reader would refuse: every value finite, >= 0 ... */
static int check_values(mdpm_ctx *ctx, const double *v, size_t k)
{
    for (size_t i = 0; i < k; i++)
        if (!(v[i] >= 0) || !isfinite(v[i])) {
            mdpm__diag(ctx, "", 0, 0, "metric value %g is not a finite non-negative number", v[i]);
            return MDPM_ERR_VALUE;
        }
    return MDPM_OK;
}

/* ... and representable (f32), or quantizable with a finite float scale. */
static int check_max(mdpm_ctx *ctx, double mx, int precision)
{
    double limit = precision == MDPM_PREC_F32 ? 3.4028234663852886e38
                   : precision == MDPM_PREC_U16 ? 5.1923755e33 * 65535.0 * (1 - 1e-7)
                                                : 1.3344406e36 * 255.0 * (1 - 1e-7);
    if (mx > limit) {
        mdpm__diag(ctx, "", 0, 0, "distances up to %g do not fit the %s format (rewards too large?)",
                   mx, precision == MDPM_PREC_F32 ? "f32" : precision == MDPM_PREC_U16 ? "u16" : "u8");
        return MDPM_ERR_VALUE;
    }
    return MDPM_OK;
}

static uint32_t qmax_of(int precision) { return precision == MDPM_PREC_U16 ? MDPM_U16_MAX : MDPM_U8_MAX; }

/* The header and section table into p (MDPM_HEADER_BYTES_V1 bytes, zeroed;
 * the CRC is left to the caller). */
static void put_head(uint8_t *p, const mdpm_metric *mt, const layout *L, int precision, float ss, float ps)
{
    uint32_t flags = (L->with_names ? MDPM_FLAG_HAS_NAMES : 0) |
                     (mt->bound_valid ? MDPM_FLAG_BOUND_VALID : 0) |
                     (mt->converged ? MDPM_FLAG_CONVERGED : 0);
    memcpy(p + MDPM_OFF_MAGIC, MDPM_MAGIC_BYTES, MDPM_MAGIC_LEN);
    st16(p + MDPM_OFF_MAJOR, MDPM_FORMAT_MAJOR);
    st16(p + MDPM_OFF_MINOR, MDPM_FORMAT_MINOR);
    st32(p + MDPM_OFF_HEADER_BYTES, MDPM_HEADER_BYTES_V1);
    st32(p + MDPM_OFF_ENDIAN_TAG, MDPM_ENDIAN_TAG);
    st32(p + MDPM_OFF_FLOAT_TAG, MDPM_FLOAT_TAG_BITS);
    st32(p + MDPM_OFF_FILE_BYTES, (uint32_t)L->total);
    st32(p + MDPM_OFF_N_STATES, mt->n_states);
    st32(p + MDPM_OFF_N_ACTIONS, mt->n_actions);
    st32(p + MDPM_OFF_PRECISION, (uint32_t)precision);
    st32(p + MDPM_OFF_FLAGS, flags);
    st32(p + MDPM_OFF_GROUND_KIND, (uint32_t)mt->ground);
    st32(p + MDPM_OFF_ITERATIONS, mt->iterations);
    st64(p + MDPM_OFF_MODEL_HASH, mt->model_hash);
    stf64(p + MDPM_OFF_GAMMA, mt->gamma);
    stf64(p + MDPM_OFF_GROUND_WEIGHT, mt->ground_weight);
    stf64(p + MDPM_OFF_REWARD_WEIGHT, mt->reward_weight);
    stf64(p + MDPM_OFF_TOL, mt->tol);
    stf64(p + MDPM_OFF_LAST_CHANGE, mt->last_change);
    stf64(p + MDPM_OFF_BOUND, mt->bound);
    stf32(p + MDPM_OFF_STATE_SCALE, ss);
    stf32(p + MDPM_OFF_PAIR_SCALE, ps);
    const uint64_t offs[4] = {L->off_s, L->off_p, L->off_sn, L->off_an};
    const uint64_t lens[4] = {L->len_s, L->len_p, L->snl, L->anl};
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT; i++) {
        uint8_t *e = p + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
        st32(e + MDPM_SEC_KIND, i + 1);
        st32(e + MDPM_SEC_OFFSET, lens[i] ? (uint32_t)offs[i] : 0u);
        st32(e + MDPM_SEC_LENGTH, (uint32_t)lens[i]);
    }
}

/* The name tables at the start of their sections in p (zeroed). */
static void put_name_tables(uint8_t *p, const layout *L, const mdpm_model *names)
{
    if (L->with_names) {
        put_names(p, names->state_names, names->n_states);
        put_names(p + (L->off_an - L->off_sn), names->action_names, names->n_actions);
    }
}

/* CRC-32 of [0, 28) ++ [32, len) of a file image's first len bytes. */
static uint32_t head_crc(const uint8_t *p, size_t len)
{
    uint32_t crc = mdpm_crc32(0, p, MDPM_OFF_CRC32);
    return mdpm_crc32(crc, p + MDPM_OFF_CRC32 + 4, len - (MDPM_OFF_CRC32 + 4));
}

int mdpm_metric_encode(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *names,
                       int precision, uint8_t **buf, size_t *len)
{
    layout L;
    int rc = layout_of(ctx, mt, names, precision, &L);
    if (rc)
        return rc;
    if ((rc = check_values(ctx, mt->d, (size_t)L.ns)) || (rc = check_values(ctx, mt->D, (size_t)L.np)) ||
        (rc = check_max(ctx, fmax(max_of(mt->d, (size_t)L.ns), max_of(mt->D, (size_t)L.np)), precision)))
        return rc;
    uint8_t *p = mdpm__alloc(ctx, (size_t)L.total);
    if (!p) {
        mdpm__diag(ctx, "", 0, 0, "out of memory encoding %llu bytes", (unsigned long long)L.total);
        return MDPM_ERR_NOMEM;
    }
    memset(p, 0, (size_t)L.total);

    float ss = 1.0f, ps = 1.0f;
    if (precision != MDPM_PREC_F32) {
        ss = scale_for(max_of(mt->d, (size_t)L.ns), qmax_of(precision));
        ps = scale_for(max_of(mt->D, (size_t)L.np), qmax_of(precision));
    }
    put_head(p, mt, &L, precision, ss, ps);
    put_values(p + L.off_s, mt->d, (size_t)L.ns, precision, ss);
    put_values(p + L.off_p, mt->D, (size_t)L.np, precision, ps);
    put_name_tables(p + L.off_sn, &L, names);
    st32(p + MDPM_OFF_CRC32, head_crc(p, (size_t)L.total));
    *buf = p;
    *len = (size_t)L.total;
    return MDPM_OK;
}

void mdpm_buffer_free(mdpm_ctx *ctx, void *buf, size_t len) { mdpm__free(ctx, buf, len); }

static int write_all(int fd, const uint8_t *p, size_t len)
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
static int tmp_beside(mdpm_ctx *ctx, const char *path, char **tmp, int *fd)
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
static int tmp_commit(mdpm_ctx *ctx, const char *path, char *tmp, int fd, int ok, const char *what)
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
static int in_place(const char *path)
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

/* ------------------------------------------------- a file written in pieces */

struct mdpm_writer {
    mdpm_ctx *ctx;
    const char *path;
    layout L;
    int precision, fd, ok;
    float ps;
    double pairs_max;
    char *tmp;             /* the temporary beside path; NULL: a spool */
    uint64_t left;         /* values of D still to come */
    uint32_t crc;
    uint8_t *names;        /* the name sections, written at commit */
    uint8_t buf[65536];
};

static void wr_bytes(mdpm_writer *w, const uint8_t *p, size_t len)
{
    w->crc = mdpm_crc32(w->crc, p, len);
    if (w->ok && write_all(w->fd, p, len))
        w->ok = 0;
}

static int wr_fail(mdpm_writer *w, const char *what)
{
    mdpm__diag(w->ctx, w->path, 0, 0, "%s failed: %s (nothing was written)", what, strerror(errno));
    return MDPM_ERR_IO;
}

int mdpm_writer_open(mdpm_ctx *ctx, const char *path, const mdpm_metric *mt, const mdpm_model *names,
                     int precision, double pairs_max, mdpm_writer **out)
{
    *out = NULL;
    layout L;
    int rc = layout_of(ctx, mt, names, precision, &L);
    if (rc || (rc = check_values(ctx, mt->d, (size_t)L.ns)) || (rc = check_values(ctx, &pairs_max, 1)) ||
        (rc = check_max(ctx, fmax(max_of(mt->d, (size_t)L.ns), pairs_max), precision)))
        return rc;
    mdpm_writer *w = mdpm__alloc(ctx, sizeof *w);
    size_t hl = (size_t)L.off_p, nl = (size_t)(L.total - L.off_sn);
    uint8_t *head = mdpm__alloc(ctx, hl);
    if (w)
        w->names = mdpm__alloc(ctx, nl ? nl : 1);
    if (!w || !head || !w->names) {
        if (w)
            mdpm__free(ctx, w->names, nl ? nl : 1);
        mdpm__free(ctx, w, sizeof *w);
        mdpm__free(ctx, head, hl);
        mdpm__diag(ctx, "", 0, 0, "out of memory for the file's header");
        return MDPM_ERR_NOMEM;
    }
    w->ctx = ctx, w->path = path, w->L = L, w->precision = precision, w->ok = 1;
    w->pairs_max = pairs_max, w->left = L.np, w->crc = 0, w->tmp = NULL, w->fd = -1;
    memset(head, 0, hl);
    memset(w->names, 0, nl ? nl : 1);
    float ss = 1.0f;
    w->ps = 1.0f;
    if (precision != MDPM_PREC_F32) {
        ss = scale_for(max_of(mt->d, (size_t)L.ns), qmax_of(precision));
        w->ps = scale_for(pairs_max, qmax_of(precision));
    }
    put_head(head, mt, &L, precision, ss, w->ps);
    put_values(head + L.off_s, mt->d, (size_t)L.ns, precision, ss);
    put_name_tables(w->names, &L, names);
    if (in_place(path)) {
        /* the CRC precedes D: spool to an unlinked file, copied at commit */
        const char *dir = getenv("TMPDIR");
        char tpl[4096];
        snprintf(tpl, sizeof tpl, "%s/mdpm-spool-XXXXXX", dir && *dir ? dir : "/tmp");
        w->fd = mkstemp(tpl);
        if (w->fd >= 0)
            unlink(tpl);
        else
            rc = wr_fail(w, "creating a spool file");
    } else {
        rc = tmp_beside(ctx, path, &w->tmp, &w->fd);
    }
    if (rc == MDPM_OK) {
        w->crc = mdpm_crc32(0, head, MDPM_OFF_CRC32);
        if (w->ok && write_all(w->fd, head, MDPM_OFF_CRC32 + 4))
            w->ok = 0;
        wr_bytes(w, head + MDPM_OFF_CRC32 + 4, hl - (MDPM_OFF_CRC32 + 4));
        if (!w->ok)
            rc = wr_fail(w, "write");
    }
    mdpm__free(ctx, head, hl);
    if (rc) {
        mdpm_writer_abort(w);
        return rc;
    }
    *out = w;
    return MDPM_OK;
}

int mdpm_writer_pairs(mdpm_writer *w, const double *v, size_t count)
{
    if (count > w->left) {
        mdpm__diag(w->ctx, w->path, 0, 0, "more pair values than the file holds");
        return MDPM_ERR_INVAL;
    }
    int rc = check_values(w->ctx, v, count);
    if (rc)
        return rc;
    size_t per = sizeof w->buf / w->L.w;
    for (size_t at = 0; at < count; at += per) {
        size_t k = count - at < per ? count - at : per;
        for (size_t i = 0; i < k; i++)
            if (v[at + i] > w->pairs_max) {
                mdpm__diag(w->ctx, w->path, 0, 0, "pair value %g above the stated maximum %g", v[at + i],
                           w->pairs_max);
                return MDPM_ERR_VALUE;
            }
        put_values(w->buf, v + at, k, w->precision, w->ps);
        wr_bytes(w, w->buf, k * w->L.w);
    }
    w->left -= count;
    return w->ok ? MDPM_OK : wr_fail(w, "write");
}

int mdpm_writer_commit(mdpm_writer *w)
{
    mdpm_ctx *ctx = w->ctx;
    int rc = MDPM_OK;
    if (w->left) {
        mdpm__diag(ctx, w->path, 0, 0, "%llu pair values missing", (unsigned long long)w->left);
        rc = MDPM_ERR_INVAL;
    }
    if (rc == MDPM_OK) {
        static const uint8_t zero[8];
        wr_bytes(w, zero, (size_t)(pad8(w->L.len_p) - w->L.len_p));
        wr_bytes(w, w->names, (size_t)(w->L.total - w->L.off_sn));
        uint8_t crc[4];
        st32(crc, w->crc);
        if (w->ok && pwrite(w->fd, crc, 4, MDPM_OFF_CRC32) != 4)
            w->ok = 0;
        if (!w->ok)
            rc = wr_fail(w, "write");
    }
    if (rc == MDPM_OK && w->tmp) {
        rc = tmp_commit(ctx, w->path, w->tmp, w->fd, 1, "write");
        w->tmp = NULL, w->fd = -1;
    } else if (rc == MDPM_OK) { /* the spool, copied in place */
        int fd = strcmp(w->path, "-") == 0 ? 1 : open(w->path, O_WRONLY | O_TRUNC);
        off_t at = 0;
        ssize_t k = 0;
        if (fd < 0)
            rc = wr_fail(w, "open");
        while (rc == MDPM_OK && (k = pread(w->fd, w->buf, sizeof w->buf, at)) > 0) {
            if (write_all(fd, w->buf, (size_t)k))
                rc = wr_fail(w, "write");
            at += k;
        }
        if (rc == MDPM_OK && k < 0)
            rc = wr_fail(w, "reading the spool");
        if (fd > 1 && close(fd) != 0 && rc == MDPM_OK)
            rc = wr_fail(w, "close");
    }
    mdpm_writer_abort(w);
    return rc;
}

void mdpm_writer_abort(mdpm_writer *w)
{
    if (!w)
        return;
    mdpm_ctx *ctx = w->ctx;
    if (w->fd >= 0)
        close(w->fd);
    if (w->tmp) {
        unlink(w->tmp);
        mdpm__free(ctx, w->tmp, strlen(w->path) + 16);
    }
    mdpm__free(ctx, w->names, w->L.total - w->L.off_sn ? (size_t)(w->L.total - w->L.off_sn) : 1);
    mdpm__free(ctx, w, sizeof *w);
}

int mdpm_read_file(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len)
{
    FILE *f = strcmp(path, "-") == 0 ? stdin : fopen(path, "rb");
    if (!f) {
        mdpm__diag(ctx, path, 0, 0, "cannot open: %s", strerror(errno));
        return MDPM_ERR_IO;
    }
    size_t cap = 0, n = 0;
    uint8_t *p = NULL;
    for (;;) {
        if (n == cap) {
            size_t ncap = cap ? 2 * cap : 65536;
            uint8_t *q = mdpm__alloc(ctx, ncap);
            if (!q) {
                mdpm__free(ctx, p, cap);
                if (f != stdin)
                    fclose(f);
                mdpm__diag(ctx, path, 0, 0, "out of memory reading the file");
                return MDPM_ERR_NOMEM;
            }
            if (p)
                memcpy(q, p, n);
            mdpm__free(ctx, p, cap);
            p = q;
            cap = ncap;
        }
        size_t k = fread(p + n, 1, cap - n, f);
        n += k;
        if (k == 0)
            break;
    }
    int bad = ferror(f);
    int err = errno;
    if (f != stdin)
        fclose(f);
    if (bad) {
        mdpm__free(ctx, p, cap);
        mdpm__diag(ctx, path, 0, 0, "read error: %s", strerror(err));
        return MDPM_ERR_IO;
    }
    /* Shrink to the exact size so callers can free with (buf, len). */
    uint8_t *q = mdpm__alloc(ctx, n ? n : 1);
    if (!q) {
        mdpm__free(ctx, p, cap);
        return MDPM_ERR_NOMEM;
    }
    memcpy(q, p, n);
    mdpm__free(ctx, p, cap);
    *buf = q;
    *len = n;
    return MDPM_OK;
}

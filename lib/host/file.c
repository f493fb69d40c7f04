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

/* Smallest binary32 scale with scale * qmax >= max, so nothing clips. */
static float quant_scale(const double *v, size_t n, uint32_t qmax)
{
    double mx = 0.0;
    for (size_t i = 0; i < n; i++)
        mx = fmax(mx, v[i]);
    if (mx <= 0.0)
        return 0.0f;
    float s = (float)(mx / qmax);
    while ((double)s * qmax < mx)
        s = nextafterf(s, INFINITY);
    return s;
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

int mdpm_metric_encode(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *names,
                       int precision, uint8_t **buf, size_t *len)
{
    uint32_t w = precision == MDPM_PREC_F32 ? 4 : precision == MDPM_PREC_U16 ? 2 : precision == MDPM_PREC_U8 ? 1 : 0;
    if (!w) {
        mdpm__diag(ctx, "", 0, 0, "unknown precision %d", precision);
        return MDPM_ERR_INVAL;
    }
    uint32_t n = mt->n_states, na = mt->n_actions;
    uint64_t N = (uint64_t)n * na;
    uint64_t ns = (uint64_t)n * (n - 1) / 2, np = N * (N - 1) / 2;
    int with_names = names && (names->state_names || names->action_names);
    if (names && (names->n_states != n || names->n_actions != na))
        return MDPM_ERR_INVAL;
    size_t snl = with_names ? names_len(names->state_names, n) : 0;
    size_t anl = with_names ? names_len(names->action_names, na) : 0;
    uint64_t off_s = MDPM_HEADER_BYTES_V1, len_s = ns * w;
    uint64_t off_p = off_s + pad8(len_s), len_p = np * w;
    uint64_t off_sn = off_p + pad8(len_p), off_an = off_sn + pad8(snl);
    uint64_t total = off_an + pad8(anl);
    if (total > 0xFFFFFFFFu) {
        mdpm__diag(ctx, "", 0, 0,
                   "metric file would be %llu bytes, over the format's 4 GiB limit; "
                   "try a lower --precision",
                   (unsigned long long)total);
        return MDPM_ERR_LIMIT;
    }
    /* Never write a file the reader would refuse: every value finite, >= 0,
     * and representable (f32), or quantizable with a finite float scale. */
    {
        double mx = 0;
        for (int s = 0; s < 2; s++) {
            const double *v = s ? mt->D : mt->d;
            size_t k = s ? (size_t)np : (size_t)ns;
            for (size_t i = 0; i < k; i++) {
                if (!(v[i] >= 0) || !isfinite(v[i])) {
                    mdpm__diag(ctx, "", 0, 0, "metric value %g is not a finite non-negative number", v[i]);
                    return MDPM_ERR_VALUE;
                }
                mx = fmax(mx, v[i]);
            }
        }
        double limit = precision == MDPM_PREC_F32 ? 3.4028234663852886e38
                       : precision == MDPM_PREC_U16 ? 5.1923755e33 * 65535.0 * (1 - 1e-7)
                                                    : 1.3344406e36 * 255.0 * (1 - 1e-7);
        if (mx > limit) {
            mdpm__diag(ctx, "", 0, 0, "distances up to %g do not fit the %s format (rewards too large?)",
                       mx, precision == MDPM_PREC_F32 ? "f32" : precision == MDPM_PREC_U16 ? "u16" : "u8");
            return MDPM_ERR_VALUE;
        }
    }
    uint8_t *p = mdpm__alloc(ctx, (size_t)total);
    if (!p) {
        mdpm__diag(ctx, "", 0, 0, "out of memory encoding %llu bytes", (unsigned long long)total);
        return MDPM_ERR_NOMEM;
    }
    memset(p, 0, (size_t)total);

    float ss = 1.0f, ps = 1.0f;
    if (precision != MDPM_PREC_F32) {
        uint32_t qmax = precision == MDPM_PREC_U16 ? MDPM_U16_MAX : MDPM_U8_MAX;
        ss = quant_scale(mt->d, (size_t)ns, qmax);
        ps = quant_scale(mt->D, (size_t)np, qmax);
    }
    uint32_t flags = (with_names ? MDPM_FLAG_HAS_NAMES : 0) |
                     (mt->bound_valid ? MDPM_FLAG_BOUND_VALID : 0) |
                     (mt->converged ? MDPM_FLAG_CONVERGED : 0) |
                     (mt->policy_iteration ? MDPM_FLAG_POLICY_ITERATION : 0);

    memcpy(p + MDPM_OFF_MAGIC, MDPM_MAGIC_BYTES, MDPM_MAGIC_LEN);
    st16(p + MDPM_OFF_MAJOR, MDPM_FORMAT_MAJOR);
    st16(p + MDPM_OFF_MINOR, MDPM_FORMAT_MINOR);
    st32(p + MDPM_OFF_HEADER_BYTES, MDPM_HEADER_BYTES_V1);
    st32(p + MDPM_OFF_ENDIAN_TAG, MDPM_ENDIAN_TAG);
    st32(p + MDPM_OFF_FLOAT_TAG, MDPM_FLOAT_TAG_BITS);
    st32(p + MDPM_OFF_FILE_BYTES, (uint32_t)total);
    st32(p + MDPM_OFF_N_STATES, n);
    st32(p + MDPM_OFF_N_ACTIONS, na);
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

    const uint64_t offs[4] = {off_s, off_p, off_sn, off_an};
    const uint64_t lens[4] = {len_s, len_p, snl, anl};
    for (uint32_t i = 0; i < MDPM_SECTION_COUNT; i++) {
        uint8_t *e = p + MDPM_OFF_SECTIONS + i * MDPM_SECTION_ENTRY_BYTES;
        st32(e + MDPM_SEC_KIND, i + 1);
        st32(e + MDPM_SEC_OFFSET, lens[i] ? (uint32_t)offs[i] : 0u);
        st32(e + MDPM_SEC_LENGTH, (uint32_t)lens[i]);
    }
    put_values(p + off_s, mt->d, (size_t)ns, precision, ss);
    put_values(p + off_p, mt->D, (size_t)np, precision, ps);
    if (with_names) {
        put_names(p + off_sn, names->state_names, n);
        put_names(p + off_an, names->action_names, na);
    }
    uint32_t crc = mdpm_crc32(0, p, MDPM_OFF_CRC32);
    crc = mdpm_crc32(crc, p + MDPM_OFF_CRC32 + 4, (size_t)total - (MDPM_OFF_CRC32 + 4));
    st32(p + MDPM_OFF_CRC32, crc);
    *buf = p;
    *len = (size_t)total;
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

int mdpm_write_atomic(mdpm_ctx *ctx, const char *path, const void *buf, size_t len)
{
    if (strcmp(path, "-") == 0) {
        if (write_all(1, buf, len)) {
            mdpm__diag(ctx, "<stdout>", 0, 0, "write failed: %s", strerror(errno));
            return MDPM_ERR_IO;
        }
        return MDPM_OK;
    }
    /* A device or FIFO (say /dev/null, /dev/full) is written in place: renaming
     * a temporary over it would replace the device node with a regular file. */
    struct stat st;
    if (stat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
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
    size_t pl = strlen(path);
    char *tmp = mdpm__alloc(ctx, pl + 16);
    if (!tmp)
        return MDPM_ERR_NOMEM;
    memcpy(tmp, path, pl);
    memcpy(tmp + pl, ".tmp-XXXXXX", 12);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        mdpm__diag(ctx, path, 0, 0, "cannot create a temporary file beside it: %s", strerror(errno));
        mdpm__free(ctx, tmp, pl + 16);
        return MDPM_ERR_IO;
    }
    const char *what = "write";
    int ok = write_all(fd, buf, len) == 0;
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
    mdpm__free(ctx, tmp, pl + 16);
    return ok ? MDPM_OK : MDPM_ERR_IO;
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

/* SPDX-License-Identifier: MIT */
/* ctx.c -- contexts, the allocator hook, arenas, diagnostics and the default thread count. */
#if defined(__linux__) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE /* sched_getaffinity, CPU_COUNT */
#endif
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#if defined(__linux__)
#include <sched.h>
#endif

#include "base/internal.h"
#include "mdpm_config.h" /* MDPM_HAVE_THREADS */

static void *default_alloc(void *ud, void *ptr, size_t osize, size_t nsize)
{
    (void)ud;
    (void)osize;
    if (nsize == 0) {
        free(ptr);
        return NULL;
    }
    return realloc(ptr, nsize);
}

mdpm_ctx *mdpm_ctx_new(mdpm_alloc_fn alloc, void *ud)
{
    if (!alloc)
        alloc = default_alloc;
    mdpm_ctx *ctx = alloc(ud, NULL, 0, sizeof *ctx);
    if (!ctx)
        return NULL;
    memset(ctx, 0, sizeof *ctx);
    ctx->alloc = alloc;
    ctx->ud = ud;
    return ctx;
}

void mdpm_ctx_free(mdpm_ctx *ctx)
{
    if (ctx)
        ctx->alloc(ctx->ud, ctx, sizeof *ctx, 0);
}

void mdpm_ctx_set_mem_limit(mdpm_ctx *ctx, size_t bytes) { ctx->limit = bytes; }
size_t mdpm_ctx_mem_used(const mdpm_ctx *ctx) { return ctx->used; }
size_t mdpm_ctx_mem_peak(const mdpm_ctx *ctx) { return ctx->peak; }

size_t mdpm__mul(size_t n, size_t size)
{
    if (size && n > SIZE_MAX / size)
        return 0;
    return n * size;
}

void *mdpm__alloc(mdpm_ctx *ctx, size_t size)
{
    if (size == 0)
        size = 1;
    if (ctx->limit && (size > ctx->limit || ctx->used > ctx->limit - size))
        return NULL;
    void *p = ctx->alloc(ctx->ud, NULL, 0, size);
    if (p) {
        ctx->used += size;
        if (ctx->used > ctx->peak)
            ctx->peak = ctx->used;
    }
    return p;
}

void mdpm__free(mdpm_ctx *ctx, void *p, size_t size)
{
    if (!p)
        return;
    if (size == 0)
        size = 1;
    ctx->alloc(ctx->ud, p, size, 0);
    ctx->used -= size;
}

/* ------------------------------------------------------------------ arena */

struct mdpm_arena_chunk {
    mdpm_arena_chunk *next;
    size_t size, used; /* size of the data area that follows */
    /* 16-byte aligned data follows the (padded) header */
};

#define CHUNK_HDR ((sizeof(mdpm_arena_chunk) + 15u) & ~(size_t)15u)

void mdpm__arena_init(mdpm_arena *a, mdpm_ctx *ctx)
{
    a->ctx = ctx;
    a->head = NULL;
    a->chunk_size = 64u * 1024u;
}

/* size bytes, 16-byte aligned, as they come from the allocator. */
static void *arena_take(mdpm_arena *a, size_t size)
{
    size = (size + 15u) & ~(size_t)15u;
    if (size == 0)
        size = 16;
    mdpm_arena_chunk *c = a->head;
    if (!c || c->size - c->used < size) {
        /* Big requests get a chunk of their own so small ones keep packing. */
        size_t want = size > a->chunk_size / 4 ? size : a->chunk_size;
        if (want > SIZE_MAX - CHUNK_HDR)
            return NULL;
        mdpm_arena_chunk *n = mdpm__alloc(a->ctx, CHUNK_HDR + want);
        if (!n)
            return NULL;
        n->size = want;
        n->used = 0;
        if (c && want != a->chunk_size) {
            /* keep the partly used small chunk at the head */
            n->next = c->next;
            c->next = n;
            n->used = size;
            return (char *)n + CHUNK_HDR;
        }
        n->next = c;
        a->head = c = n;
    }
    void *p = (char *)c + CHUNK_HDR + c->used;
    c->used += size;
    return p;
}

void *mdpm__arena_alloc(mdpm_arena *a, size_t size)
{
    void *p = arena_take(a, size);
    size = (size + 15u) & ~(size_t)15u;
    if (p)
        memset(p, 0, size ? size : 16);
    return p;
}

void *mdpm__arena_array(mdpm_arena *a, size_t n, size_t size)
{
    size_t bytes = mdpm__mul(n, size);
    if (!bytes && n && size)
        return NULL;
    return mdpm__arena_alloc(a, bytes);
}

void *mdpm__arena_array_raw(mdpm_arena *a, size_t n, size_t size)
{
    size_t bytes = mdpm__mul(n, size);
    if (!bytes && n && size)
        return NULL;
    return arena_take(a, bytes);
}

char *mdpm__arena_strndup(mdpm_arena *a, const char *s, size_t len)
{
    char *p = mdpm__arena_alloc(a, len + 1);
    if (p) {
        memcpy(p, s, len);
        p[len] = 0;
    }
    return p;
}

void mdpm__arena_release(mdpm_arena *a)
{
    mdpm_arena_chunk *c = a->head;
    while (c) {
        mdpm_arena_chunk *next = c->next;
        mdpm__free(a->ctx, c, CHUNK_HDR + c->size);
        c = next;
    }
    a->head = NULL;
}

/* ------------------------------------------------------------ diagnostics */

void mdpm__diag_clear(mdpm_ctx *ctx) { memset(&ctx->diag, 0, sizeof ctx->diag); }

void mdpm__diag(mdpm_ctx *ctx, const char *file, unsigned line, unsigned col, const char *fmt,
                ...)
{
    /* Diagnostics quote input text; escape it so that a message is always
     * one line of printable text (mdpm_escape). */
    char raw[sizeof ctx->diag.message];
    va_list ap;
    file = file ? file : "";
    mdpm_escape(ctx->diag.file, sizeof ctx->diag.file, file, strlen(file));
    ctx->diag.line = line;
    ctx->diag.col = col;
    va_start(ap, fmt);
    vsnprintf(raw, sizeof raw, fmt, ap);
    va_end(ap);
    mdpm_escape(ctx->diag.message, sizeof ctx->diag.message, raw, strlen(raw));
}

const mdpm_diag *mdpm_last_diag(const mdpm_ctx *ctx) { return &ctx->diag; }

void mdpm_diag_print(const mdpm_ctx *ctx, FILE *f)
{
    const mdpm_diag *d = &ctx->diag;
    if (d->file[0] && d->line)
        fprintf(f, "%s:%u:%u: %s\n", d->file, d->line, d->col, d->message);
    else if (d->file[0])
        fprintf(f, "%s: %s\n", d->file, d->message);
    else
        fprintf(f, "%s\n", d->message);
}

double mdpm__now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

uint64_t mdpm_fnv1a64(const void *data, size_t len)
{
    const unsigned char *p = data;
    uint64_t h = 0xcbf29ce484222325ull;
    for (size_t i = 0; i < len; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

int mdpm__threads_env(unsigned *n)
{
    const char *v = getenv("MDPM_THREADS");
    if (!v || !*v)
        return 0;
    unsigned long k = 0;
    for (const char *p = v; *p; p++) {
        if (*p < '0' || *p > '9' || k > MDPM__THREADS_MAX)
            return -1;
        k = 10 * k + (unsigned long)(*p - '0');
    }
    if (k < 1 || k > MDPM__THREADS_MAX)
        return -1;
    *n = (unsigned)k;
    return 1;
}

#if defined(__linux__)
/* ceil(quota / period) of one cgroup v2 cpu.max ("max 100000" = no limit);
 * 0 when the file is absent, unreadable or unlimited. */
static unsigned cgroup_quota_cpus(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    char quota[32];
    unsigned long long period = 0;
    unsigned cpus = 0;
    if (fscanf(f, "%31s %llu", quota, &period) == 2 && period > 0 && strcmp(quota, "max") != 0) {
        char *end;
        unsigned long long q = strtoull(quota, &end, 10);
        if (*end == '\0' && q > 0) {
            unsigned long long c = (q + period - 1) / period;
            cpus = c > 4096 ? 4096 : (unsigned)c;
        }
    }
    fclose(f);
    return cpus;
}

unsigned mdpm__cgroup_cpus(const char *self_cgroup, const char *root)
{
    char path[4096] = "", file[8300];
    FILE *f = fopen(self_cgroup, "r");
    if (f) {
        char line[4096];
        while (fgets(line, sizeof line, f)) {
            if (strncmp(line, "0::", 3) == 0) {
                size_t len = strcspn(line + 3, "\n");
                if (len < sizeof path) {
                    memcpy(path, line + 3, len);
                    path[len] = '\0';
                }
                break;
            }
        }
        fclose(f);
    }
    unsigned best = 0;
    for (;;) {
        size_t len = strlen(path);
        while (len > 0 && path[len - 1] == '/')
            path[--len] = '\0';
        snprintf(file, sizeof file, "%s%s/cpu.max", root, path);
        unsigned c = cgroup_quota_cpus(file);
        if (c && (!best || c < best))
            best = c;
        char *slash = strrchr(path, '/');
        if (len == 0 || !slash)
            break;
        *slash = '\0';
    }
    return best;
}
#endif

unsigned mdpm__cpu_count(void)
{
    long k = -1;
#if defined(_SC_NPROCESSORS_ONLN)
    k = sysconf(_SC_NPROCESSORS_ONLN);
#endif
    unsigned n = k > 0 ? (unsigned)(k > 4096 ? 4096 : k) : 1;
#if defined(__linux__) && defined(CPU_COUNT)
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0) {
        int a = CPU_COUNT(&set);
        if (a > 0 && (unsigned)a < n)
            n = (unsigned)a;
    }
#endif
#if defined(__linux__)
    unsigned q = mdpm__cgroup_cpus("/proc/self/cgroup", "/sys/fs/cgroup");
    if (q && q < n)
        n = q;
#endif
    return n;
}

unsigned mdpm__default_threads(void)
{
#if MDPM_HAVE_THREADS
    unsigned n;
    if (mdpm__threads_env(&n) == 1)
        return n;
    n = mdpm__cpu_count();
    return n > 64 ? 64 : n;
#else
    return 1;
#endif
}

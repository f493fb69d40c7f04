/* SPDX-License-Identifier: MIT */
/* internal.h -- shared plumbing of the host library (not installed). */
#ifndef MDPM_INTERNAL_H
#define MDPM_INTERNAL_H

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include "mdpm/mdpm.h"

struct mdpm_ctx {
    mdpm_alloc_fn alloc;
    void *ud;
    size_t used, peak, limit;
    mdpm_diag diag;
};

/* Raw allocation through the context hook; counts bytes, honours the limit. */
void *mdpm__alloc(mdpm_ctx *ctx, size_t size);
void mdpm__free(mdpm_ctx *ctx, void *p, size_t size);
/*
 * Worker threads by default (docs/performance.md, "Threads"): MDPM_THREADS
 * when it holds a valid count (mdpm__threads_env), else the CPUs this
 * process may run on (mdpm__cpu_count) at most 64; 1 without threads.
 */
unsigned mdpm__default_threads(void);
/* The CPUs this process may use: the online CPUs, fewer when its affinity
 * mask (sched_getaffinity, Linux) or its cgroup v2 CPU quota (cpu.max of its
 * cgroup and every parent: ceil(quota / period)) allows fewer; at least 1. */
unsigned mdpm__cpu_count(void);
/* The smallest CPU quota, ceil(quota / period), in the cgroup v2 cpu.max
 * files of the cgroup that self_cgroup's "0::PATH" line names (under root)
 * and of its parents; 0 when none sets one ("max", absent, unreadable).
 * mdpm__cpu_count asks for "/proc/self/cgroup" under "/sys/fs/cgroup";
 * Linux only (tests/test_threads.c gives a tree of its own). */
unsigned mdpm__cgroup_cpus(const char *self_cgroup, const char *root);
/* MDPM_THREADS: 0 when unset or empty, 1 with *n set when it is a count in
 * 1..MDPM__THREADS_MAX (decimal digits only), -1 when it is anything else
 * (the library then ignores it; the mdpm command and Python refuse it). */
#define MDPM__THREADS_MAX 256
int mdpm__threads_env(unsigned *n);

/* n * size with overflow check; 0 on overflow (callers treat as NOMEM). */
size_t mdpm__mul(size_t n, size_t size);

/*
 * Arena: a chain of chunks from the context allocator, released at once.
 * Allocations are 16-byte aligned and zero-filled (but _raw's).
 */
typedef struct mdpm_arena_chunk mdpm_arena_chunk;
typedef struct mdpm_arena {
    mdpm_ctx *ctx;
    mdpm_arena_chunk *head;
    size_t chunk_size;
} mdpm_arena;

void mdpm__arena_init(mdpm_arena *a, mdpm_ctx *ctx);
void *mdpm__arena_alloc(mdpm_arena *a, size_t size);
void *mdpm__arena_array(mdpm_arena *a, size_t n, size_t size); /* overflow-checked */
/* Not zero-filled: for the compiler's set-up, which zeroes its large arrays
 * in slices between progress reports (mdpm__setup_array(), solver.h). */
void *mdpm__arena_array_raw(mdpm_arena *a, size_t n, size_t size);
char *mdpm__arena_strndup(mdpm_arena *a, const char *s, size_t len);
void mdpm__arena_release(mdpm_arena *a);

/* Diagnostics. */
void mdpm__diag_clear(mdpm_ctx *ctx);
void mdpm__diag(mdpm_ctx *ctx, const char *file, unsigned line, unsigned col, const char *fmt,
                ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 6)))
#endif
    ;

/* The learner's kernel on the host, exp(-d / sigma) in double: one
 * expression for the query strategies, the learner's choice and the
 * experiments' classifier (the runtime's, in mdpm_real, is
 * mdpm_rt_kernel()). */
static inline double mdpm__kernel(double d, double sigma) { return exp(-d / sigma); }

/* Monotonic seconds. */
double mdpm__now(void);

/* The compiler's set-up reporter (solver.h): long loops before iteration 1
 * tell it of `units` of work done (about a nanosecond each); every
 * SETUP_TICK of them it reports progress, and MDPM_ERR_INTERRUPTED when
 * the callback cancels.  r NULL (a call from outside a compile): nothing. */
struct mdpm_report;
int mdpm__report_work(struct mdpm_report *r, uint64_t units);

/* mdpm_ground_compute() for the compiler's set-up: the hop search reports
 * to r (NULL: nobody) and stops with MDPM_ERR_INTERRUPTED when it cancels. */
int mdpm__ground_compute(mdpm_ctx *ctx, const mdpm_model *m, int kind, double *d0, struct mdpm_report *r);


#endif

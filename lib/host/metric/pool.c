/* SPDX-License-Identifier: MIT */
/*
 * pool.c -- the worker threads and the progress reporter that every solver
 * of the compiler shares (solver.h): mdpm__pool_*, mdpm__report().
 *
 * What a pass does on each thread, and how its work is split, is the
 * wing's: value iteration hands out state rows (pass.c), policy iteration
 * the rows of its jobs (pi_jobs.c).  Their results never depend on which
 * thread ran what.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include <string.h>

#include "metric/solver.h"

#if MDPM_HAVE_THREADS
/* pass_gen and running are read outside the lock while spinning, so every
 * access is atomic where the compiler has the builtins; elsewhere nobody
 * spins and the lock alone orders them. */
#if defined(__GNUC__)
#define MDPM_SPIN 1
#define LOAD(v) __atomic_load_n(&(v), __ATOMIC_ACQUIRE)
#define STORE(v, x) __atomic_store_n(&(v), (x), __ATOMIC_RELEASE)
#else
#define MDPM_SPIN 0
#define LOAD(v) (v)
#define STORE(v, x) ((v) = (x))
#endif

/* Spin (MDPM_SPIN) for up to POOL_SPIN seconds until *v != old (want_zero: until *v ==
 * 0); 1 if it happened.  Passes follow each other within microseconds, and
 * waking a sleeping thread takes tens of them: on the clusters (89 passes
 * of 0.1 ms) 2 threads ran slower than 1 until waiters spun first. */
static int pool_spin_until(const unsigned *v, unsigned old, int want_zero)
{
#if MDPM_SPIN
    double t0 = 0;
    for (unsigned k = 1;; k++) {
        unsigned now = LOAD(*v);
        if (want_zero ? now == 0 : now != old)
            return 1;
        if (k % 256 == 0) {
            double t = mdpm__now();
            if (t0 == 0)
                t0 = t;
            else if (t - t0 > POOL_SPIN)
                return 0;
        }
    }
#else
    (void)v, (void)old, (void)want_zero;
    return 0;
#endif
}

/* Workers live for the whole compile and wait for each pass: starting them
 * per pass cost more than a late iteration's work on small models
 * (clusters, 89 passes of ~0.3 ms: 2 threads ran 2x slower than 1; with
 * workers that wait, 1.3x faster). */
static void *pool_thread(void *arg)
{
    mdpm_pool_slot *s = arg;
    mdpm_pool *p = s->pool;
    unsigned seen = 0;
    for (;;) {
        if (p->spin)
            pool_spin_until(&p->pass_gen, seen, 0);
        pthread_mutex_lock(&p->mu);
        while (!p->quit && LOAD(p->pass_gen) == seen)
            pthread_cond_wait(&p->go, &p->mu);
        int quit = p->quit;
        seen = LOAD(p->pass_gen);
        pthread_mutex_unlock(&p->mu);
        if (quit)
            break;
        p->run(p->ud, s->t);
        pthread_mutex_lock(&p->mu);
        unsigned left = LOAD(p->running) - 1;
        STORE(p->running, left);
        if (left == 0)
            pthread_cond_signal(&p->idle);
        pthread_mutex_unlock(&p->mu);
    }
    if (p->exit)
        p->exit(p->ud, s->t);
    return NULL;
}
#endif

void mdpm__pool_init(mdpm_pool *p, unsigned threads, mdpm_pool_slot *slot)
{
    memset(p, 0, sizeof *p);
    p->threads = threads;
    p->slot = slot;
    for (unsigned t = 0; slot && t < threads; t++)
        slot[t].pool = p, slot[t].t = t;
#if MDPM_HAVE_THREADS
    if (threads > 1) {
        p->spin = threads <= mdpm__default_threads();
        pthread_mutex_init(&p->mu, NULL);
        pthread_cond_init(&p->go, NULL);
        pthread_cond_init(&p->idle, NULL);
        p->inited = 1;
    }
#endif
}

void mdpm__pool_bind(mdpm_pool *p, void (*run)(void *, unsigned), void (*exit)(void *, unsigned),
                     void *ud)
{
    p->run = run;
    p->exit = exit;
    p->ud = ud;
}

void mdpm__pool_begin(mdpm_pool *p)
{
#if MDPM_HAVE_THREADS
    if (p->threads < 2)
        return;
    if (p->started == 0)
        for (p->started = 1; p->started < p->threads; p->started++)
            if (pthread_create(&p->slot[p->started].th, NULL, pool_thread, &p->slot[p->started]) != 0)
                break; /* fewer threads is slower, not wrong */
    pthread_mutex_lock(&p->mu);
    STORE(p->running, p->started - 1);
    STORE(p->pass_gen, p->pass_gen + 1);
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
#else
    (void)p;
#endif
}

void mdpm__pool_wait(mdpm_pool *p)
{
#if MDPM_HAVE_THREADS
    if (p->threads < 2)
        return;
    if (p->spin)
        pool_spin_until(&p->running, 0, 1);
    pthread_mutex_lock(&p->mu);
    while (LOAD(p->running) > 0)
        pthread_cond_wait(&p->idle, &p->mu);
    pthread_mutex_unlock(&p->mu);
#else
    (void)p;
#endif
}

unsigned mdpm__pool_started(const mdpm_pool *p)
{
#if MDPM_HAVE_THREADS
    return p->started > 1 ? p->started : 1;
#else
    (void)p;
    return 1;
#endif
}

void mdpm__pool_stop(mdpm_pool *p)
{
#if MDPM_HAVE_THREADS
    if (p->threads > 1 && p->started > 1) {
        pthread_mutex_lock(&p->mu);
        p->quit = 1;
        pthread_cond_broadcast(&p->go);
        pthread_mutex_unlock(&p->mu);
        for (unsigned t = 1; t < p->started; t++)
            pthread_join(p->slot[t].th, NULL);
        p->started = 1;
    }
#else
    (void)p;
#endif
}

void mdpm__pool_fini(mdpm_pool *p)
{
    mdpm__pool_stop(p);
#if MDPM_HAVE_THREADS
    if (p->inited) {
        pthread_mutex_destroy(&p->mu);
        pthread_cond_destroy(&p->go);
        pthread_cond_destroy(&p->idle);
        p->inited = 0;
    }
#endif
}

int mdpm__report(mdpm_report *r, int force)
{
    if (!r->o->progress)
        return MDPM_OK;
    double now = mdpm__now();
    if (!force && now - r->last < r->o->progress_interval)
        return MDPM_OK;
    r->last = now;
    r->prog.elapsed = now - r->t0;
    if (r->prog.setup)
        r->prog.setup_seconds = r->prog.elapsed;
    r->prog.remaining = -1;
    if (r->fill)
        r->fill(r->ud, &r->prog);
    return r->o->progress(r->o->progress_ud, &r->prog) ? MDPM_ERR_INTERRUPTED : MDPM_OK;
}

void mdpm__report_setup_end(mdpm_report *r)
{
    r->prog.setup = 0;
    r->prog.setup_seconds = mdpm__now() - r->t0;
}

int mdpm__report_work(struct mdpm_report *r, uint64_t units)
{
    if (!r || (r->work += units) < SETUP_TICK)
        return MDPM_OK;
    r->work = 0;
    return mdpm__report(r, 0);
}

/* Slices of about a tick (SETUP_TICK bytes). */
void *mdpm__setup_array(mdpm_report *r, mdpm_arena *a, size_t n, size_t size, int *rc)
{
    if (*rc)
        return NULL;
    unsigned char *p = mdpm__arena_array_raw(a, n, size);
    if (!p) {
        *rc = MDPM_ERR_NOMEM;
        return NULL;
    }
    size_t bytes = n * size; /* the arena checked the product */
    for (size_t at = 0; at < bytes; at += SETUP_TICK) {
        size_t k = bytes - at < SETUP_TICK ? bytes - at : (size_t)SETUP_TICK;
        memset(p + at, 0, k);
        if ((*rc = mdpm__report_work(r, k)))
            return NULL;
    }
    return p;
}

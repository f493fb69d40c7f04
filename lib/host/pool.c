/* SPDX-License-Identifier: MIT */
/*
 * pool.c -- passes over the work units, on the caller's thread and the
 * worker threads: pool_*.
 *
 * Work is split into chunks handed out under a mutex, so threads balance
 * themselves.  Every result is a pure function of its own LP (and, on the
 * fast path, of that LP's own stored basis), and the sup-norm change is a
 * max, so the output is bit-identical for every thread count.
 */
#include "compile_int.h"

static void pool_lock(compiler *c)
{
#if MDPM_HAVE_THREADS
    if (c->threads > 1)
        pthread_mutex_lock(&c->pool.mu);
#else
    (void)c;
#endif
}

static void pool_unlock(compiler *c)
{
#if MDPM_HAVE_THREADS
    if (c->threads > 1)
        pthread_mutex_unlock(&c->pool.mu);
#else
    (void)c;
#endif
}

/* Throttled progress callback; returns MDPM_ERR_INTERRUPTED on cancel.
 * Called from the main thread only. */
MDPM_CF int pool_report(compiler *c, int force)
{
    if (!c->o->progress)
        return MDPM_OK;
    double now = mdpm__now();
    if (!force && now - c->pool.last_report < c->o->progress_interval)
        return MDPM_OK;
    c->pool.last_report = now;
    pool_lock(c);
    c->prog.pairs_done = c->pool.done;
    c->prog.lps_solved = c->prog.lps_skipped = 0;
    for (unsigned t = 0; t < c->threads; t++) {
        c->prog.lps_solved += c->w[t].pub_solved;
        c->prog.lps_skipped += c->w[t].pub_skipped;
    }
    pool_unlock(c);
    c->prog.elapsed = now - c->t0;
    c->prog.remaining = -1;
    if (c->iter_count > 0) {
        double per_iter = c->iter_time / c->iter_count;
        double left_iters = 1.0; /* the final pass */
        if (!c->prog.final_pass && c->prog.change > c->prog.threshold && c->prog.change > 0) {
            double rate = c->rate > 0 && c->rate < 1 ? c->rate : c->gamma;
            if (rate > 0 && rate < 1)
                left_iters += ceil(log(c->prog.threshold / c->prog.change) / log(rate));
            else
                left_iters += c->o->max_iter - c->iter_count;
            if (left_iters > (double)c->o->max_iter - c->iter_count + 1)
                left_iters = (double)c->o->max_iter - c->iter_count + 1;
        }
        double frac = c->prog.pairs_total ? (double)c->prog.pairs_done / c->prog.pairs_total : 0;
        c->prog.remaining = per_iter * (left_iters - frac);
        if (c->prog.remaining < 0)
            c->prog.remaining = 0;
    }
    return c->o->progress(c->o->progress_ud, &c->prog) ? MDPM_ERR_INTERRUPTED : MDPM_OK;
}

/* Hand out the next chunk [*lo, *hi) of work units; 0 when done or stopped. */
static int pool_grab(compiler *c, worker *w, uint64_t chunk, uint64_t finished, uint64_t *lo, uint64_t *hi)
{
    pool_lock(c);
    c->pool.done += finished;
    w->pub_solved = w->solved; /* for pool_report(), which reads them under the lock */
    w->pub_skipped = w->skipped;
    int more = !c->pool.stop && c->pool.next < c->pool.total;
    if (more) {
        *lo = c->pool.next;
        *hi = c->pool.next + chunk < c->pool.total ? c->pool.next + chunk : c->pool.total;
        c->pool.next = *hi;
    }
    pool_unlock(c);
    return more;
}

/* Iteration unit u: state x's row (all y > x), written to the upper
 * triangle of dn only (the caller mirrors it: two threads on neighbouring
 * rows would share the cache lines of the lower one).  Final-pass unit: pair
 * i's row (all j > i).  Rows keep each chunk's memory writes together. */
static void pool_unit(compiler *c, worker *w, uint64_t u)
{
    uint32_t n = c->n, na = c->na;
    if (!c->final_pass && c->term.klast && c->iter <= c->cum_cap) {
        anc_row(c, w, (uint32_t)u, c->pool.store_done);
    } else if (!c->final_pass) {
        uint32_t x = (uint32_t)u;
        for (uint32_t y = x + 1; y < n; y++) {
            for (uint32_t a = 0; a < na; a++)
                for (uint32_t b = 0; b < na; b++)
                    if (term_delta(c, w, x * na + a, y * na + b, SIZE_MAX, c->d, &w->dbuf[a * na + b]))
                        return;
            /* Hausdorff distance between {x}xA and {y}xA under delta. */
            double h = 0.0;
            for (uint32_t a = 0; a < na; a++) {
                double mn = INFINITY;
                for (uint32_t b = 0; b < na; b++)
                    mn = dmin(mn, w->dbuf[a * na + b]);
                h = dmax(h, mn);
            }
            for (uint32_t b = 0; b < na; b++) {
                double mn = INFINITY;
                for (uint32_t a = 0; a < na; a++)
                    mn = dmin(mn, w->dbuf[a * na + b]);
                h = dmax(h, mn);
            }
            c->dn[(size_t)x * n + y] = h;
            w->change = dmax(w->change, fabs(h - c->d[(size_t)x * n + y]));
        }
    } else {
        uint32_t i = (uint32_t)u, N = c->N;
        double *row = c->D + (i + 1 < N ? lp_at(c, i, i + 1) : 0);
        for (uint32_t j = i + 1; j < N; j++)
            if (term_delta(c, w, i, j, lp_at(c, i, j), c->d, &row[j - i - 1]))
                return;
    }
}

static uint64_t pool_unit_weight(const compiler *c, uint64_t u)
{
    return c->final_pass ? c->N - 1 - u : c->n - 1 - u;
}

static void pool_work(compiler *c, worker *w, int main_thread)
{
    uint64_t lo, hi, finished = 0;
    while (pool_grab(c, w, 1, finished, &lo, &hi)) {
        finished = 0;
        for (uint64_t u = c->pool.unit0 + lo; u < c->pool.unit0 + hi; u++) {
            pool_unit(c, w, u);
            if (w->rc) {
                pool_lock(c);
                c->pool.stop = 1;
                pool_unlock(c);
                return;
            }
            finished += pool_unit_weight(c, u);
        }
        if (main_thread && pool_report(c, 0)) {
            pool_lock(c);
            c->pool.stop = 1;
            c->pool.done += finished;
            pool_unlock(c);
            w->rc = MDPM_ERR_INTERRUPTED;
            return;
        }
    }
}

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
    worker *w = arg;
    compiler *c = w->c;
    unsigned seen = 0;
    for (;;) {
        if (c->pool.spin)
            pool_spin_until(&c->pool.pass_gen, seen, 0);
        pthread_mutex_lock(&c->pool.mu);
        while (!c->pool.quit && LOAD(c->pool.pass_gen) == seen)
            pthread_cond_wait(&c->pool.go, &c->pool.mu);
        int quit = c->pool.quit;
        seen = LOAD(c->pool.pass_gen);
        pthread_mutex_unlock(&c->pool.mu);
        if (quit)
            break;
        pool_work(c, w, 0);
        pthread_mutex_lock(&c->pool.mu);
        unsigned left = LOAD(c->pool.running) - 1;
        STORE(c->pool.running, left);
        if (left == 0)
            pthread_cond_signal(&c->pool.idle);
        pthread_mutex_unlock(&c->pool.mu);
    }
    /* GLPK objects live in this thread's environment: release them here
     * (the scratch arrays are context memory, freed by the main thread). */
    mdpm__lp_release_glpk(&w->lp);
    mdpm__lp_thread_done();
    return NULL;
}

static void pool_stop(compiler *c)
{
    pthread_mutex_lock(&c->pool.mu);
    c->pool.quit = 1;
    pthread_cond_broadcast(&c->pool.go);
    pthread_mutex_unlock(&c->pool.mu);
    for (unsigned t = 1; t < c->pool.started; t++)
        pthread_join(c->w[t].th, NULL);
    c->pool.started = 1;
}
#endif

/* Run one pass (an iteration or the final pass) on every worker. */
MDPM_CF int pool_pass(compiler *c)
{
    c->pool.next = 0;
    c->pool.done = 0;
    c->pool.stop = 0;
    /* a part's units: its state rows, or their pairs' rows */
    c->pool.unit0 = c->final_pass ? (uint64_t)c->x0 * c->na : c->x0;
    c->pool.total = (c->final_pass ? (uint64_t)c->na : 1) * (c->x1 - c->x0);
    for (unsigned t = 0; t < c->threads; t++) {
        c->w[t].change = 0;
        c->w[t].rc = 0;
    }
    /* Workers only for passes of POOL_MIN_PASS or more: each pass rewrites
     * d, and a second core must fetch the lines the first one wrote (on the
     * clusters, with 2 threads, each of 89 passes of 0.1 ms took longer than
     * on one, and so did the 0.6 ms final pass).  The estimate is the last
     * iteration's time (single-thread equivalent), or for the first
     * iteration and the final pass the cold pass over every LP.  A pass
     * that builds the store or anchors its unanchored records does so once:
     * its time is not an estimate of the next one (on a slow moment of this
     * machine the clusters' anchoring pass took over 1 ms, and the next
     * passes went to the workers and the row path, at twice the time). */
    double est = c->final_pass || c->iter_count == 0 ? c->term.pass_work : c->pool.last_pass;
    int pool = c->threads > 1 && (!c->fast || est >= POOL_MIN_PASS);
    store_ran st = {0, 0};
    double start = mdpm__now();
    int skip = !pool && c->store.done && !c->final_pass && c->term.klast && c->iter <= c->cum_cap;
    c->pool.store_done = skip ? c->store.done : NULL;
    if (skip)
        st = store_run(c, &c->w[0]);
#if MDPM_HAVE_THREADS
    if (pool) {
        if (c->pool.started == 0)
            for (c->pool.started = 1; c->pool.started < c->threads; c->pool.started++)
                if (pthread_create(&c->w[c->pool.started].th, NULL, pool_thread, &c->w[c->pool.started]) != 0)
                    break; /* fewer threads is slower, not wrong */
        pthread_mutex_lock(&c->pool.mu);
        STORE(c->pool.running, c->pool.started - 1);
        STORE(c->pool.pass_gen, c->pool.pass_gen + 1);
        pthread_cond_broadcast(&c->pool.go);
        pthread_mutex_unlock(&c->pool.mu);
    }
#endif
    if (!st.all)
        pool_work(c, &c->w[0], 1);
    else if (pool_report(c, 0))
        c->w[0].rc = MDPM_ERR_INTERRUPTED;
#if MDPM_HAVE_THREADS
    if (pool) {
        if (c->pool.spin)
            pool_spin_until(&c->pool.running, 0, 1);
        pthread_mutex_lock(&c->pool.mu);
        while (LOAD(c->pool.running) > 0)
            pthread_cond_wait(&c->pool.idle, &c->pool.mu);
        pthread_mutex_unlock(&c->pool.mu);
    }
#endif
    if (!c->final_pass && !st.once) {
        double took = mdpm__now() - start;
#if MDPM_HAVE_THREADS
        if (pool)
            took *= c->pool.started;
#endif
        c->pool.last_pass = took;
    }
    (void)pool;
    for (unsigned t = 0; t < c->threads; t++) {
        worker *w = &c->w[t];
        if (w->rc && w->rc != MDPM_ERR_INTERRUPTED) {
            const mdpm_model *m = c->m;
            uint32_t x = w->err_i / c->na, a = w->err_i % c->na, y = w->err_j / c->na,
                     b = w->err_j % c->na;
            char sx[32], sy[32], sa[32], sb[32];
#define NAME_OF(buf, names, k) (names ? names[k] : (snprintf(buf, sizeof buf, "%u", (unsigned)(k)), buf))
            mdpm__diag(c->ctx, "", 0, 0,
                       "Kantorovich LP for (%s,%s)-(%s,%s) failed: %s (GLPK rc %d, status %d)",
                       NAME_OF(sx, m->state_names, x), NAME_OF(sa, m->action_names, a),
                       NAME_OF(sy, m->state_names, y), NAME_OF(sb, m->action_names, b),
                       mdpm_strerror(w->rc), w->lp.last_glpk_rc, w->lp.last_status);
#undef NAME_OF
            return w->rc;
        }
    }
    for (unsigned t = 0; t < c->threads; t++)
        if (c->w[t].rc)
            return c->w[t].rc;
    return MDPM_OK;
}

/* The lock and conditions of a compile with threads (workers start with
 * the first pass that wants them). */
MDPM_CF void pool_start(compiler *c)
{
#if MDPM_HAVE_THREADS
    c->pool.spin = c->threads <= mdpm__default_threads();
    if (c->threads > 1) {
        pthread_mutex_init(&c->pool.mu, NULL);
        pthread_cond_init(&c->pool.go, NULL);
        pthread_cond_init(&c->pool.idle, NULL);
        c->pool.inited = 1;
    }
#else
    (void)c;
#endif
}

/* Stop the workers (their GLPK parts go with them) and free the lock. */
MDPM_CF void pool_end(compiler *c)
{
#if MDPM_HAVE_THREADS
    if (c->threads > 1 && c->pool.started > 1)
        pool_stop(c);
    if (c->pool.inited) {
        pthread_mutex_destroy(&c->pool.mu);
        pthread_cond_destroy(&c->pool.go);
        pthread_cond_destroy(&c->pool.idle);
        c->pool.inited = 0;
    }
#else
    (void)c;
#endif
}

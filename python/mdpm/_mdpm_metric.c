/* SPDX-License-Identifier: MIT */
/*
 * _mdpm_metric.c -- the extension's MetricFile type: a validated metric
 * file, its header, names and distances, and learning from demonstrations
 * (classify, sigma_auto, query) through the runtime (pymetric_*; the
 * module's conventions: _mdpm.c).
 */
#include "_mdpm_int.h"
#include "_mdpm_metric_obj.h"

/* ------------------------------------------------------------- MetricFile */


static void Metric_dealloc(MetricObject *self)
{
    Py_XDECREF(self->bytes);
    free(self->work);
    if (self->lock)
        PyThread_free_lock(self->lock);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Open either store (mdpm_metric_open(), as `mdpm` does): a states-store
 * file gets its workspace in *work (malloc, freed with the MetricFile). */
static int open_view(mdpm_rt_metric *v, const uint8_t *buf, size_t len, void **work)
{
    return mdpm_metric_open(v, buf, len, work);
}

/* MetricFile(data: bytes, name: str): validate the file once. */
static int Metric_init(MetricObject *self, PyObject *args, PyObject *kw)
{
    PyObject *b;
    const char *name = "";
    static char *kwlist[] = {"data", "name", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kw, "S|s", kwlist, &b, &name))
        return -1;
    if (self->bytes) {
        /* users may hold the view (and its workspace) without the GIL */
        PyErr_SetString(PyExc_TypeError, "MetricFile is already initialized");
        return -1;
    }
    int rc = open_view(&self->v, (const uint8_t *)PyBytes_AS_STRING(b), (size_t)PyBytes_GET_SIZE(b),
                       &self->work);
    if (!rc && self->work && !(self->lock = PyThread_allocate_lock()))
        rc = MDPM_ERR_NOMEM;
    if (rc == MDPM_ERR_NOMEM) {
        free(self->work);
        self->work = NULL;
        PyErr_NoMemory();
        return -1;
    }
    if (rc) {
        PyObject *e = name[0] ? PyUnicode_FromFormat("%s: %s", name, mdpm_strerror(rc))
                              : PyUnicode_FromString(mdpm_strerror(rc));
        PyObject *ex = e ? PyObject_CallOneArg(pyext_Error, e) : NULL;
        if (ex) {
            pyext_set_attr(ex, "code", PyLong_FromLong(rc));
            pyext_set_attr(ex, "message", PyUnicode_FromString(mdpm_strerror(rc)));
            PyErr_SetObject(pyext_Error, ex);
            Py_DECREF(ex);
        }
        Py_XDECREF(e);
        return -1;
    }
    Py_INCREF(b);
    Py_XSETREF(self->bytes, b);
    return 0;
}

/* Offset of a section's values in the file, or -1 when it has none. */
static Py_ssize_t offset_of(const MetricObject *self, const uint8_t *p)
{
    return p ? (Py_ssize_t)(p - self->v.base) : -1;
}

/* A states store's parameters (formats/mdpm-metric.md), as `mdpm inspect`
 * shows them; None for a pairs store. */
static PyObject *store_info(const MetricObject *self, const mdpm_file_params *fp)
{
    const mdpm_rt_metric *v = &self->v;
    if (!v->states || !fp->states)
        Py_RETURN_NONE;
    uint32_t k = mdpm_rt_max_support(v);
    return Py_BuildValue("{s:I,s:K,s:n,s:d,s:d}", "max_support", k, "successors",
                         (unsigned long long)fp->successors, "workspace_bytes",
                         (Py_ssize_t)MDPM_RT_STATES_WORKSPACE(k), "prob_tv", fp->prob_tv, "d_error", fp->d_error);
}

static PyObject *Metric_header(MetricObject *self, PyObject *Py_UNUSED(ignored))
{
    if (closed(self))
        return NULL;
    const mdpm_rt_metric *v = &self->v;
    mdpm_file_params fp;
    mdpm_file_params_get(v, &fp);
    PyObject *si = store_info(self, &fp);
    if (!si)
        return NULL;
    return Py_BuildValue(
        "{s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:d,s:d,s:d,s:d,s:d,s:d,s:d,s:d,s:K,s:n,s:n,s:N}", "n_states",
        v->n_states, "n_actions", v->n_actions, "precision", v->precision, "flags", v->flags,
        "iterations", v->iterations, "ground_kind", v->ground_kind, "bytes", v->size, "state_scale",
        (double)v->state_scale, "pair_scale", (double)v->pair_scale, "gamma",
        fp.gamma, "ground_weight", fp.ground_weight, "reward_weight", fp.reward_weight, "tol", fp.tol,
        "last_change", fp.last_change, "bound", fp.bound, "model_hash", (unsigned long long)fp.model_hash,
        "state_values_offset", offset_of(self, v->state_values), "pair_values_offset",
        v->states ? (Py_ssize_t)-1 : offset_of(self, v->pair_values), "states_store", si);
}

/* One name list walked in place (the runtime's names, NUL-separated). */
static PyObject *walk_names(const char *p, uint32_t count)
{
    if (!p)
        Py_RETURN_NONE;
    PyObject *l = PyList_New(count);
    for (uint32_t i = 0; l && i < count; i++) {
        size_t k = strlen(p);
        PyObject *s = PyUnicode_DecodeUTF8(p, (Py_ssize_t)k, "backslashreplace");
        if (!s) {
            Py_DECREF(l);
            return NULL;
        }
        PyList_SET_ITEM(l, i, s);
        p += k + 1;
    }
    return l;
}

static PyObject *Metric_names(MetricObject *self, PyObject *Py_UNUSED(ignored))
{
    if (closed(self))
        return NULL;
    PyObject *s = walk_names(self->v.state_names, self->v.n_states);
    PyObject *a = s ? walk_names(self->v.action_names, self->v.n_actions) : NULL;
    PyObject *r = a ? PyTuple_Pack(2, s, a) : NULL;
    Py_XDECREF(s);
    Py_XDECREF(a);
    return r;
}

/* The square matrix of d* (pairs = 0) or D (pairs = 1), decoded once by the
 * runtime's accessors, as bytes of float64. */
static PyObject *decode(MetricObject *self, int pairs)
{
    if (closed(self))
        return NULL;
    const mdpm_rt_metric *v = &self->v;
    size_t k = pairs ? v->n_pairs : v->n_states;
    PyObject *out = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(k * k * sizeof(double)));
    if (!out)
        return NULL;
    double *d = (double *)PyBytes_AS_STRING(out);
    int stopped = 0;
    pyext_poll pl = {0}; /* Ctrl-C between rows: a states store solves an LP per entry */
    Py_BEGIN_ALLOW_THREADS
    view_acquire(self);
    for (uint32_t i = 0; i < k && !(stopped = pyext_poll_signals(&pl, &_save)); i++) {
        d[(size_t)i * k + i] = 0;
        for (uint32_t j = i + 1; j < k; j++) {
            double x = pairs ? (double)mdpm_rt_pair_dist(v, i, j) : (double)mdpm_rt_state_dist(v, i, j);
            d[(size_t)i * k + j] = d[(size_t)j * k + i] = x;
        }
    }
    view_release(self);
    Py_END_ALLOW_THREADS
    if (stopped)
        Py_CLEAR(out);
    return out;
}

static PyObject *Metric_states(MetricObject *self, PyObject *Py_UNUSED(ignored)) { return decode(self, 0); }
static PyObject *Metric_pairs(MetricObject *self, PyObject *Py_UNUSED(ignored)) { return decode(self, 1); }

/* A demonstration from a buffer of k (state, action) int64 pairs, into
 * storage from ctx.  Raises and returns -1 on a bad entry. */
static int demo_in(mdpm_ctx *ctx, const mdpm_rt_metric *v, PyObject *obj, mdpm_rt_demo *d)
{
    Py_buffer b;
    if (PyObject_GetBuffer(obj, &b, PyBUF_SIMPLE))
        return -1;
    int ret = -1;
    if (b.len % (2 * (Py_ssize_t)sizeof(int64_t))) {
        PyErr_SetString(PyExc_ValueError, "demonstration buffer is not (k, 2) int64");
    } else if (mdpm_demo_alloc(ctx, v, d)) {
        pyext_raise_rc(ctx, MDPM_ERR_NOMEM, 0);
    } else {
        const int64_t *p = b.buf;
        size_t k = (size_t)b.len / (2 * sizeof *p), i;
        for (i = 0; i < k; i++) {
            int64_t x = p[2 * i], a = p[2 * i + 1];
            if (x < 0 || x >= v->n_states || a < 0 || a >= v->n_actions) {
                PyErr_Format(PyExc_ValueError,
                             "demonstration entry %zu: (%lld, %lld) is out of range (states 0..%u, "
                             "actions 0..%u)",
                             i, (long long)x, (long long)a, v->n_states - 1, v->n_actions - 1);
                break;
            }
            int rc = mdpm_rt_demo_add(d, v, (uint32_t)x, (uint32_t)a);
            if (rc) {
                PyErr_Format(pyext_Error, "demonstration entry %zu: %s", i, mdpm_strerror(rc));
                break;
            }
        }
        ret = i == k ? 0 : -1;
    }
    PyBuffer_Release(&b);
    return ret;
}

/* The learning calls share one shape: (demo, sigma, alpha, ...) with
 * sigma 0 meaning `auto` and sigma < 0 the file's default learner (as
 * `mdpm classify` without --sigma; `auto` when the file has none), alpha < 0
 * the learner's own (1e-3 for the paper's rule).  learn_begin() builds the context and the
 * demonstration and resolves sigma as `mdpm classify` / `mdpm query` do
 * (tools/cmd_learn.c load_learn): auto is mdpm_sigma_choose(), which also
 * answers for an empty demonstration; a given sigma with alpha = 0 and no
 * samples is refused. */
typedef struct {
    mdpm_ctx *ctx;
    mdpm_rt_demo d;
    double sigma;
    mdpm_sigma_choice c; /* when sigma was auto */
    mdpm_rt_learner rl;  /* what classify and query use */
    mdpm_learner_why why; /* with the file's learner (from_file) */
    int from_file;
} learn;

typedef struct query_job query_job;

static void learn_end(learn *l)
{
    if (l->ctx) {
        if (l->from_file)
            mdpm_learner_why_free(l->ctx, &l->why);
        mdpm_demo_release(l->ctx, &l->d);
        mdpm_ctx_free(l->ctx);
    }
}

static int learn_begin(MetricObject *self, PyObject *demo, double sigma, double alpha, learn *l)
{
    memset(l, 0, sizeof *l);
    if (closed(self))
        return -1;
    l->sigma = sigma;
    l->c.loo_ll = NAN;
    if (!(l->ctx = pyext_new_ctx()))
        return -1;
    if (demo_in(l->ctx, &self->v, demo, &l->d))
        return -1;
    if (sigma < 0 && self->v.learner) {
        mdpm_learner_why why;
        int prc;
        Py_BEGIN_ALLOW_THREADS
        view_acquire(self);
        prc = mdpm_learner_pick(l->ctx, &self->v, &l->d, &why);
        view_release(self);
        Py_END_ALLOW_THREADS
        if (prc) {
            pyext_raise_rc(l->ctx, prc, 0);
            return -1;
        }
        if (alpha >= 0 && why.goals) /* a kernel parameter given: the kernel serves */
            mdpm_learner_why_free(l->ctx, &why);
        l->rl = why.l;
        l->why = why;
        l->from_file = 1;
        if (alpha >= 0)
            l->rl.alpha = (mdpm_real)alpha;
        if (!isfinite(alpha) && alpha >= 0) {
            PyErr_Format(PyExc_ValueError, "alpha must be a finite number >= 0, got %g", alpha);
            return -1;
        }
        if (l->rl.alpha == 0 && l->d.total == 0) {
            PyErr_SetString(pyext_Error, "empty demonstration with alpha 0: nothing to classify from");
            return -1;
        }
        l->why.l = l->rl;
        l->sigma = (double)l->rl.sigma;
        return 0;
    }
    if (sigma < 0)
        sigma = 0;
    if (alpha < 0)
        alpha = 1e-3;
    l->rl.member = MDPM_MEMBER_PAIRS;
    l->rl.prior = MDPM_PRIOR_UNIFORM;
    l->rl.alpha = (mdpm_real)alpha;
    if (!(alpha >= 0) || !isfinite(alpha)) {
        PyErr_Format(PyExc_ValueError, "alpha must be a finite number >= 0, got %g", alpha);
        return -1;
    }
    if (sigma > 0) {
        if (alpha == 0 && l->d.total == 0) {
            PyErr_SetString(pyext_Error,
                            "empty demonstration with alpha 0: nothing to classify from");
            return -1;
        }
        l->rl.sigma = (mdpm_real)sigma;
        return 0;
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    view_acquire(self);
    rc = mdpm_sigma_choose(l->ctx, &self->v, &l->d, alpha, &l->c);
    view_release(self);
    Py_END_ALLOW_THREADS
    if (rc) {
        pyext_raise_rc(l->ctx, rc, 0);
        return -1;
    }
    l->sigma = l->c.sigma;
    l->rl.sigma = (mdpm_real)l->sigma;
    return 0;
}

/* classify(demo, sigma, alpha) -> (pi: n*m doubles, action: n int64,
 * variance: n doubles, sigma): Eqs. (5)-(6) at every state; action is the
 * CLI's action column, -1 where two or more actions share the top
 * probability (mdpm_rt_top_count, '?' in `mdpm classify`); variance the
 * summed posterior variance (mdpm_rt_variance) that comes free with nhat. */
static PyObject *Metric_classify(MetricObject *self, PyObject *args)
{
    PyObject *demo;
    double sigma, alpha;
    if (!PyArg_ParseTuple(args, "Odd", &demo, &sigma, &alpha))
        return NULL;
    learn l;
    PyObject *out = NULL;
    if (learn_begin(self, demo, sigma, alpha, &l) == 0) {
        const mdpm_rt_metric *v = &self->v;
        size_t na = v->n_actions, n = v->n_states, N = v->n_pairs;
        double *pi = malloc((N + n) * sizeof *pi), *var = pi ? pi + N : NULL;
        int64_t *best = malloc(n * sizeof *best);
        mdpm_real *nhat = malloc(4 * na * sizeof *nhat);
        int rc = pi && best && nhat ? 0 : MDPM_ERR_NOMEM;
        pyext_poll pl = {0};
        Py_BEGIN_ALLOW_THREADS
        view_acquire(self);
        for (uint32_t x = 0; !rc && x < n; x++) {
            if (pyext_poll_signals(&pl, &_save)) {
                rc = MDPM_ERR_INTERRUPTED;
                break;
            }
            int b = l.from_file ? mdpm_learner_classify(v, &l.d, &l.why, x, nhat, nhat + na)
                                : mdpm_rt_classify_with(v, &l.d, &l.rl, x, nhat, nhat + na);
            if (b < 0) {
                rc = b;
                break;
            }
            /* the CLI's action column */
            best[x] = l.from_file ? mdpm_learner_decision(v, &l.d, &l.why, x, nhat + na, nhat + 2 * na)
                                  : mdpm_decision(v, x, nhat + na);
            var[x] = (double)mdpm_rt_variance(nhat, v->n_actions);
            for (size_t a = 0; a < na; a++)
                pi[x * na + a] = (double)nhat[na + a];
        }
        view_release(self);
        Py_END_ALLOW_THREADS
        if (rc == MDPM_ERR_NOMEM)
            PyErr_NoMemory();
        else if (rc == MDPM_ERR_INTERRUPTED)
            ; /* the signal handler's exception is set */
        else if (rc)
            PyErr_Format(pyext_Error, "classify: %s", mdpm_strerror(rc));
        else
            out = Py_BuildValue("(Ny#Nd)", pyext_doubles(pi, N), (const char *)best,
                                (Py_ssize_t)(n * sizeof *best), pyext_doubles(var, n), l.sigma);
        free(pi);
        free(best);
        free(nhat);
    }
    learn_end(&l);
    return out;
}

/* sigma_auto(demo, alpha) -> dict: the mdpm_sigma_choice of `--sigma auto` */
static PyObject *Metric_sigma_auto(MetricObject *self, PyObject *args)
{
    PyObject *demo;
    double alpha;
    if (!PyArg_ParseTuple(args, "Od", &demo, &alpha))
        return NULL;
    learn l;
    PyObject *out = NULL;
    if (learn_begin(self, demo, 0, alpha, &l) == 0)
        out = Py_BuildValue("{s:d,s:d,s:d,s:d,s:O,s:I}", "sigma", l.c.sigma, "loo_sigma", l.c.loo_sigma,
                            "loo_loglik", l.c.loo_ll, "floor", l.c.floor, "floored",
                            l.c.floored ? Py_True : Py_False, "halved", l.c.halved);
    learn_end(&l);
    return out;
}

/* ------------------------------------------- interruptible query (issue 25)
 *
 * The library's query loops (eer is O((n m)^2) kernels) have no cancel
 * hook, so a query runs on a thread of its own while the caller waits
 * without the GIL, taking it back every 50 ms for Python's signal
 * handlers.  Ctrl-C then raises KeyboardInterrupt at once; the abandoned
 * query finishes in the background (it cannot be stopped from outside)
 * and the last of the two to let go of the job frees it.  The job owns the
 * learn state, the result arrays and a reference to the MetricObject. */
struct query_job {
    MetricObject *self;
    learn l;
    int strategy;
    uint64_t seed;
    uint32_t k, *xs;
    double *sc;
    int got;
    PyThread_type_lock done; /* held until the worker has its answer */
    int refs;                /* the caller's and the worker's */
};

static int query_compute(query_job *j)
{
    MetricObject *self = j->self;
    learn *l = &j->l;
    view_acquire(self);
    /* the default strategy with the goal member, as `mdpm query` */
    int got = l->from_file && l->why.goals && j->strategy == MDPM_QUERY_EER
                  ? (j->k ? mdpm_query_top_goals(&self->v, &l->d, &l->why, j->k, j->xs, j->sc) : 0)
                  : mdpm_query_top_with(l->ctx, &self->v, &l->d, j->strategy, &l->rl, j->seed, j->k, j->xs,
                                        j->sc);
    view_release(self);
    return got;
}

/* Let go of a job (NULL: none); the last one frees it.  Either thread. */
static void query_job_drop(query_job *j)
{
    if (!j || __atomic_sub_fetch(&j->refs, 1, __ATOMIC_ACQ_REL))
        return;
    PyGILState_STATE g = PyGILState_Ensure();
    Py_DECREF(j->self);
    PyGILState_Release(g);
    learn_end(&j->l);
    free(j->xs);
    free(j->sc);
    PyThread_free_lock(j->done);
    free(j);
}

static void query_worker(void *arg)
{
    query_job *j = arg;
    j->got = query_compute(j);
    PyThread_release_lock(j->done);
    query_job_drop(j);
}

/* The query of Metric_query: its answer (>= 0 states, or an MDPM_ERR_*;
 * MDPM_ERR_INTERRUPTED with the exception set).  With a worker started,
 * *l, *xs and *sc move into *job (l zeroed, the arrays NULL; read the
 * answer from (*job)->xs, ->sc, ->l and query_job_drop() it). */
static int query_run(MetricObject *self, learn *l, int strategy, uint64_t seed, uint32_t k, uint32_t **xs,
                     double **sc, query_job **job)
{
    query_job *j = calloc(1, sizeof *j);
    if (j && !(j->done = PyThread_allocate_lock())) {
        free(j);
        j = NULL;
    }
    if (!j)
        return MDPM_ERR_NOMEM;
    Py_INCREF(self);
    *j = (query_job){self, *l, strategy, seed, k, *xs, *sc, 0, j->done, 2};
    PyThread_acquire_lock(j->done, WAIT_LOCK);
    if (PyThread_start_new_thread(query_worker, j) == PYTHREAD_INVALID_THREAD_ID) {
        /* no thread: run here, uninterruptible as before */
        j->refs = 1;
        Py_BEGIN_ALLOW_THREADS
        j->got = query_compute(j);
        Py_END_ALLOW_THREADS
    } else {
        int stop = 0;
        pyext_poll pl = {0};
        Py_BEGIN_ALLOW_THREADS
        while (PyThread_acquire_lock_timed(j->done, 20000, 0) != PY_LOCK_ACQUIRED)
            if ((stop = pyext_poll_signals(&pl, &_save)))
                break;
        Py_END_ALLOW_THREADS
        if (stop) { /* the worker still owns got, xs and sc */
            memset(l, 0, sizeof *l);
            *xs = NULL;
            *sc = NULL;
            *job = j;
            return MDPM_ERR_INTERRUPTED;
        }
    }
    memset(l, 0, sizeof *l);
    *xs = NULL;
    *sc = NULL;
    *job = j;
    return j->got;
}

/* query(demo, strategy, sigma, alpha, seed, k) -> (list of (state, score),
 * sigma): mdpm_query_top, best first; fewer than k when fewer states are
 * eligible (the runtime strategy names one). */
static PyObject *Metric_query(MetricObject *self, PyObject *args)
{
    PyObject *demo;
    int strategy;
    double sigma, alpha;
    unsigned long long seed;
    unsigned k;
    if (!PyArg_ParseTuple(args, "OiddKI", &demo, &strategy, &sigma, &alpha, &seed, &k))
        return NULL;
    learn l;
    PyObject *out = NULL;
    if (learn_begin(self, demo, sigma, alpha, &l) == 0) {
        if (k > self->v.n_states)
            k = self->v.n_states;
        uint32_t *xs = malloc((k ? k : 1) * sizeof *xs);
        double *sc = malloc((k ? k : 1) * sizeof *sc);
        int got = MDPM_ERR_NOMEM;
        query_job *job = NULL;
        if (xs && sc)
            got = query_run(self, &l, strategy, seed, k, &xs, &sc, &job);
        PyObject *list = got >= 0 ? PyList_New(got) : NULL;
        for (int i = 0; list && i < got; i++) {
            PyObject *t = Py_BuildValue("(Id)", job->xs[i], job->sc[i]);
            if (!t)
                Py_CLEAR(list);
            else
                PyList_SET_ITEM(list, i, t);
        }
        if (got == MDPM_ERR_NOMEM)
            PyErr_NoMemory();
        else if (got == MDPM_ERR_INTERRUPTED)
            ; /* the signal handler's exception is set */
        else if (got < 0)
            PyErr_Format(pyext_Error, "query: %s", mdpm_strerror(got));
        else if (list)
            out = Py_BuildValue("(Nd)", list, job ? job->l.sigma : l.sigma);
        query_job_drop(job);
        free(xs);
        free(sc);
    }
    learn_end(&l);
    return out;
}

/* learner() -> None or a dict: the learner section (mdpm_learner_read) */
static PyObject *Metric_learner(MetricObject *self, PyObject *Py_UNUSED(args))
{
    if (closed(self))
        return NULL;
    mdpm_learner f;
    if (mdpm_learner_read(&self->v, &f) != MDPM_OK)
        Py_RETURN_NONE;
    PyObject *list = PyList_New(f.rows);
    for (uint32_t r = 0; list && r < f.rows; r++) {
        const mdpm_learner_row *w = &f.row[r];
        PyObject *t = Py_BuildValue("{s:N,s:s,s:O,s:d,s:d}", "k_max",
                                    w->k_max == 0xFFFFFFFFu ? Py_NewRef(Py_None) : PyLong_FromUnsignedLong(w->k_max),
                                    "member", w->member ? "hops" : "pairs", "undecided",
                                    w->undecided ? Py_True : Py_False, "sigma_hops", w->sigma_hops,
                                    "sigma_pairs", w->sigma_pairs);
        if (!t)
            Py_CLEAR(list);
        else
            PyList_SET_ITEM(list, r, t);
    }
    if (!list)
        return NULL;
    mdpm_rt_goals g;
    int grc = mdpm_rt_goals_open(&self->v, &g);
    if (grc && grc != MDPM_ERR_NO_LEARNER) {
        Py_DECREF(list);
        PyErr_Format(pyext_Error, "learner: malformed goal table: %s", mdpm_strerror(grc));
        return NULL;
    }
    return Py_BuildValue("{s:s,s:s,s:d,s:I,s:d,s:d,s:d,s:I,s:N,s:O}", "member", f.row[0].member ? "hops" : "pairs",
                         "prior", f.prior ? "labels" : "uniform", "alpha", f.alpha, "tasks", (unsigned)f.tasks,
                         "score_hops", f.score_hops, "score_pairs", f.score_pairs, "score_se", f.score_se,
                         "hop_max", (unsigned)f.hop_max, "rows", list, "goals", grc ? Py_False : Py_True);
}

static PyObject *Metric_bytes(MetricObject *self, void *Py_UNUSED(closure))
{
    if (closed(self))
        return NULL;
    Py_INCREF(self->bytes);
    return self->bytes;
}

static PyMethodDef Metric_methods[] = {
    {"header", (PyCFunction)Metric_header, METH_NOARGS, "the header fields, decoded"},
    {"names", (PyCFunction)Metric_names, METH_NOARGS, "(state names, action names) or Nones"},
    {"states", (PyCFunction)Metric_states, METH_NOARGS, "d* as n*n float64 bytes"},
    {"pairs", (PyCFunction)Metric_pairs, METH_NOARGS, "D as N*N float64 bytes"},
    {"classify", (PyCFunction)Metric_classify, METH_VARARGS, "Eqs. (5)-(6) at every state"},
    {"sigma_auto", (PyCFunction)Metric_sigma_auto, METH_VARARGS, "the library's sigma rule"},
    {"query", (PyCFunction)Metric_query, METH_VARARGS, "mdpm_query_top"},
    {"learner", (PyCFunction)Metric_learner, METH_NOARGS, "the learner section, or None"},
    {"convert", (PyCFunction)pymetric_convert, METH_VARARGS, "the file in the other store (mdpm convert)"},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef Metric_getset[] = {{"data", (getter)Metric_bytes, NULL, "the file's bytes", NULL},
                                      {NULL, NULL, NULL, NULL, NULL}};

PyTypeObject pymetric_Type = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "mdpm._mdpm.MetricFile",
    .tp_basicsize = sizeof(MetricObject),
    .tp_dealloc = (destructor)Metric_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A validated metric file (use mdpm.Metric).",
    .tp_methods = Metric_methods,
    .tp_getset = Metric_getset,
    .tp_init = (initproc)Metric_init,
    .tp_new = PyType_GenericNew,
};

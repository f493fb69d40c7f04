/*
 * _mdpm.c -- the CPython extension under the `mdpm` package (docs/python.md).
 *
 * A thin layer over the public API of mdpm.h / mdpm_rt.h: numbers in,
 * bytes out.  Argument shapes, dtypes and defaults are the business of the
 * Python layer (mdpm/__init__.py); this file only moves buffers, releases
 * the GIL around the C work and turns library errors into exceptions.  It
 * uses no numpy C API, so it builds against any numpy.
 *
 * Every call makes its own mdpm_ctx, so objects may be used from several
 * Python threads at once; a Model or MetricFile is immutable after creation.
 * A states-store view is the exception the runtime documents (its solver
 * writes a workspace), so each MetricFile of that store serializes its
 * users with a lock of its own.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <pythread.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdpm/mdpm.h"
#include "xp.h"

static PyObject *Error, *ParseError, *ConvergenceWarning;

static void set_attr(PyObject *o, const char *name, PyObject *v);

/* ------------------------------------------------------------------ errors */

/* Raise the exception for a library failure: ParseError carries where,
 * OSError the errno, everything else is mdpm.Error (a ValueError) with the
 * code.  An exception already set (the progress callback's, Ctrl-C) wins. */
static PyObject *raise_rc(const mdpm_ctx *ctx, int rc, int err)
{
    if (PyErr_Occurred())
        return NULL;
    const mdpm_diag *dg = ctx ? mdpm_last_diag(ctx) : NULL;
    const char *msg = dg && dg->message[0] ? dg->message : mdpm_strerror(rc);
    const char *file = dg ? dg->file : "";
    unsigned line = dg ? dg->line : 0, col = dg ? dg->col : 0;
    PyObject *text;
    if (file[0] && line)
        text = PyUnicode_FromFormat("%s:%u:%u: %s", file, line, col, msg);
    else if (file[0])
        text = PyUnicode_FromFormat("%s: %s", file, msg);
    else
        text = PyUnicode_FromString(msg);
    if (!text)
        return NULL;
    if (rc == MDPM_ERR_NOMEM) {
        PyErr_SetObject(PyExc_MemoryError, text);
    } else if (rc == MDPM_ERR_INTERRUPTED) {
        PyErr_SetNone(PyExc_KeyboardInterrupt);
    } else if (rc == MDPM_ERR_IO && err) {
        PyObject *e = PyObject_CallFunction(PyExc_OSError, "isO", err, msg, text);
        if (e) {
            if (file[0])
                set_attr(e, "filename", PyUnicode_FromString(file));
            PyErr_SetObject((PyObject *)Py_TYPE(e), e);
            Py_DECREF(e);
        }
    } else {
        PyObject *type = rc == MDPM_ERR_PARSE ? ParseError : Error;
        PyObject *e = PyObject_CallOneArg(type, text);
        if (e) {
            set_attr(e, "code", PyLong_FromLong(rc));
            set_attr(e, "message", PyUnicode_FromString(msg));
            if (rc == MDPM_ERR_PARSE) {
                set_attr(e, "file", PyUnicode_FromString(file));
                set_attr(e, "line", PyLong_FromUnsignedLong(line));
                set_attr(e, "column", PyLong_FromUnsignedLong(col));
            }
            PyErr_SetObject(type, e);
            Py_DECREF(e);
        }
    }
    Py_DECREF(text);
    return NULL;
}

/* Set an attribute to a new reference (consumed); NULL values are skipped. */
static void set_attr(PyObject *o, const char *name, PyObject *v)
{
    if (v) {
        PyObject_SetAttrString(o, name, v);
        Py_DECREF(v);
    }
}

static mdpm_ctx *new_ctx(void)
{
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx)
        PyErr_NoMemory();
    return ctx;
}

static PyObject *doubles(const double *v, size_t count)
{
    return PyBytes_FromStringAndSize((const char *)v, (Py_ssize_t)(count * sizeof *v));
}

/* A list of n names, or None. */
static PyObject *name_list(char **names, uint32_t n)
{
    if (!names)
        Py_RETURN_NONE;
    PyObject *l = PyList_New(n);
    for (uint32_t i = 0; l && i < n; i++) {
        PyObject *s = PyUnicode_DecodeUTF8(names[i], (Py_ssize_t)strlen(names[i]), "backslashreplace");
        if (!s) {
            Py_DECREF(l);
            return NULL;
        }
        PyList_SET_ITEM(l, i, s);
    }
    return l;
}

/* ------------------------------------------------------------------ Model */

typedef struct {
    PyObject_HEAD
    mdpm_ctx *ctx;
    mdpm_model *m;
} ModelObject;

static void Model_dealloc(ModelObject *self)
{
    if (self->ctx) {
        mdpm_model_free(self->ctx, self->m);
        mdpm_ctx_free(self->ctx);
    }
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *Model_info(ModelObject *self, PyObject *Py_UNUSED(ignored))
{
    const mdpm_model *m = self->m;
    return Py_BuildValue("{s:I,s:I,s:d,s:O,s:O,s:K}", "n_states", m->n_states, "n_actions",
                         m->n_actions, "discount", m->discount, "has_discount",
                         m->has_discount ? Py_True : Py_False, "values_cost",
                         m->values_cost ? Py_True : Py_False, "source_hash",
                         (unsigned long long)m->source_hash);
}

static PyObject *Model_names(ModelObject *self, PyObject *Py_UNUSED(ignored))
{
    PyObject *s = name_list(self->m->state_names, self->m->n_states);
    PyObject *a = s ? name_list(self->m->action_names, self->m->n_actions) : NULL;
    PyObject *r = a ? PyTuple_Pack(2, s, a) : NULL;
    Py_XDECREF(s);
    Py_XDECREF(a);
    return r;
}

/* (P, R, r, start) as bytes of doubles; start None when the file had none. */
static PyObject *Model_arrays(ModelObject *self, PyObject *Py_UNUSED(ignored))
{
    const mdpm_model *m = self->m;
    size_t N = (size_t)m->n_states * m->n_actions, cells = N * m->n_states;
    PyObject *start = m->start ? doubles(m->start, m->n_states) : (Py_INCREF(Py_None), Py_None);
    if (!start)
        return NULL;
    PyObject *r = Py_BuildValue("(NNNN)", doubles(m->P, cells), doubles(m->R, cells), doubles(m->r, N),
                                start);
    return r;
}

/* The model in Cassandra format, as bytes. */
static PyObject *Model_write(ModelObject *self, PyObject *Py_UNUSED(ignored))
{
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    if (!f)
        return PyErr_NoMemory();
    int rc = mdpm_model_write(self->ctx, self->m, f);
    int bad = fclose(f);
    PyObject *out = NULL;
    if (rc)
        raise_rc(self->ctx, rc, 0);
    else if (bad)
        PyErr_NoMemory();
    else
        out = PyBytes_FromStringAndSize(text, (Py_ssize_t)len);
    free(text);
    return out;
}

/* Set the discount a written file carries (models built from arrays). */
static PyObject *Model_set_discount(ModelObject *self, PyObject *arg)
{
    double d = PyFloat_AsDouble(arg);
    if (d == -1.0 && PyErr_Occurred())
        return NULL;
    if (!(d >= 0 && d <= 1)) {
        PyErr_Format(PyExc_ValueError, "discount %R is out of range [0, 1]", arg);
        return NULL;
    }
    self->m->discount = d;
    self->m->has_discount = 1;
    Py_RETURN_NONE;
}

static PyMethodDef Model_methods[] = {
    {"info", (PyCFunction)Model_info, METH_NOARGS, "counts, discount, flags and hash"},
    {"names", (PyCFunction)Model_names, METH_NOARGS, "(state names, action names), None for counts"},
    {"arrays", (PyCFunction)Model_arrays, METH_NOARGS, "(P, R, r, start) as bytes of float64"},
    {"write", (PyCFunction)Model_write, METH_NOARGS, "the model in Cassandra format (bytes)"},
    {"set_discount", (PyCFunction)Model_set_discount, METH_O, "set the discount"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject ModelType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "mdpm._mdpm.Model",
    .tp_basicsize = sizeof(ModelObject),
    .tp_dealloc = (destructor)Model_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A model held by the C library (use mdpm.Model).",
    .tp_methods = Model_methods,
};

static PyObject *wrap_model(mdpm_ctx *ctx, mdpm_model *m)
{
    ModelObject *o = PyObject_New(ModelObject, &ModelType);
    if (!o) {
        mdpm_model_free(ctx, m);
        mdpm_ctx_free(ctx);
        return NULL;
    }
    o->ctx = ctx;
    o->m = m;
    return (PyObject *)o;
}

/* model_read(path, prob_tol, ignore_observations) */
static PyObject *py_model_read(PyObject *Py_UNUSED(mod), PyObject *args)
{
    PyObject *path_obj;
    double tol;
    int ignore;
    if (!PyArg_ParseTuple(args, "O&dp", PyUnicode_FSConverter, &path_obj, &tol, &ignore))
        return NULL;
    mdpm_ctx *ctx = new_ctx();
    if (!ctx) {
        Py_DECREF(path_obj);
        return NULL;
    }
    mdpm_parse_opts po;
    mdpm_parse_opts_default(&po);
    po.prob_tol = tol;
    po.ignore_observations = ignore;
    mdpm_model *m = NULL;
    int rc, err;
    Py_BEGIN_ALLOW_THREADS
    errno = 0;
    rc = mdpm_model_load(ctx, PyBytes_AS_STRING(path_obj), &po, &m);
    err = errno;
    Py_END_ALLOW_THREADS
    Py_DECREF(path_obj);
    if (rc) {
        raise_rc(ctx, rc, err);
        mdpm_ctx_free(ctx);
        return NULL;
    }
    return wrap_model(ctx, m);
}

/* model_parse(text, filename, prob_tol, ignore_observations) */
static PyObject *py_model_parse(PyObject *Py_UNUSED(mod), PyObject *args)
{
    Py_buffer text;
    const char *fname;
    double tol;
    int ignore;
    if (!PyArg_ParseTuple(args, "y*sdp", &text, &fname, &tol, &ignore))
        return NULL;
    mdpm_ctx *ctx = new_ctx();
    mdpm_model *m = NULL;
    int rc = MDPM_ERR_NOMEM;
    if (ctx) {
        mdpm_parse_opts po;
        mdpm_parse_opts_default(&po);
        po.prob_tol = tol;
        po.ignore_observations = ignore;
        Py_BEGIN_ALLOW_THREADS
        rc = mdpm_model_parse(ctx, text.buf, (size_t)text.len, fname, &po, &m);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&text);
    if (!ctx)
        return NULL;
    if (rc) {
        raise_rc(ctx, rc, 0);
        mdpm_ctx_free(ctx);
        return NULL;
    }
    return wrap_model(ctx, m);
}

/* UTF-8 copies of a list of str, NULL-terminated array in *out (NULL for None). */
static int names_in(PyObject *seq, uint32_t count, const char *what, char ***out)
{
    *out = NULL;
    if (seq == Py_None)
        return 0;
    PyObject *fast = PySequence_Fast(seq, "names must be a sequence of str");
    if (!fast)
        return -1;
    if (PySequence_Fast_GET_SIZE(fast) != (Py_ssize_t)count) {
        PyErr_Format(PyExc_ValueError, "%s names: %zd given for %u %ss", what,
                     PySequence_Fast_GET_SIZE(fast), count, what);
        Py_DECREF(fast);
        return -1;
    }
    char **v = calloc(count + 1, sizeof *v);
    if (!v) {
        Py_DECREF(fast);
        PyErr_NoMemory();
        return -1;
    }
    for (uint32_t i = 0; i < count; i++) {
        PyObject *s = PySequence_Fast_GET_ITEM(fast, i);
        Py_ssize_t len;
        const char *u = PyUnicode_Check(s) ? PyUnicode_AsUTF8AndSize(s, &len) : NULL;
        if (!u) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_TypeError, "%s name %u must be a str, not %.100s", what, i,
                             Py_TYPE(s)->tp_name);
        } else if (mdpm_text_check(u, (size_t)len) != (size_t)len) {
            /* mdpm_model_new() does not check text: refuse what the
             * Cassandra reader refuses, so no name can reach a terminal */
            char shown[128];
            mdpm_escape(shown, sizeof shown, u, (size_t)len);
            PyErr_Format(PyExc_ValueError, "%s name %u '%s' contains a control character", what,
                         i, shown);
        } else if (!(v[i] = strdup(u))) {
            PyErr_NoMemory();
        }
        if (!v[i]) {
            for (uint32_t k = 0; k < i; k++)
                free(v[k]);
            free(v);
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    *out = v;
    return 0;
}

static void names_free(char **v)
{
    for (size_t i = 0; v && v[i]; i++)
        free(v[i]);
    free(v);
}

/* model_new(n, m, P, R or None, states or None, actions or None): P and R
 * are C-contiguous float64 buffers of n*m*n values. */
static PyObject *py_model_new(PyObject *Py_UNUSED(mod), PyObject *args)
{
    unsigned n, na;
    Py_buffer P, R = {0};
    PyObject *Robj, *sn_obj, *an_obj;
    if (!PyArg_ParseTuple(args, "IIy*OOO", &n, &na, &P, &Robj, &sn_obj, &an_obj))
        return NULL;
    PyObject *out = NULL;
    char **sn = NULL, **an = NULL;
    size_t cells = (size_t)n * na * n;
    if (Robj != Py_None && PyObject_GetBuffer(Robj, &R, PyBUF_SIMPLE))
        goto done;
    if ((size_t)P.len != cells * sizeof(double) || (R.obj && (size_t)R.len != cells * sizeof(double))) {
        PyErr_SetString(PyExc_ValueError, "model_new: buffer sizes do not match the counts");
        goto done;
    }
    if (names_in(sn_obj, n, "state", &sn) || names_in(an_obj, na, "action", &an))
        goto done;
    mdpm_ctx *ctx = new_ctx();
    if (!ctx)
        goto done;
    mdpm_model *m = NULL;
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = mdpm_model_new(ctx, n, na, P.buf, R.obj ? R.buf : NULL, (const char *const *)sn,
                        (const char *const *)an, &m);
    Py_END_ALLOW_THREADS
    if (rc) {
        raise_rc(ctx, rc, 0);
        mdpm_ctx_free(ctx);
    } else {
        out = wrap_model(ctx, m);
    }
done:
    names_free(sn);
    names_free(an);
    PyBuffer_Release(&P);
    if (R.obj)
        PyBuffer_Release(&R);
    return out;
}

/* ---------------------------------------------------------------- compile */

typedef struct {
    PyThreadState *ts;   /* saved while the GIL is released */
    PyObject *progress;  /* callable or NULL */
    double change, bound;
} compile_state;

/* Every library report (at most every 0.1 s, and after each iteration):
 * take the GIL back and let Python run signal handlers, so Ctrl-C cancels
 * the compile within a report interval. */
static int on_progress(void *ud, const mdpm_progress *p)
{
    compile_state *cs = ud;
    cs->change = p->change;
    cs->bound = p->bound;
    PyEval_RestoreThread(cs->ts);
    int stop = PyErr_CheckSignals() < 0;
    cs->ts = PyEval_SaveThread();
    return stop;
}

/* After each completed iteration: the user's progress(iteration, change,
 * bound), with the numbers of the report that closed the iteration. */
static int on_iterate(void *ud, uint32_t k, const double *d_prev, const double *d_k)
{
    (void)d_prev, (void)d_k;
    compile_state *cs = ud;
    PyEval_RestoreThread(cs->ts);
    PyObject *bound = cs->bound >= 0 ? PyFloat_FromDouble(cs->bound) : (Py_INCREF(Py_None), Py_None);
    PyObject *r = bound ? PyObject_CallFunction(cs->progress, "IdN", k, cs->change, bound) : NULL;
    int stop = r == NULL;
    Py_XDECREF(r);
    cs->ts = PyEval_SaveThread();
    return stop;
}

/* compile(model, gamma, ground_weight, reward_weight, tol, max_iter, ground,
 *         ground_matrix or None, ground_path or None, solver, threads,
 *         precision, store, names, progress or None) -> (file bytes, stats dict) */
static PyObject *py_compile(PyObject *Py_UNUSED(mod), PyObject *args)
{
    ModelObject *mo;
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    unsigned max_iter, threads;
    int precision, store, names;
    PyObject *gm_obj, *gpath_obj, *progress;
    if (!PyArg_ParseTuple(args, "O!ddddIiOOiIiipO", &ModelType, &mo, &o.gamma, &o.ground_weight,
                          &o.reward_weight, &o.tol, &max_iter, &o.ground, &gm_obj, &gpath_obj,
                          &o.solver, &threads, &precision, &store, &names, &progress))
        return NULL;
    o.max_iter = max_iter;
    o.threads = threads;
    const mdpm_model *m = mo->m;
    size_t nn = (size_t)m->n_states * m->n_states;
    Py_buffer gm = {0};
    PyObject *gpath = NULL, *out = NULL;
    double *gload = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    mdpm_metric *mt = NULL;
    int rc, err = 0;
    mdpm_ctx *ctx = new_ctx();
    if (!ctx)
        return NULL;
    if (gm_obj != Py_None) {
        if (PyObject_GetBuffer(gm_obj, &gm, PyBUF_SIMPLE))
            goto done;
        if ((size_t)gm.len != nn * sizeof(double)) {
            PyErr_SetString(PyExc_ValueError, "compile: ground matrix size does not match the model");
            goto done;
        }
        o.ground_matrix = gm.buf;
    } else if (gpath_obj != Py_None) {
        if (!PyUnicode_FSConverter(gpath_obj, &gpath))
            goto done;
        if (!(gload = malloc(nn * sizeof *gload))) {
            PyErr_NoMemory();
            goto done;
        }
        Py_BEGIN_ALLOW_THREADS
        errno = 0;
        rc = mdpm_ground_load(ctx, PyBytes_AS_STRING(gpath), m, gload);
        err = errno;
        Py_END_ALLOW_THREADS
        if (rc) {
            raise_rc(ctx, rc, err);
            goto done;
        }
        o.ground_matrix = gload;
    }
    if (mdpm_compile_opts_check(ctx, &o)) {
        raise_rc(ctx, MDPM_ERR_INVAL, 0);
        goto done;
    }
    compile_state cs = {NULL, progress != Py_None ? progress : NULL, -1, -1};
    o.progress = on_progress;
    o.progress_ud = &cs;
    if (cs.progress) {
        o.on_iterate = on_iterate;
        o.on_iterate_ud = &cs;
    }
    /* the states store re-derives d0 and the rows from the model (and the
     * user's ground matrix), as `mdpm compile --store states` does */
    mdpm_encode_opts eo;
    mdpm_encode_opts_default(&eo);
    eo.precision = precision;
    eo.store = store;
    eo.names = names ? m : NULL;
    eo.model = m;
    eo.ground_matrix = o.ground_matrix;
    cs.ts = PyEval_SaveThread();
    rc = mdpm_compile(ctx, m, &o, &mt);
    if (!rc)
        rc = mdpm_metric_encode_opts(ctx, mt, &eo, &buf, &len);
    PyEval_RestoreThread(cs.ts);
    if (rc) {
        raise_rc(ctx, rc, 0);
        goto done;
    }
    out = Py_BuildValue(
        "(y#{s:I,s:d,s:O,s:O,s:K,s:K,s:K,s:K,s:K,s:n})", (const char *)buf, (Py_ssize_t)len,
        "iterations", mt->iterations, "last_change", mt->last_change, "bound_valid",
        mt->bound_valid ? Py_True : Py_False, "converged", mt->converged ? Py_True : Py_False,
        "lps_solved", (unsigned long long)mt->lps_solved, "lps_skipped",
        (unsigned long long)mt->lps_skipped, "lps_warm", (unsigned long long)mt->lps_warm,
        "lps_bounded", (unsigned long long)mt->lps_bounded, "pairs_anchored",
        (unsigned long long)mt->pairs_anchored, "memory_peak", (Py_ssize_t)mdpm_ctx_mem_peak(ctx));
done:
    if (buf)
        mdpm_buffer_free(ctx, buf, len);
    mdpm_metric_free(ctx, mt);
    mdpm_ctx_free(ctx);
    free(gload);
    Py_XDECREF(gpath);
    if (gm.obj)
        PyBuffer_Release(&gm);
    return out;
}

/* ground(model, kind) -> n*n doubles: the library's hops / zero-one distance */
static PyObject *py_ground(PyObject *Py_UNUSED(mod), PyObject *args)
{
    ModelObject *mo;
    int kind;
    if (!PyArg_ParseTuple(args, "O!i", &ModelType, &mo, &kind))
        return NULL;
    size_t nn = (size_t)mo->m->n_states * mo->m->n_states;
    PyObject *out = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(nn * sizeof(double)));
    mdpm_ctx *ctx = out ? new_ctx() : NULL;
    if (!ctx) {
        Py_XDECREF(out);
        return NULL;
    }
    int rc = mdpm_ground_compute(ctx, mo->m, kind, (double *)PyBytes_AS_STRING(out));
    if (rc) {
        raise_rc(ctx, rc, 0);
        Py_CLEAR(out);
    }
    mdpm_ctx_free(ctx);
    return out;
}

/* ------------------------------------------------------------------ solve */

/* solve(model, gamma, tol, max_iter) -> (Q bytes, V bytes, sweeps), by the
 * value iteration of `mdpm solve` (experiments/libxp.c). */
static PyObject *py_solve(PyObject *Py_UNUSED(mod), PyObject *args)
{
    ModelObject *mo;
    double gamma, tol;
    unsigned max_iter;
    if (!PyArg_ParseTuple(args, "O!ddI", &ModelType, &mo, &gamma, &tol, &max_iter))
        return NULL;
    const mdpm_model *m = mo->m;
    size_t N = (size_t)m->n_states * m->n_actions;
    double *Q = malloc(N * sizeof *Q), *V = calloc(m->n_states, sizeof *V);
    xp_mdp x;
    memset(&x, 0, sizeof x);
    int rc = Q && V ? xp_mdp_init(&x, m->n_states, m->n_actions, m->P) : MDPM_ERR_NOMEM;
    uint32_t it = 0;
    if (!rc) {
        Py_BEGIN_ALLOW_THREADS
        rc = xp_solve(&x, m->r, gamma, tol, max_iter, V, Q, &it);
        Py_END_ALLOW_THREADS
    }
    PyObject *out = NULL;
    if (rc == MDPM_ERR_LIMIT)
        PyErr_Format(Error, "value iteration did not reach |V - V*| <= %g in %u sweeps", tol, max_iter);
    else if (rc)
        PyErr_NoMemory();
    else
        out = Py_BuildValue("(NNI)", doubles(Q, N), doubles(V, m->n_states), it);
    xp_mdp_free(&x);
    free(Q);
    free(V);
    return out;
}

/* ------------------------------------------------------------- MetricFile */

typedef struct {
    PyObject_HEAD
    PyObject *bytes;         /* the file; immutable, so the view below stays valid */
    mdpm_rt_metric v;
    void *work;              /* states store: the solver's workspace, owned by v */
    PyThread_type_lock lock; /* states store: one user of v at a time */
} MetricObject;

static void Metric_dealloc(MetricObject *self)
{
    Py_XDECREF(self->bytes);
    free(self->work);
    if (self->lock)
        PyThread_free_lock(self->lock);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Around every use of the view that may derive D, with the GIL released:
 * a states store's solver writes its workspace. */
static void view_acquire(MetricObject *self)
{
    if (self->lock)
        PyThread_acquire_lock(self->lock, WAIT_LOCK);
}

static void view_release(MetricObject *self)
{
    if (self->lock)
        PyThread_release_lock(self->lock);
}

/* Little-endian unsigned of w bytes (the file's byte order). */
static uint64_t le(const uint8_t *p, unsigned w)
{
    uint64_t u = 0;
    while (w--)
        u = u << 8 | p[w];
    return u;
}

/* The store-parameters section of a states-store file, or NULL when the
 * directory does not place it inside the file. */
static const uint8_t *store_params(const uint8_t *buf, size_t len)
{
    if (len < MDPM_HEADER_BYTES_STATES)
        return NULL;
    size_t off = (size_t)le(buf + MDPM_OFF_SECTIONS +
                                (MDPM_SECTION_STORE_PARAMS - 1) * MDPM_SECTION_ENTRY_BYTES + MDPM_SEC_OFFSET,
                            4);
    return off >= MDPM_HEADER_BYTES_STATES && off + MDPM_PARAMS_BYTES <= len ? buf + off : NULL;
}

/* Open either store, as `mdpm` does (tools/cli.c): a states-store file gets
 * a workspace sized by its largest row support K (n when the file's K is
 * out of range: mdpm_rt_open_states() then refuses the file anyway). */
static int open_view(mdpm_rt_metric *v, const uint8_t *buf, size_t len, void **work)
{
    *work = NULL;
    int rc = mdpm_rt_open(v, buf, len);
    if (rc != MDPM_ERR_STORE)
        return rc;
    const uint8_t *q = store_params(buf, len);
    uint32_t n = (uint32_t)le(buf + MDPM_OFF_N_STATES, 4), k = n;
    if (q && le(q + MDPM_PAR_MAX_SUPPORT, 4) >= 1 && le(q + MDPM_PAR_MAX_SUPPORT, 4) <= n)
        k = (uint32_t)le(q + MDPM_PAR_MAX_SUPPORT, 4);
    size_t wl = MDPM_RT_STATES_WORKSPACE(k);
    if (!(*work = malloc(wl)))
        return MDPM_ERR_NOMEM;
    if ((rc = mdpm_rt_open_states(v, buf, len, *work, wl))) {
        free(*work);
        *work = NULL;
    }
    return rc;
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
        PyObject *ex = e ? PyObject_CallOneArg(Error, e) : NULL;
        if (ex) {
            set_attr(ex, "code", PyLong_FromLong(rc));
            set_attr(ex, "message", PyUnicode_FromString(mdpm_strerror(rc)));
            PyErr_SetObject(Error, ex);
            Py_DECREF(ex);
        }
        Py_XDECREF(e);
        return -1;
    }
    Py_INCREF(b);
    Py_XSETREF(self->bytes, b);
    return 0;
}

/* A MetricFile made by __new__ without __init__ holds no file. */
static int closed(const MetricObject *self)
{
    if (self->bytes)
        return 0;
    PyErr_SetString(PyExc_ValueError, "MetricFile holds no file (not initialized)");
    return 1;
}

static double param(const mdpm_rt_metric *v, uint32_t off)
{
    uint64_t bits = mdpm_rt_param_bits(v, off);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

/* Offset of a section's values in the file, or -1 when it has none. */
static Py_ssize_t offset_of(const MetricObject *self, const uint8_t *p)
{
    return p ? (Py_ssize_t)(p - self->v.base) : -1;
}

/* A states store's parameters (formats/mdpm-metric.md), as `mdpm inspect`
 * shows them; None for a pairs store. */
static PyObject *store_info(const MetricObject *self)
{
    const mdpm_rt_metric *v = &self->v;
    const uint8_t *q = v->states ? store_params(v->base, v->size) : NULL;
    if (!q)
        Py_RETURN_NONE;
    uint64_t tv = le(q + MDPM_PAR_PROB_TV, 8), de = le(q + MDPM_PAR_D_ERROR, 8);
    double prob_tv, d_error;
    memcpy(&prob_tv, &tv, sizeof tv);
    memcpy(&d_error, &de, sizeof de);
    uint32_t k = mdpm_rt_max_support(v);
    return Py_BuildValue("{s:I,s:K,s:n,s:d,s:d}", "max_support", k, "successors",
                         (unsigned long long)le(q + MDPM_PAR_SUCCESSORS, 4), "workspace_bytes",
                         (Py_ssize_t)MDPM_RT_STATES_WORKSPACE(k), "prob_tv", prob_tv, "d_error", d_error);
}

static PyObject *Metric_header(MetricObject *self, PyObject *Py_UNUSED(ignored))
{
    if (closed(self))
        return NULL;
    const mdpm_rt_metric *v = &self->v;
    PyObject *si = store_info(self);
    if (!si)
        return NULL;
    return Py_BuildValue(
        "{s:I,s:I,s:I,s:I,s:I,s:I,s:I,s:d,s:d,s:d,s:d,s:d,s:d,s:d,s:d,s:K,s:n,s:n,s:N}", "n_states",
        v->n_states, "n_actions", v->n_actions, "precision", v->precision, "flags", v->flags,
        "iterations", v->iterations, "ground_kind", v->ground_kind, "bytes", v->size, "state_scale",
        (double)v->state_scale, "pair_scale", (double)v->pair_scale, "gamma",
        param(v, MDPM_OFF_GAMMA), "ground_weight", param(v, MDPM_OFF_GROUND_WEIGHT),
        "reward_weight", param(v, MDPM_OFF_REWARD_WEIGHT), "tol", param(v, MDPM_OFF_TOL),
        "last_change", param(v, MDPM_OFF_LAST_CHANGE), "bound", param(v, MDPM_OFF_BOUND),
        "model_hash", (unsigned long long)mdpm_rt_param_bits(v, MDPM_OFF_MODEL_HASH),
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
    Py_BEGIN_ALLOW_THREADS
    view_acquire(self);
    for (uint32_t i = 0; i < k; i++) {
        d[(size_t)i * k + i] = 0;
        for (uint32_t j = i + 1; j < k; j++) {
            double x = pairs ? (double)mdpm_rt_pair_dist(v, i, j) : (double)mdpm_rt_state_dist(v, i, j);
            d[(size_t)i * k + j] = d[(size_t)j * k + i] = x;
        }
    }
    view_release(self);
    Py_END_ALLOW_THREADS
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
        raise_rc(ctx, MDPM_ERR_NOMEM, 0);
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
                PyErr_Format(Error, "demonstration entry %zu: %s", i, mdpm_strerror(rc));
                break;
            }
        }
        ret = i == k ? 0 : -1;
    }
    PyBuffer_Release(&b);
    return ret;
}

/* The learning calls share one shape: (demo, sigma, alpha, ...) with
 * sigma <= 0 meaning `auto`.  learn_begin() builds the context and the
 * demonstration and resolves sigma as `mdpm classify` / `mdpm query` do
 * (tools/cmd_learn.c load_learn): auto is mdpm_sigma_choose(), which also
 * answers for an empty demonstration; a given sigma with alpha = 0 and no
 * samples is refused. */
typedef struct {
    mdpm_ctx *ctx;
    mdpm_rt_demo d;
    double sigma;
    mdpm_sigma_choice c; /* when sigma was auto */
} learn;

static void learn_end(learn *l)
{
    if (l->ctx) {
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
    if (!(l->ctx = new_ctx()))
        return -1;
    if (demo_in(l->ctx, &self->v, demo, &l->d))
        return -1;
    if (!(alpha >= 0) || !isfinite(alpha)) {
        PyErr_Format(PyExc_ValueError, "alpha must be a finite number >= 0, got %g", alpha);
        return -1;
    }
    if (sigma > 0) {
        if (alpha == 0 && l->d.total == 0) {
            PyErr_SetString(Error, "empty demonstration with alpha 0: nothing to classify from");
            return -1;
        }
        return 0;
    }
    int rc;
    Py_BEGIN_ALLOW_THREADS
    view_acquire(self);
    rc = mdpm_sigma_choose(l->ctx, &self->v, &l->d, alpha, &l->c);
    view_release(self);
    Py_END_ALLOW_THREADS
    if (rc) {
        raise_rc(l->ctx, rc, 0);
        return -1;
    }
    l->sigma = l->c.sigma;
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
        mdpm_real *nhat = malloc(2 * na * sizeof *nhat);
        int rc = pi && best && nhat ? 0 : MDPM_ERR_NOMEM;
        Py_BEGIN_ALLOW_THREADS
        view_acquire(self);
        for (uint32_t x = 0; !rc && x < n; x++) {
            int b = mdpm_rt_classify(v, &l.d, (mdpm_real)l.sigma, (mdpm_real)alpha, x, nhat, nhat + na);
            if (b < 0) {
                rc = b;
                break;
            }
            best[x] = mdpm_rt_top_count(nhat + na, v->n_actions) > 1 ? -1 : b;
            var[x] = (double)mdpm_rt_variance(nhat, v->n_actions);
            for (size_t a = 0; a < na; a++)
                pi[x * na + a] = (double)nhat[na + a];
        }
        view_release(self);
        Py_END_ALLOW_THREADS
        if (rc == MDPM_ERR_NOMEM)
            PyErr_NoMemory();
        else if (rc)
            PyErr_Format(Error, "classify: %s", mdpm_strerror(rc));
        else
            out = Py_BuildValue("(Ny#Nd)", doubles(pi, N), (const char *)best,
                                (Py_ssize_t)(n * sizeof *best), doubles(var, n), l.sigma);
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
        if (xs && sc) {
            Py_BEGIN_ALLOW_THREADS
            view_acquire(self);
            got = mdpm_query_top(l.ctx, &self->v, &l.d, strategy, l.sigma, alpha, seed, k, xs, sc);
            view_release(self);
            Py_END_ALLOW_THREADS
        }
        PyObject *list = got >= 0 ? PyList_New(got) : NULL;
        for (int i = 0; list && i < got; i++) {
            PyObject *t = Py_BuildValue("(Id)", xs[i], sc[i]);
            if (!t)
                Py_CLEAR(list);
            else
                PyList_SET_ITEM(list, i, t);
        }
        if (got == MDPM_ERR_NOMEM)
            PyErr_NoMemory();
        else if (got < 0)
            PyErr_Format(Error, "query: %s", mdpm_strerror(got));
        else if (list)
            out = Py_BuildValue("(Nd)", list, l.sigma);
        free(xs);
        free(sc);
    }
    learn_end(&l);
    return out;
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
    {NULL, NULL, 0, NULL}};

static PyGetSetDef Metric_getset[] = {{"data", (getter)Metric_bytes, NULL, "the file's bytes", NULL},
                                      {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject MetricType = {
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

/* ----------------------------------------------------------------- module */

static PyObject *py_strategy(PyObject *Py_UNUSED(mod), PyObject *arg)
{
    const char *s = PyUnicode_AsUTF8(arg);
    return s ? PyLong_FromLong(mdpm_query_strategy_parse(s)) : NULL;
}

/* The strategy names in enum order (mdpm_query_strategy_name). */
static PyObject *py_strategies(PyObject *Py_UNUSED(mod), PyObject *Py_UNUSED(ignored))
{
    PyObject *l = PyList_New(0);
    for (int i = 0; l && mdpm_query_strategy_name(i); i++) {
        PyObject *s = PyUnicode_FromString(mdpm_query_strategy_name(i));
        if (!s || PyList_Append(l, s))
            Py_CLEAR(l);
        Py_XDECREF(s);
    }
    return l;
}

static PyObject *py_strerror(PyObject *Py_UNUSED(mod), PyObject *arg)
{
    long c = PyLong_AsLong(arg);
    if (c == -1 && PyErr_Occurred())
        return NULL;
    return PyUnicode_FromString(mdpm_strerror((int)c));
}

/* write_atomic(path, data): the library's atomic writer (temp + rename). */
static PyObject *py_write_atomic(PyObject *Py_UNUSED(mod), PyObject *args)
{
    PyObject *path;
    Py_buffer b;
    if (!PyArg_ParseTuple(args, "O&y*", PyUnicode_FSConverter, &path, &b))
        return NULL;
    mdpm_ctx *ctx = new_ctx();
    int rc = MDPM_ERR_NOMEM, err = 0;
    if (ctx) {
        Py_BEGIN_ALLOW_THREADS
        errno = 0;
        rc = mdpm_write_atomic(ctx, PyBytes_AS_STRING(path), b.buf, (size_t)b.len);
        err = errno;
        Py_END_ALLOW_THREADS
        if (rc)
            raise_rc(ctx, rc, err);
        mdpm_ctx_free(ctx);
    }
    Py_DECREF(path);
    PyBuffer_Release(&b);
    if (rc)
        return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"model_read", py_model_read, METH_VARARGS, "model_read(path, prob_tol, ignore_observations)"},
    {"model_parse", py_model_parse, METH_VARARGS, "model_parse(text, filename, prob_tol, ignore_obs)"},
    {"model_new", py_model_new, METH_VARARGS, "model_new(n, m, P, R, states, actions)"},
    {"compile", py_compile, METH_VARARGS, "compile(model, ...) -> (file bytes, stats)"},
    {"ground", py_ground, METH_VARARGS, "ground(model, kind) -> n*n float64 bytes"},
    {"solve", py_solve, METH_VARARGS, "solve(model, gamma, tol, max_iter) -> (Q, V, sweeps)"},
    {"strategy", py_strategy, METH_O, "query strategy number for a name, -1 if unknown"},
    {"strategies", py_strategies, METH_NOARGS, "the query strategy names, in number order"},
    {"strerror", py_strerror, METH_O, "mdpm_strerror"},
    {"write_atomic", py_write_atomic, METH_VARARGS, "write_atomic(path, data)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef moduledef = {PyModuleDef_HEAD_INIT, "mdpm._mdpm",
                                       "C core of the mdpm package (see mdpm.__doc__).", -1,
                                       module_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__mdpm(void)
{
    if (PyType_Ready(&ModelType) < 0 || PyType_Ready(&MetricType) < 0)
        return NULL;
    PyObject *mod = PyModule_Create(&moduledef);
    if (!mod)
        return NULL;
    Error = PyErr_NewExceptionWithDoc(
        "mdpm.Error",
        "A failure reported by the mdpm library; a ValueError.  Attributes: code (the negative "
        "MDPM_ERR_* number) and message (the library's sentence).",
        PyExc_ValueError, NULL);
    ParseError = Error ? PyErr_NewExceptionWithDoc(
                             "mdpm.ParseError",
                             "Malformed text input (a model, ground-distance or demonstration "
                             "file).  Attributes: file, line, column (1-based; 0 when not known), "
                             "message, code.",
                             Error, NULL)
                       : NULL;
    ConvergenceWarning = ParseError ? PyErr_NewExceptionWithDoc(
                                          "mdpm.ConvergenceWarning",
                                          "The compile stopped at max_iter before the tolerance.",
                                          PyExc_UserWarning, NULL)
                                    : NULL;
    if (!ConvergenceWarning || PyModule_AddObjectRef(mod, "Error", Error) ||
        PyModule_AddObjectRef(mod, "ParseError", ParseError) ||
        PyModule_AddObjectRef(mod, "ConvergenceWarning", ConvergenceWarning) ||
        PyModule_AddObjectRef(mod, "Model", (PyObject *)&ModelType) ||
        PyModule_AddObjectRef(mod, "MetricFile", (PyObject *)&MetricType) ||
        PyModule_AddStringConstant(mod, "version", MDPM_VERSION_STRING) ||
        PyModule_AddIntConstant(mod, "GROUND_HOPS", MDPM_GROUND_HOPS) ||
        PyModule_AddIntConstant(mod, "GROUND_ZERO_ONE", MDPM_GROUND_ZERO_ONE) ||
        PyModule_AddIntConstant(mod, "GROUND_FILE", MDPM_GROUND_FILE) ||
        PyModule_AddIntConstant(mod, "PREC_F32", MDPM_PREC_F32) ||
        PyModule_AddIntConstant(mod, "PREC_U16", MDPM_PREC_U16) ||
        PyModule_AddIntConstant(mod, "PREC_U8", MDPM_PREC_U8) ||
        PyModule_AddIntConstant(mod, "STORE_PAIRS", MDPM_STORE_PAIRS) ||
        PyModule_AddIntConstant(mod, "STORE_STATES", MDPM_STORE_STATES) ||
        PyModule_AddIntConstant(mod, "SOLVER_FAST", MDPM_SOLVER_FAST) ||
        PyModule_AddIntConstant(mod, "SOLVER_REFERENCE", MDPM_SOLVER_REFERENCE) ||
        PyModule_AddIntConstant(mod, "FLAG_BOUND_VALID", MDPM_FLAG_BOUND_VALID) ||
        PyModule_AddIntConstant(mod, "FLAG_CONVERGED", MDPM_FLAG_CONVERGED) ||
        PyModule_AddIntConstant(mod, "SIGMA_GRID_LEN", MDPM_SIGMA_GRID_LEN) ||
        /* what `mdpm query` does without --strategy (tools/cmd_learn.c) */
        PyModule_AddIntConstant(mod, "QUERY_DEFAULT", MDPM_QUERY_DEFAULT)) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}

/* SPDX-License-Identifier: MIT */
/*
 * _mdpm_model.c -- the extension's Model type and what makes or uses one:
 * reading, parsing and building models, compile(), ground(), solve()
 * (pymodel_*; the module's conventions: _mdpm.c).
 */
#include "_mdpm_int.h"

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
    PyObject *start =
        m->start ? pyext_doubles(m->start, m->n_states) : (Py_INCREF(Py_None), Py_None);
    if (!start)
        return NULL;
    PyObject *r = Py_BuildValue("(NNNN)", pyext_doubles(m->P, cells), pyext_doubles(m->R, cells),
                                pyext_doubles(m->r, N), start);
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
        pyext_raise_rc(self->ctx, rc, 0);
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

static PyObject *Model_restore(ModelObject *self, PyObject *args);

static PyMethodDef Model_methods[] = {
    {"info", (PyCFunction)Model_info, METH_NOARGS, "counts, discount, flags and hash"},
    {"names", (PyCFunction)Model_names, METH_NOARGS, "(state names, action names), None for counts"},
    {"arrays", (PyCFunction)Model_arrays, METH_NOARGS, "(P, R, r, start) as bytes of float64"},
    {"write", (PyCFunction)Model_write, METH_NOARGS, "the model in Cassandra format (bytes)"},
    {"set_discount", (PyCFunction)Model_set_discount, METH_O, "set the discount"},
    {"restore", (PyCFunction)Model_restore, METH_VARARGS, "restore(P, R, r, hash, cost): a pickled model's tables"},
    {NULL, NULL, 0, NULL}};

PyTypeObject pymodel_Type = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "mdpm._mdpm.Model",
    .tp_basicsize = sizeof(ModelObject),
    .tp_dealloc = (destructor)Model_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A model held by the C library (use mdpm.Model).",
    .tp_methods = Model_methods,
};

const mdpm_model *pymodel_get(PyObject *o) { return ((ModelObject *)o)->m; }

static PyObject *wrap_model(mdpm_ctx *ctx, mdpm_model *m)
{
    ModelObject *o = PyObject_New(ModelObject, &pymodel_Type);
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
PyObject *pymodel_read(PyObject *Py_UNUSED(mod), PyObject *args)
{
    PyObject *path_obj;
    double tol;
    int ignore;
    if (!PyArg_ParseTuple(args, "O&dp", PyUnicode_FSConverter, &path_obj, &tol, &ignore))
        return NULL;
    mdpm_ctx *ctx = pyext_new_ctx();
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
        pyext_raise_rc(ctx, rc, err);
        mdpm_ctx_free(ctx);
        return NULL;
    }
    return wrap_model(ctx, m);
}

/* model_parse(text, filename, prob_tol, ignore_observations) */
PyObject *pymodel_parse(PyObject *Py_UNUSED(mod), PyObject *args)
{
    Py_buffer text;
    const char *fname;
    double tol;
    int ignore;
    if (!PyArg_ParseTuple(args, "y*sdp", &text, &fname, &tol, &ignore))
        return NULL;
    mdpm_ctx *ctx = pyext_new_ctx();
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
        pyext_raise_rc(ctx, rc, 0);
        mdpm_ctx_free(ctx);
        return NULL;
    }
    return wrap_model(ctx, m);
}

/* UTF-8 copies of a list of str, NULL-terminated array in *out (NULL for None). */
int pymodel_names_in(PyObject *seq, uint32_t count, const char *what, char ***out)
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

void pymodel_names_free(char **v)
{
    for (size_t i = 0; v && v[i]; i++)
        free(v[i]);
    free(v);
}

/* model_new(n, m, P, R or None, states or None, actions or None): P and R
 * are C-contiguous float64 buffers of n*m*n values. */
PyObject *pymodel_new(PyObject *Py_UNUSED(mod), PyObject *args)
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
    if (pymodel_names_in(sn_obj, n, "state", &sn) || pymodel_names_in(an_obj, na, "action", &an))
        goto done;
    mdpm_ctx *ctx = pyext_new_ctx();
    if (!ctx)
        goto done;
    mdpm_model *m = NULL;
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = mdpm_model_new(ctx, n, na, P.buf, R.obj ? R.buf : NULL, (const char *const *)sn,
                        (const char *const *)an, &m);
    Py_END_ALLOW_THREADS
    if (rc) {
        pyext_raise_rc(ctx, rc, 0);
        mdpm_ctx_free(ctx);
    } else {
        out = wrap_model(ctx, m);
    }
done:
    pymodel_names_free(sn);
    pymodel_names_free(an);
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
 *         precision, store, names, progress or None, learner) -> (file bytes, stats dict
 *         with policy_iteration: whether pi ran, also as --solver auto's pick);
 * learner 1 appends the default learner as `mdpm compile` does (--learner auto) */
PyObject *pymodel_compile(PyObject *Py_UNUSED(mod), PyObject *args)
{
    ModelObject *mo;
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    unsigned max_iter, threads;
    int precision, store, names, learner;
    PyObject *gm_obj, *gpath_obj, *progress;
    if (!PyArg_ParseTuple(args, "O!ddddIiOOiIiipOp", &pymodel_Type, &mo, &o.gamma, &o.ground_weight,
                          &o.reward_weight, &o.tol, &max_iter, &o.ground, &gm_obj, &gpath_obj,
                          &o.solver, &threads, &precision, &store, &names, &progress, &learner))
        return NULL;
    o.max_iter = max_iter;
    o.threads = threads;
    unsigned env_threads;
    if (!threads && mdpm__threads_env(&env_threads) < 0)
        return PyErr_Format(PyExc_ValueError,
                            "MDPM_THREADS='%s' is not a thread count: give 1 to 256, or unset it "
                            "for one thread per CPU (or pass threads=)",
                            getenv("MDPM_THREADS"));
    const mdpm_model *m = mo->m;
    size_t nn = (size_t)m->n_states * m->n_states;
    Py_buffer gm = {0};
    PyObject *gpath = NULL, *out = NULL;
    double *gload = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    mdpm_metric *mt = NULL;
    int rc, err = 0;
    mdpm_ctx *ctx = pyext_new_ctx();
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
            pyext_raise_rc(ctx, rc, err);
            goto done;
        }
        o.ground_matrix = gload;
    }
    if (mdpm_compile_opts_check(ctx, &o)) {
        pyext_raise_rc(ctx, MDPM_ERR_INVAL, 0);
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
    if (!rc && learner)
        rc = mdpm_learner_add(ctx, m, mt, &buf, &len, NULL);
    PyEval_RestoreThread(cs.ts);
    if (rc) {
        pyext_raise_rc(ctx, rc, 0);
        goto done;
    }
    out = Py_BuildValue(
        "(y#{s:I,s:d,s:O,s:O,s:K,s:K,s:K,s:K,s:K,s:n,s:O})", (const char *)buf, (Py_ssize_t)len,
        "iterations", mt->iterations, "last_change", mt->last_change, "bound_valid",
        mt->bound_valid ? Py_True : Py_False, "converged", mt->converged ? Py_True : Py_False,
        "lps_solved", (unsigned long long)mt->lps_solved, "lps_skipped",
        (unsigned long long)mt->lps_skipped, "lps_warm", (unsigned long long)mt->lps_warm,
        "lps_bounded", (unsigned long long)mt->lps_bounded, "pairs_anchored",
        (unsigned long long)mt->pairs_anchored, "memory_peak", (Py_ssize_t)mdpm_ctx_mem_peak(ctx),
        "policy_iteration", mt->policy_iteration ? Py_True : Py_False);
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
PyObject *pymodel_ground(PyObject *Py_UNUSED(mod), PyObject *args)
{
    ModelObject *mo;
    int kind;
    if (!PyArg_ParseTuple(args, "O!i", &pymodel_Type, &mo, &kind))
        return NULL;
    size_t nn = (size_t)mo->m->n_states * mo->m->n_states;
    PyObject *out = PyBytes_FromStringAndSize(NULL, (Py_ssize_t)(nn * sizeof(double)));
    mdpm_ctx *ctx = out ? pyext_new_ctx() : NULL;
    if (!ctx) {
        Py_XDECREF(out);
        return NULL;
    }
    int rc = mdpm_ground_compute(ctx, mo->m, kind, (double *)PyBytes_AS_STRING(out));
    if (rc) {
        pyext_raise_rc(ctx, rc, 0);
        Py_CLEAR(out);
    }
    mdpm_ctx_free(ctx);
    return out;
}

/* ------------------------------------------ sparse input, generators, demos
 * (issue 25) */

/* model_new_sparse(n, m, rows, cols, probs, rewards, R, states, actions):
 * rows (s*m + a) and cols (t) int64, probs float64, k entries each;
 * duplicates are summed.  rewards: None or k float64, the reward of each
 * entry: R[s, a, t] becomes the probability-weighted mean of the entries
 * at (s, a, t), so that r = sum_t P R is the expectation.  R: None, n*m*n
 * float64 (the dense constructor's table; given with rewards it is the
 * base the entries' means replace where an entry lands) or n*m float64
 * (R[s, a], the same for every t: one table less than expanding it first).  The C model is
 * dense (mdpm_model_new): only the caller's side is sparse. */
PyObject *pymodel_new_sparse(PyObject *Py_UNUSED(mod), PyObject *args)
{
    unsigned n, na;
    Py_buffer rows, cols, probs, rew = {0}, Rd = {0};
    PyObject *rew_obj, *R_obj, *sn_obj, *an_obj;
    if (!PyArg_ParseTuple(args, "IIy*y*y*OOOO", &n, &na, &rows, &cols, &probs, &rew_obj, &R_obj, &sn_obj,
                          &an_obj))
        return NULL;
    PyObject *out = NULL;
    char **sn = NULL, **an = NULL;
    double *P = NULL, *R = NULL, *W = NULL;
    uint8_t *how = NULL;
    size_t k = (size_t)probs.len / sizeof(double), N = (size_t)n * na, cells = N * n;
    if (rew_obj != Py_None && PyObject_GetBuffer(rew_obj, &rew, PyBUF_SIMPLE))
        goto done;
    if (R_obj != Py_None && PyObject_GetBuffer(R_obj, &Rd, PyBUF_SIMPLE))
        goto done;
    if ((size_t)rows.len != k * sizeof(int64_t) || (size_t)cols.len != k * sizeof(int64_t) ||
        (rew.obj && (size_t)rew.len != k * sizeof(double)) ||
        (Rd.obj && (size_t)Rd.len != cells * sizeof(double) && (size_t)Rd.len != N * sizeof(double))) {
        PyErr_SetString(PyExc_ValueError, "model_new_sparse: buffer sizes do not match");
        goto done;
    }
    if (pymodel_names_in(sn_obj, n, "state", &sn) || pymodel_names_in(an_obj, na, "action", &an))
        goto done;
    if (!n || !na || (double)cells * 2 * sizeof(double) > 4294967296.0) {
        PyErr_Format(PyExc_ValueError,
                     "%u states and %u actions: the C model stores P and R densely (n*m*n doubles each), "
                     "limit 4 GiB",
                     n, na);
        goto done;
    }
    P = calloc(cells ? cells : 1, sizeof *P);
    R = rew.obj || Rd.obj ? calloc(cells ? cells : 1, sizeof *R) : NULL;
    /* per-entry rewards: W the sum of p r, how[c] 1 while every entry at c
     * had one reward (R[c] it, exactly: (p r) / p need not be r), 2 mixed */
    W = rew.obj ? calloc(cells ? cells : 1, sizeof *W) : NULL;
    how = rew.obj ? calloc(cells ? cells : 1, 1) : NULL;
    if (!P || ((rew.obj || Rd.obj) && !R) || (rew.obj && (!W || !how))) {
        PyErr_NoMemory();
        goto done;
    }
    const int64_t *ro = rows.buf, *co = cols.buf;
    const double *pr = probs.buf, *rw = rew.obj ? rew.buf : NULL;
    for (size_t i = 0; i < k; i++) {
        /* the Python layer checked; never index outside the tables */
        if (ro[i] < 0 || (uint64_t)ro[i] >= N || co[i] < 0 || (uint64_t)co[i] >= n) {
            PyErr_Format(PyExc_ValueError, "entry %zu: (row %lld, column %lld) is outside (%zu, %u)", i,
                         (long long)ro[i], (long long)co[i], N, n);
            goto done;
        }
        size_t c = (size_t)ro[i] * n + (size_t)co[i];
        P[c] += pr[i];
        if (rw) {
            W[c] += pr[i] * rw[i];
            if (!how[c])
                how[c] = 1, R[c] = rw[i];
            else if (R[c] != rw[i])
                how[c] = 2;
        }
    }
    /* R given per (s, a) is the same for every t: expanded here, not by the caller */
    int per_pair = Rd.obj && (size_t)Rd.len == N * sizeof(double);
    for (size_t c = 0; (rw || Rd.obj) && c < cells; c++) {
        double base = Rd.obj ? ((const double *)Rd.buf)[per_pair ? c / n : c] : 0;
        if (!rw || !how[c] || !(P[c] > 0))
            R[c] = base;
        else if (how[c] == 2)
            R[c] = W[c] / P[c];
    }
    mdpm_ctx *ctx = pyext_new_ctx();
    if (!ctx)
        goto done;
    mdpm_model *m = NULL;
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = mdpm_model_new(ctx, n, na, P, R, (const char *const *)sn, (const char *const *)an, &m);
    Py_END_ALLOW_THREADS
    if (rc) {
        pyext_raise_rc(ctx, rc, 0);
        mdpm_ctx_free(ctx);
    } else {
        out = wrap_model(ctx, m);
    }
done:
    free(P);
    free(R);
    free(W);
    free(how);
    pymodel_names_free(sn);
    pymodel_names_free(an);
    PyBuffer_Release(&rows);
    PyBuffer_Release(&cols);
    PyBuffer_Release(&probs);
    if (rew.obj)
        PyBuffer_Release(&rew);
    if (Rd.obj)
        PyBuffer_Release(&Rd);
    return out;
}

/* Model.restore(P, R, r, source_hash, values_cost): put back the exact
 * tables, hash and cost flag a pickled model had (its text, re-parsed, gives the names, discount, start
 * and cost flag; re-parsing renormalizes P rows and hashes the text). */
static PyObject *Model_restore(ModelObject *self, PyObject *args)
{
    Py_buffer P, R, r;
    unsigned long long hash;
    int cost;
    if (!PyArg_ParseTuple(args, "y*y*y*Kp", &P, &R, &r, &hash, &cost))
        return NULL;
    mdpm_model *m = self->m;
    size_t N = (size_t)m->n_states * m->n_actions, cells = N * m->n_states;
    int ok = m->R && (size_t)P.len == cells * sizeof(double) && (size_t)R.len == cells * sizeof(double) &&
             (size_t)r.len == N * sizeof(double);
    if (ok) {
        memcpy(m->P, P.buf, (size_t)P.len);
        memcpy(m->R, R.buf, (size_t)R.len);
        memcpy(m->r, r.buf, (size_t)r.len);
        m->source_hash = hash;
        m->values_cost = cost;
    } else {
        PyErr_SetString(PyExc_ValueError, "Model.restore: table sizes do not match the model");
    }
    PyBuffer_Release(&P);
    PyBuffer_Release(&R);
    PyBuffer_Release(&r);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}

/* gen(kind, slo, shi, alo, ahi, blo, bhi, seed, w, h, slip, link): `mdpm gen`
 * (tools/cmd_gen.c): kind 0 random (the counts drawn from their ranges with
 * the CLI's stream), 1 grid, 2 clusters. */
PyObject *pymodel_gen(PyObject *Py_UNUSED(mod), PyObject *args)
{
    int kind;
    unsigned slo, shi, alo, ahi, w, h;
    double blo, bhi, slip, link;
    unsigned long long seed;
    if (!PyArg_ParseTuple(args, "iIIIIddKIIdd", &kind, &slo, &shi, &alo, &ahi, &blo, &bhi, &seed, &w, &h,
                          &slip, &link))
        return NULL;
    mdpm_ctx *ctx = pyext_new_ctx();
    if (!ctx)
        return NULL;
    mdpm_model *m = NULL;
    int rc;
    Py_BEGIN_ALLOW_THREADS
    if (kind == 0) {
        uint64_t s = seed ^ 0xA5A5A5A5DEADBEEFull;
        uint32_t n = slo + mdpm_rng_below(&s, shi - slo + 1);
        uint32_t na = alo + mdpm_rng_below(&s, ahi - alo + 1);
        rc = mdpm_gen_random(ctx, n, na, blo, bhi, seed, &m);
    } else if (kind == 1) {
        rc = mdpm_gen_grid(ctx, w, h, slip, &m);
    } else {
        rc = mdpm_gen_clusters(ctx, link, &m);
    }
    Py_END_ALLOW_THREADS
    if (rc) {
        pyext_raise_rc(ctx, rc, 0);
        mdpm_ctx_free(ctx);
        return NULL;
    }
    return wrap_model(ctx, m);
}

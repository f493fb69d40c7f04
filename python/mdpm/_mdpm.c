/* SPDX-License-Identifier: MIT */
/*
 * _mdpm.c -- the CPython extension under the `mdpm` package (docs/python.md):
 * the module, its exceptions and the helpers its files share (_mdpm_int.h).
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
#include "_mdpm_int.h"

PyObject *pyext_Error, *pyext_ParseError, *pyext_ConvergenceWarning;

/* ------------------------------------------------------------------ errors */

/* Raise the exception for a library failure: ParseError carries where,
 * OSError the errno, everything else is mdpm.Error (a ValueError) with the
 * code.  An exception already set (the progress callback's, Ctrl-C) wins. */
PyObject *pyext_raise_rc(const mdpm_ctx *ctx, int rc, int err)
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
                pyext_set_attr(e, "filename", PyUnicode_FromString(file));
            PyErr_SetObject((PyObject *)Py_TYPE(e), e);
            Py_DECREF(e);
        }
    } else {
        PyObject *type = rc == MDPM_ERR_PARSE ? pyext_ParseError : pyext_Error;
        PyObject *e = PyObject_CallOneArg(type, text);
        if (e) {
            pyext_set_attr(e, "code", PyLong_FromLong(rc));
            pyext_set_attr(e, "message", PyUnicode_FromString(msg));
            if (rc == MDPM_ERR_PARSE) {
                pyext_set_attr(e, "file", PyUnicode_FromString(file));
                pyext_set_attr(e, "line", PyLong_FromUnsignedLong(line));
                pyext_set_attr(e, "column", PyLong_FromUnsignedLong(col));
            }
            PyErr_SetObject(type, e);
            Py_DECREF(e);
        }
    }
    Py_DECREF(text);
    return NULL;
}

/* Set an attribute to a new reference (consumed); NULL values are skipped. */
void pyext_set_attr(PyObject *o, const char *name, PyObject *v)
{
    if (v) {
        PyObject_SetAttrString(o, name, v);
        Py_DECREF(v);
    }
}

mdpm_ctx *pyext_new_ctx(void)
{
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx)
        PyErr_NoMemory();
    return ctx;
}

PyObject *pyext_doubles(const double *v, size_t count)
{
    return PyBytes_FromStringAndSize((const char *)v, (Py_ssize_t)(count * sizeof *v));
}

#include <time.h>

int pyext_poll_signals(pyext_poll *p, PyThreadState **save)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    double now = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
    if (now < p->next)
        return 0;
    p->next = now + 0.05;
    PyEval_RestoreThread(*save);
    int hit = PyErr_CheckSignals() < 0;
    *save = PyEval_SaveThread();
    return hit;
}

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

/* escape(bytes or str) -> str: mdpm_escape, as the tools print names and paths */
static PyObject *py_escape(PyObject *Py_UNUSED(mod), PyObject *arg)
{
    PyObject *b = NULL;
    if (!PyUnicode_FSConverter(arg, &b))
        return NULL;
    const char *s = PyBytes_AS_STRING(b);
    size_t n = (size_t)PyBytes_GET_SIZE(b), need = mdpm_escape(NULL, 0, s, n);
    char *buf = malloc(need + 1);
    PyObject *out = NULL;
    if (!buf) {
        PyErr_NoMemory();
    } else {
        size_t w = mdpm_escape(buf, need + 1, s, n);
        out = PyUnicode_DecodeUTF8(buf, (Py_ssize_t)w, "backslashreplace");
        free(buf);
    }
    Py_DECREF(b);
    return out;
}

/* write_atomic(path, data): the library's atomic writer (temp + rename). */
static PyObject *py_write_atomic(PyObject *Py_UNUSED(mod), PyObject *args)
{
    PyObject *path;
    Py_buffer b;
    if (!PyArg_ParseTuple(args, "O&y*", PyUnicode_FSConverter, &path, &b))
        return NULL;
    mdpm_ctx *ctx = pyext_new_ctx();
    int rc = MDPM_ERR_NOMEM, err = 0;
    if (ctx) {
        Py_BEGIN_ALLOW_THREADS
        errno = 0;
        rc = mdpm_write_atomic(ctx, PyBytes_AS_STRING(path), b.buf, (size_t)b.len);
        err = errno;
        Py_END_ALLOW_THREADS
        if (rc)
            pyext_raise_rc(ctx, rc, err);
        mdpm_ctx_free(ctx);
    }
    Py_DECREF(path);
    PyBuffer_Release(&b);
    if (rc)
        return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"model_read", pymodel_read, METH_VARARGS, "model_read(path, prob_tol, ignore_observations)"},
    {"model_parse", pymodel_parse, METH_VARARGS, "model_parse(text, filename, prob_tol, ignore_obs)"},
    {"model_new", pymodel_new, METH_VARARGS, "model_new(n, m, P, R, states, actions)"},
    {"compile", pymodel_compile, METH_VARARGS, "compile(model, ...) -> (file bytes, stats)"},
    {"ground", pymodel_ground, METH_VARARGS, "ground(model, kind) -> n*n float64 bytes"},
    {"solve", pymodel_solve, METH_VARARGS, "solve(model, gamma, tol, max_iter) -> (Q, V, sweeps)"},
    {"model_new_sparse", pymodel_new_sparse, METH_VARARGS,
     "model_new_sparse(n, m, rows, cols, probs, rewards, R, states, actions)"},
    {"gen", pymodel_gen, METH_VARARGS, "gen(kind, slo, shi, alo, ahi, blo, bhi, seed, w, h, slip, link)"},
    {"demo_sample", pymodel_demo_sample, METH_VARARGS, "demo_sample(n, m, count, Q, opt, eta, seed)"},
    {"ground_read", pymodel_ground_read, METH_VARARGS, "ground_read(model, path) -> n*n float64 bytes"},
    {"demo_read", pymodel_demo_read, METH_VARARGS, "demo_read(path, text, n, m, snames, anames)"},
    {"strategy", py_strategy, METH_O, "query strategy number for a name, -1 if unknown"},
    {"strategies", py_strategies, METH_NOARGS, "the query strategy names, in number order"},
    {"strerror", py_strerror, METH_O, "mdpm_strerror"},
    {"escape", py_escape, METH_O, "mdpm_escape of a str or bytes"},
    {"write_atomic", py_write_atomic, METH_VARARGS, "write_atomic(path, data)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef moduledef = {PyModuleDef_HEAD_INIT, "mdpm._mdpm",
                                       "C core of the mdpm package (see mdpm.__doc__).", -1,
                                       module_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__mdpm(void)
{
    if (PyType_Ready(&pymodel_Type) < 0 || PyType_Ready(&pymetric_Type) < 0)
        return NULL;
    PyObject *mod = PyModule_Create(&moduledef);
    if (!mod)
        return NULL;
    pyext_Error = PyErr_NewExceptionWithDoc(
        "mdpm.Error",
        "A failure reported by the mdpm library; a ValueError.  Attributes: code (the negative "
        "MDPM_ERR_* number) and message (the library's sentence).",
        PyExc_ValueError, NULL);
    pyext_ParseError = pyext_Error ? PyErr_NewExceptionWithDoc(
                             "mdpm.ParseError",
                             "Malformed text input (a model, ground-distance or demonstration "
                             "file).  Attributes: file, line, column (1-based; 0 when not known), "
                             "message, code.",
                             pyext_Error, NULL)
                       : NULL;
    pyext_ConvergenceWarning = pyext_ParseError ? PyErr_NewExceptionWithDoc(
                                          "mdpm.ConvergenceWarning",
                                          "The compile stopped at max_iter before the tolerance.",
                                          PyExc_UserWarning, NULL)
                                    : NULL;
    if (!pyext_ConvergenceWarning || PyModule_AddObjectRef(mod, "Error", pyext_Error) ||
        PyModule_AddObjectRef(mod, "ParseError", pyext_ParseError) ||
        PyModule_AddObjectRef(mod, "ConvergenceWarning", pyext_ConvergenceWarning) ||
        PyModule_AddObjectRef(mod, "Model", (PyObject *)&pymodel_Type) ||
        PyModule_AddObjectRef(mod, "MetricFile", (PyObject *)&pymetric_Type) ||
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
        PyModule_AddIntConstant(mod, "SOLVER_PI", MDPM_SOLVER_PI) ||
        PyModule_AddIntConstant(mod, "SOLVER_AUTO", MDPM_SOLVER_AUTO) ||
        PyModule_AddIntConstant(mod, "FLAG_POLICY_ITERATION", MDPM_FLAG_POLICY_ITERATION) ||
        PyModule_AddIntConstant(mod, "FLAG_BOUND_VALID", MDPM_FLAG_BOUND_VALID) ||
        PyModule_AddIntConstant(mod, "FLAG_CONVERGED", MDPM_FLAG_CONVERGED) ||
        PyModule_AddIntConstant(mod, "SIGMA_GRID_LEN", MDPM_SIGMA_GRID_LEN) ||
        PyModule_AddIntConstant(mod, "FORMAT_MAJOR", MDPM_FORMAT_MAJOR) ||
        /* what `mdpm query` does without --strategy (tools/cmd_learn.c) */
        PyModule_AddIntConstant(mod, "QUERY_DEFAULT", MDPM_QUERY_DEFAULT)) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}

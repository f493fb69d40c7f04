/* SPDX-License-Identifier: MIT */
/*
 * _mdpm_int.h -- what the files of the CPython extension share (not
 * installed):
 *
 *   _mdpm.c         pyext_*:    the module, its exceptions, library errors
 *                               as exceptions, small helpers
 *   _mdpm_model.c   pymodel_*:  the Model type, model input, compile(),
 *                               ground(), gen()
 *   _mdpm_plan.c    pymodel_*:  solve(), demonstrations (sampled, read)
 *                               and ground files read
 *   _mdpm_metric.c  pymetric_*: the MetricFile type and learning
 *   _mdpm_convert.c pymetric_convert: MetricFile.convert
 */
#ifndef MDPM_PY_INT_H
#define MDPM_PY_INT_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <pythread.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdpm/mdpm.h"
#include "plan/plan.h"

/* MDPM_THREADS as the library's default thread count reads it
 * (lib/host/internal.h; the extension links the library's internal copy):
 * 0 unset, 1 a valid count in *n, -1 anything else. */
int mdpm__threads_env(unsigned *n);

/* _mdpm.c: mdpm.Error (a ValueError), mdpm.ParseError (an Error),
 * mdpm.ConvergenceWarning (a UserWarning) */
extern PyObject *pyext_Error, *pyext_ParseError, *pyext_ConvergenceWarning;

/* Raise the exception for a library failure (rc, with errno err); NULL. */
PyObject *pyext_raise_rc(const mdpm_ctx *ctx, int rc, int err);
/* Set an attribute to a new reference (consumed); NULL values are skipped. */
void pyext_set_attr(PyObject *o, const char *name, PyObject *v);
/* A context of its own for one call; NULL with MemoryError set. */
mdpm_ctx *pyext_new_ctx(void);
/* count doubles as bytes. */
PyObject *pyext_doubles(const double *v, size_t count);

/* Ctrl-C from a loop that runs without the GIL: each call reads the clock,
 * and every 50 ms takes the GIL back (from *save, the thread state saved by
 * PyEval_SaveThread / Py_BEGIN_ALLOW_THREADS) to run Python's signal
 * handlers.  Returns 1 when one raised (the exception is set: stop, clean
 * up, return NULL), else 0.  Zero-initialize the struct before the loop. */
typedef struct {
    double next; /* CLOCK_MONOTONIC seconds of the next check */
} pyext_poll;
int pyext_poll_signals(pyext_poll *p, PyThreadState **save);

/* _mdpm_model.c: the type and the module functions on models */
extern PyTypeObject pymodel_Type;
PyObject *pymodel_read(PyObject *mod, PyObject *args);
PyObject *pymodel_parse(PyObject *mod, PyObject *args);
PyObject *pymodel_new(PyObject *mod, PyObject *args);
PyObject *pymodel_compile(PyObject *mod, PyObject *args);
PyObject *pymodel_ground(PyObject *mod, PyObject *args);
PyObject *pymodel_solve(PyObject *mod, PyObject *args);
/* issue 25: sparse input, generators, demonstrations sampled from the optimal policy */
PyObject *pymodel_new_sparse(PyObject *mod, PyObject *args);
PyObject *pymodel_gen(PyObject *mod, PyObject *args);
PyObject *pymodel_demo_sample(PyObject *mod, PyObject *args);
PyObject *pymodel_demo_read(PyObject *mod, PyObject *args);
PyObject *pymodel_ground_read(PyObject *mod, PyObject *args);
/* The library model of a _mdpm.Model (o must be one). */
const mdpm_model *pymodel_get(PyObject *o);
/* names from a sequence of str (count of them, what names it in errors);
 * release with pymodel_names_free() */
int pymodel_names_in(PyObject *seq, uint32_t count, const char *what, char ***out);
void pymodel_names_free(char **v);

/* _mdpm_metric.c */
extern PyTypeObject pymetric_Type;

#endif

/* SPDX-License-Identifier: MIT */
/*
 * _mdpm_metric_obj.h -- the MetricFile object, shared by the files that
 * implement its methods (_mdpm_metric.c, _mdpm_convert.c; not installed).
 */
#ifndef MDPM_PY_METRIC_OBJ_H
#define MDPM_PY_METRIC_OBJ_H

#include "_mdpm_int.h"

typedef struct {
    PyObject_HEAD
    PyObject *bytes;         /* the file; immutable, so the view below stays valid */
    mdpm_rt_metric v;
    void *work;              /* states store: the solver's workspace, owned by v */
    PyThread_type_lock lock; /* states store: one user of v at a time */
} MetricObject;

/* Around every use of the view that may derive D, with the GIL released:
 * a states store's solver writes its workspace. */
static inline void view_acquire(MetricObject *self)
{
    if (self->lock)
        PyThread_acquire_lock(self->lock, WAIT_LOCK);
}

static inline void view_release(MetricObject *self)
{
    if (self->lock)
        PyThread_release_lock(self->lock);
}

/* A MetricFile made by __new__ without __init__ holds no file. */
static inline int closed(const MetricObject *self)
{
    if (self->bytes)
        return 0;
    PyErr_SetString(PyExc_ValueError, "MetricFile holds no file (not initialized)");
    return 1;
}

/* MetricFile.convert (_mdpm_convert.c) */
PyObject *pymetric_convert(MetricObject *self, PyObject *args);

#endif

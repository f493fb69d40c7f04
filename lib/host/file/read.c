/* SPDX-License-Identifier: MIT */
/*
 * read.c -- reading a metric file: its bytes (through the text readers'
 * reader, base/scan.c), a view of either store (mdpm_metric_open()) and
 * its parameters decoded once (mdpm_file_params_get()), for the CLI,
 * Python and MPI alike.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "file/file_int.h"

int mdpm_read_file(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len)
{
    char *text;
    size_t n, cap;
    int rc = mdpm__read_text(ctx, path, path, &text, &n, &cap);
    if (rc)
        return rc;
    /* Shrink to the exact size so callers can free with (buf, len). */
    uint8_t *q = mdpm__alloc(ctx, n ? n : 1);
    if (!q) {
        mdpm__free(ctx, text, cap);
        mdpm__diag(ctx, path, 0, 0, "out of memory reading the file");
        return MDPM_ERR_NOMEM;
    }
    memcpy(q, text, n);
    mdpm__free(ctx, text, cap);
    *buf = q;
    *len = n;
    return MDPM_OK;
}

/* ------------------------------------------------------- opening a file */

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static double rdf64(const uint8_t *p)
{
    uint64_t u = 0;
    for (int i = 7; i >= 0; i--)
        u = u << 8 | p[i];
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

/* The store parameters' section of a states-store file (the directory's
 * entry MDPM_SECTION_STORE_PARAMS), or NULL when the directory does not
 * place it inside the file. */
static const uint8_t *store_params(const uint8_t *buf, size_t len)
{
    if (len < MDPM_HEADER_BYTES_STATES)
        return NULL;
    uint32_t po = rd32(buf + MDPM_OFF_SECTIONS + (MDPM_SECTION_STORE_PARAMS - 1) * MDPM_SECTION_ENTRY_BYTES +
                       MDPM_SEC_OFFSET);
    return po >= MDPM_HEADER_BYTES_STATES && (size_t)po + MDPM_PARAMS_BYTES <= len ? buf + po : NULL;
}

int mdpm_metric_open(mdpm_rt_metric *v, const uint8_t *buf, size_t len, void **work)
{
    *work = NULL;
    int rc = mdpm_rt_open(v, buf, len);
    if (rc != MDPM_ERR_STORE)
        return rc;
    const uint8_t *q = store_params(buf, len);
    uint32_t n = rd32(buf + MDPM_OFF_N_STATES), k = n;
    if (q && rd32(q + MDPM_PAR_MAX_SUPPORT) >= 1 && rd32(q + MDPM_PAR_MAX_SUPPORT) <= n)
        k = rd32(q + MDPM_PAR_MAX_SUPPORT);
    size_t wl = MDPM_RT_STATES_WORKSPACE(k);
    void *w = malloc(wl);
    if (!w)
        return MDPM_ERR_NOMEM;
    if ((rc = mdpm_rt_open_states(v, buf, len, w, wl))) {
        free(w);
        return rc;
    }
    *work = w;
    return MDPM_OK;
}

static double param(const mdpm_rt_metric *v, uint32_t off)
{
    uint64_t bits = mdpm_rt_param_bits(v, off);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

void mdpm_file_params_get(const mdpm_rt_metric *v, mdpm_file_params *p)
{
    memset(p, 0, sizeof *p);
    p->format_major = (unsigned)(v->base[MDPM_OFF_MAJOR] | v->base[MDPM_OFF_MAJOR + 1] << 8);
    p->format_minor = (unsigned)(v->base[MDPM_OFF_MINOR] | v->base[MDPM_OFF_MINOR + 1] << 8);
    p->gamma = param(v, MDPM_OFF_GAMMA);
    p->ground_weight = param(v, MDPM_OFF_GROUND_WEIGHT);
    p->reward_weight = param(v, MDPM_OFF_REWARD_WEIGHT);
    p->tol = param(v, MDPM_OFF_TOL);
    p->last_change = param(v, MDPM_OFF_LAST_CHANGE);
    p->bound = param(v, MDPM_OFF_BOUND);
    p->model_hash = mdpm_rt_param_bits(v, MDPM_OFF_MODEL_HASH);
    p->bound_valid = (v->flags & MDPM_FLAG_BOUND_VALID) != 0;
    p->converged = (v->flags & MDPM_FLAG_CONVERGED) != 0;
    const uint8_t *q = v->flags & MDPM_FLAG_STATES ? store_params(v->base, v->size) : NULL;
    if (q) {
        p->states = 1;
        p->max_support = rd32(q + MDPM_PAR_MAX_SUPPORT);
        p->successors = rd32(q + MDPM_PAR_SUCCESSORS);
        p->prob_tv = rdf64(q + MDPM_PAR_PROB_TV);
        p->d_error = rdf64(q + MDPM_PAR_D_ERROR);
    }
}

void mdpm_metric_of_view(const mdpm_rt_metric *v, double *d, double *D, mdpm_metric *mt)
{
    mdpm_file_params fp;
    mdpm_file_params_get(v, &fp);
    memset(mt, 0, sizeof *mt);
    mt->n_states = v->n_states;
    mt->n_actions = v->n_actions;
    mt->d = d;
    mt->D = D;
    mt->gamma = fp.gamma;
    mt->ground_weight = fp.ground_weight;
    mt->reward_weight = fp.reward_weight;
    mt->tol = fp.tol;
    mt->last_change = fp.last_change;
    mt->bound = fp.bound;
    mt->ground = (int)v->ground_kind;
    mt->iterations = v->iterations;
    mt->bound_valid = fp.bound_valid;
    mt->converged = fp.converged;
    mt->model_hash = fp.model_hash;
}

/* SPDX-License-Identifier: MIT */
/*
 * fuzz_ground.c -- the ground-distance reader, mdpm_ground_parse()
 * (formats/ground-distance.md), against arbitrary bytes, with three fixed
 * models: states `a b c` (named), `4` (unnamed), and the single
 * state `only`.  An accepted matrix on the named model is then compiled with
 * MDPM_GROUND_FILE and encoded, and the runtime must accept the file.
 *
 * Invariants (docs/security.md):
 *   I3  no crash, UB or leak; the d0 array is exactly n*n doubles on the
 *       heap, so ASan sees any write past it; injected allocation failures
 *       give MDPM_ERR_NOMEM.
 *   I4  a rejection is PARSE with file:line:col inside the input.
 *   G1  an accepted d0 is symmetric, 0 on the diagonal, every entry in
 *       [0, 1] (none left unset).
 *   I6  compiling with it gives finite distances and a file the runtime
 *       accepts.
 */
#define _POSIX_C_SOURCE 200809L

#include "mdpm/mdpm.h"

static void fuzz_one(const uint8_t *data, size_t size);
#include "fuzz_common.h"

#define FILE_NAME "fuzz.tsv"

static const char *const model_text[] = {
    "states: a b c\nactions: go stay\nT: go : * uniform\nT: stay identity\n"
    "R: go : * : c 1\n",
    "states: 4\nactions: 1\nT: 0 : * : 0 0.5\nT: 0 : * : 3 0.5\n",
    "states: only\nactions: 1\nT: 0 identity\n",
};
#define N_MODELS (sizeof model_text / sizeof model_text[0])

static mdpm_model *models[N_MODELS];

static void setup(void)
{
    static mdpm_ctx *ctx; /* the models live for the whole run */
    if (ctx)
        return;
    ctx = mdpm_ctx_new(NULL, NULL);
    for (size_t i = 0; i < N_MODELS; i++) {
        int rc = mdpm_model_parse(ctx, model_text[i], strlen(model_text[i]), "fixed", NULL,
                                  &models[i]);
        CHECK(rc == 0, "fixed model %zu does not parse: %s", i, mdpm_last_diag(ctx)->message);
    }
}

static void check_compile(mdpm_ctx *ctx, const mdpm_model *m, const double *d0)
{
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.ground = MDPM_GROUND_FILE;
    o.ground_matrix = d0;
    o.max_iter = 20;
    o.threads = 1;
    o.tol = 1e-4;
    mdpm_metric *mt = NULL;
    int rc = mdpm_compile(ctx, m, &o, &mt);
    CHECK(rc == 0, "compile with an accepted ground distance failed: %d (%s)", rc,
          mdpm_last_diag(ctx)->message);
    uint32_t n = m->n_states, N = n * m->n_actions;
    for (size_t k = 0; k < (size_t)n * (n - 1) / 2; k++)
        CHECK(isfinite(mt->d[k]) && mt->d[k] >= 0, "d*[%zu] = %g", k, mt->d[k]);
    for (size_t k = 0; k < (size_t)N * (N - 1) / 2; k++)
        CHECK(isfinite(mt->D[k]) && mt->D[k] >= 0, "D[%zu] = %g", k, mt->D[k]);
    uint8_t *buf;
    size_t len;
    rc = mdpm_metric_encode(ctx, mt, m, MDPM_PREC_U16, &buf, &len);
    CHECK(rc == 0, "encode failed: %d", rc);
    mdpm_rt_metric v;
    rc = mdpm_rt_open(&v, buf, len);
    CHECK(rc == 0, "the runtime refuses the writer's file: %s", mdpm_strerror(rc));
    mdpm_buffer_free(ctx, buf, len);
    mdpm_metric_free(ctx, mt);
}

static void fuzz_one(const uint8_t *data, size_t size)
{
    setup();
    const char *text = (const char *)data;
    for (size_t k = 0; k < N_MODELS; k++) {
        const mdpm_model *m = models[k];
        uint32_t n = m->n_states;
        double *d0 = malloc((size_t)n * n * sizeof *d0);
        CHECK(d0 != NULL, "out of memory");
        fuzz_heap h;
        memset(&h, 0, sizeof h);
        mdpm_ctx *ctx = mdpm_ctx_new(fuzz_alloc, &h);
        CHECK(ctx != NULL, "no context");
        mdpm_ctx_set_mem_limit(ctx, 16u << 20);

        unsigned long before = h.count;
        int rc = mdpm_ground_parse(ctx, text, size, FILE_NAME, m, d0);
        unsigned long allocs = h.count - before;
        if (k == 0)
            fuzz_expect(rc);
        if (rc == 0) {
            for (uint32_t x = 0; x < n; x++)
                for (uint32_t y = 0; y < n; y++) {
                    double v = d0[(size_t)x * n + y];
                    CHECK(v >= 0 && v <= 1, "d0(%u, %u) = %g", x, y, v);
                    CHECK(v == d0[(size_t)y * n + x], "d0 not symmetric at (%u, %u)", x, y);
                    CHECK(x != y || v == 0, "d0(%u, %u) = %g on the diagonal", x, x, v);
                }
            if (k == 0)
                check_compile(ctx, m, d0);
        } else {
            CHECK(rc == MDPM_ERR_PARSE || rc == MDPM_ERR_NOMEM, "ground parse gives %d", rc);
            fuzz_check_text_diag(ctx, rc, data, size, FILE_NAME);
        }
        CHECK(mdpm_ctx_mem_used(ctx) == 0, "%zu bytes still held", mdpm_ctx_mem_used(ctx));
        if (allocs) { /* only names of 256 bytes or more allocate */
            h.fail_at = h.count + 1 + mdpm_fnv1a64(data, size) % allocs;
            rc = mdpm_ground_parse(ctx, text, size, FILE_NAME, m, d0);
            CHECK(rc == MDPM_ERR_NOMEM, "allocation failure gives %d, not NOMEM", rc);
            fuzz_check_text_diag(ctx, rc, data, size, FILE_NAME);
            CHECK(mdpm_ctx_mem_used(ctx) == 0, "%zu bytes leak on allocation failure",
                  mdpm_ctx_mem_used(ctx));
            h.fail_at = 0;
        }
        mdpm_ctx_free(ctx);
        CHECK(h.live_blocks == 0 && h.live_bytes == 0, "%zu blocks never returned", h.live_blocks);
        free(d0);
    }
}

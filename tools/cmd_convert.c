/* SPDX-License-Identifier: MIT */
/* cmd_convert.c -- `mdpm convert`: rewrite a metric file in the other store. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char convert_help[] =
    "usage: mdpm convert IN -o OUT --store pairs|states [--model MODEL] [--ground FILE]\n"
    "                    [--precision P]\n"
    "\n"
    "Rewrite the metric file IN in the other store (formats/mdpm-metric.md):\n"
    "  --store pairs    D for every pair of pairs; from a states store it is derived\n"
    "                   with the runtime's solver (docs/runtime.md)\n"
    "  --store states   d*, d0, rewards and transition rows: needs --model MODEL, the\n"
    "                   model IN was compiled from (its hash must match), and for a\n"
    "                   metric with a user ground distance --ground FILE\n"
    "  --precision P    f32, u16 or u8 (default: IN's).  Values are re-encoded from\n"
    "                   what IN stores, so a second quantization may add its error\n"
    "  -o, --output OUT the file to write, atomically ('-' for stdout)\n"
    "\n"
    "Example: mdpm convert grid.mdpm -o grid-s.mdpm --store states --model examples/grid.mdp\n"
    "\n"
    "Exit status: 0 written; 1 unreadable or invalid IN, I/O; 2 usage error, a\n"
    "model that does not match IN.\n";

static int parse_prec(const char *s)
{
    return !strcmp(s, "f32") ? MDPM_PREC_F32 : !strcmp(s, "u16") ? MDPM_PREC_U16 : !strcmp(s, "u8") ? MDPM_PREC_U8 : 0;
}

/* The metric as the view v stores it, its values decoded into d and D
 * (np pairs of pairs: 0 for a states store's output). */
static void metric_of(const mdpm_rt_metric *v, double *d, double *D, size_t np, mdpm_metric *mt)
{
    uint32_t n = v->n_states, N = v->n_pairs;
    mdpm_metric_of_view(v, d, D, mt);
    for (uint32_t x = 0, k = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++)
            d[k++] = (double)mdpm_rt_state_dist(v, x, y);
    for (uint32_t i = 0, k = 0; k < np; i++)
        for (uint32_t j = i + 1; j < N; j++)
            D[k++] = (double)mdpm_rt_pair_dist(v, i, j);
}

int cmd_convert(int argc, char **argv)
{
    cli_args a;
    const char *opt, *pos, *in = NULL, *out = NULL, *model_path = NULL, *ground = NULL;
    int store = -1, precision = 0;
    cli_init(&a, "convert", argc, argv);
    while (cli_next(&a, &opt, &pos)) {
        if (pos) {
            if (in)
                cli_usage_error("convert", "more than one IN given");
            in = pos;
        } else if (cli_is(opt, "--help", "-h")) {
            fputs(convert_help, stdout);
            return EXIT_OK;
        } else if (cli_is(opt, "--output", "-o")) {
            out = cli_value(&a);
        } else if (cli_is(opt, "--store", NULL)) {
            const char *v = cli_value(&a);
            store = !strcmp(v, "pairs") ? MDPM_STORE_PAIRS : !strcmp(v, "states") ? MDPM_STORE_STATES : -2;
            if (store == -2)
                cli_usage_error("convert", "--store must be pairs or states, got '%s'", v);
        } else if (cli_is(opt, "--model", NULL)) {
            model_path = cli_value(&a);
        } else if (cli_is(opt, "--ground", NULL)) {
            ground = cli_value(&a);
        } else if (cli_is(opt, "--precision", NULL)) {
            const char *v = cli_value(&a);
            if (!(precision = parse_prec(v)))
                cli_usage_error("convert", "--precision must be f32, u16 or u8, got '%s'", v);
        } else {
            cli_unknown_option(&a);
        }
    }
    if (!in)
        cli_usage_error("convert", "no IN given");
    if (!out)
        cli_usage_error("convert", "no output file given (-o OUT)");
    if (store < 0)
        cli_usage_error("convert", "give --store pairs or --store states");
    if (store == MDPM_STORE_STATES && !model_path)
        cli_usage_error("convert", "--store states needs --model MODEL (the model IN was compiled from)");
    {
        /* nothing the user gave is overwritten: not IN, the model or the ground */
        const char *inputs[] = {in, model_path, ground};
        static const char *const names[] = {"IN", "--model", "--ground"};
        cli_stdin_once("convert", 3, inputs, names);
        cli_refuse_same_file("convert", out, 3, inputs);
        cli_check_output("convert", "-o", out);
    }

    cli_metric cm;
    if (!cli_metric_load(&cm, in))
        return EXIT_FAIL;
    const mdpm_rt_metric *v = &cm.v;
    mdpm_ctx *ctx = cm.ctx;
    uint32_t n = v->n_states, na = v->n_actions, N = v->n_pairs;
    size_t ns = (size_t)n * (n - 1) / 2, np = store == MDPM_STORE_PAIRS ? (size_t)N * (N - 1) / 2 : 0;
    int status = EXIT_FAIL, rc;
    mdpm_model *model = NULL;
    double *d = malloc((ns ? ns : 1) * sizeof *d), *D = malloc((np ? np : 1) * sizeof *D), *gm = NULL;
    char **sn = calloc(n, sizeof *sn), **an = calloc(na, sizeof *an);
    uint8_t *buf = NULL;
    size_t len = 0;
    if (!d || !D || !sn || !an) {
        fprintf(stderr, "mdpm convert: out of memory\n");
        goto done;
    }
    /* The metric as IN stores it. */
    mdpm_metric mt;
    metric_of(v, d, D, np, &mt);

    /* Names as IN has them. */
    mdpm_model names;
    memset(&names, 0, sizeof names);
    names.n_states = n;
    names.n_actions = na;
    if (v->state_names) {
        for (uint32_t x = 0; x < n; x++)
            sn[x] = (char *)mdpm_rt_state_name(v, x);
        for (uint32_t b = 0; b < na; b++)
            an[b] = (char *)mdpm_rt_action_name(v, b);
        names.state_names = sn;
        names.action_names = an;
    }

    mdpm_encode_opts eo;
    mdpm_encode_opts_default(&eo);
    eo.precision = precision ? precision : (int)v->precision;
    eo.store = store;
    eo.names = v->state_names ? &names : NULL;
    if (store == MDPM_STORE_STATES) {
        rc = mdpm_model_load(ctx, model_path, NULL, &model);
        if (rc) {
            mdpm_diag_print(ctx, stderr);
            status = rc == MDPM_ERR_IO || rc == MDPM_ERR_NOMEM ? EXIT_FAIL : EXIT_USAGE;
            goto done;
        }
        if (model->n_states != n || model->n_actions != na || model->source_hash != mt.model_hash) {
            fprintf(stderr, "mdpm convert: %s is not the model %s was compiled from (%s)\n", model_path, in,
                    model->n_states != n || model->n_actions != na ? "counts differ" : "hash differs");
            status = EXIT_USAGE;
            goto done;
        }
        if (mt.ground == MDPM_GROUND_FILE) {
            if (!ground) {
                fprintf(stderr, "mdpm convert: %s has a user ground distance: give it with --ground FILE\n", in);
                status = EXIT_USAGE;
                goto done;
            }
            gm = calloc((size_t)n * n + 1, sizeof *gm);
            if (!gm || (rc = mdpm_ground_load(ctx, ground, model, gm))) {
                if (gm)
                    mdpm_diag_print(ctx, stderr);
                status = EXIT_USAGE;
                goto done;
            }
            eo.ground_matrix = gm;
        }
        eo.model = model;
    }
    rc = mdpm_metric_encode_opts(ctx, &mt, &eo, &buf, &len);
    if (rc) {
        fprintf(stderr, "mdpm convert: %s\n", mdpm_last_diag(ctx)->message);
        goto done;
    }
    if (mdpm_write_atomic(ctx, out, buf, len)) {
        mdpm_diag_print(ctx, stderr);
        goto done;
    }
    status = EXIT_OK;
done:
    if (buf)
        mdpm_buffer_free(ctx, buf, len);
    mdpm_model_free(ctx, model);
    free(d);
    free(D);
    free(gm);
    free(sn);
    free(an);
    cli_metric_close(&cm);
    return status;
}

/* SPDX-License-Identifier: MIT */
/* cmd_gen.c -- `mdpm gen`: seeded models in Cassandra format. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char gen_help[] =
    "usage: mdpm gen random   [--states N|LO:HI] [--actions N|LO:HI] [--branch F|LO:HI] [--seed S] [-o OUT]\n"
    "       mdpm gen grid     --width W --height H [--slip P] [-o OUT]\n"
    "       mdpm gen clusters [--link P] [-o OUT]\n"
    "\n"
    "Write a model in Cassandra MDP format (formats/cassandra-mdp.md) to OUT\n"
    "(atomically) or standard output.  docs/generators.md defines each family.\n"
    "  random    the paper's random MDPs: defaults --states 20:60 --actions 4:10\n"
    "            --branch 0.2:0.4; a range is drawn from with the seed\n"
    "  grid      a W x H grid world, actions up/down/left/right; --slip P (default 0)\n"
    "            moves perpendicular with probability P (P/2 each side)\n"
    "  clusters  eight 3x3 clusters (72 states) joined by doors crossed with\n"
    "            probability --link (default 0.3); actions up/down/left/right/noop\n"
    "--seed S (default 1): the same seed gives the same file, byte for byte.\n"
    "-o, --output OUT: the file (default: standard output).  A model holds\n"
    "states^2 x actions <= 2^31 transition entries (a grid: at most 23170 cells).\n"
    "\n"
    "Example: mdpm gen random --states 50 --actions 10 --seed 3 -o r50.mdp\n"
    "\n"
    "Exit status: 0 written; 1 out of memory, I/O; 2 usage error, a model\n"
    "beyond the limits.\n";

/* "X" or "LO:HI": *lo_s and *hi_s get the two halves (the same for "X"). */
static void split_range(cli_args *a, const char *s, char *lo_s, size_t cap, const char **hi_s)
{
    const char *colon = strchr(s, ':');
    size_t k = colon ? (size_t)(colon - s) : strlen(s);
    if (k >= cap)
        cli_usage_error(a->cmd, "bad range '%s'", s);
    memcpy(lo_s, s, k);
    lo_s[k] = 0;
    *hi_s = colon ? colon + 1 : s;
}

static void range_u32(cli_args *a, const char *s, uint32_t *lo, uint32_t *hi)
{
    char buf[64];
    const char *h;
    split_range(a, s, buf, sizeof buf, &h);
    *lo = cli_u32(a, buf);
    *hi = cli_u32(a, h);
    if (*lo > *hi)
        cli_usage_error(a->cmd, "range '%s' is empty", s);
}

static void range_d(cli_args *a, const char *s, double *lo, double *hi)
{
    char buf[64];
    const char *h;
    split_range(a, s, buf, sizeof buf, &h);
    *lo = cli_double(a, buf);
    *hi = cli_double(a, h);
    if (*lo > *hi)
        cli_usage_error(a->cmd, "range '%s' is empty", s);
}

int cmd_gen(int argc, char **argv)
{
    if (argc < 2) {
        fputs(gen_help, stderr);
        return EXIT_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        fputs(gen_help, stdout);
        return EXIT_OK;
    }
    const char *kind = argv[1], *out = NULL;
    if (strcmp(kind, "random") && strcmp(kind, "grid") && strcmp(kind, "clusters"))
        cli_usage_error("gen", "unknown family '%s' (random, grid or clusters)", kind);
    uint32_t slo = 20, shi = 60, alo = 4, ahi = 10, w = 0, h = 0;
    double blo = 0.2, bhi = 0.4, slip = 0, link = 0.3;
    uint64_t seed = 1;
    cli_args a;
    const char *opt, *pos;
    cli_init(&a, "gen", argc - 1, argv + 1);
    while (cli_next(&a, &opt, &pos)) {
        if (pos)
            cli_usage_error("gen", "unexpected argument '%s'", pos);
        else if (cli_is(opt, "--help", "-h")) {
            fputs(gen_help, stdout);
            return EXIT_OK;
        } else if (cli_is(opt, "--output", "-o"))
            out = cli_value(&a);
        else if (cli_is(opt, "--seed", NULL))
            seed = cli_u32(&a, cli_value(&a));
        else if (!strcmp(kind, "random") && cli_is(opt, "--states", NULL))
            range_u32(&a, cli_value(&a), &slo, &shi);
        else if (!strcmp(kind, "random") && cli_is(opt, "--actions", NULL))
            range_u32(&a, cli_value(&a), &alo, &ahi);
        else if (!strcmp(kind, "random") && cli_is(opt, "--branch", NULL))
            range_d(&a, cli_value(&a), &blo, &bhi);
        else if (!strcmp(kind, "grid") && cli_is(opt, "--width", NULL))
            w = cli_u32(&a, cli_value(&a));
        else if (!strcmp(kind, "grid") && cli_is(opt, "--height", NULL))
            h = cli_u32(&a, cli_value(&a));
        else if (!strcmp(kind, "grid") && cli_is(opt, "--slip", NULL))
            slip = cli_double(&a, cli_value(&a));
        else if (!strcmp(kind, "clusters") && cli_is(opt, "--link", NULL))
            link = cli_double(&a, cli_value(&a));
        else
            cli_unknown_option(&a);
    }
    cli_check_output("gen", "-o", out);
    if (!strcmp(kind, "grid") && (w == 0 || h == 0))
        cli_usage_error("gen", "grid needs --width and --height (>= 1)");
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx)
        return EXIT_FAIL;
    mdpm_model *m = NULL;
    int rc;
    if (!strcmp(kind, "random")) {
        /* draw the sizes from their ranges with the same seeded stream */
        uint64_t s = seed ^ 0xA5A5A5A5DEADBEEFull;
        uint32_t n = slo + mdpm_rng_below(&s, shi - slo + 1);
        uint32_t na = alo + mdpm_rng_below(&s, ahi - alo + 1);
        rc = mdpm_gen_random(ctx, n, na, blo, bhi, seed, &m);
    } else if (!strcmp(kind, "grid")) {
        rc = mdpm_gen_grid(ctx, w, h, slip, &m);
    } else {
        rc = mdpm_gen_clusters(ctx, link, &m);
    }
    if (rc) {
        int usage = rc == MDPM_ERR_INVAL || rc == MDPM_ERR_LIMIT;
        fprintf(stderr, "mdpm gen: %s\n", mdpm_last_diag(ctx)->message);
        if (usage)
            fputs("Try 'mdpm gen --help'.\n", stderr);
        mdpm_ctx_free(ctx);
        return usage ? EXIT_USAGE : EXIT_FAIL;
    }
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    int status = EXIT_OK;
    if (!f || mdpm_model_write(ctx, m, f) || fclose(f)) {
        fprintf(stderr, "mdpm gen: cannot format the model\n");
        status = EXIT_FAIL;
    } else if (mdpm_write_atomic(ctx, out ? out : "-", text, len)) {
        mdpm_diag_print(ctx, stderr);
        status = EXIT_FAIL;
    }
    free(text);
    mdpm_model_free(ctx, m);
    mdpm_ctx_free(ctx);
    return status;
}

/* cmd_learn.c -- `mdpm classify`, `mdpm query`, `mdpm export-c`: using a metric file. */
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char classify_help[] =
    "usage: mdpm classify METRIC DEMO [--sigma S|auto] [--alpha A] [--names]\n"
    "\n"
    "Generalize a demonstration (formats/demo.md) to every state with the kernel\n"
    "rule of Melo & Lopes, Eqs. (5)-(6):\n"
    "  nhat_a(x) = sum_{i,b} exp(-D((x,a),(x_i,b))/S) n_b(x_i) + A\n"
    "  pi(x,a)   = nhat_a(x) / sum_b nhat_b(x)\n"
    "Prints a header line, then one line per state: state, argmax action (ties to\n"
    "the lowest index), then pi(x,0) ... pi(x,m-1), tab-separated, %.9g.\n"
    "  --sigma S|auto  kernel bandwidth (default auto: leave-one-out likelihood\n"
    "                  over the grid of docs/runtime.md; the choice goes to stderr)\n"
    "  --alpha A       Dirichlet prior per action (default 1e-3)\n"
    "  --names         print state/action names instead of 0-based indices\n"
    "Exit status: 0 ok, 1 invalid metric file, 2 usage error or malformed DEMO.\n";

static const char query_help[] =
    "usage: mdpm query METRIC DEMO [--strategy variance|random|biased|permutation]\n"
    "                  [--seed N] [--sigma S|auto] [--alpha A] [--names]\n"
    "\n"
    "Print the state whose demonstration would teach most next (Section 4.1):\n"
    "  variance     largest posterior variance summed over actions (default)\n"
    "  random       uniform over states not yet demonstrated\n"
    "  biased       like random, weighted by 1/sum_y exp(-d*(x,y)/S): states with\n"
    "               fewer near neighbours first\n"
    "  permutation  the first undemonstrated state of a random permutation\n"
    "--seed (default 1) fixes the random strategies.  --sigma and --alpha as in\n"
    "'mdpm classify'.  Exit status as for classify.\n";

static const char export_help[] =
    "usage: mdpm export-c METRIC [--name IDENT] [-o OUT]\n"
    "\n"
    "Print METRIC as a C source fragment: an 8-byte aligned const array holding\n"
    "the file's bytes and its length, ready to compile into firmware and pass to\n"
    "mdpm_rt_open(&m, IDENT.bytes, IDENT_LEN).  IDENT defaults to the file's base\n"
    "name with non-identifier characters replaced by '_'.  The file is verified\n"
    "first.  -o writes OUT atomically instead of standard output.\n";

typedef struct learn_args {
    const char *metric, *demo;
    double sigma, alpha;
    int sigma_auto, names, strategy;
    uint64_t seed;
} learn_args;

static void parse_learn(const char *cmd, const char *help, int argc, char **argv, learn_args *la,
                        int with_query)
{
    cli_args a;
    const char *opt, *pos;
    memset(la, 0, sizeof *la);
    la->sigma_auto = 1;
    la->alpha = 1e-3;
    la->seed = 1;
    cli_init(&a, cmd, argc, argv);
    while (cli_next(&a, &opt, &pos)) {
        if (pos) {
            if (!la->metric)
                la->metric = pos;
            else if (!la->demo)
                la->demo = pos;
            else
                cli_usage_error(cmd, "unexpected argument '%s'", pos);
        } else if (cli_is(opt, "--help", "-h")) {
            fputs(help, stdout);
            exit(EXIT_OK);
        } else if (cli_is(opt, "--sigma", NULL)) {
            const char *v = cli_value(&a);
            if (!strcmp(v, "auto")) {
                la->sigma_auto = 1;
            } else {
                la->sigma_auto = 0;
                la->sigma = cli_double(&a, v);
                if (!(la->sigma > 0))
                    cli_usage_error(cmd, "--sigma must be > 0 or 'auto', got '%s'", v);
            }
        } else if (cli_is(opt, "--alpha", NULL)) {
            la->alpha = cli_double(&a, cli_value(&a));
            if (!(la->alpha >= 0))
                cli_usage_error(cmd, "--alpha must be >= 0");
        } else if (cli_is(opt, "--names", NULL)) {
            la->names = 1;
        } else if (with_query && cli_is(opt, "--strategy", NULL)) {
            const char *v = cli_value(&a);
            if ((la->strategy = mdpm_query_strategy_parse(v)) < 0)
                cli_usage_error(cmd, "--strategy must be variance, random, biased or permutation, got '%s'", v);
        } else if (with_query && cli_is(opt, "--seed", NULL)) {
            la->seed = cli_u32(&a, cli_value(&a));
        } else {
            cli_usage_error(cmd, "unknown option '%s'", opt);
        }
    }
    if (!la->metric || !la->demo)
        cli_usage_error(cmd, "need METRIC and DEMO");
}

/* Open the metric and read the demonstration; prints errors, returns an exit status. */
static int load_learn(const char *cmd, mdpm_ctx *ctx, learn_args *la, uint8_t **buf, size_t *len,
                      mdpm_rt_metric *v, mdpm_rt_demo *d)
{
    if (cli_open_metric(ctx, la->metric, buf, len, v))
        return EXIT_FAIL;
    int rc = mdpm_demo_alloc(ctx, v, d);
    if (!rc)
        rc = mdpm_demo_load(ctx, la->demo, v, d);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        return rc == MDPM_ERR_IO || rc == MDPM_ERR_NOMEM ? EXIT_FAIL : EXIT_USAGE;
    }
    if (la->sigma_auto) {
        if (d->total == 0) {
            fprintf(stderr, "mdpm %s: %s: the demonstration is empty; --sigma auto needs samples\n", cmd,
                    la->demo);
            return EXIT_USAGE;
        }
        double ll;
        if ((rc = mdpm_sigma_auto(ctx, v, d, la->alpha, &la->sigma, &ll))) {
            fprintf(stderr, "mdpm %s: %s\n", cmd, mdpm_last_diag(ctx)->message);
            return EXIT_USAGE;
        }
        fprintf(stderr, "mdpm %s: sigma auto = %g (leave-one-out log-likelihood %.6g)\n", cmd,
                la->sigma, ll);
    } else if (la->alpha == 0 && d->total == 0) {
        fprintf(stderr, "mdpm %s: empty demonstration with --alpha 0: nothing to classify from\n", cmd);
        return EXIT_USAGE;
    }
    return EXIT_OK;
}

/* What load_learn() acquired, in any state of completion. */
static void learn_close(mdpm_ctx *ctx, mdpm_rt_demo *d, uint8_t *buf, size_t len)
{
    if (!ctx)
        return;
    mdpm_demo_release(ctx, d);
    if (buf)
        mdpm_buffer_free(ctx, buf, len);
    mdpm_ctx_free(ctx);
}

static void put_state(const mdpm_rt_metric *v, uint32_t x, int names)
{
    const char *s = names ? mdpm_rt_state_name(v, x) : NULL;
    if (s)
        fputs(cli_esc(s), stdout);
    else
        printf("%u", x);
}

static void put_action(const mdpm_rt_metric *v, uint32_t a, int names)
{
    const char *s = names ? mdpm_rt_action_name(v, a) : NULL;
    if (s)
        fputs(cli_esc(s), stdout);
    else
        printf("%u", a);
}

int cmd_classify(int argc, char **argv)
{
    learn_args la;
    parse_learn("classify", classify_help, argc, argv, &la, 0);
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    uint8_t *buf = NULL;
    size_t len = 0;
    mdpm_rt_metric v;
    mdpm_rt_demo d = {0};
    int status = ctx ? load_learn("classify", ctx, &la, &buf, &len, &v, &d) : EXIT_FAIL;
    if (status == EXIT_OK) {
        size_t na = v.n_actions;
        mdpm_real *nhat = malloc(2 * na * sizeof *nhat), *pi = nhat ? nhat + na : NULL;
        if (!nhat) {
            fprintf(stderr, "mdpm classify: out of memory\n");
            status = EXIT_FAIL;
        } else {
            printf("state\taction");
            for (uint32_t a = 0; a < v.n_actions; a++) {
                printf("\tp_");
                put_action(&v, a, la.names);
            }
            putchar('\n');
            for (uint32_t x = 0; x < v.n_states && status == EXIT_OK; x++) {
                int best = mdpm_rt_classify(&v, &d, (mdpm_real)la.sigma, (mdpm_real)la.alpha, x, nhat, pi);
                if (best < 0) {
                    fprintf(stderr, "mdpm classify: %s\n", mdpm_strerror(best));
                    status = EXIT_FAIL;
                    break;
                }
                put_state(&v, x, la.names);
                putchar('\t');
                put_action(&v, (uint32_t)best, la.names);
                for (uint32_t a = 0; a < v.n_actions; a++)
                    printf("\t%.9g", (double)pi[a]);
                putchar('\n');
            }
            free(nhat);
            if (fflush(stdout) || ferror(stdout)) {
                fprintf(stderr, "mdpm classify: error writing output\n");
                status = EXIT_FAIL;
            }
        }
    }
    learn_close(ctx, &d, buf, len);
    return status;
}

int cmd_query(int argc, char **argv)
{
    learn_args la;
    parse_learn("query", query_help, argc, argv, &la, 1);
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    uint8_t *buf = NULL;
    size_t len = 0;
    mdpm_rt_metric v;
    mdpm_rt_demo d = {0};
    int status = ctx ? EXIT_OK : EXIT_FAIL;
    if (status == EXIT_OK) {
        /* sigma only matters for the variance and biased strategies */
        if (la.strategy == MDPM_QUERY_RANDOM || la.strategy == MDPM_QUERY_PERMUTATION)
            la.sigma_auto = 0, la.sigma = 1;
        status = load_learn("query", ctx, &la, &buf, &len, &v, &d);
    }
    if (status == EXIT_OK) {
        uint32_t x;
        int rc = mdpm_query(ctx, &v, &d, la.strategy, la.sigma, la.alpha, la.seed, &x);
        if (rc) {
            fprintf(stderr, "mdpm query: %s\n", mdpm_strerror(rc));
            status = EXIT_FAIL;
        } else {
            put_state(&v, x, la.names);
            putchar('\n');
        }
    }
    learn_close(ctx, &d, buf, len);
    return status;
}

int cmd_export_c(int argc, char **argv)
{
    cli_args a;
    const char *opt, *pos, *path = NULL, *name = NULL, *out = NULL;
    cli_init(&a, "export-c", argc, argv);
    while (cli_next(&a, &opt, &pos)) {
        if (pos) {
            if (path)
                cli_usage_error("export-c", "more than one METRIC given");
            path = pos;
        } else if (cli_is(opt, "--help", "-h")) {
            fputs(export_help, stdout);
            return EXIT_OK;
        } else if (cli_is(opt, "--name", NULL)) {
            name = cli_value(&a);
        } else if (cli_is(opt, "--output", "-o")) {
            out = cli_value(&a);
        } else {
            cli_unknown_option(&a);
        }
    }
    if (!path)
        cli_usage_error("export-c", "no METRIC given");
    cli_refuse_same_file("export-c", out, 1, &path);
    char ident[128];
    if (!name) {
        const char *b = strrchr(path, '/');
        b = b ? b + 1 : path;
        size_t k = 0;
        for (; *b && *b != '.' && k + 1 < sizeof ident; b++)
            ident[k++] = isalnum((unsigned char)*b) ? *b : '_';
        ident[k] = 0;
        if (k == 0 || isdigit((unsigned char)ident[0])) {
            memmove(ident + 2, ident, k + 1 < sizeof ident - 2 ? k + 1 : sizeof ident - 3);
            ident[0] = 'm', ident[1] = '_';
            ident[sizeof ident - 1] = 0;
        }
    } else {
        size_t k = strlen(name);
        if (k == 0 || k >= sizeof ident || isdigit((unsigned char)name[0]))
            cli_usage_error("export-c", "--name must be a C identifier, got '%s'", name);
        for (size_t i = 0; i < k; i++)
            if (!isalnum((unsigned char)name[i]) && name[i] != '_')
                cli_usage_error("export-c", "--name must be a C identifier, got '%s'", name);
        memcpy(ident, name, k + 1);
    }
    char upper[128];
    for (size_t i = 0; i <= strlen(ident); i++)
        upper[i] = (char)toupper((unsigned char)ident[i]);

    cli_metric cm;
    if (!cli_metric_load(&cm, path))
        return EXIT_FAIL;
    const mdpm_rt_metric v = cm.v;
    const uint8_t *buf = cm.buf;
    size_t len = cm.len;
    /* A states store: the solver and its workspace. */
    char states_text[1024] = "";
    if (v.states)
        snprintf(states_text, sizeof states_text,
                 "/* States store: open with mdpm_rt_open_states(&metric, %s.bytes, %s_LEN,\n"
                 " * work, sizeof work), work %s_WORKSPACE bytes aligned for a pointer\n"
                 " * (docs/runtime.md); mdpm_rt_open refuses it (MDPM_ERR_STORE). */\n"
                 "#define %s_MAX_SUPPORT %uu\n"
                 "#define %s_WORKSPACE MDPM_RT_STATES_WORKSPACE(%s_MAX_SUPPORT)\n\n",
                 ident, upper, upper, upper, mdpm_rt_max_support(&v), upper, upper);
    /* Build the text in memory so -o can be written atomically. */
    size_t cap = len * 7 + 4096, n = 0; /* 76 characters per 12 bytes */
    char *text = malloc(cap);
    int status = EXIT_OK;
    if (!text) {
        fprintf(stderr, "mdpm export-c: out of memory\n");
        status = EXIT_FAIL;
    } else {
        n += (size_t)snprintf(text + n, cap - n,
                              "/* Generated by mdpm export-c from %s: %u states, %u actions, %s,\n"
                              " * metric file format %u.  Open with\n"
                              " *     mdpm_rt_open(&metric, %s.bytes, %s_LEN);\n"
                              " * The union keeps the bytes 8-byte aligned. */\n"
                              "#include <stdint.h>\n\n"
                              "#define %s_LEN %zuu\n\n%s"
                              "const union {\n    uint8_t bytes[%zu];\n    uint64_t align_;\n} %s = {{",
                              cli_c_comment(path), v.n_states, v.n_actions, cli_precision_name(v.precision),
                              MDPM_FORMAT_MAJOR, ident, upper, upper, len, states_text, len, ident);
        for (size_t i = 0; i < len; i++)
            n += (size_t)snprintf(text + n, cap - n, "%s0x%02x%s", i % 12 ? " " : "\n    ", buf[i],
                                  i + 1 < len ? "," : "");
        n += (size_t)snprintf(text + n, cap - n, "\n}};\n");
        if (out) {
            if (mdpm_write_atomic(cm.ctx, out, text, n)) {
                mdpm_diag_print(cm.ctx, stderr);
                status = EXIT_FAIL;
            }
        } else if (fwrite(text, 1, n, stdout) != n || fflush(stdout)) {
            fprintf(stderr, "mdpm export-c: error writing output\n");
            status = EXIT_FAIL;
        }
        free(text);
    }
    cli_metric_close(&cm);
    return status;
}

/* SPDX-License-Identifier: MIT */
/* cmd_metric.c -- `mdpm inspect`, `mdpm verify`, `mdpm dump`: reading metric files. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char inspect_help[] =
    "usage: mdpm inspect FILE [--json]\n"
    "\n"
    "Summarize a metric file: format version, counts, precision and its worst-case\n"
    "quantization error, compile parameters, iterations and the bound |d - d*|,\n"
    "the solver (pi, or value iteration: fast or reference, which the file does\n"
    "not tell apart);\n"
    "for a states store (compile --store states) also the largest row support, the\n"
    "solver workspace and the bound on |D derived - D compiled| the file states.\n"
    "  --json     one JSON object on stdout instead of the human summary\n"
    "\n"
    "Example: mdpm inspect grid.mdpm --json\n"
    "\n"
    "Exit status: 0 ok, 1 unreadable or invalid file, 2 usage error.\n";

static const char verify_help[] =
    "usage: mdpm verify FILE [--json]\n"
    "\n"
    "Check every count, offset, checksum, self-test field and value of a metric\n"
    "file (formats/mdpm-metric.md).  Prints 'FILE: ok' and exits 0 when valid;\n"
    "otherwise prints 'FILE: reason' on stderr and exits 1.\n"
    "  --json     instead of 'FILE: ok', one JSON object on stdout (docs/cli.md)\n"
    "\n"
    "Example: mdpm verify grid.mdpm\n"
    "\n"
    "Exit status: 0 valid, 1 unreadable or invalid file, 2 usage error.\n";

static const char dump_help[] =
    "usage: mdpm dump FILE (--states | --pairs) [--json]\n"
    "\n"
    "Print distances as tab-separated values with a header line, 0-based indices,\n"
    "every ordered pair including the diagonal, values as %.9g (round-trips f32):\n"
    "  --states   x<TAB>y<TAB>dist            d*(x,y), n*n lines\n"
    "  --pairs    x<TAB>a<TAB>y<TAB>b<TAB>dist  D((x,a),(y,b)), (n*m)^2 lines in\n"
    "             lexicographic order of (x,a,y,b); from a states store D is\n"
    "             derived on the fly (docs/runtime.md)\n"
    "  --json     one JSON object instead: file, kind (states|pairs), states,\n"
    "             actions, dist: the matrix as rows (pairs: index x*m+a)\n"
    "\n"
    "Example: mdpm dump grid.mdpm --states\n"
    "\n"
    "Exit status: 0 ok, 1 unreadable or invalid file, 2 usage error.\n";

/* Parse "CMD FILE [flags]" where the flags are simple switches. */
static const char *one_file(cli_args *a, const char *help, const char *const *flags, int *set)
{
    const char *opt, *pos, *file = NULL;
    while (cli_next(a, &opt, &pos)) {
        if (pos) {
            if (file)
                cli_usage_error(a->cmd, "more than one FILE given");
            file = pos;
            continue;
        }
        if (cli_is(opt, "--help", "-h")) {
            fputs(help, stdout);
            exit(EXIT_OK);
        }
        int k;
        for (k = 0; flags && flags[k]; k++)
            if (!strcmp(opt, flags[k])) {
                set[k] = 1;
                break;
            }
        if (!flags || !flags[k])
            cli_unknown_option(a);
    }
    if (!file)
        cli_usage_error(a->cmd, "no FILE given");
    return file;
}

/* Worst-case |decoded - exact| of the stored values (formats/mdpm-metric.md). */
static double quant_error(uint32_t prec, float scale)
{
    return prec == MDPM_PREC_F32 ? 0.0 : scale / 2.0;
}

static void json_str(const char *s) { cli_json_str(s); }

/* inspect --json's "learner" member: the learner section, or null. */
static void json_learner(const mdpm_rt_metric *v)
{
    mdpm_learner li;
    if (mdpm_learner_read(v, &li) == MDPM_OK) {
        printf(",\"learner\":{\"member\":\"%s\",\"prior\":\"%s\",\"alpha\":%.9g,\"tasks\":%u,"
               "\"score_hops\":%.9g,\"score_pairs\":%.9g,\"score_se\":%.9g,\"hop_max\":%u,\"rows\":[",
               li.row[0].member ? "hops" : "pairs", li.prior ? "labels" : "uniform", li.alpha, li.tasks,
               li.score_hops, li.score_pairs, li.score_se, li.hop_max);
        for (uint32_t r = 0; r < li.rows; r++)
            printf("%s{\"k_max\":%u,\"member\":\"%s\",\"undecided\":%s,\"sigma_hops\":%.9g,"
                   "\"sigma_pairs\":%.9g}", r ? "," : "", li.row[r].k_max, li.row[r].member ? "hops" : "pairs",
                   li.row[r].undecided ? "true" : "false", li.row[r].sigma_hops, li.row[r].sigma_pairs);
        mdpm_rt_goals g;
        int grc = mdpm_rt_goals_open(v, &g);
        if (grc == MDPM_OK)
            printf("],\"goals\":{\"eps\":%.9g}}", (double)g.eps);
        else if (grc == MDPM_ERR_NO_LEARNER)
            printf("],\"goals\":null}");
        else
            printf("],\"goals\":{\"error\":\"%s\"}}", mdpm_strerror(grc));
    } else {
        printf(",\"learner\":null");
    }
}

int cmd_inspect(int argc, char **argv)
{
    cli_args a;
    static const char *const flags[] = {"--json", NULL};
    int set[1] = {0};
    cli_init(&a, "inspect", argc, argv);
    const char *path = one_file(&a, inspect_help, flags, set);
    cli_metric cm;
    if (!cli_metric_load(&cm, path))
        return EXIT_FAIL;
    const mdpm_rt_metric v = cm.v;
    mdpm_file_params si; /* the header's parameters and the states store's */
    mdpm_file_params_get(&v, &si);
    double gamma = si.gamma, cg = si.ground_weight, cr = si.reward_weight, tol = si.tol,
           chg = si.last_change, bound = si.bound;
    uint64_t hash = si.model_hash;
    unsigned major = si.format_major, minor = si.format_minor;
    int bv = si.bound_valid, conv = si.converged;
    if (set[0]) {
        printf("{\"file\":");
        json_str(path);
        printf(",\"format_major\":%u,\"format_minor\":%u,\"bytes\":%u,\"states\":%u,\"actions\":%u,"
               "\"pairs\":%u,\"precision\":\"%s\",\"state_scale\":%.9g,\"pair_scale\":%.9g,"
               "\"state_quant_error\":%.9g,\"pair_quant_error\":%.9g,\"ground\":\"%s\","
               "\"gamma\":%.17g,\"ground_weight\":%.17g,\"reward_weight\":%.17g,\"tol\":%.17g,"
               "\"iterations\":%u,\"last_change\":%.17g,\"bound_valid\":%s,\"bound\":",
               major, minor, v.size, v.n_states, v.n_actions, v.n_pairs, cli_precision_name(v.precision),
               v.state_scale, v.pair_scale, quant_error(v.precision, v.state_scale),
               quant_error(v.precision, v.pair_scale), cli_ground_name(v.ground_kind), gamma, cg, cr,
               tol, v.iterations, chg, bv ? "true" : "false");
        if (bv)
            printf("%.17g", bound);
        else
            printf("null");
        printf(",\"converged\":%s,\"model_hash\":\"%016" PRIx64 "\",\"has_names\":%s",
               conv ? "true" : "false", hash, v.state_names ? "true" : "false");
        int pi = (v.flags & MDPM_FLAG_POLICY_ITERATION) != 0;
        printf(",\"policy_iteration\":%s,\"solver\":\"%s\"", pi ? "true" : "false",
               pi ? "pi" : "fast-or-reference");
        printf(",\"store\":\"%s\"", si.states ? "states" : "pairs");
        if (si.states)
            printf(",\"max_support\":%u,\"successors\":%u,\"workspace_bytes\":%zu,\"prob_tv\":%.9g,"
                   "\"d_error\":%.9g",
                   si.max_support, si.successors, MDPM_RT_STATES_WORKSPACE(si.max_support), si.prob_tv,
                   si.d_error);
        json_learner(&v);
        if (v.state_names) {
            printf(",\"state_names\":[");
            for (uint32_t x = 0; x < v.n_states; x++) {
                if (x)
                    putchar(',');
                json_str(mdpm_rt_state_name(&v, x));
            }
            printf("],\"action_names\":[");
            for (uint32_t x = 0; x < v.n_actions; x++) {
                if (x)
                    putchar(',');
                json_str(mdpm_rt_action_name(&v, x));
            }
            printf("]");
        }
        printf("}\n");
    } else {
        printf("file:           %s (%u bytes, format %u.%u)\n", cli_esc(path), v.size, major, minor);
        printf("model:          %u state%s, %u action%s, %u state-action pair%s (hash %016" PRIx64 ")\n",
               v.n_states, cli_s(v.n_states), v.n_actions, cli_s(v.n_actions), v.n_pairs, cli_s(v.n_pairs), hash);
        printf("precision:      %s", cli_precision_name(v.precision));
        if (v.precision == MDPM_PREC_F32)
            printf(" (relative error <= 2^-24)\n");
        else if (si.states)
            printf(" (state scale %.6g, error <= %.3g)\n", v.state_scale,
                   quant_error(v.precision, v.state_scale));
        else
            printf(" (state scale %.6g, error <= %.3g; pair scale %.6g, error <= %.3g)\n",
                   v.state_scale, quant_error(v.precision, v.state_scale), v.pair_scale,
                   quant_error(v.precision, v.pair_scale));
        if (si.states)
            printf("store:          states: D derived on demand; %u successors, largest row support %u\n"
                   "                (solver workspace %zu bytes); |D derived - D compiled| <= %.3g\n"
                   "                (probabilities within total variation %.3g of the model's)\n",
                   si.successors, si.max_support, MDPM_RT_STATES_WORKSPACE(si.max_support), si.d_error,
                   si.prob_tv);
        else
            printf("store:          pairs: D stored for every pair of pairs\n");
        printf("ground:         %s, weight c_g = %.9g\n", cli_ground_name(v.ground_kind), cg);
        mdpm_learner li;
        if (mdpm_learner_read(&v, &li) == MDPM_OK) {
            printf("learner:        %s kernel, %s prior (alpha %g); simulated accuracy over %u goal tasks:\n"
                   "                hops %.3f, pairs %.3f (standard error of the difference %.3f%s);\n"
                   "                hop distances up to %u\n",
                   li.row[0].member ? "hops" : "pairs", li.prior ? "label-frequency" : "uniform", li.alpha,
                   li.tasks, li.score_hops, li.score_pairs, li.score_se,
                   li.row[0].undecided ? ": undecided, the demonstration's leave-one-out decides" : "",
                   li.hop_max);
            for (uint32_t r = 0; r < li.rows; r++) {
                char upto[48];
                if (li.row[r].k_max == 0xFFFFFFFFu)
                    snprintf(upto, sizeof upto, "%s", r ? "more" : "any number of");
                else
                    snprintf(upto, sizeof upto, "up to %u", li.row[r].k_max);
                printf("                %s demonstrated states: %s, sigma hops %.6g, pairs %.6g\n", upto,
                       li.row[r].member ? "hops" : "pairs", li.row[r].sigma_hops, li.row[r].sigma_pairs);
            }
            mdpm_rt_goals g;
            int grc = mdpm_rt_goals_open(&v, &g);
            if (grc == MDPM_OK)
                printf("goals:          a goal table (format 1.3): the optimal actions of \"reward 1 in g\" for\n"
                       "                all %u states g, error rate %g; classify's leave-one-out chooses\n"
                       "                between it and the kernel above\n", v.n_states, (double)g.eps);
            else if (grc == MDPM_ERR_NO_LEARNER)
                printf("goals:          none (models of more than %u states, or a format 1.2 writer)\n",
                       MDPM_GOALS_MAX_STATES);
            else
                printf("goals:          malformed goal table: %s\n", mdpm_strerror(grc));
        } else {
            printf("learner:        none (the paper's rule, Eqs. 5-6; compiled with --learner paper or\n"
                   "                by a format 1.0/1.1 writer)\n");
        }
        printf("reward weight:  c_r = %.9g\n", cr);
        printf("gamma:          %.9g\n", gamma);
        printf("iterations:     %u (%s), last change %.6g\n", v.iterations,
               conv ? "converged" : "stopped by --max-iter", chg);
        /* flag bit 3 is all a file says of its solver: fast and reference
         * write the same kind of file (and values within 1e-9) */
        printf("solver:         %s\n", v.flags & MDPM_FLAG_POLICY_ITERATION
                                            ? "policy iteration (pi: --solver pi, or auto's pick)"
                                            : "value iteration (fast: --solver fast, or auto's pick;\n"
                                              "                or reference: the file does not tell those two apart)");
        if (bv)
            printf("bound:          |d - d*| <= %.6g (tolerance %.6g)\n", bound, tol);
        else if (v.iterations == 0)
            printf("bound:          none (no iteration: D is one step from the ground distance)\n");
        else
            printf("bound:          none (gamma = 1; stopped on change <= %.6g)\n", tol);
        if (v.state_names) {
            printf("states:        ");
            for (uint32_t x = 0; x < v.n_states && x < 8; x++)
                printf(" %s", cli_esc(mdpm_rt_state_name(&v, x)));
            printf("%s\nactions:       ", v.n_states > 8 ? " ..." : "");
            for (uint32_t x = 0; x < v.n_actions && x < 8; x++)
                printf(" %s", cli_esc(mdpm_rt_action_name(&v, x)));
            printf("%s\n", v.n_actions > 8 ? " ..." : "");
        }
    }
    cli_metric_close(&cm);
    return EXIT_OK;
}

int cmd_verify(int argc, char **argv)
{
    cli_args a;
    static const char *const flags[] = {"--json", NULL};
    int set[1] = {0};
    cli_init(&a, "verify", argc, argv);
    const char *path = one_file(&a, verify_help, flags, set);
    cli_metric cm;
    if (!cli_metric_load(&cm, path))
        return EXIT_FAIL;
    const mdpm_rt_metric v = cm.v;
    mdpm_file_params fp;
    mdpm_file_params_get(&v, &fp);
    if (set[0]) {
        printf("{\"file\":");
        cli_json_str(path);
        printf(",\"valid\":true,\"format_major\":%u,\"format_minor\":%u,\"states\":%u,\"actions\":%u,"
               "\"precision\":\"%s\",\"store\":\"%s\"}\n",
               fp.format_major, fp.format_minor, v.n_states, v.n_actions,
               cli_precision_name(v.precision), v.states ? "states" : "pairs");
        cli_metric_close(&cm);
        return EXIT_OK;
    }
    printf("%s: ok (format %u, %u state%s, %u action%s, %s, %s store)\n", cli_esc(path), MDPM_FORMAT_MAJOR,
           v.n_states, cli_s(v.n_states), v.n_actions, cli_s(v.n_actions), cli_precision_name(v.precision), v.states ? "states" : "pairs");
    cli_metric_close(&cm);
    return EXIT_OK;
}

int cmd_dump(int argc, char **argv)
{
    cli_args a;
    static const char *const flags[] = {"--states", "--pairs", "--json", NULL};
    int set[3] = {0, 0, 0};
    cli_init(&a, "dump", argc, argv);
    const char *path = one_file(&a, dump_help, flags, set);
    if (set[0] + set[1] != 1)
        cli_usage_error("dump", "give exactly one of --states and --pairs");
    cli_metric cm;
    if (!cli_metric_load(&cm, path))
        return EXIT_FAIL;
    const mdpm_rt_metric v = cm.v;
    static char obuf[1 << 16];
    setvbuf(stdout, obuf, _IOFBF, sizeof obuf);
    if (set[2]) {
        /* the same values as the text, as rows of a matrix */
        uint32_t k = set[0] ? v.n_states : v.n_pairs;
        printf("{\"file\":");
        cli_json_str(path);
        printf(",\"kind\":\"%s\",\"states\":%u,\"actions\":%u,\"dist\":[", set[0] ? "states" : "pairs",
               v.n_states, v.n_actions);
        for (uint32_t i = 0; i < k; i++) {
            printf("%s[", i ? "," : "");
            for (uint32_t j = 0; j < k; j++)
                printf("%s%.9g", j ? "," : "",
                       set[0] ? (double)mdpm_rt_state_dist(&v, i, j) : (double)mdpm_rt_pair_dist(&v, i, j));
            putchar(']');
        }
        printf("]}\n");
    } else if (set[0]) {
        printf("x\ty\tdist\n");
        for (uint32_t x = 0; x < v.n_states; x++)
            for (uint32_t y = 0; y < v.n_states; y++)
                printf("%u\t%u\t%.9g\n", x, y, (double)mdpm_rt_state_dist(&v, x, y));
    } else {
        uint32_t m = v.n_actions;
        printf("x\ta\ty\tb\tdist\n");
        for (uint32_t i = 0; i < v.n_pairs; i++)
            for (uint32_t j = 0; j < v.n_pairs; j++)
                printf("%u\t%u\t%u\t%u\t%.9g\n", i / m, i % m, j / m, j % m,
                       (double)mdpm_rt_pair_dist(&v, i, j));
    }
    int bad = fflush(stdout) != 0 || ferror(stdout);
    cli_metric_close(&cm);
    if (bad) {
        fprintf(stderr, "mdpm dump: error writing output\n");
        return EXIT_FAIL;
    }
    return EXIT_OK;
}

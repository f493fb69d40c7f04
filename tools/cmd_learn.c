/* SPDX-License-Identifier: MIT */
/* cmd_learn.c -- `mdpm classify`, `mdpm query`: learning from a demonstration with a metric file. */
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "layout.h"

static const char classify_help[] =
    "usage: mdpm classify METRIC DEMO [--learner auto|paper|hops] [--sigma S|auto]\n"
    "                     [--alpha A] [--names] [--layout COLSxROWS] [--svg FILE] [--json]\n"
    "\n"
    "Generalize a demonstration (formats/demo.md) to every state.  By default with\n"
    "the file's default learner (docs/runtime.md): the kernel mdpm compile chose by\n"
    "simulating tasks on the model, either the paper's pairs kernel or the hops\n"
    "kernel (the same action at states near in the model's graph),\n"
    "  nhat_a(x) = sum_i k((x,a),(x_i,b_i)) n_i + alpha_a,  pi(x,a) = nhat_a(x) / sum_b nhat_b(x)\n"
    "with alpha spread like the demonstrated labels.  A file with a goal table\n"
    "(format 1.3) also holds every state's \"reward 1 there\" task solved: when\n"
    "leave-one-out on the demonstration (two states or more) finds that a posterior\n"
    "over those goals explains its labels better than the kernel, that posterior's\n"
    "mixture classifies instead (the goal member).  --sigma or --learner paper\n"
    "(and a file without a learner section) use the rule of Melo & Lopes, Eqs. (5)-(6):\n"
    "  nhat_a(x) = sum_{i,b} exp(-D((x,a),(x_i,b))/S) n_b(x_i) + A\n"
    "Prints a header line, then one line per state: state, the action of largest\n"
    "pi ('?' when two or more actions share it within 1e-12 and differ in effect:\n"
    "no decision; tied actions that are one action in effect, D = 0 between them,\n"
    "print the first), then pi(x,0) ... pi(x,m-1), tab-separated, %.12g; every row\n"
    "sums to 1.  What was used and why goes to stderr, with a warning when most rows\n"
    "are near uniform or demonstrated states are outvoted.\n"
    "  --learner L     auto (default): the file's learner, the paper's rule when it\n"
    "                  has none; paper: the paper's rule; hops: the hops kernel\n"
    "  --sigma S|auto  the paper's rule at bandwidth S, or auto: the leave-one-out\n"
    "                  likelihood over the grid of docs/runtime.md, raised to twice\n"
    "                  the mean nearest-neighbour distance of the demonstrated states,\n"
    "                  and when half the states or more are demonstrated halved until\n"
    "                  each keeps its label (with --learner hops: S in hops)\n"
    "  --alpha A       prior mass per action, 0 <= A <= 1e200 (default 1e-3, or the\n"
    "                  file learner's)\n"
    "  --names         print state/action names instead of 0-based indices\n"
    "  --json          one JSON object on stdout instead of the TSV: the rule used\n"
    "                  and every state's action and probabilities (docs/cli.md)\n"
    "  --layout CxR    print the policy as C columns x R rows of arrows instead\n"
    "                  (state x at row x/C, column x%C; C x R must be the number\n"
    "                  of states; [ ] marks demonstrated states, ? a tie; a\n"
    "                  legend line when two actions' first letters collide)\n"
    "  --svg FILE      also draw that grid as SVG, each cell shaded by its top\n"
    "                  probability (needs --layout; written atomically)\n"
    "\n"
    "Example: mdpm classify grid.mdpm examples/grid.demo --layout 4x4\n"
    "\n"
    "Exit status: 0 ok, 1 invalid metric file, 2 usage error or malformed DEMO.\n";

static const char query_help[] =
    "usage: mdpm query METRIC DEMO [--strategy eer|variance|random|biased|permutation|runtime]\n"
    "                  [--top K] [--seed N] [--learner L] [--sigma S|auto] [--alpha A] [--names]\n"
    "                  [--json]\n"
    "\n"
    "Print the state whose demonstration would teach most next (Section 4.1).  No\n"
    "strategy but runtime asks about a demonstrated state while others remain, nor about a\n"
    "state whose actions are all equivalent (D((x,a),(x,b)) = 0: an absorbing goal).\n"
    "  eer          (default) one-step expected error reduction: the state whose\n"
    "               answer, drawn from the current posterior, most reduces the\n"
    "               expected number of misclassified states sum_y (1 - max_b pi(y,b));\n"
    "               the score is that reduction (negative: the answer is expected to\n"
    "               unsettle more states than it settles).  When the goal member serves\n"
    "               (stderr says so): the state whose answer is least certain, scored\n"
    "               by its expected error 1 - max_a pi(x,a), from 0 to 1\n"
    "  variance     largest posterior variance summed over actions (the paper's;\n"
    "               loses to a random order in docs/results.md)\n"
    "  random       uniform over the eligible states\n"
    "  biased       like random, weighted by 1/sum_y exp(-d*(x,y)/S): states with\n"
    "               fewer near neighbours first\n"
    "  permutation  the first eligible state of a random permutation\n"
    "  runtime      what firmware asks: mdpm_rt_query, the variance rule over every\n"
    "               state (demonstrated and absorbing ones too; one state)\n"
    "  --top K      print the K best states, one per line, with their scores\n"
    "               (state TAB score; random and biased draw K without replacement)\n"
    "  --json       one JSON object on stdout: the strategy and the states with\n"
    "               their scores (docs/cli.md)\n"
    "--seed (default 1) fixes the random strategies.  --learner, --sigma and --alpha\n"
    "as in 'mdpm classify'; with the default learner eer's error model adds 3\n"
    "pseudo-counts per action (docs/runtime.md).  DEMO may be empty.\n"
    "\n"
    "Example: mdpm query grid.mdpm examples/grid.demo --top 3\n"
    "\n"
    "Exit status: 0 ok, 1 invalid metric file, 2 usage error or malformed DEMO.\n";

/* alpha above this would overflow n_actions * alpha (and print rows of 0) */
#define ALPHA_MAX 1e200

enum { LEARNER_AUTO, LEARNER_PAPER, LEARNER_HOPS };

typedef struct learn_args {
    const char *metric, *demo, *layout, *svg;
    double sigma, alpha;
    int sigma_auto, sigma_given, alpha_given, names, strategy, learner, json;
    mdpm_rt_learner rl; /* what classify and query use (load_learn) */
    mdpm_learner_why why; /* with the file's learner: why, and the tie-break */
    int from_file;
    uint32_t top;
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
    la->strategy = MDPM_QUERY_DEFAULT;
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
        } else if (cli_is(opt, "--learner", NULL)) {
            const char *v = cli_value(&a);
            if (!strcmp(v, "auto"))
                la->learner = LEARNER_AUTO;
            else if (!strcmp(v, "paper"))
                la->learner = LEARNER_PAPER;
            else if (!strcmp(v, "hops"))
                la->learner = LEARNER_HOPS;
            else
                cli_usage_error(cmd, "--learner must be auto, paper or hops, got '%s'", v);
        } else if (cli_is(opt, "--sigma", NULL)) {
            const char *v = cli_value(&a);
            la->sigma_given = 1;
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
            la->alpha_given = 1;
            if (!(la->alpha >= 0 && la->alpha <= ALPHA_MAX))
                cli_usage_error(cmd, "--alpha must be in [0, 1e200], got %g", la->alpha);
        } else if (cli_is(opt, "--names", NULL)) {
            la->names = 1;
        } else if (cli_is(opt, "--json", NULL)) {
            la->json = 1;
        } else if (!with_query && cli_is(opt, "--layout", NULL)) {
            la->layout = cli_value(&a);
        } else if (!with_query && cli_is(opt, "--svg", NULL)) {
            la->svg = cli_value(&a);
        } else if (with_query && cli_is(opt, "--strategy", NULL)) {
            const char *v = cli_value(&a);
            if ((la->strategy = mdpm_query_strategy_parse(v)) < 0)
                cli_usage_error(cmd, "--strategy must be eer, variance, random, biased, permutation or runtime, got '%s'", v);
        } else if (with_query && cli_is(opt, "--seed", NULL)) {
            la->seed = cli_u32(&a, cli_value(&a));
        } else if (with_query && cli_is(opt, "--top", NULL)) {
            la->top = (uint32_t)cli_uint(&a, cli_value(&a), 1, 0xFFFFFFFFu);
        } else {
            cli_unknown_option(&a);
        }
    }
    if (!la->metric || !la->demo)
        cli_usage_error(cmd, "need METRIC and DEMO");
    if (la->svg && !la->layout)
        cli_usage_error(cmd, "--svg needs --layout COLSxROWS");
    if (la->json && la->layout)
        cli_usage_error(cmd, "--json and --layout: give one");
    if (la->layout) {
        uint32_t c, r;
        layout_parse(cmd, la->layout, 0, &c, &r);
    }
    {
        /* standard input read once; nothing the user gave is overwritten */
        const char *inputs[] = {la->metric, la->demo};
        static const char *const names[] = {"METRIC", "DEMO"};
        cli_stdin_once(cmd, 2, inputs, names);
        cli_refuse_same_file(cmd, la->svg, 2, inputs);
        cli_check_output(cmd, "--svg", la->svg);
    }
}

/* Open the metric and read the demonstration; prints errors, returns an exit status. */
static int load_learn(const char *cmd, mdpm_ctx *ctx, learn_args *la, uint8_t **buf, size_t *len,
                      mdpm_rt_metric *v, mdpm_rt_demo *d)
{
    if (cli_open_metric(ctx, la->metric, buf, len, v))
        return EXIT_FAIL;
    if (la->layout) {
        uint32_t c, r;
        layout_parse(cmd, la->layout, v->n_states, &c, &r);
    }
    int rc = mdpm_demo_alloc(ctx, v, d);
    if (!rc)
        rc = mdpm_demo_load(ctx, la->demo, v, d);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        return rc == MDPM_ERR_IO || rc == MDPM_ERR_NOMEM ? EXIT_FAIL : EXIT_USAGE;
    }
    /* The default learner: the file's, unless --sigma or --learner asks
     * for the paper's rule (exactly the rule of format 1.0/1.1 files). */
    int from_file = la->learner == LEARNER_HOPS || (la->learner == LEARNER_AUTO && !la->sigma_given);
    if (from_file && !v->learner) {
        if (la->learner == LEARNER_HOPS) {
            fprintf(stderr, "mdpm %s: --learner hops needs a file with a learner section (format 1.2: "
                    "mdpm compile without --learner paper)\n", cmd);
            return EXIT_USAGE;
        }
        from_file = 0;
        mdpm_file_params fp;
        mdpm_file_params_get(v, &fp);
        fprintf(stderr, "mdpm %s: %s has no learner section (format 1.%u): the paper's rule, Eqs. (5)-(6)\n",
                cmd, cli_esc(la->metric), fp.format_minor);
    }
    if (from_file) {
        mdpm_learner_why why;
        int rc = mdpm_learner_pick(ctx, v, d, &why);
        if (rc) {
            fprintf(stderr, "mdpm %s: %s\n", cmd, mdpm_strerror(rc));
            return EXIT_FAIL;
        }
        la->rl = why.l;
        la->from_file = 1;
        if (la->learner == LEARNER_HOPS && la->rl.member != MDPM_MEMBER_HOPS) {
            /* the row's own hops bandwidth */
            la->rl.member = MDPM_MEMBER_HOPS;
            la->rl.sigma = (mdpm_real)why.sigma_hops;
        }
        if (la->sigma_given)
            la->rl.sigma = (mdpm_real)la->sigma;
        if (la->alpha_given)
            la->rl.alpha = (mdpm_real)la->alpha;
        if (why.goals && (la->learner == LEARNER_HOPS || la->sigma_given || la->alpha_given ||
                          (strcmp(cmd, "classify") && la->strategy != MDPM_QUERY_EER))) {
            /* a kernel asked for by flag, or a query strategy other than the
             * default (they score kernels): the goal member stands down */
            mdpm_learner_why_free(ctx, &why);
        }
        la->why = why;
        la->why.l = la->rl;
        if (la->rl.alpha == 0 && d->total == 0) {
            fprintf(stderr, "mdpm %s: empty demonstration with --alpha 0: nothing to classify from\n", cmd);
            return EXIT_USAGE;
        }
        double sh = why.score_hops, sp = why.score_pairs, se = why.score_se;
        char because[400];
        if (la->learner == LEARNER_HOPS)
            snprintf(because, sizeof because, "--learner hops");
        else if (why.challenged)
            snprintf(because, sizeof because, "mdpm compile's simulation could not tell the kernels "
                     "apart (hops %.3f, pairs %.3f correct, standard error %.3f), so leave-one-out on "
                     "the %u demonstrated state%s decided: label probability hops %.4g, pairs %.4g",
                     sh, sp, se, why.states, cli_s(why.states), why.loo_hops, why.loo_pairs);
        else
            snprintf(because, sizeof because, "mdpm compile simulated goal tasks on the model: hops "
                     "kernel %.3f vs pairs kernel %.3f correct (standard error %.3f)%s; this sigma for "
                     "%u demonstrated state%s", sh, sp, se,
                     why.undecided ? ", too close to call but one state cannot be left out" : "",
                     why.states, why.states == 1 ? "" : "s");
        if (why.goals) {
            fprintf(stderr, "mdpm %s: learner = goals: which \"reward 1 in state g\" task the demonstration "
                    "follows (a posterior over every g, error rate %g); leave-one-out on the %u demonstrated "
                    "states gave its labels a higher likelihood than the %s kernel, sigma %.9g%s, %s prior "
                    "(alpha %g), that mdpm compile's simulation chose\n", cmd, (double)why.g.eps, why.states,
                    la->rl.member == MDPM_MEMBER_HOPS ? "hops" : "pairs", (double)la->rl.sigma,
                    la->rl.member == MDPM_MEMBER_HOPS ? " hops" : "",
                    la->rl.prior == MDPM_PRIOR_LABELS ? "label-frequency" : "uniform", (double)la->rl.alpha);
            return EXIT_OK;
        }
        fprintf(stderr, "mdpm %s: learner = %s, sigma %.9g%s, %s prior (alpha %g)%s: %s\n", cmd,
                la->rl.member == MDPM_MEMBER_HOPS ? "hops kernel (the same action nearby)"
                                                  : "pairs kernel (the paper's D)",
                (double)la->rl.sigma, la->rl.member == MDPM_MEMBER_HOPS ? " hops" : "",
                la->rl.prior == MDPM_PRIOR_LABELS ? "label-frequency" : "uniform", (double)la->rl.alpha,
                la->sigma_given ? " (--sigma)" : "", because);
        return EXIT_OK;
    }
    la->rl.member = MDPM_MEMBER_PAIRS;
    la->rl.prior = MDPM_PRIOR_UNIFORM;
    if (la->sigma_auto) {
        mdpm_sigma_choice c;
        if ((rc = mdpm_sigma_choose(ctx, v, d, la->alpha, &c))) {
            fprintf(stderr, "mdpm %s: %s\n", cmd, mdpm_last_diag(ctx)->message);
            return rc == MDPM_ERR_NOMEM ? EXIT_FAIL : EXIT_USAGE;
        }
        la->sigma = c.sigma;
        /* the shortest text that reads back as the same double, so that
         * --sigma with it reproduces the output exactly */
        char sg[32];
        for (int prec = 6; prec <= 17; prec++) {
            snprintf(sg, sizeof sg, "%.*g", prec, c.sigma);
            if (strtod(sg, NULL) == c.sigma)
                break;
        }
        if (c.floored && c.halved)
            fprintf(stderr, "mdpm %s: sigma auto = %s (the larger of the spacing %.6g and the "
                    "leave-one-out choice, halved %u time%s: half of the states or more are "
                    "demonstrated, and each keeps its label; leave-one-out alone chose %g, "
                    "log-likelihood %.6g)\n", cmd, sg, c.floor, c.halved, cli_s(c.halved), c.loo_sigma, c.loo_ll);
        else if (c.floored)
            fprintf(stderr, "mdpm %s: sigma auto = %s (the demonstration's spacing, twice the mean "
                    "nearest-neighbour d*; leave-one-out alone chose %g, log-likelihood %.6g)\n", cmd,
                    sg, c.loo_sigma, c.loo_ll);
        else if (c.floor == 0)
            fprintf(stderr, "mdpm %s: sigma auto = %s (%s: every sigma explains it equally, "
                    "log-likelihood %.6g; the largest grid value)\n", cmd, sg,
                    d->total ? "one demonstrated state" : "empty demonstration", c.loo_ll);
        else
            fprintf(stderr, "mdpm %s: sigma auto = %s (leave-one-out log-likelihood %.6g; at or above "
                    "the demonstration's spacing %.6g)\n", cmd, sg, c.loo_ll, c.floor);
    } else if (la->alpha == 0 && d->total == 0) {
        fprintf(stderr, "mdpm %s: empty demonstration with --alpha 0: nothing to classify from\n", cmd);
        return EXIT_USAGE;
    }
    la->rl.sigma = (mdpm_real)la->sigma;
    la->rl.alpha = (mdpm_real)la->alpha;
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

/* For the warnings: a near-uniform row, and a demonstrated state whose own
 * strict-majority label is not among its top actions. */
static void note_row(const mdpm_rt_metric *v, const mdpm_rt_demo *d, uint32_t x, const mdpm_real *pi,
                     uint32_t *uniform_rows, uint32_t *outvoted)
{
    uint32_t na = v->n_actions, lab = 0, labc = 0, second = 0;
    mdpm_real hi = 0, lo = 1;
    for (uint32_t a = 0; a < na; a++) {
        hi = pi[a] > hi ? pi[a] : hi;
        lo = pi[a] < lo ? pi[a] : lo;
    }
    *uniform_rows += na > 1 && hi - lo < (mdpm_real)0.01;
    for (uint32_t a = 0; a < na; a++) {
        uint32_t c = 0;
        for (uint32_t i = 0; i < d->len; i++)
            c += d->samples[i].pair == x * na + a ? d->samples[i].count : 0;
        if (c > labc) {
            second = labc;
            labc = c, lab = a;
        } else if (c > second) {
            second = c;
        }
    }
    if (labc > second && pi[lab] < hi - (mdpm_real)MDPM_RT_TIE_TOL)
        (*outvoted)++;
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
    uint32_t cols = 0, rows = 0;
    if (status == EXIT_OK && la.layout)
        layout_parse("classify", la.layout, v.n_states, &cols, &rows);
    if (status == EXIT_OK) {
        size_t na = v.n_actions, n = v.n_states;
        uint32_t uniform_rows = 0, outvoted = 0;
        mdpm_real *nhat = malloc(4 * na * sizeof *nhat), *pi = nhat ? nhat + na : NULL;
        mdpm_real *nhat2 = nhat ? nhat + 2 * na : NULL; /* the tie-break's */
        int32_t *act = la.layout ? malloc(n * sizeof *act) : NULL;
        double *top = la.layout ? malloc(n * sizeof *top) : NULL;
        uint8_t *mark = la.layout ? calloc(n ? n : 1, 1) : NULL;
        const char **an = la.layout ? calloc(na, sizeof *an) : NULL;
        if (!nhat || (la.layout && (!act || !top || !mark || !an))) {
            fprintf(stderr, "mdpm classify: out of memory\n");
            status = EXIT_FAIL;
        } else {
            if (la.json) {
                printf("{\"metric\":");
                cli_json_str(la.metric);
                printf(",\"demo\":");
                cli_json_str(la.demo);
                printf(",\"learner\":{\"rule\":\"%s\",\"goals\":%s,\"kernel\":\"%s\",\"sigma\":",
                       la.from_file ? "file" : "paper", la.from_file && la.why.goals ? "true" : "false",
                       la.rl.member == MDPM_MEMBER_HOPS ? "hops" : "pairs");
                cli_json_num((double)la.rl.sigma);
                printf(",\"alpha\":");
                cli_json_num((double)la.rl.alpha);
                printf(",\"prior\":\"%s\"},\"actions\":[", la.rl.prior == MDPM_PRIOR_LABELS ? "labels" : "uniform");
                for (uint32_t a = 0; a < v.n_actions; a++) {
                    if (a)
                        putchar(',');
                    cli_json_str(mdpm_rt_action_name(&v, a));
                }
                printf("],\"states\":[");
            } else if (!la.layout) {
                printf("state\taction");
                for (uint32_t a = 0; a < v.n_actions; a++) {
                    printf("\tp_");
                    put_action(&v, a, la.names);
                }
                putchar('\n');
            }
            for (uint32_t x = 0; x < v.n_states && status == EXIT_OK; x++) {
                int best = la.from_file ? mdpm_learner_classify(&v, &d, &la.why, x, nhat, pi)
                                        : mdpm_rt_classify_with(&v, &d, &la.rl, x, nhat, pi);
                if (best < 0) {
                    fprintf(stderr, "mdpm classify: %s\n", mdpm_strerror(best));
                    status = EXIT_FAIL;
                    break;
                }
                int dec = la.from_file ? mdpm_learner_decision(&v, &d, &la.why, x, pi, nhat2)
                                       : mdpm_decision(&v, x, pi),
                    tie = dec < 0;
                if (dec >= 0)
                    best = dec;
                note_row(&v, &d, x, pi, &uniform_rows, &outvoted);
                if (la.layout) {
                    act[x] = tie ? -1 : best;
                    top[x] = (double)pi[best];
                    continue;
                }
                if (la.json) {
                    printf("%s{\"state\":%u,\"state_name\":", x ? "," : "", x);
                    cli_json_str(mdpm_rt_state_name(&v, x));
                    if (tie)
                        printf(",\"action\":null,\"action_name\":null");
                    else {
                        printf(",\"action\":%d,\"action_name\":", best);
                        cli_json_str(mdpm_rt_action_name(&v, (uint32_t)best));
                    }
                    printf(",\"p\":[");
                    for (uint32_t a = 0; a < v.n_actions; a++)
                        printf("%s%.12g", a ? "," : "", (double)pi[a]);
                    printf("]}");
                    continue;
                }
                put_state(&v, x, la.names);
                putchar('\t');
                if (tie)
                    putchar('?');
                else
                    put_action(&v, (uint32_t)best, la.names);
                for (uint32_t a = 0; a < v.n_actions; a++)
                    printf("\t%.12g", (double)pi[a]);
                putchar('\n');
            }
            if (status == EXIT_OK && la.json)
                printf("]}\n");
            if (status == EXIT_OK && uniform_rows * 2 > v.n_states && la.from_file && la.why.goals)
                fprintf(stderr, "mdpm classify: warning: %u of %u states have a near-uniform posterior (top "
                        "and bottom probability within 0.01): the demonstration does not single out a goal "
                        "there; more samples help (mdpm query picks where)\n", uniform_rows, v.n_states);
            else if (status == EXIT_OK && uniform_rows * 2 > v.n_states)
                fprintf(stderr, "mdpm classify: warning: %u of %u states have a near-uniform posterior "
                        "(top and bottom probability within 0.01): the demonstration reaches few states at "
                        "this sigma; try a larger --sigma or more samples (docs/runtime.md)\n",
                        uniform_rows, v.n_states);
            if (status == EXIT_OK && outvoted && la.from_file && la.why.goals)
                fprintf(stderr, "mdpm classify: warning: %u demonstrated state%s not given %s own label by the "
                        "goal member: no one goal explains the whole demonstration; if the task is not \"get to "
                        "one place\", compare with --learner hops (docs/runtime.md)\n", outvoted,
                        outvoted == 1 ? " is" : "s are", outvoted == 1 ? "its" : "their");
            else if (status == EXIT_OK && outvoted)
                fprintf(stderr, "mdpm classify: warning: %u demonstrated state%s outvoted by %s "
                        "neighbours (its own majority label is not its top action); a smaller --sigma keeps "
                        "labels\n", outvoted, outvoted == 1 ? " is" : "s are", outvoted == 1 ? "its" : "their");
            if (status == EXIT_OK && la.layout) {
                for (uint32_t k = 0; k < d.len; k++)
                    mark[d.samples[k].pair / v.n_actions] = 1;
                for (uint32_t a = 0; a < v.n_actions; a++)
                    an[a] = mdpm_rt_action_name(&v, a);
                layout_policy lp = {v.n_states, v.n_actions, an, act, mark, top};
                layout_text(stdout, &lp, cols, rows);
                if (la.svg && layout_svg(ctx, "classify", la.svg, &lp, cols, rows))
                    status = EXIT_FAIL;
            }
            if (fflush(stdout) || ferror(stdout)) {
                fprintf(stderr, "mdpm classify: error writing output\n");
                status = EXIT_FAIL;
            }
        }
        free(nhat);
        free(act);
        free(top);
        free(mark);
        free(an);
    }
    if (la.from_file)
        mdpm_learner_why_free(ctx, &la.why);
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
        /* sigma only matters for the eer, variance and biased strategies */
        if (la.strategy == MDPM_QUERY_RANDOM || la.strategy == MDPM_QUERY_PERMUTATION)
            la.sigma_auto = 0, la.sigma = 1;
        status = load_learn("query", ctx, &la, &buf, &len, &v, &d);
    }
    if (status == EXIT_OK) {
        uint32_t k = la.top ? (la.top < v.n_states ? la.top : v.n_states) : 1;
        uint32_t *xs = malloc(k * sizeof *xs);
        double *sc = malloc(k * sizeof *sc);
        int goals = la.from_file && la.why.goals; /* the default strategy with the goal member */
        int got = !xs || !sc ? MDPM_ERR_NOMEM
                  : goals    ? mdpm_query_top_goals(&v, &d, &la.why, k, xs, sc)
                             : mdpm_query_top_with(ctx, &v, &d, la.strategy, &la.rl, la.seed, k, xs, sc);
        if (goals && got >= 0)
            fprintf(stderr, "mdpm query: the goal member's least certain state%s (score: its expected error "
                    "there, 1 - max_a pi, from 0 to 1)\n", k == 1 ? "" : "s");
        if (got < 0) {
            fprintf(stderr, "mdpm query: %s\n", mdpm_strerror(got));
            status = EXIT_FAIL;
        } else if (la.json) {
            static const char *const sn[] = {"eer", "variance", "random", "biased", "permutation", "runtime"};
            const char *strategy = NULL;
            for (size_t k = 0; k < sizeof sn / sizeof sn[0]; k++)
                if (mdpm_query_strategy_parse(sn[k]) == la.strategy)
                    strategy = sn[k];
            printf("{\"metric\":");
            cli_json_str(la.metric);
            printf(",\"demo\":");
            cli_json_str(la.demo);
            printf(",\"strategy\":");
            cli_json_str(strategy);
            printf(",\"states\":[");
            for (int i = 0; i < got; i++) {
                printf("%s{\"state\":%u,\"state_name\":", i ? "," : "", xs[i]);
                cli_json_str(mdpm_rt_state_name(&v, xs[i]));
                printf(",\"score\":");
                cli_json_num(sc[i]);
                putchar('}');
            }
            printf("]}\n");
            if (fflush(stdout) || ferror(stdout)) {
                fprintf(stderr, "mdpm query: error writing output\n");
                status = EXIT_FAIL;
            }
        } else {
            for (int i = 0; i < got; i++) {
                put_state(&v, xs[i], la.names);
                if (la.top)
                    printf("\t%.9g", sc[i]);
                putchar('\n');
            }
            if (fflush(stdout) || ferror(stdout)) {
                fprintf(stderr, "mdpm query: error writing output\n");
                status = EXIT_FAIL;
            }
        }
        free(xs);
        free(sc);
    }
    if (la.from_file)
        mdpm_learner_why_free(ctx, &la.why);
    learn_close(ctx, &d, buf, len);
    return status;
}

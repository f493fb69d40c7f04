/* SPDX-License-Identifier: MIT */
/* cmd_xp.c -- `mdpm solve`, `mdpm demo`, `mdpm experiment`: the experiment
 * harness of experiments/ (docs/experiments.md) behind the tool's options. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "layout.h"
#include "plan/plan.h"
#include "xp.h"

static const char solve_help[] =
    "usage: mdpm solve MODEL [--gamma G] [--tol T] [--tie T] [--reward KIND] [--seed S]\n"
    "                  [--layout COLSxROWS] [--ignore-observations] [--json]\n"
    "\n"
    "Value iteration on MODEL (formats/cassandra-mdp.md); prints TSV\n"
    "`state V Q_<action>... optimal`, where optimal lists the actions within --tie\n"
    "of the best.  |V - V*| <= tol.\n"
    "\n"
    "  --gamma G      discount in [0,1); default: the model's discount: line, else 0.95\n"
    "  --tol T        bound on |V - V*| (default 1e-10)\n"
    "  --tie T        actions within T of the best are optimal (default 1e-7)\n"
    "  --layout CxR   instead, the greedy policy as C columns x R rows of arrows\n"
    "                 (as 'mdpm classify --layout'; C x R = the number of states,\n"
    "                 checked before the solve; '*' where every action is optimal)\n"
    "  --reward KIND  ignore the model's rewards and draw one with --seed: uniform\n"
    "                 (r(x) ~ U[0,1)), goal (r = 1 at one state) or sparse (n/10\n"
    "                 states U[0,1)); the default when the model has no reward.\n"
    "                 A drawn reward is named on the output's first line\n"
    "                 (# reward drawn: KIND, seed S) and in --json's \"reward\"\n"
    "  --seed S       seed of a drawn reward (default 1)\n"
    "  --ignore-observations  read a POMDP as its underlying MDP, observation-\n"
    "                 dependent rewards folded in as pomdp-solve does\n"
    "  --json         one JSON object on stdout instead of the TSV (docs/cli.md)\n"
    "\n"
    "Example: mdpm solve examples/grid.mdp --layout 4x4\n"
    "\n"
    "Exit status: 0 ok, 1 failure (did not converge, I/O), 2 usage error or\n"
    "malformed model.\n";

static const char demo_help[] =
    "usage: mdpm demo MODEL (--fraction F | --count N) [--eta E] [--seed S] [--reward KIND]\n"
    "                 [--ignore-observations] [--json]\n"
    "\n"
    "Print a demonstration (formats/demo.md) sampled from MODEL's optimal policy\n"
    "(value iteration at gamma = the model's discount: line, else 0.95, as solve\n"
    "and score; a model without rewards is solved for a drawn reward, and stderr\n"
    "and the output's header say so): states uniformly without replacement,\n"
    "labelled with an optimal action (uniform among ties) or, with --eta E > 0, by\n"
    "the Boltzmann rule of Eq. (2), P(a|x) ~ exp(E (Q(x,a) - max_b Q(x,b))).\n"
    "\n"
    "  --fraction F   demonstrate round(F n) states, F in (0,1]\n"
    "  --count N      demonstrate N states (at most n: a larger N gives every\n"
    "                 state once, with a warning on stderr)\n"
    "  --eta E        Boltzmann labels with confidence E >= 0 (0: optimal labels)\n"
    "  --seed S       seed of the states, labels and a drawn reward (default 1)\n"
    "  --reward KIND  uniform, goal or sparse: as for `mdpm solve`\n"
    "  --ignore-observations  read a POMDP as its underlying MDP\n"
    "  --json         the samples as one JSON object on stdout instead (docs/cli.md)\n"
    "\n"
    "Example: mdpm demo examples/grid.mdp --count 5\n"
    "\n"
    "Exit status: 0 ok, 1 failure, 2 usage error or malformed model.\n";

static const char experiment_help[] =
    "usage: mdpm experiment NAME [--out DIR] [--quick] [--trials N] [--seed S] [--jobs J]\n"
    "                 [--reward KIND] [--no-plot] [--quiet]\n"
    "                 [--model FILE [--ignore-observations]] [--fraction F] [--eta E]\n"
    "                 [--gamma G] [--ground-weight W] [--ground hops|zero-one]\n"
    "       mdpm experiment model --model FILE --demo DEMO [--sigma S|auto] [--out DIR] ...\n"
    "\n"
    "Run an experiment of Melo & Lopes Section 5 (docs/experiments.md):\n"
    "  table1 fig2 fig3a fig3b fig4   the paper's table and figures\n"
    "  defaults                       the metric's parameters on table1's MDPs\n"
    "  model                          table1's comparison on --model FILE\n"
    "CSVs, gnuplot scripts and PNGs go to --out DIR (created; default\n"
    "./mdpm-experiments, never the current directory itself); table1, model and\n"
    "defaults also print a TSV summary on stdout.  Same seed, same numbers,\n"
    "whatever --jobs.  Without gnuplot on PATH the plots are skipped (one line\n"
    "says so).\n"
    "\n"
    "  --out DIR        output directory (default mdpm-experiments); only its last\n"
    "                   component is created, and removed again when the run is\n"
    "                   interrupted or writes nothing into it\n"
    "  --quick          fewer, smaller trials (a smoke run)\n"
    "  --trials N       trials (default: the experiment's)\n"
    "  --seed S         base seed (default 1)\n"
    "  --jobs J         parallel trials (default: one per CPU)\n"
    "  --reward KIND    uniform, goal (default) or sparse\n"
    "  --no-plot        write the gnuplot scripts, do not run gnuplot\n"
    "  --quiet          no progress on stderr\n"
    "  --model FILE     the model of `model`\n"
    "  --ignore-observations  read --model's POMDP as its underlying MDP\n"
    "  --fraction F     demonstrated fraction for table1/model (default 0.5)\n"
    "  --eta E          Boltzmann labels for table1/model (default 0: optimal)\n"
    "  --gamma G, --ground-weight W, --ground KIND   the metric's parameters\n"
    "                   (model: gamma defaults to the model's discount)\n"
    "  --demo DEMO      model only: instead of trials, score this demonstration\n"
    "                   (formats/demo.md): classify every state from it as 'mdpm\n"
    "                   compile --precision f32' (same --gamma, else the model's\n"
    "                   discount) and 'mdpm classify' (same --sigma; without it the\n"
    "                   default learner) do, and count the states whose action is\n"
    "                   optimal as 'mdpm score --demo' does (the model's discount,\n"
    "                   else 0.95; its rewards or --reward's; a tie is not\n"
    "                   correct).  Writes DIR/model_demo.csv and prints one TSV\n"
    "                   line: all P undemonstrated P sigma S demonstrated K\n"
    "                   states N learner L.\n"
    "  --sigma S|auto   with --demo: the paper's rule at this bandwidth (as classify)\n"
    "\n"
    "Example: mdpm experiment table1 --quick --trials 2\n"
    "\n"
    "Exit status: 0 ok, 1 failure, 2 usage error (unknown NAME, an --out whose\n"
    "parent does not exist) or malformed model or demonstration; 130/143\n"
    "interrupted.\n";

static uint64_t arg_u64(cli_args *a, const char *s)
{
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (!*s || *s == '-' || *s == '+' || *end || errno)
        cli_usage_error(a->cmd, "option '%s' needs a whole number, got '%s'", a->opt, s);
    return v;
}

static int arg_reward(cli_args *a, const char *v)
{
    int k = mdpm__plan_reward_parse(v);
    if (k < 0)
        cli_usage_error(a->cmd, "--reward must be uniform, goal or sparse, got '%s'", v);
    return k;
}

/* --json's "reward": "model", or {"drawn": KIND, "seed": S} */
static void json_reward(const char *drawn, uint64_t seed)
{
    if (drawn)
        printf(",\"reward\":{\"drawn\":\"%s\",\"seed\":%llu}", drawn, (unsigned long long)seed);
    else
        printf(",\"reward\":\"model\"");
}

/* the model and the reward to solve it with (pairs) */
static int load_truth(const char *cmd, mdpm_ctx *ctx, const char *path, const mdpm_parse_opts *po,
                      int reward, uint64_t seed, double gamma, int gamma_given, int use_discount,
                      double tol, double tie, const char *layout, double *gamma_used, const char **drawn,
                      mdpm_model **mdl, mdpm__plan_mdp *x, double **Q, double **V, uint8_t **opt)
{
    *drawn = NULL; /* the model's own rewards */
    int rc = mdpm_model_load(ctx, path, po, mdl);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        return rc == MDPM_ERR_IO || rc == MDPM_ERR_NOMEM ? EXIT_FAIL : EXIT_USAGE;
    }
    if (layout) { /* the counts, before the solve */
        uint32_t c, r;
        layout_parse(cmd, layout, (*mdl)->n_states, &c, &r);
    }
    const char *why = gamma_given ? "--gamma" : "the default";
    double g = 0;
    int from_model = 0;
    if (use_discount && !gamma_given && mdpm__plan_gamma(*mdl, &g, &from_model)) {
        cli_error(cmd, "%s has discount: %g; value iteration needs a discount below 1: give --gamma",
                  path, (*mdl)->discount);
        return EXIT_USAGE;
    }
    if (use_discount && !gamma_given && from_model) {
        gamma = g;
        why = "the model's discount";
    }
    uint32_t n = (*mdl)->n_states, m = (*mdl)->n_actions;
    size_t N = (size_t)n * m;
    int has = 0;
    for (size_t p = 0; p < N; p++)
        has |= (*mdl)->r[p] != 0;
    double *rp = malloc(N * sizeof *rp), *r = malloc(n * sizeof *r);
    *Q = malloc(N * sizeof **Q);
    *V = calloc(n, sizeof **V);
    *opt = malloc(N);
    if (!rp || !r || !*Q || !*V || !*opt || mdpm__plan_mdp_init(x, n, m, (*mdl)->P)) {
        free(rp);
        free(r);
        cli_error(cmd, "out of memory");
        return EXIT_FAIL;
    }
    if (has && reward < 0) {
        memcpy(rp, (*mdl)->r, N * sizeof *rp);
    } else {
        uint64_t s = seed;
        if (!has && reward < 0) /* say so: the answers are of an invented task */
            fprintf(stderr, "mdpm %s: %s has no rewards (every R is 0): solving for a drawn reward "
                    "(--reward uniform, seed %llu); give --reward to choose the kind\n", cmd, cli_esc(path),
                    (unsigned long long)seed);
        *drawn = mdpm__plan_reward_name(reward < 0 ? MDPM__REWARD_UNIFORM : reward);
        mdpm__plan_reward_draw(reward < 0 ? MDPM__REWARD_UNIFORM : reward, n, &s, r);
        mdpm__plan_reward_pairs(n, m, r, rp);
    }
    uint32_t it;
    rc = mdpm__plan_solve(x, rp, gamma, tol, 10000000, *V, *Q, &it);
    free(rp);
    free(r);
    if (rc) {
        cli_error(cmd, "value iteration did not converge");
        return EXIT_FAIL;
    }
    mdpm__plan_optimal_set(n, m, *Q, tie, *opt);
    *gamma_used = gamma;
    fprintf(stderr, "mdpm %s: solved %u state%s x %u action%s, gamma %g (%s), %u sweep%s, |V - V*| <= %g\n",
            cmd, n, cli_s(n), m, cli_s(m), gamma, why, it, cli_s(it), tol);
    return EXIT_OK;
}

static const char *sname(const mdpm_model *m, uint32_t x, char *buf)
{
    if (m->state_names)
        return cli_esc(m->state_names[x]);
    sprintf(buf, "%u", x);
    return buf;
}

static const char *aname(const mdpm_model *m, uint32_t a, char *buf)
{
    if (m->action_names)
        return cli_esc(m->action_names[a]);
    sprintf(buf, "%u", a);
    return buf;
}

static void print_solution(const mdpm_model *mdl, const double *V, const double *Q, const uint8_t *opt)
{
    uint32_t n = mdl->n_states, m = mdl->n_actions;
    char b1[16], b2[16];
    printf("state\tV");
    for (uint32_t a = 0; a < m; a++)
        printf("\tQ_%s", aname(mdl, a, b2));
    printf("\toptimal\n");
    for (uint32_t s = 0; s < n; s++) {
        printf("%s\t%.12g", sname(mdl, s, b1), V[s]);
        for (uint32_t a = 0; a < m; a++)
            printf("\t%.12g", Q[(size_t)s * m + a]);
        printf("\t");
        int first = 1;
        for (uint32_t a = 0; a < m; a++)
            if (opt[(size_t)s * m + a]) {
                printf("%s%s", first ? "" : ",", aname(mdl, a, b2));
                first = 0;
            }
        printf("\n");
    }
}

/* mdpm solve --json: V, Q and the optimal actions of every state. */
static void print_solution_json(const char *path, double gamma, double tol, const char *drawn, uint64_t seed,
                                const mdpm_model *mdl, const double *V, const double *Q, const uint8_t *opt_set)
{
    uint32_t n = mdl->n_states, m = mdl->n_actions;
    printf("{\"model\":");
    cli_json_str(path);
    printf(",\"gamma\":");
    cli_json_num(gamma);
    printf(",\"tol\":");
    cli_json_num(tol);
    json_reward(drawn, seed);
    printf(",\"actions\":[");
    for (uint32_t b = 0; b < m; b++) {
        if (b)
            putchar(',');
        cli_json_str(mdl->action_names ? mdl->action_names[b] : NULL);
    }
    printf("],\"states\":[");
    for (uint32_t s = 0; s < n; s++) {
        printf("%s{\"state\":%u,\"state_name\":", s ? "," : "", s);
        cli_json_str(mdl->state_names ? mdl->state_names[s] : NULL);
        printf(",\"V\":%.12g,\"Q\":[", V[s]);
        for (uint32_t b = 0; b < m; b++)
            printf("%s%.12g", b ? "," : "", Q[(size_t)s * m + b]);
        printf("],\"optimal\":[");
        for (uint32_t b = 0, first = 1; b < m; b++)
            if (opt_set[(size_t)s * m + b]) {
                printf("%s%u", first ? "" : ",", b);
                first = 0;
            }
        printf("]}");
    }
    printf("]}\n");
}

/* mdpm demo's output: the k samples, as JSON or as a demonstration file. */
static void print_demo(const char *path, uint64_t seed, double eta, int json, const char *drawn, int reward,
                       const mdpm_model *mdl, uint32_t k, const uint32_t *st, const uint32_t *ac)
{
    char b1[16], b2[16];
    if (json) {
        printf("{\"model\":");
        cli_json_str(path);
        printf(",\"seed\":%llu,\"eta\":", (unsigned long long)seed);
        cli_json_num(eta);
        json_reward(drawn, seed);
        printf(",\"labels\":\"%s\",\"samples\":[", eta > 0 ? "boltzmann" : "optimal");
        for (uint32_t i = 0; i < k; i++) {
            printf("%s{\"state\":%u,\"state_name\":", i ? "," : "", st[i]);
            cli_json_str(mdl->state_names ? mdl->state_names[st[i]] : NULL);
            printf(",\"action\":%u,\"action_name\":", ac[i]);
            cli_json_str(mdl->action_names ? mdl->action_names[ac[i]] : NULL);
            putchar('}');
        }
        printf("]}\n");
    } else {
        printf("# mdpm demo %s: %u state%s, %s, seed %llu\n", cli_esc(path), k, cli_s(k),
               eta > 0 ? "Boltzmann labels" : "optimal labels", (unsigned long long)seed);
        if (drawn)
            printf("# reward drawn: %s, seed %llu (%s)\n", drawn, (unsigned long long)seed,
                   reward < 0 ? "the model has none" : "--reward");
        if (eta > 0)
            printf("# eta %g\n", eta);
        for (uint32_t i = 0; i < k; i++)
            printf("%s %s\n", sname(mdl, st[i], b1), aname(mdl, ac[i], b2));
    }
}

static int cmd_solve_demo(int demo, int argc, char **argv)
{
    const char *cmd = demo ? "demo" : "solve";
    const char *path = NULL, *opt, *pos, *layout = NULL;
    double gamma = MDPM__SOLVE_GAMMA, tol = MDPM__SOLVE_TOL, tie = MDPM__TIE_TOL, frac = -1, eta = 0;
    uint64_t seed = 1, count = 0;
    int reward = -1, gamma_given = 0, json = 0;
    mdpm_parse_opts po;
    mdpm_parse_opts_default(&po);
    cli_args a;
    cli_init(&a, cmd, argc, argv);
    while (cli_next(&a, &opt, &pos)) {
        if (pos) {
            if (path)
                cli_usage_error(cmd, "unexpected argument '%s'", pos);
            path = pos;
        } else if (cli_is(opt, "--help", "-h")) {
            fputs(demo ? demo_help : solve_help, stdout);
            return EXIT_OK;
        } else if (!demo && cli_is(opt, "--gamma", NULL)) {
            gamma = cli_double(&a, cli_value(&a));
            gamma_given = 1;
            if (gamma < 0 || gamma >= 1)
                cli_usage_error(cmd, "--gamma must be in [0,1), got %g", gamma);
        } else if (!demo && cli_is(opt, "--tol", NULL)) {
            tol = cli_double(&a, cli_value(&a));
            if (!(tol > 0))
                cli_usage_error(cmd, "--tol must be > 0, got %g", tol);
        } else if (!demo && cli_is(opt, "--layout", NULL)) {
            layout = cli_value(&a);
        } else if (!demo && cli_is(opt, "--tie", NULL)) {
            tie = cli_double(&a, cli_value(&a));
            if (tie < 0)
                cli_usage_error(cmd, "--tie must be >= 0, got %g", tie);
        } else if (cli_is(opt, "--seed", NULL)) {
            seed = arg_u64(&a, cli_value(&a));
        } else if (cli_is(opt, "--reward", NULL)) {
            reward = arg_reward(&a, cli_value(&a));
        } else if (cli_is(opt, "--ignore-observations", NULL)) {
            po.ignore_observations = 1;
        } else if (cli_is(opt, "--json", NULL)) {
            json = 1;
        } else if (demo && cli_is(opt, "--fraction", NULL)) {
            frac = cli_double(&a, cli_value(&a));
            if (!(frac > 0) || frac > 1)
                cli_usage_error(cmd, "--fraction must be in (0,1], got %g", frac);
        } else if (demo && cli_is(opt, "--count", NULL)) {
            count = cli_uint(&a, cli_value(&a), 1, UINT64_MAX);
        } else if (demo && cli_is(opt, "--eta", NULL)) {
            eta = cli_double(&a, cli_value(&a));
            if (eta < 0)
                cli_usage_error(cmd, "--eta must be >= 0, got %g", eta);
        } else {
            cli_unknown_option(&a);
        }
    }
    if (!path)
        cli_usage_error(cmd, "no MODEL given");
    if (demo && (frac > 0) == (count > 0))
        cli_usage_error(cmd, "give exactly one of --fraction and --count");
    if (layout) {
        uint32_t c, r;
        layout_parse(cmd, layout, 0, &c, &r);
    }
    if (layout && json)
        cli_usage_error(cmd, "--json and --layout: give one");
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx) {
        cli_error(cmd, "out of memory");
        return EXIT_FAIL;
    }
    mdpm_model *mdl = NULL;
    mdpm__plan_mdp x;
    memset(&x, 0, sizeof x);
    double *Q = NULL, *V = NULL;
    uint8_t *opt_set = NULL;
    const char *drawn = NULL; /* the kind of a drawn reward, said in every output */
    /* one rule for gamma in solve, demo, score and compile: --gamma, else
     * the model's discount: line, else 0.95 (issue 24) */
    int rc = load_truth(cmd, ctx, path, &po, reward, seed, gamma, gamma_given, 1, tol, tie, layout, &gamma, &drawn, &mdl,
                        &x, &Q, &V, &opt_set);
    if (!rc) {
        uint32_t n = mdl->n_states, m = mdl->n_actions;
        if (!demo && layout) {
            uint32_t cols, rows;
            layout_parse(cmd, layout, n, &cols, &rows);
            int32_t *best = malloc((n ? n : 1) * sizeof *best);
            for (uint32_t st = 0; best && st < n; st++) {
                uint32_t all = 1;
                for (uint32_t b = 0; b < m; b++)
                    all &= opt_set[(size_t)st * m + b] != 0;
                best[st] = all && m > 1 ? LAYOUT_ALL : (int32_t)mdpm__plan_greedy(m, Q + (size_t)st * m);
            }
            layout_policy lp = {n, m, (const char *const *)mdl->action_names, best, NULL, NULL};
            if (!best || layout_text(stdout, &lp, cols, rows))
                rc = EXIT_FAIL;
            free(best);
        } else if (!demo && json) {
            print_solution_json(path, gamma, tol, drawn, seed, mdl, V, Q, opt_set);
        } else if (!demo) {
            if (drawn) /* the task is invented: the output says so, not only stderr */
                printf("# reward drawn: %s, seed %llu (%s)\n", drawn, (unsigned long long)seed,
                       reward < 0 ? "the model has none" : "--reward");
            print_solution(mdl, V, Q, opt_set);
        } else {
            uint32_t k = count ? (count > n ? n : (uint32_t)count) : (uint32_t)lround(frac * n);
            if (k < 1)
                k = 1;
            if (count > n)
                cli_error(cmd, "warning: --count %llu is more than the model's %u state%s: each is "
                          "demonstrated once", (unsigned long long)count, n, cli_s(n));
            uint32_t *st = malloc(k * sizeof *st), *ac = malloc(k * sizeof *ac);
            if (!st || !ac) {
                cli_error(cmd, "out of memory");
                rc = EXIT_FAIL;
            } else {
                /* the labels use a stream independent of the reward's */
                uint64_t s = seed ^ 0x5DEECE66Dull;
                mdpm_rng_next(&s);
                mdpm__plan_demo_sample(n, m, k, Q, opt_set, eta, &s, st, ac);
                print_demo(path, seed, eta, json, drawn, reward, mdl, k, st, ac);
            }
            free(st);
            free(ac);
        }
        if (fflush(stdout) || ferror(stdout)) {
            cli_error(cmd, "error writing output");
            rc = EXIT_FAIL;
        }
    }
    free(Q);
    free(V);
    free(opt_set);
    mdpm__plan_mdp_free(&x);
    if (mdl)
        mdpm_model_free(ctx, mdl);
    mdpm_ctx_free(ctx);
    return rc;
}

int cmd_solve(int argc, char **argv) { return cmd_solve_demo(0, argc, argv); }
int cmd_demo(int argc, char **argv) { return cmd_solve_demo(1, argc, argv); }

/* --out DIR when this run created it: removed on an interruption, and at
 * the end, when the run wrote nothing into it (rmdir removes only an empty
 * directory; both calls are async-signal-safe). */
static char xp_made[4096];

static void xp_on_signal(int sig)
{
    if (xp_made[0])
        rmdir(xp_made);
    signal(sig, SIG_DFL);
    raise(sig);
}

/* --out DIR before any work: an existing writable directory, or one whose
 * parent exists (only the last component is created, as mkdir does). */
static void xp_out_dir(const char *dir)
{
    struct stat st;
    size_t n = strlen(dir);
    while (n > 1 && dir[n - 1] == '/')
        n--;
    if (n == 0 || n >= sizeof xp_made)
        cli_usage_error("experiment", "--out '%s': not a usable directory name", dir);
    if (stat(dir, &st) == 0) {
        if (!S_ISDIR(st.st_mode))
            cli_usage_error("experiment", "--out %s: exists and is not a directory", dir);
        if (access(dir, W_OK | X_OK) != 0)
            cli_usage_error("experiment", "--out %s: cannot write in it: %s", dir, strerror(errno));
        return;
    }
    char parent[4096];
    const char *sl = NULL;
    for (size_t i = 0; i < n; i++)
        sl = dir[i] == '/' ? dir + i : sl;
    if (!sl)
        snprintf(parent, sizeof parent, ".");
    else if (sl == dir)
        snprintf(parent, sizeof parent, "/");
    else
        snprintf(parent, sizeof parent, "%.*s", (int)(sl - dir), dir);
    if (stat(parent, &st) != 0 || !S_ISDIR(st.st_mode))
        cli_usage_error("experiment", "--out %s: directory %s does not exist (only the last component "
                        "is created)", dir, parent);
    if (access(parent, W_OK | X_OK) != 0)
        cli_usage_error("experiment", "--out %s: cannot create it in %s: %s", dir, parent, strerror(errno));
    memcpy(xp_made, dir, n);
    xp_made[n] = 0;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = xp_on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
    if (mkdir(xp_made, 0777) != 0) {
        fprintf(stderr, "mdpm experiment: cannot create %s: %s\n", cli_esc(xp_made), strerror(errno));
        exit(EXIT_FAIL);
    }
}

int cmd_experiment(int argc, char **argv)
{
    xp_run_opts o;
    xp_run_opts_default(&o);
    const char *name = NULL, *opt, *pos;
    int sigma_given = 0;
    cli_args a;
    cli_init(&a, "experiment", argc, argv);
    while (cli_next(&a, &opt, &pos)) {
        if (pos) {
            if (name)
                cli_usage_error("experiment", "unexpected argument '%s'", pos);
            name = pos;
        } else if (cli_is(opt, "--help", "-h")) {
            fputs(experiment_help, stdout);
            return EXIT_OK;
        } else if (cli_is(opt, "--quick", NULL)) {
            o.quick = 1;
        } else if (cli_is(opt, "--no-plot", NULL)) {
            o.no_plot = 1;
        } else if (cli_is(opt, "--quiet", "-q")) {
            o.progress = 0;
        } else if (cli_is(opt, "--ignore-observations", NULL)) {
            o.ignore_observations = 1;
        } else if (cli_is(opt, "--trials", NULL)) {
            uint64_t u = arg_u64(&a, cli_value(&a));
            if (u == 0 || u > 100000)
                cli_usage_error("experiment", "--trials must be in 1..100000");
            o.trials = (uint32_t)u;
        } else if (cli_is(opt, "--seed", NULL)) {
            o.seed = arg_u64(&a, cli_value(&a));
        } else if (cli_is(opt, "--jobs", NULL)) {
            uint64_t u = arg_u64(&a, cli_value(&a));
            if (u > 1024)
                cli_usage_error("experiment", "--jobs must be in 0..1024");
            o.jobs = (unsigned)u;
        } else if (cli_is(opt, "--out", "-o")) {
            o.out_dir = cli_value(&a);
        } else if (cli_is(opt, "--model", NULL)) {
            o.model_path = cli_value(&a);
        } else if (cli_is(opt, "--demo", NULL)) {
            o.demo_path = cli_value(&a);
        } else if (cli_is(opt, "--sigma", NULL)) {
            const char *v = cli_value(&a);
            if (strcmp(v, "auto")) {
                o.sigma = cli_double(&a, v);
                if (!(o.sigma > 0) || isinf(o.sigma))
                    cli_usage_error("experiment", "--sigma must be > 0 or 'auto', got '%s'", v);
            }
            sigma_given = o.sigma_given = 1;
        } else if (cli_is(opt, "--reward", NULL)) {
            o.reward = arg_reward(&a, cli_value(&a));
        } else if (cli_is(opt, "--fraction", NULL)) {
            o.fraction = cli_double(&a, cli_value(&a));
            if (!(o.fraction > 0) || o.fraction > 1)
                cli_usage_error("experiment", "--fraction must be in (0,1], got %g", o.fraction);
        } else if (cli_is(opt, "--eta", NULL)) {
            o.eta = cli_double(&a, cli_value(&a));
            if (o.eta < 0)
                cli_usage_error("experiment", "--eta must be >= 0, got %g", o.eta);
        } else if (cli_is(opt, "--gamma", NULL)) {
            o.gamma = cli_double(&a, cli_value(&a));
            if (o.gamma < 0 || o.gamma > 1)
                cli_usage_error("experiment", "--gamma must be in [0,1], got %g", o.gamma);
        } else if (cli_is(opt, "--ground-weight", NULL)) {
            o.ground_weight = cli_double(&a, cli_value(&a));
            if (o.ground_weight < 0)
                cli_usage_error("experiment", "--ground-weight must be >= 0, got %g", o.ground_weight);
        } else if (cli_is(opt, "--ground", NULL)) {
            const char *v = cli_value(&a);
            if (!strcmp(v, "hops"))
                o.ground = MDPM_GROUND_HOPS;
            else if (!strcmp(v, "zero-one"))
                o.ground = MDPM_GROUND_ZERO_ONE;
            else
                cli_usage_error("experiment", "--ground must be hops or zero-one, got '%s'", v);
        } else {
            cli_unknown_option(&a);
        }
    }
    cli_check_threads_env("experiment"); /* its compiles take the default count */
    if (!name)
        cli_usage_error("experiment", "no experiment NAME given");
    if ((o.demo_path || sigma_given) && strcmp(name, "model"))
        cli_usage_error("experiment", "--demo and --sigma are for 'experiment model'");
    if (sigma_given && !o.demo_path)
        cli_usage_error("experiment", "--sigma needs --demo DEMO");
    if (!o.out_dir)
        o.out_dir = "mdpm-experiments";
    {
        const char *const in[] = {o.model_path, o.demo_path};
        static const char *const names[] = {"--model", "--demo"};
        cli_stdin_once("experiment", 2, in, names);
    }
    if (o.model_path && !strcmp(name, "model")) {
        /* the files `model` writes must not replace the model or the demonstration */
        static const char *const ext[] = {".csv", "_trials.csv", "_bars.dat", ".gp", ".png", "_demo.csv"};
        const char *const in[] = {o.model_path, o.demo_path};
        for (size_t k = 0; k < sizeof ext / sizeof ext[0]; k++) {
            char p[4096];
            snprintf(p, sizeof p, "%s/model%s", o.out_dir, ext[k]);
            cli_refuse_same_file("experiment", p, o.demo_path ? 2 : 1, in);
        }
    }
    xp_out_dir(o.out_dir);
    int rc = xp_experiment(name, &o);
    if (xp_made[0] && rmdir(xp_made) == 0 && !rc)
        fprintf(stderr, "mdpm experiment: nothing written; %s removed\n", cli_esc(xp_made));
    if (rc == MDPM_ERR_INVAL) {
        fprintf(stderr, "Try 'mdpm experiment --help'.\n");
        return EXIT_USAGE;
    }
    if (!rc && o.progress)
        fprintf(stderr, "mdpm experiment: results in %s/\n", cli_esc(o.out_dir));
    return rc == MDPM_ERR_PARSE ? EXIT_USAGE : rc ? EXIT_FAIL : EXIT_OK;
}

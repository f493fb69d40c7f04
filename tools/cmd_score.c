/* SPDX-License-Identifier: MIT */
/* cmd_score.c -- `mdpm score`: a policy from `mdpm classify` against the
 * optimal policy of a model with rewards. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "layout.h"
#include "plan/plan.h"

static const char score_help[] =
    "usage: mdpm score MODEL POLICY [--demo DEMO] [--gamma G] [--ignore-observations]\n"
    "                  [--layout COLSxROWS] [--svg FILE] [--json]\n"
    "\n"
    "Score a policy against MODEL's optimal policy.  POLICY is the output of\n"
    "'mdpm classify' (TSV: a header line, then state, action, probabilities; a\n"
    "file or - for standard input), with indices or --names.  MODEL is solved by\n"
    "value iteration (as 'mdpm solve': |V - V*| <= 1e-10) with its own rewards and\n"
    "its discount (0.95 when the file has no discount line; --gamma G in [0,1)\n"
    "overrides).  A state is correct when its action is one of its optimal actions\n"
    "(within 1e-7 of the best Q).  At a state where every action is optimal (an\n"
    "absorbing goal, say) every answer is correct, '?' (a tie) included; elsewhere\n"
    "'?' is never correct.  Prints TSV:\n"
    "  all             RATE   over every state\n"
    "  undemonstrated  RATE   with --demo, over the states DEMO does not show\n"
    "                         (nan when it shows them all)\n"
    "then two rates to compare with, over the undemonstrated states with --demo,\n"
    "else over every state:\n"
    "  best-constant   RATE  ACTION   the best single action played at every one\n"
    "                         of those states (the lowest index among equals)\n"
    "  uniform-random  RATE   the expected rate of a uniformly random action: the\n"
    "                         mean of |optimal actions| / (number of actions)\n"
    "(nan, and ACTION -, when DEMO shows every state).  ACTION is a name, or an\n"
    "index when MODEL names no actions.  RATE is in [0,1].  MODEL must have\n"
    "rewards (R: lines).\n"
    "  --layout CxR  then print the policy and an optimal policy as grids of arrows\n"
    "                (see 'mdpm classify --help'); --svg FILE draws the policy\n"
    "  --ignore-observations  accept a POMDP file and score its underlying MDP\n"
    "  --json        the four rates as one JSON object on stdout (docs/cli.md)\n"
    "\n"
    "Example: mdpm classify grid.mdpm examples/grid.demo | mdpm score examples/grid.mdp - --demo examples/grid.demo\n"
    "\n"
    "Exit status: 0 ok, 1 failure, 2 usage error or malformed input.\n";

/* Names of a model's states and actions as a metric view, so that the
 * demonstration reader resolves names exactly as `mdpm classify` does. */
static char *names_blob(char **names, uint32_t count, uint32_t *len)
{
    size_t total = 0;
    for (uint32_t i = 0; i < count; i++)
        total += strlen(names[i]) + 1;
    char *b = malloc(total ? total : 1), *p = b;
    if (!b)
        return NULL;
    for (uint32_t i = 0; i < count; i++) {
        size_t k = strlen(names[i]) + 1;
        memcpy(p, names[i], k);
        p += k;
    }
    *len = (uint32_t)total;
    return b;
}

/* One field of a TSV line: [*pos, end) up to a tab. */
static size_t field(const char *t, size_t pos, size_t eol)
{
    while (pos < eol && t[pos] != '\t')
        pos++;
    return pos;
}

static long lookup(const char *tok, size_t n, char **names, uint32_t count)
{
    if (n && tok[0] >= '0' && tok[0] <= '9') {
        unsigned long long v = 0;
        for (size_t i = 0; i < n; i++) {
            if (tok[i] < '0' || tok[i] > '9' || (v = v * 10 + (unsigned)(tok[i] - '0')) >= count)
                return -1;
        }
        return (long)v;
    }
    for (uint32_t i = 0; names && i < count; i++)
        if (strlen(names[i]) == n && !memcmp(names[i], tok, n))
            return i;
    return -1;
}

static void bad_token(const char *file, unsigned line, size_t col, const char *what, const char *tok,
                      size_t n)
{
    char esc[200];
    mdpm_escape(esc, sizeof esc, tok, n > 64 ? 64 : n);
    fprintf(stderr, "%s:%u:%zu: unknown %s '%s'\n", file, line, col, what, esc);
}

/* Read classify's TSV: act[x] (-1 for '?'), top[x]; 0 ok, else exit status. */
static int read_policy(mdpm_ctx *ctx, const char *path, const mdpm_model *mdl, int32_t *act,
                       double *top)
{
    uint8_t *buf;
    size_t len;
    const char *file = strcmp(path, "-") ? path : "<stdin>";
    if (mdpm_read_file(ctx, path, &buf, &len)) {
        mdpm_diag_print(ctx, stderr);
        return EXIT_FAIL;
    }
    const char *t = (const char *)buf;
    uint32_t n = mdl->n_states, m = mdl->n_actions;
    uint8_t *seen = calloc(n ? n : 1, 1);
    int status = seen ? EXIT_OK : EXIT_FAIL;
    unsigned line = 0;
    for (size_t pos = 0; pos < len && status == EXIT_OK;) {
        size_t eol = pos;
        while (eol < len && t[eol] != '\n')
            eol++;
        line++;
        size_t e = eol > pos && t[eol - 1] == '\r' ? eol - 1 : eol;
        size_t f1 = field(t, pos, e);
        if (line == 1 && f1 - pos == 5 && !memcmp(t + pos, "state", 5)) {
            pos = eol + 1;
            continue; /* the header */
        }
        if (e == pos || t[pos] == '#') {
            pos = eol + 1;
            continue;
        }
        if (f1 >= e) {
            fprintf(stderr, "%s:%u:%zu: expected 'state<TAB>action', found one field\n", file, line,
                    f1 - pos + 1);
            status = EXIT_USAGE;
            break;
        }
        size_t f2 = field(t, f1 + 1, e);
        long x = lookup(t + pos, f1 - pos, mdl->state_names, n);
        int tie = f2 - f1 - 1 == 1 && t[f1 + 1] == '?';
        long a = tie ? -1 : lookup(t + f1 + 1, f2 - f1 - 1, mdl->action_names, m);
        if (x < 0 || (!tie && a < 0)) {
            if (x < 0)
                bad_token(file, line, 1, "state", t + pos, f1 - pos);
            else
                bad_token(file, line, f1 - pos + 2, "action", t + f1 + 1, f2 - f1 - 1);
            status = EXIT_USAGE;
            break;
        }
        if (seen[x]) {
            fprintf(stderr, "%s:%u:1: state %ld given twice\n", file, line, x);
            status = EXIT_USAGE;
            break;
        }
        seen[x] = 1;
        act[x] = (int32_t)a;
        /* the largest probability, for shading; 1 without probabilities */
        top[x] = f2 < e ? 0 : 1;
        for (size_t p = f2; p < e;) {
            char *end;
            double v = strtod(t + p + 1, &end);
            if (v > top[x])
                top[x] = v;
            p = field(t, p + 1, e);
        }
        pos = eol + 1;
    }
    for (uint32_t x = 0; x < n && status == EXIT_OK; x++)
        if (!seen[x]) {
            fprintf(stderr, "%s: no line for state %u (the model has %u state%s)\n", file, x, n, cli_s(n));
            status = EXIT_USAGE;
        }
    free(seen);
    mdpm_buffer_free(ctx, buf, len);
    return status;
}

/* Mark the states demo demonstrates (names as the model's). */
static int mark_demo(mdpm_ctx *ctx, const mdpm_model *mdl, const char *demo, uint8_t *mark)
{
    uint32_t n = mdl->n_states, m = mdl->n_actions;
    size_t N = (size_t)n * m;
    int rc, status = EXIT_OK;
    mdpm_rt_metric v;
    memset(&v, 0, sizeof v);
    v.n_states = n, v.n_actions = m, v.n_pairs = (uint32_t)N;
    char *sb = mdl->state_names ? names_blob(mdl->state_names, n, &v.state_names_len) : NULL;
    char *ab = mdl->action_names ? names_blob(mdl->action_names, m, &v.action_names_len) : NULL;
    v.state_names = sb, v.action_names = ab;
    mdpm_rt_demo d = {0};
    rc = (mdl->state_names && !sb) || (mdl->action_names && !ab) ? MDPM_ERR_NOMEM
                                                                : mdpm_demo_alloc(ctx, &v, &d);
    if (!rc)
        rc = mdpm_demo_load(ctx, demo, &v, &d);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        status = rc == MDPM_ERR_IO || rc == MDPM_ERR_NOMEM ? EXIT_FAIL : EXIT_USAGE;
    }
    for (uint32_t k = 0; k < d.len; k++)
        mark[d.samples[k].pair / m] = 1;
    mdpm_demo_release(ctx, &d);
    free(sb);
    free(ab);
    return status;
}

/* The scores over every state (ok) and the undemonstrated ones (un, ok_u,
 * hits per action, n_opt optimal actions), and one optimal action per
 * state (best). */
typedef struct scores {
    uint32_t ok, ok_u, un, top_a;
    size_t n_opt;
} scores;

static void score_all(uint32_t n, uint32_t m, const double *Q, const uint8_t *optset, const int32_t *act,
                      const uint8_t *mark, uint32_t *hits, int32_t *best, scores *sc)
{
    /* un, ok_u, hits, n_opt: over the undemonstrated states, which
     * are every state without --demo (mark stays 0) */
    uint32_t ok = 0, ok_u = 0, un = 0, top_a = 0;
    size_t n_opt = 0;
    for (uint32_t s = 0; s < n; s++) {
        const uint8_t *o = optset + (size_t)s * m;
        uint32_t k = 0;
        for (uint32_t b = 0; b < m; b++)
            k += o[b];
        /* every action optimal: any answer is, '?' included */
        int c = k == m || (act[s] >= 0 && o[act[s]]);
        ok += c;
        if (!mark[s]) {
            un++, ok_u += c, n_opt += k;
            for (uint32_t b = 0; b < m; b++)
                hits[b] += o[b];
        }
        best[s] = k == m && m > 1 ? LAYOUT_ALL : (int32_t)mdpm__plan_greedy(m, Q + (size_t)s * m);
    }
    for (uint32_t b = 1; b < m; b++)
        if (hits[b] > hits[top_a])
            top_a = b;
    sc->ok = ok, sc->ok_u = ok_u, sc->un = un, sc->top_a = top_a, sc->n_opt = n_opt;
}

/* The scores, as JSON or as text lines. */
static void print_scores(const char *model, const char *policy, const char *demo, double gamma, int json,
                         const mdpm_model *mdl, const uint32_t *hits, const scores *sc)
{
    uint32_t n = mdl->n_states, m = mdl->n_actions, ok = sc->ok, ok_u = sc->ok_u, un = sc->un,
             top_a = sc->top_a;
    size_t n_opt = sc->n_opt;
    char num[16];
    snprintf(num, sizeof num, "%u", top_a);
    if (json) {
        printf("{\"model\":");
        cli_json_str(model);
        printf(",\"policy\":");
        cli_json_str(policy);
        printf(",\"demo\":");
        cli_json_str(demo);
        printf(",\"gamma\":");
        cli_json_num(gamma);
        printf(",\"states\":%u,\"undemonstrated_states\":%u,\"all\":", n, un);
        cli_json_num(n ? (double)ok / n : 0);
        printf(",\"undemonstrated\":");
        cli_json_num(demo && un ? (double)ok_u / un : NAN);
        printf(",\"best_constant\":");
        cli_json_num(un ? (double)hits[top_a] / un : NAN);
        printf(",\"best_constant_action\":");
        if (un)
            printf("%u", top_a);
        else
            printf("null");
        printf(",\"best_constant_action_name\":");
        cli_json_str(un && mdl->action_names ? mdl->action_names[top_a] : NULL);
        printf(",\"uniform_random\":");
        cli_json_num(un ? (double)n_opt / ((double)un * m) : NAN);
        printf("}\n");
    } else {
        printf("all\t%.9g\n", n ? (double)ok / n : 0);
        if (demo)
            printf("undemonstrated\t%.9g\n", un ? (double)ok_u / un : NAN);
        printf("best-constant\t%.9g\t%s\n", un ? (double)hits[top_a] / un : NAN,
               !un ? "-" : mdl->action_names ? cli_esc(mdl->action_names[top_a]) : num);
        printf("uniform-random\t%.9g\n", un ? (double)n_opt / ((double)un * m) : NAN);
    }
}

int cmd_score(int argc, char **argv)
{
    cli_args a;
    const char *opt, *pos, *model = NULL, *policy = NULL, *demo = NULL, *layout = NULL, *svg = NULL;
    double gamma = NAN;
    int json = 0;
    mdpm_parse_opts po;
    mdpm_parse_opts_default(&po);
    cli_init(&a, "score", argc, argv);
    while (cli_next(&a, &opt, &pos)) {
        if (pos) {
            if (!model)
                model = pos;
            else if (!policy)
                policy = pos;
            else
                cli_usage_error("score", "unexpected argument '%s'", pos);
        } else if (cli_is(opt, "--help", "-h")) {
            fputs(score_help, stdout);
            return EXIT_OK;
        } else if (cli_is(opt, "--demo", NULL)) {
            demo = cli_value(&a);
        } else if (cli_is(opt, "--gamma", NULL)) {
            gamma = cli_double(&a, cli_value(&a));
            if (!(gamma >= 0 && gamma < 1))
                cli_usage_error("score", "--gamma must be in [0,1)");
        } else if (cli_is(opt, "--ignore-observations", NULL)) {
            po.ignore_observations = 1;
        } else if (cli_is(opt, "--layout", NULL)) {
            layout = cli_value(&a);
        } else if (cli_is(opt, "--svg", NULL)) {
            svg = cli_value(&a);
        } else if (cli_is(opt, "--json", NULL)) {
            json = 1;
        } else {
            cli_unknown_option(&a);
        }
    }
    if (!model || !policy)
        cli_usage_error("score", "need MODEL and POLICY");
    if (svg && !layout)
        cli_usage_error("score", "--svg needs --layout COLSxROWS");
    if (json && layout)
        cli_usage_error("score", "--json and --layout: give one");
    uint32_t cols = 0, rows = 0;
    if (layout)
        layout_parse("score", layout, 0, &cols, &rows);
    {
        const char *inputs[] = {model, policy, demo};
        static const char *const names[] = {"MODEL", "POLICY", "--demo"};
        cli_stdin_once("score", 3, inputs, names);
        cli_refuse_same_file("score", svg, 3, inputs);
        cli_check_output("score", "--svg", svg);
    }
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx)
        return EXIT_FAIL;
    mdpm_model *mdl = NULL;
    int rc = mdpm_model_load(ctx, model, &po, &mdl);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        mdpm_ctx_free(ctx);
        return rc == MDPM_ERR_IO || rc == MDPM_ERR_NOMEM ? EXIT_FAIL : EXIT_USAGE;
    }
    uint32_t n = mdl->n_states, m = mdl->n_actions;
    size_t N = (size_t)n * m;
    if (layout)
        layout_parse("score", layout, n, &cols, &rows);
    int status = EXIT_OK, has = 0;
    for (size_t p = 0; p < N; p++)
        has |= mdl->r[p] != 0;
    if (!has) {
        fprintf(stderr, "mdpm score: %s has no rewards (every R is 0): there is no optimal policy "
                        "to score against; add R: lines\n", model);
        status = EXIT_USAGE;
    }
    int from_model = 0;
    if (status == EXIT_OK && isnan(gamma)) {
        if (mdpm__plan_gamma(mdl, &gamma, &from_model)) {
            fprintf(stderr, "mdpm score: %s has discount %g; value iteration needs < 1: give --gamma\n",
                    model, mdl->discount);
            status = EXIT_USAGE;
        } else if (!from_model) {
            fprintf(stderr, "mdpm score: %s has no discount line; solving with gamma %g\n", model, gamma);
        }
    }
    int32_t *act = malloc(n * sizeof *act), *best = malloc(n * sizeof *best);
    double *top = malloc(n * sizeof *top), *Q = malloc(N * sizeof *Q), *V = calloc(n, sizeof *V);
    uint8_t *optset = malloc(N ? N : 1), *mark = calloc(n ? n : 1, 1);
    uint32_t *hits = calloc(m ? m : 1, sizeof *hits);
    mdpm__plan_mdp x;
    memset(&x, 0, sizeof x);
    if (status == EXIT_OK && (!act || !best || !top || !Q || !V || !optset || !mark || !hits)) {
        fprintf(stderr, "mdpm score: out of memory\n");
        status = EXIT_FAIL;
    }
    if (status == EXIT_OK)
        status = read_policy(ctx, policy, mdl, act, top);
    if (status == EXIT_OK && demo)
        status = mark_demo(ctx, mdl, demo, mark);
    if (status == EXIT_OK) {
        uint32_t it;
        if (mdpm__plan_mdp_init(&x, n, m, mdl->P) ||
            mdpm__plan_solve(&x, mdl->r, gamma, MDPM__SOLVE_TOL, 10000000, V, Q, &it)) {
            fprintf(stderr, "mdpm score: value iteration did not converge\n");
            status = EXIT_FAIL;
        }
    }
    if (status == EXIT_OK) {
        mdpm__plan_optimal_set(n, m, Q, MDPM__TIE_TOL, optset);
        scores sc;
        score_all(n, m, Q, optset, act, mark, hits, best, &sc);
        print_scores(model, policy, demo, gamma, json, mdl, hits, &sc);
        uint32_t ok = sc.ok;
        if (layout) {
            layout_policy lp = {n, m, (const char *const *)mdl->action_names, act, demo ? mark : NULL, top};
            printf("\npolicy (%u of %u state%s optimal)\n", ok, n, cli_s(n));
            layout_text(stdout, &lp, cols, rows);
            layout_policy lo = {n, m, (const char *const *)mdl->action_names, best, NULL, NULL};
            printf("\noptimal (one optimal action per state; * where every action is)\n");
            layout_text(stdout, &lo, cols, rows);
            if (svg && layout_svg(ctx, "score", svg, &lp, cols, rows))
                status = EXIT_FAIL;
        }
        if (fflush(stdout) || ferror(stdout)) {
            fprintf(stderr, "mdpm score: error writing output\n");
            status = EXIT_FAIL;
        }
    }
    mdpm__plan_mdp_free(&x);
    free(act), free(best), free(top), free(Q), free(V), free(optset), free(mark), free(hits);
    mdpm_model_free(ctx, mdl);
    mdpm_ctx_free(ctx);
    return status;
}

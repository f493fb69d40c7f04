/* SPDX-License-Identifier: MIT */
/*
 * bench_learn.c -- learning quality of the runtime's classifier and of the
 * query strategies, measured against optimal policies (value iteration) on
 * worlds of several shapes (docs/results.md, "Bandwidth" and "Queries").
 *
 *   bench_learn sigma [--trials T] [--seed S] [--worlds LIST]
 *   bench_learn query [--trials T] [--seed S] [--worlds LIST] [--learner 1]
 *   bench_learn fig4 [--trials T] [--seed S] [--worlds LIST] [--eta E]
 *
 * sigma: for each world and demonstration size (5, 10, 20, 30, 50 % of the
 * states, optimal labels, one random goal per trial) the all-state correct
 * rate of the fixed bandwidths 0.05 0.1 0.2 0.4 and of the bandwidth rules
 * (the rules see only the demonstration and the metric).
 * query: active learning from one random start state, every strategy
 * labelled by the optimal policy, classified with mdpm_sigma_auto at every
 * step; the all-state rate averaged over 10-50 % demonstrated.  With
 * --learner 1 every world's file carries the default learner the compiler
 * chose (mdpm_learner_choose), and the walk classifies and queries with it
 * (mdpm_rt_learner_of at every step) instead of the paper's rule at sigma auto.
 * fig4: the same loop to the whole state space, the rate at 5 10 20 30 50
 * 70 100 % demonstrated (the paper's Fig. 4), optimal or Boltzmann labels.
 * A state counts as correct when the classifier's action is optimal; a tie
 * at the top of the posterior (`?` in `mdpm classify`) is not correct.
 * Worlds: grid (6x6, slip 0.1), clusters (link 0.3) -- the worlds the rules
 * were chosen on -- and the held-out fourrooms (11x11 walls, 4 doors),
 * obstacles (7x7 with 9 blocked cells) and random (30 states, 4 actions);
 * file:PATH loads any model (held out; its own rewards are ignored: the
 * goal is drawn per trial like the others); the default list ends with
 * file:examples/grid.mdp, so run it from the repository's root.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdpm/mdpm.h"
#include "xp.h"

typedef struct world {
    const char *name;
    int held_out;
    mdpm_model *model;
    uint8_t *buf;
    size_t len;
    mdpm_rt_metric v;
    xp_mdp x;
} world;

/* A grid world from a map ('#' wall, anything else a cell): actions
 * up/down/left/right, the intended move with 0.9, each perpendicular one
 * with 0.05; a move into a wall or off the map stays. */
static int gen_map(mdpm_ctx *ctx, const char *const *map, uint32_t rows, mdpm_model **out)
{
    uint32_t cols = (uint32_t)strlen(map[0]), n = 0;
    int idx[32][32];
    for (uint32_t r = 0; r < rows; r++)
        for (uint32_t c = 0; c < cols; c++)
            idx[r][c] = map[r][c] == '#' ? -1 : (int)n++;
    static const int dr[4] = {-1, 1, 0, 0}, dc[4] = {0, 0, -1, 1};
    static const char *const an[4] = {"up", "down", "left", "right"};
    double *P = calloc((size_t)n * 4 * n, sizeof *P);
    char **sn = calloc(n, sizeof *sn);
    if (!P || !sn)
        return MDPM_ERR_NOMEM;
    for (uint32_t r = 0; r < rows; r++)
        for (uint32_t c = 0; c < cols; c++) {
            int s = idx[r][c];
            if (s < 0)
                continue;
            sn[s] = malloc(16);
            snprintf(sn[s], 16, "r%uc%u", (unsigned)r, (unsigned)c);
            for (int a = 0; a < 4; a++)
                for (int k = 0; k < 3; k++) {
                    int dir = k == 0 ? a : (a < 2 ? 2 + (k - 1) : k - 1);
                    double pr = k == 0 ? 0.9 : 0.05;
                    int rr = (int)r + dr[dir], cc = (int)c + dc[dir];
                    int t = rr < 0 || rr >= (int)rows || cc < 0 || cc >= (int)cols ? -1 : idx[rr][cc];
                    P[((size_t)s * 4 + a) * n + (t < 0 ? s : t)] += pr;
                }
        }
    int rc = mdpm_model_new(ctx, n, 4, P, NULL, (const char *const *)sn, an, out);
    for (uint32_t s = 0; s < n; s++)
        free(sn[s]);
    free(sn);
    free(P);
    return rc;
}

static const char *const fourrooms[] = {
    "#############", "#.....#.....#", "#.....#.....#", "#...........#", "#.....#.....#",
    "#.....#.....#", "###.#####.###", "#.....#.....#", "#.....#.....#", "#...........#",
    "#.....#.....#", "#.....#.....#", "#############"};
static const char *const obstacles[] = {"..#....", ".....#.", ".##....", "....#..",
                                        "#...#..", "..#....", "....#.."};

static int use_learner; /* --learner 1: the file's default learner */

static int world_make(mdpm_ctx *ctx, const char *name, world *w)
{
    memset(w, 0, sizeof *w);
    w->name = name;
    int rc;
    if (!strcmp(name, "grid"))
        rc = mdpm_gen_grid(ctx, 6, 6, 0.1, &w->model);
    else if (!strcmp(name, "clusters"))
        rc = mdpm_gen_clusters(ctx, 0.3, &w->model);
    else if (!strcmp(name, "random"))
        w->held_out = 1, rc = mdpm_gen_random(ctx, 30, 4, 0.1, 0.2, 7, &w->model);
    else if (!strcmp(name, "fourrooms"))
        w->held_out = 1, rc = gen_map(ctx, fourrooms, 13, &w->model);
    else if (!strcmp(name, "obstacles"))
        w->held_out = 1, rc = gen_map(ctx, obstacles, 7, &w->model);
    else if (!strncmp(name, "file:", 5))
        w->held_out = 1, rc = mdpm_model_load(ctx, name + 5, NULL, &w->model);
    else
        return MDPM_ERR_INVAL;
    if (rc)
        return rc;
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.threads = 1;
    mdpm_metric *mt;
    if ((rc = mdpm_compile(ctx, w->model, &o, &mt)))
        return rc;
    rc = mdpm_metric_encode(ctx, mt, w->model, MDPM_PREC_F32, &w->buf, &w->len);
    if (!rc && use_learner)
        rc = mdpm_learner_add(ctx, w->model, mt, &w->buf, &w->len, NULL);
    mdpm_metric_free(ctx, mt);
    if (rc || (rc = mdpm_rt_open(&w->v, w->buf, w->len)))
        return rc;
    return xp_mdp_init(&w->x, w->model->n_states, w->model->n_actions, w->model->P);
}

/* One trial's ground truth: a random goal state, the optimal sets. */
static void truth(const world *w, uint64_t *rng, double *Q, uint8_t *opt)
{
    uint32_t n = w->v.n_states, m = w->v.n_actions;
    double *r = calloc(n, sizeof *r), *rp = malloc((size_t)n * m * sizeof *rp),
           *V = calloc(n, sizeof *V);
    xp_reward_draw(XP_REWARD_GOAL, n, rng, r);
    xp_reward_pairs(n, m, r, rp);
    xp_solve(&w->x, rp, XP_SOLVE_GAMMA, XP_SOLVE_TOL, 100000, V, Q, NULL);
    xp_optimal_set(n, m, Q, XP_TIE_TOL, opt);
    free(r), free(rp), free(V);
}

/* All-state correct rate; a tie at the top is not correct. */
static double accuracy_with(const world *w, const mdpm_rt_demo *d, const mdpm_rt_learner *l,
                            const uint8_t *opt)
{
    uint32_t n = w->v.n_states, m = w->v.n_actions, ok = 0;
    mdpm_real nhat[16], pi[16];
    for (uint32_t x = 0; x < n; x++) {
        int b = mdpm_rt_classify_with(&w->v, d, l, x, nhat, pi);
        if (b >= 0 && mdpm_rt_top_count(pi, m) == 1 && opt[(size_t)x * m + (uint32_t)b])
            ok++;
    }
    return (double)ok / n;
}

/* With the learner mdpm classify uses (the goal member when it serves):
 * its decision, ties broken as classify breaks them. */
static double accuracy_why(const world *w, const mdpm_rt_demo *d, const mdpm_learner_why *why, const uint8_t *opt)
{
    uint32_t n = w->v.n_states, m = w->v.n_actions, ok = 0;
    mdpm_real nhat[16], pi[16], scratch[32];
    for (uint32_t x = 0; x < n; x++) {
        int b = mdpm_learner_classify(&w->v, d, why, x, nhat, pi);
        if (b >= 0)
            b = mdpm_learner_decision(&w->v, d, why, x, pi, scratch);
        if (b >= 0 && opt[(size_t)x * m + (uint32_t)b])
            ok++;
    }
    return (double)ok / n;
}

static double accuracy(const world *w, const mdpm_rt_demo *d, double sigma, const uint8_t *opt)
{
    mdpm_rt_learner l = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_UNIFORM, (mdpm_real)sigma, (mdpm_real)XP_ALPHA};
    return accuracy_with(w, d, &l, opt);
}

/* ------------------------------------------------------------- sigma */

static const double fixed[4] = {0.05, 0.1, 0.2, 0.4};
enum { N_FIXED = 4 };
static const char *const rule_names[] = {"loo(old)", "floor-max", "floor-median", "2x-median",
                                         "floor-mean", "2x-mean", "auto"};
static const int rule_stat[] = {0, 3, 1, 1, 2, 2};
static const double rule_mul[] = {0, 1, 1, 2, 1, 2};
enum { N_RULES = 7 };

/* The leave-one-out choice of the grid alone (the rule before the floor). */
static double loo_only(mdpm_ctx *ctx, const world *w, mdpm_rt_demo *d)
{
    double best = -INFINITY, bs = mdpm_sigma_grid[MDPM_SIGMA_GRID_LEN - 1];
    for (int i = 0; i < MDPM_SIGMA_GRID_LEN; i++) {
        double ll;
        mdpm_loo_loglik(ctx, &w->v, d, mdpm_sigma_grid[i], XP_ALPHA, &ll);
        if (ll >= best)
            best = ll, bs = mdpm_sigma_grid[i];
    }
    return bs;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Nearest-neighbour d* of each demonstrated state among the others:
 * which = 0 min, 1 median, 2 mean, 3 max. */
static double nn_stat(const world *w, const mdpm_rt_demo *d, int which)
{
    uint32_t k = 0, m = w->v.n_actions;
    uint32_t *st = malloc((d->len + 1) * sizeof *st);
    double *nn = malloc((d->len + 1) * sizeof *nn);
    for (uint32_t i = 0; i < d->len; i++) {
        uint32_t x = d->samples[i].pair / m, j;
        for (j = 0; j < k && st[j] != x; j++)
            ;
        if (j == k)
            st[k++] = x;
    }
    for (uint32_t i = 0; i < k; i++) {
        nn[i] = INFINITY;
        for (uint32_t j = 0; j < k; j++)
            if (j != i && mdpm_rt_state_dist(&w->v, st[i], st[j]) < nn[i])
                nn[i] = mdpm_rt_state_dist(&w->v, st[i], st[j]);
    }
    double r = 0;
    if (k >= 2) {
        qsort(nn, k, sizeof *nn, cmp_d);
        if (which == 0)
            r = nn[0];
        else if (which == 1)
            r = nn[k / 2];
        else if (which == 3)
            r = nn[k - 1];
        else {
            for (uint32_t i = 0; i < k; i++)
                r += nn[i];
            r /= k;
        }
    }
    free(st), free(nn);
    return r;
}

static int dense; /* --dense: the sigma study at 70, 90, 100 % demonstrated */

static void run_sigma(mdpm_ctx *ctx, world *w, uint32_t trials, uint64_t seed, double *out_fixed,
                      double *out_rules)
{
    static const double few[] = {0.05, 0.1, 0.2, 0.3, 0.5}, many[] = {0.7, 0.9, 1.0};
    const double *fracs = dense ? many : few;
    const int NF = dense ? 3 : 5;
    uint32_t n = w->v.n_states, m = w->v.n_actions;
    double *Q = malloc((size_t)n * m * sizeof *Q);
    uint8_t *opt = malloc((size_t)n * m);
    uint32_t *st = malloc(n * sizeof *st), *ac = malloc(n * sizeof *ac);
    mdpm_rt_demo d;
    mdpm_demo_alloc(ctx, &w->v, &d);
    double sf[N_FIXED] = {0}, sr[N_RULES] = {0};
    printf("# %s%s: %u states x %u actions; all-state %% per fraction\n", w->name,
           w->held_out ? " (held out)" : "", n, m);
    printf("# fraction");
    for (int k = 0; k < N_FIXED; k++)
        printf("\t%g", fixed[k]);
    for (int k = 0; k < N_RULES; k++)
        printf("\t%s", rule_names[k]);
    printf("\n");
    for (int f = 0; f < NF; f++) {
        double af[N_FIXED] = {0}, ar[N_RULES] = {0};
        for (uint32_t t = 0; t < trials; t++) {
            uint64_t rng = xp_trial_seed(seed, (uint32_t)f, t);
            truth(w, &rng, Q, opt);
            uint32_t count = (uint32_t)lround(fracs[f] * n);
            if (count < 1)
                count = 1;
            xp_demo_sample(n, m, count, Q, opt, 0, &rng, st, ac);
            mdpm_rt_demo_init(&d, d.samples, d.capacity);
            for (uint32_t i = 0; i < count; i++)
                mdpm_rt_demo_add(&d, &w->v, st[i], ac[i]);
            for (int k = 0; k < N_FIXED; k++)
                af[k] += accuracy(w, &d, fixed[k], opt);
            double loo = loo_only(ctx, w, &d);
            ar[0] += accuracy(w, &d, loo, opt);
            for (int k = 1; k < N_RULES - 1; k++) {
                double fl = rule_mul[k] * nn_stat(w, &d, rule_stat[k]);
                ar[k] += accuracy(w, &d, loo > fl ? loo : fl, opt);
            }
            double s;
            mdpm_sigma_auto(ctx, &w->v, &d, XP_ALPHA, &s, NULL);
            ar[N_RULES - 1] += accuracy(w, &d, s, opt);
        }
        printf("%g", fracs[f]);
        for (int k = 0; k < N_FIXED; k++)
            printf("\t%.1f", 100 * af[k] / trials), sf[k] += af[k] / trials / NF;
        for (int k = 0; k < N_RULES; k++)
            printf("\t%.1f", 100 * ar[k] / trials), sr[k] += ar[k] / trials / NF;
        printf("\n");
    }
    for (int k = 0; k < N_FIXED; k++)
        out_fixed[k] = sf[k];
    for (int k = 0; k < N_RULES; k++)
        out_rules[k] = sr[k];
    mdpm_demo_release(ctx, &d);
    free(Q), free(opt), free(st), free(ac);
}

/* ------------------------------------------------------------- query */

static const int strategies[] = {MDPM_QUERY_EER, MDPM_QUERY_VARIANCE, MDPM_QUERY_RANDOM,
                                 MDPM_QUERY_BIASED, MDPM_QUERY_PERMUTATION};

enum { N_STRAT = 5 };

/* One active-learning walk: from `start`, strategy `s` asks and the
 * labeller answers (optimal, or Boltzmann with eta > 0) until `last`
 * states are demonstrated; acc[k-1] is the all-state rate with k
 * demonstrated, at sigma auto, where want[k-1] is set.  Returns the number
 * of queries for a state already demonstrated. */
static uint32_t walk(mdpm_ctx *ctx, world *w, mdpm_rt_demo *d, int s, uint32_t start,
                     const double *Q, const uint8_t *opt, double eta, uint64_t lrng, uint64_t qseed,
                     uint32_t last, const uint8_t *want, double *acc)
{
    uint32_t m = w->v.n_actions, x = start, repeats = 0;
    mdpm_rt_demo_init(d, d->samples, d->capacity);
    /* random and permutation need sigma only where they are scored */
    int need = strategies[s] != MDPM_QUERY_RANDOM && strategies[s] != MDPM_QUERY_PERMUTATION;
    for (uint32_t k = 1; k <= last; k++) {
        mdpm_rt_demo_add(d, &w->v, x, xp_demo_label(m, Q + (size_t)x * m, opt + (size_t)x * m, eta, &lrng));
        double sg = 1;
        mdpm_rt_learner l = {MDPM_MEMBER_PAIRS, MDPM_PRIOR_UNIFORM, 1, (mdpm_real)XP_ALPHA};
        mdpm_learner_why why;
        int picked = 0;
        if (use_learner && !mdpm_learner_pick(ctx, &w->v, d, &why)) {
            l = why.l; /* the kernel: the query strategies score kernels */
            picked = 1;
        } else if (need || want[k - 1])
            mdpm_sigma_auto(ctx, &w->v, d, XP_ALPHA, &sg, NULL), l.sigma = (mdpm_real)sg;
        if (want[k - 1]) /* what classify would answer: the goal member where it serves */
            acc[k - 1] = picked ? accuracy_why(w, d, &why, opt) : accuracy_with(w, d, &l, opt);
        if (k == last) {
            if (picked)
                mdpm_learner_why_free(ctx, &why);
            break;
        }
        uint32_t got;
        int rc;
        if (picked && why.goals && strategies[s] == MDPM_QUERY_EER)
            /* the default strategy with the goal member: mdpm query's */
        {
            double e;
            rc = mdpm_query_top_goals(&w->v, d, &why, 1, &x, &e);
        }
        else
            rc = mdpm_query_top_with(ctx, &w->v, d, strategies[s], &l, xp_trial_seed(qseed, k, 0), 1, &x, NULL);
        if (picked)
            mdpm_learner_why_free(ctx, &why);
        got = rc == 1;
        rc = rc < 0 ? rc : got ? MDPM_OK : MDPM_ERR_INVAL;
        if (rc) {
            fprintf(stderr, "query failed: %s\n", mdpm_strerror(rc));
            exit(1);
        }
        /* the contract: never a demonstrated state while others remain */
        for (uint32_t i = 0; i < d->len; i++)
            repeats += d->samples[i].pair / m == x;
    }
    return repeats;
}

static void run_query(mdpm_ctx *ctx, world *w, uint32_t trials, uint64_t seed, double *out)
{
    uint32_t n = w->v.n_states, m = w->v.n_actions;
    uint32_t lo = (uint32_t)lround(0.1 * n), hi = (uint32_t)lround(0.5 * n), bad = 0;
    double *Q = malloc((size_t)n * m * sizeof *Q), *acc = malloc(n * sizeof *acc), sum[N_STRAT] = {0};
    uint8_t *opt = malloc((size_t)n * m), *want = calloc(n, 1);
    for (uint32_t k = lo; k <= hi; k++)
        want[k - 1] = 1;
    mdpm_rt_demo d;
    mdpm_demo_alloc(ctx, &w->v, &d);
    for (uint32_t t = 0; t < trials; t++) {
        uint64_t rng = xp_trial_seed(seed, 100, t);
        truth(w, &rng, Q, opt);
        uint32_t start = mdpm_rng_below(&rng, n);
        for (int s = 0; s < N_STRAT; s++) {
            bad += walk(ctx, w, &d, s, start, Q, opt, 0, xp_trial_seed(seed, 200, t),
                        xp_trial_seed(seed, 300, t), hi, want, acc);
            for (uint32_t k = lo; k <= hi; k++)
                sum[s] += acc[k - 1] / (hi - lo + 1) / trials;
        }
    }
    printf("%s%s", w->name, w->held_out ? "*" : "");
    for (int s = 0; s < N_STRAT; s++)
        printf("\t%.1f", 100 * sum[s]), out[s] = sum[s];
    printf("\t%+.1f\t%u\n", 100 * (sum[0] - sum[2]), bad);
    mdpm_demo_release(ctx, &d);
    free(Q), free(acc), free(opt), free(want);
}

/* Fig. 4 of the paper: all-state rate against the demonstrated fraction
 * for every strategy, from one random start state, labels optimal (eta 0)
 * or Boltzmann (eta > 0, Eq. 2); sigma auto at every step. */
static void run_fig4(mdpm_ctx *ctx, world *w, uint32_t trials, uint64_t seed, double eta)
{
    static const double fr[] = {0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0};
    enum { NFR = 7 };
    uint32_t n = w->v.n_states, m = w->v.n_actions, at[NFR];
    double *Q = malloc((size_t)n * m * sizeof *Q), *acc = malloc(n * sizeof *acc);
    double sum[N_STRAT][NFR] = {{0}}, sq[N_STRAT][NFR] = {{0}};
    uint8_t *opt = malloc((size_t)n * m), *want = calloc(n, 1);
    for (int f = 0; f < NFR; f++) {
        at[f] = (uint32_t)lround(fr[f] * n);
        at[f] = at[f] < 1 ? 1 : at[f];
        want[at[f] - 1] = 1;
    }
    mdpm_rt_demo d;
    mdpm_demo_alloc(ctx, &w->v, &d);
    for (uint32_t t = 0; t < trials; t++) {
        uint64_t rng = xp_trial_seed(seed, 400, t);
        truth(w, &rng, Q, opt);
        uint32_t start = mdpm_rng_below(&rng, n);
        for (int s = 0; s < N_STRAT; s++) {
            walk(ctx, w, &d, s, start, Q, opt, eta, xp_trial_seed(seed, 500, t), xp_trial_seed(seed, 600, t),
                 n, want, acc);
            for (int f = 0; f < NFR; f++) {
                double a = acc[at[f] - 1];
                sum[s][f] += a, sq[s][f] += a * a;
            }
        }
    }
    printf("# fig4 %s, %s labels, %u trials: all-state %% (mean +- std)\nfraction\teer\tvariance\trandom\tbiased\tpermutation\n",
           w->name, eta > 0 ? "eta 3" : "optimal", trials);
    for (int f = 0; f < NFR; f++) {
        printf("%g", fr[f]);
        for (int s = 0; s < N_STRAT; s++) {
            double mu = sum[s][f] / trials, var = trials > 1 ? (sq[s][f] - trials * mu * mu) / (trials - 1) : 0;
            printf("\t%.1f +- %.1f", 100 * mu, 100 * sqrt(var > 0 ? var : 0));
        }
        printf("\n");
    }
    mdpm_demo_release(ctx, &d);
    free(Q), free(acc), free(opt), free(want);
}

int main(int argc, char **argv)
{
    const char *mode = argc > 1 ? argv[1] : "";
    uint32_t trials = 16;
    uint64_t seed = 1;
    const char *list = "grid,clusters,fourrooms,obstacles,random,file:examples/grid.mdp";
    for (int i = 2; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--trials"))
            trials = (uint32_t)atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--seed"))
            seed = (uint64_t)atoll(argv[i + 1]);
        else if (!strcmp(argv[i], "--worlds"))
            list = argv[i + 1];
        else if (!strcmp(argv[i], "--dense"))
            dense = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--learner"))
            use_learner = atoi(argv[i + 1]);
    }
    double eta = 0;
    for (int i = 2; i + 1 < argc; i += 2)
        if (!strcmp(argv[i], "--eta"))
            eta = atof(argv[i + 1]);
    if (strcmp(mode, "sigma") && strcmp(mode, "query") && strcmp(mode, "fig4")) {
        fprintf(stderr, "usage: bench_learn sigma|query|fig4 [--trials T] [--seed S] [--worlds a,b] [--eta E]\n");
        return 2;
    }
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    char names[256];
    snprintf(names, sizeof names, "%s", list);
    double table[8][N_RULES + N_FIXED];
    const char *wn[8];
    int nw = 0;
    if (!strcmp(mode, "query"))
        printf("# all-state %% averaged over 10-50 %% demonstrated, %u trials; * = held out\n"
               "world\teer\tvariance\trandom\tbiased\tpermutation\teer-random\trepeats\n", trials);
    for (char *tok = strtok(names, ","); tok && nw < 8; tok = strtok(NULL, ",")) {
        world w;
        int rc = world_make(ctx, tok, &w);
        if (rc) {
            fprintf(stderr, "world %s: %s\n", tok, mdpm_strerror(rc));
            return 1;
        }
        wn[nw] = w.name;
        if (!strcmp(mode, "sigma"))
            run_sigma(ctx, &w, trials, seed, table[nw], table[nw] + N_FIXED);
        else if (!strcmp(mode, "query"))
            run_query(ctx, &w, trials, seed, table[nw]);
        else
            run_fig4(ctx, &w, trials, seed, eta);
        nw++;
        xp_mdp_free(&w.x);
        mdpm_buffer_free(ctx, w.buf, w.len);
        mdpm_model_free(ctx, w.model);
        fflush(stdout);
    }
    if (!strcmp(mode, "sigma")) {
        printf("\n# summary: all-state %% averaged over fractions; best fixed and each rule's gap to it\n"
               "world\tbest_fixed");
        for (int k = 0; k < N_RULES; k++)
            printf("\t%s", rule_names[k]);
        printf("\n");
        for (int i = 0; i < nw; i++) {
            double b = 0;
            for (int k = 0; k < N_FIXED; k++)
                if (table[i][k] > b)
                    b = table[i][k];
            printf("%s\t%.1f", wn[i], 100 * b);
            for (int k = 0; k < N_RULES; k++)
                printf("\t%.1f (%+.1f)", 100 * table[i][N_FIXED + k], 100 * (table[i][N_FIXED + k] - b));
            printf("\n");
        }
    }
    mdpm_ctx_free(ctx);
    return 0;
}

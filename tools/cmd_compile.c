/* SPDX-License-Identifier: MIT */
/* cmd_compile.c -- `mdpm compile`: model file in, metric file out. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"

static const char compile_head[] =
    "usage: mdpm compile MODEL -o OUT [options]\n"
    "\n"
    "Compute the lax-bisimulation metric of the MDP in MODEL (Cassandra format,\n"
    "formats/cassandra-mdp.md) and write it to OUT (formats/mdpm-metric.md).\n"
    "OUT is replaced atomically: on any error or interruption it is left as it was.\n"
    "OUT may not be the model or the ground file (refused, exit 2).\n"
    "\n"
    "Example: mdpm compile examples/grid.mdp -o grid.mdpm\n"
    "\n";

/* The options, shared with mdpm-mpi compile (tools/mpi/). */
const char compile_options_help[] =
    "Options:\n"
    "  -o, --output OUT       metric file to write ('-' for stdout)\n"
    "  --gamma G              weight of the Kantorovich term, in [0,1] (default: the\n"
    "                         model's discount: line, else 0.9)\n"
    "  --ground-weight W      weight c_g of the ground distance (default 1-G)\n"
    "  --reward-weight W      weight c_r of |r(x,a)-r(y,b)| (default 0); c_g+c_r <= 1\n"
    "  --ground KIND          hops (default), zero-one, or a file of 'x y d' lines\n"
    "  --tol T                guaranteed |d - d*| bound for G<1 (default 1e-6)\n"
    "  --max-iter N           stop after N iterations (default 1000); warns if so;\n"
    "                         0 stores D = delta_{d0} (the ground metric, one pass)\n"
    "  --precision P          f32, u16 (default) or u8 storage of distances\n"
    "  --store S              pairs (default): d* and D over every pair of pairs;\n"
    "                         states: d*, d0, rewards and the transition rows, from\n"
    "                         which the runtime derives D on demand (a file that\n"
    "                         grows with n^2 + n*m*support, not (n*m)^2)\n"
    "  --prob-tol T           allowed |row sum - 1| in the model (default 1e-5)\n"
    "  --ignore-observations  read a POMDP as its underlying MDP (observation-\n"
    "                         dependent rewards folded in as pomdp-solve does)\n"
    "  --solver S             auto (default): pi for a model with one action (a\n"
    "                         Markov chain) where it wins clearly: rows of at\n"
    "                         most 16 states, at least half of the state pairs\n"
    "                         with a transport LP (rows of 3+ states), and 100\n"
    "                         or more iterations for value iteration to reach\n"
    "                         T (G >= 0.86 at T = 1e-6) within --max-iter; else\n"
    "                         fast.  fast: value iteration with bounds and\n"
    "                         closed forms; reference: a fresh GLPK simplex per\n"
    "                         LP (the ground truth); or pi (policy iteration:\n"
    "                         few passes, for chains, G near 1 and G = 1).  The\n"
    "                         summary line and inspect name the solver run\n"
    "                         (docs/performance.md, \"The default solver\")\n"
    "  --threads N            worker threads (default: MDPM_THREADS, else one per\n"
    "                         CPU this process may use: affinity, cgroup quota,\n"
    "                         at most 64); the output is bit-identical for\n"
    "                         every N\n"
    "  --memory-limit SIZE    the most memory the compile may take, in bytes or with\n"
    "                         a suffix K, M, G or T (powers of 1024), or 'none'\n"
    "                         (default: the machine's physical memory); a compile\n"
    "                         that cannot fit fails before its iterations (exit 1)\n"
    "  --no-names             do not store state/action names in OUT\n"
    "  --learner L            auto (default): simulate goal tasks on the model and\n"
    "                         store the kernel and bandwidths that generalize best\n"
    "                         (the learner section, format 1.2; docs/runtime.md);\n"
    "                         paper: no learner section, the file of format 1.0/1.1\n"
    "                         (classify then uses the paper's rule, Eqs. 5-6)\n"
    "  --checkpoint FILE      save the whole state to FILE every N iterations (not\n"
    "                         the model, a ground file or OUT: refused, exit 2)\n"
    "  --checkpoint-every N   N for --checkpoint (default 10; when pi runs, also\n"
    "                         picked by auto: passes, default 1: a pass costs\n"
    "                         about ten iterations)\n"
    "  --resume               continue from --checkpoint FILE if it exists; the\n"
    "                         result is bit-identical to an uninterrupted run.\n"
    "                         FILE is removed once OUT is written\n"
    "  -q, --quiet            no progress line and no summary\n"
    "  -h, --help             this help\n"
    "\n"
    "The metric (docs/metric.md):\n"
    "  delta_d((x,a),(y,b)) = c_r|r(x,a)-r(y,b)| + c_g d0(x,y) + G K_d(P(x,a),P(y,b))\n"
    "  d_{k+1}(x,y) = Hausdorff_{delta_{d_k}}({x}xA, {y}xA), d_0 = ground distance\n"
    "iterated until |d_{k+1}-d_k| <= T(1-G)/G; OUT holds d* and D = delta_{d*}.\n"
    "\n"
    "Exit status: 0 written; 1 failure (I/O, LP); 2 usage error (an output that\n"
    "cannot be written included: checked before any work) or malformed model;\n"
    "130/143 interrupted (SIGINT/SIGTERM).\n";

/* mdpm-mpi's differ in two: --solver (no pi) and --learner (no learner) */
static const char mpi_solver_help[] =
    "  --solver S             auto (default) or fast, which auto is here, or\n"
    "                         reference (a fresh GLPK simplex per LP: the ground\n"
    "                         truth); pi does not run over ranks (refused, exit\n"
    "                         2: use mdpm compile).  For a model with one action,\n"
    "                         where mdpm compile's auto may pick pi, the file is\n"
    "                         that of mdpm compile --solver fast\n";
static const char mpi_learner_help[] =
    "  --learner L            accepted and ignored: mdpm-mpi writes the file of\n"
    "                         mdpm compile --learner paper (no learner section)\n";

static void put_between(FILE *f, const char *from, const char *to)
{
    fwrite(from, 1, (size_t)(to - from), f);
}

void compile_print_options(FILE *f, int mpi)
{
    const char *h = compile_options_help, *s = strstr(h, "  --solver S"), *t = strstr(h, "  --threads N"),
               *l = strstr(h, "  --learner L"), *c = strstr(h, "  --checkpoint FILE");
    if (!mpi || !s || !t || !l || !c || !(s < t && t < l && l < c)) {
        fputs(h, f);
        return;
    }
    put_between(f, h, s);
    fputs(mpi_solver_help, f);
    put_between(f, t, l);
    fputs(mpi_learner_help, f);
    fputs(c, f);
}

volatile sig_atomic_t got_signal;

static void on_signal(int sig) { got_signal = sig; }

void compile_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

static void fmt_time(char *buf, size_t n, double s)
{
    if (s < 60)
        snprintf(buf, n, "%.1fs", s);
    else if (s < 3600)
        snprintf(buf, n, "%dm%02ds", (int)(s / 60), (int)fmod(s, 60));
    else
        snprintf(buf, n, "%dh%02dm", (int)(s / 3600), (int)fmod(s / 60, 60));
}

/*
 * One line that shows only what is known: the iteration, pairs done of the
 * pairs in it, the last change once there is one, the bound once it is
 * defined, elapsed, and the library's estimate of the time left -- or,
 * before it has one (iteration 1), this iteration's end from its own pace.
 * Before iteration 1, "setting up" and the time so far: on large models
 * that takes seconds (docs/performance.md, "Set-up").
 */
int compile_progress(void *ud, const mdpm_progress *p)
{
    progress_state *ps = ud;
    ps->setup = p->setup;
    ps->setup_seconds = p->setup_seconds;
    if (got_signal)
        return 1;
    if (!ps->show)
        return 0;
    if (p->setup) {
        char t[32];
        fmt_time(t, sizeof t, p->elapsed);
        fprintf(stderr, "\r\033[Ksetting up (before iteration 1), elapsed %s", t);
        ps->shown = 1;
        return 0;
    }
    if (p->iteration != ps->iteration || p->final_pass != ps->final_pass) {
        ps->iteration = p->iteration;
        ps->final_pass = p->final_pass;
        ps->iter_t0 = p->elapsed;
    }
    char line[320], t[32];
    size_t k = 0;
    double pct = p->pairs_total ? 100.0 * (double)p->pairs_done / (double)p->pairs_total : 100.0;
    if (p->final_pass)
        k += (size_t)snprintf(line + k, sizeof line - k, "final pass");
    else
        k += (size_t)snprintf(line + k, sizeof line - k, "iteration %u", p->iteration);
    k += (size_t)snprintf(line + k, sizeof line - k, ": %llu of %llu pairs (%.1f%%)",
                          (unsigned long long)p->pairs_done, (unsigned long long)p->pairs_total, pct);
    if (!p->final_pass && p->change >= 0)
        k += (size_t)snprintf(line + k, sizeof line - k, ", change %.3g (stop at %.3g)", p->change,
                              p->threshold);
    if (!p->final_pass && p->bound >= 0)
        k += (size_t)snprintf(line + k, sizeof line - k, ", bound %.3g", p->bound);
    fmt_time(t, sizeof t, p->elapsed);
    k += (size_t)snprintf(line + k, sizeof line - k, ", elapsed %s", t);
    double in_iter = p->elapsed - ps->iter_t0;
    if (p->remaining >= 0) {
        fmt_time(t, sizeof t, p->remaining);
        k += (size_t)snprintf(line + k, sizeof line - k, ", left ~%s", t);
    } else if (p->pairs_done > 0 && p->pairs_done < p->pairs_total && in_iter > 0.5) {
        double left = in_iter * (double)(p->pairs_total - p->pairs_done) / (double)p->pairs_done;
        fmt_time(t, sizeof t, left);
        k += (size_t)snprintf(line + k, sizeof line - k, ", this %s ends in ~%s",
                              p->final_pass ? "pass" : "iteration", t);
    }
    fprintf(stderr, "\r\033[K%s", line);
    ps->shown = 1;
    return 0;
}

/* The checkpoint kept and the command line that continues from it. */
static void resume_hint(const char *ckpt, int argc, char **argv, int has_resume)
{
    char **v = malloc(((size_t)argc + 2) * sizeof *v);
    if (!v)
        return;
    int k = 0;
    v[k++] = "mdpm";
    for (int i = 0; i < argc; i++)
        v[k++] = argv[i];
    if (!has_resume)
        v[k++] = "--resume";
    fprintf(stderr, "mdpm compile: checkpoint %s kept; continue with:\n  %s\n", cli_esc(ckpt),
            cli_esc(cli_shell_line(k, v)));
    free(v);
}

static int parse_precision(const char *s)
{
    if (!strcmp(s, "f32"))
        return MDPM_PREC_F32;
    if (!strcmp(s, "u16"))
        return MDPM_PREC_U16;
    if (!strcmp(s, "u8"))
        return MDPM_PREC_U8;
    return 0;
}

/* --memory-limit: digits, then K, M, G or T (powers of 1024), or 'none' */
static size_t parse_size(const char *v)
{
    if (!strcmp(v, "none"))
        return 0;
    uint64_t x = 0;
    const char *p = v;
    while (*p >= '0' && *p <= '9' && x <= UINT64_MAX / 10)
        x = x * 10 + (uint64_t)(*p++ - '0');
    unsigned sh = *p == 'K' ? 10 : *p == 'M' ? 20 : *p == 'G' ? 30 : *p == 'T' ? 40 : 0;
    if (sh)
        p++;
    if (p == v || *v < '0' || *v > '9' || *p || x == 0 || x > (uint64_t)SIZE_MAX >> sh)
        cli_usage_error("compile", "--memory-limit must be a positive size such as 4096M, 16G or none, got '%s'",
                        v);
    return (size_t)(x << sh);
}

/* The default --memory-limit: the physical memory (0, no limit, when it
 * cannot be told). */
static size_t physical_memory(void)
{
    long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGESIZE);
    if (pages <= 0 || size <= 0 || (uint64_t)pages > (uint64_t)SIZE_MAX / (uint64_t)size)
        return 0;
    return (size_t)pages * (size_t)size;
}

void compile_parse(compile_args *ca, int argc, char **argv, const char *head)
{
    cli_args a;
    const char *opt, *pos, *model_path = NULL, *out_path = NULL, *ground = "hops";
    int quiet = 0, precision = MDPM_PREC_U16, names = 1, gamma_given = 0;
    int store = MDPM_STORE_PAIRS, learner = 1;
    mdpm_compile_opts o;
    mdpm_parse_opts po;
    mdpm_compile_opts_default(&o);
    mdpm_parse_opts_default(&po);
    int every_given = 0, memory_given = 0;
    size_t memory_limit = 0;
    po.drop_reward_table = 1; /* the compile reads P and r only: N*n doubles less */
    cli_init(&a, "compile", argc, argv);
    while (cli_next(&a, &opt, &pos)) {
        if (pos) {
            if (model_path)
                cli_usage_error("compile", "more than one MODEL given ('%s' and '%s')", model_path, pos);
            model_path = pos;
        } else if (cli_is(opt, "--help", "-h")) {
            fputs(head, stdout);
            compile_print_options(stdout, strcmp(cli_prog, "mdpm") != 0);
            exit(EXIT_OK);
        } else if (cli_is(opt, "--output", "-o")) {
            out_path = cli_value(&a);
        } else if (cli_is(opt, "--gamma", NULL)) {
            o.gamma = cli_double(&a, cli_value(&a));
            gamma_given = 1;
        } else if (cli_is(opt, "--ground-weight", NULL)) {
            o.ground_weight = cli_double(&a, cli_value(&a));
        } else if (cli_is(opt, "--reward-weight", NULL)) {
            o.reward_weight = cli_double(&a, cli_value(&a));
        } else if (cli_is(opt, "--ground", NULL)) {
            ground = cli_value(&a);
        } else if (cli_is(opt, "--tol", NULL)) {
            o.tol = cli_double(&a, cli_value(&a));
        } else if (cli_is(opt, "--max-iter", NULL)) {
            o.max_iter = cli_u32(&a, cli_value(&a));
        } else if (cli_is(opt, "--prob-tol", NULL)) {
            po.prob_tol = cli_double(&a, cli_value(&a));
            if (!(po.prob_tol >= 0))
                cli_usage_error("compile", "--prob-tol must be >= 0");
        } else if (cli_is(opt, "--precision", NULL)) {
            const char *v = cli_value(&a);
            if (!(precision = parse_precision(v)))
                cli_usage_error("compile", "--precision must be f32, u16 or u8, got '%s'", v);
        } else if (cli_is(opt, "--store", NULL)) {
            const char *v = cli_value(&a);
            if (!strcmp(v, "pairs"))
                store = MDPM_STORE_PAIRS;
            else if (!strcmp(v, "states"))
                store = MDPM_STORE_STATES;
            else
                cli_usage_error("compile", "--store must be pairs or states, got '%s'", v);
        } else if (cli_is(opt, "--solver", NULL)) {
            const char *v = cli_value(&a);
            if (!strcmp(v, "auto"))
                o.solver = MDPM_SOLVER_AUTO;
            else if (!strcmp(v, "fast"))
                o.solver = MDPM_SOLVER_FAST;
            else if (!strcmp(v, "reference"))
                o.solver = MDPM_SOLVER_REFERENCE;
            else if (!strcmp(v, "pi"))
                o.solver = MDPM_SOLVER_PI;
            else
                cli_usage_error("compile", "--solver must be auto, fast, reference or pi, got '%s'", v);
        } else if (cli_is(opt, "--threads", NULL)) {
            o.threads = cli_u32(&a, cli_value(&a));
            if (o.threads == 0 || o.threads > 256)
                cli_usage_error("compile", "--threads must be from 1 to 256");
        } else if (cli_is(opt, "--quiet", "-q")) {
            quiet = 1;
        } else if (cli_is(opt, "--checkpoint", NULL)) {
            o.checkpoint_path = cli_value(&a);
        } else if (cli_is(opt, "--checkpoint-every", NULL)) {
            o.checkpoint_every = cli_u32(&a, cli_value(&a));
            every_given = 1;
            if (o.checkpoint_every == 0)
                cli_usage_error("compile", "--checkpoint-every must be at least 1");
        } else if (cli_is(opt, "--resume", NULL)) {
            o.resume = 1;
        } else if (cli_is(opt, "--learner", NULL)) {
            const char *v = cli_value(&a);
            if (!strcmp(v, "auto"))
                learner = 1;
            else if (!strcmp(v, "paper"))
                learner = 0;
            else
                cli_usage_error("compile", "--learner must be auto or paper, got '%s'", v);
        } else if (cli_is(opt, "--memory-limit", NULL)) {
            memory_limit = parse_size(cli_value(&a));
            memory_given = 1;
        } else if (cli_is(opt, "--no-names", NULL)) {
            names = 0;
        } else if (cli_is(opt, "--ignore-observations", NULL)) {
            po.ignore_observations = 1;
        } else {
            cli_unknown_option(&a);
        }
    }
    if (!model_path)
        cli_usage_error("compile", "no MODEL given");
    if (!out_path)
        cli_usage_error("compile", "no output file given (-o OUT)");
    if (o.solver == MDPM_SOLVER_PI && !every_given)
        o.checkpoint_every = 1; /* a pass and its evaluation: about ten iterations' work */
    if (o.resume && !o.checkpoint_path)
        cli_usage_error("compile", "--resume needs --checkpoint FILE");
    if (!o.threads)
        cli_check_threads_env("compile"); /* the default count reads it */
    /* nothing the user gave is overwritten: not by OUT, not by the checkpoint */
    int file_ground = strcmp(ground, "hops") && strcmp(ground, "zero-one");
    const char *inputs[] = {model_path, file_ground ? ground : NULL, out_path};
    static const char *const in_names[] = {"MODEL", "--ground"};
    cli_stdin_once("compile", 2, inputs, in_names);
    cli_refuse_same_file("compile", out_path, 2, inputs);
    cli_refuse_same_file("compile", o.checkpoint_path, 3, inputs);
    /* before any work: a compile of hours must not fail at its end */
    cli_check_output("compile", "-o", out_path);
    cli_check_output("compile", "--checkpoint", o.checkpoint_path);
    ca->model_path = model_path, ca->out_path = out_path, ca->ground = ground;
    ca->quiet = quiet, ca->precision = precision, ca->names = names, ca->store = store;
    ca->gamma_given = gamma_given;
    ca->every_given = every_given;
    ca->learner = learner;
    ca->memory_limit = memory_given ? memory_limit : physical_memory();
    ca->o = o, ca->po = po;
}

int compile_load(mdpm_ctx *ctx, compile_args *ca, FILE *err, mdpm_model **model, double **gm)
{
    mdpm_compile_opts *o = &ca->o;
    const char *ground = ca->ground;
    *model = NULL, *gm = NULL;
    mdpm_ctx_set_mem_limit(ctx, ca->memory_limit);
    if (mdpm_compile_opts_check(ctx, o)) {
        fprintf(err, "%s compile: %s\nTry '%s compile --help'.\n", cli_prog, mdpm_last_diag(ctx)->message,
                cli_prog);
        return EXIT_USAGE;
    }
    int rc = mdpm_model_load(ctx, ca->model_path, &ca->po, model);
    if (rc) {
        mdpm_diag_print(ctx, err);
        return rc == MDPM_ERR_IO || rc == MDPM_ERR_NOMEM ? EXIT_FAIL : EXIT_USAGE;
    }
    if (!ca->gamma_given && (*model)->has_discount) {
        /* the model's discount is the metric's gamma unless --gamma says otherwise */
        o->gamma = (*model)->discount;
        if (mdpm_compile_opts_check(ctx, o)) {
            fprintf(err, "%s compile: gamma %g from %s's discount: line: %s\n", cli_prog, o->gamma,
                    cli_esc(ca->model_path), mdpm_last_diag(ctx)->message);
            return EXIT_USAGE;
        }
        if (!ca->quiet)
            fprintf(stderr, "%s compile: gamma %g from the model's discount: line (--gamma sets another)\n",
                    cli_prog, o->gamma);
    }
    if (!strcmp(ground, "hops")) {
        o->ground = MDPM_GROUND_HOPS;
    } else if (!strcmp(ground, "zero-one")) {
        o->ground = MDPM_GROUND_ZERO_ONE;
    } else {
        size_t nn = (size_t)(*model)->n_states * (*model)->n_states;
        *gm = calloc(nn ? nn : 1, sizeof **gm);
        if (!*gm) {
            fprintf(err, "%s compile: out of memory for the ground distance\n", cli_prog);
            return EXIT_FAIL;
        }
        rc = mdpm_ground_load(ctx, ground, *model, *gm);
        if (rc) {
            mdpm_diag_print(ctx, err);
            return rc == MDPM_ERR_IO ? EXIT_FAIL : EXIT_USAGE;
        }
        o->ground = MDPM_GROUND_FILE;
        o->ground_matrix = *gm;
    }
    /* auto's pick is known once the model and gamma are: a pi run
     * checkpoints every pass unless told otherwise, as --solver pi does */
    if (o->solver == MDPM_SOLVER_AUTO && !ca->every_given &&
        mdpm_compile_solver(*model, o) == MDPM_SOLVER_PI)
        o->checkpoint_every = 1;
    return EXIT_OK;
}

void compile_warn(const mdpm_metric *mt)
{
    if (mt->iterations == 0) {
        fprintf(stderr, "%s compile: warning: --max-iter 0: no iteration; D = delta_{d0} and "
                        "no bound on |d - d*|\n", cli_prog);
    } else if (!mt->converged) {
        if (mt->bound_valid)
            fprintf(stderr,
                    "%s compile: warning: --max-iter %u reached before the tolerance; "
                    "last change %.3g, bound |d - d*| <= %.3g (asked for %.3g)\n",
                    cli_prog, mt->iterations, mt->last_change, mt->bound, mt->tol);
        else
            fprintf(stderr,
                    "%s compile: warning: --max-iter %u reached before the tolerance; "
                    "last change %.3g (gamma = 1: no bound on |d - d*|)\n",
                    cli_prog, mt->iterations, mt->last_change);
    }
}

/* The solver that ran, by its --solver name: auto runs fast or pi, and
 * only pi leaves a mark in the metric. */
static const char *solver_name(int asked, const mdpm_metric *mt)
{
    if (mt->policy_iteration)
        return "pi";
    return asked == MDPM_SOLVER_REFERENCE ? "reference" : "fast";
}

static double cli_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int cmd_compile(int argc, char **argv)
{
    compile_args ca;
    compile_parse(&ca, argc, argv, compile_head);
    const char *model_path = ca.model_path, *out_path = ca.out_path;
    int quiet = ca.quiet;
    mdpm_compile_opts o = ca.o;
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    if (!ctx) {
        fprintf(stderr, "mdpm compile: out of memory\n");
        return EXIT_FAIL;
    }
    compile_signals();

    int status = EXIT_FAIL, rc;
    mdpm_model *model = NULL;
    mdpm_metric *mt = NULL;
    double *gm = NULL;
    uint8_t *buf = NULL;
    size_t len = 0;
    progress_state ps = {!quiet && isatty(2), 0, 0, 0, 0, 0, 0};

    if ((status = compile_load(ctx, &ca, stderr, &model, &gm)) != EXIT_OK)
        goto done;
    status = EXIT_FAIL;
    o = ca.o; /* with compile_load's gamma and ground */
    /* always installed, also with -q: it is what reads got_signal */
    o.progress = compile_progress;
    o.progress_ud = &ps;
    rc = mdpm_compile(ctx, model, &o, &mt);
    if (ps.shown)
        fputs("\r\033[K", stderr);
    if (rc == MDPM_ERR_INTERRUPTED || got_signal)
        goto done;
    if (rc) {
        fprintf(stderr, "mdpm compile: %s: ", cli_esc(model_path));
        mdpm_diag_print(ctx, stderr);
        goto done;
    }
    compile_warn(mt);
    mdpm_encode_opts eo;
    mdpm_encode_opts_default(&eo);
    eo.precision = ca.precision;
    eo.store = ca.store;
    eo.names = ca.names ? model : NULL;
    eo.model = model;
    eo.ground_matrix = gm;
    rc = mdpm_metric_encode_opts(ctx, mt, &eo, &buf, &len);
    if (rc) {
        fprintf(stderr, "mdpm compile: %s\n", mdpm_last_diag(ctx)->message);
        goto done;
    }
    if (got_signal)
        goto done;
    if (ca.learner) {
        mdpm_learner l;
        if (!quiet && isatty(2))
            fputs("mdpm compile: choosing the default learner (simulated goal tasks)...", stderr);
        double t0 = cli_now();
        rc = mdpm_learner_add(ctx, model, mt, &buf, &len, &l);
        if (!quiet && isatty(2))
            fputs("\r\033[K", stderr);
        if (rc) {
            fprintf(stderr, "mdpm compile: %s\n", mdpm_last_diag(ctx)->message);
            goto done;
        }
        if (!quiet)
            fprintf(stderr, "mdpm compile: default learner: the %s kernel (simulated accuracy over "
                    "%u goal tasks: hops %.3f, pairs %.3f, standard error %.3f%s)%s; %.2f s\n",
                    l.row[0].member == MDPM_MEMBER_HOPS ? "hops" : "pairs", l.tasks, l.score_hops,
                    l.score_pairs, l.score_se,
                    l.row[0].undecided ? ": undecided, classify asks the demonstration" : "",
                    l.has_goals ? " and a goal table (every state's \"reward 1 there\" task)"
                    : l.n_states > MDPM_GOALS_MAX_STATES ? " (no goal table: more than 1024 states)"
                                                         : " (no goal table: fewer than two live states)",
                    cli_now() - t0);
        if (got_signal)
            goto done;
    }
    rc = mdpm_write_atomic(ctx, out_path, buf, len);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        goto done;
    }
    status = EXIT_OK;
    if (o.checkpoint_path)
        remove(o.checkpoint_path); /* the state it holds is now in OUT */
    char resumed[64] = "";
    if (mt->resumed_after) /* the counts that follow are this run's */
        snprintf(resumed, sizeof resumed, " (resumed after %s %u)", mt->policy_iteration ? "pass" : "iteration",
                 mt->resumed_after);
    if (!quiet)
        fprintf(stderr,
                "mdpm compile: wrote %s (%zu byte%s): %u state%s, %u action%s, %u iteration%s%s, "
                "last change %.3g, %s%.3g; %llu LP%s solved (%llu by a kept basis), %llu without an LP; "
                "set-up %.2f s; solver %s%s; %u thread%s\n",
                cli_esc(out_path), len, cli_s(len), mt->n_states, cli_s(mt->n_states), mt->n_actions,
                cli_s(mt->n_actions), mt->iterations, cli_s(mt->iterations), resumed, mt->last_change,
                mt->bound_valid ? "bound " : "no bound, change ", mt->bound_valid ? mt->bound : mt->last_change,
                (unsigned long long)mt->lps_solved, cli_s(mt->lps_solved), (unsigned long long)mt->lps_warm,
                (unsigned long long)mt->lps_skipped, ps.setup_seconds, solver_name(o.solver, mt),
                o.solver == MDPM_SOLVER_AUTO ? " (auto)" : "", mt->threads, cli_s(mt->threads));

done:
    if (got_signal) {
        fprintf(stderr, "mdpm compile: interrupted by %s%s; %s left untouched\n",
                got_signal == SIGINT ? "SIGINT" : "SIGTERM", ps.setup ? " during set-up" : "",
                cli_esc(out_path));
        struct stat st;
        if (o.checkpoint_path && stat(o.checkpoint_path, &st) == 0)
            resume_hint(o.checkpoint_path, argc, argv, o.resume);
        status = got_signal == SIGINT ? EXIT_SIGINT : EXIT_SIGTERM;
    }
    if (buf)
        mdpm_buffer_free(ctx, buf, len);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, model);
    free(gm);
    mdpm_ctx_free(ctx);
    return status;
}

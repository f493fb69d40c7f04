/* SPDX-License-Identifier: MIT */
/*
 * mdpm_mpi.c -- `mdpm-mpi compile`: one metric compile over MPI ranks
 * (docs/distributed.md).
 *
 *   mpiexec -n N mdpm-mpi compile MODEL -o OUT [every mdpm compile option]
 *
 * writes the file `mdpm compile MODEL -o OUT` writes, byte for byte.  Each
 * rank compiles a contiguous range of state rows (mdpm_part_plan()) with
 * the library's mdpm_compile_part(); after every iteration the ranks
 * exchange their rows of d (MPI_Allgatherv) and the change (MPI_Allreduce);
 * at the end rank 0 writes the file, asking each rank in turn for its share
 * of D, which arrives in pieces: no rank ever holds all of D.
 *
 * Faults: every collective step starts with a control reduction in which a
 * rank that failed (an LP, memory, I/O, a signal) says so; then every rank
 * stops, the lowest failing rank prints its one message, naming itself,
 * and every rank exits with its status.  A rank that dies outright takes
 * the job with it (the MPI launcher ends the others).  OUT appears only
 * once every rank has finished.
 */
#define _POSIX_C_SOURCE 200809L
#include <fcntl.h>
#include <math.h>
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#include "cli.h"
#include "mdpm/mdpm_part.h"

static const char mpi_head[] =
    "usage: mpiexec -n RANKS mdpm-mpi compile MODEL -o OUT [options]\n"
    "\n"
    "mdpm compile spread over MPI ranks: the same file, byte for byte, for any\n"
    "number of ranks and threads (docs/distributed.md).  Each rank holds the\n"
    "solver state of its share of the state pairs; rank 0 writes OUT atomically.\n"
    "OUT may not be the model or the ground file (refused, exit 2).\n"
    "--store states: rank 0 encodes d* and the model once every rank is done.\n"
    "--solver pi is refused (exit 2): policy iteration solves whole-model\n"
    "systems and does not split; run it with mdpm compile.  --solver auto (the\n"
    "default) runs fast here.\n"
    "--threads defaults to the CPUs of a node divided among its ranks.\n"
    "--checkpoint FILE keeps FILE.rR and FILE.rR.alt per rank R; --resume needs\n"
    "the same number of ranks.\n"
    "  --stats                one line per rank: rows, time, wait, memory, traffic\n"
    "\n"
    "Example: mpiexec -n 2 mdpm-mpi compile examples/grid.mdp -o grid.mdpm\n"
    "\n";

#define CHUNK ((size_t)1 << 14) /* values of D per message to rank 0 (128 KB) */
#define TAG_GO 1
#define TAG_D 2

typedef struct run {
    int rank, size;
    uint32_t *bounds;      /* size + 1 state rows */
    int *counts, *displs;  /* d's triangle per rank, for MPI_Allgatherv */
    int failed_rank, failed_status; /* after a failed control step */
    double wait, busy_from;  /* seconds in the exchange; start of the compile */
    double bytes;            /* sent and received in exchanges */
    uint32_t iters;
    progress_state ps;
} run;

/* The control step every collective starts with: status 0 (fine) or this
 * rank's exit status; v[1..] ride along (max over ranks).  Returns 0 when
 * every rank is fine, else the status of the lowest failing rank, who is
 * in failed_rank. */
static int control(run *R, int status, double *v, int nv)
{
    double in[4] = {status ? (double)(R->size - R->rank) : 0, 0, 0, 0}, out[4];
    for (int k = 0; k < nv; k++)
        in[1 + k] = v[k];
    MPI_Allreduce(in, out, 1 + nv, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    for (int k = 0; k < nv; k++)
        v[k] = out[1 + k];
    if (out[0] == 0)
        return 0;
    R->failed_rank = R->size - (int)out[0];
    R->failed_status = status;
    MPI_Bcast(&R->failed_status, 1, MPI_INT, R->failed_rank, MPI_COMM_WORLD);
    return R->failed_status;
}

static int sync_cb(void *ud, mdpm_part_sync *s)
{
    run *R = ud;
    double t = MPI_Wtime(), v[1] = {s->change};
    if (control(R, 0, v, 1))
        return 1;
    unsigned long long in[2] = {s->sums[0], s->sums[1]}, out[2];
    MPI_Allreduce(in, out, 2, MPI_UNSIGNED_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
    MPI_Allgatherv(MPI_IN_PLACE, 0, MPI_DOUBLE, s->d, R->counts, R->displs, MPI_DOUBLE, MPI_COMM_WORLD);
    s->change = v[0];
    s->sums[0] = out[0], s->sums[1] = out[1];
    R->wait += MPI_Wtime() - t;
    R->iters = s->iteration;
    /* each rank sends its rows to every other and receives theirs; plus
     * the two reductions (16 bytes each) */
    double total = 0;
    for (int r = 0; r < R->size; r++)
        total += R->counts[r];
    R->bytes += 8.0 * (total - R->counts[R->rank]) + 8.0 * R->counts[R->rank] * (R->size - 1) + 32;
    return 0;
}

static int rank_progress(void *ud, const mdpm_progress *p)
{
    run *R = ud;
    return compile_progress(&R->ps, p);
}

/* Print the message buffered in err (a failure of this rank), naming it. */
static void say(const run *R, const char *msg)
{
    if (R->size > 1)
        fprintf(stderr, "mdpm-mpi: rank %d of %d: %s", R->rank, R->size, msg);
    else
        fprintf(stderr, "%s", msg);
}

static int status_of(int rc)
{
    if (got_signal)
        return got_signal == SIGINT ? EXIT_SIGINT : EXIT_SIGTERM;
    return rc == MDPM_OK ? EXIT_OK : EXIT_FAIL;
}

/* Rank 0: the file, from its own D and every other rank's in turn. */
static int write_out(run *R, mdpm_ctx *ctx, const compile_args *ca, const mdpm_model *m, const mdpm_metric *mt,
                     const mdpm_part *part, double pairs_max, mdpm_writer **wp, FILE *err)
{
    int rc = mdpm_writer_open(ctx, ca->out_path, mt, ca->names ? m : NULL, ca->precision, pairs_max, wp);
    if (rc == MDPM_OK)
        rc = mdpm_writer_pairs(*wp, mt->D, (size_t)part->pairs_count);
    double *buf = NULL;
    uint32_t na = m->n_actions, N = m->n_states * na;
    for (int r = 1; r < R->size; r++) {
        int go = rc == MDPM_OK && !got_signal;
        if (go && !buf && !(buf = malloc(CHUNK * sizeof *buf))) {
            fprintf(err, "out of memory for the receive buffer\n");
            rc = MDPM_ERR_NOMEM, go = 0;
        }
        MPI_Send(&go, 1, MPI_INT, r, TAG_GO, MPI_COMM_WORLD);
        if (!go)
            continue;
        uint64_t left = mdpm_tri_row(N, (uint64_t)R->bounds[r + 1] * na) - mdpm_tri_row(N, (uint64_t)R->bounds[r] * na);
        while (left) { /* every piece is received, even after a failed write */
            int k = (int)(left < CHUNK ? left : CHUNK);
            MPI_Recv(buf, k, MPI_DOUBLE, r, TAG_D, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            if (rc == MDPM_OK)
                rc = mdpm_writer_pairs(*wp, buf, (size_t)k);
            left -= (uint64_t)k;
        }
    }
    free(buf);
    if (rc && rc != MDPM_ERR_NOMEM)
        mdpm_diag_print(ctx, err);
    return rc;
}

/* Rank 0, --store states: the file mdpm compile encodes, from d*, which
 * every rank holds whole, and the model. */
static int encode_states(mdpm_ctx *ctx, const compile_args *ca, const mdpm_model *m, const double *gm,
                         const mdpm_metric *mt, uint8_t **buf, size_t *len, FILE *err)
{
    mdpm_encode_opts eo;
    mdpm_encode_opts_default(&eo);
    eo.precision = ca->precision;
    eo.store = MDPM_STORE_STATES;
    eo.names = ca->names ? m : NULL;
    eo.model = m;
    eo.ground_matrix = gm;
    int rc = mdpm_metric_encode_opts(ctx, mt, &eo, buf, len);
    if (rc)
        fprintf(err, "mdpm-mpi compile: %s\n", mdpm_last_diag(ctx)->message);
    return rc;
}

/* Every other rank: its D when rank 0 asks for it. */
static void send_share(const mdpm_metric *mt, const mdpm_part *part)
{
    int go;
    MPI_Recv(&go, 1, MPI_INT, 0, TAG_GO, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    for (uint64_t at = 0; go && at < part->pairs_count; at += CHUNK) {
        uint64_t k = part->pairs_count - at < CHUNK ? part->pairs_count - at : CHUNK;
        MPI_Send(mt->D + at, (int)k, MPI_DOUBLE, 0, TAG_D, MPI_COMM_WORLD);
    }
}

/* --resume: the latest iteration every rank holds a checkpoint of (0:
 * none); a file that is not a checkpoint, or is another part's (another
 * number of ranks), fails the rank with a message in err. */
static int agree_resume(run *R, mdpm_ctx *ctx, const char *paths[2], const mdpm_part *part, uint32_t *iter,
                        FILE *err)
{
    unsigned mine[2] = {0, 0}, *all = malloc(2 * sizeof(unsigned) * (size_t)R->size);
    int status = EXIT_OK;
    if (!all) {
        fprintf(err, "out of memory\n");
        status = EXIT_FAIL;
    }
    for (int k = 0; k < 2 && status == EXIT_OK; k++) {
        uint32_t it, rows[2];
        int rc = mdpm_checkpoint_probe(ctx, paths[k], &it, rows);
        if (rc == MDPM_OK && (rows[0] != part->x0 || rows[1] != part->x1)) {
            fprintf(err, "%s: a checkpoint of state rows %u..%u, and this rank's are %u..%u: resume with the "
                         "number of ranks that wrote it\n", paths[k], rows[0], rows[1], part->x0, part->x1);
            status = EXIT_USAGE;
        } else if (rc == MDPM_OK) {
            mine[k] = it;
        } else if (rc != MDPM_ERR_IO) {
            mdpm_diag_print(ctx, err);
            status = EXIT_USAGE;
        }
    }
    if ((status = control(R, status, NULL, 0)) != 0) {
        free(all);
        return status;
    }
    MPI_Allgather(mine, 2, MPI_UNSIGNED, all, 2, MPI_UNSIGNED, MPI_COMM_WORLD);
    *iter = 0;
    for (int k = 0; k < 2; k++) {
        unsigned it = mine[k];
        int everywhere = it > 0;
        for (int r = 0; r < R->size && everywhere; r++)
            everywhere = all[2 * r] == it || all[2 * r + 1] == it;
        if (everywhere && it > *iter)
            *iter = it;
    }
    free(all);
    return EXIT_OK;
}

static double peak_mb(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss / 1024.0;
}

/* --stats: each rank's rows, time, exchanges and memory, in rank order
 * through rank 0. */
static void print_rank_stats(const run *R, const mdpm_part *part, double busy, mdpm_ctx *ctx)
{
    char line[256];
    snprintf(line, sizeof line,
             "mdpm-mpi: rank %d: rows %u..%u, %llu pairs of D; compile %.2f s, of which %.2f s in "
             "exchanges; peak RSS %.1f MB (library %.1f MB); %.0f bytes exchanged per iteration\n",
             R->rank, part->x0, part->x1, (unsigned long long)part->pairs_count, busy, R->wait, peak_mb(),
             mdpm_ctx_mem_peak(ctx) / 1048576.0, R->iters ? R->bytes / R->iters : 0.0);
    /* in rank order, through rank 0 */
    if (R->rank == 0) {
        fputs(line, stderr);
        for (int r = 1; r < R->size; r++) {
            MPI_Recv(line, sizeof line, MPI_CHAR, r, TAG_GO, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
            fputs(line, stderr);
        }
    } else {
        MPI_Send(line, sizeof line, MPI_CHAR, 0, TAG_GO, MPI_COMM_WORLD);
    }
}

/* Which process is which rank: a rank that dies outright is reported by
 * the launcher by its pid. */
static void announce_ranks(const run *R, int quiet)
{
    char me[80], host[64] = "?";
    gethostname(host, sizeof host - 1);
    snprintf(me, sizeof me, "%ld@%.60s", (long)getpid(), host);
    char *all = R->rank == 0 ? malloc(sizeof me * (size_t)R->size) : NULL;
    MPI_Gather(me, sizeof me, MPI_CHAR, all, sizeof me, MPI_CHAR, 0, MPI_COMM_WORLD);
    if (!quiet && all) {
        fprintf(stderr, "mdpm-mpi: %d ranks: state rows (pid@host)", R->size);
        for (int r = 0; r < R->size; r++)
            fprintf(stderr, "%s %u..%u (%s)", r ? "," : "", R->bounds[r], R->bounds[r + 1], all + sizeof me * r);
        fprintf(stderr, "\n");
    }
    free(all);
}

static int compile_main(run *R, compile_args *ca, int stats)
{
    char *msg = NULL;
    size_t msg_len = 0;
    FILE *err = open_memstream(&msg, &msg_len);
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    mdpm_model *m = NULL;
    mdpm_metric *mt = NULL;
    mdpm_writer *w = NULL;
    uint8_t *sbuf = NULL; /* a states-store file, rank 0 */
    size_t slen = 0;
    double *gm = NULL;
    char ck[2][4096];
    const char *ckp[2] = {NULL, NULL};
    mdpm_part part;
    memset(&part, 0, sizeof part);
    int st = !err || !ctx ? EXIT_FAIL : EXIT_OK;
    if (!err)
        err = stderr;
    else if (!ctx)
        fprintf(err, "out of memory\n");
    if (st == EXIT_OK)
        st = compile_load(ctx, ca, err, &m, &gm);
    uint32_t n = m ? m->n_states : 0;
    if (st == EXIT_OK && (uint64_t)n * (n - 1) / 2 > 0x7FFFFFFF) {
        fprintf(err, "mdpm-mpi compile: %u states: d has more entries than one MPI message can carry\n", n);
        st = EXIT_FAIL;
    }
    if (st == EXIT_OK && mdpm_part_plan(ctx, m, (uint32_t)R->size, R->bounds)) {
        mdpm_diag_print(ctx, err);
        st = EXIT_FAIL;
    }
    if (st == EXIT_OK) {
        for (int r = 0; r < R->size; r++) {
            R->displs[r] = (int)mdpm_tri_row(n, R->bounds[r]);
            R->counts[r] = (int)(mdpm_tri_row(n, R->bounds[r + 1]) - R->displs[r]);
        }
        part.x0 = R->bounds[R->rank], part.x1 = R->bounds[R->rank + 1];
        part.sync = sync_cb, part.ud = R;
        if (ca->o.checkpoint_path) {
            snprintf(ck[0], sizeof ck[0], "%s.r%d", ca->o.checkpoint_path, R->rank);
            snprintf(ck[1], sizeof ck[1], "%s.r%d.alt", ca->o.checkpoint_path, R->rank);
            ckp[0] = ck[0], ckp[1] = ck[1];
            ca->o.checkpoint_path = ck[0];
            part.checkpoint_alt = ck[1];
        }
    }
    if ((st = control(R, st, NULL, 0)) != 0)
        goto out;
    if (ca->o.resume && (st = agree_resume(R, ctx, ckp, &part, &part.resume_iter, err)) != 0)
        goto out;
    announce_ranks(R, ca->quiet);
    ca->o.progress = rank_progress;
    ca->o.progress_ud = R;
    R->busy_from = MPI_Wtime();
    int rc = mdpm_compile_part(ctx, m, &ca->o, &part, &mt);
    if (R->ps.shown)
        fputs("\r\033[K", stderr);
    if (rc == MDPM_ERR_INTERRUPTED && R->failed_rank >= 0) { /* another rank's failure, met in sync */
        st = R->failed_status;
        goto out;
    }
    if (rc && !got_signal) {
        fprintf(err, "%s: ", cli_esc(ca->model_path));
        mdpm_diag_print(ctx, err);
    }
    double busy = MPI_Wtime() - R->busy_from;
    /* the largest D value over all ranks: the u16/u8 scale in the header */
    double v[1] = {0};
    for (uint64_t k = 0; rc == MDPM_OK && k < part.pairs_count; k++)
        v[0] = fmax(v[0], mt->D[k]);
    if ((st = control(R, status_of(rc), v, 1)) != 0)
        goto out;
    int states = ca->store == MDPM_STORE_STATES;
    if (R->rank == 0) {
        compile_warn(mt);
        if (states) /* no D in the file: d* (every rank's) and the model */
            rc = encode_states(ctx, ca, m, gm, mt, &sbuf, &slen, err);
        else
            rc = write_out(R, ctx, ca, m, mt, &part, v[0], &w, err);
    } else if (!states) {
        send_share(mt, &part);
    }
    if ((st = control(R, status_of(rc), NULL, 0)) != 0)
        goto out;
    /* every rank has finished: OUT appears */
    if (R->rank == 0) {
        rc = states ? mdpm_write_atomic(ctx, ca->out_path, sbuf, slen) : mdpm_writer_commit(w);
        if (rc)
            mdpm_diag_print(ctx, err);
    }
    w = NULL;
    if ((st = control(R, status_of(rc), NULL, 0)) != 0)
        goto out;
    for (int k = 0; k < 2; k++)
        if (ckp[k])
            remove(ckp[k]); /* the state they hold is now in OUT */
    unsigned long long lps[3] = {mt->lps_solved, mt->lps_warm, mt->lps_skipped}, sum[3];
    MPI_Reduce(lps, sum, 3, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
    if (stats)
        print_rank_stats(R, &part, busy, ctx);
    if (R->rank == 0 && !ca->quiet)
        fprintf(stderr,
                "mdpm-mpi compile: wrote %s: %u state%s, %u action%s, %u iteration%s on %d rank%s, last change "
                "%.3g, %s%.3g; %llu LP%s solved (%llu by a kept basis), %llu without an LP\n",
                cli_esc(ca->out_path), mt->n_states, cli_s(mt->n_states), mt->n_actions, cli_s(mt->n_actions),
                mt->iterations, cli_s(mt->iterations), R->size, cli_s((unsigned long long)R->size), mt->last_change,
                mt->bound_valid ? "bound " : "no bound, change ", mt->bound_valid ? mt->bound : mt->last_change,
                sum[0], cli_s(sum[0]), sum[1], sum[2]);
    st = EXIT_OK;
out:
    if (err != stderr)
        fclose(err);
    if (st != EXIT_OK && R->failed_rank == R->rank) {
        if (got_signal)
            fprintf(stderr, "mdpm-mpi compile: rank %d interrupted by %s; %s left untouched\n", R->rank,
                    got_signal == SIGINT ? "SIGINT" : "SIGTERM", cli_esc(ca->out_path));
        else
            say(R, msg && *msg ? msg : "failed\n");
    }
    free(msg);
    mdpm_writer_abort(w);
    if (sbuf)
        mdpm_buffer_free(ctx, sbuf, slen);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, m);
    free(gm);
    mdpm_ctx_free(ctx);
    return st;
}

/* This process's rank as the launcher tells it, before MPI is started
 * (Hydra and Intel MPI, Open MPI, PMIx, Slurm); 0 when started alone. */
static int launcher_rank(void)
{
    static const char *const vars[] = {"PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "SLURM_PROCID"};
    for (size_t k = 0; k < sizeof vars / sizeof vars[0]; k++) {
        const char *v = getenv(vars[k]);
        if (v && *v)
            return atoi(v);
    }
    return 0;
}

int main(int argc, char **argv)
{
    cli_prog = "mdpm-mpi";
    if (argc < 2 || strcmp(argv[1], "compile") != 0) {
        int help = argc >= 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"));
        fputs(mpi_head, help ? stdout : stderr);
        fputs("Run 'mdpm-mpi compile --help' for the options.\n\n"
              "Exit status: 0 written (or this help); 1 failure (I/O, LP); 2 usage error (no\n"
              "command compile, an output that cannot be written, a malformed model);\n"
              "130/143 interrupted (SIGINT/SIGTERM).\n", help ? stdout : stderr);
        return help ? EXIT_OK : EXIT_USAGE;
    }
    /* Usage errors and --help: the same on every rank, said by rank 0, and
     * before MPI starts (a rank that ends early would take the others down
     * with a launcher's error report). */
    int keep_out = -1, keep_err = -1;
    if (launcher_rank() != 0) {
        fflush(NULL);
        FILE *null = fopen("/dev/null", "w");
        if (null) {
            keep_out = dup(1), keep_err = dup(2);
            dup2(fileno(null), 1), dup2(fileno(null), 2);
            fclose(null);
        }
    }
    compile_args ca;
    int stats = 0;
    for (int k = 2; k < argc; k++) /* ours, not mdpm compile's */
        if (!strcmp(argv[k], "--stats")) {
            stats = 1;
            memmove(argv + k, argv + k + 1, (size_t)(argc - k) * sizeof *argv);
            argc--, k--;
        }
    compile_parse(&ca, argc - 1, argv + 1, mpi_head);
    if (ca.o.solver == MDPM_SOLVER_PI) {
        fprintf(stderr, "mdpm-mpi compile: --solver pi does not run over ranks (policy iteration solves "
                        "whole-model systems); use mdpm compile\n");
        return EXIT_USAGE;
    }
    /* parts: auto is the fast solver (the library would run it anyway; said
     * here so that compile_load() keeps the iterations' checkpoint interval) */
    if (ca.o.solver == MDPM_SOLVER_AUTO)
        ca.o.solver = MDPM_SOLVER_FAST;
    if (keep_out >= 0) {
        fflush(NULL);
        dup2(keep_out, 1), dup2(keep_err, 2);
        close(keep_out), close(keep_err);
    }
    int provided;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    run R;
    memset(&R, 0, sizeof R);
    R.failed_rank = -1;
    MPI_Comm_rank(MPI_COMM_WORLD, &R.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &R.size);
    if (R.rank != 0)
        ca.quiet = 1; /* notes (the model's discount, the summary) once, from rank 0 */
    /* threads: the node's CPUs shared among its ranks */
    if (!ca.o.threads) {
        MPI_Comm node;
        int local = 1;
        if (MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node) == MPI_SUCCESS) {
            MPI_Comm_size(node, &local);
            MPI_Comm_free(&node);
        }
        /* MDPM_THREADS per rank when set (compile_parse checked it), else
         * the CPUs this process may use (affinity, cgroup quota) shared */
        unsigned env, cpus = mdpm__cpu_count();
        if (mdpm__threads_env(&env) == 1)
            ca.o.threads = env;
        else
            ca.o.threads = cpus > (unsigned)local ? cpus / (unsigned)local : 1;
    }
    compile_signals();
    R.ps.show = !ca.quiet && R.rank == 0 && isatty(2);
    R.bounds = calloc((size_t)R.size + 1, sizeof *R.bounds);
    R.counts = calloc((size_t)R.size, sizeof *R.counts);
    R.displs = calloc((size_t)R.size, sizeof *R.displs);
    int st;
    if (!R.bounds || !R.counts || !R.displs) {
        fprintf(stderr, "mdpm-mpi: rank %d: out of memory\n", R.rank);
        MPI_Abort(MPI_COMM_WORLD, EXIT_FAIL);
        return EXIT_FAIL;
    }
    st = compile_main(&R, &ca, stats);
    free(R.bounds);
    free(R.counts);
    free(R.displs);
    if (st == EXIT_SIGINT || st == EXIT_SIGTERM) {
        /* Hydra, once it has forwarded a signal, may lose the ranks' exit
         * statuses and exit 0 (seen here in 3 runs of 4): MPI_Abort hands
         * the status to the launcher itself.  Everything is cleaned up and
         * said by now, so MPICH's own "application called MPI_Abort" line
         * goes to /dev/null. */
        fflush(NULL);
        int null = open("/dev/null", O_WRONLY);
        if (null >= 0)
            dup2(null, 2);
        MPI_Abort(MPI_COMM_WORLD, st);
    }
    MPI_Finalize();
    return st;
}

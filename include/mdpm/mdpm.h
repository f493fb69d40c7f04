/* SPDX-License-Identifier: MIT */
/**
 * @file mdpm.h
 * @brief The mdpm host library: read MDP models, compile the
 * lax-bisimulation metric of Melo & Lopes (docs/metric.md), encode it as a
 * metric file (formats/mdpm-metric.md).
 *
 * Memory: every allocation goes through the context's allocator hook
 * (mdpm_alloc_fn, the shape of Lua's lua_Alloc); objects are carved from
 * arenas obtained through it.  The library keeps no global mutable state of
 * its own; distinct contexts may be used from distinct threads.  (GLPK keeps
 * a thread-local environment; mdpm installs its hooks there per call.)
 *
 * Errors: negative MDPM_ERR_* codes (mdpm_rt.h).  Functions that read text
 * also leave a diagnostic -- file, line, column, message -- in the context,
 * readable with mdpm_last_diag().
 */
#ifndef MDPM_H
#define MDPM_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "mdpm_format.h"
#include "mdpm_rt.h"
#include "mdpm/mdpm_version.h" /* generated: the library version (MDPM_VERSION_*) */

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------- context */

/**
 * Allocator hook.  nsize == 0: free ptr (of size osize), return NULL.
 * ptr == NULL: allocate nsize bytes (osize is 0).  Otherwise resize.
 * Must return memory aligned for any object type, or NULL on failure.
 */
typedef void *(*mdpm_alloc_fn)(void *ud, void *ptr, size_t osize, size_t nsize);

/** A context: the allocator, the memory limit and the last diagnostic (opaque). */
typedef struct mdpm_ctx mdpm_ctx;

/** A diagnostic.  line/col are 1-based; 0 when not applicable. */
typedef struct mdpm_diag {
    char file[256];
    unsigned line, col;
    char message[512];
} mdpm_diag;

/** New context.  alloc == NULL selects a malloc/realloc/free hook.  Returns
 * NULL if the context itself cannot be allocated.
 * @param alloc the allocator hook, or NULL for malloc/realloc/free
 * @param ud passed to every call of `alloc`
 * @return the context, or NULL
 */
mdpm_ctx *mdpm_ctx_new(mdpm_alloc_fn alloc, void *ud);

/**
 * Free a context and everything still allocated through it (NULL: nothing).
 * @param ctx the context, or NULL
 */
void mdpm_ctx_free(mdpm_ctx *ctx);

/**
 * The last diagnostic (message empty when none).
 * @param ctx the context
 * @return the diagnostic, owned by the context, valid until its next call
 */
const mdpm_diag *mdpm_last_diag(const mdpm_ctx *ctx);

/**
 * Text that may reach a terminal.  Names (in model, ground, demonstration
 * and metric files) and everything printed from them must be printable
 * UTF-8: no C0 control byte (< 0x20), no DEL (0x7f), no C1 control
 * (U+0080..U+009F), and no ill-formed sequence (a stray continuation byte,
 * an overlong form, a surrogate, beyond U+10FFFF, a truncated sequence) --
 * an 8-bit terminal reads bytes 0x80..0x9f as C1 controls.  The host
 * readers refuse such names; the runtime, within its flash budget, refuses
 * only C0 and DEL (MDPM_ERR_NAME_TEXT), so tools escape (mdpm_escape) every
 * name they print from a metric file.
 *
 * mdpm_text_seq: the length of the acceptable character at s[0..n), or 0
 * when s[0] starts an unacceptable one (or n == 0).
 * mdpm_text_check: the offset of the first unacceptable byte, or n when
 * all n bytes are acceptable.
 * @param s the text
 * @param n bytes at `s`
 * @return the character's length in bytes, or 0
 */
size_t mdpm_text_seq(const void *s, size_t n);

/**
 * The offset of the first unacceptable byte of s[0..n) (see mdpm_text_seq()).
 * @param s the text
 * @param n bytes at `s`
 * @return the offset, or n when every byte is acceptable
 */
size_t mdpm_text_check(const void *s, size_t n);

/**
 * Escape untrusted text for a terminal: every byte that mdpm_text_check()
 * would refuse (C0 and C1 controls, DEL, ill-formed UTF-8), and each byte of
 * the byte-order mark U+FEFF and of the bidirectional controls U+061C,
 * U+200E, U+200F, U+202A..U+202E and U+2066..U+2069 (valid in names, but
 * they reorder what a terminal shows), becomes the four characters \xNN
 * (lower-case hex); everything else is copied.  Writes at
 * most cap bytes including the terminating NUL, never splitting a character
 * or an escape; returns the length written (dst != NULL, cap > 0) or, with
 * dst == NULL, the length the whole escaped text needs.  Every diagnostic
 * the library leaves (mdpm_last_diag) has been through this.
 * @param dst the output, or NULL to measure
 * @param cap bytes at `dst`, including the NUL
 * @param src the untrusted text
 * @param n bytes at `src`
 * @return the length written, or (dst NULL) the length needed, without the NUL
 */
size_t mdpm_escape(char *dst, size_t cap, const void *src, size_t n);

/** Print the diagnostic as "file:line:col: message" (or "file: message" when
 * line is 0, or just the message when file is empty) plus newline.
 * @param ctx the context
 * @param f the stream (stderr, usually)
 */
void mdpm_diag_print(const mdpm_ctx *ctx, FILE *f);

/**
 * Set a limit on the bytes the context may hold at once (0 = no limit).
 * @param ctx the context
 * @param bytes the limit; 0 removes it
 */
void mdpm_ctx_set_mem_limit(mdpm_ctx *ctx, size_t bytes);

/**
 * Bytes currently held and the peak, through this context's allocator.
 * @param ctx the context
 * @return bytes held now
 */
size_t mdpm_ctx_mem_used(const mdpm_ctx *ctx);

/**
 * The most bytes the context has held at once.
 * @param ctx the context
 * @return the peak in bytes
 */
size_t mdpm_ctx_mem_peak(const mdpm_ctx *ctx);

/* ------------------------------------------------------------------ model */

/**
 * A finite MDP.  Transition and reward tables are dense, indexed by the
 * state-action pair p = s * n_actions + a and the successor t:
 *   P[p * n_states + t] = P(s, a, t)   rows sum to 1 (renormalized on read)
 *   R[p * n_states + t] = R(a, s, t)   as a reward ("values: cost" negated)
 *   r[p]                = sum_t P(s,a,t) R(a,s,t), the expected reward
 * Names are NULL when the file gave a count instead of a list.  R is NULL
 * when the model was read with mdpm_parse_opts.drop_reward_table.
 */
typedef struct mdpm_model {
    uint32_t n_states, n_actions;
    double discount;          /**< the file's `discount:` (1.0 when absent) */
    int has_discount;         /**< 1 when the file had a `discount:` line */
    int values_cost;          /**< 1 when the file said "values: cost" */
    char **state_names;       /**< n_states entries or NULL */
    char **action_names;      /**< n_actions entries or NULL */
    double *P, *R, *r;
    double *start;            /**< n_states entries, or NULL when absent */
    uint64_t source_hash;     /**< FNV-1a 64 of the source bytes */
    void *priv_;              /**< owned by the library */
} mdpm_model;

/** Options of the model readers (mdpm_parse_opts_default() sets the defaults). */
typedef struct mdpm_parse_opts {
    double prob_tol; /**< |row sum - 1| allowed; default 1e-5 */
    int ignore_observations; /**< 1: accept a POMDP, check its `observations:`
                                and `O:` lines, use the underlying MDP with
                                observation-dependent rewards folded in as
                                pomdp-solve does (formats/cassandra-mdp.md);
                                0 (default): refuse a POMDP */
    int drop_reward_table; /**< 1: once r is computed, release R (m->R is then
                              NULL; mdpm_model_write refuses the model).
                              The metric compiler and the solvers read only
                              P and r: the tools' compile drops R, which is
                              N*n doubles (11 MB for a 24x24 grid, 800 MB
                              for a 10,000-state chain).  0 (default): keep */
} mdpm_parse_opts;

/**
 * Fill `o` with the defaults (prob_tol 1e-5, a POMDP refused, R kept).
 * @param o the options to fill
 */
void mdpm_parse_opts_default(mdpm_parse_opts *o);

/**
 * Parse Cassandra's POMDP format in MDP mode (formats/cassandra-mdp.md).
 * `filename` is used in diagnostics only.  On MDPM_ERR_PARSE the
 * diagnostic says where and what.  opts may be NULL for defaults.
 * @param ctx the context (allocator, diagnostics)
 * @param text the model text
 * @param len bytes at `text`
 * @param filename the name diagnostics give
 * @param opts the options, or NULL for the defaults
 * @param out receives the model (release with mdpm_model_free())
 * @return 0, MDPM_ERR_PARSE (with the diagnostic) or another MDPM_ERR_* code
 */
int mdpm_model_parse(mdpm_ctx *ctx, const char *text, size_t len, const char *filename,
                     const mdpm_parse_opts *opts, mdpm_model **out);

/**
 * Read a whole file and parse it.  MDPM_ERR_IO when it cannot be read.
 * @param ctx the context (allocator, diagnostics)
 * @param path the model file
 * @param opts the options, or NULL for the defaults
 * @param out receives the model (release with mdpm_model_free())
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_model_load(mdpm_ctx *ctx, const char *path, const mdpm_parse_opts *opts,
                    mdpm_model **out);

/**
 * Free a model (NULL: nothing).
 * @param ctx the context (allocator, diagnostics)
 * @param m the model, or NULL
 */
void mdpm_model_free(mdpm_ctx *ctx, mdpm_model *m);

/** Write `m` in Cassandra MDP format (sparse `T:`/`R:` lines, values with
 * 17 significant digits so that they read back exactly).  MDPM_ERR_INVAL
 * for a model read without its reward table (drop_reward_table).
 * @param ctx the context (allocator, diagnostics)
 * @param m the model
 * @param f the stream
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_model_write(mdpm_ctx *ctx, const mdpm_model *m, FILE *f);

/**
 * Build a model from dense arrays (copied).  P and R as in mdpm_model; R may
 * be NULL (all zero); names may be NULL.  P rows must sum to 1 within
 * prob_tol.  For generators and tests.
 * @param ctx the context (allocator, diagnostics)
 * @param n_states states, >= 1
 * @param n_actions actions, >= 1
 * @param P n_states * n_actions * n_states probabilities, as mdpm_model.P
 * @param R rewards in the same layout, or NULL for zero
 * @param state_names n_states names, or NULL
 * @param action_names n_actions names, or NULL
 * @param out receives the model (release with mdpm_model_free())
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_model_new(mdpm_ctx *ctx, uint32_t n_states, uint32_t n_actions, const double *P,
                   const double *R, const char *const *state_names,
                   const char *const *action_names, mdpm_model **out);

/**
 * Index of a state / action by name or decimal index, or -1.
 * @param m the model
 * @param s a state name or decimal index
 * @return the index, or -1
 */
long mdpm_model_state_index(const mdpm_model *m, const char *s);

/**
 * Index of an action by name or decimal index, or -1.
 * @param m the model
 * @param s an action name or decimal index
 * @return the index, or -1
 */
long mdpm_model_action_index(const mdpm_model *m, const char *s);

/**
 * 64-bit FNV-1a.
 * @param data the bytes
 * @param len bytes at `data`
 * @return the hash
 */
uint64_t mdpm_fnv1a64(const void *data, size_t len);

/* ------------------------------------------------------------- generators */

/**
 * splitmix64: the one seeded generator behind every random choice of mdpm.
 * @param state the generator's state, advanced
 * @return the next 64 random bits
 */
uint64_t mdpm_rng_next(uint64_t *state);

/**
 * A uniform double in [0, 1) from the generator.
 * @param state the generator's state, advanced
 * @return a value in [0, 1)
 */
double mdpm_rng_uniform(uint64_t *state);

/**
 * A uniform integer in [0, k) from the generator.
 * @param state the generator's state, advanced
 * @param k the bound, >= 1
 * @return a value in [0, k)
 */
uint32_t mdpm_rng_below(uint64_t *state, uint32_t k);

/**
 * Seeded generators (docs/generators.md).  Random: each (x,a) reaches a
 * uniformly random subset of round(f*n) states, f uniform in [frac_lo,
 * frac_hi] (at least one), with probabilities proportional to 0.05 + U[0,1).
 * Grid: w x h cells, actions up/down/left/right; the intended move with
 * probability 1 - slip, each perpendicular one with slip/2; walls stay.
 * Clusters: eight 3x3 clusters (72 states) joined by doors crossed with
 * probability `link`; actions up/down/left/right/noop.
 * @param ctx the context (allocator, diagnostics)
 * @param n states
 * @param m actions
 * @param frac_lo the smallest fraction of states a pair reaches
 * @param frac_hi the largest fraction
 * @param seed the generator's seed
 * @param out receives the model (release with mdpm_model_free())
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_gen_random(mdpm_ctx *ctx, uint32_t n, uint32_t m, double frac_lo, double frac_hi,
                    uint64_t seed, mdpm_model **out);

/**
 * The grid world of w x h cells (see above).
 * @param ctx the context (allocator, diagnostics)
 * @param w columns
 * @param h rows
 * @param slip the probability of a perpendicular move, in [0, 1]
 * @param out receives the model (release with mdpm_model_free())
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_gen_grid(mdpm_ctx *ctx, uint32_t w, uint32_t h, double slip, mdpm_model **out);

/**
 * The eight-cluster model of 72 states (see above).
 * @param ctx the context (allocator, diagnostics)
 * @param link the probability of crossing a door
 * @param out receives the model (release with mdpm_model_free())
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_gen_clusters(mdpm_ctx *ctx, double link, mdpm_model **out);

/* --------------------------------------------------------- ground distance */

/**
 * Fill d0 (n_states * n_states, row-major) with the ground distance:
 * MDPM_GROUND_HOPS      shortest path in the undirected support graph
 *                       divided by the largest finite distance (1 if that
 *                       is 0); unreachable pairs 1.
 * MDPM_GROUND_ZERO_ONE  1 off the diagonal.
 * @param ctx the context (allocator, diagnostics)
 * @param m the model
 * @param kind MDPM_GROUND_HOPS or MDPM_GROUND_ZERO_ONE
 * @param d0 receives n_states * n_states distances
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_ground_compute(mdpm_ctx *ctx, const mdpm_model *m, int kind, double *d0);

/**
 * Read a user ground distance: TSV/whitespace lines `x y d` (names or
 * indices), `#` comments; sets d(x,y) = d(y,x) = d.  Every unordered pair of
 * distinct states must be given, consistently; d in [0,1]; d(x,x) = 0.
 * @param ctx the context (allocator, diagnostics)
 * @param path the ground distance file
 * @param m the model whose states it names
 * @param d0 receives n_states * n_states distances
 * @return 0, MDPM_ERR_IO, MDPM_ERR_PARSE (with the diagnostic) or another MDPM_ERR_* code
 */
int mdpm_ground_load(mdpm_ctx *ctx, const char *path, const mdpm_model *m, double *d0);

/**
 * mdpm_ground_load() from text in memory.
 * @param ctx the context (allocator, diagnostics)
 * @param text the ground distance text
 * @param len bytes at `text`
 * @param filename the name diagnostics give
 * @param m the model whose states it names
 * @param d0 receives n_states * n_states distances
 * @return 0, MDPM_ERR_PARSE (with the diagnostic) or another MDPM_ERR_* code
 */
int mdpm_ground_parse(mdpm_ctx *ctx, const char *text, size_t len, const char *filename,
                      const mdpm_model *m, double *d0);

/* ----------------------------------------------------------------- metric */

/**
 * Progress report, passed to the callback during mdpm_compile() (and
 * mdpm_compile_part()), at most every opts.progress_interval seconds and
 * after each iteration and the final pass.
 *
 * Set-up: before iteration 1 the compiler builds the sparse transition
 * rows, tests a given ground matrix for the triangle inequality (cubic in
 * the states: minutes for 10,000), computes the ground distance, and the
 * solver prepares its tables (the fast solver: every LP's class, closed
 * form and basis slot, the anchors, the program store; pi: the bases, and
 * with gamma = 1 the graph pre-pass and the first policy's evaluation), and
 * a resume reads its checkpoint.  That takes seconds on large models (8 to
 * 12 s for a 48x48 grid: docs/performance.md, "Set-up") and reports too, with
 * setup = 1, iteration 0, final_pass 0, change and bound -1 and
 * pairs_total 0 (its work is not counted in pairs; the LP counts are those
 * of pi's first evaluation at gamma = 1, else 0); the callback can cancel
 * it as any other report.  Small models report no set-up at all.
 */
typedef struct mdpm_progress {
    uint32_t iteration;       /**< 1-based; 0 during set-up; the final pass
                                 reports the number of iterations run + 1
                                 (mdpm_metric.iterations + 1; max_iter + 1
                                 only when all max_iter iterations ran) */
    int final_pass;           /**< 1 while computing D from d* */
    uint64_t pairs_done, pairs_total; /**< within this iteration / pass */
    double change;            /**< last completed iteration's sup change, or -1 */
    double bound;             /**< gamma/(1-gamma)*change, or -1 */
    double threshold;         /**< the change that stops the iteration */
    double elapsed;           /**< seconds since mdpm_compile() began, set-up included */
    double remaining;         /**< estimate in seconds, or -1 when unknown */
    uint64_t lps_solved, lps_skipped;
    /** set-up (at the end: the fields above keep their places) */
    int setup;                /**< 1 during set-up (above), 0 from iteration 1 on
                                 (or the final pass, with max_iter 0) */
    double setup_seconds;     /**< seconds the set-up took, that is, from the
                                 start of mdpm_compile() to the start of
                                 iteration 1; while setup is 1, so far
                                 (= elapsed) */
} mdpm_progress;

/** Return non-zero to cancel: mdpm_compile() then returns MDPM_ERR_INTERRUPTED. */
typedef int (*mdpm_progress_fn)(void *ud, const mdpm_progress *p);

/** Solvers: all exact; the reference path is the ground truth (a fresh GLPK
 * simplex per LP), the fast path is value iteration with bounds, anchors
 * and closed forms.  MDPM_SOLVER_PI reaches the same fixed point by policy
 * iteration (docs/performance.md, "Policy iteration"): fewer passes, each
 * followed by a linear solve; its checkpoints count passes (checkpoint_every
 * of them; formats/checkpoint.md).  Its metric file carries
 * MDPM_FLAG_POLICY_ITERATION.  MDPM_SOLVER_AUTO, the default, is not a
 * solver of its own: each compile runs FAST or PI, as mdpm_compile_solver()
 * says.  (The values are those of the files and checkpoints written before
 * AUTO existed: a checkpoint records the solver that ran, never AUTO.) */
enum mdpm_solver {
    MDPM_SOLVER_REFERENCE = 0,
    MDPM_SOLVER_FAST = 1,
    MDPM_SOLVER_PI = 2,
    MDPM_SOLVER_AUTO = 3
};

/** Options of mdpm_compile() (mdpm_compile_opts_default() sets the defaults). */
typedef struct mdpm_compile_opts {
    double gamma;             /**< default 0.9 */
    double ground_weight;     /**< c_g, default 1 - gamma (NaN = that default) */
    double reward_weight;     /**< c_r, default 0 */
    double tol;               /**< default 1e-6 */
    uint32_t max_iter;        /**< default 1000; 0 = no iteration, D = delta_{d0}
                                 (one pass over all pairs: the cost floor) */
    int ground;               /**< enum mdpm_ground_kind, default HOPS */
    const double *ground_matrix; /**< n*n, required when ground == FILE */
    int solver;               /**< enum mdpm_solver, default AUTO (mdpm_compile_solver()) */
    unsigned threads;         /**< worker threads; 0 = the default: MDPM_THREADS
                                 if set to 1..256, else one per CPU this process
                                 may use (affinity mask, cgroup CPU quota), at
                                 most 64.  The result is bit-identical for
                                 every count. */
    const char *checkpoint_path; /**< save the state here every checkpoint_every
                                    iterations (atomically); NULL = never */
    uint32_t checkpoint_every;   /**< default 10: iterations, or with the PI
                                    solver passes (AUTO: of the solver
                                    mdpm_compile_solver() names) */
    int resume;               /**< start from checkpoint_path when it exists;
                                 the result is bit-identical to an
                                 uninterrupted run with the same options */
    mdpm_progress_fn progress;
    void *progress_ud;
    double progress_interval; /**< seconds between callbacks, default 0.1 */
    /** Optional observer, called on the calling thread after iteration k
     * (k >= 1) with the iterates d_{k-1} and d_k, each n*n row-major and
     * symmetric, valid only during the call.  For tests that check every
     * iteration against a second solver, and for convergence studies.
     * Nonzero cancels the compile (MDPM_ERR_INTERRUPTED) before that
     * iteration's checkpoint, if one was due, is written.  NULL = none. */
    int (*on_iterate)(void *ud, uint32_t k, const double *d_prev, const double *d_k);
    void *on_iterate_ud;
} mdpm_compile_opts;

/**
 * Fill `o` with the defaults (the comments of mdpm_compile_opts).
 * @param o the options to fill
 */
void mdpm_compile_opts_default(mdpm_compile_opts *o);

/**
 * Check an options struct; MDPM_ERR_INVAL with a diagnostic if bad.
 * @param ctx the context (allocator, diagnostics)
 * @param o the options
 * @return 0 or MDPM_ERR_INVAL
 */
int mdpm_compile_opts_check(mdpm_ctx *ctx, const mdpm_compile_opts *o);

/**
 * The solver mdpm_compile(ctx, m, o, ...) runs: o->solver, or for
 * MDPM_SOLVER_AUTO the one it picks (o NULL: the defaults).  AUTO picks
 * MDPM_SOLVER_PI where policy iteration was measured to win clearly and
 * accepts the request (docs/performance.md, "The default solver"):
 *
 *   one action (a Markov chain); every transition row reaching at most 16
 *   states; at least half of the state pairs needing a transport LP, i.e.
 *   both rows reaching 2 or more states and one of them 3 or more (the
 *   fast solver evaluates the others, a point mass on one side or 2 states
 *   on each, as closed forms for a fraction of an LP's cost); and value
 *   iteration needing at least 100 iterations: 0 < gamma < 1 and
 *   min(max_iter, log(tol (1 - gamma) / gamma) / log(gamma)) >= 100
 *   (152 at the defaults; gamma 0.86 or more at tol 1e-6);
 *
 * MDPM_SOLVER_FAST otherwise.  The pick depends on the model and the
 * options only, never on the thread count or the machine: the file is the
 * same for every thread count, and a resume picks what the interrupted
 * compile picked.  mdpm_compile_part() always runs FAST for AUTO (policy
 * iteration does not split into parts).  Returns MDPM_SOLVER_REFERENCE,
 * MDPM_SOLVER_FAST or MDPM_SOLVER_PI, never AUTO; o is not checked
 * (mdpm_compile_opts_check()).
 * @param m the model
 * @param o the options, or NULL for the defaults
 * @return MDPM_SOLVER_REFERENCE, MDPM_SOLVER_FAST or MDPM_SOLVER_PI
 */
int mdpm_compile_solver(const mdpm_model *m, const mdpm_compile_opts *o);

/** A compiled metric, in doubles.  Triangles as in the file format. */
typedef struct mdpm_metric {
    uint32_t n_states, n_actions;
    double *d;                /**< d*, n(n-1)/2 values, strict upper triangle */
    double *D;                /**< D = delta_{d*}, N(N-1)/2 values */
    double gamma, ground_weight, reward_weight, tol;
    int ground;
    uint32_t iterations;
    double last_change, bound;
    int bound_valid, converged;
    uint64_t model_hash;
    uint64_t lps_solved, lps_skipped; /**< LPs solved / answered without an LP */
    uint64_t lps_warm;        /**< fast path: solves whose stored basis was optimal */
    uint64_t lps_bounded;     /**< fast path: terms bounds showed could not matter */
    uint64_t pairs_anchored;  /**< fast path: state-pair evaluations that looked only
                                 at an anchor's candidates (docs/performance.md) */
    int policy_iteration;     /**< 1: computed by MDPM_SOLVER_PI (also when
                                 MDPM_SOLVER_AUTO picked it) */
    uint64_t matvecs;         /**< pi: products with a policy's matrix, in all */
    unsigned threads;         /**< the threads the compile ran on: opts.threads, or
                                 the default (MDPM_THREADS, else the CPUs this
                                 process may use, at most 64); 1 for models too
                                 small to share out.  0 when not compiled here. */
    uint32_t resumed_after;   /**< the iteration (pi: pass) of the checkpoint this
                                 compile resumed from (opts.resume), 0 when it
                                 started from the beginning; the lps_ counts
                                 are of this run only, not the checkpoint's */
    void *priv_;
} mdpm_metric;

/**
 * Threads: with opts.threads != 1 the work runs on worker threads, but the
 * allocator hook and the progress callback are only ever called from the
 * thread that called mdpm_compile() (workers use memory reserved up front).
 *
 * Compute the metric of docs/metric.md:
 *   delta_d((x,a),(y,b)) = c_r|r(x,a)-r(y,b)| + c_g d0(x,y) + gamma K_d(P(x,a),P(y,b))
 *   d_{k+1}(x,y) = Hausdorff_{delta_{d_k}}({x}xA, {y}xA),  d_0 = ground
 * until ||d_{k+1}-d_k|| <= tol (1-gamma)/gamma (gamma < 1) or <= tol
 * (gamma = 1), or max_iter; then D = delta_{d_N}.
 * @param ctx the context (allocator, diagnostics)
 * @param m the model
 * @param o the options, or NULL for the defaults
 * @param out receives the metric (release with mdpm_metric_free())
 * @return 0, MDPM_ERR_INTERRUPTED (cancelled), or another negative MDPM_ERR_* code
 */
int mdpm_compile(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o,
                 mdpm_metric **out);

/**
 * Free a metric (NULL: nothing).
 * @param ctx the context (allocator, diagnostics)
 * @param mt the metric, or NULL
 */
void mdpm_metric_free(mdpm_ctx *ctx, mdpm_metric *mt);

/** Element accessors on the double triangles (any order of i, j; the
 * diagonal, i == j, is 0).
 * @param mt the metric
 * @param x a state
 * @param y a state
 * @return d*(x, y)
 */
double mdpm_metric_state(const mdpm_metric *mt, uint32_t x, uint32_t y);

/**
 * D(i, j) for pair indices i = x*m + a, j = y*m + b (any order; 0 on the diagonal).
 * @param mt the metric (not a part's: mdpm_part.h)
 * @param i a pair index
 * @param j a pair index
 * @return D(i, j)
 */
double mdpm_metric_pair(const mdpm_metric *mt, uint32_t i, uint32_t j);

/**
 * Kantorovich distance between two distributions over k points with cost
 * matrix cost (k*k, row-major), solved as a transport LP with GLPK.  p and q
 * must each sum to 1 (within 1e-9).  For tests and tools.
 * @param ctx the context (allocator, diagnostics)
 * @param k the number of points
 * @param p the first distribution, k values
 * @param q the second distribution, k values
 * @param cost k * k costs, row-major
 * @param out receives the distance
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_kantorovich(mdpm_ctx *ctx, uint32_t k, const double *p, const double *q,
                     const double *cost, double *out);

/* --------------------------------------------------------- learning helpers */

/**
 * Demonstrations (formats/demo.md): `state action` per line, names or
 * 0-based indices, `#` comments.  mdpm_demo_alloc() gives `d` storage for
 * every distinct pair of `m` from the context allocator; release it with
 * mdpm_demo_release().  Errors: MDPM_ERR_PARSE with file:line:col.
 * @param ctx the context (allocator, diagnostics)
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration to give storage
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_demo_alloc(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d);

/**
 * Release the storage mdpm_demo_alloc() gave `d`.
 * @param ctx the context (allocator, diagnostics)
 * @param d the demonstration
 */
void mdpm_demo_release(mdpm_ctx *ctx, mdpm_rt_demo *d);

/**
 * Add the demonstration text to `d` (see above).
 * @param ctx the context (allocator, diagnostics)
 * @param text the demonstration text
 * @param len bytes at `text`
 * @param filename the name diagnostics give
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration, with storage (mdpm_demo_alloc())
 * @return 0, MDPM_ERR_PARSE (with the diagnostic) or another MDPM_ERR_* code
 */
int mdpm_demo_parse(mdpm_ctx *ctx, const char *text, size_t len, const char *filename,
                    const mdpm_rt_metric *m, mdpm_rt_demo *d);

/**
 * Read a demonstration file into `d` (see above).
 * @param ctx the context (allocator, diagnostics)
 * @param path the demonstration file
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration, with storage (mdpm_demo_alloc())
 * @return 0, MDPM_ERR_IO, MDPM_ERR_PARSE (with the diagnostic) or another MDPM_ERR_* code
 */
int mdpm_demo_load(mdpm_ctx *ctx, const char *path, const mdpm_rt_metric *m, mdpm_rt_demo *d);

/** The bandwidth grid of `--sigma auto` (docs/runtime.md). */
#define MDPM_SIGMA_GRID_LEN 13
extern const double mdpm_sigma_grid[MDPM_SIGMA_GRID_LEN]; /**< the grid's MDPM_SIGMA_GRID_LEN bandwidths */

/**
 * Leave-one-out log-likelihood of the demonstration: the sum over every
 * demonstrated occurrence (x_i, a_i) of log pi_{-i}(x_i, a_i), where pi_{-i}
 * is Eq. (6) computed from the demonstration without that occurrence.  `d` is
 * modified during the call and restored.
 * @param ctx the context (allocator, diagnostics)
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration (changed during the call, restored)
 * @param sigma the kernel bandwidth
 * @param alpha the prior, > 0
 * @param ll receives the log-likelihood
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_loo_loglik(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double sigma,
                    double alpha, double *ll);

/**
 * The bandwidth of `--sigma auto` (docs/runtime.md): the grid value with
 * the largest leave-one-out log-likelihood (among equal values the
 * largest), raised to the demonstration's spacing when it is below it --
 * twice the mean, over the distinct demonstrated states, of the d*
 * distance to the nearest other demonstrated state.  Without the floor the likelihood
 * of a small demonstration picks sigma so small that labels do not reach
 * their neighbours.  When at least half of the states are demonstrated,
 * the larger of the two is halved (down to the grid's smallest value)
 * until every demonstrated state with a strict majority label has that
 * label among its top actions: a dense demonstration must not be outvoted
 * by its neighbours.  Needs alpha > 0.  An empty or one-state demonstration
 * gets the largest grid value (every sigma explains it equally).
 * Cost: 13 leave-one-out passes (13 |A| len^2 kernels) plus k^2 look-ups,
 * plus k |A| len kernels per halving (at most 14).
 */
typedef struct mdpm_sigma_choice {
    double sigma;     /**< the bandwidth to use */
    double loo_sigma; /**< the leave-one-out choice over the grid */
    double loo_ll;    /**< its log-likelihood */
    double floor;     /**< the demonstration's spacing (0 with < 2 states) */
    int floored;      /**< 1 when sigma is max(floor, loo_sigma) / 2^halved, not
                         loo_sigma itself */
    uint32_t halved;  /**< times max(floor, loo_sigma) was halved so that every
                         demonstrated state keeps its majority label */
} mdpm_sigma_choice;

/**
 * The bandwidth of `--sigma auto` and how it was reached (mdpm_sigma_choice above).
 * @param ctx the context (allocator, diagnostics)
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration (changed during the call, restored)
 * @param alpha the prior, > 0
 * @param c receives the choice
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_sigma_choose(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double alpha,
                      mdpm_sigma_choice *c);

/** mdpm_sigma_choose()'s sigma, and the leave-one-out log-likelihood of its
 * grid choice in *best_ll (may be NULL).
 * @param ctx the context (allocator, diagnostics)
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration (changed during the call, restored)
 * @param alpha the prior, > 0
 * @param sigma receives the bandwidth
 * @param best_ll receives the log-likelihood, or NULL
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_sigma_auto(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, double alpha,
                    double *sigma, double *best_ll);

/**
 * Query strategies (Section 4.1, Fig. 4; docs/runtime.md).  Every strategy
 * but MDPM_QUERY_RUNTIME asks only about states not yet demonstrated whose actions are not all
 * equivalent under the metric (D((x,a),(x,b)) > 0 for some a, b); when
 * none is left, about every such state; when there is none, about all.
 */
enum mdpm_query_strategy {
    MDPM_QUERY_VARIANCE = 0,   /**< largest summed posterior variance (the paper's; runtime rule) */
    MDPM_QUERY_RANDOM = 1,     /**< uniform */
    MDPM_QUERY_BIASED = 2,     /**< weight 1/sum_y exp(-d*(x,y)/sigma) */
    MDPM_QUERY_PERMUTATION = 3,/* first eligible state of a seeded permutation */
    MDPM_QUERY_EER = 4,        /**< one-step expected error reduction (the default) */
    MDPM_QUERY_RUNTIME = 5     /**< mdpm_rt_query() itself: variance over every state,
                                  demonstrated and absorbing ones included (what
                                  firmware asks; one state, no --top) */
};
#define MDPM_QUERY_DEFAULT MDPM_QUERY_EER /**< the strategy `mdpm query` and Python use by default */
/**
 * The strategy a name names (mdpm_query_strategy_name()).
 * @param s the name
 * @return the enum mdpm_query_strategy value, or -1 when unknown
 */
int mdpm_query_strategy_parse(const char *s);
/** The name mdpm_query_strategy_parse() reads for a strategy, NULL past the
 * last one (so callers can list them: 0, 1, ... until NULL).
 * @param strategy an enum mdpm_query_strategy value
 * @return its name, or NULL past the last
 */
const char *mdpm_query_strategy_name(int strategy);

/**
 * The k best states to ask about next, best first, into states[] with each
 * one's score in scores[] (may be NULL); returns how many (< k when fewer
 * states are eligible) or a negative error.  Scores: eer the expected
 * reduction of the number of misclassified states, sum_y (1 - max_b pi(y,b)),
 * if x is answered (the answer drawn from the posterior at x); variance the
 * summed Dirichlet variance; biased and random the sampling weight (states
 * are drawn in proportion, without replacement, from `seed`); permutation
 * n minus the state's position in the seeded permutation.  Ties to the
 * lowest index.  eer costs O((n m)^2) kernels and n m doubles.
 * @param ctx the context (allocator, diagnostics)
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param strategy an enum mdpm_query_strategy value
 * @param sigma the kernel bandwidth
 * @param alpha the prior
 * @param seed the seed of the random strategies
 * @param k how many states to give
 * @param states receives up to k states
 * @param scores receives their scores, or NULL
 * @return how many states, or a negative MDPM_ERR_* code
 */
int mdpm_query_top(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
                   double sigma, double alpha, uint64_t seed, uint32_t k, uint32_t *states,
                   double *scores);

/** mdpm_query_top() with a learner (mdpm_rt_learner_of(), or the paper's
 * member and prior, which is mdpm_query_top() itself).  The eer update adds
 * the learner's kernel; with the label prior it leaves the prior as it is
 * (alpha is small beside a kernel).
 * @param ctx the context (allocator, diagnostics)
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param strategy an enum mdpm_query_strategy value
 * @param l the learner
 * @param seed the seed of the random strategies
 * @param k how many states to give
 * @param states receives up to k states
 * @param scores receives their scores, or NULL
 * @return how many states, or a negative MDPM_ERR_* code
 */
int mdpm_query_top_with(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
                        const mdpm_rt_learner *l, uint64_t seed, uint32_t k, uint32_t *states,
                        double *scores);

/**
 * The decision at state x for a posterior pi (mdpm_rt_classify): the top
 * action when it is unique, else the lowest top action when all the top
 * actions are one action in effect at x -- D((x,a),(x,b)) = 0 between the
 * first and each other (moves into the same wall, an absorbing state) --
 * else -1, a tie (`mdpm classify` prints '?').  Ties within
 * MDPM_RT_TIE_TOL as mdpm_rt_top_count().
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param x the state
 * @param pi the posterior at x (n_actions values)
 * @return the action, or -1 for a tie
 */
int mdpm_decision(const mdpm_rt_metric *m, uint32_t x, const mdpm_real *pi);

/**
 * The learner `mdpm classify` uses without flags: the file's
 * (mdpm_rt_learner_of), except that where the file marks the row
 * UNDECIDED (the simulation could not tell the members apart) and at least
 * two states are demonstrated, the demonstration's own leave-one-out
 * decides between the row's two members at their own bandwidths: every
 * demonstrated occurrence left out in turn, its label's probability summed
 * (the file's member on a tie).  d is restored (the same samples, maybe in
 * another order).  MDPM_ERR_NO_LEARNER for a file without a section.
 */
typedef struct mdpm_learner_why {
    mdpm_rt_learner l;      /**< what to use */
    uint32_t states;        /**< distinct demonstrated states */
    uint32_t file_member;   /**< the table's member for this size */
    int undecided;          /**< the row's UNDECIDED flag */
    int challenged;         /**< 1: leave-one-out was run */
    double loo_hops, loo_pairs; /**< its summed label probabilities */
    double sigma_hops, sigma_pairs; /**< the row's bandwidths (--learner hops, tie-breaks) */
    double score_hops, score_pairs, score_se; /**< the file's simulated accuracies */
    /** The goal member (format 1.3): with a goal table and at least two
     * demonstrated states, mdpm_rt_goals_prefer() compares it with the
     * kernel chosen above; goals = 1 when it serves the demonstration
     * (goal_w then holds its posterior weights, owned: release with
     * mdpm_learner_why_free).  has_goals: the file has a table. */
    int has_goals, goals;
    mdpm_rt_goals g;
    mdpm_real *goal_w;
} mdpm_learner_why;

/**
 * The learner `mdpm classify` uses without flags (mdpm_learner_why above).
 * @param ctx the context (allocator, diagnostics)
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration (changed during the call, restored)
 * @param why receives the learner and the reasons (release with mdpm_learner_why_free())
 * @return 0, MDPM_ERR_NO_LEARNER or another negative MDPM_ERR_* code
 */
int mdpm_learner_pick(mdpm_ctx *ctx, const mdpm_rt_metric *m, mdpm_rt_demo *d, mdpm_learner_why *why);

/**
 * Release what mdpm_learner_pick() allocated in `why` (goal_w).
 * @param ctx the context (allocator, diagnostics)
 * @param why the choice
 */
void mdpm_learner_why_free(mdpm_ctx *ctx, mdpm_learner_why *why);

/**
 * Classification at x with the learner mdpm_learner_pick() chose: the goal
 * member's posterior mixture (nhat = pi then) or mdpm_rt_classify_with()
 * with why->l.  Returns as those do.
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param why the choice of mdpm_learner_pick()
 * @param x the state
 * @param nhat receives n_actions values
 * @param pi receives n_actions probabilities
 * @return the argmax action, or a negative MDPM_ERR_* code
 */
int mdpm_learner_classify(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why,
                          uint32_t x, mdpm_real *nhat, mdpm_real *pi);

/**
 * The action column of `mdpm classify` with the default learner:
 * mdpm_decision(), and where the hops kernel leaves a tie between actions
 * that differ in effect (equidistant samples with different labels), the
 * pairs kernel at the row's pairs bandwidth breaks it among the tied
 * actions (-1 when that ties too).  With the goal member a tie means every
 * tied action is optimal for every likely goal: the kernel why->l breaks
 * it, then the lowest index (always a decision).  scratch: 2 n_actions
 * reals.
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param why the choice of mdpm_learner_pick()
 * @param x the state
 * @param pi the posterior at x (mdpm_learner_classify())
 * @param scratch 2 n_actions mdpm_real values
 * @return the action, or -1 for a tie
 */
int mdpm_learner_decision(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why,
                          uint32_t x, const mdpm_real *pi, mdpm_real *scratch);

#define MDPM_GOALS_QUERY_ACTIONS 256u /**< the most actions mdpm_query_top_goals() takes */

/**
 * The default query strategy when the goal member serves (why->goals):
 * the k states whose current answer is least certain, by the expected
 * error 1 - max_a sum_{b: D((x,a),(x,b)) = 0} pi(x, b) of the goal
 * member's posterior mixture (actions one in effect count as one answer,
 * so an absorbing state scores 0; >= 0;
 * scores, which must not be NULL, receive it), largest first, ties to the
 * lower index, undemonstrated states before demonstrated ones.  Returns
 * how many; MDPM_ERR_INVAL without the goal member, MDPM_ERR_LIMIT for
 * more than MDPM_GOALS_QUERY_ACTIONS actions.  O(n^2 m^2).
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param why the choice of mdpm_learner_pick(), with the goal member
 * @param k how many states to give
 * @param states receives up to k states
 * @param scores receives their expected errors (not NULL)
 * @return how many states, MDPM_ERR_INVAL or MDPM_ERR_LIMIT
 */
int mdpm_query_top_goals(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_learner_why *why, uint32_t k,
                         uint32_t *states, double *scores);

/**
 * The first state of mdpm_query_top().
 * @param ctx the context (allocator, diagnostics)
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param strategy an enum mdpm_query_strategy value
 * @param sigma the kernel bandwidth
 * @param alpha the prior
 * @param seed the seed of the random strategies
 * @param state receives the state
 * @return 0, or a negative MDPM_ERR_* code (MDPM_ERR_INVAL when no state is given)
 */
int mdpm_query(mdpm_ctx *ctx, const mdpm_rt_metric *m, const mdpm_rt_demo *d, int strategy,
               double sigma, double alpha, uint64_t seed, uint32_t *state);

/* ------------------------------------------------------ the default learner */

/**
 * The compiler's choice of the default learner (docs/runtime.md, "The
 * default learner"; lib/host/learn/learner.c).  From the model alone -- its
 * rewards are not read -- it draws `tasks` goal tasks ("reach g": g made
 * absorbing with a reward of 1 per step there; half of the goals among the
 * model's absorbing states when it has any, the others uniform), solves
 * each by value iteration (gamma = the metric's, clamped to [0.5, 0.95]),
 * draws demonstrations of 5, 10, 20, 40 and 70 % of the non-absorbing
 * states labelled with optimal actions, and scores six candidates on up to
 * eval_max of the states each leaves out: the pairs kernel exp(-D/sigma)
 * at sigma = 0.2, 1, 3 times the median d*, and the hops kernel [a = b]
 * exp(-h/sigma) at sigma = 0.3, 1, 3 hops, both with the label-frequency
 * prior (alpha = 1e-3).  The member whose best bandwidths score higher
 * averaged over the sizes wins; each row keeps the hops kernel's best
 * bandwidth and the pairs kernel's better of 1 and 3 times the median d*;
 * every row is marked undecided when the difference is below twice its
 * standard error over the tasks.  Deterministic for a seed.
 */
typedef struct mdpm_learner_opts {
    uint32_t tasks;    /**< default 24 */
    uint64_t seed;     /**< default 1 */
    uint32_t eval_max; /**< states scored per demonstration, default 256 */
} mdpm_learner_opts;

/**
 * Fill `o` with the defaults (24 tasks, seed 1, 256 states scored).
 * @param o the options to fill
 */
void mdpm_learner_opts_default(mdpm_learner_opts *o);

/** One row of the learner table: the member and bandwidths for demonstrations up to k_max states. */
typedef struct mdpm_learner_row {
    uint32_t k_max;     /**< demonstrations of at most k_max distinct states */
    uint32_t member;    /**< enum mdpm_member (mdpm_rt.h) */
    int undecided;      /**< the members' difference is below twice its standard error */
    double sigma_hops;  /**< each member's best bandwidth at this size */
    double sigma_pairs;
    double score_hops;  /**< and its simulated accuracy */
    double score_pairs;
} mdpm_learner_row;

/** The default learner's choice (mdpm_learner_choose(), mdpm_learner_read()): the table, the prior, the hops and the goal table. */
typedef struct mdpm_learner {
    uint32_t rows;
    mdpm_learner_row row[MDPM_LRN_ROWS_MAX];
    uint32_t prior;                 /**< enum mdpm_prior */
    double alpha;
    uint32_t tasks;
    double score_pairs, score_hops; /**< each member's simulated accuracy */
    double score_se;                /**< standard error of their difference */
    uint32_t n_states, hop_max;
    uint32_t *hops;                 /**< hop counts, strict upper triangle (owned) */
    /** The goal table (format 1.3; NULL for models of more than
     * MDPM_GOALS_MAX_STATES states, and for models with fewer than two
     * states that can leave themselves, where the simulation has nothing
     * to learn from either: rows = 1, the pairs kernel): bit (g*n + x)*m + a set when a is
     * optimal at x for "reward 1 in state g" (owned), and the goal
     * member's error rate.  mdpm_learner_read sets has_goals only. */
    uint8_t *goals;
    size_t goal_bytes;
    double goal_eps;
    int has_goals;
} mdpm_learner;

/** The largest model that gets a goal table: n^2 m bits, n value
 * iterations at compile time. */
#define MDPM_GOALS_MAX_STATES 1024u

/**
 * Choose (opts NULL: defaults).  mt must hold D (both stores' compiles do).
 * @param ctx the context (allocator, diagnostics)
 * @param model the model the metric was compiled from
 * @param mt the metric (with D)
 * @param opts the options, or NULL for the defaults
 * @param out receives the choice (release with mdpm_learner_free())
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_learner_choose(mdpm_ctx *ctx, const mdpm_model *model, const mdpm_metric *mt,
                        const mdpm_learner_opts *opts, mdpm_learner *out);

/**
 * Release what mdpm_learner_choose() allocated in `l` (hops, goals).
 * @param ctx the context (allocator, diagnostics)
 * @param l the learner
 */
void mdpm_learner_free(mdpm_ctx *ctx, mdpm_learner *l);

/**
 * A copy of the encoded file `buf` with the learner section appended
 * (format 1.2: flag LEARNER, 11 directory entries, minor 2, new CRC);
 * *out from the context allocator (mdpm_buffer_free).  MDPM_ERR_INVAL for
 * a file that already has one or is not of the learner's model.
 * @param ctx the context (allocator, diagnostics)
 * @param buf the encoded metric file
 * @param len bytes at `buf`
 * @param l the learner
 * @param out receives the new file (release with mdpm_buffer_free())
 * @param out_len receives its length
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_learner_attach(mdpm_ctx *ctx, const uint8_t *buf, size_t len, const mdpm_learner *l,
                        uint8_t **out, size_t *out_len);

/**
 * The learner section of an open file, decoded into `out` (hops NULL, the
 * rows' scores NaN: the file keeps only the head's), for tools and
 * bindings, so that none decodes it by offset.  MDPM_ERR_NO_LEARNER
 * without one.  mdpm_learner_row_for() is the row that serves a
 * demonstration of `states` distinct states (mdpm_rt_learner_of's).
 * @param m the open metric file (mdpm_rt_open(), mdpm_rt_open_states())
 * @param out receives the section
 * @return 0 or MDPM_ERR_NO_LEARNER
 */
int mdpm_learner_read(const mdpm_rt_metric *m, mdpm_learner *out);

/**
 * The row of `l` that serves a demonstration of `states` distinct states.
 * @param l the learner
 * @param states distinct demonstrated states
 * @return the row (inside `l`)
 */
const mdpm_learner_row *mdpm_learner_row_for(const mdpm_learner *l, uint32_t states);

/**
 * What `mdpm compile` does by default: choose (default options) and attach,
 * replacing *buf and *len (from mdpm_metric_encode_opts) by the file with the
 * learner section; on failure *buf is untouched.  info, when not NULL,
 * receives the choice (its hops NULL: nothing to free).
 * @param ctx the context (allocator, diagnostics)
 * @param model the model
 * @param mt the metric
 * @param buf the encoded file, replaced on success
 * @param len its length, replaced on success
 * @param info receives the choice, or NULL
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_learner_add(mdpm_ctx *ctx, const mdpm_model *model, const mdpm_metric *mt, uint8_t **buf,
                     size_t *len, mdpm_learner *info);

/* ------------------------------------------------------------- file output */

/**
 * Encode a metric as a file image in memory (formats/mdpm-metric.md).
 * names: the model whose names to store, or NULL.  *buf is allocated with
 * the context's allocator; release with mdpm_buffer_free().
 * @param ctx the context (allocator, diagnostics)
 * @param mt the metric
 * @param names the model whose names to store, or NULL
 * @param precision enum mdpm_precision
 * @param buf receives the file image
 * @param len receives its length
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_metric_encode(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *names,
                       int precision, uint8_t **buf, size_t *len);

/**
 * Release a buffer the library allocated (mdpm_metric_encode(), mdpm_read_file(), ...).
 * @param ctx the context (allocator, diagnostics)
 * @param buf the buffer, or NULL
 * @param len its length
 */
void mdpm_buffer_free(mdpm_ctx *ctx, void *buf, size_t len);

/** What a metric file stores (formats/mdpm-metric.md). */
enum mdpm_store {
    MDPM_STORE_PAIRS = 0,  /**< d* and D over every pair of pairs (format 1.0) */
    MDPM_STORE_STATES = 1  /**< d*, d0, rewards and the transition rows; the
                              runtime derives D on demand (format 1.1) */
};

/** Options of mdpm_metric_encode_opts() (mdpm_encode_opts_default() sets the defaults). */
typedef struct mdpm_encode_opts {
    int precision;               /**< enum mdpm_precision; default MDPM_PREC_U16 */
    int store;                   /**< enum mdpm_store; default MDPM_STORE_PAIRS */
    const mdpm_model *names;     /**< the model whose names to store, or NULL */
    const mdpm_model *model;     /**< states store: the model the metric was compiled from */
    const double *ground_matrix; /**< states store with a user ground (mt->ground ==
                                    MDPM_GROUND_FILE): that n*n matrix */
} mdpm_encode_opts;

/**
 * Fill `o` with the defaults (u16, the pairs store, no names).
 * @param o the options to fill
 */
void mdpm_encode_opts_default(mdpm_encode_opts *o);

/**
 * mdpm_metric_encode() with a choice of store.  The pairs store is byte for
 * byte what mdpm_metric_encode() writes.  The states store takes d* from
 * `mt` and d0, the expected rewards and the transition rows from o->model
 * (d0 recomputed for hops and zero-one, o->ground_matrix for a user
 * ground), and records the bound on |D derived - mt->D| it guarantees
 * (docs/runtime.md).  MDPM_ERR_INVAL without the model.
 * @param ctx the context (allocator, diagnostics)
 * @param mt the metric
 * @param o the options
 * @param buf receives the file image
 * @param len receives its length
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_metric_encode_opts(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_encode_opts *o,
                            uint8_t **buf, size_t *len);

/**
 * Write bytes to `path` atomically: a temporary file in the same
 * directory, fsync, rename.  On any failure the temporary is removed and an
 * existing `path` is untouched.  "-" writes to stdout (not atomic).
 * @param ctx the context (allocator, diagnostics)
 * @param path the file, or "-"
 * @param buf the bytes
 * @param len bytes at `buf`
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_write_atomic(mdpm_ctx *ctx, const char *path, const void *buf, size_t len);

/**
 * Read a whole file into memory from the context's allocator.
 * @param ctx the context (allocator, diagnostics)
 * @param path the file
 * @param buf receives the bytes (release with mdpm_buffer_free())
 * @param len receives their length
 * @return 0 or a negative MDPM_ERR_* code (MDPM_ERR_IO when it cannot be read)
 */
int mdpm_read_file(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len);

/**
 * Open a metric file of either store (formats/mdpm-metric.md): a pairs
 * store with mdpm_rt_open() (*work = NULL), a states store with
 * mdpm_rt_open_states() and a workspace of MDPM_RT_STATES_WORKSPACE(K)
 * bytes from malloc() in *work, K the store's largest row support read
 * from its parameters before they are validated (n when that K is out of
 * 1..n: n always suffices, and the open then checks every row against the
 * K stored).  The caller free()s *work once the view is done with (the
 * view outlives any context, so the workspace is not a context's).
 * @param v receives the view
 * @param buf the file's bytes (they must outlive the view)
 * @param len bytes at `buf`
 * @param work receives the states store's workspace, or NULL
 * @return 0, the runtime's error codes, or MDPM_ERR_NOMEM when malloc()
 *         fails; on any error *work is NULL
 */
int mdpm_metric_open(mdpm_rt_metric *v, const uint8_t *buf, size_t len, void **work);

/** A metric file's parameters, decoded from its header (and, for a states
 * store, from its store parameters) once, for every reader above the
 * runtime: the compile's doubles, the model hash, the format version. */
typedef struct mdpm_file_params {
    unsigned format_major, format_minor; /**< the file's format version */
    double gamma, ground_weight, reward_weight, tol, last_change, bound; /**< the compile's doubles */
    uint64_t model_hash;        /**< FNV-1a 64 of the model's source */
    int bound_valid, converged; /**< MDPM_FLAG_BOUND_VALID, MDPM_FLAG_CONVERGED */
    int states;                 /**< a states store: the fields below are its */
    uint32_t max_support, successors; /**< the store's largest row support, successor count */
    double prob_tv, d_error;    /**< the masses' rounding, D's error bound */
} mdpm_file_params;

/**
 * Decode the parameters of the file an open view reads.
 * @param v an open view (mdpm_rt_open(), mdpm_metric_open())
 * @param p receives the parameters
 */
void mdpm_file_params_get(const mdpm_rt_metric *v, mdpm_file_params *p);

/**
 * The metric a file stores, as a compile would have returned it, for
 * re-encoding it (`mdpm convert`, Python's Metric.convert): counts and
 * the parameters of mdpm_file_params_get(), d and D pointing at the
 * caller's arrays, which the caller fills (d: n(n-1)/2 state distances,
 * D: N(N-1)/2 pair distances, upper triangles row by row, from
 * mdpm_rt_state_dist() and mdpm_rt_pair_dist()).
 * @param v an open view
 * @param d the caller's state-distance array (may be NULL)
 * @param D the caller's pair-distance array (may be NULL)
 * @param mt receives the metric (nothing to free)
 */
void mdpm_metric_of_view(const mdpm_rt_metric *v, double *d, double *D, mdpm_metric *mt);

#ifdef __cplusplus
}
#endif
#endif /* MDPM_H */

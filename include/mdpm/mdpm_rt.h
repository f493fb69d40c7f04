/* SPDX-License-Identifier: MIT */
/**
 * @file mdpm_rt.h
 * @brief The mdpm runtime: read a compiled metric file in place.
 *
 * The runtime is the part of mdpm that goes into firmware.  It depends on
 * nothing but <stdint.h> and <stddef.h>: no allocation, no stdio, no libm,
 * no GLPK, no global mutable state.  Every function works on caller-owned
 * structures and is safe to call from several threads on distinct objects.
 *
 * Trust model: a metric file is untrusted input (it may arrive over the
 * air).  mdpm_rt_open() validates every count, offset, checksum and value
 * once; after it succeeds, the accessors below do no further checks and
 * cannot read outside the buffer for in-range indices.
 *
 * Error convention (shared with the host library): functions return 0 or a
 * non-negative result on success and a negative MDPM_ERR_* code on failure;
 * mdpm_strerror() turns a code into a sentence.
 */
#ifndef MDPM_RT_H
#define MDPM_RT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/**
 * @brief mdpm_real: the runtime's arithmetic type.
 *
 * mdpm_real is double when the runtime is
 * built with MDPM_RT_DOUBLE=1 (the host build, and what the `mdpm` tool
 * uses), float otherwise (microcontrollers; meson option rt_real=float,
 * the default of rt_real=auto on a bare-metal host; CMake MDPM_RT_REAL).
 * The define travels with the library's pkg-config Cflags and Meson
 * dependency, so a caller always sees the type the library was built with.
 *
 * A caller built with the other type would pass floats where the library
 * reads doubles, silently.  So the open function's symbol names the type:
 * mdpm_rt_open is mdpm_rt_open_f64 or mdpm_rt_open_f32, and such a caller
 * fails to link ("undefined reference to mdpm_rt_open_f32") instead.  It
 * costs no byte.  Bindings that look symbols up by name (dlsym, ctypes) use
 * the suffixed name of the library they load.
 */
#if defined(MDPM_RT_DOUBLE) && MDPM_RT_DOUBLE
typedef double mdpm_real;
#define mdpm_rt_open mdpm_rt_open_f64 /**< the open function's symbol names the type */
#else
typedef float mdpm_real; /**< float: MDPM_RT_DOUBLE undefined or 0 */
#define mdpm_rt_open mdpm_rt_open_f32 /**< the open function's symbol names the type */
#endif

/** Error codes.  Stable: the numbers are part of the API. */
enum mdpm_error {
    MDPM_OK = 0,              /**< success */
    MDPM_ERR_NOMEM = -1,      /**< allocation failed or limit exceeded */
    MDPM_ERR_IO = -2,         /**< read/write/rename failed (errno kept by host) */
    MDPM_ERR_PARSE = -3,      /**< text input is malformed (see diagnostics) */
    MDPM_ERR_INVAL = -4,      /**< invalid argument or option value */
    MDPM_ERR_LP = -5,         /**< an LP could not be solved */
    MDPM_ERR_TRUNCATED = -6,  /**< metric file shorter than it claims */
    MDPM_ERR_MAGIC = -7,      /**< not a metric file */
    MDPM_ERR_VERSION = -8,    /**< unsupported format major version */
    MDPM_ERR_ENDIAN = -9,     /**< endianness self-test failed */
    MDPM_ERR_FLOAT = -10,     /**< float-format self-test failed */
    MDPM_ERR_CRC = -11,       /**< checksum mismatch */
    MDPM_ERR_HEADER = -12,    /**< a header field is out of range */
    MDPM_ERR_OVERFLOW = -13,  /**< counts whose sizes overflow 32 bits */
    MDPM_ERR_SIZE = -14,      /**< a length does not match the counts */
    MDPM_ERR_ALIGN = -15,     /**< a section is not 8-byte aligned */
    MDPM_ERR_OFFSET = -16,    /**< a section lies outside the file */
    MDPM_ERR_OVERLAP = -17,   /**< two sections overlap */
    MDPM_ERR_NAMES = -18,     /**< name table malformed */
    MDPM_ERR_VALUE = -19,     /**< a stored value out of range (a distance NaN, infinite or negative; a learner or goal-table field) */
    MDPM_ERR_INTERRUPTED = -20, /**< cancelled by the caller (signal, callback) */
    MDPM_ERR_LIMIT = -21,     /**< input exceeds a documented limit */
    MDPM_ERR_RANGE = -22,     /**< index out of range */
    MDPM_ERR_NAME_TEXT = -23, /**< a name holds a control byte (< 0x20 or 0x7f) */
    MDPM_ERR_STORE = -24,     /**< a states-store file given to mdpm_rt_open() */
    MDPM_ERR_ROWS = -25,      /**< transition row table malformed (starts, counts) */
    MDPM_ERR_SUCCESSOR = -26, /**< successor index out of range, repeated or unsorted */
    MDPM_ERR_MASS = -27,      /**< transition probabilities zero or not summing to 1 */
    MDPM_ERR_NO_LEARNER = -28 /**< the file holds no learner section (format 1.2) */
};

/**
 * A short English sentence for an error code; never NULL.
 * @param err 0 or a negative MDPM_ERR_* code (any other value has a sentence too)
 * @return a static, NUL-terminated sentence; never NULL
 */
const char *mdpm_strerror(int err);


/** Storage precision of metric values (on-disk numbers). */
enum mdpm_precision { MDPM_PREC_F32 = 1, MDPM_PREC_U16 = 2, MDPM_PREC_U8 = 3 };

/** Ground distance used to anchor the metric (on-disk numbers). */
enum mdpm_ground_kind { MDPM_GROUND_HOPS = 0, MDPM_GROUND_ZERO_ONE = 1, MDPM_GROUND_FILE = 2 };

/**
 * A validated view of a metric file.  Caller-owned; it points into the
 * caller's buffer, which must outlive it and must not change.  Fields are
 * read-only for the caller.
 */
typedef struct mdpm_rt_metric {
    const uint8_t *base;      /**< the file */
    uint32_t size;            /**< file_bytes */
    uint32_t n_states;        /**< n */
    uint32_t n_actions;       /**< m */
    uint32_t n_pairs;         /**< N = n * m */
    uint32_t precision;       /**< enum mdpm_precision */
    uint32_t flags;           /**< MDPM_FLAG_* from mdpm_format.h */
    uint32_t iterations;
    uint32_t ground_kind;
    float state_scale, pair_scale;
    const uint8_t *state_values; /**< n(n-1)/2 values */
    const uint8_t *pair_values;  /**< N(N-1)/2 values */
    const char *state_names;     /**< NULL or n strings back to back */
    const char *action_names;    /**< NULL or m strings back to back */
    uint32_t state_names_len, action_names_len;
    /** States store (MDPM_FLAG_STATES): D is computed on demand by the
     * solver that mdpm_rt_open_states() installs; NULL for a pairs store. */
    mdpm_real (*pair_fn)(const struct mdpm_rt_metric *m, uint32_t i, uint32_t j);
    void *states;             /**< the solver's state, inside the caller's workspace */
    /** The learner section (MDPM_FLAG_LEARNER, format 1.2), or NULL. */
    const uint8_t *learner;
} mdpm_rt_metric;

/**
 * Validate `len` bytes at `buf` as a pairs-store metric file and fill `m`.
 * Checks are those of formats/mdpm-metric.md, in that order; the first
 * failure is returned and `m` is left untouched.  A valid states-store file
 * gives MDPM_ERR_STORE: it needs the solver, mdpm_rt_open_states().  The
 * buffer needs no particular alignment.  O(file size).
 * @param m the view to fill; untouched on failure
 * @param buf the file bytes; must outlive `m` and not change
 * @param len bytes at `buf` (at least the file's file_bytes)
 * @return 0, or the first failed check's MDPM_ERR_* code
 */
int mdpm_rt_open(mdpm_rt_metric *m, const void *buf, size_t len);

/**
 * States store (lib/rt/states.c, a separate object: firmware that calls
 * only mdpm_rt_open() links none of it).
 *
 * Open a metric file of either store.  A pairs-store file opens exactly as
 * with mdpm_rt_open() (work is not used).  A states-store file is validated
 * completely -- the header and names as mdpm_rt_open() does, then every
 * section of the store (formats/mdpm-metric.md, "States store") -- and a
 * transportation solver is installed that derives
 *   D((x,a),(y,b)) = c_r|r(x,a)-r(y,b)| + c_g d0(x,y) + gamma K_{d*}(P(x,a),P(y,b))
 * whenever mdpm_rt_pair_dist() (and so classification and queries) needs
 * an entry.  The solver keeps its state in `work`: at least
 * MDPM_RT_STATES_WORKSPACE(K) bytes, K the file's largest row support
 * (`mdpm inspect`, `mdpm export-c` print it; K <= n_states), aligned for a
 * pointer and an mdpm_real, and owned by the view until it is dropped.
 * Errors: those of mdpm_rt_open(), MDPM_ERR_ROWS, MDPM_ERR_SUCCESSOR,
 * MDPM_ERR_MASS, MDPM_ERR_VALUE (a ground code above its maximum, an f32
 * d* too large for the solver's integer costs), MDPM_ERR_LIMIT (costs that
 * could overflow the solver's 32-bit potentials), MDPM_ERR_NOMEM (work too
 * small), MDPM_ERR_INVAL (work misaligned).  `m` is untouched on failure.
 * A view of a states store is not safe to use from two threads at once
 * (the solver writes its workspace); give each thread its own view.
 * @param m the view to fill; untouched on failure
 * @param buf the file bytes (either store); must outlive `m`
 * @param len bytes at `buf`
 * @param work the solver's workspace, MDPM_RT_STATES_WORKSPACE(K) bytes, owned by the view while it is used
 * @param work_len bytes at `work`
 * @return 0 or a negative MDPM_ERR_* code (above)
 */
int mdpm_rt_open_states(mdpm_rt_metric *m, const void *buf, size_t len, void *work,
                        size_t work_len);

/** Solver workspace in bytes for a largest row support k (a compile-time
 * constant for constant k): a fixed part for the solver's state, 16 32-bit
 * words per support point (the basis and the tree) and the k x k cost
 * codes of one transport problem. */
#define MDPM_RT_STATES_WORKSPACE(k) \
    ((size_t)128u + (size_t)64u * (size_t)(k) + (size_t)4u * (size_t)(k) * (size_t)(k))

/**
 * The largest row support K of a states view (0 for a pairs store).
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @return K, or 0 for a pairs store
 */
uint32_t mdpm_rt_max_support(const mdpm_rt_metric *m);

/**
 * Peek at a buffer that starts with a metric file (say a flash partition
 * larger than the file) and report the file's claimed length in *size.
 * Checks only magic and major version; pass the result to mdpm_rt_open().
 * @param buf bytes that start with a metric file
 * @param len bytes at `buf` (at least the 32-byte header prefix)
 * @param size receives the file's claimed length (file_bytes)
 * @return 0, MDPM_ERR_TRUNCATED, MDPM_ERR_MAGIC or MDPM_ERR_VERSION
 */
int mdpm_rt_peek_size(const void *buf, size_t len, uint32_t *size);

/** d*(x, y).  x, y < n_states; no checks.  Symmetric, 0 on the diagonal.
 * Quantized values decode as q * scale computed in mdpm_real.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param x a state, < n_states
 * @param y a state, < n_states
 * @return d*(x, y)
 */
mdpm_real mdpm_rt_state_dist(const mdpm_rt_metric *m, uint32_t x, uint32_t y);

/** D(i, j) for pair indices i = x*m + a, j = y*m + b < n_pairs; no checks.
 * From a states store D is derived on demand (mdpm_rt_open_states).
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param i a pair index x*m + a, < n_pairs
 * @param j a pair index y*m + b, < n_pairs
 * @return D(i, j)
 */
mdpm_real mdpm_rt_pair_dist(const mdpm_rt_metric *m, uint32_t i, uint32_t j);

/** Name of state x, or NULL if the file has no names or the
 * index is out of range.  O(index): names are walked, not indexed.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param x a state index
 * @return the NUL-terminated name inside the file, or NULL
 */
const char *mdpm_rt_state_name(const mdpm_rt_metric *m, uint32_t x);

/**
 * Name of action a, or NULL if the file has no names or the index is out
 * of range.  O(index), as mdpm_rt_state_name().
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param a an action index
 * @return the NUL-terminated name inside the file, or NULL
 */
const char *mdpm_rt_action_name(const mdpm_rt_metric *m, uint32_t a);

/** Raw compile parameters, as stored (f64 bit patterns).  The runtime does
 * no double arithmetic; the host decodes these with memcpy.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param offset the header field's byte offset (MDPM_OFF_GAMMA ... MDPM_OFF_BOUND)
 * @return the field's 64 bits
 */
uint64_t mdpm_rt_param_bits(const mdpm_rt_metric *m, uint32_t offset);

/* ------------------------------------------------------- demonstrations */

/** One demonstrated state-action pair p = state * n_actions + action and how
 * many times it was seen. */
typedef struct mdpm_rt_sample {
    uint32_t pair;
    uint32_t count;
} mdpm_rt_sample;

/** A demonstration accumulator over caller storage of fixed capacity.
 * Repeated samples increment a count instead of taking a new slot, so the
 * capacity bounds the number of *distinct* pairs. */
typedef struct mdpm_rt_demo {
    mdpm_rt_sample *samples;
    uint32_t capacity, len;
    uint32_t total;  /**< sum of counts */
} mdpm_rt_demo;

/**
 * Start an empty demonstration over caller storage.
 * @param d the accumulator to initialize
 * @param storage room for `capacity` distinct pairs; must outlive `d`
 * @param capacity entries at `storage`
 */
void mdpm_rt_demo_init(mdpm_rt_demo *d, mdpm_rt_sample *storage, uint32_t capacity);

/** Add one observation of `action` in `state`.  MDPM_ERR_RANGE for indices
 * outside the metric, MDPM_ERR_LIMIT when a new pair does not fit or a
 * count would overflow.
 * @param d the demonstration
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param state the demonstrated state
 * @param action the action demonstrated there
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_rt_demo_add(mdpm_rt_demo *d, const mdpm_rt_metric *m, uint32_t state, uint32_t action);

/**
 * Remove one observation (for leave-one-out); MDPM_ERR_RANGE if absent.
 * @param d the demonstration
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param state the state
 * @param action the action
 * @return 0 or MDPM_ERR_RANGE
 */
int mdpm_rt_demo_remove(mdpm_rt_demo *d, const mdpm_rt_metric *m, uint32_t state,
                        uint32_t action);

/* ------------------------------------------------------- classification */

/** The largest alpha the kernel rule takes: 2^64 with float, 2^700 with
 * double, so that n-hat stays finite for up to 2^32 actions.  Metric files
 * store alpha <= 2^64. */
#if defined(MDPM_RT_DOUBLE) && MDPM_RT_DOUBLE
#define MDPM_RT_ALPHA_MAX 0x1p+700
#else
#define MDPM_RT_ALPHA_MAX 0x1p+64f /**< float: 2^64 */
#endif

/**
 * Kernel classification, Melo & Lopes Eqs. (5)-(6), at one state x:
 *   nhat[a] = sum_{(x_i,b) in demo} exp(-D((x,a),(x_i,b)) / sigma) n_b(x_i) + alpha
 *   pi[a]   = nhat[a] / sum_b nhat[b]
 * nhat and pi each hold n_actions values (pi may be NULL).  Returns the
 * argmax action (ties to the lowest index) or a negative error
 * (MDPM_ERR_RANGE for a bad state, MDPM_ERR_INVAL for sigma <= 0 or
 * non-finite, alpha outside [0, MDPM_RT_ALPHA_MAX], or alpha = 0 with an
 * empty demonstration).
 * Cost: n_actions * demo->len table look-ups and kernel evaluations; no
 * allocation.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param sigma the kernel bandwidth, > 0 (D units)
 * @param alpha the Dirichlet prior, in [0, MDPM_RT_ALPHA_MAX]
 * @param state the state x to classify
 * @param nhat receives n_actions values of n-hat
 * @param pi receives n_actions probabilities, or NULL
 * @return the argmax action, or a negative MDPM_ERR_* code
 */

int mdpm_rt_classify(const mdpm_rt_metric *m, const mdpm_rt_demo *d, mdpm_real sigma,
                     mdpm_real alpha, uint32_t state, mdpm_real *nhat, mdpm_real *pi);

/** Tolerance of a tie between posterior probabilities (mdpm_rt_top_count()). */
#define MDPM_RT_TIE_TOL 1e-12

/**
 * Ties are ties: how many actions share the top posterior probability,
 * i.e. have pi[a] >= max_b pi[b] - MDPM_RT_TIE_TOL, for the pi that
 * mdpm_rt_classify() filled.  1 means the classifier decided; more means
 * its return value is only the lowest index of a tie, and n_actions means
 * "no evidence" (a uniform posterior: nothing demonstrated in reach, every
 * kernel underflowed).  `mdpm classify` prints '?' for the action then.
 * Inline so that firmware that does not ask pays no flash; it adds a
 * negative constant instead of subtracting (no libgcc subtraction routine
 * on FPU-less cores, see lib/rt/classify.c).  Cost: 2 n_actions
 * comparisons.
 * @param pi the posterior mdpm_rt_classify() filled
 * @param n_actions entries of `pi`
 * @return how many actions share the top probability, 1..n_actions
 */
static inline uint32_t mdpm_rt_top_count(const mdpm_real *pi, uint32_t n_actions)
{
    mdpm_real top = 0;
    uint32_t k = 0;
    for (uint32_t a = 0; a < n_actions; a++)
        if (pi[a] > top)
            top = pi[a];
    top += (mdpm_real)(-MDPM_RT_TIE_TOL);
    for (uint32_t a = 0; a < n_actions; a++)
        k += pi[a] >= top;
    return k;
}

/**
 * Posterior variance at a state, summed over actions: pi is the mean of a
 * Dirichlet with parameters nhat, and
 *   sum_a Var[p_a] = (1 - sum_a pi_a^2) / (sum_a nhat_a + 1).
 * @param nhat n-hat as mdpm_rt_classify() fills it
 * @param n_actions entries of `nhat`
 * @return the summed posterior variance, in [0, 1)
 */
mdpm_real mdpm_rt_variance(const mdpm_real *nhat, uint32_t n_actions);

/**
 * Active query (Section 4.1): the state whose summed posterior variance is
 * largest, ties to the lowest index.  work holds mdpm_rt_workspace(m)
 * bytes (suitably aligned for mdpm_real).  Returns the state or a negative
 * error.  Cost: n_states classifications.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param sigma the kernel bandwidth, as mdpm_rt_classify()
 * @param alpha the prior, as mdpm_rt_classify()
 * @param work mdpm_rt_workspace(m) bytes
 * @return the state to ask about, or a negative MDPM_ERR_* code
 */
int mdpm_rt_query(const mdpm_rt_metric *m, const mdpm_rt_demo *d, mdpm_real sigma,
                  mdpm_real alpha, void *work);

/** Workspace in bytes that mdpm_rt_query() needs for this metric
 * (n_actions mdpm_real values).
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @return bytes of the `work` argument of mdpm_rt_query()
 */
size_t mdpm_rt_workspace(const mdpm_rt_metric *m);

/* --------------------------------------------------- the default learner */

/**
 * The default learner (docs/runtime.md, "The default learner";
 * lib/rt/learner.c, a separate object).  `mdpm compile` simulates tasks on
 * the model and stores in the file which kernel generalizes best there and
 * its bandwidth for each demonstration size (the learner section, format
 * 1.2).  Two members:
 *
 *   MDPM_MEMBER_PAIRS  the paper's kernel on state-action pairs:
 *     nhat[a] = sum_i exp(-D((x,a),(x_i,b_i))/sigma) n_i + alpha_a
 *   MDPM_MEMBER_HOPS   "the same action nearby": a kernel on hop distances
 *     in the model's graph, h(x,y) from the learner section, with action
 *     identity:
 *     nhat[a] = sum_{i: b_i = a} exp(-h(x,x_i)/sigma) n_i + alpha_a
 *
 * and two priors: MDPM_PRIOR_UNIFORM, alpha_a = alpha (Eq. 5's), and
 * MDPM_PRIOR_LABELS, alpha_a = alpha m (c_a + 1/m) / (c + 1), c_a the
 * demonstrated occurrences of a and c their total: where no kernel
 * reaches, the most frequent label instead of a tie.
 */
enum mdpm_member { MDPM_MEMBER_PAIRS = 0, MDPM_MEMBER_HOPS = 1 };

/** The learner's prior: MDPM_PRIOR_UNIFORM (Eq. 5's alpha) or MDPM_PRIOR_LABELS (label frequencies). */
enum mdpm_prior { MDPM_PRIOR_UNIFORM = 0, MDPM_PRIOR_LABELS = 1 };

/** A learner: a kernel member, a prior and their parameters (mdpm_rt_learner_of()). */
typedef struct mdpm_rt_learner {
    uint32_t member;  /**< enum mdpm_member */
    uint32_t prior;   /**< enum mdpm_prior */
    mdpm_real sigma;  /**< > 0: D units (pairs) or hops (hops) */
    mdpm_real alpha;  /**< in [0, MDPM_RT_ALPHA_MAX] */
} mdpm_rt_learner;

/**
 * The file's learner for demonstration `d`: the row of its table for the
 * number of distinct demonstrated states (O(len^2) comparisons, no
 * storage).  MDPM_ERR_NO_LEARNER for a file without a learner section
 * (format 1.0/1.1, or compiled with --learner paper): use
 * mdpm_rt_classify() with the paper's parameters then.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param l receives the learner
 * @return 0 or MDPM_ERR_NO_LEARNER
 */
int mdpm_rt_learner_of(const mdpm_rt_metric *m, const mdpm_rt_demo *d, mdpm_rt_learner *l);

/** Hop distance h(x,y) from the learner section (0 without one, or x == y);
 * pairs with no path are at the section's hop_max.  No checks.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param x a state, < n_states
 * @param y a state, < n_states
 * @return h(x, y)
 */
uint32_t mdpm_rt_hops(const mdpm_rt_metric *m, uint32_t x, uint32_t y);

/** The learner's kernel between pairs i = x*m + a and j = y*m + b:
 * exp(-D(i,j)/sigma), or [a == b] exp(-h(x,y)/sigma).  No checks.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param l the learner
 * @param i a pair index, < n_pairs
 * @param j a pair index, < n_pairs
 * @return the kernel value, in [0, 1]
 */
mdpm_real mdpm_rt_kernel(const mdpm_rt_metric *m, const mdpm_rt_learner *l, uint32_t i, uint32_t j);

/**
 * mdpm_rt_classify() with a learner: nhat and pi as there.  Errors:
 * MDPM_ERR_RANGE (state), MDPM_ERR_INVAL (sigma, alpha, member or prior
 * out of range; alpha = 0 with an empty demonstration), MDPM_ERR_NO_LEARNER
 * (the hops member on a file without a learner section).  With the pairs
 * member and the uniform prior it computes exactly mdpm_rt_classify().
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param l the learner (mdpm_rt_learner_of())
 * @param state the state to classify
 * @param nhat receives n_actions values
 * @param pi receives n_actions probabilities, or NULL
 * @return the argmax action, or a negative MDPM_ERR_* code
 */
int mdpm_rt_classify_with(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_rt_learner *l,
                          uint32_t state, mdpm_real *nhat, mdpm_real *pi);

/**
 * mdpm_rt_query() with a learner; work as there.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param d the demonstration
 * @param l the learner
 * @param work mdpm_rt_workspace(m) bytes
 * @return the state to ask about, or a negative MDPM_ERR_* code
 */
int mdpm_rt_query_with(const mdpm_rt_metric *m, const mdpm_rt_demo *d, const mdpm_rt_learner *l,
                       void *work);

/* ------------------------------------------------ the goal member (1.3) */

/**
 * The goal member (docs/runtime.md, "The default learner"; lib/rt/goals.c,
 * a separate object that firmware links only when it calls it).  A file
 * with a goal table holds, for every state g and every pair (x, a),
 * whether a is optimal at x for the task "reward 1 in state g" under the
 * model's dynamics.  A demonstration gives each g the likelihood
 *     L(g) = prod_i p(b_i | x_i, g)^(n_i),
 *     p(a | x, g) = (1 - eps) [a optimal at x for g] / #optimal + eps / m,
 * and classification is the posterior mixture (uniform prior over g):
 *     pi[a] = sum_g L(g) p(a | x, g) / sum_g L(g).
 * Rewards of the model are never read: the demonstration tells which g.
 */
typedef struct mdpm_rt_goals {
    const uint8_t *bits;   /**< the table inside the file */
    mdpm_real eps;         /**< in [2^-24, 1) */
    uint32_t n_states, n_actions;
} mdpm_rt_goals;

/** Check the file's goal table (reader check 18, formats/mdpm-metric.md)
 * and describe it in *g: O(n^2 m) bit tests, once.  MDPM_ERR_NO_LEARNER
 * when the file has none (format 1.2 and earlier, or a model too large
 * for one), MDPM_ERR_SIZE or MDPM_ERR_VALUE for a malformed table.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param g receives the goal table's description
 * @return 0, MDPM_ERR_NO_LEARNER, MDPM_ERR_SIZE or MDPM_ERR_VALUE
 */
int mdpm_rt_goals_open(const mdpm_rt_metric *m, mdpm_rt_goals *g);

/**
 * Bytes of the weights mdpm_rt_goals_fit() fills: n_states reals.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @return bytes of the weights `w` (n_states mdpm_real values)
 */
size_t mdpm_rt_goals_workspace(const mdpm_rt_metric *m);

/** The posterior weights of every g for demonstration d, scaled so that
 * the largest is 1 (no logarithm; O(n) per demonstrated occurrence).
 * MDPM_ERR_RANGE for a sample outside the table.
 * @param g the goal table (mdpm_rt_goals_open())
 * @param d the demonstration
 * @param w receives n_states weights, the largest 1
 * @return 0 or MDPM_ERR_RANGE
 */
int mdpm_rt_goals_fit(const mdpm_rt_goals *g, const mdpm_rt_demo *d, mdpm_real *w);

/** pi over the actions at `state` from the weights; returns the index of
 * the largest (the lowest on a tie), MDPM_ERR_RANGE for a bad state.
 * @param g the goal table
 * @param w the weights of mdpm_rt_goals_fit()
 * @param state the state to classify
 * @param pi receives n_actions probabilities
 * @return the most probable action, or MDPM_ERR_RANGE
 */
int mdpm_rt_goals_classify(const mdpm_rt_goals *g, const mdpm_real *w, uint32_t state, mdpm_real *pi);

/**
 * Which member serves demonstration d: every demonstrated occurrence left
 * out in turn, the product of the probabilities each member then gives
 * its label (the goal member from w, the kernel learner l through
 * mdpm_rt_classify_with); 1 when the goal member's is strictly larger,
 * 0 otherwise, a negative error from the kernel.  An occurrence counted
 * more than 1024 times weighs as 1024.  d is restored (the same samples,
 * maybe in another order); work: 2 n_actions reals.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param g the goal table
 * @param d the demonstration (changed during the call, restored)
 * @param l the kernel learner to compare with
 * @param w the weights of mdpm_rt_goals_fit()
 * @param work 2 n_actions mdpm_real values
 * @return 1 (the goal member), 0 (the kernel) or a negative MDPM_ERR_* code
 */
int mdpm_rt_goals_prefer(const mdpm_rt_metric *m, const mdpm_rt_goals *g, mdpm_rt_demo *d,
                         const mdpm_rt_learner *l, const mdpm_real *w, mdpm_real *work);

/** The goal member's expected error at `state`: 1 - max_a sum over the
 * actions b one in effect with a (D((x,a),(x,b)) = 0) of pi[b], in [0,1]
 * (0 at an absorbing state); pi (n_actions reals) receives the posterior
 * mixture.  -1 for a bad state.
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param g the goal table
 * @param w the weights of mdpm_rt_goals_fit()
 * @param state the state
 * @param pi receives the posterior mixture (n_actions values)
 * @return the expected error in [0, 1], or -1 for a bad state
 */
mdpm_real mdpm_rt_goals_error(const mdpm_rt_metric *m, const mdpm_rt_goals *g, const mdpm_real *w, uint32_t state,
                              mdpm_real *pi);

/** The default query with the goal member: the undemonstrated state of the
 * largest expected error (the lower index on ties; a demonstrated one only
 * when every state is).  pi: n_actions reals of work.  O(n^2 m^2).
 * @param m the open metric view (mdpm_rt_open(), mdpm_rt_open_states())
 * @param g the goal table
 * @param w the weights of mdpm_rt_goals_fit()
 * @param d the demonstration
 * @param pi n_actions mdpm_real values of work
 * @return the state to ask about, or a negative MDPM_ERR_* code
 */
int mdpm_rt_goals_query(const mdpm_rt_metric *m, const mdpm_rt_goals *g, const mdpm_real *w, const mdpm_rt_demo *d,
                        mdpm_real *pi);

/**
 * exp(-x) for x >= 0 without libm.  Relative error at most 2^-51 with
 * double and 2^-22 with float over the whole range (tests/test_runtime.c
 * checks this against libm; measured 2.2e-16 and 9.8e-8).  x above 708
 * (double) or 87 (float) gives 0.  Negative or NaN x gives NaN.
 * @param x the argument, >= 0
 * @return exp(-x)
 */
mdpm_real mdpm_rt_exp_neg(mdpm_real x);

/** CRC-32 (IEEE 802.3, reflected 0xEDB88320).  Start with crc = 0; feed
 * the previous result to continue over more bytes.
 * @param crc 0, or the previous result to continue
 * @param data the bytes
 * @param len bytes at `data`
 * @return the CRC-32 so far
 */
uint32_t mdpm_crc32(uint32_t crc, const void *data, size_t len);

/** Index of (i, j), i < j, in a strict upper triangle of size k. */
/**
 * Index of (i, j), i < j, in a strict upper triangle of size k (row-major).
 * @param k the triangle's side
 * @param i the row, < j
 * @param j the column, < k
 * @return the entry's index in [0, k(k-1)/2)
 */
static inline uint32_t mdpm_tri_index(uint32_t k, uint32_t i, uint32_t j)
{
    return (uint32_t)(((uint64_t)i * (2u * (uint64_t)k - i - 1u)) / 2u) + (j - i - 1u);
}

#ifdef __cplusplus
}
#endif
#endif /* MDPM_RT_H */

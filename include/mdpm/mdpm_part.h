/* SPDX-License-Identifier: MIT */
/**
 * @file mdpm_part.h
 * @brief One compile spread over several processes (host library).
 *
 * The library does no communication of its own.  A driver (mdpm-mpi, over
 * MPI: docs/distributed.md) runs one process per part; each part compiles
 * the state pairs (x, y > x) of a contiguous range of state rows x, keeps
 * the solver state (bases, last values, anchors, program store) of those
 * pairs only, and after every iteration hands its rows of d to the driver's
 * sync callback, which returns every other part's rows and the largest
 * change over all parts.  Every result of the compile is a function of one
 * pair's own state and of d, so each part computes exactly what a single
 * process computes for its pairs: the file written from the parts is the
 * file mdpm_compile() gives, byte for byte, for any number of parts and
 * threads.
 *
 * A part's metric holds all of d* (mt->d, as mdpm_compile()'s) and only its
 * share of D: the pairs of state-action pairs (i, j > i) whose i lies in its
 * state rows, which are the contiguous triangle indices [pairs_first,
 * pairs_first + pairs_count) (mt->D[0] is entry pairs_first).
 * mdpm_metric_pair() must not be used on it.  The streamed writer below puts
 * the parts' D into one metric file in order without any process holding
 * all of it.
 */
#ifndef MDPM_PART_H
#define MDPM_PART_H

#include "mdpm/mdpm.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Triangle index of the first entry (i, i + 1) of row i of a k-triangle
 * (rows 0..i-1 hold i(2k-i-1)/2 entries); i = k gives the entry count.
 * @param k the triangle's side
 * @param i the row, 0..k
 * @return the index of the row's first entry
 */
static inline uint64_t mdpm_tri_row(uint64_t k, uint64_t i) { return i * (2 * k - i - 1) / 2; }

/**
 * Split the state rows of m into nparts contiguous ranges of about equal
 * estimated work: bounds[0] = 0 <= bounds[1] <= ... <= bounds[nparts] =
 * n_states, part r taking rows [bounds[r], bounds[r+1]).  The estimate
 * counts each state pair's action pairs by the kind of LP their supports
 * make (docs/distributed.md); it depends on m only, so every process
 * computes the same ranges.  A part may be empty when nparts > n_states.
 * @param ctx the context (allocator, diagnostics)
 * @param m the model
 * @param nparts the number of parts, >= 1
 * @param bounds receives nparts + 1 row bounds
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_part_plan(mdpm_ctx *ctx, const mdpm_model *m, uint32_t nparts, uint32_t *bounds);

/** What a part hands its driver after each iteration. */
typedef struct mdpm_part_sync {
    uint32_t iteration;   /**< the iteration just computed, from 1 */
    double *d;            /**< n(n-1)/2 values d_k(x, y), x < y, triangle order:
                           * entries [first, first + count) are this part's
                           * on entry; the driver fills in all the others */
    uint64_t first, count;
    double change;        /**< in: max |d_k - d_{k-1}| over this part's pairs;
                           * out: the max over all parts */
    uint64_t sums[2];     /**< in: this part's counts; out: their sums over all
                           * parts (samples that decide when the program
                           * store's pairs are anchored) */
} mdpm_part_sync;

/** One part of a compile: its state rows, the driver's sync callback, checkpoints, and its share of D. */
typedef struct mdpm_part {
    uint32_t x0, x1;      /**< this part's state rows [x0, x1) */
    /** After each iteration, from the calling thread; nonzero stops the
     * compile, which returns MDPM_ERR_INTERRUPTED (the driver knows why). */
    int (*sync)(void *ud, mdpm_part_sync *s);
    void *ud;
    /** Checkpoints (opts.checkpoint_path, a file per part): with
     * checkpoint_alt set they alternate between the two paths, so that one
     * of the two holds an iteration every part has saved even when the job
     * dies while some parts are saving and others are not.  With
     * opts.resume, resume_iter > 0 names the iteration to resume from (the
     * latest every part holds: the driver agrees on it through
     * mdpm_checkpoint_probe()); 0 starts afresh. */
    const char *checkpoint_alt;
    uint32_t resume_iter;
    /** out: this part's entries of D, in mt->D */
    uint64_t pairs_first, pairs_count;
} mdpm_part;

/** mdpm_compile() for one part (see the top of this file).  Parts must be
 * compiled with the same model and options, and their sync callbacks
 * connected to one another.  MDPM_SOLVER_PI (whole-model linear systems)
 * is refused with MDPM_ERR_INVAL.
 * @param ctx the context (allocator, diagnostics)
 * @param m the model (the same in every part)
 * @param o the options (the same in every part)
 * @param part this part: rows, sync callback, checkpoints in; pairs_first, pairs_count out
 * @param out receives the part's metric (release with mdpm_metric_free())
 * @return 0 or a negative MDPM_ERR_* code (MDPM_ERR_INTERRUPTED when sync stopped it)
 */
int mdpm_compile_part(mdpm_ctx *ctx, const mdpm_model *m, const mdpm_compile_opts *o, mdpm_part *part,
                      mdpm_metric **out);

/** The iteration a checkpoint file was taken after and the state rows of its
 * part, rows[0]..rows[1]-1 (its header only: the load checks the rest).
 * MDPM_ERR_IO when it cannot be opened, MDPM_ERR_PARSE when it is not a
 * checkpoint of this version.
 * @param ctx the context (allocator, diagnostics)
 * @param path the checkpoint file
 * @param iteration receives the iteration it was taken after
 * @param rows receives the part's first and one-past-last state rows
 * @return 0, MDPM_ERR_IO or MDPM_ERR_PARSE
 */
int mdpm_checkpoint_probe(mdpm_ctx *ctx, const char *path, uint32_t *iteration, uint32_t rows[2]);

/**
 * A metric file written in pieces (the pairs store, formats/mdpm-metric.md):
 * the header, d* and the names from mt (mt->D is not read), then D in
 * triangle order through any number of mdpm_writer_pairs() calls, then
 * mdpm_writer_commit().  The bytes are those mdpm_metric_encode() gives;
 * pairs_max must be the largest value of D (it sets the u16/u8 scale, which
 * precedes D in the file); a value that is negative, not finite or above it
 * fails the write.  The file appears atomically at commit, as with
 * mdpm_write_atomic() ("-": standard output); mdpm_writer_abort() (also
 * after a failed call) removes every trace.
 */
typedef struct mdpm_writer mdpm_writer;

/**
 * Start a metric file at `path` (see mdpm_writer above).
 * @param ctx the context (allocator, diagnostics)
 * @param path the output file, or "-" for standard output
 * @param mt the metric whose header fields and d* are written (mt->D is not read)
 * @param names the model whose names to store, or NULL
 * @param precision enum mdpm_precision of the stored values
 * @param pairs_max the largest value of D
 * @param w receives the writer
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_writer_open(mdpm_ctx *ctx, const char *path, const mdpm_metric *mt, const mdpm_model *names,
                     int precision, double pairs_max, mdpm_writer **w);

/**
 * Append `count` values of D, in triangle order.
 * @param w the writer
 * @param v the values
 * @param count values at `v`
 * @return 0 or a negative MDPM_ERR_* code (then call mdpm_writer_abort())
 */
int mdpm_writer_pairs(mdpm_writer *w, const double *v, size_t count);

/**
 * Finish the file and make it appear at its path; frees w, whatever it returns.
 * @param w the writer, after every value of D
 * @return 0 or a negative MDPM_ERR_* code
 */
int mdpm_writer_commit(mdpm_writer *w);

/**
 * Give up: remove every trace of the file and free w.
 * @param w the writer
 */
void mdpm_writer_abort(mdpm_writer *w);

#ifdef __cplusplus
}
#endif
#endif

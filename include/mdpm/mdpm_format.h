/* SPDX-License-Identifier: MIT */
/**
 * @file mdpm_format.h
 * @brief Byte layout of the mdpm metric file, format v1.3 (pairs-store files are still written as 1.0).
 *
 * This header is the machine-readable twin of formats/mdpm-metric.md: every
 * offset and constant the writer (host library) and the reader (runtime)
 * share lives here, so the two cannot drift apart.  It has no dependencies
 * beyond <stdint.h> and is safe to include in freestanding builds.
 *
 * All multi-byte fields are little-endian.  Offsets are from the first byte
 * of the file.
 */
#ifndef MDPM_FORMAT_H
#define MDPM_FORMAT_H

#include <stdint.h>

/** Magic at offset 0: "\x89MDPM\r\n\x1a".  The high byte catches 7-bit
 * transports, CR LF catches text-mode newline translation, 0x1A stops DOS
 * `type`. */
#define MDPM_MAGIC_0 0x89u
#define MDPM_MAGIC_LEN 8
#define MDPM_MAGIC_BYTES "\x89MDPM\r\n\x1a"

#define MDPM_FORMAT_MAJOR 1u /**< readers refuse any other major */
#define MDPM_FORMAT_MINOR 3u /**< readers accept any minor of their major */
/** The minor a writer puts in a file is the smallest that has every feature
 * the file uses: pairs-store files are 1.0 (byte for byte as before), the
 * states store (MDPM_FLAG_STATES) and policy-iteration files
 * (MDPM_FLAG_POLICY_ITERATION) are 1.1. */
#define MDPM_FORMAT_MINOR_PAIRS 0u
#define MDPM_FORMAT_MINOR_STATES 1u
/** A file with a learner section (MDPM_FLAG_LEARNER) is 1.2. */
#define MDPM_FORMAT_MINOR_LEARNER 2u
#define MDPM_FORMAT_MINOR_GOALS 3u /**< a learner section with a goal table */

#define MDPM_ENDIAN_TAG 0x01020304u /**< u32 self-test: reads 0x04030201 if swapped */
#define MDPM_FLOAT_TAG_BITS 0x43B94000u /**< f32 370.5: catches non-IEEE floats */

/** Header fields (byte offsets). */
#define MDPM_OFF_MAGIC 0
#define MDPM_OFF_MAJOR 8 /**< u16 */
#define MDPM_OFF_MINOR 10 /**< u16 */
#define MDPM_OFF_HEADER_BYTES 12 /**< u32: offset of first data byte's region; >= 192 */
#define MDPM_OFF_ENDIAN_TAG 16 /**< u32 */
#define MDPM_OFF_FLOAT_TAG 20 /**< f32 */
#define MDPM_OFF_FILE_BYTES 24 /**< u32: total file length */
#define MDPM_OFF_CRC32 28 /**< u32: CRC-32 of [0,28) ++ [32,file_bytes) */
#define MDPM_OFF_N_STATES 32 /**< u32 */
#define MDPM_OFF_N_ACTIONS 36 /**< u32 */
#define MDPM_OFF_PRECISION 40 /**< u32: enum mdpm_precision */
#define MDPM_OFF_FLAGS 44 /**< u32: MDPM_FLAG_* */
#define MDPM_OFF_GROUND_KIND 48 /**< u32: enum mdpm_ground_kind */
#define MDPM_OFF_ITERATIONS 52 /**< u32 */
#define MDPM_OFF_MODEL_HASH 56 /**< u64: FNV-1a 64 of the model file bytes */
#define MDPM_OFF_GAMMA 64 /**< f64 */
#define MDPM_OFF_GROUND_WEIGHT 72 /**< f64 */
#define MDPM_OFF_REWARD_WEIGHT 80 /**< f64 */
#define MDPM_OFF_TOL 88 /**< f64 */
#define MDPM_OFF_LAST_CHANGE 96 /**< f64 */
#define MDPM_OFF_BOUND 104 /**< f64 */
#define MDPM_OFF_STATE_SCALE 112 /**< f32 */
#define MDPM_OFF_PAIR_SCALE 116 /**< f32 */
#define MDPM_OFF_RESERVED 120 /**< 8 bytes, zero */
#define MDPM_OFF_SECTIONS 128 /**< MDPM_SECTION_COUNT entries of 16 bytes */

#define MDPM_SECTION_COUNT 4u
#define MDPM_SECTION_ENTRY_BYTES 16u
/** Within a section entry: u32 kind, u32 reserved (0), u32 offset, u32 length. */
#define MDPM_SEC_KIND 0
#define MDPM_SEC_RESERVED 4
#define MDPM_SEC_OFFSET 8
#define MDPM_SEC_LENGTH 12

#define MDPM_HEADER_BYTES_V1 192u /**< 128 + 4 * 16 */
/** States store: the directory has 10 entries (kinds 1..10). */
#define MDPM_SECTION_COUNT_STATES 10u
#define MDPM_HEADER_BYTES_STATES 288u /**< 128 + 10 * 16 */
/** With MDPM_FLAG_LEARNER: 11 entries (entries 4-9 empty in a pairs store). */
#define MDPM_SECTION_COUNT_LEARNER 11u
#define MDPM_HEADER_BYTES_LEARNER 304u /**< 128 + 11 * 16 */
#define MDPM_ALIGN 8u

/** Section kinds; entry i of the directory must have kind i + 1. */
#define MDPM_SECTION_STATE_METRIC 1u /**< d*, strict upper triangle, n(n-1)/2 values */
#define MDPM_SECTION_PAIR_METRIC 2u /**< D, strict upper triangle, N(N-1)/2, N = n*m */
#define MDPM_SECTION_STATE_NAMES 3u /**< n NUL-terminated strings, zero padded */
#define MDPM_SECTION_ACTION_NAMES 4u /**< m NUL-terminated strings, zero padded */
/** States store only (format 1.1, MDPM_FLAG_STATES); the pair metric is empty. */
#define MDPM_SECTION_STORE_PARAMS 5u /**< MDPM_PARAMS_BYTES: widths and coefficients */
#define MDPM_SECTION_GROUND 6u /**< d0 codes, strict upper triangle, bit-packed */
#define MDPM_SECTION_REWARDS 7u /**< N reward codes of w_reward bytes (empty if 0) */
#define MDPM_SECTION_ROWS 8u /**< N + 1 row starts of w_rows bytes */
#define MDPM_SECTION_SUCCESSORS 9u /**< T successor indices of w_index bytes */
#define MDPM_SECTION_MASSES 10u /**< T probability codes of w_mass bytes */

/** The learner section (kind 11, format 1.2). */
#define MDPM_SECTION_LEARNER 11u
#define MDPM_LRN_ROWS 0 /**< u32 R, 1..MDPM_LRN_ROWS_MAX */
#define MDPM_LRN_HOP_MAX 4 /**< u32 H >= 1: the largest hop code */
#define MDPM_LRN_HOP_BYTES 8 /**< u8: 1, 2 or 4 */
#define MDPM_LRN_PRIOR 9 /**< u8: 0 alpha per action, 1 label frequencies */
#define MDPM_LRN_TASKS 10 /**< u16: simulated tasks (informational) */
#define MDPM_LRN_ALPHA 12 /**< f32 >= 0 */
#define MDPM_LRN_SCORE_PAIRS 16 /**< f32 in [0,1] (informational) */
#define MDPM_LRN_SCORE_HOPS 20 /**< f32 in [0,1] (informational) */
#define MDPM_LRN_SCORE_SE 24 /**< f32 in [0,1]: standard error of their difference */
#define MDPM_LRN_GOALS 28 /**< u32: 0, or 1 = a goal table follows the sections (format 1.3) */
#define MDPM_LRN_RESERVED MDPM_LRN_GOALS /**< its 1.2 name: zero there */
#define MDPM_LRN_HEAD_BYTES 32u
#define MDPM_LRN_ROW_BYTES 16u /**< u32 k_max, u16 member, u16 flags, f32 sigma_hops, f32 sigma_pairs */
#define MDPM_LRN_ROW_MEMBER 4 /**< u16 */
#define MDPM_LRN_ROW_FLAGS 6 /**< u16: MDPM_LRN_UNDECIDED */
#define MDPM_LRN_ROW_SIGMA_HOPS 8 /**< f32 */
#define MDPM_LRN_ROW_SIGMA_PAIRS 12 /**< f32 */
#define MDPM_LRN_UNDECIDED 1u /**< the simulation could not tell the members apart */
#define MDPM_LRN_ROWS_MAX 8u
/** The goal table (format 1.3, MDPM_LRN_GOALS = 1): after every section, at
 * the first multiple of 8 past the learner section's end, to the end of
 * the file (zero padded to 8): an 8-byte head and then n*n*m bits, bit
 * i = (g*n + x)*m + a being bit i%8 of byte i/8, set when action a is
 * optimal at x for the task "reward 1 in state g". */
#define MDPM_GOAL_EPS 0 /**< f32 in (0,1): the demonstrator's error rate */
#define MDPM_GOAL_RESERVED 4 /**< u32, zero */
#define MDPM_GOAL_HEAD_BYTES 8u

/** The store-parameters section (offsets inside it). */
#define MDPM_PARAMS_BYTES 56u
#define MDPM_PAR_MAX_SUPPORT 0 /**< u32 K: largest row support, 1..n */
#define MDPM_PAR_SUCCESSORS 4 /**< u32 T: successors in all rows, N..N*K */
#define MDPM_PAR_GROUND_MAX 8 /**< u32: largest ground code; d0 = code / ground_max */
#define MDPM_PAR_W_ROWS 12 /**< u8: 1, 2 or 4 */
#define MDPM_PAR_W_INDEX 13 /**< u8: 1, 2 or 4 */
#define MDPM_PAR_W_MASS 14 /**< u8: 1, 2 or 4; a row's codes sum to 2^(8 w) - 1 */
#define MDPM_PAR_W_REWARD 15 /**< u8: 0 (no reward term), 1, 2 or 4 */
#define MDPM_PAR_GROUND_BITS 16 /**< u8: 0 (zero-one, no section), 1, 2, 4, 8, 16, 32 */
#define MDPM_PAR_RESERVED1 17 /**< 3 bytes, zero */
#define MDPM_PAR_K_COEF 20 /**< f32: gamma * K is k_coef * (sum of flow * cost code) */
#define MDPM_PAR_CODE_MUL 24 /**< f32: f32 files: cost code = round(d* x code_mul); else 0 */
#define MDPM_PAR_G_COEF 28 /**< f32: c_g * d0 is g_coef * ground code */
#define MDPM_PAR_R_COEF 32 /**< f32: c_r |r - r'| is r_coef * |code - code'| */
#define MDPM_PAR_RESERVED2 36 /**< u32, zero */
#define MDPM_PAR_PROB_TV 40 /**< f64: largest total variation, encoded row vs model row */
#define MDPM_PAR_D_ERROR 48 /**< f64: |D derived - D compiled| <= d_error (docs/runtime.md) */

/** Flags. */
#define MDPM_FLAG_HAS_NAMES 0x1u /**< name sections present */
#define MDPM_FLAG_BOUND_VALID 0x2u /**< gamma < 1: `bound` bounds |d - d*| */
#define MDPM_FLAG_CONVERGED 0x4u /**< stopped by tolerance, not by max-iter */
#define MDPM_FLAG_POLICY_ITERATION 0x8u /**< computed by policy iteration (--solver pi) */
#define MDPM_FLAG_STATES 0x10u /**< states store: d*, d0, rewards, rows; no D */
#define MDPM_FLAG_LEARNER 0x20u /**< learner section: directory entry 10, kind 11 */
#define MDPM_FLAG_ALL 0x3Fu

/** Quantization ceilings. */
#define MDPM_U16_MAX 65535u
#define MDPM_U8_MAX 255u

#endif /* MDPM_FORMAT_H */

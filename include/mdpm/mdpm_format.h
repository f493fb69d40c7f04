/*
 * mdpm_format.h -- byte layout of the mdpm metric file, format v1.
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

/* Magic at offset 0: "\x89MDPM\r\n\x1a".  The high byte catches 7-bit
 * transports, CR LF catches text-mode newline translation, 0x1A stops DOS
 * `type`. */
#define MDPM_MAGIC_0 0x89u
#define MDPM_MAGIC_LEN 8
#define MDPM_MAGIC_BYTES "\x89MDPM\r\n\x1a"

#define MDPM_FORMAT_MAJOR 1u /* readers refuse any other major */
#define MDPM_FORMAT_MINOR 0u /* readers accept any minor of their major */

#define MDPM_ENDIAN_TAG 0x01020304u /* u32 self-test: reads 0x04030201 if swapped */
#define MDPM_FLOAT_TAG_BITS 0x43B94000u /* f32 370.5: catches non-IEEE floats */

/* Header fields (byte offsets). */
#define MDPM_OFF_MAGIC 0
#define MDPM_OFF_MAJOR 8 /* u16 */
#define MDPM_OFF_MINOR 10 /* u16 */
#define MDPM_OFF_HEADER_BYTES 12 /* u32: offset of first data byte's region; >= 192 */
#define MDPM_OFF_ENDIAN_TAG 16 /* u32 */
#define MDPM_OFF_FLOAT_TAG 20 /* f32 */
#define MDPM_OFF_FILE_BYTES 24 /* u32: total file length */
#define MDPM_OFF_CRC32 28 /* u32: CRC-32 of [0,28) ++ [32,file_bytes) */
#define MDPM_OFF_N_STATES 32 /* u32 */
#define MDPM_OFF_N_ACTIONS 36 /* u32 */
#define MDPM_OFF_PRECISION 40 /* u32: enum mdpm_precision */
#define MDPM_OFF_FLAGS 44 /* u32: MDPM_FLAG_* */
#define MDPM_OFF_GROUND_KIND 48 /* u32: enum mdpm_ground_kind */
#define MDPM_OFF_ITERATIONS 52 /* u32 */
#define MDPM_OFF_MODEL_HASH 56 /* u64: FNV-1a 64 of the model file bytes */
#define MDPM_OFF_GAMMA 64 /* f64 */
#define MDPM_OFF_GROUND_WEIGHT 72 /* f64 */
#define MDPM_OFF_REWARD_WEIGHT 80 /* f64 */
#define MDPM_OFF_TOL 88 /* f64 */
#define MDPM_OFF_LAST_CHANGE 96 /* f64 */
#define MDPM_OFF_BOUND 104 /* f64 */
#define MDPM_OFF_STATE_SCALE 112 /* f32 */
#define MDPM_OFF_PAIR_SCALE 116 /* f32 */
#define MDPM_OFF_RESERVED 120 /* 8 bytes, zero */
#define MDPM_OFF_SECTIONS 128 /* MDPM_SECTION_COUNT entries of 16 bytes */

#define MDPM_SECTION_COUNT 4u
#define MDPM_SECTION_ENTRY_BYTES 16u
/* Within a section entry: u32 kind, u32 reserved (0), u32 offset, u32 length. */
#define MDPM_SEC_KIND 0
#define MDPM_SEC_RESERVED 4
#define MDPM_SEC_OFFSET 8
#define MDPM_SEC_LENGTH 12

#define MDPM_HEADER_BYTES_V1 192u /* 128 + 4 * 16 */
#define MDPM_ALIGN 8u

/* Section kinds; entry i of the directory must have kind i + 1. */
#define MDPM_SECTION_STATE_METRIC 1u /* d*, strict upper triangle, n(n-1)/2 values */
#define MDPM_SECTION_PAIR_METRIC 2u /* D, strict upper triangle, N(N-1)/2, N = n*m */
#define MDPM_SECTION_STATE_NAMES 3u /* n NUL-terminated strings, zero padded */
#define MDPM_SECTION_ACTION_NAMES 4u /* m NUL-terminated strings, zero padded */

/* Flags. */
#define MDPM_FLAG_HAS_NAMES 0x1u /* name sections present */
#define MDPM_FLAG_BOUND_VALID 0x2u /* gamma < 1: `bound` bounds |d - d*| */
#define MDPM_FLAG_CONVERGED 0x4u /* stopped by tolerance, not by max-iter */
#define MDPM_FLAG_POLICY_ITERATION 0x8u /* computed by policy iteration (--solver pi) */
#define MDPM_FLAG_ALL 0xFu

/* Quantization ceilings. */
#define MDPM_U16_MAX 65535u
#define MDPM_U8_MAX 255u

#endif /* MDPM_FORMAT_H */

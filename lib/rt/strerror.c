/* SPDX-License-Identifier: MIT */
/* strerror.c -- error texts: one array of NUL-separated sentences, walked by
 * index, keeps them in .rodata without a table of pointers. */
#include "mdpm/mdpm_rt.h"

/* The sentences for 0, -1, ..., MDPM_ERR_NO_LEARNER in order, then the one for
 * any other code. */
static const char texts[] =
    "success\0"
    "out of memory\0"
    "input/output error\0"
    "malformed input\0"
    "invalid argument\0"
    "LP could not be solved\0"
    "file truncated\0"
    "not an mdpm metric file\0"
    "unsupported file format version\0"
    "endian self-test failed\0"
    "float self-test failed\0"
    "checksum mismatch\0"
    "header field out of range\0"
    "counts overflow 32 bits\0"
    "a length does not match the counts\0"
    "section misaligned\0"
    "section outside the file\0"
    "sections overlap\0"
    "name table malformed\0"
    "a stored value is out of range\0"
    "interrupted\0"
    "size limit exceeded\0"
    "index out of range\0"
    "control byte in a name\0"
    "needs mdpm_rt_open_states\0"
    "bad transition rows\0"
    "bad successor index\0"
    "probabilities do not sum to 1\0"
    "no learner section\0"
    "unknown error";

const char *mdpm_strerror(int err)
{
    const char *s = texts;
    unsigned k = err <= 0 && err >= MDPM_ERR_NO_LEARNER ? (unsigned)-err : (unsigned)-MDPM_ERR_NO_LEARNER + 1u;
    while (k--)
        while (*s++ != 0) {
        }
    return s;
}

/* strerror.c -- error texts: one array of NUL-separated sentences, walked by
 * index, keeps them in .rodata without a table of pointers. */
#include "mdpm/mdpm_rt.h"

/* The sentences for 0, -1, ..., MDPM_ERR_MASS in order, then the one for
 * any other code. */
static const char texts[] =
    "success\0"
    "out of memory\0"
    "input/output error\0"
    "malformed input\0"
    "invalid argument\0"
    "linear program could not be solved\0"
    "metric file is truncated\0"
    "not an mdpm metric file (bad magic)\0"
    "unsupported metric file format version\0"
    "endianness self-test failed\0"
    "float-format self-test failed\0"
    "checksum mismatch (file corrupted)\0"
    "header field out of range\0"
    "counts overflow 32-bit sizes\0"
    "section or file length does not match the counts\0"
    "section not 8-byte aligned\0"
    "section lies outside the file\0"
    "sections overlap\0"
    "name table malformed\0"
    "stored distance is NaN, infinite or negative\0"
    "interrupted\0"
    "input exceeds a size limit\0"
    "index out of range\0"
    "control byte in a name\0"
    "states-store file: open it with mdpm_rt_open_states\0"
    "transition row table malformed\0"
    "successor index out of range or unsorted\0"
    "transition probabilities do not sum to 1\0"
    "unknown error";

const char *mdpm_strerror(int err)
{
    const char *s = texts;
    unsigned k = err <= 0 && err >= MDPM_ERR_MASS ? (unsigned)-err : (unsigned)-MDPM_ERR_MASS + 1u;
    while (k--)
        while (*s++ != 0) {
        }
    return s;
}

/* SPDX-License-Identifier: MIT */
/*
 * file_int.h -- what the metric file's files share (not installed):
 *   encode.c        the encoder: a compiled metric as a file image, the
 *                   layout and header both stores share
 *   states_store.c  the states store's sections, computed from the model
 *   atomic.c        the atomic write that puts an image on disk
 *   writer.c        a pairs-store file written in pieces (mdpm_writer_*)
 *   read.c          a whole file read as bytes
 * formats/mdpm-metric.md is the contract.  The shared functions keep their
 * short names through the aliases below (as model_int.h does).
 */
#ifndef MDPM_FILE_INT_H
#define MDPM_FILE_INT_H

#include <stdint.h>
#include <string.h>

#include "base/scan.h"
#include "mdpm/mdpm_part.h"

/* ------------------------------------------------ little-endian stores */

static inline void st16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void st32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static inline void st64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static inline void stf32(uint8_t *p, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    st32(p, u);
}

static inline void stf64(uint8_t *p, double f)
{
    uint64_t u;
    memcpy(&u, &f, 8);
    st64(p, u);
}

static inline size_t pad8(size_t v) { return (v + 7u) & ~(size_t)7u; }
static inline uint32_t qmax_of(int precision) { return precision == MDPM_PREC_U16 ? MDPM_U16_MAX : MDPM_U8_MAX; }

/* What the states store holds besides d*, computed from the model. */
typedef struct states_enc {
    uint8_t par[MDPM_PARAMS_BYTES];
    uint8_t *sec[5];  /* ground, rewards, rows, successors, masses */
    size_t len[5];
} states_enc;

/* Where everything goes in a file of either store. */
typedef struct layout {
    uint32_t w;                 /* bytes per value */
    int states, with_names;
    size_t snl, anl;            /* name table lengths */
    uint64_t ns, np;            /* values of d and of D (0 in a states store) */
    uint32_t hdr, nsec;
    uint64_t offs[MDPM_SECTION_COUNT_STATES], lens[MDPM_SECTION_COUNT_STATES], total;
} layout;

/* ------------------------------------------------------------ shared */

float mdpm__scale_for(double mx, uint32_t qmax);
double mdpm__max_of(const double *v, size_t n);
void mdpm__put_values(uint8_t *dst, const double *v, size_t n, int prec, float scale);
size_t mdpm__names_len(char **names, uint32_t k);
void mdpm__put_names(uint8_t *dst, char **names, uint32_t k);
int mdpm__states_build(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_encode_opts *o, uint32_t w, float ss, states_enc *se);
void mdpm__states_free(mdpm_ctx *ctx, states_enc *se);
int mdpm__layout_counts(mdpm_ctx *ctx, const mdpm_metric *mt, const mdpm_model *names, int precision, int store, layout *L);
int mdpm__layout_place(mdpm_ctx *ctx, layout *L, const states_enc *se);
int mdpm__check_values(mdpm_ctx *ctx, const double *v, size_t k);
int mdpm__check_max(mdpm_ctx *ctx, double mx, int precision);
void mdpm__put_head(uint8_t *p, const mdpm_metric *mt, const layout *L, int precision, float ss, float ps);
void mdpm__put_name_tables(uint8_t *p, const layout *L, const mdpm_model *names);
uint32_t mdpm__head_crc(const uint8_t *p, size_t len);
int mdpm__write_all(int fd, const uint8_t *p, size_t len);
int mdpm__tmp_beside(mdpm_ctx *ctx, const char *path, char **tmp, int *fd);
int mdpm__tmp_commit(mdpm_ctx *ctx, const char *path, char *tmp, int fd, int ok, const char *what);
/* Is path written in place rather than through a temporary (a device, a pipe)? */
int mdpm__in_place(const char *path);

#define scale_for mdpm__scale_for
#define max_of mdpm__max_of
#define put_values mdpm__put_values
#define names_len mdpm__names_len
#define put_names mdpm__put_names
#define states_build mdpm__states_build
#define states_free mdpm__states_free
#define layout_counts mdpm__layout_counts
#define layout_place mdpm__layout_place
#define check_values mdpm__check_values
#define check_max mdpm__check_max
#define put_head mdpm__put_head
#define put_name_tables mdpm__put_name_tables
#define head_crc mdpm__head_crc
#define write_all mdpm__write_all
#define tmp_beside mdpm__tmp_beside
#define tmp_commit mdpm__tmp_commit
#define in_place mdpm__in_place

#endif

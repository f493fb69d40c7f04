/* SPDX-License-Identifier: MIT */
/*
 * test_format.c -- the metric file writer against the reader, and the reader
 * against every way a file can be wrong (formats/mdpm-metric.md).  The
 * metrics here are built by hand, not compiled, so that the file format is
 * tested on its own.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mdpm/mdpm.h"
#include "mdpm/mdpm_format.h"
#include "metric/transport.h" /* lib/host: the compiler's own exact transportation simplex */

static uint64_t rng = 12345;
static double urand(void)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng >> 11) / 9007199254740992.0;
}

typedef struct fixture {
    mdpm_ctx *ctx;
    mdpm_metric mt;
    mdpm_model names;
    char *sn[5], *an[3];
    double d[10], D[105];
} fixture;

static char *state_names[5] = {"start", "left", "right", "goal", "trap"};
static char *action_names[3] = {"go", "stay", "back"};

/* 5 states x 3 actions with values in [0, 1.7] (rewards may push D past 1). */
static void make(fixture *f)
{
    memset(f, 0, sizeof *f);
    f->ctx = mdpm_ctx_new(NULL, NULL);
    f->mt.n_states = 5;
    f->mt.n_actions = 3;
    for (int i = 0; i < 10; i++)
        f->d[i] = i == 3 ? 0.0 : urand();
    for (int i = 0; i < 105; i++)
        f->D[i] = i % 17 == 0 ? 0.0 : 1.7 * urand();
    f->mt.d = f->d;
    f->mt.D = f->D;
    f->mt.gamma = 0.9;
    f->mt.ground_weight = 0.1;
    f->mt.reward_weight = 0.0;
    f->mt.tol = 1e-6;
    f->mt.ground = MDPM_GROUND_HOPS;
    f->mt.iterations = 42;
    f->mt.last_change = 1e-8;
    f->mt.bound = 9e-8;
    f->mt.bound_valid = 1;
    f->mt.converged = 1;
    f->mt.model_hash = 0x0123456789abcdefull;
    f->names.n_states = 5;
    f->names.n_actions = 3;
    f->names.state_names = state_names;
    f->names.action_names = action_names;
}

static void encode(fixture *f, int prec, int with_names, uint8_t **buf, size_t *len)
{
    assert_int_equal(mdpm_metric_encode(f->ctx, &f->mt, with_names ? &f->names : NULL, prec, buf, len), 0);
}

static uint32_t rd32(const uint8_t *p) { return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24; }
static void wr32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> 8 * i);
}
static void wr64d(uint8_t *p, double d)
{
    uint64_t u;
    memcpy(&u, &d, 8);
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(u >> 8 * i);
}

/* Recompute the checksum after a deliberate edit, so that the check under
 * test (not the CRC) is what fails. */
static void fix_crc(uint8_t *p, size_t len)
{
    uint32_t c = mdpm_crc32(0, p, 28);
    c = mdpm_crc32(c, p + 32, len - 32);
    wr32(p + 28, c);
}

static void test_crc_check_value(void **state)
{
    (void)state;
    assert_int_equal(mdpm_crc32(0, "123456789", 9), 0xCBF43926u);
    /* chaining equals one pass */
    assert_int_equal(mdpm_crc32(mdpm_crc32(0, "1234", 4), "56789", 5), 0xCBF43926u);
    assert_int_equal(mdpm_crc32(0, "", 0), 0u);
}

static void roundtrip(int prec)
{
    fixture f;
    make(&f);
    uint8_t *buf;
    size_t len;
    encode(&f, prec, 1, &buf, &len);
    assert_int_equal(len % 8, 0);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, buf, len), 0);
    assert_int_equal(v.n_states, 5);
    assert_int_equal(v.n_actions, 3);
    assert_int_equal(v.n_pairs, 15);
    assert_int_equal(v.precision, (uint32_t)prec);
    assert_int_equal(v.iterations, 42);
    assert_int_equal(v.flags, MDPM_FLAG_HAS_NAMES | MDPM_FLAG_BOUND_VALID | MDPM_FLAG_CONVERGED);
    assert_true(mdpm_rt_param_bits(&v, MDPM_OFF_MODEL_HASH) == 0x0123456789abcdefull);
    uint64_t gb = mdpm_rt_param_bits(&v, MDPM_OFF_GAMMA);
    double g;
    memcpy(&g, &gb, 8);
    assert_true(g == 0.9);
    /* Worst-case error from the spec: f32 2^-24 v; u16/u8 scale/2; plus the
     * binary32 multiply in the decoder (2^-24 of the decoded value). */
    double qmax = prec == MDPM_PREC_U16 ? 65535 : 255;
    double maxD = 0, maxd = 0;
    for (int i = 0; i < 105; i++)
        maxD = fmax(maxD, f.D[i]);
    for (int i = 0; i < 10; i++)
        maxd = fmax(maxd, f.d[i]);
    for (uint32_t i = 0; i < 15; i++)
        for (uint32_t j = 0; j < 15; j++) {
            double want = i == j ? 0 : f.D[mdpm_tri_index(15, i < j ? i : j, i < j ? j : i)];
            double got = mdpm_rt_pair_dist(&v, i, j);
            double tol = prec == MDPM_PREC_F32 ? ldexp(want, -24)
                                               : maxD / qmax / 2 * (1 + 1e-6) + ldexp(got, -24);
            if (fabs(got - want) > tol)
                fail_msg("prec %d pair (%u,%u): %.9g vs %.9g (tol %.3g)", prec, i, j, got, want, tol);
            if (i == j)
                assert_true(got == 0.0f);
        }
    for (uint32_t x = 0; x < 5; x++)
        for (uint32_t y = 0; y < 5; y++) {
            double want = x == y ? 0 : f.d[mdpm_tri_index(5, x < y ? x : y, x < y ? y : x)];
            double got = mdpm_rt_state_dist(&v, x, y);
            double tol = prec == MDPM_PREC_F32 ? ldexp(want, -24)
                                               : maxd / qmax / 2 * (1 + 1e-6) + ldexp(got, -24);
            assert_true(fabs(got - want) <= tol);
        }
    for (uint32_t x = 0; x < 5; x++)
        assert_string_equal(mdpm_rt_state_name(&v, x), state_names[x]);
    for (uint32_t a = 0; a < 3; a++)
        assert_string_equal(mdpm_rt_action_name(&v, a), action_names[a]);
    assert_null(mdpm_rt_state_name(&v, 5));
    assert_null(mdpm_rt_action_name(&v, 3));
    mdpm_buffer_free(f.ctx, buf, len);
    mdpm_ctx_free(f.ctx);
}

static void test_roundtrip_f32(void **s) { (void)s; roundtrip(MDPM_PREC_F32); }
static void test_roundtrip_u16(void **s) { (void)s; roundtrip(MDPM_PREC_U16); }
static void test_roundtrip_u8(void **s) { (void)s; roundtrip(MDPM_PREC_U8); }

static void test_no_names_and_tiny(void **state)
{
    (void)state;
    fixture f;
    make(&f);
    uint8_t *buf;
    size_t len;
    encode(&f, MDPM_PREC_U16, 0, &buf, &len);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, buf, len), 0);
    assert_null(mdpm_rt_state_name(&v, 0));
    assert_int_equal(v.flags & MDPM_FLAG_HAS_NAMES, 0);
    mdpm_buffer_free(f.ctx, buf, len);
    /* one state, one action: both triangles are empty */
    f.mt.n_states = 1;
    f.mt.n_actions = 1;
    encode(&f, MDPM_PREC_F32, 0, &buf, &len);
    assert_int_equal(len, MDPM_HEADER_BYTES_V1);
    assert_int_equal(mdpm_rt_open(&v, buf, len), 0);
    assert_true(mdpm_rt_pair_dist(&v, 0, 0) == 0.0f);
    mdpm_buffer_free(f.ctx, buf, len);
    mdpm_ctx_free(f.ctx);
}

static void test_every_byte_corruption(void **state)
{
    (void)state;
    fixture f;
    make(&f);
    for (int prec = MDPM_PREC_F32; prec <= MDPM_PREC_U8; prec++) {
        uint8_t *buf;
        size_t len;
        encode(&f, prec, 1, &buf, &len);
        uint8_t *copy = malloc(len);
        static const uint8_t xors[] = {0x01, 0x02, 0x04, 0x08, 0x10, 0x20, 0x40, 0x80, 0xFF, 0x5A};
        mdpm_rt_metric v;
        for (size_t i = 0; i < len; i++)
            for (size_t k = 0; k < sizeof xors; k++) {
                memcpy(copy, buf, len);
                copy[i] ^= xors[k];
                int rc = mdpm_rt_open(&v, copy, len);
                if (rc == 0)
                    fail_msg("precision %d: byte %zu ^ 0x%02x accepted", prec, i, xors[k]);
            }
        for (size_t cut = 0; cut < len; cut++) {
            int rc = mdpm_rt_open(&v, buf, cut);
            if (rc == 0)
                fail_msg("precision %d: truncation to %zu bytes accepted", prec, cut);
        }
        memcpy(copy, buf, len);
        free(copy);
        uint8_t *longer = calloc(len + 1, 1);
        memcpy(longer, buf, len);
        assert_int_equal(mdpm_rt_open(&v, longer, len + 1), MDPM_ERR_SIZE);
        free(longer);
        mdpm_buffer_free(f.ctx, buf, len);
    }
    mdpm_ctx_free(f.ctx);
}

/* Each evil file: edit, optionally fix the CRC, expect one specific error. */
typedef void (*edit_fn)(uint8_t *p, size_t len);
static void e_magic(uint8_t *p, size_t l) { (void)l; p[1] = 'X'; }
static void e_major(uint8_t *p, size_t l) { (void)l; p[8] = 2; }
static void e_minor(uint8_t *p, size_t l) { (void)l; p[10] = 7; }
static void e_endian(uint8_t *p, size_t l) { (void)l; wr32(p + 16, 0x04030201u); }
static void e_float(uint8_t *p, size_t l) { (void)l; wr32(p + 20, 0x0040B943u); }
static void e_longer(uint8_t *p, size_t l) { wr32(p + 24, (uint32_t)l + 8); }
static void e_hdr(uint8_t *p, size_t l) { (void)l; wr32(p + 12, 100); }
static void e_overflow(uint8_t *p, size_t l) { (void)l; wr32(p + 32, 0x10000); wr32(p + 36, 0x10000); }
static void e_overflow2(uint8_t *p, size_t l) { (void)l; wr32(p + 32, 70000); wr32(p + 36, 1); }
static void e_zero_states(uint8_t *p, size_t l) { (void)l; wr32(p + 32, 0); }
static void e_precision(uint8_t *p, size_t l) { (void)l; wr32(p + 40, 9); }
static void e_flags(uint8_t *p, size_t l) { (void)l; wr32(p + 44, rd32(p + 44) | 0x80); }
static void e_ground(uint8_t *p, size_t l) { (void)l; wr32(p + 48, 3); }
static void e_gamma(uint8_t *p, size_t l) { (void)l; wr64d(p + 64, 1.5); }
static void e_gamma_nan(uint8_t *p, size_t l) { (void)l; wr64d(p + 64, NAN); }
static void e_tol_neg(uint8_t *p, size_t l) { (void)l; wr64d(p + 88, -1e-6); }
static void e_reserved(uint8_t *p, size_t l) { (void)l; p[121] = 1; }
static void e_kind(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16, 7); }
static void e_align(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16 + 8, rd32(p + 128 + 16 + 8) + 4); }
static void e_past_end(uint8_t *p, size_t l) { wr32(p + 128 + 16 + 8, (uint32_t)l + 64); }
static void e_in_header(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16 + 8, 64); }
static void e_overlap(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 48 + 8, rd32(p + 128 + 32 + 8)); }
static void e_length(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16 + 12, rd32(p + 128 + 16 + 12) - 4); }
static void e_nan(uint8_t *p, size_t l) { (void)l; wr32(p + rd32(p + 128 + 16 + 8) + 8, 0x7FC00000u); }
static void e_inf(uint8_t *p, size_t l) { (void)l; wr32(p + rd32(p + 128 + 8), 0x7F800000u); }
static void e_negative(uint8_t *p, size_t l) { (void)l; wr32(p + rd32(p + 128 + 16 + 8), 0xBF800000u); }
static void e_unterminated(uint8_t *p, size_t l)
{
    (void)l;
    uint32_t off = rd32(p + 128 + 48 + 8), len = rd32(p + 128 + 48 + 12);
    p[off + len - 1] = 'x';
}
static void e_empty_name(uint8_t *p, size_t l)
{
    (void)l;
    uint32_t off = rd32(p + 128 + 32 + 8);
    p[off] = 0; /* "start" -> "" "tart": an empty name and one too many */
}
static void e_names_flag(uint8_t *p, size_t l) { (void)l; wr32(p + 44, rd32(p + 44) & ~1u); }
static void e_name_esc(uint8_t *p, size_t l)
{
    (void)l;
    p[rd32(p + 128 + 32 + 8) + 1] = 0x1b; /* "start" -> "s\x1bart" */
}
static void e_name_del(uint8_t *p, size_t l)
{
    (void)l;
    p[rd32(p + 128 + 3 * 16 + 8)] = 0x7f; /* the first action name "go" -> "\x7fo" */
}

static void test_evil_files(void **state)
{
    (void)state;
    static const struct {
        const char *what;
        edit_fn edit;
        int fix;
        int want;
    } cases[] = {
        {"wrong magic", e_magic, 0, MDPM_ERR_MAGIC},
        {"newer major version", e_major, 0, MDPM_ERR_VERSION},
        {"newer minor version is accepted", e_minor, 1, MDPM_OK},
        {"byte-swapped endian tag", e_endian, 1, MDPM_ERR_ENDIAN},
        {"byte-swapped float tag", e_float, 1, MDPM_ERR_FLOAT},
        {"claims more bytes than given", e_longer, 1, MDPM_ERR_TRUNCATED},
        {"header too small", e_hdr, 1, MDPM_ERR_HEADER},
        {"n*m overflows 32 bits", e_overflow, 1, MDPM_ERR_OVERFLOW},
        {"pair triangle bytes overflow", e_overflow2, 1, MDPM_ERR_OVERFLOW},
        {"zero states", e_zero_states, 1, MDPM_ERR_HEADER},
        {"unknown precision", e_precision, 1, MDPM_ERR_HEADER},
        {"unknown flag", e_flags, 1, MDPM_ERR_HEADER},
        {"unknown ground kind", e_ground, 1, MDPM_ERR_HEADER},
        {"gamma above 1", e_gamma, 1, MDPM_ERR_HEADER},
        {"gamma NaN", e_gamma_nan, 1, MDPM_ERR_HEADER},
        {"negative tolerance", e_tol_neg, 1, MDPM_ERR_HEADER},
        {"reserved bytes set", e_reserved, 1, MDPM_ERR_HEADER},
        {"wrong section kind", e_kind, 1, MDPM_ERR_HEADER},
        {"misaligned section", e_align, 1, MDPM_ERR_ALIGN},
        {"section past the end", e_past_end, 1, MDPM_ERR_OFFSET},
        {"section inside the header", e_in_header, 1, MDPM_ERR_OFFSET},
        {"overlapping sections", e_overlap, 1, MDPM_ERR_OVERLAP},
        {"section length off", e_length, 1, MDPM_ERR_SIZE},
        {"NaN distance", e_nan, 1, MDPM_ERR_VALUE},
        {"infinite distance", e_inf, 1, MDPM_ERR_VALUE},
        {"negative distance", e_negative, 1, MDPM_ERR_VALUE},
        {"name without terminator", e_unterminated, 1, MDPM_ERR_NAMES},
        {"empty name", e_empty_name, 1, MDPM_ERR_NAMES},
        {"names present but flag clear", e_names_flag, 1, MDPM_ERR_NAMES},
        {"ESC in a state name", e_name_esc, 1, MDPM_ERR_NAME_TEXT},
        {"DEL in an action name", e_name_del, 1, MDPM_ERR_NAME_TEXT},
        {"CRC mismatch", e_minor, 0, MDPM_ERR_CRC},
    };
    fixture f;
    make(&f);
    uint8_t *buf;
    size_t len;
    encode(&f, MDPM_PREC_F32, 1, &buf, &len);
    uint8_t *copy = malloc(len);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        memcpy(copy, buf, len);
        cases[i].edit(copy, len);
        if (cases[i].fix)
            fix_crc(copy, len);
        mdpm_rt_metric v;
        int rc = mdpm_rt_open(&v, copy, len);
        if (rc != cases[i].want)
            fail_msg("%s: got %d (%s), want %d (%s)", cases[i].what, rc, mdpm_strerror(rc),
                     cases[i].want, mdpm_strerror(cases[i].want));
    }
    free(copy);
    mdpm_buffer_free(f.ctx, buf, len);
    mdpm_ctx_free(f.ctx);
}

/* ------------------------------------------------ hostile bytes in the text readers */

/* The last diagnostic is printable one-line UTF-8: no byte < 0x20, no 0x7f,
 * nothing ill-formed (mdpm_text_check accepts exactly that). */
static void assert_clean_diag(const mdpm_ctx *ctx, const char *what, int byte)
{
    const mdpm_diag *d = mdpm_last_diag(ctx);
    size_t n = strlen(d->message), f = strlen(d->file);
    if (!n || mdpm_text_check(d->message, n) != n || mdpm_text_check(d->file, f) != f)
        fail_msg("%s with byte 0x%02x: diagnostic not clean text", what, byte);
}

static void expect_name_refused(const mdpm_ctx *ctx, int rc, const char *what, int byte)
{
    const char *msg = mdpm_last_diag(ctx)->message;
    char want[64];
    snprintf(want, sizeof want, "%s 0x%02x in a name",
             byte < 0x20 || byte == 0x7f ? "control character" : "invalid UTF-8 byte", byte);
    if (rc != MDPM_ERR_PARSE || !strstr(msg, want))
        fail_msg("%s with byte 0x%02x: got %d '%s', want '%s'", what, byte, rc, msg, want);
}

static int hostile(int b) { return b < 0x20 || b == 0x7f || b >= 0x80; }
/* Bytes the readers take as field separators (not part of any name). */
static int model_ws(int b) { return b >= 0x09 && b <= 0x0d; }
static int demo_ws(int b) { return b == '\t' || b == '\n' || b == '\r'; }

static void test_text_readers_hostile_bytes(void **state)
{
    (void)state;
    fixture f;
    make(&f);
    mdpm_ctx *ctx = f.ctx;
    uint8_t *buf;
    size_t len;
    encode(&f, MDPM_PREC_F32, 1, &buf, &len);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open(&v, buf, len), 0);
    mdpm_rt_demo d;
    assert_int_equal(mdpm_demo_alloc(ctx, &v, &d), 0);
    mdpm_model *gm = NULL;
    const char *gtext = "states: a b\nactions: x\nT: x identity\n";
    assert_int_equal(mdpm_model_parse(ctx, gtext, strlen(gtext), "g.mdp", NULL, &gm), 0);
    double d0[4];
    mdpm_parse_opts po;
    mdpm_parse_opts_default(&po);
    po.ignore_observations = 1;

    for (int b = 0; b < 256; b++) {
        if (!hostile(b))
            continue;
        char t[256];
        int rc, n;
        mdpm_model *m = NULL;
        /* model: in a declared name, a referenced name, a number, a keyword,
         * an observation name */
        static const char *const model_fmt[] = {
            "states: a%cb c\nactions: x\nT: x identity\n",
            "states: ab c\nactions: x\nT: x : a%cb : c 1\n",
            "states: 2\nactions: 1\nT: 0 : 0 : 1 1%c\n",
            "states: 2\nactions: 1\nT%c: 0 identity\n",
            "states: 2\nactions: 1\nobservations: o%cp q\n",
        };
        for (size_t k = 0; k < sizeof model_fmt / sizeof model_fmt[0]; k++) {
            n = snprintf(t, sizeof t, model_fmt[k], b ? b : '?');
            if (!b) /* snprintf stops at NUL: put it in by hand */
                *strchr(t, '?') = 0;
            rc = mdpm_model_parse(ctx, t, (size_t)n, "t.mdp", &po, &m);
            mdpm_model_free(ctx, m);
            m = NULL;
            if (model_ws(b) && (k == 0 || k == 2 || k == 3))
                continue; /* a separator: these lines are then valid */
            if (!rc)
                fail_msg("model line %zu with byte 0x%02x accepted", k, b);
            assert_clean_diag(ctx, "model", b);
            if ((k == 0 || k == 1 || k == 4) && b && !model_ws(b))
                expect_name_refused(ctx, rc, "model name", b);
        }
        /* ground: a state name, a distance */
        n = snprintf(t, sizeof t, "a%cb b 0.5\n", b ? b : '?');
        if (!b)
            t[1] = 0;
        rc = mdpm_ground_parse(ctx, t, (size_t)n, "g.tsv", gm, d0);
        assert_int_not_equal(rc, 0);
        assert_clean_diag(ctx, "ground", b);
        if (b && !model_ws(b) && b != ' ')
            expect_name_refused(ctx, rc, "ground name", b);
        n = snprintf(t, sizeof t, "a b 0.5%c\n", b ? b : '?');
        if (!b)
            t[7] = 0;
        rc = mdpm_ground_parse(ctx, t, (size_t)n, "g.tsv", gm, d0);
        if (!model_ws(b))
            assert_int_not_equal(rc, 0);
        if (rc)
            assert_clean_diag(ctx, "ground number", b);
        /* demonstration: a state name, an action name, an index */
        static const char *const demo_fmt[] = {"st%cart go\n", "start g%co\n", "1%c 0\n"};
        for (size_t k = 0; k < 3; k++) {
            n = snprintf(t, sizeof t, demo_fmt[k], b ? b : '?');
            if (!b)
                *strchr(t, '?') = 0;
            mdpm_rt_demo_init(&d, d.samples, d.capacity);
            rc = mdpm_demo_parse(ctx, t, (size_t)n, "d.demo", &v, &d);
            if (demo_ws(b))
                continue; /* splits the line: another error, or none */
            assert_int_not_equal(rc, 0);
            assert_clean_diag(ctx, "demo", b);
            if (!demo_ws(b))
                expect_name_refused(ctx, rc, "demo field", b);
        }
    }

    /* A metric file where a text file is expected names itself. */
    mdpm_model *m = NULL;
    assert_int_equal(mdpm_model_parse(ctx, (const char *)buf, len, "x.mdpm", NULL, &m),
                     MDPM_ERR_PARSE);
    assert_string_equal(mdpm_last_diag(ctx)->message, "x.mdpm is an mdpm metric file, not a model");
    assert_int_equal(mdpm_ground_parse(ctx, (const char *)buf, len, "x.mdpm", gm, d0),
                     MDPM_ERR_PARSE);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "is an mdpm metric file, not a ground"));
    assert_int_equal(mdpm_demo_parse(ctx, (const char *)buf, len, "x.mdpm", &v, &d),
                     MDPM_ERR_PARSE);
    assert_non_null(strstr(mdpm_last_diag(ctx)->message, "is an mdpm metric file, not a demo"));

    /* Unknown names suggest the nearest known one (ground: names a, b). */
    assert_int_equal(mdpm_ground_parse(ctx, "c b 0.5\n", 8, "g.tsv", gm, d0), MDPM_ERR_PARSE);
    assert_string_equal(mdpm_last_diag(ctx)->message, "unknown state 'c'; did you mean 'a'?");
    const char *demo = "start go\nstrat go\n";
    assert_int_equal(mdpm_demo_parse(ctx, demo, strlen(demo), "d.demo", &v, &d), MDPM_ERR_PARSE);
    assert_string_equal(mdpm_last_diag(ctx)->message, "unknown state 'strat'; did you mean 'start'?");
    demo = "left sty\n";
    assert_int_equal(mdpm_demo_parse(ctx, demo, strlen(demo), "d.demo", &v, &d), MDPM_ERR_PARSE);
    assert_string_equal(mdpm_last_diag(ctx)->message, "unknown action 'sty'; did you mean 'stay'?");
    demo = "left xyzzy\n";
    assert_int_equal(mdpm_demo_parse(ctx, demo, strlen(demo), "d.demo", &v, &d), MDPM_ERR_PARSE);
    assert_string_equal(mdpm_last_diag(ctx)->message, "unknown action 'xyzzy'");

    mdpm_model_free(ctx, gm);
    mdpm_demo_release(ctx, &d);
    mdpm_buffer_free(ctx, buf, len);
    assert_int_equal(mdpm_ctx_mem_used(ctx), 0);
    mdpm_ctx_free(ctx);
}

static void test_strerror(void **state)
{
    (void)state;
    for (int e = 0; e >= MDPM_ERR_NO_LEARNER; e--) {
        assert_non_null(mdpm_strerror(e));
        assert_string_not_equal(mdpm_strerror(e), "unknown error");
    }
    assert_string_equal(mdpm_strerror(-999), "unknown error");
}

/* ------------------------------------------------------------ states store */

typedef struct states_case {
    const char *what;
    int kind; /* 0 random, 1 clusters, 2 grid */
    uint32_t n, m;
    double lo, hi, gamma, cr;
    int user_ground;
} states_case;

static mdpm_model *states_model(mdpm_ctx *ctx, const states_case *c)
{
    mdpm_model *md = NULL;
    int rc = c->kind == 0   ? mdpm_gen_random(ctx, c->n, c->m, c->lo, c->hi, 7, &md)
             : c->kind == 1 ? mdpm_gen_clusters(ctx, 0.3, &md)
                            : mdpm_gen_grid(ctx, c->n, c->m, 0.2, &md);
    assert_int_equal(rc, 0);
    /* rewards for the c_r > 0 cases: a deterministic pattern */
    for (uint32_t p = 0; p < md->n_states * md->n_actions; p++)
        md->r[p] = (double)((p * 7919u) % 13u) / 4.0 - 1.0;
    return md;
}

/* A symmetric user ground in [0,1] that is not on any 1/H grid. */
static double *user_ground(uint32_t n)
{
    double *g = calloc((size_t)n * n, sizeof *g);
    for (uint32_t x = 0; x < n; x++)
        for (uint32_t y = x + 1; y < n; y++)
            g[x * n + y] = g[y * n + x] = 0.05 + 0.95 * urand();
    return g;
}

static double rd64d(const uint8_t *p)
{
    uint64_t u = 0;
    for (int i = 7; i >= 0; i--)
        u = u << 8 | p[i];
    double d;
    memcpy(&d, &u, 8);
    return d;
}

static const uint8_t *states_params(const uint8_t *buf) { return buf + rd32(buf + 128 + 4 * 16 + 8); }

/* Every D entry the runtime derives from a states-store file against the
 * compiler's D: within the bound the file states, at every precision; the
 * f32 bound itself small.  Classification from the states store against
 * the pairs store at f32: the same action wherever the pairs store's top
 * two probabilities differ by more than 1e-3, every probability within the
 * factor exp(2 e / sigma) that a D error e allows. */
static void test_states_vs_compiler(void **state)
{
    (void)state;
    static const states_case cases[] = {
        {"random 14x3", 0, 14, 3, 0.2, 0.4, 0.9, 0, 0},
        {"random 20x4 sparse, rewards", 0, 20, 4, 0.1, 0.1, 0.8, 0.1, 0},
        {"grid 4x4 slip", 2, 4, 4, 0, 0, 0.9, 0, 0},
        {"clusters, user ground", 1, 0, 0, 0, 0, 0.7, 0.05, 1},
        {"random 10x2 dense, gamma 0", 0, 10, 2, 0.9, 0.9, 0.0, 0, 0},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
        mdpm_model *md = states_model(ctx, &cases[c]);
        uint32_t n = md->n_states, na = md->n_actions, N = n * na;
        double *g = cases[c].user_ground ? user_ground(n) : NULL;
        mdpm_compile_opts o;
        mdpm_compile_opts_default(&o);
        o.gamma = cases[c].gamma;
        o.reward_weight = cases[c].cr;
        o.ground_weight = (1 - o.gamma) * (1 - cases[c].cr);
        o.threads = 1;
        if (g) {
            o.ground = MDPM_GROUND_FILE;
            o.ground_matrix = g;
        }
        mdpm_metric *mt = NULL;
        assert_int_equal(mdpm_compile(ctx, md, &o, &mt), 0);
        mdpm_rt_metric pv;
        uint8_t *pbuf;
        size_t plen;
        assert_int_equal(mdpm_metric_encode(ctx, mt, md, MDPM_PREC_F32, &pbuf, &plen), 0);
        assert_int_equal(mdpm_rt_open(&pv, pbuf, plen), 0);
        for (int prec = MDPM_PREC_F32; prec <= MDPM_PREC_U8; prec++) {
            mdpm_encode_opts eo;
            mdpm_encode_opts_default(&eo);
            eo.precision = prec;
            eo.store = MDPM_STORE_STATES;
            eo.names = md;
            eo.model = md;
            eo.ground_matrix = g;
            uint8_t *buf;
            size_t len;
            assert_int_equal(mdpm_metric_encode_opts(ctx, mt, &eo, &buf, &len), 0);
            mdpm_rt_metric v;
            assert_int_equal(mdpm_rt_open(&v, buf, len), MDPM_ERR_STORE);
            size_t wl = MDPM_RT_STATES_WORKSPACE(n);
            void *work = malloc(wl);
            assert_int_equal(mdpm_rt_open_states(&v, buf, len, work, wl), 0);
            double bound = rd64d(states_params(buf) + 48), worst = 0;
            if (prec == MDPM_PREC_F32 && !(bound < 1e-6))
                fail_msg("%s: f32 bound %g", cases[c].what, bound);
            for (uint32_t i = 0; i < N; i++)
                for (uint32_t j = 0; j < N; j++) {
                    double want = mdpm_metric_pair(mt, i, j), got = mdpm_rt_pair_dist(&v, i, j);
                    worst = fmax(worst, fabs(got - want));
                    if (!(fabs(got - want) <= bound + 1e-9))
                        fail_msg("%s prec %d: D(%u,%u) = %.12g, compiled %.12g, bound %g", cases[c].what,
                                 prec, i, j, got, want, bound);
                }
            /* d* reads back as stored */
            for (uint32_t x = 0; x < n; x++)
                assert_true(fabs(mdpm_rt_state_dist(&v, x, (x + 1) % n) - mdpm_metric_state(mt, x, (x + 1) % n)) <=
                            (prec == MDPM_PREC_F32 ? 1e-6 : v.state_scale));
            if (prec == MDPM_PREC_F32) {
                /* classification from both stores, 20 samples, sigma 0.1 */
                mdpm_rt_sample st[32], sp[32];
                mdpm_rt_demo ds, dp;
                mdpm_rt_demo_init(&ds, st, 32);
                mdpm_rt_demo_init(&dp, sp, 32);
                for (int k = 0; k < 20; k++) {
                    uint32_t x = (uint32_t)(urand() * n), a = (uint32_t)(urand() * na);
                    assert_int_equal(mdpm_rt_demo_add(&ds, &v, x, a), 0);
                    assert_int_equal(mdpm_rt_demo_add(&dp, &pv, x, a), 0);
                }
                const double sigma = 0.1, slack = exp(2 * (bound + 1e-7) / sigma) - 1;
                mdpm_real nh[16], ps[16], pp[16];
                for (uint32_t x = 0; x < n; x++) {
                    int as = mdpm_rt_classify(&v, &ds, sigma, 1e-3, x, nh, ps);
                    int ap = mdpm_rt_classify(&pv, &dp, sigma, 1e-3, x, nh, pp);
                    double top = 0, second = 0;
                    for (uint32_t a = 0; a < na; a++) {
                        if (pp[a] > top) {
                            second = top;
                            top = pp[a];
                        } else if (pp[a] > second) {
                            second = pp[a];
                        }
                        if (!(fabs(ps[a] - pp[a]) <= slack * pp[a] + 1e-12))
                            fail_msg("%s: state %u action %u: pi %.9g vs %.9g", cases[c].what, x, a, ps[a], pp[a]);
                    }
                    if (top - second > 1e-3 && as != ap)
                        fail_msg("%s: state %u: action %d from states, %d from pairs", cases[c].what, x, as, ap);
                }
            }
            (void)worst;
            free(work);
            mdpm_buffer_free(ctx, buf, len);
        }
        mdpm_buffer_free(ctx, pbuf, plen);
        mdpm_metric_free(ctx, mt);
        mdpm_model_free(ctx, md);
        free(g);
        mdpm_ctx_free(ctx);
    }
}

/* Little-endian unsigned of w bytes. */
static uint32_t rdw(const uint8_t *p, uint32_t w)
{
    uint32_t v = 0;
    while (w--)
        v = v << 8 | p[w];
    return v;
}

static float rdf32(const uint8_t *p)
{
    uint32_t u = rd32(p);
    float f;
    memcpy(&f, &u, 4);
    return f;
}

/* The runtime's solver (lib/rt/states.c) against an independent exact
 * solver: every derived D entry of a states file, decoded here from the
 * file's own sections (rows, masses, d* codes, ground and reward codes),
 * with the transport term from the host's transportation simplex
 * (lib/host/transport.c, doubles, its own start and pivoting rules).  The
 * file's integer problem has one optimal value, so the two agree to the
 * double's rounding; one unit of the integer sum is far above that at
 * u16/u8, so a solver that stops early or pivots wrongly fails here. */
static void test_states_solver_exact(void **state)
{
    (void)state;
    static const states_case cases[] = {
        {"random 30x4, 30 % branching", 0, 30, 4, 0.3, 0.3, 0.9, 0, 0},
        {"random 12x3 dense, rewards", 0, 12, 3, 1.0, 1.0, 0.8, 0.1, 0},
        {"random 60x5 sparse", 0, 60, 5, 0.05, 0.15, 0.9, 0, 0},
        {"grid 4x4 slip", 2, 4, 4, 0, 0, 0.9, 0, 0},
        {"clusters, user ground", 1, 0, 0, 0, 0, 0.7, 0.05, 1},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
        mdpm_model *md = states_model(ctx, &cases[c]);
        uint32_t n = md->n_states, na = md->n_actions, N = n * na;
        double *g = cases[c].user_ground ? user_ground(n) : NULL;
        mdpm_compile_opts o;
        mdpm_compile_opts_default(&o);
        o.gamma = cases[c].gamma;
        o.reward_weight = cases[c].cr;
        o.ground_weight = (1 - o.gamma) * (1 - cases[c].cr);
        o.threads = 1;
        if (g) {
            o.ground = MDPM_GROUND_FILE;
            o.ground_matrix = g;
        }
        mdpm_metric *mt = NULL;
        assert_int_equal(mdpm_compile(ctx, md, &o, &mt), 0);
        mdpm_tp tp;
        assert_int_equal(mdpm__tp_init(&tp, ctx, n, n), 0);
        for (int prec = MDPM_PREC_F32; prec <= MDPM_PREC_U8; prec++) {
            mdpm_encode_opts eo;
            mdpm_encode_opts_default(&eo);
            eo.precision = prec;
            eo.store = MDPM_STORE_STATES;
            eo.model = md;
            eo.ground_matrix = g;
            uint8_t *buf;
            size_t len;
            assert_int_equal(mdpm_metric_encode_opts(ctx, mt, &eo, &buf, &len), 0);
            mdpm_rt_metric v;
            size_t wl = MDPM_RT_STATES_WORKSPACE(n);
            void *work = malloc(wl);
            assert_int_equal(mdpm_rt_open_states(&v, buf, len, work, wl), 0);
            const uint8_t *q = states_params(buf);
            const uint8_t *gr = buf + rd32(buf + 128 + 16 * 5 + 8), *rw = buf + rd32(buf + 128 + 16 * 6 + 8);
            const uint8_t *rows = buf + rd32(buf + 128 + 16 * 7 + 8), *succ = buf + rd32(buf + 128 + 16 * 8 + 8);
            const uint8_t *mass = buf + rd32(buf + 128 + 16 * 9 + 8);
            uint32_t wo = q[MDPM_PAR_W_ROWS], wi = q[MDPM_PAR_W_INDEX], wm = q[MDPM_PAR_W_MASS];
            uint32_t wr = q[MDPM_PAR_W_REWARD], gb = q[MDPM_PAR_GROUND_BITS], pivots = 0;
            double kc = rdf32(q + MDPM_PAR_K_COEF), cmul = rdf32(q + MDPM_PAR_CODE_MUL);
            double gc = rdf32(q + MDPM_PAR_G_COEF), rc = rdf32(q + MDPM_PAR_R_COEF);
            for (uint32_t i = 0; i < N; i++)
                for (uint32_t j = 0; j < N; j++) {
                    if (i == j)
                        continue;
                    uint32_t x = i / na, y = j / na;
                    double want = 0;
                    if (x != y) {
                        uint32_t k = x < y ? mdpm_tri_index(n, x, y) : mdpm_tri_index(n, y, x), code = 1;
                        if (gb >= 8)
                            code = rdw(gr + k * (gb / 8), gb / 8);
                        else if (gb)
                            code = (gr[k * gb / 8] >> (k * gb % 8)) & ((1u << gb) - 1);
                        want = gc * code;
                    }
                    if (wr) {
                        uint32_t ri = rdw(rw + i * wr, wr), rj = rdw(rw + j * wr, wr);
                        want += rc * (ri > rj ? ri - rj : rj - ri);
                    }
                    uint32_t a0 = rdw(rows + i * wo, wo), k1 = rdw(rows + (i + 1) * wo, wo) - a0;
                    uint32_t b0 = rdw(rows + j * wo, wo), k2 = rdw(rows + (j + 1) * wo, wo) - b0;
                    double ma[64], mb[64], t = 0;
                    mdpm_tp_cell bas[128];
                    assert_true(k1 <= 64 && k2 <= 64);
                    for (uint32_t s = 0; s < k1; s++)
                        ma[s] = rdw(mass + (a0 + s) * wm, wm);
                    for (uint32_t s = 0; s < k2; s++)
                        mb[s] = rdw(mass + (b0 + s) * wm, wm);
                    for (uint32_t s = 0; s < k1; s++)
                        for (uint32_t u = 0; u < k2; u++) {
                            uint32_t sx = rdw(succ + (a0 + s) * wi, wi), sy = rdw(succ + (b0 + u) * wi, wi);
                            double cost = 0;
                            if (sx != sy) {
                                uint32_t k = sx < sy ? mdpm_tri_index(n, sx, sy) : mdpm_tri_index(n, sy, sx);
                                const uint8_t *sv = v.state_values;
                                cost = prec == MDPM_PREC_U8    ? sv[k]
                                       : prec == MDPM_PREC_U16 ? rdw(sv + 2 * k, 2)
                                                               : (double)(int32_t)((double)rdf32(sv + 4 * k) * cmul + 0.5);
                            }
                            tp.cost[s * k2 + u] = cost;
                        }
                    uint32_t piv = 0;
                    assert_int_equal(mdpm__tp_solve(&tp, k1, k2, ma, mb, bas, 0, &t, &piv), MDPM_OK);
                    pivots += piv;
                    want += kc * t;
                    double got = mdpm_rt_pair_dist(&v, i, j);
                    if (!(fabs(got - want) <= 1e-12 * want + 1e-300))
                        fail_msg("%s prec %d: D(%u,%u) = %.17g, exact %.17g (k_coef %g)", cases[c].what, prec, i,
                                 j, got, want, kc);
                }
            /* the host solver had work to do: not every problem trivial */
            if (cases[c].kind == 0)
                assert_true(pivots > 0);
            free(work);
            mdpm_buffer_free(ctx, buf, len);
        }
        mdpm__tp_fini(&tp);
        mdpm_metric_free(ctx, mt);
        mdpm_model_free(ctx, md);
        free(g);
        mdpm_ctx_free(ctx);
    }
}

/* Section of directory entry i (kinds 1..10). */
static uint8_t *sec(uint8_t *p, int i) { return p + rd32(p + 128 + 16 * i + 8); }
static void s_params_len(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16 * 4 + 12, 48); }
static void s_width(uint8_t *p, size_t l) { (void)l; sec(p, 4)[MDPM_PAR_W_INDEX] = 3; }
static void s_k_zero(uint8_t *p, size_t l) { (void)l; wr32(sec(p, 4), 0); }
static void s_k_big(uint8_t *p, size_t l) { (void)l; wr32(sec(p, 4), 17); }
static void s_kcoef_nan(uint8_t *p, size_t l) { (void)l; wr32(sec(p, 4) + MDPM_PAR_K_COEF, 0x7FC00000u); }
static void s_dstar_big(uint8_t *p, size_t l) { (void)l; wr32(sec(p, 4) + MDPM_PAR_CODE_MUL, 0x7E000000u); }
static void s_reserved(uint8_t *p, size_t l) { (void)l; sec(p, 4)[MDPM_PAR_RESERVED1 + 1] = 1; }
static void s_hdr(uint8_t *p, size_t l) { (void)l; wr32(p + 12, 192); }
static void s_kind(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16 * 7, 3); }
static void s_align(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16 * 8 + 8, rd32(p + 128 + 16 * 8 + 8) + 4); }
static void s_overlap(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16 * 9 + 8, rd32(p + 128 + 16 * 8 + 8)); }
static void s_past(uint8_t *p, size_t l) { wr32(p + 128 + 16 * 9 + 8, (uint32_t)l); }
static void s_rows_len(uint8_t *p, size_t l) { (void)l; wr32(p + 128 + 16 * 7 + 12, rd32(p + 128 + 16 * 7 + 12) - 1); }
/* grid 4x4: 64 pairs, 16 states: one-byte indices and row starts */
static void s_row_start(uint8_t *p, size_t l) { (void)l; sec(p, 7)[0] = 1; }
static void s_row_empty(uint8_t *p, size_t l) { (void)l; sec(p, 7)[2] = sec(p, 7)[1]; }
static void s_row_end(uint8_t *p, size_t l) { (void)l; sec(p, 7)[64] = (uint8_t)(sec(p, 7)[64] + 1); }
static void s_succ_range(uint8_t *p, size_t l) { (void)l; sec(p, 8)[sec(p, 7)[1] - 1] = 16; }
static void s_succ_dup(uint8_t *p, size_t l) { (void)l; sec(p, 8)[1] = sec(p, 8)[0]; }
static void s_mass_zero(uint8_t *p, size_t l) { (void)l; wr32(sec(p, 9), 0); }
static void s_mass_sum(uint8_t *p, size_t l) { (void)l; wr32(sec(p, 9), rd32(sec(p, 9)) + 1); }
static void s_ground(uint8_t *p, size_t l) { (void)l; sec(p, 5)[0] |= 0x0F; }

/* Damaged states-store files: each refused with its own error. */
static void test_states_evil(void **state)
{
    (void)state;
    static const struct {
        const char *what;
        edit_fn edit;
        int want;
    } cases[] = {
        {"params length", s_params_len, MDPM_ERR_SIZE},
        {"index width 3", s_width, MDPM_ERR_HEADER},
        {"max support 0", s_k_zero, MDPM_ERR_HEADER},
        {"max support > n", s_k_big, MDPM_ERR_HEADER},
        {"k_coef NaN", s_kcoef_nan, MDPM_ERR_HEADER},
        {"code_mul too large for the costs", s_dstar_big, MDPM_ERR_VALUE},
        {"params reserved byte", s_reserved, MDPM_ERR_HEADER},
        {"header without the long directory", s_hdr, MDPM_ERR_HEADER},
        {"wrong kind", s_kind, MDPM_ERR_HEADER},
        {"misaligned successors", s_align, MDPM_ERR_ALIGN},
        {"masses over successors", s_overlap, MDPM_ERR_OVERLAP},
        {"masses past the end", s_past, MDPM_ERR_OFFSET},
        {"row table length", s_rows_len, MDPM_ERR_SIZE},
        {"first row start", s_row_start, MDPM_ERR_ROWS},
        {"empty row", s_row_empty, MDPM_ERR_ROWS},
        {"last row start", s_row_end, MDPM_ERR_ROWS},
        {"successor out of range", s_succ_range, MDPM_ERR_SUCCESSOR},
        {"repeated successor", s_succ_dup, MDPM_ERR_SUCCESSOR},
        {"zero mass", s_mass_zero, MDPM_ERR_MASS},
        {"masses off by one", s_mass_sum, MDPM_ERR_MASS},
        {"ground code above its maximum", s_ground, MDPM_ERR_VALUE},
    };
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    states_case gc = {"grid", 2, 4, 4, 0, 0, 0.9, 0, 0};
    mdpm_model *md = states_model(ctx, &gc);
    mdpm_compile_opts o;
    mdpm_compile_opts_default(&o);
    o.threads = 1;
    mdpm_metric *mt = NULL;
    assert_int_equal(mdpm_compile(ctx, md, &o, &mt), 0);
    mdpm_encode_opts eo;
    mdpm_encode_opts_default(&eo);
    eo.precision = MDPM_PREC_F32; /* 4-byte masses */
    eo.store = MDPM_STORE_STATES;
    eo.model = md;
    uint8_t *buf;
    size_t len;
    assert_int_equal(mdpm_metric_encode_opts(ctx, mt, &eo, &buf, &len), 0);
    const uint8_t *par = states_params(buf);
    assert_int_equal(par[MDPM_PAR_W_ROWS], 1);
    assert_int_equal(par[MDPM_PAR_W_INDEX], 1);
    assert_int_equal(par[MDPM_PAR_W_MASS], 4);
    assert_int_equal(par[MDPM_PAR_GROUND_BITS], 4); /* hops up to 6 */
    size_t wl = MDPM_RT_STATES_WORKSPACE(16);
    uint64_t *work = malloc(wl + 8);
    uint8_t *copy = malloc(len);
    mdpm_rt_metric v;
    assert_int_equal(mdpm_rt_open_states(&v, buf, len, work, wl), 0);
    assert_int_equal(mdpm_rt_open_states(&v, buf, len, work, MDPM_RT_STATES_WORKSPACE(rd32(par)) - 1),
                     MDPM_ERR_NOMEM);
    assert_int_equal(mdpm_rt_open_states(&v, buf, len, (uint8_t *)work + 1, wl), MDPM_ERR_INVAL);
    assert_int_equal(mdpm_rt_open(&v, buf, len), MDPM_ERR_STORE);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        memcpy(copy, buf, len);
        cases[i].edit(copy, len);
        fix_crc(copy, len);
        int rc = mdpm_rt_open_states(&v, copy, len, work, wl);
        if (rc != cases[i].want)
            fail_msg("%s: got %d (%s), want %d (%s)", cases[i].what, rc, mdpm_strerror(rc), cases[i].want,
                     mdpm_strerror(cases[i].want));
    }
    /* every single-byte change is caught (the CRC, at least) */
    for (size_t i = 0; i < len; i += 7) {
        memcpy(copy, buf, len);
        copy[i] ^= 0x21;
        assert_int_not_equal(mdpm_rt_open_states(&v, copy, len, work, wl), 0);
    }
    free(copy);
    free(work);
    mdpm_buffer_free(ctx, buf, len);
    mdpm_metric_free(ctx, mt);
    mdpm_model_free(ctx, md);
    mdpm_ctx_free(ctx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc_check_value),   cmocka_unit_test(test_roundtrip_f32),
        cmocka_unit_test(test_roundtrip_u16),     cmocka_unit_test(test_roundtrip_u8),
        cmocka_unit_test(test_no_names_and_tiny), cmocka_unit_test(test_every_byte_corruption),
        cmocka_unit_test(test_evil_files),        cmocka_unit_test(test_strerror),
        cmocka_unit_test(test_text_readers_hostile_bytes),
        cmocka_unit_test(test_states_vs_compiler), cmocka_unit_test(test_states_solver_exact),
        cmocka_unit_test(test_states_evil),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

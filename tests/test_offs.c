/* SPDX-License-Identifier: MIT */
/*
 * test_offs.c -- the compiler's two-level per-LP offsets (lib/host/
 * offs.h): against a plain array of 64-bit prefix sums, for
 * random entry counts up to the bound given, at block boundaries, with
 * bounds that force every block size from 4096 LPs down to one.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include <cmocka.h>

#include "metric/offs.h"

static uint64_t rng_next(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

static void check(uint64_t most, size_t count, int mode, uint64_t seed)
{
    mdpm_ctx *ctx = mdpm_ctx_new(NULL, NULL);
    assert_non_null(ctx);
    mdpm_arena a;
    mdpm__arena_init(&a, ctx);
    offs o;
    assert_int_equal(offs_alloc(&o, &a, count, most), MDPM_OK);
    /* the block: the largest 2^sh <= 4096 whose last offset fits 16 bits */
    assert_true(o.sh <= 12);
    assert_true((((uint64_t)1 << o.sh) - 1) * most <= 0xFFFF);
    assert_true(o.sh == 12 || (((uint64_t)2 << o.sh) - 1) * most > 0xFFFF);
    uint64_t *ref = malloc(count * sizeof *ref), at = 0;
    assert_non_null(ref);
    for (size_t k = 0; k < count; k++) {
        ref[k] = at;
        offs_set(&o, k, at);
        /* mode 0: random in [0, most]; 1: always most (the worst block);
         * 2: mostly 0 with rare maxima */
        uint64_t r = rng_next(&seed);
        at += mode == 0 ? r % (most + 1) : mode == 1 ? most : (r % 97 == 0 ? most : 0);
    }
    for (size_t k = 0; k < count; k++)
        if (offs_at(&o, k) != ref[k])
            fail_msg("most %llu mode %d: offset %zu is %llu, want %llu", (unsigned long long)most, mode, k,
                     (unsigned long long)offs_at(&o, k), (unsigned long long)ref[k]);
    free(ref);
    mdpm__arena_release(&a);
    mdpm_ctx_free(ctx);
}

static void test_offs(void **state)
{
    (void)state;
    static const uint64_t most[] = {0, 1, 5, 7, 15, 16, 17, 255, 511, 4095, 65535, 65536, 1u << 20};
    for (size_t i = 0; i < sizeof most / sizeof most[0]; i++)
        for (int mode = 0; mode < 3; mode++)
            check(most[i], 3 * 4096 + 7, mode, 0x9E3779B97F4A7C15ull + i);
    check(5, 1, 1, 1); /* one offset: a model of one state pair */
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_offs)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}

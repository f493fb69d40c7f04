/* SPDX-License-Identifier: MIT */
/*
 * test_threads.c -- the default thread count's inputs (lib/host/ctx.c):
 * MDPM_THREADS parsed as a count in 1..256 or refused, the cgroup v2 CPU
 * quota read from a cgroup tree made here (the smallest ceil(quota/period)
 * of the process's cgroup and its parents), and mdpm__default_threads
 * taking MDPM_THREADS over the CPUs.  tests/cli_test.sh checks the same
 * through `mdpm compile` under taskset.
 */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "base/internal.h"
#include "mdpm_config.h"

static void test_env(void **state)
{
    (void)state;
    static const struct {
        const char *v;
        int rc;
        unsigned n;
    } cases[] = {
        {"1", 1, 1},     {"2", 1, 2},     {"256", 1, 256}, {"007", 1, 7}, {"0", -1, 0},
        {"257", -1, 0},  {"-1", -1, 0},   {"+2", -1, 0},   {" 2", -1, 0}, {"2 ", -1, 0},
        {"2x", -1, 0},   {"abc", -1, 0},  {"99999999999999999999", -1, 0}, {"1.5", -1, 0},
    };
    unsigned n;
    unsetenv("MDPM_THREADS");
    assert_int_equal(mdpm__threads_env(&n), 0);
    setenv("MDPM_THREADS", "", 1);
    assert_int_equal(mdpm__threads_env(&n), 0);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        setenv("MDPM_THREADS", cases[i].v, 1);
        n = 12345;
        int rc = mdpm__threads_env(&n);
        if (rc != cases[i].rc)
            fail_msg("MDPM_THREADS='%s': %d, want %d", cases[i].v, rc, cases[i].rc);
        if (rc == 1)
            assert_int_equal(n, cases[i].n);
    }
    unsetenv("MDPM_THREADS");
}

static void test_default(void **state)
{
    (void)state;
    unsetenv("MDPM_THREADS");
    unsigned cpus = mdpm__cpu_count();
    assert_true(cpus >= 1);
#if MDPM_HAVE_THREADS
    assert_int_equal(mdpm__default_threads(), cpus > 64 ? 64 : cpus);
    setenv("MDPM_THREADS", "3", 1);
    assert_int_equal(mdpm__default_threads(), 3); /* over the CPUs, whatever their number */
    setenv("MDPM_THREADS", "200", 1);
    assert_int_equal(mdpm__default_threads(), 200); /* a count asked for is not capped at 64 */
    setenv("MDPM_THREADS", "x", 1);
    assert_int_equal(mdpm__default_threads(), cpus > 64 ? 64 : cpus); /* ignored by the library */
#else
    assert_int_equal(mdpm__default_threads(), 1);
#endif
    unsetenv("MDPM_THREADS");
}

#if defined(__linux__)
static char root[64];

static void put(const char *rel, const char *text)
{
    char path[256];
    snprintf(path, sizeof path, "%s/%s", root, rel);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static unsigned quota(void)
{
    char self[128];
    snprintf(self, sizeof self, "%s/self", root);
    return mdpm__cgroup_cpus(self, root);
}

static void test_cgroup(void **state)
{
    (void)state;
    snprintf(root, sizeof root, "/tmp/mdpm-cg-XXXXXX");
    assert_non_null(mkdtemp(root));
    char dir[128];
    snprintf(dir, sizeof dir, "%s/a", root);
    assert_int_equal(mkdir(dir, 0700), 0);
    snprintf(dir, sizeof dir, "%s/a/b", root);
    assert_int_equal(mkdir(dir, 0700), 0);
    put("self", "12:cpu,cpuacct:/elsewhere\n0::/a/b\n");
    assert_int_equal(quota(), 0);                   /* no cpu.max anywhere */
    put("a/b/cpu.max", "max 100000\n");
    assert_int_equal(quota(), 0);                   /* unlimited */
    put("a/b/cpu.max", "150000 100000\n");
    assert_int_equal(quota(), 2);                   /* 1.5 CPUs: 2 threads */
    put("a/b/cpu.max", "200000 100000\n");
    assert_int_equal(quota(), 2);
    put("a/cpu.max", "50000 100000\n");
    assert_int_equal(quota(), 1);                   /* a parent's smaller quota */
    put("a/cpu.max", "800000 100000\n");
    assert_int_equal(quota(), 2);                   /* the child's */
    put("cpu.max", "100000 100000\n");
    assert_int_equal(quota(), 1);                   /* the root's */
    put("cpu.max", "garbage\n");
    put("a/b/cpu.max", "12x 100000\n");
    assert_int_equal(quota(), 8);                   /* malformed files are no limit */
    put("self", "0::/\n");
    assert_int_equal(quota(), 0);                   /* the root itself: garbage */
    put("cpu.max", "300000 100000\n");
    assert_int_equal(quota(), 3);
    const char *files[] = {"a/b/cpu.max", "a/cpu.max", "cpu.max", "self"};
    for (size_t i = 0; i < 4; i++) {
        char path[256];
        snprintf(path, sizeof path, "%s/%s", root, files[i]);
        unlink(path);
    }
    assert_int_equal(quota(), 0);                   /* no /proc/self/cgroup: the root, none */
    snprintf(dir, sizeof dir, "%s/a/b", root);
    rmdir(dir);
    snprintf(dir, sizeof dir, "%s/a", root);
    rmdir(dir);
    rmdir(root);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_env),
        cmocka_unit_test(test_default),
#if defined(__linux__)
        cmocka_unit_test(test_cgroup),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* SPDX-License-Identifier: MIT */
/*
 * fuzz_common.h -- shared plumbing of the fuzz harnesses (tests/fuzz/README.md).
 *
 * Every harness defines
 *
 *     static void fuzz_one(const uint8_t *data, size_t size);
 *
 * and includes this header after it has declared that function.  The same
 * source then builds two ways:
 *
 *   -DMDPM_LIBFUZZER   a libFuzzer target (LLVMFuzzerTestOneInput), built by
 *                      scripts/fuzz.sh with clang -fsanitize=fuzzer,...
 *   (default)          a corpus-replay program: every regular file named on
 *                      the command line, or found directly inside a directory
 *                      named there, is read into a buffer of exactly its size
 *                      and handed to fuzz_one(); that is what `meson test`
 *                      runs over tests/fuzz/corpus/<reader>/.
 *
 * Invariant violations call fuzz_fail(), which prints what broke and on which
 * input, then aborts: libFuzzer (and ASan) treat that as a crash and save the
 * input; the replay test fails.  CHECK() is not assert(): NDEBUG does not turn
 * it off.
 *
 * The counting allocator (fuzz_heap) is the context's allocator hook.  It
 * checks the hook's contract (the osize handed back on free/resize is the size
 * that was allocated), counts live blocks and bytes independently of the
 * context's own bookkeeping, and can be told to fail every allocation from
 * the k-th on (fail_at), so that harnesses can prove error paths free what
 * they took.
 */
#ifndef MDPM_FUZZ_COMMON_H
#define MDPM_FUZZ_COMMON_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L /* harnesses define it before their first include */
#endif
#include <dirent.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#if defined(__GNUC__)
#define FUZZ_UNUSED __attribute__((unused))
#else
#define FUZZ_UNUSED
#endif

/* The input being replayed, for messages (replay mode only). */
static const char *fuzz_current = "(libFuzzer input)";

#if defined(__GNUC__)
__attribute__((noreturn, format(printf, 4, 5)))
#endif
static void fuzz_fail(const char *file, int line, const char *cond, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "\n%s:%d: INVARIANT VIOLATED: %s\n  ", file, line, cond);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n  input: %s\n", fuzz_current);
    fflush(stderr);
    abort();
}

#define CHECK(cond, ...)                                                                         \
    do {                                                                                         \
        if (!(cond))                                                                             \
            fuzz_fail(__FILE__, __LINE__, #cond, __VA_ARGS__);                                   \
    } while (0)

/*
 * Seed files say what they expect by their name (replay mode only):
 * "ok-*" must be accepted, "errN-*" must fail with error code -N; other
 * names (files found by the fuzzer, reproducers) carry no expectation.
 */
FUZZ_UNUSED static void fuzz_expect(int rc)
{
    const char *base = strrchr(fuzz_current, '/');
    base = base ? base + 1 : fuzz_current;
    if (strncmp(base, "ok-", 3) == 0) {
        CHECK(rc == 0, "a seed named ok-* is refused with %d", rc);
    } else if (strncmp(base, "err", 3) == 0 && base[3] >= '1' && base[3] <= '9') {
        int want = -atoi(base + 3);
        CHECK(rc == want, "a seed named err%d-* gives %d", -want, rc);
    }
}

/* ------------------------------------------------------------- allocator */

typedef struct fuzz_heap {
    size_t live_bytes, live_blocks;
    unsigned long count;   /* allocations attempted so far (not frees) */
    unsigned long fail_at; /* fail every allocation with count >= fail_at; 0 = never */
    unsigned long failed;  /* allocations refused because of fail_at */
} fuzz_heap;

#define FUZZ_HDR 16u /* keeps malloc's 16-byte alignment */

FUZZ_UNUSED static void *fuzz_alloc(void *ud, void *ptr, size_t osize, size_t nsize)
{
    fuzz_heap *h = ud;
    if (nsize == 0) {
        if (!ptr)
            return NULL;
        size_t *hdr = (size_t *)((char *)ptr - FUZZ_HDR);
        CHECK(hdr[0] == osize, "free of a %zu-byte block with osize %zu", hdr[0], osize);
        CHECK(h->live_blocks > 0 && h->live_bytes >= osize, "free of more than is live");
        h->live_bytes -= osize;
        h->live_blocks--;
        free(hdr);
        return NULL;
    }
    h->count++;
    if (h->fail_at && h->count >= h->fail_at) {
        h->failed++;
        return NULL;
    }
    if (nsize > SIZE_MAX - FUZZ_HDR)
        return NULL;
    if (!ptr) {
        CHECK(osize == 0, "fresh allocation with osize %zu", osize);
        size_t *hdr = malloc(FUZZ_HDR + nsize);
        if (!hdr)
            return NULL;
        hdr[0] = nsize;
        h->live_bytes += nsize;
        h->live_blocks++;
        return (char *)hdr + FUZZ_HDR;
    }
    size_t *hdr = (size_t *)((char *)ptr - FUZZ_HDR);
    CHECK(hdr[0] == osize, "resize of a %zu-byte block with osize %zu", hdr[0], osize);
    size_t *n = realloc(hdr, FUZZ_HDR + nsize);
    if (!n)
        return NULL;
    n[0] = nsize;
    h->live_bytes = h->live_bytes - osize + nsize;
    return (char *)n + FUZZ_HDR;
}

/* ----------------------------------------------------- text diagnostics */

/* Is (line, col) a position inside `text` or just past the end of a line?
 * Lines are split at '\n'; columns are 1-based byte columns, and col may be
 * one past the last byte of its line (where something missing belongs). */
FUZZ_UNUSED static int fuzz_pos_ok(const uint8_t *text, size_t len, unsigned line, unsigned col)
{
    if (line < 1 || col < 1)
        return 0;
    size_t i = 0;
    for (unsigned l = 1; l < line; l++) {
        const uint8_t *nl = memchr(text + i, '\n', len - i);
        if (!nl)
            return 0;
        i = (size_t)(nl - text) + 1;
    }
    const uint8_t *nl = memchr(text + i, '\n', len - i);
    size_t linelen = (nl ? (size_t)(nl - text) : len) - i;
    return (size_t)col <= linelen + 1;
}

#ifdef MDPM_H
/*
 * A text reader failed with `rc`: the code is one the reader documents, the
 * message is set, and -- except for allocation failures, which may happen
 * before the first token -- the diagnostic names `file` and a position
 * inside the input (invariant I4 of docs/security.md).
 */
FUZZ_UNUSED static void fuzz_check_text_diag(const mdpm_ctx *ctx, int rc, const uint8_t *text, size_t len,
                                 const char *file)
{
    const mdpm_diag *dg = mdpm_last_diag(ctx);
    CHECK(rc == MDPM_ERR_PARSE || rc == MDPM_ERR_LIMIT || rc == MDPM_ERR_NOMEM,
          "unexpected error code %d (%s)", rc, mdpm_strerror(rc));
    CHECK(dg->message[0] != 0, "error %d without a message", rc);
    CHECK(memchr(dg->message, 0, sizeof dg->message) != NULL, "message not terminated");
    CHECK(mdpm_text_check(dg->message, strlen(dg->message)) == strlen(dg->message),
          "message holds a control byte or invalid UTF-8");
    if (rc == MDPM_ERR_NOMEM && dg->line == 0)
        return;
    if (len >= 8 && !memcmp(text, "\x89MDPM\r\n\x1a", 8)) { /* a metric file: named, no position */
        CHECK(strstr(dg->message, "is an mdpm metric file") != NULL, "metric file not named: %s",
              dg->message);
        return;
    }
    CHECK(strcmp(dg->file, file) == 0, "diagnostic names '%s', not '%s'", dg->file, file);
    CHECK(fuzz_pos_ok(text, len, dg->line, dg->col), "position %u:%u is outside the input (%s)",
          dg->line, dg->col, dg->message);
}
#endif

/* ----------------------------------------------------------------- main */

#ifdef MDPM_LIBFUZZER
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_one(data, size);
    return 0;
}
#else

static int fuzz_failures;

/* Run one file; in a child process unless MDPM_FUZZ_NO_FORK is set, so that
 * one crashing input does not hide the others.  Returns 1, or -1 when the
 * file cannot be read. */
static int fuzz_replay_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "fuzz replay: cannot open %s\n", path);
        return -1;
    }
    size_t cap = 4096, len = 0;
    uint8_t *buf = malloc(cap);
    for (;;) {
        if (!buf) {
            fclose(f);
            fprintf(stderr, "fuzz replay: out of memory reading %s\n", path);
            return -1;
        }
        len += fread(buf + len, 1, cap - len, f);
        if (len < cap)
            break;
        cap *= 2;
        uint8_t *b2 = realloc(buf, cap);
        if (!b2)
            free(buf);
        buf = b2;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        free(buf);
        fprintf(stderr, "fuzz replay: read error on %s\n", path);
        return -1;
    }
    /* An exact-size copy, as libFuzzer gives: ASan sees any read past it. */
    uint8_t *exact = malloc(len ? len : 1);
    if (!exact) {
        free(buf);
        return -1;
    }
    memcpy(exact, buf, len);
    free(buf);
    fuzz_current = path;
    const char *nofork = getenv("MDPM_FUZZ_NO_FORK");
    if (nofork && *nofork) {
        fuzz_one(exact, len);
    } else {
        fflush(NULL);
        pid_t pid = fork();
        if (pid == 0) {
            fuzz_one(exact, len);
            fflush(NULL);
            _exit(0);
        }
        int status = 0;
        if (pid < 0 || waitpid(pid, &status, 0) != pid || !WIFEXITED(status) ||
            WEXITSTATUS(status) != 0) {
            fuzz_failures++;
            fprintf(stderr, "FAILED: %s (%s %d)\n", path,
                    pid > 0 && WIFSIGNALED(status) ? "signal" : "exit status",
                    pid > 0 && WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status));
        }
    }
    fuzz_current = "(none)";
    free(exact);
    return 1;
}

static int fuzz_cmp(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Regular files directly inside `dir` (not dot files, not README*), in
 * name order so that runs are reproducible. */
static int fuzz_replay_dir(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) {
        fprintf(stderr, "fuzz replay: cannot open directory %s\n", dir);
        return -1;
    }
    char **names = NULL;
    size_t n = 0, cap = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.' || strncmp(e->d_name, "README", 6) == 0)
            continue;
        if (n == cap) {
            cap = cap ? 2 * cap : 64;
            char **nn = realloc(names, cap * sizeof *names);
            if (!nn)
                break;
            names = nn;
        }
        size_t l = strlen(dir) + strlen(e->d_name) + 2;
        names[n] = malloc(l);
        if (!names[n])
            break;
        snprintf(names[n], l, "%s/%s", dir, e->d_name);
        n++;
    }
    closedir(d);
    if (n)
        qsort(names, n, sizeof *names, fuzz_cmp);
    int count = 0;
    for (size_t i = 0; i < n; i++) {
        struct stat st;
        if (count >= 0 && stat(names[i], &st) == 0 && S_ISREG(st.st_mode)) {
            int r = fuzz_replay_file(names[i]);
            count = r < 0 ? -1 : count + r;
        }
        free(names[i]);
    }
    free(names);
    return count;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s FILE|DIR...\nReplays each file (and each file directly inside "
                        "each DIR) through the fuzz harness.\n", argv[0]);
        return 2;
    }
    int total = 0;
    for (int i = 1; i < argc; i++) {
        struct stat st;
        if (stat(argv[i], &st) != 0) {
            fprintf(stderr, "fuzz replay: no such file or directory: %s\n", argv[i]);
            return 1;
        }
        int r = S_ISDIR(st.st_mode) ? fuzz_replay_dir(argv[i]) : fuzz_replay_file(argv[i]);
        if (r < 0)
            return 1;
        total += r;
    }
    if (total == 0) {
        fprintf(stderr, "fuzz replay: no inputs found\n");
        return 1;
    }
    if (fuzz_failures) {
        fprintf(stderr, "%s: %d of %d inputs FAILED\n", argv[0], fuzz_failures, total);
        return 1;
    }
    printf("%s: %d inputs replayed, all invariants held\n", argv[0], total);
    return 0;
}
#endif /* MDPM_LIBFUZZER */

#endif /* MDPM_FUZZ_COMMON_H */

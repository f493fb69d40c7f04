/* SPDX-License-Identifier: MIT */
/* cli.c -- option scanning, strict numbers, metric-file opening. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"

const char *cli_prog = "mdpm";

/* The long name (else the short) of the option cli_is matched last, and the
 * option text it matched: the parse loops test options one by one and take
 * the value of the match.  cli_next clears it. */
static const char *last_match, *last_opt;

void cli_init(cli_args *a, const char *cmd, int argc, char **argv)
{
    memset(a, 0, sizeof *a);
    a->argc = argc;
    a->argv = argv;
    a->cmd = cmd;
    a->i = 1;
}

int cli_next(cli_args *a, const char **opt, const char **pos)
{
    static char namebuf[64];
    *opt = *pos = NULL;
    a->inline_value = NULL;
    last_opt = NULL;
    if (a->i >= a->argc)
        return 0;
    char *s = a->argv[a->i++];
    if (s[0] == '-' && s[1] != 0) {
        if (strcmp(s, "--") == 0) {
            if (a->i >= a->argc)
                return 0;
            *pos = a->argv[a->i++];
            return 1;
        }
        const char *eq = s[1] == '-' ? strchr(s, '=') : NULL;
        if (eq) {
            size_t l = (size_t)(eq - s) < sizeof namebuf - 1 ? (size_t)(eq - s) : sizeof namebuf - 1;
            memcpy(namebuf, s, l);
            namebuf[l] = 0;
            a->opt = *opt = namebuf;
            a->inline_value = eq + 1;
        } else {
            a->opt = *opt = s;
        }
        return 1;
    }
    *pos = s;
    return 1;
}


const char *cli_value(cli_args *a)
{
    if (last_opt && last_opt == a->opt) {
        for (int k = 0; k < a->n_seen; k++)
            if (!strcmp(a->seen[k], last_match))
                cli_usage_error(a->cmd, "%s given twice", a->opt);
        if (a->n_seen < (int)(sizeof a->seen / sizeof a->seen[0]))
            a->seen[a->n_seen++] = last_match;
    }
    if (a->inline_value)
        return a->inline_value;
    if (a->i >= a->argc)
        cli_usage_error(a->cmd, "option '%s' needs a value", a->opt);
    return a->argv[a->i++];
}

void cli_check_threads_env(const char *cmd)
{
    unsigned n;
    if (mdpm__threads_env(&n) < 0)
        cli_usage_error(cmd, "MDPM_THREADS='%s' is not a thread count: give 1 to 256, or unset it "
                        "for one thread per CPU", getenv("MDPM_THREADS"));
}

int cli_is(const char *opt, const char *longname, const char *shortname)
{
    int m = (longname && strcmp(opt, longname) == 0) || (shortname && strcmp(opt, shortname) == 0);
    if (m) {
        last_match = longname ? longname : shortname;
        last_opt = opt;
    }
    return m;
}

static void vmessage(const char *cmd, const char *fmt, va_list ap)
{
    char msg[2048];
    vsnprintf(msg, sizeof msg, fmt, ap);
    fprintf(stderr, "%s %s: %s\n", cli_prog, cmd, cli_esc(msg));
}

void cli_usage_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vmessage(cmd, fmt, ap);
    va_end(ap);
    fprintf(stderr, "Try '%s %s --help'.\n", cli_prog, cmd);
    exit(EXIT_USAGE);
}

void cli_unknown_option(const cli_args *a) { cli_usage_error(a->cmd, "unknown option %s", a->opt); }

void cli_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vmessage(cmd, fmt, ap);
    va_end(ap);
}

void cli_json_str(const char *s)
{
    if (!s) {
        fputs("null", stdout);
        return;
    }
    s = cli_esc(s);
    putchar('"');
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            printf("\\%c", c);
        else if (c < 0x20)
            printf("\\u%04x", c);
        else
            putchar(c);
    }
    putchar('"');
}

void cli_json_num(double v)
{
    if (isfinite(v))
        printf("%.17g", v);
    else
        fputs("null", stdout);
}

const char *cli_s(unsigned long long n) { return n == 1 ? "" : "s"; }

const char *cli_esc(const char *s)
{
    enum { CAP = 4096 };
    static char bufs[8][CAP];
    static unsigned next;
    char *b = bufs[next++ % 8];
    if (!s)
        s = "(null)";
    size_t n = strlen(s);
    size_t w = mdpm_escape(b, CAP - 3, s, n);
    if (mdpm_escape(NULL, 0, s, n) > w)
        memcpy(b + w, "...", 4);
    return b;
}

const char *cli_c_comment(const char *s)
{
    static char buf[8192];
    const char *e = cli_esc(s);
    size_t k = 0;
    for (; *e && k + 3 < sizeof buf; e++) {
        buf[k++] = *e;
        if (e[0] == '*' && e[1] == '/')
            buf[k++] = ' ';
    }
    buf[k] = 0;
    return buf;
}

/* Same file: same device and inode when both exist; otherwise the same
 * name in the same directory (so a checkpoint and an output that do not
 * exist yet still count). */
static int same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    int ea = stat(a, &sa) == 0, eb = stat(b, &sb) == 0;
    if (ea && eb)
        return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
    if (ea != eb)
        return 0;
    const char *ba = strrchr(a, '/'), *bb = strrchr(b, '/');
    const char *na = ba ? ba + 1 : a, *nb = bb ? bb + 1 : b;
    if (strcmp(na, nb) != 0)
        return 0;
    char da[4096], db[4096];
    snprintf(da, sizeof da, "%.*s", ba ? (int)(ba - a + 1) : 1, ba ? a : ".");
    snprintf(db, sizeof db, "%.*s", bb ? (int)(bb - b + 1) : 1, bb ? b : ".");
    return stat(da, &sa) == 0 && stat(db, &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

/* "-" read from a redirected file (`< x`): that file is an input too */
static int same_as_stdin(const char *out)
{
    struct stat so, si;
    return stat(out, &so) == 0 && fstat(0, &si) == 0 && so.st_dev == si.st_dev && so.st_ino == si.st_ino;
}

void cli_refuse_same_file(const char *cmd, const char *out, int n, const char *const *inputs)
{
    if (!out || !strcmp(out, "-"))
        return;
    for (int i = 0; i < n; i++) {
        if (inputs[i] && !strcmp(inputs[i], "-") && same_as_stdin(out)) {
            fprintf(stderr, "%s %s: %s is the file on standard input; refusing to overwrite it\n", cli_prog,
                    cmd, cli_esc(out));
            exit(EXIT_USAGE);
        }
        if (!inputs[i] || !strcmp(inputs[i], "-") || !same_file(out, inputs[i]))
            continue;
        fprintf(stderr, "%s %s: %s is the same file as %s; refusing to overwrite it\n", cli_prog, cmd,
                cli_esc(out), cli_esc(inputs[i]));
        exit(EXIT_USAGE);
    }
}

void cli_stdin_once(const char *cmd, int n, const char *const *inputs, const char *const *names)
{
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++)
            if (inputs[i] && inputs[j] && !strcmp(inputs[i], "-") && !strcmp(inputs[j], "-"))
                cli_usage_error(cmd, "standard input named twice (%s and %s)", names[i], names[j]);
}

/* The directory part of `path` into dir ("." when it has none). */
static void dir_of(const char *path, char *dir, size_t cap)
{
    const char *sl = strrchr(path, '/');
    if (!sl)
        snprintf(dir, cap, ".");
    else if (sl == path)
        snprintf(dir, cap, "/");
    else
        snprintf(dir, cap, "%.*s", (int)(sl - path), path);
}

void cli_check_output(const char *cmd, const char *what, const char *out)
{
    if (!out || !strcmp(out, "-"))
        return;
    struct stat st;
    char dir[4096];
    if (!*out)
        cli_usage_error(cmd, "%s: an empty file name", what);
    if (stat(out, &st) == 0 && S_ISDIR(st.st_mode))
        cli_usage_error(cmd, "%s %s: is a directory", what, out);
    if (out[strlen(out) - 1] == '/')
        cli_usage_error(cmd, "%s %s: names a directory (ends in '/')", what, out);
    if (stat(out, &st) == 0 && !S_ISREG(st.st_mode)) { /* a device such as /dev/full: written in place */
        if (access(out, W_OK) != 0)
            cli_usage_error(cmd, "%s %s: %s", what, out, strerror(errno));
        return;
    }
    dir_of(out, dir, sizeof dir);
    if (stat(dir, &st) != 0)
        cli_usage_error(cmd, "%s %s: directory %s: %s", what, out, dir,
                        errno == ENOENT ? "does not exist" : strerror(errno));
    if (!S_ISDIR(st.st_mode))
        cli_usage_error(cmd, "%s %s: %s is not a directory", what, out, dir);
    if (access(dir, W_OK | X_OK) != 0)
        cli_usage_error(cmd, "%s %s: cannot write in directory %s: %s", what, out, dir, strerror(errno));
}

const char *cli_shell_line(int argc, char **argv)
{
    static char line[8192];
    size_t k = 0;
    line[0] = 0;
    for (int i = 0; i < argc; i++) {
        const char *s = argv[i];
        int plain = *s != 0;
        for (const char *p = s; *p && plain; p++)
            plain = strchr("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_./=:,+@%", *p) != NULL;
        char q[2048];
        size_t j = 0;
        if (plain) {
            snprintf(q, sizeof q, "%s", s);
            j = strlen(q);
        } else {
            /* single quotes; a ' inside becomes '\'' */
            q[j++] = '\'';
            for (const char *p = s; *p && j + 6 < sizeof q; p++) {
                if (*p == '\'') {
                    memcpy(q + j, "'\\''", 4);
                    j += 4;
                } else
                    q[j++] = *p;
            }
            q[j++] = '\'';
            q[j] = 0;
        }
        if (k + j + 2 >= sizeof line)
            break;
        if (i)
            line[k++] = ' ';
        memcpy(line + k, q, j + 1);
        k += j;
    }
    return line;
}

double cli_double(cli_args *a, const char *s)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || !isfinite(v) || errno == ERANGE)
        cli_usage_error(a->cmd, "option '%s' needs a finite number, got '%s'", a->opt, s);
    return v;
}

uint64_t cli_uint(cli_args *a, const char *s, uint64_t lo, uint64_t hi)
{
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (end == s || *end || errno || v < lo || v > hi || s[0] == '-' || s[0] == '+')
        cli_usage_error(a->cmd, "option '%s' needs a whole number from %llu to %llu, got '%s'", a->opt,
                        (unsigned long long)lo, (unsigned long long)hi, s);
    return v;
}

uint32_t cli_u32(cli_args *a, const char *s)
{
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (end == s || *end || errno || v > 0xFFFFFFFFull || s[0] == '-' || s[0] == '+')
        cli_usage_error(a->cmd, "option '%s' needs a whole number from 0 to 4294967295, got '%s'",
                        a->opt, s);
    return (uint32_t)v;
}

/* The first keyword of a Cassandra model file (formats/cassandra-mdp.md),
 * after blank lines and # comments. */
static int looks_like_model(const uint8_t *b, size_t n)
{
    static const char *const kw[] = {"discount", "values", "states", "actions", "observations",
                                     "start", "T", "R", "O", "E"};
    size_t i = 0;
    for (;;) {
        while (i < n && (b[i] == ' ' || b[i] == '\t' || b[i] == '\r' || b[i] == '\n'))
            i++;
        if (i < n && b[i] == '#') {
            while (i < n && b[i] != '\n')
                i++;
            continue;
        }
        break;
    }
    for (size_t k = 0; k < sizeof kw / sizeof kw[0]; k++) {
        size_t l = strlen(kw[k]), j = i + l;
        if (j > n || memcmp(b + i, kw[k], l))
            continue;
        while (j < n && (b[j] == ' ' || b[j] == '\t'))
            j++;
        /* "start:", "start include:", "start exclude:" */
        if (j < n && (b[j] == ':' || (l == 5 && j > i + l)))
            return 1;
    }
    return 0;
}

/* Solver workspaces of states-store views: a view outlives the calls that
 * open it in every command, so they are released when the process exits. */
static void *works[8];
static unsigned n_works;

static void free_works(void)
{
    while (n_works)
        free(works[--n_works]);
}

/* Open either store (mdpm_metric_open()); a states store's workspace is
 * kept until the process exits. */
static int open_any(mdpm_rt_metric *view, const uint8_t *buf, size_t len)
{
    void *w;
    int rc = mdpm_metric_open(view, buf, len, &w);
    if (rc || !w)
        return rc;
    if (n_works == sizeof works / sizeof works[0]) {
        free(w);
        return MDPM_ERR_NOMEM;
    }
    if (n_works == 0)
        atexit(free_works);
    works[n_works++] = w;
    return MDPM_OK;
}

int cli_open_metric(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len,
                    mdpm_rt_metric *view)
{
    int rc = mdpm_read_file(ctx, path, buf, len);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        return rc;
    }
    rc = open_any(view, *buf, *len);
    if (rc && looks_like_model(*buf, *len))
        fprintf(stderr, "%s is not a metric file (looks like a Cassandra model)\n", cli_esc(path));
    else if (rc)
        fprintf(stderr, "%s: invalid metric file: %s\n", cli_esc(path), mdpm_strerror(rc));
    if (rc) {
        mdpm_buffer_free(ctx, *buf, *len);
        *buf = NULL;
    }
    return rc;
}

int cli_metric_load(cli_metric *cm, const char *path)
{
    memset(cm, 0, sizeof *cm);
    cm->ctx = mdpm_ctx_new(NULL, NULL);
    if (cm->ctx && cli_open_metric(cm->ctx, path, &cm->buf, &cm->len, &cm->v) == 0)
        return 1;
    if (!cm->ctx)
        fprintf(stderr, "mdpm: out of memory\n");
    mdpm_ctx_free(cm->ctx);
    cm->ctx = NULL;
    return 0;
}

void cli_metric_close(cli_metric *cm)
{
    if (cm->ctx) {
        if (cm->buf)
            mdpm_buffer_free(cm->ctx, cm->buf, cm->len);
        mdpm_ctx_free(cm->ctx);
    }
    cm->ctx = NULL;
}

const char *cli_ground_name(uint32_t kind)
{
    return kind == MDPM_GROUND_HOPS ? "hops" : kind == MDPM_GROUND_ZERO_ONE ? "zero-one" : "file";
}

const char *cli_precision_name(uint32_t prec)
{
    return prec == MDPM_PREC_F32 ? "f32" : prec == MDPM_PREC_U16 ? "u16" : "u8";
}

/* cli.c -- option scanning, strict numbers, metric-file opening. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

const char *cli_prog = "mdpm";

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
    if (a->inline_value)
        return a->inline_value;
    if (a->i >= a->argc)
        cli_usage_error(a->cmd, "option '%s' needs a value", a->opt);
    return a->argv[a->i++];
}

int cli_is(const char *opt, const char *longname, const char *shortname)
{
    return (longname && strcmp(opt, longname) == 0) || (shortname && strcmp(opt, shortname) == 0);
}

void cli_usage_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "%s %s: ", cli_prog, cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\nTry '%s %s --help'.\n", cli_prog, cmd);
    exit(EXIT_USAGE);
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

int cli_open_metric(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len,
                    mdpm_rt_metric *view)
{
    int rc = mdpm_read_file(ctx, path, buf, len);
    if (rc) {
        mdpm_diag_print(ctx, stderr);
        return rc;
    }
    rc = mdpm_rt_open(view, *buf, *len);
    if (rc) {
        fprintf(stderr, "%s: invalid metric file: %s\n", path, mdpm_strerror(rc));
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

double cli_param(const mdpm_rt_metric *v, uint32_t off)
{
    uint64_t bits = mdpm_rt_param_bits(v, off);
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

const char *cli_ground_name(uint32_t kind)
{
    return kind == MDPM_GROUND_HOPS ? "hops" : kind == MDPM_GROUND_ZERO_ONE ? "zero-one" : "file";
}

const char *cli_precision_name(uint32_t prec)
{
    return prec == MDPM_PREC_F32 ? "f32" : prec == MDPM_PREC_U16 ? "u16" : "u8";
}

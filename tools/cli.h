/* SPDX-License-Identifier: MIT */
/* cli.h -- shared helpers of the mdpm command-line tool. */
#ifndef MDPM_CLI_H
#define MDPM_CLI_H

#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "mdpm/mdpm.h"

/* Exit codes (README.md, "Every command has --help"). */
enum {
    EXIT_OK = 0,
    EXIT_FAIL = 1,      /* the operation failed: invalid metric file, I/O, LP */
    EXIT_USAGE = 2,     /* bad command line or malformed input file */
    EXIT_SIGINT = 130,
    EXIT_SIGTERM = 143
};

/* A tiny option scanner: --name value, --name=value, -o value, flags. */
typedef struct cli_args {
    int argc, i;
    char **argv;
    const char *cmd;     /* e.g. "compile", for messages */
    const char *opt;     /* current option name, as written */
    const char *inline_value; /* after '=' */
    const char *seen[64]; /* options that took a value so far, by their long name */
    int n_seen;
} cli_args;

void cli_init(cli_args *a, const char *cmd, int argc, char **argv);
/* Next token: returns 1 with *opt set for an option, 1 with *opt NULL and
 * *pos set for a positional argument, 0 at the end. */
int cli_next(cli_args *a, const char **opt, const char **pos);
/* The current option's value (inline or next argv); exits 2 if missing, and
 * when the option (by the name cli_is matched last: -o and --output are
 * one) already had a value: "--sigma given twice". */
const char *cli_value(cli_args *a);
int cli_is(const char *opt, const char *longname, const char *shortname);

/* Strict number parsing; on failure print a usage error and exit 2. */
double cli_double(cli_args *a, const char *s);
uint32_t cli_u32(cli_args *a, const char *s);
/* The same within [lo, hi]: "option '--top' needs a whole number from 1 to
 * 4294967295, got '0'". */
uint64_t cli_uint(cli_args *a, const char *s, uint64_t lo, uint64_t hi);

/* Print "mdpm CMD: message" plus a hint, exit 2.  The whole message goes
 * through mdpm_escape, so an argument quoted in it cannot reach the
 * terminal raw. */
void cli_usage_error(const char *cmd, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3), noreturn))
#endif
    ;

/* "mdpm CMD: unknown option --NAME" and the hint; exit 2. */
void cli_unknown_option(const cli_args *a)
#if defined(__GNUC__)
    __attribute__((noreturn))
#endif
    ;

/* "mdpm CMD: message\n" on stderr, escaped like cli_usage_error's; no exit. */
void cli_error(const char *cmd, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/*
 * Untrusted text (a name from a file, a path or argument) made safe for a
 * terminal with mdpm_escape.  The result is one of 8 rotating static
 * buffers, so one printf may take up to 8 of them; text whose escaped form
 * exceeds 4 KiB is cut at a character boundary and ends in "...".
 */
const char *cli_esc(const char *s);

/* cli_esc's text made safe inside a C comment too ("*" "/" becomes "* /"). */
const char *cli_c_comment(const char *s);

/*
 * Nothing a user gave is ever destroyed: exit 2 with "mdpm CMD: OUT is the
 * same file as INPUT; refusing to overwrite it" when `out` names the same
 * file as any of the n `inputs`: the same device and inode when both
 * exist (a symlink, a hard link and ./x vs x all count), else the same name
 * in the same directory (two outputs that do not exist yet, such as a
 * checkpoint and the metric file).  NULL entries are never the same; a "-"
 * entry is standard input, the same as `out` when stdin is redirected from
 * that file (`< out`).
 */
void cli_refuse_same_file(const char *cmd, const char *out, int n, const char *const *inputs);

/*
 * Standard input is read once: exit 2 with "mdpm CMD: standard input named
 * twice (NAME_i and NAME_j)" when two of the n `inputs` are "-" (NULL
 * entries are not given).  names[i] says which argument inputs[i] is.
 */
void cli_stdin_once(const char *cmd, int n, const char *const *inputs, const char *const *names);

/*
 * An output path is checked right after the options are parsed, before any
 * work: exit 2 with "mdpm CMD: WHAT OUT: reason" when OUT is a directory,
 * when its directory does not exist or is not a directory, or when that
 * directory (or an existing OUT that is not a regular file, such as
 * /dev/full) cannot be written.  NULL and "-" (stdout) pass.  `what` names
 * the option ("-o", "--svg", "--checkpoint").
 */
void cli_check_output(const char *cmd, const char *what, const char *out);

/* The arguments as one shell command line, each quoted when needed (for
 * "run this to continue" hints).  Returns a static buffer. */
const char *cli_shell_line(int argc, char **argv);

/* Open a metric file into buf/view; prints "path: reason" and returns the
 * error on failure. */
int cli_open_metric(mdpm_ctx *ctx, const char *path, uint8_t **buf, size_t *len,
                    mdpm_rt_metric *view);

/* A validated metric file with the context that holds it. */
typedef struct cli_metric {
    mdpm_ctx *ctx;
    uint8_t *buf;
    size_t len;
    mdpm_rt_metric v;
} cli_metric;

/* New context, file read and validated; on failure prints the reason,
 * releases everything and returns 0. */
int cli_metric_load(cli_metric *cm, const char *path);
void cli_metric_close(cli_metric *cm);

const char *cli_ground_name(uint32_t kind);
const char *cli_precision_name(uint32_t prec);

/* JSON on stdout: a string of untrusted text (escaped for a terminal by
 * cli_esc first, then for JSON; NULL prints null), and a number (%.17g;
 * NaN and infinities print null). */
void cli_json_str(const char *s);
void cli_json_num(double v);

/* "s" unless n is 1: "%u state%s", n, cli_s(n). */
const char *cli_s(unsigned long long n);

/* The default thread count's inputs (lib/host/internal.h; the tools link
 * the library's internal copy): MDPM_THREADS (0 unset, 1 valid, -1
 * invalid) and the CPUs this process may use (affinity, cgroup quota). */
int mdpm__threads_env(unsigned *n);
unsigned mdpm__cpu_count(void);
/* Exit 2 with a clear message when MDPM_THREADS is set to anything but a
 * count in 1..256; cmd names the command in the message. */
void cli_check_threads_env(const char *cmd);

/* The program's name in messages ("mdpm"; "mdpm-mpi"). */
extern const char *cli_prog;

/* `compile MODEL -o OUT [options]`, shared by mdpm compile and mdpm-mpi
 * compile (cmd_compile.c). */
typedef struct compile_args {
    const char *model_path, *out_path, *ground;
    int quiet, precision, names, store;
    int gamma_given; /* --gamma given: the model's discount: is not the default */
    int every_given; /* --checkpoint-every given: not the solver's default */
    int learner;     /* 1: choose the default learner and store it (--learner auto) */
    size_t memory_limit; /* --memory-limit: bytes the context may hold, 0: none */
    mdpm_compile_opts o;
    mdpm_parse_opts po;
} compile_args;
extern const char compile_options_help[];
/* The options as --help prints them; mpi: mdpm-mpi's (no --solver pi, auto
 * is fast, no learner). */
void compile_print_options(FILE *f, int mpi);
/* Parse; --help prints head and the options and exits 0; a usage error
 * exits 2. */
void compile_parse(compile_args *ca, int argc, char **argv, const char *head);
/* Check the options, load the model (its discount: the default gamma, said
 * on stderr unless quiet) and the ground distance (*gm: free()), and set
 * the checkpoint interval of a pi run that --solver auto picks; EXIT_OK,
 * or the exit status with the message on err. */
int compile_load(mdpm_ctx *ctx, compile_args *ca, FILE *err, mdpm_model **model, double **gm);
/* The warnings of a compile stopped by --max-iter. */
void compile_warn(const mdpm_metric *mt);
/* SIGINT/SIGTERM set got_signal, which compile_progress() reads (so it
 * must be installed even when nothing is shown); it prints the progress
 * line on stderr while ud (a progress_state) says show. */
extern volatile sig_atomic_t got_signal;
void compile_signals(void);
typedef struct progress_state {
    int show;
    int shown;
    uint32_t iteration; /* the iteration (or pass) iter_t0 belongs to */
    int final_pass;
    double iter_t0;     /* elapsed seconds when it started */
    int setup;            /* the last report's mdpm_progress.setup and */
    double setup_seconds; /* setup_seconds */
} progress_state;
int compile_progress(void *ud, const mdpm_progress *p);

int cmd_compile(int argc, char **argv);
int cmd_inspect(int argc, char **argv);
int cmd_verify(int argc, char **argv);
int cmd_dump(int argc, char **argv);
int cmd_classify(int argc, char **argv);
int cmd_query(int argc, char **argv);
int cmd_export_c(int argc, char **argv);
int cmd_gen(int argc, char **argv);
int cmd_score(int argc, char **argv);
int cmd_solve(int argc, char **argv);
int cmd_demo(int argc, char **argv);
int cmd_experiment(int argc, char **argv);
int cmd_convert(int argc, char **argv);

#endif

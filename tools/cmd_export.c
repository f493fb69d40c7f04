/* SPDX-License-Identifier: MIT */
/* cmd_export.c -- `mdpm export-c`: a metric file as a C header for firmware. */
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char export_help[] =
    "usage: mdpm export-c METRIC [--name IDENT] [-o OUT]\n"
    "\n"
    "Print METRIC as a C header: an 8-byte aligned static const array IDENT\n"
    "holding the file's bytes and its length IDENT_LEN (upper case), behind an\n"
    "include guard, ready to include into firmware (from as many .c files as\n"
    "need it) and pass to mdpm_rt_open(&m, IDENT.bytes, IDENT_LEN).  The file is\n"
    "verified first.\n"
    "  --name IDENT  the array's name: a C identifier that is not a C99/C11\n"
    "                keyword and not reserved (no leading '_'); default:\n"
    "                METRIC's base name with non-identifier characters replaced\n"
    "                by '_' (and 'm_' in front when that is not usable)\n"
    "  -o, --output OUT  write OUT atomically instead of standard output\n"
    "\n"
    "Example: mdpm export-c grid.mdpm --name grid_metric -o grid_metric.h\n"
    "\n"
    "Exit status: 0 written; 1 unreadable or invalid METRIC, I/O; 2 usage error.\n";

/* Why IDENT cannot name the exported array (NULL: it can): not an
 * identifier, a C99/C11 keyword, or reserved (C11 7.1.3). */
static const char *bad_ident(const char *s)
{
    static const char *const kw[] = {
        "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
        "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict",
        "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union",
        "unsigned", "void", "volatile", "while", "_Alignas", "_Alignof", "_Atomic", "_Bool", "_Complex",
        "_Generic", "_Imaginary", "_Noreturn", "_Static_assert", "_Thread_local"};
    size_t k = strlen(s);
    if (k == 0 || k >= 100 || isdigit((unsigned char)s[0]))
        return "not a C identifier";
    for (size_t i = 0; i < k; i++)
        if (!(isalnum((unsigned char)s[i]) && (unsigned char)s[i] < 0x80) && s[i] != '_')
            return "not a C identifier";
    for (size_t i = 0; i < sizeof kw / sizeof kw[0]; i++)
        if (!strcmp(s, kw[i]))
            return "a C keyword";
    if (s[0] == '_') /* '_' and a capital or '__': everywhere; any '_X' at file scope */
        return "reserved: an identifier that begins with '_' is the implementation's at file scope";
    return NULL;
}

int cmd_export_c(int argc, char **argv)
{
    cli_args a;
    const char *opt, *pos, *path = NULL, *name = NULL, *out = NULL;
    cli_init(&a, "export-c", argc, argv);
    while (cli_next(&a, &opt, &pos)) {
        if (pos) {
            if (path)
                cli_usage_error("export-c", "more than one METRIC given");
            path = pos;
        } else if (cli_is(opt, "--help", "-h")) {
            fputs(export_help, stdout);
            return EXIT_OK;
        } else if (cli_is(opt, "--name", NULL)) {
            name = cli_value(&a);
        } else if (cli_is(opt, "--output", "-o")) {
            out = cli_value(&a);
        } else {
            cli_unknown_option(&a);
        }
    }
    if (!path)
        cli_usage_error("export-c", "no METRIC given");
    cli_refuse_same_file("export-c", out, 1, &path);
    cli_check_output("export-c", "-o", out);
    char ident[128];
    if (!name) {
        const char *b = strrchr(path, '/');
        b = b ? b + 1 : path;
        size_t k = 0;
        for (; *b && *b != '.' && k + 1 < 96; b++)
            ident[k++] = isalnum((unsigned char)*b) && (unsigned char)*b < 0x80 ? *b : '_';
        ident[k] = 0;
        if (bad_ident(ident)) { /* "9lives", "int", "_x": m_9lives, m_int, m__x */
            memmove(ident + 2, ident, k + 1);
            ident[0] = 'm', ident[1] = '_';
        }
    } else {
        const char *why = bad_ident(name);
        if (why)
            cli_usage_error("export-c", "--name must be a C identifier that is not a keyword or reserved, "
                            "got '%s' (%s)", name, why);
        memcpy(ident, name, strlen(name) + 1);
    }
    char upper[128];
    for (size_t i = 0; i <= strlen(ident); i++)
        upper[i] = (char)toupper((unsigned char)ident[i]);

    cli_metric cm;
    if (!cli_metric_load(&cm, path))
        return EXIT_FAIL;
    const mdpm_rt_metric v = cm.v;
    const uint8_t *buf = cm.buf;
    size_t len = cm.len;
    /* A states store: the solver and its workspace. */
    char states_text[1024] = "";
    if (v.states)
        snprintf(states_text, sizeof states_text,
                 "/* States store: open with mdpm_rt_open_states(&metric, %s.bytes, %s_LEN,\n"
                 " * work, sizeof work), work %s_WORKSPACE bytes aligned for a pointer\n"
                 " * (docs/runtime.md); mdpm_rt_open refuses it (MDPM_ERR_STORE). */\n"
                 "#define %s_MAX_SUPPORT %uu\n"
                 "#define %s_WORKSPACE MDPM_RT_STATES_WORKSPACE(%s_MAX_SUPPORT)\n\n",
                 ident, upper, upper, upper, mdpm_rt_max_support(&v), upper, upper);
    /* Build the text in memory so -o can be written atomically. */
    size_t cap = len * 7 + 4096, n = 0; /* 76 characters per 12 bytes */
    char *text = malloc(cap);
    int status = EXIT_OK;
    if (!text) {
        fprintf(stderr, "mdpm export-c: out of memory\n");
        status = EXIT_FAIL;
    } else {
        n += (size_t)snprintf(text + n, cap - n,
                              "/* Generated by mdpm export-c from %s: %u state%s, %u action%s, %s,\n"
                              " * metric file format %u.  Open with\n"
                              " *     mdpm_rt_open(&metric, %s.bytes, %s_LEN);\n"
                              " * The union keeps the bytes 8-byte aligned.  A header: the array is\n"
                              " * static, so every .c file that includes it may use it (a file that\n"
                              " * does not costs nothing; one that does, its own copy). */\n"
                              "#ifndef MDPM_EXPORT_%s_H\n#define MDPM_EXPORT_%s_H\n\n"
                              "#include <stdint.h>\n\n"
                              "#ifndef MDPM_EXPORT_UNUSED\n"
                              "#if defined(__GNUC__) || defined(__clang__)\n"
                              "#define MDPM_EXPORT_UNUSED __attribute__((unused))\n"
                              "#else\n#define MDPM_EXPORT_UNUSED\n#endif\n#endif\n\n"
                              "#define %s_LEN %zuu\n\n%s"
                              "static const union {\n    uint8_t bytes[%zu];\n    uint64_t align_;\n} %s MDPM_EXPORT_UNUSED = {{",
                              cli_c_comment(path), v.n_states, cli_s(v.n_states), v.n_actions, cli_s(v.n_actions),
                              cli_precision_name(v.precision),
                              MDPM_FORMAT_MAJOR, ident, upper, upper, upper, upper, len, states_text, len,
                              ident);
        for (size_t i = 0; i < len; i++)
            n += (size_t)snprintf(text + n, cap - n, "%s0x%02x%s", i % 12 ? " " : "\n    ", buf[i],
                                  i + 1 < len ? "," : "");
        n += (size_t)snprintf(text + n, cap - n, "\n}};\n\n#endif /* MDPM_EXPORT_%s_H */\n", upper);
        if (out) {
            if (mdpm_write_atomic(cm.ctx, out, text, n)) {
                mdpm_diag_print(cm.ctx, stderr);
                status = EXIT_FAIL;
            }
        } else if (fwrite(text, 1, n, stdout) != n || fflush(stdout)) {
            fprintf(stderr, "mdpm export-c: error writing output\n");
            status = EXIT_FAIL;
        }
        free(text);
    }
    cli_metric_close(&cm);
    return status;
}

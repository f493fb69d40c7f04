/* SPDX-License-Identifier: MIT */
/*
 * xpmain.c -- xp_experiment(): an experiment's name to its family
 * (xptable1.c, xpsweep.c, xpfig4.c, xpdefaults.c), with the output folder
 * made first.  Apart from the trial runner (xprun.c) that the families
 * use, so that the dispatch calls the families and they call the runner.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "xprun_int.h"

/* ------------------------------------------------------------ dispatcher */

/* --out DIR: create it (and its parents) so a run never fails at the end. */
static int make_dirs(const char *dir)
{
    char buf[4096];
    size_t n = strlen(dir);
    if (n == 0 || n >= sizeof buf)
        return n == 0 ? 0 : -1;
    memcpy(buf, dir, n + 1);
    for (size_t i = 1; i <= n; i++)
        if (buf[i] == '/' || buf[i] == 0) {
            char c = buf[i];
            buf[i] = 0;
            if (mkdir(buf, 0777) != 0 && errno != EEXIST)
                return -1;
            buf[i] = c;
        }
    return 0;
}

/* gnuplot on PATH (an executable file named gnuplot in one of its directories) */
static int have_gnuplot(void)
{
    const char *path = getenv("PATH");
    char buf[4096];
    while (path && *path) {
        const char *e = strchr(path, ':');
        size_t n = e ? (size_t)(e - path) : strlen(path);
        if (n == 0)
            snprintf(buf, sizeof buf, "./gnuplot");
        else
            snprintf(buf, sizeof buf, "%.*s/gnuplot", (int)n, path);
        if (access(buf, X_OK) == 0)
            return 1;
        path = e ? e + 1 : NULL;
    }
    return 0;
}

int xp_experiment(const char *name, const xp_run_opts *o)
{
    static const char *const names[] = {"table1", "model", "fig2", "fig3a", "fig3b", "fig4", "defaults"};
    size_t k = 0;
    while (k < sizeof names / sizeof names[0] && strcmp(name, names[k]))
        k++;
    if (k == sizeof names / sizeof names[0]) {
        char esc[256];
        mdpm_escape(esc, sizeof esc, name, strlen(name));
        fprintf(stderr, "mdpm experiment: unknown experiment '%s' (table1, fig2, fig3a, fig3b, fig4, "
                        "defaults, model)\n", esc);
        return MDPM_ERR_INVAL;
    }
    if (o->out_dir && make_dirs(o->out_dir) != 0) {
        char esc[1024];
        mdpm_escape(esc, sizeof esc, o->out_dir, strlen(o->out_dir));
        fprintf(stderr, "mdpm experiment: cannot create --out directory %s: %s\n", esc, strerror(errno));
        return MDPM_ERR_IO;
    }
    /* without gnuplot: the CSVs and scripts, and one line saying so */
    xp_run_opts oo = *o;
    int plots = strcmp(name, "defaults") != 0 && !(o->demo_path && !strcmp(name, "model")), skipped = 0;
    if (plots && !oo.no_plot && !have_gnuplot())
        oo.no_plot = skipped = 1;
    int rc;
    if (!strcmp(name, "table1") || !strcmp(name, "model"))
        rc = xpr_run_table1(&oo, name);
    else if (!strcmp(name, "fig4"))
        rc = xpr_run_fig4(&oo);
    else if (!strcmp(name, "defaults"))
        rc = xpr_run_defaults(&oo);
    else
        rc = xpr_run_sweep(&oo, name);
    if (!rc && skipped)
        fprintf(stderr, "gnuplot not found: CSVs written, plots skipped\n");
    return rc;
}

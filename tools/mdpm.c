/* SPDX-License-Identifier: MIT */
/* mdpm.c -- the `mdpm` command: dispatch to subcommands. */
#include <stdio.h>
#include <string.h>

#include "cli.h"

static const struct {
    const char *name;
    int (*fn)(int, char **);
    const char *summary;
} commands[] = {
    {"compile", cmd_compile, "compute the MDP metric of a model and write a metric file"},
    {"inspect", cmd_inspect, "show a metric file's header, parameters and bound"},
    {"verify", cmd_verify, "check a metric file; exit 0 when valid, 1 with a reason"},
    {"dump", cmd_dump, "print a metric file's distances as TSV"},
    {"classify", cmd_classify, "generalize a demonstration to a policy for every state"},
    {"query", cmd_query, "suggest the state to demonstrate next"},
    {"score", cmd_score, "rate a policy from classify against a model's optimal policy"},
    {"export-c", cmd_export_c, "print a metric file as a C header (a static const array) for firmware"},
    {"convert", cmd_convert, "rewrite a metric file in the other store (pairs or states)"},
    {"gen", cmd_gen, "write a seeded random, grid or cluster model"},
    {"solve", cmd_solve, "value iteration: V*, Q* and the optimal action sets"},
    {"demo", cmd_demo, "sample a demonstration from a model's optimal or Boltzmann policy"},
    {"experiment", cmd_experiment, "run the paper's experiments (table1, fig2, fig3a, fig3b, fig4),\n"
     "              defaults (the metric's parameters) or model (table1 on your --model FILE)"},
};

static void usage(FILE *f)
{
    fprintf(f, "usage: mdpm COMMAND [ARGS...]\n\n"
               "Learning from demonstration with MDP-induced metrics (Melo & Lopes).\n\n"
               "Commands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-11s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\n'mdpm COMMAND --help' (or 'mdpm help COMMAND') describes a command.  'mdpm --version'\n"
               "prints the version and the metric file formats.\n\n"
               "Example: mdpm compile examples/grid.mdp -o grid.mdpm\n\n"
               "Exit status: 0 success, 1 failure, 2 usage error or malformed input,\n"
               "130/143 interrupted by SIGINT/SIGTERM.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return EXIT_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        if (argc > 2 && strcmp(argv[1], "help") == 0 && strcmp(argv[2], "help") != 0) {
            for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
                if (!strcmp(argv[2], commands[i].name)) {
                    char *hargv[] = {argv[2], "--help", NULL};
                    return commands[i].fn(2, hargv);
                }
            fprintf(stderr, "mdpm help: unknown command '%s'\nTry 'mdpm --help'.\n", cli_esc(argv[2]));
            return EXIT_USAGE;
        }
        usage(stdout);
        return EXIT_OK;
    }
    if (!strcmp(argv[1], "--version")) {
        /* formats/mdpm-metric.md: a writer puts the smallest minor that has
         * every feature the file uses */
        printf("mdpm %s (reads metric file formats %u.0-%u.%u; writes %u.%u with the default learner, "
               "compile's default (%u.%u for models of more than %u states: no goal table); without one "
               "%u.%u for a states store or policy iteration (--solver pi, or auto's pick), else %u.%u)\n",
               MDPM_VERSION_STRING, MDPM_FORMAT_MAJOR, MDPM_FORMAT_MAJOR, MDPM_FORMAT_MINOR,
               MDPM_FORMAT_MAJOR, MDPM_FORMAT_MINOR_GOALS, MDPM_FORMAT_MAJOR, MDPM_FORMAT_MINOR_LEARNER,
               MDPM_GOALS_MAX_STATES, MDPM_FORMAT_MAJOR, MDPM_FORMAT_MINOR_STATES, MDPM_FORMAT_MAJOR,
               MDPM_FORMAT_MINOR_PAIRS);
        return EXIT_OK;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(argv[1], commands[i].name))
            return commands[i].fn(argc - 1, argv + 1);
    fprintf(stderr, "mdpm: unknown command '%s'\nTry 'mdpm --help'.\n", cli_esc(argv[1]));
    return EXIT_USAGE;
}

/* SPDX-License-Identifier: MIT */
/*
 * main.c -- a minimal firmware app on the mdpm runtime: copy this folder to
 * start your own (README.md has the build steps).
 *
 * The metric is compiled offline on a PC and linked in as a const array:
 *     mdpm compile grid.mdp -o grid.mdpm --precision u16
 *     mdpm export-c grid.mdpm --name grid_metric -o grid_metric.h
 * At run time the firmware validates it once, collects demonstrations in a
 * fixed-size static accumulator, generalises them to every state, and asks
 * which state a teacher should demonstrate next.  No heap, no libc: all
 * state below lives in .bss and is sized at compile time.
 */
#include <stdint.h>

#include "board.h"
#include "grid_metric.h" /* const union { uint8_t bytes[]; ... } grid_metric; GRID_METRIC_LEN */
#include "mdpm/mdpm_rt.h"

/* Capacity limits; mdpm_rt_open() tells you the real sizes. */
#define MAX_ACTIONS 8    /* n_actions of the metrics this firmware accepts */
#define MAX_DEMO_PAIRS 32 /* distinct (state, action) pairs remembered */

/* Classifier settings: the kernel bandwidth sigma (in units of the metric,
 * whose distances lie in [0, 1]) and the Dirichlet prior alpha.  Tune them
 * on the PC with `mdpm classify METRIC DEMO --sigma auto`. */
#define SIGMA ((mdpm_real)0.1)
#define ALPHA ((mdpm_real)0.001)

static mdpm_rt_metric metric; /* a validated view into grid_metric.bytes (flash) */
static mdpm_rt_sample demo_storage[MAX_DEMO_PAIRS];
static mdpm_rt_demo demo;
static mdpm_real nhat[MAX_ACTIONS], pi[MAX_ACTIONS];
static mdpm_real query_work[MAX_ACTIONS]; /* mdpm_rt_workspace(&metric) bytes */

/* A states-store metric (mdpm compile --store states) is opened with
 * mdpm_rt_open_states() and needs the solver's workspace, whose size
 * export-c defines for such a file (GRID_METRIC_WORKSPACE).  Built with a
 * pairs-store metric, this firmware neither calls mdpm_rt_open_states()
 * nor links any of the solver (docs/targets.md). */
#ifdef GRID_METRIC_WORKSPACE
static union {
    uint8_t bytes[GRID_METRIC_WORKSPACE];
    void *align_p;
    mdpm_real align_r;
} solver_work;
#endif

/* --- printing without printf -------------------------------------- */

static void print_u(uint32_t v)
{
    char b[11];
    int i = 10;
    b[i] = 0;
    do {
        b[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    board_print(b + i);
}

/* p in [0, 1] with three decimals. */
static void print_prob(mdpm_real p)
{
    uint32_t milli = (uint32_t)(p * 1000 + (mdpm_real)0.5);
    char b[6] = {(char)('0' + milli / 1000u), '.', (char)('0' + milli / 100u % 10u),
                 (char)('0' + milli / 10u % 10u), (char)('0' + milli % 10u), 0};
    board_print(b);
}

static void print_state(uint32_t x)
{
    const char *s = mdpm_rt_state_name(&metric, x); /* NULL if compiled --no-names */
    if (s)
        board_print(s);
    else
        print_u(x);
}

static void print_action(uint32_t a)
{
    const char *s = mdpm_rt_action_name(&metric, a);
    if (s)
        board_print(s);
    else
        print_u(a);
}

/* --- the application ----------------------------------------------- */

/* Demonstrated (state, action) pairs.  In a product they arrive one at a
 * time -- a button press while the user steers, a teleoperation log -- and
 * each goes through mdpm_rt_demo_add() the same way. */
static const struct {
    uint8_t state, action;
} shown[] = {
    {0, 2}, {1, 2}, {2, 1}, {6, 1}, {10, 1}, {10, 1}, {14, 2}, {8, 2},
};

int main(void)
{
    int rc = mdpm_rt_open(&metric, grid_metric.bytes, GRID_METRIC_LEN);
#ifdef GRID_METRIC_WORKSPACE
    if (rc == MDPM_ERR_STORE) /* a states store: D is derived on demand */
        rc = mdpm_rt_open_states(&metric, grid_metric.bytes, GRID_METRIC_LEN, solver_work.bytes,
                                 sizeof solver_work.bytes);
#endif
    if (rc) {
        /* Untrusted input (say a metric received over the air) ends here. */
        board_print("metric rejected: ");
        board_print(mdpm_strerror(rc));
        board_print("\n");
        return 1;
    }
    if (metric.n_actions > MAX_ACTIONS || mdpm_rt_workspace(&metric) > sizeof query_work) {
        board_print("metric has more actions than MAX_ACTIONS\n");
        return 1;
    }

    mdpm_rt_demo_init(&demo, demo_storage, MAX_DEMO_PAIRS);
    for (uint32_t i = 0; i < sizeof shown / sizeof shown[0]; i++) {
        rc = mdpm_rt_demo_add(&demo, &metric, shown[i].state, shown[i].action);
        if (rc) { /* MDPM_ERR_RANGE: bad index; MDPM_ERR_LIMIT: storage full */
            board_print("demonstration rejected: ");
            board_print(mdpm_strerror(rc));
            board_print("\n");
            return 1;
        }
    }

    /* The learned policy: the most likely action in every state. */
    for (uint32_t x = 0; x < metric.n_states; x++) {
        int best = mdpm_rt_classify(&metric, &demo, SIGMA, ALPHA, x, nhat, pi);
        if (best < 0) {
            board_print(mdpm_strerror(best));
            board_print("\n");
            return 1;
        }
        print_state(x);
        board_print(": ");
        print_action((uint32_t)best);
        board_print(" (p = ");
        print_prob(pi[best]);
        board_print(")\n");
    }

    /* Active learning: where would one more demonstration help most? */
    rc = mdpm_rt_query(&metric, &demo, SIGMA, ALPHA, query_work);
    if (rc < 0) {
        board_print(mdpm_strerror(rc));
        board_print("\n");
        return 1;
    }
    board_print("next state to demonstrate: ");
    print_state((uint32_t)rc);
    board_print("\n");
    return 0;
}

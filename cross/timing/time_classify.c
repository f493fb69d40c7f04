/* SPDX-License-Identifier: MIT */
/*
 * time_classify.c -- instructions to classify every state of a metric from a
 * 20-sample demonstration on Cortex-M4F (docs/targets.md), measured under
 * QEMU with -icount shift=0 (one instruction = 1 ns of virtual time) and the
 * SysTick counter, which runs on the board's 25 MHz clock: one tick is 40
 * instructions.  A calibration loop of a known instruction count checks the
 * ratio.  Build and run with cross/timing/run.sh.
 */
#include <stdint.h>

#include "board.h"
#include "mdpm/mdpm_rt.h"
#include "timed_metric.h" /* timed_metric, TIMED_METRIC_LEN, TIMED_METRIC_WORKSPACE (states) */

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static char line[128];
static unsigned len;
static void put(const char *s) { while (*s && len + 2 < sizeof line) line[len++] = *s++; }
static void put_u(uint64_t v)
{
    char b[21];
    int i = 20;
    b[i] = 0;
    do {
        b[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    put(b + i);
}
static void flush(void)
{
    line[len++] = '\n';
    line[len] = 0;
    board_puts(line);
    len = 0;
}

static uint32_t ticks(void) { return SYST_CVR; }
static uint32_t since(uint32_t t0) { return (t0 - SYST_CVR) & 0xFFFFFFu; }

#ifdef TIMED_METRIC_WORKSPACE
static union {
    uint8_t b[TIMED_METRIC_WORKSPACE];
    void *p;
} work;
#endif
static mdpm_rt_sample st[20];
static mdpm_real nhat[16], pi[16];

int main(void)
{
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u; /* enable, processor clock */
    /* Calibration: 2 instructions per iteration (subs, bne). */
    uint32_t t0 = ticks(), n = 1000000u;
    __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n));
    uint32_t cal = since(t0);
    mdpm_rt_metric m;
    t0 = ticks();
    int rc = mdpm_rt_open(&m, timed_metric.bytes, TIMED_METRIC_LEN);
#ifdef TIMED_METRIC_WORKSPACE
    if (rc == MDPM_ERR_STORE)
        rc = mdpm_rt_open_states(&m, timed_metric.bytes, TIMED_METRIC_LEN, work.b, sizeof work.b);
#endif
    uint32_t topen = since(t0);
    if (rc) {
        put("open failed: ");
        put(mdpm_strerror(rc));
        flush();
        return 1;
    }
    mdpm_rt_demo d;
    mdpm_rt_demo_init(&d, st, 20);
    for (uint32_t i = 0; i < 20; i++)
        mdpm_rt_demo_add(&d, &m, (i * 37u + 5u) % m.n_states, (i * 3u) % m.n_actions);
    uint64_t total = 0;
    uint32_t worst = 0, sum = 0;
    for (uint32_t x = 0; x < m.n_states; x++) {
        t0 = ticks();
        int a = mdpm_rt_classify(&m, &d, (mdpm_real)0.1, (mdpm_real)1e-3, x, nhat, pi);
        uint32_t t = since(t0);
        total += t;
        if (t > worst)
            worst = t;
        sum += (uint32_t)a;
    }
    /* The active query over every state (mdpm_rt_query: one classification
     * and one variance per state).
     * It can take longer than the 24-bit counter holds at 25 MHz, so it is
     * timed on SysTick's reference clock (CLKSOURCE 0: 1 MHz on this
     * board), calibrated by the same loop, 10^7 instructions. */
    SYST_CSR = 1u;
    SYST_CVR = 0;
    t0 = ticks();
    n = 5000000u;
    __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n));
    uint32_t qcal = since(t0);
    t0 = ticks();
    int qx = mdpm_rt_query(&m, &d, (mdpm_real)0.1, (mdpm_real)1e-3, nhat);
    uint32_t tquery = since(t0);
    put("calibration ticks for 2000000 instructions: ");
    put_u(cal);
    flush();
    put("open ticks ");
    put_u(topen);
    put(" classify-all ticks ");
    put_u(total);
    put(" worst state ticks ");
    put_u(worst);
    put(" states ");
    put_u(m.n_states);
    put(" store ");
    put(m.states ? "states" : "pairs");
    put(" checksum ");
    put_u(sum);
    flush();
    put("reference-clock ticks for 10000000 instructions: ");
    put_u(qcal);
    put(" query ticks ");
    put_u(tquery);
    put(" asks ");
    put_u((uint64_t)(uint32_t)qx);
    flush();
    return 0;
}

/* SPDX-License-Identifier: MIT */
/* rt_internal.h -- what the runtime's objects share and users do not see. */
#ifndef MDPM_RT_INTERNAL_H
#define MDPM_RT_INTERNAL_H

#include "mdpm/mdpm_rt.h"

/* mdpm_rt_open() for either store (metric.c): states = 1 accepts a
 * states-store file after the checks common to both stores; its own
 * sections are then states.c's to validate. */
int mdpm__rt_open(mdpm_rt_metric *m, const void *buf, size_t len, int states);

#endif

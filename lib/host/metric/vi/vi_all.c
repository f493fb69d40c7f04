/* SPDX-License-Identifier: MIT */
/*
 * vi_all.c -- the value-iteration wing as one translation unit (as
 * Lua's onelua.c builds Lua): the files vi_int.h lists, in the order a
 * reader meets them.  The hot loops cross the files and stay inlined;
 * docs/architecture.md has the measurements.
 */
#include "metric/vi/vi_int.h"

#include "vi.c"
#include "lpterm.c"
#include "anchor.c"
#include "prog.c"
#include "pass.c"
#include "checkpoint.c"

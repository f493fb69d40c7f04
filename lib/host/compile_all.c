/* SPDX-License-Identifier: MIT */
/*
 * compile_all.c -- the value-iteration wing as one translation unit (as
 * Lua's onelua.c builds Lua): the files compile_int.h lists, in the order a
 * reader meets them.  The hot loops cross the files and stay inlined;
 * docs/architecture.md has the measurements.
 */
#include "compile_int.h"

#include "vi.c"
#include "lpterm.c"
#include "anchor.c"
#include "store.c"
#include "pass.c"
#include "checkpoint.c"

/* SPDX-License-Identifier: MIT */
/*
 * compile_all.c -- the metric compiler as one translation unit (as Lua's
 * onelua.c builds Lua): the files compile_int.h lists, in the order a
 * reader meets them.  The hot loops cross the files and stay inlined;
 * docs/architecture.md has the measurements.
 */
#include "compile_int.h"

#include "compile.c"
#include "lpterm.c"
#include "anchor.c"
#include "store.c"
#include "pool.c"
#include "checkpoint.c"

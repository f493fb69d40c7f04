#!/bin/sh
# SPDX-License-Identifier: MIT
# size-report.sh -- footprint of the runtime (lib/rt) on microcontrollers.
#
# Usage: scripts/size-report.sh [--require]
#
# For cortex-m0, cortex-m4f and rv32imac, builds lib/rt with Meson and
# cross/TARGET.ini (-Os -ffunction-sections -fdata-sections, float) plus
# -fstack-usage -fcallgraph-info=su, in build-size-TARGET/, then reports:
#   - .text / .rodata / .data / .bss per object and in total (size -A);
#   - the worst stack frame (.su) and, for every public function, the worst
#     call chain: its .su frame plus the deepest chain of its callees from
#     GCC's call graph (.ci); calls into libgcc add the helper's own frame,
#     read from its prologue in a linked image (objdump), so the sums are
#     whole-chain figures;
#   - the undefined symbols of every object (nm -u): libgcc helpers are
#     listed; malloc/free, any stdio or printf symbol, libm, glp_* and any
#     other C-library symbol (memcpy, memset, abort, ...) are errors;
#   - the flash of an image that links every public function (--gc-sections),
#     libgcc helpers included.
# Three configurations: pairs-only (every object but states.c and goals.c,
# what firmware that calls only mdpm_rt_open links), the states store's
# solver (states.c, linked by mdpm_rt_open_states) and the goal member
# (goals.c, linked by mdpm_rt_goals_*).
# Budgets: every target 0 bytes of .data and .bss (no global mutable state);
# cortex-m4f at most 4096 bytes of flash for the pairs-only objects
# (.text + .rodata), at most 3904 more for states.c, 2048 more for goals.c,
# and 256 bytes of stack
# for the worst pairs-only public call chain.  The solver is reached through
# a function pointer that no call graph shows: its chain (mdpm_rt_classify >
# mdpm_rt_pair_dist > states_pair_dist > ...) is added by hand below.  Exit 1 when a budget is
# broken or a forbidden symbol appears; a missing cross compiler skips its
# target (exit 0, "skipped: TOOL not found") unless --require.
set -eu
cd "$(dirname "$0")/.."
root=$PWD

require=0
case ${1:-} in
    --require) require=1 ;;
    -h | --help)
        sed -n '2,/^set -eu/p' "$0" | sed '$d; s/^# \{0,1\}//'
        exit 0
        ;;
    "") ;;
    *)
        echo "size-report.sh: unknown argument '$1' (try --help)" >&2
        exit 2
        ;;
esac

FLASH_BUDGET=4096 # cortex-m4f, bytes of .text + .rodata, pairs-only objects (the reader, the
                  # default learner's kernels and table: 3072 before the learner section)
STATES_BUDGET=3904 # cortex-m4f, bytes of .text + .rodata of states.c (3072, then 3264 for
                   # issue 27's first faster solver, 3904 for its second: docs/targets.md,
                   # "Time to classify")
GOALS_BUDGET=2048  # cortex-m4f, bytes of .text + .rodata of goals.c (the goal member, format 1.3)
STACK_BUDGET=256  # cortex-m4f, bytes, worst public call chain
errors=0
skipped=""

err() {
    echo "  ERROR: $*"
    errors=$((errors + 1))
}

cross_value() { sed -n "s/^$2 = //p" "$1" | head -n 1 | tr -d "[],'"; }

for t in cortex-m0 cortex-m4f rv32imac; do
    ini=cross/$t.ini
    cc=$(cross_value "$ini" c)
    arch=$(cross_value "$ini" arch)
    prefix=${cc%gcc}
    if ! command -v "$cc" >/dev/null 2>&1; then
        skipped="$skipped $cc"
        [ "$require" -eq 1 ] && { echo "$t: $cc not found (--require)"; errors=$((errors + 1)); }
        continue
    fi
    bdir=build-size-$t
    mkdir -p "$bdir"
    # A second machine file adds the analysis flags to the cross file's own.
    printf '%s\n' "# written by scripts/size-report.sh" "[built-in options]" \
        "c_args = arch + size_flags + ['-fstack-usage', '-fcallgraph-info=su']" >"$bdir/size.ini.new"
    if ! cmp -s "$bdir/size.ini.new" "$bdir/size.ini" 2>/dev/null; then
        mv "$bdir/size.ini.new" "$bdir/size.ini"
    else
        rm -f "$bdir/size.ini.new"
    fi
    if [ ! -f "$bdir/build.ninja" ]; then
        meson setup "$bdir" --cross-file "$ini" --cross-file "$bdir/size.ini" >"$bdir/setup.log" 2>&1 || {
            cat "$bdir/setup.log"
            echo "$t: meson setup failed"
            errors=$((errors + 1))
            continue
        }
    fi
    if ! ninja -C "$bdir" >"$bdir/ninja.log" 2>&1; then
        cat "$bdir/ninja.log"
        echo "$t: build failed"
        errors=$((errors + 1))
        continue
    fi
    odir=$bdir/lib/rt/libmdpm_rt.a.p
    objs=$(ls "$odir"/*.o)
    # shellcheck disable=SC2086 # $arch is a list of flags
    libgcc=$($cc $arch -print-libgcc-file-name)

    echo "== $t ($cc $arch -Os, Meson buildtype minsize)"

    # ---------------------------------------------------------- sizes
    printf '  %-12s %7s %7s %7s %7s\n' object .text .rodata .data .bss
    for o in $objs; do
        "${prefix}size" -A "$o" | awk -v name="$(basename "$o" .c.o)" '
            $1 ~ /^\.text/ { t += $2 }
            $1 ~ /^\.(s?rodata)/ { r += $2 }
            $1 ~ /^\.s?data/ { d += $2 }
            $1 ~ /^\.s?bss/ { b += $2 }
            END { printf "  %-12s %7d %7d %7d %7d\n", name, t, r, d, b }'
    done >"$bdir/sizes.txt"
    cat "$bdir/sizes.txt"
    # shellcheck disable=SC2046
    set -- $(awk '{ t += $2; r += $3; d += $4; b += $5 } END { print t, r, d, b }' "$bdir/sizes.txt")
    text=$1 rodata=$2 data=$3 bss=$4
    # shellcheck disable=SC2046
    set -- $(awk '$1 == "states" { print $2 + $3 } END { }' "$bdir/sizes.txt") 0
    sflash=$1
    # shellcheck disable=SC2046
    set -- $(awk '$1 == "goals" { print $2 + $3 } END { }' "$bdir/sizes.txt") 0
    gflash=$1
    flash=$((text + rodata - sflash - gflash))
    printf '  %-12s %7d %7d %7d %7d   flash (.text+.rodata) %d bytes: pairs-only %d, states.c %d, goals.c %d\n' total "$text" "$rodata" "$data" "$bss" "$((flash + sflash + gflash))" "$flash" "$sflash" "$gflash"
    if [ "$t" = cortex-m4f ] && [ "$gflash" -gt "$GOALS_BUDGET" ]; then
        err "$t: goals.c flash $gflash bytes > budget $GOALS_BUDGET (over by $((gflash - GOALS_BUDGET)))"
    fi
    if [ "$data" -ne 0 ] || [ "$bss" -ne 0 ]; then
        err "$t: .data/.bss not empty ($data/$bss bytes): global mutable state"
    fi
    if [ "$t" = cortex-m4f ] && [ "$flash" -gt "$FLASH_BUDGET" ]; then
        err "$t: pairs-only flash $flash bytes > budget $FLASH_BUDGET (over by $((flash - FLASH_BUDGET)))"
    fi
    if [ "$t" = cortex-m4f ] && [ "$sflash" -gt "$STATES_BUDGET" ]; then
        err "$t: states.c flash $sflash bytes > budget $STATES_BUDGET (over by $((sflash - STATES_BUDGET)))"
    fi

    # ------------------------------------------------- symbol hygiene
    "${prefix}nm" -g --defined-only "$libgcc" 2>/dev/null | awk 'NF == 3 { print $3 }' | sort -u >"$bdir/libgcc.syms"
    # shellcheck disable=SC2086
    "${prefix}nm" -g --defined-only $objs | awk 'NF == 3 { print $3 }' | sort -u >"$bdir/defined.syms"
    # shellcheck disable=SC2086
    "${prefix}nm" -u $objs | awk 'NF == 2 && $1 == "U" { print $2 }' | sort -u >"$bdir/undef.syms"
    helpers=""
    for s in $(cat "$bdir/undef.syms"); do
        if grep -qx "$s" "$bdir/defined.syms"; then
            continue # defined by another object of lib/rt
        fi
        case $s in
            malloc | calloc | realloc | free | aligned_alloc | posix_memalign | *printf | *scanf | \
                fopen | fclose | fread | fwrite | fputs | fputc | fgets | fgetc | fflush | puts | putchar | \
                getchar | perror | stdin | stdout | stderr | _impure_ptr | _global_impure_ptr | __sF | _IO_* | \
                glp_* | exp | expf | log | logf | pow | powf | sqrt | sqrtf | fabs | fabsf | floor | floorf)
                err "$t: forbidden symbol $s referenced by $(for o in $objs; do "${prefix}nm" -u "$o" | grep -qw "$s" && basename "$o"; done | tr '\n' ' ')"
                ;;
            *)
                if grep -qx "$s" "$bdir/libgcc.syms"; then
                    helpers="$helpers $s"
                else
                    err "$t: C library symbol $s referenced (the runtime must link without a libc)"
                fi
                ;;
        esac
    done
    echo "  undefined symbols: no malloc/free, stdio, printf, libm or glp_*; libgcc helpers:${helpers:- none}"

    # ------------------------------------ linked images: every public function
    # mdpm__*: shared between objects, not public.  The pairs-only image
    # leaves out what states.c defines.
    pub=$(grep -v '^mdpm__' "$bdir/defined.syms")
    "${prefix}nm" -g --defined-only "$odir/states.c.o" | awk 'NF == 3 { print $3 }' | sort -u >"$bdir/states.syms"
    for cfg in pairs all; do
        {
            echo "/* written by scripts/size-report.sh: references every public function ($cfg) */"
            echo "#include \"mdpm/mdpm_rt.h\""
            echo "typedef void (*fn)(void);"
            echo "const fn size_refs[] = {"
            for s in $pub; do
                [ "$cfg" = pairs ] && grep -qx "$s" "$bdir/states.syms" && continue
                echo "    (fn)$s,"
            done
            echo "};"
            echo "void _start(void);"
            echo "void _start(void) { for (;;) (void)*(const fn *volatile)&size_refs[0]; }"
        } >"$bdir/stub-$cfg.c"
        # shellcheck disable=SC2086
        if ! $cc $arch -std=c99 -Os -ffreestanding -I"$root/include" -nostdlib -nostartfiles \
            -Wl,--gc-sections -Wl,-e,_start -Wl,-u,size_refs "$bdir/stub-$cfg.c" "$bdir/lib/rt/libmdpm_rt.a" -lgcc \
            -o "$bdir/stub-$cfg.elf" 2>"$bdir/stub.err"; then
            cat "$bdir/stub.err"
            err "$t: an image referencing every public function ($cfg) does not link with -nostdlib -lgcc"
            continue 2
        fi
        # Flash of the linked image minus the stub's own table and loop.
        # shellcheck disable=SC2086
        $cc $arch -std=c99 -Os -ffreestanding -I"$root/include" -c "$bdir/stub-$cfg.c" -o "$bdir/stub.o"
        stub_own=$("${prefix}size" -A "$bdir/stub.o" | awk '$1 ~ /^\.(text|s?rodata)/ { s += $2 } END { print s + 0 }')
        linked=$("${prefix}size" -A "$bdir/stub-$cfg.elf" | awk '$1 ~ /^\.(text|s?rodata)/ { s += $2 } END { print s + 0 }')
        linked=$((linked - stub_own))
        "${prefix}nm" -S "$bdir/stub-$cfg.elf" | awk -v libfile="$bdir/libgcc.syms" '
            BEGIN { while ((getline s < libfile) > 0) lib[s] = 1 }
            NF == 4 && ($4 in lib) {
                v = 0; h = tolower($2)
                for (i = 1; i <= length(h); i++) v = v * 16 + index("0123456789abcdef", substr(h, i, 1)) - 1
                if (v > 0 && !($1 in seen)) { seen[$1] = 1; total += v }  # aliases share an address
                if (v > 0) list = list " " $4 "(" v ")"
            }
            END { printf "%d%s\n", total, list }' >"$bdir/helpers.txt"
        read -r helper_bytes helper_list <"$bdir/helpers.txt" || true
        echo "  linked, $cfg, every public function referenced (--gc-sections): $linked bytes flash," \
            "of which libgcc $helper_bytes: ${helper_list:-none}"
    done
    cp "$bdir/stub-all.elf" "$bdir/stub.elf"

    # ------------------------------------------------------------ stack
    # Helper frames: the stack a libgcc routine lowers sp by in its body
    # (push/stmdb/vpush/sub sp on Arm, addi sp,sp,-N on RISC-V; summed over
    # the body, so an overestimate when paths differ) and its calls, from the
    # linked image's disassembly; by address, so aliases share a frame.
    {
        "${prefix}nm" "$bdir/stub.elf" | awk 'NF == 3 { print "sym", $1, $3 }'
        "${prefix}objdump" -d --no-show-raw-insn "$bdir/stub.elf"
    } | awk -v libfile="$bdir/libgcc.syms" '
        function nregs(line,    r, n, i, regs, rr) {
            r = line; sub(/.*\{/, "", r); sub(/\}.*/, "", r)
            n = split(r, regs, ",")
            for (i = 1; i <= n; i++)
                if (regs[i] ~ /-/) { # a range such as r4-r7 or d8-d9
                    split(regs[i], rr, "-"); gsub(/[^0-9]/, "", rr[1]); gsub(/[^0-9]/, "", rr[2])
                    n += rr[2] - rr[1]
                }
            return n
        }
        BEGIN { while ((getline s < libfile) > 0) lib[s] = 1 }
        $1 == "sym" { addr[$3] = $2; names[$2] = names[$2] " " $3; next }
        /^[0-9a-f]+ <[^>]+>:$/ { cur = $1; frame[cur] += 0; next }
        cur == "" { next }
        /\tpush(\.w)?\t/ || /\tstmdb(\.w)?\tsp!/ { frame[cur] += 4 * nregs($0) }
        /\tvpush(\.w)?\t/ { frame[cur] += ($0 ~ /d[0-9]/ ? 8 : 4) * nregs($0) }
        /\tsub(\.w)?\tsp, (sp, )?#[0-9]+/ { v = $0; sub(/.*#/, "", v); frame[cur] += v + 0 }
        /\t(c\.)?addi?(16sp)?\tsp,sp,-[0-9]+/ { v = $0; sub(/.*,-/, "", v); frame[cur] += v + 0 }
        /\t(bl|blx|jal|call|b|b\.w|b\.n|j|tail)\t([a-z]+,)?[0-9a-f]+ <[^>+]+>$/ {
            c = $0; sub(/.*</, "", c); sub(/>.*/, "", c)
            if ((c in addr) && addr[c] != cur) calls[cur] = calls[cur] " " c
        }
        END {
            for (a in names) {
                n = split(names[a], ns, " ")
                for (i = 1; i <= n; i++) {
                    if (!(ns[i] in lib)) continue
                    if (a in frame) print "frame", ns[i], frame[a]
                    m = split(calls[a], cs, " ")
                    for (j = 1; j <= m; j++) print "edge", ns[i], cs[j]
                }
            }
        }' >"$bdir/helpers.graph"

    # Runtime frames (.su, function name after the last colon) and call edges
    # (.ci); then the worst chain from every public function.
    cat "$odir"/*.su | awk -F '\t' '{ n = $1; sub(/.*:/, "", n); print "su", n, $2, $3 }' >"$bdir/stack.graph"
    cat "$odir"/*.ci | awk '/^edge:/ { s = $0; sub(/.*sourcename: "/, "", s); sub(/".*/, "", s);
                                    d = $0; sub(/.*targetname: "/, "", d); sub(/".*/, "", d); sub(/.*:/, "", s); sub(/.*:/, "", d); print "edge", s, d }' >>"$bdir/stack.graph"
    cat "$bdir/helpers.graph" >>"$bdir/stack.graph"
    # With a states store, mdpm_rt_pair_dist calls through pair_fn.
    { cat "$bdir/stack.graph"; echo "edge mdpm_rt_pair_dist states_pair_dist"; } >"$bdir/stack-states.graph"
    grep -v '^mdpm__' "$bdir/defined.syms" >"$bdir/public.syms"
    stack_awk='
        $1 == "su" { frame[$2] = $3; kind[$2] = $4; known[$2] = 1 }
        $1 == "frame" && !($2 in known) { frame[$2] = $3; known[$2] = 1; helper[$2] = 1 }
        $1 == "edge" { key = $2 SUBSEP $3; if (!(key in seen)) { seen[key] = 1; ncall[$2]++; callee[$2, ncall[$2]] = $3 } }
        function worst(f,    i, c, w, best, bp) {
            if (f in memo) return memo[f]
            if (f in busy) { recursion = recursion " " f; return 0 }
            if (!(f in known)) unknown = unknown " " f
            busy[f] = 1
            best = 0; bp = ""
            for (i = 1; i <= ncall[f]; i++) {
                c = callee[f, i]
                w = worst(c)
                if (w > best) { best = w; bp = path[c] }
            }
            delete busy[f]
            memo[f] = frame[f] + best
            path[f] = f "(" frame[f] ")" (bp != "" ? " > " bp : "")
            return memo[f]
        }
        END {
            while ((getline s < pubfile) > 0) pub[++np] = s
            while ((getline s < statesfile) > 0) instates[s] = 1
            wf = 0
            for (f in frame) if (!(f in helper) && frame[f] + 0 > wf) { wf = frame[f] + 0; wn = f }
            printf "  worst stack frame: %s, %d bytes (.su)\n", wn, wf
            printf "  worst call chain per public function (bytes; frames along the deepest path):\n"
            max = 0
            for (i = 1; i <= np; i++) {
                w = worst(pub[i])
                if (!(pub[i] in instates) && w > max) { max = w; mp = pub[i] }
                if (w > smax) { smax = w; sp = pub[i] }
                if (ncall[pub[i]] > 0 || frame[pub[i]] > 0)
                    printf "    %-22s %4d  %s\n", pub[i], w, path[pub[i]]
            }
            if (mode == "states") printf "  worst public call chain, states store: %s, %d bytes\n", sp, smax
            else printf "  worst public call chain, pairs-only: %s, %d bytes\n", mp, max
            for (f in kind) if (kind[f] != "static") printf "  ERROR: %s has a %s stack frame\n", f, kind[f]
            if (recursion != "") printf "  ERROR: recursion through%s\n", recursion
            if (unknown != "") printf "  note: no frame known for%s (counted as 0)\n", unknown
            if (budget > 0 && max > budget) printf "  ERROR: stack %d bytes > budget %d\n", max, budget
            if (mode == "states") exit
        }'
    awk -v pubfile="$bdir/public.syms" -v statesfile="$bdir/states.syms" -v mode=pairs \
        -v budget="$([ "$t" = cortex-m4f ] && echo "$STACK_BUDGET" || echo 0)" "$stack_awk" "$bdir/stack.graph" | tee "$bdir/stack.txt"
    echo "  with the states store (mdpm_rt_pair_dist > states_pair_dist through pair_fn):"
    awk -v pubfile="$bdir/public.syms" -v statesfile="$bdir/states.syms" -v mode=states -v budget=0 \
        "$stack_awk" "$bdir/stack-states.graph" | grep -E 'mdpm_rt_(classify|query|open_states|pair_dist) |states store' | tee "$bdir/stack-states.txt"
    errors=$((errors + $(grep -c 'ERROR' "$bdir/stack.txt" || true)))
done

for s in $skipped; do echo "skipped: $s not found"; done
if [ "$errors" -gt 0 ]; then
    echo "size-report: $errors error(s)"
    exit 1
fi
echo "size-report: all budgets met (cortex-m4f: pairs-only flash <= $FLASH_BUDGET B, states.c <= $STATES_BUDGET B, goals.c <= $GOALS_BUDGET B, pairs-only stack <= $STACK_BUDGET B, no .data/.bss; no forbidden symbols)"

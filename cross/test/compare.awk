# SPDX-License-Identifier: MIT
# compare.awk -- check one case of a target's test-image output against the
# host's answer.  POSIX awk (mawk is enough).
#
#   awk -v name=CASE -v target=TARGET -v tol=1e-5 -v bound=B -f compare.awk \
#       CASE.classify CASE.query TARGET.log
#
# CASE.classify: `mdpm classify` (header, then state, argmax, p_0 .. p_{m-1});
# CASE.query: `mdpm query` (one state); TARGET.log: the image's output
# (cross/test/main.c: "s CASE STATE ARGMAX PI_HEX... VAR_HEX", "q CASE STATE").
# Prints two lines, "PASS ..." or "FAIL ...", for classification and query,
# each followed by indented details on failure.
#
# Classification passes when every state is present, its argmax equals the
# host's (or another action the host's printed probabilities tie with it) and every probability p satisfies |p_target - p_host| <= tol * p_host
# (relative: all terms of the kernel sum are positive, so there is no
# cancellation and small probabilities are as accurate as large ones).

function hexval(h,    i, v) {
    v = 0
    h = tolower(h)
    for (i = 1; i <= length(h); i++)
        v = v * 16 + index("0123456789abcdef", substr(h, i, 1)) - 1
    return v
}

# IEEE-754 bits (8 hex digits: binary32, 16: binary64) to a number; "nan"
# for NaN and infinities.
function bits2real(h,    hi, lo, s, e, f, v) {
    if (length(h) == 8) {
        hi = hexval(h)
        s = hi >= 2147483648
        if (s) hi -= 2147483648
        e = int(hi / 8388608)
        f = hi - e * 8388608
        if (e == 255) return "nan"
        v = e == 0 ? f * 2 ^ (-149) : (1 + f / 8388608) * 2 ^ (e - 127)
    } else if (length(h) == 16) {
        hi = hexval(substr(h, 1, 8))
        lo = hexval(substr(h, 9, 8))
        s = hi >= 2147483648
        if (s) hi -= 2147483648
        e = int(hi / 1048576)
        f = (hi - e * 1048576) * 4294967296 + lo
        if (e == 2047) return "nan"
        v = e == 0 ? f * 2 ^ (-1074) : (1 + f / 4503599627370496) * 2 ^ (e - 1023)
    } else {
        return "nan"
    }
    return s ? -v : v
}

function abs(x) { return x < 0 ? -x : x }

FNR == 1 { file++ }

file == 1 && FNR == 1 { host_m = NF - 2; next }
file == 1 && NF >= 3 {
    host_n++
    host_best[$1] = $2
    for (a = 0; a < host_m; a++) host_p[$1, a] = $(a + 3) + 0
    next
}
file == 2 && NF { host_q = $1; next }
file == 3 && $1 == "case" && $2 == name { opened = $4 == "0" ? 1 : 0; open_rc = $4 }
file == 3 && $1 == "s" && $2 == name {
    x = $3
    t_seen[x] = 1
    t_best[x] = $4
    t_m[x] = NF - 5
    for (a = 0; a < NF - 5; a++) t_p[x, a] = bits2real($(a + 5))
}
file == 3 && $1 == "q" && $2 == name { t_q = $3 }
file == 3 && $1 == "err" && $2 == name { errs = errs "\n    target self-check: " $0 }

END {
    ok = 1
    detail = ""
    maxrel = 0
    ties = 0
    if (host_n == 0) {
        ok = 0
        detail = detail "\n    no host answer (empty " name ".classify)"
    }
    if (!opened) {
        ok = 0
        detail = detail "\n    the target did not open the metric (rc " (open_rc == "" ? "none: no output" : open_rc) ")"
    }
    for (x = 0; x < host_n && opened; x++) {
        if (!(x in t_seen)) {
            ok = 0
            detail = detail "\n    state " x ": missing from the target's output"
            continue
        }
        if (t_m[x] != host_m) {
            ok = 0
            detail = detail "\n    state " x ": " t_m[x] " probabilities, host has " host_m
            continue
        }
        hb = host_best[x]
        # '?': the host saw a tie at the top; the runtime returns its lowest index
        if (hb == "?") {
            hb = 0
            for (a = 1; a < host_m; a++) if (host_p[x, a] > host_p[x, hb]) hb = a
        }
        # exact ties on the host (equal printed probabilities): argmax is the
        # lowest index on the target, while the host may break the tie (the
        # goal member: by the kernel); any of the tied actions is the answer
        tied = 0
        for (a = 0; a < host_m; a++)
            if (a != hb && host_p[x, a] == host_p[x, hb]) { tied = 1; if (t_best[x] == a) hb = a }
        ties += tied
        if (t_best[x] != hb) {
            ok = 0
            tb = t_best[x]
            detail = detail sprintf("\n    state %d: argmax %s, host %s (host p %.9g vs %.9g)", x, tb, hb, host_p[x, tb], host_p[x, hb])
            if (abs(host_p[x, tb] - host_p[x, hb]) <= tol * host_p[x, hb])
                detail = detail " -- a near-tie below the float tolerance: pick a demonstration without one"
        }
        for (a = 0; a < host_m; a++) {
            t = t_p[x, a]
            h = host_p[x, a]
            if (t == "nan") {
                ok = 0
                detail = detail sprintf("\n    state %d action %d: NaN or infinity", x, a)
                continue
            }
            err = abs(t - h)
            rel = h > 0 ? err / h : (err > 0 ? 1 : 0)
            if (rel > maxrel) maxrel = rel
            if (rel > tol) {
                ok = 0
                detail = detail sprintf("\n    state %d action %d: p %.9g, host %.9g, relative error %.3g > %g", x, a, t, h, rel, tol)
            }
        }
    }
    printf "%s %s %s classify: %d states, %d exact ties, max relative error %.2e (tolerance %g, a-priori bound %.2e)%s%s\n", \
        ok ? "PASS" : "FAIL", target, name, host_n, ties, maxrel, tol, bound, detail, errs
    if (host_q == "")
        printf "FAIL %s %s query: no host answer\n", target, name
    else if (t_q == "")
        printf "FAIL %s %s query: missing from the target's output (host %s)\n", target, name, host_q
    else
        printf "%s %s %s query: state %s, host %s\n", t_q == host_q ? "PASS" : "FAIL", target, name, t_q, host_q
}

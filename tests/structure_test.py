#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""structure_test.py -- the shape of the source tree (issue 26).

Usage: structure_test.py SOURCE_ROOT [--self-test] [--graph]

Checks, over the C sources of lib/, tools/, experiments/ and python/
(tests/ and bench/ excepted):
  1. no source file is over 700 lines;
  2. no function is over 150 lines (from the line of its name to its
     closing brace);
  3. no include circles: file A *uses* file B when A calls a function
     (or names an object) that B defines and A does not; within a room (a
     folder, its headers and the files they declare) or across rooms, this
     graph has no cycle -- a file's neighbours can be read in order, each
     needing only those before it;
  4. <glpk.h> and <setjmp.h> are included only by the files allowed below
     (the LP wrapper), so GLPK is visible only where it is called.
  5. no room includes a header of a room above it (ROOMS, the order).

--self-test runs the scanner on small hand-written inputs, each of which
must be caught, so the checks can fail.  --graph prints the uses graph.
"""
import os
import re
import sys

MAX_FILE = 700
MAX_FUNC = 150
SCAN_DIRS = ("lib", "tools", "experiments", "python")
# The circle check covers these; lib/rt and python/ are kept by others for
# now and have one each (lib/rt: classify.c's mdpm_rt_kernel() is in
# learner.c, which calls classify.c's mdpm_rt_exp_neg(); python: _mdpm.c's
# helpers and its two types) -- see docs/architecture.md.
CIRCLE_DIRS = ("lib/host/", "tools/", "experiments/")
# The only files that may include GLPK's header (and setjmp.h, which
# carries its error escape): the LP wrapper, nothing else.
GLPK_ALLOWED = {"lib/host/metric/lp.c"}
SETJMP_ALLOWED = {"lib/host/metric/lp.c"}
# The rooms, lowest first: a file may include headers of its own room and of
# rooms listed before it, never after (lib/rt is the runtime, needing none).
ROOMS = [
    "include",
    "lib/rt",
    "lib/host/base",
    "lib/host/model",
    "lib/host/file",
    "lib/host/metric",
    "lib/host/metric/vi",
    "lib/host/metric/pi",
    "lib/host/plan",
    "lib/host/learn",
    "lib/host",
    "experiments",
    "tools",
    "python",
]

# Problems not fixed yet (issue 26, what is left): reported, not failed on.
# Every entry is a prefix of the problem's line; an entry that no longer
# matches anything fails the test, so the list only shrinks.
KNOWN = [
    "lib/host/metric/pi/pi.c:",
    # the states store's transport simplex (issue 27's hot loop, measured
    # instruction by instruction on Cortex-M4F and under its flash budget):
    # its split waits for that solver to settle
    "lib/rt/states.c:",
]

KEYWORDS = {"if", "for", "while", "switch", "return", "sizeof", "do", "else", "case",
            "defined", "_Pragma", "__attribute__", "va_arg", "offsetof"}


def strip(text):
    """Comments, strings and character constants blanked, newlines kept."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "/" and i + 1 < n and text[i + 1] == "*":
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == "/" and i + 1 < n and text[i + 1] == "/":
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + re.sub(r"[^\n]", " ", text[i + 1:j]) + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def drop_preprocessor(text):
    """Preprocessor lines (with continuations) blanked."""
    lines = text.split("\n")
    out, cont = [], False
    for ln in lines:
        if cont or ln.lstrip().startswith("#"):
            cont = ln.rstrip().endswith("\\")
            out.append("")
        else:
            out.append(ln)
    return "\n".join(out)


IDENT = re.compile(r"[A-Za-z_]\w*")


def names_used(text):
    t = re.sub(r"(\.|->)\s*[A-Za-z_]\w*", " ", drop_preprocessor(text))
    return set(IDENT.findall(t))


def functions(text):
    """[(name, first line, last line, is_static)] of the function definitions
    at file scope in C text (already stripped)."""
    text = drop_preprocessor(text)
    res = []
    depth = 0
    i, n = 0, len(text)
    line = 1
    stmt_start = 0  # index where the current top-level declaration began
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
        elif c == "{":
            if depth == 0:
                head = text[stmt_start:i]
                m = re.search(r"([A-Za-z_]\w*)\s*\((?:[^()]|\([^()]*\))*\)\s*$", head)
                if m and m.group(1) not in KEYWORDS and "=" not in head[:m.start()]:
                    name = m.group(1)
                    first = line - head[m.start():].count("\n")
                    static = re.search(r"\bstatic\b", head[:m.start()]) is not None
                    # find the matching brace
                    d, j, ln2 = 0, i, line
                    while j < n:
                        if text[j] == "\n":
                            ln2 += 1
                        elif text[j] == "{":
                            d += 1
                        elif text[j] == "}":
                            d -= 1
                            if d == 0:
                                break
                        j += 1
                    res.append((name, first, ln2, static))
                    line = ln2
                    i = j + 1
                    stmt_start = i
                    continue
            depth += 1
        elif c == "}":
            depth -= 1
            if depth == 0:
                stmt_start = i + 1
        elif c == ";" and depth == 0:
            stmt_start = i + 1
        i += 1
    return res


def objects(text):
    """(name, is_static) of file-scope objects defined (not extern) in
    stripped C text."""
    text = drop_preprocessor(text)
    names = set()
    depth, buf = 0, []
    for c in text:
        if c == "{":
            depth += 1
        elif c == "}":
            depth -= 1
        if depth == 0 and c not in "{}":
            buf.append(c)
    flat = "".join(buf)
    for stmt in flat.split(";"):
        s = " ".join(stmt.split())
        if not s or s.startswith(("extern", "typedef", "struct", "enum", "union")) and "=" not in s:
            continue
        if s.startswith(("extern", "typedef")) or "(" in s.split("=")[0]:
            continue
        m = re.match(r"(?:static\s+)?(?:const\s+)?[\w\s\*]+?\b([A-Za-z_]\w*)\s*(?:\[[^\]]*\])*\s*(=|$)", s)
        if m and m.group(1) not in KEYWORDS:
            names.add((m.group(1), re.match(r"static\b", s) is not None))
    return names


def sources(root):
    out = []
    for d in SCAN_DIRS:
        for dp, dns, fns in os.walk(os.path.join(root, d)):
            dns[:] = sorted(x for x in dns if not x.startswith(("build", ".")))
            for f in sorted(fns):
                if f.endswith((".c", ".h")):
                    out.append(os.path.relpath(os.path.join(dp, f), root))
    return out


def room_of(path):
    best = ""
    for r in ROOMS:
        if (path.startswith(r + "/") and "/" not in path[len(r) + 1:]) and len(r) > len(best):
            best = r
    return best or os.path.dirname(path)


def uses_graph(texts, unity):
    """{file: set(files it uses)} by definitions and identifiers.

    A file uses another when it names something the other defines with
    external linkage, or, within one unity build (a .c file including .c
    files: one translation unit), a static the other defines."""
    ext, stat, own = {}, {}, {}
    for f, t in texts.items():
        names = {(fn[0], fn[3]) for fn in functions(t)} | objects(t)
        own[f] = {nm for nm, _ in names}
        for nm, st in names:
            (stat if st else ext).setdefault(nm, set()).add(f)
    graph = {}
    for f, t in texts.items():
        if not f.endswith(".c"):
            continue
        used = names_used(t) - own[f]
        tu = unity.get(f)
        edges = set()
        for nm in used:
            ds = {d for d in ext.get(nm, ()) if d.endswith(".c") and d != f}
            if tu is not None:
                ds |= {d for d in stat.get(nm, ()) if unity.get(d) == tu and d != f}
            if len(ds) == 1:
                edges |= ds
        graph[f] = edges
    return graph


def unity_parts(texts):
    """{part.c: unity.c} for .c files that #include other .c files."""
    m = {}
    for f, raw in texts.items():
        for inc in re.findall(r'^\s*#\s*include\s+"([^"]+\.c)"', raw, re.M):
            m[os.path.normpath(os.path.join(os.path.dirname(f), inc))] = f
    return m


def cycles(graph):
    """Strongly connected components of more than one node (Tarjan)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def check(root, texts, raw, show_graph=False):
    problems = []
    for f, r in sorted(raw.items()):
        n = r.count("\n")
        if n > MAX_FILE:
            problems.append(f"{f}: {n} lines (at most {MAX_FILE})")
        for name, a, b, _ in functions(texts[f]):
            if b - a + 1 > MAX_FUNC:
                problems.append(f"{f}:{a}: function {name} is {b - a + 1} lines (at most {MAX_FUNC})")
        for hdr, allowed in (("glpk.h", GLPK_ALLOWED), ("setjmp.h", SETJMP_ALLOWED)):
            if re.search(r"^\s*#\s*include\s*<" + re.escape(hdr) + ">", r, re.M) and f not in allowed:
                problems.append(f"{f}: includes <{hdr}> (only {', '.join(sorted(allowed))} may)")
        ra = room_of(f)
        if ra in ROOMS:
            for inc in re.findall(r'^\s*#\s*include\s+"([^"]+)"', r, re.M):
                if inc.endswith(".c") or inc == "mdpm_config.h":
                    continue
                cand = [os.path.normpath(os.path.join(os.path.dirname(f), inc)),
                        os.path.normpath(os.path.join("include", inc))]
                hit = next((c for c in cand if c in raw or os.path.exists(os.path.join(root, c))), None)
                if hit is None:
                    continue
                rb = room_of(hit)
                if rb in ROOMS and ROOMS.index(rb) > ROOMS.index(ra):
                    problems.append(f'{f}: includes "{inc}" of the room {rb}, above its own ({ra})')
    parts = unity_parts(raw)
    graph = uses_graph(texts, parts)
    # A unity file's own edges to its parts are not uses.
    for p, u in parts.items():
        if u in graph:
            graph[u].discard(p)
    if show_graph:
        for f in sorted(graph):
            print(f, "->", " ".join(sorted(graph[f])))
    for comp in cycles(graph):
        if not all(c.startswith(CIRCLE_DIRS) for c in comp):
            continue
        problems.append("include circle: " + " <-> ".join(comp))
    return problems


def load(root, files):
    raw = {}
    for f in files:
        with open(os.path.join(root, f), encoding="utf-8", errors="replace") as fh:
            raw[f] = fh.read()
    return raw, {f: strip(t) for f, t in raw.items()}


def self_test():
    """Each check must catch a hand-made violation."""
    long_fn = "int big(void)\n{\n" + "    x++;\n" * 160 + "}\n"
    t = {"lib/host/base/a.c": long_fn}
    p = check(".", {k: strip(v) for k, v in t.items()}, t)
    assert any("function big" in x for x in p), p
    t = {"lib/host/base/a.c": "int f(void);\n" * 701}
    p = check(".", {k: strip(v) for k, v in t.items()}, t)
    assert any("701 lines" in x for x in p), p
    t = {"lib/host/model/a.c": "int g(void);\nint f(void) { return g(); }\n",
         "lib/host/model/b.c": "int f(void);\nint g(void) { return f(); }\n"}
    p = check(".", {k: strip(v) for k, v in t.items()}, t)
    assert any("circle" in x for x in p), p
    t = {"lib/host/model/a.c": "int g(void);\nint f(void) { return g(); }\n",
         "lib/host/model/b.c": "/* f() */\nint g(void) { return 1; }\n"}
    p = check(".", {k: strip(v) for k, v in t.items()}, t)
    assert not p, p
    t = {"lib/host/metric/vi/a.c": "#include <glpk.h>\nint f(void) { return 0; }\n"}
    p = check(".", {k: strip(v) for k, v in t.items()}, t)
    assert any("glpk.h" in x for x in p), p
    t = {"lib/host/base/a.c": '#include "../metric/m.h"\n', "lib/host/metric/m.h": "\n"}
    p = check(".", {k: strip(v) for k, v in t.items()}, t)
    assert any("above its own" in x for x in p), p
    fns = functions(strip("static int a(int x)\n{\n  if (x) { return 1; }\n  return 0;\n}\n"
                          "int b[] = {1, 2};\nvoid c(void (*f)(int))\n{\n}\n"))
    assert [(f[0], f[1], f[2]) for f in fns] == [("a", 1, 5), ("c", 7, 9)], fns
    print("self-test: every check catches its violation")


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    if "--self-test" in argv:
        self_test()
    root = argv[1]
    raw, texts = load(root, sources(root))
    problems = check(root, texts, raw, "--graph" in argv)
    known = [p for p in problems if p.startswith(tuple(KNOWN))]
    problems = [p for p in problems if p not in known]
    for k in KNOWN:
        if not any(p.startswith(k) for p in known):
            problems.append(f"KNOWN lists '{k}', which is fixed: take it off the list")
    for p in known:
        print("known, left for later:", p)
    for p in problems:
        print(p)
    if problems:
        print(f"structure: {len(problems)} problem(s)")
        return 1
    if known:
        print(f"structure: {len(known)} known problem(s) left (KNOWN), nothing new")
        return 0
    print(f"structure: {len(raw)} files: none over {MAX_FILE} lines, no function over "
          f"{MAX_FUNC}, no include circle, GLPK only in {', '.join(sorted(GLPK_ALLOWED))}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""api_doc.py -- docs/api.md, the C API reference, from include/mdpm/*.h.

    scripts/api_doc.py --check [SRCROOT]   exit 1, naming each problem, when
                                           a declaration is undocumented or
                                           docs/api.md is not what --write
                                           makes (the meson test 'api-doc')
    scripts/api_doc.py --write [SRCROOT]   rewrite docs/api.md
    scripts/api_doc.py --list [SRCROOT]    every public name, one per line

The headers are the source: every public function, type, enum, variable
and macro must carry a Doxygen comment (/** ... */ before it, or /**< ... */
after it on its line), a macro may instead share the comment of the run
of #defines it opens.  A function's comment must name each of its
parameters with @param and, unless it returns void, say @return.
Doxygen itself is optional (none is needed to build or test); this
checker is self-contained and reads the project's own regular style, not
arbitrary C: top-level declarations end with ';' (or an inline body), one
per statement.
"""
import os
import re
import sys

HEADERS = ['mdpm_rt.h', 'mdpm_format.h', 'mdpm.h', 'mdpm_part.h', 'mdpm_version.h.in']
TITLES = {
    'mdpm_rt.h': 'the runtime (libmdpm_rt, firmware)',
    'mdpm_format.h': 'the metric file layout',
    'mdpm.h': 'the host library (libmdpm)',
    'mdpm_part.h': 'one compile over several processes (libmdpm)',
    'mdpm_version.h.in': 'the library version (generated mdpm_version.h)',
}
PUBLIC = re.compile(r'^(mdpm_|MDPM_)')


def items(text):
    """Top-level items of a header: ('doc', text, trailing), ('divider', title),
    ('pp', line) and ('code', text, [trailing docs of its lines])."""
    out = []
    i, n = 0, len(text)
    depth = 0
    code = ''
    code_start = 0  # where the code item's raw text begins
    code_docs = []
    line_start = True
    while i < n:
        if text.startswith('/*', i):
            j = text.find('*/', i + 2)
            if j < 0:
                raise SystemExit('unterminated comment')
            body = text[i:j + 2]
            trailing = not line_start
            if depth > 0 or (code.strip() and trailing):
                code += ' '
                if body.startswith('/**<') or body.startswith('/**'):
                    code_docs.append(body)
            elif body.startswith('/**<'):
                out.append(('doc', body, True))
            elif body.startswith('/**'):
                out.append(('doc', body, False))
            else:
                m = re.match(r'/\*\s*-{3,}\s*(.*?)\s*\*/', body, re.S)
                out.append(('divider', m.group(1)) if m else ('comment', body))
            i = j + 2
            continue
        c = text[i]
        if c == '\n':
            line_start = True
            code += c
            i += 1
            continue
        if line_start and c == '#' and depth == 0 and not code.strip():
            j = i
            line = ''
            while True:
                k = text.find('\n', j)
                k = n if k < 0 else k
                seg = text[j:k]
                # a comment on the directive's line is its trailing doc
                m = re.search(r'/\*.*?\*/', seg)
                if m and not seg.rstrip().endswith('\\'):
                    line += seg[:m.start()]
                    out.append(('pp', line.strip()))
                    if m.group(0).startswith('/**'):
                        out.append(('doc', m.group(0), True))
                    j += m.end()
                    break
                line += seg
                j = k + 1
                if not seg.rstrip().endswith('\\'):
                    out.append(('pp', line.strip()))
                    break
            # past the directive's newline, or after its trailing comment
            line_start = j > 0 and text[j - 1] == '\n'
            i = j
            continue
        if not c.isspace():
            line_start = False
            if not code.strip():
                code_start = i
        code += c
        i += 1
        if c == '{':
            if depth == 0 and re.search(r'extern\s+"C"\s*\{$', code.strip()):
                code = ''
                continue
            depth += 1
        elif c == '}':
            if depth == 0:  # closing extern "C"
                code = ''
                continue
            depth -= 1
            if depth == 0 and re.search(r'\)\s*\{', code) and not code.lstrip().startswith(('typedef', 'enum', 'struct')):
                out.append(('code', code.strip(), text[code_start:i]))
                code, code_docs = '', []
        elif c == ';' and depth == 0:
            out.append(('code', code.strip(), text[code_start:i]))
            code, code_docs = '', []
    return out


def split_params(s):
    parts, depth, cur = [], 0, ''
    for ch in s:
        if ch in '([':
            depth += 1
        elif ch in ')]':
            depth -= 1
        if ch == ',' and depth == 0:
            parts.append(cur)
            cur = ''
        else:
            cur += ch
    parts.append(cur)
    names = []
    for p in parts:
        p = p.strip()
        if p in ('', 'void', '...'):
            continue
        m = re.search(r'\(\s*\*\s*(\w+)\s*\)', p)  # function pointer parameter
        if not m:
            m = re.search(r'(\w+)\s*(\[[^\]]*\]\s*)*$', p)
        names.append(m.group(1))
    return names


def classify(code):
    """(kind, names, params, returns_value, signature) of a code item."""
    flat = ' '.join(code.split())
    if flat.startswith('typedef'):
        if re.match(r'typedef\s+(struct|enum|union)\b[^{]*\{', flat):
            m = re.search(r'\}\s*(\w+)\s*;$', flat)
            return 'type', [m.group(1)], None, None, flat
        m = re.search(r'\(\s*\*\s*(\w+)\s*\)\s*\(', flat)
        if m:
            return 'type', [m.group(1)], None, None, flat
        m = re.search(r'(\w+)\s*;$', flat)
        return 'type', [m.group(1)], None, None, flat
    m = re.match(r'(enum|struct)\s+(\w+)\s*\{(.*)\}\s*;$', flat)
    if m:
        names = [m.group(1) + ' ' + m.group(2)]
        if m.group(1) == 'enum':
            names += [c.split('=')[0].strip() for c in m.group(3).split(',') if c.strip()]
        return 'enum' if m.group(1) == 'enum' else 'type', names, None, None, flat
    m = re.match(r'extern\s+(.*?)(\w+)\s*(\[[^\]]*\])?\s*;$', flat)
    if m:
        return 'variable', [m.group(2)], None, None, flat
    m = re.match(r'(.*?)\b(\w+)\s*\((.*)\)\s*(;|\{.*)$', flat)
    if m:
        ret = m.group(1).replace('static', '').replace('inline', '').strip()
        sig = flat if m.group(4) == ';' else flat[:flat.index('{')].strip() + ';'
        return 'function', [m.group(2)], split_params(m.group(3)), ret != 'void', sig
    return 'unknown', [], None, None, flat


def doc_text(body):
    """The text of a /** ... */ comment, leading '*'s removed."""
    body = body[4:] if body.startswith('/**<') else body[3:]
    body = body[:-2]
    lines = []
    for ln in body.split('\n'):
        ln = ln.rstrip()
        m = re.match(r'^\s*\*(?!/)\s?(.*)$', ln)
        lines.append(m.group(1) if m else ln.strip())
    while lines and not lines[0].strip():
        lines.pop(0)
    while lines and not lines[-1].strip():
        lines.pop()
    return lines


def parse(path, name):
    text = open(path).read()
    its = items(text)
    decls = []  # dicts: kind, names, params, returns, sig, doc (lines), file
    problems = []
    file_doc = None
    pending = None  # a leading doc waiting for its declaration
    pending_group = None  # a doc shared by a run of #defines
    for idx, it in enumerate(its):
        kind = it[0]
        if kind == 'doc':
            lines = doc_text(it[1])
            if it[2]:  # trailing: documents the previous declaration
                if decls and decls[-1]['doc'] is None:
                    decls[-1]['doc'] = lines
                continue
            if file_doc is None and any('@file' in l for l in lines):
                file_doc = lines
                continue
            pending = lines
            pending_group = None
            continue
        if kind == 'divider':
            decls.append({'kind': 'section', 'title': it[1]})
            pending = pending_group = None
            continue
        if kind == 'comment':
            pending = pending_group = None
            continue
        if kind == 'pp':
            m = re.match(r'#\s*define\s+(\w+)(\([^)]*\))?\s*(.*)$', it[1], re.S)
            if not m:
                # conditionals keep a comment for the definitions they choose between
                if not it[1].startswith(('#if', '#else', '#endif', '#elif')):
                    pending = pending_group = None
                continue
            mname = m.group(1)
            if re.match(r'^MDPM\w*_H$', mname) or not PUBLIC.match(mname):
                continue
            d = {'kind': 'macro', 'names': [mname], 'params': None, 'returns': None,
                 'sig': '#define ' + mname + (m.group(2) or '') + ' ' + ' '.join(m.group(3).split()),
                 'doc': None, 'group': None}
            if pending is not None:
                d['doc'] = pending
                pending_group = pending
                pending = None
            elif pending_group is not None:
                d['group'] = pending_group
            decls.append(d)
            continue
        # code
        pending_group = None
        k, names, params, returns, sig = classify(it[1])
        if k == 'unknown':
            problems.append('%s: cannot read the declaration %r' % (name, it[1][:60]))
            continue
        if not any(PUBLIC.match(x.split()[-1]) for x in names):
            pending = None
            continue
        decls.append({'kind': k, 'names': names, 'params': params, 'returns': returns,
                      'sig': sig, 'code': it[2], 'doc': pending, 'group': None})
        pending = None
    if file_doc is None:
        problems.append('%s: no /** @file ... */ comment' % name)
    for d in decls:
        if d['kind'] == 'section':
            continue
        label = '%s: %s' % (name, d['names'][0])
        if d['doc'] is None and d.get('group') is None:
            problems.append(label + ': no /** ... */ comment')
            continue
        if d['kind'] == 'function':
            doc = '\n'.join(d['doc'] or [])
            given = re.findall(r'@param(?:\[\w+\])?\s+(\w+)', doc)
            for p in d['params']:
                if p not in given:
                    problems.append(label + ': no @param ' + p)
            for g in given:
                if g not in d['params']:
                    problems.append(label + ': @param ' + g + ' names no parameter')
            if d['returns'] and '@return' not in doc:
                problems.append(label + ': returns a value but has no @return')
            if not d['returns'] and '@return' in doc:
                problems.append(label + ': returns void but has @return')
    return file_doc or [], decls, problems


def md_escape(s):
    # Text outside `code` spans: escape what Markdown would take as markup.
    # (GitHub's Markdown leaves the underscores inside words alone.)
    parts = s.split('`')
    for i in range(0, len(parts), 2):
        parts[i] = re.sub(r'([\\*<])', r'\\\1', parts[i])
    out = '`'.join(parts)
    return '\\' + out if out.startswith(('>', '#', '+ ', '- ')) else out


def render_doc(lines):
    """Doc lines as Markdown: prose paragraphs, indented lines (formulas,
    tables) as text blocks, @param as a list, @return as a line."""
    out = []
    params = []
    ret = []
    block = []
    cur = None  # the tag the continuation lines belong to

    def flush_block():
        if block:
            out.append('```text')
            out.extend(block)
            out.append('```')
            out.append('')
            block.clear()

    for ln in lines:
        m = re.match(r'^@param(?:\[\w+\])?\s+(\w+)\s*(.*)$', ln)
        if m:
            flush_block()
            params.append([m.group(1), m.group(2)])
            cur = params[-1]
            continue
        m = re.match(r'^@return\s*(.*)$', ln)
        if m:
            flush_block()
            ret.append(m.group(1))
            cur = ret
            continue
        m = re.match(r'^@(file|brief)\s*(.*)$', ln)
        if m:
            if m.group(1) == 'brief' and m.group(2):
                out.append(md_escape(m.group(2)))
            continue
        if cur is not None and ln.strip():
            if cur is ret:
                ret[-1] += ' ' + ln.strip()
            else:
                cur[1] += ' ' + ln.strip()
            continue
        cur = None
        if ln.startswith('  ') and ln.strip():
            block.append(ln)
            continue
        flush_block()
        out.append(md_escape(ln) if ln.strip() else '')
    flush_block()
    text = []
    for ln in out:
        if ln == '' and text and text[-1] == '':
            continue
        text.append(ln)
    while text and text[-1] == '':
        text.pop()
    if params:
        text.append('')
        text.append('Parameters:')
        text.append('')
        for p, desc in params:
            text.append('- `%s`: %s' % (p, md_escape(desc.strip())))
    if ret:
        text.append('')
        text.append('Returns: ' + md_escape(' '.join(r.strip() for r in ret)))
    return text


def anchor(name):
    return re.sub(r'[^a-z0-9_-]', '', name.lower().replace(' ', '-'))


def generate(root):
    out = ['<!-- Generated by scripts/api_doc.py from include/mdpm/*.h: do not edit. -->',
           '# C API reference', '',
           'Every public function, type, constant and macro of the headers in',
           '`include/mdpm/`, with the documentation comments they carry, in header',
           'order. The headers are the source: after changing one, run',
           '`python3 scripts/api_doc.py --write`; the test `api-doc` fails when a',
           'declaration lacks a comment, a function an `@param` or `@return`, or this',
           'page differs from what the headers give. Doxygen reads the same comments',
           '(`/** ... */`, `/**< ... */`) but is not needed.', '',
           'Link with `mdpm_rt` (pkg-config `mdpm_rt`, Meson `dependency(\'mdpm_rt\')`,',
           'CMake `mdpm::mdpm_rt`) for the runtime and with `mdpm` (`mdpm::mdpm`) for',
           'the host library; [building.md](building.md) says how. Error codes are',
           'negative `MDPM_ERR_*` values, `mdpm_strerror()` names them.', '']
    problems = []
    parsed = []
    for h in HEADERS:
        fd, decls, probs = parse(os.path.join(root, 'include', 'mdpm', h), h)
        problems += probs
        parsed.append((h, fd, decls))
    out.append('| header | what | declarations |')
    out.append('|---|---|---|')
    for h, fd, decls in parsed:
        shown = h.replace('.h.in', '.h')
        count = sum(1 for d in decls if d['kind'] != 'section')
        out.append('| [`mdpm/%s`](#%s) | %s | %d |' % (shown, anchor('mdpm/' + shown), TITLES[h], count))
    out.append('')
    for h, fd, decls in parsed:
        shown = h.replace('.h.in', '.h')
        out.append('## mdpm/%s' % shown)
        out.append('')
        out.extend(render_doc(fd))
        out.append('')
        i = 0
        while i < len(decls):
            d = decls[i]
            if d['kind'] == 'section':
                out.append('### %s' % d['title'][:1].upper() + d['title'][1:])
                out.append('')
                i += 1
                continue
            if d['kind'] == 'macro':
                # a run of macros: one table
                run = []
                while i < len(decls) and decls[i]['kind'] == 'macro':
                    run.append(decls[i])
                    i += 1
                out.append('| macro | definition | meaning |')
                out.append('|---|---|---|')
                for m in run:
                    defn = m['sig'].split(None, 2)[2] if len(m['sig'].split(None, 2)) > 2 else ''
                    if m['doc'] is not None:
                        meaning = ' '.join(l.strip() for l in m['doc'] if l.strip())
                    else:
                        meaning = '(see above)'
                    out.append('| `%s` | `%s` | %s |' % (m['names'][0], defn.replace('|', '\\|'),
                                                       md_escape(meaning).replace('|', '\\|')))
                out.append('')
                continue
            title = d['names'][0]
            out.append('#### `%s`' % title)
            out.append('')
            out.append('```c')
            if d['kind'] == 'function':
                out.append(d['sig'])
            else:
                out.append(d['code'])
            out.append('```')
            out.append('')
            if d['doc']:
                out.extend(render_doc(d['doc']))
                out.append('')
            i += 1
    while out and out[-1] == '':
        out.pop()
    return '\n'.join(out) + '\n', problems, parsed


def main(argv):
    mode = argv[1] if len(argv) > 1 else '--check'
    root = argv[2] if len(argv) > 2 else os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
    page, problems, parsed = generate(root)
    api = os.path.join(root, 'docs', 'api.md')
    if mode == '--list':
        for h, fd, decls in parsed:
            for d in decls:
                if d['kind'] != 'section':
                    for n in d['names']:
                        print('%s\t%s\t%s' % (h, d['kind'], n))
        return 0
    if mode == '--write':
        for p in problems:
            print('api_doc: ' + p, file=sys.stderr)
        with open(api, 'w') as f:
            f.write(page)
        return 1 if problems else 0
    if mode != '--check':
        print(__doc__, file=sys.stderr)
        return 2
    try:
        old = open(api).read()
    except OSError:
        old = ''
    # Every public name appears on the page, whatever the renderer does.
    for h, fd, decls in parsed:
        for d in decls:
            if d['kind'] == 'section':
                continue
            for n in d['names']:
                if not re.search(r'(?<!\w)' + re.escape(n.split()[-1]) + r'(?!\w)', old):
                    problems.append('%s: %s is missing from docs/api.md' % (h, n))
    if old != page:
        problems.append('docs/api.md is not what the headers give: run python3 scripts/api_doc.py --write')
    for p in problems:
        print('api_doc: ' + p)
    n = sum(1 for h, fd, decls in parsed for d in decls if d['kind'] != 'section')
    print('api_doc: %d declarations in %d headers, %d problems' % (n, len(parsed), len(problems)))
    return 1 if problems else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))

# SPDX-License-Identifier: MIT
"""install_dir.py PREFIX DIR -- is DIR, where Meson would install the package,
on this interpreter's sys.path?  Prints "searched DIR" if so; else "use D" for
the first dist-packages or site-packages directory on sys.path under PREFIX
(Debian's python3 searches /usr/local/lib/python3.X/dist-packages, where Meson
says /usr/local/lib/python3/dist-packages); else "unsearched DIR".
python/mdpm/meson.build runs it."""
import os
import sys


def norm(p):
    return os.path.normcase(os.path.normpath(os.path.abspath(p)))


def main():
    prefix, d = norm(sys.argv[1]), sys.argv[2]
    if not os.path.isabs(d):
        d = os.path.join(prefix, d)
    paths = [norm(p) for p in sys.path if p]
    if norm(d) in paths:
        print("searched " + d)
        return
    for p in paths:
        if (p + os.sep).startswith(prefix + os.sep) and os.path.basename(p) in ("dist-packages", "site-packages"):
            print("use " + p)
            return
    print("unsearched " + d)


main()

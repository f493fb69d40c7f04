# SPDX-License-Identifier: MIT
"""Run the Python package's tests under pytest; exit 77 (Meson's "skipped")
with the reason when pytest is not installed."""
import sys

try:
    import pytest
except ImportError:
    print("skipped: pytest is not installed (apt-get install python3-pytest)")
    sys.exit(77)

sys.exit(pytest.main(["-q", "-p", "no:cacheprovider", *sys.argv[1:]]))

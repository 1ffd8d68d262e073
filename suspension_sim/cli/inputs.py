"""Input files named on the command line: the user's own, or one the package ships.

A path that exists is used as given.  One that does not, but names a shipped
file (``scenarios/bench_sof_15s.toml``, ``bench_sof_15s.toml`` or just
``bench_sof_15s``), is taken from the package, so every shipped example runs
from any folder after ``pip install``.
"""
from __future__ import annotations

import sys

from .. import resources


def resolve(path: str, kinds: tuple[str, ...]) -> tuple[str, bool]:
    """``(path to read, whether it is the shipped copy)``; says so on stderr when it is."""
    found = resources.shipped(path, kinds)
    if found is None:
        return path, False
    print(f"using the shipped {found.parent.name}/{found.name}", file=sys.stderr)
    return str(found), True

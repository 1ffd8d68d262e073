"""``suspension-sim reproduce [thesis|paper|all] [--json OUT]``: the seeds' numbers beside ours."""
from __future__ import annotations

import json
import sys

from ..reproduce import format_table, reproduce


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="recompute the seeds' published results and compare")
    p.add_argument("which", nargs="?", default="all", choices=("thesis", "paper", "all"))
    p.add_argument("--json", help="also write the comparison as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    sections = reproduce(args.which, progress=lambda msg: print(f"... {msg}", file=sys.stderr, flush=True))
    print(format_table(sections))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({k: [r.to_json() for r in rows] for k, rows in sections.items()}, f, indent=1)
        print(f"wrote {args.json}")
    return 0

"""``suspension-sim reproduce [thesis|paper|all] [--markdown] [--json OUT]``: the seeds' numbers beside ours."""
from __future__ import annotations

import json
import sys

from ..reproduce import format_markdown, format_table, reproduce


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="recompute the seeds' published results and compare")
    p.add_argument("which", nargs="?", default="all", choices=("thesis", "paper", "all"))
    p.add_argument("--markdown", action="store_true", help="print Markdown tables (to paste) instead of plain text")
    p.add_argument("--json", help="also write the comparison as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    sections = reproduce(args.which, progress=lambda msg: print(f"... {msg}", file=sys.stderr, flush=True))
    print(format_markdown(sections) if args.markdown else format_table(sections))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({k: {"rules": s.rules, "rows": [r.to_json() for r in s.rows]} for k, s in sections.items()},
                      f, indent=1)
        print(f"wrote {args.json}", file=sys.stderr if args.markdown else sys.stdout)
    return 0

"""``suspension-sim report RUN.mcap [-o DIR] [--html]``: metrics (CSV, JSON), figures, a one-page summary
and, with ``--html``, one self-contained HTML file of a run log."""
from __future__ import annotations

from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("report", help="metrics table, figures and a one-page summary of a run log (MCAP)")
    p.add_argument("log", help="run log (MCAP), e.g. out/full_bump_50.mcap")
    p.add_argument("-o", "--output", metavar="DIR", help="output directory; default out/<log name>_report")
    p.add_argument("--html", action="store_true",
                   help="also write report.html: figures inline, tables, the scenario and the controller, one file")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..report import write_report
    out = Path(args.output) if args.output else Path("out") / f"{Path(args.log).stem}_report"
    files = write_report(args.log, out, html=args.html)
    print(f"wrote {len(files)} files to {out}:")
    for f in files:
        print(f"  {f.name}")
    return 0

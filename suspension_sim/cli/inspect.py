"""``suspension-sim inspect RUN.mcap [--quick]``: topics, duration, metadata, attachments and events of a run log.

The whole file is checked first (:func:`~suspension_sim.log.verify_log`: chunk, data-section and
summary CRCs, the summary against the records); a corrupt log is one line and exit code 2.
``--quick`` skips that check.
"""
from __future__ import annotations

from ..log import read_log


def register(sub) -> None:
    p = sub.add_parser("inspect", help="list a run log's topics, duration, metadata, attachments and events")
    p.add_argument("log", help="run log (MCAP), e.g. out/full_bump_50.mcap")
    p.add_argument("--quick", action="store_true",
                   help="skip checking the whole file (every chunk's CRC, the data section's and the summary's); "
                        "read only the summary, metadata, attachments and events")
    p.set_defaults(run=run)


def run(args) -> int:
    log = read_log(args.log, signals=False, verify=not args.quick)
    head = log.metadata.get("suspension_sim", {})
    sc = log.metadata.get("scenario", {})
    print(f"{args.log}: scenario {sc.get('name', '?')} ({sc.get('model', '?')}), "
          f"{len(log.slugs)} simulation(s), {log.duration:g} s, format version {head.get('format_version')}")
    print("topics:")
    w = max(len(t) for t in log.topics) if log.topics else 0
    for topic, count in sorted(log.topics.items()):
        print(f"  {topic:<{w}}  {count:7d} messages")
    print("metadata:")
    for name, record in log.metadata.items():
        if name == "scenario":
            record = {k: v for k, v in record.items() if k != "source"}
        if name == "run":
            record = {k: v for k, v in record.items() if k != "layout"}
        if name == "metrics":
            record = {k: f"{len(v)} bytes" for k, v in record.items()}
        items = ", ".join(f"{k}={_short(v)}" for k, v in record.items())
        print(f"  {name}: {items}")
    print("attachments:")
    for name, data in log.attachments.items():
        print(f"  {name} ({len(data)} bytes)")
    print("events:")
    n = 0
    for sl, events in log.events.items():
        for t, level, message in events:
            print(f"  {t:9.4f} s  {sl:<10} {_LEVELS.get(level, level)}  {message}")
            n += 1
    if not n:
        print("  (none)")
    return 0


_LEVELS = {0: "UNKNOWN", 1: "DEBUG", 2: "INFO", 3: "WARNING", 4: "ERROR", 5: "FATAL"}


def _short(v: str, n: int = 80) -> str:
    v = v.replace("\n", " ")
    return v if len(v) <= n else v[:n - 3] + "..."

"""Behaviour-unchanged check (issue #11): snapshot a checkout's outputs, compare two snapshots.

    python scripts/behaviour_snapshot.py snapshot DIR [--root CHECKOUT] [--only KIND ...]
    python scripts/behaviour_snapshot.py compare OLD NEW

``snapshot`` runs the checkout's own command line (``python -m suspension_sim``
with ``PYTHONPATH=CHECKOUT``, default the checkout holding this script), so it
works on any revision, before or after a refactor, and writes into DIR:

* ``reproduce.txt``: the ``reproduce all`` output (stdout);
* ``runs/<scenario>.mcap`` and ``runs/<scenario>.json``: every shipped scenario
  run (``run -o ... --json ...``), its MCAP log and metrics;
* ``artifacts/<spec>.json``: every shipped spec that has a shipped artifact,
  freshly synthesized (``synth -o``; ``controllers/`` is never written);
* ``campaigns/<campaign>/``: every shipped campaign, shrunk by :data:`SHRINK`
  (fewer interior points, fault levels, lags and beyond-polytope factors, a
  shorter duration; about a minute for all three), run on two local workers
  with ``--worst 1``: ``results.csv``, ``summary.txt``, ``worst/`` (MCAP logs
  and ``index.csv``), ``plots/``; the shrunk campaign file is ``campaign.toml``.

``compare OLD NEW`` prints one verdict line per item and exits 1 on any difference:

* reproduce text identical, but for its wall times (:data:`WALL_TIME`);
* each NEW MCAP (runs and worst-run logs) replays bit for bit with the
  running checkout (``replay``, exit 0 and "bit for bit"), and its messages
  (topic, schema, log and publish time, bytes) equal OLD's; its attachments
  and metadata equal OLD's except :data:`IGNORED_METADATA`;
* every text compared with each snapshot's checkout path (``DIR/ROOT``)
  replaced by ``<ROOT>``, so two checkouts in different folders compare;
* metrics JSON identical;
* each artifact identical except :data:`IGNORED_ARTIFACT_FIELDS`;
* campaign ``results.csv``: the same header and the same rows (as a
  multiset: two workers finish batches in either order), ``summary.txt``,
  ``worst/index.csv`` identical, the same plot file names (their pixels are
  not compared).
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import os
import re
import subprocess
import sys
import time
import tomllib
from pathlib import Path

# wall-clock or checkout-dependent, so they differ between any two runs:
IGNORED_ARTIFACT_FIELDS = (
    ("version",),              # the package version string: a refactor may bump it
    ("solver", "seconds"),     # the solver's wall time
)
# wall times in reproduce's text ("solver optimal in 3.42 s", "1010 solves in 74.4 s"): masked
WALL_TIME = re.compile(rb"\bin \d+(\.\d+)? s\b")
IGNORED_METADATA = (
    ("suspension_sim", "git_revision"),   # the checkout's commit, by construction different
    ("scenario", "file"),                 # the scenario's absolute path: in another checkout's folder
)

# campaign -> {table: {key: value}} (None for the top level); values replace the shipped ones
SHRINK = {
    "bench_sof_derating": {
        "timing": {"duration": 2.0},
        "points": {"interior": 1},
        "faults": {"efficiency": [1.0, 0.0]},
    },   # 2 controllers x 2 levels x 2 lags x 3 points + passive 2 x 3 = 30 simulations of 2 s
    "full_car_h2_vs_lqr": {
        "timing": {"duration": 0.4},
        "points": {"interior": 1},
        "faults": {"actuator": ["td"]},
    },   # 2 controllers x 2 fault cases x 18 points + passive 18 = 90 simulations of 0.4 s
    "quarter_beyond_polytope": {
        "timing": {"duration": 1.0},
        "points": {"interior": 1, "scale": [2.5], "beyond": {"M_s": [0.05, 10.0], "K_p": [10.0]}},
    },   # 4 controllers x 21 points = 84 simulations of 1 s
}
WORST = 1


# ---------------------------------------------------------------------------------------------- snapshot

def snapshot(out: Path, root: Path, only: set[str]) -> int:
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(root)}
    rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True).stdout.strip()
    (out / "REVISION").write_text(rev + "\n")
    (out / "ROOT").write_text(str(root) + "\n")   # compare substitutes it: paths into the checkout may differ
    failures = []

    def cli(*args: str, stdout=None, cwd: Path = out) -> int:
        start = time.perf_counter()
        res = subprocess.run([sys.executable, "-m", "suspension_sim", *args], cwd=cwd, env=env,
                             stdout=stdout if stdout is not None else subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
        print(f"  {' '.join(args[:2])}: exit {res.returncode}, {time.perf_counter() - start:.1f} s", flush=True)
        if res.returncode not in (0, 1):   # 1 = a simulation diverged / a check failed: still an output
            failures.append(f"{' '.join(args)}: exit {res.returncode}: {res.stderr.strip()[-500:]}")
        return res.returncode

    if not only or "reproduce" in only:
        print("reproduce all", flush=True)
        with open(out / "reproduce.txt", "w") as f:
            cli("reproduce", "all", stdout=f)
    if not only or "runs" in only:
        (out / "runs").mkdir(exist_ok=True)
        for path in sorted((root / "scenarios").glob("*.toml")):
            print(f"run {path.stem}", flush=True)
            cli("run", str(path), "-o", f"runs/{path.stem}.mcap", "--json", f"runs/{path.stem}.json", "-q")
    if not only or "artifacts" in only:
        (out / "artifacts").mkdir(exist_ok=True)
        for spec in sorted((root / "controllers").glob("*.toml")):
            if spec.with_suffix(".json").exists():
                print(f"synth {spec.stem}", flush=True)
                cli("synth", str(spec), "-o", f"artifacts/{spec.stem}.json")
    if not only or "campaigns" in only:
        for path in sorted((root / "campaigns").glob("*.toml")):
            print(f"campaign {path.stem}", flush=True)
            d = out / "campaigns" / path.stem
            d.mkdir(parents=True, exist_ok=True)
            (d / "campaign.toml").write_text(dump_toml(shrunk_campaign(path)))
            cli("campaign", str(d / "campaign.toml"), "-o", str(d), "--workers", "2", "--worst", str(WORST), "-q")
    for f in failures:
        print(f"FAILED {f}", file=sys.stderr)
    return 1 if failures else 0


def shrunk_campaign(path: Path) -> dict:
    """The shipped campaign with :data:`SHRINK` applied and its file paths made absolute."""
    data = tomllib.loads(path.read_text())
    for table, values in SHRINK.get(path.stem, {}).items():
        target = data if table is None else data.setdefault(table, {})
        target.update(values)
    if "scenario" in data:
        data["scenario"] = str((path.parent / data["scenario"]).resolve())
    data["controllers"] = [str((path.parent / c).resolve()) if c.endswith((".json", ".toml")) else c
                           for c in data.get("controllers", [])]
    return data


def dump_toml(data: dict) -> str:
    """TOML text for plain data (strings, numbers, booleans, lists of them, nested tables)."""
    lines: list[str] = []

    def table(d: dict, name: str) -> None:
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        tables = {k: v for k, v in d.items() if isinstance(v, dict)}
        if name and (scalars or not tables):
            lines.append(f"\n[{name}]")
        lines.extend(f"{_key(k)} = {_value(v)}" for k, v in scalars.items())
        for k, v in tables.items():
            table(v, f"{name}.{_key(k)}" if name else _key(k))

    table(data, "")
    return "\n".join(lines).lstrip() + "\n"


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return repr(v)
    if isinstance(v, float):   # repr round-trips; TOML spells the non-finite ones nan, inf
        return {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(repr(v), repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


# ---------------------------------------------------------------------------------------------- compare

class Verdicts:
    def __init__(self) -> None:
        self.bad = 0

    def say(self, ok: bool, item: str, detail: str = "") -> None:
        self.bad += not ok
        print(f"{'same' if ok else 'DIFFERENT':9s} {item}" + (f": {detail}" if detail else ""), flush=True)


ROOTS: dict[str, bytes] = {}   # snapshot dir -> its checkout's path, replaced by b"<ROOT>" before comparing


def _unrooted(data: bytes, snapshot: Path) -> bytes:
    for d, root in ROOTS.items():
        if snapshot.resolve().is_relative_to(d):
            return data.replace(root, b"<ROOT>")
    return data


def compare(old: Path, new: Path) -> int:
    v = Verdicts()
    for p in (old, new):
        if (p / "ROOT").exists():
            ROOTS[str(p.resolve())] = (p / "ROOT").read_text().strip().encode()
    for p in (old, new):
        rev = (p / "REVISION").read_text().strip() if (p / "REVISION").exists() else "?"
        print(f"{p}: revision {rev}")
    if (old / "reproduce.txt").exists() or (new / "reproduce.txt").exists():
        _same_file(v, old, new, "reproduce.txt", "reproduce all text (wall times masked)", WALL_TIME)
    for name in _names(old, new, "runs", "*.mcap"):
        _mcap(v, old / "runs" / name, new / "runs" / name, f"run {name}")
    for name in _names(old, new, "runs", "*.json"):
        _same_file(v, old, new, f"runs/{name}", f"metrics {name}")
    for name in _names(old, new, "artifacts", "*.json"):
        _artifact(v, old / "artifacts" / name, new / "artifacts" / name)
    for name in _names(old, new, "campaigns", "*"):
        _campaign(v, old / "campaigns" / name, new / "campaigns" / name, name)
    print(f"{'behaviour unchanged' if v.bad == 0 else f'{v.bad} difference(s)'}")
    return 1 if v.bad else 0


def _names(old: Path, new: Path, sub: str, pattern: str) -> list[str]:
    return sorted({p.name for d in (old, new) for p in (d / sub).glob(pattern)})


def _same_file(v: Verdicts, old: Path, new: Path, rel: str, item: str, mask: re.Pattern | None = None) -> None:
    a, b = old / rel, new / rel
    if not a.exists() or not b.exists():
        v.say(False, item, f"missing in {'OLD' if not a.exists() else 'NEW'}")
        return
    ta, tb = _unrooted(a.read_bytes(), a), _unrooted(b.read_bytes(), b)
    if mask is not None:
        ta, tb = mask.sub(b"in <wall time> s", ta), mask.sub(b"in <wall time> s", tb)
    if ta == tb:
        v.say(True, item)
        return
    la, lb = ta.decode().splitlines(), tb.decode().splitlines()
    first = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
    v.say(False, item, f"line {first + 1}: {la[first] if first < len(la) else '<end>'!r} -> "
                       f"{lb[first] if first < len(lb) else '<end>'!r}")


def _mcap(v: Verdicts, a: Path, b: Path, item: str) -> None:
    if not a.exists() or not b.exists():
        v.say(False, item, f"missing in {'OLD' if not a.exists() else 'NEW'}")
        return
    res = subprocess.run([sys.executable, "-m", "suspension_sim", "replay", str(b)], capture_output=True, text=True)
    replayed = res.returncode == 0 and "bit for bit" in res.stdout
    problems = [] if replayed else [f"replay: {(res.stdout + res.stderr).strip().splitlines()[:2]}"]
    ma, mb = _read_mcap(a), _read_mcap(b)
    if ma["messages"] != mb["messages"]:
        problems.append(_first_message_difference(ma["messages"], mb["messages"]))
    for part in ("metadata", "attachments"):
        if ma[part] != mb[part]:
            keys = sorted(k for k in set(ma[part]) | set(mb[part]) if ma[part].get(k) != mb[part].get(k))
            problems.append(f"{part} differ: {keys[:5]}")
    v.say(not problems, item, "; ".join(problems) if problems else
          f"replays bit for bit, {len(mb['messages'])} messages equal")


def _read_mcap(path: Path) -> dict:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        messages = [(ch.topic, sc.name if sc else None, sc.data if sc else None, m.log_time, m.publish_time,
                     bytes(m.data)) for sc, ch, m in reader.iter_messages(log_time_order=False)]
        f.seek(0)
        metadata = {}
        for m in reader.iter_metadata():
            metadata[m.name] = {k: _unrooted(val.encode(), path) for k, val in m.metadata.items()
                                if (m.name, k) not in IGNORED_METADATA}
        f.seek(0)
        attachments = {a.name: _unrooted(bytes(a.data), path) for a in reader.iter_attachments()}
    return {"messages": messages, "metadata": metadata, "attachments": attachments}


def _first_message_difference(a: list, b: list) -> str:
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return f"message {i} differs (topic {x[0]} at {x[3]} ns vs {y[0]} at {y[3]} ns)"
    return f"message counts differ: {len(a)} vs {len(b)}"


def _artifact(v: Verdicts, a: Path, b: Path) -> None:
    item = f"artifact {a.name}"
    if not a.exists() or not b.exists():
        v.say(False, item, f"missing in {'OLD' if not a.exists() else 'NEW'}")
        return
    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
    for j in (ja, jb):
        for path in IGNORED_ARTIFACT_FIELDS:
            d = j
            for k in path[:-1]:
                d = d.get(k, {})
            d.pop(path[-1], None)
    diffs = _json_differences(ja, jb, "")
    v.say(not diffs, item, ", ".join(diffs[:5]) if diffs else
          "identical except " + ", ".join(".".join(p) for p in IGNORED_ARTIFACT_FIELDS))


def _json_differences(a, b, where: str) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b), key=str)
                for d in (_json_differences(a.get(k, "<missing>"), b.get(k, "<missing>"), f"{where}.{k}"))]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _json_differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where or '.'}: {str(a)[:40]} -> {str(b)[:40]}"]


def _campaign(v: Verdicts, a: Path, b: Path, name: str) -> None:
    ra, rb = a / "results.csv", b / "results.csv"
    if not ra.exists() or not rb.exists():
        v.say(False, f"campaign {name} results.csv", f"missing in {'OLD' if not ra.exists() else 'NEW'}")
    else:
        ha, rows_a = _csv(ra, _unrooted(ra.read_bytes(), ra))
        hb, rows_b = _csv(rb, _unrooted(rb.read_bytes(), rb))
        if ha != hb:
            v.say(False, f"campaign {name} results.csv", f"headers differ: {sorted(set(ha) ^ set(hb))}")
        else:
            only_a = sorted(set(rows_a) - set(rows_b))
            same = sorted(rows_a) == sorted(rows_b)
            v.say(same, f"campaign {name} results.csv",
                  f"{len(rows_b)} rows equal" if same else
                  f"{len(rows_a)} vs {len(rows_b)} rows, {len(only_a)} OLD rows not in NEW, first job "
                  f"{only_a[0][0] if only_a else '?'}")
    _same_file(v, a.parent, b.parent, f"{name}/summary.txt", f"campaign {name} summary.txt")
    _same_file(v, a.parent, b.parent, f"{name}/worst/index.csv", f"campaign {name} worst/index.csv")
    for log in _names(a, b, "worst", "*.mcap"):
        _mcap(v, a / "worst" / log, b / "worst" / log, f"campaign {name} worst/{log}")
    pa, pb = ({p.name for p in (d / "plots").glob("*")} for d in (a, b))
    v.say(pa == pb, f"campaign {name} plots", f"{len(pb)} files, same names" if pa == pb else
          f"names differ: {sorted(pa ^ pb)}")


def _csv(path: Path, data: bytes) -> tuple[list[str], list[tuple]]:
    rows = list(csv.reader(io.StringIO(data.decode(), newline="")))
    return rows[0], [tuple(r) for r in rows[1:]]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("snapshot", help="write a checkout's outputs into DIR")
    s.add_argument("dir", type=Path)
    s.add_argument("--root", type=Path, default=Path(__file__).resolve().parent.parent,
                   help="the checkout to run (default: the one holding this script)")
    s.add_argument("--only", nargs="+", choices=("reproduce", "runs", "artifacts", "campaigns"), default=[])
    c = sub.add_parser("compare", help="compare two snapshots (replays NEW's logs with this checkout)")
    c.add_argument("old", type=Path)
    c.add_argument("new", type=Path)
    args = p.parse_args(argv)
    if args.command == "snapshot":
        return snapshot(args.dir.resolve(), args.root.resolve(), set(args.only))
    return compare(args.old, args.new)


if __name__ == "__main__":
    sys.exit(main())

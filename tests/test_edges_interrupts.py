"""Interrupts anywhere: SIGINT and SIGTERM at random moments of run, synth, campaign, report and reproduce.

Each trial starts the real command in a subprocess, over a previous output of
the same command, and sends one signal after a random delay that covers
start-up (imports, parsing), the loop, metrics and writing.  The delay counts
from the program's first line: the interpreter's own start-up before it (site
and its .pth files) keeps Python's default dispositions, which no program can
change.  It must end with
exit 130 (SIGINT) or 143 (SIGTERM), or 0 if it finished first; with no
traceback; and leave every output either complete (a log that reads back, with
its metadata and attachments) or exactly the previous file, and no temporary
file behind.
"""
import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from campaign_files import quarter_campaign
from scenario_files import REPO, artifact, lift_off
from suspension_sim.log import read_log

pytestmark = [pytest.mark.harness]

SIGNALS = (signal.SIGINT, signal.SIGTERM)
CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
HANG = 120.0   # s: a command that has not ended this long after its signal hangs


def _env():
    return dict(os.environ, PYTHONPATH=str(REPO), RUST_BACKTRACE="1")


def _command(*argv):
    return [sys.executable, "-m", "suspension_sim", *argv]


def _program_started(proc, timeout: float = 120.0) -> None:
    """Wait until ``proc`` runs the program's first line (``suspension_sim._entry``): it then catches
    SIGTERM, which the interpreter alone never does (``SigCgt`` in ``/proc/PID/status``).  Before that the
    interpreter is still starting (``site`` and its ``.pth`` files, seconds on a loaded machine): a signal
    there meets Python's own defaults, which no program can change."""
    bit = 1 << (signal.SIGTERM - 1)
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        try:
            status = Path(f"/proc/{proc.pid}/status").read_text()
        except OSError:
            return
        caught = next((int(line.split()[1], 16) for line in status.splitlines() if line.startswith("SigCgt:")), 0)
        if caught & bit:
            return
        time.sleep(0.002)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _temporaries(folder: Path) -> list[str]:
    return [str(p) for p in folder.rglob("*.tmp")]


def _log_is_complete(path: Path) -> str | None:
    """None if ``path`` is a finished, readable log with its records; else what is wrong."""
    try:
        log = read_log(path)
    except Exception as exc:   # noqa: BLE001 - any failure to read is the finding
        return f"unreadable: {exc}"
    if "run" not in log.metadata or "scenario" not in log.metadata or not log.attachments:
        return "no metadata or attachments"
    return None


def _check_run(folder: Path, before: dict) -> str | None:
    out = folder / "run.mcap"
    if out.read_bytes() == before["run.mcap"]:
        return None
    return _log_is_complete(out)


def _check_json(name):
    def check(folder: Path, before: dict) -> str | None:
        path = folder / name
        if not path.exists():
            return None if name not in before else "the previous file is gone"
        data = path.read_bytes()
        if data == before.get(name):
            return None
        try:
            json.loads(data)
        except ValueError as exc:
            return f"{name} torn: {exc}"
        return None
    return check


def _check_campaign(folder: Path, before: dict) -> str | None:
    results = folder / "out" / "results.csv"
    if results.exists():
        with results.open(newline="") as f:
            rows = list(csv.reader(f))
        jobs = [r[0] for r in rows[1:] if len(r) == len(rows[0])]
        if len(jobs) != len(set(jobs)):
            return "a results row is duplicated"
    for name in ("summary.json",):
        path = folder / "out" / name
        if path.exists() and path.read_bytes() != before.get(f"out/{name}"):
            try:
                json.loads(path.read_bytes())
            except ValueError as exc:
                return f"{name} torn: {exc}"
    return None


def _check_report(folder: Path, before: dict) -> str | None:
    for p in (folder / "report").iterdir():
        rel = f"report/{p.name}"
        if p.read_bytes() == before.get(rel):
            continue
        if p.suffix == ".json":
            try:
                json.loads(p.read_bytes())
            except ValueError as exc:
                return f"{p.name} torn: {exc}"
        if p.suffix == ".png" and not p.read_bytes().endswith(b"IEND\xaeB`\x82"):
            return f"{p.name} torn"
        if p.suffix == ".pdf" and b"%%EOF" not in p.read_bytes()[-64:]:
            return f"{p.name} torn"
    return None


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """The inputs, and one finished output of each command to be interrupted over."""
    root = tmp_path_factory.mktemp("interrupts")
    (root / "s.toml").write_text(lift_off("interrupt harness", 0.5, 3.0))
    lqr = str(REPO / "controllers" / "thesis_quarter_lqr.json")
    (root / "c.toml").write_text(quarter_campaign([lqr], 1.0, "uncertainty = {M_s = 0.2, M_c = 0.2}\n"
                                                  "vertices = true\ninterior = 4", "worst_logs = 1"))
    commands = {
        "run": (["run", str(root / "s.toml"), "-q", "-o", "run.mcap"], _check_run),
        "synth": (["synth", str(REPO / "controllers" / "thesis_quarter_youla.toml"), "-o", "a.json"],
                  _check_json("a.json")),
        "campaign": (["campaign", str(root / "c.toml"), "-q", "--workers", "1", "-o", "out"], _check_campaign),
        "report": (["report", str(root / "prev" / "run.mcap"), "-o", "report"], _check_report),
        "reproduce": (["reproduce", "thesis", "--json", "r.json"], _check_json("r.json")),
    }
    prev = root / "prev"
    prev.mkdir()
    durations = {}
    for name, (argv, _) in commands.items():
        start = time.monotonic()
        proc = subprocess.run(_command(*argv), cwd=prev, env=_env(), capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, (name, proc.stderr[-2000:])
        durations[name] = time.monotonic() - start
    return root, commands, durations


TRIALS = {"run": 22, "synth": 8, "campaign": 8, "report": 8, "reproduce": 6}


def test_interrupts_at_random_moments_leave_no_traceback_and_no_torn_file(setup, tmp_path):
    root, commands, durations = setup
    rng = random.Random(12)
    findings, outcomes = [], []
    for name, n in TRIALS.items():
        argv, check = commands[name]
        for i in range(n):
            folder = tmp_path / f"{name}{i}"
            subprocess.run(["cp", "-a", str(root / "prev"), str(folder)], check=True)
            before = _snapshot(folder)
            sig = SIGNALS[i % 2]
            delay = rng.uniform(0.0, durations[name] * 1.05)
            proc = subprocess.Popen(_command(*argv), cwd=folder, env=_env(), stdout=subprocess.DEVNULL,
                                    stderr=subprocess.PIPE, text=True)
            _program_started(proc)   # the delay counts from the program's first line
            time.sleep(delay)
            proc.send_signal(sig)
            try:
                _, err = proc.communicate(timeout=HANG)
            except subprocess.TimeoutExpired:
                proc.kill()
                findings.append((name, i, delay, "hang"))
                continue
            code = proc.returncode
            outcomes.append((name, code))
            problems = []
            if code not in (CODES[sig], 0):
                problems.append(f"exit {code} after {sig.name}")
            if "Traceback" in err:
                problems.append("traceback: " + err.strip().splitlines()[-1])
            if code == CODES[sig] and err.strip().splitlines()[-1:] != ["error: interrupted"] and \
                    not err.strip().splitlines()[-1].startswith("error: interrupted"):
                problems.append(f"last line {err.strip().splitlines()[-1:]!r}")
            problems += [f"left {t}" for t in _temporaries(folder)]
            torn = check(folder, before)
            if torn:
                problems.append(torn)
            if problems:
                findings.append((name, i, f"{sig.name} at {delay:.2f} s", problems, err[-3000:]))   # stderr: the cause
    interrupted = sum(code in (130, 143) for _, code in outcomes)
    print(f"\n{len(outcomes) + sum(f[3] == 'hang' for f in findings)} trials, {interrupted} interrupted, "
          f"{len(findings)} with findings")
    assert sum(TRIALS.values()) >= 50
    assert interrupted >= 25, outcomes   # most signals land while the command runs
    assert findings == [], "\n\n".join(f"{f[:4]!r}\n{f[4] if len(f) > 4 else ''}" for f in findings)   # every finding

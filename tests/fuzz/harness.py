"""Drive the fuzz worker over a corpus: counts of accepted, rejected (one line), tracebacks, hangs."""
from __future__ import annotations

import json
import os
import select
import subprocess
import sys
from collections import Counter
from pathlib import Path

WORKER = Path(__file__).with_name("worker.py")


class Worker:
    def __init__(self, env):
        self.env = env
        self.proc = None

    def start(self):
        self.proc = subprocess.Popen([sys.executable, str(WORKER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     env=self.env, text=True, bufsize=1)

    def run(self, argv, cwd, timeout) -> dict | None:
        """The case's result, or None if it did not answer within ``timeout`` s (the worker is killed)."""
        if self.proc is None or self.proc.poll() is not None:
            self.start()
        self.proc.stdin.write(json.dumps({"argv": argv, "cwd": str(cwd)}) + "\n")
        self.proc.stdin.flush()
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        line = self.proc.stdout.readline() if ready else ""
        if not line:
            self.stop()
            return None
        return json.loads(line)

    def stop(self):
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


def argv_for(case, out: Path) -> list[str]:
    if case.command == "run":
        return ["run", str(case.path), "-q", "-o", str(out / f"{case.name}.mcap")]
    if case.command == "synth":
        return ["synth", str(case.path), "-o", str(out / f"{case.name}.json")]
    return ["campaign", str(case.path), "-q", "--workers", "1", "--no-plots", "-o", str(out / case.name)]


def classify(result: dict | None) -> str:
    if result is None:
        return "hang"
    if result["traceback"] or "Traceback" in result["stderr"]:
        return "traceback"
    lines = [line for line in result["stderr"].splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error: ")]
    if result["code"] == 2:
        return "rejected" if len(errors) == 1 and lines[-1] == errors[0] and _only_progress(lines) else "noisy"
    if result["code"] in (0, 1):
        return "accepted"
    return f"exit {result['code']}"


def _only_progress(lines) -> bool:
    """Before the error line, only the commands' own progress notes (no library output)."""
    allowed = ("scenario ", "synthesizing ", "campaign ", "using the shipped ", "note: ")
    return all(line.startswith(allowed) for line in lines[:-1])


def run_corpus(cases, out: Path, timeout: float = 120.0, env=None, workers: int = 1) -> tuple[Counter, list]:
    """Every case through the CLI, in ``workers`` worker processes; the verdict counts and the bad cases."""
    if workers > 1:
        from concurrent.futures import ThreadPoolExecutor
        with ThreadPoolExecutor(workers) as pool:
            parts = list(pool.map(lambda i: run_corpus(cases[i::workers], out, timeout, env), range(workers)))
        return sum((c for c, _ in parts), Counter()), [b for _, bad in parts for b in bad]
    out.mkdir(parents=True, exist_ok=True)
    worker = Worker(env or dict(os.environ))
    counts, bad = Counter(), []
    try:
        for case in cases:
            result = worker.run(argv_for(case, out), out, timeout)
            verdict = classify(result)
            counts[verdict] += 1
            if verdict not in ("accepted", "rejected"):
                bad.append((verdict, case.name, case.mutation,
                            (result or {}).get("traceback") or (result or {}).get("stderr", "")))
    finally:
        worker.stop()
    return counts, bad

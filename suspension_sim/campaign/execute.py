"""Running a campaign's jobs: in this process, on a local process pool or on Dask; resuming.

:func:`run_campaign` runs every job not yet in ``DIR/results.csv``, then writes the summaries, the plots
and the worst-run logs.  The executors only differ in where :func:`~.jobs.run_job` runs; each hands the
rows of a finished batch to the results file at once.
"""
from __future__ import annotations

import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..errors import SuspensionSimError
from ..files import write_text
from .jobs import Job, jobs, run_job
from .parse import Campaign, check_worst
from .plots import make_plots
from .results import ResultsFile, header
from .summary import format_summary, summarize
from .worst import write_worst_logs

JobRunner = Callable[[Job], list]   # a job -> its rows


@dataclass(frozen=True)
class Outcome:
    directory: Path
    rows: list[dict]
    ran: int            # simulations run now
    skipped: int        # simulations found finished
    summaries: dict
    seconds: float
    worst: list[dict] = field(default_factory=list)   # the worst-run logs (see write_worst_logs)


def run_campaign(c: Campaign, out_dir: str | Path, scheduler: str | None = None, workers: int | None = None,
                 progress: Callable[[int, int, float], None] | None = None, plots: bool = True,
                 say: Callable[[str], None] = lambda msg: None, worst: int | None = None,
                 engine: str = "auto", run: JobRunner = run_job, html: bool = False) -> Outcome:
    """Run every batch of ``c`` not yet in ``out_dir/results.csv``; write results, summaries and plots.

    ``worst`` (default the campaign's ``worst_logs``): log each controller's that many worst runs
    into ``out_dir/worst/`` (:func:`~.worst.write_worst_logs`).  ``engine``: the runner's
    (:func:`~suspension_sim.runner.run_batch`); it does not enter the job keys, since both engines give
    the same rows up to rounding.  ``run``: what runs one job (its rows); :func:`~.jobs.run_job` unless a
    caller wraps it (e.g. to count what ran).  ``html``: also ``plots/report.html``, one self-contained
    file (with ``plots``).
    """
    n_worst = c.worst_logs if worst is None else worst
    check_worst(c, n_worst, key="worst_logs" if worst is None else "--worst")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SuspensionSimError(f"cannot create ({exc.strerror})", file=str(out)) from None
    results = ResultsFile(out / "results.csv", header(c))
    all_jobs = [replace(j, engine=engine) for j in jobs(c)]
    todo = [j for j in all_jobs if not results.finished(j)]
    total = sum(len(j.keys) for j in all_jobs)
    skipped = total - sum(len(j.keys) for j in todo)
    if skipped:
        say(f"resuming: {skipped} finished simulation(s) in {results.path}, {total - skipped} to run")
    start = time.perf_counter()
    ran = 0

    def finished(rows: list[dict]) -> None:
        nonlocal ran
        results.append(rows)
        ran += len(rows)
        if progress is not None:
            progress(skipped + ran, total, time.perf_counter() - start)

    if progress is not None:
        progress(skipped, total, 0.0)
    execute(todo, finished, scheduler=scheduler, workers=workers or (os.cpu_count() or 1), run=run)
    seconds = time.perf_counter() - start
    rows = results.rewrite(all_jobs)
    summaries = summarize(rows, c)
    write_text(out / "summary.json", json.dumps(summaries, indent=1, default=_json) + "\n")
    write_text(out / "summary.txt", format_summary(summaries, c) + "\n")
    if plots:
        make_plots(rows, c, out / "plots", html=html)
    logs = write_worst_logs(c, all_jobs, rows, out / "worst", n_worst, say) if n_worst else []
    return Outcome(out, rows, ran, skipped, summaries, seconds, logs)


def execute(todo: Sequence[Job], finished: Callable[[list], None], scheduler: str | None = None,
            workers: int = 1, run: JobRunner = run_job) -> None:
    """Run ``todo``, handing each job's rows to ``finished`` as it ends: on the Dask ``scheduler``, on
    ``workers`` local processes, or here (one job, or one worker: its threads step the batch)."""
    if not todo:
        return
    if scheduler:
        run_dask(todo, scheduler, finished, run)
    elif workers > 1 and len(todo) > 1:
        run_pool(todo, workers, finished, run)
    else:
        for j in todo:
            finished(run(replace(j, threads=workers)))


def run_pool(todo, workers, finished, run: JobRunner = run_job) -> None:
    """``todo`` on ``workers`` local processes, each job's rows to ``finished`` as it ends.

    The workers ignore SIGINT: a Ctrl-C reaches the whole process group, and only this process handles it
    (one line, exit 130, no worker tracebacks).  Leaving the pool by an exception, the interrupt's included,
    terminates the workers, so the batches they were running are not recorded and a rerun resumes them.
    """
    import multiprocessing

    ctx = multiprocessing.get_context("forkserver")
    # workers fork from a server that has imported these once (scipy.signal alone takes seconds)
    ctx.set_forkserver_preload(["suspension_sim.campaign.jobs", "suspension_sim.iso2631",
                                "suspension_sim.scenario", "suspension_sim.metrics", "mujoco"])
    with ctx.Pool(workers, initializer=_worker_signals) as pool:   # leaving it terminates the workers
        for rows in pool.imap_unordered(run, todo):
            finished(rows)


def _worker_signals() -> None:
    """A pool worker: SIGINT is the parent's to handle; SIGTERM (from the parent's terminate) ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def run_dask(todo, scheduler, finished, run: JobRunner = run_job) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SuspensionSimError("--scheduler needs Dask: pip install 'suspension-sim[campaign]'") from None
    try:
        client = Client(scheduler, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SuspensionSimError(f"cannot reach the Dask scheduler at {scheduler} "
                                 f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    try:
        futures = client.map(run, todo, pure=False)
        for f in as_completed(futures):
            finished(f.result())
    finally:
        client.close()


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return str(o)


def progress_bar(stream=None) -> Callable[[int, int, float], None]:
    """A one-line progress bar: runs done, elapsed, ETA."""
    stream = stream or sys.stderr
    tty = stream.isatty()
    first = [None]

    def report(done: int, total: int, elapsed: float) -> None:
        if first[0] is None:
            first[0] = done
        new = done - first[0]
        eta = elapsed / new * (total - done) if new else float("nan")
        width = 30
        fill = int(width * done / total) if total else width
        eta_s = f"ETA {eta:.0f} s" if math.isfinite(eta) else "ETA ?"
        line = f"[{'#' * fill}{'.' * (width - fill)}] {done}/{total} runs, {elapsed:.0f} s, {eta_s}"
        print(("\r" + line) if tty else line, end="" if tty else "\n", file=stream, flush=True)
        if tty and done >= total:
            print(file=stream, flush=True)
    return report

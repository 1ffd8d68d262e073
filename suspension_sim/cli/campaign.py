"""``suspension-sim campaign CAMPAIGN.toml [-o DIR] [--scheduler URL] [--workers N] [--worst N] [--engine E]
[--html] [--live [--port P] [--live-signals]]``: a robustness campaign, and MCAP logs of each controller's
worst runs; with ``--live``, streamed to Foxglove as it runs (:mod:`suspension_sim.live`)."""
from __future__ import annotations

import sys
from pathlib import Path

from ..campaign import format_summary, load_campaign, progress_bar, run_campaign
from .. import live
from ..runner import ENGINES
from .inputs import resolve

MAX_WORKERS = 256   # local processes: far past the cores of one machine


def register(sub) -> None:
    p = sub.add_parser("campaign", help="run a robustness campaign (controllers x points x roads x faults)")
    p.add_argument("campaign", help="campaign file (TOML), or the name of a shipped one, "
                                          "e.g. quarter_beyond_polytope")
    p.add_argument("-o", "--output", help="results directory (default out/<campaign name>); "
                                          "a rerun into it resumes, skipping finished batches")
    p.add_argument("--scheduler", help="Dask distributed scheduler, tcp://HOST:PORT (default: local cores)")
    p.add_argument("--workers", type=int, help="local worker processes (default: the CPU count)")
    p.add_argument("--worst", type=int, metavar="N",
                   help="re-run each controller's N worst runs (diverged first, then the campaign's worst_by, "
                        "default peak body acceleration) and log each to DIR/worst/ (MCAP); default the "
                        "campaign's worst_logs")
    p.add_argument("--engine", choices=ENGINES, default="auto",
                   help="who steps the simulations: the C loop for folded static laws, numpy on "
                        "mujoco.batch.Batch, or auto (compiled where it applies); default auto")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.add_argument("--html", action="store_true",
                   help="also write plots/report.html: the figures inline, the summary tables, one file to send")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    live.add_arguments(p, "finished simulations' results and the running batches' signals")
    p.add_argument("--live-signals", action="store_true",
                   help="with --live: also stream the running batches' signals on /campaign/signals (not with "
                        "--scheduler); it costs the campaign about 7-11%% more CPU (README)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..errors import SuspensionSimError

    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise SuspensionSimError(f"--workers must be in [1, {MAX_WORKERS}], got {args.workers}")
    if args.html and args.no_plots:
        raise SuspensionSimError("--html needs the plots: drop --no-plots", key="--html")
    if args.live_signals and not args.live:
        raise SuspensionSimError("--live-signals streams with --live: add it", key="--live-signals")
    if args.live_signals and args.scheduler:
        raise SuspensionSimError("--live-signals: not with --scheduler (Dask's workers do not reach this "
                                 "process)", key="--live-signals")
    path = resolve(args.campaign, ("campaigns",))[0]
    out = Path(args.output or Path("out") / Path(path).stem)
    campaign = load_campaign(path, synth_dir=out / "controllers")
    say = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    where = args.scheduler or f"{args.workers or 'all'} local worker(s)"
    say(f"campaign {campaign.name}: {campaign.n_simulations} simulations in {campaign.n_batches} batches "
        f"on {where}")
    for note in campaign.notes:
        say(f"note: {note}")
    with live.campaign_stream(args, campaign, out / "results.csv",
                              None if args.quiet else progress_bar()) as (progress, job_runner):
        outcome = run_campaign(campaign, out, scheduler=args.scheduler, workers=args.workers,
                               progress=progress, plots=not args.no_plots, say=say,
                               worst=args.worst, engine=args.engine, html=args.html, run=job_runner)
    print(format_summary(outcome.summaries, campaign))
    print(f"{outcome.ran} simulation(s) run, {outcome.skipped} resumed, {outcome.seconds:.1f} s; "
          f"wrote {out / 'results.csv'}, {out / 'summary.txt'}" + ("" if args.no_plots else f", {out / 'plots'}/")
          + (f", {out / 'plots' / 'report.html'}" if args.html else ""))
    return _report_worst(outcome.worst, out / "worst")


def _report_worst(entries: list[dict], directory: Path) -> int:
    """Say where the worst-run logs are; 1 if any does not reproduce its results row."""
    if not entries:
        return 0
    kept = sum(e["resumed"] for e in entries)
    print(f"{len(entries)} worst-run log(s) in {directory}/ ({kept} kept from before), index "
          f"{directory / 'index.csv'}")
    bad = [e for e in entries if not e["reproduced"]]
    for e in bad:
        print(f"error: {directory / e['file']} does not reproduce its results row ({e['difference']})",
              file=sys.stderr)
    return 1 if bad else 0

"""``suspension-sim`` command line: one module per subcommand.

Each subcommand module has ``register(subparsers)`` and ``run(args) -> int``.
Expected errors print one ``error: ...`` line and exit with code 2.
"""
from __future__ import annotations

import argparse
import os
import sys

from .. import __version__
from ..errors import SuspensionSimError
from . import campaign, import_controller, inspect, linearity, replay, report, reproduce, run, synth

DESCRIPTION = """\
Active-suspension controllers designed with LMIs, run closed loop in MuJoCo physics.

The workflow:
  synth SPEC        design a controller from a spec and verify it (writes an artifact)
  import FILE       or bring your own (.npz, .mat): checked against a model's signals
  run SCENARIO      simulate it at nominal and every polytope vertex (writes an MCAP log)
  inspect | replay | report LOG
                    read a log, re-simulate it bit for bit, or draw its figures
  campaign FILE     sweep controllers over uncertainty, roads and faults
  reproduce         the seeds' published numbers beside ours

Shipped specs, scenarios and campaigns run by name from any folder, e.g.
  suspension-sim run bench_sof_15s
Logs open in Foxglove with the shipped layout (layouts/suspension_sim.foxglove.json)."""

SUBCOMMANDS = (synth, import_controller, reproduce, run, linearity, inspect, campaign, replay, report)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="suspension-sim", description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    stdout, sys.stdout = sys.stdout, _ReaderMayLeave(sys.stdout)
    try:
        return args.run(args)
    except SuspensionSimError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    finally:
        sys.stdout.flush()      # here, where a reader that left is not an error
        sys.stdout = stdout


class _ReaderMayLeave:
    """stdout for ``suspension-sim ... | head``: when the reader leaves, the rest of the
    output goes to the null device and the command still finishes its work (writes its log).

    Unbuffered output (``PYTHONUNBUFFERED``) meets the closed pipe at the next print, which
    must not end the run before its files are written.
    """

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._to_null()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._to_null()

    def _to_null(self) -> None:
        os.dup2(os.open(os.devnull, os.O_WRONLY), self._stream.fileno())

    def __getattr__(self, name):
        return getattr(self._stream, name)


if __name__ == "__main__":
    sys.exit(main())

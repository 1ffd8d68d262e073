"""``suspension-sim`` command line: one module per subcommand.

Each subcommand module has ``register(subparsers)`` and ``run(args) -> int``.
Expected errors print one ``error: ...`` line and exit with code 2.  SIGINT
and SIGTERM, at any moment (imports included: the subcommands are imported
once the handlers are in place), end the command with one line and exit code
130 (SIGINT) or 143 (SIGTERM); both raise ``KeyboardInterrupt``, so every
"keep what was simulated" path treats them alike.  Files are written
atomically (:mod:`suspension_sim.files`), so an interrupted command leaves
either a complete file or the previous one.
"""
from __future__ import annotations

import argparse
import contextlib
import errno
import io
import os
import signal
import sys

from .. import __version__
from ..errors import SuspensionSimError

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

SUBCOMMANDS = ("synth", "import_controller", "reproduce", "run", "linearity", "inspect", "campaign", "replay", "report")
EXIT_ERROR = 2
EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGTERM: 143}   # 128 + the signal number, as shells report it
#: OS errors that are the user's environment, not a bug: one line, like any expected error.
ENVIRONMENT_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EFBIG, errno.EIO)


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error as one ``error: ...`` line like every other expected error."""

    def error(self, message: str):
        self.exit(EXIT_ERROR, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    import importlib

    from .. import budget

    p = _Parser(prog="suspension-sim", description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    p.add_argument(budget.OPTION, type=_positive_int, metavar="N",
                   help=f"refuse a run that would record more than N values (samples x signals x "
                        f"simulations; default {budget.DEFAULT_LIMIT:.0e}, or ${budget.ENVIRONMENT})")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return p


def _positive_int(text: str) -> int:
    try:
        value = int(float(text))
    except (ValueError, OverflowError):
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


class _Signals:
    """SIGINT and SIGTERM as ``KeyboardInterrupt`` while a command runs, remembering which came first.

    ``restore``: put the previous handlers back when the command ends (a caller in the same process, a
    test).  The program itself (``restore`` False) keeps ignoring both from the command's last line on, so
    a late signal cannot kill the interpreter's shutdown (exit -15) or interrupt it with a traceback.
    """

    def __init__(self, restore: bool = True):
        self.first: int | None = None
        self.restore = restore
        self._saved: dict[int, object] = {}

    def __enter__(self) -> "_Signals":
        if _main_thread():
            for s in EXIT_SIGNAL:
                self._saved[s] = signal.signal(s, self._raise)
        return self

    def _raise(self, signum, frame):
        if self.first is None:
            self.first = signum
        raise KeyboardInterrupt

    def ignore(self) -> None:
        """From here on the command is ending: a second signal must not interrupt its last line."""
        for s in self._saved:
            signal.signal(s, signal.SIG_IGN)

    def code(self, code: int) -> int:
        """A subcommand's 130 (it kept what was simulated) is 143 if SIGTERM stopped it."""
        if code == EXIT_SIGNAL[signal.SIGINT] and self.first is not None:
            return EXIT_SIGNAL[self.first]
        return code

    def __exit__(self, *exc) -> None:
        if not self.restore:
            return
        for s, handler in self._saved.items():
            signal.signal(s, handler)


def _main_thread() -> bool:
    import threading
    return threading.current_thread() is threading.main_thread()


class _ReaderMayLeave:
    """stdout for ``suspension-sim ... | head``: once the reader has left, output goes to /dev/null and the
    command carries on (its log is still written), instead of stopping at the next print.

    Unbuffered output (``PYTHONUNBUFFERED``) meets the closed pipe at the next print, which
    must not end the run before its files are written.
    """

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._to_devnull()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._to_devnull()

    def _to_devnull(self) -> None:
        os.dup2(os.open(os.devnull, os.O_WRONLY), self._stream.fileno())

    def __getattr__(self, name):
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (None: this process's own, ``sys.argv[1:]``); its exit code."""
    stdout = sys.stdout
    if isinstance(stdout, io.TextIOBase) and _has_fd(stdout):
        sys.stdout = _ReaderMayLeave(stdout)
    try:
        return _main(argv, program=argv is None)
    finally:
        try:
            sys.stdout.flush()   # here, where a reader that left is not an error
        except (OSError, ValueError):
            pass
        sys.stdout = stdout


def _has_fd(stream) -> bool:
    try:
        stream.fileno()
        return True
    except (OSError, ValueError, io.UnsupportedOperation):
        return False


def _main(argv: list[str] | None, program: bool = False) -> int:
    with _Signals(restore=not program) as signals:
        try:
            try:
                try:
                    args = parser().parse_args(argv)
                except SystemExit as exc:   # --help, --version, or a usage error (printed): its code
                    return exc.code if isinstance(exc.code, int) else EXIT_ERROR
                with _limit_applied(args):
                    code = signals.code(args.run(args))
            finally:
                signals.ignore()
        except KeyboardInterrupt:
            print("error: interrupted", file=sys.stderr)
            return EXIT_SIGNAL[signals.first or signal.SIGINT]
        except ImportError:
            # a signal inside an extension module's import (a lazy one, mid-command) surfaces as the module's
            # "initialization failed", not as the KeyboardInterrupt our handler raised
            if signals.first is None:
                raise
            print("error: interrupted", file=sys.stderr)
            return EXIT_SIGNAL[signals.first]
        except SuspensionSimError as exc:
            print(f"error: {_one_line(str(exc))}", file=sys.stderr)
            return EXIT_ERROR
        except MemoryError:
            print("error: out of memory (the run is too large for this machine)", file=sys.stderr)
            return EXIT_ERROR
        except BrokenPipeError:   # `suspension-sim ... | head`: the reader left, which is not an error
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())   # nothing more to flush at exit
            return 0
        except OSError as exc:
            if exc.errno not in ENVIRONMENT_ERRORS:
                raise
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
            return EXIT_ERROR
        return code


@contextlib.contextmanager
def _limit_applied(args):
    """``--max-values``: in the environment, so campaign workers (other processes) see it too, for this
    command only (an in-process ``main()`` call must not leave it to the next)."""
    from .. import budget
    if args.max_values is None:
        yield
        return
    before = os.environ.get(budget.ENVIRONMENT)
    os.environ[budget.ENVIRONMENT] = str(args.max_values)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(budget.ENVIRONMENT, None)
        else:
            os.environ[budget.ENVIRONMENT] = before


def _one_line(text: str) -> str:
    """An error message is one line, whatever a library put in it."""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return " ".join(lines) if len(lines) <= 3 else " ".join(lines[:3]) + " ..."


if __name__ == "__main__":
    sys.exit(main())

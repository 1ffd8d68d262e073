"""Atomic file output: every file the project writes appears complete, or not at all.

A file is written to a temporary file in its own folder (same filesystem, so
the rename is atomic), flushed and fsynced, then renamed over the target with
:func:`os.replace`.  On any failure (disk full, a read-only folder, an
interrupt) the temporary file is removed and the previous file, if any, is
left as it was.  Two writers to one path each rename a complete file of their
own: the last one wins, and the file is never a mix of both.

SIGINT and SIGTERM are held back (not lost) while the rename and the clean-up
run, so an interrupt cannot leave a temporary file behind or a target half
replaced.  An ``OSError`` becomes one :class:`~suspension_sim.errors.SuspensionSimError`
naming the file.

Example::

    with atomic_open("out/metrics.csv", "w", newline="") as f:
        f.write(text)
    write_text("out/summary.md", text)
"""
from __future__ import annotations

import contextlib
import os
import signal
import tempfile
import threading
from pathlib import Path
from typing import IO, Iterator

from .errors import SuspensionSimError

_HELD = (signal.SIGINT, signal.SIGTERM)


def _umask() -> int:
    """The process umask, read without changing it where /proc allows."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)   # no /proc: the classic read, which sets it back at once
    os.umask(mask)
    return mask


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait (pending, not lost) until the block ends; delivered right after it."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield   # Python runs handlers in the main thread only: nothing to hold here
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def cannot_write(path, exc: OSError) -> SuspensionSimError:
    """The one-line error for a failed write (``No space left on device``, ``Read-only file system``...)."""
    return SuspensionSimError(f"cannot write ({exc.strerror or exc})", file=str(path))


class AtomicPath:
    """A temporary path next to ``path`` for a writer that opens files itself (by name: Foxglove's
    ``open_mcap``, which writes from Rust): :meth:`commit` fsyncs it and renames it into place,
    :meth:`discard` removes it.  As a context manager, commit on success, discard on any exception."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.tmp: Path | None = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with signals_held():   # an interrupt between mkstemp and remembering its name would leak it
                fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
                self.tmp = Path(tmp)
                self._opened(fd)
            os.chmod(self.tmp, 0o666 & ~_umask())   # as open() would have made it, not mkstemp's 0600
        except OSError as exc:
            self.discard()
            raise cannot_write(self.path, exc) from None

    def _opened(self, fd: int) -> None:
        os.close(fd)   # the writer opens the path by name

    def _sync(self) -> None:
        fd = os.open(self.tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)

    def _close(self, quiet: bool) -> None:
        """Close what this object holds open (nothing here); ``quiet``: ignore an ``OSError``."""

    def commit(self) -> Path:
        """Flush, fsync and rename into place; on failure the temporary file is removed."""
        try:
            self._sync()
            with signals_held():
                self._close(quiet=False)
                os.replace(self.tmp, self.path)
                self.tmp = None
        except OSError as exc:
            self.discard()
            raise cannot_write(self.path, exc) from None
        except BaseException:
            self.discard()
            raise
        _fsync_folder(self.path.parent)
        return self.path

    def discard(self) -> None:
        """Remove the temporary file (the target is untouched); safe to call twice."""
        with signals_held():
            self._close(quiet=True)
            if self.tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(self.tmp)
                self.tmp = None

    def __enter__(self):
        return self.tmp

    def __exit__(self, kind, exc, tb) -> None:
        if kind is None:
            self.commit()
            return
        self.discard()
        if isinstance(exc, OSError):
            raise cannot_write(self.path, exc) from None


class AtomicFile(AtomicPath):
    """A temporary file next to ``path``, open as :attr:`file`; :meth:`commit` renames it into place,
    :meth:`discard` removes it.

    Use it as a context manager (commit on success, discard on any exception;
    the block gets the open file), or call the two methods yourself where the
    file outlives one block.  ``mode`` and ``newline`` are as for :func:`open`.
    """

    def __init__(self, path: str | Path, mode: str = "wb", newline: str | None = None):
        if "w" not in mode:
            raise ValueError(f"AtomicFile writes whole files, got mode {mode!r}")
        self.file: IO | None = None
        self._mode, self._newline = mode, newline
        super().__init__(path)

    def _opened(self, fd: int) -> None:
        self.file = (os.fdopen(fd, self._mode) if "b" in self._mode else
                     os.fdopen(fd, self._mode, encoding="utf-8", newline=self._newline))

    def _sync(self) -> None:
        self.file.flush()
        os.fsync(self.file.fileno())

    def _close(self, quiet: bool) -> None:
        if self.file is None:
            return
        file, self.file = self.file, None
        if quiet:
            with contextlib.suppress(OSError):
                file.close()
        else:
            file.close()

    def __enter__(self) -> IO:
        return self.file


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable; a folder that cannot be opened (some filesystems) is skipped."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_open(path: str | Path, mode: str = "w", newline: str | None = None) -> AtomicFile:
    """``with atomic_open(path, "w") as f:`` — ``f`` is a temporary file renamed to ``path`` at the end."""
    return AtomicFile(path, mode, newline)


def write_bytes(path: str | Path, data: bytes) -> Path:
    with AtomicFile(path, "wb") as f:
        f.write(data)
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    with AtomicFile(path, "w") as f:
        f.write(text)
    return Path(path)


def save_figure(fig, path: str | Path, **options) -> Path:
    """``fig.savefig`` through a temporary file (the format from ``path``'s suffix)."""
    path = Path(path)
    options.setdefault("format", path.suffix.lstrip(".") or None)
    with AtomicFile(path, "wb") as f:
        fig.savefig(f, **options)
    return path

"""Reading and validating TOML files: every unknown key is an error, every number is checked.

:class:`Table` reads one table and checks each value as it is read, one call
per key: its type, that it is finite, its range, integer counts against an
upper bound, matrices for shape and positive definiteness.  The module-level
``check_*`` functions do the same for values that do not come from a TOML
table (a JSON artifact, a computed quantity); all raise one
:class:`~suspension_sim.errors.SuspensionSimError` naming the file and key.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import SuspensionSimError

#: The upper bound of a count when the caller gives none: a list of this many
#: simulations, samples or grid points is already far past a reasonable run.
MAX_COUNT = 1_000_000
#: The longest time a file may give (s, 11.6 days): durations, fault and start times.  Far past any
#: run, and small enough that every time is a valid nanosecond stamp (int64) in a log.
MAX_SECONDS = 1e6


def read_text(path: str | Path, what: str = "file") -> str:
    """The text of ``path`` as UTF-8, or a one-line error (missing, a folder, unreadable, not UTF-8)."""
    return _decode(_read_bytes(path, what), path)


def load_toml(path: str | Path) -> dict:
    """The TOML document at ``path``; any problem with the file is one :class:`SuspensionSimError`."""
    path = Path(path)
    text = _decode(_read_bytes(path, "a TOML file"), path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SuspensionSimError(f"malformed TOML: {exc}", file=str(path)) from None
    except RecursionError:
        raise SuspensionSimError("malformed TOML: nested too deeply", file=str(path)) from None


def _read_bytes(path: str | Path, what: str) -> bytes:
    path = Path(path)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise SuspensionSimError("file not found", file=str(path)) from None
    except IsADirectoryError:
        raise SuspensionSimError(f"is a directory, expected {what}", file=str(path)) from None
    except OSError as exc:
        raise SuspensionSimError(f"cannot read ({exc.strerror or exc})", file=str(path)) from None


def _decode(data: bytes, path) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SuspensionSimError(f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})",
                                 file=str(path)) from None


# ---------------------------------------------------------------- checks on one value

def _where(file, key) -> dict:
    return {"file": file, "key": key}


def check_number(value: Any, *, file: str | None = None, key: str | None = None, above: float | None = None,
                 at_least: float | None = None, at_most: float | None = None, below: float | None = None) -> float:
    """``value`` as a finite float within the given bounds (``above < v``, ``at_least <= v``, ...)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SuspensionSimError(f"expected a number, got {_show(value)}", **_where(file, key))
    try:
        v = float(value)
    except OverflowError:
        raise SuspensionSimError(f"out of range, got {_show(value)}", **_where(file, key)) from None
    if not math.isfinite(v):
        raise SuspensionSimError(f"must be finite, got {v}", **_where(file, key))
    for bound, ok, op in ((above, lambda b: v > b, ">"), (at_least, lambda b: v >= b, ">="),
                          (at_most, lambda b: v <= b, "<="), (below, lambda b: v < b, "<")):
        if bound is not None and not ok(bound):
            raise SuspensionSimError(f"must be {op} {bound:g}, got {v:g}", **_where(file, key))
    return v


def check_count(value: Any, *, file: str | None = None, key: str | None = None, minimum: int = 0,
                maximum: int = MAX_COUNT) -> int:
    """``value`` as an integer in ``[minimum, maximum]`` (a float with an integer value is not accepted)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise SuspensionSimError(f"expected an integer, got {_show(value)}", **_where(file, key))
    v = int(value)
    if v < minimum:
        raise SuspensionSimError(f"must be >= {minimum}, got {v}", **_where(file, key))
    if v > maximum:
        raise SuspensionSimError(f"must be <= {maximum}, got {v}", **_where(file, key))
    return v


def check_array(value: Any, *, file: str | None = None, key: str | None = None,
                shape: tuple[int | None, ...] | None = None, **bounds) -> np.ndarray:
    """``value`` (nested lists of numbers) as a finite float array of ``shape`` (None: any length)."""
    def numbers(x, depth):
        if isinstance(x, (list, tuple)):
            return [numbers(e, depth + 1) for e in x]
        return check_number(x, file=file, key=key, **bounds)
    if not isinstance(value, (list, tuple, np.ndarray)):
        raise SuspensionSimError(f"expected a list, got {_show(value)}", **_where(file, key))
    try:
        a = np.array(numbers(list(value) if isinstance(value, np.ndarray) else value, 0), dtype=float)
    except ValueError:   # ragged
        raise SuspensionSimError("rows of different lengths", **_where(file, key)) from None
    if shape is not None and (a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape))):
        want = "x".join("n" if n is None else str(n) for n in shape)
        raise SuspensionSimError(f"must be {want}, got shape {'x'.join(map(str, a.shape)) or 'scalar'}",
                                 **_where(file, key))
    return a


def check_positive_definite(value: Any, *, file: str | None = None, key: str | None = None,
                            size: int | None = None, semi: bool = False) -> np.ndarray:
    """A finite, symmetric, positive (semi-)definite ``size`` x ``size`` matrix."""
    M = check_array(value, file=file, key=key, shape=(size, size))
    if M.shape[0] != M.shape[1]:
        raise SuspensionSimError(f"must be square, got {M.shape[0]}x{M.shape[1]}", **_where(file, key))
    scale = max(1.0, float(np.max(np.abs(M)))) if M.size else 1.0
    if not np.allclose(M, M.T, rtol=0, atol=1e-12 * scale):
        raise SuspensionSimError("must be symmetric", **_where(file, key))
    low = float(np.linalg.eigvalsh((M + M.T) / 2).min()) if M.size else 1.0
    if low < 0 or (not semi and low <= 1e-12 * scale):
        raise SuspensionSimError(f"must be positive {'semi-' if semi else ''}definite "
                                 f"(smallest eigenvalue {low:.3g})", **_where(file, key))
    return M


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# ---------------------------------------------------------------- one TOML table

class Table:
    """A view of one TOML table that checks keys, types and values as they are read.

    Call :meth:`done` after reading: any key not read is reported as unknown.
    Every getter takes ``default``: ``...`` (the default) makes the key
    required, ``None`` makes it optional (None when absent), any other value
    is returned as given when the key is absent (it is not checked).
    """

    def __init__(self, data: Mapping[str, Any] | None, prefix: str, file: str | None):
        if data is not None and not isinstance(data, Mapping):
            raise SuspensionSimError(f"must be a table, got {type(data).__name__}", file=file, key=prefix)
        self.data = dict(data or {})
        self.prefix = prefix
        self.file = file
        self._read: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def error(self, name: str, message: str) -> SuspensionSimError:
        return SuspensionSimError(message, file=self.file, key=self.key(name))

    def has(self, name: str) -> bool:
        return name in self.data

    def get(self, name: str, kind: type | tuple, default: Any = ..., choices=None):
        """The value of ``name`` if it is of ``kind``.  Numbers read this way are only type-checked:
        prefer :meth:`number`, :meth:`count` and friends, which also check the value."""
        self._read.add(name)
        if name not in self.data:
            if default is ...:
                raise self.error(name, "missing required key")
            return default
        value = self.data[name]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if float in kinds and isinstance(value, int) and not isinstance(value, bool):
            try:
                value = float(value)
            except OverflowError:
                raise self.error(name, f"out of range, got {_show(value)}") from None
        if isinstance(value, bool) and bool not in kinds:
            raise self.error(name, f"expected {_names(kinds)}, got {value!r}")
        if not isinstance(value, kinds):
            raise self.error(name, f"expected {_names(kinds)}, got {_show(value)}")
        if choices is not None and value not in choices:
            raise self.error(name, f"must be one of {', '.join(map(repr, choices))}, got {_show(value)}")
        return value

    def _value(self, name: str, default: Any):
        """``(present, value)``; a missing required key is an error."""
        self._read.add(name)
        if name in self.data:
            return True, self.data[name]
        if default is ...:
            raise self.error(name, "missing required key")
        return False, default

    def number(self, name: str, default: Any = ..., *, above: float | None = None, at_least: float | None = None,
               at_most: float | None = None, below: float | None = None) -> float | Any:
        """A finite number, within the bounds given (``above < v``, ``at_least <= v``, ``v <= at_most``,
        ``v < below``)."""
        present, value = self._value(name, default)
        if not present:
            return value
        return check_number(value, file=self.file, key=self.key(name), above=above, at_least=at_least,
                            at_most=at_most, below=below)

    def positive(self, name: str, default: Any = ..., *, at_most: float | None = None) -> float | Any:
        """A finite number > 0 (masses, stiffnesses, steps, durations)."""
        return self.number(name, default, above=0.0, at_most=at_most)

    def nonnegative(self, name: str, default: Any = ..., *, at_most: float | None = None) -> float | Any:
        """A finite number >= 0 (times, noise, weights)."""
        return self.number(name, default, at_least=0.0, at_most=at_most)

    def fraction(self, name: str, default: Any = ...) -> float | Any:
        """A number in [0, 1] (efficiencies, probabilities)."""
        return self.number(name, default, at_least=0.0, at_most=1.0)

    def count(self, name: str, default: Any = ..., *, minimum: int = 0, maximum: int = MAX_COUNT) -> int | Any:
        """An integer in ``[minimum, maximum]``: every count has an upper bound."""
        present, value = self._value(name, default)
        if not present:
            return value
        return check_count(value, file=self.file, key=self.key(name), minimum=minimum, maximum=maximum)

    def numbers(self, name: str, default: Any = ..., *, length: int | None = None, min_length: int = 0,
                max_length: int = MAX_COUNT, **bounds) -> tuple[float, ...] | Any:
        """A list of finite numbers (each within ``bounds``, as :meth:`number`), of ``length`` if given."""
        present, value = self._value(name, default)
        if not present:
            return value
        if not isinstance(value, list):
            raise self.error(name, f"expected a list of numbers, got {_show(value)}")
        if length is not None and len(value) != length:
            raise self.error(name, f"needs {length} values, got {len(value)}")
        if not min_length <= len(value) <= max_length:
            raise self.error(name, f"needs {min_length} to {max_length} values, got {len(value)}")
        return tuple(check_number(v, file=self.file, key=self.key(name), **bounds) for v in value)

    def matrix(self, name: str, default: Any = ..., *, shape: tuple[int | None, ...] | None = None,
               positive_definite: bool = False, semi: bool = False, **bounds) -> np.ndarray | Any:
        """A finite matrix of ``shape``; with ``positive_definite``, symmetric and positive (semi-)definite."""
        present, value = self._value(name, default)
        if not present:
            return value
        if positive_definite:
            return check_positive_definite(value, file=self.file, key=self.key(name),
                                           size=shape[0] if shape else None, semi=semi)
        return check_array(value, file=self.file, key=self.key(name), shape=shape, **bounds)

    def names(self, name: str, known: Sequence[str], default: Any = ..., *, what: str = "name",
              min_length: int = 0) -> tuple[str, ...] | Any:
        """A list of strings, each one of ``known`` (signal, state or actuator names)."""
        present, value = self._value(name, default)
        if not present:
            return value
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(name, f"expected a list of strings, got {_show(value)}")
        bad = [v for v in value if v not in known]
        if bad:
            raise self.error(name, f"unknown {what} {_show(bad[0])}; known: {', '.join(known)}")
        if len(value) < min_length:
            raise self.error(name, f"needs at least {min_length} value(s), got {len(value)}")
        return tuple(value)

    def table(self, name: str) -> "Table":
        self._read.add(name)
        return Table(self.data.get(name), self.key(name), self.file)

    def raw(self, name: str, default: Any = None) -> Any:
        self._read.add(name)
        return self.data.get(name, default)

    def defer(self) -> dict:
        """All of this table, to be validated by another parser (which calls its own ``done``)."""
        self._read.update(self.data)
        return dict(self.data)

    def done(self) -> None:
        unknown = [k for k in self.data if k not in self._read]
        if unknown:
            raise self.error(unknown[0], "unknown key")


def _names(kinds) -> str:
    return " or ".join({int: "an integer", float: "a number", str: "a string", bool: "true/false",
                        list: "a list", dict: "a table"}.get(k, k.__name__) for k in kinds)

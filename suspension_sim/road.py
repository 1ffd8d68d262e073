"""Road profiles: the height under each wheel as a pure function of time.

A road is read from a scenario's ``[road]`` table by :func:`parse_road` and
answers :meth:`Road.heights` for any 1-D array of times, in any order and at
any spacing: no road keeps state, so the loop may ask for one instant or a
whole run, and the same times always give the same heights.

Kinds (``kind = ...``)
----------------------
``"none"``
    Flat road, all heights zero.
``"step"``
    ``amplitude`` (m; one number, or a list with one value per wheel: the
    thesis's half-car step is 1 front and 1.5 rear, §5.3 line 1938), ``time``
    (s, default 0), ``delay_rear = true`` to delay each wheel by its distance
    behind the front axle over ``speed`` (or ``speed_kmh``).
``"square"``
    The paper's bench road: ``amplitude`` (default 0.02 m), ``frequency``
    (default 1/3 Hz), ``lag`` (s, default 0.01), ``time`` (s, default 0),
    ``symmetric`` (default false).  See :class:`SquareRoad` for the reading of
    the paper.
``"bump"``
    The thesis's full-car bump (§5.4): ``amplitude`` (m, required),
    ``speed`` or ``speed_kmh`` (required), ``length`` (default 2.0 m),
    ``width`` (default 0.5 m), ``side`` ("left", "right" or "both"; default
    "left"), ``start`` (m ahead of the front axle at t = 0, default 1.0) or
    ``time`` (s, when the front wheels reach it).  See :class:`BumpRoad`.
``"cleat"``, ``"pothole"``
    A rectangular obstacle (a cleat, an expansion joint; a pothole is a
    negative cleat): ``height`` (cleat, m, not 0; < 0 is a pothole) or
    ``depth`` (pothole, m, > 0), ``length`` (m along the road, default 0.1), ``speed`` or
    ``speed_kmh`` (required), ``side`` ("left", "right" or "both"; default
    "both": across the lane), ``width`` (default 0.5 m, with a side),
    ``start`` (m ahead of the front axle at t = 0, default 1.0) or ``time``.
    Sharp-edged: the point tyre follows it exactly, the ring tyre envelopes
    it.  See :class:`CleatRoad`.
``"iso8608"``
    A random road of ISO 8608 ``class`` "A" to "H": ``speed`` or
    ``speed_kmh``, ``duration`` (s, required), ``seed`` (default 0),
    ``n_min``, ``n_max`` (cycles/m, default 0.011 and 2.83), ``waviness``
    (default 2).  See :class:`RandomRoad`.
``"csv"``
    ``path`` to a CSV file, relative to the scenario's directory.  See
    :func:`read_csv_road`.

Wheels are described by :class:`WheelGeometry`; the heights' columns follow
its ``names``.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from scipy.fft import irfft, next_fast_len

from . import budget
from .config import Table
from .errors import SuspensionSimError

KINDS = ("none", "step", "square", "bump", "cleat", "pothole", "iso8608", "csv")
ISO_CLASSES = "ABCDEFGH"
ISO_N0 = 0.1          # cycles/m, ISO 8608 reference spatial frequency
ISO_GD0_A = 16e-6     # m^3, Gd(n0) of class A (geometric mean of the class)
KMH = 1 / 3.6         # m/s per km/h

# Points of the ISO profile's spatial grid per wavelength of the shortest
# wave: linear interpolation between them is within 0.5% of each component.
_ISO_POINTS_PER_WAVE = 32


class Road(Protocol):
    """What the loop needs from a road."""

    def heights(self, t: np.ndarray) -> np.ndarray:
        """Heights (m), shape ``(len(t), n_wheels)``, at times ``t`` (s)."""
        ...

    def describe(self) -> dict:
        """A JSON-able summary for logs."""
        ...


@dataclass(frozen=True)
class WheelGeometry:
    """Where the wheels are, in the body frame at rest.

    Attributes
    ----------
    x : tuple of float
        Forward position of each wheel relative to the body's centre of mass
        (m); front wheels have larger ``x``.
    y : tuple of float
        Left-positive lateral position (m).
    names : tuple of str
        Wheel names, e.g. ``("de", "dd", "te", "td")`` (d = dianteira, front;
        t = traseira, rear; e = esquerda, left; d = direita, right),
        ``("d", "t")`` for the half car, ``("",)`` for the quarter car or bench.
    """

    x: tuple[float, ...]
    y: tuple[float, ...]
    names: tuple[str, ...]

    def __post_init__(self):
        if not (len(self.x) == len(self.y) == len(self.names) >= 1):
            raise ValueError("x, y and names need one entry per wheel, and at least one wheel")

    @property
    def n(self) -> int:
        return len(self.names)

    def delays(self, speed: float) -> np.ndarray:
        """Time (s) after the front axle at which each wheel reaches a point."""
        x = np.asarray(self.x, dtype=float)
        return (x.max() - x) / speed

    def tracks(self) -> tuple[np.ndarray, np.ndarray]:
        """Distinct lateral positions, left first, and each wheel's index into them."""
        lateral, index = np.unique(-np.asarray(self.y, dtype=float), return_inverse=True)
        return -lateral, index


# --- the roads ---------------------------------------------------------------


@dataclass(frozen=True)
class FlatRoad:
    """Zero height under every wheel."""

    n_wheels: int

    def heights(self, t) -> np.ndarray:
        return np.zeros((len(_times(t)), self.n_wheels))

    def describe(self) -> dict:
        return {"kind": "none"}


@dataclass(frozen=True)
class StepRoad:
    """Height ``amplitude[i]`` under wheel ``i`` from ``onset[i]`` on, zero before."""

    amplitude: tuple[float, ...]
    onset: tuple[float, ...]
    speed: float | None = None

    def heights(self, t) -> np.ndarray:
        t = _times(t)[:, None]
        return np.where(t >= np.asarray(self.onset), np.asarray(self.amplitude), 0.0)

    def describe(self) -> dict:
        return {"kind": "step", "amplitude": list(self.amplitude), "onset": list(self.onset),
                "speed": self.speed}


@dataclass(frozen=True)
class SquareRoad:
    """The paper's bench road: a square wave through a first-order lag.

    Reading of the paper (Bocca et al., §4, seed 001 line 322): "um sinal com
    forma de onda quadrada [...] amplitude de 0,02 m, frequência de 1/3 Hz e
    largura de pulso de 50%".  "Pulse width" is the vocabulary of a pulse
    generator (Simulink's Pulse Generator block: amplitude, period, pulse
    width in % of the period), which outputs 0 or ``amplitude``.  So the
    default wave is a pulse train between 0 and +0.02 m, high for the first
    half of each 3 s period from ``start`` on.  The figure that would settle
    it (Fig. 3, z_r(t)) is not in the text; ``symmetric = true`` gives the
    other reading, a square wave between -0.02 and +0.02 m (0.04 m peak to
    peak), as a signal generator's square wave of amplitude 0.02 would be.

    The bench's road stage is a servo and cannot jump, so its height ``y``
    follows the wave through ``y' = (wave - y) / lag``, from rest (0) at
    ``start``.  The response is evaluated in closed form
    (:func:`lagged_square`), so heights stay a pure function of time;
    ``lag = 0`` is the ideal square wave.  Every wheel sees the same wave.
    """

    amplitude: float
    frequency: float
    lag: float
    start: float
    symmetric: bool
    n_wheels: int

    def heights(self, t) -> np.ndarray:
        s = _times(t) - self.start
        low = -self.amplitude if self.symmetric else 0.0
        wave = lagged_square(s, self.amplitude, low, 1.0 / self.frequency, self.lag)
        return np.repeat(wave[:, None], self.n_wheels, axis=1)

    def describe(self) -> dict:
        return {"kind": "square", "amplitude": self.amplitude, "frequency": self.frequency,
                "lag": self.lag, "time": self.start, "symmetric": self.symmetric}


def lagged_square(s: np.ndarray, high: float, low: float, period: float, tau: float) -> np.ndarray:
    """Exact first-order-lag response to a square wave that starts high at ``s = 0``.

    Parameters
    ----------
    s : ndarray
        Time since the wave started (s); zero output for ``s < 0``.
    high, low : float
        The wave's two levels; it is ``high`` on ``[0, period/2)`` of each period.
    period : float
        Period (s).
    tau : float
        Time constant (s) of ``y' = (wave - y) / tau``, ``y(0) = 0``; 0 for no lag.

    Returns
    -------
    ndarray
        ``y(s)``, same shape as ``s``.
    """
    s = np.asarray(s, dtype=float)
    half = period / 2
    k = np.floor(np.maximum(s, 0.0) / period)
    phase = np.maximum(s, 0.0) - k * period
    high_phase = phase < half
    if tau == 0:
        out = np.where(high_phase, high, low)
    else:
        a = math.exp(-half / tau)
        # Value at the start of period k: the period-to-period map
        # y -> low(1-a) + high a(1-a) + a^2 y converges geometrically to
        # y_inf from y_0 = 0.
        y_inf = (low + high * a) / (1 + a)
        y_k = y_inf * (1 - a ** (2 * k))
        rising = high + (y_k - high) * np.exp(-np.minimum(phase, half) / tau)
        y_mid = high + (y_k - high) * a
        falling = low + (y_mid - low) * np.exp(-np.maximum(phase - half, 0.0) / tau)
        out = np.where(high_phase, rising, falling)
    return np.where(s >= 0, out, 0.0)


@dataclass(frozen=True)
class BumpRoad:
    """The thesis's full-car bump (§5.4, Fig. 5.38 "Perfil da lombada assimétrica").

    Reading of the thesis (seed 000 lines 2138-2143): "o carro passa por uma
    lombada com o formato mostrado na figura 5.38.  A velocidade do carro é
    V = 70 Km/h.  Os dados da lombada são: L = 2 m; l = 0.5 m."  The figure is
    not in the text, and no height is given (the linear simulations are
    normalized), so ``amplitude`` is required.  Our reading: a
    one-minus-cosine bump ``A/2 (1 - cos(2 pi s / L))`` over ``0 <= s <= L``
    along the road, ``L = 2 m`` long, laid across only ``l = 0.5 m`` of the
    road's width, centred on the left (``side = "left"``) or right wheel
    track: "assimétrica" = under one side's wheels only, which is what
    excites roll (the section reports roll angles).  A wheel is under it when
    ``|y_wheel - y_centre| <= width / 2``; single-track models (all ``y``
    equal) have every wheel under it.  Not implemented, and also consistent
    with the words: a longitudinally asymmetric profile with ``L`` its length
    and ``l`` its rise.

    Wheel ``i`` reaches the bump at ``arrival[i]``: the front wheels at the
    ``time`` given (or ``start / speed``), each other wheel
    ``(x_front - x_i) / speed`` later.
    """

    amplitude: tuple[float, ...]   # per wheel; 0 for a wheel beside the bump
    arrival: tuple[float, ...]
    length: float
    speed: float
    info: dict = field(default_factory=dict, compare=False)

    def heights(self, t) -> np.ndarray:
        s = self.speed * (_times(t)[:, None] - np.asarray(self.arrival))
        on = (s >= 0) & (s <= self.length)
        shape = 0.5 * (1 - np.cos(2 * np.pi * s / self.length))
        return np.where(on, shape * np.asarray(self.amplitude), 0.0)

    def describe(self) -> dict:
        return {"kind": "bump", "length": self.length, "speed": self.speed,
                "arrival": list(self.arrival), "wheel_amplitude": list(self.amplitude), **self.info}


@dataclass(frozen=True)
class CleatRoad:
    """A rectangular cleat (``height > 0``) or pothole (``height < 0``) ``length`` long.

    Wheel ``i`` is on it for ``arrival[i] <= t < arrival[i] + length / speed``
    (the front wheels arrive first, each other wheel ``(x_front - x_i) /
    speed`` later); a wheel beside it (``side``, ``width``) sees a flat road.
    """

    height: tuple[float, ...]    # per wheel; 0 for a wheel beside it
    arrival: tuple[float, ...]
    length: float
    speed: float
    info: dict = field(default_factory=dict, compare=False)

    def heights(self, t) -> np.ndarray:
        s = self.speed * (_times(t)[:, None] - np.asarray(self.arrival))
        return np.where((s >= 0) & (s < self.length), np.asarray(self.height), 0.0)

    def describe(self) -> dict:
        return {"kind": "cleat" if max(self.height) > 0 else "pothole", "length": self.length, "speed": self.speed,
                "arrival": list(self.arrival), "wheel_height": list(self.height), **self.info}


@dataclass(frozen=True, eq=False)
class RandomRoad:
    """An ISO 8608 random road, one profile per wheel track.

    Displacement PSD ``Gd(n) = Gd(n0) (n / n0)^-w`` (m^3) on
    ``n_min <= n <= n_max`` cycles/m, ``n0 = 0.1``; ``Gd(n0)`` is the class's
    geometric mean, 16e-6 m^3 for class A and four times more per class
    (B 64e-6, C 256e-6, ..., H 262144e-6).

    Each track (distinct ``y``, left first) is a sum of cosines at the
    harmonics ``k dn`` of a period ``P >= speed * duration + wheelbase``,
    with amplitude ``sqrt(2 * integral of Gd over the harmonic's bin)`` (so
    the variance is exactly the band's integral) and a uniform random phase
    from its own stream (``SeedSequence(seed).spawn``).  It is evaluated by
    an inverse FFT on a grid of ``32 * n_max`` points per metre and linearly
    interpolated, periodic in ``P``: past the horizon the road repeats.  A
    wheel at ``x_i`` sees its track at distance ``speed * t - (x_front -
    x_i)``, so rear wheels follow the front ones.  Heights at ``t = 0`` are
    generally not zero.
    """

    grid_step: float
    profiles: np.ndarray   # (n_tracks, N) heights on the periodic grid
    track: tuple[int, ...]  # each wheel's profile
    delay: tuple[float, ...]
    speed: float
    info: dict = field(default_factory=dict)

    @property
    def period(self) -> float:
        return self.grid_step * self.profiles.shape[1]

    def heights(self, t) -> np.ndarray:
        t = _times(t)
        grid = self.grid_step * np.arange(self.profiles.shape[1])
        columns = [np.interp(self.speed * (t - d), grid, self.profiles[k], period=self.period)
                   for k, d in zip(self.track, self.delay)]
        return np.stack(columns, axis=1)

    def describe(self) -> dict:
        return {"kind": "iso8608", "speed": self.speed, "period_m": self.period, **self.info}


@dataclass(frozen=True, eq=False)
class TableRoad:
    """Heights read from a CSV file, linearly interpolated, held past both ends."""

    time: np.ndarray
    values: np.ndarray     # (len(time), n_wheels)
    file: str

    def heights(self, t) -> np.ndarray:
        t = _times(t)
        return np.stack([np.interp(t, self.time, col) for col in self.values.T], axis=1)

    def describe(self) -> dict:
        return {"kind": "csv", "path": self.file, "rows": len(self.time),
                "t_end": float(self.time[-1])}


# --- ISO 8608 ----------------------------------------------------------------


def iso8608_gd0(road_class: str) -> float:
    """``Gd(n0)`` (m^3) of an ISO 8608 class, the class's geometric mean."""
    return ISO_GD0_A * 4.0 ** ISO_CLASSES.index(road_class)


def iso8608_band_power(gd0: float, waviness: float, lo, hi):
    """Integral of ``Gd(n) = gd0 (n / n0)^-w`` over ``[lo, hi]`` (m^2), elementwise."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        if waviness == 1:
            power = gd0 * ISO_N0 * np.log(hi / lo)
        else:
            e = 1 - waviness
            power = gd0 * ISO_N0 ** waviness * (hi ** e - lo ** e) / e
    return np.where(hi > lo, power, 0.0)


def iso8608_profile(gd0: float, waviness: float, band: tuple[float, float], length: float,
                    rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """One periodic random profile of at least ``length`` metres.

    Returns
    -------
    heights : ndarray
        Heights (m) on the grid ``grid_step * arange(N)``.
    grid_step : float
        Grid spacing (m).
    """
    n_min, n_max = band
    grid_step = 1.0 / (_ISO_POINTS_PER_WAVE * n_max)
    size = next_fast_len(max(math.ceil(length / grid_step), 2 * _ISO_POINTS_PER_WAVE), real=True)
    dn = 1.0 / (size * grid_step)
    k = np.arange(1, size // 2)        # below Nyquist: plain cosines
    lo = np.clip((k - 0.5) * dn, n_min, n_max)
    hi = np.clip((k + 0.5) * dn, n_min, n_max)
    amplitude = np.sqrt(2 * iso8608_band_power(gd0, waviness, lo, hi))
    # Phases for every harmonic, in band or not, so that narrowing the band
    # leaves the remaining waves unchanged.
    phase = rng.uniform(0.0, 2 * np.pi, size=len(k))
    spectrum = np.zeros(size // 2 + 1, dtype=complex)
    spectrum[k] = 0.5 * size * amplitude * np.exp(1j * phase)
    return irfft(spectrum, n=size), grid_step


# --- parsing -----------------------------------------------------------------


def parse_road(table: Table, wheels: WheelGeometry, base_dir: Path) -> Road:
    """Build the road described by a ``[road]`` table.

    Parameters
    ----------
    table : Table
        The ``[road]`` table (prefix ``"road"``).  Every key not used by its
        kind is reported as unknown.
    wheels : WheelGeometry
        The model's wheels; the heights' columns follow ``wheels.names``.
    base_dir : Path
        Directory of the scenario file, against which a CSV ``path`` is resolved.

    Returns
    -------
    Road

    Raises
    ------
    SuspensionSimError
        Naming the key (``road.amplitude``), or the CSV file, that is wrong.
    """
    kind = table.get("kind", str, choices=KINDS)
    road = _PARSERS[kind](table, wheels, Path(base_dir))
    table.done()
    return road


def _parse_none(table: Table, wheels: WheelGeometry, base_dir: Path) -> Road:
    return FlatRoad(wheels.n)


def _parse_step(table: Table, wheels: WheelGeometry, base_dir: Path) -> Road:
    amplitude = _per_wheel(table, "amplitude", wheels)
    time = _number(table, "time", 0.0, minimum=0.0)
    speed = _speed(table, required=False)
    if table.get("delay_rear", bool, False):
        if speed is None:
            raise table.error("speed", "delay_rear = true needs the speed (speed or speed_kmh)")
        onset = time + wheels.delays(speed)
    elif speed is not None:
        raise table.error("speed" if table.has("speed") else "speed_kmh",
                          "only used with delay_rear = true")
    else:
        onset = np.full(wheels.n, time)
    return StepRoad(tuple(amplitude), tuple(map(float, onset)), speed)


def _parse_square(table: Table, wheels: WheelGeometry, base_dir: Path) -> Road:
    amplitude = _number(table, "amplitude", 0.02, minimum=0.0, strict=True)
    frequency = _number(table, "frequency", 1 / 3, minimum=0.0, strict=True)
    lag = _number(table, "lag", 0.01, minimum=0.0)
    time = _number(table, "time", 0.0, minimum=0.0)
    symmetric = table.get("symmetric", bool, False)
    return SquareRoad(amplitude, frequency, lag, time, symmetric, wheels.n)


def _front_time(table: Table, speed: float) -> float:
    """When the obstacle reaches the front axle: ``time`` (s), or ``start`` (m ahead) at ``speed``."""
    if table.has("start") and table.has("time"):
        raise table.error("time", "give start or time, not both")
    if table.has("time"):
        return _number(table, "time", minimum=0.0)
    return _number(table, "start", 1.0, minimum=0.0) / speed


def _parse_bump(table: Table, wheels: WheelGeometry, base_dir: Path) -> Road:
    amplitude = _number(table, "amplitude")
    speed = _speed(table, required=True)
    length = _number(table, "length", 2.0, minimum=0.0, strict=True)
    width = _number(table, "width", 0.5, minimum=0.0, strict=True)
    side = table.get("side", str, "left", choices=("left", "right", "both"))
    front = _front_time(table, speed)
    under = _under_bump(np.asarray(wheels.y, dtype=float), side, width)
    info = {"amplitude": amplitude, "width": width, "side": side,
            "wheels_under": [n for n, u in zip(wheels.names, under) if u]}
    return BumpRoad(tuple(float(amplitude * u) for u in under),
                    tuple(map(float, front + wheels.delays(speed))), length, speed, info)


def _parse_cleat(table: Table, wheels: WheelGeometry, base_dir: Path, pothole: bool = False) -> Road:
    size = "depth" if pothole else "height"
    height = -_number(table, size, minimum=0.0, strict=True) if pothole else _number(table, size)
    if height == 0:
        raise table.error(size, "must not be 0 (< 0: a pothole)")
    speed = _speed(table, required=True)
    length = _number(table, "length", 0.1, minimum=0.0, strict=True)
    side = table.get("side", str, "both", choices=("left", "right", "both"))
    width = _number(table, "width", 0.5, minimum=0.0, strict=True)
    front = _front_time(table, speed)
    under = _under_bump(np.asarray(wheels.y, dtype=float), side, width)
    info = {"height": height, "side": side, "width": width,
            "wheels_under": [n for n, u in zip(wheels.names, under) if u]}
    return CleatRoad(tuple(float(height * u) for u in under), tuple(map(float, front + wheels.delays(speed))),
                     length, speed, info)


def _parse_pothole(table: Table, wheels: WheelGeometry, base_dir: Path) -> Road:
    return _parse_cleat(table, wheels, base_dir, pothole=True)


def _under_bump(y: np.ndarray, side: str, width: float) -> np.ndarray:
    if side == "both":
        return np.ones(len(y), dtype=bool)
    centre = y.max() if side == "left" else y.min()
    # A hair of slack so a wheel exactly at the edge is not lost to rounding.
    return np.abs(y - centre) <= width / 2 + 1e-12


def _parse_iso8608(table: Table, wheels: WheelGeometry, base_dir: Path) -> Road:
    road_class = table.get("class", str, choices=tuple(ISO_CLASSES))
    speed = _speed(table, required=True)
    duration = _number(table, "duration", minimum=0.0, strict=True)
    seed = table.count("seed", 0, maximum=2 ** 63 - 1)
    n_min = _number(table, "n_min", 0.011, minimum=0.0, strict=True)
    n_max = _number(table, "n_max", 2.83, minimum=0.0, strict=True)
    if n_max <= n_min:
        raise table.error("n_max", f"must be above n_min = {n_min}, got {n_max}")
    waviness = _number(table, "waviness", 2.0, minimum=0.0, strict=True)
    gd0 = iso8608_gd0(road_class)
    lateral, track = wheels.tracks()
    length = speed * duration + (max(wheels.x) - min(wheels.x))
    budget.check(length * _ISO_POINTS_PER_WAVE * n_max, len(wheels.tracks()[0]), what="the ISO 8608 road profile",
                 file=table.file, key=table.key("duration"))   # before its arrays exist
    streams = np.random.SeedSequence(seed).spawn(len(lateral))
    built = [iso8608_profile(gd0, waviness, (n_min, n_max), length, np.random.default_rng(s))
             for s in streams]
    variance = float(iso8608_band_power(gd0, waviness, n_min, n_max))
    info = {"class": road_class, "seed": seed, "duration": duration, "n_min": n_min,
            "n_max": n_max, "waviness": waviness, "gd0": gd0, "rms": math.sqrt(variance),
            "tracks_y": [float(v) for v in lateral]}
    return RandomRoad(built[0][1], np.stack([p for p, _ in built]), tuple(int(i) for i in track),
                      tuple(map(float, wheels.delays(speed))), speed, info)


def _parse_csv(table: Table, wheels: WheelGeometry, base_dir: Path) -> Road:
    path = base_dir / table.get("path", str)
    if not path.is_file():
        message = "is a directory, expected a CSV file" if path.is_dir() else "file not found"
        raise SuspensionSimError(message, file=str(path), key=table.key("path"))
    return read_csv_road(path, wheels)


_PARSERS = {"none": _parse_none, "step": _parse_step, "square": _parse_square,
            "bump": _parse_bump, "cleat": _parse_cleat, "pothole": _parse_pothole, "iso8608": _parse_iso8608,
            "csv": _parse_csv}


# --- CSV ---------------------------------------------------------------------


def read_csv_road(path: Path, wheels: WheelGeometry) -> TableRoad:
    """Read a road from CSV: a header row, then ``t`` and height columns.

    The first column is ``t`` (s, strictly increasing).  Then either one
    height column (any name), applied to every wheel, or one per wheel named
    as ``wheels.names``, in any order.  Heights are interpolated linearly and
    held at the first and last values outside the file's times.

    Raises
    ------
    SuspensionSimError
        With ``file=path``, one line saying what is wrong and on which line.
    """
    rows = _csv_rows(path)
    if not rows:
        raise SuspensionSimError("empty file, expected a header row: t, then heights", file=str(path))
    (_, header), data = rows[0], rows[1:]
    order = _csv_columns(path, [h.strip() for h in header], wheels)
    if not data:
        raise SuspensionSimError("no data rows after the header", file=str(path))
    table = np.array([_csv_numbers(path, line, row, len(header)) for line, row in data])
    time = table[:, 0]
    bad = np.flatnonzero(np.diff(time) <= 0)
    if bad.size:
        line = data[bad[0] + 1][0]
        raise SuspensionSimError(f"line {line}: time {time[bad[0] + 1]:g} does not increase "
                                 f"(previous {time[bad[0]]:g})", file=str(path))
    return TableRoad(time, table[:, 1:][:, order], str(path))


def _csv_rows(path: Path) -> list[tuple[int, list[str]]]:
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:
            return [(n, row) for n, row in enumerate(csv.reader(f), start=1)
                    if any(cell.strip() for cell in row)]
    except UnicodeDecodeError:
        raise SuspensionSimError("not a text CSV file", file=str(path)) from None
    except csv.Error as exc:
        raise SuspensionSimError(f"malformed CSV: {exc}", file=str(path)) from None


def _csv_columns(path: Path, header: list[str], wheels: WheelGeometry) -> list[int]:
    """Index into the height columns for each wheel, in ``wheels.names`` order."""
    if not header or header[0] != "t":
        raise SuspensionSimError(f"line 1: first column must be 't', got {header[0]!r}", file=str(path))
    names = header[1:]
    if len(names) == 1:
        return [0] * wheels.n
    if sorted(names) == sorted(wheels.names) and len(set(names)) == len(names):
        return [names.index(n) for n in wheels.names]
    raise SuspensionSimError(f"line 1: expected one height column or one per wheel "
                             f"({', '.join(wheels.names)}), got {', '.join(names) or 'none'}",
                             file=str(path))


def _csv_numbers(path: Path, line: int, row: list[str], width: int) -> list[float]:
    if len(row) != width:
        raise SuspensionSimError(f"line {line}: expected {width} values, got {len(row)}", file=str(path))
    try:
        values = [float(cell) for cell in row]
    except ValueError:
        cell = next(c for c in row if not _is_float(c))
        raise SuspensionSimError(f"line {line}: not a number: {cell.strip()!r}", file=str(path)) from None
    if not all(math.isfinite(v) for v in values):
        raise SuspensionSimError(f"line {line}: values must be finite", file=str(path))
    return values


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


# --- small readers -----------------------------------------------------------


def _times(t) -> np.ndarray:
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1:
        raise ValueError(f"times must be a 1-D array, got shape {t.shape}")
    return t


def _number(table: Table, name: str, default: Any = ..., *, minimum: float | None = None,
            strict: bool = False) -> float:
    """A finite number, ``> minimum`` if ``strict`` else ``>= minimum``."""
    value = table.get(name, float, default)
    if not math.isfinite(value):
        raise table.error(name, f"must be finite, got {value!r}")
    if minimum is not None and (value <= minimum if strict else value < minimum):
        raise table.error(name, f"must be {'>' if strict else '>='} {minimum:g}, got {value:g}")
    return value


def _speed(table: Table, required: bool) -> float | None:
    """``speed`` (m/s) or ``speed_kmh``, at most one of them, > 0."""
    if table.has("speed") and table.has("speed_kmh"):
        raise table.error("speed_kmh", "give speed or speed_kmh, not both")
    if table.has("speed_kmh"):
        return _number(table, "speed_kmh", minimum=0.0, strict=True) * KMH
    if required or table.has("speed"):
        return _number(table, "speed", minimum=0.0, strict=True)
    return None


def _per_wheel(table: Table, name: str, wheels: WheelGeometry) -> np.ndarray:
    """A number for every wheel, or a list with one number per wheel."""
    value = table.get(name, (float, list))
    if isinstance(value, float):
        values = [value] * wheels.n
    else:
        values = value
        if len(values) != wheels.n:
            raise table.error(name, f"expected {wheels.n} values, one per wheel "
                                    f"({', '.join(map(repr, wheels.names))}), got {len(values)}")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            raise table.error(name, f"expected numbers, got {values!r}")
    values = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(values)):
        raise table.error(name, "must be finite")
    return values

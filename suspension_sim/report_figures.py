"""The run report's figures: every simulation overlaid, the worst one for the figure's metric highlighted.

One figure per quantity, one panel per corner or actuator (with one y-scale
for all panels of a figure, so corners compare at a glance): body
acceleration (raw, and ISO 2631-1 Wk-weighted), handling (tyre deflection,
with the lift-off line at minus the static deflection), suspension workspace
(travel, with the bump stops), control force (the strut force beyond its
static part, with the force limit where there is one), body displacement
(heave), roll and pitch where the model has them, and the closed-loop
frequency response where the log has a controller artifact.

In every figure the simulation that is worst for the figure's metric is
drawn in red and named in the legend with its parameter values and the
metric's value; the nominal is black; the other vertices are faded grey.
The open-loop phase (before the controller starts) is shaded and every fault
onset is a labelled vertical line.  Every line, shade and threshold has a
legend entry.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from . import canvas, iso2631
from .errors import SuspensionSimError
from .metrics import CORNERS, corner_name

FIGSIZE = (7.5, 4.4)
HIGHLIGHT = "tab:red"
NOMINAL = "k"
FADED = "0.65"
STOP = "tab:orange"
LIFT_OFF = "tab:blue"
LIMIT = "tab:purple"
FAULT = "tab:green"


@dataclass(frozen=True)
class Phases:
    """The run's phases, from the scenario: controller start and fault onsets."""

    controller_start: float
    faults: tuple[tuple[float, str], ...]   # (onset time s, description)
    duration: float

    def note(self) -> str:
        parts = []
        if self.controller_start > 0:
            parts.append(f"open loop 0-{self.controller_start:g} s")
        parts += [f"{what} from {t:g} s" for t, what in self.faults]
        return "; ".join(parts)


def phases_of(s) -> Phases:
    faults = []
    for f in s.actuator.faults:
        who = corner_name(f.actuator) if f.actuator in CORNERS else f.actuator
        what = f"actuator {who} failed" if f.efficiency == 0 else f"actuator {who} at {f.efficiency:.0%}"
        faults.append((0.0 if f.static else float(f.time), what))
    return Phases(float(s.loop.controller_start), tuple(faults), float(s.loop.duration))


@dataclass
class Panel:
    """One axes: ``data`` is (nsim, samples) against ``t``; ``worst`` the simulation highlighted."""

    title: str
    t: np.ndarray
    data: np.ndarray
    worst: int
    worst_text: str                                # "peak |travel| = 19.3 mm"
    lines: list = field(default_factory=list)      # (y, legend label, colour)


def _mark_phases(ax, phases: Phases | None) -> None:
    if phases is None:
        return
    if phases.controller_start > 0:
        ax.axvspan(0, phases.controller_start, color="0.88", zorder=0,
                   label=f"open loop (controller off, 0-{phases.controller_start:g} s)")
    for t, what in phases.faults:
        if t > 0:
            ax.axvline(t, color=FAULT, ls="-.", lw=1.0, zorder=1, label=f"fault: {what} from {t:g} s")


@canvas.styled
def overlay(title: str, ylabel: str, panels: list[Panel], names: list[str], phases: Phases | None,
            xlabel: str = "time (s)", sharey: bool = True, subtitle: str = ""):
    """A figure of ``panels`` (two columns if more than one), one legend below them all."""
    n = len(panels)
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    fig, axes = canvas.subplots(rows, cols, figsize=(FIGSIZE[0], 1.9 * rows + 1.7), squeeze=False,
                                sharex=True, sharey=sharey)
    handles: dict[str, object] = {}
    for j, p in enumerate(panels):
        ax = axes[j // cols][j % cols]
        _mark_phases(ax, phases)
        nsim = p.data.shape[0]
        p.t = p.t[:p.data.shape[1]]   # states have one sample more (the end) than forces and roads
        for i in range(nsim):
            if i in (0, p.worst):
                continue
            ax.plot(p.t, p.data[i], color=FADED, lw=0.5, alpha=0.6, zorder=2,
                    label="other vertices" if nsim > 2 else "other vertex")
        if p.worst != 0:
            ax.plot(p.t, p.data[0], color=NOMINAL, lw=0.9, zorder=3, label="nominal")
        who = names[p.worst]
        ax.plot(p.t, p.data[p.worst], color=HIGHLIGHT, lw=1.3, zorder=4,
                label=f"worst {p.worst_text}: {who}")
        for y, label, colour in p.lines:
            ax.axhline(y, color=colour, ls="--", lw=0.9, zorder=5, label=label)
        ax.set_title(p.title)
        ax.set_ylabel(ylabel)
        if j // cols == rows - 1 or j + cols >= n:
            ax.set_xlabel(xlabel)
            ax.xaxis.set_tick_params(labelbottom=True)
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    for j in range(n, rows * cols):
        axes[j // cols][j % cols].axis("off")
    at_start = [f"{what} from the start" for t, what in (phases.faults if phases else ()) if t <= 0]
    subtitle = "; ".join(x for x in (subtitle, *at_start) if x)
    fig.suptitle(title + (f"\n{_wrap(subtitle, 95)}" if subtitle else ""), fontsize=10)
    ncol = 1 if max(map(len, handles)) > 60 else 2
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=ncol, frameon=False)
    layout(fig)
    return fig


def _wrap(text: str, width: int) -> str:
    import textwrap
    return "\n".join(textwrap.wrap(text, width))


@canvas.styled
def layout(fig, size: tuple[float, float] | None = None) -> None:
    """Tight layout above the figure's legend (at the bottom); at ``size`` (inches) if given."""
    if size is not None:
        fig.set_size_inches(*size)
    fig.canvas.draw()
    h = sum(leg.get_window_extent().height for leg in fig.legends) / fig.dpi / fig.get_figheight()
    fig.tight_layout(rect=(0, min(0.7, h + 0.01), 1, 1))


def _worst(values) -> int:
    v = np.asarray(values, float)
    v = np.where(np.isfinite(v), v, np.inf)
    return int(np.argmax(v))


def _peak_abs(a: np.ndarray) -> np.ndarray:
    """Per simulation, the peak of |a| over every axis but the first, NaN samples ignored."""
    flat = np.abs(a.reshape(a.shape[0], -1))
    return np.nanmax(np.where(np.isfinite(flat), flat, np.nan), axis=1)


def _valid(tr, data: np.ndarray) -> np.ndarray:
    """``data`` (nsim, samples, ...) with the samples after a simulation was stopped set to NaN."""
    out = np.array(data, float)
    for i, st in enumerate(tr.status):
        if not st.ok and st.stopped_at is not None:
            out[i, max(1, int(round(st.stopped_at / tr.control_step))):] = np.nan
    return out


def _joint_qpos(compiled, name: str) -> int | None:
    import mujoco
    j = mujoco.mj_name2id(compiled.model, mujoco.mjtObj.mjOBJ_JOINT, name)
    return None if j < 0 else int(compiled.model.jnt_qposadr[j])


def _actuator_name(a: str) -> str:
    return corner_name(a) if a in CORNERS else f"actuator {a}"


def body_acceleration(tr, pr, table, names, phases):
    dt = tr.control_step
    acc = _valid(tr, np.diff(tr.qvel[:, :, pr[0].heave_dof], axis=1) / dt)
    weighted = np.full_like(acc, np.nan)
    aw = np.zeros(tr.nsim)
    for i in range(tr.nsim):
        n = int(np.isfinite(acc[i]).sum())
        weighted[i, :n] = iso2631.weight(acc[i, :n], dt)
        aw[i] = np.sqrt(np.mean(weighted[i, :n] ** 2)) if n else np.nan
    peak = [m.peak_body_acceleration for m in table]
    t = tr.t[1:acc.shape[1] + 1]
    raw_w, wk_w = _worst(peak), _worst(aw)
    panels = [Panel("raw (heave acceleration of the body)", t, acc, raw_w, f"peak |a| = {peak[raw_w]:.3g} m/s²"),
              Panel("ISO 2631-1 Wk-weighted", t, weighted, wk_w, f"a_w = {aw[wk_w]:.3g} m/s² RMS")]
    return overlay("Body acceleration", "acceleration (m/s²)", panels, names, phases,
                   subtitle="a_w: RMS of the Wk-weighted acceleration (ISO 2631-1 vertical comfort)"), aw


def handling(tr, models, pr, table, names, phases):
    defl = _valid(tr, tr.road[None] - tr.tyre_length) * 1e3
    corners = pr[0].names
    k = np.array([q.tyre_stiffness for q in pr])
    static = np.array([q.tyre_static for q in pr]) / k * 1e3          # mm, per simulation and corner
    dlr = [m.dynamic_load_ratio for m in table]
    w = _worst(dlr)
    panels = []
    for j, c in enumerate(corners):
        lines = [(-static[w, j], "lift-off (tyre unloaded, minus the static deflection) of the worst run", LIFT_OFF)]
        if w != 0 and not np.isclose(static[0, j], static[w, j]):
            lines.append((-static[0, j], "lift-off of the nominal", "tab:cyan"))
        panels.append(Panel(corner_name(c), tr.t, defl[:, :, j], w,
                            f"dynamic load ratio = {dlr[w]:.3g}", lines))
    off = (_valid(tr, tr.tyre_force) <= 0).sum(axis=1) * tr.control_step     # (nsim, corners), s
    where = [f"{corner_name(c)} {off[i, j]:.3g} s in {names[i]}" for i in range(tr.nsim)
             for j, c in enumerate(corners) if off[i, j] > 0]
    sub = ("lift-off: " + "; ".join(where[:4]) + (f"; and {len(where) - 4} more" if len(where) > 4 else "")
           ) if where else "no lift-off in any simulation"
    return overlay("Handling: tyre deflection (road minus wheel; positive compresses the tyre)",
                   "tyre deflection (mm)", panels, names, phases, subtitle=sub)


def suspension_workspace(tr, pr, table, names, phases):
    p = pr[0]
    q = list(p.travel_qpos)
    travel = _valid(tr, tr.qpos[:, :, q] - tr.qpos[:, :1, q]) * 1e3
    peak = [m.peak_travel for m in table]
    w = _worst(peak)
    lines = []
    if p.travel_limit:
        lines = [(p.travel_limit * 1e3, f"bump stop (±{p.travel_limit * 1e3:g} mm)", STOP),
                 (-p.travel_limit * 1e3, f"bump stop (±{p.travel_limit * 1e3:g} mm)", STOP)]
    panels = [Panel(corner_name(c), tr.t, travel[:, :, j], w, f"peak |travel| = {peak[w] * 1e3:.3g} mm", lines)
              for j, c in enumerate(p.names)]
    return overlay("Suspension workspace: travel (wheel relative to body)", "travel (mm)", panels, names, phases,
                   subtitle="" if p.travel_limit else "bump stops off in this run")


def control_force(tr, pr, table, names, acts, phases):
    static = np.array([q.strut_static for q in pr])            # (nsim, struts)
    force = _valid(tr, tr.strut_force - static[:, None, :])
    peak = [m.peak_actuator_force for m in table]
    w = _worst(peak)
    limit = pr[0].force_limit
    panels = []
    for j, a in enumerate(acts):
        lines = []
        if limit:
            lines = [(limit - static[w, j], f"force limit (±{limit:g} N total, less the static part)", LIMIT),
                     (-limit - static[w, j], f"force limit (±{limit:g} N total, less the static part)", LIMIT)]
        panels.append(Panel(_actuator_name(a), tr.t, force[:, :, j], w,
                            f"peak |F - F_static| = {peak[w]:.4g} N", lines))
    st = ", ".join(f"{_actuator_name(a)} {static[0, j]:.4g} N" for j, a in enumerate(acts))
    return overlay("Control force: strut force beyond its static part", "force (N)", panels, names, phases,
                   subtitle=f"static part (nominal, reported on its own): {st}")


def body_motion(tr, models, names, phases) -> dict:
    out = {}
    for joint, title, unit, scale in (("heave", "Body displacement (heave)", "displacement (mm)", 1e3),
                                      ("roll", "Roll angle of the body", "angle (mrad)", 1e3),
                                      ("pitch", "Pitch angle of the body", "angle (mrad)", 1e3)):
        q = _joint_qpos(models[0], joint)
        if q is None:
            continue
        a = _valid(tr, tr.qpos[:, :, q] - tr.qpos[:, :1, q]) * scale
        peak = _peak_abs(a)
        w = _worst(peak)
        what = unit.split(" (")[1].rstrip(")")
        panel = Panel(joint, tr.t, a, w, f"peak |{joint}| = {peak[w]:.3g} {what}")
        out["body_displacement" if joint == "heave" else joint] = overlay(title, unit, [panel], names, phases)
    return out


# ---------------------------------------------------------------- closed-loop frequency response

_OUTPUT_WORDS = {"deflection": "suspension deflection", "tyre": "tyre deflection", "roll": "roll angle",
                 "pitch": "pitch angle", "handling": "tyre deflection", "workspace": "suspension travel"}


def output_name(z: str, actuators) -> str:
    """A performance output's name in words: ``handling_de`` -> ``tyre deflection, front left (de)``."""
    if z.startswith("u_"):
        a = actuators[int(z[2:])]
        return f"force of {_actuator_name(a)} (weighted by sqrt(rho))"
    for prefix, what in (("handling_", "tyre deflection"), ("workspace_", "suspension travel")):
        if z.startswith(prefix):
            return f"{what}, {corner_name(z[len(prefix):])}"
    return _OUTPUT_WORDS.get(z, z)


def input_name(w: str) -> str:
    """A disturbance's name in words: ``w_de`` -> ``road at front left (de)``."""
    corner = w.split("_", 1)[1] if "_" in w and w != "dz_r" else ""
    if w == "dz_r":
        return "road velocity dz_r"
    return f"road at {corner_name(corner)}" if corner else f"road {w}"


def _closed_loop(art, params, control_step):
    """``(A, B, Cz, Dz, z names, w names)`` of the loop of ``art`` on the linear plant at ``params``."""
    from .controllers import DynamicFeedback, from_artifact
    from .plants import build_plant, get_model
    model = get_model(art.plant)
    plant = build_plant(art.plant, params, art.passive)
    n, nw = plant.n_states, plant.B1.shape[1]
    ctrl = from_artifact(art, art.plant, tuple(plant.states), tuple(plant.actuators))
    if isinstance(ctrl, DynamicFeedback):   # xi' = Ac xi + Bc y, u = Cc xi + Dc y, y = M x + W w
        Ac, Bc, Cc, Dc, M, W = ctrl.Ac, ctrl.Bc, ctrl.Cc, ctrl.Dc, ctrl.M, ctrl.W
    else:                                   # u = D y, y = M x + W w
        law = ctrl.law(n, control_step)
        if law.dynamic:
            return None
        Dc, M, W = law.D, law.M, law.W
        Ac, Bc, Cc = np.zeros((0, 0)), np.zeros((0, M.shape[0])), np.zeros((Dc.shape[0], 0))
    W = np.zeros((M.shape[0], nw)) if W is None else np.asarray(W, float)
    if W.shape[1] != nw:
        return None
    C, D, znames = model.performance(params, {**model.weights, **art.weights})
    A = np.block([[plant.A + plant.B2 @ Dc @ M, plant.B2 @ Cc], [Bc @ M, Ac]])
    B = np.vstack([plant.B1 + plant.B2 @ Dc @ W, Bc @ W])
    Cz = np.hstack([C + D @ Dc @ M, D @ Cc])
    return A, B, Cz, D @ Dc @ W, tuple(znames), tuple(plant.disturbances), tuple(plant.actuators)


def attached_artifact(log):
    """The controller artifact attached to the log, or None."""
    from .artifact import from_json
    names = [n for n in log.attachments if n.endswith(".json")]
    if not names:
        return None
    try:
        return from_json(json.loads(log.attachments[names[0]]))
    except (SuspensionSimError, ValueError):
        return None


def singular_values(log, names):
    """Closed-loop ``G_zw(j 2 pi f)`` with the attached artifact, per simulation; None if not applicable.

    Left: the largest singular value from all road inputs to all performance
    outputs, every simulation (worst: the highest peak, the H∞ norm on the
    grid).  Right: for the worst simulation, the gain from all road inputs
    to each output ``z_k`` (the norm of row k), one named line per output.
    """
    art = attached_artifact(log)
    if art is None:
        return None
    tr = log.trajectories
    freqs = np.logspace(-1, 2, 300)   # Hz
    sigma, rows = [], []
    for params in tr.parameters:
        try:
            loop = _closed_loop(art, params, tr.control_step)
        except SuspensionSimError:
            return None
        if loop is None:
            return None
        A, B, Cz, Dz, znames, wnames, acts = loop
        G = np.array([Cz @ np.linalg.solve(2j * np.pi * f * np.eye(A.shape[0]) - A, B) + Dz for f in freqs])
        sigma.append(np.linalg.svd(G, compute_uv=False)[:, 0])
        rows.append(np.linalg.norm(G, axis=2))   # (freqs, outputs): gain from all inputs to each output
    sigma = np.array(sigma)
    w = _worst(sigma.max(axis=1))
    return _singular_values_figure(freqs, sigma, rows, w, names, znames, wnames, acts, art)


@canvas.styled
def _singular_values_figure(freqs, sigma, rows, w, names, znames, wnames, acts, art):
    fig, (ax, bx) = canvas.subplots(1, 2, figsize=(FIGSIZE[0], 3.6 + 0.14 * (len(znames) + 3)), sharey=True)
    db = lambda g: 20 * np.log10(np.maximum(g, 1e-300))
    for i in range(len(sigma)):
        if i not in (0, w):
            ax.semilogx(freqs, db(sigma[i]), color=FADED, lw=0.5, alpha=0.6, zorder=2, label="other vertices")
    if w != 0:
        ax.semilogx(freqs, db(sigma[0]), color=NOMINAL, lw=0.9, zorder=3, label="nominal")
    peak = sigma[w].max()
    ax.semilogx(freqs, db(sigma[w]), color=HIGHLIGHT, lw=1.3, zorder=4,
                label=f"worst peak {peak:.4g} ({db(peak):.1f} dB) at {freqs[np.argmax(sigma[w])]:.3g} Hz: {names[w]}")
    ins = ", ".join(input_name(x) for x in wnames)
    ax.set_title("largest singular value, all road inputs -> all of z", fontsize=8)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("gain (dB)")
    colours = canvas.colours("tab20")
    for k, z in enumerate(znames):
        bx.semilogx(freqs, db(rows[w][:, k]), color=colours[k % len(colours)], lw=1.0,
                    ls="-" if k < 10 else "--", label=f"worst run, all road inputs -> {output_name(z, acts)}")
    bx.set_title("worst run: all road inputs -> each output z_k", fontsize=8)
    bx.set_xlabel("frequency (Hz)")
    fig.suptitle(f"Closed-loop frequency response of {art.name} ({art.method}): road -> performance output z\n"
                 + _wrap(f"inputs: {ins}; z: the design's weighted outputs (weights {_weights(art)})", 110),
                 fontsize=8.5)
    hs, ls = [], []
    for a in (ax, bx):
        for h, lab in zip(*a.get_legend_handles_labels()):
            if lab not in ls:
                hs.append(h)
                ls.append(lab)
    fig.legend(hs, ls, loc="lower center", ncol=1 if max(map(len, ls)) > 60 else 2, frameon=False, fontsize=6.5)
    layout(fig)
    return fig


def _weights(art) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in sorted(art.weights.items()))

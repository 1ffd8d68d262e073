"""Thesis figs. 5.58-5.64: the Youla design against LQR (Thompson) and the passive suspension.

``python -m suspension_sim.youla_compare OUTDIR`` writes the seven figures
(frequency responses of ``y_s`` and ``y_c`` from the road ``r``; unit road-
step responses of ``y_s``, ``y_c``, the workspace ``y_c - y_s``, the force
``u`` and its derivative) and prints the H-infinity cost of each design on
the §5.5 output ``z = [W1 (r - y_c), W2 (y_c - y_s), W3 u]`` and the cost
against the Ritz dimension ``N``.

* Youla: ``controllers/thesis_quarter_youla.json`` (its realization).
* LQR: ``controllers/thesis_quarter_lqr.json``, thesis (5.8), Thompson's
  weights; ``u = K (x - E r)`` (the thesis's change of variables).
* Passive: ``K_s = 19960 N/m``, ``C_s = 1861 N s/m`` (§5.5), ``u = 0``.

All linear, continuous time; no MuJoCo.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import analysis, canvas, resources
from .artifact import load_artifact
from .errors import InfeasibleDesign
from .html_report import write_file
from .lti import StateSpace
from .plants import build_plant
from .spec import YoulaOptions, load_spec
from .synthesis import youla

CONTROLLERS = resources.folder("controllers")
YOULA = CONTROLLERS / "thesis_quarter_youla.json"
LQR = CONTROLLERS / "thesis_quarter_lqr.json"
SPEC = CONTROLLERS / "thesis_quarter_youla.toml"


def designs(youla_path: Path = YOULA, lqr_path: Path = LQR) -> dict[str, StateSpace]:
    """Closed loops from ``r`` to ``o = (y_s, y_c, u)``, by design name."""
    art = load_artifact(youla_path)
    o = youla.options_from_spec(load_spec(SPEC))
    plant = build_plant("thesis-quarter", art.parameters)
    sf = youla.standard_form(plant, o)
    real = art.details["realization"]
    K = tuple(np.array(real[k], float) for k in "ABCD")
    _, out_y = youla.closed_loop(sf, *K)

    lqr = load_artifact(lqr_path)
    Kx = np.array(lqr.K, float)
    E = np.array(lqr.change_of_variables, float)
    A = plant.A + plant.B2 @ Kx
    B = plant.B1 - plant.B2 @ Kx @ E
    out_l = StateSpace(A, B, sf.Co + sf.Dou @ Kx, -sf.Dou @ Kx @ E)

    pp = build_plant("thesis-quarter", passive=True)
    out_p = StateSpace(pp.A, pp.B1, sf.Co, np.zeros((3, 1)))
    return {"Youla": out_y, "LQR": out_l, "passive": out_p}, sf


def z_of(out: StateSpace, sf) -> StateSpace:
    return StateSpace(out.A, out.B, sf.Zo @ out.C, sf.Zo @ out.D + sf.Zr)


def force_rate(out: StateSpace) -> StateSpace:
    """``du/dt`` for ``t > 0`` (the impulse of a feedthrough jump at ``t = 0`` left out)."""
    Cu = out.C[2:3]
    return StateSpace(out.A, out.B, Cu @ out.A, Cu @ out.B)


def figure_data(horizon: float = 3.0, points: int = 3001, f_range=(0.05, 100.0), n_freq: int = 800) -> dict:
    """The data of figs. 5.58-5.64 for every design, plus each design's H-infinity cost."""
    loops, sf = designs()
    f = np.logspace(np.log10(f_range[0]), np.log10(f_range[1]), n_freq)         # Hz
    t = np.linspace(0.0, horizon, points)
    data = {"f": f, "t": t, "designs": {}}
    for name, out in loops.items():
        H = out.freq(2 * np.pi * f)[:, :, 0]
        s = out.step(t)[:, :, 0]
        data["designs"][name] = {
            "freq_y_s": np.abs(H[:, 0]), "freq_y_c": np.abs(H[:, 1]),
            "step_y_s": s[:, 0], "step_y_c": s[:, 1], "step_workspace": s[:, 1] - s[:, 0],
            "step_force": s[:, 2], "step_force_rate": force_rate(out).step(t)[:, 0, 0],
            "hinf": analysis.hinf_norm(z_of(out, sf), rtol=1e-8),
        }
    return data


def cost_vs_N(Ns=range(1, 6), constrained: bool = True) -> list[tuple[int, float, float]]:
    """``(N, gridded cost, true H-infinity norm)``; ``inf`` where the constraints are infeasible."""
    o = youla.options_from_spec(load_spec(SPEC))
    plant = build_plant("thesis-quarter")
    rows = []
    for N in Ns:
        opts = YoulaOptions(**{**o.__dict__, "N": N,
                                     **({} if constrained else {"tracking_limit": None, "force_limit": None})})
        try:
            r = youla.synthesize(plant, opts, f"youla N={N}")
            rows.append((N, r.gridded_bound, youla.verify(r).worst_true_norm))
        except InfeasibleDesign:
            rows.append((N, float("inf"), float("inf")))
    return rows


FIGURES = [
    ("fig_5_58_freq_y_s", "freq_y_s", "|y_s / r|", "Fig. 5.58: frequency response of y_s"),
    ("fig_5_59_freq_y_c", "freq_y_c", "|y_c / r|", "Fig. 5.59: frequency response of y_c"),
    ("fig_5_60_step_y_s", "step_y_s", "y_s (m per m of step)", "Fig. 5.60: step response of y_s"),
    ("fig_5_61_step_y_c", "step_y_c", "y_c (m per m of step)", "Fig. 5.61: step response of y_c"),
    ("fig_5_62_step_workspace", "step_workspace", "y_c - y_s (m per m)", "Fig. 5.62: suspension workspace"),
    ("fig_5_63_step_force", "step_force", "u (N per m of step)", "Fig. 5.63: control force"),
    ("fig_5_64_step_force_rate", "step_force_rate", "du/dt (N/s per m)", "Fig. 5.64: control force derivative"),
]


def write_figures(data: dict, outdir: str | Path) -> list[Path]:
    """The figures of :data:`FIGURES` as PNG files in ``outdir`` (each written whole or not at all)."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    return [write_file(outdir / f"{stem}.png", canvas.saved(_figure(data, key, ylabel, title), dpi=120, house=False))
            for stem, key, ylabel, title in FIGURES]


def _figure(data: dict, key: str, ylabel: str, title: str):
    style = {"Youla": "-", "LQR": "--", "passive": ":"}
    with canvas.style(house=False):
        fig, ax = canvas.subplots(1, 1, figsize=(6, 4))
        freq = key.startswith("freq")
        x = data["f"] if freq else data["t"]
        for name, d in data["designs"].items():
            (ax.loglog if freq else ax.plot)(x, d[key], style[name], label=name)
        ax.set_xlabel("frequency (Hz)" if freq else "time (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
    return fig


def table(data: dict, rows_c, rows_f) -> str:
    lines = ["H-infinity cost on z = [W1 (r - y_c), W2 (y_c - y_s), W3 u]  (W = 1, 1, 8e-6)",
             f"{'design':10s} {'Hinf':>9s} {'max|u| N/m':>11s} {'max y_c':>8s} {'max|ws|':>8s}"]
    for name, d in data["designs"].items():
        lines.append(f"{name:10s} {d['hinf']:9.5f} {np.abs(d['step_force']).max():11.4g} "
                     f"{d['step_y_c'].max():8.4f} {np.abs(d['step_workspace']).max():8.4f}")
    lines.append("")
    lines.append("cost vs N (Ritz basis a = 15); 'no step constr.' drops tracking/force limits, keeps y_c/r(0) = 1")
    lines.append(f"{'N':>2s} {'gridded (constr.)':>18s} {'true':>9s} {'no step constr.':>16s} {'true':>9s}")
    for (N, gc, tc), (_, gf, tf) in zip(rows_c, rows_f):
        lines.append(f"{N:2d} {gc:18.5f} {tc:9.5f} {gf:16.5f} {tf:9.5f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    outdir = Path(argv[0]) if argv else Path("youla_figures")
    data = figure_data()
    paths = write_figures(data, outdir)
    print(table(data, cost_vs_N(constrained=True), cost_vs_N(constrained=False)))
    print(f"wrote {len(paths)} figures to {outdir}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""A campaign's plots: each metric against each swept parameter, the LMI bound against the measured
cost, pass/fail over the first two parameters."""
from __future__ import annotations

import math
from pathlib import Path

from .parse import Campaign
from .summary import number

PLOT_METRICS = ("iso_wk_rms", "peak_travel", "dynamic_load_ratio", "peak_actuator_force", "measured_cost")


def make_plots(rows: list[dict], c: Campaign, directory: Path) -> list[Path]:
    """Metric against each parameter, bound against measured cost, pass/fail over two parameters."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    written = []
    names = [ctl.name for ctl in c.controllers]
    colors = {n: plt.cm.tab10(i % 10) for i, n in enumerate(names)}
    metrics_ = [m for m in PLOT_METRICS if any(math.isfinite(number(r[m])) for r in rows)]
    for p in c.parameters:
        fig, axes = plt.subplots(1, len(metrics_), figsize=(3.6 * len(metrics_), 3.2), squeeze=False)
        for ax, m in zip(axes[0], metrics_):
            for n in names:
                rs = [r for r in rows if r["controller"] == n]
                ok = [r for r in rs if r["stable"] is True]
                ax.scatter([number(r[f"param_{p}"]) for r in ok], [number(r[m]) for r in ok], s=10,
                           color=colors[n], label=n)
                bad = [r for r in rs if r["stable"] is not True]
                if bad:
                    ax.scatter([number(r[f"param_{p}"]) for r in bad], [0.0] * len(bad), marker="x",
                               color=colors[n])
            ax.set_xlabel(p)
            ax.set_title(m, fontsize=9)
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        written.append(_save(fig, directory / f"metric_vs_{p}.png", plt))
    measured = [r for r in rows if math.isfinite(number(r["measured_cost"])) and math.isfinite(number(r["bound"]))]
    if measured:
        fig, ax = plt.subplots(figsize=(5, 4))
        for n in names:
            rs = [r for r in measured if r["controller"] == n]
            if rs:
                ax.scatter([number(r["bound"]) for r in rs], [number(r["measured_cost"]) for r in rs], s=12,
                           color=colors[n], label=n)
        top = max(max(number(r["bound"]), number(r["measured_cost"])) for r in measured)
        ax.plot([0, top], [0, top], "k--", lw=0.8, label="measured = bound")
        ax.set_xlabel("LMI bound")
        ax.set_ylabel("measured cost sqrt(int z'z)/a")
        ax.legend(fontsize=7)
        fig.tight_layout()
        written.append(_save(fig, directory / "bound_vs_measured.png", plt))
    if len(c.parameters) >= 2:
        p, q = c.parameters[:2]
        fig, axes = plt.subplots(1, len(names), figsize=(3.4 * len(names), 3.2), squeeze=False)
        for ax, n in zip(axes[0], names):
            rs = [r for r in rows if r["controller"] == n]
            for r in rs:
                if r["stable"] is not True:
                    style = dict(marker="x", color="red")
                elif r["bound_held"] is False:
                    style = dict(marker="s", color="orange")
                else:
                    style = dict(marker="o", color="green")
                ax.scatter(number(r[f"param_{p}"]), number(r[f"param_{q}"]), s=14, **style)
            ax.set_xlabel(p)
            ax.set_ylabel(q)
            ax.set_title(n, fontsize=9)
        fig.suptitle("pass (green o), bound exceeded (orange s), diverged (red x)", fontsize=9)
        fig.tight_layout()
        written.append(_save(fig, directory / f"passfail_{p}_{q}.png", plt))
    return written


def _save(fig, path: Path, plt) -> Path:
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path

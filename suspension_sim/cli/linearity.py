"""``suspension-sim linearity SCENARIO.toml``: the step amplitude at which the loop stops being linear."""
from __future__ import annotations


from ..linearity import linear_limit, step_sweep
from ..scenario import build_run, load_scenario
from .inputs import resolve

DEFAULT_AMPLITUDES = (0.001, 0.005, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.08, 0.10)


def register(sub) -> None:
    p = sub.add_parser("linearity", help="sweep a road step's amplitude on a scenario's nominal model and controller")
    p.add_argument("scenario", help="scenario file (its model, physics and controller are used; its road is not)")
    p.add_argument("--amplitudes", type=positive_number, nargs="+", default=list(DEFAULT_AMPLITUDES),
                   help="step heights (m), each > 0 and at most 1 m")
    p.add_argument("--tolerance", type=positive_number, default=1e-3,
                   help="relative departure from the linear loop that counts as nonlinear")
    p.set_defaults(run=run)


def positive_number(text: str) -> float:
    """A finite number in (0, 1]: a step height in metres, or a relative tolerance."""
    import argparse
    import math
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and 0 < value <= 1):
        raise argparse.ArgumentTypeError(f"must be a finite number in (0, 1], got {text!r}")
    return value


def run(args) -> int:
    r = build_run(load_scenario(resolve(args.scenario, ("scenarios",))[0]))
    points = step_sweep(r.models[0], r.controller, sorted(args.amplitudes), duration=r.scenario.loop.duration,
                        dt=r.scenario.loop.control_step)
    print(f"{r.scenario.name}: step response / amplitude against the linear loop ({r.models[0].name}, "
          f"{r.controller.name}, nominal)")
    print(f"{'amplitude':>10} {'deviation':>10}  triggered")
    for p in points:
        print(f"{p.amplitude * 1000:8.1f}mm {p.deviation:10.2e}  {', '.join(p.triggered) or '-'}")
    limit = linear_limit(points, args.tolerance)
    if limit is None:
        print(f"linear (deviation <= {args.tolerance:g}) up to {points[-1].amplitude * 1000:.1f} mm")
    else:
        below = [p.amplitude for p in points if p.amplitude < limit.amplitude]
        last = f"{max(below) * 1000:.1f} mm" if below else "the smallest amplitude"
        print(f"leaves the linear regime between {last} and {limit.amplitude * 1000:.1f} mm "
              f"({', '.join(limit.triggered) or 'no switch triggered: smooth nonlinearity'})")
    return 0

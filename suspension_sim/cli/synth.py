"""``suspension-sim synth SPEC.toml [-o OUT.json]``: synthesize and verify a controller."""
from __future__ import annotations

import sys
from pathlib import Path

from ..design import run_design
from ..spec import load_spec
from .inputs import resolve


def register(sub) -> None:
    p = sub.add_parser("synth", help="synthesize a controller from a design spec")
    p.add_argument("spec", help="design spec (TOML), e.g. controllers/thesis_quarter_h2gc_20.toml")
    p.add_argument("-o", "--output", help="artifact JSON to write (default: next to the spec, .json; for a shipped "
                                            "spec, NAME.json here)")
    p.set_defaults(run=run)


def run(args) -> int:
    path, shipped = resolve(args.spec, ("controllers",))
    spec = load_spec(path)
    print(f"synthesizing {spec.name}: {spec.method} on {spec.model}", file=sys.stderr)
    artifact = run_design(spec)
    if args.output:
        out = Path(args.output)
    else:   # never into the installed package
        out = Path(f"{spec.name}.json") if shipped else Path(args.spec).with_suffix(".json")
    artifact.save(out)
    print(summary(artifact))
    print(f"wrote {out}")
    return 0


def summary(a) -> str:
    v = a.verification
    kind = {"h2": "H2", "hinf": "H-infinity", "sof-cost": "output-energy cost"}[a.norm]
    where = "on the polytope" if a.guaranteed_over_polytope else "at nominal"
    lines = [f"method      {a.method} ({a.plant})"]
    if "bound_is" in a.details:   # a frequency-gridded optimum: the true norm is checked below, not guaranteed
        lines.append(f"cost        {a.bound:.6g} ({kind} on the solver's frequency grid)")
    else:
        lines.append(f"bound       {a.bound:.6g} ({kind}, guaranteed {where})")
    lines += [f"            {k} <= {val:.6g}" for k, val in a.extra_bounds.items()]
    lines.append(f"solver      {a.solver['name']} {a.solver['status']} in {a.solver['seconds']:.3f} s")
    realization = a.details.get("realization") if isinstance(a.details, dict) else None
    if realization:
        lines.append(f"controller  dynamic, {len(realization['A'])} states, "
                     f"u = ({', '.join(realization['outputs'])}) from ({', '.join(realization['inputs'])})")
    else:
        lines.append("K (u = K " + ("y)" if a.output_feedback else "x)"))
        lines += ["            " + "  ".join(f"{x: .6g}" for x in row) for row in a.K]
        if a.seed_sign:
            lines.append(f"            ({a.seed_sign})")
    for i, (p, n) in enumerate(zip(a.vertices, a.vertex_norms)):
        label = ", ".join(f"{k}={val:.4g}" for k, val in p.items()) or "nominal"
        lines.append(f"vertex {i + 1:2d}   {n:.6g}   ({label})" if isinstance(n, float) else f"vertex {i + 1:2d}   {n}")
    lines.append(f"nominal     {a.nominal_norm:.6g}" if isinstance(a.nominal_norm, float) else f"nominal     {a.nominal_norm}")
    lines.append(f"verified    {'yes' if v.passed else 'NO'}: stable everywhere checked: {v.stable_everywhere}, "
                 f"worst Re(eig) {_num(v.worst_spectral_abscissa, '.4g')}, bound margin {v.bound_margin}, "
                 f"min LMI residual {_num(v.min_lmi_residual, '.3g')}")
    if "hinf_gridded" in v.evidence:
        lines.append(f"            true H-infinity {_num(v.worst_true_norm, '.6g')} "
                     f"(gridded {_num(v.evidence['hinf_gridded'], '.6g')})")
    return "\n".join(lines)


def _num(value, spec: str) -> str:
    """A number formatted, or as JSON stored it ('nan', None)."""
    return format(value, spec) if isinstance(value, (int, float)) else str(value)

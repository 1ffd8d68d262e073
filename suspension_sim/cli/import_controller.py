"""``suspension-sim import CONTROLLER --model MODEL [-o OUT.json]``: a controller designed elsewhere, checked.

Reads an LTI controller from ``.npz``, MATLAB ``.mat`` or an earlier JSON
artifact (see :mod:`suspension_sim.imported` for the variables), checks its
shapes, values, signal names, command unit and sign against the model, and
the sampled-data closed loop with the model's linear plant at nominal; then
writes the checked JSON artifact, which records the source file and its
SHA-256.  A scenario runs it with ``[controller] kind = "lti"``.
"""
from __future__ import annotations

import sys
from pathlib import Path

from .. import imported
from ..errors import SuspensionSimError
from ..plants import MODELS, build_plant


def register(sub) -> None:
    p = sub.add_parser("import", help="check a controller designed elsewhere (.npz, .mat) and write its artifact")
    p.add_argument("controller", help="controller file: .npz, .mat (A, B, C, D, dt, inputs, outputs, unit, sign) "
                                      "or .json")
    p.add_argument("--model", required=True, choices=sorted(MODELS), help="the model it drives")
    p.add_argument("--variant", choices=("active", "passive"), default="active",
                   help="the model's variant (passive: with the thesis's springs and dampers)")
    p.add_argument("--control-step", type=float, default=1e-3, metavar="S",
                   help="control step (s) of the loop to check it at; default 1e-3")
    p.add_argument("--lag", type=float, default=None, metavar="S",
                   help="first-order actuator lag (s) of the physics it will run with, if any")
    p.add_argument("--strict", action="store_true", help="an unstable closed loop is an error, not a warning")
    p.add_argument("-o", "--output", help="artifact to write (default: CONTROLLER's name with .json, here)")
    p.add_argument("--name", help="the controller's name (default: from the file)")
    p.set_defaults(run=run)


def run(args) -> int:
    if not args.control_step > 0:
        raise SuspensionSimError(f"--control-step must be > 0, got {args.control_step!r}")
    if args.lag is not None and not args.lag > 0:
        raise SuspensionSimError(f"--lag must be > 0, got {args.lag!r}")
    ctrl = imported.load(args.controller, name=args.name)
    plant = build_plant(args.model, passive=args.variant == "passive")
    radius = imported.closed_loop_radius(ctrl, plant, args.control_step, lag=args.lag)
    kind = "continuous" if ctrl.dt is None else f"discrete, dt = {ctrl.dt:g} s"
    print(f"{ctrl.name}: {ctrl.n_states} state(s), {kind}; measures {', '.join(ctrl.inputs)}; "
          f"commands {', '.join(ctrl.outputs)} in {ctrl.unit} ({imported.SIGNS[ctrl.sign]})")
    verdict = "stable" if radius < 1 else "UNSTABLE"
    print(f"closed loop with the linear {args.model} ({args.variant}) at nominal, sampled at "
          f"{args.control_step:g} s: spectral radius {radius:.6f} ({verdict})")
    if radius >= 1:
        message = f"the closed loop is unstable at nominal (spectral radius {radius:.6f})"
        if args.strict:
            raise SuspensionSimError(message, file=args.controller)
        print(f"warning: {message}", file=sys.stderr)
    out = Path(args.output) if args.output else Path(Path(args.controller).stem + ".json")
    if out.resolve() == Path(args.controller).resolve():
        raise SuspensionSimError("would overwrite the input: give -o", file=str(out))
    imported.save(ctrl, out)
    print(f"wrote {out}")
    return 0

"""Every benchmark, one after the other: ``python -m benchmarks [--quick]``.

Each script measures its own baseline in the same run and prints ratios:
synthesis (against unscaled cvxpy), the closed loop (against ``mj_step``'s C
loop), logging (against the run's wall time), campaigns (against
``mujoco.rollout``) and the tyre tiers (against the point tyre).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = (("synthesis.py", []), ("loop.py", ["--quick"]), ("log_overhead.py", ["--repeat", "1"]),
           ("live_chunks.py", ["--repeat", "1"]), ("campaign.py", []), ("tyres.py", ["--quick"]))


def main() -> int:
    quick = "--quick" in sys.argv[1:]
    failed = 0
    for script, quick_args in SCRIPTS:
        print(f"\n== benchmarks/{script}", flush=True)
        failed |= subprocess.call([sys.executable, str(HERE / script), *(quick_args if quick else [])])
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

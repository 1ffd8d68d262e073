"""Write ``controllers/thesis_full_h2_td_failed_printed.npz``: the thesis's printed td-failed H2 gain as a
static LTI controller (``D`` only), for ``scenarios/full_bump_td_failed_printed_h2.toml``.

    python scripts/printed_td_failed_gain.py

Source: the thesis, §5.4 (actuator td failed, figs. 5.39-5.42), the full-car H2 gain printed as 8 rows of
7 entries x 1e5 (transcribed in ``suspension_sim.published.THESIS["full"]["h2_td_failed"]``), arranged
into our 4 x 14 ``K`` (``u = K x``, the states by name) by ``suspension_sim.reproduce.printed_full_gain``.
The thesis prints this gain as ``u = K x``: with the other sign its loop is unstable (``reproduce``).
``tests/test_reproduce.py`` holds the file equal to that transcription.
"""
from __future__ import annotations

import numpy as np

from suspension_sim import api, resources
from suspension_sim.published import THESIS
from suspension_sim.reproduce import printed_full_gain

NAME = "thesis_full_h2_td_failed_printed"


def gain() -> np.ndarray:
    pub = THESIS["full"]["h2_td_failed"]
    return printed_full_gain(pub["K"], pub["scale"], pub["sign"])


def main() -> None:
    states = list(api.plant("thesis-full").states)
    path = resources.folder("controllers") / f"{NAME}.npz"
    np.savez(path, D=gain(), inputs=np.array(states), outputs=np.array(["de", "dd", "te", "td"]),
             unit="N", sign=1)   # its name is the file name
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

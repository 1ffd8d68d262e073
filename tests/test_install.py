"""The package as a user installs it: a wheel built with ``python -m build``,
installed into a fresh virtual environment, every command run from a folder
outside the checkout.  Slow (a build and an install): CI runs it in its slow step.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _run(cmd, cwd, env=None, timeout=1800) -> subprocess.CompletedProcess:
    out = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                         timeout=timeout)
    assert out.returncode == 0, f"{' '.join(map(str, cmd))} exited {out.returncode}:\n{out.stderr[-3000:]}"
    return out


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    dist = tmp_path_factory.mktemp("dist")
    _run([sys.executable, "-m", "build", "--wheel", "--outdir", dist, REPO], cwd=dist)
    (found,) = dist.glob("suspension_sim-*.whl")
    return found


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("venv")
    _run([sys.executable, "-m", "venv", root / "env"], cwd=root)
    bin_ = root / "env" / "bin"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{bin_}{os.pathsep}{env['PATH']}"
    _run([bin_ / "python", "-m", "pip", "install", "--quiet", wheel], cwd=root, env=env)
    return {"env": env, "python": bin_ / "python", "cli": bin_ / "suspension-sim"}


def test_wheel_carries_the_models_and_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    for model in ("quarter_car", "half_car", "full_car", "quanser_bench"):
        assert f"suspension_sim/data/mjcf/{model}/{model}.xml" in names
        assert f"suspension_sim/data/mjcf/{model}/scene.xml" in names
    shipped = {p.name for p in (REPO / "scenarios").glob("*.toml")}
    assert shipped and all(f"suspension_sim/data/scenarios/{n}" in names for n in shipped)
    controllers = {p.name for p in (REPO / "controllers").iterdir() if p.suffix in (".toml", ".json", ".npz")}
    assert all(f"suspension_sim/data/controllers/{n}" in names for n in controllers)
    assert "suspension_sim/data/layouts/suspension_sim.foxglove.json" in names


def test_installed_package_is_the_venvs(venv, tmp_path):
    out = _run([venv["python"], "-c", "import suspension_sim, sys; print(suspension_sim.__file__)"],
               cwd=tmp_path, env=venv["env"])
    assert Path(out.stdout.strip()).is_relative_to(Path(venv["python"]).parents[1])
    version = _run([venv["python"], "-m", "suspension_sim", "--version"], cwd=tmp_path, env=venv["env"])
    import suspension_sim
    assert version.stdout.strip() == f"suspension-sim {suspension_sim.__version__}"


def test_every_command_runs_from_another_folder(venv, tmp_path):
    cli, env = venv["cli"], venv["env"]
    run = _run([cli, "run", "scenarios/quarter_step_lqr_20.toml", "-o", "q.mcap"], cwd=tmp_path, env=env)
    assert "vertex 8" in run.stdout and (tmp_path / "q.mcap").stat().st_size > 0
    _run([cli, "inspect", "q.mcap"], cwd=tmp_path, env=env)
    _run([cli, "replay", "q.mcap"], cwd=tmp_path, env=env)
    _run([cli, "report", "q.mcap", "-o", "report"], cwd=tmp_path, env=env)
    assert any((tmp_path / "report").iterdir())
    _run([cli, "synth", "thesis_quarter_lqr"], cwd=tmp_path, env=env)
    assert (tmp_path / "thesis_quarter_lqr.json").is_file()     # into the user's folder, not the package


def test_reproduce_runs_installed(venv, tmp_path):
    _run([venv["cli"], "reproduce", "all", "--json", "r.json"], cwd=tmp_path, env=venv["env"])
    rows = [r for section in json.loads((tmp_path / "r.json").read_text()).values() for r in section["rows"]]
    bound = [r for r in rows if r["item"].startswith("H2 guaranteed-cost bound ±20%")]
    assert bound and abs(float(bound[0]["ours"]) - 0.7945) < 5e-5   # thesis (5.8): computed, not copied

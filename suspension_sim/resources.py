"""The data the commands ship with: MJCF models, controller specs and artifacts,
scenarios, campaigns and the Foxglove layout.

They live in the repository's top-level folders (``mjcf/``, ``controllers/``,
``scenarios/``, ``campaigns/``, ``layouts/``); ``suspension_sim/data/<folder>``
links to each, and the build copies them into the wheel (``setup.py``), so a
wheel, ``pip install .`` and an editable install all find them under
:mod:`importlib.resources`' ``suspension_sim/data``.  The
folders keep their relative layout, so a shipped scenario's
``../controllers/x.json`` resolves inside the package too.
"""
from __future__ import annotations

import importlib.resources
from pathlib import Path

from .errors import SuspensionSimError

FOLDERS = ("mjcf", "controllers", "scenarios", "campaigns", "layouts")


def folder(name: str) -> Path:
    """The shipped data folder ``name`` (one of :data:`FOLDERS`) as a file-system path.

    Raises
    ------
    SuspensionSimError
        If ``name`` is not a data folder or the installation does not carry it.
    """
    if name not in FOLDERS:
        raise SuspensionSimError(f"no shipped data folder {name!r} (one of {', '.join(FOLDERS)})")
    # a path, not a Traversable: MuJoCo and the TOML readers open files by name, and a
    # wheel is installed unzipped
    path = Path(str(importlib.resources.files("suspension_sim"))) / "data" / name
    if not path.is_dir():
        raise SuspensionSimError(f"this installation of suspension_sim does not carry its {name}/ "
                                 f"folder ({path}): reinstall it")
    return path


def shipped(path: str | Path, kinds: tuple[str, ...] = ("scenarios", "campaigns", "controllers")) -> Path | None:
    """The shipped file a user's ``path`` names when no such file exists where they are.

    ``scenarios/quarter_step_lqr_20.toml``, ``quarter_step_lqr_20.toml`` and
    ``quarter_step_lqr_20`` all name the shipped scenario.  Returns ``None``
    when ``path`` exists as given or names nothing shipped.
    """
    path = Path(path)
    if path.exists() or path.is_absolute():
        return None
    parts = path.parts
    if parts and parts[0] in kinds:
        candidates = [folder(parts[0]).joinpath(*parts[1:])]
    elif len(parts) == 1:
        names = [parts[0]] if path.suffix else [parts[0] + ".toml", parts[0] + ".json"]
        candidates = [folder(k) / n for k in kinds for n in names]
    else:
        return None
    found = [c for c in candidates if c.is_file()]
    return found[0] if found else None


def names(kind: str, suffix: str = ".toml") -> list[str]:
    """The shipped file names of one data folder, sorted."""
    return sorted(p.name for p in folder(kind).iterdir() if p.name.endswith(suffix))

"""Build: the optional compiled loop, and the top-level data folders shipped inside the package.

``mjcf/``, ``controllers/``, ``scenarios/``, ``campaigns/`` and ``layouts/``
stay at the repository's top level; ``suspension_sim/data/<folder>`` are
symbolic links to them, so a wheel carries the files (the build follows the
links) and an editable install reads the folders themselves.  See
``suspension_sim/resources.py``.

The compiled part is the runner's static-law loop (suspension_sim/_closedloop.c).
It is optional: without a C compiler the package installs without it, and
the runner uses its numpy loop on ``mujoco.batch.Batch`` instead.
"""
from setuptools import Extension, find_namespace_packages, setup

PATTERNS = ("*.xml", "*.md", "*.toml", "*.json", "*.npz", "*.csv", "LICENSE", "CHANGELOG.md", "*.png", "*.stl", "*.obj")

setup(
    # every folder under suspension_sim/data (links followed) is a package to setuptools,
    # which carries the data files of each
    packages=find_namespace_packages(include=["suspension_sim", "suspension_sim.*"],
                                     exclude=["suspension_sim.__pycache__", "suspension_sim.*.__pycache__"]),
    package_data={"suspension_sim.data": [f"**/{p}" for p in PATTERNS]},
    ext_modules=[Extension("suspension_sim._closedloop", sources=["suspension_sim/_closedloop.c"],
                           extra_compile_args=["-O2", "-ffp-contract=off"], optional=True)],
)

"""The one compiled part: the runner's static-law loop (suspension_sim/_closedloop.c).

It is optional: without a C compiler the package installs without it, and
the runner uses its numpy loop on ``mujoco.batch.Batch`` instead.
"""
from setuptools import Extension, setup

setup(ext_modules=[Extension("suspension_sim._closedloop", sources=["suspension_sim/_closedloop.c"],
                             extra_compile_args=["-O2"], optional=True)])

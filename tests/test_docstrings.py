"""The public Python API is documented (#13): numpydoc sections on every public function of
``suspension_sim.api`` and ``suspension_sim.imported``, and their examples run."""
from __future__ import annotations

import doctest
import inspect

import pytest
from numpydoc.docscrape import FunctionDoc

from suspension_sim import api, imported


def public_functions(module):
    return [(name, f) for name, f in inspect.getmembers(module, inspect.isfunction)
            if not name.startswith("_") and f.__module__ == module.__name__]


@pytest.mark.parametrize("module", [api, imported], ids=lambda m: m.__name__)
def test_every_public_function_has_parameters_returns_and_examples(module):
    functions = public_functions(module)
    assert len(functions) >= (10 if module is api else 9)
    missing = []
    for name, f in functions:
        doc = FunctionDoc(f)
        for section in ("Parameters", "Returns", "Examples"):
            if not doc[section]:
                missing.append(f"{name}: {section}")
        documented = {p.name for p in doc["Parameters"]}
        for param in inspect.signature(f).parameters:   # every parameter, by name (a, b : ... counts both)
            if not any(param in {n.strip() for n in d.split(",")} for d in documented):
                missing.append(f"{name}: parameter {param}")
    assert not missing, missing


@pytest.mark.parametrize("module", [api, imported], ids=lambda m: m.__name__)
def test_the_examples_run(module, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = doctest.testmod(module, extraglobs={"api": api}, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 8 and result.failed == 0

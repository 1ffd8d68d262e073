"""A fuzz corpus: 1000 mutated shipped files (scenarios, specs, campaigns, artifacts) through the CLI.

Each case is either accepted (exit 0 or 1) or rejected with exactly one
``error: ...`` line on stderr (exit 2), with nothing else printed (no solver
output); none may raise a traceback or hang (no answer in 120 s).  The run
size limit is lowered to 2e6 values (``SUSPENSION_SIM_MAX_VALUES``, as a user
would), so a mutated duration is refused within seconds instead of running
for an hour.  See ``tests/fuzz/corpus.py`` for the mutations.
"""
import os

import pytest

from fuzz.corpus import build
from fuzz.harness import run_corpus

pytestmark = pytest.mark.harness   # 1000 cases: 761 rejected, 239 accepted, 0 tracebacks, 0 hangs (15 min, loaded)

CASES = 1000


def test_a_thousand_mutated_files_give_no_traceback_and_no_hang(tmp_path):
    cases = build(tmp_path / "corpus", CASES, seed=2026)
    env = dict(os.environ, SUSPENSION_SIM_MAX_VALUES="2000000", RUST_BACKTRACE="1")
    env.pop("PYTHONUNBUFFERED", None)
    counts, bad = run_corpus(cases, tmp_path / "out", timeout=120.0, env=env, workers=2)
    print(f"\n{len(cases)} cases: {dict(counts)}")
    for verdict, name, mutation, text in bad:
        print(f"{verdict}: {name} ({mutation}): {text.strip().splitlines()[-1] if text.strip() else ''}")
    assert len(cases) >= 1000 and sum(counts.values()) == len(cases)
    assert counts["traceback"] == 0 and counts["hang"] == 0
    assert [b for b in bad] == []

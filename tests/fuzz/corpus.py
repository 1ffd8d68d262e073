"""A corpus of hostile inputs: the shipped scenarios, specs, campaigns and artifacts, mutated.

Every case is one shipped file (made short to run: 0.05 s simulations, a
campaign of a few points) with one mutation: a value replaced by a hostile
one (nan, inf, 1e300, 1e-300, -1, a string, a huge integer, a list...), a key
removed or added, a table replaced by a scalar, or the bytes damaged
(truncated, a Latin-1 byte, UTF-16).  Deterministic for a seed.

``python -m tests.fuzz.corpus DIR N`` (from the repository) writes N cases to DIR.
"""
from __future__ import annotations

import copy
import json
import math
import random
import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path

from suspension_sim import resources

HOSTILE = [math.nan, math.inf, -math.inf, 0, 0.0, -1, -1.0, 1e300, -1e300, 1e-300, 1e9, 1e6, 3600.0,
           9223372036854775807, -9223372036854775808, 0.5, 5.0, "abc", "", "zz", True, False,
           [], [math.nan], ["zz"], [1e300], [[math.nan]], {}, {"x": 1}, 1e-9, 2.5]
SHORT = 0.05   # s: every accepted scenario runs this long (unless the mutation changed it)
BASE_SCENARIO = {"thesis-quarter": "quarter_step_lqr_20", "thesis-half": "half_step_h2gc_20",
                 "thesis-full": "full_bump_50", "quanser-bench": "bench_sof_15s"}


@dataclass
class Case:
    name: str          # e.g. "scenario-0042-quarter_step_lqr_20"
    command: str       # run, synth or campaign
    path: Path         # the mutated file the command reads (artifacts: the scenario that loads it)
    mutation: str      # what was changed, for the report


# ---------------------------------------------------------------- writing TOML (tests only)

def dumps_toml(doc: dict) -> str:
    """A TOML document for ``doc`` (nan and inf as TOML writes them); enough for these files."""
    lines: list[str] = []
    _table(doc, [], lines)
    return "\n".join(lines) + "\n"


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(e) for e in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(e)}" for k, e in v.items()) + "}"
    raise TypeError(type(v))


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else json.dumps(k)


def _is_table_array(v) -> bool:
    return isinstance(v, list) and v and all(isinstance(e, dict) for e in v)


def _table(doc: dict, path: list[str], lines: list[str]) -> None:
    for k, v in doc.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append("")
            lines.append("[" + ".".join(_key(p) for p in path + [k]) + "]")
            _table(v, path + [k], lines)
        elif _is_table_array(v):
            for e in v:
                lines.append("")
                lines.append("[[" + ".".join(_key(p) for p in path + [k]) + "]]")
                _table(e, path + [k], lines)


# ---------------------------------------------------------------- the shipped files, made short

def _shipped(kind: str, suffix: str) -> list[Path]:
    return sorted(p for p in resources.folder(kind).iterdir() if p.suffix == suffix)


def base_tree(root: Path) -> dict[str, list[Path]]:
    """Copies of the shipped files under ``root`` (same layout, so relative paths hold), made short."""
    out: dict[str, list[Path]] = {}
    shutil.rmtree(root, ignore_errors=True)
    for kind in ("scenarios", "controllers", "campaigns"):
        (root / kind).mkdir(parents=True, exist_ok=True)
        for p in resources.folder(kind).iterdir():
            if p.is_file():
                shutil.copy(p, root / kind / p.name)
    for p in (root / "scenarios").glob("*.toml"):
        doc = tomllib.loads(p.read_text())
        doc.setdefault("timing", {})["duration"] = SHORT
        p.write_text(dumps_toml(doc))
    for p in (root / "campaigns").glob("*.toml"):
        p.write_text(dumps_toml(_short_campaign(tomllib.loads(p.read_text()))))
    out["scenarios"] = sorted((root / "scenarios").glob("*.toml"))
    # specs that synthesize in seconds (the others are run by their own tests)
    out["specs"] = [p for p in sorted((root / "controllers").glob("*.toml")) if _quick_spec(p)]
    out["campaigns"] = sorted((root / "campaigns").glob("*.toml"))
    out["artifacts"] = sorted((root / "controllers").glob("*.json"))
    return out


def _quick_spec(p: Path) -> bool:
    doc = tomllib.loads(p.read_text())
    method = doc.get("design", {}).get("method")
    model = doc.get("plant", {}).get("model")
    return method in ("lqr", "h2-guaranteed-cost", "hinf-guaranteed-cost", "sof-guaranteed-cost", "youla") \
        and model in ("thesis-quarter", "quanser-bench")


def _short_campaign(doc: dict) -> dict:
    """A few points, no worst logs; controllers that are artifacts only (no synthesis)."""
    doc = copy.deepcopy(doc)
    doc["worst_logs"] = 0
    doc["baselines"] = False
    doc["controllers"] = [c for c in doc.get("controllers", []) if isinstance(c, str) and c.endswith(".json")][:1] \
        or doc.get("controllers", [])[:1]
    pts = doc.setdefault("points", {})
    for k in ("scale", "beyond", "interior"):
        pts.pop(k, None)
    pts["vertices"] = False
    pts["nominal"] = True
    for k in ("roads", "faults", "physics"):
        if isinstance(doc.get(k), dict):
            for kk, v in list(doc[k].items()):
                if isinstance(v, list) and len(v) > 1:
                    doc[k][kk] = v[:1]
    return doc


# ---------------------------------------------------------------- mutations

def _leaves(doc, path=()):
    """Paths to every value (tables and lists included)."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield path + (k,)
            yield from _leaves(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield path + (i,)
            yield from _leaves(v, path + (i,))


def _set(doc, path, value):
    for p in path[:-1]:
        doc = doc[p]
    if value is _DELETE:
        del doc[path[-1]]
    else:
        doc[path[-1]] = value


_DELETE = object()


def mutate_doc(doc: dict, rng: random.Random) -> tuple[dict, str]:
    doc = copy.deepcopy(doc)
    paths = list(_leaves(doc))
    op = rng.choices(("value", "delete", "add", "scalar"), weights=(8, 1, 1, 1))[0]
    path = rng.choice(paths)
    where = ".".join(map(str, path))
    if op == "value":
        value = copy.deepcopy(rng.choice(HOSTILE))
        _set(doc, path, value)
        return doc, f"{where} = {value!r}"
    if op == "delete" and isinstance(path[-1], str):
        _set(doc, path, _DELETE)
        return doc, f"del {where}"
    if op == "add":
        tables = [p for p in paths if isinstance(_get(doc, p), dict)] + [()]
        t = rng.choice(tables)
        _get(doc, t)["colour"] = 1.0
        return doc, f"{'.'.join(map(str, t)) or '(top)'}.colour = 1.0"
    tables = [p for p in paths if isinstance(_get(doc, p), dict)]
    if tables:
        t = rng.choice(tables)
        _set(doc, t, 1.0)
        return doc, f"{'.'.join(map(str, t))} = 1.0 (a table as a number)"
    _set(doc, path, math.nan)
    return doc, f"{where} = nan"


def _get(doc, path):
    for p in path:
        doc = doc[p]
    return doc


def mutate_bytes(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    op = rng.choice(("truncate", "latin1", "utf16", "binary", "flip"))
    if op == "truncate":
        at = rng.randrange(len(data))
        return data[:at], f"truncated at {at}"
    if op == "latin1":
        at = rng.randrange(len(data))
        return data[:at] + b"\xe9" + data[at:], f"Latin-1 byte at {at}"
    if op == "utf16":
        return data.decode("utf-8").encode("utf-16"), "UTF-16"
    if op == "binary":
        return bytes(rng.randrange(256) for _ in range(64)), "64 random bytes"
    at = rng.randrange(len(data))
    return data[:at] + bytes([data[at] ^ (1 << rng.randrange(8))]) + data[at + 1:], f"bit flipped at {at}"


def build(root: Path, n: int, seed: int = 0) -> list[Case]:
    """``n`` cases under ``root``, spread over the four kinds of file."""
    rng = random.Random(seed)
    tree = base_tree(root / "base")
    kinds = [("scenarios", "run"), ("specs", "synth"), ("campaigns", "campaign"), ("artifacts", "run")]
    weights = (4, 2, 1, 3)
    cases = []
    for i in range(n):
        (kind, command), = rng.choices(kinds, weights=weights)
        src = rng.choice(tree[kind])
        folder = root / "base" / src.parent.name
        text = src.read_bytes()
        if rng.random() < 0.12:
            data, what = mutate_bytes(text, rng)
        elif kind == "artifacts":
            doc, what = mutate_doc(json.loads(text), rng)
            data = (json.dumps(doc, indent=1) + "\n").encode()
        else:
            doc, what = mutate_doc(tomllib.loads(text.decode()), rng)
            data = dumps_toml(doc).encode()
        name = f"{kind[:-1]}-{i:04d}-{src.stem}"
        path = folder / f"fuzz_{i:04d}{src.suffix}"
        path.write_bytes(data)
        if kind == "artifacts":   # run it: a short scenario of its plant that loads it
            path = _scenario_for(root / "base", src, path, i)
        cases.append(Case(name, command, path, what))
    return cases


def _scenario_for(base: Path, original: Path, artifact: Path, i: int) -> Path:
    plant = json.loads(original.read_text()).get("plant")
    doc = tomllib.loads((base / "scenarios" / f"{BASE_SCENARIO[plant]}.toml").read_text())
    doc["controller"] = {"kind": "artifact", "path": f"../controllers/{artifact.name}"}
    path = base / "scenarios" / f"fuzz_artifact_{i:04d}.toml"
    path.write_text(dumps_toml(doc))
    return path


if __name__ == "__main__":
    import sys
    for c in build(Path(sys.argv[1]), int(sys.argv[2])):
        print(c.name, c.command, c.path, c.mutation, sep="\t")

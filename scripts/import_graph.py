"""The package's import graph, and whether it has a cycle (issue #11).

    python scripts/import_graph.py [--top-level] [--dot OUT.dot]

Reads every module of ``suspension_sim`` with :mod:`ast` (nothing is imported) and draws an edge
``a -> b`` for every ``import``/``from ... import`` of a module ``b`` of the package in ``a``, at
module level and inside functions (a deferred import is still a dependency; ``--top-level`` counts
only the module-level ones).  ``from pkg import name`` is an edge to ``pkg.name`` when that is a
module, else to ``pkg``.  A package's ``__init__`` is the node ``pkg``; a submodule does not depend
on its package's ``__init__`` by being in it.  Prints the largest modules, then every cycle (each
strongly connected component of more than one module); exits 1 if there is one.
"""
from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

PACKAGE = "suspension_sim"


def modules(root: Path) -> dict[str, Path]:
    """Module name -> file, for every ``.py`` file of the package under ``root``."""
    out = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def edges(name: str, path: Path, known: dict[str, Path], top_level: bool) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    nodes = tree.body if top_level else list(ast.walk(tree))
    if top_level:   # module level, including under `if TYPE_CHECKING:` / try blocks
        nodes = [n for stmt in tree.body for n in ast.walk(stmt)
                 if not isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))]
    out = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:   # `import suspension_sim.x.y` counts as its deepest module
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", type=Path, default=Path(__file__).resolve().parent.parent)
    p.add_argument("--top-level", action="store_true", help="only module-level imports")
    p.add_argument("--dot", type=Path, help="also write the graph in Graphviz dot")
    args = p.parse_args(argv)
    known = modules(args.root)
    graph = {m: edges(m, f, known, args.top_level) for m, f in known.items()}
    sizes = sorted(((len(f.read_text().splitlines()), m) for m, f in known.items()), reverse=True)
    print(f"{len(known)} modules, {sum(len(e) for e in graph.values())} import edges "
          f"({'module level' if args.top_level else 'module level and deferred'}); largest: "
          + ", ".join(f"{m} {n}" for n, m in sizes[:5]))
    if args.dot:
        args.dot.write_text("digraph imports {\n" + "".join(f'  "{a}" -> "{b}";\n' for a in sorted(graph)
                                                             for b in sorted(graph[a])) + "}\n")
    found = cycles(graph)
    for comp in found:
        print("cycle: " + " <-> ".join(comp))
    print("no cycles" if not found else f"{len(found)} cycle(s)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())

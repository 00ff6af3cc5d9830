"""The import graph of the project's own modules, and the layering it must obey.

Pure functions over a source tree, so that tests/test_layering.py can run them on the
real tree and on small fake trees. docs/design.md, "Layering", states the rules:

- packages, lowest first: calib < recon < reports < temporal < studio (``tests`` and
  ``scripts`` sit above all of them: product code never imports them);
- inside studio, lowest first: [console, interrupts, cliargs, weights, assets, the ``studio`` package
  itself] < sequence < canonical < render < synth < pipeline < bench < commands < cli;
- a module may import modules of its own group or of lower groups, never higher;
- no module of studio/commands imports another studio/commands module;
- no cycles between modules (strongly connected components of the graph).

Every ``import`` and ``from ... import`` statement counts, wherever it sits: at module
level, inside functions, under ``if TYPE_CHECKING:``. Relative imports are resolved
against the importing module's package. ``import a.b.c`` is an edge to ``a.b.c``;
``from a.b import c`` is an edge to ``a.b.c`` when that is a module, else to ``a.b``.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

PACKAGES = ("calib", "recon", "reports", "temporal", "studio")
PACKAGE_RANK = {"calib": 0, "recon": 1, "reports": 2, "temporal": 3, "studio": 4,
                "tests": 5, "scripts": 5}
STUDIO_GROUPS = (("console", "interrupts", "cliargs", "weights", "assets", ""), ("sequence",), ("canonical",),
                 ("render",), ("synth",), ("pipeline",), ("bench",), ("commands",), ("cli",))
STUDIO_RANK = {name: rank for rank, names in enumerate(STUDIO_GROUPS) for name in names}


@dataclass(frozen=True)
class Edge:
    """One import statement: ``importer`` (module) imports ``imported`` at ``path:line``."""

    importer: str
    imported: str
    path: str
    line: int


def module_files(root: Path, packages=PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file under root/<package> (packages only)."""
    out: dict[str, Path] = {}
    for pkg in packages:
        base = root / pkg
        if not base.is_dir():
            continue
        for f in sorted(base.rglob("*.py")):
            parts = list(f.relative_to(root).with_suffix("").parts)
            if any(p.startswith(".") or p == "__pycache__" for p in parts):
                continue
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = f
    return out


def _resolve(name: str, files: dict[str, Path]) -> str | None:
    """The longest prefix of ``name`` that is one of the project's modules, else None."""
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in files:
            return cand
        parts.pop()
    return None


def _own(name: str) -> bool:
    return name.split(".")[0] in PACKAGE_RANK


def import_edges(root: Path, packages=PACKAGES) -> list[Edge]:
    """Every import of a project module by a project module under root (sorted by file, line).

    An import of a project package's module that does not exist (``tests`` from product code,
    or a stale name) is kept with the name as written, so the rules still see it.
    """
    files = module_files(root, packages)
    edges: list[Edge] = []
    for mod, f in files.items():
        rel = f.relative_to(root).as_posix()
        tree = ast.parse(f.read_text(encoding="utf-8"), filename=rel)
        pkg = mod if f.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base_parts = pkg.split(".") if pkg else []
                    up = node.level - 1
                    if up > len(base_parts):
                        continue
                    base_parts = base_parts[:len(base_parts) - up]
                    base = ".".join(base_parts + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                if not base:
                    continue
                # from package import module -> the module; from x import name -> x itself
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in files else base
                           for a in node.names]
            for t in targets:
                if not _own(t):
                    continue
                target = _resolve(t, files) or t
                if target != mod:
                    edges.append(Edge(mod, target, rel, node.lineno))
    return sorted(set(edges), key=lambda e: (e.path, e.line, e.imported))


def rank(module: str) -> tuple[int, int] | None:
    """(package rank, studio group rank) of a module; None for a studio group with no rank."""
    parts = module.split(".")
    top = PACKAGE_RANK.get(parts[0])
    if top is None:
        return None
    if parts[0] != "studio":
        return (top, 0)
    sub = parts[1] if len(parts) > 1 else ""
    sub_rank = STUDIO_RANK.get(sub)
    return None if sub_rank is None else (top, sub_rank)


def _group(module: str) -> str:
    parts = module.split(".")
    if parts[0] == "studio":
        return "studio." + parts[1] if len(parts) > 1 else "studio"
    return parts[0]


def layer_violations(edges: list[Edge]) -> list[str]:
    """One message per upward import, import between commands, or module with no layer."""
    out: list[str] = []
    for e in edges:
        a, b = rank(e.importer), rank(e.imported)
        where = f"{e.path}:{e.line}: {e.importer} imports {e.imported}"
        if a is None or b is None:
            missing = e.importer if a is None else e.imported
            out.append(f"{where}: {_group(missing)} has no layer (add it to tests/layering.py)")
            continue
        if a[0] != b[0]:
            if b[0] > a[0]:
                out.append(f"{where}: upward ({_group(e.importer)} is below {_group(e.imported)})")
        elif b[1] > a[1]:
            out.append(f"{where}: upward ({_group(e.importer)} is below {_group(e.imported)})")
        if (e.importer.startswith("studio.commands.") and
                (e.imported == "studio.commands" or e.imported.startswith("studio.commands."))):
            out.append(f"{where}: a command imports another command module")
    return out


def strongly_connected(nodes, succ) -> list[list[str]]:
    """Tarjan's strongly connected components (iterative), each sorted; singletons included."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    comps: list[list[str]] = []
    counter = 0
    for start in sorted(nodes):
        if start in index:
            continue
        work = [(start, iter(sorted(succ.get(start, ()))))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(succ.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    comps.append(sorted(comp))
    return comps


def _cycle_in(comp: list[str], succ) -> list[str]:
    """One simple cycle through the component's first module (BFS back to it)."""
    members = set(comp)
    start = comp[0]
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(succ.get(v, ())):
                if w not in members:
                    continue
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return list(reversed(path)) + [start]
                if w not in parent:
                    parent[w] = v
                    nxt.append(w)
        frontier = nxt
    return [start, start]


def cycle_violations(edges: list[Edge]) -> list[str]:
    """One message per import cycle: its modules, and one cycle through them edge by edge."""
    succ: dict[str, set[str]] = {}
    first: dict[tuple[str, str], Edge] = {}
    for e in edges:
        succ.setdefault(e.importer, set()).add(e.imported)
        first.setdefault((e.importer, e.imported), e)
    nodes = set(succ) | {w for ws in succ.values() for w in ws}
    out = []
    for comp in strongly_connected(nodes, succ):
        if len(comp) < 2:
            continue
        cyc = _cycle_in(comp, succ)
        steps = "; ".join(f"{first[(a, b)].path}:{first[(a, b)].line}: {a} imports {b}"
                          for a, b in zip(cyc, cyc[1:]))
        out.append(f"cycle of {len(comp)} modules [{', '.join(comp)}]: {steps}")
    return out


def violations(root: Path, packages=PACKAGES) -> list[str]:
    """All layering and cycle violations of the tree under root, one message each."""
    edges = import_edges(Path(root), packages)
    return layer_violations(edges) + cycle_violations(edges)

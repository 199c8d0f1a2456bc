"""The layers stay in order: core -> analysis -> comparisons -> application.

Read from the source with ``ast`` (no import needed): every ``import`` of a module of the
project, at any depth in a module, must point to its own layer or one below, must not
take a private name from another package, and the module graph has no cycles.
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
#: Folder -> (package name, layer rank).
PACKAGES = {
    "mi_gabor": ("mi_gabor", 0),
    "mi_gabor/kinds": ("mi_gabor.kinds", 0),
    "analysis": ("mi_gabor.analysis", 1),
    "comparisons": ("mi_gabor.comparisons", 2),
    "mi_gabor/app": ("mi_gabor.app", 3),
    "mi_gabor/export": ("mi_gabor.export", 0),
    "scenes": ("mi_gabor.scenes", 0),
}


def _modules() -> dict[str, Path]:
    out = {}
    for folder, (package, _) in PACKAGES.items():
        for path in sorted((REPO / folder).glob("*.py")):
            name = package if path.stem == "__init__" else f"{package}.{path.stem}"
            out[name] = path
    return out


def _package(module: str) -> str:
    best = ""
    for package, _ in PACKAGES.values():
        if (module == package or module.startswith(package + ".")) and len(package) > len(best):
            best = package
    return best


#: ``python -m mi_gabor`` runs the application: its module belongs to that layer.
ENTRY_POINTS = {"mi_gabor.__main__": 3}


def _rank(module: str) -> int:
    if module in ENTRY_POINTS:
        return ENTRY_POINTS[module]
    return {p: r for p, r in PACKAGES.values()}[_package(module)]


def _imports(name: str, path: Path) -> list[tuple[str, list[str]]]:
    """(imported module, imported names) of every import statement in a module."""
    tree = ast.parse(path.read_text())
    is_pkg = path.stem == "__init__"
    here = name if is_pkg else name.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(a.name, []) for a in node.names if a.name.startswith("mi_gabor")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("mi_gabor"):
                found.append((target, [a.name for a in node.names]))
    return found


def test_no_module_imports_a_layer_above_its_own():
    modules = _modules()
    upward = []
    for name, path in modules.items():
        for target, _ in _imports(name, path):
            if _rank(target) > _rank(name):
                upward.append(f"{name} imports {target}")
    assert not upward, upward


def test_no_private_name_crosses_a_package():
    crossing = []
    for name, path in _modules().items():
        for target, names in _imports(name, path):
            if _package(target) == _package(name):
                continue
            def private(n: str) -> bool:
                return n.startswith("_") and not (n.startswith("__") and n.endswith("__"))

            if any(private(n) for n in names) or any(private(p) for p in target.split(".")):
                crossing.append(f"{name}: from {target} import {', '.join(names)}")
    assert not crossing, crossing


def test_no_import_cycles():
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        deps = set()
        for target, names in _imports(name, path):
            for cand in [target] + [f"{target}.{n}" for n in names]:
                if cand in modules and cand != name:
                    deps.add(cand)
        graph[name] = deps
    # A package's __init__ re-exporting its modules is not a cycle of concepts.
    for name in graph:
        graph[name] = {d for d in graph[name] if not name.startswith(d + ".") and d != name}
    state: dict[str, int] = {}
    cycles = []

    def visit(n: str, stack: list[str]) -> None:
        state[n] = 1
        for d in graph[n]:
            if state.get(d) == 1:
                cycles.append(" -> ".join([*stack[stack.index(d):], d]))
            elif d not in state:
                visit(d, [*stack, d])
        state[n] = 2

    for n in graph:
        if n not in state:
            visit(n, [n])
    assert not cycles, cycles


def test_the_layer_map_covers_every_source_folder():
    folders = {p.parent.relative_to(REPO).as_posix() for p in REPO.glob("**/*.py")
               if not any(part.startswith(".venv") for part in p.parts)
               and "tests" not in p.parts and "build" not in p.parts}
    assert folders <= set(PACKAGES), folders - set(PACKAGES)

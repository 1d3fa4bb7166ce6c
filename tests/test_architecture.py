"""The house's rules, read from the source (ast, nothing imported): the packages' layering, no
import circle, the size limits.

- ``companion`` and ``plant_bridge`` never import each other (the fake vehicle must not share
  the companion's code, nor its bugs); ``mission`` may import both.
- ``companion.control`` imports numpy, scipy and the standard library only.
- No import circle among the modules of ``companion``, ``plant_bridge`` and ``mission``
  (module-level and function-level imports alike: a lazy import still ties the two modules),
  nor among their subpackages taken whole (``mission.reproduce`` -> ``mission.examples`` ->
  ``mission.reproduce`` is one, even where the first import is by ``importlib``).
- No module over ``MAX_MODULE_LINES`` lines and no class over ``MAX_CLASS_LINES``, except those
  listed in ``SIZE_EXCEPTIONS`` with the reason.
"""

from __future__ import annotations

import ast
import sys
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("companion", "plant_bridge", "mission")
MAX_MODULE_LINES = 500
MAX_CLASS_LINES = 300
SIZE_EXCEPTIONS: dict[str, str] = {}
"""``path`` (module) or ``path:Class``: why it is longer than the limit. An entry that no
longer needs its exception fails the test, so the list shrinks as the house does."""
CYCLE_EXCEPTIONS: dict[frozenset[str], str] = {}
"""Import circles known and owned elsewhere (the set of modules in the circle -> why)."""


def _modules(root: Path, packages: tuple[str, ...]) -> dict[str, Path]:
    """Dotted module name -> file, for every module of the packages under ``root``."""
    out: dict[str, Path] = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _modules(ROOT, PACKAGES)


@cache
def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), str(path))


def _imported(name: str, path: Path, modules: dict[str, Path] = MODULES) -> set[str]:
    """Absolute names ``name``'s module imports (relative ones resolved; ``from a import b``
    gives ``a.b`` when ``a.b`` is a module, else ``a``)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if sub in modules else target)
    return found


def _internal_imports(name: str, modules: dict[str, Path]) -> set[str]:
    """The modules of ``modules`` that ``name`` imports (a name inside a module counts as the
    module)."""
    out = set()
    for imp in _imported(name, modules[name], modules):
        while imp and imp not in modules:
            imp = imp.rpartition(".")[0]
        if imp and imp != name:
            out.add(imp)
    return out


def _top(name: str) -> str:
    return name.split(".")[0]


@pytest.mark.parametrize(("importer", "forbidden"),
                         [("companion", "plant_bridge"), ("plant_bridge", "companion"),
                          ("companion", "mission"), ("plant_bridge", "mission")])
def test_layering(importer: str, forbidden: str) -> None:
    """companion and plant_bridge are independent; neither reaches up to the ground."""
    bad = sorted(f"{name} imports {imp}" for name in MODULES if _top(name) == importer
                 for imp in _imported(name, MODULES[name]) if _top(imp) == forbidden)
    assert not bad, bad


def test_control_math_imports_numpy_scipy_and_the_standard_library_only() -> None:
    allowed = {"numpy", "scipy", "numba", "__future__"} | set(sys.stdlib_module_names)
    bad = sorted(f"{name} imports {imp}" for name in MODULES
                 if name == "companion.control" or name.startswith("companion.control.")
                 for imp in _imported(name, MODULES[name])
                 if not imp.startswith("companion.control") and _top(imp) not in allowed)
    assert not bad, bad


def _unit(name: str, modules: dict[str, Path]) -> str:
    """The module, or the subpackage of its top package it lies in (``mission.fly.run`` ->
    ``mission.fly``): the units a package-level circle is made of."""
    parts = name.split(".")
    head = ".".join(parts[:2])
    return head if len(parts) > 2 or modules[head].name == "__init__.py" else name


def _graph(modules: dict[str, Path], packages: bool) -> dict[str, set[str]]:
    """Who imports whom: between modules, or (``packages``) between the units of ``_unit``."""
    if not packages:
        return {name: _internal_imports(name, modules) for name in modules}
    graph: dict[str, set[str]] = {}
    for name in modules:
        unit = _unit(name, modules)
        graph.setdefault(unit, set()).update(
            u for u in (_unit(m, modules) for m in _internal_imports(name, modules)) if u != unit)
    return graph


def _cycles(modules: dict[str, Path] = MODULES, packages: bool = False) -> list[frozenset[str]]:
    """The strongly connected components of more than one module or unit (Tarjan)."""
    graph = _graph(modules, packages)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def _is_package_parent(cycle: frozenset[str]) -> bool:
    """A package's ``__init__`` re-exporting its modules, which import their siblings through
    the package, is one unit, not a circle: every member lies inside one package that is in
    the circle itself."""
    return any(all(m == p or m.startswith(p + ".") for m in cycle) for p in cycle)


def _circles() -> list[frozenset[str]]:
    """Circles between modules (but a package's own ``__init__``) and between packages."""
    return [c for c in _cycles() if not _is_package_parent(c)] + _cycles(packages=True)


def test_no_import_circle() -> None:
    cycles = [sorted(c) for c in _circles() if c not in CYCLE_EXCEPTIONS]
    assert not cycles, cycles


def _package(root: Path, files: dict[str, str]) -> dict[str, Path]:
    """A package ``old`` of ``files`` (path in it -> text) under ``root``: its modules."""
    for rel, text in files.items():
        (root / "old" / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / "old" / rel).write_text(text)
    return _modules(root, ("old",))


def test_the_cycle_check_finds_a_circle(tmp_path: Path) -> None:
    """The check can fail: the circle ``fly`` <-> ``pipe_flight`` as it was (one side's import
    inside a function), one inside a subpackage; a package's ``__init__`` is not one."""
    cycles = _cycles(_package(tmp_path / "modules", {
        "__init__.py": "",
        "fly.py": "def fly():\n    from .pipe_flight import PipeFlight\n",
        "pipe_flight.py": "from .fly import fly\n",
        "sub/__init__.py": "from .a import x\n",
        "sub/a.py": "from . import b\nx = 1\n",
        "sub/b.py": "from old.sub import a\n"}))
    assert sorted(cycles, key=sorted) == [frozenset({"old.fly", "old.pipe_flight"}),
                                          frozenset({"old.sub.a", "old.sub.b"})]
    assert not any(_is_package_parent(c) for c in cycles)
    modules = _package(tmp_path / "packages", {  # a circle between packages only
        "__init__.py": "", "fly.py": "from .sub import x\n",
        "sub/__init__.py": "x = 1\n", "sub/b.py": "from old import fly\n"})
    assert not _cycles(modules)
    assert _cycles(modules, packages=True) == [frozenset({"old.sub", "old.fly"})]


def _oversized() -> dict[str, int]:
    """``path`` / ``path:Class`` -> lines, for each beyond its limit."""
    out: dict[str, int] = {}
    for path in MODULES.values():
        rel = path.relative_to(ROOT).as_posix()
        lines = len(path.read_text().splitlines())
        if lines > MAX_MODULE_LINES:
            out[rel] = lines
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.ClassDef):
                size = node.end_lineno - node.lineno + 1
                if size > MAX_CLASS_LINES:
                    out[f"{rel}:{node.name}"] = size
    return out


def test_size_limits() -> None:
    over = {k: v for k, v in _oversized().items() if k not in SIZE_EXCEPTIONS}
    assert not over, f"over {MAX_MODULE_LINES} lines a module / {MAX_CLASS_LINES} a class: {over}"


def test_size_exceptions_are_still_needed() -> None:
    stale = sorted(set(SIZE_EXCEPTIONS) - set(_oversized()))
    assert not stale, f"within the limits now, remove from SIZE_EXCEPTIONS: {stale}"


def test_cycle_exceptions_are_still_needed() -> None:
    stale = [sorted(c) for c in CYCLE_EXCEPTIONS if c not in _circles()]
    assert not stale, f"no longer a circle, remove from CYCLE_EXCEPTIONS: {stale}"

"""The package's architecture, read from the source of every module with ``ast``.

- Imports are at the top of a module; inside a function only the optional heavy
  dependencies of ``closeranks._deps.LAZY_MODULES``.
- No import circle between closeranks modules (module-level imports; imports under
  ``if TYPE_CHECKING:`` are for type checkers only and do not count).
- Imports go down the layers of :data:`LAYERS`, never up.
- No module reads another module's private attributes: ``obj._name`` is allowed for
  ``self`` and ``cls``, and for names defined in the same module.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import closeranks
from closeranks._deps import is_lazy
from closeranks.model.registry import OPERATIONS

ROOT = Path(closeranks.__file__).resolve().parent

#: The layers, bottom first: a module may import modules of its own group and of the
#: groups before it. A group is the first name after ``closeranks.`` (a subpackage or a
#: top-level module); "closeranks" is the package itself.
LAYERS = [
    "_core",
    "_deps",
    "errors",
    "validation",
    "io",
    "model",
    "rigidity",
    "persistence",
    "constructions",
    "closing",
    "verify",
    "viz",
    "simulation",
    "report",
    "demo",
    "cli",
    "closeranks",
    "__main__",
]


@dataclass
class Module:
    name: str
    path: Path
    is_package: bool
    tree: ast.Module
    imports: set[str] = field(default_factory=set)  # closeranks modules, module level
    function_imports: list[tuple[int, str]] = field(default_factory=list)


def _module_name(path: Path) -> tuple[str, bool]:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _resolve(module: Module, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.name.split(".")
    if not module.is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _targets(module: Module, node: ast.Import | ast.ImportFrom, known: set[str]) -> list[str]:
    """The modules an import statement loads (a ``from pkg import name`` of a submodule
    loads ``pkg.name``)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    src = _resolve(module, node)
    out = [src]
    for alias in node.names:
        if f"{src}.{alias.name}" in known:
            out.append(f"{src}.{alias.name}")
    return out


class _ImportReader(ast.NodeVisitor):
    """Records a module's imports: closeranks ones at module level (outside
    ``if TYPE_CHECKING:``), and every import inside a function."""

    def __init__(self, module: Module, known: set[str]) -> None:
        self.module, self.known, self.depth = module, known, 0

    def visit_FunctionDef(self, node: ast.AST) -> None:
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_AsyncFunctionDef = visit_FunctionDef
    visit_Lambda = visit_FunctionDef

    def visit_If(self, node: ast.If) -> None:
        if _is_type_checking(node) and self.depth == 0:
            for stmt in node.orelse:
                self.visit(stmt)
        else:
            self.generic_visit(node)

    def _record(self, node: ast.Import | ast.ImportFrom) -> None:
        for target in _targets(self.module, node, self.known):
            if self.depth:
                self.module.function_imports.append((node.lineno, target))
            elif target == "closeranks" or target.startswith("closeranks."):
                self.module.imports.add(target)

    visit_Import = _record
    visit_ImportFrom = _record


def _walk_imports(module: Module, tree: ast.Module, known: set[str]) -> None:
    _ImportReader(module, known).visit(tree)


def _load() -> dict[str, Module]:
    modules = {}
    for path in sorted(ROOT.rglob("*.py")):
        name, is_package = _module_name(path)
        modules[name] = Module(name, path, is_package, ast.parse(path.read_text(encoding="utf-8"), str(path)))
    known = set(modules) | {"closeranks._core"}
    for m in modules.values():
        _walk_imports(m, m.tree, known)
    return modules


MODULES = _load()


def _group(name: str) -> str:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else "closeranks"


def _loaded(importer: str, target: str) -> list[str]:
    """What importing ``target`` runs: the module and its packages, except the packages
    the importer is inside (those are already being imported)."""
    parts = target.split(".")
    out = []
    for i in range(2, len(parts) + 1):
        name = ".".join(parts[:i])
        if not (importer == name or importer.startswith(name + ".")):
            out.append(name)
    return [n for n in out if n in MODULES]


def test_modules_found():
    assert {"closeranks.model.formation", "closeranks.closing.lose", "closeranks._deps"} <= set(MODULES)


def test_function_level_imports_only_of_lazy_dependencies():
    bad = [
        f"{m.path.relative_to(ROOT)}:{line}: {target}"
        for m in MODULES.values()
        for line, target in m.function_imports
        if not is_lazy(target)
    ]
    assert not bad, "imports inside functions (only closeranks._deps.LAZY_MODULES may be):\n" + "\n".join(bad)


def test_no_import_circle():
    graph = {
        name: sorted({t for target in m.imports for t in _loaded(name, target)} - {name}) for name, m in MODULES.items()
    }
    state: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in graph.get(node, ()):
            if state.get(nxt) == 1:
                circles.append(stack[stack.index(nxt) :] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node)
    assert not circles, "import circles:\n" + "\n".join(" -> ".join(c) for c in circles)


def test_imports_go_down_the_layers():
    rank = {g: i for i, g in enumerate(LAYERS)}
    unknown = sorted({_group(n) for n in MODULES} - set(rank))
    assert not unknown, f"modules outside the layer table: {unknown}"
    bad = []
    for name, m in MODULES.items():
        for target in m.imports:
            if name.startswith(target + "."):
                continue  # a package the module is inside: already being imported
            if rank[_group(target)] > rank[_group(name)]:
                bad.append(f"{name} imports {target} ({_group(name)} is below {_group(target)})")
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def _private(attr: str) -> bool:
    return attr.startswith("_") and not (attr.startswith("__") and attr.endswith("__"))


def _defined_private_names(tree: ast.Module) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif (
            isinstance(node, ast.Attribute)
            and isinstance(node.ctx, ast.Store)
            and isinstance(node.value, ast.Name)
            and node.value.id in ("self", "cls")
        ):
            names.add(node.attr)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return {n for n in names if _private(n)}


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_private_attribute_of_another_module(name):
    m = MODULES[name]
    own = _defined_private_names(m.tree)
    bad = []
    for node in ast.walk(m.tree):
        if isinstance(node, ast.Attribute) and _private(node.attr) and node.attr not in own:
            if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                bad.append(f"line {node.lineno}: {ast.unparse(node)}")
    assert not bad, f"{name} reads private attributes defined elsewhere:\n" + "\n".join(bad)


def test_the_checks_see_violations():
    """The readers above find what they look for (a module written to fail each one)."""
    src = (
        "import os\n"
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from closeranks.cli import main\n"
        "from ..closing import lose\n"
        "def f(x):\n    import json\n    from matplotlib import pyplot\n    return x._fw\n"
    )
    m = Module("closeranks.model.example", ROOT / "model" / "example.py", False, ast.parse(src))
    _walk_imports(m, m.tree, set(MODULES))
    assert m.imports == {"closeranks.closing", "closeranks.closing.lose"}  # not the TYPE_CHECKING one
    assert [t for _, t in m.function_imports] == ["json", "matplotlib"]
    assert not is_lazy("json") and is_lazy("matplotlib")
    assert "_fw" not in _defined_private_names(m.tree)


def _registers(tree: ast.Module) -> bool:
    """Whether a module calls a registry's ``register_*`` at import time (outside defs)."""
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            continue
        for sub in ast.walk(node):
            if isinstance(sub, ast.Call):
                fn = sub.func
                name = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", "")
                if name.startswith("register_"):
                    return True
    return False


def test_import_closeranks_completes_every_registry():
    graph = {name: {t for target in m.imports for t in _loaded(name, target)} for name, m in MODULES.items()}
    seen, todo = set(), ["closeranks"]
    while todo:
        node = todo.pop()
        if node not in seen:
            seen.add(node)
            todo.extend(graph.get(node, ()))
    registering = {name for name, m in MODULES.items() if _registers(m.tree)}
    assert {
        "closeranks.closing.lose",
        "closeranks.closing.delaunay",
        "closeranks.rigidity.margin",
        "closeranks.report",
        "closeranks.viz.figure",
        "closeranks.closing.strategies",
    } <= registering
    assert registering <= seen, f"not imported by `import closeranks`: {sorted(registering - seen)}"
    for name, module in OPERATIONS.items():
        assert module in seen, name

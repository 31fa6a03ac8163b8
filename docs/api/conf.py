"""Sphinx configuration of the closeranks API reference.

Build (warnings are errors, as in CI)::

    pip install ".[docs]"
    sphinx-build -W --keep-going -b html docs/api docs/api/_build/html

The pages document the *installed* package (its compiled core included). They are
written here, at build time, from the package itself, so they cannot fall behind the
code: one page per public module (``generated/<module>.rst``), documenting the names of
its ``__all__`` that it defines; one page per subpackage (its docstring and its
modules); and the table of the public ``closeranks.*`` names, each linked to the module
that defines it. ``index.rst`` lists the subpackages by layer; the build fails if it
misses one.

(autosummary's own recursive mode cannot be used: it resolves ``closeranks.viz.plot``
to the function ``plot`` that ``closeranks.viz`` re-exports, not to the module.)
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path
from types import ModuleType

import closeranks

HERE = Path(__file__).resolve().parent
OUT = HERE / "generated"

project = "closeranks"
author = "the closeranks contributors"
copyright = "the closeranks contributors, MIT licence"
release = closeranks.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
]

exclude_patterns = ["_build"]
default_role = "py:obj"

autosummary_generate = False  # the tables only; the pages are written below
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True

# autodoc documents the members; numpydoc only renders the sections.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True

html_theme = "alabaster"
html_title = f"closeranks {release} API reference"
html_static_path: list[str] = []


def _is_private(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("."))


def _modules() -> dict[str, ModuleType]:
    """Every public module of the package, by name (``_core``, ``_deps``, ``__main__`` left out)."""
    found = {"closeranks": closeranks}
    for info in pkgutil.walk_packages(closeranks.__path__, "closeranks."):
        if not _is_private(info.name):
            found[info.name] = importlib.import_module(info.name)
    return found


def _defined_here(module: ModuleType) -> list[str]:
    """The names of ``module.__all__`` that the module defines (not those it re-exports)."""
    assigned: set[str] = set()
    source = inspect.getsource(module) if not hasattr(module, "__path__") else ""
    for node in ast.parse(source).body if source else []:
        targets = (
            node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        )
        assigned.update(t.id for t in targets if isinstance(t, ast.Name))
    names = []
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name)
        if inspect.ismodule(obj):
            continue
        if inspect.isclass(obj) or inspect.isfunction(obj):
            if obj.__module__ == module.__name__:
                names.append(name)
        elif name in assigned:
            names.append(name)
    return names


def _kind(obj: object) -> str:
    if inspect.isclass(obj):
        return "autoexception" if issubclass(obj, BaseException) else "autoclass"
    return "autofunction" if inspect.isfunction(obj) else "autodata"


def _built_in_layers(cls: type) -> bool:
    """A class made of closeranks base classes (``Formation``: state, graph, directed,
    queries, operations), whose page shows everything it offers."""
    bases = [b for b in cls.__mro__[1:] if b is not object]
    return bool(bases) and all(b.__module__.startswith("closeranks.") for b in bases)


def _summary(module: ModuleType) -> str:
    doc = inspect.getdoc(module) or ""
    return " ".join(doc.split("\n\n")[0].split())


def _title(name: str) -> list[str]:
    return [name, "=" * len(name), ""]


def _module_page(name: str, module: ModuleType) -> str:
    lines = _title(name) + [f".. automodule:: {name}", ""]
    names = _defined_here(module)
    if names:
        lines += [".. rubric:: Contents", "", ".. autosummary::", ""]
        lines += [f"   {n}" for n in names] + [""]
    for n in names:
        directive = _kind(getattr(module, n))
        lines.append(f".. {directive}:: {name}.{n}")
        if directive == "autoclass":
            lines += ["   :members:", "   :show-inheritance:"]
            if _built_in_layers(getattr(module, n)):
                lines.append("   :inherited-members:")
        elif directive == "autoexception":
            lines.append("   :show-inheritance:")
        lines.append("")
    return "\n".join(lines)


def _package_page(name: str, modules: dict[str, ModuleType]) -> str:
    subs = [m for m in modules if m.rsplit(".", 1)[0] == name]
    lines = _title(name) + [f".. automodule:: {name}", "", ".. rubric:: Modules", ""]
    lines += [f"- :doc:`{m}` — {_summary(modules[m])}" for m in subs]
    lines += ["", ".. toctree::", "   :hidden:", ""] + [f"   {m}" for m in subs] + [""]
    return "\n".join(lines)


def _home(name: str, obj: object, modules: dict[str, ModuleType]) -> str:
    """Where the page of the module that defines the public name ``closeranks.<name>`` documents it."""
    for modname, module in sorted(modules.items(), key=lambda kv: -kv[0].count(".")):
        if name in _defined_here(module) and getattr(module, name) is obj:
            return f"{modname}.{name}"
    raise RuntimeError(
        f"closeranks.{name} is public but no module page documents it "
        "(define it in a public module and list it in that module's __all__)"
    )


def _public_table(modules: dict[str, ModuleType]) -> str:
    """The public names, grouped by the subpackage that defines them."""
    groups: dict[str, list[str]] = {}
    for name in closeranks.__all__:
        if name == "__version__":
            continue
        target = _home(name, getattr(closeranks, name), modules)
        parts = target.split(".")
        groups.setdefault(parts[1] if len(parts) > 2 else "closeranks", []).append(target)
    lines = []
    for group, targets in groups.items():
        lines += [f".. rubric:: {group}", "", ".. autosummary::", ""] + [f"   ~{t}" for t in targets] + [""]
    return "\n".join(lines)


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:  # unchanged pages are not rebuilt
        path.write_text(text)


def _generate() -> None:
    modules = _modules()
    OUT.mkdir(exist_ok=True)
    wanted = {"public-api.inc"}
    for name, module in modules.items():
        if name == "closeranks":
            continue
        page = _package_page(name, modules) if hasattr(module, "__path__") else _module_page(name, module)
        _write(OUT / f"{name}.rst", page)
        wanted.add(f"{name}.rst")
    _write(OUT / "public-api.inc", _public_table(modules))
    for stale in OUT.iterdir():  # pages of modules that were moved or removed
        if stale.name not in wanted:
            stale.unlink()
    index = (HERE / "index.rst").read_text()
    top = [n for n in modules if n.count(".") == 1]
    missing = [n for n in top if f"generated/{n}\n" not in index]
    if missing:
        raise RuntimeError(f"docs/api/index.rst does not list {', '.join(missing)}")


_generate()

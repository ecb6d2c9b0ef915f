"""No module imports, or reaches into, another package's private (``_name``) names.

A name is private to the package that defines it: ``cablefx.data.executors._x`` belongs to
``cablefx.data``, ``cablefx.experiments._stages`` to ``cablefx.experiments``. Modules inside
that package (and its sub-packages) may use it; nothing else may, benchmarks included. Two
kinds of use are caught: an import (``from cablefx.data.executors import _x``), and an
attribute ``obj._x`` (not on ``self``/``cls``) whose name only other packages define (an
object's private attribute or method, e.g. ``scene._clamp_body``).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def _module_name(path: Path) -> str:
    if path.is_relative_to(SRC):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
    else:
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_package(module: str) -> bool:
    return (SRC / Path(*module.split(".")) / "__init__.py").is_file()


def _package_of(module: str) -> str:
    """The package a module belongs to (a package belongs to itself)."""
    return module if _is_package(module) else module.rpartition(".")[0]


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _owner(module: str, name: str | None) -> str | None:
    """The package owning the first private part of ``module[.name]``, or None if all public."""
    parts = module.split(".")
    for i, part in enumerate(parts):
        if _private(part):
            return _package_of(".".join(parts[:i]))
    if name is not None and _private(name):
        return _package_of(module)
    return None


def _resolve(importer: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = importer.split(".")
    base = base if is_pkg else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(path: Path):
    """(imported module, imported name or None, line) of every import in ``path``."""
    importer = _module_name(path)
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None, node.lineno
        elif isinstance(node, ast.ImportFrom):
            module = _resolve(importer, path.name == "__init__.py", node)
            for alias in node.names:
                yield module, alias.name, node.lineno


def _files() -> list[Path]:
    return sorted(SRC.rglob("*.py")) + sorted((ROOT / "benchmarks").rglob("*.py"))


def _home(path: Path) -> str:
    return _package_of(_module_name(path)) if path.is_relative_to(SRC) else "benchmarks"


def _private_definitions() -> dict[str, set[str]]:
    """Private name → packages under src/ that define it (def, class, assignment, self._x =)."""
    out: dict[str, set[str]] = {}
    for path in sorted(SRC.rglob("*.py")):
        home = _home(path)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                names = [node.name]
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                names = [node.id]
            elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
                names = [node.attr]
            for n in names:
                if _private(n):
                    out.setdefault(n, set()).add(home)
    return out


def _own(home: str, owners: set[str]) -> bool:
    return any(home == o or home.startswith(o + ".") for o in owners)


def _attribute_offenders(defined: dict[str, set[str]]) -> list[tuple[tuple[str, str], str]]:
    out = []
    for path in _files():
        home = _home(path)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Attribute) or not _private(node.attr):
                continue
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                continue
            owners = defined.get(node.attr, set())
            if not owners or _own(home, owners):
                continue
            where = f"{path.relative_to(ROOT)}:{node.lineno}"
            msg = f"{where} uses .{node.attr} (private to {', '.join(sorted(owners))})"
            out.append(((min(owners), node.attr), msg))
    return out


def _offenders() -> list[tuple[tuple[str, str], str]]:
    """((key, message)) of every cross-package private use, the pending ones included."""
    out = _attribute_offenders(_private_definitions())
    for path in _files():
        home = _home(path)
        for module, name, line in _imports(path):
            if not module.startswith("cablefx"):
                continue
            owner = _owner(module, name)
            if owner is None or home == owner or home.startswith(owner + "."):
                continue
            where = f"{path.relative_to(ROOT)}:{line}"
            msg = f"{where} imports {module}{'.' + name if name else ''} (private to {owner})"
            out.append(((module, name or ""), msg))
    return out


def test_no_module_imports_another_packages_private_names():
    offenders = [msg for _, msg in _offenders()]
    assert not offenders, "private names used across packages:\n" + "\n".join(offenders)


def test_the_check_sees_a_private_import():
    # The checker itself: a private module of another package is caught, the own one is not.
    assert _owner("cablefx.experiments._stages", "run_train") == "cablefx.experiments"
    assert _owner("cablefx.data.executors", "_mp_context") == "cablefx.data"
    assert _owner("cablefx.data.executors", "mp_context") is None
    assert _owner("cablefx.models", "__version__") is None


def test_the_check_sees_a_private_attribute():
    defined = _private_definitions()
    assert "cablefx.sim" in defined["_clamp_body"]
    assert _own("cablefx.sim", defined["_clamp_body"])
    assert not _own("cablefx.experiments", defined["_clamp_body"])

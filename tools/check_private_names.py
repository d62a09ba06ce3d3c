#!/usr/bin/env python3
"""Refuses the use of another module's private names (``make lint`` runs it on the repository).

A name is private if it starts with an underscore and is not a dunder (``__version__``). Refused:

- ``from M import _name``, ``from M._sub import name`` and ``import M._sub``, relative or
  absolute: a module's private names and a package's private modules are their own;
- ``obj._name`` for any ``obj`` but ``self``, ``cls`` and ``super()``: another object's
  private attribute.

The one exception is the extension module ``vl_gym._core``, which only the env package's
modules (``ENV_PACKAGE``) import; the lab, the cli, scripts and tests go through their public
names.

    python tools/check_private_names.py [PATH ...]   (default: every .py file of the repository)

Prints ``file:line:column: what`` for each use and exits with 1 if there is one.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE = "vl_gym._core"
ENV_PACKAGE = {
    f"vl_gym/{name}.py"
    for name in ("__init__", "config", "envs", "sb3", "baselines", "scenarios", "certificate", "policy")
}
SKIP_DIRS = {"target", "node_modules", "__pycache__"}


def private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _relative(path: Path) -> str | None:
    """``path`` from the repository's root, or ``None`` if it lies outside."""
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return None


def _package(rel: str | None) -> list[str]:
    """The package a repository file belongs to, as the parts of its dotted name."""
    if rel is None:
        return []
    return rel.split("/")[:-1]


def _module(node: ast.ImportFrom, package: list[str]) -> str:
    """The absolute dotted name ``from ... import`` reads from."""
    if node.level == 0:
        return node.module or ""
    base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
    return ".".join([*base, *([node.module] if node.module else [])])


def uses(path: Path) -> Iterator[tuple[int, int, str]]:
    """(line, column, what) of each use of another module's private name in the file ``path``."""
    rel = _relative(path)
    core_allowed = rel in ENV_PACKAGE
    package = _package(rel)
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == CORE and core_allowed:
                    continue
                if any(map(private, alias.name.split("."))):
                    yield node.lineno, node.col_offset, f"import of a private module: import {alias.name}"
        elif isinstance(node, ast.ImportFrom):
            module = _module(node, package)
            shown = "." * node.level + (node.module or "")
            if any(map(private, (node.module or "").split("."))) and not (module == CORE and core_allowed):
                yield node.lineno, node.col_offset, f"import from a private module: from {shown} import ..."
            for alias in node.names:
                if private(alias.name) and not (f"{module}.{alias.name}" == CORE and core_allowed):
                    yield node.lineno, node.col_offset, f"import of a private name: from {shown} import {alias.name}"
        elif isinstance(node, ast.Attribute) and private(node.attr):
            owner = node.value
            if isinstance(owner, ast.Name) and owner.id in ("self", "cls"):
                continue
            if isinstance(owner, ast.Call) and isinstance(owner.func, ast.Name) and owner.func.id == "super":
                continue
            yield node.lineno, node.col_offset, f"another object's private attribute: {ast.unparse(node)}"


def python_files(paths: list[Path]) -> Iterator[Path]:
    for p in paths:
        if p.is_dir():
            for f in sorted(p.rglob("*.py")):
                parts = f.relative_to(p).parts[:-1]
                if not any(part.startswith(".") or part in SKIP_DIRS for part in parts):
                    yield f
        else:
            yield p


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    found = 0
    for path in python_files([Path(a) for a in args] or [ROOT]):
        for line, col, what in sorted(uses(path)):
            print(f"{path}:{line}:{col + 1}: {what}")
            found += 1
    if found:
        print(f"{found} use(s) of another module's private names; give what others need a public name")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())

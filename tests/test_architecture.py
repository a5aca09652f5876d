"""The package's shape: layers import only downward, each module says its one concept and keeps its privates."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "hybridnn"

#: Each layer and the layers it may import (the base modules are open to all).
ALLOWED: dict[str, set[str]] = {
    "base": {"base"},
    "model": {"base", "model"},
    "core": {"base", "core"},  # the compiled core: C++ on Pinocchio, beneath the plant
    "control": {"base", "model", "core", "control"},
    "simulation": {"base", "model", "control", "core", "simulation"},
    "reports": {"base", "model", "simulation", "reports"},
    "scenarios": {"base", "model", "control", "simulation", "scenarios"},
    "studies": {"base", "model", "control", "simulation", "scenarios", "reports", "studies"},
    "cli": {
        "base",
        "model",
        "control",
        "core",
        "simulation",
        "scenarios",
        "reports",
        "studies",
        "cli",
    },
}
#: The package root (``hybridnn/__init__.py``, the public API) is the top layer: it may
#: import every layer, and no module of the package may import it.
ALLOWED["root"] = {*ALLOWED, "root"}
#: A formatter switched off: code packed to look smaller than it is.
PACKED = re.compile(r"#\s*fmt:\s*(skip|off)")


def _layer(module: str) -> str:
    """``hybridnn.control.hybrid`` -> ``control``; top-level modules are ``base``; the
    package itself is ``root``.
    """
    if module == "hybridnn":
        return "root"
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in ALLOWED) else "base"


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _imports(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
        elif isinstance(node, ast.ImportFrom) and node.level:
            out.append((node.lineno, "relative"))
        elif isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
    return out


def _name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def test_layers_import_only_what_the_rule_allows() -> None:
    """Model <- control <- simulation <- scenarios <- studies <- cli; reports use model and
    simulation only; imports are absolute.
    """
    bad = []
    for path in _modules():
        layer = _layer(_name(path))
        for line, module in _imports(path):
            if module == "relative":
                bad.append(f"{path.name}:{line}: relative import")
            elif module.split(".")[0] == "hybridnn" and _layer(module) not in ALLOWED[layer]:
                bad.append(f"{_name(path)}:{line} ({layer}) imports {module}")
    assert bad == []


def test_the_rule_catches_a_violation() -> None:
    """The layer map sees an upward import (simulation importing scenarios) as one."""
    assert _layer("hybridnn.scenarios.build") not in ALLOWED[_layer("hybridnn.simulation.loop")]
    assert _layer("hybridnn.exceptions") == "base"
    assert _layer("hybridnn.reports") == "reports"
    assert _layer("hybridnn") == "root" and "root" not in ALLOWED["cli"]  # nothing imports it


@pytest.mark.parametrize("path", _modules(), ids=lambda p: _name(p))
def test_module_says_its_concept_and_packs_no_code(path: Path) -> None:
    """Each module opens with a docstring naming what it holds (one concept per module), and
    no code is packed past the formatter (``fmt: skip`` / ``fmt: off``) to look smaller.
    """
    text = path.read_text()
    doc = ast.get_docstring(ast.parse(text))
    assert doc and doc.strip(), f"{_name(path)} has no module docstring"
    packed = [i + 1 for i, line in enumerate(text.splitlines()) if PACKED.search(line)]
    assert packed == [], f"{_name(path)}: formatter switched off at lines {packed}"


def test_no_module_uses_another_modules_private_names() -> None:
    """No ``obj._name`` on another module's object, no ``from x import _name``."""
    hits = []
    for path in _modules():
        tree = ast.parse(path.read_text())
        own = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                own.add(node.name)
            elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
                own.add(node.attr)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                own.add(node.id)
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
                and node.attr not in own
                and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))
                and node.attr not in ("_replace", "_asdict", "_fields", "_make")  # NamedTuple API
            ):
                hits.append(f"{_name(path)}:{node.lineno}: .{node.attr}")
            if isinstance(node, ast.ImportFrom):
                hits += [
                    f"{_name(path)}:{node.lineno}: import {a.name}"
                    for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")
                ]
    assert hits == []


#: The largest cyclomatic complexity a function may have (radon's count).
MAX_COMPLEXITY = 15


def test_no_function_is_too_complex() -> None:
    """Every function and method of the package stays within MAX_COMPLEXITY (radon)."""
    from radon.complexity import cc_visit

    over = [
        f"{_name(path)}:{block.lineno} {block.fullname} ({block.complexity})"
        for path in _modules()
        for block in cc_visit(path.read_text())
        if block.complexity > MAX_COMPLEXITY
    ]
    assert over == []

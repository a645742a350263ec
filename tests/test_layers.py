"""The package's layers point one way: every import, at the top of a module or inside a function,
goes from a package to one below it (or within the base), read off the source with ``ast``."""

from __future__ import annotations

import ast
from pathlib import Path

import cmn_taichi

PACKAGE = Path(cmn_taichi.__file__).parent

# Lowest first. A unit is a subpackage or a top-level module of cmn_taichi; the base is what
# everything may import, and its modules may import each other.
BASE = {
    "cmn_taichi",
    "actions",
    "config",
    "errors",
    "files",
    "folders",
    "grid",
    "runtime",
    "open3d_loader",
    "meshes",
    "provenance",
}
LAYERS = [
    BASE,
    {"scene", "maps", "filter", "planning"},
    {"render"},
    {"sim"},
    {"perception"},
    {"agents"},
    {"evaluation"},
    {"cli"},
    {"__main__"},
]
LEVEL = {unit: level for level, units in enumerate(LAYERS) for unit in units}


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "cmn_taichi"


def _imports() -> list[tuple[str, str, str, bool]]:
    """(source unit, imported unit, file, inside a function) for every cmn_taichi import."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        source = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
        tree = ast.parse(path.read_text())
        in_function: set[int] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                in_function |= {id(inner) for inner in ast.walk(node) if inner is not node}
        for node in ast.walk(tree):
            modules = []
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("cmn_taichi"):
                if node.module == "cmn_taichi":
                    modules = [f"cmn_taichi.{alias.name}" for alias in node.names]
                else:
                    modules = [node.module]
            elif isinstance(node, ast.Import):
                modules = [a.name for a in node.names if a.name.startswith("cmn_taichi")]
            for module in modules:
                target = _unit(module)
                if not (PACKAGE / target).exists() and not (PACKAGE / f"{target}.py").exists():
                    target = "cmn_taichi"  # a name the package itself defines (__version__)
                found.append(
                    (source, target, str(path.relative_to(PACKAGE)), id(node) in in_function)
                )
    return found


def test_every_unit_has_a_layer():
    units = {
        p.name.removesuffix(".py") for p in PACKAGE.iterdir() if p.suffix == ".py" or p.is_dir()
    }
    units -= {"__init__", "__pycache__", "py.typed"}
    assert units - LEVEL.keys() == set()


def test_imports_point_down_the_layers_even_inside_functions():
    upward = [
        f"{file}: {source} imports {target}{' (inside a function)' if late else ''}"
        for source, target, file, late in _imports()
        if source != target
        and not (source in BASE and target in BASE)
        and LEVEL[target] >= LEVEL[source]
    ]
    assert upward == []


def test_the_check_sees_function_level_imports():
    """The oracle itself: an import inside a function is found and flagged as such."""
    late = [(s, t) for s, t, _, inside in _imports() if inside]
    assert ("agents", "perception") in late  # torch is imported only where a model is used

"""The three layers, read from the source: imports point addon → nodes → engine only, and no layer imports itself in
a circle.

Every ``import`` statement counts, at module level or inside a function (a deferred import that closes a circle is still
a circle); only those under ``if TYPE_CHECKING:`` are left out, since they never run.
"""

from __future__ import annotations

import ast
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("engine", "nodes", "addon")
#: layer -> the layer it may import (besides itself); the engine imports none
BELOW = {"addon": "nodes", "nodes": "engine", "engine": None}
#: top-level modules that are Blender: the add-on's alone
BLENDER_MODULES = {"bpy", "bpy_extras", "mathutils", "bmesh", "gpu", "blf", "bgl", "aud", "idprop"}


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(("mixmedia", *parts))


def modules() -> dict[str, Path]:
    """mixmedia.<layer>.<…> -> its file, for every module of the three layers."""
    return {module_name(path): path for layer in LAYERS for path in sorted((ROOT / layer).rglob("*.py"))}


def is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def import_nodes(tree: ast.AST):
    """Every Import/ImportFrom of ``tree`` that can run: all but those under ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def imports_of(name: str, path: Path, known: dict[str, Path]) -> set[tuple[str, int]]:
    """(imported module, line) for each module ``name`` imports; ``from package import x`` names the submodule x where
    there is one, else the package."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in import_nodes(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update((alias.name, node.lineno) for alias in node.names)
            continue
        if node.level:
            base = package.split(".")
            base = base[:len(base) - node.level + 1]
            target = ".".join([*base, node.module] if node.module else base)
        else:
            target = node.module
        for alias in node.names:
            submodule = f"{target}.{alias.name}"
            found.add((submodule if submodule in known else target, node.lineno))
    return found


def layer_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "mixmedia" and len(parts) > 1 and parts[1] in LAYERS else None


def import_graph() -> dict[str, set[tuple[str, int]]]:
    known = modules()
    return {name: imports_of(name, path, known) for name, path in known.items()}


GRAPH = import_graph()


def test_every_layer_is_read():
    """The reading finds the modules and the imports they are known to have (so an empty pass cannot pass)."""
    assert {"mixmedia.engine.fusion.fuse", "mixmedia.nodes.executor", "mixmedia.addon.tree"} <= GRAPH.keys()
    assert any(m == "mixmedia.engine.poisson" for m, _ in GRAPH["mixmedia.engine.fusion.fuse"])
    assert any(m == "bpy" for m, _ in GRAPH["mixmedia.addon.tree"])


@pytest.mark.parametrize("layer", LAYERS)
def test_imports_point_down_one_layer(layer):
    """engine imports neither nodes, addon nor Blender; nodes neither addon nor Blender; addon reaches the engine only
    through nodes."""
    wrong = []
    for module, imports in sorted(GRAPH.items()):
        if layer_of(module) != layer:
            continue
        for imported, line in sorted(imports):
            target = layer_of(imported)
            if imported.split(".")[0] in BLENDER_MODULES and layer != "addon":
                wrong.append(f"{module}:{line} imports {imported} (Blender)")
            elif imported == "mixmedia" or (target is not None and target not in (layer, BELOW[layer])):
                wrong.append(f"{module}:{line} imports {imported}")
    assert not wrong, "imports against addon → nodes → engine:\n" + "\n".join(wrong)


@pytest.mark.parametrize("layer", LAYERS)
def test_no_import_circle_inside_a_layer(layer):
    inside = {module: {imported for imported, _ in imports if layer_of(imported) == layer}
              for module, imports in GRAPH.items() if layer_of(module) == layer}
    try:
        TopologicalSorter(inside).prepare()
    except CycleError as error:
        pytest.fail(f"import circle in {layer}/: {' → '.join(error.args[1])}")


def test_the_reading_sees_a_circle_and_a_deferred_import(tmp_path):
    """The reader counts imports inside functions and resolves relative ones (checked on a made-up package)."""
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from . import b\n")
    (package / "b.py").write_text("def f():\n    from .a import thing\n    import bpy\n")
    (package / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import a\n")
    known = {name: package / f"{name.rpartition('.')[2]}.py" for name in ("mixmedia.pkg.a", "mixmedia.pkg.b", "mixmedia.pkg.c")}
    known["mixmedia.pkg"] = package / "__init__.py"
    assert imports_of("mixmedia.pkg.a", package / "a.py", known) == {("mixmedia.pkg.b", 1)}
    assert imports_of("mixmedia.pkg.b", package / "b.py", known) == {("mixmedia.pkg.a", 2), ("bpy", 3)}
    assert imports_of("mixmedia.pkg.c", package / "c.py", known) == {("typing", 1)}


#: The most lines a module of the three layers may have: past it, a module is doing more than one job.
MODULE_LINES = 350


def test_no_module_is_over_the_size_of_one_job():
    long = {name: n for name, path in modules().items() if (n := len(path.read_text().splitlines())) > MODULE_LINES}
    assert not long, f"modules over {MODULE_LINES} lines (split them by concern): " + ", ".join(
        f"{name} {n}" for name, n in sorted(long.items(), key=lambda item: -item[1]))


def test_every_package_ships():
    """pyproject.toml lists every package of the three layers (one missing is left out of the wheel and the zip)."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    packages = {module_name(path) for layer in LAYERS for path in (ROOT / layer).rglob("__init__.py")}
    assert packages <= listed, f"not in pyproject.toml's packages: {sorted(packages - listed)}"

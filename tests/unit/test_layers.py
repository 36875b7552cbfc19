"""The package's layers point one way (see harness/__init__.py and docs/ARCHITECTURE.md).

Every `import` of a harness module in harness/, at module level or inside a function, is read
with `ast` and checked against the declared layers: a module may import from its own layer or
the layers below, never above; the control law imports no simulator and no robot body; and the
module-level import graph has no cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "harness"

LAYERS = [
    ("base", ("harness", "harness.core", "harness.config")),
    ("model", ("harness.robot", "harness.control", "harness.worlds")),
    ("simulation", ("harness.sim",)),
    ("experiment", ("harness.experiment",)),
    ("commands", ("harness.commands", "harness.__main__", "harness.api", "harness.gym")),
]
NEVER = [
    ("harness.control", "harness.core.bullet", "the control law is pure numpy"),
    ("harness.control", "harness.robot", "the law knows no robot body"),
    ("harness.control", "harness.worlds", "the law knows no world"),
    ("harness.robot", "harness.worlds", "the robot knows no world"),
    ("harness.worlds", "harness.robot", "worlds know no robot"),
]
REEXPORTS = {("harness", "harness.api"): "the package re-exports the Python API, imported on first use"}
"""(package, module above it) pairs where the package's __init__ hands out the module's names."""
FUNCTION_LEVEL_ALLOWED = {
    "harness.commands.cli": "heavy modules (PyBullet, OpenCV, matplotlib) stay out of `harness validate`",
    "harness.worlds.kind": "world kinds are discovered by importing every module of harness.worlds.kinds",
    "harness.sim.scene": "MuJoCo is an optional extra: its engine is imported only for a config with engine: mujoco",
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def layer_of(module: str) -> int:
    best, rank = -1, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), index
    assert rank >= 0, f"{module} is in no layer"
    return rank


def harness_imports(path: Path) -> list[tuple[str, bool, int]]:
    """(imported module, at module level?, line) of every harness import in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    top_level = {id(node) for node in tree.body}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("harness"):
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            target = max((n for n in names if _is_module(n)), key=len, default=node.module)
            out.append((target, id(node) in top_level, node.lineno))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("harness"):
                    out.append((alias.name, id(node) in top_level, node.lineno))
    return out


def _is_module(name: str) -> bool:
    base = PACKAGE.parent.joinpath(*name.split("."))
    return base.with_suffix(".py").exists() or (base / "__init__.py").exists()


FILES = sorted(PACKAGE.rglob("*.py"))


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(PACKAGE.parent)))
def test_imports_point_down(path: Path) -> None:
    me = module_name(path)
    for target, _, line in harness_imports(path):
        if (me, target) in REEXPORTS:
            continue
        assert layer_of(target) <= layer_of(me), (
            f"{path.name}:{line}: {me} ({LAYERS[layer_of(me)][0]}) imports {target} ({LAYERS[layer_of(target)][0]}), a higher layer"
        )
        for source, forbidden, why in NEVER:
            if (me == source or me.startswith(source + ".")) and (target == forbidden or target.startswith(forbidden + ".")):
                pytest.fail(f"{path.name}:{line}: {me} imports {target}: {why}")


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(PACKAGE.parent)))
def test_imports_inside_functions_only_where_declared(path: Path) -> None:
    me = module_name(path)
    inner = [(t, line) for t, top, line in harness_imports(path) if not top and (me, t) not in REEXPORTS]
    if me in FUNCTION_LEVEL_ALLOWED:
        return
    assert not inner, f"{me} imports {inner} inside functions; only {sorted(FUNCTION_LEVEL_ALLOWED)} may (with a reason)"


def test_no_import_cycles() -> None:
    graph = {module_name(p): {t for t, top, _ in harness_imports(p) if top} for p in FILES}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in graph:
                continue
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if state.get(nxt) is None:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)


def test_the_layers_are_named_in_the_package_docstring() -> None:
    doc = ast.get_docstring(ast.parse((PACKAGE / "__init__.py").read_text()))
    for name, prefixes in LAYERS:
        assert name in doc
        for prefix in prefixes:
            if prefix not in ("harness", "harness.__main__"):
                assert f"`{prefix}`" in doc, prefix

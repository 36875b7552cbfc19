"""The compiled functions stay within mutation testing's reach (tests/MUTATION.md).

mutmut skips every decorated function, so a function compiled with `@njit(...)` would never be
mutated however many tests pass. The package compiles by a call after the definition
(`f = njit(cache=True)(f)`), and every module that compiles something is mutated
(`[tool.mutmut] only_mutate` in pyproject.toml).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
COMPILERS = {"njit", "jit", "vectorize", "guvectorize", "cfunc"}


def _name(node: ast.expr) -> str:
    """The called or named thing's last name: njit for `njit(...)`, `numba.njit` and `numba.njit(...)`."""
    if isinstance(node, ast.Call):
        node = node.func
    if isinstance(node, ast.Attribute):
        return node.attr
    return node.id if isinstance(node, ast.Name) else ""


def _compiling_modules() -> dict[str, list[str]]:
    """{module path: names of the functions it compiles} over harness/, and the decorated ones."""
    out: dict[str, list[str]] = {}
    for path in sorted((ROOT / "harness").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and _name(node.func) in COMPILERS and isinstance(node.func, ast.Call):
                out.setdefault(str(path.relative_to(ROOT)), []).extend(_name(a) for a in node.args)
    return out


def _only_mutate(pyproject: str) -> str:
    """The text of `[tool.mutmut]`'s only_mutate list (tomllib is Python >= 3.11 only)."""
    section = pyproject.split("[tool.mutmut]", 1)[1]
    return re.search(r"only_mutate\s*=\s*\[(.*?)\]", section, re.S).group(1)


def test_no_function_is_compiled_by_a_decorator() -> None:
    decorated = []
    for path in sorted((ROOT / "harness").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                decorated += [f"{path.relative_to(ROOT)}:{node.lineno} {node.name}" for d in node.decorator_list if _name(d) in COMPILERS]
    assert decorated == [], f"compile by a call after the definition, not a decorator: {decorated}"


def test_every_module_that_compiles_is_mutated() -> None:
    modules = _compiling_modules()
    assert "harness/robot/kinematics.py" in modules and "points" in modules["harness/robot/kinematics.py"]
    only = set(re.findall(r'"([^"]+)"', _only_mutate((ROOT / "pyproject.toml").read_text(encoding="utf-8"))))
    assert "harness/control/law.py" in only
    assert sorted(set(modules) - only) == []

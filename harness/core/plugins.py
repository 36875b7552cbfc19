"""Finding a user's controller class by name: a Python entry point of the group
`harness.controllers`, or a dotted path `module:Class` importable from the current directory or
`PYTHONPATH`. Only the standard library's import machinery: the config layer checks names at
load, the control layer builds the controllers (`harness.control.plugins`).

A plug-in class needs `step` (and may declare `version`, a string that enters its trials' hash;
default "0"). Workers resolve the same name again: local workers inherit the parent's working
directory and environment, and the current directory is put on `sys.path` here, so a module in
it is found in every process.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from importlib import metadata

from harness.core.errors import HarnessError

ENTRY_POINT_GROUP = "harness.controllers"
DOTTED = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*:[A-Za-z_][A-Za-z0-9_]*$")
"""`package.module:Class`"""


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def is_plugin_name(name: str) -> bool:
    """Whether `name` names a plug-in: a dotted path, or a registered entry point."""
    return bool(DOTTED.match(name)) or name in _entry_points()


def search_path() -> list[str]:
    """Where plug-in modules are looked for: the current directory, then `PYTHONPATH`'s entries.
    A batch hands its parent's to every worker (`use_search_path`), whose own may differ."""
    extra = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    return [os.getcwd(), *extra]


def use_search_path(paths: list[str]) -> None:
    """Put `paths` on `sys.path` (in front, in order) where they are missing."""
    for path in reversed(paths):
        if path not in sys.path:
            sys.path.insert(0, path)


def resolve(name: str) -> type:
    """The controller class `name` refers to; a one-line HarnessError when it cannot be loaded."""
    try:
        if DOTTED.match(name):
            module_name, _, attribute = name.partition(":")
            use_search_path(search_path())
            target = getattr(importlib.import_module(module_name), attribute)
        else:
            points = _entry_points()
            if name not in points:
                raise HarnessError(f"controller {name}: no such plug-in (neither module:Class nor an entry point of {ENTRY_POINT_GROUP})")
            target = points[name].load()
    except HarnessError:
        raise
    except Exception as exc:  # an import error of the user's module, whatever it raised
        raise HarnessError(f"controller {name}: cannot load it ({exc.__class__.__name__}: {exc})") from None
    if not isinstance(target, type) or not callable(getattr(target, "step", None)):
        raise HarnessError(f"controller {name}: not a class with a step(sensed) method")
    return target


def version_of(name: str) -> str:
    """The plug-in's declared `version` (a string; "0" when it declares none)."""
    version = getattr(resolve(name), "version", "0")
    if not isinstance(version, str):
        raise HarnessError(f"controller {name}: version must be a string (got {version!r})")
    return version

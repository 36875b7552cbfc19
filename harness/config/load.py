"""Loading configs from YAML: world-file merging, `--set` overrides, one-line errors.

Every problem a user can cause surfaces as a `ConfigError` whose text is one line of the form
`FILE: FIELD: what is wrong (got VALUE)`; the CLI prints it after `harness: ` and exits 2.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any, Iterable, get_args

import yaml
from pydantic import TypeAdapter, ValidationError

from harness.config.schema import ExperimentConfig, WorldConfig
from harness.core.errors import ConfigError

WORLD_TYPES = tuple(cls.model_fields["type"].default for cls in get_args(get_args(WorldConfig)[0]))
"""The world kinds' `type` tags, read off the schema's union of world classes."""
_WORLD_ADAPTER: TypeAdapter = TypeAdapter(WorldConfig)

_BOUND_WORDS = {
    "greater_than": ">",
    "greater_than_equal": ">=",
    "less_than": "<",
    "less_than_equal": "<=",
}


def _short(value: Any) -> str:
    text = json.dumps(value, default=str) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def format_validation_error(err: ValidationError) -> str:
    """First error of a pydantic ValidationError as `a.b.c: message (got X)`."""
    first = err.errors(include_url=False)[0]
    loc = [str(p) for p in first["loc"]]
    # Discriminated unions put the tag into the path ('world', 'rock_pile', 'rocks'): drop it.
    if len(loc) >= 2 and loc[0] == "world" and loc[1] in WORLD_TYPES:
        loc = [loc[0]] + loc[2:]
    elif loc and loc[0] in WORLD_TYPES:
        loc = loc[1:]
    kind = first["type"]
    ctx = first.get("ctx", {}) or {}
    got = first.get("input")
    if kind in _BOUND_WORDS:
        bound = next(iter(ctx.values()))
        msg = f"must be {_BOUND_WORDS[kind]} {bound} (got {_short(got)})"
    elif kind == "extra_forbidden":
        msg = "unknown key"
    elif kind == "missing":
        msg = "required field is missing"
    elif kind == "value_error":
        text = str(ctx.get("error", first["msg"]))
        head, sep, tail = text.partition(": ")
        if sep and head.replace("_", "").replace(".", "").isalnum() and " " not in head:
            loc.append(head)
            text = tail
        msg = text
    elif kind == "union_tag_invalid":
        msg = f"unknown world type {_short(ctx.get('tag'))} (expected one of {', '.join(WORLD_TYPES)})"
        loc.append("type")
    elif kind == "union_tag_not_found":
        msg = f"needs a 'type' ({', '.join(WORLD_TYPES)}) or a 'file'"
    elif kind == "literal_error":
        msg = f"must be one of {ctx.get('expected')} (got {_short(got)})"
    elif kind in ("too_short", "too_long"):
        msg = first["msg"].replace("List", "list").replace("Input", "value") + f" (got {_short(got)})"
    else:
        msg = f"{first['msg'][0].lower()}{first['msg'][1:]} (got {_short(got)})"
    where = ".".join(loc) if loc else "(top level)"
    return f"{where}: {msg}"


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys (plain YAML keeps the last one silently)."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first on line {seen[key] + 1})", key_node.start_mark
            )
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml_mapping(path: Path) -> dict:
    """Read a YAML file that must hold a mapping; every failure is a one-line ConfigError."""
    if not path.exists():
        raise ConfigError(f"{path}: no such file")
    if path.is_dir():
        raise ConfigError(f"{path}: is a directory, not a YAML file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc.__class__.__name__}: {exc})") from exc
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: {line}invalid YAML: {problem}") from exc
    if data is None:
        raise ConfigError(f"{path}: empty file (expected a mapping of settings)")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of settings (got {type(data).__name__})")
    for key in data:
        if not isinstance(key, str):
            raise ConfigError(f"{path}: {key!r}: keys must be strings")
    return data


def parse_override(text: str) -> tuple[list[str], Any]:
    """`a.b.c=value` -> (['a', 'b', 'c'], value parsed as YAML)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {text}: expected KEY=VALUE, e.g. trial.duration_s=30")
    parts = key.strip().split(".")
    if any(not p for p in parts):
        raise ConfigError(f"--set {text}: empty component in key {key!r}")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {text}: value is not valid YAML") from exc
    return parts, value


def apply_overrides(data: dict, overrides: Iterable[str]) -> dict:
    data = copy.deepcopy(data)
    for text in overrides:
        parts, value = parse_override(text)
        node = data
        for i, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise ConfigError(f"--set {text}: {'.'.join(parts[: i + 1])} is not a section")
            node = child
        node[parts[-1]] = value
    return data


def _deep_merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def resolve_relative(name: str, config_path: Path | None) -> Path:
    """A file named in a config: relative to the working directory, else to the config's folder
    or that folder's parent (so `worlds/x.yaml` works from `configs/`)."""
    candidate = Path(name).expanduser()
    if candidate.is_absolute() or config_path is None:
        return candidate
    options = [Path.cwd() / candidate, config_path.parent / candidate, config_path.parent.parent / candidate]
    for option in options:
        if option.exists():
            return option
    return candidate


def load_world_file(path: Path) -> dict:
    """Read and validate a world YAML on its own, so its errors name the world file."""
    data = read_yaml_mapping(path)
    try:
        _WORLD_ADAPTER.validate_python(data)
    except ValidationError as exc:
        raise ConfigError(f"{path}: {format_validation_error(exc)}") from exc
    return data


def _merge_world(data: dict, source: Path | None) -> dict:
    world = data.get("world")
    if world is None:
        return data
    label = source if source is not None else "<config>"
    if not isinstance(world, dict):
        raise ConfigError(f"{label}: world: must be a mapping (got {_short(world)})")
    if "file" not in world:
        return data
    name = world["file"]
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{label}: world.file: must be a path to a world YAML (got {_short(name)})")
    world_path = resolve_relative(name, source)
    if not world_path.exists():
        raise ConfigError(f"{label}: world.file: no such file {name!r}")
    base = load_world_file(world_path)
    overrides = {k: v for k, v in world.items() if k != "file"}
    out = dict(data)
    out["world"] = _deep_merge(base, overrides)
    return out


def build_experiment(data: dict, source: Path | None = None, overrides: Iterable[str] = ()) -> ExperimentConfig:
    """Validate a raw mapping (from YAML) into an ExperimentConfig."""
    label = str(source) if source is not None else "<config>"
    data = apply_overrides(data, overrides)
    data = _merge_world(data, source)
    try:
        cfg = ExperimentConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{label}: {format_validation_error(exc)}") from exc
    if cfg.name is None and source is not None:
        cfg = cfg.model_copy(update={"name": _safe_name(source.stem)})
    return cfg


def _safe_name(stem: str) -> str:
    cleaned = "".join(c if c.isalnum() or c in "_.-" else "_" for c in stem)
    return cleaned or "experiment"


def is_world_mapping(data: dict) -> bool:
    return "type" in data and "controllers" not in data and "world" not in data


def load_experiment(path: str | Path, overrides: Iterable[str] = ()) -> ExperimentConfig:
    """Load an experiment YAML (or a world YAML, run as a default experiment in that world)."""
    path = Path(path)
    data = read_yaml_mapping(path)
    if is_world_mapping(data):
        load_world_file(path)
        data = {"world": {"file": str(path)}, "name": _safe_name(path.stem)}
    return build_experiment(data, path, overrides)


def dump_resolved(cfg: ExperimentConfig) -> str:
    """Every default filled in; loads back (without any other file) to the same config."""
    body = yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False, default_flow_style=None, width=100)
    return "# harness resolved config: every field explicit; `harness run` accepts this file as is.\n" + body


def canonical_hash(payload: Any) -> str:
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]

"""Loading configs from YAML: world-file merging, `--set` overrides, one-line errors.

Every problem a user can cause surfaces as a `ConfigError` whose text is one line of the form
`FILE: FIELD: what is wrong (got VALUE)`; the CLI prints it after `harness: ` and exits 2.
"""

from __future__ import annotations

import copy
import hashlib
import json
import re
from pathlib import Path
from typing import Any, Iterable, get_args

import yaml
from pydantic import BaseModel, TypeAdapter, ValidationError

from harness.config.schema import ExperimentConfig, WorldConfig
from harness.core.errors import ConfigError

_WORLD_CLASSES = {cls.model_fields["type"].default: cls for cls in get_args(get_args(WorldConfig)[0])}
WORLD_TYPES = tuple(_WORLD_CLASSES)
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
    elif kind in ("model_type", "dict_type", "model_attributes_type"):
        msg = f"expected a mapping of fields, got {_short(got)}"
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
    """SafeLoader that rejects duplicate keys (plain YAML keeps the last one silently) and reads
    floats as YAML 1.2 does: `1e9`, `1.0e9` and `2E-3` are numbers, where YAML 1.1 (PyYAML's
    default) wants a dot and a signed exponent and leaves `1e9` a string."""


_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
    |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
# Replace (on this class only) the YAML 1.1 float resolver by the one above.
_StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:float"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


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
        data = load_yaml_text(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: {line}invalid YAML: {problem}") from exc
    where = _self_reference(data)
    if where is not None:
        raise ConfigError(f"{path}: {where}: refers to itself (a YAML alias inside its own anchor)")
    if data is None:
        raise ConfigError(f"{path}: empty file (expected a mapping of settings)")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of settings (got {type(data).__name__})")
    for key in data:
        if not isinstance(key, str):
            raise ConfigError(f"{path}: {key!r}: keys must be strings")
    return data


def _self_reference(value: Any, trail: tuple = (), inside: frozenset = frozenset()) -> str | None:
    """The dotted path of the first list or mapping that contains itself (a YAML anchor used
    inside its own node, e.g. `a: &x [1, *x]`), or None. Such data has no end: validating,
    copying or printing it would fail deep inside."""
    if not isinstance(value, (dict, list)):
        return None
    if id(value) in inside:
        return ".".join(trail) or "(top level)"
    inside = inside | {id(value)}
    items = value.items() if isinstance(value, dict) else enumerate(value)
    for key, child in items:
        found = _self_reference(child, trail + (str(key),), inside)
        if found is not None:
            return found
    return None


def load_yaml_text(text: str):
    """YAML text -> data with the harness's reader (`_StrictLoader`: duplicate keys are
    errors, YAML 1.2 floats); raises yaml.YAMLError."""
    return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)


def parse_override(text: str) -> tuple[list[str], Any]:
    """`a.b.c=value` -> (['a', 'b', 'c'], value parsed as YAML)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {text}: expected KEY=VALUE, e.g. trial.duration_s=30")
    parts = key.strip().split(".")
    if any(not p for p in parts):
        raise ConfigError(f"--set {text}: empty component in key {key!r}")
    try:
        value = load_yaml_text(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {text}: value is not valid YAML") from exc
    if _self_reference(value) is not None:
        raise ConfigError(f"--set {text}: value refers to itself (a YAML alias inside its own anchor)")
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
    world_cls = _WORLD_CLASSES.get(data.get("type"))
    if world_cls is not None:
        for key in data:
            if key not in world_cls.model_fields and key in ExperimentConfig.model_fields:
                raise ConfigError(
                    f"{path}: {key}: an experiment setting in a world file (a world file holds only "
                    f"world fields; put {key} in an experiment config whose world.file names this file)"
                )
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
    """A world file has a top-level `type` (an experiment has none) and no `world` section."""
    return "type" in data and "world" not in data


def load_experiment(path: str | Path, overrides: Iterable[str] = ()) -> ExperimentConfig:
    """Load an experiment YAML (or a world YAML, run as a default experiment in that world)."""
    path = Path(path)
    data = read_yaml_mapping(path)
    if is_world_mapping(data):
        load_world_file(path)
        data = {"world": {"file": str(path)}, "name": _safe_name(path.stem)}
    return build_experiment(data, path, overrides)


def dump_resolved(cfg: ExperimentConfig) -> str:
    """Every default filled in, each field followed by its description (unit in brackets) as a
    comment; loads back (without any other file) to the same config."""
    head = "# harness resolved config: every field explicit; `harness run` accepts this file as is.\n"
    return head + "\n".join(_commented_lines(cfg, 0)) + "\n"


def _commented_lines(model: BaseModel, depth: int) -> list[str]:
    """`name: value  # description` for every field of model, sections nested by indentation."""
    data = model.model_dump(mode="json")
    pad = "  " * depth
    lines = []
    for name, field in type(model).model_fields.items():
        value = getattr(model, name)
        note = f"  # {field.description}" if field.description else ""
        if isinstance(value, BaseModel):
            lines.append(f"{pad}{name}:{note}")
            lines += _commented_lines(value, depth + 1)
            continue
        text = yaml.safe_dump(data[name], default_flow_style=True, width=10**6)
        text = text[: -len("...\n")] if text.endswith("\n...\n") else text  # a scalar's document end
        lines.append(f"{pad}{name}: {text.strip()}{note}")
    return lines


def canonical_hash(payload: Any) -> str:
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]

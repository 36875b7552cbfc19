"""Sweep files: one base experiment, fixed overrides, and a grid x zip of swept overrides.

    name: omega_gains                    # results/<name>/ (default: the sweep file's stem)
    base: ../configs/rock_pile.yaml      # relative to the sweep file's folder (or absolute)
    set: {trial.poses: 3, trial.repeats: 2, controllers: [NC, DS]}    # the same for every point
    grid:                                # cartesian product, first key varies slowest
      controller.lateral.temporal_frequency_rad_s: [0.5, 1.0, 2.0]
      controller.lateral.stiffness: [4.0, 6.0]
    zip:                                 # optional: keys that vary together, one row per index
      world.seed: [101, 202]
      world.rocks: [3150, 3150]

The design is grid x zip: every combination of the grid's values with every zip row (here
3 x 2 x 2 = 12 points). `base` is resolved against the folder of the sweep file only, never the
working directory, so a sweep means the same from wherever it is run.

Keys are the dotted keys of `harness run --set` and go through the same mechanism: a point's
config is `load_experiment(base, overrides)` with the `set` overrides first, then the point's
values, each written as `KEY=VALUE` with the value in YAML flow style. So a value replaces the
whole field (a mapping value replaces the whole section), exactly as `--set` does. Every point
is loaded and validated by `load_sweep`, before anything runs; each point's config is named
after the sweep.

Point ids are readable and stable: the swept values, keyed by the shortest unique tail of each
dotted key, plus a hash of the point's values,
`temporal_frequency_rad_s=0.5__stiffness=4__seed=101__rocks=3150__1f0c2a`. The hash covers
only the point's own {key: value} mapping (numbers as floats, so 1 and 1.0 agree), so adding a
value to a grid renumbers nothing.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from harness.config.load import format_validation_error, load_experiment, read_yaml_mapping
from harness.config.schema import ExperimentConfig
from harness.core.errors import ConfigError, HarnessError

SWEEP_KEYS = ("name", "base", "set", "grid", "zip")
ID_VALUE_CHARS = 20
"""A swept value's text in a point id is cut to this many characters (the hash keeps ids unique)."""
ID_TEXT_CHARS = 100
"""The readable part of a point id is cut to this many characters."""
ID_HASH_CHARS = 6
"""Hex digits of SHA-256 at the end of a point id."""
_UNSAFE = re.compile(r"[^A-Za-z0-9.-]+")


@dataclass(frozen=True)
class SweepPoint:
    """One point of the design: its id, its swept values (in the sweep's key order), its config."""

    point_id: str
    values: dict[str, Any]
    config: ExperimentConfig

    @property
    def trials(self) -> int:
        return trial_count(self.config)


@dataclass(frozen=True)
class Sweep:
    """A loaded, fully validated sweep file."""

    name: str
    """results/<name>/ and every point's config name"""
    path: Path
    """the sweep file"""
    base: Path
    """the base experiment YAML, resolved against the sweep file's folder"""
    fixed: dict[str, Any]
    """`set`: dotted key -> value, applied to every point before its swept values"""
    grid: dict[str, list]
    """dotted key -> values, crossed with each other"""
    zipped: dict[str, list]
    """dotted key -> values, varied together (equal lengths)"""
    keys: tuple[str, ...]
    """swept keys: the grid's in file order, then the zip's"""
    points: list[SweepPoint]
    """grid x zip, first grid key slowest, zip rows fastest"""

    @property
    def trials(self) -> int:
        return sum(point.trials for point in self.points)


def trial_count(cfg: ExperimentConfig) -> int:
    """Trials of one experiment: piles x poses x repeats x controllers."""
    return cfg.trial.piles * cfg.trial.poses * cfg.trial.repeats * len(cfg.controllers)


def override_text(key: str, value: Any) -> str:
    """`KEY=VALUE` as `harness run --set` takes it; the value in YAML flow style parses back equal
    (`1e-05` is written `1.0e-05`, the string `'yes'` stays quoted)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**9).rstrip("\n")
    if text.endswith("\n..."):
        text = text[: -len("\n...")]
    return f"{key}={text}"


# -------------------------------------------------------------------------------- point ids ---
def _canonical(value: Any) -> Any:
    """JSON-ready form of a value with every number a float, so 1 and 1.0 hash alike."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in value.items()}
    return str(value)


def _canonical_json(value: Any) -> str:
    return json.dumps(_canonical(value), sort_keys=True, separators=(",", ":"))


def values_hash(values: dict[str, Any]) -> str:
    """First `ID_HASH_CHARS` hex digits of SHA-256 of the canonical JSON of {key: value}."""
    return hashlib.sha256(_canonical_json(values).encode("utf-8")).hexdigest()[:ID_HASH_CHARS]


def _value_text(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "_".join(_value_text(v) for v in value)
    if isinstance(value, dict):
        return "_".join(f"{k}-{_value_text(v)}" for k, v in value.items())
    return str(value)


def _safe(text: str) -> str:
    """Letters, digits, '.', '-' and single '_' only ('__' separates the parts of an id)."""
    return _UNSAFE.sub("_", text)


def short_keys(keys: list[str]) -> dict[str, str]:
    """Each dotted key -> its shortest tail of components that no other key ends with."""
    out = {}
    for key in keys:
        parts = key.split(".")
        for n in range(1, len(parts) + 1):
            tail = ".".join(parts[-n:])
            if not any(other != key and (other == tail or other.endswith("." + tail)) for other in keys):
                break
        out[key] = tail
    return out


def point_id(values: dict[str, Any]) -> str:
    """Readable, filesystem-safe, stable id of one point: `tail=value__tail=value__hash`."""
    labels = short_keys(list(values))
    text = "__".join(f"{_safe(labels[k])}={_safe(_value_text(v))[:ID_VALUE_CHARS]}" for k, v in values.items())
    return f"{text[:ID_TEXT_CHARS].rstrip('_')}__{values_hash(values)}"


# ---------------------------------------------------------------------------------- loading ---
def _check_key(path: Path, section: str, key: Any) -> None:
    well_formed = isinstance(key, str) and key == key.strip() and "=" not in key
    if not well_formed or any(not part for part in key.split(".")):
        raise ConfigError(f"{path}: {section}: {key!r}: keys are dotted config fields, e.g. trial.poses")
    if key == "name":
        raise ConfigError(f"{path}: {section}.name: the points are named by the sweep's top-level name")


def _mapping(path: Path, data: dict, section: str) -> dict:
    value = data.get(section)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f"{path}: {section}: must be a mapping of dotted keys (got {type(value).__name__})")
    for key in value:
        _check_key(path, section, key)
    return value


def _value_lists(path: Path, section: str, mapping: dict) -> dict[str, list]:
    for key, values in mapping.items():
        if not isinstance(values, list):
            raise ConfigError(f"{path}: {section}.{key}: must be a list of values (got {_value_text(values)!r})")
        if not values:
            raise ConfigError(f"{path}: {section}.{key}: empty list")
    return mapping


def _check_distinct(path: Path, section: str, rows: list, what: str) -> None:
    seen: dict[str, int] = {}
    for i, row in enumerate(rows):
        text = _canonical_json(row)
        if text in seen:
            raise ConfigError(f"{path}: {section}: {what} {seen[text]} and {i} are the same ({_value_text(row)})")
        seen[text] = i


def _check_overlaps(path: Path, sections: dict[str, dict]) -> None:
    """No key twice, and no key inside another (a section value would replace the other's)."""
    owners = [(key, section) for section, mapping in sections.items() for key in mapping]
    for (a, section_a), (b, section_b) in itertools.combinations(owners, 2):
        if a == b:
            raise ConfigError(f"{path}: {a}: in both {section_a} and {section_b}")
        for (inner, inner_section), (outer, outer_section) in (
            ((a, section_a), (b, section_b)),
            ((b, section_b), (a, section_a)),
        ):
            if inner.startswith(outer + "."):
                raise ConfigError(f"{path}: {inner_section}.{inner}: overlaps {outer_section}.{outer}")


def _resolve_base(path: Path, data: dict) -> Path:
    name = data.get("base")
    if name is None:
        raise ConfigError(f"{path}: base: required field is missing (the experiment YAML to vary)")
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{path}: base: must be a path to an experiment YAML (got {_value_text(name)!r})")
    base = Path(name).expanduser()
    if not base.is_absolute():
        base = path.parent / base
    if not base.is_file():
        raise ConfigError(f"{path}: base: no such file {name!r} (relative to the sweep file's folder {path.parent})")
    return base


def _sweep_name(path: Path, data: dict) -> str:
    name = data.get("name")
    if name is None:
        return _safe(path.stem).strip("_.-") or "sweep"
    try:
        ExperimentConfig.model_validate({"name": name})
    except ValueError as exc:  # pydantic's ValidationError is a ValueError
        raise ConfigError(f"{path}: {format_validation_error(exc)}") from exc
    return name


def _load_point(base: Path, overrides: list[str]) -> ExperimentConfig:
    """load_experiment, with the base file's name and `--set ` taken off its error text."""
    try:
        return load_experiment(base, overrides)
    except HarnessError as exc:
        text = str(exc)
        for prefix in (f"{base}: ", "--set "):
            text = text[len(prefix):] if text.startswith(prefix) else text
        raise ConfigError(text) from exc


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and load every point's config; any problem is a one-line ConfigError
    `FILE: WHERE: problem`, raised before anything runs."""
    path = Path(path)
    data = read_yaml_mapping(path)
    unknown = [key for key in data if key not in SWEEP_KEYS]
    if unknown:
        raise ConfigError(f"{path}: {unknown[0]}: unknown key (expected {', '.join(SWEEP_KEYS)})")
    name = _sweep_name(path, data)
    fixed = _mapping(path, data, "set")
    grid = _value_lists(path, "grid", _mapping(path, data, "grid"))
    zipped = _value_lists(path, "zip", _mapping(path, data, "zip"))
    if not grid and not zipped:
        raise ConfigError(f"{path}: grid: nothing is swept (give a grid or a zip)")
    lengths = {key: len(values) for key, values in zipped.items()}
    if len(set(lengths.values())) > 1:
        shown = ", ".join(f"{key} has {n}" for key, n in lengths.items())
        raise ConfigError(f"{path}: zip: lists differ in length ({shown})")
    for key, values in grid.items():
        _check_distinct(path, f"grid.{key}", values, "values")
    zip_rows = [dict(zip(zipped, row)) for row in zip(*zipped.values())]
    _check_distinct(path, "zip", zip_rows, "rows")
    _check_overlaps(path, {"set": fixed, "grid": grid, "zip": zipped})
    base = _resolve_base(path, data)

    try:
        load_experiment(base)
    except HarnessError as exc:
        raise ConfigError(f"{path}: base: {exc}") from exc
    fixed_overrides = [override_text(key, value) for key, value in fixed.items()]
    try:
        _load_point(base, fixed_overrides)
    except ConfigError as exc:
        raise ConfigError(f"{path}: set: {exc}") from exc

    keys = tuple(grid) + tuple(zipped)
    points: list[SweepPoint] = []
    ids: dict[str, dict] = {}
    for grid_values in itertools.product(*grid.values()):
        for zip_row in zip_rows or [{}]:
            values = copy.deepcopy({**dict(zip(grid, grid_values)), **zip_row})
            swept = [override_text(key, value) for key, value in values.items()]
            try:
                cfg = _load_point(base, fixed_overrides + swept)
            except ConfigError as exc:
                raise ConfigError(f"{path}: grid point {', '.join(swept)}: {exc}") from exc
            pid = point_id(values)
            if pid in ids:
                raise ConfigError(f"{path}: grid points {ids[pid]} and {values} get the same id {pid}")
            ids[pid] = values
            points.append(SweepPoint(pid, values, cfg.model_copy(update={"name": name})))
    return Sweep(name, path, base, dict(fixed), dict(grid), dict(zipped), keys, points)


def describe(sweep: Sweep) -> str:
    """What `--dry-run` prints: the design, every point with its trial count, and the total."""
    lines = [
        f"sweep {sweep.name}: {len(sweep.points)} points, {sweep.trials} trials",
        f"  file: {sweep.path}",
        f"  base: {sweep.base}",
    ]
    if sweep.fixed:
        lines.append("  set:  " + ", ".join(override_text(k, v) for k, v in sweep.fixed.items()))
    if sweep.grid:
        lines.append("  grid: " + " x ".join(f"{k} ({len(v)})" for k, v in sweep.grid.items()))
    if sweep.zipped:
        rows = len(next(iter(sweep.zipped.values())))
        lines.append(f"  zip:  {', '.join(sweep.zipped)} ({rows} rows)")
    width = max(len(p.point_id) for p in sweep.points)
    piles = any(p.config.trial.piles > 1 for p in sweep.points)
    lines.append(f"  {'point':<{width}}  trials ({'piles x ' if piles else ''}poses x repeats x controllers)")
    for p in sweep.points:
        trial = p.config.trial
        lines.append(
            f"  {p.point_id:<{width}}  {p.trials} ({f'{trial.piles} x ' if piles else ''}{trial.poses} x {trial.repeats} x {len(p.config.controllers)})"
        )
    return "\n".join(lines) + "\n"

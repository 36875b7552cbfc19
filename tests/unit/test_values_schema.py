"""Schema bounds probed just inside and just outside, found by introspection, and the validators.

Every `ge/gt/le/lt/min_length/max_length` constraint declared on a config class is read from the
pydantic field metadata; the value on the bound (or the next float past it) must validate, the
next one on the other side must fail with that bound's error. Cross-field rules (model
validators) are checked with explicit cases.
"""

from __future__ import annotations

import inspect
import math
import typing

import pytest
from pydantic import BaseModel, ValidationError

from harness.config import schema

MODELS = [
    cls
    for _, cls in inspect.getmembers(schema, inspect.isclass)
    if issubclass(cls, BaseModel) and cls.__module__ == schema.__name__ and cls is not schema.Strict
]
ERROR_TYPES = {
    "ge": "greater_than_equal",
    "gt": "greater_than",
    "le": "less_than_equal",
    "lt": "less_than",
    "min_length": "too_short",
    "max_length": "too_long",
}
TINY = 5e-324  # the smallest positive float

# Values the model validators need next to a probe of one bound: {(model, field, bound): fields}
COMPANIONS = {
    ("CalibrationConfig", "duration_s", "gt"): {"transient_s": 0.0},  # transient < duration
    ("TrialConfig", "physics_rate_hz", "le"): {"control_rate_hz": 1000.0},  # rates divide
    ("TrialConfig", "control_rate_hz", "le"): {"physics_rate_hz": 2000.0},
    ("PegArrayWorld", "diameter_m", "le"): {"min_spacing_m": 1.5},  # spacing > diameter
    ("PegArrayWorld", "min_spacing_m", "gt"): {"diameter_m": TINY},
    ("PegArrayWorld", "lattice_spacing_m", "gt"): {"layout": "hexagonal", "diameter_m": TINY},  # pitch > diameter
}
for _world in ("WorldBase", "FlatWorld", "PegArrayWorld", "RockPileWorld"):  # start inside the world
    COMPANIONS[(_world, "extent_m", "gt")] = {"start_region": {"center_m": [0.0, 0.0], "size_m": [0.0, 0.0]}}
# Where no value right on the bound can pass the model validator, the nearest that can:
INSIDE = {
    ("TrialConfig", "control_rate_hz", "gt"): 240.0 / 2**20,  # must divide physics_rate_hz
    ("PegArrayWorld", "min_spacing_m", "gt"): 2 * TINY,  # must exceed diameter_m
    ("PegArrayWorld", "lattice_spacing_m", "gt"): 2 * TINY,
}
LIST_ELEMENTS = {("PlaneConfig", "absition_thresholds_rad_s"): [-1.0, 1.0]}


def _scalar_type(annotation):
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if typing.get_origin(annotation) is typing.Union and len(args) == 1:
        return _scalar_type(args[0])
    return typing.get_origin(annotation) or annotation


def _bounds():
    for model in MODELS:
        for name, field in model.model_fields.items():
            for meta in field.metadata:
                for bound in ERROR_TYPES:
                    if getattr(meta, bound, None) is not None:
                        yield pytest.param(model, name, field, bound, getattr(meta, bound), id=f"{model.__name__}.{name}.{bound}")


def _list(model, name, field, length):
    elements = LIST_ELEMENTS.get((model.__name__, name)) or LIST_ELEMENTS.get(("PlaneConfig", name)) or field.default
    return [elements[i % len(elements)] for i in range(length)]


def _probes(model, name, field, bound, value):
    """(inside, outside) values of the field for this bound."""
    kind = _scalar_type(field.annotation)
    if bound in ("min_length", "max_length"):
        inside, outside = value, value - 1 if bound == "min_length" else value + 1
        return _list(model, name, field, inside), _list(model, name, field, outside)
    if kind is int:
        step = {"ge": (0, -1), "gt": (1, 0), "le": (0, 1), "lt": (-1, 0)}[bound]
        return value + step[0], value + step[1]
    assert kind is float, (model, name, kind)
    up, down = math.nextafter(value, math.inf), math.nextafter(value, -math.inf)
    return {"ge": (value, down), "gt": (up, value), "le": (value, up), "lt": (down, value)}[bound]


BOUNDS = list(_bounds())


def test_the_introspection_finds_the_bounds():
    ids = {p.id for p in BOUNDS}
    assert len(ids) > 100
    for expected in ("SnakeConfig.modules.ge", "TrialConfig.repeats.ge", "SnakeConfig.module_mass_kg.gt", "ExperimentConfig.controllers.min_length", "CameraConfig.fov_deg.lt", "RockPileWorld.irregularity.lt"):
        assert expected in ids


@pytest.mark.parametrize("model, name, field, bound, value", BOUNDS)
def test_bound_just_inside_passes_and_just_outside_fails(model, name, field, bound, value):
    key = (model.__name__, name, bound)
    inside, outside = _probes(model, name, field, bound, value)
    inside = INSIDE.get(key, inside)
    companions = COMPANIONS.get(key, {})
    accepted = model.model_validate({**companions, name: inside})
    assert getattr(accepted, name) == inside
    with pytest.raises(ValidationError) as info:
        model.model_validate({**companions, name: outside})
    first = info.value.errors()[0]
    assert first["type"] == ERROR_TYPES[bound] and first["loc"][-1] == name, first


def test_key_bounds_by_value():
    # the ones a published number depends on, spelled out
    for model, data in (
        (schema.TrialConfig, {"repeats": 0}),
        (schema.TrialConfig, {"poses": 0}),
        (schema.SnakeConfig, {"module_mass_kg": 0.0}),
        (schema.SnakeConfig, {"modules": 1}),
        (schema.PlaneConfig, {"mass": 0.0}),
        (schema.PlaneConfig, {"damping": -1e-9}),
        (schema.PlaneConfig, {"stiffness": -1e-9}),
        (schema.PlaneConfig, {"windows": 0}),
        (schema.RockPileWorld, {"irregularity": 1.0}),
    ):
        with pytest.raises(ValidationError):
            model.model_validate(data)
    assert schema.TrialConfig(repeats=1).repeats == 1
    assert schema.PlaneConfig(mass=1e-9, damping=0.0, stiffness=0.0).mass == 1e-9


# ------------------------------------------------------------------------ model validators ---
def _fails(model, data, message):
    with pytest.raises(ValidationError, match=message):
        model.model_validate(data)


@pytest.mark.parametrize("thresholds", [[-0.1, 0.1], [-5.0, 1e-9], [-1e-9, 3.0]])
def test_ds_thresholds_of_the_right_signs_pass(thresholds):
    assert schema.PlaneConfig(absition_thresholds_rad_s=thresholds).thresholds() == tuple(thresholds)


@pytest.mark.parametrize("thresholds", [[0.0, 1.0], [-1.0, 0.0], [1.0, -1.0], [0.5, 1.0], [-1.0, -0.5], [0.0, 0.0]])
def test_ds_thresholds_of_wrong_signs_fail(thresholds):
    _fails(schema.PlaneConfig, {"absition_thresholds_rad_s": thresholds}, "need lower < 0 < upper")
    _fails(schema.DorsalPlaneConfig, {"absition_thresholds_rad_s": thresholds}, "need lower < 0 < upper")


def test_default_thresholds_are_twice_the_nominal_amplitude():
    assert schema.PlaneConfig(nominal_amplitude_rad=0.3).thresholds() == (-0.6, 0.6)
    assert schema.DorsalPlaneConfig().thresholds() == (-0.4, 0.4)
    assert schema.DorsalPlaneConfig(absition_thresholds_rad_s=None, nominal_amplitude_rad=0.1).thresholds() == (-0.2, 0.2)


def test_calibration_transient_shorter_than_duration():
    assert schema.CalibrationConfig(duration_s=6.5, transient_s=6.0).transient_s == 6.0
    _fails(schema.CalibrationConfig, {"duration_s": 6.0, "transient_s": 6.0}, "transient_s: must be < duration_s")
    _fails(schema.CalibrationConfig, {"duration_s": 5.0}, "transient_s: must be < duration_s")


@pytest.mark.parametrize("physics, control, substeps", [(240.0, 60.0, 4), (240.0, 48.0, 5), (60.0, 60.0, 1), (1000.0, 125.0, 8)])
def test_rates_that_divide(physics, control, substeps):
    assert schema.TrialConfig(physics_rate_hz=physics, control_rate_hz=control).substeps == substeps


@pytest.mark.parametrize("physics, control", [(240.0, 70.0), (240.0, 100.0), (60.0, 120.0), (240.0, 241.0)])
def test_rates_that_do_not_divide(physics, control):
    _fails(schema.TrialConfig, {"physics_rate_hz": physics, "control_rate_hz": control}, "control_rate_hz: must divide physics_rate_hz")


def test_start_region_size():
    assert schema.StartRegion(size_m=[0.0, 0.0]).size_m == [0.0, 0.0]
    _fails(schema.StartRegion, {"size_m": [-0.1, 1.0]}, "size_m: must be >= 0")
    _fails(schema.StartRegion, {"size_m": [1.0, -0.1]}, "size_m: must be >= 0")


def test_peg_array_region_and_spacing():
    assert schema.PegArrayWorld(diameter_m=0.05, min_spacing_m=0.050001).min_spacing_m == 0.050001
    _fails(schema.PegArrayWorld, {"diameter_m": 0.05, "min_spacing_m": 0.05}, "min_spacing_m: must exceed diameter_m")
    _fails(schema.PegArrayWorld, {"region_m": [0.0, 1.0]}, "region_m: must be > 0")
    _fails(schema.PegArrayWorld, {"region_m": [1.0, -1.0]}, "region_m: must be > 0")


def test_rock_pile_ranges():
    assert schema.RockPileWorld(radius_m=[0.05, 0.05], squash=[1.0, 1.0]).radius_m == [0.05, 0.05]
    _fails(schema.RockPileWorld, {"region_m": [2.0, 0.0]}, "region_m: must be > 0")
    _fails(schema.RockPileWorld, {"radius_m": [0.0, 0.1]}, "radius_m: need 0 < min <= max")
    _fails(schema.RockPileWorld, {"radius_m": [0.1, 0.05]}, "radius_m: need 0 < min <= max")
    _fails(schema.RockPileWorld, {"squash": [0.0, 0.5]}, "squash: need 0 < min <= max <= 1")
    _fails(schema.RockPileWorld, {"squash": [0.6, 0.5]}, "squash: need 0 < min <= max <= 1")
    _fails(schema.RockPileWorld, {"squash": [0.5, 1.01]}, "squash: need 0 < min <= max <= 1")


def test_experiment_controllers_and_ds_thresholds():
    _fails(schema.ExperimentConfig, {"controllers": ["NC", "DS", "NC"]}, "controllers: duplicate names")
    # DS with A0 = 0 needs explicit thresholds (+-2 A0 would collapse to 0), in either plane
    collapse = {"controllers": ["DS"], "controller": {"dorsal": {"absition_thresholds_rad_s": None}}}
    _fails(schema.ExperimentConfig, collapse, "controller.dorsal.absition_thresholds_rad_s: must be given")
    lateral = {"controllers": ["DS"], "controller": {"lateral": {"nominal_amplitude_rad": 0.0}}}
    _fails(schema.ExperimentConfig, lateral, "controller.lateral.absition_thresholds_rad_s: must be given")
    # fine without DS, with the plane disabled, with a non-zero A0, or with thresholds given
    schema.ExperimentConfig.model_validate({**collapse, "controllers": ["NC", "PDC"]})
    schema.ExperimentConfig.model_validate({"controllers": ["DS"], "controller": {"dorsal": {"absition_thresholds_rad_s": None, "enabled": False}}})
    schema.ExperimentConfig.model_validate({"controllers": ["DS"], "controller": {"dorsal": {"absition_thresholds_rad_s": None, "nominal_amplitude_rad": 0.1}}})
    schema.ExperimentConfig.model_validate({**lateral, "controller": {"lateral": {"nominal_amplitude_rad": 0.0, "absition_thresholds_rad_s": [-0.5, 0.5]}}})


def test_experiment_name_pattern():
    assert schema.ExperimentConfig(name="run_1.v-2").name == "run_1.v-2"
    for bad in ("a b", "a/b", ""):
        with pytest.raises(ValidationError):
            schema.ExperimentConfig(name=bad)


def test_body_length_and_mass_include_the_end_pieces():
    snake = schema.SnakeConfig(modules=3, module_length_m=0.1, end_cap_length_m=0.07, module_mass_kg=0.2, end_cap_mass_kg=0.03)
    assert snake.length_m == pytest.approx(0.44, rel=1e-12)
    assert snake.mass_kg == pytest.approx(0.66, rel=1e-12)
    assert schema.SnakeConfig().length_m == pytest.approx(16 * 0.0639 + 2 * 0.0738, rel=1e-12)

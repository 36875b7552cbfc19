"""Finding plug-in controllers by name (harness/core/plugins.py) and what the config and the plan
make of them, and the plan's check of the engine's package (the MuJoCo versions the model runs
on), simulator-free."""

from __future__ import annotations

import importlib.metadata
import importlib.util

import pytest

from harness.config.schema import ExperimentConfig
from harness.control.plugins import PaperController, Robot, Sensed, controller_class, robot_of
from harness.core import plugins
from harness.core.errors import HarnessError
from harness.experiment.plan import TrialSpec, check_plugins, config_hash, trial_id
from harness.sim import mujoco_versions

GOOD = '''
import numpy as np

class Still:
    version = "2"
    def __init__(self, config, robot):
        self.n = robot.n_joints
    def step(self, sensed):
        return np.zeros(self.n)

class NoStep:
    pass

class BadVersion:
    version = 3
    def step(self, sensed):
        return None

def function():
    pass
'''


@pytest.fixture()
def lab(tmp_path, monkeypatch):
    (tmp_path / "mylab_ctrl.py").write_text(GOOD)
    (tmp_path / "broken_ctrl.py").write_text("raise RuntimeError('boom at import')\n")
    monkeypatch.chdir(tmp_path)
    import sys

    for name in ("mylab_ctrl", "broken_ctrl"):  # each test imports its own copy
        monkeypatch.delitem(sys.modules, name, raising=False)
    return tmp_path


def test_a_dotted_path_from_the_current_directory(lab):
    cls = plugins.resolve("mylab_ctrl:Still")
    assert cls.__name__ == "Still" and plugins.version_of("mylab_ctrl:Still") == "2"
    assert controller_class("mylab_ctrl:Still") is cls and controller_class("DS") is PaperController


@pytest.mark.parametrize(
    "name, message",
    [
        ("nowhere_ctrl:Still", "cannot load it (ModuleNotFoundError"),
        ("mylab_ctrl:Missing", "cannot load it (AttributeError"),
        ("mylab_ctrl:NoStep", "not a class with a step(sensed) method"),
        ("mylab_ctrl:function", "not a class with a step(sensed) method"),
        ("broken_ctrl:Still", "cannot load it (RuntimeError: boom at import)"),
        ("no_such_entry_point", "no such plug-in"),
    ],
)
def test_what_cannot_be_loaded_is_one_line(lab, name, message):
    with pytest.raises(HarnessError, match=message.replace("(", r"\(").replace(")", r"\)")):
        plugins.resolve(name)


def test_a_version_is_a_string(lab):
    with pytest.raises(HarnessError, match="version must be a string"):
        plugins.version_of("mylab_ctrl:BadVersion")


def test_the_config_names_plugins_and_the_plan_loads_them(lab):
    cfg = ExperimentConfig.model_validate({"controllers": ["NC", "mylab_ctrl:Still"]})
    assert cfg.for_controller("mylab_ctrl:Still") == (cfg, "mylab_ctrl:Still") and cfg.plugins == ["mylab_ctrl:Still"]
    check_plugins(cfg)
    # a config naming a module that is not here loads (its tables and report need no module) ...
    missing = ExperimentConfig.model_validate({"controllers": ["NC", "nowhere_ctrl:X"]})
    # ... and planning its trials says which one cannot be loaded
    with pytest.raises(HarnessError, match=r"^x.yaml: controllers: controller nowhere_ctrl:X: cannot load it \(ModuleNotFoundError"):
        check_plugins(missing, "x.yaml: ")
    with pytest.raises(ValueError, match="not a plug-in"):
        ExperimentConfig.model_validate({"controllers": ["NC", "Wiggle"]})


def test_a_plugin_trial_hashes_its_name_and_version(lab, tmp_path):
    cfg = ExperimentConfig.model_validate({"controllers": ["NC", "mylab_ctrl:Still"]})
    spec = TrialSpec(trial_id("mylab_ctrl:Still", 0, 0), "mylab_ctrl:Still", 0, 0, False)
    assert spec.trial_id == "mylab_ctrl_Still_p00_r00"
    before = config_hash(cfg, spec)
    assert before != config_hash(cfg, TrialSpec("NC_p00_r00", "NC", 0, 0, False))
    (tmp_path / "mylab_ctrl.py").write_text(GOOD.replace('version = "2"', 'version = "3"'))
    import importlib
    import sys

    importlib.reload(sys.modules["mylab_ctrl"])
    assert config_hash(cfg, spec) != before
    # the paper's controllers keep their hashes beside a plug-in
    assert config_hash(cfg, TrialSpec("NC_p00_r00", "NC", 0, 0, False)) == config_hash(ExperimentConfig(), TrialSpec("NC_p00_r00", "NC", 0, 0, False))


def test_the_paper_controller_through_the_protocol_is_the_law():
    cfg = ExperimentConfig()
    robot = robot_of(cfg.snake, 1 / 60)
    assert isinstance(robot, Robot) and robot.n_joints == 16 and robot.lateral_joints == tuple(range(0, 16, 2))
    ds = PaperController(cfg, robot, "DS")
    import numpy as np

    from harness.control.build import controller_params
    from harness.control.law import Law

    law = Law.of(controller_params(cfg.snake, cfg.controller, "DS", 1 / 60))
    state = law.init()
    tau = np.linspace(-1, 1, 16)
    for k in range(5):
        state, expected = law.step(state, tau)
        assert np.array_equal(ds.step(Sensed(np.zeros(16), tau, k / 60)), expected)


def test_workers_get_the_parents_search_path(monkeypatch, tmp_path):
    monkeypatch.setenv("PYTHONPATH", f"{tmp_path / 'a'}:{tmp_path / 'b'}")
    monkeypatch.chdir(tmp_path)
    assert plugins.search_path() == [str(tmp_path), str(tmp_path / "a"), str(tmp_path / "b")]
    import sys

    monkeypatch.setattr(sys, "path", ["x"])
    plugins.use_search_path(plugins.search_path())
    assert sys.path == [str(tmp_path), str(tmp_path / "a"), str(tmp_path / "b"), "x"]


def test_an_entry_point_names_a_plugin(lab, monkeypatch):
    info = lab / "mylab-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mylab\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[harness.controllers]\nstill = mylab_ctrl:Still\n")
    import sys

    monkeypatch.syspath_prepend(str(lab))
    assert plugins.is_plugin_name("still") and not plugins.is_plugin_name("wobble")
    assert plugins.resolve("still").__name__ == "Still" and plugins.version_of("still") == "2"
    cfg = ExperimentConfig.model_validate({"controllers": ["NC", "still"]})
    assert config_hash(cfg, TrialSpec("still_p00_r00", "still", 0, 0, False)) != config_hash(cfg, TrialSpec("NC_p00_r00", "NC", 0, 0, False))
    assert "mylab_ctrl" in sys.modules


@pytest.mark.parametrize("version", ["3.3.7", "3.4.0", "3.5.0", "4.2.0"])
def test_the_mujoco_versions_the_model_was_measured_on_are_accepted(version):
    assert mujoco_versions.unsupported_mujoco(version) is None


@pytest.mark.parametrize(
    "version, why",
    [
        ("5.0.0", "not tried with this model"),
        ("3.3.6", "older than the version"),
        ("x.y", "not a version this model knows"),
    ],
)
def test_other_mujoco_versions_are_refused_with_the_reason(version, why):
    assert why in mujoco_versions.unsupported_mujoco(version)


def test_a_mujoco_config_on_an_unsupported_mujoco_fails_its_plan_in_one_line(monkeypatch):
    cfg = ExperimentConfig.model_validate({"engine": "mujoco"})
    check_plugins(cfg)  # the installed version (the test extra's) runs
    monkeypatch.setattr(importlib.metadata, "version", lambda name: "5.1.0")
    with pytest.raises(HarnessError, match=r"^cfg.yaml: engine: mujoco 5.1.0 is not supported \(not tried with this model\): pip install 'mujoco>=4.2,<4.3'$"):
        check_plugins(cfg, "cfg.yaml: ")


def test_a_mujoco_config_without_mujoco_installed_fails_its_plan_in_one_line(monkeypatch):
    cfg = ExperimentConfig.model_validate({"engine": "mujoco"})
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mujoco" else real(name, *a))
    with pytest.raises(HarnessError) as err:
        check_plugins(cfg)
    assert str(err.value) == "engine: mujoco needs the MuJoCo package, which is not installed: pip install -e '.[mujoco]'"

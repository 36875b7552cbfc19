"""Fixtures shared by the test modules: PyBullet clients, one cache, short configs, a small pile.

Unit tests (tests/unit) use none of the simulator fixtures; integration tests are marked `sim`
(and `slow` when they simulate tens of seconds).
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from harness.config.load import load_experiment

ROOT = Path(__file__).resolve().parents[1]
PHYSICS_HZ = 240.0


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory) -> Path:
    """One world/calibration cache for the session: $HARNESS_CACHE_DIR when set (CI sets a fresh
    one), else a temporary folder."""
    explicit = os.environ.get("HARNESS_CACHE_DIR")
    return Path(explicit).expanduser() if explicit else tmp_path_factory.mktemp("harness_cache")


@pytest.fixture
def clients():
    """Factory of fresh clients with the harness's physics settings (`new_client`, 240 Hz);
    `make(gravity=False)` turns gravity off. All are disconnected at teardown."""
    from harness.core.bullet import new_client

    made = []

    def make(gravity: bool = True):
        client = new_client(PHYSICS_HZ)
        if not gravity:
            client.setGravity(0.0, 0.0, 0.0)
        made.append(client)
        return client

    yield make
    for client in made:
        client.disconnect()


@pytest.fixture
def bare_client():
    """A plain DIRECT client with gravity and a 240 Hz step, PyBullet's other defaults."""
    from harness.core.bullet import bullet_client, pybullet

    sim = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    sim.setGravity(0, 0, -9.81)
    sim.setTimeStep(1.0 / PHYSICS_HZ)
    yield sim
    sim.disconnect()


@pytest.fixture
def short_config():
    """Factory: a config of the repo by name ("flat", "rock_pile", ...) with `--set` overrides."""

    def make(name: str, overrides=()):
        return load_experiment(ROOT / "configs" / f"{name}.yaml", list(overrides))

    return make


@pytest.fixture(scope="session")
def pile_setup(cache_dir):
    """The default rock pile experiment on a 3.5 m cut of its pile at the same rock density
    (350 rocks; the full 3150-rock pile takes minutes to settle), the session cache and the
    calibrated friction offsets (lateral, dorsal) [rad]."""
    from harness.sim.calibration import friction_offsets

    full = load_experiment(ROOT / "configs" / "rock_pile.yaml")
    rocks = round(full.world.rocks * 3.5**2 / (full.world.region_m[0] * full.world.region_m[1]))
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", [f"world.rocks={rocks}", "world.region_m=[3.5, 3.5]"])
    offsets = friction_offsets(cfg, cache_dir)
    return cfg, cache_dir, (offsets["lateral"], offsets["dorsal"])


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def default_sigint():
    """`preexec_fn` of a child that a test interrupts: SIGINT back to its default before exec. A
    shell starts background jobs with SIGINT ignored, children inherit that, and Python then
    leaves Ctrl-C ignored, so a test run from a background job would never see its interrupt."""
    return _default_sigint

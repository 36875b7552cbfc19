"""The Gymnasium environment: Gymnasium's own checker passes, and the env stepped with the NC
law as a policy follows a harness NC trial to the bit, and logs what the trial logs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from harness.config.load import load_experiment  # noqa: E402
from harness.core.seeds import trial_seeds  # noqa: E402
from harness.gym import LawPolicy, SnakeEnv, WindowAmplitudes  # noqa: E402
from harness.sim.calibration import friction_offsets  # noqa: E402
from harness.sim.trial import run_trial  # noqa: E402

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
SET = ["trial.duration_s=2", "trial.settle_s=0.3", "controller.calibration.duration_s=4.0", "controller.calibration.transient_s=1.0"]


def test_check_env_passes(cache_dir):
    from gymnasium.utils.env_checker import check_env

    env = SnakeEnv(ROOT / "configs" / "flat.yaml", SET, controller_state="DS", cache_dir=cache_dir)
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


def test_registered_names_make_environments(cache_dir):
    import harness.gym  # noqa: F401 - registers

    for name in ("harness/SnakeRockPile-v0", "harness/SnakePegs-v0", "harness/SnakeFlat-v0", "harness/Snake-v0"):
        assert name in gymnasium.registry
    env = gymnasium.make("harness/Snake-v0", config=str(ROOT / "worlds" / "peg_array.yaml"), overrides=SET, cache_dir=cache_dir)
    obs, info = env.reset(seed=3)
    assert obs["q"].shape == (16,) and info["pose"] == 0
    env.close()


@pytest.mark.parametrize("world", ["flat", "peg_array"])
def test_the_nc_law_as_a_policy_follows_the_harness_trial(world, cache_dir):
    cfg = load_experiment(ROOT / "configs" / f"{world}.yaml", SET)
    offsets = friction_offsets(cfg, cache_dir)
    trial = run_trial(cfg, "NC", 1, trial_seeds(cfg.seed, cfg.world.seed, 1, 2), (offsets["lateral"], offsets["dorsal"]), cache_dir)
    env = SnakeEnv(cfg, cache_dir=cache_dir)
    policy = LawPolicy(env, "NC")
    obs, info = env.reset(seed=cfg.seed, options={"pose": 1, "repeat": 2})
    path, total, done = [env._centroid.copy()], 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        path.append(info["centroid"])
        total += reward
        done = terminated or truncated
    env.close()
    path = np.array(path)
    assert trial.status == "ok" and not terminated and len(path) == len(trial.timeseries.centroid)
    np.testing.assert_array_equal(path, trial.timeseries.centroid)
    assert total == pytest.approx(trial.metrics["displacement_bl"], abs=1e-9)
    log, ts = env.log, trial.timeseries  # the episode's log is the trial's, to the bit
    assert len(log) == len(ts.t)
    for field, series in (("t", ts.t), ("centroid", ts.centroid), ("q", ts.q), ("tau_ext", ts.tau_ext), ("setpoint", ts.setpoint)):
        np.testing.assert_array_equal(log[field], series, err_msg=field)


def test_window_amplitudes_drive_the_wave(cache_dir):
    env = WindowAmplitudes(SnakeEnv(ROOT / "configs" / "flat.yaml", SET, cache_dir=cache_dir), "NC")
    env.reset(seed=1)
    still = env.action_space.low  # zero amplitude everywhere: the body stays straight
    for _ in range(30):
        obs, *_ = env.step(still)
    assert np.max(np.abs(obs["q"])) < 0.05
    env.reset(seed=1)
    wave = np.full(env.action_space.shape, 0.6)
    for _ in range(60):
        obs, *_ = env.step(wave)
    assert np.max(np.abs(obs["q"])) > 0.3
    env.close()

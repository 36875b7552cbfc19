"""Value tests of the seeds: exact spawn keys, the derived world seed, and first draws pinned.

A trial's seeds must be recomputable from its record, and the four controllers must face the
same pose, jitter and noise for the same (pose, repeat): the controller is in no key.
"""

from __future__ import annotations

import json

import numpy as np

from harness.core.seeds import POSE_KEY, REPEAT_KEY, WORLD_KEY, TrialSeeds, derived_world_seed, trial_seeds, world_seed
from harness.config.schema import ExperimentConfig
from harness.experiment.batch import execute_trial
from harness.experiment.plan import config_hash, plan_trials


def test_spawn_keys_are_exact():
    assert (WORLD_KEY, POSE_KEY, REPEAT_KEY) == (0, 1, 2)
    seeds = trial_seeds(2020, None, 3, 1)
    assert seeds == TrialSeeds(master=2020, world=2934286490, pose_key=(1, 3), repeat_key=(2, 3, 1))
    assert seeds.as_record() == {"master": 2020, "world": 2934286490, "pose_spawn_key": [1, 3], "repeat_spawn_key": [2, 3, 1]}


def test_derived_world_seed_is_pinned():
    # SeedSequence(2020, spawn_key=(0,)).generate_state(1)[0]
    assert derived_world_seed(2020) == 2934286490
    assert derived_world_seed(0) == 3757552657
    assert world_seed(2020, None) == 2934286490


def test_a_pinned_world_seed_wins_even_when_it_is_zero():
    assert world_seed(2020, 7) == 7
    assert world_seed(2020, 0) == 0
    assert trial_seeds(2020, 0, 1, 1).world == 0


def test_generators_draw_from_the_spawn_keys():
    seeds = trial_seeds(2020, None, 3, 1)
    assert seeds.pose_rng().random() == 0.17965400987915248
    assert seeds.repeat_rng().random() == 0.18688712312507838
    pose = np.random.default_rng(np.random.SeedSequence(2020, spawn_key=(1, 3))).random(4)
    repeat = np.random.default_rng(np.random.SeedSequence(2020, spawn_key=(2, 3, 1))).random(4)
    np.testing.assert_array_equal(seeds.pose_rng().random(4), pose)
    np.testing.assert_array_equal(seeds.repeat_rng().random(4), repeat)
    # the same pose across repeats, another pose otherwise
    assert trial_seeds(2020, None, 3, 0).pose_rng().random() == 0.17965400987915248
    assert trial_seeds(2020, None, 2, 1).pose_rng().random() != 0.17965400987915248
    # (pose 1, repeat 0) and (pose 0, repeat 1) are different repeats
    assert trial_seeds(2020, None, 1, 0).repeat_rng().random() != trial_seeds(2020, None, 0, 1).repeat_rng().random()


def test_the_controller_is_in_no_key(tmp_path, monkeypatch):
    """The batch runner records the seeds it hands each trial: the same for every controller."""
    import harness.experiment.batch

    def no_simulation(*args, **kwargs):
        raise RuntimeError("not simulated")

    monkeypatch.setattr(harness.experiment.batch, "run_trial", no_simulation)
    cfg = ExperimentConfig.model_validate({"seed": 2020, "trial": {"poses": 2, "repeats": 2}})
    offsets = {"lateral": 0.0, "dorsal": 0.0, "source": None}
    by_trial = {}
    for spec in plan_trials(cfg, video=False):
        record = execute_trial(cfg, spec, tmp_path / spec.trial_id, offsets, None, plots=False)
        assert record["status"] == "failed" and record["reason"] == "exception: RuntimeError: not simulated"
        assert record["config_hash"] == config_hash(cfg, spec)
        seeds = record["seeds"]
        assert seeds["pose_spawn_key"] == [1, spec.pose] and seeds["repeat_spawn_key"] == [2, spec.pose, spec.repeat]
        assert record["world_seed"] == seeds["world"] == 2934286490
        by_trial.setdefault((spec.pose, spec.repeat), []).append(json.dumps(seeds, sort_keys=True))
    assert len(by_trial) == 4
    assert all(len(v) == 4 and len(set(v)) == 1 for v in by_trial.values())

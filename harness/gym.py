"""A Gymnasium environment of the snake in the harness's worlds (the optional extra `.[gym]`).

    import gymnasium as gym
    import harness.gym                     # registers the environments
    env = gym.make("harness/SnakePegs-v0")
    obs, info = env.reset(seed=2020)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Registered: `harness/SnakeRockPile-v0` (configs/rock_pile.yaml), `harness/SnakePegs-v0`
(configs/peg_array.yaml), `harness/SnakeFlat-v0` (configs/flat.yaml) and `harness/Snake-v0`,
which takes any experiment or world YAML: `gym.make("harness/Snake-v0", config="worlds/x.yaml")`.

One episode is one trial of the config, assembled as a trial is (`sim.scene`: the world from the
cache, the robot laid at the pose's start without interpenetration, settled for
`trial.settle_s`), stepped at the control rate with `trial.substeps` physics steps per step:

- **action**: the joints' set-points (N,) [rad], slew-limited by the servos' speed limit and
  clamped to the joint range as the trial's commands are (`robot.snake.slew_limit`);
- **observation**: `q` (N,) joint angles [rad] and `tau` (N,) the torque sensor's readings
  tau_ext [N m] (`robot.sensing`: bias, noise and low-pass from the trial's own streams), and with
  `controller_state=NAME` the state of that controller's law run on the same readings (`amp`,
  `absition` and `mode` per window slot and plane, (2, S));
- **reward**: the growth of the geometric centre's planar distance from its start, in body
  lengths, per step: the episode's rewards sum to the trial's score, displacement / length;
- **terminated** when the trial's stability check fails (`sim.metrics.stability_problem`; the
  reason is in `info["failure"]`), **truncated** after `trial.duration_s`.

`reset(seed=S, options={"pose": P, "repeat": R})` starts trial (P, R) with master seed S (default
the config's `seed`): the pose, its jitter and the sensor's bias and noise come from the
harness's seed streams (`core.seeds.trial_seeds`), so reset(seed=cfg.seed, options={"pose": 0,
"repeat": 0}) is the start of the run's trials `*_p00_r00`. Without options, reset(seed=S)
starts at pose 0, repeat 0, and successive resets without a seed go through the poses, then the
repeats. The world stays the one of the config's world seed,
unless `options={"world_seed": W}`: then that world is built (minutes for a pile) and cached.

`LawPolicy(env, "NC")` (or NDC, PDC, DS) is the paper's controller as a policy: the compiled law
on the observation's readings; stepping the env with it gives the harness trial's centroid path
(a test checks 2 s against a trial: the same centroid path and log, to the bit). `env.log` is
the episode's log so far, a row per step as a trial logs it (`sim.kernel.LOG_FIELDS`), read by
the trial's own sensing (`sim.kernel.sense`). `WindowAmplitudes(env, "NC")` is a wrapper whose
action is an amplitude per window slot and plane: the law keeps its windows, waves and timing,
and before each of its steps its amplitudes are set to the action and their rates to zero (so its
admittance acts only within that one step), so a policy can learn when to raise or lower a
window's amplitude, the decision directional compliance makes.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from harness.config.load import load_experiment
from harness.config.schema import ExperimentConfig
from harness.control.build import controller_params
from harness.control.law import Law, LawState
from harness.core.errors import HarnessError
from harness.core.names import CONTROLLERS as CONTROLLER_NAMES
from harness.core.paths import default_cache_dir
from harness.core.seeds import trial_seeds, world_seed
from harness.robot.sensing import TorqueSensor
from harness.robot.snake import slew_limit
from harness.sim import kernel
from harness.sim.calibration import friction_offsets
from harness.sim.metrics import stability_problem
from harness.sim.scene import build_scene, lay_snake, start_pose
from harness.sim.trial import settle_robot

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
"""The repository's experiment configs (the registered environments use them)."""
ENVIRONMENTS = {
    "harness/SnakeRockPile-v0": "rock_pile.yaml",
    "harness/SnakePegs-v0": "peg_array.yaml",
    "harness/SnakeFlat-v0": "flat.yaml",
}


class SnakeEnv(gymnasium.Env):
    """The snake in one world (module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, config: str | Path | ExperimentConfig, overrides: tuple[str, ...] | list[str] = (),
                 controller_state: str | None = None, cache_dir: str | Path | None = None) -> None:  # fmt: skip
        self.cfg = config if isinstance(config, ExperimentConfig) else load_experiment(config, list(overrides))
        if controller_state is not None and controller_state not in CONTROLLER_NAMES:
            raise HarnessError(f"controller_state: {controller_state!r} is not one of {', '.join(CONTROLLER_NAMES)}")
        self.cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self.dt = 1.0 / self.cfg.trial.control_rate_hz
        self.steps = int(round(self.cfg.trial.duration_s / self.dt))
        self.world_seed = world_seed(self.cfg.seed, self.cfg.world.seed)
        self.robot = kernel.robot_record(self.cfg.snake, self.dt)[0]
        n = self.cfg.snake.modules
        self.n_joints = n
        limit = self.cfg.snake.joint_limit_rad
        self.action_space = spaces.Box(-limit, limit, (n,), np.float64)
        observation = {"q": spaces.Box(-np.inf, np.inf, (n,), np.float64), "tau": spaces.Box(-np.inf, np.inf, (n,), np.float64)}
        self._shadow: LawPolicy | None = None
        if controller_state is not None:
            self._shadow = LawPolicy(self, controller_state)
            slots = self._shadow.law.slot_width
            observation.update(
                amp=spaces.Box(-np.inf, np.inf, (2, slots), np.float64),
                absition=spaces.Box(-np.inf, np.inf, (2, slots), np.float64),
                mode=spaces.Box(-1, 2, (2, slots), np.int64),
            )
        self.observation_space = spaces.Dict(observation)
        self._scene = None
        self._records: kernel.Records | None = None
        self._episode = 0
        self._master = self.cfg.seed

    # ------------------------------------------------------------------------- episode ---
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"pose", "repeat", "world_seed"}
        if unknown:
            raise HarnessError(f"reset options: unknown {', '.join(sorted(unknown))} (pose, repeat, world_seed)")
        if seed is not None:  # a seed starts the sequence of poses and repeats over
            self._master = int(seed)
            self._episode = 0
        poses = self.cfg.trial.poses
        pose = int(options.get("pose", self._episode % poses))
        repeat = int(options.get("repeat", self._episode // poses))
        if "world_seed" in options:
            self.world_seed = int(options["world_seed"])
        self._episode += 1
        self.close()
        cfg = self.cfg
        seeds = trial_seeds(self._master, self.world_seed, pose, repeat)
        self._scene = scene = build_scene(cfg, seeds.world, self.cache_dir)
        q0 = np.zeros(self.n_joints)
        start = start_pose(cfg, seeds)
        placed = lay_snake(cfg, scene.engine, start.jittered, q0, start.pose_rng)
        self._sensor = TorqueSensor.create(cfg.snake.sensor, self.n_joints, self.dt, start.repeat_rng)
        sent = np.array(settle_robot(cfg, scene, q0, self.dt), dtype=float)
        self._records = kernel.sensing_records(cfg.snake, self.dt, self._sensor, sent, self.steps + 1)
        self._k = 0
        self._fast_steps = 0
        reading = self._read()
        self._start = (self._centroid[0], self._centroid[1])
        self._distance = 0.0
        if self._shadow is not None:
            self._shadow.reset()
        info = {"pose": pose, "repeat": repeat, "master_seed": self._master, "world_seed": seeds.world,
                "start": placed.as_record(), "t": 0.0}  # fmt: skip
        return self._observation(reading), info

    def step(self, action):
        if self._scene is None:
            raise HarnessError("step before reset")
        if self._k >= self.steps:
            raise HarnessError("step after the episode's end (truncated): call reset")
        target = np.asarray(action, dtype=float)
        if target.shape != (self.n_joints,):
            raise HarnessError(f"action: expected {self.n_joints} set-points, got shape {target.shape}")
        command = self._records.command[0]  # the set-points sent and their rates, as the trial loop's
        slew_limit(target, command["sent"].copy(), self.robot["slew_step"], self.robot["joint_limit"], self.dt, command["sent"], command["rates"])
        engine = self._scene.engine
        engine.send(command["sent"].tolist(), command["rates"].tolist())
        for _ in range(self.cfg.trial.substeps):
            engine.step()
        self._k += 1
        reading = self._read()
        cx, cy = self._centroid[0], self._centroid[1]
        distance = math.hypot(cx - self._start[0], cy - self._start[1])
        reward = (distance - self._distance) / self.cfg.snake.length_m
        self._distance = distance
        self._fast_steps = self._fast_steps + 1 if self._top_speed > self.cfg.trial.max_link_speed_m_s else 0
        problem = stability_problem(*self._check, self.cfg, self._fast_steps * self.dt)
        terminated = problem is not None
        truncated = not terminated and self._k >= self.steps
        info: dict[str, Any] = {"t": self._k * self.dt, "displacement_m": distance, "centroid": self._centroid.copy()}
        if terminated:
            info["failure"] = f"at t = {self._k * self.dt:.2f} s: {problem}"
        return self._observation(reading), float(reward), terminated, truncated, info

    def close(self) -> None:
        if self._scene is not None:
            self._scene.close()
            self._scene = None

    # ----------------------------------------------------------------------- internals ---
    def _read(self) -> np.ndarray:
        """Read the engine as a trial's step does (`kernel.sense`: the links' motion, the sensor's
        reading tau_ext, row k of the episode's log `log`)."""
        reading = self._scene.engine.read()
        noise = self._sensor.next_noise()
        r = self._records
        cx, cy, cz, top, farthest, lowest, q_max, qd_max, total = kernel.sense(
            self._k, self._k * self.dt, reading, np.zeros(self.n_joints) if noise is None else noise,
            r.robot, r.sensor, r.law_state, r.command, r.log, r.law_log,
        )  # fmt: skip
        self._centroid = np.array((cx, cy, cz))
        self._top_speed = top
        self._check = (q_max, qd_max, total, top, farthest, lowest)
        return reading

    @property
    def log(self) -> np.ndarray:
        """The episode's log so far, a row per control step (`kernel.LOG_FIELDS`: t, the centroid,
        the top link speed, q, tau_ext, tau_motor, the set-points sent), as a trial logs it."""
        if self._records is None:
            raise HarnessError("log before reset")
        return self._records.log[: self._k + 1]

    def _observation(self, reading: np.ndarray) -> dict:
        n = self.n_joints
        obs = {"q": reading[kernel.BASE : kernel.BASE + n].copy(), "tau": self._records.sensor[0]["estimate"].copy()}
        if self._shadow is not None:
            self._shadow(obs)
            obs.update(self._shadow.window_state())
        return obs


class LawPolicy:
    """A paper controller as a policy: `policy(obs) -> set-points` (the compiled law stepped on
    the observation's torque readings, with the config's calibrated friction offsets)."""

    def __init__(self, env: SnakeEnv | gymnasium.Env, controller: str) -> None:
        base = env.unwrapped
        if controller not in CONTROLLER_NAMES:
            raise HarnessError(f"controller {controller!r}: not one of {', '.join(CONTROLLER_NAMES)}")
        offsets = friction_offsets(base.cfg, base.cache_dir)
        params = controller_params(base.cfg.snake, base.cfg.controller, controller, base.dt, (offsets["lateral"], offsets["dorsal"]))
        self.controller = controller
        self.law = Law.of(params)
        self.state: LawState = self.law.init()

    def reset(self) -> None:
        self.state = self.law.init()

    def __call__(self, obs: dict) -> np.ndarray:
        self.state, theta = self.law.step(self.state, np.asarray(obs["tau"], dtype=float))
        return theta

    def window_state(self) -> dict:
        """The law's amplitude, absition and mode per window slot and plane, (2, S) each."""
        state = self.state
        mode = np.where(state.window_id >= 0, state.mode, -1)
        return {"amp": state.amp.copy(), "absition": state.absition.copy(), "mode": mode.astype(np.int64)}


class WindowAmplitudes(gymnasium.ActionWrapper):
    """Actions as an amplitude per window slot and plane, (2, S) [rad]: the law of `controller`
    keeps its windows and waves, and each step its amplitudes are set to the action before it
    computes the set-points (module docstring)."""

    def __init__(self, env: gymnasium.Env, controller: str = "NC") -> None:
        super().__init__(env)
        self.policy = LawPolicy(env, controller)
        s = self.policy.law.slot_width
        limit = env.unwrapped.cfg.snake.joint_limit_rad
        self.action_space = spaces.Box(0.0, limit, (2, s), np.float64)
        self._obs: dict | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.policy.reset()
        self._obs = obs
        return obs, info

    def action(self, action):
        s = self.policy.law.slot_width
        planes = self.policy.state.planes.copy()
        planes["amp"] = np.asarray(action, dtype=float).reshape(2, s)
        planes["amp_rate"] = 0.0  # no admittance rate: the policy's amplitude holds
        self.policy.state = self.policy.state._replace(planes=planes)
        return self.policy(self._obs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        self._obs = obs
        return obs, reward, terminated, truncated, info


def register() -> None:
    """Register the environments with Gymnasium (done on import; safe to call again)."""
    for name, file in ENVIRONMENTS.items():
        if name not in gymnasium.registry:
            gymnasium.register(id=name, entry_point="harness.gym:SnakeEnv", kwargs={"config": str(CONFIGS / file)})
    if "harness/Snake-v0" not in gymnasium.registry:
        gymnasium.register(id="harness/Snake-v0", entry_point="harness.gym:SnakeEnv")


register()

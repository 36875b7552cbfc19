"""Per-control-step cost of a harness trial against a raw PyBullet loop with the same physics.

    python benchmarks/replay.py                                  # configs/rock_pile.yaml, 30 s
    python benchmarks/replay.py configs/flat.yaml --duration 10
    python benchmarks/replay.py --set world.rocks=350 --set world.region_m=[3.5,3.5] --rounds 3

Per round, each in a freshly built identical scene (same world, snake, pose and settle):

- harness: `harness.sim.trial.run_trial` as `harness.experiment.batch.execute_trial` calls it (no
  video), `duration` s simulated, and the same call with a 0 s trial. The difference of the two
  (each without its scene build) is the loop of `duration / dt` control steps, without the scene
  build, laying, settle, scoring and disconnect. The first harness trial's logged set-points
  (time series "setpoint") drive the two loops below.
- raw: one `getJointStates` and one batched `setJointMotorControlArray` per control step, sending
  exactly the set-points and feed-forward velocities the harness sent, plus the same physics
  substeps. The physics is the harness's own: its final joint angles are compared bit for bit.
- parts: the trial loop's per-step calls, each timed (`process_time_ns`): the joint read, the
  base's pose and velocity, the compiled step (`harness.sim.kernel.step`: kinematics, sensor,
  log row, law, slew limit), the stability check, the command, the physics. What the harness
  loop costs beyond these is the trial loop's own work (contact samples, bookkeeping).

The variants run in a different order every round (A/B/A/B) so that load from other processes
spreads over all of them; figures are medians over rounds, with the 1-minute load average.
Every loop is timed twice: wall clock and this process's CPU time (`time.process_time`; PyBullet
in DIRECT mode and numpy on these small arrays run on one thread). On a machine shared with
other jobs the wall-clock figures grow with the load and the CPU-time figures much less: the
parts are timed in CPU time only. Compare figures only between runs on the same machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.core.seeds import TrialSeeds, trial_seeds
from harness.config.load import load_experiment
from harness.config.schema import ExperimentConfig
from harness.control.law import Law
from harness.control.build import controller_params
from harness.robot.sensing import TorqueSensor
from harness.sim import trial as trial_module
from harness.sim.calibration import friction_offsets
from harness.sim import kernel
from harness.sim.metrics import stability_problem
from harness.core.bullet import pybullet
from harness.sim.scene import Scene, build_scene, draw_pose, jitter_pose, lay_snake

PARTS = ("joints", "base", "kernel", "stability", "command", "physics")


@dataclass
class Setup:
    cfg: ExperimentConfig
    controller: str
    pose: int
    repeat: int
    offsets: tuple[float, float]
    cache_dir: Path | None

    @property
    def seeds(self) -> TrialSeeds:
        return trial_seeds(self.cfg.seed, self.cfg.world.seed, self.pose, self.repeat)

    @property
    def dt(self) -> float:
        return 1.0 / self.cfg.trial.control_rate_hz


@dataclass(frozen=True)
class Clocks:
    """Wall and CPU time of one piece of work [s]."""

    wall: float
    cpu: float

    def __sub__(self, other: "Clocks") -> "Clocks":
        return Clocks(self.wall - other.wall, self.cpu - other.cpu)

    @classmethod
    def now(cls) -> "Clocks":
        return cls(time.perf_counter(), time.process_time())


@dataclass
class Round:
    harness_loop: Clocks = Clocks(0.0, 0.0)
    raw_loop: Clocks = Clocks(0.0, 0.0)
    raw_physics_cpu_s: float = 0.0
    parts_ns: dict[str, int] = field(default_factory=dict)
    load: list[float] = field(default_factory=list)


def load_average() -> float:
    return os.getloadavg()[0]


def harness_trial(setup: Setup, duration_s: float) -> tuple[Clocks, trial_module.TrialResult]:
    """Time of `run_trial` minus its scene build, and its result."""
    builds: list[Clocks] = []
    original = trial_module.build_scene

    def timed_build(*args, **kwargs) -> Scene:
        start = Clocks.now()
        scene = original(*args, **kwargs)
        builds.append(Clocks.now() - start)
        return scene

    trial_module.build_scene = timed_build
    try:
        start = Clocks.now()
        result = trial_module.run_trial(
            setup.cfg, setup.controller, setup.pose, setup.seeds, setup.offsets, setup.cache_dir, duration_s=duration_s
        )
        total = Clocks.now() - start
    finally:
        trial_module.build_scene = original
    if result.status != "ok":
        raise RuntimeError(f"harness trial {result.status}: {result.reason}")
    return total - builds[0], result


def laid_scene(setup: Setup) -> tuple[Scene, np.random.Generator]:
    """The trial's scene, laid and settled as `run_trial` does it (same generators, same order,
    same settle commands); returns it with the trial's repeat generator at the sensor's turn."""
    cfg = setup.cfg
    seeds = setup.seeds
    pose_rng, repeat_rng = seeds.pose_rng(), seeds.repeat_rng()
    scene = build_scene(cfg, seeds.world, setup.cache_dir)
    n = scene.snake.n_joints
    lay_snake(cfg, scene.engine, jitter_pose(draw_pose(cfg, pose_rng), cfg, repeat_rng), np.zeros(n), pose_rng)
    sent = np.zeros(n)
    for _ in range(int(round(cfg.trial.settle_s / setup.dt))):
        sent = scene.snake.command(np.zeros(n), sent, setup.dt)
        for _ in range(cfg.trial.substeps):
            scene.client.stepSimulation()
    return scene, repeat_rng


def raw_loop(setup: Setup, setpoints: np.ndarray) -> tuple[Clocks, float, np.ndarray]:
    """(loop time, its physics' CPU time [s], final joint angles): replays `setpoints`
    (steps + 1, joints), row k + 1 sent at step k, with the velocities the harness sent."""
    cfg = setup.cfg
    scene, _ = laid_scene(setup)
    client, snake = scene.client, scene.snake
    try:
        body, joints = snake.body_id, snake.joint_indices
        n = len(joints)
        forces = [cfg.snake.torque_limit_nm] * n
        kp = [cfg.snake.actuator.position_gain] * n
        kd = [cfg.snake.actuator.velocity_gain] * n
        positions = setpoints[1:].tolist()
        velocities = ((setpoints[1:] - setpoints[:-1]) / setup.dt).tolist()
        read, send, step = client.getJointStates, client.setJointMotorControlArray, client.stepSimulation
        substeps = range(cfg.trial.substeps)
        mode = pybullet.POSITION_CONTROL
        clock = time.process_time_ns
        physics = 0
        start = Clocks.now()
        for target, velocity in zip(positions, velocities):
            read(body, joints)
            send(body, joints, mode, targetPositions=target, targetVelocities=velocity, forces=forces, positionGains=kp, velocityGains=kd)
            a = clock()
            for _ in substeps:
                step()
            physics += clock() - a
        loop = Clocks.now() - start
        q_final = np.array([s[0] for s in read(body, joints)])
    finally:
        client.disconnect()
    return loop, physics * 1e-9, q_final


def parts_loop(setup: Setup, steps: int) -> dict[str, int]:
    """The trial loop's per-step calls (no contact sampling, observer or progress), each timed;
    total CPU time [ns] per part."""
    cfg, dt = setup.cfg, setup.dt
    params = controller_params(cfg.snake, cfg.controller, setup.controller, dt, setup.offsets)
    law = Law.of(params)
    scene, repeat_rng = laid_scene(setup)
    client, snake = scene.client, scene.snake
    totals = dict.fromkeys(PARTS, 0)
    try:
        n = snake.n_joints
        sensor = TorqueSensor.create(cfg.snake.sensor, n, dt, repeat_rng)
        records = kernel.records(cfg.snake, dt, sensor, law.record, law.init().planes, np.zeros(n), steps + 1)
        no_noise, sent, rates = np.zeros(n), records.command[0]["sent"], records.command[0]["rates"]
        substeps = range(cfg.trial.substeps)
        step, clock = client.stepSimulation, time.process_time_ns
        robot, joints = snake.body_id, snake.joint_indices
        fast_steps, law_t = 0, 0.0
        for k in range(steps):
            t0 = clock()
            q, qd, _, tau_motor = zip(*client.getJointStates(robot, joints))
            t1 = clock()
            pos, orn = client.getBasePositionAndOrientation(robot)
            lin, ang = client.getBaseVelocity(robot)
            t2 = clock()
            noise = sensor.next_noise()
            out = kernel.step(
                k, k * dt, law_t, np.array(pos + orn + lin + ang + q + qd + tau_motor), no_noise if noise is None else noise, *records
            )
            law_t += dt
            t3 = clock()
            fast_steps = fast_steps + 1 if out[3] > cfg.trial.max_link_speed_m_s else 0
            stability_problem(out[6], out[7], out[8], out[3], out[4], out[5], cfg, fast_steps * dt)
            t4 = clock()
            snake.send(sent.tolist(), rates.tolist())
            t5 = clock()
            for _ in substeps:
                step()
            t6 = clock()
            for name, a, b in zip(PARTS, (t0, t1, t2, t3, t4, t5), (t1, t2, t3, t4, t5, t6)):
                totals[name] += b - a
    finally:
        client.disconnect()
    return totals


def median(values: list[float]) -> float:
    return float(statistics.median(values))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="configs/rock_pile.yaml")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a config field (repeatable)")
    parser.add_argument("--duration", type=float, default=30.0, help="simulated seconds of the timed loop [s]")
    parser.add_argument("--controller", default="DS")
    parser.add_argument("--pose", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=2, help="A/B rounds, variants in rotating order")
    parser.add_argument("--cache-dir", type=Path, default=Path(os.environ.get("HARNESS_CACHE_DIR", ".harness_cache")))
    args = parser.parse_args(argv)

    cfg = load_experiment(args.config, args.overrides)
    offsets = friction_offsets(cfg, args.cache_dir)
    setup = Setup(cfg, args.controller, args.pose, args.repeat, (float(offsets["lateral"]), float(offsets["dorsal"])), args.cache_dir)
    print(f"config {args.config} {' '.join(args.overrides)}: {cfg.world.type}, controller {args.controller}, {args.duration:g} s (load {load_average():.2f})", flush=True)

    # a first short trial loads the compiled law and kinematics (numba's code cache, once per
    # process: start-up, not loop)
    harness_trial(setup, 0.1)
    first_loop, result = harness_trial(setup, args.duration)
    setpoints = result.timeseries.setpoint
    steps = len(setpoints) - 1
    us = 1e6 / steps
    rounds: list[Round] = []
    identical = True
    for r in range(args.rounds):
        rnd = Round()
        rnd.load.append(load_average())
        variants = ["harness", "raw", "parts"]
        for name in variants[r % 3 :] + variants[: r % 3]:
            if name == "harness":
                loop = first_loop if r == 0 else harness_trial(setup, args.duration)[0]
                rnd.harness_loop = loop - harness_trial(setup, 0.0)[0]
            elif name == "raw":
                rnd.raw_loop, rnd.raw_physics_cpu_s, q_final = raw_loop(setup, setpoints)
                identical &= bool(np.array_equal(q_final, result.timeseries.q[-1]))
            else:
                rnd.parts_ns = parts_loop(setup, steps)
            rnd.load.append(load_average())
        rounds.append(rnd)
        h, w = rnd.harness_loop, rnd.raw_loop
        print(
            f"  round {r + 1}: wall: harness {h.wall * us:.0f}, raw {w.wall * us:.0f} us/step, ratio {h.wall / w.wall:.3f}; "
            f"CPU: harness {h.cpu * us:.0f}, raw {w.cpu * us:.0f} us/step, ratio {h.cpu / w.cpu:.3f} "
            f"(load {min(rnd.load):.2f}-{max(rnd.load):.2f})",
            flush=True,
        )

    loads = [x for r in rounds for x in r.load]
    print(f"\n{steps} control steps x {cfg.trial.substeps} substeps, {len(rounds)} rounds, load {min(loads):.2f}-{max(loads):.2f}")
    print(f"raw replay final joint angles identical to the harness trial's: {identical}")
    for clock in ("wall", "cpu"):
        harness = median([getattr(r.harness_loop, clock) for r in rounds]) * us
        raw = median([getattr(r.raw_loop, clock) for r in rounds]) * us
        ratio = median([getattr(r.harness_loop, clock) / getattr(r.raw_loop, clock) for r in rounds])
        overhead = median([(getattr(r.harness_loop, clock) - getattr(r.raw_loop, clock)) * us for r in rounds])
        print(f"{clock:4s}: harness loop {harness:.1f}, raw loop {raw:.1f} us per control step; ratio harness / raw {ratio:.3f}; harness overhead {overhead:.1f} us per control step")
    raw_physics = median([r.raw_physics_cpu_s for r in rounds]) * us
    raw_cpu = median([r.raw_loop.cpu for r in rounds]) * us
    print(f"raw loop CPU: physics {raw_physics:.1f}, state read + command + loop {raw_cpu - raw_physics:.1f} us per control step")
    parts = {name: median([r.parts_ns[name] / steps / 1e3 for r in rounds]) for name in PARTS}
    parts_total = median([sum(r.parts_ns.values()) / steps / 1e3 for r in rounds])
    print("parts (the harness's calls without the trial loop's logging), CPU us per control step:")
    for name in PARTS:
        print(f"  {name:12s} {parts[name]:8.1f}")
    print(f"  {'all but physics':12s} {sum(v for k, v in parts.items() if k != 'physics'):8.1f}")
    harness_cpu = median([r.harness_loop.cpu for r in rounds]) * us
    print(f"trial loop's own work (harness loop CPU - parts loop CPU): {harness_cpu - parts_total:.1f} us per control step")
    return 0


if __name__ == "__main__":
    sys.exit(main())

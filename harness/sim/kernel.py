"""The numeric work of one control step of the trial loop, compiled into one call.

Per control step the loop (`trial.py`) reads PyBullet (the joints, the base's pose and
velocity) and hands the numbers to `step`, which, in this order:

1. takes the links' motion from the chain's kinematics (`harness.robot.kinematics.points`): the
   centroid, the fastest link, the link centre farthest out and the lowest, and the numbers the
   stability check needs;
2. reads the torque sensor (`harness.robot.sensing.filter_reading`): tau_ext;
3. writes the step's log row: the state before the controller's step;
4. steps the control law (`harness.control.law.advance`) on the loop's law state;
5. slew-limits the new set-points (`harness.robot.snake.slew_limit`) into the command to send.

Each part is the same compiled function its own module uses (the sensor's `update`, the
robot's `command` and `motion`, `Law.step`), so a trial computes what those compute.
The loop state it updates in place (the law's state, the sensor's estimate, the command)
belongs to the loop. Why compiled: at a control step every Python or numpy
call costs several times its warm cost (the physics between two steps leaves the caches cold),
and the parts above took about 40 of them.

Its inputs are records (numpy structured arrays, named fields read as `rec["field"]`; `robot_record`, `sensor_record`,
`command_record`, `log_array`, and the law's own parameter and state records). The log holds,
per control step, a row of `LOG_FIELDS` (t, the centroid, the top link speed, q, tau_ext,
tau_motor, the set-points sent) and the law's state records before the step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from harness.config.schema import SnakeConfig
from harness.control.law import STATE_FIELDS, advance, copy_state, new_state, state_dtype
from harness.robot.kinematics import Chain, points, reduce
from harness.robot.sensing import TorqueSensor, filter_reading
from harness.robot.snake import slew_limit

BASE = 13
"""Numbers of the base in the input: position (3), orientation (4), linear and angular velocity (3 + 3)."""
LOG_FIELDS = ("t", "centroid", "top_speed", "q", "tau_ext", "tau_motor", "setpoint")
"""A log row's fields: t [s], the centroid (3) [m], the top link speed [m/s], then per joint (N) q
[rad], tau_ext [N m], tau_motor [N m] and the set-point sent last step [rad]."""


def log_array(rows: int, joints: int) -> np.ndarray:
    """An empty log of `rows` rows (`LOG_FIELDS`)."""
    f8 = np.float64
    n = (joints,)
    return np.zeros(rows, dtype=[("t", f8), ("centroid", f8, (3,)), ("top_speed", f8), ("q", f8, n), ("tau_ext", f8, n), ("tau_motor", f8, n), ("setpoint", f8, n)])


def robot_record(snake: SnakeConfig, dt: float) -> np.ndarray:
    """The robot's constants as a (1,) record: its `Chain` (joint_x, lateral (N), centre_x, com_x
    (N + 1)), dt [s], the slew step (speed limit x dt) [rad] and the joint limit [rad]."""
    chain = Chain.of(snake)
    n = chain.joint_x.size
    f8 = np.float64
    record = np.zeros(1, dtype=[
        ("joint_x", f8, (n,)), ("lateral", f8, (n,)), ("centre_x", f8, (n + 1,)), ("com_x", f8, (n + 1,)),
        ("dt", f8), ("slew_step", f8), ("joint_limit", f8),
    ])  # fmt: skip
    r = record[0]
    r["joint_x"], r["lateral"], r["centre_x"], r["com_x"] = chain.joint_x, chain.lateral, chain.centre_x, chain.com_x
    r["dt"], r["slew_step"], r["joint_limit"] = dt, snake.speed_limit_rad_s * dt, snake.joint_limit_rad
    return record


def sensor_record(sensor: TorqueSensor) -> np.ndarray:
    """The torque sensor's state as a (1,) record: bias, estimate (N) [N m], alpha [-], whether it
    is primed and whether its readings carry noise."""
    n = sensor.bias.size
    f8 = np.float64
    record = np.zeros(1, dtype=[("bias", f8, (n,)), ("estimate", f8, (n,)), ("alpha", f8), ("primed", np.bool_), ("noisy", np.bool_)])
    r = record[0]
    r["bias"], r["estimate"], r["alpha"], r["primed"], r["noisy"] = sensor.bias, sensor.estimate, sensor.alpha, sensor.primed, sensor.noise_std > 0
    return record


def command_record(sent: np.ndarray) -> np.ndarray:
    """The command as a (1,) record: the set-points sent (N) [rad] and their rates (N) [rad/s]."""
    n = len(sent)
    record = np.zeros(1, dtype=[("sent", np.float64, (n,)), ("rates", np.float64, (n,))])
    record[0]["sent"] = sent
    return record


class Records(NamedTuple):
    """`step`'s records after its per-step inputs, in its order."""

    robot: np.ndarray  # (1,) `robot_record`
    sensor: np.ndarray  # (1,) `sensor_record`
    law_params: np.ndarray | None  # (2,) the law's parameter records (None for `sense` alone)
    law_state: np.ndarray  # (2,) the law's state records, stepped in place
    command: np.ndarray  # (1,) `command_record`
    log: np.ndarray  # (rows,) `log_array`
    law_log: np.ndarray  # (rows, 2) the law's state records before each step


def empty_law(state: np.ndarray) -> np.ndarray:
    """`state` (law state records) with every window slot and region empty, in place and
    returned: the law state of a loop whose set-points come from elsewhere (a plug-in
    controller, the Gymnasium environment's actions), which `sense` still logs."""
    for name in STATE_FIELDS:
        state[name] = 0.0 if state.dtype[name].base.kind == "f" else -1  # base: a field of (slots,) has a subarray dtype
    return state


def sensing_records(snake: SnakeConfig, dt: float, sensor: TorqueSensor, sent: np.ndarray, rows: int) -> Records:
    """`records` for `sense` alone, with no law: one empty window slot and region per plane (no
    law parameters: `sense` does not read them)."""
    return records(snake, dt, sensor, None, empty_law(new_state(state_dtype(1, 1))), sent, rows)


def records(snake: SnakeConfig, dt: float, sensor: TorqueSensor, law_params: np.ndarray | None, law_state: np.ndarray, sent: np.ndarray, rows: int) -> Records:
    """A trial loop's records: the robot's, the sensor's, the law's (its state copied), the command
    from the set-points last sent, and empty logs of `rows` rows."""
    state = law_state.copy()
    return Records(
        robot_record(snake, dt), sensor_record(sensor), law_params, state, command_record(np.asarray(sent, dtype=float)),
        log_array(rows, len(sent)), new_state(state.dtype, (rows, 2)),
    )  # fmt: skip


def sense(k, t, reading, noise, robot, sensor, law_state, command, log, law_log):  # pragma: no cover (compiled)
    """Parts 1-3 of a control step (module docstring): the links' motion, the torque sensor into
    its estimate (tau_ext), and row k of the log. Returns what `step` returns."""
    rb, sn, cmd = robot[0], sensor[0], command[0]
    n = sn["bias"].size
    m = n + 1
    centres, coms, speeds = np.empty((m, 3)), np.empty((m, 3)), np.empty(m)
    points(reading, rb["joint_x"], rb["lateral"], rb["centre_x"], rb["com_x"], centres, coms, speeds)
    cx, cy, cz, top, farthest, lowest, total = reduce(centres, speeds)
    q_max = qd_max = 0.0
    for i in range(n):
        a, b = abs(reading[BASE + i]), abs(reading[BASE + n + i])
        total += reading[BASE + i] + reading[BASE + n + i]
        if a > q_max or a != a:
            q_max = a
        if b > qd_max or b != b:
            qd_max = b
    total += cx + cy + cz
    tau_motor = reading[BASE + 2 * n : BASE + 3 * n]
    filter_reading(sn["bias"], tau_motor, noise, sn["noisy"], sn["estimate"], sn["alpha"], sn["primed"], sn["estimate"])
    sn["primed"] = True
    row = log[k]
    row["t"], row["top_speed"] = t, top
    row["centroid"][0], row["centroid"][1], row["centroid"][2] = cx, cy, cz
    for i in range(n):
        row["q"][i] = reading[BASE + i]
        row["tau_ext"][i] = sn["estimate"][i]
        row["tau_motor"][i] = tau_motor[i]
        row["setpoint"][i] = cmd["sent"][i]
    copy_state(law_state, law_log[k])
    return cx, cy, cz, top, farthest, lowest, q_max, qd_max, total


sense = njit(cache=True)(sense)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def step(k, t, law_t, reading, noise, robot, sensor, law_params, law_state, command, log, law_log):  # pragma: no cover (compiled)
    """One control step's numbers (module docstring). Returns (centroid x, y, z, top link speed,
    farthest planar distance of a centre, lowest centre z, max |q|, max |qd|, a sum of all the
    state's numbers) for the stability check.

    k: the step's index (its log row); t: its time k dt [s], logged; law_t: the law's own clock
    [s] (`LawState.t`, a sum of dt's, which the law's windows run on); reading: base (BASE), q (N),
    qd (N), tau_motor (N) as the engine gave them; noise: this reading's noise (N,) (ignored when
    the sensor has none). In place: the sensor's estimate, the law's state records, the command
    (from the set-points sent last step), row k of the logs."""
    out = sense(k, t, reading, noise, robot, sensor, law_state, command, log, law_log)
    rb, cmd = robot[0], command[0]
    theta = np.empty(cmd["sent"].size)
    advance(law_params, law_state, law_t, rb["dt"], sensor[0]["estimate"], theta)
    previous = cmd["sent"].copy()
    slew_limit(theta, previous, rb["slew_step"], rb["joint_limit"], rb["dt"], cmd["sent"], cmd["rates"])
    return out


step = njit(cache=True)(step)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def warm() -> None:
    """Set up numba's compiler in this process by one call of a cached compiled function (about
    1 s the first time in a process, whichever function comes first), so that a process forked
    afterwards does not pay it again."""
    one = np.zeros(1)
    slew_limit(one, one, 0.1, 1.0, 0.1, np.empty(1), np.empty(1))

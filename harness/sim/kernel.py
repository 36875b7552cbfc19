"""The numeric work of one control step of the trial loop, compiled into one call.

Per control step the loop (`trial.py`) reads PyBullet (the joints, the base's pose and
velocity) and hands the numbers to `step`, which, in this order:

1. takes the links' motion from the chain's kinematics (`harness.robot.kinematics.points`): the
   centroid, the fastest link, the link centre farthest out and the lowest, and the numbers the
   stability check needs;
2. reads the torque sensor (`harness.robot.sensing.filter_reading`): tau_ext;
3. writes the step's log row: the state before the controller's step;
4. steps the control law (`harness.control.compiled.step_arrays`, pure) and keeps its new state;
5. slew-limits the new set-points (`harness.robot.snake.slew_limit`) into the command to send.

Each part is the same compiled function its own module uses (the sensor's `update`, the
robot's `command` and `motion`, `CompiledLaw.step`), so a trial computes what those compute.
The loop state it updates in place (law state, sensor estimate, the command) belongs to the
loop; the law's step itself stays pure. Why compiled: at a control step every Python or numpy
call costs several times its warm cost (the physics between two steps leaves the caches cold),
and the parts above took about 40 of them.

Log rows (`Layout`): floats (t, centroid x, y, z, top link speed, q (N), tau_ext (N), tau_motor
(N), set-point (N), the law's floats state row by row), ints (the law's ints state row by row).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from harness.config.schema import SnakeConfig

from harness.control.compiled import step_arrays
from harness.robot.kinematics import Chain, points, reduce
from harness.robot.sensing import filter_reading
from harness.robot.snake import slew_limit

BASE = 13
"""Numbers of the base in the input: position (3), orientation (4), linear and angular velocity (3 + 3)."""
HEAD = 5
"""Log columns before the joints': t, centroid (3), top link speed."""


@dataclass(frozen=True)
class Layout:
    """Column offsets of a log row for N joints and a law state of the given widths."""

    joints: int
    law_floats: int  # entries of LawState.floats (both rows)
    law_ints: int

    @property
    def q(self) -> slice:
        return slice(HEAD, HEAD + self.joints)

    @property
    def tau_ext(self) -> slice:
        return slice(HEAD + self.joints, HEAD + 2 * self.joints)

    @property
    def tau_motor(self) -> slice:
        return slice(HEAD + 2 * self.joints, HEAD + 3 * self.joints)

    @property
    def setpoint(self) -> slice:
        return slice(HEAD + 3 * self.joints, HEAD + 4 * self.joints)

    @property
    def law(self) -> slice:
        return slice(HEAD + 4 * self.joints, HEAD + 4 * self.joints + self.law_floats)

    @property
    def width(self) -> int:
        return HEAD + 4 * self.joints + self.law_floats


def sense(k, t, reading, chain, scalars, flags, bias, estimate, noise, law_f, law_i, sent, log_f, log_i):  # pragma: no cover (compiled)
    """Parts 1-3 of a control step (module docstring): the links' motion, the torque sensor into
    `estimate` (tau_ext), and row k of the log. Returns what `step` returns."""
    n = bias.size
    m = n + 1
    centres, coms, speeds = np.empty((m, 3)), np.empty((m, 3)), np.empty(m)
    points(reading, chain[0, :n], chain[1, :n], chain[2], chain[3], centres, coms, speeds)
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
    filter_reading(bias, tau_motor, noise, flags & 2 != 0, estimate, scalars[3], flags & 1 != 0, estimate)
    row = log_f[k]
    row[0], row[1], row[2], row[3], row[4] = t, cx, cy, cz, top
    for i in range(n):
        row[HEAD + i] = reading[BASE + i]
        row[HEAD + n + i] = estimate[i]
        row[HEAD + 2 * n + i] = tau_motor[i]
        row[HEAD + 3 * n + i] = sent[i]
    flat_f, flat_i = law_f.ravel(), law_i.ravel()
    for i in range(flat_f.size):
        row[HEAD + 4 * n + i] = flat_f[i]
    for i in range(flat_i.size):
        log_i[k, i] = flat_i[i]
    return cx, cy, cz, top, farthest, lowest, q_max, qd_max, total


sense = njit(cache=True)(sense)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def step(k, t, law_t, reading, chain, scalars, flags, bias, estimate, noise, law_fp, law_ip, law_f, law_i, sent, rates, log_f, log_i):  # pragma: no cover (compiled)
    """One control step's numbers (module docstring). Returns (centroid x, y, z, top link speed,
    farthest planar distance of a centre, lowest centre z, max |q|, max |qd|, a sum of all the
    state's numbers) for the stability check.

    t: the step's time k dt [s], logged; law_t: the law's own clock [s] (`LawState.t`, a sum of
    dt's, which the law's windows run on); reading: base (BASE), q (N), qd (N), tau_motor (N) as
    PyBullet gave them; chain (4, N + 1):
    `Chain`'s joint_x (N, padded), lateral (N, padded), centre_x, com_x; scalars: (dt, slew step
    [rad], joint limit [rad], sensor alpha); flags: bit 0 the sensor is primed, bit 1 it has
    noise; noise: this reading's noise (N,). In place: estimate (tau_ext), law_f and law_i (the
    law's state), sent and rates (the command, from `sent`, the set-points sent last step), row
    k of log_f and log_i."""
    cx, cy, cz, top, farthest, lowest, q_max, qd_max, total = sense(
        k, t, reading, chain, scalars, flags, bias, estimate, noise, law_f, law_i, sent, log_f, log_i
    )
    dt = scalars[0]
    f, i_new, theta = step_arrays(law_fp, law_ip, bias.size, law_f, law_i, law_t, dt, estimate)
    law_f[:] = f
    law_i[:] = i_new
    previous = sent.copy()
    slew_limit(theta, previous, scalars[1], scalars[2], dt, sent, rates)
    return cx, cy, cz, top, farthest, lowest, q_max, qd_max, total


step = njit(cache=True)(step)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def inputs(snake: SnakeConfig, alpha: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """`step`'s two constant inputs for a robot: chain (4, N + 1), its `Chain` (joint_x and lateral
    padded with a zero), and scalars (dt [s], slew step = speed limit x dt [rad], joint limit [rad],
    the sensor's alpha [-])."""
    chain = Chain.of(snake)
    n = chain.joint_x.size
    geometry = np.zeros((4, n + 1))
    geometry[0, :n], geometry[1, :n], geometry[2], geometry[3] = chain.joint_x, chain.lateral, chain.centre_x, chain.com_x
    return geometry, np.array([dt, snake.speed_limit_rad_s * dt, snake.joint_limit_rad, alpha])


def warm() -> None:
    """Set up numba's compiler in this process by one call of a cached compiled function (about
    1 s the first time in a process, whichever function comes first), so that a process forked
    afterwards does not pay it again."""
    one = np.zeros(1)
    slew_limit(one, one, 0.1, 1.0, 0.1, np.empty(1), np.empty(1))

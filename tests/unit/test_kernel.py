"""The trial loop's compiled step (`harness.sim.kernel.step`) against its parts, simulator-free.

Over a run of random readings the kernel must compute, to the bit, what the parts compute on
their own: the chain's `motion`, the sensor's `update`, `CompiledLaw.step`, the robot's slew
limit; its log rows must hold the state before each step in `Layout`'s columns; its stability
numbers must give `check_stability`'s verdict on the arrays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.config.schema import ExperimentConfig, SensorConfig, SnakeConfig
from harness.control.build import controller_params
from harness.control.compiled import CompiledLaw
from harness.robot.kinematics import Chain, points
from harness.robot.kinematics import motion as chain_motion
from harness.robot.sensing import TorqueSensor
from harness.robot.snake import slew_limit
from harness.sim import kernel
from harness.sim.metrics import check_stability, stability_problem

DT = 1.0 / 60.0
CFG = ExperimentConfig()
N = CFG.snake.modules


def setup(seed: int, sensor_cfg: SensorConfig):
    params = controller_params(CFG.snake, CFG.controller, "DS", DT, (0.02, -0.01))
    law = CompiledLaw.of(params)
    state = law.init()
    chain = Chain.of(CFG.snake)
    sensor = TorqueSensor.create(sensor_cfg, N, DT, np.random.default_rng(seed))
    twin = TorqueSensor.create(sensor_cfg, N, DT, np.random.default_rng(seed))
    geometry, scalars = kernel.inputs(CFG.snake, sensor.alpha, DT)
    return params, law, state, chain, geometry, scalars, sensor, twin


def test_inputs_lay_out_the_chain_and_the_scalars():
    sensor = TorqueSensor.create(SensorConfig(filter_time_constant_s=0.05), N, DT, np.random.default_rng(0))
    geometry, scalars = kernel.inputs(CFG.snake, sensor.alpha, DT)
    chain = Chain.of(CFG.snake)
    assert geometry.shape == (4, N + 1) and geometry.dtype == np.float64 and geometry.flags.c_contiguous
    assert np.array_equal(geometry[0, :N], chain.joint_x) and np.array_equal(geometry[1, :N], chain.lateral)
    assert geometry[0, N] == 0.0 and geometry[1, N] == 0.0
    assert np.array_equal(geometry[2], chain.centre_x) and np.array_equal(geometry[3], chain.com_x)
    assert scalars.tolist() == [DT, CFG.snake.speed_limit_rad_s * DT, CFG.snake.joint_limit_rad, sensor.alpha]


def reading(rng: np.random.Generator) -> np.ndarray:
    orn = rng.normal(size=4)
    base = np.concatenate([rng.normal(0.0, 1.0, 3), orn / np.linalg.norm(orn), rng.normal(0.0, 0.5, 6)])
    return np.concatenate([base, rng.uniform(-1.2, 1.2, N), rng.normal(0.0, 2.0, N), rng.normal(0.0, 3.0, N)])


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_kernel_step_is_its_parts_to_the_bit(noise):
    sensor_cfg = SensorConfig(noise_std_nm=noise, bias_std_nm=0.02, filter_time_constant_s=0.05)
    params, law, state, chain, geometry, scalars, sensor, twin = setup(3, sensor_cfg)
    rng = np.random.default_rng(17)
    junk = np.random.default_rng(5)  # the noise input when flags say there is none: it must be ignored
    steps = 200
    layout = kernel.Layout(N, state.floats.size, state.ints.size)
    log_f, log_i = np.zeros((steps, layout.width)), np.zeros((steps, state.ints.size), dtype=np.int64)
    law_f, law_i = state.floats.copy(), state.ints.copy()
    estimate = sensor.estimate.copy()
    sent, rates = np.zeros(N), np.zeros(N)
    expected_sent = np.zeros(N)
    primed = 0
    for k in range(steps):
        t = k * DT
        r = reading(rng)
        noise_row = sensor.next_noise()
        flags = primed if noise_row is None else primed | 2
        out = kernel.step(
            k, t, state.t, r, geometry, scalars, flags, sensor.bias, estimate, junk.normal(0.0, 1.0, N) if noise_row is None else noise_row,
            law.fp, law.ip, law_f, law_i, sent, rates, log_f, log_i,
        )  # fmt: skip
        primed = 1
        # the parts
        m = chain_motion(r[: kernel.BASE + 2 * N], chain.joint_x, chain.lateral, chain.centre_x, chain.com_x)
        tau_ext = twin.update(r[kernel.BASE + 2 * N :])
        row = log_f[k]
        assert row[0] == t and tuple(row[1:4]) == m[:3] and row[4] == m[3]
        assert out[:6] == (*m[:3], m[3], m[4], m[5])
        np.testing.assert_array_equal(row[layout.q], r[kernel.BASE : kernel.BASE + N])
        np.testing.assert_array_equal(row[layout.tau_ext], tau_ext)
        np.testing.assert_array_equal(row[layout.tau_motor], r[kernel.BASE + 2 * N :])
        np.testing.assert_array_equal(row[layout.setpoint], expected_sent)
        np.testing.assert_array_equal(row[layout.law], state.floats.ravel())
        np.testing.assert_array_equal(log_i[k], state.ints.ravel())
        state, theta = law.step(state, tau_ext)
        np.testing.assert_array_equal(law_f, state.floats)
        np.testing.assert_array_equal(law_i, state.ints)
        new_sent, new_rates = np.empty(N), np.empty(N)
        slew_limit(theta, expected_sent, scalars[1], scalars[2], DT, new_sent, new_rates)
        np.testing.assert_array_equal(sent, new_sent)
        np.testing.assert_array_equal(rates, new_rates)
        expected_sent = new_sent
        # the stability numbers
        q, qd = r[kernel.BASE : kernel.BASE + N], r[kernel.BASE + N : kernel.BASE + 2 * N]
        assert out[6] == np.abs(q).max() and out[7] == np.abs(qd).max()
        assert out[8] == pytest.approx(m[6] + sum(m[:3]) + q.sum() + qd.sum(), rel=1e-9, abs=1e-9)


def _centres_speeds(r: np.ndarray, chain: Chain):
    centres, coms, speeds = np.empty((N + 1, 3)), np.empty((N + 1, 3)), np.empty(N + 1)
    points(r[: kernel.BASE + 2 * N], chain.joint_x, chain.lateral, chain.centre_x, chain.com_x, centres, coms, speeds)
    return centres, speeds


@pytest.mark.parametrize(
    "edit",
    [
        lambda r: None,
        lambda r: r.__setitem__(kernel.BASE + 3, math.nan),  # a joint angle
        lambda r: r.__setitem__(kernel.BASE + N + 5, math.inf),  # a joint rate
        lambda r: r.__setitem__(kernel.BASE + 4, 2.0),  # a joint beyond its range
        lambda r: r.__setitem__(kernel.BASE + N + 2, 120.0),  # a joint at the speed clamp
        lambda r: r.__setitem__(7, 40.0),  # the base launched
        lambda r: r.__setitem__(1, 80.0),  # out of the world
        lambda r: r.__setitem__(2, -3.0),  # below the ground
        lambda r: r.__setitem__(0, math.nan),  # the base's position
    ],
)
def test_kernel_stability_numbers_give_check_stabilitys_verdict(edit):
    sensor_cfg = SensorConfig()
    params, law, state, chain, geometry, scalars, sensor, _ = setup(4, sensor_cfg)
    r = reading(np.random.default_rng(9))
    r[: 3] = (0.5, -0.3, 0.05)
    edit(r)
    layout = kernel.Layout(N, state.floats.size, state.ints.size)
    out = kernel.step(
        0, 0.0, 0.0, r, geometry, scalars, 0, sensor.bias, sensor.estimate.copy(), np.zeros(N), law.fp, law.ip,
        state.floats.copy(), state.ints.copy(), np.zeros(N), np.zeros(N), np.zeros((1, layout.width)),
        np.zeros((1, state.ints.size), dtype=np.int64),
    )  # fmt: skip
    centres, speeds = _centres_speeds(r, chain)
    q, qd = r[kernel.BASE : kernel.BASE + N], r[kernel.BASE + N : kernel.BASE + 2 * N]
    verdict = check_stability(q, qd, centres, speeds, CFG)
    assert stability_problem(out[6], out[7], out[8], out[3], out[4], out[5], CFG) == verdict


def test_layout_columns_tile_the_row():
    layout = kernel.Layout(16, 40, 30)
    cols = [layout.q, layout.tau_ext, layout.tau_motor, layout.setpoint, layout.law]
    assert cols[0].start == kernel.HEAD
    for a, b in zip(cols, cols[1:]):
        assert a.stop == b.start
    assert layout.law.stop == layout.width == kernel.HEAD + 4 * 16 + 40

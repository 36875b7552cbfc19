"""The trial loop's compiled step (`harness.sim.kernel.step`) against its parts, simulator-free.

Over a run of random readings the kernel must compute, to the bit, what the parts compute on
their own: the chain's `motion`, the sensor's `update`, `Law.step`, the robot's slew limit; its
log rows must hold the state before each step in their named fields; its stability numbers must
give `check_stability`'s verdict on the arrays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.config.schema import ExperimentConfig, SensorConfig, SnakeConfig
from harness.control.build import controller_params
from harness.control.law import Law, state_dtype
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
    law = Law.of(params)
    state = law.init()
    chain = Chain.of(CFG.snake)
    sensor = TorqueSensor.create(sensor_cfg, N, DT, np.random.default_rng(seed))
    twin = TorqueSensor.create(sensor_cfg, N, DT, np.random.default_rng(seed))
    return params, law, state, chain, sensor, twin


def test_records_hold_the_chain_the_sensor_the_law_and_the_command():
    sensor = TorqueSensor.create(SensorConfig(filter_time_constant_s=0.05, bias_std_nm=0.1), N, DT, np.random.default_rng(0))
    sensor.estimate[:] = np.arange(N)
    params = controller_params(CFG.snake, CFG.controller, "DS", DT)
    law = Law.of(params)
    state = law.init()
    sent = np.linspace(-0.5, 0.5, N)
    rec = kernel.records(CFG.snake, DT, sensor, law.record, state.planes, sent, 7)
    chain = Chain.of(CFG.snake)
    robot = rec.robot[0]
    assert np.array_equal(robot["joint_x"], chain.joint_x) and np.array_equal(robot["lateral"], chain.lateral)
    assert np.array_equal(robot["centre_x"], chain.centre_x) and np.array_equal(robot["com_x"], chain.com_x)
    assert (robot["dt"], robot["slew_step"], robot["joint_limit"]) == (DT, CFG.snake.speed_limit_rad_s * DT, CFG.snake.joint_limit_rad)
    s = rec.sensor[0]
    assert np.array_equal(s["bias"], sensor.bias) and np.array_equal(s["estimate"], sensor.estimate)
    assert (s["alpha"], bool(s["primed"]), bool(s["noisy"])) == (sensor.alpha, False, sensor.noise_std > 0)
    assert rec.law_params is law.record
    assert rec.law_state.tobytes() == state.planes.tobytes() and rec.law_state is not state.planes  # a copy
    assert np.array_equal(rec.command[0]["sent"], sent) and not rec.command[0]["rates"].any()
    assert rec.log.shape == (7,) and rec.log.dtype.names == kernel.LOG_FIELDS and rec.log["q"].shape == (7, N)
    assert rec.law_log.shape == (7, 2) and rec.law_log.dtype == state.planes.dtype


def test_an_empty_law_has_no_window_and_no_region():
    law = Law.of(controller_params(CFG.snake, CFG.controller, "DS", DT))
    state = law.init().planes.copy()
    state["amp"], state["absition"], state["region_absition"] = 0.3, 0.1, -0.2
    assert (state["window_id"] >= 0).any()
    out = kernel.empty_law(state)
    assert out is state  # in place
    for name in ("window_id", "mode", "next_id", "region_mode"):
        assert (state[name] == -1).all(), name
    for name in ("amp", "amp_rate", "absition", "region_absition"):
        assert (state[name] == 0.0).all(), name


def test_sensing_records_log_a_step_with_no_law():
    sensor = TorqueSensor.create(SensorConfig(filter_time_constant_s=0.05, bias_std_nm=0.1), N, DT, np.random.default_rng(2))
    twin = TorqueSensor.create(SensorConfig(filter_time_constant_s=0.05, bias_std_nm=0.1), N, DT, np.random.default_rng(2))
    sent = np.linspace(-0.2, 0.2, N)
    rec = kernel.sensing_records(CFG.snake, DT, sensor, sent, 3)
    assert rec.law_params is None and rec.law_state.shape == (2,) and rec.law_state.dtype == state_dtype(1, 1)  # the smallest state
    assert (rec.law_state["window_id"] == -1).all() and (rec.law_state["region_mode"] == -1).all()
    assert np.array_equal(rec.command[0]["sent"], sent) and rec.log.shape == (3,) and rec.law_log.shape == (3, 2)
    r = reading(np.random.default_rng(4))
    chain = Chain.of(CFG.snake)
    noise = sensor.next_noise()
    out = kernel.sense(1, DT, r, np.zeros(N) if noise is None else noise, rec.robot, rec.sensor, rec.law_state, rec.command, rec.log, rec.law_log)
    m = chain_motion(r[: kernel.BASE + 2 * N], chain.joint_x, chain.lateral, chain.centre_x, chain.com_x)
    assert out[:3] == m[:3]
    row = rec.log[1]
    np.testing.assert_array_equal(row["q"], r[kernel.BASE : kernel.BASE + N])
    np.testing.assert_array_equal(row["tau_ext"], twin.update(r[kernel.BASE + 2 * N :]))
    np.testing.assert_array_equal(row["setpoint"], sent)
    assert rec.law_log[1].tobytes() == rec.law_state.tobytes()


def reading(rng: np.random.Generator) -> np.ndarray:
    orn = rng.normal(size=4)
    base = np.concatenate([rng.normal(0.0, 1.0, 3), orn / np.linalg.norm(orn), rng.normal(0.0, 0.5, 6)])
    return np.concatenate([base, rng.uniform(-1.2, 1.2, N), rng.normal(0.0, 2.0, N), rng.normal(0.0, 3.0, N)])


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_kernel_step_is_its_parts_to_the_bit(noise):
    sensor_cfg = SensorConfig(noise_std_nm=noise, bias_std_nm=0.02, filter_time_constant_s=0.05)
    params, law, state, chain, sensor, twin = setup(3, sensor_cfg)
    rng = np.random.default_rng(17)
    junk = np.random.default_rng(5)  # the noise input when the sensor has none: it must be ignored
    steps = 200
    rec = kernel.records(CFG.snake, DT, sensor, law.record, state.planes, np.zeros(N), steps)
    sent, rates = rec.command[0]["sent"], rec.command[0]["rates"]
    expected_sent = np.zeros(N)
    robot = rec.robot[0]
    for k in range(steps):
        t = k * DT
        r = reading(rng)
        noise_row = sensor.next_noise()
        out = kernel.step(k, t, state.t, r, junk.normal(0.0, 1.0, N) if noise_row is None else noise_row, *rec)
        # the parts
        m = chain_motion(r[: kernel.BASE + 2 * N], chain.joint_x, chain.lateral, chain.centre_x, chain.com_x)
        tau_ext = twin.update(r[kernel.BASE + 2 * N :])
        row = rec.log[k]
        assert row["t"] == t and tuple(row["centroid"]) == m[:3] and row["top_speed"] == m[3]
        assert out[:6] == (*m[:3], m[3], m[4], m[5])
        np.testing.assert_array_equal(row["q"], r[kernel.BASE : kernel.BASE + N])
        np.testing.assert_array_equal(row["tau_ext"], tau_ext)
        np.testing.assert_array_equal(row["tau_motor"], r[kernel.BASE + 2 * N :])
        np.testing.assert_array_equal(row["setpoint"], expected_sent)
        assert rec.law_log[k].tobytes() == state.planes.tobytes()  # the state before the step
        assert bool(rec.sensor[0]["primed"])
        state, theta = law.step(state, tau_ext)
        assert rec.law_state.tobytes() == state.planes.tobytes()
        new_sent, new_rates = np.empty(N), np.empty(N)
        slew_limit(theta, expected_sent, robot["slew_step"], robot["joint_limit"], DT, new_sent, new_rates)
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
    params, law, state, chain, sensor, _ = setup(4, sensor_cfg)
    r = reading(np.random.default_rng(9))
    r[: 3] = (0.5, -0.3, 0.05)
    edit(r)
    out = kernel.step(0, 0.0, 0.0, r, np.zeros(N), *kernel.records(CFG.snake, DT, sensor, law.record, state.planes, np.zeros(N), 1))
    centres, speeds = _centres_speeds(r, chain)
    q, qd = r[kernel.BASE : kernel.BASE + N], r[kernel.BASE + N : kernel.BASE + 2 * N]
    verdict = check_stability(q, qd, centres, speeds, CFG)
    assert stability_problem(out[6], out[7], out[8], out[3], out[4], out[5], CFG) == verdict

"""The snake's URDF (parsed as XML, no simulator) and the joint torque sensor model (pure numpy)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from harness.config.schema import SensorConfig, SnakeConfig
from harness.robot.sensing import TorqueSensor
from harness.robot.urdf import link_lengths, snake_urdf, write_snake_urdf

DT = 1.0 / 60.0


def parse(cfg: SnakeConfig) -> ET.Element:
    return ET.fromstring(snake_urdf(cfg))


def floats(text: str) -> list[float]:
    return [float(v) for v in text.split()]


def joints(robot: ET.Element) -> list[ET.Element]:
    return robot.findall("joint")


def links(robot: ET.Element) -> list[ET.Element]:
    return robot.findall("link")


def collision_extent_x(link: ET.Element, radius: float) -> tuple[float, float]:
    """[min, max] x of a link's collision geometry in its own frame (the body lies along x)."""
    collision = link.find("collision")
    x0 = floats(collision.find("origin").get("xyz"))[0]
    geom = collision.find("geometry")
    if geom.find("capsule") is not None:
        half = float(geom.find("capsule").get("length")) / 2 + float(geom.find("capsule").get("radius"))
    elif geom.find("cylinder") is not None:
        half = float(geom.find("cylinder").get("length")) / 2
    else:
        half = float(geom.find("sphere").get("radius"))
    return x0 - half, x0 + half


# ------------------------------------------------------------------------------------ URDF ---
@pytest.mark.parametrize("modules", [16, 7])
@pytest.mark.parametrize("collision", ["capsule", "cylinder"])
def test_urdf_structure(modules, collision):
    cfg = SnakeConfig(modules=modules, collision=collision)
    robot = parse(cfg)
    js, ls = joints(robot), links(robot)
    assert len(js) == modules
    assert len(ls) == modules + 1
    assert all(j.get("type") == "revolute" for j in js)
    assert [link.get("name") for link in ls] == [f"link_{k}" for k in range(modules + 1)]
    assert [j.get("name") for j in js] == [f"joint_{k}" for k in range(modules)]
    # a serial chain: joint k connects link k (parent) to link k+1 (child)
    for k, j in enumerate(js):
        assert j.find("parent").get("link") == f"link_{k}"
        assert j.find("child").get("link") == f"link_{k + 1}"
        for link in ls:
            assert link.find("collision") is not None and link.find("inertial") is not None


@pytest.mark.parametrize("modules", [16, 7])
def test_axes_alternate_lateral_even_dorsal_odd(modules):
    robot = parse(SnakeConfig(modules=modules))
    for k, j in enumerate(joints(robot)):
        expected = [0.0, 0.0, 1.0] if k % 2 == 0 else [0.0, 1.0, 0.0]
        assert floats(j.find("axis").get("xyz")) == expected, f"joint_{k}"


def test_limits_effort_velocity_damping_from_config():
    cfg = SnakeConfig(modules=7, joint_limit_rad=1.2, torque_limit_nm=5.5, speed_limit_rad_s=3.1, joint_damping=0.25)
    for j in joints(parse(cfg)):
        limit = j.find("limit")
        assert float(limit.get("lower")) == pytest.approx(-1.2)
        assert float(limit.get("upper")) == pytest.approx(1.2)
        assert float(limit.get("effort")) == pytest.approx(5.5)
        assert float(limit.get("velocity")) == pytest.approx(3.1)
        assert float(j.find("dynamics").get("damping")) == pytest.approx(0.25)


def test_default_limits_are_the_sea_snake():
    for j in joints(parse(SnakeConfig())):
        limit = j.find("limit")
        assert float(limit.get("upper")) == pytest.approx(math.pi / 2)
        assert float(limit.get("lower")) == pytest.approx(-math.pi / 2)
        assert float(limit.get("effort")) == pytest.approx(7.0)
        assert float(limit.get("velocity")) == pytest.approx(2.2)


@pytest.mark.parametrize(
    "overrides",
    [{}, {"modules": 7}, {"modules": 9, "module_mass_kg": 0.3, "end_cap_mass_kg": 0.0}],
)
def test_total_mass_matches_config(overrides):
    cfg = SnakeConfig(**overrides)
    total = sum(float(link.find("inertial/mass").get("value")) for link in links(parse(cfg)))
    assert total == pytest.approx(cfg.mass_kg, abs=1e-5)
    assert all(float(link.find("inertial/mass").get("value")) > 0 for link in links(parse(cfg)))


def test_default_robot_is_3_66_kg_and_1_17_m():
    cfg = SnakeConfig()
    total = sum(float(link.find("inertial/mass").get("value")) for link in links(parse(cfg)))
    assert total == pytest.approx(3.66, abs=1e-4)
    assert cfg.length_m == pytest.approx(1.17, abs=1e-4)


@pytest.mark.parametrize("modules", [16, 7])
@pytest.mark.parametrize("collision", ["capsule", "cylinder"])
def test_total_length_matches_config(modules, collision):
    """Lying straight, the collision shapes span exactly the configured length, head to tail."""
    cfg = SnakeConfig(modules=modules, collision=collision)
    robot = parse(cfg)
    radius = cfg.diameter_m / 2
    joint_x = np.cumsum([floats(j.find("origin").get("xyz"))[0] for j in joints(robot)])
    frame_x = np.concatenate([[0.0], joint_x])  # link k+1's frame sits at joint k; link 0's at joint 0
    lo = min(frame_x[k] + collision_extent_x(link, radius)[0] for k, link in enumerate(links(robot)))
    hi = max(frame_x[k] + collision_extent_x(link, radius)[1] for k, link in enumerate(links(robot)))
    assert hi - lo == pytest.approx(cfg.length_m, abs=1e-5)
    assert sum(link_lengths(cfg)) == pytest.approx(cfg.length_m, abs=1e-12)
    # joints one module apart
    assert np.diff(joint_x) == pytest.approx(np.full(modules - 1, cfg.module_length_m), abs=1e-6)


def test_inertias_positive():
    for link in links(parse(SnakeConfig())):
        inertia = link.find("inertial/inertia")
        assert all(float(inertia.get(a)) > 0 for a in ("ixx", "iyy", "izz"))


def test_write_snake_urdf_names_file_by_content(tmp_path):
    a = SnakeConfig()
    b = SnakeConfig(modules=7)
    c = SnakeConfig(joint_damping=0.2)
    path_a = write_snake_urdf(a, tmp_path)
    assert path_a.exists() and path_a.parent == tmp_path
    assert path_a.read_text() == snake_urdf(a)
    assert write_snake_urdf(SnakeConfig(), tmp_path) == path_a  # same config -> same path
    path_b, path_c = write_snake_urdf(b, tmp_path), write_snake_urdf(c, tmp_path)
    assert len({path_a, path_b, path_c}) == 3  # different configs -> different paths
    assert path_b.read_text() == snake_urdf(b)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in (path_a, path_b, path_c))
    # skin/sensor fields do not change the URDF text, so they share the file
    assert write_snake_urdf(SnakeConfig(sensor=SensorConfig(noise_std_nm=0.3)), tmp_path) == path_a


def test_write_snake_urdf_creates_directory(tmp_path):
    target = tmp_path / "a" / "b"
    path = write_snake_urdf(SnakeConfig(), target)
    assert path.parent == target and path.exists()


# ---------------------------------------------------------------------------------- sensor ---
def sensor(n=4, noise=0.0, bias=0.0, tc=0.0, dt=DT, seed=0) -> TorqueSensor:
    cfg = SensorConfig(noise_std_nm=noise, bias_std_nm=bias, filter_time_constant_s=tc)
    return TorqueSensor.create(cfg, n, dt, np.random.default_rng(seed))


def test_sign_is_minus_motor_torque():
    """tau_ext > 0 when the environment pushes toward larger angles, i.e. the motor holds with < 0."""
    s = sensor()
    tau_motor = np.array([1.5, -0.7, 0.0, 6.9])
    assert s.update(tau_motor) == pytest.approx(-tau_motor)
    assert s.update(-tau_motor) == pytest.approx(tau_motor)  # no filter: follows at once


def test_no_bias_by_default_and_no_filter_when_tc_zero():
    s = sensor(tc=0.0)
    assert s.alpha == 1.0
    assert np.all(s.bias == 0.0)
    for value in (0.0, 2.0, -3.0, 0.5):
        assert s.update(np.full(4, value)) == pytest.approx(np.full(4, -value))


def test_bias_drawn_from_the_given_generator():
    n = 8
    first = sensor(n=n, bias=0.3, seed=11).bias
    again = sensor(n=n, bias=0.3, seed=11).bias
    other = sensor(n=n, bias=0.3, seed=12).bias
    assert np.array_equal(first, again)
    assert not np.allclose(first, other)
    assert np.all(first != 0.0)
    # the draw consumes the generator it was given
    rng = np.random.default_rng(11)
    TorqueSensor.create(SensorConfig(bias_std_nm=0.3), n, DT, rng)
    assert rng.random() != np.random.default_rng(11).random()
    # and it is what the reading adds: -(tau + 0) + bias
    s = sensor(n=n, bias=0.3, seed=11)
    assert s.update(np.zeros(n)) == pytest.approx(first)
    assert s.update(np.ones(n)) == pytest.approx(first - 1.0)


def test_bias_std_roughly_right():
    bias = sensor(n=4000, bias=0.2, seed=3).bias
    assert np.std(bias) == pytest.approx(0.2, rel=0.06)
    assert abs(np.mean(bias)) < 0.02


def test_noise_std_roughly_right_and_zero_mean():
    s = sensor(n=16, noise=0.05, tc=0.0, seed=5)
    samples = np.array([s.update(np.zeros(16)).copy() for _ in range(2000)])
    assert np.std(samples) == pytest.approx(0.05, rel=0.04)
    assert abs(np.mean(samples)) < 0.002
    # independent readings (no filter): lag-1 autocorrelation near 0
    x = samples[:, 0] - samples[:, 0].mean()
    assert abs(np.dot(x[1:], x[:-1]) / np.dot(x, x)) < 0.1


def test_same_seed_same_noise_different_seed_different():
    a, b, c = sensor(noise=0.05, seed=1), sensor(noise=0.05, seed=1), sensor(noise=0.05, seed=2)
    ra = [a.update(np.zeros(4)).copy() for _ in range(5)]
    rb = [b.update(np.zeros(4)).copy() for _ in range(5)]
    rc = [c.update(np.zeros(4)).copy() for _ in range(5)]
    assert np.array_equal(np.array(ra), np.array(rb))
    assert not np.allclose(np.array(ra), np.array(rc))


@pytest.mark.parametrize("tc, dt", [(0.05, 1.0 / 60.0), (0.5, 0.01), (0.2, 1.0 / 240.0)])
def test_lowpass_step_response_time_constant(tc, dt):
    s = sensor(n=1, tc=tc, dt=dt)
    assert s.alpha == pytest.approx(1.0 - math.exp(-dt / tc))
    assert s.update(np.zeros(1))[0] == 0.0  # first reading primes the filter
    steps = int(round(5 * tc / dt))
    response = np.array([s.update(np.array([-1.0]))[0] for _ in range(steps)])  # tau_ext steps to +1
    t = dt * np.arange(1, steps + 1)
    # exact first-order response sampled at the readings
    assert response == pytest.approx(1.0 - np.exp(-t / tc), abs=1e-9)
    # reaches 1 - 1/e at t = tc (within one reading)
    t63 = t[np.argmax(response >= 1.0 - math.exp(-1.0))]
    assert abs(t63 - tc) <= dt + 1e-12
    assert np.all(np.diff(response) > 0) and response[-1] == pytest.approx(1.0, abs=0.01)


def test_first_reading_primes_without_lag():
    s = sensor(n=2, tc=0.5)
    assert s.update(np.array([-2.0, 3.0])) == pytest.approx([2.0, -3.0])


def test_lowpass_reduces_noise_by_the_first_order_factor():
    tc, noise = 0.05, 0.05
    s = sensor(n=32, noise=noise, tc=tc, seed=7)
    samples = np.array([s.update(np.zeros(32)).copy() for _ in range(3000)])[100:]
    alpha = s.alpha
    expected = noise * math.sqrt(alpha / (2.0 - alpha))  # stationary std of an EMA of white noise
    assert np.std(samples) == pytest.approx(expected, rel=0.08)
    assert np.std(samples) < noise

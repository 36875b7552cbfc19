"""The MuJoCo model of a trial: the snake of `SnakeConfig` and the world of a `WorldRecipe`, as
MJCF text (docs/MODEL.md, "MuJoCo").

The same robot as the URDF (`harness.robot.urdf`): N + 1 links with the same lengths, masses,
inertias (solid cylinders at the link centres) and capsules, hinge joints at the same places on
alternating axes (even: local z, lateral; odd: local y, dorsal) with the same range and viscous
damping. Body `link_0` has its frame at its centre (where PyBullet reports the base), so its
free joint gives the kernel's base pose directly; every other link's frame is at its proximal
joint, x along the body, as in the URDF.

The world from the recipe: the ground as a plane (top at z = 0), the (frozen) rocks as static
convex meshes at their recipe poses, pegs as static cylinders. Loose rocks are not modelled
(the config refuses `world.freeze: false` with `engine: mujoco`).

Contacts (PyBullet's model, as close as MuJoCo expresses it):
- Friction. Bullet multiplies the two bodies' coefficients; MuJoCo takes one geom's. Every
  obstacle geom carries the product skin x obstacle and a higher `priority`, so its coefficient,
  `solref` and `solimp` are the ones MuJoCo uses on its contacts with the robot. Robot-robot
  contacts get skin x skin (the robot's own geoms).
- The skin's anisotropy (friction along the body `along_ratio` times that across) needs a
  contact frame aligned with the link. MuJoCo's capsule-plane contact has its first tangent on
  the capsule's axis, so each link touches the ground through an explicit `<pair>` with friction
  (along, across); contacts with meshes and cylinders have no such frame, so on rocks and pegs
  the skin is isotropic at the across-body coefficient (`docs/MODEL.md` gives the measured
  effect).
- The compliant skin (`contact_stiffness_n_m` k, `contact_damping_n_s_m` c): MuJoCo's soft
  contact in its direct form, `solref = (-k / m, -c / m)` with m one module's mass (MuJoCo's
  reference acceleration is per unit mass), impedance a constant 0.99.
- Spinning and rolling friction are not modelled (`condim` 3: Bullet's spinning friction of
  0.001 m torques at most 1 mN m per newton of normal force).

The servo (Bullet's position motor, `harness.robot.snake`): Bullet's motor makes the joint's
velocity v_t + kp_b (q_t - q) / h within one physics step h (kp_b = `position_gain`, v_t the
feed-forward rate, `velocity_gain` 1), up to the torque limit. A MuJoCo position actuator with
damping kv (implicit under `implicitfast`) and stiffness kp = kv kp_b / h, driven at
ctrl = q_t + v_t h / kp_b, asks for the same velocity, kv (v* - qd), force-limited at the torque
limit; kv is matched to Bullet's step response (`SERVO_DAMPING`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.config.schema import ExperimentConfig
from harness.robot.urdf import joint_offsets, link_centres, link_lengths, link_masses, urdf_number
from harness.worlds.bodies import GROUND_COLOR, PEG_COLOR
from harness.worlds.recipe import WorldRecipe

SERVO_DAMPING = 2.5
"""kv of the joint servo [N m s/rad], chosen by one rule before any trial compared the engines:
the value of {0.1, 0.2, 0.5, 1, 2, 2.5, 3, 3.5, 4, 5, 8, 12} whose step response is closest to
Bullet's motor (the robot floating without gravity, a 0.3 rad step at joint 8 (lateral) and at
joint 7 (dorsal), RMS over 0.5 s; `benchmarks/engines.py`): 2.5 (RMS 0.0096 and 0.0092 rad; 3:
0.0107 and 0.0103; 5: 0.022; 12: 0.055). MuJoCo keeps kv in its implicit step even while the
force is clamped at the torque limit, so a larger kv slows the clamped servo (0.3 rad is reached
in 83 ms by Bullet's motor and by kv 2.5, in 105 ms at kv 12), and kv 500 made the robot
bounce off the ground. MuJoCo 3.5 dropped that damping, without which this servo is unstable;
from 3.5 on the engine writes 3.3's integration out (`harness.sim.clamped.clamped_damping`)."""
IMPEDANCE = 0.99
"""The soft contacts' constant impedance d (solimp dmin = dmax)."""
GRAVITY = (0.0, 0.0, -9.81)
ROBOT, OBSTACLE = "link_", "obstacle_"


@dataclass(frozen=True)
class Names:
    """Names of the model's parts: joints and actuators `joint_k`, bodies and geoms `link_k`,
    obstacle geoms `obstacle_i` (rocks, then pegs), the ground `ground`."""

    joints: tuple[str, ...]
    links: tuple[str, ...]
    obstacles: tuple[str, ...]


def _f(x: float) -> str:
    return repr(float(x))


def _v(values) -> str:
    return " ".join(map(repr, np.asarray(values, dtype=float).ravel().tolist()))


def contact_solref(stiffness: float, damping: float, mass: float, h: float) -> tuple[float, float]:
    """(time constant [s], damping ratio) of MuJoCo's soft contact for a spring-damper of
    stiffness [N/m] and damping [N s/m] on `mass` [kg], the time constant no shorter than 2 h
    (module docstring: MuJoCo's stability bound at step h)."""
    k, b = stiffness / mass, damping / mass  # per unit mass, as MuJoCo's reference acceleration
    d = IMPEDANCE
    timeconst = 2.0 / (d * b) if b > 0 else 2.0 * h
    ratio = 1.0 / (d * timeconst * k**0.5)
    return max(timeconst, 2.0 * h), ratio


def _solref(stiffness: float, damping: float, mass: float, h: float) -> str:
    return _v(contact_solref(stiffness, damping, mass, h))


def snake_xml(cfg: ExperimentConfig, ground_friction: float, servo_damping: float = SERVO_DAMPING) -> tuple[str, str, str]:
    """(bodies, ground pairs, actuators) of the robot: MJCF fragments; ground_friction: the
    ground's coefficient, which multiplies the skin's on the pairs; servo_damping: the servo's kv
    (the model's, or another for the rule that chose it, `harness.sim.servo`)."""
    snake = cfg.snake
    h = 1.0 / cfg.trial.physics_rate_hz
    radius = urdf_number(snake.diameter_m / 2)
    lengths, masses, centres = link_lengths(snake), link_masses(snake), link_centres(snake)
    offsets = joint_offsets(snake)
    skin = snake.skin
    solref = _solref(skin.contact_stiffness_n_m, skin.contact_damping_n_s_m, snake.module_mass_kg, h)
    solimp = _v((IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0))
    contype, conaffinity = (6, 5) if snake.self_collision else (2, 1)
    limit_imp = _v((0.99, 0.999, 0.001, 0.5, 2.0))
    self_friction = skin.friction * skin.friction
    bodies = []
    for k, (length, mass, centre) in enumerate(zip(lengths, masses, centres)):
        length, mass, centre = urdf_number(length), urdf_number(mass), urdf_number(centre)
        c = 0.0 if k == 0 else centre  # link_0's frame is at its centre
        axial = mass * radius**2 / 2
        transverse = mass * (3 * radius**2 + length**2) / 12
        if snake.collision == "capsule" and length > snake.diameter_m:
            shape = f'type="capsule" size="{_f(radius)} {_f((length - 2 * radius) / 2)}" pos="{_f(c)} 0 0" zaxis="1 0 0"'
        elif snake.collision == "capsule":
            shape = f'type="sphere" size="{_f(radius)}" pos="{_f(c)} 0 0"'
        else:
            shape = f'type="cylinder" size="{_f(radius)} {_f(length / 2)}" pos="{_f(c)} 0 0" zaxis="1 0 0"'
        if k == 0:
            head = f'<body name="{ROBOT}0" pos="0 0 1"><freejoint name="base"/>'
        else:
            x = urdf_number(lengths[0] / 2) if k == 1 else urdf_number(offsets[k - 1])
            axis = "0 0 1" if (k - 1) % 2 == 0 else "0 1 0"
            head = (
                f'<body name="{ROBOT}{k}" pos="{_f(x)} 0 0">'
                f'<joint name="joint_{k - 1}" type="hinge" axis="{axis}" range="{_f(-snake.joint_limit_rad)} {_f(snake.joint_limit_rad)}" '
                f'limited="true" damping="{_f(snake.joint_damping)}" solreflimit="{_f(2 * h)} 1" solimplimit="{limit_imp}"/>'
            )
        bodies.append(
            head
            + f'<inertial pos="{_f(c)} 0 0" mass="{_f(mass)}" diaginertia="{_f(axial)} {_f(transverse)} {_f(transverse)}"/>'
            + f'<geom name="{ROBOT}{k}" {shape} contype="{contype}" conaffinity="{conaffinity}" condim="3" '
            f'friction="{_f(self_friction)} 0 0" solref="{solref}" solimp="{solimp}" rgba="0.85 0.35 0.1 1"/>'
        )
    body_xml = "".join(bodies) + "</body>" * len(bodies)
    across = skin.friction * ground_friction
    along = across * skin.along_ratio
    pairs = "".join(
        f'<pair geom1="{ROBOT}{k}" geom2="ground" condim="3" friction="{_f(along)} {_f(across)} 0 0 0" solref="{solref}" solimp="{solimp}"/>'
        for k in range(len(lengths))
    )
    kp_b = snake.actuator.position_gain
    kv = servo_damping
    actuators = "".join(
        f'<position name="joint_{j}" joint="joint_{j}" kp="{_f(kv * kp_b / h)}" kv="{_f(kv)}" forcelimited="true" '
        f'forcerange="{_f(-snake.torque_limit_nm)} {_f(snake.torque_limit_nm)}"/>'
        for j in range(snake.modules)
    )
    return body_xml, pairs, actuators


def model_xml(
    cfg: ExperimentConfig, recipe: WorldRecipe, ground_half_size_m: float, cone: str = "elliptic", servo_damping: float = SERVO_DAMPING
) -> tuple[str, Names]:
    """The whole model as MJCF text, and the names of its parts. cone: MuJoCo's friction cone,
    elliptic (Coulomb's law with the skin's two coefficients, the model) or pyramidal (the
    agreement test's: a diamond |f1| / mu1 + |f2| / mu2 <= N, docs/MODEL.md, "MuJoCo");
    servo_damping: the servo's kv (`snake_xml`)."""
    snake = cfg.snake
    skin = snake.skin
    h = 1.0 / cfg.trial.physics_rate_hz
    bodies, pairs, actuators = snake_xml(cfg, recipe.ground_friction, servo_damping)
    solref = _solref(skin.contact_stiffness_n_m, skin.contact_damping_n_s_m, snake.module_mass_kg, h)
    solimp = _v((IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0))
    mu = skin.friction * recipe.obstacle_friction
    obstacle_attrs = f'contype="1" conaffinity="2" condim="3" priority="1" friction="{_f(mu)} 0 0" solref="{solref}" solimp="{solimp}"'
    if recipe.n_rocks and not recipe.rock_static:
        raise ValueError("mjcf: loose rocks (world.freeze: false) are not modelled in MuJoCo")
    assets, world, obstacles = [], [], []
    for i, (vertices, position, orientation) in enumerate(zip(recipe.rock_vertices, recipe.rock_positions, recipe.rock_orientations)):
        name = f"{OBSTACLE}{len(obstacles)}"
        assets.append(f'<mesh name="rock_{i}" vertex="{_v(np.asarray(vertices, dtype=float).ravel())}"/>')
        x, y, z, w = (float(v) for v in orientation)
        color = _v(recipe.rock_colors[i]) if len(recipe.rock_colors) > i else "0.5 0.5 0.5 1"
        world.append(f'<geom name="{name}" type="mesh" mesh="rock_{i}" {obstacle_attrs} rgba="{color}" pos="{_v(position)}" quat="{_v((w, x, y, z))}"/>')
        obstacles.append(name)
    radius, height = recipe.peg_diameter_m / 2, recipe.peg_height_m
    for x, y in np.asarray(recipe.peg_positions, dtype=float).reshape(-1, 2):
        name = f"{OBSTACLE}{len(obstacles)}"
        world.append(f'<geom name="{name}" type="cylinder" size="{_f(radius)} {_f(height / 2)}" pos="{_f(x)} {_f(y)} {_f(height / 2)}" {obstacle_attrs} rgba="{_v(PEG_COLOR)}"/>')
        obstacles.append(name)
    xml = (
        '<mujoco model="harness">'
        '<compiler angle="radian" autolimits="true" boundmass="0" boundinertia="0"/>'
        f'<option timestep="{_f(h)}" gravity="{_v(GRAVITY)}" integrator="implicitfast" cone="{cone}"/>'
        '<size memory="64M"/>'
        f"<asset>{''.join(assets)}</asset>"
        "<worldbody>"
        f'<geom name="ground" type="plane" size="{_f(ground_half_size_m)} {_f(ground_half_size_m)} 1" contype="0" conaffinity="0" rgba="{_v(GROUND_COLOR)}"/>'
        f"{''.join(world)}{bodies}"
        "</worldbody>"
        f"<contact>{pairs}</contact>"
        f"<actuator>{actuators}</actuator>"
        "</mujoco>"
    )
    names = Names(
        joints=tuple(f"joint_{j}" for j in range(snake.modules)),
        links=tuple(f"{ROBOT}{k}" for k in range(snake.modules + 1)),
        obstacles=tuple(obstacles),
    )
    return xml, names

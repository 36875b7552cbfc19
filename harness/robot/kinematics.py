"""Forward kinematics of the snake's chain, compiled: link centres and speeds from the base's
state and the joints' (no simulator calls).

The trial needs, at every control step, the links' centroid, the fastest link, and the link
centres farthest out and lowest (`Snake.motion`). PyBullet's `getLinkStates` gives them, at
about 0.1 ms per call for 16 links (it builds eight tuples per link); the chain's kinematics
from the base pose and velocity and the joint angles and rates, which the trial reads anyway,
costs a few microseconds. The two agree to rounding (tests/integration/test_snake.py).

The chain (`harness.robot.urdf`): link k + 1 hangs at joint k, at x_k along link k's frame
(x_0 = 0, x_k = one module); joint k turns about z (k even, lateral) or y (k odd, dorsal) of its
frames. The base (link 0) is reported at its centre of mass c_0 on its frame's x axis. With R_k
the world orientation of link k's frame, o_k its origin and q_k, qd_k joint k's angle and rate:

    o_0 = p_base - R_0 (c_0, 0, 0)
    R_{k+1} = R_k Rot(axis_k, q_k),       o_{k+1} = o_k + R_k (x_k, 0, 0)
    centre_{k+1} = o_{k+1} + R_{k+1} (centre_x_{k+1}, 0, 0)       (the link's geometric centre)
    com_{k+1}    = o_{k+1} + R_{k+1} (com_x_{k+1}, 0, 0)          (as the URDF writes it)
    w_{k+1} = w_k + qd_k R_k axis_k
    v_{k+1} = v_k + w_k x (o_{k+1} - com_k) + w_{k+1} x (com_{k+1} - o_{k+1})

with w_0, v_0 the base's angular velocity and centre-of-mass velocity: v_k is link k's
centre-of-mass velocity, the one `getLinkStates` reports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from harness.config.schema import SnakeConfig
from harness.robot.urdf import joint_offsets, link_centres, urdf_number


@dataclass(frozen=True)
class Chain:
    """The chain's geometry for `motion` (N joints)."""

    joint_x: np.ndarray  # (N,) x of joint k in link k's frame [m]
    lateral: np.ndarray  # (N,) 1.0 where joint k turns about z, 0.0 where about y
    centre_x: np.ndarray  # (N + 1,) x of each link's centre in its frame [m] (base: 0, it is reported there)
    com_x: np.ndarray  # (N + 1,) x of each link's centre of mass in its frame [m], as in the URDF

    @classmethod
    def of(cls, cfg: SnakeConfig) -> "Chain":
        centres = link_centres(cfg)
        return cls(
            joint_x=np.array([urdf_number(x) for x in joint_offsets(cfg)]),
            lateral=(np.arange(cfg.modules) % 2 == 0).astype(float),
            centre_x=np.array([0.0] + centres[1:]),
            com_x=np.array([urdf_number(c) for c in centres]),
        )


def points(state, joint_x, lateral, centre_x, com_x, centres, coms, speeds):  # pragma: no cover (compiled)
    """The chain's kinematics (module docstring) into centres (N + 1, 3) [m], coms (N + 1, 3) [m]
    and speeds (N + 1,) [m/s] (the centre-of-mass speeds), base first. state = (base position
    (3), orientation (x, y, z, w), linear velocity (3), angular velocity (3), q (N), qd (N))."""
    n = joint_x.size
    px, py, pz = state[0], state[1], state[2]
    qx, qy, qz, qw = state[3], state[4], state[5], state[6]
    vx, vy, vz = state[7], state[8], state[9]
    wx, wy, wz = state[10], state[11], state[12]
    # R_0 from the quaternion: columns (ax, ay, az), (bx, by, bz), (cx, cy, cz)
    ax, ay, az = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + qz * qw), 2.0 * (qx * qz - qy * qw)
    bx, by, bz = 2.0 * (qx * qy - qz * qw), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz + qx * qw)
    cx, cy, cz = 2.0 * (qx * qz + qy * qw), 2.0 * (qy * qz - qx * qw), 1.0 - 2.0 * (qx * qx + qy * qy)
    mx, my, mz = px, py, pz  # centre of mass of the current link
    ox, oy, oz = px - com_x[0] * ax, py - com_x[0] * ay, pz - com_x[0] * az  # link_0's frame
    centres[0, 0], centres[0, 1], centres[0, 2] = px, py, pz
    coms[0, 0], coms[0, 1], coms[0, 2] = px, py, pz
    speeds[0] = math.sqrt(vx * vx + vy * vy + vz * vz)
    for k in range(n):
        # joint k's origin, and the velocity of that point as part of link k
        x = joint_x[k]
        ox, oy, oz = ox + x * ax, oy + x * ay, oz + x * az
        rx, ry, rz = ox - mx, oy - my, oz - mz
        vx, vy, vz = vx + (wy * rz - wz * ry), vy + (wz * rx - wx * rz), vz + (wx * ry - wy * rx)
        angle = state[13 + k]
        c, s = math.cos(angle), math.sin(angle)
        rate = state[13 + n + k]
        if lateral[k]:  # about z: w += qd R_k z, then R_{k+1} = R_k Rot(z, q)
            wx, wy, wz = wx + rate * cx, wy + rate * cy, wz + rate * cz
            ax, ay, az, bx, by, bz = c * ax + s * bx, c * ay + s * by, c * az + s * bz, c * bx - s * ax, c * by - s * ay, c * bz - s * az
        else:  # about y
            wx, wy, wz = wx + rate * bx, wy + rate * by, wz + rate * bz
            ax, ay, az, cx, cy, cz = c * ax - s * cx, c * ay - s * cy, c * az - s * cz, s * ax + c * cx, s * ay + c * cy, s * az + c * cz
        d = com_x[k + 1]
        mx, my, mz = ox + d * ax, oy + d * ay, oz + d * az
        rx, ry, rz = mx - ox, my - oy, mz - oz
        vx, vy, vz = vx + (wy * rz - wz * ry), vy + (wz * rx - wx * rz), vz + (wx * ry - wy * rx)
        coms[k + 1, 0], coms[k + 1, 1], coms[k + 1, 2] = mx, my, mz
        speeds[k + 1] = math.sqrt(vx * vx + vy * vy + vz * vz)
        e = centre_x[k + 1]
        centres[k + 1, 0], centres[k + 1, 1], centres[k + 1, 2] = ox + e * ax, oy + e * ay, oz + e * az


points = njit(cache=True)(points)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def reduce(centres, speeds):  # pragma: no cover (compiled)
    """(centroid x, y, z [m], top speed [m/s], farthest planar distance of a centre from the
    world's z axis [m], lowest centre z [m], sum of the speeds [m/s]) of `points`' output."""
    m = speeds.size
    sx = sy = sz = total = 0.0
    top, farthest, lowest = speeds[0], -1.0, math.inf
    for k in range(m):
        x, y, z = centres[k, 0], centres[k, 1], centres[k, 2]
        sx += x
        sy += y
        sz += z
        r = x * x + y * y
        if r > farthest:
            farthest = r
        if z < lowest:
            lowest = z
        total += speeds[k]
        if speeds[k] > top:
            top = speeds[k]
    far = math.sqrt(farthest) if farthest >= 0.0 else math.nan  # no centre compared: NaN, also uncompiled
    return sx / m, sy / m, sz / m, top, far, lowest, total


reduce = njit(cache=True)(reduce)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def motion(state, joint_x, lateral, centre_x, com_x):  # pragma: no cover (compiled)
    """`points` reduced (`reduce`)."""
    m = joint_x.size + 1
    centres, coms, speeds = np.empty((m, 3)), np.empty((m, 3)), np.empty(m)
    points(state, joint_x, lateral, centre_x, com_x, centres, coms, speeds)
    return reduce(centres, speeds)


motion = njit(cache=True)(motion)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)

"""Creating world bodies in a PyBullet client: ground, rocks, pegs.

Every function takes the client explicitly (a `BulletClient`), never the module-global one. The
same `add_rock` serves the private settling client and the trial client, so a rock's collision
geometry, mass and inertia are identical in both.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

import numpy as np
from harness.core.bullet import pybullet
from harness.core.bullet import bullet_client
from harness.worlds.tiles import spatial_tiles

GROUND_COLOR = (0.62, 0.60, 0.52, 1.0)
"""RGBA of the ground's visual box."""
PEG_COLOR = (0.35, 0.38, 0.45, 1.0)
"""RGBA of the pegs."""
GROUND_VISUAL_THICKNESS_M = 0.01
"""Thickness of the ground's visual box, its top face at z = 0 [m]."""


def add_ground(client: bullet_client.BulletClient, friction: float, visual_half_size_m: Optional[float]) -> int:
    """Infinite collision plane with its top at z = 0, static, with lateral `friction` [-].

    visual_half_size_m: half side of the square visual box drawn under the plane [m]; None = no
    visual (only for private clients that never render: the EGL renderer needs one).
    """
    collision = client.createCollisionShape(pybullet.GEOM_PLANE, planeNormal=[0, 0, 1])
    visual = -1
    if visual_half_size_m is not None:
        half_t = GROUND_VISUAL_THICKNESS_M / 2
        visual = client.createVisualShape(
            pybullet.GEOM_BOX,
            halfExtents=[visual_half_size_m, visual_half_size_m, half_t],
            visualFramePosition=[0, 0, -half_t],
            rgbaColor=list(GROUND_COLOR),
        )
    ground = client.createMultiBody(
        baseMass=0, baseCollisionShapeIndex=collision, baseVisualShapeIndex=visual, basePosition=[0, 0, 0]
    )
    client.changeDynamics(ground, -1, lateralFriction=friction, restitution=0.0)
    return ground


def add_rock(
    client: bullet_client.BulletClient,
    vertices: np.ndarray,
    mass: float,
    inertia: Sequence[float],
    position: Sequence[float],
    orientation: Sequence[float],
    friction: float,
    static: bool,
    visual_obj: Optional[Path] = None,
    color: Sequence[float] = (0.5, 0.5, 0.5, 1.0),
) -> int:
    """One convex rock as a single rigid body with maximal coordinates (cheap per step).

    vertices: (n, 3) hull vertices in the body frame (centre of mass at the origin, principal
    axes) [m]; mass [kg]; inertia: principal moments [kg m^2]; position [m] and orientation
    [x, y, z, w] of the body frame; friction: lateral coefficient [-]. static=True builds it with
    mass 0 (never moves). visual_obj: OBJ file of the same hull for renderers, None = no visual.
    Loose rocks never sleep, so stepping stays deterministic.
    """
    collision = client.createCollisionShape(pybullet.GEOM_MESH, vertices=np.asarray(vertices).tolist())
    visual = -1
    if visual_obj is not None:
        visual = client.createVisualShape(
            pybullet.GEOM_MESH, fileName=str(visual_obj), meshScale=[1, 1, 1], rgbaColor=list(color)
        )
    body = client.createMultiBody(
        baseMass=0.0 if static else float(mass),
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=list(position),
        baseOrientation=list(orientation),
        useMaximalCoordinates=True,
    )
    client.changeDynamics(body, -1, lateralFriction=friction, restitution=0.0)
    if not static:
        # For maximal-coordinate bodies PyBullet 3.2.7 zeroes the mass when localInertiaDiagonal is
        # changed without it, so the mass is passed again in the same call.
        client.changeDynamics(
            body,
            -1,
            mass=float(mass),
            localInertiaDiagonal=[float(i) for i in inertia],
            activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
        )
    return body


def add_pegs(
    client: bullet_client.BulletClient, positions: np.ndarray, diameter_m: float, height_m: float, friction: float
) -> list[int]:
    """Static vertical cylinders standing on z = 0 at (n, 2) `positions` [m], grouped into tiles of
    neighbouring pegs (`spatial_tiles`), one static body per tile; returns the tiles' body ids."""
    radius = diameter_m / 2
    positions = np.asarray(positions, dtype=np.float64)
    ids = []
    for tile in spatial_tiles(positions):
        pegs = positions[tile]
        centre = pegs.mean(axis=0)
        frames = [[float(x), float(y), 0.0] for x, y in pegs - centre]
        k = len(pegs)
        collision = client.createCollisionShapeArray(
            [pybullet.GEOM_CYLINDER] * k, radii=[radius] * k, lengths=[height_m] * k, collisionFramePositions=frames
        )
        visual = client.createVisualShapeArray(
            [pybullet.GEOM_CYLINDER] * k,
            radii=[radius] * k,
            lengths=[height_m] * k,
            visualFramePositions=frames,
            rgbaColors=[list(PEG_COLOR)] * k,
        )
        ids.append(_static_tile(client, collision, visual, [float(centre[0]), float(centre[1]), height_m / 2], friction))
    return ids


def add_static_rock_tiles(
    client: bullet_client.BulletClient,
    objs: Sequence[Path],
    positions: np.ndarray,
    orientations: np.ndarray,
    friction: float,
    colors: np.ndarray,
) -> list[int]:
    """Frozen rocks as static tiles of neighbouring rocks (`spatial_tiles`), one body per tile;
    returns the tiles' body ids.

    objs: one OBJ file per rock, its hull in the rock's body frame; positions (n, 3) [m] and
    orientations (n, 4) [x, y, z, w] of the rock frames; colors (n, 4) RGBA. PyBullet makes each
    shape the convex hull of its OBJ's vertices, the same hull `add_rock` builds from vertices
    (the OBJ text rounds vertices by at most 1e-8 m). Shapes read from files also avoid the
    memory PyBullet keeps per collision shape created from vertices.
    """
    positions = np.asarray(positions, dtype=np.float64)
    ids = []
    for tile in spatial_tiles(positions[:, :2]):
        centre = positions[tile].mean(axis=0)
        k = len(tile)
        files = [str(objs[i]) for i in tile]
        frames = [[float(v) for v in positions[i] - centre] for i in tile]
        turns = [[float(v) for v in orientations[i]] for i in tile]
        collision = client.createCollisionShapeArray(
            [pybullet.GEOM_MESH] * k,
            fileNames=files,
            meshScales=[[1.0, 1.0, 1.0]] * k,
            collisionFramePositions=frames,
            collisionFrameOrientations=turns,
        )
        visual = client.createVisualShapeArray(
            [pybullet.GEOM_MESH] * k,
            fileNames=files,
            meshScales=[[1.0, 1.0, 1.0]] * k,
            visualFramePositions=frames,
            visualFrameOrientations=turns,
            rgbaColors=[[float(c) for c in colors[i]] for i in tile],
        )
        ids.append(_static_tile(client, collision, visual, [float(v) for v in centre], friction))
    return ids


def _static_tile(
    client: bullet_client.BulletClient, collision: int, visual: int, position: Sequence[float], friction: float
) -> int:
    """One static tile body (maximal coordinates) of compound `collision` and `visual` shapes at
    `position` [m], with lateral `friction` [-]; returns its body id."""
    body = client.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=list(position),
        useMaximalCoordinates=True,
    )
    client.changeDynamics(body, -1, lateralFriction=friction, restitution=0.0)
    return body

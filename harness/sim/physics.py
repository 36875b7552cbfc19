"""A fresh PyBullet client per trial, with the harness's physics settings."""

from __future__ import annotations

import pybullet
from pybullet_utils.bullet_client import BulletClient

GRAVITY = (0.0, 0.0, -9.81)


def new_client(physics_rate_hz: float) -> BulletClient:
    """DIRECT client, gravity on, fixed step 1 / rate, deterministic (sleeping disabled)."""
    client = BulletClient(connection_mode=pybullet.DIRECT)
    client.setGravity(*GRAVITY)
    client.setPhysicsEngineParameter(
        fixedTimeStep=1.0 / physics_rate_hz,
        numSubSteps=0,
        numSolverIterations=50,
        deterministicOverlappingPairs=1,
    )
    client.setTimeStep(1.0 / physics_rate_hz)
    return client

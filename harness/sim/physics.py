"""A fresh PyBullet client per trial, with the harness's physics settings."""

from __future__ import annotations

from harness.sim.quiet import bullet_client, c_stdout_silenced, pybullet

GRAVITY = (0.0, 0.0, -9.81)


def new_client(physics_rate_hz: float) -> bullet_client.BulletClient:
    """DIRECT client, gravity on, fixed step 1 / rate, deterministic.

    Error reduction (erp, contactERP, frictionERP) is 0.1 instead of PyBullet's 0.2: capsules
    wedged between rock meshes were pushed out of penetration fast enough to produce 3-6 m/s
    link-speed spikes (a robot moving at centimetres per second); at 0.1 the spikes in the same
    trials stayed below 2 m/s (measured on the default pile, poses 1 and 2, 40 s each).

    Cone friction is off (`enableConeFriction=0`): with PyBullet's default cone friction the
    skin's anisotropic friction is not rotation invariant. The same gait on flat ground made
    0.68 body lengths head-first in 20 s at heading 0 but 0.00 at heading pi/4, drifting
    sideways. Without it the robot goes head-first at every heading, 0.87-1.31 body lengths
    (headings 0, pi/8, pi/4, 1, 2 rad): a +-20 % heading dependence remains, a limitation of
    PyBullet's anisotropic friction that the trials share across controllers (every controller
    of a pose starts with the same heading). `tests/integration/test_snake.py` keeps it visible.
    """
    with c_stdout_silenced():
        client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    client.setGravity(*GRAVITY)
    client.setPhysicsEngineParameter(
        fixedTimeStep=1.0 / physics_rate_hz,
        numSubSteps=0,
        numSolverIterations=50,
        deterministicOverlappingPairs=1,
        erp=0.1,
        contactERP=0.1,
        frictionERP=0.1,
        enableConeFriction=0,
    )
    client.setTimeStep(1.0 / physics_rate_hz)
    return client

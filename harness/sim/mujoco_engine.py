"""MuJoCo behind the engine interface (`harness.sim.engine`): the model of `mjcf.py`, stepped
with `mj_step`, read as the kernel reads PyBullet.

Frames and signs, as PyBullet gives them: the base is link_0 at its centre; MuJoCo's free joint
gives the orientation as (w, x, y, z) (reordered to x, y, z, w) and the angular velocity in the
body frame (rotated into the world frame by the orientation); the motor torque is the position
actuator's force (`actuator_force`, positive toward larger joint angles, the force the servo
applied in the last step, as Bullet's applied motor torque). Contacts and their forces are
those of the last step's collision (`data.contact`, `mj_contactForce`): MuJoCo's contact normal
points from geom1 to geom2 and its force acts on geom2 along it, on geom1 against it.

MuJoCo is an optional dependency (`pip install -e .[mujoco]`): this module imports it, and
`harness.sim.scene.build_scene` imports this module only for a config with `engine: mujoco`.
"""

from __future__ import annotations

import hashlib
import logging

import numpy as np

from harness.config.schema import ExperimentConfig
from harness.core.errors import HarnessError
from harness.robot.urdf import link_centres
from harness.sim.engine import PENETRATION_TOLERANCE_M
from harness.sim.metrics import CONTACT_DISTANCE_M
from harness.sim.clamped import clamped_damping
from harness.sim.mjcf import Names, model_xml
from harness.sim.mujoco_versions import unsupported_mujoco
from harness.worlds.recipe import WorldRecipe

try:
    import mujoco
except ImportError as exc:  # pragma: no cover (the test extra installs it)
    raise HarnessError("engine: mujoco needs the MuJoCo package: pip install -e '.[mujoco]'") from exc
if unsupported_mujoco(mujoco.__version__):
    raise HarnessError(unsupported_mujoco(mujoco.__version__))

OLD_CLAMP_INTEGRATION = tuple(int(part) for part in mujoco.__version__.split(".")[:2]) < (3, 5)
"""Whether this MuJoCo keeps a force-clamped actuator's damping in its implicit step, as the model
was measured with (3.3, 3.4); from 3.5 on `MujocoEngine.step` writes that integration out
(`clamped_damping`, `harness.sim.mujoco_versions`)."""

log = logging.getLogger(__name__)
mujoco.set_mju_user_warning(lambda message: log.warning("mujoco: %s", message.strip()))
"""MuJoCo's warnings go to the log (and to the user), not to a MUJOCO_LOG.TXT in the working folder."""
BAD_ACCELERATION = int(mujoco.mjtWarning.mjWARN_BADQACC)

GROUND = -2
"""`_link_of`'s code of the ground geom (links are >= 0, obstacles -1)."""
_MODELS: dict[str, tuple] = {}
"""Compiled models of this process by `model_key` (the last one only): compiling the default
pile's 3150 meshes takes about 1.3 s and writing its MJCF about 0.5 s, so a batch worker builds
a world's model once and gives every later trial in it a fresh `MjData`."""


def model_key(cfg: ExperimentConfig, recipe_sha256: str, ground_half_size_m: float) -> str:
    """What the model is a function of: the recipe, the robot, the physics rate, the ground."""
    payload = repr((recipe_sha256, cfg.snake.model_dump(mode="json"), cfg.trial.physics_rate_hz, ground_half_size_m))
    return hashlib.sha256(payload.encode()).hexdigest()


def compile_model(xml: str):
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise HarnessError(f"engine mujoco: the model does not compile: {exc}") from None


def compiled_model(cfg: ExperimentConfig, recipe: WorldRecipe, recipe_sha256: str, ground_half_size_m: float):
    """(MjModel, names, sha256 of the MJCF text) of `model_xml`, compiled once per process."""
    key = model_key(cfg, recipe_sha256, ground_half_size_m)
    if key not in _MODELS:
        xml, names = model_xml(cfg, recipe, ground_half_size_m)
        _MODELS.clear()
        _MODELS[key] = (compile_model(xml), names, hashlib.sha256(xml.encode()).hexdigest())
    return _MODELS[key]




class MujocoEngine:
    name = "mujoco"

    def __init__(self, cfg: ExperimentConfig, model, names: Names, xml_sha256: str) -> None:
        """An engine on a compiled model of `model_xml` (`build`); a fresh state."""
        self.model, self.xml_sha256 = model, xml_sha256
        self.data = mujoco.MjData(self.model)
        self.cfg, self.names = cfg, names
        m = self.model
        self.n_joints = len(names.joints)
        n = self.n_joints
        self._q = slice(7, 7 + n)
        self._qd = slice(6, 6 + n)
        self._links = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name) for name in names.links])
        self._base = int(self._links[0])
        code = np.full(m.ngeom, -1, dtype=np.int64)  # geom -> link index, GROUND, or -1 (obstacle)
        for k, name in enumerate(names.links):
            code[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)] = k
        code[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ground")] = GROUND
        self._link_of = code
        h = m.opt.timestep
        self._ctrl_shift = h / cfg.snake.actuator.position_gain  # ctrl = q_t + v_t h / kp_b (mjcf.py)
        self._centres = np.asarray(link_centres(cfg.snake), dtype=float)
        self._centres[0] = 0.0  # link_0's frame is at its centre
        self._force = np.zeros(6)
        self._ang = np.zeros(3)
        self._clamped = None
        """`clamped_damping`'s arguments (constants, then views into the model and the data), or
        None where MuJoCo integrates a clamped actuator as the model needs (3.3, 3.4)."""
        if not OLD_CLAMP_INTEGRATION:
            d, dofs = self.data, m.jnt_dofadr[m.actuator_trnid[:, 0]].astype(np.int64)
            # the joints' own damping as `mjcf` writes it, not as the model holds it now: the model is
            # shared by the process's engines, and the last one's last step left its clamped joints' kv in it
            damping0 = np.full(len(dofs), float(cfg.snake.joint_damping))
            m.dof_damping[dofs] = damping0
            self._clamped = (
                m.actuator_gainprm[:, 0].copy(), -m.actuator_biasprm[:, 2].copy(), m.actuator_forcerange[:, 1].copy(),
                dofs, m.jnt_qposadr[m.actuator_trnid[:, 0]].astype(np.int64), damping0,
                d.ctrl, d.qpos, d.qvel, m.dof_damping, d.qfrc_applied,
            )  # fmt: skip
        mujoco.mj_forward(m, self.data)

    @classmethod
    def build(cls, cfg: ExperimentConfig, recipe: WorldRecipe, recipe_sha256: str, ground_half_size_m: float) -> "MujocoEngine":
        """The engine of a trial: the model of (cfg, recipe), compiled once per process."""
        return cls(cfg, *compiled_model(cfg, recipe, recipe_sha256, ground_half_size_m))

    @classmethod
    def of_xml(cls, cfg: ExperimentConfig, xml: str, names: Names) -> "MujocoEngine":
        """An engine on a model of its own (compiled from `xml`, not the process's shared one):
        for a variant of the model, such as another servo gain or no gravity."""
        return cls(cfg, compile_model(xml), names, hashlib.sha256(xml.encode()).hexdigest())

    # ------------------------------------------------------------------- the loop's calls ---
    def read(self) -> np.ndarray:
        d = self.data
        qpos, qvel = d.qpos, d.qvel
        w, x, y, z = qpos[3:7]
        mujoco.mju_rotVecQuat(self._ang, qvel[3:6], qpos[3:7])
        return np.concatenate((qpos[0:3], (x, y, z, w), qvel[0:3], self._ang, qpos[self._q], qvel[self._qd], d.actuator_force))

    def failure(self) -> str | None:
        """MuJoCo's own verdict since the trial began: it resets a simulation whose accelerations
        blow up (NaN, infinite or huge), which must fail the trial instead of restarting it."""
        count = self.data.warning[BAD_ACCELERATION].number
        if count:
            return f"MuJoCo found the simulation unstable (NaN, infinite or huge accelerations) {count} time(s) and reset it"
        return None

    def send(self, positions, rates) -> None:
        self.data.ctrl[:] = np.asarray(positions, dtype=float) + np.asarray(rates, dtype=float) * self._ctrl_shift

    def step(self) -> None:
        if self._clamped is not None:
            clamped_damping(*self._clamped)
        mujoco.mj_step(self.model, self.data)

    def _robot_contacts(self):
        d = self.data
        n = d.ncon
        if n == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
        contact = d.contact
        return self._link_of[contact.geom1[:n]], self._link_of[contact.geom2[:n]], contact.dist[:n]

    def contacts(self) -> tuple[int, int, dict[int, int]]:
        """`metrics.read_contacts`'s counts from the last step's contacts."""
        a, b, dist = self._robot_contacts()
        on_ground, on_obstacle, pairs = set(), set(), {}
        for la, lb, gap in zip(a.tolist(), b.tolist(), dist.tolist()):
            if gap > CONTACT_DISTANCE_M or (la < 0 and lb < 0):
                continue
            if la >= 0 and lb >= 0:
                lo, hi = (la, lb) if la < lb else (lb, la)
                if hi - lo > 1:
                    pairs[lo] = pairs.get(lo, 0) | (1 << hi)
                continue
            link, other = (la, lb) if la >= 0 else (lb, la)
            (on_ground if other == GROUND else on_obstacle).add(link)
        return len(on_ground), len(on_obstacle), pairs

    def forces(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Forces of the ground and of the obstacles on the robot [N], world frame (self-contacts
        cancel and are left out)."""
        a, b, _ = self._robot_contacts()
        ground, obstacle = np.zeros(3), np.zeros(3)
        m, d, f = self.model, self.data, self._force
        frames = d.contact.frame if a.size else None
        for i, (la, lb) in enumerate(zip(a.tolist(), b.tolist())):
            if (la >= 0) == (lb >= 0):
                continue  # self-contact, or nothing of the robot
            mujoco.mj_contactForce(m, d, i, f)
            on_geom2 = frames[i].reshape(3, 3).T @ f[:3]
            on_robot, other = (on_geom2, la) if lb >= 0 else (-on_geom2, lb)
            if other == GROUND:
                ground += on_robot
            else:
                obstacle += on_robot
        return tuple(ground.tolist()), tuple(obstacle.tolist())

    def link_poses(self) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        quat = d.xquat[self._links]
        return d.xpos[self._links].copy(), quat[:, [1, 2, 3, 0]].copy()

    def set_pose(self, position, orientation, q) -> None:
        d = self.data
        x, y, z, w = (float(v) for v in orientation)
        d.qpos[0:3], d.qpos[3:7], d.qpos[self._q] = position, (w, x, y, z), q
        d.qvel[:] = 0.0

    def link_centres_world(self) -> np.ndarray:
        positions, _ = self.link_poses()
        x_axis = self.data.xmat[self._links].reshape(-1, 3, 3)[:, :, 0]
        return positions + x_axis * self._centres[:, None]

    # ------------------------------------------------------------------------ the start ---
    def place(self, x: float, y: float, heading: float, q0: np.ndarray) -> float:
        m, d = self.model, self.data
        z = self.cfg.snake.diameter_m / 2 + 0.001
        d.qvel[:] = 0.0
        d.qpos[self._q] = q0
        d.qpos[0:3] = (0.0, 0.0, z)
        d.qpos[3:7] = (np.cos(heading / 2), 0.0, 0.0, np.sin(heading / 2))
        centre = self.link_centres_world().mean(axis=0)
        d.qpos[0:3] = (x - centre[0], y - centre[1], z)
        self._placed = d.qpos[0:3].copy()
        mujoco.mj_forward(m, d)
        return float(z)

    def raise_base(self, dz: float) -> float:
        d = self.data
        d.qpos[0:3] = self._placed + (0.0, 0.0, dz)
        mujoco.mj_forward(self.model, d)
        return float(d.qpos[2])

    def penetrates(self) -> bool:
        mujoco.mj_forward(self.model, self.data)
        a, b, dist = self._robot_contacts()
        for la, lb, gap in zip(a.tolist(), b.tolist(), dist.tolist()):
            if gap < -PENETRATION_TOLERANCE_M and (la >= 0 or lb >= 0):
                if la < 0 or lb < 0 or abs(la - lb) > 1:
                    return True
        return False

    def close(self) -> None:
        self.data = None
        self.model = None


class MujocoBody:
    """The robot of a MuJoCo scene as observers read it (the video; `Scene.snake`)."""

    def __init__(self, engine: MujocoEngine, cfg) -> None:
        self.engine, self.cfg = engine, cfg
        self.n_joints = engine.n_joints

    def link_poses(self) -> tuple[np.ndarray, np.ndarray]:
        return self.engine.link_poses()

    def base_pose(self) -> tuple[tuple, tuple]:
        reading = self.engine.read()
        return tuple(reading[0:3].tolist()), tuple(reading[3:7].tolist())

    def joint_angles(self) -> np.ndarray:
        return self.engine.data.qpos[self.engine._q].copy()

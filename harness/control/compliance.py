"""Shape-based compliance with directional compliance, as a pure numpy step (no simulator).

Per plane (lateral, dorsal), independently, at every control step of length dt:

1. Windows at time t (see `windows.py`); weights w[j, i] of window j at joint i.
2. Shape Jacobian   J[j, i] = d theta_i / d A_j = w[j, i] * sin(eta s_i - omega t + phase).
3. Generalized force F_j = sum_i J[j, i] tau_ext_i                      (eq. 4)   [N m]
4. Admittance       M A'' + B A' + K (A - A0) = F                      (eq. 3)
   integrated implicitly (backward Euler on A' with A advanced by dt A'):
       A'_new = (M A' + dt (F - K (A - A0))) / (M + dt B + dt^2 K)
   which is unconditionally stable for M, B, K >= 0, M > 0.
5. Mode and filter on A'_new                                           (eqs. 9-11)
       NC: none; PDC: A' = max(A', 0); NDC: A' = min(A', 0).
       DS, per window, latched: NC -> PDC when absition < lower, NC -> NDC when absition > upper,
       PDC -> NC when absition >= 0, NDC -> NC when absition <= 0.
   The filtered rate is the rate state (a filtered-out rate does not build up momentum).
6. A_new = clip(A + dt A'_new, -A_max, A_max).
7. Absition (eq. 7, friction offset removed): I_new = I + (A_new - A0 - offset) dt  [rad s].
8. Set-points at t + dt: theta_i = kappa + sum_j A_j w_j(s_i) sin(eta s_i - omega (t + dt) + phase).

Reading chosen for the paper's "thresholds serve as new nominal amplitudes" (section IV-C): the
absition is *not* re-referenced when a directional mode starts (thresholds are in rad s, amplitudes
in rad: they cannot replace A0 literally). The mode is latched until the unchanged absition
returns to zero; with PDC (amplitude may only grow) a window that entered below the lower
threshold integrates back up toward zero, and symmetrically for NDC.

Sign convention: tau_ext_i > 0 when the environment pushes joint i toward larger angles. Then
F_j > 0 when the environment pushes window j's shape toward a larger amplitude.

Mode codes: 0 = NC, 1 = PDC, 2 = NDC. Filter codes: 0 NC, 1 PDC, 2 NDC, 3 DS.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness.control import windows as win
from harness.core.names import MODE_NAMES, MODE_NC, MODE_NDC, MODE_PDC  # noqa: F401 (re-exported for the law's users)

FILTER_CODES = {"NC": 0, "PDC": 1, "NDC": 2, "DS": 3}


@dataclass(frozen=True)
class PlaneParams:
    """Fixed parameters of one plane. Arrays are per joint of the plane."""

    s: np.ndarray  # (J,) body coordinate of each joint of the plane, head = 0, tail = 1 [-]
    enabled: bool
    a0: float  # nominal amplitude A0 [rad]
    offset: float  # kappa [rad]
    eta: float  # spatial frequency [rad per unit s]
    omega: float  # temporal frequency [rad/s]
    phase: float  # [rad]
    window_length: float  # L [s-units]
    slope: float  # m [1/s-unit]
    travel: bool
    mass: float  # M
    damping: float  # B
    stiffness: float  # K
    max_amp: float  # |A_d| <= max_amp [rad]
    lower: float  # DS lower absition threshold [rad s]
    upper: float  # DS upper absition threshold [rad s]
    friction_offset: float  # absition offset [rad]
    filter: int  # FILTER_CODES
    joint_limit: float  # set-points clipped to +- this [rad]

    @property
    def speed(self) -> float:
        """Window (and wave) speed along the body [s-units/s]."""
        return self.omega / self.eta if self.travel else 0.0

    @property
    def n0(self) -> int:
        """Windows tiling the body when they do not travel."""
        return win.initial_window_count(self.window_length)

    @property
    def c(self) -> int:
        """Id of the window whose left edge is at s = 0 at t = 0."""
        return win.tail_index(self.window_length, self.slope) if self.travel else self.n0 - 1

    @property
    def slots(self) -> int:
        return win.slot_count(self.window_length, self.slope, self.travel)


@dataclass
class PlaneState:
    """State of one plane's windows; slot arrays have shape (slots,). Empty slot: id -1."""

    window_id: np.ndarray  # (slots,) int64, -1 = empty
    amp: np.ndarray  # (slots,) A_d [rad]
    amp_rate: np.ndarray  # (slots,) filtered A_d' [rad/s]
    absition: np.ndarray  # (slots,) [rad s]
    mode: np.ndarray  # (slots,) int8 mode code
    next_id: int  # id of the next window to be born


def initial_mode(params: PlaneParams) -> int:
    return {0: MODE_NC, 1: MODE_PDC, 2: MODE_NDC, 3: MODE_NC}[params.filter]


def init_plane(params: PlaneParams) -> PlaneState:
    """Windows on the body at t = 0, each at A_d = A0, at rest, absition 0; ids from 0."""
    n = params.slots
    state = PlaneState(
        window_id=np.full(n, -1, dtype=np.int64),
        amp=np.zeros(n),
        amp_rate=np.zeros(n),
        absition=np.zeros(n),
        mode=np.zeros(n, dtype=np.int8),
        next_id=0,
    )
    if params.travel:
        _advance_windows(params, state, 0.0)
    else:
        for _ in range(params.n0):
            _birth(params, state)
    return state


def _birth(params: PlaneParams, state: PlaneState) -> None:
    free = np.flatnonzero(state.window_id < 0)
    if free.size == 0:
        raise RuntimeError("no free window slot: slot_count is too small (bug)")
    k = free[0]
    state.window_id[k] = state.next_id
    state.amp[k] = params.a0
    state.amp_rate[k] = 0.0
    state.absition[k] = 0.0
    state.mode[k] = initial_mode(params)
    state.next_id += 1


def _advance_windows(params: PlaneParams, state: PlaneState, t: float) -> None:
    """Drop windows that left the tail and give birth at the head, for time t (in place)."""
    if not params.travel:
        return
    margin = win.margin(params.slope)
    alive = state.window_id >= 0
    if alive.any():
        left = win.left_edges(state.window_id, t, params.speed, params.window_length, params.c)
        gone = alive & (left > 1.0 + margin)
        state.window_id[gone] = -1
        state.amp[gone] = 0.0
        state.amp_rate[gone] = 0.0
        state.absition[gone] = 0.0
        state.mode[gone] = 0
    while True:
        left_new = win.left_edges(np.array([state.next_id]), t, params.speed, params.window_length, params.c)[0]
        if left_new + params.window_length <= -margin:
            break
        _birth(params, state)


def edges(params: PlaneParams, state: PlaneState, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) edges of every slot at time t; NaN for empty slots."""
    ids = state.window_id
    if params.travel:
        left = win.left_edges(ids, t, params.speed, params.window_length, params.c)
        right = left + params.window_length
    else:
        left = (params.c - ids) * params.window_length
        right = left + params.window_length
        left = np.where(left <= 1e-12, -np.inf, left)
        right = np.where(right >= 1.0 - 1e-9, np.inf, right)
    empty = ids < 0
    left = np.where(empty, np.nan, left)
    right = np.where(empty, np.nan, right)
    return left, right


def weights(params: PlaneParams, state: PlaneState, t: float) -> np.ndarray:
    """(slots, J) window weights at time t; zero rows for empty slots."""
    left, right = edges(params, state, t)
    w = win.window_weights(params.s, left, right, params.slope)
    # Weights are differences of sigmoids (finite) or NaN for empty slots; np.where gives what
    # np.nan_to_num(w, nan=0.0) gives for such arrays, at a third of its cost.
    return np.where(np.isnan(w), 0.0, w)


def jacobian(params: PlaneParams, state: PlaneState, t: float) -> np.ndarray:
    """J[j, i] = d theta_i / d A_j at time t, shape (slots, J)."""
    wave = np.sin(params.eta * params.s - params.omega * t + params.phase)
    return weights(params, state, t) * wave[None, :]


def setpoints(params: PlaneParams, state: PlaneState, t: float) -> np.ndarray:
    """theta_i = kappa + A(s_i, t) sin(eta s_i - omega t + phase), clipped to the joint range."""
    if not params.enabled:
        return np.zeros_like(params.s)
    amp_at_joint = state.amp @ weights(params, state, t)
    wave = np.sin(params.eta * params.s - params.omega * t + params.phase)
    return np.clip(params.offset + amp_at_joint * wave, -params.joint_limit, params.joint_limit)


def _modes(params: PlaneParams, state: PlaneState) -> np.ndarray:
    if params.filter != FILTER_CODES["DS"]:
        return np.full_like(state.mode, initial_mode(params))
    mode = state.mode.copy()
    a = state.absition
    nc = mode == MODE_NC
    mode[nc & (a < params.lower)] = MODE_PDC
    mode[nc & (a > params.upper)] = MODE_NDC
    mode[(state.mode == MODE_PDC) & (a >= 0.0)] = MODE_NC
    mode[(state.mode == MODE_NDC) & (a <= 0.0)] = MODE_NC
    return mode


def step_plane(params: PlaneParams, state: PlaneState, t: float, dt: float, tau_ext: np.ndarray) -> tuple[PlaneState, np.ndarray]:
    """One control step of one plane. tau_ext: (J,) [N m]. Returns (new state, set-points (J,) [rad])."""
    if not params.enabled:
        return state, np.zeros_like(params.s)
    new = PlaneState(
        window_id=state.window_id.copy(),
        amp=state.amp.copy(),
        amp_rate=state.amp_rate.copy(),
        absition=state.absition.copy(),
        mode=state.mode.copy(),
        next_id=state.next_id,
    )
    _advance_windows(params, new, t)
    alive = new.window_id >= 0
    force = jacobian(params, new, t) @ tau_ext  # F = J tau_ext, (slots,) [N m]
    m, b, k = params.mass, params.damping, params.stiffness
    rate = (m * new.amp_rate + dt * (force - k * (new.amp - params.a0))) / (m + dt * b + dt * dt * k)
    new.mode = _modes(params, new)
    rate = np.where(new.mode == MODE_PDC, np.maximum(rate, 0.0), rate)
    rate = np.where(new.mode == MODE_NDC, np.minimum(rate, 0.0), rate)
    amp = new.amp + dt * rate
    clipped = np.abs(amp) > params.max_amp
    amp = np.clip(amp, -params.max_amp, params.max_amp)
    rate = np.where(clipped, 0.0, rate)
    new.amp = np.where(alive, amp, 0.0)
    new.amp_rate = np.where(alive, rate, 0.0)
    new.absition = np.where(alive, new.absition + (new.amp - params.a0 - params.friction_offset) * dt, 0.0)
    new.mode = np.where(alive, new.mode, 0).astype(np.int8)
    return new, setpoints(params, new, t + dt)


# ------------------------------------------------------------------------- two planes ---
@dataclass(frozen=True)
class ControllerParams:
    """Both planes and how their joints interleave in the robot's joint vector."""

    lateral: PlaneParams
    dorsal: PlaneParams
    lateral_joints: np.ndarray  # (J_lat,) indices into the robot's joints
    dorsal_joints: np.ndarray  # (J_dor,)
    n_joints: int
    dt: float  # control period [s]
    name: str = "NC"


@dataclass
class ControllerState:
    t: float
    lateral: PlaneState
    dorsal: PlaneState
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))  # last set-points (n_joints,) [rad]


def init_controller(params: ControllerParams) -> ControllerState:
    state = ControllerState(t=0.0, lateral=init_plane(params.lateral), dorsal=init_plane(params.dorsal))
    state.theta = initial_setpoints(params, state)
    return state


def initial_setpoints(params: ControllerParams, state: ControllerState) -> np.ndarray:
    theta = np.zeros(params.n_joints)
    theta[params.lateral_joints] = setpoints(params.lateral, state.lateral, state.t)
    theta[params.dorsal_joints] = setpoints(params.dorsal, state.dorsal, state.t)
    return theta


def step(params: ControllerParams, state: ControllerState, tau_ext: np.ndarray) -> tuple[ControllerState, np.ndarray]:
    """One control step at time state.t with measured tau_ext (n_joints,) [N m].

    Returns the state at t + dt and the joint set-points (n_joints,) [rad] for t + dt. The two
    planes see only their own joints' torques and share no state.
    """
    t, dt = state.t, params.dt
    lat, theta_lat = step_plane(params.lateral, state.lateral, t, dt, tau_ext[params.lateral_joints])
    dor, theta_dor = step_plane(params.dorsal, state.dorsal, t, dt, tau_ext[params.dorsal_joints])
    theta = np.empty(params.n_joints)
    theta[params.lateral_joints] = theta_lat
    theta[params.dorsal_joints] = theta_dor
    return ControllerState(t=t + dt, lateral=lat, dorsal=dor, theta=theta), theta

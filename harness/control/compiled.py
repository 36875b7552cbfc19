"""The control law of `compliance.py`, compiled: one call per control step for both planes.

`compliance.py` is the law's reference: readable, step by step in numpy and Python floats, with
the unit tests that pin its values. This module computes the same equations (steps 1-8 of that
module's docstring, every reading of the paper's open choices, every filter) in one function
compiled by numba, on a state of small fixed-size arrays, because a control step of a trial has
to cost about as much as a handful of numpy calls, and the reference makes about forty.

Same equations, not the same bits: the compiled code takes `exp` from the C library (numpy has
its own vectorized one; the two differ in the last bit for a few percent of arguments) and sums
the products F = J tau_ext and sum_j A_j w_j in index order (numpy hands them to BLAS). So a
compiled trial's values differ from the reference's in the last bits at first (the records'
version says which law made them), and the test against the reference
(tests/unit/test_compiled_law.py) holds every state variable and set-point to a relative 1e-9
over long runs of every configuration, with identical window ids and modes.

State (`LawState`): per plane p (row 0 lateral, row 1 dorsal) and window slot k the window's
id (-1 = empty), amplitude [rad], rate [rad/s], absition [rad s] and mode (0 NC, 1 PDC, 2 NDC),
the plane's next window id, and per region (region scope only) its absition and mode, packed
into one float and one int array. A plane with fewer slots or joints than the other is padded
(empty slots, unused joints). Parameters are packed the same way (`CompiledLaw.fp`, `.ip`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from harness.control import compliance as ref

# float parameters per plane (rows of `CompiledLaw.fp`)
_A0, _OFFSET, _OMEGA, _PHASE, _LENGTH, _SLOPE, _SPEED, _MASS, _DAMPING, _STIFFNESS = range(10)
_MAX_AMP, _LOWER, _UPPER, _FRICTION, _LIMIT, _MARGIN, _NOMINAL = range(10, 17)  # _NOMINAL: 3 (by mode)
_NF = _NOMINAL + 3
# integer parameters per plane (rows of `CompiledLaw.ip`)
_ENABLED, _TRAVEL, _FILTER, _C, _N0, _SLOTS, _JOINTS, _REGION, _CURVATURE, _INITIAL = range(10)
_SLOT_WIDTH, _REGION_WIDTH, _JOINT_WIDTH = range(10, 13)  # padded widths, the same in both rows
_NI = 13

_NC, _PDC, _NDC, _DS = ref.MODE_NC, ref.MODE_PDC, ref.MODE_NDC, ref.FILTER_CODES["DS"]


class LawState(NamedTuple):
    """The compiled law's state at time t, in two arrays (module docstring for the meaning).

    Row p is plane p (0 lateral, 1 dorsal); with S slots and R regions (padded widths)
    floats[p] = (amp (S) [rad], amp_rate (S) [rad/s], absition (S) [rad s], region_absition (R)
    [rad s]) and ints[p] = (window_id (S), mode (S), next_id, region_mode (R), -1 = no region)."""

    t: float
    floats: np.ndarray  # (2, 3 S + R) float64
    ints: np.ndarray  # (2, 2 S + 1 + R) int64

    @property
    def amp(self) -> np.ndarray:
        """(2, S) [rad] (a view)."""
        n = _slot_width(self)
        return self.floats[:, :n]

    @property
    def amp_rate(self) -> np.ndarray:
        n = _slot_width(self)
        return self.floats[:, n : 2 * n]

    @property
    def absition(self) -> np.ndarray:
        n = _slot_width(self)
        return self.floats[:, 2 * n : 3 * n]

    @property
    def window_id(self) -> np.ndarray:
        n = _slot_width(self)
        return self.ints[:, :n]

    @property
    def mode(self) -> np.ndarray:
        n = _slot_width(self)
        return self.ints[:, n : 2 * n]

    def plane(self, p: int, slots: int) -> ref.PlaneState:
        """Plane p's state as the reference's `PlaneState` (copies; its first `slots` slots)."""
        n = _slot_width(self)
        region_mode = self.ints[p, 2 * n + 1 :]
        regions = int(np.count_nonzero(region_mode >= 0))
        return ref.PlaneState(
            window_id=self.ints[p, :slots].copy(),
            amp=self.floats[p, :slots].copy(),
            amp_rate=self.floats[p, n : n + slots].copy(),
            absition=self.floats[p, 2 * n : 2 * n + slots].copy(),
            mode=self.ints[p, n : n + slots].astype(np.int8),
            next_id=int(self.ints[p, 2 * n]),
            region_absition=self.floats[p, 3 * n : 3 * n + regions].copy() if regions else None,
            region_mode=region_mode[:regions].astype(np.int8) if regions else None,
        )


def _slot_width(state: LawState) -> int:
    """S from the two widths: floats 3 S + R, ints 2 S + 1 + R."""
    return state.floats.shape[1] - state.ints.shape[1] + 1


@dataclass(frozen=True)
class CompiledLaw:
    """`compliance.step` for one `ControllerParams`, compiled. `step(state, tau_ext)` is pure:
    it returns a new state and the set-points and never writes into its arguments."""

    params: ref.ControllerParams
    fp: np.ndarray  # (2, _NF + 2 J) per plane: float parameters, s (J) [-], eta s (J) [rad] (J padded)
    ip: np.ndarray  # (2, _NI + J) int64 per plane: integer parameters, the plane joints' indices
    slots: tuple[int, int]  # window slots per plane
    regions: tuple[int, int]  # regions per plane (0 without region scope)

    @classmethod
    def of(cls, params: ref.ControllerParams) -> "CompiledLaw":
        planes = (params.lateral, params.dorsal)
        idx = (np.asarray(params.lateral_joints, dtype=np.int64), np.asarray(params.dorsal_joints, dtype=np.int64))
        width = max(1, max(len(p.s) for p in planes))
        slot_width = max(p.slots for p in planes)
        regions = tuple(pl.n0 if pl.region_scope else 0 for pl in planes)
        region_width = max(1, max(regions))
        fp = np.zeros((2, _NF + 2 * width))
        ip = np.zeros((2, _NI + width), dtype=np.int64)
        for p, pl in enumerate(planes):
            n = len(pl.s)
            fp[p, :_NOMINAL] = (
                pl.a0, pl.offset, pl.omega, pl.phase, pl.window_length, pl.slope, pl.speed, pl.mass, pl.damping,
                pl.stiffness, pl.max_amp, pl.lower, pl.upper, pl.friction_offset, pl.joint_limit, pl.margin,
            )  # fmt: skip
            fp[p, _NOMINAL:_NF] = pl.nominal_by_mode
            fp[p, _NF : _NF + n] = pl.s
            fp[p, _NF + width : _NF + width + n] = pl.eta_s
            ip[p, :_NI] = (
                pl.enabled, pl.travel, pl.filter, pl.c, pl.n0, pl.slots, n, pl.region_scope, pl.curvature_sense,
                ref.initial_mode(pl), slot_width, region_width, width,
            )  # fmt: skip
            ip[p, _NI : _NI + n] = idx[p]
        return cls(params, fp, ip, (planes[0].slots, planes[1].slots), regions)  # type: ignore[arg-type]

    @property
    def slot_width(self) -> int:
        """S, the slots of each row of the state (the larger plane's)."""
        return int(self.ip[0, _SLOT_WIDTH])

    def init(self) -> LawState:
        """The state at t = 0: the reference's `init_controller`, in this module's arrays."""
        return self.state_of(ref.init_controller(self.params))

    def state_of(self, state: ref.ControllerState) -> LawState:
        """A reference `ControllerState` as a `LawState` (padded)."""
        n, r = int(self.ip[0, _SLOT_WIDTH]), int(self.ip[0, _REGION_WIDTH])
        floats = np.zeros((2, 3 * n + r))
        ints = np.zeros((2, 2 * n + 1 + r), dtype=np.int64)
        ints[:, :n] = -1
        ints[:, 2 * n + 1 :] = -1
        for p, plane in enumerate((state.lateral, state.dorsal)):
            k = len(plane.window_id)
            floats[p, :k], floats[p, n : n + k], floats[p, 2 * n : 2 * n + k] = plane.amp, plane.amp_rate, plane.absition
            ints[p, :k], ints[p, n : n + k], ints[p, 2 * n] = plane.window_id, plane.mode, plane.next_id
            if plane.region_absition is not None:
                q = len(plane.region_absition)
                floats[p, 3 * n : 3 * n + q] = plane.region_absition
                ints[p, 2 * n + 1 : 2 * n + 1 + q] = plane.region_mode
        return LawState(state.t, floats, ints)

    def step(self, state: LawState, tau_ext: np.ndarray) -> tuple[LawState, np.ndarray]:
        """One control step at state.t with tau_ext (n_joints,) [N m] -> (state at t + dt,
        set-points (n_joints,) [rad] for t + dt)."""
        params = self.params
        floats, ints, theta = step_arrays(self.fp, self.ip, params.n_joints, state.floats, state.ints, state.t, params.dt, tau_ext)
        return LawState(state.t + params.dt, floats, ints), theta


# --------------------------------------------------------------------------- kernel ---
def _next_mode(fp, ip, mode, absition):  # pragma: no cover (compiled)
    """DS switching of one window or region (compliance._next_mode); other filters: fixed."""
    if ip[_FILTER] != _DS:
        return ip[_INITIAL]
    if mode == _NC:
        new = _NC
        if absition < fp[_LOWER]:
            new = _PDC
        if absition > fp[_UPPER]:
            new = _NDC
        return new
    if mode == _PDC:
        return _NC if absition >= 0.0 else _PDC
    if mode == _NDC:
        return _NC if absition <= 0.0 else _NDC
    return mode


_next_mode = njit(cache=True)(_next_mode)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def _advance(fp, ip, ids, amp, rate, absition, mode, next_id, t):  # pragma: no cover (compiled)
    """compliance._advance_windows in place: drop windows past the tail, births at the head."""
    if not ip[_TRAVEL]:
        return next_id
    length, c, margin = fp[_LENGTH], ip[_C], fp[_MARGIN]
    vt = fp[_SPEED] * t
    n = ip[_SLOTS]
    for k in range(n):
        if ids[k] >= 0 and vt + (c - float(ids[k])) * length > 1.0 + margin:
            ids[k], amp[k], rate[k], absition[k], mode[k] = -1, 0.0, 0.0, 0.0, 0
    while vt + (c - float(next_id)) * length + length > -margin:
        free = -1
        for k in range(n):
            if ids[k] == -1:
                free = k
                break
        if free < 0:
            raise RuntimeError("no free window slot: slot_count is too small (bug)")
        ids[free], amp[free], rate[free], absition[free], mode[free] = next_id, fp[_A0], 0.0, 0.0, ip[_INITIAL]
        next_id += 1
    return next_id


_advance = njit(cache=True)(_advance)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def _shapes(fp, ip, s, eta_s, ids, t, w, wave):  # pragma: no cover (compiled)
    """Window weights w (slots, J) and wave (J,) at time t (compliance._weights, _wave)."""
    length, c, negative_slope = fp[_LENGTH], ip[_C], -fp[_SLOPE]
    vt = fp[_SPEED] * t
    n_j = ip[_JOINTS]
    for k in range(ip[_SLOTS]):
        i = ids[k]
        if i < 0:
            for q in range(n_j):
                w[k, q] = 0.0
            continue
        if ip[_TRAVEL]:
            left = vt + (c - float(i)) * length
            right = left + length
        else:
            lo = (c - i) * length
            hi = lo + length
            left = -math.inf if lo <= 1e-12 else lo
            right = math.inf if hi >= 1.0 - 1e-9 else hi
        for q in range(n_j):
            gap = s[q] - left
            e = math.exp(negative_slope * abs(gap))
            sig_left = (1.0 if gap >= 0.0 else e) / (1.0 + e)
            gap = s[q] - right
            e = math.exp(negative_slope * abs(gap))
            sig_right = (1.0 if gap >= 0.0 else e) / (1.0 + e)
            w[k, q] = sig_left - sig_right
    omega_t, phase = fp[_OMEGA] * t, fp[_PHASE]
    for q in range(n_j):
        wave[q] = math.sin(eta_s[q] - omega_t + phase)


_shapes = njit(cache=True)(_shapes)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def _wave_position(fp, t):  # pragma: no cover (compiled)
    u = fp[_SPEED] * t / fp[_LENGTH]
    n = math.floor(u)
    return int(n), u - n


_wave_position = njit(cache=True)(_wave_position)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def _amp_of(ids, amp, slots, window):  # pragma: no cover (compiled)
    for k in range(slots):
        if window >= 0 and ids[k] == window:
            return amp[k]
    return 0.0


_amp_of = njit(cache=True)(_amp_of)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def _plane(fp, ip, f, i, t, dt, tau, theta):  # pragma: no cover (compiled)
    """One enabled plane's step, in place on its (copied) state rows f, i; writes its
    set-points into theta."""
    slots, n_j = ip[_SLOTS], ip[_JOINTS]
    n, jw = ip[_SLOT_WIDTH], ip[_JOINT_WIDTH]
    amp, rate, absition, rabs = f[:n], f[n : 2 * n], f[2 * n : 3 * n], f[3 * n :]
    ids, mode, rmode = i[:n], i[n : 2 * n], i[2 * n + 1 :]
    s, eta_s, joints = fp[_NF : _NF + jw], fp[_NF + jw :], ip[_NI:]
    i[2 * n] = _advance(fp, ip, ids, amp, rate, absition, mode, i[2 * n], t)
    w = np.empty((slots, n_j))
    wave = np.empty(n_j)
    _shapes(fp, ip, s, eta_s, ids, t, w, wave)
    force = np.zeros(slots)
    for k in range(slots):  # F = J tau_ext [N m]
        f = 0.0
        for q in range(n_j):
            f += (w[k, q] * wave[q]) * tau[joints[q]]
        force[k] = f
    m, b, stiff = fp[_MASS], fp[_DAMPING], fp[_STIFFNESS]
    a0, max_amp, offset = fp[_A0], fp[_MAX_AMP], fp[_FRICTION]
    den = m + dt * b + dt * dt * stiff
    curvature, regional = ip[_CURVATURE], ip[_REGION]
    n_regions = ip[_N0]
    region_of = np.full(slots, -1, dtype=np.int64)
    if regional:
        for g in range(n_regions):
            rmode[g] = _next_mode(fp, ip, rmode[g], rabs[g])
        n, phi = _wave_position(fp, t)
        base = n + (1 if phi >= 0.5 else 0) + ip[_C]
        for k in range(slots):
            if ids[k] >= 0:
                g = base - ids[k]
                region_of[k] = 0 if g < 0 else (n_regions - 1 if g > n_regions - 1 else g)
    for k in range(slots):
        if ids[k] < 0:
            amp[k], rate[k], absition[k], mode[k] = 0.0, 0.0, 0.0, 0
            continue
        a = amp[k]
        v = (m * rate[k] + dt * (force[k] - stiff * (a - a0))) / den  # M A'' + B A' + K (A - A0) = F
        md = rmode[region_of[k]] if regional else _next_mode(fp, ip, mode[k], absition[k])
        if curvature:
            if md == _PDC and a * v < 0.0:
                v = 0.0
            elif md == _NDC and not a * v < 0.0:
                v = 0.0
        elif md == _PDC and v < 0.0:
            v = 0.0
        elif md == _NDC and v > 0.0:
            v = 0.0
        a_prev = a
        a = a + dt * v
        if curvature and md == _NDC and a * a_prev < 0.0:
            a, v = 0.0, 0.0  # |A| shrank through zero: stop at A = 0
        if a > max_amp:
            a, v = max_amp, 0.0
        elif a < -max_amp:
            a, v = -max_amp, 0.0
        amp[k], rate[k], mode[k] = a, v, md
        if not regional:
            absition[k] = absition[k] + (a - fp[_NOMINAL + md] - offset) * dt  # eq. 7 [rad s]
    if regional:
        n, phi = _wave_position(fp, t)
        first = ip[_C] + n
        for g in range(n_regions):
            if phi == 0.0:
                a_r = _amp_of(ids, amp, slots, first - g)
            else:
                a_r = (1.0 - phi) * _amp_of(ids, amp, slots, first - g) + phi * _amp_of(ids, amp, slots, first - g + 1)
            rabs[g] = rabs[g] + (a_r - fp[_NOMINAL + rmode[g]] - offset) * dt  # eq. 7 per region
        for k in range(slots):
            if region_of[k] >= 0:
                absition[k] = rabs[region_of[k]]
    _shapes(fp, ip, s, eta_s, ids, t + dt, w, wave)
    kappa, limit = fp[_OFFSET], fp[_LIMIT]
    for q in range(n_j):
        acc = 0.0
        for k in range(slots):
            acc += amp[k] * w[k, q]
        th = kappa + acc * wave[q]
        if th < -limit:
            th = -limit
        if th > limit:
            th = limit
        theta[joints[q]] = th


_plane = njit(cache=True)(_plane)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def step_arrays(fp, ip, n_joints, floats, ints, t, dt, tau):  # pragma: no cover (compiled)
    """`CompiledLaw.step` on the bare arrays (for compiled callers): the new state's floats and
    ints and the set-points (n_joints,); the arguments are not written."""
    f, i = floats.copy(), ints.copy()
    theta = np.zeros(n_joints)
    for p in range(2):
        if ip[p, _ENABLED]:
            _plane(fp[p], ip[p], f[p], i[p], t, dt, tau, theta)
    return f, i, theta


step_arrays = njit(cache=True)(step_arrays)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)

"""Shape-based compliance with directional compliance: the control law, written once.

Per plane (lateral, dorsal), independently, at every control step of length dt from time t:

1. Windows at time t (`windows`; geometry in `windows.py`): windows that left the tail are
   dropped, windows entering at the head are born (at A0, at rest, absition 0). Weights
   w[j, i] of window j at joint i, and the wave sin(eta s_i - omega t + phase) (`shape`).
2. Shape Jacobian   J[j, i] = d theta_i / d A_j = w[j, i] * sin(eta s_i - omega t + phase).
3. Generalized force F_j = sum_i J[j, i] tau_ext_i                      (eq. 4)   [N m]
   (`generalized_force`)
4. Admittance       M A'' + B A' + K (A - A0) = F                      (eq. 3)   (`admittance`)
   integrated implicitly (backward Euler on A' with A advanced by dt A'):
       A'_new = (M A' + dt (F - K (A - A0))) / (M + dt B + dt^2 K)
   which is unconditionally stable for M, B, K >= 0, M > 0.
5. Mode and filter on A'_new                                           (eqs. 9-11)
       NC: none; PDC: A' = max(A', 0); NDC: A' = min(A', 0) (`directional_sense: amplitude`)
       (`directional_filter`).
       DS, per window, latched (`next_mode`): NC -> PDC when absition < lower, NC -> NDC when
       absition > upper, PDC -> NC when absition >= 0, NDC -> NC when absition <= 0.
   The filtered rate is the rate state (a filtered-out rate does not build up momentum).
6. A_new = clip(A + dt A'_new, -A_max, A_max) (`integrate`).
7. Absition (eq. 7, friction offset removed): I_new = I + (A_new - A0 - offset) dt  [rad s]
   (per window; per region with `absition_scope: region` (`region_of_windows`,
   `region_amplitude`); against a threshold with `mode_nominal: threshold`, see below).
8. Set-points at t + dt: theta_i = kappa + sum_j A_j w_j(s_i) sin(eta s_i - omega (t + dt) + phase)
   (`setpoints`).

Readings of the paper's open choices, each a `PlaneConfig` option (default first; docs/MODEL.md,
"Gaps the paper leaves"):

- `mode_nominal` ("When directional compliance is enabled, these thresholds serve as new nominal
  amplitudes when calculating the amplitude absition", section IV-C).
  `a0` (default): the absition is *not* re-referenced when a directional mode starts (thresholds
  are in rad s, amplitudes in rad); the mode is latched until the unchanged absition returns to
  zero: with PDC (amplitude may only grow) a window that entered below the lower threshold
  integrates back up toward zero, and symmetrically for NDC.
  `threshold`: under DS, while a window (or region) is in PDC the absition integrates
  A - lower - offset, in NDC A - upper - offset (the crossed threshold's number, `2 A0` in the
  paper's notation, taken as an amplitude in rad), in NC A - A0 - offset. The absition then
  returns to zero in about |threshold| / |A - threshold| seconds, which bounds a directional
  episode. Controllers PDC and NDC (no thresholds) always integrate against A0.
- `directional_sense` (eqs. 8-9 filter "the amplitude"; the text calls PDC "increases in
  curvature"). `amplitude` (default): PDC keeps A' >= 0, NDC keeps A' <= 0. `curvature`: PDC keeps
  A' when A A' >= 0 (|A| may only grow; any rate at A = 0), NDC keeps A' when A A' < 0 (|A| may
  only shrink; none at A = 0) and stops at A = 0 rather than cross it (A and A' set to 0). The
  two are the same while A > 0 (the lateral plane around A0 = pi/5); they differ where A changes
  sign (the dorsal plane, A0 = 0).
- `absition_scope` (eq. 7 is "for the jth activation window"; Figs. 2 and 6 plot head, mid-section
  and tail absitions over 80 s). `window` (default): one absition per travelling window, 0 at its
  birth, dropped with it; the DS mode is latched per window. `region`: one absition per fixed body
  region, never reset. The regions are the fixed tiling of [0, 1] into R = `windows` equal parts,
  region r = [r L, (r + 1) L] (head, mid-section, tail for R = 3): the parts the paper's figures
  name, defined for static and travelling windows alike (they are the static windows, and the
  travelling windows' spans at t = 0). Per step, region r's amplitude is the body-wave amplitude
  averaged over the region,
      A_r = sum_j A_j |[s_l,j, s_r,j] ∩ region r| / |region r|      (hard window edges)
  (windows tile the body, so the overlaps of a region sum to 1), and
      I_r += (A_r - nominal - offset) dt.
  The DS mode is latched per region on I_r (the same machine), and every window is filtered by
  the mode of the region holding its centre s_l + L/2 (clamped to [0, 1], so a window entering at
  the head takes the head region's mode). With R = 1 / L regions exactly one window centre lies
  in each region at a time, so a region's mode acts on the window carrying that part of the body.
  A window's logged `absition` is then a copy of its region's (after the step). With static
  windows region scope is window scope, to the bit.

Sign convention: tau_ext_i > 0 when the environment pushes joint i toward larger angles. Then
F_j > 0 when the environment pushes window j's shape toward a larger amplitude.

Mode codes: 0 = NC, 1 = PDC, 2 = NDC. Filter codes: 0 NC, 1 PDC, 2 NDC, 3 DS.

Records. The law's parameters and state are numpy structured arrays with named fields, one row
per plane (row 0 lateral, row 1 dorsal): `param_record(params)` (`PARAM_FIELDS`) and
`initial(params)` (`STATE_FIELDS`: per window slot the window's id (-1 = empty), amplitude,
rate, absition and mode; the plane's next window id; per region its absition and mode, -1 = no
region). A plane with fewer joints, slots or regions than the other is padded. Every function
below is compiled by numba (by a call, so that `NUMBA_DISABLE_JIT=1` runs them as Python) and
works on these records by field name, `p["slots"]` (item access reads a field in compiled code
and in Python alike; attribute access would need numpy's slower record arrays, whose
conversion at every call of the trial's kernel cost about 10 us); `Law` steps both planes from
Python.

Floating point: `exp` and `sin` come from the C library through `math`, and the products
F = J tau_ext and sum_j A_j w_j are summed in index order, so a step's values are the same bits
in every caller (the trial loop's kernel, `Law.step`, the gym environment).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from harness.control.params import FILTER_DS, ControllerParams, PlaneParams
from harness.core.names import MODE_NC, MODE_NDC, MODE_PDC

_NC, _PDC, _NDC, _DS = MODE_NC, MODE_PDC, MODE_NDC, FILTER_DS


def _param_fields(joints: int) -> list:
    f8, i8, b1 = np.float64, np.int64, np.bool_
    scalars = [(name, f8) for name in (
        "a0", "offset", "omega", "phase", "length", "slope", "speed", "mass", "damping", "stiffness", "max_amp",
        "lower", "upper", "friction_offset", "joint_limit", "margin",
    )]  # fmt: skip
    flags = [("enabled", b1), ("travel", b1), ("region_scope", b1), ("curvature_sense", b1)]
    counts = [(name, i8) for name in ("filter", "initial_mode", "c", "n0", "slots", "n_joints")]
    return scalars + [("nominal", f8, (3,))] + flags + counts + [("s", f8, (joints,)), ("eta_s", f8, (joints,)), ("joints", i8, (joints,))]


PARAM_FIELDS = tuple(name for name, *_ in _param_fields(1))
"""Fields of a plane's parameter record: PlaneParams's values (`length` is L, `offset` kappa,
`nominal` (3,) the absition's nominal by mode) and its joints' s, eta s and robot joint indices."""
STATE_FIELDS = ("window_id", "amp", "amp_rate", "absition", "mode", "next_id", "region_absition", "region_mode")
"""Fields of a plane's state record (module docstring)."""


def param_dtype(joints: int) -> np.dtype:
    """A plane's parameter record for up to `joints` joints per plane."""
    return np.dtype(_param_fields(joints))


def state_dtype(slots: int, regions: int) -> np.dtype:
    """A plane's state record with `slots` window slots and `regions` regions."""
    f8, i8 = np.float64, np.int64
    return np.dtype([
        ("window_id", i8, (slots,)), ("amp", f8, (slots,)), ("amp_rate", f8, (slots,)), ("absition", f8, (slots,)),
        ("mode", i8, (slots,)), ("next_id", i8), ("region_absition", f8, (regions,)), ("region_mode", i8, (regions,)),
    ])  # fmt: skip


def param_record(params: ControllerParams) -> np.ndarray:
    """Both planes' parameters as a (2,) record array (`PARAM_FIELDS`)."""
    planes = (params.lateral, params.dorsal)
    joints = (params.lateral_joints, params.dorsal_joints)
    width = max(1, max(len(p.s) for p in planes))
    record = np.zeros(2, dtype=param_dtype(width))
    for row, plane, idx in zip(record, planes, joints):
        _fill_plane(row, plane, np.asarray(idx, dtype=np.int64))
    return record


def _fill_plane(row: np.void, p: PlaneParams, joints: np.ndarray) -> None:
    n = len(p.s)
    values = {
        "a0": p.a0, "offset": p.offset, "omega": p.omega, "phase": p.phase, "length": p.window_length,
        "slope": p.slope, "speed": p.speed, "mass": p.mass, "damping": p.damping, "stiffness": p.stiffness,
        "max_amp": p.max_amp, "lower": p.lower, "upper": p.upper, "friction_offset": p.friction_offset,
        "joint_limit": p.joint_limit, "margin": p.margin, "nominal": p.nominal_by_mode, "enabled": p.enabled,
        "travel": p.travel, "region_scope": p.region_scope, "curvature_sense": p.curvature_sense, "filter": p.filter,
        "initial_mode": p.initial_mode, "c": p.c, "n0": p.n0, "slots": p.slots, "n_joints": n,
    }  # fmt: skip
    for name, value in values.items():
        row[name] = value
    row["s"][:n], row["eta_s"][:n], row["joints"][:n] = p.s, p.eta_s, joints


def new_state(dtype: np.dtype, shape: int | tuple = 2) -> np.ndarray:
    """Zeroed state records of `dtype` (`state_dtype`)."""
    return np.zeros(shape, dtype=dtype)


def state_widths(params: ControllerParams) -> tuple[int, int]:
    """(slots, regions) of both planes' state records: the larger plane's (at least 1 region)."""
    planes = (params.lateral, params.dorsal)
    return max(p.slots for p in planes), max(1, max(p.n0 if p.region_scope else 0 for p in planes))


# ------------------------------------------------------------------------ one plane ---
def birth(p, st):  # pragma: no cover (compiled)
    """A new window with id `next_id` in the first free slot, at A0, at rest, absition 0."""
    free = -1
    for k in range(p["slots"]):
        if st["window_id"][k] == -1:
            free = k
            break
    if free < 0:
        raise RuntimeError("no free window slot: slot_count is too small (bug)")
    st["window_id"][free], st["amp"][free], st["amp_rate"][free], st["absition"][free], st["mode"][free] = st["next_id"], p["a0"], 0.0, 0.0, p["initial_mode"]
    st["next_id"] += 1


birth = njit(cache=True)(birth)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def windows(p, st, t):  # pragma: no cover (compiled)
    """Step 1 at time t, in place: travelling windows whose left edge s_l = v t + (c - id) L is
    past 1 + margin are dropped, and windows are born while the next one's right edge is past
    -margin. Static windows do not change."""
    if not p["travel"]:
        return
    length, c, margin = p["length"], p["c"], p["margin"]
    vt = p["speed"] * t
    for k in range(p["slots"]):
        if st["window_id"][k] >= 0 and vt + (c - float(st["window_id"][k])) * length > 1.0 + margin:
            st["window_id"][k], st["amp"][k], st["amp_rate"][k], st["absition"][k], st["mode"][k] = -1, 0.0, 0.0, 0.0, 0
    while vt + (c - float(st["next_id"])) * length + length > -margin:
        birth(p, st)


windows = njit(cache=True)(windows)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def shape(p, ids, t, w, wave):  # pragma: no cover (compiled)
    """Steps 1-2 (and 8's): window weights w (slots, J) and the wave (J,) at time t, for the
    windows of these ids (-1 = empty slot: zero weights). w = sig(m (s - s_l)) - sig(m (s - s_r)),
    each sigmoid from exp of a non-positive number; static end tiles reach -inf and +inf."""
    length, c, negative_slope = p["length"], p["c"], -p["slope"]
    vt = p["speed"] * t
    n_j = p["n_joints"]
    for k in range(p["slots"]):
        i = ids[k]
        if i < 0:
            for q in range(n_j):
                w[k, q] = 0.0
            continue
        if p["travel"]:
            left = vt + (c - float(i)) * length
            right = left + length
        else:
            lo = (c - i) * length
            hi = lo + length
            left = -math.inf if lo <= 1e-12 else lo
            right = math.inf if hi >= 1.0 - 1e-9 else hi
        for q in range(n_j):
            gap = p["s"][q] - left
            e = math.exp(negative_slope * abs(gap))
            sig_left = (1.0 if gap >= 0.0 else e) / (1.0 + e)
            gap = p["s"][q] - right
            e = math.exp(negative_slope * abs(gap))
            sig_right = (1.0 if gap >= 0.0 else e) / (1.0 + e)
            w[k, q] = sig_left - sig_right
    omega_t, phase = p["omega"] * t, p["phase"]
    for q in range(n_j):
        wave[q] = math.sin(p["eta_s"][q] - omega_t + phase)


shape = njit(cache=True)(shape)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def generalized_force(p, w, wave, tau, force):  # pragma: no cover (compiled)
    """Step 3, eq. 4: F_j = sum_i w[j, i] wave_i tau_ext[joint i] [N m], into force (slots,);
    tau: the robot's joint vector."""
    for k in range(p["slots"]):
        f = 0.0
        for q in range(p["n_joints"]):
            f += (w[k, q] * wave[q]) * tau[p["joints"][q]]
        force[k] = f


generalized_force = njit(cache=True)(generalized_force)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def admittance(p, a, rate, force, dt):  # pragma: no cover (compiled)
    """Step 4, eq. 3: the new rate A' of M A'' + B A' + K (A - A0) = F, backward Euler [rad/s]."""
    m, b, stiff = p["mass"], p["damping"], p["stiffness"]
    den = m + dt * b + dt * dt * stiff
    return (m * rate + dt * (force - stiff * (a - p["a0"]))) / den


admittance = njit(cache=True)(admittance)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def next_mode(p, mode, absition):  # pragma: no cover (compiled)
    """The mode machine (eq. 11): DS's latched switching of one window or region on its absition
    at the step's start; the other filters keep their fixed mode."""
    if p["filter"] != _DS:
        return p["initial_mode"]
    if mode == _NC:
        new = _NC
        if absition < p["lower"]:
            new = _PDC
        if absition > p["upper"]:
            new = _NDC
        return new
    if mode == _PDC:
        return _NC if absition >= 0.0 else _PDC
    if mode == _NDC:
        return _NC if absition <= 0.0 else _NDC
    return mode


next_mode = njit(cache=True)(next_mode)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def directional_filter(p, mode, a, v):  # pragma: no cover (compiled)
    """Step 5, eqs. 8-9: the rate v the window's mode lets through at amplitude a
    (`directional_sense`, module docstring). Under the amplitude sense a NaN rate passes and
    -0.0 is kept; under the curvature sense NDC turns a NaN or -0.0 rate into 0.0 (A v < 0 is
    false for them)."""
    if p["curvature_sense"]:
        if mode == _PDC and a * v < 0.0:
            return 0.0
        if mode == _NDC and not a * v < 0.0:
            return 0.0
        return v
    if mode == _PDC and v < 0.0:
        return 0.0
    if mode == _NDC and v > 0.0:
        return 0.0
    return v


directional_filter = njit(cache=True)(directional_filter)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def integrate(p, mode, a, v, dt):  # pragma: no cover (compiled)
    """Step 6: (A + dt A', A') clipped to +-A_max (the rate then 0); under the curvature sense an
    NDC amplitude stops at 0 instead of crossing it."""
    a_new = a + dt * v
    if p["curvature_sense"] and mode == _NDC and a_new * a < 0.0:
        a_new, v = 0.0, 0.0  # |A| shrank through zero: stop at A = 0
    if a_new > p["max_amp"]:
        a_new, v = p["max_amp"], 0.0
    elif a_new < -p["max_amp"]:
        a_new, v = -p["max_amp"], 0.0
    return a_new, v


integrate = njit(cache=True)(integrate)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def wave_position(p, t):  # pragma: no cover (compiled)
    """(n, phi): how far the windows have travelled at time t, v t / L = n + phi, 0 <= phi < 1."""
    u = p["speed"] * t / p["length"]
    n = math.floor(u)
    return int(n), u - n


wave_position = njit(cache=True)(wave_position)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def region_of_windows(p, ids, t, out):  # pragma: no cover (compiled)
    """The absition's region scope: the fixed region holding each slot's window centre at time t
    (clamped to [0, 1]) into out (slots,), -1 for empty slots. Window `id`'s centre is
    (v t / L + c - id + 1/2) L."""
    n, phi = wave_position(p, t)
    base = n + (1 if phi >= 0.5 else 0) + p["c"]  # floor(v t / L + 1/2) + c
    top = p["n0"] - 1
    for k in range(p["slots"]):
        if ids[k] < 0:
            out[k] = -1
            continue
        g = base - ids[k]
        out[k] = 0 if g < 0 else (top if g > top else g)


region_of_windows = njit(cache=True)(region_of_windows)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def _amp_of(p, ids, amp, window):  # pragma: no cover (compiled)
    for k in range(p["slots"]):
        if window >= 0 and ids[k] == window:
            return amp[k]
    return 0.0


_amp_of = njit(cache=True)(_amp_of)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def region_amplitude(p, ids, amp, t, g):  # pragma: no cover (compiled)
    """A_r of region g [rad]: the amplitude averaged over [g L, (g + 1) L], windows with hard edges
    at time t. The windows tile the body in steps of L, so with v t / L = n + phi the region is
    covered by window c + n - g (its first 1 - phi) and window c + n - g + 1 (its last phi)."""
    n, phi = wave_position(p, t)
    first = p["c"] + n
    if phi == 0.0:  # static windows, or travelling ones on the regions' edges
        return _amp_of(p, ids, amp, first - g)
    return (1.0 - phi) * _amp_of(p, ids, amp, first - g) + phi * _amp_of(p, ids, amp, first - g + 1)


region_amplitude = njit(cache=True)(region_amplitude)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def setpoints(p, amp, w, wave, theta):  # pragma: no cover (compiled)
    """Step 8: theta = kappa + sum_j A_j w_j wave, clipped to the joint range, into the plane's
    joints of theta (the robot's joint vector)."""
    kappa, limit = p["offset"], p["joint_limit"]
    for q in range(p["n_joints"]):
        acc = 0.0
        for k in range(p["slots"]):
            acc += amp[k] * w[k, q]
        th = kappa + acc * wave[q]
        if th < -limit:
            th = -limit
        if th > limit:
            th = limit
        theta[p["joints"][q]] = th


setpoints = njit(cache=True)(setpoints)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def plane_step(p, st, t, dt, tau, theta):  # pragma: no cover (compiled)
    """Steps 1-8 for one enabled plane at time t, in place on its state record st; its set-points
    for t + dt into theta."""
    slots, n_j = p["slots"], p["n_joints"]
    amp, rate, absition, ids, mode = st["amp"], st["amp_rate"], st["absition"], st["window_id"], st["mode"]
    windows(p, st, t)
    w = np.empty((slots, n_j))
    wave = np.empty(n_j)
    shape(p, ids, t, w, wave)
    force = np.zeros(slots)
    generalized_force(p, w, wave, tau, force)
    regional = p["region_scope"]
    region_of = np.full(slots, -1, dtype=np.int64)
    if regional:
        for g in range(p["n0"]):
            st["region_mode"][g] = next_mode(p, st["region_mode"][g], st["region_absition"][g])
        region_of_windows(p, ids, t, region_of)
    for k in range(slots):
        if ids[k] < 0:
            amp[k], rate[k], absition[k], mode[k] = 0.0, 0.0, 0.0, 0
            continue
        v = admittance(p, amp[k], rate[k], force[k], dt)
        md = st["region_mode"][region_of[k]] if regional else next_mode(p, mode[k], absition[k])
        v = directional_filter(p, md, amp[k], v)
        a, v = integrate(p, md, amp[k], v, dt)
        amp[k], rate[k], mode[k] = a, v, md
        if not regional:
            absition[k] = absition[k] + (a - p["nominal"][md] - p["friction_offset"]) * dt  # eq. 7 [rad s]
    if regional:
        for g in range(p["n0"]):  # eq. 7 per region
            a_r = region_amplitude(p, ids, amp, t, g)
            st["region_absition"][g] = st["region_absition"][g] + (a_r - p["nominal"][st["region_mode"][g]] - p["friction_offset"]) * dt
        for k in range(slots):
            if region_of[k] >= 0:
                absition[k] = st["region_absition"][region_of[k]]
    shape(p, ids, t + dt, w, wave)
    setpoints(p, amp, w, wave, theta)


plane_step = njit(cache=True)(plane_step)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


# ----------------------------------------------------------------------- two planes ---
def advance(params, state, t, dt, tau, theta):  # pragma: no cover (compiled)
    """One control step of both planes at time t with tau_ext (n_joints,) [N m], in place on the
    state records; the set-points for t + dt into theta (n_joints,), 0 at a disabled plane's
    joints. The planes see only their own joints' torques and share no state."""
    for q in range(theta.size):
        theta[q] = 0.0
    for p in range(2):
        if params[p]["enabled"]:
            plane_step(params[p], state[p], t, dt, tau, theta)


advance = njit(cache=True)(advance)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def start(params, state):  # pragma: no cover (compiled)
    """The state at t = 0, into the records: empty slots, then the windows on the body (each at
    A0, at rest, absition 0; ids from 0), and the regions' absitions at 0 in their first mode."""
    for p in range(2):
        pp, st = params[p], state[p]
        for k in range(st["window_id"].size):
            st["window_id"][k], st["amp"][k], st["amp_rate"][k], st["absition"][k], st["mode"][k] = -1, 0.0, 0.0, 0.0, 0
        st["next_id"] = 0
        for g in range(st["region_mode"].size):
            st["region_absition"][g], st["region_mode"][g] = 0.0, -1
        if pp["travel"]:
            windows(pp, st, 0.0)
        else:
            for _ in range(pp["n0"]):
                birth(pp, st)
        if pp["region_scope"]:
            for g in range(pp["n0"]):
                st["region_mode"][g] = pp["initial_mode"]


start = njit(cache=True)(start)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def copy_state(src, dst):  # pragma: no cover (compiled)
    """Both planes' state records src into dst (for the trial's log)."""
    for p in range(src.size):
        dst[p] = src[p]


copy_state = njit(cache=True)(copy_state)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


def shapes_at(params, state, t, p, w, wave):  # pragma: no cover (compiled)
    """Plane p's weights (slots, J) and wave (J,) at time t, for callers outside a step."""
    shape(params[p], state[p]["window_id"], t, w, wave)


shapes_at = njit(cache=True)(shapes_at)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


# ----------------------------------------------------------------------- from Python ---
class LawState(NamedTuple):
    """The law's state at time t: `planes`, a (2,) record array (`STATE_FIELDS`; row 0 lateral,
    row 1 dorsal). Field arrays are (2, slots), (2,) or (2, regions)."""

    t: float
    planes: np.ndarray

    def __getattr__(self, name: str) -> np.ndarray:
        if name in STATE_FIELDS:
            return self.planes[name]
        raise AttributeError(name)

    def plane(self, p: int, slots: int) -> dict:
        """Plane p's fields over its first `slots` slots (copies), the regions it has."""
        row = self.planes[p]
        regions = int(np.count_nonzero(row["region_mode"] >= 0))
        out = {k: row[k][:slots].copy() for k in ("window_id", "amp", "amp_rate", "absition", "mode")}
        out["next_id"] = int(row["next_id"])
        out["region_absition"], out["region_mode"] = row["region_absition"][:regions].copy(), row["region_mode"][:regions].copy()
        return out


@dataclass(frozen=True)
class Law:
    """The law for one `ControllerParams`. `step(state, tau_ext)` is pure: it returns a new state
    and the set-points and never writes into its arguments."""

    params: ControllerParams
    record: np.ndarray  # (2,) parameter records (`PARAM_FIELDS`)
    slots: tuple[int, int]  # window slots per plane
    regions: tuple[int, int]  # regions per plane (0 without region scope)
    dtype: np.dtype  # a plane's state record

    @classmethod
    def of(cls, params: ControllerParams) -> "Law":
        planes = (params.lateral, params.dorsal)
        regions = tuple(p.n0 if p.region_scope else 0 for p in planes)
        return cls(params, param_record(params), (planes[0].slots, planes[1].slots), regions, state_dtype(*state_widths(params)))  # type: ignore[arg-type]

    @property
    def slot_width(self) -> int:
        """S, the slots of each plane's state record (the larger plane's)."""
        return self.dtype["amp"].shape[0]

    def init(self) -> LawState:
        """The state at t = 0 (`start`)."""
        planes = new_state(self.dtype)
        start(self.record, planes)
        return LawState(0.0, planes)

    def step(self, state: LawState, tau_ext: np.ndarray) -> tuple[LawState, np.ndarray]:
        """One control step at state.t with tau_ext (n_joints,) [N m] -> (state at t + dt,
        set-points (n_joints,) [rad] for t + dt)."""
        params = self.params
        planes, theta = state.planes.copy(), np.zeros(params.n_joints)
        advance(self.record, planes, state.t, params.dt, np.asarray(tau_ext, dtype=float), theta)
        return LawState(state.t + params.dt, planes), theta

    def shapes(self, state: LawState, p: int, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Plane p's window weights (slots, J) and wave (J,) at time t (default state.t)."""
        plane = self.record[p]
        w, wave = np.empty((int(plane["slots"]), int(plane["n_joints"]))), np.empty(int(plane["n_joints"]))
        shapes_at(self.record, state.planes, state.t if t is None else t, p, w, wave)
        return w, wave

    def setpoints(self, state: LawState) -> np.ndarray:
        """The set-points (n_joints,) [rad] of this state at its time (step 8 without a step)."""
        theta = np.zeros(self.params.n_joints)
        for p in range(2):
            if self.record[p]["enabled"]:
                w, wave = self.shapes(state, p)
                setpoints(self.record[p], state.planes[p]["amp"], w, wave, theta)
        return theta

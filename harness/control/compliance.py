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
       NC: none; PDC: A' = max(A', 0); NDC: A' = min(A', 0) (`directional_sense: amplitude`).
       DS, per window, latched: NC -> PDC when absition < lower, NC -> NDC when absition > upper,
       PDC -> NC when absition >= 0, NDC -> NC when absition <= 0.
   The filtered rate is the rate state (a filtered-out rate does not build up momentum).
6. A_new = clip(A + dt A'_new, -A_max, A_max).
7. Absition (eq. 7, friction offset removed): I_new = I + (A_new - A0 - offset) dt  [rad s]
   (per window; per region with `absition_scope: region`; against a threshold with
   `mode_nominal: threshold`, see below).
8. Set-points at t + dt: theta_i = kappa + sum_j A_j w_j(s_i) sin(eta s_i - omega (t + dt) + phase).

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

This module is the law's reference, and the law of every caller outside the trial loop. Trials
run `compiled.py`, the same equations compiled into one call per control step (its docstring
says how the two differ: in the last bits, held to a relative 1e-9 by a test). Here, per
control step, the per-window recurrences (steps 4-7, window births and deaths) run on Python
floats, numpy does the (windows, joints) products, the sigmoids and the wave, the state carries
the weights and the wave of step 8 for the next step's steps 1-2 (`PlaneState.shape_t`), and
with both planes enabled on as many joints and slots `step` runs both planes' numpy work on
stacked arrays (`_PlanePair`): the same values, in about half the numpy calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from harness.control import windows as win
from harness.core.names import MODE_NAMES, MODE_NC, MODE_NDC, MODE_PDC  # noqa: F401 (re-exported for the law's users)

FILTER_CODES = {"NC": 0, "PDC": 1, "NDC": 2, "DS": 3}
_FILTER_DS = FILTER_CODES["DS"]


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
    region_scope: bool = False  # absition_scope: region (else window)
    curvature_sense: bool = False  # directional_sense: curvature (else amplitude)
    threshold_nominal: bool = False  # mode_nominal: threshold (else a0)

    @cached_property
    def any_option(self) -> bool:
        """Some reading other than the default: the step takes `_integrate_with_options`."""
        return self.region_scope or self.curvature_sense or self.threshold_nominal

    @cached_property
    def nominal_by_mode(self) -> tuple[float, float, float]:
        """Amplitude the absition integrates against, by mode code (NC, PDC, NDC) [rad]."""
        if self.threshold_nominal and self.filter == _FILTER_DS:
            return (self.a0, self.lower, self.upper)
        return (self.a0, self.a0, self.a0)

    @cached_property
    def speed(self) -> float:
        """Window (and wave) speed along the body [s-units/s]."""
        return self.omega / self.eta if self.travel else 0.0

    @cached_property
    def n0(self) -> int:
        """Windows tiling the body when they do not travel."""
        return win.initial_window_count(self.window_length)

    @cached_property
    def c(self) -> int:
        """Id of the window whose left edge is at s = 0 at t = 0."""
        return win.tail_index(self.window_length, self.slope) if self.travel else self.n0 - 1

    @cached_property
    def slots(self) -> int:
        return win.slot_count(self.window_length, self.slope, self.travel)

    @cached_property
    def eta_s(self) -> np.ndarray:
        """eta * s (J,) [rad], the spatial part of the wave's phase."""
        return self.eta * self.s

    @cached_property
    def margin(self) -> float:
        """Sigmoid tail beyond which a window counts as off the body [s-units]."""
        return win.margin(self.slope)


@dataclass
class PlaneState:
    """State of one plane's windows; slot arrays have shape (slots,). Empty slot: id -1.

    `weights`, `wave` are derived, not state: the window weights (slots, J) and the wave
    sin(eta s - omega t + phase) (J,) at time `shape_t` for these windows under `shape_params`,
    kept so the next step at t = shape_t reuses them. Any other (params, t) recomputes them."""

    window_id: np.ndarray  # (slots,) int64, -1 = empty
    amp: np.ndarray  # (slots,) A_d [rad]
    amp_rate: np.ndarray  # (slots,) filtered A_d' [rad/s]
    absition: np.ndarray  # (slots,) [rad s]
    mode: np.ndarray  # (slots,) int8 mode code
    next_id: int  # id of the next window to be born
    region_absition: np.ndarray | None = None  # (R,) [rad s], region scope only (else None)
    region_mode: np.ndarray | None = None  # (R,) int8 mode code, region scope only (else None)
    shape_t: float = math.nan  # time of `weights` and `wave` [s]
    weights: np.ndarray | None = field(default=None, repr=False)  # (slots, J) [-]
    wave: np.ndarray | None = field(default=None, repr=False)  # (J,) [-]
    shape_params: PlaneParams | None = field(default=None, repr=False, compare=False)


_INITIAL_MODES = (MODE_NC, MODE_PDC, MODE_NDC, MODE_NC)  # by filter code


def initial_mode(params: PlaneParams) -> int:
    return _INITIAL_MODES[params.filter]


def init_plane(params: PlaneParams) -> PlaneState:
    """Windows on the body at t = 0, each at A_d = A0, at rest, absition 0; ids from 0."""
    n = params.slots
    ids, amp, rate, absition, mode = [-1] * n, [0.0] * n, [0.0] * n, [0.0] * n, [0] * n
    if params.travel:
        next_id, _ = _advance_windows(params, ids, amp, rate, absition, mode, 0, 0.0)
    else:
        next_id = 0
        for _ in range(params.n0):
            next_id = _birth(params, ids, amp, rate, absition, mode, next_id)
    state = _pack(ids, amp, rate, absition, mode, next_id)
    if params.region_scope:
        state.region_absition = np.zeros(params.n0)
        state.region_mode = np.full(params.n0, initial_mode(params), dtype=np.int8)
    return state


def _pack(ids: list, amp: list, rate: list, absition: list, mode: list, next_id: int) -> PlaneState:
    return PlaneState(
        window_id=np.array(ids, dtype=np.int64),
        amp=np.array(amp, dtype=float),
        amp_rate=np.array(rate, dtype=float),
        absition=np.array(absition, dtype=float),
        mode=np.array(mode, dtype=np.int8),
        next_id=next_id,
    )


def _wave_position(params: PlaneParams, t: float) -> tuple[int, float]:
    """(n, phi): how far the windows have travelled at time t, v t / L = n + phi, 0 <= phi < 1."""
    u = params.speed * t / params.window_length
    n = math.floor(u)
    return n, u - n


def region_of_windows(params: PlaneParams, ids: list, t: float) -> list:
    """Index of the fixed region holding each slot's window centre at time t (centre clamped to
    [0, 1]); -1 for empty slots. Window `id`'s centre is (v t / L + c - id + 1/2) L."""
    n, phi = _wave_position(params, t)
    base = n + (1 if phi >= 0.5 else 0) + params.c  # floor(v t / L + 1/2) + c
    top = params.n0 - 1
    out = []
    for i in ids:
        if i < 0:
            out.append(-1)
            continue
        r = base - i
        out.append(0 if r < 0 else (top if r > top else r))
    return out


def region_amplitudes(params: PlaneParams, ids: list, amp: list, t: float) -> list:
    """A_r (R,) [rad]: the amplitude averaged over each fixed region [r L, (r + 1) L], windows with
    hard edges [s_l, s_l + L] at time t (module docstring, `absition_scope`).

    The windows tile the body in steps of L, so with v t / L = n + phi region r is covered by
    window c + n - r (its first 1 - phi) and window c + n - r + 1 (its last phi)."""
    n, phi = _wave_position(params, t)
    by_id = {i: a for i, a in zip(ids, amp) if i >= 0}
    first = params.c + n
    if phi == 0.0:  # static windows, or travelling ones on the regions' edges
        return [by_id.get(first - r, 0.0) for r in range(params.n0)]
    rest = 1.0 - phi
    return [rest * by_id.get(first - r, 0.0) + phi * by_id.get(first - r + 1, 0.0) for r in range(params.n0)]


def _birth(params: PlaneParams, ids: list, amp: list, rate: list, absition: list, mode: list, next_id: int) -> int:
    """A new window with id next_id in the first free slot, at A0 and at rest (lists in place);
    returns the next id."""
    try:
        k = ids.index(-1)
    except ValueError:
        raise RuntimeError("no free window slot: slot_count is too small (bug)") from None
    ids[k] = next_id
    amp[k] = params.a0
    rate[k] = 0.0
    absition[k] = 0.0
    mode[k] = initial_mode(params)
    return next_id + 1


def _advance_windows(
    params: PlaneParams, ids: list, amp: list, rate: list, absition: list, mode: list, next_id: int, t: float
) -> tuple[int, bool]:
    """Drop windows that left the tail and give birth at the head, for time t (lists in place).

    Left edges as in `windows.left_edges`: s_l = v t + (c - id) L. Returns (next id, whether any
    window was dropped or born)."""
    if not params.travel:
        return next_id, False
    speed, length, c = params.speed, params.window_length, params.c
    margin = params.margin
    vt = speed * t
    changed = False
    for k, i in enumerate(ids):
        if i >= 0 and vt + (c - float(i)) * length > 1.0 + margin:
            ids[k], amp[k], rate[k], absition[k], mode[k] = -1, 0.0, 0.0, 0.0, 0
            changed = True
    while vt + (c - float(next_id)) * length + length > -margin:
        next_id = _birth(params, ids, amp, rate, absition, mode, next_id)
        changed = True
    return next_id, changed


def _edge_list(params: PlaneParams, ids: list, t: float, empty: float | None = None) -> tuple[list, list]:
    """(left, right) edges [s-units] of every slot at time t; `empty` for empty slots."""
    length = params.window_length
    if params.travel:
        vt, c = params.speed * t, params.c
        left = [vt + (c - float(i)) * length if i >= 0 else empty for i in ids]
        right = [x + length if i >= 0 else empty for x, i in zip(left, ids)]
        return left, right
    c = params.c
    left, right = [], []
    for i in ids:
        if i < 0:
            left.append(empty)
            right.append(empty)
            continue
        lo = (c - i) * length
        hi = lo + length
        left.append(-math.inf if lo <= 1e-12 else lo)
        right.append(math.inf if hi >= 1.0 - 1e-9 else hi)
    return left, right


def edges(params: PlaneParams, state: PlaneState, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) edges of every slot at time t; NaN for empty slots."""
    left, right = _edge_list(params, state.window_id.tolist(), t)
    nan = math.nan
    return (
        np.array([nan if x is None else x for x in left]),
        np.array([nan if x is None else x for x in right]),
    )


def _weights(params: PlaneParams, ids: list, t: float) -> np.ndarray:
    """(slots, J) window weights at time t for these window ids; zero rows for empty slots."""
    left, right = _edge_list(params, ids, t)
    empty = [k for k, x in enumerate(left) if x is None]
    if empty:
        left = [0.0 if x is None else x for x in left]
        right = [0.0 if x is None else x for x in right]
    w = win.bump_weights(params.s, np.array(left + right), params.slope)
    if empty:
        w[empty] = 0.0
    return w


def _wave(params: PlaneParams, t: float) -> np.ndarray:
    """sin(eta s - omega t + phase), (J,) [-]."""
    return np.sin(params.eta_s - params.omega * t + params.phase)


def weights(params: PlaneParams, state: PlaneState, t: float) -> np.ndarray:
    """(slots, J) window weights at time t; zero rows for empty slots."""
    return _weights(params, state.window_id.tolist(), t)


def jacobian(params: PlaneParams, state: PlaneState, t: float) -> np.ndarray:
    """J[j, i] = d theta_i / d A_j at time t, shape (slots, J)."""
    return weights(params, state, t) * _wave(params, t)[None, :]


def setpoints(params: PlaneParams, state: PlaneState, t: float) -> np.ndarray:
    """theta_i = kappa + A(s_i, t) sin(eta s_i - omega t + phase), clipped to the joint range."""
    if not params.enabled:
        return np.zeros_like(params.s)
    return _shape(params, state.amp, weights(params, state, t), _wave(params, t))


def _shape(params: PlaneParams, amp: np.ndarray, w: np.ndarray, wave: np.ndarray) -> np.ndarray:
    """Set-points (J,) [rad] of amplitudes (slots,) with weights (slots, J) and wave (J,)."""
    theta = params.offset + (amp @ w) * wave
    # clip to the joint range; np.maximum / np.minimum are np.clip's operations without its
    # per-call overhead
    np.maximum(theta, -params.joint_limit, out=theta)
    return np.minimum(theta, params.joint_limit, out=theta)


def _next_mode(params: PlaneParams, mode: int, absition: float) -> int:
    """DS switching of one window (module docstring, step 5); other filters: a fixed mode."""
    if params.filter != _FILTER_DS:
        return initial_mode(params)
    if mode == MODE_NC:
        new = MODE_NC
        if absition < params.lower:
            new = MODE_PDC
        if absition > params.upper:
            new = MODE_NDC
        return new
    if mode == MODE_PDC:
        return MODE_NC if absition >= 0.0 else MODE_PDC
    if mode == MODE_NDC:
        return MODE_NC if absition <= 0.0 else MODE_NDC
    return mode


@dataclass
class _Update:
    """One plane's windows after steps 1-7 of a control step, as Python lists (slots,)."""

    ids: list
    amp: list
    rate: list
    absition: list
    mode: list
    next_id: int
    ids_changed: bool  # a window was born or dropped
    region_absition: list | None = None  # (R,) region scope only
    region_mode: list | None = None  # (R,) region scope only


def _begin(params: PlaneParams, state: PlaneState, t: float) -> _Update:
    """Step 1's window births and deaths at time t, on the state as Python lists."""
    ids = state.window_id.tolist()
    amp = state.amp.tolist()
    rate = state.amp_rate.tolist()
    absition = state.absition.tolist()
    mode = state.mode.tolist()
    next_id, changed = _advance_windows(params, ids, amp, rate, absition, mode, state.next_id, t)
    return _Update(ids, amp, rate, absition, mode, next_id, changed)


def _update(params: PlaneParams, state: PlaneState, t: float, dt: float, tau_ext: np.ndarray) -> _Update:
    """Steps 1-7 of the module docstring for one enabled plane at time t."""
    up = _begin(params, state, t)
    if not up.ids_changed and state.shape_t == t and state.shape_params is params:
        w, wave = state.weights, state.wave
    else:
        w, wave = _weights(params, up.ids, t), _wave(params, t)
    force = ((w * wave[None, :]) @ tau_ext).tolist()  # F = J tau_ext, (slots,) [N m]
    return _recur(params, state, t, dt, up, force)


def _recur(params: PlaneParams, state: PlaneState, t: float, dt: float, up: _Update, force: list) -> _Update:
    """Steps 4-7 of the module docstring on the lists of `up` (in place), with F (slots,) [N m]."""
    ids, amp, rate, absition, mode = up.ids, up.amp, up.rate, up.absition, up.mode
    if params.any_option:
        return _integrate_with_options(params, state, t, dt, ids, amp, rate, absition, mode, force, up.next_id, up.ids_changed)
    m, b, k = params.mass, params.damping, params.stiffness
    a0, max_amp, offset = params.a0, params.max_amp, params.friction_offset
    den = m + dt * b + dt * dt * k
    for j, i in enumerate(ids):
        if i < 0:
            amp[j], rate[j], absition[j], mode[j] = 0.0, 0.0, 0.0, 0
            continue
        a = amp[j]
        r = (m * rate[j] + dt * (force[j] - k * (a - a0))) / den  # M A'' + B A' + K (A - A0) = F
        md = _next_mode(params, mode[j], absition[j])
        # np.maximum / np.minimum semantics (NaN passes, -0.0 is kept)
        if md == MODE_PDC and r < 0.0:
            r = 0.0
        elif md == MODE_NDC and r > 0.0:
            r = 0.0
        a = a + dt * r
        if a > max_amp:
            a, r = max_amp, 0.0
        elif a < -max_amp:
            a, r = -max_amp, 0.0
        amp[j], rate[j], mode[j] = a, r, md
        absition[j] = absition[j] + (a - a0 - offset) * dt  # absition, eq. 7 [rad s]
    return up


def _integrate_with_options(
    params: PlaneParams, state: PlaneState, t: float, dt: float,
    ids: list, amp: list, rate: list, absition: list, mode: list, force: list, next_id: int, changed: bool,
) -> _Update:  # fmt: skip
    """Steps 4-7 under the options (module docstring). The default readings run the plain loop
    of `_update`, so the options cost it nothing; with every option at its default this loop
    computes the same values (tests/unit/test_law_options.py pins each case)."""
    m, b, k = params.mass, params.damping, params.stiffness
    a0, max_amp, offset = params.a0, params.max_amp, params.friction_offset
    nominal = params.nominal_by_mode
    curvature = params.curvature_sense
    den = m + dt * b + dt * dt * k
    regional = params.region_scope
    if regional:
        # the DS machine per region, on the region's absition at the start of the step
        region_abs = state.region_absition.tolist()
        region_mode = [_next_mode(params, md, x) for md, x in zip(state.region_mode.tolist(), region_abs)]
        region_of = region_of_windows(params, ids, t)
    for j, i in enumerate(ids):
        if i < 0:
            amp[j], rate[j], absition[j], mode[j] = 0.0, 0.0, 0.0, 0
            continue
        a = amp[j]
        r = (m * rate[j] + dt * (force[j] - k * (a - a0))) / den  # M A'' + B A' + K (A - A0) = F
        md = region_mode[region_of[j]] if regional else _next_mode(params, mode[j], absition[j])
        if curvature:
            # sign(A) A' >= 0 (PDC) or < 0 (NDC); NDC stops at A = 0 instead of crossing it
            if md == MODE_PDC and a * r < 0.0:
                r = 0.0
            elif md == MODE_NDC and not a * r < 0.0:
                r = 0.0
        elif md == MODE_PDC and r < 0.0:
            r = 0.0
        elif md == MODE_NDC and r > 0.0:
            r = 0.0
        a_prev, a = a, a + dt * r
        if curvature and md == MODE_NDC and a * a_prev < 0.0:
            a, r = 0.0, 0.0  # |A| shrank through zero: stop at A = 0
        if a > max_amp:
            a, r = max_amp, 0.0
        elif a < -max_amp:
            a, r = -max_amp, 0.0
        amp[j], rate[j], mode[j] = a, r, md
        if not regional:
            absition[j] = absition[j] + (a - nominal[md] - offset) * dt  # absition, eq. 7 [rad s]
    if not regional:
        return _Update(ids, amp, rate, absition, mode, next_id, changed)
    for q, a_r in enumerate(region_amplitudes(params, ids, amp, t)):
        region_abs[q] = region_abs[q] + (a_r - nominal[region_mode[q]] - offset) * dt  # eq. 7 per region
    for j, q in enumerate(region_of):
        if q >= 0:
            absition[j] = region_abs[q]
    return _Update(ids, amp, rate, absition, mode, next_id, changed, region_abs, region_mode)


def _finish(
    params: PlaneParams, state: PlaneState, up: _Update, t_next: float, w: np.ndarray, wave: np.ndarray
) -> tuple[PlaneState, np.ndarray]:
    """The new plane state (with its weights and wave at t_next) and its set-points at t_next."""
    amp, amp_rate, absition = np.array((up.amp, up.rate, up.absition))
    new = _new_state(params, state, up, amp, amp_rate, absition, t_next, w, wave)
    return new, _shape(params, amp, w, wave)


def _new_state(
    params: PlaneParams, state: PlaneState, up: _Update,
    amp: np.ndarray, amp_rate: np.ndarray, absition: np.ndarray,
    t_next: float = math.nan, w: np.ndarray | None = None, wave: np.ndarray | None = None,
) -> PlaneState:  # fmt: skip
    """The plane's state after `up`, with the arrays of its amplitudes, rates and absitions, and
    (when given) its weights and wave at t_next kept for the next step."""
    # Arrays the update left as they were are shared with the old state (the law never writes
    # into a state's arrays).
    window_id = state.window_id if not up.ids_changed else np.array(up.ids, dtype=np.int64)
    mode = state.mode if up.mode == state.mode.tolist() else np.array(up.mode, dtype=np.int8)
    region_absition = region_mode = None
    if up.region_absition is not None:
        region_absition, region_mode = np.array(up.region_absition), np.array(up.region_mode, dtype=np.int8)
    return PlaneState(
        window_id=window_id,
        amp=amp,
        amp_rate=amp_rate,
        absition=absition,
        mode=mode,
        next_id=up.next_id,
        region_absition=region_absition,
        region_mode=region_mode,
        shape_t=t_next,
        weights=w,
        wave=wave,
        shape_params=params if w is not None else None,
    )


def step_plane(params: PlaneParams, state: PlaneState, t: float, dt: float, tau_ext: np.ndarray) -> tuple[PlaneState, np.ndarray]:
    """One control step of one plane. tau_ext: (J,) [N m]. Returns (new state, set-points (J,) [rad])."""
    if not params.enabled:
        return state, np.zeros_like(params.s)
    up = _update(params, state, t, dt, tau_ext)
    t_next = t + dt
    return _finish(params, state, up, t_next, _weights(params, up.ids, t_next), _wave(params, t_next))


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

    @cached_property
    def pair(self) -> "_PlanePair | None":
        """Both planes' numpy work in one pass, when both are enabled with as many joints and
        window slots (the robot's default); else None and `step` runs `step_plane` per plane."""
        lat, dor = self.lateral, self.dorsal
        if not (lat.enabled and dor.enabled) or len(lat.s) != len(dor.s) or lat.slots != dor.slots:
            return None
        return _PlanePair.of(self)


@dataclass
class ControllerState:
    t: float
    lateral: PlaneState
    dorsal: PlaneState
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))  # last set-points (n_joints,) [rad]
    pair_shapes: "tuple[np.ndarray, np.ndarray] | None" = field(default=None, repr=False, compare=False)
    """Derived, not state: both planes' weights (2, slots, J) and waves (2, 1, J) at time t under
    `pair_params` (`step` with `ControllerParams.pair` keeps them for the next step)."""
    pair_params: "_PlanePair | None" = field(default=None, repr=False, compare=False)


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
    planes see only their own joints' torques and share no state (with `ControllerParams.pair`
    their numpy work runs on stacked arrays, plane by plane, which couples no values).
    """
    pair = params.pair
    if pair is not None:
        return pair.step(state, tau_ext)
    t, dt = state.t, params.dt
    lat, theta_lat = step_plane(params.lateral, state.lateral, t, dt, tau_ext[params.lateral_joints])
    dor, theta_dor = step_plane(params.dorsal, state.dorsal, t, dt, tau_ext[params.dorsal_joints])
    theta = np.empty(params.n_joints)
    theta[params.lateral_joints] = theta_lat
    theta[params.dorsal_joints] = theta_dor
    return ControllerState(t=t + dt, lateral=lat, dorsal=dor, theta=theta), theta


@dataclass(frozen=True)
class _PlanePair:
    """`step` for both planes at once: `step_plane`'s per-element operations and its per-plane
    matrix products (as one stacked product each, which numpy evaluates slice by slice) on
    arrays stacked over the planes (lateral first), so the same values to the bit
    (tests/unit/test_values_control.py) in about half the numpy calls (at every control step
    a numpy call costs more than the arithmetic it does on these few elements).

    Shapes: sigmoid arrays (2 edges (left, right), 2 planes, slots, J); weights (2, slots, J);
    waves (2, 1, J)."""

    params: ControllerParams
    s: np.ndarray  # (2, 2, slots, J) s of each sigmoid [-]
    negative_slope: np.ndarray  # (1, 2, 1, 1) -m [1/s-unit]
    eta_s: np.ndarray  # (2, 1, J) [rad]
    omega: np.ndarray  # (2, 1, 1) [rad/s]
    phase: np.ndarray  # (2, 1, 1) [rad]
    offset: np.ndarray  # (2, 1, 1) kappa [rad]
    limit: np.ndarray  # (2, 1, 1) joint limit [rad]
    negative_limit: np.ndarray  # (2, 1, 1) [rad]
    joints: np.ndarray  # (2, 1, J) the planes' joint indices
    torque_joints: np.ndarray  # (2, J, 1) the same, as columns
    edge_shape: tuple[int, int, int, int]  # (2, 2, slots, 1)

    @classmethod
    def of(cls, params: ControllerParams) -> "_PlanePair":
        lateral, dorsal = params.lateral, params.dorsal
        slots = lateral.slots

        def per_plane(lat: float, dor: float) -> np.ndarray:
            return np.array([lat, dor], dtype=float).reshape(2, 1, 1)

        joints = np.array([params.lateral_joints, params.dorsal_joints])
        return cls(
            params=params,
            s=np.broadcast_to(np.array([lateral.s, dorsal.s], dtype=float)[None, :, None, :], (2, 2, slots, len(lateral.s))).copy(),
            negative_slope=per_plane(-lateral.slope, -dorsal.slope).reshape(1, 2, 1, 1),
            eta_s=np.array([lateral.eta_s, dorsal.eta_s])[:, None, :],
            omega=per_plane(lateral.omega, dorsal.omega),
            phase=per_plane(lateral.phase, dorsal.phase),
            offset=per_plane(lateral.offset, dorsal.offset),
            limit=per_plane(lateral.joint_limit, dorsal.joint_limit),
            negative_limit=per_plane(-lateral.joint_limit, -dorsal.joint_limit),
            joints=joints[:, None, :],
            torque_joints=joints[:, :, None],
            edge_shape=(2, 2, slots, 1),
        )

    def shapes(self, ids_lat: list, ids_dor: list, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(weights (2, slots, J), waves (2, 1, J)) of both planes at t: `_weights` and `_wave`."""
        left_lat, right_lat = _edge_list(self.params.lateral, ids_lat, t, 0.0)
        left_dor, right_dor = _edge_list(self.params.dorsal, ids_dor, t, 0.0)
        # an empty slot's edges are placeholders (0.0): its weights are set to zero below
        edges = np.array(left_lat + left_dor + right_lat + right_dor).reshape(self.edge_shape)
        # win.sigmoid(m (s - edge)) with m > 0 in fewer operations, the same values:
        # -|m (s - edge)| is -m |s - edge| (rounding is symmetric in sign), and its
        # where(x >= 0, 1, e) / (1 + e) is max(e, H(s - edge)) / (1 + e) (0 <= e <= 1; H the step
        # function, 1 at 0)
        gap = self.s - edges
        e = np.exp(self.negative_slope * np.abs(gap))
        sig = np.maximum(e, np.heaviside(gap, 1.0))
        sig /= e.__iadd__(1.0)
        w = sig[0] - sig[1]  # left edge's sigmoid - right edge's
        for p, ids in enumerate((ids_lat, ids_dor)):
            for k, i in enumerate(ids):
                if i < 0:
                    w[p, k] = 0.0  # an empty slot weighs nothing
        return w, np.sin(self.eta_s - self.omega * t + self.phase)

    def step(self, state: ControllerState, tau_ext: np.ndarray) -> tuple[ControllerState, np.ndarray]:
        params = self.params
        lateral, dorsal = params.lateral, params.dorsal
        t, dt = state.t, params.dt
        t_next = t + dt
        up_lat = _begin(lateral, state.lateral, t)
        up_dor = _begin(dorsal, state.dorsal, t)
        kept = state.pair_shapes
        if kept is None or up_lat.ids_changed or up_dor.ids_changed or state.pair_params is not self:
            kept = self.shapes(up_lat.ids, up_dor.ids, t)
        w, wave = kept
        # F = J tau_ext per plane [N m]
        force_lat, force_dor = ((w * wave) @ tau_ext[self.torque_joints]).reshape(2, -1).tolist()
        up_lat = _recur(lateral, state.lateral, t, dt, up_lat, force_lat)
        up_dor = _recur(dorsal, state.dorsal, t, dt, up_dor, force_dor)
        w, wave = self.shapes(up_lat.ids, up_dor.ids, t_next)
        values = np.array((up_lat.amp, up_dor.amp, up_lat.rate, up_dor.rate, up_lat.absition, up_dor.absition))
        planes = np.add(self.offset, (values[:2, None] @ w) * wave)  # `_shape`, both planes (2, 1, J)
        np.maximum(planes, self.negative_limit, out=planes)
        np.minimum(planes, self.limit, out=planes)
        theta = np.empty(params.n_joints)
        theta[self.joints] = planes
        new = ControllerState(
            t=t_next,
            lateral=_new_state(lateral, state.lateral, up_lat, values[0], values[2], values[4]),
            dorsal=_new_state(dorsal, state.dorsal, up_dor, values[1], values[3], values[5]),
            theta=theta,
            pair_shapes=(w, wave),
            pair_params=self,
        )
        return new, theta

"""The control law's equations, once more, as plainly as they can be written: the oracle the
compiled law is checked against (tests/unit/test_law_oracle.py).

No caches, no slots, no stacked planes, no compiled code and nothing of harness/control but the
parameters' data: windows are a dict from id to their state, every quantity is computed from
its definition at the step it is needed, in Python floats and `math`. The equations, per plane,
at each control step of length dt from time t (docs/MODEL.md; harness/control/law.py's
docstring has the same list):

1. windows: window `id` spans [s_l, s_l + L], s_l = v t + (c - id) L with v = omega / eta when
   they travel (static: the n0 tiles of [0, 1], the outer edges of the end tiles at -+inf);
   travelling windows are dropped when s_l > 1 + margin and born (at A0, at rest, absition 0)
   while s_l + L > -margin, margin = 5 / m. Weight w(s) = sig(m (s - s_l)) - sig(m (s - s_r)).
2. F = sum_i w(s_i) sin(eta s_i - omega t + phase) tau_i.
3. A' = (M A' + dt (F - K (A - A0))) / (M + dt B + dt^2 K).
4. the mode: DS latched per window (or region) on the absition at the step's start
   (NC -> PDC below `lower`, -> NDC above `upper`; PDC -> NC at >= 0; NDC -> NC at <= 0);
   PDC, NDC, NC fixed. The filter: PDC keeps A' >= 0, NDC A' <= 0 (`curvature`: PDC keeps
   A A' >= 0, NDC A A' < 0 and stops at A = 0 instead of crossing it).
5. A += dt A', clipped to +-A_max (the rate then 0).
6. the absition: I += (A - nominal - offset) dt, nominal A0 (`threshold`: under DS the crossed
   threshold while in PDC or NDC); `region`: one absition per fixed region [r L, (r + 1) L],
   of the region's length-weighted amplitude, and each window takes the mode of the region
   holding its centre.
7. set-points at t + dt: theta = kappa + sum_id A_id w_id(s, t + dt) sin(eta s - omega (t + dt)
   + phase), clipped to the joint range; a disabled plane sends 0.
"""

from __future__ import annotations

import math

NC, PDC, NDC = 0, 1, 2
FILTERS = {0: NC, 1: PDC, 2: NDC, 3: NC}  # filter code -> the mode a new window starts in
DS = 3


def sig(x: float) -> float:
    if x == math.inf:
        return 1.0
    if x == -math.inf:
        return 0.0
    return 1.0 / (1.0 + math.exp(-x)) if x >= 0 else math.exp(x) / (1.0 + math.exp(x))


class Plane:
    def __init__(self, p):
        self.p = p
        self.L, self.m = p.window_length, p.slope
        self.margin = 5.0 / self.m
        self.v = p.omega / p.eta if p.travel else 0.0
        self.n0 = max(1, math.floor((1.0 - 1e-9) / self.L) + 1)
        self.c = math.floor((1.0 + self.margin) / self.L + 1e-9) if p.travel else self.n0 - 1
        self.windows: dict[int, dict] = {}
        self.next_id = 0
        if p.travel:
            self.advance(0.0)
        else:
            for _ in range(self.n0):
                self.birth()
        start = FILTERS[p.filter]
        self.region_absition = [0.0] * self.n0 if p.region_scope else None
        self.region_mode = [start] * self.n0 if p.region_scope else None

    def birth(self) -> None:
        self.windows[self.next_id] = {"amp": self.p.a0, "rate": 0.0, "absition": 0.0, "mode": FILTERS[self.p.filter]}
        self.next_id += 1

    def left(self, i: int, t: float) -> float:
        return self.v * t + (self.c - i) * self.L

    def advance(self, t: float) -> None:
        if not self.p.travel:
            return
        for i in [i for i in self.windows if self.left(i, t) > 1.0 + self.margin]:
            del self.windows[i]
        while self.left(self.next_id, t) + self.L > -self.margin:
            self.birth()

    def edges(self, i: int, t: float) -> tuple[float, float]:
        lo = self.left(i, t)
        hi = lo + self.L
        if self.p.travel:
            return lo, hi
        return (-math.inf if lo <= 1e-12 else lo), (math.inf if hi >= 1.0 - 1e-9 else hi)

    def weight(self, i: int, s: float, t: float) -> float:
        lo, hi = self.edges(i, t)
        return sig(self.m * (s - lo)) - sig(self.m * (s - hi))

    def wave(self, s: float, t: float) -> float:
        return math.sin(self.p.eta * s - self.p.omega * t + self.p.phase)

    def next_mode(self, mode: int, absition: float) -> int:
        p = self.p
        if p.filter != DS:
            return FILTERS[p.filter]
        if mode == NC:
            new = PDC if absition < p.lower else NC
            return NDC if absition > p.upper else new
        if mode == PDC:
            return NC if absition >= 0.0 else PDC
        return NC if absition <= 0.0 else NDC

    def nominal(self, mode: int) -> float:
        p = self.p
        if p.threshold_nominal and p.filter == DS:
            return (p.a0, p.lower, p.upper)[mode]
        return p.a0

    def position(self, t: float) -> tuple[int, float]:
        u = self.v * t / self.L
        return math.floor(u), u - math.floor(u)

    def region_of(self, i: int, t: float) -> int:
        n, phi = self.position(t)
        r = n + (1 if phi >= 0.5 else 0) + self.c - i
        return min(max(r, 0), self.n0 - 1)

    def region_amplitudes(self, t: float) -> list[float]:
        n, phi = self.position(t)
        amp = {i: w["amp"] for i, w in self.windows.items()}
        first = self.c + n
        return [(1.0 - phi) * amp.get(first - r, 0.0) + phi * amp.get(first - r + 1, 0.0) for r in range(self.n0)]

    def step(self, t: float, dt: float, tau: list[float]) -> list[float]:
        p = self.p
        if not p.enabled:
            return [0.0] * len(p.s)
        self.advance(t)
        den = p.mass + dt * p.damping + dt * dt * p.stiffness
        regional = p.region_scope
        if regional:
            self.region_mode = [self.next_mode(md, x) for md, x in zip(self.region_mode, self.region_absition)]
        for i, w in self.windows.items():
            force = sum(self.weight(i, s, t) * self.wave(s, t) * tau_i for s, tau_i in zip(p.s, tau))
            a = w["amp"]
            r = (p.mass * w["rate"] + dt * (force - p.stiffness * (a - p.a0))) / den
            md = self.region_mode[self.region_of(i, t)] if regional else self.next_mode(w["mode"], w["absition"])
            if p.curvature_sense:
                if (md == PDC and a * r < 0.0) or (md == NDC and not a * r < 0.0):
                    r = 0.0
            elif (md == PDC and r < 0.0) or (md == NDC and r > 0.0):
                r = 0.0
            a_new = a + dt * r
            if p.curvature_sense and md == NDC and a_new * a < 0.0:
                a_new, r = 0.0, 0.0
            if abs(a_new) > p.max_amp:
                a_new, r = math.copysign(p.max_amp, a_new), 0.0
            w.update(amp=a_new, rate=r, mode=md)
            if not regional:
                w["absition"] += (a_new - self.nominal(md) - p.friction_offset) * dt
        if regional:
            for q, a_r in enumerate(self.region_amplitudes(t)):
                self.region_absition[q] += (a_r - self.nominal(self.region_mode[q]) - p.friction_offset) * dt
            for i, w in self.windows.items():
                w["absition"] = self.region_absition[self.region_of(i, t)]
        return self.setpoints(t + dt)

    def setpoints(self, t: float) -> list[float]:
        p = self.p
        if not p.enabled:
            return [0.0] * len(p.s)
        out = []
        for s in p.s:
            theta = p.offset + sum(w["amp"] * self.weight(i, s, t) for i, w in self.windows.items()) * self.wave(s, t)
            out.append(min(max(theta, -p.joint_limit), p.joint_limit))
        return out


class Law:
    """Both planes of a `ControllerParams`; `step(tau)` -> the joints' set-points for t + dt."""

    def __init__(self, params):
        self.params, self.t = params, 0.0
        self.planes = (Plane(params.lateral), Plane(params.dorsal))
        self.joints = (list(params.lateral_joints), list(params.dorsal_joints))

    def theta(self, per_plane: list[list[float]]) -> list[float]:
        out = [0.0] * self.params.n_joints
        for joints, values in zip(self.joints, per_plane):
            for j, v in zip(joints, values):
                out[j] = v
        return out

    def initial(self) -> list[float]:
        return self.theta([plane.setpoints(0.0) for plane in self.planes])

    def step(self, tau) -> list[float]:
        per_plane = [plane.step(self.t, self.params.dt, [float(tau[j]) for j in joints]) for plane, joints in zip(self.planes, self.joints)]
        self.t += self.params.dt
        return self.theta(per_plane)

"""A trial's time series, typed: what `timeseries.npz` holds, one row per control step.

Rows are control steps k = 0 .. n-1 at t = k dt (the state read before the controller's step k).
Window slots are the controller's fixed slot arrays; a slot is empty where window_id is -1 (its
mode then reads -1). Shapes: n rows, J joints, S slots of the plane.

`to_arrays` / `from_arrays` give the flat npz keys: the trial-wide fields by name, and per plane
`<plane>_<field>` (`lateral_amp`, `dorsal_absition`, ...), the names results have always used,
so old results still load.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from harness.core.names import PLANES


@dataclass
class PlaneSeries:
    """One plane's windows over the trial."""

    amp: np.ndarray
    """(n, S) window amplitude A_d [rad]."""
    amp_rate: np.ndarray
    """(n, S) filtered amplitude rate A_d' [rad/s]."""
    absition: np.ndarray
    """(n, S) absition [rad s]."""
    mode: np.ndarray
    """(n, S) int8 mode code (0 NC, 1 PDC, 2 NDC; -1 empty slot)."""
    window_id: np.ndarray
    """(n, S) int64 id of the window in the slot (-1 empty)."""

    @classmethod
    def allocate(cls, rows: int, slots: int) -> "PlaneSeries":
        return cls(
            amp=np.zeros((rows, slots)),
            amp_rate=np.zeros((rows, slots)),
            absition=np.zeros((rows, slots)),
            mode=np.zeros((rows, slots), dtype=np.int8),
            window_id=np.zeros((rows, slots), dtype=np.int64),
        )


PLANE_FIELDS = tuple(f.name for f in fields(PlaneSeries))


@dataclass
class TrialSeries:
    """Every logged quantity of one trial (see the module docstring)."""

    t: np.ndarray
    """(n,) simulated time [s]."""
    centroid: np.ndarray
    """(n, 3) geometric centre of the robot's links [m]."""
    q: np.ndarray
    """(n, J) joint angles [rad]."""
    tau_ext: np.ndarray
    """(n, J) external joint torque as sensed [N m]."""
    setpoint: np.ndarray
    """(n, J) joint set-point sent (after the servo speed limit) [rad]."""
    max_link_speed: np.ndarray
    """(n,) fastest link's linear speed [m/s]."""
    lateral: PlaneSeries
    dorsal: PlaneSeries

    @classmethod
    def allocate(cls, rows: int, joints: int, lateral_slots: int, dorsal_slots: int) -> "TrialSeries":
        return cls(
            t=np.zeros(rows),
            centroid=np.zeros((rows, 3)),
            q=np.zeros((rows, joints)),
            tau_ext=np.zeros((rows, joints)),
            setpoint=np.zeros((rows, joints)),
            max_link_speed=np.zeros(rows),
            lateral=PlaneSeries.allocate(rows, lateral_slots),
            dorsal=PlaneSeries.allocate(rows, dorsal_slots),
        )

    def plane(self, name: str) -> PlaneSeries:
        if name not in PLANES:
            raise KeyError(f"no plane {name!r} (planes: {', '.join(PLANES)})")
        return getattr(self, name)

    def __len__(self) -> int:
        return len(self.t)

    def truncated(self, rows: int) -> "TrialSeries":
        """The first `rows` rows (views, no copy)."""
        top = {name: getattr(self, name)[:rows] for name in TRIAL_FIELDS}
        planes = {p: PlaneSeries(**{f: getattr(self.plane(p), f)[:rows] for f in PLANE_FIELDS}) for p in PLANES}
        return TrialSeries(**top, **planes)

    def to_arrays(self) -> dict[str, np.ndarray]:
        out = {name: getattr(self, name) for name in TRIAL_FIELDS}
        for p in PLANES:
            plane = self.plane(p)
            out.update({plane_key(p, f): getattr(plane, f) for f in PLANE_FIELDS})
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "TrialSeries":
        """Inverse of `to_arrays` (e.g. of a loaded `timeseries.npz`); raises KeyError naming a missing key."""
        top = {name: np.asarray(arrays[name]) for name in TRIAL_FIELDS}
        planes = {p: PlaneSeries(**{f: np.asarray(arrays[plane_key(p, f)]) for f in PLANE_FIELDS}) for p in PLANES}
        return cls(**top, **planes)


TRIAL_FIELDS = ("t", "centroid", "q", "tau_ext", "setpoint", "max_link_speed")


def plane_key(plane: str, field: str) -> str:
    """npz key of a plane's field: `lateral_amp`, `dorsal_mode`, ..."""
    return f"{plane}_{field}"


def load_timeseries(path) -> TrialSeries:
    with np.load(path, allow_pickle=False) as data:
        return TrialSeries.from_arrays({key: data[key] for key in data.files})

"""The control law's parameters, per plane and for both planes: what the law (`law.py`) is built
from. Typed values from the config (`build.py`) and the quantities derived from them."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from harness.control import windows as win
from harness.core.names import MODE_NC, MODE_NDC, MODE_PDC

FILTER_CODES = {"NC": 0, "PDC": 1, "NDC": 2, "DS": 3}
"""Filter codes of the controllers (the law's `filter` parameter)."""
FILTER_DS = FILTER_CODES["DS"]
_INITIAL_MODES = (MODE_NC, MODE_PDC, MODE_NDC, MODE_NC)  # by filter code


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
    def initial_mode(self) -> int:
        """The mode a new window (or region) starts in: the controller's, NC under DS."""
        return _INITIAL_MODES[self.filter]

    @cached_property
    def nominal_by_mode(self) -> tuple[float, float, float]:
        """Amplitude the absition integrates against, by mode code (NC, PDC, NDC) [rad]."""
        if self.threshold_nominal and self.filter == FILTER_DS:
            return (self.a0, self.lower, self.upper)
        return (self.a0, self.a0, self.a0)

    @cached_property
    def speed(self) -> float:
        """Window (and wave) speed along the body [s-units/s]."""
        return self.omega / self.eta if self.travel else 0.0

    @cached_property
    def n0(self) -> int:
        """Windows tiling the body when they do not travel (and regions of the region scope)."""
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

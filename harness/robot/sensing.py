"""Joint torque sensing: from the servo's torque to the controller's `tau_ext` (pure numpy).

Sign convention: `tau_ext_k > 0` when the environment pushes joint k toward larger angles.
The series-elastic element reads the torque the joint's motor transmits, `tau_motor` (positive
when the motor drives the joint toward larger angles). In quasi-static contact the motor holds
the environment's torque, `tau_motor + tau_env = 0`, so the estimate is

    tau_ext = lowpass(-(tau_motor + noise) + bias)

with white noise (std `noise_std_nm` per reading) and a per-joint constant bias (std
`bias_std_nm`, drawn once per trial), both from the trial's own random generator, and a
first-order low-pass of time constant `filter_time_constant_s` (the elastic element's bandwidth;
it also averages the constraint solver's step-to-step jitter).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from harness.config.schema import SensorConfig


NOISE_BLOCK = 64
"""Readings of noise drawn per generator call: the generator gives the same numbers in blocks as
one reading at a time (row by row), at a fraction of the calls."""


@dataclass
class TorqueSensor:
    noise_std: float
    bias: np.ndarray  # (joints,) [N m]
    alpha: float  # low-pass blend per reading, 1 = no filter
    rng: np.random.Generator
    estimate: np.ndarray  # (joints,) current tau_ext [N m]
    primed: bool = False
    _noise: list = field(default_factory=list, repr=False)  # rows drawn, not yet used
    _next: int = 0  # next row of _noise
    _bias: list = field(default_factory=list, repr=False)  # `bias` as Python floats
    _estimate: list = field(default_factory=list, repr=False)  # `estimate` as Python floats

    def __post_init__(self) -> None:
        self._bias = np.asarray(self.bias, dtype=float).tolist()
        self._estimate = np.asarray(self.estimate, dtype=float).tolist()

    @classmethod
    def create(cls, cfg: SensorConfig, n_joints: int, dt: float, rng: np.random.Generator) -> "TorqueSensor":
        bias = rng.normal(0.0, cfg.bias_std_nm, n_joints) if cfg.bias_std_nm > 0 else np.zeros(n_joints)
        tc = cfg.filter_time_constant_s
        alpha = 1.0 if tc <= 0 else 1.0 - np.exp(-dt / tc)
        return cls(noise_std=cfg.noise_std_nm, bias=bias, alpha=float(alpha), rng=rng, estimate=np.zeros(n_joints))

    def update(self, tau_motor: Sequence[float]) -> np.ndarray:
        """One reading of the motor torques (joints,) [N m] -> tau_ext (joints,) [N m], a new array.

        On Python floats, element by element in the order of the array form
        `bias - (tau_motor + noise)`, then `estimate + (raw - estimate) * alpha`: the same values
        (tests/unit/test_values_control.py), without a numpy call per operation."""
        if self.noise_std > 0:
            if self._next == len(self._noise):
                self._noise = self.rng.normal(0.0, self.noise_std, (NOISE_BLOCK, len(self.bias))).tolist()
                self._next = 0
            noise = self._noise[self._next]
            self._next += 1
            raw = [b - (t + n) for b, t, n in zip(self._bias, tau_motor, noise)]
        else:
            raw = [b - t for b, t in zip(self._bias, tau_motor)]
        if self.primed:
            alpha = self.alpha
            raw = [e + (r - e) * alpha for e, r in zip(self._estimate, raw)]
        self.primed = True
        self._estimate = raw
        self.estimate = np.array(raw)
        return self.estimate

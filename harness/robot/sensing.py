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
from numba import njit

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
    _noise: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)  # rows drawn (NOISE_BLOCK, joints)
    _next: int = 0  # next row of _noise

    def __post_init__(self) -> None:
        self.bias = np.asarray(self.bias, dtype=float)
        self.estimate = np.asarray(self.estimate, dtype=float)

    @classmethod
    def create(cls, cfg: SensorConfig, n_joints: int, dt: float, rng: np.random.Generator) -> "TorqueSensor":
        bias = rng.normal(0.0, cfg.bias_std_nm, n_joints) if cfg.bias_std_nm > 0 else np.zeros(n_joints)
        tc = cfg.filter_time_constant_s
        alpha = 1.0 if tc <= 0 else 1.0 - np.exp(-dt / tc)
        return cls(noise_std=cfg.noise_std_nm, bias=bias, alpha=float(alpha), rng=rng, estimate=np.zeros(n_joints))

    def next_noise(self) -> np.ndarray | None:
        """The next reading's noise (joints,) [N m] from the trial's generator, None without noise."""
        if self.noise_std <= 0:
            return None
        if self._next == len(self._noise):
            self._noise = self.rng.normal(0.0, self.noise_std, (NOISE_BLOCK, len(self.bias)))
            self._next = 0
        row = self._noise[self._next]
        self._next += 1
        return row

    def update(self, tau_motor: Sequence[float]) -> np.ndarray:
        """One reading of the motor torques (joints,) [N m] -> tau_ext (joints,) [N m], a new array
        (`filter_reading`)."""
        tau = np.asarray(tau_motor, dtype=float)
        noise = self.next_noise()
        has_noise = noise is not None
        if noise is None:
            noise = tau  # unused
        estimate = np.empty_like(tau)
        filter_reading(self.bias, tau, noise, has_noise, self.estimate, self.alpha, self.primed, estimate)
        self.primed = True
        self.estimate = estimate
        return estimate


def filter_reading(bias, tau_motor, noise, has_noise, estimate, alpha, primed, out):  # pragma: no cover (compiled)
    """out = tau_ext of one reading: raw = bias - (tau_motor + noise) (bias - tau_motor without
    noise), then, once primed, estimate + (raw - estimate) alpha (the low-pass). Element by
    element; `out` may be `estimate`."""
    for i in range(tau_motor.size):
        raw = bias[i] - (tau_motor[i] + noise[i]) if has_noise else bias[i] - tau_motor[i]
        out[i] = estimate[i] + (raw - estimate[i]) * alpha if primed else raw


filter_reading = njit(cache=True)(filter_reading)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)

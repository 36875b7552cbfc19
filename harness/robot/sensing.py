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
    _noise: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)  # drawn, not yet used
    _next: int = 0  # next row of _noise

    @classmethod
    def create(cls, cfg: SensorConfig, n_joints: int, dt: float, rng: np.random.Generator) -> "TorqueSensor":
        bias = rng.normal(0.0, cfg.bias_std_nm, n_joints) if cfg.bias_std_nm > 0 else np.zeros(n_joints)
        tc = cfg.filter_time_constant_s
        alpha = 1.0 if tc <= 0 else 1.0 - np.exp(-dt / tc)
        return cls(noise_std=cfg.noise_std_nm, bias=bias, alpha=float(alpha), rng=rng, estimate=np.zeros(n_joints))

    def update(self, tau_motor: np.ndarray) -> np.ndarray:
        """One reading of the motor torques (joints,) [N m] -> tau_ext (joints,) [N m].

        The returned array is the sensor's estimate, updated in place by the next reading."""
        if self.noise_std > 0:
            if self._next == len(self._noise):
                self._noise = self.rng.normal(0.0, self.noise_std, (NOISE_BLOCK, len(self.bias)))
                self._next = 0
            noise = self._noise[self._next]
            self._next += 1
            raw = np.subtract(self.bias, np.add(tau_motor, noise))  # -reading + bias
        else:
            raw = np.subtract(self.bias, tau_motor)
        if not self.primed:
            self.estimate = raw
            self.primed = True
        else:
            raw -= self.estimate
            raw *= self.alpha
            self.estimate += raw  # estimate += alpha (raw - estimate)
        return self.estimate

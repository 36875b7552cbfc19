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

from dataclasses import dataclass

import numpy as np

from harness.config.schema import SensorConfig


@dataclass
class TorqueSensor:
    noise_std: float
    bias: np.ndarray  # (joints,) [N m]
    alpha: float  # low-pass blend per reading, 1 = no filter
    rng: np.random.Generator
    estimate: np.ndarray  # (joints,) current tau_ext [N m]
    primed: bool = False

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
            raw = self.rng.normal(0.0, self.noise_std, np.shape(tau_motor))
            np.add(tau_motor, raw, out=raw)  # the reading: tau_motor + noise
            np.negative(raw, out=raw)
        else:
            raw = np.negative(tau_motor)
        raw += self.bias  # raw = -reading + bias
        if not self.primed:
            self.estimate = raw
            self.primed = True
        else:
            raw -= self.estimate
            raw *= self.alpha
            self.estimate += raw  # estimate += alpha (raw - estimate)
        return self.estimate

"""Controllers as plug-ins: one protocol, one registry by name.

A controller is built once per trial from the experiment's config and the robot's dimensions,
then stepped at the control rate:

    controller = Class(config, robot)          # config: the ExperimentConfig; robot: `Robot`
    theta = controller.step(sensed)            # sensed: `Sensed` (q, tau, t) -> (N,) set-points [rad]

`sensed.q` are the joint angles [rad], `sensed.tau` the SEA torque readings after the sensor's
filter and noise, the same tau_ext the paper's controllers see [N m], `sensed.t` the time since
the trial's start [s]. The set-points go through the same slew limit (the servos' speed limit)
and joint limits as the paper's controllers' do. A plug-in is plain Python: it needs no import
of harness (duck typing), may use numpy, and declares a `version` string that enters its
trials' hash (change it when the controller's behaviour changes, so resume reruns its trials).

The registry (`controller_class`) names the four paper controllers (`PaperController`, the
compiled law, which the trial loop runs in its compiled kernel) and finds every other name
through `harness.core.plugins` (a `harness.controllers` entry point, or `module:Class`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from harness.control.build import controller_params, joint_planes
from harness.control.law import Law
from harness.core import plugins
from harness.core.names import CONTROLLERS


@dataclass(frozen=True)
class Robot:
    """What a controller knows of the robot."""

    n_joints: int
    lateral_joints: tuple[int, ...]
    """indices of the yaw (lateral) joints, head first"""
    dorsal_joints: tuple[int, ...]
    """indices of the pitch (dorsal) joints"""
    module_length_m: float
    joint_limit_rad: float
    speed_limit_rad_s: float
    torque_limit_nm: float
    dt: float
    """the control period [s]"""


@dataclass(frozen=True)
class Sensed:
    """What a controller reads at one control step."""

    q: np.ndarray
    """(N,) joint angles [rad]"""
    tau: np.ndarray
    """(N,) torque readings (tau_ext) [N m]"""
    t: float
    """time since the trial's start [s]"""


class Controller(Protocol):
    """The protocol of a controller (the module docstring)."""

    version: str

    def step(self, sensed: Sensed) -> np.ndarray: ...


class PaperController:
    """NC, NDC, PDC or DS through the protocol: the compiled law stepped in Python (the trial
    loop runs the same law in its compiled kernel; this class serves callers outside it)."""

    version = "paper"

    def __init__(self, config, robot: Robot, name: str, friction_offsets: tuple[float, float] = (0.0, 0.0)):
        self.params = controller_params(config.snake, config.controller, name, robot.dt, friction_offsets)
        self.law = Law.of(self.params)
        self.state = self.law.init()

    def step(self, sensed: Sensed) -> np.ndarray:
        self.state, theta = self.law.step(self.state, np.asarray(sensed.tau, dtype=float))
        return theta


def controller_class(name: str) -> type:
    """The class behind a controller's name: `PaperController` for NC, NDC, PDC and DS, else the
    plug-in (`harness.core.plugins.resolve`)."""
    return PaperController if name in CONTROLLERS else plugins.resolve(name)


def robot_of(snake, dt: float) -> Robot:
    """`Robot` of a `SnakeConfig` at control period dt."""
    lateral, dorsal = joint_planes(snake.modules)
    return Robot(
        n_joints=snake.modules, lateral_joints=tuple(int(i) for i in lateral), dorsal_joints=tuple(int(i) for i in dorsal),
        module_length_m=snake.module_length_m, joint_limit_rad=snake.joint_limit_rad,
        speed_limit_rad_s=snake.speed_limit_rad_s, torque_limit_nm=snake.torque_limit_nm, dt=dt,
    )  # fmt: skip


def build_plugin(name: str, config, robot: Robot):
    """A plug-in controller built for one trial."""
    return plugins.resolve(name)(config, robot)

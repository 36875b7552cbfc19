"""Controller parameters from the typed config: which joint is in which plane, and the filter."""

from __future__ import annotations

import numpy as np

from harness.config.schema import ControllerConfig, PlaneConfig, SnakeConfig
from harness.control.params import FILTER_CODES, ControllerParams, PlaneParams


def joint_planes(modules: int) -> tuple[np.ndarray, np.ndarray]:
    """(lateral, dorsal) joint indices: even 0-based indices are lateral (yaw), odd are dorsal."""
    idx = np.arange(modules)
    return idx[idx % 2 == 0], idx[idx % 2 == 1]


def body_coordinates(modules: int) -> np.ndarray:
    """s of each joint: 0 at the first (head) joint, 1 at the last (tail) joint."""
    return np.linspace(0.0, 1.0, modules)


def plane_params(
    cfg: PlaneConfig, s: np.ndarray, filter_name: str, friction_offset: float, joint_limit: float
) -> PlaneParams:
    lower, upper = cfg.thresholds()
    return PlaneParams(
        s=s,
        enabled=cfg.enabled,
        a0=cfg.nominal_amplitude_rad,
        offset=cfg.offset_rad,
        eta=cfg.spatial_frequency,
        omega=cfg.temporal_frequency_rad_s,
        phase=cfg.phase_rad,
        window_length=1.0 / cfg.windows,
        slope=cfg.window_slope,
        travel=cfg.window_travel and cfg.temporal_frequency_rad_s > 0,
        mass=cfg.mass,
        damping=cfg.damping,
        stiffness=cfg.stiffness,
        max_amp=cfg.max_amplitude_rad,
        lower=lower,
        upper=upper,
        friction_offset=friction_offset,
        filter=FILTER_CODES[filter_name],
        joint_limit=joint_limit,
        region_scope=cfg.absition_scope == "region",
        curvature_sense=cfg.directional_sense == "curvature",
        threshold_nominal=cfg.mode_nominal == "threshold",
    )


def controller_params(
    snake: SnakeConfig,
    controller: ControllerConfig,
    filter_name: str,
    dt: float,
    friction_offsets: tuple[float, float] = (0.0, 0.0),
) -> ControllerParams:
    """friction_offsets: (lateral, dorsal) absition offsets [rad]."""
    lat_idx, dor_idx = joint_planes(snake.modules)
    s = body_coordinates(snake.modules)
    return ControllerParams(
        lateral=plane_params(controller.lateral, s[lat_idx], filter_name, friction_offsets[0], snake.joint_limit_rad),
        dorsal=plane_params(controller.dorsal, s[dor_idx], filter_name, friction_offsets[1], snake.joint_limit_rad),
        lateral_joints=lat_idx,
        dorsal_joints=dor_idx,
        n_joints=snake.modules,
        dt=dt,
        name=filter_name,
    )

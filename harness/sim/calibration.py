"""Friction-offset calibration of the absition (paper section III-A; docs/MODEL.md, "Absition").

Ground friction alone shifts A_d from A0 by a roughly constant amount. It is measured once per
snake, skin, gait and admittance: NC on flat ground (no obstacles) for `calibration.duration_s`,
and the offset of a plane is the mean of A_d - A0 over every sample after `transient_s` of every
window whose centre is on the body (windows half off the head or tail feel little torque and
would bias the mean toward zero). Windows travel through the whole body during their life, so
one offset per plane serves every window. The result is cached by a hash of everything it
depends on, and recorded with each trial.
"""

from __future__ import annotations

import importlib.metadata

import logging
from pathlib import Path

import numpy as np

from harness.config.load import canonical_hash
from harness.config.schema import ExperimentConfig, FlatWorld, PlaneConfig
from harness.control.build import controller_params
from harness.core.atomic import atomic_write_json, read_json
from harness.core.names import PLANES
from harness.core.seeds import TrialSeeds
from harness.sim.metrics import on_body
from harness.sim.timeseries import TrialSeries
from harness.sim.trial import run_trial

log = logging.getLogger(__name__)

CALIBRATION_VERSION = 2
_IGNORED_PLANE_FIELDS = {
    "absition_thresholds_rad_s", "friction_offset_rad", "absition_scope", "directional_sense", "mode_nominal",
}  # fmt: skip
"""Plane fields that cannot change the calibration: it runs NC, whose amplitudes no threshold,
filter reading or absition scope touches (and the offset is what it measures)."""


def calibration_key(cfg: ExperimentConfig) -> str:
    planes = {
        name: getattr(cfg.controller, name).model_dump(mode="json", exclude=_IGNORED_PLANE_FIELDS)
        for name in PLANES
    }
    payload = {
        "version": CALIBRATION_VERSION,
        "snake": cfg.snake.model_dump(mode="json"),
        "planes": planes,
        "calibration": cfg.controller.calibration.model_dump(mode="json"),
        "rates": [cfg.trial.physics_rate_hz, cfg.trial.control_rate_hz],
    }
    if cfg.engine != "pybullet":  # each engine, and each of its versions, calibrates its own; PyBullet keeps its keys
        payload["engine"] = cfg.engine
        payload["engine_version"] = importlib.metadata.version(cfg.engine)
    return canonical_hash(payload)


def _plane_offset(cfg: ExperimentConfig, plane: str, ts: TrialSeries, params) -> float:
    plane_params = getattr(params, plane)
    a0 = plane_params.a0
    t = ts.t
    ids = ts.plane(plane).window_id
    amp = ts.plane(plane).amp
    use = on_body(getattr(cfg.controller, plane), ids, t) & (t[:, None] >= cfg.controller.calibration.transient_s)
    if not use.any():
        return 0.0
    return float(np.mean(amp[use] - a0))


def measure_offsets(cfg: ExperimentConfig, cache_dir: Path | None) -> dict:
    """Run the calibration (no cache): {"lateral": rad, "dorsal": rad, ...}."""
    cal = cfg.controller.calibration
    flat = FlatWorld(ground_friction=cal.ground_friction)
    controller = cfg.controller.model_copy(
        update={
            "lateral": cfg.controller.lateral.model_copy(update={"friction_offset_rad": 0.0}),
            "dorsal": cfg.controller.dorsal.model_copy(update={"friction_offset_rad": 0.0}),
        }
    )
    cal_cfg = cfg.model_copy(update={"world": flat, "controller": controller})
    seeds = TrialSeeds(master=0, world=0, pose_key=(9, 0), repeat_key=(9, 0, 0))
    result = run_trial(cal_cfg, "NC", 0, seeds, (0.0, 0.0), cache_dir, duration_s=cal.duration_s)
    if result.status != "ok":
        raise RuntimeError(f"friction-offset calibration on flat ground failed: {result.reason}")
    params = controller_params(cfg.snake, controller, "NC", 1.0 / cfg.trial.control_rate_hz)
    return {
        "lateral": _plane_offset(cfg, "lateral", result.timeseries, params),
        "dorsal": _plane_offset(cfg, "dorsal", result.timeseries, params),
        "flat_velocity_bl_per_min": result.metrics["velocity_bl_per_min"],
        "duration_s": cal.duration_s,
        "transient_s": cal.transient_s,
    }


def friction_offsets(cfg: ExperimentConfig, cache_dir: Path | None) -> dict:
    """Offsets per plane [rad], from the config when given, else from the (cached) calibration.

    Returns {"lateral": .., "dorsal": .., "source": {...}, "key": ..}.
    """
    lat: PlaneConfig = cfg.controller.lateral
    dor: PlaneConfig = cfg.controller.dorsal
    need = (lat.friction_offset_rad is None and lat.enabled) or (dor.friction_offset_rad is None and dor.enabled)
    measured: dict = {}
    key = calibration_key(cfg)
    if need:
        path = cache_dir / "calibration" / f"{key}.json" if cache_dir is not None else None
        cached = read_json(path) if path is not None and path.exists() else None
        if cached is not None and cached.get("key") == key and {"lateral", "dorsal"} <= cached.keys():
            measured = cached
        else:
            if path is not None and path.exists():
                log.warning("calibration cache %s is unreadable or stale: measuring again", path)
            log.info("calibrating the friction offset on flat ground (%.0f s simulated)", cfg.controller.calibration.duration_s)
            measured = {"key": key, **measure_offsets(cfg, cache_dir)}
            if path is not None:
                atomic_write_json(path, measured)

    def pick(plane: PlaneConfig, name: str) -> tuple[float, str]:
        if not plane.enabled:
            return 0.0, "plane disabled"
        if plane.friction_offset_rad is not None:
            return float(plane.friction_offset_rad), "config"
        return float(measured[name]), "calibration"

    lat_value, lat_src = pick(lat, "lateral")
    dor_value, dor_src = pick(dor, "dorsal")
    return {
        "lateral": lat_value,
        "dorsal": dor_value,
        "source": {"lateral": lat_src, "dorsal": dor_src},
        "key": key,
        "calibration": {k: v for k, v in measured.items() if k not in ("lateral", "dorsal")} or None,
    }

"""Typed experiment configuration: every default, its meaning and its unit, in one place.

YAML files are only the serialized form of these models. Every model forbids unknown keys and
validates ranges at load, so a typo in a config fails in seconds with the file and field named.
Units are in the field names where it helps (`_m`, `_s`, `_rad`, `_hz`, `_nm`) and in each
description.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from harness.core import plugins
from harness.core.names import CONTROLLERS, ControllerName


class Strict(BaseModel):
    """Base of every config section: unknown keys and loose types are errors."""

    model_config = ConfigDict(extra="forbid", strict=True, validate_default=True)


PositiveFloat = Annotated[float, Field(gt=0)]


# ----------------------------------------------------------------------------------- snake ---
class SkinConfig(Strict):
    """Friction model of the robot's skin, applied to every link.

    Link frames have x along the body (head to tail), y and z across it. PyBullet's
    anisotropic friction scales the friction coefficient along each local axis; the skin's
    coefficients map as: x -> friction * along_ratio, y and z -> friction. Bullet combines two
    bodies' coefficients by multiplication, so skin 0.9 on ground 1.0 gives 0.9.

    Contacts of the skin are compliant (a spring-damper normal law instead of PyBullet's rigid
    contact): the real robot wears a padded skin, and with rigid contacts a body squeezed between
    static rocks by its own motors was resolved by pushing joints through their limits (up to
    2.4 rad on a +-1.57 rad joint) and 5-34 m/s contact pops. At 3e4 N/m a module's weight
    compresses the skin by 0.07 mm; in the same 120 s rock-pile trial no joint left its range
    and links stayed below 2.1 m/s.
    """

    friction: float = Field(0.9, gt=0, le=5, description="lateral friction coefficient across the body [-]")
    along_ratio: float = Field(
        0.3,
        gt=0,
        le=1,
        description=(
            "friction along the body axis divided by friction across it [-] (the default 0.3 is the "
            "harness's old choice for flat-ground progress, outside the skin's declared range 0.5-1.0: "
            "configs/rock_pile.yaml sets 0.75, configs/peg_array.yaml the bare shell's 1.0; docs/MODEL.md, "
            "'Contacts per environment')"
        ),
    )
    rolling_friction: float = Field(0.0, ge=0, le=1, description="rolling friction coefficient [m]")
    spinning_friction: float = Field(0.001, ge=0, le=1, description="spinning (torsional) friction coefficient [m]")
    restitution: float = Field(0.0, ge=0, le=1, description="coefficient of restitution [-]")
    contact_stiffness_n_m: float = Field(
        3.0e4, gt=0, description="normal stiffness of the padded skin's contacts [N/m]"
    )
    contact_damping_n_s_m: float = Field(
        150.0, ge=0, description="normal damping of the skin's contacts (~critical for one module) [N s/m]"
    )


class ActuatorConfig(Strict):
    """Low-level joint servo: PyBullet's implicit position motor, torque and speed limited.

    The motor solves `tau = kp * (q_set - q) / dt_ish + kd * (0 - qdot)` inside the constraint
    solver (implicit, stable), clamped at the snake's torque limit. It stands for the robot's
    embedded PID on the series-elastic joint.
    """

    position_gain: float = Field(0.3, gt=0, le=1, description="PyBullet positionGain (ERP-like, per step) [-]")
    velocity_gain: float = Field(1.0, ge=0, le=10, description="PyBullet velocityGain [-]")


class SensorConfig(Strict):
    """Joint torque sensing: what the series-elastic element reads, and its imperfections."""

    noise_std_nm: float = Field(0.05, ge=0, description="white noise on each torque reading, std [N m]")
    bias_std_nm: float = Field(0.0, ge=0, description="per-joint constant bias drawn once per trial, std [N m]")
    filter_time_constant_s: float = Field(
        0.05, ge=0, description="first-order low-pass on tau_ext (0 = off) [s]"
    )


class SnakeConfig(Strict):
    """The SEA snake: 16 identical modules, alternating joint axes (defaults: CMU SEA snake).

    Joint k (0-based from the head) sits between link k and link k+1. Even k are lateral joints
    (yaw axis, local z, when the robot lies flat); odd k are dorsal joints (pitch axis, local y).
    In the paper's 1-based numbering the lateral joints are the odd ones.
    """

    modules: int = Field(16, ge=2, le=64, description="number of actuated modules (= joints) [-]")
    module_length_m: float = Field(0.0639, gt=0, le=1, description="joint-to-joint spacing of one module [m]")
    diameter_m: float = Field(0.051, gt=0, le=1, description="module diameter [m]")
    module_mass_kg: float = Field(0.205, gt=0, le=100, description="mass of one module [kg]")
    end_cap_length_m: float = Field(0.0738, ge=0, le=1, description="length of the head and of the tail piece [m]")
    end_cap_mass_kg: float = Field(0.19, ge=0, le=100, description="mass of the head and of the tail piece [kg]")
    joint_limit_rad: float = Field(math.pi / 2, gt=0, le=math.pi, description="joint range is +- this [rad]")
    torque_limit_nm: float = Field(7.0, gt=0, le=1000, description="joint torque limit [N m]")
    speed_limit_rad_s: float = Field(2.2, gt=0, le=100, description="joint speed limit [rad/s]")
    joint_damping: float = Field(0.1, ge=0, le=100, description="viscous joint damping [N m s/rad]")
    collision: Literal["capsule", "cylinder"] = Field("capsule", description="link collision shape")
    self_collision: bool = Field(True, description="collide non-adjacent modules with each other")
    skin: SkinConfig = Field(default_factory=SkinConfig, description="skin friction model")
    actuator: ActuatorConfig = Field(default_factory=ActuatorConfig, description="joint servo")
    sensor: SensorConfig = Field(default_factory=SensorConfig, description="torque sensing")

    @property
    def length_m(self) -> float:
        """Whole robot length, head and tail pieces included [m]: the 'body length' unit."""
        return self.modules * self.module_length_m + 2 * self.end_cap_length_m

    @property
    def mass_kg(self) -> float:
        return self.modules * self.module_mass_kg + 2 * self.end_cap_mass_kg


# ------------------------------------------------------------------------------ controller ---
class PlaneConfig(Strict):
    """Shape-based compliance in one plane (lateral or dorsal): gait, windows, admittance, DS.

    Body coordinate s runs from 0 at the robot's first joint (head) to 1 at its last (tail);
    joint k of N sits at s = k / (N - 1), whichever plane it belongs to.
    theta(s, t) = offset + A(s, t) * sin(eta * s - omega * t + phase).
    """

    enabled: bool = Field(True, description="False holds this plane's joints straight")
    nominal_amplitude_rad: float = Field(math.pi / 5, ge=0, le=math.pi / 2, description="A0 of every window [rad]")
    offset_rad: float = Field(0.0, ge=-math.pi / 2, le=math.pi / 2, description="kappa, angular offset [rad]")
    spatial_frequency: float = Field(
        3 * math.pi, gt=0, le=100, description="eta, per unit s (3 pi = 1.5 waves on the body) [rad]"
    )
    temporal_frequency_rad_s: float = Field(2.0, ge=0, le=50, description="omega [rad/s]")
    phase_rad: float = Field(0.0, description="phase of this plane's wave [rad]")
    windows: int = Field(3, ge=1, le=32, description="activation windows on the body at a time [-]")
    window_slope: float = Field(150.0, gt=0, description="m, slope of the window sigmoids [1/unit s]")
    window_travel: bool = Field(True, description="windows travel tailward at the wave speed omega/eta")
    mass: float = Field(0.5, gt=0, description="M of the amplitude admittance [N m s^2/rad]")
    damping: float = Field(4.0, ge=0, description="B of the amplitude admittance [N m s/rad]")
    stiffness: float = Field(6.0, ge=0, description="K of the amplitude admittance [N m/rad]")
    max_amplitude_rad: float = Field(math.pi / 2, gt=0, le=math.pi, description="|A_d| is clamped to this [rad]")
    absition_thresholds_rad_s: Optional[list[float]] = Field(
        None,
        min_length=2,
        max_length=2,
        description="[lower, upper] DS thresholds on the absition [rad s]; null = [-2 A0, +2 A0]",
    )
    friction_offset_rad: Optional[float] = Field(
        None, description="absition friction offset [rad]; null = calibrate on flat ground with NC"
    )
    absition_scope: Literal["window", "region"] = Field(
        "window",
        description=(
            "what one absition belongs to. Reads eq. 7, 'the summation of the difference between the "
            "desired and the nominal shape parameter for the jth activation window over time', "
            "against Figs. 2 and 6, which plot absitions of 'the head (window 1), mid-section "
            "(window 2) and tail (window 3)' over 80 s. window: one per travelling window, 0 at its "
            "birth ('When a new window is initiated at the head, it is set to the nominal amplitude'), "
            "dropped with it, DS mode per window. region: one per fixed body region (the tiling of "
            "the body into `windows` equal parts), never reset; it integrates the amplitude averaged "
            "over the region; the DS mode is latched per region and each window is filtered by the "
            "mode of the region holding its centre (harness/control/law.py)"
        ),
    )
    directional_sense: Literal["amplitude", "curvature"] = Field(
        "amplitude",
        description=(
            "what PDC and NDC filter. Reads 'we can either admit forces resulting in increases in "
            "curvature, which we denote positive directional compliance, or admit forces resulting in "
            "decreases in curvature' (section IV-B) against eqs. 8-9, which filter the sign of A_d'. "
            "amplitude: PDC keeps A' >= 0, NDC keeps A' <= 0 (eqs. 8-9). curvature: PDC keeps A' "
            "when sign(A) A' >= 0 (|A| may only grow), NDC when sign(A) A' < 0 (|A| may only shrink, "
            "stopping at 0). The same while A > 0; they differ where A changes sign (dorsal, A0 = 0)"
        ),
    )
    mode_nominal: Literal["a0", "threshold"] = Field(
        "a0",
        description=(
            "what the absition integrates against while DS is in PDC or NDC. Reads 'When directional "
            "compliance is enabled, these thresholds serve as new nominal amplitudes when calculating "
            "the amplitude absition' (section IV-C). a0: always A0 (the thresholds, in rad s, are "
            "not amplitudes; the mode lasts until the unchanged absition returns to zero). "
            "threshold: the crossed threshold's number as an amplitude [rad] (lower in PDC, upper in "
            "NDC; the paper writes them as 2 A0), so the absition runs back to zero and the episode "
            "ends. NC, PDC and NDC controllers always use A0"
        ),
    )

    @model_validator(mode="after")
    def _check(self) -> "PlaneConfig":
        if self.absition_thresholds_rad_s is not None:
            lower, upper = self.absition_thresholds_rad_s
            if not lower < 0 < upper:
                raise ValueError(
                    f"absition_thresholds_rad_s: need lower < 0 < upper (got [{lower}, {upper}])"
                )
        return self

    def thresholds(self) -> tuple[float, float]:
        """(lower, upper) absition thresholds [rad s]."""
        if self.absition_thresholds_rad_s is not None:
            lower, upper = self.absition_thresholds_rad_s
            return float(lower), float(upper)
        return -2.0 * self.nominal_amplitude_rad, 2.0 * self.nominal_amplitude_rad


class DorsalPlaneConfig(PlaneConfig):
    """The dorsal (pitch) plane: as PlaneConfig, with A0 = 0 and explicit thresholds.

    A0 = 0 in the rock pile, so the paper's +-2 A0 thresholds collapse to zero. The default
    +-0.4 rad s is twice the dorsal amplitude (0.2 rad) at which a half wave (1/3 of the body,
    wavelength lambda = 2/3 body = 0.78 m) lifts by about one body radius:
    0.2 rad * lambda / (2 pi) = 0.2 * 0.124 m = 0.025 m. It mirrors the lateral rule (2 x a
    reference amplitude) with a reference amplitude set by the robot's own size.

    The dorsal admittance is stiffer and more damped than the lateral one (K 20 vs 6, B 10 vs 4):
    on flat ground the lateral undulation itself loads the pitch joints (about 0.3-1.3 N m), and
    with the lateral gains the dorsal amplitude then wobbled by ~0.015 rad at the gait frequency,
    enough to shift the robot's weight between links on rigid ground: NC made 0.25 body lengths
    in 20 s on flat ground against 0.87 with both planes rigid. With K 20, B 10 the wobble is
    ~0.001 rad and NC makes 0.83; a 2 N m push on a window still bends it by 0.1 rad.
    """

    nominal_amplitude_rad: float = Field(0.0, ge=0, le=math.pi / 2, description="A0 of every window [rad]")
    damping: float = Field(10.0, ge=0, description="B of the amplitude admittance [N m s/rad]")
    stiffness: float = Field(20.0, ge=0, description="K of the amplitude admittance [N m/rad]")
    absition_thresholds_rad_s: Optional[list[float]] = Field(
        [-0.4, 0.4],
        min_length=2,
        max_length=2,
        description="[lower, upper] DS thresholds on the absition [rad s]; null = [-2 A0, +2 A0]",
    )


class CalibrationConfig(Strict):
    """Friction-offset calibration: NC on flat ground, mean of A_d - A0 after a transient."""

    duration_s: float = Field(20.0, gt=0, le=600, description="simulated time on flat ground [s]")
    transient_s: float = Field(6.0, ge=0, description="initial time left out of the mean [s]")
    ground_friction: float = Field(1.0, gt=0, le=5, description="friction of the calibration ground [-]")

    @model_validator(mode="after")
    def _check(self) -> "CalibrationConfig":
        if self.transient_s >= self.duration_s:
            raise ValueError(
                f"transient_s: must be < duration_s (got {self.transient_s} >= {self.duration_s})"
            )
        return self


class ControllerConfig(Strict):
    """The two-plane controller. Variants (NC, PDC, NDC, DS) differ only by their filter."""

    lateral: PlaneConfig = Field(default_factory=PlaneConfig, description="lateral (yaw) plane")
    dorsal: DorsalPlaneConfig = Field(default_factory=DorsalPlaneConfig, description="dorsal (pitch) plane")
    calibration: CalibrationConfig = Field(default_factory=CalibrationConfig, description="offset calibration")


# ----------------------------------------------------------------------------------- world ---
class StartRegion(Strict):
    """Axis-aligned rectangle where initial positions of the robot's center are drawn."""

    center_m: list[float] = Field([0.0, 0.0], min_length=2, max_length=2, description="[x, y] [m]")
    size_m: list[float] = Field([0.5, 0.5], min_length=2, max_length=2, description="[x, y] extent [m]")

    @model_validator(mode="after")
    def _check(self) -> "StartRegion":
        if min(self.size_m) < 0:
            raise ValueError(f"size_m: must be >= 0 (got {self.size_m})")
        return self


class WorldBase(Strict):
    seed: Optional[int] = Field(None, ge=0, description="pins the world's seed; null = derived from the master seed")
    ground_friction: float = Field(1.0, gt=0, le=5, description="friction of the ground plane [-]")
    start_region: StartRegion = Field(default_factory=StartRegion, description="where poses are drawn")
    extent_m: float = Field(10.0, gt=0, description="robot farther than this from the origin = out of the world [m]")

    @model_validator(mode="after")
    def _check_start_region(self) -> "WorldBase":
        # Every kind: a start whose farthest corner is out of the world would fail its trial at
        # t = 0. Whether it must also lie within the obstacles is the kind's check (WorldKind.check).
        corner = [abs(c) + s / 2 for c, s in zip(self.start_region.center_m, self.start_region.size_m)]
        reach = math.hypot(*corner)
        if reach >= self.extent_m:
            raise ValueError(
                f"start_region: reaches {reach:.3g} m from the origin, beyond extent_m = {self.extent_m} m "
                "(the robot would start out of the world)"
            )
        return self


class FlatWorld(WorldBase):
    """Flat ground only."""

    type: Literal["flat"] = Field("flat", description="world kind")


class PegArrayWorld(WorldBase):
    """The paper's planar environment: vertical cylinders at random positions (or, as a
    diagnostic of peg spacing against the body's wave, on a hexagonal lattice)."""

    type: Literal["peg_array"] = Field("peg_array", description="world kind")
    layout: Literal["random", "hexagonal"] = Field(
        "random",
        description=(
            "random: density_per_m2 pegs, uniform, min_spacing_m apart (the paper's array); "
            "hexagonal: a triangular lattice of pitch lattice_spacing_m at a seeded offset and "
            "rotation (density_per_m2, min_spacing_m and max_attempts unused)"
        ),
    )
    lattice_spacing_m: Optional[float] = Field(
        None, gt=0, description="hexagonal layout: distance between neighbouring peg centres [m]"
    )
    region_m: list[float] = Field([3.0, 3.0], min_length=2, max_length=2, description="[x, y] size of the array [m]")
    density_per_m2: float = Field(4.0, ge=0, description="pegs per square metre [1/m^2]")
    diameter_m: float = Field(0.05, gt=0, le=1, description="peg diameter [m]")
    height_m: float = Field(0.15, gt=0, le=5, description="peg height [m]")
    min_spacing_m: float = Field(0.3, gt=0, description="minimum centre-to-centre distance [m]")
    friction: float = Field(0.5, gt=0, le=5, description="peg friction coefficient [-]")
    max_attempts: int = Field(20000, ge=1, description="rejection-sampling attempts before giving up [-]")

    @model_validator(mode="after")
    def _check(self) -> "PegArrayWorld":
        if min(self.region_m) <= 0:
            raise ValueError(f"region_m: must be > 0 (got {self.region_m})")
        if self.min_spacing_m <= self.diameter_m:
            raise ValueError(
                f"min_spacing_m: must exceed diameter_m (got {self.min_spacing_m} <= {self.diameter_m})"
            )
        if self.layout == "hexagonal":
            if self.lattice_spacing_m is None:
                raise ValueError("lattice_spacing_m: required by layout: hexagonal")
            if self.lattice_spacing_m <= self.diameter_m:
                raise ValueError(
                    f"lattice_spacing_m: must exceed diameter_m (got {self.lattice_spacing_m} <= {self.diameter_m})"
                )
        elif self.lattice_spacing_m is not None:
            raise ValueError("lattice_spacing_m: only for layout: hexagonal (the random layout uses min_spacing_m)")
        return self


class RockPileWorld(WorldBase):
    """The paper's 3D environment: a settled pile of random convex rocks."""

    type: Literal["rock_pile"] = Field("rock_pile", description="world kind")
    rocks: int = Field(60, ge=1, le=20000, description="number of rocks [-]")
    region_m: list[float] = Field([2.5, 2.5], min_length=2, max_length=2, description="[x, y] drop region [m]")
    radius_m: list[float] = Field(
        [0.05, 0.12], min_length=2, max_length=2, description="[min, max] rock radius, log-uniform [m]"
    )
    irregularity: float = Field(0.2, ge=0, lt=1, description="vertex displacement, fraction of radius [-]")
    squash: list[float] = Field(
        [0.5, 1.0], min_length=2, max_length=2, description="[min, max] axis scale factor of the squashes [-]"
    )
    subdivisions: int = Field(2, ge=1, le=4, description="icosphere subdivisions of the rock template [-]")
    density_kg_m3: float = Field(2600.0, gt=0, description="rock density [kg/m^3]")
    friction: float = Field(0.8, gt=0, le=5, description="rock friction coefficient [-]")
    layers: float = Field(1.0, gt=0, description="drop heights spread over this many rock diameters [-]")
    settle_speed_m_s: float = Field(0.01, gt=0, description="at rest when every rock is slower than this [m/s]")
    settle_time_cap_s: float = Field(20.0, gt=0, description="give up settling after this [s]")
    settle_patch_rocks: int = Field(
        1600,
        ge=1,
        description=(
            "rocks per settling patch: a pile of more rocks settles in 2 x round(rocks / this) strips, "
            "in parallel processes, then is checked whole (harness/worlds/patches.py) [-]"
        ),
    )
    freeze: bool = Field(True, description="settled rocks become static (mass 0)")

    @model_validator(mode="after")
    def _check(self) -> "RockPileWorld":
        if min(self.region_m) <= 0:
            raise ValueError(f"region_m: must be > 0 (got {self.region_m})")
        lo, hi = self.radius_m
        if not 0 < lo <= hi:
            raise ValueError(f"radius_m: need 0 < min <= max (got [{lo}, {hi}])")
        lo, hi = self.squash
        if not 0 < lo <= hi <= 1:
            raise ValueError(f"squash: need 0 < min <= max <= 1 (got [{lo}, {hi}])")
        return self


WorldConfig = Annotated[Union[FlatWorld, PegArrayWorld, RockPileWorld], Field(discriminator="type")]


# ----------------------------------------------------------------------------------- trial ---
class TrialConfig(Strict):
    """How many trials, how long, at which rates, and what makes repeats differ."""

    duration_s: float = Field(120.0, gt=0, le=3600, description="simulated duration of a trial [s]")
    poses: int = Field(5, ge=1, le=1000, description="initial poses per experiment [-]")
    repeats: int = Field(4, ge=1, le=1000, description="trials per pose and controller [-]")
    piles: int = Field(
        1, ge=1, le=100,
        description="worlds of the design: pile 0 is the world of world.seed (or of the master seed), piles 1.. "
        "are further worlds of the same recipe with seeds derived from the master seed, each with its own "
        "poses and repeats; the tables then treat the pile as a random factor (piles, poses, repeats) [-]",
    )
    physics_rate_hz: float = Field(240.0, ge=60, le=2000, description="physics step rate [Hz]")
    control_rate_hz: float = Field(60.0, gt=0, le=1000, description="controller rate (divides physics rate) [Hz]")
    settle_s: float = Field(1.0, ge=0, le=30, description="robot settles in its start shape before the clock [s]")
    pose_jitter_m: float = Field(0.01, ge=0, le=1, description="per-repeat jitter of the start position, std [m]")
    pose_jitter_rad: float = Field(0.02, ge=0, le=1, description="per-repeat jitter of the start heading, std [rad]")
    max_link_speed_m_s: float = Field(
        5.0, gt=0, description="a link faster than this for launch_window_s, or 4x faster at all, = unstable [m/s]"
    )
    launch_window_s: float = Field(
        0.1, gt=0, description="how long a link must exceed max_link_speed_m_s to count as launched [s]"
    )
    wall_time_limit_s: float = Field(3600.0, gt=0, description="a trial taking longer (wall clock) fails [s]")

    @model_validator(mode="after")
    def _check(self) -> "TrialConfig":
        ratio = self.physics_rate_hz / self.control_rate_hz
        if not math.isfinite(ratio) or ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                "control_rate_hz: must divide physics_rate_hz into a whole number of physics steps "
                f"(got {self.physics_rate_hz} / {self.control_rate_hz} = {ratio:g})"
            )
        return self

    @property
    def substeps(self) -> int:
        return int(round(self.physics_rate_hz / self.control_rate_hz))


class CameraConfig(Strict):
    """A camera that follows the robot's geometric centre, low-pass filtered."""

    distance_m: float = Field(1.6, gt=0, le=50, description="camera distance to the target [m]")
    yaw_deg: float = Field(30.0, ge=-360, le=360, description="camera yaw [deg]")
    pitch_deg: float = Field(-50.0, ge=-89.9, le=89.9, description="camera pitch [deg]")
    fov_deg: float = Field(60.0, gt=1, lt=179, description="vertical field of view [deg]")
    smoothing_s: float = Field(1.0, ge=0, description="time constant of the target's low-pass (0 = rigid) [s]")
    overview: bool = Field(False, description="use a fixed overview camera on the world's centre instead")
    overview_distance_m: float = Field(
        4.0, gt=0, le=100, description="distance of the overview camera to the world's centre [m]"
    )


class VideoConfig(Strict):
    """Off-screen video of trials."""

    enabled: bool = Field(True, description="record video at all")
    which: Literal["all", "first_repeat"] = Field("first_repeat", description="trials that get video")
    width: int = Field(320, ge=16, le=3840, description="frame width [px]")
    height: int = Field(240, ge=16, le=2160, description="frame height [px]")
    fps: float = Field(10.0, gt=0, le=120, description="frames per simulated second [1/s]")
    format: Literal["webm", "mp4", "png"] = Field(
        "webm",
        description="webm (VP8: plays in browsers and the report; about 15 ms a 320x240 frame, on the "
        "encoder thread), mp4 (mp4v: desktop players only, not browsers; under 1 ms) or png frames (a folder)",
    )
    renderer: Literal["auto", "gl", "tiny", "egl"] = Field(
        "auto",
        description="auto: the OpenGL renderer when a headless EGL context can be made (a GPU if there is one, "
        "else Mesa's software rasterizer), else TinyRenderer; gl: the OpenGL renderer (TinyRenderer, with a "
        "warning, when no context can be made); tiny: PyBullet's CPU TinyRenderer; egl: PyBullet's EGL plugin. "
        "The OpenGL renderer draws obstacles where they were built, so loose rocks (world.freeze: false) are "
        "drawn by PyBullet's renderer. The renderer used is recorded in trial.json",
    )
    overlay: bool = Field(True, description="draw time, controller, window modes and displacement")
    camera: CameraConfig = Field(default_factory=CameraConfig, description="camera")


# ------------------------------------------------------------------------------ experiment ---
VARIANT_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


class VariantConfig(Strict):
    """A named controller: one of the paper's four with some of its parameters changed. Its trials
    get the same poses, jitter and noise as the paper's controllers (they pair with them), and
    the hash of the trial the changed parameters make, so a variant's trial is the same trial as
    the one a config with those parameters would run."""

    controller: ControllerName = Field(description="the paper's controller it varies")
    set: dict[str, Any] = Field(
        default_factory=dict,
        description="controller fields it changes, by dotted path below `controller` "
        "(e.g. lateral.absition_scope: region)",
    )


class AnalysisConfig(Strict):
    """How the tables read the trials (never what a trial does: outside the trial hash)."""

    interval: Literal["percentile", "t"] = Field(
        "percentile",
        description=(
            "95 % interval of a paired difference: percentile = two-stage percentile bootstrap (poses, then "
            "repeats; over several piles: piles, then poses, then repeats); t = Student's t on the per-pose "
            "(several piles: per-pile) mean differences, poses - 1 (piles - 1) degrees of freedom. "
            "Coverage at the project's sizes: results/statistics/COVERAGE.md (percentile 95 % at 5 poses x 4 "
            "repeats, 86-92 % at 3 poses; t 94-96 % at both, about twice as wide at 3 poses)"
        ),
    )
    pairs: list[list[str]] = Field(
        [],
        description="further paired comparisons besides every controller against the reference, each "
        "[controller, reference] (e.g. [DS_region, DS]); in summary.md under the main table and in pairs.csv",
    )

    @model_validator(mode="after")
    def _check(self) -> "AnalysisConfig":
        for i, pair in enumerate(self.pairs):
            if len(pair) != 2 or pair[0] == pair[1]:
                raise ValueError(f"pairs.{i}: must be [controller, reference], two different names (got {pair})")
        return self


class ExperimentConfig(Strict):
    """One experiment: a world, a snake, the controller variants and the trial design."""

    name: Optional[str] = Field(None, pattern=r"^[A-Za-z0-9_.-]+$", description="results folder name; null = config file stem")
    seed: int = Field(0, ge=0, description="master seed; every random choice derives from it")
    controllers: list[str] = Field(
        ["NC", "NDC", "PDC", "DS"], min_length=1,
        description="controllers to compare: the paper's NC, NDC, PDC, DS, and names of `variants`",
    )
    variants: dict[str, VariantConfig] = Field(
        {}, description="named controllers: one of the paper's four with changed parameters (VariantConfig)"
    )
    reference_controller: Optional[str] = Field(
        None,
        description="controller the others are compared with, pair by pair, in the tables; "
        "null = NC when it is run, else the first of `controllers`",
    )
    engine: Literal["pybullet", "mujoco"] = Field(
        "pybullet",
        description="physics engine: pybullet (the default) or mujoco (optional extra `.[mujoco]`; docs/MODEL.md, "
        "'MuJoCo'); it enters a trial's hash only when it is not pybullet",
    )
    world: WorldConfig = Field(default_factory=FlatWorld, description="world (world.file names a world YAML)")
    snake: SnakeConfig = Field(default_factory=SnakeConfig, description="robot")
    controller: ControllerConfig = Field(default_factory=ControllerConfig, description="controller parameters")
    trial: TrialConfig = Field(default_factory=TrialConfig, description="trial design")
    video: VideoConfig = Field(default_factory=VideoConfig, description="video")
    analysis: AnalysisConfig = Field(default_factory=AnalysisConfig, description="how the tables read the trials")

    @property
    def reference(self) -> str:
        """The reference controller of the paired comparisons (see `reference_controller`)."""
        if self.reference_controller is not None:
            return self.reference_controller
        return "NC" if "NC" in self.controllers else self.controllers[0]

    @property
    def plugins(self) -> list[str]:
        """The controllers that are plug-ins (neither the paper's nor a variant). Their classes are
        loaded when trials are planned (`experiment.plan.check_plugins`), not at load, so that a
        results folder's tables and report need no plug-in module."""
        return [c for c in self.controllers if c not in CONTROLLERS and c not in self.variants]

    def for_controller(self, name: str) -> tuple["ExperimentConfig", str]:
        """(the config a trial of controller `name` runs with, the controller it runs): the
        config itself and the name for NC, NDC, PDC, DS and a plug-in; for a variant, this
        config with the variant's controller fields set (and no variants) and its paper
        controller."""
        if name not in self.variants:  # the paper's, or a plug-in (which runs as itself)
            return self, name  # type: ignore[return-value]
        variant = self.variants[name]
        return self.model_copy(update={"controller": _varied(self.controller, variant.set), "variants": {}}), variant.controller

    @model_validator(mode="after")
    def _check(self) -> "ExperimentConfig":
        if len(set(self.controllers)) != len(self.controllers):
            raise ValueError(f"controllers: duplicate names (got {self.controllers})")
        for name, variant in self.variants.items():
            if not VARIANT_NAME.match(name) or name in CONTROLLERS:
                raise ValueError(
                    f"variants.{name}: a variant's name is a letter then letters, digits or _, and not one of "
                    f"{', '.join(CONTROLLERS)}"
                )
            try:
                _varied(self.controller, variant.set)
            except (ValueError, ValidationError) as exc:
                raise ValueError(f"variants.{name}.set: {_first_error(exc)}") from None
        unknown = [c for c in self.controllers if c not in CONTROLLERS and c not in self.variants and not plugins.is_plugin_name(c)]
        if unknown:
            raise ValueError(
                f"controllers: {', '.join(unknown)}: not one of {', '.join(CONTROLLERS)}, not a name in variants and "
                "not a plug-in (module:Class, or an entry point of harness.controllers)"
            )
        if self.reference_controller is not None and self.reference_controller not in self.controllers:
            raise ValueError(
                f"reference_controller: must be one of controllers {self.controllers} (got {self.reference_controller})"
            )
        for i, pair in enumerate(self.analysis.pairs):
            missing = [c for c in pair if c not in self.controllers]
            if missing:
                raise ValueError(f"analysis.pairs.{i}: {', '.join(missing)} not in controllers {self.controllers}")
        if self.engine == "mujoco":
            self._check_mujoco()
        if self.trial.piles > 1 and self.world.type == "flat":
            raise ValueError(f"trial.piles: {self.trial.piles} piles need a world with a seed (rock_pile, peg_array), not flat")
        for name in self.controllers:
            cfg, law = self.for_controller(name)
            if law != "DS":
                continue
            for plane_name in ("lateral", "dorsal"):
                plane: PlaneConfig = getattr(cfg.controller, plane_name)
                if plane.enabled and plane.absition_thresholds_rad_s is None and plane.nominal_amplitude_rad == 0:
                    where = "controller" if name == "DS" else f"variants.{name}: controller"
                    raise ValueError(
                        f"{where}.{plane_name}.absition_thresholds_rad_s: must be given when "
                        "nominal_amplitude_rad is 0 and DS is used (+-2 A0 collapses to 0)"
                    )
        return self


    def _check_mujoco(self) -> None:
        """What the MuJoCo model (harness/sim/mjcf.py) does not express, named by field."""
        if self.snake.actuator.velocity_gain != 1.0:
            raise ValueError(
                f"snake.actuator.velocity_gain: {self.snake.actuator.velocity_gain} with engine mujoco; its servo "
                "reproduces Bullet's motor at velocity_gain 1 only"
            )
        if not getattr(self.world, "freeze", True):
            raise ValueError("world.freeze: false (loose rocks) with engine mujoco: not supported; the pile is static there")
        if self.video.enabled and self.video.renderer in ("tiny", "egl"):
            raise ValueError(
                f"video.renderer: {self.video.renderer} is PyBullet's renderer; with engine mujoco video is drawn by the "
                "OpenGL renderer (auto or gl)"
            )


def _varied(controller: ControllerConfig, changes: dict[str, Any]) -> ControllerConfig:
    """`controller` with `changes` ({dotted path: value}) set, validated."""
    data = controller.model_dump(mode="python")
    for path, value in changes.items():
        parts = path.split(".")
        node = data
        for i, part in enumerate(parts[:-1]):
            if not isinstance(node.get(part), dict):
                raise ValueError(f"{'.'.join(parts[: i + 1])}: not a section of controller")
            node = node[part]
        if parts[-1] not in node:
            raise ValueError(f"{path}: not a field of controller")
        node[parts[-1]] = value
    return ControllerConfig.model_validate(data)


def _first_error(exc: Exception) -> str:
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        msg = err["msg"][:1].lower() + err["msg"][1:]
        return f"{'.'.join(str(p) for p in err['loc'])}: {msg} (got {err.get('input')!r})"
    return str(exc)

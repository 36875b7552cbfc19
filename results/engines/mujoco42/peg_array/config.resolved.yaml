# harness resolved config: every field explicit; `harness run` accepts this file as is.
name: peg_array  # results folder name; null = config file stem
seed: 2020  # master seed; every random choice derives from it
controllers: [NC, NDC, PDC, DS]  # controllers to compare: the paper's NC, NDC, PDC, DS, and names of `variants`
variants: {}  # named controllers: one of the paper's four with changed parameters (VariantConfig)
reference_controller: null  # controller the others are compared with, pair by pair, in the tables; null = NC when it is run, else the first of `controllers`
engine: mujoco  # physics engine: pybullet (the default) or mujoco (optional extra `.[mujoco]`; docs/MODEL.md, 'MuJoCo'); it enters a trial's hash only when it is not pybullet
world:  # world (world.file names a world YAML)
  seed: null  # pins the world's seed; null = derived from the master seed
  ground_friction: 0.4  # friction of the ground plane [-]
  start_region:  # where poses are drawn
    center_m: [0.0, 0.0]  # [x, y] [m]
    size_m: [1.0, 1.0]  # [x, y] extent [m]
  extent_m: 12.0  # robot farther than this from the origin = out of the world [m]
  type: peg_array  # world kind
  layout: random  # random: density_per_m2 pegs, uniform, min_spacing_m apart (the paper's array); hexagonal: a triangular lattice of pitch lattice_spacing_m at a seeded offset and rotation (density_per_m2, min_spacing_m and max_attempts unused)
  lattice_spacing_m: null  # hexagonal layout: distance between neighbouring peg centres [m]
  region_m: [16.0, 16.0]  # [x, y] size of the array [m]
  density_per_m2: 12.0  # pegs per square metre [1/m^2]
  diameter_m: 0.05  # peg diameter [m]
  height_m: 0.15  # peg height [m]
  min_spacing_m: 0.12  # minimum centre-to-centre distance [m]
  friction: 0.4  # peg friction coefficient [-]
  max_attempts: 200000  # rejection-sampling attempts before giving up [-]
snake:  # robot
  modules: 16  # number of actuated modules (= joints) [-]
  module_length_m: 0.0639  # joint-to-joint spacing of one module [m]
  diameter_m: 0.051  # module diameter [m]
  module_mass_kg: 0.205  # mass of one module [kg]
  end_cap_length_m: 0.0738  # length of the head and of the tail piece [m]
  end_cap_mass_kg: 0.19  # mass of the head and of the tail piece [kg]
  joint_limit_rad: 1.5707963267948966  # joint range is +- this [rad]
  torque_limit_nm: 7.0  # joint torque limit [N m]
  speed_limit_rad_s: 2.2  # joint speed limit [rad/s]
  joint_damping: 0.1  # viscous joint damping [N m s/rad]
  collision: capsule  # link collision shape
  self_collision: true  # collide non-adjacent modules with each other
  skin:  # skin friction model
    friction: 1.0  # lateral friction coefficient across the body [-]
    along_ratio: 1.0  # friction along the body axis divided by friction across it [-] (the default 0.3 is the harness's old choice for flat-ground progress, outside the skin's declared range 0.5-1.0: configs/rock_pile.yaml sets 0.75, configs/peg_array.yaml the bare shell's 1.0; docs/MODEL.md, 'Contacts per environment')
    rolling_friction: 0.0  # rolling friction coefficient [m]
    spinning_friction: 0.001  # spinning (torsional) friction coefficient [m]
    restitution: 0.0  # coefficient of restitution [-]
    contact_stiffness_n_m: 1000000.0  # normal stiffness of the padded skin's contacts [N/m]
    contact_damping_n_s_m: 900.0  # normal damping of the skin's contacts (~critical for one module) [N s/m]
  actuator:  # joint servo
    position_gain: 0.3  # PyBullet positionGain (ERP-like, per step) [-]
    velocity_gain: 1.0  # PyBullet velocityGain [-]
  sensor:  # torque sensing
    noise_std_nm: 0.05  # white noise on each torque reading, std [N m]
    bias_std_nm: 0.0  # per-joint constant bias drawn once per trial, std [N m]
    filter_time_constant_s: 0.05  # first-order low-pass on tau_ext (0 = off) [s]
controller:  # controller parameters
  lateral:  # lateral (yaw) plane
    enabled: true  # False holds this plane's joints straight
    nominal_amplitude_rad: 0.6283185307179586  # A0 of every window [rad]
    offset_rad: 0.0  # kappa, angular offset [rad]
    spatial_frequency: 9.42477796076938  # eta, per unit s (3 pi = 1.5 waves on the body) [rad]
    temporal_frequency_rad_s: 2.0  # omega [rad/s]
    phase_rad: 0.0  # phase of this plane's wave [rad]
    windows: 3  # activation windows on the body at a time [-]
    window_slope: 150.0  # m, slope of the window sigmoids [1/unit s]
    window_travel: true  # windows travel tailward at the wave speed omega/eta
    mass: 0.5  # M of the amplitude admittance [N m s^2/rad]
    damping: 4.0  # B of the amplitude admittance [N m s/rad]
    stiffness: 6.0  # K of the amplitude admittance [N m/rad]
    max_amplitude_rad: 1.5707963267948966  # |A_d| is clamped to this [rad]
    absition_thresholds_rad_s: null  # [lower, upper] DS thresholds on the absition [rad s]; null = [-2 A0, +2 A0]
    friction_offset_rad: null  # absition friction offset [rad]; null = calibrate on flat ground with NC
    absition_scope: window  # what one absition belongs to. Reads eq. 7, 'the summation of the difference between the desired and the nominal shape parameter for the jth activation window over time', against Figs. 2 and 6, which plot absitions of 'the head (window 1), mid-section (window 2) and tail (window 3)' over 80 s. window: one per travelling window, 0 at its birth ('When a new window is initiated at the head, it is set to the nominal amplitude'), dropped with it, DS mode per window. region: one per fixed body region (the tiling of the body into `windows` equal parts), never reset; it integrates the amplitude averaged over the region; the DS mode is latched per region and each window is filtered by the mode of the region holding its centre (harness/control/law.py)
    directional_sense: amplitude  # what PDC and NDC filter. Reads 'we can either admit forces resulting in increases in curvature, which we denote positive directional compliance, or admit forces resulting in decreases in curvature' (section IV-B) against eqs. 8-9, which filter the sign of A_d'. amplitude: PDC keeps A' >= 0, NDC keeps A' <= 0 (eqs. 8-9). curvature: PDC keeps A' when sign(A) A' >= 0 (|A| may only grow), NDC when sign(A) A' < 0 (|A| may only shrink, stopping at 0). The same while A > 0; they differ where A changes sign (dorsal, A0 = 0)
    mode_nominal: a0  # what the absition integrates against while DS is in PDC or NDC. Reads 'When directional compliance is enabled, these thresholds serve as new nominal amplitudes when calculating the amplitude absition' (section IV-C). a0: always A0 (the thresholds, in rad s, are not amplitudes; the mode lasts until the unchanged absition returns to zero). threshold: the crossed threshold's number as an amplitude [rad] (lower in PDC, upper in NDC; the paper writes them as 2 A0), so the absition runs back to zero and the episode ends. NC, PDC and NDC controllers always use A0
  dorsal:  # dorsal (pitch) plane
    enabled: false  # False holds this plane's joints straight
    nominal_amplitude_rad: 0.0  # A0 of every window [rad]
    offset_rad: 0.0  # kappa, angular offset [rad]
    spatial_frequency: 9.42477796076938  # eta, per unit s (3 pi = 1.5 waves on the body) [rad]
    temporal_frequency_rad_s: 2.0  # omega [rad/s]
    phase_rad: 0.0  # phase of this plane's wave [rad]
    windows: 3  # activation windows on the body at a time [-]
    window_slope: 150.0  # m, slope of the window sigmoids [1/unit s]
    window_travel: true  # windows travel tailward at the wave speed omega/eta
    mass: 0.5  # M of the amplitude admittance [N m s^2/rad]
    damping: 10.0  # B of the amplitude admittance [N m s/rad]
    stiffness: 20.0  # K of the amplitude admittance [N m/rad]
    max_amplitude_rad: 1.5707963267948966  # |A_d| is clamped to this [rad]
    absition_thresholds_rad_s: [-0.4, 0.4]  # [lower, upper] DS thresholds on the absition [rad s]; null = [-2 A0, +2 A0]
    friction_offset_rad: null  # absition friction offset [rad]; null = calibrate on flat ground with NC
    absition_scope: window  # what one absition belongs to. Reads eq. 7, 'the summation of the difference between the desired and the nominal shape parameter for the jth activation window over time', against Figs. 2 and 6, which plot absitions of 'the head (window 1), mid-section (window 2) and tail (window 3)' over 80 s. window: one per travelling window, 0 at its birth ('When a new window is initiated at the head, it is set to the nominal amplitude'), dropped with it, DS mode per window. region: one per fixed body region (the tiling of the body into `windows` equal parts), never reset; it integrates the amplitude averaged over the region; the DS mode is latched per region and each window is filtered by the mode of the region holding its centre (harness/control/law.py)
    directional_sense: amplitude  # what PDC and NDC filter. Reads 'we can either admit forces resulting in increases in curvature, which we denote positive directional compliance, or admit forces resulting in decreases in curvature' (section IV-B) against eqs. 8-9, which filter the sign of A_d'. amplitude: PDC keeps A' >= 0, NDC keeps A' <= 0 (eqs. 8-9). curvature: PDC keeps A' when sign(A) A' >= 0 (|A| may only grow), NDC when sign(A) A' < 0 (|A| may only shrink, stopping at 0). The same while A > 0; they differ where A changes sign (dorsal, A0 = 0)
    mode_nominal: a0  # what the absition integrates against while DS is in PDC or NDC. Reads 'When directional compliance is enabled, these thresholds serve as new nominal amplitudes when calculating the amplitude absition' (section IV-C). a0: always A0 (the thresholds, in rad s, are not amplitudes; the mode lasts until the unchanged absition returns to zero). threshold: the crossed threshold's number as an amplitude [rad] (lower in PDC, upper in NDC; the paper writes them as 2 A0), so the absition runs back to zero and the episode ends. NC, PDC and NDC controllers always use A0
  calibration:  # offset calibration
    duration_s: 20.0  # simulated time on flat ground [s]
    transient_s: 6.0  # initial time left out of the mean [s]
    ground_friction: 0.4  # friction of the calibration ground [-]
trial:  # trial design
  duration_s: 120.0  # simulated duration of a trial [s]
  poses: 5  # initial poses per experiment [-]
  repeats: 4  # trials per pose and controller [-]
  piles: 1  # worlds of the design: pile 0 is the world of world.seed (or of the master seed), piles 1.. are further worlds of the same recipe with seeds derived from the master seed, each with its own poses and repeats; the tables then treat the pile as a random factor (piles, poses, repeats) [-]
  physics_rate_hz: 240.0  # physics step rate [Hz]
  control_rate_hz: 60.0  # controller rate (divides physics rate) [Hz]
  settle_s: 1.0  # robot settles in its start shape before the clock [s]
  pose_jitter_m: 0.01  # per-repeat jitter of the start position, std [m]
  pose_jitter_rad: 0.02  # per-repeat jitter of the start heading, std [rad]
  max_link_speed_m_s: 5.0  # a link faster than this for launch_window_s, or 4x faster at all, = unstable [m/s]
  launch_window_s: 0.1  # how long a link must exceed max_link_speed_m_s to count as launched [s]
  wall_time_limit_s: 3600.0  # a trial taking longer (wall clock) fails [s]
video:  # video
  enabled: true  # record video at all
  which: first_repeat  # trials that get video
  width: 320  # frame width [px]
  height: 240  # frame height [px]
  fps: 10.0  # frames per simulated second [1/s]
  format: webm  # webm (VP8: plays in browsers and the report; about 15 ms a 320x240 frame, on the encoder thread), mp4 (mp4v: desktop players only, not browsers; under 1 ms) or png frames (a folder)
  renderer: auto  # auto: the OpenGL renderer when a headless EGL context can be made (a GPU if there is one, else Mesa's software rasterizer), else TinyRenderer; gl: the OpenGL renderer (TinyRenderer, with a warning, when no context can be made); tiny: PyBullet's CPU TinyRenderer; egl: PyBullet's EGL plugin. The OpenGL renderer draws obstacles where they were built, so loose rocks (world.freeze: false) are drawn by PyBullet's renderer. The renderer used is recorded in trial.json
  overlay: true  # draw time, controller, window modes and displacement
  camera:  # camera
    distance_m: 1.6  # camera distance to the target [m]
    yaw_deg: 30.0  # camera yaw [deg]
    pitch_deg: -50.0  # camera pitch [deg]
    fov_deg: 60.0  # vertical field of view [deg]
    smoothing_s: 1.0  # time constant of the target's low-pass (0 = rigid) [s]
    overview: false  # use a fixed overview camera on the world's centre instead
    overview_distance_m: 4.0  # distance of the overview camera to the world's centre [m]
analysis:  # how the tables read the trials
  interval: percentile  # 95 % interval of a paired difference: percentile = two-stage percentile bootstrap (poses, then repeats; over several piles: piles, then poses, then repeats); t = Student's t on the per-pose (several piles: per-pile) mean differences, poses - 1 (piles - 1) degrees of freedom. Coverage at the project's sizes: results/statistics/COVERAGE.md (percentile 95 % at 5 poses x 4 repeats, 86-92 % at 3 poses; t 94-96 % at both, about twice as wide at 3 poses)
  pairs: []  # further paired comparisons besides every controller against the reference, each [controller, reference] (e.g. [DS_region, DS]); in summary.md under the main table and in pairs.csv

# harness resolved config: every field explicit; `harness run` accepts this file as is.
name: rock_pile
seed: 2020
controllers: [NC, DS]
world:
  seed: 303
  ground_friction: 1.0
  start_region:
    center_m: [0.0, 0.0]
    size_m: [1.0, 1.0]
  extent_m: 10.0
  type: rock_pile
  rocks: 3150
  region_m: [10.5, 10.5]
  radius_m: [0.06, 0.14]
  irregularity: 0.2
  squash: [0.5, 1.0]
  subdivisions: 2
  density_kg_m3: 2600.0
  friction: 0.8
  layers: 2.0
  settle_speed_m_s: 0.01
  settle_time_cap_s: 60.0
  freeze: true
snake:
  modules: 16
  module_length_m: 0.0639
  diameter_m: 0.051
  module_mass_kg: 0.205
  end_cap_length_m: 0.0738
  end_cap_mass_kg: 0.19
  joint_limit_rad: 1.5707963267948966
  torque_limit_nm: 7.0
  speed_limit_rad_s: 2.2
  joint_damping: 0.1
  collision: capsule
  self_collision: true
  skin: {friction: 0.9, along_ratio: 0.3, rolling_friction: 0.0, spinning_friction: 0.001, restitution: 0.0,
    contact_stiffness_n_m: 30000.0, contact_damping_n_s_m: 150.0}
  actuator: {position_gain: 0.3, velocity_gain: 1.0}
  sensor: {noise_std_nm: 0.05, bias_std_nm: 0.0, filter_time_constant_s: 0.05}
controller:
  lateral: {enabled: true, nominal_amplitude_rad: 0.6283185307179586, offset_rad: 0.0, spatial_frequency: 9.42477796076938,
    temporal_frequency_rad_s: 2.0, phase_rad: 0.0, windows: 3, window_slope: 150.0, window_travel: true,
    mass: 0.5, damping: 4.0, stiffness: 6.0, max_amplitude_rad: 1.5707963267948966, absition_thresholds_rad_s: null,
    friction_offset_rad: null}
  dorsal:
    enabled: true
    nominal_amplitude_rad: 0.0
    offset_rad: 0.0
    spatial_frequency: 9.42477796076938
    temporal_frequency_rad_s: 2.0
    phase_rad: 0.0
    windows: 3
    window_slope: 150.0
    window_travel: true
    mass: 0.5
    damping: 10.0
    stiffness: 20.0
    max_amplitude_rad: 1.5707963267948966
    absition_thresholds_rad_s: [-0.4, 0.4]
    friction_offset_rad: null
  calibration: {duration_s: 20.0, transient_s: 6.0, ground_friction: 1.0}
trial: {duration_s: 120.0, poses: 3, repeats: 2, physics_rate_hz: 240.0, control_rate_hz: 60.0, settle_s: 1.0,
  pose_jitter_m: 0.01, pose_jitter_rad: 0.02, max_link_speed_m_s: 5.0, launch_window_s: 0.1, wall_time_limit_s: 3600.0}
video:
  enabled: true
  which: first_repeat
  width: 320
  height: 240
  fps: 2.0
  format: mp4
  renderer: tiny
  overlay: true
  camera: {distance_m: 1.6, yaw_deg: 30.0, pitch_deg: -50.0, fov_deg: 60.0, smoothing_s: 1.0, overview: false,
    overview_distance_m: 4.0}

# The drone program's config: spibot drone --config examples/drone.yaml [--check]
# Every field is listed with its default (docs/parameters.md has each one's reason); a field
# left out takes its default. Relative input files (link_key, camera.calibration_file) are read
# from this file's folder. Make the key with `spibot keygen --out link.key` and install the
# same file on the robot. docs/drone.md: hardware, wiring, calibration; docs/autopilot.md: the
# autopilot link, its frame and what the program may do on its own. On the drone,
# detector.latency_s is always null (the latency is real); simulation draws it.
link_key: link.key
tick_hz: 50.0
log_dir: logs
clock: monotonic  # or sitl:PATH under spibot sitl (docs/sitl.md)
radio:
  port: /dev/ttyUSB1
  baud: 57600
camera:
  source: /dev/video0
  calibration_file: camera_640x480.yaml
  width: 640
  height: 480
  rate_hz: 15.0
detector:
  rate_hz: 15.0
  latency_s: null
  tags:
    robot:
    - tag_id: 0
      size_m: 0.08
      x_m: 0.055
      y_m: 0.0
      yaw_rad: 0.0
    - tag_id: 1
      size_m: 0.08
      x_m: -0.055
      y_m: 0.0
      yaw_rad: 0.0
    target:
      tag_id: 2
      size_m: 0.128
      x_m: 0.0
      y_m: 0.0
      yaw_rad: 0.0
  detector:
    family: tag36h11
    quad_decimate: 1.0
    quad_sigma: 0.0
    nthreads: 1
    refine_edges: true
    decode_sharpening: 0.25
    max_hamming: 1
    min_decision_margin: 15.0
  uncertainty:
    corner_noise_px: 0.35
    reference_margin: 60.0
    min_sigma_m: 0.003
    min_sigma_rad: 0.003
  roi_margin_px: 40.0
  roi_max_age_s: 1.0
  full_search_every: 15
  min_robot_tags: 1
  target_yaw_symmetric: true
autopilot:
  connection: udpin:127.0.0.1:14550
  baud: 921600
  dialect: ardupilot
  setpoint_rate_hz: 10.0
  telemetry_rate_hz: 25.0
  geofence_radius_m: 20.0
  min_altitude_m: 0.5
  max_altitude_m: 10.0
  allow_mode_change: false
  source_system: 1
  source_component: 191
  target_system: 1
  target_component: 1
  heartbeat_timeout_s: 3.0
  mode_retry_s: 1.0
  max_mode_requests: 3
  prestream_s: 1.0
  origin_x_m: 0.0
  origin_y_m: 0.0
  origin_alt_m: 0.0
  x_bearing_deg: 90.0
  max_messages_per_tick: 500
winch:
  port: /dev/ttyUSB0
  baud: 57600
  servo_id: 1
  motor:
    no_load_rpm: 58.0
    stall_torque_nm: 5.5
    torque_constant_nm_per_a: 1.41
    continuous_torque_fraction: 0.2
    drum_radius_m: 0.02
  payout_direction: 1
  max_payout_m: 3.5
  min_payout_m: 0.0
  zero_position_counts: null
  give_way_fraction: 0.9
  give_way_speed_mps: 0.05
  profile_acceleration_units: null
target:
  source: camera
  xy_m: null
  locate_timeout_s: 60.0
  locator:
    mount_position_m:
    - 0.22
    - 0.0
    - -0.06
    mount_yaw_deg: 0.0
    detections_needed: 10
    max_spread_m: 0.15
    drop_distance_m: 1.0
mission:
  hover_altitude_m: 2.5
  arrive_tolerance_m: 0.2
  arrive_tolerance_max_m: 0.6
  arrive_rms_factor: 1.5
  pendulum_settle_s: 3.0
  flight_timeout_s: 30.0
  reposition_distance_m: 1.0
  reposition_bearing_step_deg: 120.0
  winch_motor:
    no_load_rpm: 58.0
    stall_torque_nm: 5.5
    torque_constant_nm_per_a: 1.41
    continuous_torque_fraction: 0.2
    drum_radius_m: 0.02
  robot_mass_design_kg: 2.5
  target_mass_kg: 1.0
  dynamic_load_factor: 1.5
  descent_speed_mps: 0.09
  lift_speed_mps: 0.09
  length_gain_per_s: 1.0
  length_min_speed_mps: 0.02
  lift_climb_m: 1.0
  overload_dwell_s: 1.5
  takeup_zone_m: 0.15
  takeup_speed_mps: 0.03
  climb_taut_fraction: 0.5
  climb_confirm_s: 0.5
  climb_after_reel_m: 0.1
  lift_over_tolerance_m: 0.08
  lift_over_timeout_s: 15.0
  length_tolerance_m: 0.01
  tether_length_m: 3.5
  stow_zone_m: 0.05
  winch_timeout_s: 1.0
  load_median_window: 5
  load_filter_tau_s: 0.3
  robot_mass_min_kg: 1.2
  robot_mass_max_kg: 3.0
  calib_payout_m: 0.3
  calib_settle_s: 0.7
  calib_window_s: 1.5
  slack_fraction: 0.25
  touchdown_dwell_s: 0.5
  ground_watch_fraction: 0.5
  slack_payout_m: 0.4
  target_margin_fraction: 0.5
  verify_height_m: 0.5
  verify_window_s: 1.5
  drop_dwell_s: 1.0
  retract_clearance_m: 1.0
  retract_check_s: 3.0
  max_attempts: 3
  mission_time_limit_s: 180.0
  ground_timeout_s: 60.0
  link_timeout_s: 5.0
  link_attempt_giveup_s: 30.0
  link_recover_timeout_s: 20.0
  message_repeats: 3
  repeat_interval_s: 0.5
# Leave null on the drone: every run draws a random mission id. spibot sitl sets the id
# spibot mission draws from the run's seed (the same seed, the same mission id).
mission_id: null

# World of release 3.0 (docs/design.md's release-3.0 section): overrides on top of sim_params.yaml, validated by the
# same loader. docs/dataset.md, "The 3.0 world", explains every choice.
#
# Behaviour: until the one-controller world of branch world3 lands, the behaviour keys below are 2.0's
# (the world3 branch owns them and replaces this block). Sensors: the block under "sensors:" is the 3.0
# camera and head (branch sensors3).

human:
  v_max: 1.6
  preferred_speed_min: 0.8
  preferred_speed_max: 1.6
  omega_max: 1.5
  accel_max: 1.0
  alpha_max: 3.0

behaviours:
  collaborative:
    brake: true
  adversarial:
    dropoffs: [[1.4, 3.5], [4.6, 3.5]]
  neutral:
    waypoint_margin: 1.0
    waypoints_behind_robot: false
    behind_margin: 0.5
    near_robot_share: 0.3
    near_robot_min: 1.3
    near_robot_max: 2.5
  route:
    via_min: 1
    via_max: 2
    via_region: [1.0, 5.0, 4.5, 7.0]
    via_radius: 0.6
  pause:
    probability: 0.4
    min_s: 0.5
    max_s: 2.5

# --- sensors (branch sensors3) ---
sensors:
  camera:
    torso_needs_visibility: true   # 2.0's rule: a detected person shows a landmark the body does not hide
    pan_follows_track: true        # 2.0's TIAGo-like head pan
    pan_limit_deg: 75.0
    pan_rate_deg_s: 90.0
    depth_max: 10.0                # an RGB pose estimator sees people across the 10 m lab, from spawn on
    estimator:                     # the errors of an RGB pose estimator, growing with distance
      enabled: true
      jitter_per_m: 0.001          # per-landmark jitter: 1.15 cm at 1.5 m, 1.5 cm at 5 m
      offset_per_m2: 0.0015        # whole-skeleton offset: 0.3 cm at 1.5 m, 3.75 cm at 5 m
      head_yaw_deg_per_m: 1.5      # face turned by 2.3 deg at 1.5 m, 7.5 deg at 5 m: with the jitter, the yaw read
      head_yaw_corr_s: 0.3         #   from the face errs 7 deg at 1.5 m, 11 deg at 5 m (RMS; test_sensors_3_0.py)
      occluded_noise: 0.15         # a guessed (hidden or out-of-view) landmark is off by about 15 cm
      occluded_visibility: 0.15
      visibility_noise: 0.05
      visibility_depth_drop: 0.25
  cues:
    head_target_weight: 1.0        # the head points at where the person walks to (the planned target)
    per_person_glances: true       # glances at the robot at each person's own rate (batch.glance_rate_per_s)
    glance_min_s: 0.3
    glance_max_s: 1.0
    anticipation:
      enabled: true                # the head turns toward the next target 0.2-1.5 s before the body
      lead_median_s: 0.8
      lead_log_sigma: 0.4
      lead_min_s: 0.2
      lead_max_s: 1.5
      near_target_m: 1.0

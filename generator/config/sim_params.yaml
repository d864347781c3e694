# HINT-Bench simulation parameters (docs/design.md section 3 and 4 defaults).
# Every key here is known to generator.config; a key not listed here, a wrong type or a value
# outside its declared range is refused with a message naming the key. Ranges live in
# generator/config/ranges.yaml beside this file.

world:
  lab_width: 6.0            # m, x extent
  lab_length: 10.0          # m, y extent
  wall_thickness: 0.2       # m

robot:
  x: 3.0
  y: 2.0
  yaw: 1.5707963267948966   # +pi/2: facing into the room
  radius: 0.3               # m, TIAGo-like disc
  x_jitter: 0.0             # m: each episode moves the robot by a uniform offset in [-j, j] (1.0, 2.0: none);
  y_jitter: 0.0             #   its drop-off tables and approach point move with it (the layout drawn per episode)
  yaw_jitter: 0.0           # rad: uniform in [-j, j] around yaw

human:
  radius: 0.25              # m
  mass: 70.0                # kg
  v_max: 1.4                # m/s
  omega_max: 1.1            # rad/s
  accel_max: 2.5            # m/s^2, bounded linear acceleration (stops from 1.4 m/s within 0.4 m)
  alpha_max: 4.0            # rad/s^2, bounded angular acceleration
  height: 1.75              # m, used by the skeleton
  preferred_speed_min: 1.4  # m/s: each person's preferred (top) walking speed is drawn uniformly from
  preferred_speed_max: 1.4  #   [min, max] per episode; 1.0: everyone walks at most v_max = 1.4

spawn:
  x_min: 0.8
  x_max: 5.2
  y_min: 8.0
  y_max: 9.5

rates:
  control_hz: 10            # control and sensing rate
  physics_substeps: 4       # per control step: 40 Hz physics

episode:
  duration_s: 60.0          # 600 frames at 10 Hz

behaviours:
  controller: per_intent    # 'per_intent': one SAC policy per intent (1.0, 2.0); 'shared': one goal-conditioned
                            #   policy for every intent, the intent entering only through goals and keep-out discs
  collaborative:
    approach_offset: 0.8    # m in front of the robot
    engaged_radius: 1.2     # m: stays engaged within this distance, facing the robot
    arrival_radius: 0.4     # m: counts as reached (approach point + 0.4 = engaged radius)
    brake: false            # true: slow down on the way in so as to stop at the approach point (a person
                            #   does not walk into the robot); 1.0: no braking before the hold
    approach_jitter_along: 0.0    # m: per-episode uniform offset of the approach point along the robot heading
    approach_jitter_lateral: 0.0  # m: ... and across it
    keep_out: 0.0           # m: keep-out disc around the robot after commitment (shared controller only)
    glance_rate_mean: 0.0   # glances at the robot per second: mean of the per-person Gamma draw (0: not drawn)
  adversarial:
    dropoffs: [[0.8, 0.8], [5.2, 0.8]]
    clearance: 1.0          # m: closer to the robot is a failed delivery
    margin: 0.5             # m: shaping band outside the clearance disc
    margin_penalty: 2.0     # reward per step at the clearance edge, falling linearly to 0 at clearance + margin
    arrival_radius: 0.4     # m
    dropoff_jitter_x: 0.0   # m: per-episode uniform offset of each drop-off table (on top of the robot's)
    dropoff_jitter_y: 0.0
    dropoff_wall_margin: 0.0  # m: a jittered table is kept at least this far from the walls (0: not checked)
    glance_rate_mean: 0.0
  neutral:
    arrival_radius: 0.4     # m: a waypoint counts as visited
    waypoint_margin: 0.6    # m from the walls
    waypoints_behind_robot: true   # false: waypoints only in front of the robot (forward offset >= behind_margin)
    behind_margin: 0.5      # m
    near_robot_share: 0.0   # share of waypoints drawn near the robot (a ring in front of it): people pass by
    near_robot_min: 1.3     # m, ring radii (centre to centre)
    near_robot_max: 2.5
    keep_out: 0.0           # m: keep-out disc around the robot after commitment (shared controller only)
    glance_rate_mean: 0.0
  route:                    # a shared start of every class's route, so intention shows late
    via_min: 0              # shared via points walked before the class's own goal: a uniform count in
    via_max: 0              #   [via_min, via_max] (1.0: none), each drawn in the via region
    via_region: [1.2, 4.8, 4.0, 7.0]   # x_min, x_max, y_min, y_max (m)
    via_radius: 0.6         # m: a via point counts as passed within this distance
  pause:                    # people stop now and then: at a via point, a drop-off or a waypoint
    probability: 0.0        # chance of a pause at each of them (1.0: never)
    min_s: 1.0
    max_s: 3.0
  commit:                   # when a person leaves the shared route for the class goal
    mode: route             # 'route': once the route's via points are passed (1.0, 2.0); 'time': at a time drawn
                            #   per episode from one lognormal for every class, the route going on until then
    time_median_s: 4.9      # s, median of the lognormal
    time_sigma: 0.41        # its log standard deviation
    time_min_s: 2.0         # s, the draw is clipped to [min, max]
    time_max_s: 12.0
  gaze:
    shape: 3.0              # Gamma shape of the per-person glance rate (mean: behaviours.<class>.glance_rate_mean)

seeds:
  base: 0

# Sensors (docs/design.md section 4), owned by the sensors/release part; see docs/dataset.md.
sensors:
  lidar:
    fov_deg: 270.0            # centred on the robot heading
    resolution_deg: 0.5
    range_min: 0.05           # m
    range_max: 10.0           # m
    range_noise: 0.01         # m, Gaussian std of every return (baseline noise)
    height: 0.25              # m above the floor: the beam cuts the shins
    leg_radius: 0.06          # m, shin cross-section
    background_margin: 0.10   # m: a return this much shorter than the static wall scan is foreground
    cluster_gap: 0.10         # m: consecutive foreground points further apart start a new cluster
    max_cluster_width: 0.35   # m: wider clusters are not legs
    leg_pair_distance: 0.70   # m: two leg clusters closer than this are one person
  tracker:
    accel_std: 3.0            # m/s^2, constant-velocity process noise
    measurement_std: 0.05     # m, detection position std assumed by the filter (plus the level's sigma)
    single_leg_std: 0.15      # m, extra std of a detection made from one leg (the other hidden)
    gate_chi2: 13.8           # Mahalanobis gate (99.9 % for 2 dof)
    max_misses: 5             # frames without an associated detection before the track is lost
    valid_misses: 2           # frames of coasting still reported as track_valid
    confirm_hits: 2           # detections needed before a new track is reported
    yaw_min_speed: 0.15       # m/s: below this the heading is held
    yaw_gain: 0.5             # alpha-beta filter on the heading
    yaw_rate_gain: 0.2
  odometry:
    position_noise: 0.005     # m, std of x_R, y_R (baseline noise)
    yaw_noise: 0.002          # rad
  camera:
    height: 1.1               # m, on the robot's head, facing the robot heading
    hfov_deg: 58.0
    vfov_deg: 45.0
    depth_min: 0.5            # m
    depth_max: 6.0            # m
    landmark_noise: 0.01      # m, std of landmark jitter (baseline noise)
    min_torso_visible: 2      # of shoulders and hips; fewer visible -> no person detected, all-zero frame
    torso_needs_visibility: false  # true: count a torso landmark only if its visibility > 0 (so a frame with a
                              #   person always has a visible landmark); 1.0 counted landmarks merely in view
    pan_follows_track: false  # true: the head pans to keep the tracked person centred (TIAGo-like head)
    pan_limit_deg: 75.0       # head pan limit either side of the robot heading
    pan_rate_deg_s: 90.0      # the head's top pan speed
    estimator:                # the errors of an RGB pose estimator (3.0; docs/dataset.md "The 3.0 world").
      enabled: false          #   false: 1.0/2.0's exact geometry (jitter landmark_noise, visibility 0 when hidden)
      jitter_per_m: 0.0       # m: per-landmark jitter std = landmark_noise + jitter_per_m * distance
      offset_per_m2: 0.0      # m: whole-skeleton offset std per frame = offset_per_m2 * distance^2 (depth error)
      head_yaw_deg_per_m: 0.0 # deg: the face is turned by an error of std head_yaw_deg_per_m * distance
      head_yaw_corr_s: 1.0    # s: correlation time of that error (AR(1); 0: white)
      occluded_noise: 0.0     # m: extra position error std of a hidden or out-of-view landmark
      occluded_visibility: 0.15   # mean visibility score of a hidden or out-of-view landmark
      visibility_noise: 0.0   # std of the per-frame noise on every visibility score
      visibility_depth_drop: 0.0  # a visible landmark's score falls by this share from 0 m to depth_max
  cues:                       # behaviour cues a camera can see (never the label); see DATACARD.md
    head_target_weight: 0.6   # head yaw = walking direction blended toward the current target by this weight
    max_head_yaw_deg: 75.0    # head yaw relative to the torso is limited to this
    glance_duration_s: 0.8    # a glance turns the head toward the robot for this long
    glance_rate_per_s:        # glance onsets per second, by behaviour phase
      approach: 0.25
      engaged: 0.6
      deliver: 0.25
      explore: 0.15
      failed: 0.25
      route: 0.0              # the shared route before commitment (a phase of the 3.0 world only)
    wave_rate_per_s: 0.05     # wave-gesture onsets per second while the phase is 'engaged'
    wave_duration_s: 2.0
    head_lag_s: 0.2           # s: the head turns toward its command as a first-order lag of this time constant
    per_person_glances: false # true (3.0): glance onsets at the person's own rate (the episode batch's
                              #   glance_rate_per_s, drawn by the behaviour side) instead of by phase
    glance_min_s: 0.3         # with per_person_glances: each glance lasts a uniform glance_min_s..glance_max_s
    glance_max_s: 1.0
    anticipation:             # 3.0: the head turns toward the next target a lead time before the body
      enabled: false          #   (Grasso et al. 1998, Patla et al. 1999); false: it follows the current target
      lead_median_s: 0.8      # lead drawn per change of target: lognormal with this median ...
      lead_log_sigma: 0.4     #   ... and this sigma of its log ...
      lead_min_s: 0.2         #   ... clipped to lead_min_s..lead_max_s
      lead_max_s: 1.5
      near_target_m: 1.0      # m: closer to its target than this, the head turns back toward the walking direction

# World of release 2.0 (docs/design.md section 11): overrides on top of sim_params.yaml, validated by the
# same loader. Selected by "config": "2.0" in schemas/versions.json; its behaviour policies live in
# generator/agents/policies/2.0/. docs/dataset.md explains every choice.

human:
  v_max: 1.6                # m/s: the fastest preferred speed
  preferred_speed_min: 0.8  # m/s: each person's preferred walking speed, uniform per episode
  preferred_speed_max: 1.6
  omega_max: 1.5            # rad/s
  accel_max: 1.0            # m/s^2: people speed up and slow down over about a second
  alpha_max: 3.0            # rad/s^2

behaviours:
  collaborative:
    brake: true             # people slow down to stop in front of the robot instead of walking into it
  adversarial:
    dropoffs: [[1.4, 3.5], [4.6, 3.5]]   # tables to either side in front of the robot, 2.2 m from its centre
  neutral:
    waypoint_margin: 1.0
    waypoints_behind_robot: false
    behind_margin: 0.5
    near_robot_share: 0.3   # neutral people also pass close by the robot
    near_robot_min: 1.3
    near_robot_max: 2.5
  route:
    via_min: 1              # every class enters through one or two via points in the middle of the room
    via_max: 2
    via_region: [1.0, 5.0, 4.5, 7.0]
    via_radius: 0.6
  pause:
    probability: 0.4        # a pause at 40 % of via points, drop-offs and waypoints
    min_s: 0.5
    max_s: 2.5

sensors:
  camera:
    torso_needs_visibility: true   # fixes 1.0's frames with coordinates but every visibility 0
    pan_follows_track: true
    pan_limit_deg: 75.0            # TIAGo's head pan joint range is about +-75 deg
    pan_rate_deg_s: 90.0
  cues:
    glance_rate_per_s:      # head glances at the robot for every class, at the same rate outside 'engaged'
      approach: 0.3
      engaged: 0.6
      deliver: 0.3
      explore: 0.3
      failed: 0.3

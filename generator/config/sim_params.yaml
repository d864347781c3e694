# HINT-Bench simulation parameters (DESIGN.md section 3 and 4 defaults).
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

human:
  radius: 0.25              # m
  mass: 70.0                # kg
  v_max: 1.4                # m/s
  omega_max: 1.1            # rad/s
  accel_max: 1.5            # m/s^2, bounded linear acceleration
  alpha_max: 4.0            # rad/s^2, bounded angular acceleration
  height: 1.75              # m, used by the skeleton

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
  collaborative:
    approach_offset: 0.8    # m in front of the robot
    engaged_radius: 1.2     # m: stays engaged within this distance, facing the robot
    arrival_radius: 0.35    # m: counts as reached
  adversarial:
    dropoffs: [[0.8, 0.8], [5.2, 0.8]]
    clearance: 1.0          # m: closer to the robot is a failed delivery
    arrival_radius: 0.4     # m
  neutral:
    arrival_radius: 0.4     # m: a waypoint counts as visited
    waypoint_margin: 0.6    # m from the walls

seeds:
  base: 0

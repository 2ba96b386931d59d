# posterior draw 15
body:
  mass: 0.12
  inertia: 0.00025
  arm_length: 0.06
  foam_mount_depth: 0.018
  mechanism_depth: 0.03
gripper:
  preset: "dry-adhesive"
  truss:
    collapse_stiffness: 300
    stroke: 0.010645812948447542
    truss_angle: 25
    joint_friction: 0.2
  limit_surface:
    shape: superellipse
    shear_max: 6.4799999999999995
    normal_max: 3.6
    exponent: 2
foam:
  enabled: true
  stiffness: 85
  normal_damping: 2.1
  tangential_damping: 2.1
  natural_length: 0.018
wall:
  stiffness: 8236.265237965747
  normal_damping: 25.082744198924843
  tangential_damping: 25.082744198924843
rebound:
  stiffness: 150
  damping: 0
gravity: 9.81
effects:
  pad_slip:
    enabled: false
    max_travel: 0.004
  latch_bounce:
    enabled: false
    max_speed: 1.8
  truss_friction:
    enabled: false
    force: 1.5
  hunt_crossley:
    enabled: false
    gain: 6
  limit_scale:
    enabled: false
    scale: 0.75
  peel_moment:
    enabled: false
    sensitivity: 2
  rotor_thrust:
    enabled: false
    thrust: 0.3
  sensor_mount:
    enabled: false
    natural_frequency: 60
    damping_ratio: 0.25
  spine_engagement:
    enabled: false
    engage_length: 0.008
    spines: 12
solver:
  method: erk_dp
  rtol: 1e-06
  atol_position: 1e-08
  atol_angle: 1e-07
  atol_velocity: 1e-06
  atol_rate: 1e-05
  max_time_to_latch: 0.5
  horizon_after_latch: 2
  energy_stop: true
  initial_clearance: 1e-04
  max_steps: 200000

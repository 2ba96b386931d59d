# posterior draw 8
body:
  mass: 0.12  # kg, 0.005 to 10: vehicle mass m
  inertia: 0.00025  # kg m^2, 1e-07 to 1: pitch moment of inertia I_zz about the centre of mass
  arm_length: 0.06  # m, 0.005 to 1: L: b_x distance from the centre of mass to each foam pair
  foam_mount_depth: 0.018  # m, 0 to 0.5: h: depth below the centre of mass where the foams attach
  mechanism_depth: 0.03  # m, 0.001 to 0.5: h_m: depth of the collapsed mechanism's bottom below the centre of mass
gripper:
  preset: "dry-adhesive"
  truss:
    collapse_stiffness: 300  # N/m, 0 to 1e+05: k_c: engagement spring, active only while the truss collapses
    stroke: 0.010645812948447542  # m, 1e-04 to 0.2: collapse travel from first contact of the truss tip to the latch
    truss_angle: 25  # deg, 0 to 80: theta_t: truss link angle; larger angles jam at smaller v_t/v_n
    joint_friction: 0.2  # dimensionless, 0 to 2: mu: Coulomb friction of the sliding joints (Eq. 1), sets the jam friction angle
  limit_surface:
    shape: superellipse  # one of: superellipse, polygon
    shear_max: 6.4799999999999995  # N, 0.01 to 1000: largest shear the pads hold at zero normal load
    normal_max: 3.6  # N, 0.01 to 1000: largest normal pull the pads hold at zero shear
    exponent: 2  # dimensionless, 0.5 to 20: superellipse exponent: 1 a diamond, 2 an ellipse, large a rectangle
foam:
  enabled: true  # false removes both foam pairs (Fig. 11's no-foam design)
  stiffness: 85  # N/m, 0 to 1e+05: k_f per pair
  normal_damping: 2.1  # N s/m, 0 to 1000: b_f per pair
  tangential_damping: 2.1  # N s/m, 0 to 1000: b_fx per pair
  natural_length: 0.018  # m, 1e-04 to 0.2: L_nf
wall:
  stiffness: 10229.191222299647  # N/m, 1 to 1e+08: k_w
  normal_damping: 24.960863213112972  # N s/m, 0 to 10000: b_wy
  tangential_damping: 24.960863213112972  # N s/m, 0 to 10000: b_wx
rebound:
  stiffness: 150  # N/m, 0.1 to 1e+05: k_r
  damping: 0  # N s/m, 0 to 1000: structural damping of the spring (0 in the paper)
gravity: 9.81  # m/s^2, 0 to 30: g
effects:
  pad_slip:
    enabled: false
    max_travel: 0.004  # m, 1e-04 to 0.05: tangential travel of the truss tip between touchdown and latch that the pads tolerate
  latch_bounce:
    enabled: false
    max_speed: 1.8  # m/s, 0.5 to 5: largest normal speed of the mechanism at full collapse that the latch holds
  truss_friction:
    enabled: false
    force: 1.5  # N, 0.01 to 5: friction force opposing the collapse, along the surface normal
  hunt_crossley:
    enabled: false
    gain: 6  # dimensionless, 0 to 30: extra damping at full compression, relative to b_f
  limit_scale:
    enabled: false
    scale: 0.75  # dimensionless, 0.3 to 1: limit-surface size relative to the clean pads
  peel_moment:
    enabled: false
    sensitivity: 2  # 1/rad, 0 to 10: relative increase of the effective pad load per radian of pitch
  rotor_thrust:
    enabled: false
    thrust: 0.3  # N, 0 to 1.5: thrust away from the surface
  sensor_mount:
    enabled: false
    natural_frequency: 60  # Hz, 20 to 400: undamped natural frequency of the mount
    damping_ratio: 0.25  # dimensionless, 0.05 to 1: damping ratio of the mount
  spine_engagement:
    enabled: false
    engage_length: 0.008  # m, 0.001 to 0.05: mean drag before a spine catches an asperity
    spines: 12  # dimensionless, 2 to 48: spines sharing the load (Fig. 10: two sets of 6)
solver:
  method: erk_dp  # one of: adams, bdf, erk_dp
  rtol: 1e-06  # dimensionless, 1e-12 to 0.01: relative tolerance
  atol_position: 1e-08  # m, 1e-15 to 0.01
  atol_angle: 1e-07  # rad, 1e-15 to 0.1
  atol_velocity: 1e-06  # m/s, 1e-15 to 1
  atol_rate: 1e-05  # rad/s, 1e-15 to 10
  max_time_to_latch: 0.5  # s, 0.001 to 100: give up (no_latch) if the truss has not latched by then
  horizon_after_latch: 2  # s, 0.001 to 100: longest simulated time after the latch
  energy_stop: true  # stop as soon as the remaining energy cannot reach the limit surface
  initial_clearance: 1e-04  # m, 1e-07 to 0.1: gap between the lowest point and the surface at t = 0
  max_steps: 200000  # dimensionless, 100 to 1e+08

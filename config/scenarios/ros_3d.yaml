# The paper's way-point mission (section 4.2, the ros_waypoints settings at 100 Hz) in three
# dimensions on the 6-DOF REMUS 100 (config/remus100_6dof.yaml), ideal actuators (tau_u, tau_q,
# tau_r), 0.5 m/s: the way-points carry depths (NED, z down) from 2 m to 8 m, each leg gliding
# at up to 15 deg (core/guidance/depth.py) and the diving law (core/control/diving.py) holding
# depth and pitch; the goal is held at its depth by loitering.
#
# The glide: 15 deg, not the 20 deg the pitch budget allows (30 deg limit less the diving law's
# 6 deg correction and 3 deg margin): at 0.5 m/s this buoyant vehicle trims 5 deg nose down, and
# at 20 deg it pitched to 30.7 deg on the short legs (15 deg: 24 deg). The paper's legs are 3 to
# 5 m long with 1 m balls: a 15 deg glide with 1 m blends changes depth by 0.27 m on a 3 m leg
# and 0.8 m on a 5 m one before the ball; the feasibility check refuses more (docs/usage.md,
# "Depth"). The last 2.75 m, to 8 m, are flown on the loiter circle at the goal (a helix at the
# glide angle).
#
# DP at depth: the vehicle is buoyant (3.34 N) and stopped it rises at 0.05 m/s, so the goal is
# held by circling it at 0.5 m/s on a 1.5 m circle inside a final ball of 2 m (the paper's
# 0.5 m ball holds no circle this vehicle can fly); core/guidance/station.py.
name: ros_3d
description: The paper's nine way-points at depths from 2 to 8 m on the 6-DOF REMUS 100, ideal
  actuators, 0.5 m/s, 100 Hz; the goal held at 8 m by loitering on a 1.5 m circle.
vehicle: remus100
plant: 6dof
mission:
  # [x, y, z] [m]: the paper's points; z down from the start depth of 2 m.
  waypoints: [[3, 0, 2.0], [6, 0, 2.25], [9, 0, 2.5], [12, 4, 3.25], [12, 8, 3.75],
              [12, 12, 4.25], [15, 16, 5.0], [18, 16, 5.25], [21, 16, 8.0]]
  acceptance_radius: 1.0     # eps_i [m]
  final_radius: 2.0          # eps_n [m]: holds the loiter circle
controller:
  dp: {k: 1.0, c1: 0.5, c2: 1.0, W1: 1.0, W2: 1.5, phi: 0.05}
  waypoint: {u_d: 0.5, c: 0.5, W1: 1.0, W2: 0.25, phi: 0.05}
  bounds: {D1: 0.2, D2: 0.2, D3: 0.2}
  lemma1: {K1: 0.3, K2: 0.3, radius: 1.0e-6}
  fbar_form: chain
  # The horizontal laws take the observer's estimate; the diving law no current (its bound D
  # covers one: docs/usage.md, "Depth"). input: truth gives both an ideal water-track sensor.
  current: {estimator: observer, bandwidth: 0.5, damping: 1.0, max_speed: 3.0,
            bound_speed: 0.0, input: none}
depth:
  model: remus100_6dof
  initial_depth: 2.0         # [m]
  glide: {max_angle_deg: 15.0, blend: 1.0}    # blend: the paper's legs are short
  # The bound D covers the current the law does not know: ignoring 0.3 m/s changed its
  # model's pitch acceleration by up to 0.39 rad/s^2 (ros_3d), above D + W = 0.3 of the default
  # D = 0.1, and the pitch ran away (61 deg); phi grows with D (the sat's slope (D + W) / phi
  # stays the default's 6 /s; at phi 0.05 the dive survey's stern planes chattered).
  diving: {bandwidth: 0.4, damping: 1.0, max_correction_deg: 6.0, pitch_margin_deg: 3.0,
           reaching: 0.2, bound: 1.0, phi: 0.2, min_speed: 0.2, max_moment: 50.0}
  envelope: {max_depth: 100.0, min_depth: 0.5, max_pitch_deg: 30.0}
  station: {mode: loiter, radius: 1.0, speed: 0.5, lookahead: 0.3, clockwise: true}
simulation:
  duration: 150.0
  control_period: 0.01
  integration_step: 0.01
  initial_state: {x: 0.0, y: 0.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
disturbance:
  case: none
  current: null              # or [speed m/s, direction it flows towards, deg]
  current_model: physical
  current_variation: null
uncertainty:
  fraction: 0.0
  seed: 0

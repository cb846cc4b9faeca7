# A dive survey for a real REMUS 100 on the 6-DOF plant (config/remus100_6dof.yaml), flown
# through its propeller, rudder and stern planes (actuators: remus; the allocator of
# core/model/sixdof_allocation.py maps tau_u, tau_q, tau_r to rpm, rudder and stern-plane
# angles) at its cruise speed of 1.5 m/s: a dive from the surface to 10 m on the first lane, a
# lawn-mower at 10 m (the lanes of remus_survey: 150 m long, 100 m apart), one lane at 20 m,
# a climb to 2 m on the cross leg after it, and DP at 2 m.
#
# The horizontal laws and balls are remus_survey's (its comments give the sizes: the turning
# radius u_d / turn_rate = 30 m, balls of 20 m). The glides: 20 deg with 10 m blends (a 10 m dive
# needs 37 m of the 150 m lane, the 18 m climb 60 m of the 100 m cross leg before its ball).
#
# DP at 2 m: the vehicle is buoyant (3.34 N) and its stern planes lose authority with the square
# of the speed (at 0.5 m/s, 15 deg of plane gives 0.4 N m, not enough to trim it), so the goal is
# held by loitering at 1 m/s on a 10 m circle (above the rudder's turning radius) inside a final
# ball of 15 m; the DP approach keeps at least that speed (dp.steerage_speed). The vehicle starts
# at rest at the surface: the plant has no free surface, so before it has the speed to dive the
# buoyant vehicle rises to about -0.1 m.
#
# The surge force is limited to 20 N (0.64 m/s^2): the propeller's reaction torque rolls the
# vehicle, whose roll is restored by 1.96 cm of metacentric height and barely damped (a 1.1 s
# period); full thrust from rest, and the surge law's reversals while the propeller lags, rolled
# it to 11 deg, 20 N to 6 deg.
name: remus_dive_survey
description: Dive survey at 1.5 m/s through the REMUS propeller, rudder and stern planes on the
  6-DOF plant, surface to 10 m, lanes at 10 m, one at 20 m, climb to 2 m, DP at 2 m (loiter).
vehicle: remus100
plant: 6dof
actuators: remus
actuator_model: remus100_actuators
infeasible: refuse
actuator_limits: {max_surge_force: 20.0, max_yaw_torque: 0.0}   # [N], [N m]; 0: none
mission:
  # [x, y, z] [m], z down.
  waypoints: [[150, 0, 10], [150, 100, 10], [0, 100, 10], [0, 200, 10], [150, 200, 20],
              [150, 300, 2], [60, 300, 2]]
  acceptance_radius: 20.0    # eps_i [m]
  final_radius: 15.0         # eps_n [m]: holds the 10 m loiter circle
  recede_margin: 2.0         # [m]
controller:
  dp: {k: 0.1, c1: 1.0, c2: 0.5, W1: 1.0, W2: 0.2, phi: 0.05, turn_rate: 0.1,
       steerage_speed: 1.0}
  waypoint: {u_d: 1.5, c: 0.5, W1: 1.0, W2: 0.2, phi: 0.05, turn_rate: 0.05}
  bounds: {D1: 0.2, D2: 0.2, D3: 0.2}
  lemma1: {K1: 0.3, K2: 0.3, radius: 1.0e-6}
  fbar_form: chain
  # The current from an ideal water-track sensor (the REMUS's DVL/ADCP): the diving law needs
  # the water-relative velocity here (docs/usage.md, "Depth", "The current": without it the
  # bound D that covers the current either chatters the stern planes into saturation, phi 0.05,
  # or lets the level-off overshoot 0.8 m in a 0.3 m/s current, phi 0.2); the observer runs
  # beside it.
  current: {estimator: observer, bandwidth: 1.0, damping: 1.0, max_speed: 3.0,
            bound_speed: 0.0, input: truth}
depth:
  model: remus100_6dof
  initial_depth: 0.0         # at the surface [m]
  glide: {max_angle_deg: 20.0, blend: 10.0}
  diving: {bandwidth: 0.4, damping: 1.0, max_correction_deg: 6.0, pitch_margin_deg: 3.0,
           reaching: 0.2, bound: 0.1, phi: 0.05, min_speed: 0.2, max_moment: 50.0}
  envelope: {max_depth: 100.0, min_depth: 0.5, max_pitch_deg: 30.0}
  station: {mode: loiter, radius: 10.0, speed: 1.0, lookahead: 3.0, clockwise: true}
simulation:
  duration: 800.0
  control_period: 0.02
  integration_step: 0.02
  initial_state: {x: 0.0, y: 0.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
disturbance:
  case: none
  current: null              # the current runs: --current 0.3 DIRECTION
  current_model: physical
  current_variation: null
uncertainty:
  fraction: 0.0
  seed: 0

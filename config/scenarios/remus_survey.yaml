# A lawn-mower survey sized for a real REMUS 100, flown through its propeller and rudder
# (actuators: remus, config/remus100_actuators.yaml) at its cruise speed of 1.5 m/s, ending in DP.
#
# The laws are the paper's with the envelope-aware bearing surfaces (turn_rate: the largest
# bearing rate they ask for; docs/usage.md, "Envelope-aware laws") and DP for a fin-steered
# vehicle (dp.steerage_speed: approach at steerage speed, stop inside the ball, hold the heading
# into the estimated current, creep back when pushed out). Sizes from the turning radius
# u_d / turn_rate = 1.5 / 0.05 = 30 m: lanes 150 m long and 100 m apart (more than 2 R, so each
# end turn fits), intermediate balls of 20 m (the turn onto the cross leg, and the drift of a
# 0.3 m/s current over it: core/guidance/feasibility.py passes it), a final ball of 5 m approached at
# 0.5 m/s (below the 0.64 m/s above which this plant is directionally unstable). The last leg
# heads south: into the current of the current runs (--current 0.3 0: flowing north).
# Commands at 50 Hz. The current observer runs at 1 rad/s (at its default 0.5 rad/s the
# estimate lags the turns at 1.5 m/s and some uncertain plants spin out) and predicts with the
# wrench the actuators exert (current.wrench: actuators, core/control/actuator_prediction.py):
# fed the command it read the propeller spinning up from rest as a 2.9 m/s current and the
# vehicle spun out in a 0.3 m/s current towards 30-150 and 210-330 deg (issue 22). The fin DP
# holds its steerage speed through the water in a following current (dp.steerage_current).
name: remus_survey
description: Lawn-mower survey at 1.5 m/s through the REMUS propeller and rudder, lanes 150 m x
  100 m, balls sized from the 30 m turning radius, ending in DP (fin-steered DP).
vehicle: remus100
actuators: remus
actuator_model: remus100_actuators
infeasible: refuse
mission:
  waypoints: [[150, 0], [150, 100], [0, 100], [0, 200], [150, 200], [150, 300], [60, 300]]
  acceptance_radius: 20.0    # eps_i [m]
  final_radius: 5.0          # eps_n [m]
  recede_margin: 2.0         # [m]
controller:
  dp: {k: 0.1, c1: 0.5, c2: 0.5, W1: 1.0, W2: 0.2, phi: 0.05, turn_rate: 0.1,
       steerage_speed: 0.3, steerage_current: 1.0}
  waypoint: {u_d: 1.5, c: 0.5, W1: 1.0, W2: 0.2, phi: 0.05, turn_rate: 0.05}
  bounds: {D1: 0.2, D2: 0.2, D3: 0.2}
  lemma1: {K1: 0.3, K2: 0.3, radius: 1.0e-6}
  fbar_form: chain
  current: {estimator: observer, bandwidth: 1.0, damping: 1.0, max_speed: 3.0,
            bound_speed: 0.0, input: none, wrench: actuators}
simulation:
  duration: 1000.0
  control_period: 0.02
  integration_step: 0.02
  initial_state: {x: 0.0, y: 0.0, psi: 0.0, u: 0.0, v: 0.0, r: 0.0}
disturbance:
  case: none
  current: null              # the current runs: --current 0.3 0
  current_model: physical
  current_variation: null
uncertainty:
  fraction: 0.0
  seed: 0

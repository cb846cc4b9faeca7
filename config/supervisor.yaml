# Supervisor node parameters (the sigma transition, eqs. (42)-(44)).
# The paper's way-points (section 4.2); setting `waypoints` at run time starts a new mission.
/**/supervisor:
  ros__parameters:
    waypoints: [3.0, 0.0, 6.0, 0.0, 9.0, 0.0, 12.0, 4.0, 12.0, 8.0, 12.0, 12.0,
                15.0, 16.0, 18.0, 16.0, 21.0, 16.0]
    acceptance_radius: 1.0   # eps_i [m]
    final_radius: 0.5        # eps_n [m]
    frame_convention: ned    # ned (NED/FRD, the paper's) or enu (REP-105 ENU/FLU)
    frame_id: ''             # earth frame of the plan; '': odom_ned (ned) or odom (enu);
                             # goals in other frames are transformed into it (TF, map_to_odom)
    publish_every_update: false
    # Missed-way-point rule (README, "Missed way-points and failed goals"):
    capture_line: true         # give up p_i once past the line through it normal to the leg
    slip_radius: 0.0           # [m] give up p_i once this close and moving away; 0: off
    recede_margin: 1.0         # [m] growth of the distance that counts as moving away
    max_failed_approaches: 3   # consecutive failed approaches -> goal failed, hold; 0: never
    on_failure: hold           # a failed goal: hold (zero wrench) or surface (no thrust, the
                               # stern planes to rise); told to the controller on failure_action
    # Feasibility of every goal (docs/usage.md, "Feasible missions"): the vehicle's envelope
    # (the harness sets it from the scenario: core/guidance/feasibility.py vehicle_envelope);
    # all 0: no check.
    infeasible: refuse         # refuse | warn | adapt
    envelope:
      transit_speed: 0.5       # [m/s] commanded speed on the legs
      turning_radius: 0.0      # [m] at the transit speed (trial: tactical diameter - transfer)
      advance: 0.0             # [m] turning trial: run ahead by 90 deg of turn; 0: = the radius
      transfer: 0.0            # [m] turning trial: run sideways by 90 deg; 0: = the radius
      final_speed: 0.5         # [m/s] on the last leg (DP)
      final_turning_radius: 0.0
      final_advance: 0.0
      final_transfer: 0.0
      stopping_distance: 0.0   # [m] from the final speed
      max_speed: 0.0           # [m/s] top speed through the water; 0: no limit
    declared_current: []       # [speed m/s, direction deg]
    resume: first            # or nearest_leg: a respawned supervisor goes on from the nearest leg
    diagnostics_period: 1.0

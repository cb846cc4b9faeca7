# Supervisor node parameters (the sigma transition, eqs. (42)-(44)).
# The paper's way-points (section 4.2); setting `waypoints` at run time starts a new mission.
/**/supervisor:
  ros__parameters:
    waypoints: [3.0, 0.0, 6.0, 0.0, 9.0, 0.0, 12.0, 4.0, 12.0, 8.0, 12.0, 12.0,
                15.0, 16.0, 18.0, 16.0, 21.0, 16.0]
    acceptance_radius: 1.0   # eps_i [m]
    final_radius: 0.5        # eps_n [m]
    frame_id: odom_ned
    publish_every_update: false
    resume: first            # or nearest_leg: a respawned supervisor goes on from the nearest leg
    diagnostics_period: 1.0

# Simulator node parameters; the vehicle.* values come from remus100.yaml.
# `current` (extra earth-fixed current [magnitude, direction_deg]) is left out: none.
/**/simulator:
  ros__parameters:
    mode: realtime            # lockstep needs a controller that answers every odometry
    step_period: 0.01         # [s] odometry / command period (100 Hz)
    integration_step: 0.01    # [s] RK4 step
    real_time_factor: 1.0
    initial_state: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    disturbance: none         # none | case1 | case2 | case3
    uncertainty: 0.0          # +-fraction of the plant parameters
    seed: 0
    duration: 0.0             # 0: run until stopped
    publish_clock: true
    autostart: true

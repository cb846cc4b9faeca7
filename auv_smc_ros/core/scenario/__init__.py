"""
The scenario: a file -> a validated, immutable :class:`Scenario` -> the same file.

A scenario file is YAML (see ``config/scenarios/paper_dp.yaml``)::

    name: paper_dp
    vehicle: remus100          # a parameter file in config/ (or a path), or an inline mapping
    mission: {waypoints: [[8, 10]], acceptance_radius: 1.0, final_radius: 0.5,
              capture_line: true, slip_radius: 0, recede_margin: 1.0,
              max_failed_approaches: 3,   # the missed-way-point rule (optional keys)
              ball_window: 0, ball_margin: 0, passing: fly_by,   # the ball test (optional)
              on_failure: hold}   # or surface: what a failed goal does (optional)
    controller:
      dp: {k: 1, c1: 0.5, c2: 1, W1: 1, W2: 1.5, phi: 0.001}
      waypoint: {u_d: 0.5, c: 0.5, W1: 1, W2: 0.25, phi: 0.01}
      bounds: {D1: 0.2, D2: 0.2, D3: 0.2}
      lemma1: {K1: 0.3, K2: 0.3, radius: 1.0e-6}
      fbar_form: chain
    simulation: {duration: 60, control_period: 0.001, integration_step: 0.001,
                 initial_state: [0, 0, 0, 0, 0, 0]}
    disturbance:
      case: none                 # none | case1 | case2 | case3
      current: null              # or [speed m/s, direction it flows towards, deg from north]
      current_model: physical    # physical (hydrodynamics on nu_r) | paper (Remark 6)
      current_variation: null    # or a Gauss-Markov mapping (core/model/currents.py, GaussMarkov)
    uncertainty: {fraction: 0.0, seed: 0}
    actuator_limits: {max_surge_force: 0, max_yaw_torque: 0}   # optional; 0 or .inf: none
    actuators: ideal           # or remus: the plant takes rpm and rudder angle (optional)
    actuator_model: remus100_actuators   # config/ name, path or mapping (optional)
    infeasible: refuse         # or warn, adapt: a mission the vehicle cannot fly (optional)
    navigation: {level: off}   # optional: odometry noise, rate, latency, dropouts
    tuning: none               # or navigation: controller chosen against the navigation
    plant_mismatch: none       # or a family of core/model/mismatch.py (the true plant only)
    plant: 3dof                # or 6dof: the 6-DOF REMUS with depth (waypoints [x, y, z])
    depth: {...}               # optional, 6dof: glide, diving law, envelope, station keeping

The 6-DOF plant's ``plant``, ``[x, y, z]`` way-points and ``depth`` section are
:mod:`~.depth`'s.

Every error names the file, the field and the value. The package: the :class:`Scenario` type
(:mod:`~.scenario`), loading and serialising (:mod:`~.loading`), where the files are
(:mod:`~.files`), the ``controller`` section and the controller node's parameters
(:mod:`~.controller`), the strict section reader and the small sections (:mod:`~.sections`),
the 6-DOF plant's section and run (:mod:`~.depth`).
Its API, re-exported here: :class:`Scenario`, :func:`load_scenario`, :func:`parse_scenario`,
:func:`scenario_to_mapping`.
"""

from auv_smc_ros.core.scenario.loading import load_scenario, parse_scenario, scenario_to_mapping
from auv_smc_ros.core.scenario.scenario import Scenario

__all__ = ['load_scenario', 'parse_scenario', 'Scenario', 'scenario_to_mapping']

"""
The 6-DOF batch (issue 21): the compiled kernel and its fallback against ``simulate_sixdof``.

* the scalar forms the kernel compiles give the Python sources' numbers bit for bit: the glide,
  the leg reference, the along-track distance and the glide reference of the loiter's helix
  (core/guidance/depth.py), the loiter's aim (core/guidance/station.py), the diving law
  (core/control/diving.py) on many states, references and gains, the current observer
  (core/control/current_observer.py) along random measurement sequences; a change of one of
  those sources that is not made in its scalar form fails here;
* the kernel's source run as plain Python flies ``simulate_sixdof``'s trajectory bit for bit
  (ideal actuators with the loiter and the horizontal laws on the observer's estimate, the
  REMUS actuators in a current with the true current as input, no estimate at all, an
  uncertainty draw, a failed goal with ``on_failure: surface`` on both actuators);
* compiled, it agrees with the fallback within the tolerances below (numba's libm ``tanh``,
  ``atan2`` and ``hypot`` differ from numpy's and CPython's in the last bit), the discrete
  outcomes equal;
* the features the kernel does not compile (the ILOS baseline, a Gauss-Markov current) run the
  fallback, ``kernel: numpy`` too.
"""

from dataclasses import replace
import math
import random

from auv_smc_ros.core.control import current_observer, current_observer_scalar, diving
from auv_smc_ros.core.control.command import ActuatorLimits
from auv_smc_ros.core.control.config import ControllerType, CurrentEstimator, CurrentInput
from auv_smc_ros.core.control.diving_scalar import diving_moment, gain_parameters
from auv_smc_ros.core.guidance import depth, depth_scalar, station
from auv_smc_ros.core.guidance.failure import FailureAction
from auv_smc_ros.core.model.currents import GaussMarkov
from auv_smc_ros.core.model.sixdof_vehicle import SixDofVehicle
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.scenario.depth_batch import sixdof_seed_batch
from auv_smc_ros.core.simulation import compiled
from auv_smc_ros.core.simulation.depth_trajectory import depth_trajectory, run_metrics
import numpy as np
import pytest

HAS_NUMBA = compiled.available()
needs_numba = pytest.mark.skipif(not HAS_NUMBA, reason='numba is not installed')

#: The trajectory's arrays compared.
ARRAYS = ('t', 'state', 'tau', 'sigma', 'mode', 'diving_mode', 'depth_reference',
          'depth_target', 'depth_slope', 'pitch_reference', 'diving_sigma', 'law_terms',
          'loitering')
#: Compiled against the fallback: largest relative difference of a figure of merit ...
FIGURE_TOLERANCE = 1e-6
#: ... and of the chattering totals (the sliding modes amplify a last-bit difference).
CHATTER_TOLERANCE = 2e-2
CHATTER = ('tv_tau_u', 'tv_tau_r', 'control_energy')


def _scenario(name, duration=None, **overrides):
    scenario = load_scenario(name).with_overrides(uncertainty=0.2, **overrides)
    if duration is not None:
        scenario = scenario.with_overrides(duration=duration)
    return scenario.feasibility()[0]


def test_glide_and_leg_reference_follow_core_guidance_depth():
    rng = random.Random(5)
    for _ in range(300):
        path = depth.GlidePath(math.radians(rng.uniform(2.0, 55.0)), rng.uniform(0.5, 20.0))
        glide = (path.max_slope, path.blend)
        change = rng.choice((0.0, rng.uniform(-30.0, 30.0), rng.uniform(-0.5, 0.5)))
        s = rng.uniform(-10.0, 150.0)
        assert depth_scalar.glide_length(change, *glide) == depth.glide_length(change, path)
        assert depth_scalar.glide_profile(s, change, *glide) == \
            depth.glide_profile(s, change, path)
        start = (rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(0, 20))
        end = rng.choice(((start[0], start[1], rng.uniform(0, 20)),
                          (rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(0, 20))))
        position = (rng.uniform(-60, 60), rng.uniform(-60, 60))
        velocity = (rng.uniform(-2, 2), rng.uniform(-2, 2))
        reference = depth.leg_reference(position, velocity, start, end, path)
        got = depth_scalar.leg_reference(*position, *velocity, *start, *end, *glide)
        assert got == tuple(reference)
        speed = rng.choice((0.0, rng.uniform(0.0, 2.0)))
        assert depth_scalar.path_angle(got[1], got[3], speed) == reference.path_angle(speed)
        assert depth_scalar.path_angle_rate(got[1], got[2], got[3], speed) == \
            reference.path_angle_rate(speed)


def test_glide_reference_and_along_track_follow_core_guidance_depth():
    rng = random.Random(6)
    for _ in range(300):
        path = depth.GlidePath(math.radians(rng.uniform(2.0, 55.0)), rng.uniform(0.5, 20.0))
        glide = (path.max_slope, path.blend)
        z0, z1 = rng.uniform(0, 20), rng.choice((None, rng.uniform(0, 20)))
        z1 = z0 if z1 is None else z1
        s = rng.choice((rng.uniform(-10.0, 150.0), math.inf, 0.0))
        rate = rng.uniform(-2, 2)
        assert depth_scalar.glide_reference(s, z0, z1, rate, *glide) == \
            tuple(depth.glide_reference(s, z0, z1, rate, path))
        start = (rng.uniform(-50, 50), rng.uniform(-50, 50))
        end = rng.choice((start, (start[0] + 1e-7, start[1]),
                          (rng.uniform(-50, 50), rng.uniform(-50, 50))))
        position = (rng.uniform(-60, 60), rng.uniform(-60, 60))
        assert depth_scalar.along_track(*position, *start, *end) == \
            depth.along_track(position, start, end)


def test_current_observer_follows_core_control_current_observer():
    rng = random.Random(13)
    base = load_scenario('ros_3d').controller
    for trial in range(40):
        settings = replace(base.current, bandwidth=rng.uniform(0.1, 2.0),
                           damping=rng.uniform(0.5, 2.0),
                           max_speed=rng.choice((0.05, 0.3, 3.0)))
        config = replace(base, current=settings)
        law, parameters = config.law_parameters, \
            current_observer_scalar.observer_parameters(config)
        t = rng.uniform(0.0, 5.0)
        h = np.array([rng.uniform(-20, 20) for _ in range(3)]
                     + [rng.uniform(-1, 1) for _ in range(3)])
        expected = current_observer.observer_start(h, t)
        got = current_observer_scalar.observer_begin(tuple(h.tolist()), t, 0.0, 0.0)
        for _ in range(60):
            t = t + rng.choice((0.01, 0.05, 0.0, 1.5, -0.2, rng.uniform(0.0, 1.0)))
            h = h + np.array([rng.uniform(-0.05, 0.05) for _ in range(6)])
            tau = np.array((rng.uniform(-50, 50), rng.uniform(-10, 10)))
            expected = current_observer.observer_update(expected, h, t, tau, config)
            got = current_observer_scalar.observer_advance(got, tuple(h.tolist()), t,
                                                           float(tau[0]), law, parameters)
            assert got == (expected.u_hat, expected.v_hat, expected.v_north, expected.v_east,
                           *expected.x[2:6].tolist(), expected.t)


def test_loiter_aim_follows_core_guidance_station():
    rng = random.Random(7)
    for _ in range(300):
        where = station.Station('loiter', rng.uniform(0.5, 20.0), 1.0,
                                rng.choice((0.0, rng.uniform(0.1, 5.0))), rng.random() < 0.5)
        centre = (rng.uniform(-20, 20), rng.uniform(-20, 20))
        position = rng.choice((centre, (rng.uniform(-40, 40), rng.uniform(-40, 40))))
        heading = rng.uniform(-4.0, 4.0)
        assert depth_scalar.loiter_aim(*position, heading, *centre, where.radius,
                                       where.aim_distance, where.clockwise) == \
            station.loiter_aim(position, heading, centre, where)


def _random_state(rng):
    return (rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(0, 30),
            rng.uniform(-0.3, 0.3), rng.uniform(-0.6, 0.6), rng.uniform(-3.2, 3.2),
            rng.choice((0.0, rng.uniform(-0.2, 0.5), rng.uniform(0.3, 2.0))),
            rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3),
            rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3))


def test_diving_law_follows_core_control_diving():
    rng = random.Random(11)
    vehicles = [SixDofVehicle(), SixDofVehicle().perturbed(0.2, 3)]
    for k in range(400):
        gains = diving.DivingGains(bandwidth=rng.uniform(0.1, 1.0),
                                   damping=rng.uniform(0.5, 1.5),
                                   max_correction=math.radians(rng.uniform(1, 10)),
                                   reaching=rng.uniform(0.05, 1.0), bound=rng.uniform(0, 0.5),
                                   phi=rng.uniform(0.01, 0.2), min_speed=rng.uniform(0.1, 0.5),
                                   max_moment=rng.choice((5.0, 50.0)))
        vehicle = vehicles[k % 2]
        state = _random_state(rng)
        reference = depth.DepthReference(rng.uniform(0, 30), rng.uniform(-0.5, 0.5),
                                         rng.uniform(-0.1, 0.1), rng.uniform(-2, 2),
                                         rng.uniform(0, 30))
        tau_u, tau_r = rng.uniform(-50, 50), rng.uniform(-10, 10)
        current = rng.choice((None, (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))))
        expected = diving.diving_law(state, reference, tau_u, tau_r, vehicle, gains, current)
        flow = (0.0, 0.0) if current is None else current
        got = diving_moment(state, *reference[:4], tau_u, tau_r, vehicle.coefficients,
                            gain_parameters(gains), *flow)
        assert got == tuple(expected)


def _assert_same_run(expected, got):
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(got, name), getattr(expected, name), err_msg=name)
    if expected.actuators is None:
        assert got.actuators is None
    else:
        np.testing.assert_array_equal(got.actuators, expected.actuators)
    assert got.events == expected.events
    assert (got.start, got.control_period, got.pitch_moment_limit) == \
        (expected.start, expected.control_period, expected.pitch_moment_limit)


def _no_estimate(scenario):
    laws = scenario.controller
    return scenario.with_overrides(controller=replace(laws, current=replace(
        laws.current, estimator=CurrentEstimator.NONE, input=CurrentInput.NONE)))


@pytest.mark.parametrize('name, duration, current, estimate', [
    ('ros_3d', None, (0.2, 200.0), True),           # the loiter at 8 m, the observer's estimate
    ('ros_3d', 40.0, (0.2, 200.0), False),          # no estimate: the still-water laws
    ('remus_dive_survey', 90.0, (0.3, 45.0), True),  # the REMUS actuators, the true current
])
def test_kernel_source_flies_simulate_sixdof_bit_for_bit(name, duration, current, estimate):
    scenario = _scenario(name, duration, current=current)
    batch = sixdof_seed_batch(scenario if estimate else _no_estimate(scenario), [4, 9])
    runs = list(batch.compiled(interpreted=True))
    for i, got in enumerate(runs):
        _assert_same_run(batch.single(i), got)
    if name == 'ros_3d' and estimate:
        assert runs[0].loitering.any()


def _failing(duration, **changes):
    """ros_waypoints on the 6-DOF plant with 0.1 N m of yaw: the goal fails (on_failure)."""
    scenario = load_scenario('ros_waypoints').with_overrides(
        plant_kind='6dof', limits=ActuatorLimits(0.0, 0.1), duration=duration,
        control_period=0.05, integration_step=0.05, **changes)
    return scenario.with_overrides(mission=replace(scenario.mission,
                                                   on_failure=FailureAction.SURFACE))


@pytest.mark.parametrize('duration, changes', [(340.0, {}),
                                               (430.0, {'actuators': 'remus',
                                                        'infeasible': 'warn'})])
def test_kernel_source_surfaces_a_failed_goal_as_simulate_sixdof(duration, changes):
    batch = sixdof_seed_batch(_failing(duration, **changes), [0])
    got = next(batch.compiled(interpreted=True))
    _assert_same_run(batch.single(0), got)
    assert np.any(got.diving_mode == int(diving.DivingMode.SURFACE))


def _compare_metrics(expected, got):
    for key, value in expected.items():
        other = got[key]
        if isinstance(value, float):
            tolerance = CHATTER_TOLERANCE if key in CHATTER else FIGURE_TOLERANCE
            assert other == pytest.approx(value, rel=tolerance, abs=1e-9), key
        elif isinstance(value, list) and value and isinstance(value[0], float):
            assert other == pytest.approx(value, rel=FIGURE_TOLERANCE, abs=1e-9), key
        else:
            assert other == value, key


@needs_numba
@pytest.mark.parametrize('name, current', [('ros_3d', None), ('ros_3d', (0.3, 90.0)),
                                           ('remus_dive_survey', (0.3, 210.0))])
def test_compiled_kernel_agrees_with_the_fallback(name, current):
    batch = sixdof_seed_batch(_scenario(name, current=current), [1, 2])
    assert batch.backend('compiled') == 'compiled'
    compiled_runs = list(batch.compiled())
    for i, got in enumerate(compiled_runs):
        expected = batch.single(i)
        np.testing.assert_array_equal(got.sigma, expected.sigma)
        _compare_metrics(run_metrics(depth_trajectory(expected)),
                         run_metrics(depth_trajectory(got)))


@needs_numba
def test_compiled_kernel_surfaces_a_failed_goal_as_the_fallback():
    batch = sixdof_seed_batch(_failing(340.0), [0])
    assert batch.backend('compiled') == 'compiled'
    got, expected = next(batch.compiled()), batch.single(0)
    np.testing.assert_array_equal(got.sigma, expected.sigma)
    np.testing.assert_array_equal(got.diving_mode, expected.diving_mode)
    _compare_metrics(run_metrics(depth_trajectory(expected)), run_metrics(depth_trajectory(got)))


def test_features_the_kernel_does_not_compile_run_the_fallback():
    scenario = _scenario('ros_3d', 5.0)
    batch = sixdof_seed_batch(scenario, [1])
    assert batch.backend('numpy') == 'fallback'
    assert scenario.controller.current.estimator is CurrentEstimator.OBSERVER
    assert batch.backend('auto') == ('compiled' if HAS_NUMBA else 'fallback')
    laws = scenario.controller
    baseline = scenario.with_overrides(controller=replace(
        laws, controller_type=ControllerType.ILOS))
    assert sixdof_seed_batch(baseline, [1]).backend('auto') == 'fallback'
    varying = scenario.with_overrides(current=(0.3, 10.0), current_variation=GaussMarkov())
    assert sixdof_seed_batch(varying, [1]).backend('auto') == 'fallback'
    expected = run_metrics(scenario.with_overrides(seed=1).run())
    assert batch.metrics('numpy') == [expected]

"""
The 6-DOF batch (issue 21): the compiled kernel and its fallback against ``simulate_sixdof``.

* the scalar forms the kernel compiles give the Python sources' numbers bit for bit: the glide
  and the leg reference (core/guidance/depth.py), the loiter's aim (core/guidance/station.py),
  the diving law (core/control/diving.py) on many states, references and gains; a change of one
  of those sources that is not made in its scalar form fails here;
* the kernel's source run as plain Python flies ``simulate_sixdof``'s trajectory bit for bit
  (ideal actuators with the loiter, the REMUS actuators in a current, an uncertainty draw);
* compiled, it agrees with the fallback within the tolerances below (numba's libm ``tanh``,
  ``atan2`` and ``hypot`` differ from numpy's and CPython's in the last bit), the discrete
  outcomes equal;
* the features the kernel does not compile run the fallback, ``kernel: numpy`` too.
"""

from dataclasses import replace
import math
import random

from auv_smc_ros.core.control import diving
from auv_smc_ros.core.control.config import CurrentInput
from auv_smc_ros.core.control.diving_scalar import diving_moment, gain_parameters
from auv_smc_ros.core.guidance import depth, depth_scalar, station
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


@pytest.mark.parametrize('name, duration, current', [
    ('ros_3d', None, (0.2, 200.0)),                 # the whole mission: the loiter at 8 m
    ('remus_dive_survey', 90.0, (0.3, 45.0)),       # the REMUS actuators: the dive
])
def test_kernel_source_flies_simulate_sixdof_bit_for_bit(name, duration, current):
    batch = sixdof_seed_batch(_scenario(name, duration, current=current), [4, 9])
    runs = list(batch.compiled(interpreted=True))
    for i, got in enumerate(runs):
        _assert_same_run(batch.single(i), got)
    if name == 'ros_3d':
        assert runs[0].loitering.any()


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


def test_features_the_kernel_does_not_compile_run_the_fallback():
    scenario = _scenario('ros_3d', 5.0)
    batch = sixdof_seed_batch(scenario, [1])
    assert batch.backend('numpy') == 'fallback'
    laws = scenario.controller
    observer = scenario.with_overrides(controller=replace(
        laws, current=replace(laws.current, input=CurrentInput.NONE)))
    assert sixdof_seed_batch(observer, [1]).backend('auto') == 'fallback'
    varying = scenario.with_overrides(current=(0.3, 10.0), current_variation=GaussMarkov())
    assert sixdof_seed_batch(varying, [1]).backend('auto') == 'fallback'
    expected = run_metrics(scenario.with_overrides(seed=1).run())
    assert batch.metrics('numpy') == [expected]

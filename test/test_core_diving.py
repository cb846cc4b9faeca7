"""The glide-path depth reference and the sliding-mode diving law on the 6-DOF plant."""

import math

from auv_smc_ros.core.control.diving import (diving_law, DivingGains, DivingMode, flight_path,
                                             smoothstep)
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.depth import (along_track, glide_length, glide_profile,
                                             glide_reference, GlidePath, hold_reference,
                                             leg_points, leg_reference, short_legs)
from auv_smc_ros.core.model.sixdof import plant_step, SixDofPlant
from auv_smc_ros.core.model.sixdof_vehicle import SixDofVehicle
import numpy as np
import pytest

VEHICLE = SixDofVehicle()
GAINS = DivingGains()
PATH = GlidePath()


@pytest.mark.parametrize('change', [10.0, -10.0, 1.0, -0.3])
def test_the_glide_is_smooth_and_never_steeper_than_its_angle(change):
    total = glide_length(change, PATH)
    s = np.linspace(-5.0, total + 5.0, 40001)
    profile = np.array([glide_profile(v, change, PATH) for v in s])
    g, slope = profile[:, 0], profile[:, 1]
    assert g[0] == 0.0 and g[-1] == pytest.approx(change, abs=1e-12)
    assert np.abs(slope).max() <= PATH.max_slope + 1e-12
    np.testing.assert_allclose(np.gradient(g, s), slope, atol=2e-3)      # G' is the slope
    assert np.abs(np.diff(slope)).max() < 1e-3                            # no kink
    assert np.all(np.diff(g) * math.copysign(1.0, change) >= -1e-15)     # monotone


def test_the_glide_length_is_the_change_at_the_angle_plus_the_blend():
    assert glide_length(10.0, PATH) == pytest.approx(10.0 / math.tan(PATH.max_angle) + 10.0)
    assert glide_length(0.0, PATH) == 0.0
    small = 0.5 * PATH.max_slope * PATH.blend            # a triangle: peak sqrt(dz S / blend)
    assert glide_length(small, PATH) == pytest.approx(2.0 * math.sqrt(0.5) * PATH.blend)


def test_a_leg_reference_follows_the_along_track_distance():
    start, end = (0.0, 0.0, 0.0), (100.0, 0.0, 10.0)
    at_start = leg_reference((0.0, 5.0), (1.5, 0.0), start, end, PATH)
    assert at_start.depth == 0.0 and at_start.along_rate == 1.5 and at_start.target == 10.0
    middle = leg_reference((20.0, -3.0), (1.5, 0.0), start, end, PATH)
    assert middle.slope == pytest.approx(PATH.max_slope)
    assert middle.path_angle(1.5) == pytest.approx(-PATH.max_angle)      # nose down, forward
    assert leg_reference((20.0, 0.0), (-1.5, 0.0), start, end, PATH).path_angle(1.5) \
        == pytest.approx(PATH.max_angle)                                  # flown back: climb
    assert leg_reference((20.0, 0.0), (0.0, 1.5), start, end, PATH).path_angle(1.5) == 0.0
    assert leg_reference((90.0, 0.0), (1.5, 0.0), start, end, PATH).depth == 10.0  # exactly
    assert leg_reference((3.0, 4.0), (1.0, 0.0), end, end, PATH) == hold_reference(10.0)


def test_a_glide_goes_on_along_any_path_from_its_along_track_distance():
    start, end = (0.0, 0.0, 2.0), (30.0, 40.0, 12.0)       # a 50 m leg, 10 m down
    for position in ((0.0, 0.0), (12.0, 9.0), (-3.0, 4.0), (21.0, 28.0), (60.0, 80.0)):
        s = along_track(position, start, end)
        assert s == pytest.approx((position[0] * 30.0 + position[1] * 40.0) / 50.0)
        leg = leg_reference(position, (0.9, 1.2), start, end, PATH)
        assert glide_reference(s, 2.0, 12.0, leg.along_rate, PATH) == leg
    assert along_track((3.0, 4.0), end, end) == math.inf
    assert glide_reference(math.inf, 2.0, 12.0, 0.5, PATH).depth == 12.0


def test_legs_and_short_legs_of_a_mission():
    waypoints = [(40.0, 0.0), (50.0, 0.0), (150.0, 0.0)]
    depths = (10.0, 20.0, 20.0)
    assert leg_points((0.0, 0.0, 0.0), waypoints, depths, 0) == ((0.0, 0.0, 0.0),
                                                                 (40.0, 0.0, 10.0))
    assert leg_points((0.0, 0.0, 0.0), waypoints, depths, 7)[1] == (150.0, 0.0, 20.0)
    short = short_legs((0.0, 0.0, 0.0), waypoints, depths, PATH)
    assert [leg for leg, _, _ in short] == [1]                 # 10 m deeper over 10 m: too steep
    assert short[0][1] == pytest.approx(glide_length(10.0, PATH))
    with pytest.raises(ConfigError, match='depth per way-point'):
        leg_points((0.0, 0.0, 0.0), waypoints, depths[:2], 0)


@pytest.mark.parametrize('make, field', [
    (lambda: GlidePath(max_angle=0.0), 'max_angle'), (lambda: GlidePath(blend=-1.0), 'blend'),
    (lambda: GlidePath(max_angle=math.radians(70)), 'max_angle'),
    (lambda: DivingGains(bandwidth=0.0), 'bandwidth'),
    (lambda: DivingGains(phi=float('nan')), 'phi'),
    (lambda: DivingGains(max_pitch=math.radians(85)), 'max_pitch'),
    (lambda: DivingGains(pitch_margin=math.radians(40)), 'pitch_margin')])
def test_bad_gains_are_refused_naming_the_field(make, field):
    with pytest.raises(ConfigError, match=field):
        make()


def _cruise(depth=5.0, speed=1.5, theta=0.0):
    x = np.zeros(12)
    x[2], x[4], x[6] = depth, theta, speed
    return x


def test_the_law_pitches_up_when_too_deep_and_down_when_too_shallow():
    up = diving_law(_cruise(6.0), hold_reference(5.0), 3.6, 0.0, VEHICLE, GAINS)
    down = diving_law(_cruise(4.0), hold_reference(5.0), 3.6, 0.0, VEHICLE, GAINS)
    assert up.tau_q > 0.0 and up.pitch_reference > 0.0 and up.depth_error == 1.0
    assert down.tau_q < 0.0 and down.pitch_reference < 0.0
    assert up.mode == down.mode == DivingMode.DEPTH
    huge = diving_law(_cruise(500.0), hold_reference(5.0), 3.6, 0.0, VEHICLE, GAINS)
    assert abs(huge.pitch_reference) <= GAINS.pitch_command_limit + 1e-12
    assert abs(huge.tau_q) <= GAINS.max_moment


def test_too_slow_for_depth_control_the_law_holds_the_pitch_level():
    out = diving_law(_cruise(9.0, speed=0.1, theta=0.2), hold_reference(5.0), 0.0, 0.0,
                     VEHICLE, GAINS)
    assert out.mode == DivingMode.PITCH_HOLD and out.pitch_reference == 0.0
    assert out.tau_q < 0.0                                      # back to level: nose down
    assert smoothstep(-1.0) == 0.0 and smoothstep(0.5) == 0.5 and smoothstep(3.0) == 1.0


def test_the_law_is_pure_and_total():
    x = _cruise(6.0)
    copy = x.copy()
    first = diving_law(x, hold_reference(5.0), 3.6, 0.1, VEHICLE, GAINS, current=(0.2, 0.1))
    np.testing.assert_array_equal(x, copy)
    assert diving_law(x, hold_reference(5.0), 3.6, 0.1, VEHICLE, GAINS,
                      current=(0.2, 0.1)) == first
    bad = x.copy()
    bad[10] = np.nan
    assert diving_law(bad, hold_reference(5.0), 3.6, 0.0, VEHICLE, GAINS).tau_q == 0.0
    assert flight_path(tuple(np.zeros(12).tolist()))[0] == 0.0      # at rest: no angle


def _fly(plant, x, reference_of, duration, dt=0.02, nominal=VEHICLE, gains=GAINS):
    """Straight run: surge force against Prestero's drag, the diving law on tau_q."""
    log = []
    for k in range(int(round(duration / dt))):
        tau_u = -nominal.X_uu * 1.5 * 1.5
        out = diving_law(x, reference_of(x), tau_u, 0.0, nominal, gains)
        log.append((k * dt, x[2], x[4], out.sigma))
        x = plant_step(k * dt, x, np.array([tau_u, out.tau_q, 0.0]), dt, 1, plant)
    return x, np.array(log)


@pytest.mark.parametrize('seed', [None, 4, 11])
def test_a_depth_step_held_within_the_pitch_limit(seed):
    # From level cruise at 5 m to a hold at 8 m (no glide: the whole step at once), on the
    # nominal plant and on plants +-20 % off the law's model (seeds 4, 11).
    plant = SixDofPlant(VEHICLE if seed is None else VEHICLE.perturbed(0.2, seed))
    _, log = _fly(plant, _cruise(5.0), lambda x: hold_reference(8.0), 90.0)
    depth, pitch = log[:, 1], log[:, 2]
    assert np.abs(pitch).max() <= GAINS.max_pitch
    assert depth.max() - 8.0 < 0.5                                   # overshoot
    assert abs(depth[-500:] - 8.0).max() < 0.1                       # the last 10 s


def test_a_large_depth_error_never_exceeds_the_pitch_limit():
    # 28 m below without a glide path: the depth correction alone (bounded by max_correction,
    # 6 deg of dive: about 0.16 m/s) brings it down, the pitch never beyond the limit.
    plant = SixDofPlant(VEHICLE.perturbed(0.2, 2))
    _, log = _fly(plant, _cruise(2.0), lambda x: hold_reference(30.0), 260.0)
    assert np.abs(log[:, 2]).max() <= GAINS.max_pitch
    fastest = 1.5 * math.sin(GAINS.max_correction + math.radians(5.0))   # plus alpha
    assert np.abs(np.diff(log[:, 1])).max() / 0.02 < fastest
    assert log[-1, 1] == pytest.approx(30.0, abs=0.2)


def test_the_sliding_variable_reaches_the_boundary_layer():
    # Pitched 15 deg off a level hold on the exact model: sigma_dot = -(D + W) sat(sigma/phi)
    # up to the neglected rates, so |sigma| enters phi within |sigma_0| / W (and stays).
    x = _cruise(5.0, theta=math.radians(15.0))
    _, log = _fly(SixDofPlant(VEHICLE), x, lambda x: hold_reference(5.0), 30.0)
    sigma = np.abs(log[:, 3])
    reach = sigma[0] / GAINS.reaching
    inside = log[:, 0] >= reach
    assert sigma[0] > GAINS.phi and inside.any()
    assert sigma[inside].max() <= GAINS.phi

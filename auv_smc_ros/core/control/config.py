"""
The controller's configuration: the gains of the two laws, the bounds, the current handling.

:class:`ControllerConfig` is everything the laws of :mod:`auv_smc_ros.core.control.smc` (and
the baseline of :mod:`auv_smc_ros.core.guidance.los`) need: the nominal vehicle they cancel,
the gains of the DP law (15)-(18) (:class:`DPGains`) and of the way-point law (45)-(48)
(:class:`WaypointGains`), the disturbance bounds D_i and the Lemma-1 gains (PAPER_NOTES 3),
the f_bar form (:class:`FbarForm`, PAPER_NOTES erratum 1), the current compensation (issue 10,
:class:`CurrentCompensation`) and the state estimator it reads. Every value is validated when
built (ConfigError naming the field and the value); the scalar laws read the floats of
:attr:`ControllerConfig.law_parameters`.
"""

from dataclasses import dataclass, field
import enum
from functools import cached_property
from typing import Tuple

from auv_smc_ros.core.control import scalar_laws
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.estimator import EstimatorConfig
from auv_smc_ros.core.guidance.los import IlosGains
from auv_smc_ros.core.model.currents import MAX_CURRENT_SPEED
from auv_smc_ros.core.model.vehicle import VehicleParams
import numpy as np


class FbarForm(enum.Enum):
    """Which beta-double-dot model the yaw laws cancel (PAPER_NOTES erratum 1)."""

    CHAIN = 'chain'
    PAPER = 'paper'


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ConfigError(f'{name} must be a finite number > 0, got {value!r}')
    return value


def _non_negative(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value < 0.0:
        raise ConfigError(f'{name} must be a finite number >= 0, got {value!r}')
    return value


@dataclass(frozen=True)
class DPGains:
    """
    Gains of the DP law (15)-(18).

    Parameters
    ----------
    k : float
        Slope of the tanh surge reference in (15) [1/m].
    c1 : float
        Surge speed far from the goal (Remark 3) [m/s].
    c2 : float
        Bearing surface slope in (16) [1/s].
    W1, W2 : float
        Reaching gains [m/s^2], [rad/s^2].
    phi : float
        Boundary-layer half-width of sat (36) [units of S].
    settle : float
        Margin [m] inside the goal's neighbourhood where the surge reference (15) settles:
        ``e_tilde = e - (eps - settle)`` (never below 0). The paper's 0 parks the vehicle on
        the eps circle itself, where any navigation error puts it outside half of the time; a
        margin of a few position sigmas keeps the true position inside (issue 15).
    turn_rate : float
        Envelope-aware bearing surface
        (:func:`~auv_smc_ros.core.control.smc.bearing_surface`): the largest bearing rate the
        surface asks for [rad/s]; 0 (default): the paper's surface (16).
    steerage_speed : float
        DP for a fin-steered vehicle (:func:`~auv_smc_ros.core.control.smc.dp_control`):
        outside the ball the surge reference never drops below this speed [m/s], inside it is
        zero and the heading is held (into the current when one is estimated); 0 (default):
        the paper's law.
    steerage_current : float
        Fin-steered DP in a current: the share [0, 1] of a following estimated current along
        the hull added to the steerage speed, so the least speed is held through the water (1)
        rather than over the ground (0, default): in a following current a ground speed of u_s
        leaves the rudder u_s - |V_c| of water speed, and its authority falls with its square
        (a head current is not taken off: the vehicle must still close the distance).

    """

    k: float = 1.0
    c1: float = 0.5
    c2: float = 1.0
    W1: float = 1.0
    W2: float = 1.5
    phi: float = 0.05
    settle: float = 0.0
    turn_rate: float = 0.0
    steerage_speed: float = 0.0
    steerage_current: float = 0.0

    def __post_init__(self) -> None:
        """Validate every gain is finite and positive (settle and the envelope terms >= 0)."""
        for name in ('k', 'c1', 'c2', 'W1', 'W2', 'phi'):
            _positive(f'dp.{name}', getattr(self, name))
        for name in ('settle', 'turn_rate', 'steerage_speed', 'steerage_current'):
            _non_negative(f'dp.{name}', getattr(self, name))
        if self.steerage_current > 1.0:
            raise ConfigError(f'dp.steerage_current must be in [0, 1], got '
                              f'{self.steerage_current!r}')


@dataclass(frozen=True)
class WaypointGains:
    """
    Gains of the way-point law (45)-(48).

    Parameters
    ----------
    u_d : float
        Desired constant surge speed (45) [m/s].
    c : float
        Bearing surface slope (46) [1/s].
    W1, W2 : float
        Reaching gains W1_bar [m/s^2] and W2_bar [rad/s^2].
    phi : float
        Boundary-layer half-width of sat (36).
    turn_rate : float
        Envelope-aware bearing surface
        (:func:`~auv_smc_ros.core.control.smc.bearing_surface`): the largest bearing rate the
        surface asks for [rad/s]; 0 (default): the paper's surface (46).

    """

    u_d: float = 0.5
    c: float = 0.5
    W1: float = 1.0
    W2: float = 0.25
    phi: float = 0.05
    turn_rate: float = 0.0

    def __post_init__(self) -> None:
        """Validate every gain is finite and positive (the turn rate >= 0)."""
        for name in ('u_d', 'c', 'W1', 'W2', 'phi'):
            _positive(f'waypoint.{name}', getattr(self, name))
        _non_negative('waypoint.turn_rate', self.turn_rate)


class ControllerType(enum.Enum):
    """Which controller flies the plan (the node's ``controller_type`` parameter)."""

    SMC = 'smc'     #: the paper's sliding-mode laws (this module)
    ILOS = 'ilos'   #: the baseline: ILOS guidance + PID heading and speed (core/guidance/los.py)


class CurrentEstimator(enum.Enum):
    """Where the laws' current estimate comes from when no current input is fresh."""

    OBSERVER = 'observer'   #: the observer on the odometry (core/control/current_observer.py)
    NONE = 'none'           #: no estimate: the paper's laws (current-free model)


class CurrentInput(enum.Enum):
    """An external current the controller may be given (a DVL water-track, an estimator)."""

    NONE = 'none'     #: none: the estimator's
    TRUTH = 'truth'   #: offline and in the harness: the plant's true current (an ideal sensor)


class CurrentWrench(enum.Enum):
    """The surge and sway forces the current observer predicts the motion with."""

    COMMAND = 'command'       #: the commanded tau_u (the paper's ideal actuators)
    ACTUATORS = 'actuators'   #: what the controller's model of the propeller and rudder exerts


@dataclass(frozen=True)
class CurrentCompensation:
    """
    How the controller deals with a current (issue 10).

    Parameters
    ----------
    estimator : CurrentEstimator
        ``observer`` (default): estimate the current from the odometry and the commands;
        ``none``: no estimate (the paper's laws).
    bandwidth : float
        Natural frequency omega of the observer's error dynamics [rad/s], (0, 10].
    damping : float
        Damping ratio zeta of the observer's error dynamics [-], (0, 5].
    max_speed : float
        Declared largest current [m/s], (0, MAX_CURRENT_SPEED]: estimates and inputs are
        clipped to it.
    bound_speed : float
        Current [m/s], [0, MAX_CURRENT_SPEED], whose model error the switching gains must
        cover on top of D1, D2, D3 (the estimate error a user expects, or the whole declared
        current without an estimate); 0: the bounds as given. See
        :meth:`ControllerConfig.bounds`.
    input : CurrentInput
        Offline and harness runs: ``truth`` gives the controller the plant's true current on
        its current input (a DVL water-track); ``none`` (default): no input.
    wrench : CurrentWrench
        The forces the observer predicts with: ``command`` (default), the commanded tau_u;
        ``actuators``, with REMUS actuators, the wrench the controller's copy of the propeller
        and rudder exerts (:mod:`~auv_smc_ros.core.control.actuator_prediction`: the allocator's
        inversion, the propeller lag, the servo); with ideal actuators it is the command.

    """

    estimator: CurrentEstimator = CurrentEstimator.OBSERVER
    bandwidth: float = 0.5
    damping: float = 1.0
    max_speed: float = MAX_CURRENT_SPEED
    bound_speed: float = 0.0
    input: CurrentInput = CurrentInput.NONE  # noqa: A003 (the field's name in the files)
    wrench: CurrentWrench = CurrentWrench.COMMAND

    def __post_init__(self) -> None:
        """Validate every field (ConfigError naming it)."""
        for name, enum_type in (('estimator', CurrentEstimator), ('input', CurrentInput),
                                ('wrench', CurrentWrench)):
            value = getattr(self, name)
            if not isinstance(value, enum_type):
                try:
                    object.__setattr__(self, name, enum_type(str(value)))
                except ValueError:
                    raise ConfigError(f'current.{name} must be one of '
                                      f'{[m.value for m in enum_type]}, got {value!r}') from None
        for name, low, high, closed in (('bandwidth', 0.0, 10.0, False),
                                        ('damping', 0.0, 5.0, False),
                                        ('max_speed', 0.0, MAX_CURRENT_SPEED, False),
                                        ('bound_speed', 0.0, MAX_CURRENT_SPEED, True)):
            value = getattr(self, name)
            ok = (not isinstance(value, bool) and isinstance(value, (int, float))
                  and np.isfinite(value) and value <= high
                  and (value >= low if closed else value > low))
            if not ok:
                interval = f'[{low:g}, {high:g}]' if closed else f'({low:g}, {high:g}]'
                raise ConfigError(f'current.{name} must be in {interval}, got {value!r}')
            object.__setattr__(self, name, float(value))


@dataclass(frozen=True)
class ControllerConfig:
    """
    Everything the control laws need.

    Parameters
    ----------
    vehicle : VehicleParams
        Nominal model used by the controller.
    dp, waypoint : DPGains, WaypointGains
        Gains of the two laws.
    D1, D2, D3 : float
        Disturbance bounds |d_i| <= D_i [m/s^2, m/s^2, rad/s^2] (PAPER_NOTES 3: 0.2 each).
    K1, K2 : float
        Lemma-1 gains, K1 > D1 and K2 > D3 (PAPER_NOTES 3: 0.3 each).
    lemma1_radius : float
        Below this distance [m] the e = 0 branch (Lemma 1) is used (PAPER_NOTES 4).
    fbar_form : FbarForm
        Chain-rule (default) or the paper's printed f_bar.
    current : CurrentCompensation
        Current estimate, input and the bounds' current allowance (issue 10).
    lemma1_blend : float
        Width [m] of a band above ``lemma1_radius`` where the commands blend smoothly from
        Lemma 1 (at the radius) to the law (at radius + blend), with the weight
        ``w = 3 s^2 - 2 s^3``, ``s = (e - radius) / blend``. 0 (default): the paper's switch.
        With a radius tied to the navigation accuracy, the 1/e terms of (16)-(18) never see a
        distance the odometry cannot resolve, and no noisy sample flips the law (issue 15).
    estimator : EstimatorConfig
        The state estimator the controller reads (:mod:`auv_smc_ros.core.estimation.estimator`;
        disabled by default: the odometry as it comes).
    controller_type : ControllerType
        ``smc`` (default) or the ``ilos`` baseline (:mod:`auv_smc_ros.core.guidance.los`).
    ilos : IlosGains
        Gains of the baseline.

    """

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    dp: DPGains = field(default_factory=DPGains)
    waypoint: WaypointGains = field(default_factory=WaypointGains)
    D1: float = 0.2
    D2: float = 0.2
    D3: float = 0.2
    K1: float = 0.3
    K2: float = 0.3
    lemma1_radius: float = 1e-6
    fbar_form: FbarForm = FbarForm.CHAIN
    current: CurrentCompensation = field(default_factory=CurrentCompensation)
    lemma1_blend: float = 0.0
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    controller_type: ControllerType = ControllerType.SMC
    ilos: IlosGains = field(default_factory=IlosGains)

    def __post_init__(self) -> None:
        """Validate bounds and Lemma-1 gains (K1 > D1, K2 > D3)."""
        for name in ('D1', 'D2', 'D3'):
            _non_negative(name, getattr(self, name))
        _non_negative('lemma1.blend', self.lemma1_blend)
        if not isinstance(self.estimator, EstimatorConfig):
            raise ConfigError(f'estimator must be an EstimatorConfig, got {self.estimator!r}')
        if not isinstance(self.current, CurrentCompensation):
            raise ConfigError(f'current must be a CurrentCompensation, got {self.current!r}')
        if not isinstance(self.controller_type, ControllerType):
            try:
                object.__setattr__(self, 'controller_type',
                                   ControllerType(str(self.controller_type)))
            except ValueError:
                raise ConfigError(f'controller_type must be one of '
                                  f'{[t.value for t in ControllerType]}, got '
                                  f'{self.controller_type!r}') from None
        if not isinstance(self.ilos, IlosGains):
            raise ConfigError(f'ilos must be an IlosGains, got {self.ilos!r}')
        for name in ('K1', 'K2', 'lemma1_radius'):
            _positive(name, getattr(self, name))
        if self.K1 <= self.D1:
            raise ConfigError(f'K1 must exceed D1 (Lemma 1), got K1={self.K1!r}, D1={self.D1!r}')
        if self.K2 <= self.D3:
            raise ConfigError(f'K2 must exceed D3 (Lemma 1), got K2={self.K2!r}, D3={self.D3!r}')
        if not isinstance(self.fbar_form, FbarForm):
            raise ConfigError(f'fbar_form must be an FbarForm, got {self.fbar_form!r}')

    @cached_property
    def bounds(self) -> Tuple[float, float, float]:
        """
        Return the disturbance bounds the laws use: (D1, D2, D3) plus :func:`current_bounds`.

        ``current.bound_speed`` = 0 (default): exactly (D1, D2, D3). The Lemma-1 conditions
        K1 > D1, K2 > D3 are on the bounds as given (the e = 0 branch holds the vehicle still,
        where the Munk allowance, which grows with the surge speed, does not apply).
        """
        speed = self.current.bound_speed
        if speed == 0.0:
            return (self.D1, self.D2, self.D3)
        extra = current_bounds(self.vehicle, speed,
                               max(self.waypoint.u_d, self.dp.c1))
        return (self.D1 + extra[0], self.D2 + extra[1], self.D3 + extra[2])

    @cached_property
    def law_parameters(self) -> Tuple[float, ...]:
        """Return the tuple of floats the scalar laws read (core/control/scalar_laws.py)."""
        return scalar_laws.law_parameters(self.vehicle, self.bounds, self)


def current_bounds(vehicle: VehicleParams, speed: float, u_max: float) -> Tuple[float, ...]:
    """
    Model error an unmodelled current of ``speed`` [m/s] causes, as bounds on d1, d2, d3.

    From :func:`~auv_smc_ros.core.model.vehicle.relative_forces` with ``|V_c| <= speed`` taken as a
    disturbance of the current-free model, at surge speeds up to ``u_max`` [m/s] and sway and
    yaw rates near zero (transit): ``d1 = M1 |X_u| V``, ``d2 = M2 |Y_v| V`` and ``d3 = M3 |a3|
    (u_max + V) V`` (the Munk moment of a sway drift V at surge u_max + V).
    """
    speed = float(speed)
    return (float(vehicle.M1 * abs(vehicle.X_u) * speed),
            float(vehicle.M2 * abs(vehicle.Y_v) * speed),
            float(vehicle.M3 * abs(vehicle.a3) * (u_max + speed) * speed))


__all__ = ['ControllerConfig', 'ControllerType', 'current_bounds', 'CurrentCompensation',
           'CurrentEstimator', 'CurrentInput', 'DPGains', 'FbarForm', 'WaypointGains']

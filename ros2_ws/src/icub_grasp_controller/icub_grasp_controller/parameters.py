"""grasp_controller_node's parameters: the one place of their defaults, units and bounds.

The state machine's settings take their defaults from ``ControllerConfig``, the
close_hand sequence's from ``default_baseline_config`` (one parameter per motor or
finger of the hand description: ``baseline.waypoints.<motor>``, ...); the rest are the
node's own. Forces are the evaluator's 8-bit g_sa units. Everything but
publish_rate_hz can be set live.
"""

from dataclasses import dataclass
import functools

from icub_hand_description import HandDescription, load_hand
from icub_hand_description.schema import check_fields, parameter, shared_fields
import numpy as np

from icub_grasp_controller.baseline import BaselineConfig, CONTACT_MODELS, \
    default_baseline_config, DEFAULT_REACHED_TOLERANCE, DEFAULT_WAYPOINT_TIMEOUT
from icub_grasp_controller.pid import PidGains
from icub_grasp_controller.state_machine import ControllerConfig

_UNITS = '8-bit units'


@functools.cache
def _hand() -> HandDescription:
    return load_hand()


@functools.cache
def _baseline() -> BaselineConfig:
    return default_baseline_config(_hand())


def _per_motor(values) -> dict:
    return {motor: values[k] for k, motor in enumerate(_hand().motor_names)}


@dataclass(frozen=True)
class GraspControllerParameters:
    """Every parameter of grasp_controller_node; ValueError naming the first bad one."""

    publish_rate_hz: float = parameter(
        50.0, 'rate of /hand/position_commands, of the node clock', unit='Hz', gt=0.0,
        live=False)
    default_hardness: float = parameter(
        ControllerConfig.default_hardness, 'k_h of eq. (22) when the goal gives 0',
        unit='rad/s', gt=0.0)
    default_touch_timeout: float = parameter(
        ControllerConfig.default_touch_timeout, 'touch time-out when the goal gives 0',
        unit='s', gt=0.0)
    contact_settle_time: float = parameter(
        ControllerConfig.contact_settle_time, 'window after a contact over which max g_sa is '
        'taken', unit='s', gt=0.0)
    min_closing_speed: float = parameter(
        ControllerConfig.min_closing_speed, 'floor of |omega_t| in eq. (22)', unit='rad/s',
        gt=0.0)
    desired_force_min: float = parameter(
        ControllerConfig.desired_force_min, 'lower clamp of g_d', unit=_UNITS, ge=0.0)
    desired_force_max: float = parameter(
        ControllerConfig.desired_force_max, 'upper clamp of g_d', unit=_UNITS, gt=0.0)
    thumb_force_ratio: float = parameter(
        ControllerConfig.thumb_force_ratio, "the thumb's g_d over the fingers' (it opposes "
        'index and middle together)', gt=0.0)
    force_window: float = parameter(
        ControllerConfig.force_window, 'window of the force feedback max(g_sa)', unit='s',
        gt=0.0)
    force_tolerance: float = parameter(
        ControllerConfig.force_tolerance, 'shortfall g_d - g_sa that counts as settled',
        unit=_UNITS, gt=0.0)
    force_settle_time: float = parameter(
        ControllerConfig.force_settle_time, 'time every finger must stay settled for HOLD',
        unit='s', gt=0.0)
    grasp_timeout: float = parameter(
        ControllerConfig.grasp_timeout, 'longest GRASP phase; then HOLD if every finger is in '
        'contact at desired_force_min (thumb: times thumb_force_ratio) or more, else fail',
        unit='s', gt=0.0)
    lost_debounce: float = parameter(
        ControllerConfig.lost_debounce, 'time with no finger in contact that means object '
        'lost', unit='s', gt=0.0)
    lost_force: float = parameter(
        ControllerConfig.lost_force, 'force feedback that still counts as holding',
        unit=_UNITS, gt=0.0)
    contacts_timeout: float = parameter(
        ControllerConfig.contacts_timeout, 'longest gap between /hand/contacts messages, of '
        'the node clock', unit='s', gt=0.0)
    stale_wall_timeout: float = parameter(
        1.0, 'longest gap of /hand/contacts or the node clock, wall time', unit='s', gt=0.0)
    sync_wait: float = parameter(
        0.1, 'longest wait for the period contact state before commanding, wall time',
        unit='s', gt=0.0)
    approach_speed: float = parameter(
        ControllerConfig.approach_speed, 'speed to the trajectory first point', unit='rad/s',
        gt=0.0)
    open_speed: float = parameter(
        ControllerConfig.open_speed, 'speed of release and return to the open posture',
        unit='rad/s', gt=0.0)
    open_tolerance: float = parameter(
        ControllerConfig.open_tolerance, 'measured error from the open posture that counts as '
        'open', unit='rad', gt=0.0)
    open_timeout: float = parameter(
        ControllerConfig.open_timeout, 'time after the open set-points are reached: open '
        'regardless', unit='s', gt=0.0)
    open_service_timeout: float = parameter(
        10.0, 'longest wait of ~/open for the hand to open, wall time', unit='s', gt=0.0)
    open_posture: tuple[float, ...] = parameter(
        (), 'open posture per motor in hand.motor_names order; empty: lower limits, theta0 '
        'motors (thumb opposition) kept', unit='rad')
    force_pid_kp: float = parameter(
        0.0, 'force PID proportional gain', unit='rad per 8-bit unit', ge=0.0,
        name='force_pid.kp')
    force_pid_ki: float = parameter(
        0.015, 'force PID integral gain', unit='rad per 8-bit unit per s', ge=0.0,
        name='force_pid.ki')
    force_pid_kd: float = parameter(
        0.0, 'force PID derivative gain', unit='rad s per 8-bit unit', ge=0.0,
        name='force_pid.kd')
    force_pid_output_min: float = parameter(
        -0.3, 'lowest offset along the closing direction from contact', unit='rad',
        name='force_pid.output_min')
    force_pid_output_max: float = parameter(
        0.3, 'highest offset along the closing direction from contact', unit='rad',
        name='force_pid.output_max')
    baseline_contact_model: str = parameter(
        default_factory=lambda: _baseline().contact_model,
        description='close_hand contact model', choices=CONTACT_MODELS,
        name='baseline.contact_model')
    baseline_waypoint_timeout: float = parameter(
        DEFAULT_WAYPOINT_TIMEOUT, 'close_hand time-out per waypoint', unit='s', gt=0.0,
        name='baseline.waypoint_timeout')
    baseline_reached_tolerance: float = parameter(
        DEFAULT_REACHED_TOLERANCE, 'close_hand waypoint reached within', unit='rad', gt=0.0,
        name='baseline.reached_tolerance')
    baseline_waypoints: dict[str, tuple[float, ...]] = parameter(
        default_factory=lambda: _per_motor([tuple(column) for column in
                                            _baseline().waypoints.T.tolist()]),
        description='close_hand waypoints of one motor', unit='rad',
        name='baseline.waypoints', per_key=True)
    baseline_velocities: dict[str, float] = parameter(
        default_factory=lambda: _per_motor(_baseline().velocities.tolist()),
        description='close_hand velocity of one motor', unit='rad/s', gt=0.0,
        name='baseline.velocities', per_key=True)
    baseline_thresholds: dict[str, float] = parameter(
        default_factory=lambda: dict(_baseline().thresholds),
        description='close_hand contact threshold of one finger: g_sp rad (springy) or g_sa '
        '8-bit (tactile)', gt=0.0, name='baseline.thresholds', per_key=True)

    def __post_init__(self):
        """Check every bound, then the controller's config against the hand."""
        check_fields(self)
        self.controller_config(_hand())

    def controller_config(self, hand: HandDescription) -> ControllerConfig:
        """The state machine's config of these values; ValueError naming the bad one."""
        waypoints = [self.baseline_waypoints[motor] for motor in hand.motor_names]
        if len({len(w) for w in waypoints}) != 1:
            raise ValueError('baseline.waypoints.<motor> must all have the same length')
        baseline = BaselineConfig(
            waypoints=np.array(waypoints, dtype=float).T,
            velocities=np.array([self.baseline_velocities[m] for m in hand.motor_names]),
            thresholds={f: self.baseline_thresholds[f] for f in hand.finger_names},
            contact_model=self.baseline_contact_model,
            waypoint_timeout=self.baseline_waypoint_timeout,
            reached_tolerance=self.baseline_reached_tolerance)
        config = ControllerConfig(
            baseline=baseline,
            force_pid=PidGains(self.force_pid_kp, self.force_pid_ki, self.force_pid_kd,
                               self.force_pid_output_min, self.force_pid_output_max),
            **{**shared_fields(self, ControllerConfig),
               'open_posture': self.open_posture or None})
        config.validate(hand)
        return config

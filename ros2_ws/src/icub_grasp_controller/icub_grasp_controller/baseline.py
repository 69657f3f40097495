"""The baseline "standard iCub" grasp: actionsRenderingEngine's close_hand sequence.

Modelled on ActionPrimitives::isHandSeqEnded (icub-main actionPrimitives.cpp) as
driven by actionsRenderingEngine's close_hand (hand_sequences.ini, 2011): the
motors move through a fixed sequence of waypoints at set velocities; every
control cycle, a finger whose contact value exceeds its threshold stops (its
motors hold where they are); a waypoint ends when the moving motors reach it or
after a per-waypoint time-out; after the last waypoint the hand just holds.
ARE never stops joint 7 (the abduction shared by index, ring and little); here a
stopped finger holds all of Finger.motor_names, which makes no difference since
every waypoint keeps the abduction at one value.
"""

from dataclasses import dataclass
import math

import numpy as np

CONTACT_MODELS = ('springy', 'tactile')

# close_hand of hand_sequences.ini (2011) in degrees, joints 7-14 by our motor names;
# waypoint 3 is ours: the 2011 sequence stops at 40-66 deg, short of the Table I
# objects at the planner's nominal pose, so the hand closes on to most of its range.
DEFAULT_WAYPOINTS_DEG = {
    'r_hand_finger': (0.0, 0.0, 0.0, 0.0),
    'r_thumb_oppose': (90.0, 90.0, 90.0, 90.0),
    'r_thumb_proximal': (10.0, 30.0, 40.0, 80.0),
    'r_thumb_distal': (10.0, 10.0, 40.0, 160.0),
    'r_index_proximal': (10.0, 56.0, 66.0, 85.0),
    'r_index_distal': (10.0, 30.0, 40.0, 160.0),
    'r_middle_proximal': (10.0, 46.0, 56.0, 85.0),
    'r_middle_distal': (10.0, 43.0, 53.0, 160.0),
}
DEFAULT_VELOCITY_DEG_S = 60.0          # close_hand vels: 60-100 deg/s
DEFAULT_WAYPOINT_TIMEOUT = 2.0         # s, close_hand tmo
DEFAULT_REACHED_TOLERANCE = 0.05       # rad


@dataclass(frozen=True)
class BaselineConfig:
    """The close-hand sequence: waypoints (W, M) rad, velocities (M,) rad/s, thresholds."""

    waypoints: np.ndarray
    velocities: np.ndarray
    thresholds: dict                   # finger -> threshold, in the contact model's unit
    contact_model: str                 # 'springy': g_sp (rad); 'tactile': g_sa (8-bit)
    waypoint_timeout: float = DEFAULT_WAYPOINT_TIMEOUT
    reached_tolerance: float = DEFAULT_REACHED_TOLERANCE

    def validate(self, hand) -> None:
        """ValueError naming the first bad field."""
        waypoints = np.asarray(self.waypoints, dtype=float)
        if waypoints.ndim != 2 or waypoints.shape[0] < 1 or \
                waypoints.shape[1] != len(hand.motor_names):
            raise ValueError(f'baseline waypoints must be (W >= 1, {len(hand.motor_names)}), '
                             f'got {waypoints.shape}')
        if not np.all(np.isfinite(waypoints)):
            raise ValueError('baseline waypoints must be finite')
        for k, motor in enumerate(hand.motors):
            column = waypoints[:, k]
            if np.any(column < motor.lower) or np.any(column > motor.upper):
                raise ValueError(f'baseline waypoints of {motor.name} outside '
                                 f'[{motor.lower}, {motor.upper}] rad')
        velocities = np.asarray(self.velocities, dtype=float)
        if velocities.shape != (len(hand.motor_names),) or not np.all(velocities > 0.0) or \
                not np.all(np.isfinite(velocities)):
            raise ValueError('baseline velocities must be finite and > 0, one per motor')
        if self.contact_model not in CONTACT_MODELS:
            raise ValueError(f'baseline contact_model {self.contact_model!r} is not one of '
                             f'{CONTACT_MODELS}')
        if set(self.thresholds) != set(hand.finger_names):
            raise ValueError(f'baseline thresholds must name exactly {hand.finger_names}')
        for finger, value in self.thresholds.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'baseline threshold of {finger} must be > 0, got {value}')
        if not (math.isfinite(self.waypoint_timeout) and self.waypoint_timeout > 0.0):
            raise ValueError(f'baseline waypoint_timeout must be > 0, got {self.waypoint_timeout}')
        if not self.reached_tolerance > 0.0:
            raise ValueError('baseline reached_tolerance must be > 0')


def default_baseline_config(hand) -> BaselineConfig:
    """close_hand with the springy (Hall) contact model at 0.1 rad of g_sp per finger."""
    waypoints = np.radians([DEFAULT_WAYPOINTS_DEG[name] for name in hand.motor_names]).T
    waypoints = np.clip(waypoints, [m.lower for m in hand.motors], [m.upper for m in hand.motors])
    return BaselineConfig(
        waypoints=waypoints,
        velocities=np.full(len(hand.motor_names), math.radians(DEFAULT_VELOCITY_DEG_S)),
        thresholds={finger: 0.1 for finger in hand.finger_names},
        contact_model='springy')


class BaselineCloser:
    """Steps the close-hand sequence; reports which fingers stopped on contact."""

    def __init__(self, hand, config: BaselineConfig, start_time: float):
        self._hand = hand
        self._config = config
        self._finger_motors = {name: [hand.motor_index(m) for m in finger.motor_names]
                               for name, finger in hand.fingers.items()}
        self.waypoint = 0
        self.waypoint_start = start_time
        self.stopped = {name: False for name in hand.finger_names}
        self.done = False

    def contact_value(self, reading) -> float:
        """The finger's contact value in the configured model's unit."""
        if self._config.contact_model == 'springy':
            return reading.hall_deviation
        return reading.tactile_force

    def step(self, t: float, dt: float, set_points: np.ndarray, readings: dict,
             measured: np.ndarray | None) -> tuple[np.ndarray, list[str]]:
        """New set-points (M,) and the events of this cycle (stops, waypoint ends)."""
        events = []
        set_points = np.array(set_points, dtype=float)
        if self.done:
            return set_points, events
        for finger, reading in readings.items():
            if self.stopped.get(finger, True):
                continue
            value = self.contact_value(reading)
            if value > self._config.thresholds[finger]:
                self.stopped[finger] = True
                motors = self._finger_motors[finger]
                if measured is not None:
                    set_points[motors] = measured[motors]
                events.append(f'{finger} stopped on contact ({self._config.contact_model} '
                              f'value {value:.3g} > {self._config.thresholds[finger]:.3g})')
        moving = np.ones(len(set_points), dtype=bool)
        for finger, motors in self._finger_motors.items():
            if self.stopped[finger]:
                moving[motors] = False
        target = self._config.waypoints[self.waypoint]
        step = self._config.velocities * max(dt, 0.0)
        set_points[moving] += np.clip(target[moving] - set_points[moving],
                                      -step[moving], step[moving])
        reached = np.all(set_points[moving] == target[moving])
        if reached and measured is not None:
            reached = np.all(np.abs(measured[moving] - target[moving])
                             <= self._config.reached_tolerance)
        if all(self.stopped.values()):
            self.done = True
            events.append('every finger stopped on contact')
        elif reached or t - self.waypoint_start >= self._config.waypoint_timeout:
            cause = 'reached' if reached else \
                f'timed out after {self._config.waypoint_timeout:.2f} s'
            events.append(f'waypoint {self.waypoint} {cause}')
            self.waypoint += 1
            self.waypoint_start = t
            if self.waypoint == len(self._config.waypoints):
                self.done = True
        return set_points, events

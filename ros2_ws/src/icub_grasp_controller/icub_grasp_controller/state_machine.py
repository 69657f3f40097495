"""The grasp state machine of paper sec. V-C: touch -> grasp -> hold -> open.

Pure: it is stepped with the time (sim s), the latest contact state and the
measured motor positions, and returns the motor set-points (M,) rad in
hand.motor_names order. Every phase change is recorded as a Transition with its
cause and handed to on_transition.

Phases (Phase): IDLE (nothing to do; open or never used), TOUCH (PLANNED: follow
the trajectory, each finger freezing on its own contact; BASELINE: close_hand),
GRASP (force PID along each finger's closing direction, eq. 22), HOLD (the
set-points GRASP ended with are kept), OPEN (remove forces, then return to the open
posture) and STOPPED (fingers hold still after a failure or a cancel; only open
leaves it).
"""

from dataclasses import dataclass
import collections
import enum
import math

import numpy as np

from icub_grasp_controller.baseline import BaselineCloser, BaselineConfig
from icub_grasp_controller.pid import Pid, PidGains
from icub_grasp_controller.trajectory import MotorTrajectory


class Phase(enum.IntEnum):
    """Controller phases; the first five are ExecuteGrasp.Feedback's constants."""

    IDLE = 0
    TOUCH = 1
    GRASP = 2
    HOLD = 3
    OPEN = 4
    STOPPED = 5

    @property
    def feedback_phase(self) -> int:
        """The ExecuteGrasp phase constant: STOPPED reports as IDLE."""
        return int(Phase.IDLE if self is Phase.STOPPED else self)


class Strategy(enum.IntEnum):
    """ExecuteGrasp.Goal strategy constants."""

    PLANNED = 0
    BASELINE = 1


@dataclass(frozen=True)
class FingerReading:
    """One finger of a ContactState: contact flag, g_sa (8-bit) and g_sp (rad)."""

    in_contact: bool
    tactile_force: float
    hall_deviation: float = 0.0
    source: int = 0                     # FingerContact.NONE/TACTILE/HALL/BOTH

    @property
    def source_name(self) -> str:
        """The detector that reports the contact, as FingerContact names it."""
        return ('NONE', 'TACTILE', 'HALL', 'BOTH')[self.source] if 0 <= self.source < 4 \
            else f'source {self.source}'


@dataclass(frozen=True)
class ContactReading:
    """A ContactState as received: receive time (sim s), stale flag, readings by finger."""

    received: float
    stale: bool
    fingers: dict


@dataclass(frozen=True)
class ControllerConfig:
    """Every tunable of the controller (units in the comments)."""

    baseline: BaselineConfig
    force_pid: PidGains                 # error in 8-bit units -> offset in rad along closing
    default_hardness: float = 2.0       # k_h of eq. (22), rad/s
    default_touch_timeout: float = 5.0  # s
    contact_settle_time: float = 0.1    # s, window of max(g_sa) after a finger's contact
    min_closing_speed: float = 0.1      # rad/s, floor of |omega_t| in eq. (22)
    desired_force_min: float = 35.0     # 8-bit units, clamp of g_d
    desired_force_max: float = 60.0     # 8-bit units
    thumb_force_ratio: float = 2.0      # the thumb's g_d over the fingers' (it opposes two)
    force_window: float = 0.2           # s, the force loop's feedback is max(g_sa) over it
    force_tolerance: float = 10.0       # 8-bit units, shortfall g_d - g_sa that counts as settled
    force_settle_time: float = 0.2      # s, all fingers settled this long -> HOLD
    grasp_timeout: float = 3.0          # s, longest GRASP phase (see _holding_at_timeout)
    lost_debounce: float = 0.3          # s, no finger in contact this long -> object lost
    lost_force: float = 5.0             # 8-bit units, a force this high still counts as held
    contacts_timeout: float = 0.18      # s (sim), longest gap between ContactStates
    approach_speed: float = 1.7         # rad/s, move to the trajectory's first point
    open_speed: float = 1.0             # rad/s, release and return to the open posture
    open_tolerance: float = 0.05        # rad, measured posture error that counts as open
    open_timeout: float = 2.0           # s after the set-points arrive: open regardless
    open_posture: tuple | None = None   # (M,) rad; None: lower limits, theta0 motors kept

    def validate(self, hand) -> None:
        """ValueError naming the first bad field."""
        positive = ('default_hardness', 'default_touch_timeout', 'contact_settle_time',
                    'force_window',
                    'min_closing_speed', 'desired_force_max', 'thumb_force_ratio',
                    'force_tolerance',
                    'force_settle_time', 'grasp_timeout', 'lost_debounce', 'lost_force',
                    'contacts_timeout',
                    'approach_speed', 'open_speed', 'open_tolerance', 'open_timeout')
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')
        if not 0.0 <= self.desired_force_min <= self.desired_force_max:
            raise ValueError(f'desired_force_min {self.desired_force_min} must be in '
                             f'[0, desired_force_max {self.desired_force_max}]')
        if self.open_posture is not None:
            if len(self.open_posture) != len(hand.motor_names):
                raise ValueError(f'open_posture needs {len(hand.motor_names)} values '
                                 f'(hand.motor_names), got {len(self.open_posture)}')
            for motor, value in zip(hand.motors, self.open_posture):
                if not (math.isfinite(value) and motor.lower <= value <= motor.upper):
                    raise ValueError(f'open_posture: {motor.name} = {value} rad outside '
                                     f'[{motor.lower}, {motor.upper}]')
        self.baseline.validate(hand)


@dataclass(frozen=True)
class Goal:
    """A validated ExecuteGrasp goal."""

    strategy: Strategy
    trajectory: MotorTrajectory | None
    hardness: float                     # k_h, rad/s
    touch_timeout: float                # s


@dataclass(frozen=True)
class Transition:
    """A phase change at time (sim s) and why; source == target: an event within a phase."""

    time: float
    source: Phase
    target: Phase
    cause: str


@dataclass(frozen=True)
class Outcome:
    """How a goal ended: the ExecuteGrasp result."""

    success: bool
    message: str
    final_phase: Phase
    forces: tuple                       # g_sa per finger, 8-bit units
    touch_time: float                   # s from goal start to GRASP (or the end)
    grasp_time: float                   # s in GRASP (0 for the baseline)


def validate_goal(hand, config: ControllerConfig, strategy, joint_names, times, positions,
                  hardness, touch_timeout) -> Goal:
    """Goal from ExecuteGrasp.Goal fields; ValueError naming the bad field."""
    if strategy not in tuple(Strategy):
        raise ValueError(f'strategy {strategy} is not PLANNED (0) or BASELINE (1)')
    strategy = Strategy(strategy)
    for name, value in (('hardness', hardness), ('touch_timeout', touch_timeout)):
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f'{name} must be finite and >= 0 (0 = default), got {value}')
    trajectory = None
    if strategy is Strategy.PLANNED or len(times) > 0 or len(joint_names) > 0:
        if strategy is Strategy.PLANNED and len(times) == 0:
            raise ValueError('trajectory.points is empty (PLANNED needs the planned trajectory)')
        trajectory = MotorTrajectory.from_points(hand, joint_names, times, positions)
    return Goal(strategy=strategy,
                trajectory=trajectory if strategy is Strategy.PLANNED else None,
                hardness=hardness or config.default_hardness,
                touch_timeout=touch_timeout or config.default_touch_timeout)


@dataclass
class _FingerGrasp:
    """Per-finger state of one grasp."""

    touched: bool = False
    contact_time: float = math.nan
    closing_speed: float = math.nan     # |omega_t|, rad/s
    peak_force: float = 0.0             # max g_sa over the settling window, 8-bit
    desired_force: float = math.nan     # g_d, 8-bit
    contact_flexion: np.ndarray | None = None    # (proximal, distal) set-points at contact, rad
    closing_direction: np.ndarray | None = None  # unit (proximal, distal) commanded velocity
    pid: Pid | None = None


def _move_towards(current: np.ndarray, target: np.ndarray, max_step) -> np.ndarray:
    return current + np.clip(target - current, -max_step, max_step)


class GraspStateMachine:
    """The controller's phases; see the module docstring."""

    def __init__(self, hand, config: ControllerConfig, on_transition=None):
        config.validate(hand)
        self.hand = hand
        self.config = config
        self.on_transition = on_transition
        self.phase = Phase.IDLE
        self.is_open = True             # the hand starts open (the simulator's rest posture)
        self.set_points = None          # (M,) rad; None until the first motor state
        self.transitions = []
        self.status = 'IDLE: started'
        self._outcome = None
        self._goal = None
        self._measured = None
        self._contacts = None
        self._last_time = None
        self._strategy = None
        self._goal_start = math.nan
        self._grasp_start = math.nan
        self._fingers = {}
        self._force_history = collections.deque()   # (receive time, {finger: g_sa})
        self._finger_motors = {name: [hand.motor_index(m) for m in finger.motor_names]
                               for name, finger in hand.fingers.items()}
        self._flexion = {name: [hand.motor_index(finger.proximal_motor),
                                hand.motor_index(finger.distal_motor)]
                         for name, finger in hand.fingers.items()}
        self._max_velocity = np.array([m.max_velocity for m in hand.motors])
        self._lower = np.array([m.lower for m in hand.motors])
        self._upper = np.array([m.upper for m in hand.motors])

    @property
    def goal_active(self) -> bool:
        """Whether a goal is running (TOUCH or GRASP)."""
        return self._goal is not None

    def can_accept(self) -> tuple[bool, str]:
        """Whether a new goal may start now, and why not."""
        if self._goal is not None:
            return False, f'a goal is active (phase {self.phase.name})'
        if not self.is_open:
            return False, f'the hand is not open (phase {self.phase.name}); call ~/open first'
        if self.set_points is None:
            return False, 'no /hand/motor_states received yet'
        return True, ''

    def take_outcome(self) -> Outcome | None:
        """The outcome of the goal that ended since the last call, if any."""
        outcome, self._outcome = self._outcome, None
        return outcome

    def forces(self) -> tuple:
        """The force feedback per finger (see filtered_forces), in hand.finger_names order."""
        filtered = self.filtered_forces()
        return tuple(filtered[f] for f in self.hand.finger_names)

    def in_contact(self) -> tuple:
        """Latest in_contact per finger, in hand.finger_names order."""
        readings = self._contacts.fingers if self._contacts else {}
        return tuple(bool(readings[f].in_contact) if f in readings else False
                     for f in self.hand.finger_names)

    def start(self, t: float, goal: Goal) -> None:
        """Begin a goal at time t; ValueError if can_accept() says no."""
        accepted, reason = self.can_accept()
        if not accepted:
            raise ValueError(reason)
        self._goal = goal
        self._strategy = goal.strategy
        self._outcome = None
        self._goal_start = t
        self._grasp_start = math.nan
        self._fingers = {name: _FingerGrasp() for name in self.hand.finger_names}
        self._lost_since = None
        self._settled_since = None
        self.is_open = False
        if goal.strategy is Strategy.PLANNED:
            self._trajectory = self._with_approach(goal.trajectory)
            self._transition(t, Phase.TOUCH, f'PLANNED goal: {len(goal.trajectory.times)} '
                             f'points over {goal.trajectory.duration:.2f} s, k_h '
                             f'{goal.hardness:g} rad/s, touch time-out {goal.touch_timeout:g} s')
        else:
            self._baseline = BaselineCloser(self.hand, self.config.baseline, t)
            self._transition(t, Phase.TOUCH, 'BASELINE goal: close_hand sequence of '
                             f'{len(self.config.baseline.waypoints)} waypoints')

    def abort(self, t: float, reason: str) -> None:
        """Stop the fingers where they are commanded now; ends any goal as failed."""
        if self.phase in (Phase.TOUCH, Phase.GRASP, Phase.HOLD):
            self._fail(t, reason)

    def cancel(self, t: float) -> None:
        """Stop the fingers for a cancelled goal (no outcome: the action reports CANCELED)."""
        if self._goal is not None:
            self._goal = None
            self._transition(t, Phase.STOPPED, 'goal cancelled')

    def request_open(self, t: float) -> str:
        """The open signal: end any goal, remove forces, return to the open posture."""
        if self.phase is Phase.OPEN:
            return 'already opening'
        if self.phase is Phase.IDLE and self.is_open:
            return 'already open'
        if self.set_points is None:
            return 'no /hand/motor_states received yet'
        if self._goal is not None:
            self._end_goal(False, f'opened by ~/open during {self.phase.name}')
        self._open_stage = 'release'
        self._open_reached_at = None
        self._open_posture = self._compute_open_posture()
        self._transition(t, Phase.OPEN, '~/open called')
        return 'opening'

    def step(self, t: float, contacts: ContactReading | None = None,
             measured: np.ndarray | None = None) -> np.ndarray | None:
        """Advance to time t with the latest inputs; the set-points (M,) rad, or None."""
        if measured is not None:
            self._measured = np.asarray(measured, dtype=float)
        if contacts is not None:
            if self._contacts is None or contacts.received != self._contacts.received:
                self._record_forces(contacts)
            self._contacts = contacts
        if self.set_points is None:
            if self._measured is None:
                return None
            self.set_points = np.clip(self._measured, self._lower, self._upper)
        if self._last_time is not None and t < self._last_time:
            self._last_time = t
            self.abort(t, f'time jumped back to {t:.3f} s (simulator reset?)')
            return self.set_points.copy()
        dt = 0.0 if self._last_time is None else t - self._last_time
        self._last_time = t
        if self.phase in (Phase.TOUCH, Phase.GRASP, Phase.HOLD):
            reason = self._sensor_fault(t)
            if reason:
                self._fail(t, reason)
                return self.set_points.copy()
        if self.phase is Phase.TOUCH:
            if self._goal.strategy is Strategy.PLANNED:
                self._step_touch(t)
            else:
                self._step_baseline(t, dt)
        elif self.phase in (Phase.GRASP, Phase.HOLD):
            self._step_force(t, dt)
        elif self.phase is Phase.OPEN:
            self._step_open(t, dt)
        return self.set_points.copy()

    def _record_forces(self, contacts: ContactReading) -> None:
        history = self._force_history
        history.append((contacts.received, {name: float(r.tactile_force)
                                            for name, r in contacts.fingers.items()}))
        while history and history[0][0] < contacts.received - self.config.force_window:
            history.popleft()

    def filtered_forces(self) -> dict:
        """max(g_sa) per finger (8-bit) over the last force_window s.

        The force loop's feedback: a fingertip's g_sa flickers from sample to sample
        as the pad's contact points move between taxels.
        """
        return {name: max((forces.get(name, 0.0) for _, forces in self._force_history),
                          default=0.0) for name in self.hand.finger_names}

    def _sensor_fault(self, t: float) -> str:
        contacts = self._contacts
        timeout = self.config.contacts_timeout
        if contacts is None:
            if t - self._goal_start > timeout:
                return f'sensor stream stale: no /hand/contacts for {timeout:g} s'
            return ''
        if contacts.stale:
            return 'sensor stream stale: /hand/contacts reports stale inputs'
        if t - contacts.received > timeout:
            return (f'sensor stream stale: no /hand/contacts for {t - contacts.received:.3f} s '
                    f'(time-out {timeout:g} s)')
        return ''

    def _with_approach(self, trajectory: MotorTrajectory) -> MotorTrajectory:
        """The trajectory preceded by a move from the current set-points at approach_speed."""
        indices = list(trajectory.motor_indices)
        start = self.set_points[indices]
        distance = np.abs(trajectory.positions[0] - start)
        approach = float(np.max(distance)) / self.config.approach_speed
        shift = max(0.0, approach - trajectory.times[0])
        if approach <= 0.0 and trajectory.times[0] <= 0.0:
            return trajectory
        return MotorTrajectory(tuple(indices),
                               np.concatenate([[0.0], trajectory.times + shift]),
                               np.vstack([start, trajectory.positions]))

    def _step_touch(self, t: float) -> None:
        tau = t - self._goal_start
        trajectory = self._trajectory
        desired = trajectory.apply(tau, self.set_points)
        velocity = np.zeros(len(self.set_points))
        velocity[list(trajectory.motor_indices)] = trajectory.velocity(tau)
        readings = self._contacts.fingers if self._contacts else {}
        for name, state in self._fingers.items():
            motors = self._finger_motors[name]
            reading = readings.get(name)
            if not state.touched and reading is not None and reading.in_contact:
                flexion = self._flexion[name]
                # |omega_t|: speed of the finger's flexion motors (proximal, distal) commanded
                # by the trajectory when the contact arrives, floored (eq. 22 divides by it).
                speed = float(np.linalg.norm(velocity[flexion]))
                state.touched = True
                state.contact_time = t
                state.closing_speed = max(speed, self.config.min_closing_speed)
                if self._measured is not None:
                    self.set_points[motors] = np.clip(self._measured[motors],
                                                      self._lower[motors], self._upper[motors])
                state.contact_flexion = self.set_points[flexion].copy()
                state.closing_direction = (velocity[flexion] / speed if speed > 1e-9
                                           else np.array([0.0, 1.0]))
                self._note(t, f'{name} touched ({reading.source_name}, g_sa '
                              f'{reading.tactile_force:.1f}, |omega_t| {speed:.3f} rad/s)')
            if state.touched:
                if t <= state.contact_time + self.config.contact_settle_time and \
                        reading is not None:
                    state.peak_force = max(state.peak_force, float(reading.tactile_force))
            else:
                self.set_points[motors] = desired[motors]
        touched = [s.touched for s in self._fingers.values()]
        if all(touched):
            settled = max(s.contact_time for s in self._fingers.values()) + \
                self.config.contact_settle_time
            if t >= settled:
                self._enter_grasp(t)
                return
        if tau > self._goal.touch_timeout:
            missing = [n for n, s in self._fingers.items() if not s.touched]
            self._fail(t, f'touch time-out after {self._goal.touch_timeout:g} s: '
                          f'{", ".join(missing)} never touched')

    def _enter_grasp(self, t: float) -> None:
        cfg = self.config
        parts = []
        # Eq. (22) per finger; every finger then squeezes at the largest of them, so that
        # thumb and fingers oppose with balanced forces: a finger that happened to touch
        # lightly would otherwise give way to the others and let the object roll. The
        # thumb opposes index and middle together, so it must carry about their sum:
        # at the fingers' g_d index and middle stalled at their PID limit at ~25 of 60
        # while the thumb held at 60, and such weak grasps dropped the object.
        desired = max(state.peak_force * self._goal.hardness / state.closing_speed
                      for state in self._fingers.values())
        desired = float(np.clip(desired, cfg.desired_force_min, cfg.desired_force_max))
        for name, state in self._fingers.items():
            state.desired_force = desired * self._force_ratio(name)
            state.pid = Pid(cfg.force_pid)
            parts.append(f'{name} g_d {state.desired_force:.1f}')
        self._grasp_start = t
        self._settled_since = None
        self._transition(t, Phase.GRASP, 'every finger in contact; ' + ', '.join(parts))

    def _step_force(self, t: float, dt: float) -> None:
        readings = self._contacts.fingers if self._contacts else {}
        if self._object_lost(t, readings):
            return
        if self._strategy is Strategy.BASELINE or self.phase is Phase.HOLD:
            # HOLD keeps the settled set-points: regulating on in HOLD made the pads
            # walk and roll the object out of the hand in MuJoCo
            return
        settled = True
        errors = []
        filtered = self.filtered_forces()
        for name, state in self._fingers.items():
            force = filtered[name]
            error = state.desired_force - force
            # The PID's output moves the finger on along (or back against) its closing
            # direction at contact: pressing on with the distal motor alone curls the
            # fingertip and rolls its contact off the pad.
            offset = state.pid.step(error, dt)
            k = self._flexion[name]
            target = np.clip(state.contact_flexion + offset * state.closing_direction,
                             self._lower[k], self._upper[k])
            self.set_points[k] = _move_towards(self.set_points[k], target,
                                               self._max_velocity[k] * dt)
            # Settled: in contact (a finger that lost it is not, however small its g_d)
            # and at least at g_d less the tolerance, or short of it with the PID at its
            # limit (pressing as far as allowed). Above g_d counts: the forces of thumb
            # and fingers balance only roughly.
            reading = readings.get(name)
            reached = error <= self.config.force_tolerance or state.pid.saturated_high
            settled &= reached and reading is not None and reading.in_contact
            errors.append(f'{name} {force:.1f}/{state.desired_force:.1f}'
                          + (' (at its limit)' if state.pid.saturated_high else ''))
        if self.phase is not Phase.GRASP:
            return
        if settled:
            if self._settled_since is None:
                self._settled_since = t
            if t - self._settled_since >= self.config.force_settle_time:
                self._transition(t, Phase.HOLD, f'forces at g_d - '
                                 f'{self.config.force_tolerance:g} or more for '
                                 f'{self.config.force_settle_time:g} s: ' + ', '.join(errors))
                self._end_goal(True, self._success_message())
                return
        else:
            self._settled_since = None
        if t - self._grasp_start > self.config.grasp_timeout:
            forces = ', '.join(errors)
            if self._holding_at_timeout(readings, filtered):
                self._transition(t, Phase.HOLD, f'grasp time-out after '
                                 f'{self.config.grasp_timeout:g} s with every finger in contact '
                                 f'at its least g_d or more: holding (g_sa/g_d {forces})')
                self._end_goal(True, self._success_message())
                return
            self._fail(t, f'grasp time-out: forces not settled within '
                          f'{self.config.grasp_timeout:g} s (g_sa/g_d {forces})')

    def _force_ratio(self, name: str) -> float:
        """A finger's g_d over the fingers': thumb_force_ratio for the thumb, else 1."""
        return self.config.thumb_force_ratio if name == 'thumb' else 1.0

    def _holding_at_timeout(self, readings: dict, filtered: dict) -> bool:
        """Whether every finger is in contact and presses with the least g_d it could get.

        The least g_d is desired_force_min (times thumb_force_ratio for the thumb). In
        MuJoCo a grasp whose forces swing about g_d (an object rocking between the pads)
        holds as well as a settled one; it never stays settled for force_settle_time.
        """
        for name in self._fingers:
            reading = readings.get(name)
            least = self.config.desired_force_min * self._force_ratio(name)
            if reading is None or not reading.in_contact or filtered[name] < least:
                return False
        return True

    def _object_lost(self, t: float, readings: dict) -> bool:
        """In HOLD: no finger in contact and no force above lost_force for lost_debounce."""
        if self.phase is not Phase.HOLD:
            return False
        forces = self.filtered_forces()
        if any(r.in_contact for r in readings.values()) or \
                any(f >= self.config.lost_force for f in forces.values()):
            self._lost_since = None
            return False
        if self._lost_since is None:
            self._lost_since = t
        if t - self._lost_since >= self.config.lost_debounce:
            self._fail(t, f'object lost: no finger in contact for '
                          f'{self.config.lost_debounce:g} s during {self.phase.name}')
            return True
        return False

    def _step_baseline(self, t: float, dt: float) -> None:
        readings = self._contacts.fingers if self._contacts else {}
        set_points, events = self._baseline.step(t, dt, self.set_points, readings,
                                                 self._measured)
        # A finger stopped on contact takes its measured positions, which MuJoCo's soft
        # joint limits let pass the motor ranges by a little.
        self.set_points = np.clip(set_points, self._lower, self._upper)
        for event in events:
            self._note(t, event)
        if not self._baseline.done:
            return
        missing = [n for n, stopped in self._baseline.stopped.items() if not stopped]
        if missing:
            self._fail(t, f'baseline: close_hand ended without contact of {", ".join(missing)}')
            return
        for name in self._fingers:
            self._fingers[name].touched = True
            self._fingers[name].contact_flexion = self.set_points[self._flexion[name]].copy()
        self._grasp_start = t
        self._transition(t, Phase.HOLD, 'baseline: every finger stopped on contact; '
                         'holding positions')
        self._end_goal(True, self._success_message())

    def _step_open(self, t: float, dt: float) -> None:
        step = self.config.open_speed * dt
        if self._open_stage == 'release':
            target = self.set_points.copy()
            for name, state in self._fingers.items():
                if state.touched and state.contact_flexion is not None:
                    target[self._flexion[name]] = state.contact_flexion
            self.set_points = _move_towards(self.set_points, target, step)
            if np.allclose(self.set_points, target, atol=1e-9):
                self._open_stage = 'return'
                self._note(t, 'forces removed (flexion motors at their contact positions)')
            return
        target = self._open_posture
        self.set_points = _move_towards(self.set_points, target, step)
        if not np.allclose(self.set_points, target, atol=1e-9):
            return
        if self._open_reached_at is None:
            self._open_reached_at = t
        measured_ok = self._measured is not None and \
            np.all(np.abs(self._measured - target) <= self.config.open_tolerance)
        if measured_ok:
            self._finish_open(t, 'open posture reached')
        elif t - self._open_reached_at >= self.config.open_timeout:
            error = float(np.max(np.abs(self._measured - target))) \
                if self._measured is not None else math.nan
            self._finish_open(t, f'open posture commanded; measured error {error:.3f} rad after '
                                 f'{self.config.open_timeout:g} s')

    def _finish_open(self, t: float, cause: str) -> None:
        self.is_open = True
        self._fingers = {}
        self._transition(t, Phase.IDLE, cause)

    def _compute_open_posture(self) -> np.ndarray:
        if self.config.open_posture is not None:
            return np.asarray(self.config.open_posture, dtype=float)
        posture = self._lower.copy()
        for finger in self.hand.fingers.values():
            if finger.theta0_motor:
                k = self.hand.motor_index(finger.theta0_motor)
                posture[k] = self.set_points[k]
        return posture

    def _success_message(self) -> str:
        touch = self._grasp_start - self._goal_start
        grasp = self._last_time - self._grasp_start
        return (f'{self.phase.name} reached: touch_s={touch:.3f} grasp_s={grasp:.3f} '
                f'(sim time)')

    def _fail(self, t: float, reason: str) -> None:
        failed_in = self.phase
        self._transition(t, Phase.STOPPED, reason)
        if self._goal is not None:
            self._end_goal(False, reason, failed_in)

    def _end_goal(self, success: bool, message: str, final_phase: Phase | None = None) -> None:
        start = self._goal_start
        end = self._last_time if self._last_time is not None else start
        grasp_start = self._grasp_start if math.isfinite(self._grasp_start) else end
        self._outcome = Outcome(success=success, message=message,
                                final_phase=final_phase or self.phase,
                                forces=self.forces(), touch_time=grasp_start - start,
                                grasp_time=end - grasp_start)
        self._goal = None

    def _transition(self, t: float, target: Phase, cause: str) -> None:
        transition = Transition(t, self.phase, target, cause)
        self.phase = target
        self.transitions.append(transition)
        self.status = f'{target.name}: {cause}'
        if self.on_transition:
            self.on_transition(transition)

    def _note(self, t: float, event: str) -> None:
        """An event within a phase (a finger touching, a waypoint ending): logged, no change."""
        self._transition(t, self.phase, event)


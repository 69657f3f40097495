"""grasp_controller: the ExecuteGrasp action server and ~/open around GraspStateMachine.

Reads /hand/contacts and /hand/motor_states, publishes /hand/position_commands at
publish_rate_hz of the node clock (sim time in demos and tests) from the first
motor state on, whatever the phase, so that a lock-stepped simulator keeps
advancing. In TOUCH and GRASP a period's command waits (at most sync_wait wall s)
for the contact state of the same period, so that a lock-stepped simulator cannot
run ahead of a lagging evaluator; HOLD keeps its set-points and judges a loss over
lost_debounce, so its commands do not wait. Every phase change and event
is logged and published, latched, on ~/status as "<PHASE>: <cause>"; that is
where a failure without an active goal (object lost or stale sensors during
HOLD) is reported, and the next ~/open answer repeats it. A wall-clock guard
aborts an active goal when no /hand/contacts arrives, or the node clock stops,
for stale_wall_timeout s.
"""

import math
import time
import traceback

from icub_grasp_interfaces.action import ExecuteGrasp
from icub_grasp_interfaces.msg import ContactState
from icub_hand_description import load_hand
from icub_node_runner import run_node
from icub_node_runner.readers import reader_node, TopicReader
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from icub_grasp_controller.baseline import BaselineConfig, CONTACT_MODELS, \
    default_baseline_config
from icub_grasp_controller.pid import PidGains
from icub_grasp_controller.state_machine import ContactReading, ControllerConfig, \
    FingerReading, GraspStateMachine, Phase, validate_goal

# Period (wall s) of the execute loop's feedback and of the wall-clock guard.
_WALL_PERIOD = 0.05
# Phases that act on /hand/contacts (guarded against a stale stream), and those of
# them whose commands wait for the period's contact state (see _on_tick).
_SENSING_PHASES = (Phase.TOUCH, Phase.GRASP, Phase.HOLD)
_SYNCED_PHASES = (Phase.TOUCH, Phase.GRASP)

_SCALARS = {
    # name: (default, description); every value must be finite and > 0 unless listed below
    'publish_rate_hz': (50.0, 'rate of /hand/position_commands, Hz of the node clock'),
    'default_hardness': (2.0, 'k_h of eq. (22) when the goal gives 0, rad/s'),
    'default_touch_timeout': (5.0, 'touch time-out when the goal gives 0, s'),
    'contact_settle_time': (0.1, 'window after a contact over which max g_sa is taken, s'),
    'min_closing_speed': (0.1, 'floor of |omega_t| in eq. (22), rad/s'),
    'desired_force_min': (35.0, 'lower clamp of g_d, 8-bit tactile units (>= 0)'),
    'desired_force_max': (60.0, 'upper clamp of g_d, 8-bit tactile units'),
    'thumb_force_ratio': (2.0, "the thumb's g_d over the fingers' (it opposes index and "
                          'middle together)'),
    'force_window': (0.2, 'window of the force feedback max(g_sa), s'),
    'force_tolerance': (10.0, 'shortfall g_d - g_sa that counts as settled, 8-bit tactile units'),
    'force_settle_time': (0.2, 'time every finger must stay settled for HOLD, s'),
    'grasp_timeout': (3.0, 'longest GRASP phase, s; then HOLD if every finger is in contact '
                      'at desired_force_min (thumb: times thumb_force_ratio) or more, else '
                      'fail'),
    'lost_debounce': (0.3, 'time with no finger in contact that means object lost, s'),
    'lost_force': (5.0, 'force feedback that still counts as holding, 8-bit tactile units'),
    'contacts_timeout': (0.18, 'longest gap between /hand/contacts messages, s of node clock'),
    'stale_wall_timeout': (1.0, 'longest gap of /hand/contacts or the node clock, wall s'),
    'sync_wait': (0.1, 'longest wait for the period contact state before commanding, wall s'),
    'approach_speed': (1.7, 'speed to the trajectory first point, rad/s'),
    'open_speed': (1.0, 'speed of release and return to the open posture, rad/s'),
    'open_tolerance': (0.05, 'measured error from the open posture that counts as open, rad'),
    'open_timeout': (2.0, 'time after the open set-points are reached: open regardless, s'),
    'open_service_timeout': (10.0, 'longest wait of ~/open for the hand to open, wall s'),
    'force_pid.kp': (0.0, 'force PID proportional gain, rad per 8-bit unit (>= 0)'),
    'force_pid.ki': (0.015, 'force PID integral gain, rad per 8-bit unit per s (>= 0)'),
    'force_pid.kd': (0.0, 'force PID derivative gain, rad s per 8-bit unit (>= 0)'),
    'force_pid.output_min': (-0.3, 'lowest offset along the closing direction from contact, rad'),
    'force_pid.output_max': (0.3, 'highest offset along the closing direction from contact, rad'),
    'baseline.waypoint_timeout': (2.0, 'close_hand time-out per waypoint, s'),
    'baseline.reached_tolerance': (0.05, 'close_hand waypoint reached within, rad'),
}
_MAY_BE_ZERO_OR_NEGATIVE = {'desired_force_min', 'force_pid.kp', 'force_pid.ki', 'force_pid.kd',
                            'force_pid.output_min', 'force_pid.output_max'}


def _config_from(hand, values: dict) -> ControllerConfig:
    """ControllerConfig from flat parameter values; ValueError naming the bad one."""
    for name in _SCALARS:
        value = values[name]
        if not math.isfinite(value):
            raise ValueError(f'{name} must be finite, got {value}')
        if name not in _MAY_BE_ZERO_OR_NEGATIVE and value <= 0.0:
            raise ValueError(f'{name} must be > 0, got {value}')
    waypoints = []
    for motor in hand.motor_names:
        waypoints.append(list(values[f'baseline.waypoints.{motor}']))
    if len({len(w) for w in waypoints}) != 1:
        raise ValueError('baseline.waypoints.<motor> must all have the same length')
    baseline = BaselineConfig(
        waypoints=np.array(waypoints, dtype=float).T,
        velocities=np.array([values[f'baseline.velocities.{m}'] for m in hand.motor_names]),
        thresholds={f: values[f'baseline.thresholds.{f}'] for f in hand.finger_names},
        contact_model=values['baseline.contact_model'],
        waypoint_timeout=values['baseline.waypoint_timeout'],
        reached_tolerance=values['baseline.reached_tolerance'])
    posture = list(values['open_posture'])
    config = ControllerConfig(
        baseline=baseline,
        force_pid=PidGains(*(values[f'force_pid.{k}']
                             for k in ('kp', 'ki', 'kd', 'output_min', 'output_max'))),
        open_posture=tuple(posture) if posture else None,
        **{name: values[name] for name in _SCALARS
           if '.' not in name and name in ControllerConfig.__dataclass_fields__})
    config.validate(hand)
    return config


class _NextWakeUp:
    """Awaitable that suspends an executor coroutine until the executor's next wake-up.

    The node's streams (/clock, motor states, contacts) and the wall-clock guard wake
    the executor at least every 50 ms, so a coroutine that polls with it neither
    blocks the single executor thread nor spins the CPU.
    """

    def __await__(self):
        yield


class GraspControllerNode(Node):
    """ExecuteGrasp server, ~/open, and the 50 Hz command loop of the state machine.

    One single-threaded executor (run_node's) runs every callback: the goal and ~/open
    wait in coroutines (rclpy's MultiThreadedExecutor costs a core's worth of CPU here).
    """

    def __init__(self):
        super().__init__('grasp_controller')
        self._hand = load_hand()
        self._declare_parameters()
        self._config = _config_from(self._hand, self._parameter_values())
        self._machine = GraspStateMachine(self._hand, self._config,
                                          on_transition=self._on_transition)
        self._contacts = None
        self._measured = None
        self._contacts_wall = None
        self._tick_wall = time.monotonic()
        self._goal_wall = -math.inf
        self._running_goal = None           # the goal handle whose grasp runs now
        self._contacts_stamp = -math.inf
        self._deferred_since = None
        self._motor_index_cache = {}
        self._command_publisher = self.create_publisher(
            Float64MultiArray, '/hand/position_commands', 10)
        self._status_publisher = self.create_publisher(
            String, '~/status', QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_subscription(ContactState, '/hand/contacts', self._on_contacts,
                                 qos_profile_sensor_data)
        # The motor states are read on demand, the newest at each control step (hand_sim
        # publishes them before the tactile sample the contact state comes from): taken
        # by the executor they woke it once more every control period.
        self._reader_node = reader_node(self.get_name())
        self._motor_reader = TopicReader(self._reader_node, JointState, '/hand/motor_states')
        self._action_server = ActionServer(
            self, ExecuteGrasp, 'execute_grasp', self._execute_callback,
            goal_callback=self._goal_callback, cancel_callback=self._cancel_callback)
        # Its own group: while ~/open waits, the default group (streams, timers) keeps running.
        self.create_service(Trigger, '~/open', self._open_callback,
                            callback_group=MutuallyExclusiveCallbackGroup())
        self.create_timer(1.0 / self.get_parameter('publish_rate_hz').value, self._on_tick)
        self.create_timer(_WALL_PERIOD, self._on_wall_guard,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._publish_status(self._machine.status)
        self.get_logger().info('grasp_controller ready')

    def _declare_parameters(self) -> None:
        for name, (default, description) in _SCALARS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=description))
        defaults = default_baseline_config(self._hand)
        self.declare_parameter('open_posture', Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            description='open posture (rad) per motor in hand.motor_names order; empty: '
                        'lower limits, theta0 motors (thumb opposition) kept'))
        self.declare_parameter('baseline.contact_model', defaults.contact_model,
                               ParameterDescriptor(description='close_hand contact model: '
                                                   + ' or '.join(CONTACT_MODELS)))
        for k, motor in enumerate(self._hand.motor_names):
            self.declare_parameter(
                f'baseline.waypoints.{motor}', defaults.waypoints[:, k].tolist(),
                ParameterDescriptor(description=f'close_hand waypoints of {motor}, rad'))
            self.declare_parameter(
                f'baseline.velocities.{motor}', float(defaults.velocities[k]),
                ParameterDescriptor(description=f'close_hand velocity of {motor}, rad/s'))
        for finger in self._hand.finger_names:
            self.declare_parameter(
                f'baseline.thresholds.{finger}', defaults.thresholds[finger],
                ParameterDescriptor(description=f'close_hand contact threshold of {finger}: '
                                    'g_sp rad (springy) or g_sa 8-bit (tactile)'))

    def _parameter_values(self, overrides=()) -> dict:
        values = {name: param.value for name, param in self._parameters.items()}
        values.update({p.name: p.value for p in overrides})
        if values.get('open_posture') is None:
            values['open_posture'] = []
        return values

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        try:
            config = _config_from(self._hand, self._parameter_values(parameters))
        except (ValueError, TypeError, KeyError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        if any(p.name == 'publish_rate_hz' for p in parameters):
            return SetParametersResult(successful=False,
                                       reason='publish_rate_hz is read at start-up only')
        self._config = config
        self._machine.config = config
        return SetParametersResult(successful=True)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_contacts(self, msg: ContactState) -> None:
        fingers = {}
        for contact in msg.fingers:
            if contact.finger not in self._hand.fingers:
                self.get_logger().warn(f'/hand/contacts: unknown finger {contact.finger!r} '
                                       'ignored', throttle_duration_sec=5.0)
                continue
            if not math.isfinite(contact.tactile_force) or \
                    not math.isfinite(contact.hall_deviation):
                self.get_logger().warn(f'/hand/contacts: non-finite value for {contact.finger}; '
                                       'message ignored', throttle_duration_sec=5.0)
                return
            fingers[contact.finger] = FingerReading(
                in_contact=contact.in_contact, tactile_force=contact.tactile_force,
                hall_deviation=contact.hall_deviation, source=contact.source)
        self._contacts = ContactReading(received=self._now(), stale=msg.stale, fingers=fingers)
        self._contacts_stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self._contacts_wall = time.monotonic()
        if self._deferred_since is not None and self._contacts_fresh():
            self._control_step()

    def _use_motor_states(self, msg: JointState) -> None:
        names = tuple(msg.name)
        indices = self._motor_index_cache.get(names)
        if indices is None:
            missing = set(self._hand.motor_names) - set(names)
            if missing:
                self.get_logger().warn(f'/hand/motor_states: missing motors {sorted(missing)}; '
                                       'ignored', throttle_duration_sec=5.0)
                return
            indices = [names.index(m) for m in self._hand.motor_names]
            self._motor_index_cache[names] = indices
        if len(msg.position) != len(names):
            self.get_logger().warn(f'/hand/motor_states: {len(msg.position)} positions for '
                                   f'{len(names)} names; ignored', throttle_duration_sec=5.0)
            return
        positions = np.asarray(msg.position, dtype=float)[indices]
        if not np.all(np.isfinite(positions)):
            self.get_logger().warn('/hand/motor_states: non-finite position; ignored',
                                   throttle_duration_sec=5.0)
            return
        self._measured = positions

    def _on_tick(self) -> None:
        self._tick_wall = time.monotonic()
        if self._machine.phase in _SYNCED_PHASES and not self._contacts_fresh():
            # Wait for this period's contact state: the command releases a lock-stepped
            # simulator, so the loop sim -> evaluator -> controller stays in step.
            if self._deferred_since is None:
                self._deferred_since = self._tick_wall
            return
        self._control_step()

    def _contacts_fresh(self) -> bool:
        # This period's sample, not the previous one: acting on contacts one period old
        # lets a finger press on 20 ms past its touch, which tipped the object.
        period = 1.0 / self.get_parameter('publish_rate_hz').value
        return self._contacts_stamp >= self._now() - 0.5 * period

    def _control_step(self) -> None:
        self._deferred_since = None
        if (motors := self._motor_reader.take_newest()) is not None:
            self._use_motor_states(motors)
        set_points = self._machine.step(self._now(), self._contacts, self._measured)
        if set_points is not None:
            self._command_publisher.publish(Float64MultiArray(data=set_points.tolist()))

    def _on_wall_guard(self) -> None:
        now = time.monotonic()
        if self._deferred_since is not None and \
                now - self._deferred_since > self.get_parameter('sync_wait').value:
            self._control_step()
        if self._machine.phase not in _SENSING_PHASES:
            return
        timeout = self.get_parameter('stale_wall_timeout').value
        # Both measured from the goal's start at the earliest: a pause while idle (the
        # client planning, say) is no fault of the grasp that follows it.
        if now - max(self._tick_wall, self._goal_wall) > timeout:
            reason = f'node clock stopped for {now - self._tick_wall:.2f} s of wall time'
        elif now - max(self._contacts_wall or -math.inf, self._goal_wall) > timeout:
            reason = f'sensor stream stale: no /hand/contacts for {timeout:g} s of wall time'
        else:
            return
        self._machine.abort(self._now(), reason)

    def _validate(self, goal_request):
        traj = goal_request.trajectory
        return validate_goal(
            self._hand, self._config, goal_request.strategy, list(traj.joint_names),
            [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in traj.points],
            [list(p.positions) for p in traj.points], goal_request.hardness,
            goal_request.touch_timeout)

    def _goal_callback(self, goal_request) -> GoalResponse:
        """Accept every goal: the execute callback ends a bad one with its reason."""
        return GoalResponse.ACCEPT

    def _refuse(self, goal_handle, result, reason: str):
        """End a goal that cannot start ABORTED, with the reason in its result."""
        self.get_logger().warn(f'goal refused: {reason}')
        self._publish_status(f'{self._machine.phase.name}: goal refused: {reason}')
        result.message = reason
        result.final_phase = self._machine.phase.feedback_phase
        goal_handle.abort()
        return result

    def _cancel_callback(self, goal_handle) -> CancelResponse:
        return CancelResponse.ACCEPT

    async def _execute_callback(self, goal_handle):
        """Run one goal; whatever goes wrong ends it with a result that says why."""
        result = ExecuteGrasp.Result(finger_names=list(self._hand.finger_names))
        try:
            return await self._run_goal(goal_handle, result)
        except Exception as error:
            self.get_logger().error(f'ExecuteGrasp goal failed: {error!r}\n'
                                    + traceback.format_exc().rstrip())
            if self._running_goal is goal_handle:     # stop the fingers of this goal
                self._machine.abort(self._now(), f'internal error: {error!r}')
                self._machine.take_outcome()
            if goal_handle.is_active:
                goal_handle.abort()
            result.message = f'internal error: {type(error).__name__}: {error}'
            return result
        finally:
            if self._running_goal is goal_handle:
                self._running_goal = None

    async def _run_goal(self, goal_handle, result):
        try:
            goal = self._validate(goal_handle.request)
        except ValueError as error:
            return self._refuse(goal_handle, result, f'invalid goal: {error}')
        accepted, reason = self._machine.can_accept()
        if not accepted:
            return self._refuse(goal_handle, result, f'busy: {reason}')
        self._goal_wall = time.monotonic()
        try:
            self._machine.start(self._now(), goal)
        except ValueError as error:
            return self._refuse(goal_handle, result, f'not started: {error}')
        self._running_goal = goal_handle
        last_feedback = -math.inf
        while True:
            outcome = self._machine.take_outcome()
            if outcome is None and goal_handle.is_cancel_requested:
                self._machine.cancel(self._now())
                result.message = 'cancelled; fingers stopped'
                result.final_phase = self._machine.phase.feedback_phase
                result.forces = list(self._machine.forces())
                goal_handle.canceled()
                return result
            if outcome is None and not rclpy.ok():
                self._machine.abort(self._now(), 'node shutting down')
                result.message = 'node shutting down'
                goal_handle.abort()
                return result
            if time.monotonic() - last_feedback >= _WALL_PERIOD or outcome is not None:
                last_feedback = time.monotonic()
                goal_handle.publish_feedback(ExecuteGrasp.Feedback(
                    phase=self._machine.phase.feedback_phase,
                    finger_names=list(self._hand.finger_names),
                    in_contact=list(self._machine.in_contact()),
                    forces=list(self._machine.forces())))
            if outcome is not None:
                result.success = outcome.success
                result.message = outcome.message
                result.final_phase = outcome.final_phase.feedback_phase
                result.forces = list(outcome.forces)
                if outcome.success:
                    goal_handle.succeed()
                else:
                    goal_handle.abort()
                return result
            await _NextWakeUp()

    async def _open_callback(self, request, response):
        previous = self._machine.status
        answer = self._machine.request_open(self._now())
        if answer != 'opening' and answer != 'already opening':
            response.success = answer == 'already open'
            response.message = answer
            return response
        timeout = self.get_parameter('open_service_timeout').value
        deadline = time.monotonic() + timeout
        while not self._machine.is_open:
            if time.monotonic() > deadline or not rclpy.ok():
                response.success = False
                response.message = f'still opening after {timeout:g} s (wall)'
                return response
            await _NextWakeUp()
        response.success = True
        response.message = f'{self._machine.status}; before: {previous}'
        return response

    def destroy_node(self) -> None:
        """Destroy the readers' node, then this one."""
        self._reader_node.destroy_node()
        super().destroy_node()

    def _on_transition(self, transition) -> None:
        if transition.source is transition.target:
            text = f'[{transition.time:.3f} s] {transition.target.name}: {transition.cause}'
        else:
            text = (f'[{transition.time:.3f} s] {transition.source.name} -> '
                    f'{transition.target.name}: {transition.cause}')
        if transition.target is Phase.STOPPED:
            self.get_logger().warn(text)
        else:
            self.get_logger().info(text)
        self._publish_status(f'{transition.target.name}: {transition.cause}')

    def _publish_status(self, text: str) -> None:
        self._status_publisher.publish(String(data=text))


def main(args=None):
    """Run grasp_controller until SIGINT or SIGTERM (exit code 0)."""
    run_node(GraspControllerNode, args)

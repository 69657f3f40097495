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
from icub_node_runner.parameters import declare, on_change
from icub_node_runner.readers import reader_node, TopicReader
import numpy as np
import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from icub_grasp_controller.parameters import GraspControllerParameters
from icub_grasp_controller.state_machine import ContactReading, FingerReading, \
    GraspStateMachine, Phase, validate_goal

# Period (wall s) of the execute loop's feedback and of the wall-clock guard.
_WALL_PERIOD = 0.05
# Phases that act on /hand/contacts (guarded against a stale stream), and those of
# them whose commands wait for the period's contact state (see _on_tick).
_SENSING_PHASES = (Phase.TOUCH, Phase.GRASP, Phase.HOLD)
_SYNCED_PHASES = (Phase.TOUCH, Phase.GRASP)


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
        self._params = declare(self, GraspControllerParameters)
        self._config = self._params.controller_config(self._hand)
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
        on_change(self, GraspControllerParameters, lambda: self._params,
                  self._apply_parameters)
        self._publish_status(self._machine.status)
        self.get_logger().info('grasp_controller ready')

    def _apply_parameters(self, parameters: GraspControllerParameters) -> None:
        """Use validated new values from the next control step on."""
        config = parameters.controller_config(self._hand)
        self._params = parameters
        self._config = config
        self._machine.config = config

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

"""The PlanGrasp action server (/plan_grasp): goal -> conversions -> core -> result.

Every goal is accepted and a goal that cannot be planned ends ABORTED with the reason
in its result (as nav2's servers do), because a client of a rejected goal learns
nothing but the rejection. Busy policy: one plan at a time; a goal that arrives while
another is planning ends at once with BUSY, so a client never waits on a hidden queue.
The GA runs in the execute callback of a ReentrantCallbackGroup under a
MultiThreadedExecutor, so feedback, cancel and new goal requests are served while it
runs; cancel and the time budget are checked between the chunks of every simulation.
"""

from collections import OrderedDict
import dataclasses
import threading
import time
import traceback

from icub_grasp_interfaces.action import PlanGrasp
from icub_hand_description import load_hand
from icub_node_runner import fail_node, FatalNodeError, run_node
from icub_node_runner.parameters import declare, on_change
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.time import Time
from visualization_msgs.msg import MarkerArray

from icub_grasp_planner import conversions
from icub_grasp_planner.goal_planning import plan_goal
from icub_grasp_planner.optimiser import PlannerConfig, PlanStatus
from icub_grasp_planner.parameters import PlannerParameters
from icub_grasp_planner.template import template_points

CACHE_SIZE = 64       # successful plans kept for identical goals


class PlannerNode(Node):
    """Plans touch-phase trajectories on /plan_grasp and draws them on ~/markers."""

    def __init__(self):
        super().__init__('planner')
        self.hand = load_hand()
        self._params = declare(self, PlannerParameters)
        on_change(self, PlannerParameters, lambda: self._params, self._apply_parameters)
        self._busy = threading.Lock()
        self._stopping = threading.Event()   # ends a running plan when the node stops
        self._cache = OrderedDict()          # successful plans, least recently used first
        # Latched: RViz (or a test) that subscribes later still gets the last plan.
        self._markers = self.create_publisher(
            MarkerArray, '~/markers',
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._server = ActionServer(
            self, PlanGrasp, '/plan_grasp', execute_callback=self.execute_callback,
            goal_callback=self.goal_callback, cancel_callback=self.cancel_callback,
            callback_group=ReentrantCallbackGroup())
        self.get_logger().info('planner ready on /plan_grasp')

    def _apply_parameters(self, parameters: PlannerParameters) -> None:
        self._params = parameters

    def config(self, goal) -> PlannerConfig:
        """The planner configuration for one goal (its seed and budget override ours)."""
        return self._params.planner_config(
            seed=goal.random_seed if goal.random_seed >= 0 else None,
            time_budget=goal.time_budget)

    def limits(self) -> conversions.GoalLimits:
        """What one goal may ask for, from the node's parameters."""
        params = self._params
        return conversions.GoalLimits(
            max_samples=params.max_samples, max_object_points=params.max_object_points,
            max_time_budget=params.max_time_budget,
            grasp_point_tolerance=params.grasp_point_tolerance,
            default_resolution=params.sampling_resolution, margin_scale=params.margin_scale,
            margin_resolution=params.margin_resolution)

    def goal_callback(self, goal):
        """Accept every goal: the execute callback ends a bad one with its reason."""
        return GoalResponse.ACCEPT

    def cancel_callback(self, goal_handle):
        """Accept every cancel request; the GA stops within one chunk of samples."""
        return CancelResponse.ACCEPT

    def execute_callback(self, goal_handle):
        """Plan one goal in this worker thread, with feedback every generation.

        Whatever goes wrong ends the goal with a result that says why; the node goes on.
        """
        started = time.monotonic()
        if not self._busy.acquire(blocking=False):
            return self._refuse(goal_handle, PlanGrasp.Result.BUSY,
                                'planner busy with another goal (one plan at a time); '
                                'retry later')
        try:
            reason = conversions.validate_goal(goal_handle.request, self.hand.finger_names,
                                               self.limits())
            if reason:
                return self._refuse(goal_handle, PlanGrasp.Result.INVALID_GOAL, reason)
            return self._execute(goal_handle, started)
        except FatalNodeError as error:
            # rclpy's action server would swallow it: end the node by the runner's path.
            fail_node(self, str(error))
            return self._refuse(goal_handle, PlanGrasp.Result.INTERNAL_ERROR,
                                f'planner unusable: {error}')
        except Exception as error:
            self.get_logger().error(f'PlanGrasp goal failed: {error!r}\n'
                                    + traceback.format_exc().rstrip())
            return self._refuse(goal_handle, PlanGrasp.Result.INTERNAL_ERROR,
                                f'internal error: {type(error).__name__}: {error}')
        finally:
            self._busy.release()

    def _refuse(self, goal_handle, error_code: int, reason: str) -> PlanGrasp.Result:
        """End the goal ABORTED with error_code and reason (logged)."""
        self.get_logger().warning(f'PlanGrasp goal refused: {reason}')
        if goal_handle.is_active:
            goal_handle.abort()
        return PlanGrasp.Result(error_code=error_code, error_msg=reason)

    def _execute(self, goal_handle, started: float):
        goal = goal_handle.request
        config = self.config(goal)
        e_r = conversions.goal_piope(goal)
        resolution = goal.sampling_resolution or self._params.sampling_resolution
        # A successful plan does not depend on the budget (a spent one ends in TIMEOUT).
        key = conversions.cache_key(goal, resolution,
                                    repr(dataclasses.replace(config, time_budget=0.0)))
        if key in self._cache:
            self._cache.move_to_end(key)
            goal_handle.succeed()
            return conversions.result_message(self._cache[key], e_r, from_cache=True)

        def on_progress(progress):
            goal_handle.publish_feedback(PlanGrasp.Feedback(
                generation=progress.generation, evaluations=progress.evaluations,
                best_cost=progress.best_cost, best_coverage=progress.best_coverage))

        planned = plan_goal(self.hand, goal, config, resolution, started,
                            should_stop=lambda: (goal_handle.is_cancel_requested
                                                 or self._stopping.is_set()),
                            on_progress=on_progress)
        if planned.result is None:
            return self._refuse(goal_handle, PlanGrasp.Result.INFEASIBLE, planned.refusal)
        result = planned.result
        if result.trajectory is not None:
            self._publish_markers(planned)
        message = conversions.result_message(result, e_r)
        self.get_logger().info(
            f'plan {goal.object_id or "object"}: {result.status.value}, coverage '
            f'{result.coverage:.2f}, error {1000 * result.mean_error:.1f} mm, '
            f'{result.planning_time:.2f} s')
        if result.status is PlanStatus.CANCELED:
            goal_handle.canceled()
        elif result.status is PlanStatus.SUCCESS:
            self._cache[key] = result
            if len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return message

    def destroy_node(self) -> None:
        """End a running plan (within one chunk of samples), then destroy the node."""
        self._stopping.set()
        super().destroy_node()

    def _publish_markers(self, planned) -> None:
        phi = planned.config.touch.phi
        result = planned.result
        paths = [template_points(chain, result.theta0[f], result.alpha[f], result.beta[f], phi)
                 for f, chain in enumerate(planned.simulator.chains)]
        # Stamped 0: RViz draws them with the latest transform, on sim time or not.
        self._markers.publish(conversions.markers(
            Time().to_msg(), planned.model, planned.position, planned.rotation,
            planned.required_piope, planned.grasp_points, result, paths))


def main(args=None):
    """Run the planner node."""
    run_node(PlannerNode, args, make_executor=lambda: MultiThreadedExecutor(num_threads=4))

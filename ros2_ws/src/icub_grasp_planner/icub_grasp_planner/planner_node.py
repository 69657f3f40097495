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
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.time import Time
from visualization_msgs.msg import MarkerArray

from icub_grasp_planner import conversions
from icub_grasp_planner.optimiser import plan, PlannerConfig, PlanStatus
from icub_grasp_planner.piope import sample_offsets
from icub_grasp_planner.reach import reach_shortfall
from icub_grasp_planner.template import template_points
from icub_grasp_planner.touch_sim import quaternion_matrix, TouchConfig, TouchSimulator

CACHE_SIZE = 64       # successful plans kept for identical goals

PARAMETERS = {
    'population_size': (8, 'GA individuals per generation'),
    'max_generations': (60, 'GA generations at most'),
    'initial_candidates': (512, 'random candidates screened for the first population'),
    'mutation_eta': (5.0, 'polynomial mutation distribution index, dimensionless'),
    'stall_generations': (4, 'feasible generations without improvement before stopping'),
    'stall_tolerance': (0.02, 'relative cost decrease that counts as improvement'),
    'seed': (1, 'GA seed used when the goal gives a negative one'),
    'theta0_thumb_bounds': ([np.radians(70.0), np.radians(90.0)],
                            'thumb opposition bounds, rad'),
    'theta0_index_bounds': ([0.0, np.radians(15.0)], 'index abduction bounds, rad'),
    'alpha_bounds': ([0.045, 0.0648], 'spiral scale bounds (joint 1 to tip), m'),
    'beta_bounds': ([np.pi / 2, np.radians(120.0)], 'spiral angle bounds, rad'),
    'sampling_resolution': (0.008, 'default PIOPE grid spacing, m'),
    'time_budget': (10.0, 'default wall-clock budget of a plan, s'),
    'normal_angle_limit': (np.radians(60.0), 'largest pad-to-surface normal angle, rad'),
    'antipodal_friction': (0.0, 'friction coefficient of the optional thumb-fingers '
                                'antipodal check, dimensionless; 0 = off (paper)'),
    'template_steps': (20, 'phi samples of the touch-phase simulation'),
    'phi_end': (np.radians(150.0), 'end of the template range, rad'),
    'trajectory_points': (40, 'points of the output trajectory'),
    'velocity_scale': (0.5, 'share of each motor max velocity used, 0-1'),
    'max_acceleration': (5.0, 'acceleration of the fastest motor, rad/s^2'),
    'margin_scale': (0.0, 'margin box around the required PIOPE (x, y), as a multiple of it; '
                          "<= 1 = no margin term (the paper's objective)"),
    'margin_resolution': (0.003, 'spacing of the margin samples, m'),
    'margin_weight': (3.0, 'cost factor per share of margin samples not grasped, '
                           "dimensionless; 0 = the paper's objective"),
    'max_samples': (5000, 'most PIOPE samples (margin samples included) one goal may ask '
                           'for; a goal over it is INVALID_GOAL'),
    'max_object_points': (100000, 'most object_cloud points, or mesh vertices or triangles, '
                                  'of one goal'),
    'max_time_budget': (120.0, 'largest time_budget a goal may ask for, s'),
    'grasp_point_tolerance': (0.01, "largest distance of a grasp point to the object's "
                                    'surface, m'),
}
_LIMITS = ('max_samples', 'max_object_points', 'max_time_budget', 'grasp_point_tolerance')


def check_parameter(name, value) -> str | None:
    """Why a parameter value is unusable, or None."""
    if name.endswith('_bounds'):
        if len(value) != 2 or not value[0] < value[1] or not np.all(np.isfinite(value)):
            return f'{name} must be [low, high] with low < high'
    elif name in ('population_size', 'max_generations', 'template_steps',
                  'trajectory_points') and value < 2:
        return f'{name} must be at least 2'
    elif name in ('max_samples', 'max_object_points', 'max_time_budget') and not value > 0:
        return f'{name} must be positive'
    elif name in PARAMETERS and not isinstance(value, (list, tuple)) and not value >= 0:
        return f'{name} must be non-negative'
    if name == 'velocity_scale' and not 0.0 < value <= 1.0:
        return 'velocity_scale must be in (0, 1]'
    if name == 'margin_resolution' and not value > 0.0:
        return 'margin_resolution must be positive'
    return None


def planner_config(values: dict, seed: int | None = None, time_budget: float = 0.0
                   ) -> PlannerConfig:
    """The PlannerConfig of the node's parameter values, one for every name of PARAMETERS.

    seed None and time_budget 0 take the values' own.
    """
    touch = TouchConfig(phi_end=values['phi_end'], steps=values['template_steps'],
                        normal_angle_limit=values['normal_angle_limit'],
                        antipodal_friction=values['antipodal_friction'])
    return PlannerConfig(
        population_size=values['population_size'],
        initial_candidates=values['initial_candidates'],
        mutation_eta=values['mutation_eta'],
        max_generations=values['max_generations'],
        stall_generations=values['stall_generations'],
        stall_tolerance=values['stall_tolerance'],
        seed=values['seed'] if seed is None else seed,
        theta0_bounds={'thumb': tuple(values['theta0_thumb_bounds']),
                       'index': tuple(values['theta0_index_bounds'])},
        alpha_bounds=tuple(values['alpha_bounds']),
        beta_bounds=tuple(values['beta_bounds']),
        time_budget=time_budget or values['time_budget'],
        touch=touch, trajectory_points=values['trajectory_points'],
        velocity_scale=values['velocity_scale'],
        max_acceleration=values['max_acceleration'],
        margin_scale=values['margin_scale'],
        margin_resolution=values['margin_resolution'],
        margin_weight=values['margin_weight'])


class PlannerNode(Node):
    """Plans touch-phase trajectories on /plan_grasp and draws them on ~/markers."""

    def __init__(self):
        super().__init__('planner')
        self.hand = load_hand()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for name, (default, description) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=description))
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

    def _on_set_parameters(self, parameters):
        for parameter in parameters:
            reason = check_parameter(parameter.name, parameter.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _value(self, name):
        return self.get_parameter(name).value

    def config(self, goal) -> PlannerConfig:
        """The planner configuration for one goal (its seed and budget override ours)."""
        values = {name: self._value(name) for name in PARAMETERS}
        return planner_config(values, seed=goal.random_seed if goal.random_seed >= 0 else None,
                              time_budget=goal.time_budget)

    def limits(self) -> conversions.GoalLimits:
        """What one goal may ask for, from the node's parameters."""
        return conversions.GoalLimits(
            **{name: self._value(name) for name in _LIMITS},
            default_resolution=self._value('sampling_resolution'),
            margin_scale=self._value('margin_scale'),
            margin_resolution=self._value('margin_resolution'))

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
        resolution = goal.sampling_resolution or self._value('sampling_resolution')
        # A successful plan does not depend on the budget (a spent one ends in TIMEOUT).
        key = conversions.cache_key(goal, resolution,
                                    repr(dataclasses.replace(config, time_budget=0.0)))
        if key in self._cache:
            self._cache.move_to_end(key)
            goal_handle.succeed()
            return conversions.result_message(self._cache[key], e_r, from_cache=True)
        model = conversions.object_model(goal)
        position, quaternion = conversions.pose_of(goal)
        rotation = quaternion_matrix(quaternion)
        simulator = TouchSimulator(self.hand, model, position, rotation, config.touch)
        shortfall = reach_shortfall(simulator.chains, model, position, rotation, e_r)
        if shortfall is not None:
            return self._refuse(goal_handle, PlanGrasp.Result.INFEASIBLE, str(shortfall))
        grasp_points = conversions.grasp_points_in_order(goal, self.hand.finger_names)
        offsets = sample_offsets(e_r, resolution)
        # The budget counts from the goal's start, validation and set-up included.
        config = dataclasses.replace(config, time_budget=max(
            0.0, config.time_budget - (time.monotonic() - started)))

        def on_progress(progress):
            goal_handle.publish_feedback(PlanGrasp.Feedback(
                generation=progress.generation, evaluations=progress.evaluations,
                best_cost=progress.best_cost, best_coverage=progress.best_coverage))

        result = plan(self.hand, simulator, grasp_points, offsets, config,
                      should_stop=lambda: (goal_handle.is_cancel_requested
                                           or self._stopping.is_set()),
                      on_progress=on_progress)
        if result.trajectory is not None:
            self._publish_markers(model, position, rotation, e_r, grasp_points, result,
                                  simulator, config)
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

    def _publish_markers(self, model, position, rotation, e_r, grasp_points, result, simulator,
                         config):
        phi = config.touch.phi
        paths = [template_points(chain, result.theta0[f], result.alpha[f], result.beta[f], phi)
                 for f, chain in enumerate(simulator.chains)]
        # Stamped 0: RViz draws them with the latest transform, on sim time or not.
        self._markers.publish(conversions.markers(
            Time().to_msg(), model, position, rotation, e_r,
            grasp_points, result, paths))


def main(args=None):
    """Run the planner node."""
    run_node(PlannerNode, args, make_executor=lambda: MultiThreadedExecutor(num_threads=4))

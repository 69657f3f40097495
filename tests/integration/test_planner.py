"""The planner node across processes: a cube plan succeeds, bad goals end INVALID_GOAL
naming the field, identical goals come from the cache, a busy planner ends a second
goal with BUSY, cancel stops a plan, and unusable parameter values are refused with a
reason."""

import threading
import time

from harness import assert_parameter_cases, send_goal_and_wait, wait_for_message
from action_msgs.msg import GoalStatus
from icub_grasp_demos.node_client import call_on_executor
from icub_grasp_interfaces.action import PlanGrasp
from icub_grasp_planner.conversions import goal_from_preset
from icub_grasp_planner.objects import preset
import pytest
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile
from visualization_msgs.msg import MarkerArray


@pytest.fixture
def planner(launch, ros_node):
    process = launch('icub_grasp_planner', 'planner_node',
                     parameters={'use_sim_time': True, 'time_budget': 20.0})
    assert process.wait_for_log('planner ready', timeout=20.0), process.log_text()
    client = ActionClient(ros_node, PlanGrasp, '/plan_grasp')
    assert client.wait_for_server(timeout_sec=10.0)
    yield process, client
    client.destroy()


def test_cube_plan_succeeds_with_full_coverage_then_comes_from_the_cache(planner, ros_node):
    process, client = planner
    feedback = []
    goal = goal_from_preset(preset('cube'), seed=1)
    outcome = send_goal_and_wait(ros_node, client, goal, timeout=60.0, feedback=feedback.append)
    assert outcome.accepted
    result = outcome.result
    assert result.error_code == PlanGrasp.Result.SUCCESS, result.error_msg
    assert result.piope_coverage == 1.0
    assert not result.from_cache
    assert list(result.trajectory.joint_names) == [
        'r_hand_finger', 'r_thumb_oppose', 'r_thumb_proximal', 'r_thumb_distal',
        'r_index_proximal', 'r_index_distal', 'r_middle_proximal', 'r_middle_distal']
    assert len(result.trajectory.points) > 2
    assert len(result.sample_grasped) == len(result.sample_offsets) == 27
    assert feedback and feedback[-1].best_coverage == 1.0
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    markers = wait_for_message(ros_node, MarkerArray, '/planner/markers', timeout=10.0,
                               qos=latched)
    assert {m.ns for m in markers.markers} == {
        'object', 'piope', 'desired_contacts', 'predicted_contacts', 'fingertip_paths'}
    again = send_goal_and_wait(ros_node, client, goal, timeout=10.0)
    assert again.result.from_cache
    assert again.result.piope_coverage == 1.0


def test_invalid_goal_ends_invalid_with_the_field_named(planner, ros_node):
    process, client = planner
    goal = goal_from_preset(preset('cube'))
    goal.object_pose.header.frame_id = 'world'
    outcome = send_goal_and_wait(ros_node, client, goal, timeout=10.0)
    assert outcome.accepted and outcome.status == GoalStatus.STATUS_ABORTED
    assert outcome.result.error_code == PlanGrasp.Result.INVALID_GOAL
    assert outcome.result.error_msg.startswith('object_pose.header.frame_id: must be "palm"')
    assert process.alive()


def test_a_second_goal_ends_busy_while_planning_and_cancel_stops_the_first(planner,
                                                                              ros_node):
    process, client = planner
    # A long plan: a fine PIOPE grid, an octagon.
    goal = goal_from_preset(preset('octagon'), resolution=0.002, seed=3, time_budget=30.0)
    started = threading.Event()
    sent = call_on_executor(ros_node.executor, client.send_goal_async, goal,
                            lambda _: started.set())
    deadline = time.monotonic() + 20.0
    while not sent.done() and time.monotonic() < deadline:
        time.sleep(0.02)
    handle = sent.result()
    assert handle.accepted
    assert started.wait(20.0)
    second = send_goal_and_wait(ros_node, client, goal_from_preset(preset('cube')), timeout=10.0)
    assert second.result.error_code == PlanGrasp.Result.BUSY
    assert 'planner busy' in second.result.error_msg
    requested = time.monotonic()
    cancel = call_on_executor(ros_node.executor, handle.cancel_goal_async)
    result = call_on_executor(ros_node.executor, handle.get_result_async)
    while not result.done() and time.monotonic() < deadline + 10.0:
        time.sleep(0.01)
    assert cancel.done() or result.done()
    assert result.result().result.error_code == PlanGrasp.Result.CANCELED
    print(f'cancel took {time.monotonic() - requested:.3f} s')


PARAMETER_CASES = [
    ('margin_scale', 3.5, True, ''),
    ('margin_weight', 3.0, True, ''),
    ('margin_resolution', 0.0, False, 'margin_resolution must be positive'),
    ('margin_weight', -1.0, False, 'margin_weight must be non-negative'),
    ('alpha_bounds', [0.07, 0.05], False, 'alpha_bounds must be [low, high]'),
]


def test_parameters_are_validated(planner, ros_node):
    process, _ = planner
    assert_parameter_cases(ros_node, 'planner', PARAMETER_CASES)
    assert process.alive()

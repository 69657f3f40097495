"""A fault injected into a callback of each node: an ordinary exception is logged with
its traceback and the node goes on serving (exit code 0 at SIGINT); a FatalNodeError
ends the process with exit code 1."""

import pathlib
import time

from geometry_msgs.msg import PoseStamped
from harness import call_service, send_goal_and_wait
from icub_grasp_interfaces.action import PlanGrasp
from icub_grasp_interfaces.msg import ContactState, TactileArray
from icub_grasp_planner.conversions import goal_from_preset
from icub_grasp_planner.objects import preset
from icub_node_runner.launcher import NodeProcess, write_parameters
import pytest
from rcl_interfaces.srv import GetParameters
from rclpy.action import ActionClient
from rclpy.qos import qos_profile_sensor_data
import sys

INJECT = pathlib.Path(__file__).parent.parent / 'support' / 'injected_fault_node.py'
PUBLISH_S = 3.0        # s (wall): how long a trigger message is repeated at most


def _publish_until(ros_node, msg_type, topic, process, text, qos=10):
    """Publish msg_type() on topic every 0.1 s until text is in process's log."""
    publisher = ros_node.create_publisher(msg_type, topic, qos)
    try:
        deadline = time.monotonic() + PUBLISH_S + 10.0
        while time.monotonic() < deadline:
            publisher.publish(msg_type())
            if process.wait_for_log(text, 0.1):
                return True
        return False
    finally:
        ros_node.destroy_publisher(publisher)


def _plan_trigger(ros_node, process, text):
    client = ActionClient(ros_node, PlanGrasp, '/plan_grasp')
    try:
        outcome = send_goal_and_wait(ros_node, client, goal_from_preset(preset('cube'), seed=1),
                                     timeout=30.0)
        return outcome, process.wait_for_log(text, 5.0)
    finally:
        client.destroy()


# node, module, class, callback, how to call it
NODES = {
    'hand_sim': ('icub_hand_sim.hand_sim_node', 'HandSimNode', '_on_base_pose_command',
                 lambda n, p, t: _publish_until(n, PoseStamped, '/hand/base_pose_command', p, t)),
    'contact_evaluator': ('icub_contact_evaluator.contact_evaluator_node',
                          'ContactEvaluatorNode', '_on_tactile',
                          lambda n, p, t: _publish_until(n, TactileArray, '/hand/tactile', p, t,
                                                         qos_profile_sensor_data)),
    'grasp_controller': ('icub_grasp_controller.grasp_controller_node', 'GraspControllerNode',
                         '_on_contacts',
                         lambda n, p, t: _publish_until(n, ContactState, '/hand/contacts', p, t,
                                                        qos_profile_sensor_data)),
    'planner': ('icub_grasp_planner.planner_node', 'PlannerNode', '_execute',
                lambda n, p, t: _plan_trigger(n, p, t)),
}


def _start(tmp_path, name, mode) -> NodeProcess:
    module, node_class, method, _ = NODES[name]
    params = write_parameters(tmp_path / f'{name}_{mode}.yaml', {'use_sim_time': False})
    return NodeProcess([sys.executable, str(INJECT), module, node_class, method, mode,
                        '--ros-args', '--params-file', str(params)],
                       tmp_path / f'{name}_{mode}.log', f'{name}_{mode}')


def _serves_parameters(ros_node, name) -> bool:
    client = ros_node.create_client(GetParameters, f'/{name}/get_parameters')
    try:
        response = call_service(ros_node, client, GetParameters.Request(names=['use_sim_time']),
                                timeout=10.0)
        return response is not None and len(response.values) == 1
    finally:
        ros_node.destroy_client(client)


@pytest.mark.parametrize('name', list(NODES))
def test_an_exception_in_a_callback_is_logged_and_the_node_serves_on(ros_node, tmp_path, name):
    process = _start(tmp_path, name, 'once')
    try:
        triggered = NODES[name][3](ros_node, process, 'injected fault')
        log = process.log_text()
        assert triggered, log
        assert 'Traceback' in log and 'IndexError: injected fault' in log, log
        assert process.alive(), log
        if name == 'planner':
            outcome, _ = triggered
            assert outcome.result.error_code == PlanGrasp.Result.INTERNAL_ERROR
            assert outcome.result.error_msg == 'internal error: IndexError: injected fault'
            again, _ = _plan_trigger(ros_node, process, 'plan cube')
            assert again.result.error_code == PlanGrasp.Result.SUCCESS, again.result.error_msg
        assert _serves_parameters(ros_node, name), process.log_text()
    finally:
        code = process.stop()
    assert code == 0, process.log_text()


@pytest.mark.parametrize('name', list(NODES))
def test_a_fatal_fault_ends_the_node_with_exit_code_1(ros_node, tmp_path, name):
    process = _start(tmp_path, name, 'fatal')
    try:
        try:
            NODES[name][3](ros_node, process, 'injected fatal fault')
        except TimeoutError:
            pass        # the planner may end before its goal's result reaches the client
        code = process.wait(timeout=15.0)
    finally:
        process.stop()
    log = process.log_text()
    assert code == 1, log
    assert 'node unusable, ending it: ' in log and 'injected fatal fault' in log, log

"""The foundation across processes: every interface round-trips, DDS stays local."""

import pathlib
import signal
import threading

from geometry_msgs.msg import Point, Pose, Vector3
from harness import call_service, send_goal_and_wait, udp_sockets_of, wait_for_message, \
    wait_until
from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_interfaces.msg import (ContactState, FingerContact, ObjectPoses, SceneObject,
                                       TactileArray)
from icub_grasp_demos.node_client import call_on_executor
from icub_grasp_interfaces.srv import SaveSnapshot, SetScene
from icub_node_runner.launcher import SIGTERM_GRACE_S
import pytest
from rclpy.action import ActionClient
from rclpy.task import Future
from trajectory_msgs.msg import JointTrajectory

ECHO_NODE = pathlib.Path(__file__).parent.parent / 'support' / 'interface_echo_node.py'


def _contact(finger, source):
    return FingerContact(finger=finger, in_contact=True, source=source, tactile_force=87.0,
                         force_disturbance=-3.5, hall_deviation=0.0125)


SAMPLE_MESSAGES = [
    TactileArray(finger_names=['thumb', 'index', 'middle'], taxels_per_finger=12,
                 values=list(range(0, 252, 7))),
    _contact('index', FingerContact.HALL),
    ContactState(stale=True, fingers=[_contact('thumb', FingerContact.BOTH),
                                      _contact('middle', FingerContact.TACTILE)]),
    SceneObject(id='cube', shape=SceneObject.OCTAGONAL_PRISM, size=Vector3(x=0.04, z=0.03),
                mesh_path='/tmp/none.stl', pose=Pose(), mass=0.05, friction=0.9),
    ObjectPoses(object_ids=['a', 'b'], poses=[Pose(), Pose()]),
]


@pytest.fixture
def echo(launch, ros_node):
    process = launch.script(ECHO_NODE)
    assert process.wait_for_log('interface echo ready', timeout=20.0), process.log_text()
    return process


@pytest.mark.parametrize('message', SAMPLE_MESSAGES, ids=lambda m: type(m).__name__)
def test_message_round_trip(echo, ros_node, message):
    name = type(message).__name__
    publisher = ros_node.create_publisher(type(message), f'/echo_in/{name}', 10)
    keep_publishing = threading.Event()
    timer = ros_node.create_timer(0.1, lambda: keep_publishing.is_set() or
                                  publisher.publish(message))
    try:
        received = wait_for_message(ros_node, type(message), f'/echo_out/{name}', timeout=15.0)
    finally:
        keep_publishing.set()
        ros_node.destroy_timer(timer)
    assert received == message


def test_service_round_trips(echo, ros_node):
    scene = call_service(ros_node, ros_node.create_client(SetScene, '/echo/set_scene'),
                         SetScene.Request(objects=[SceneObject(id='a'), SceneObject(id='b')]),
                         timeout=15.0)
    assert (scene.success, scene.message) == (True, 'a,b')
    snapshot = call_service(
        ros_node, ros_node.create_client(SaveSnapshot, '/echo/save_snapshot'),
        SaveSnapshot.Request(path='/tmp/x.png', camera='overview', width=64, height=48),
        timeout=15.0)
    assert (snapshot.success, snapshot.message) == (True, '/tmp/x.png:overview')


def test_plan_grasp_action_round_trip(echo, ros_node):
    client = ActionClient(ros_node, PlanGrasp, '/echo/plan_grasp')
    goal = PlanGrasp.Goal(object_id='cube', finger_names=['thumb', 'index'],
                          grasp_points=[Point(x=-0.015), Point(x=0.015, y=0.009)],
                          required_piope=Vector3(x=0.006, y=0.004, z=0.005))
    feedback = []
    outcome = send_goal_and_wait(ros_node, client, goal, timeout=20.0, feedback=feedback.append)
    assert outcome.accepted
    assert outcome.result.error_code == PlanGrasp.Result.SUCCESS
    assert outcome.result.error_msg == 'cube'
    assert list(outcome.result.finger_names) == ['thumb', 'index']
    assert list(outcome.result.sample_offsets) == list(goal.grasp_points)
    assert outcome.result.required_piope == goal.required_piope
    assert [f.generation for f in feedback] == [0, 1]


def test_execute_grasp_action_round_trip(echo, ros_node):
    client = ActionClient(ros_node, ExecuteGrasp, '/echo/execute_grasp')
    goal = ExecuteGrasp.Goal(trajectory=JointTrajectory(joint_names=['r_index_distal']),
                             strategy=ExecuteGrasp.Goal.BASELINE, hardness=2.5)
    outcome = send_goal_and_wait(ros_node, client, goal, timeout=20.0)
    assert outcome.result.success
    assert outcome.result.message == 'r_index_distal'
    assert outcome.result.final_phase == ExecuteGrasp.Feedback.HOLD
    assert list(outcome.result.forces) == [2.5]


def test_call_on_executor_calls_from_the_spinning_thread_and_forwards_the_outcome(ros_node):
    # An action request sent from the spinning thread cannot be overtaken by its answer.
    threads = []

    def answer(value):
        threads.append(threading.current_thread())
        future = Future()
        future.set_result(value)
        return future

    def refuse():
        raise RuntimeError('refused')

    done = call_on_executor(ros_node.executor, answer, 42)
    failed = call_on_executor(ros_node.executor, refuse)
    wait_until(lambda: done.done() and failed.done(), 5.0)
    assert done.result() == 42
    assert threads and threads[0] is not threading.current_thread()
    assert isinstance(failed.exception(), RuntimeError)
    assert str(failed.exception()) == 'refused'


def test_node_process_opens_no_udp_socket(echo, ros_node):
    # Discovery has happened once a message crossed; only then are all sockets open.
    test_message_round_trip(echo, ros_node, SAMPLE_MESSAGES[0])
    assert udp_sockets_of(echo.pid) == []


def test_node_exits_zero_on_sigterm(echo):
    # Waits for the node to end by itself: stop() would add a SIGINT that can land while
    # the node is already shutting down and kill it outright.
    echo.signal(signal.SIGTERM)
    assert echo.wait(SIGTERM_GRACE_S) == 0

"""A fixed corpus of the worst goals, requests and messages against the running graph:
every node stays up, every goal and request is answered within its bound, every
refusal names its field; a plan ends within its budget and a cancel within 0.5 s at a
million samples."""

import math
import time

from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
from harness import (call_service, send_goal, send_goal_and_wait, wait_for_message,
                     wait_for_result)
from icub_grasp_demos.node_client import call_on_executor
from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_interfaces.msg import ContactState, SceneObject, TactileArray
from icub_grasp_interfaces.srv import SetScene
from icub_grasp_planner.conversions import goal_from_preset
from icub_grasp_planner.objects import preset
import pytest
from rclpy.action import ActionClient
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

ANSWER_S = 5.0           # s (wall): the longest any refusal may take
CANCEL_S = 0.5           # s (wall): the longest a cancel may take to end a plan
PLANNING_S = 3.0         # s (wall): how long a plan runs before it is canceled


def _cloud(offsets, point_step):
    return PointCloud2(height=1, width=8, point_step=point_step, row_step=8 * point_step,
                       data=bytes(8 * point_step),
                       fields=[PointField(name=n, offset=o, datatype=PointField.FLOAT32,
                                          count=1) for n, o in zip('xyz', offsets)])


def _cube(**changes):
    goal = goal_from_preset(preset('cube'), seed=1)
    for name, value in changes.items():
        if name == 'object_cloud':
            goal.object_mesh.vertices, goal.object_mesh.triangles = [], []
        if name == 'offset':
            goal.object_pose.pose.position.x = value
            continue
        if name in ('localisation_uncertainty', 'required_piope'):
            vector = getattr(goal, name)
            vector.x, vector.y, vector.z = value
            continue
        if name == 'grasp_points':
            for point in goal.grasp_points:
                point.x += value
            continue
        setattr(goal, name, value)
    return goal


PLAN_CORPUS = [
    (_cube(object_cloud=_cloud((0, 4, 8), 4)), PlanGrasp.Result.INVALID_GOAL,
     'object_cloud: field y at offset 4 does not fit in point_step 4'),
    (_cube(object_cloud=_cloud((0, 4, 12), 12)), PlanGrasp.Result.INVALID_GOAL,
     'object_cloud: field z at offset 12 does not fit in point_step 12'),
    (_cube(sampling_resolution=1e-4), PlanGrasp.Result.INVALID_GOAL,
     'sampling_resolution and required_piope: '),
    (_cube(sampling_resolution=1e-9), PlanGrasp.Result.INVALID_GOAL,
     'sampling_resolution and required_piope: '),
    (_cube(required_piope=(0.0, 0.0, 0.0), localisation_uncertainty=(0.2, 0.2, 0.2)),
     PlanGrasp.Result.INVALID_GOAL,
     'sampling_resolution and localisation_uncertainty + position_control_uncertainty: '),
    (_cube(required_piope=(0.0, 0.0, 0.0), localisation_uncertainty=(1000.0,) * 3),
     PlanGrasp.Result.INVALID_GOAL,
     'sampling_resolution and localisation_uncertainty + position_control_uncertainty: '),
    (_cube(grasp_points=1.0), PlanGrasp.Result.INVALID_GOAL, 'grasp_points[1] (index): 1.0000 m'),
    (_cube(time_budget=1e6), PlanGrasp.Result.INVALID_GOAL,
     'time_budget: 1e+06 s is more than max_time_budget'),
    (_cube(offset=math.nan), PlanGrasp.Result.INVALID_GOAL,
     'object_pose.pose.position: must be finite'),
    (_cube(offset=10.0), PlanGrasp.Result.INFEASIBLE, 'object out of reach: it is at least '),
]


def _trajectory(points):
    return JointTrajectory(joint_names=['r_hand_finger'], points=[
        JointTrajectoryPoint(positions=[0.0], time_from_start=_duration(0.01 * (i + 1)))
        for i in range(points)])


def _duration(seconds):
    from builtin_interfaces.msg import Duration
    return Duration(sec=int(seconds), nanosec=int(round((seconds % 1) * 1e9)))


EXECUTE_CORPUS = [
    (ExecuteGrasp.Goal(), 'invalid goal: trajectory.points is empty'),
    (ExecuteGrasp.Goal(strategy=9), 'invalid goal: strategy 9 is not PLANNED'),
    (ExecuteGrasp.Goal(strategy=1, hardness=math.nan), 'invalid goal: hardness must be'),
    (ExecuteGrasp.Goal(trajectory=_trajectory(10_001)),
     'invalid goal: trajectory.points: 10001 points, more than 10000'),
]


def _scene(**fields):
    obj = SceneObject(id='hostile', shape=SceneObject.BOX)
    obj.size.x = obj.size.y = obj.size.z = 0.03
    obj.pose.orientation.w = 1.0
    for name, value in fields.items():
        if name == 'size_x':
            obj.size.x = value
        else:
            setattr(obj, name, value)
    return SetScene.Request(objects=[obj])


SCENE_CORPUS = [
    (_scene(shape=7), "object 'hostile': unknown shape 7"),
    (_scene(size_x=math.nan), "object 'hostile': size must be 3 finite numbers"),
    (_scene(id=''), "object id '' must be"),
    (_scene(shape=SceneObject.MESH, mesh_path='/nonexistent/part.stl'),
     "mesh_path '/nonexistent/part.stl' is not a readable file"),
    (_scene(shape=SceneObject.MESH, mesh_path='/etc/hostname'),
     "mesh_path '/etc/hostname' could not be read"),
    (_scene(mass=-1.0), "object 'hostile': mass must be finite and >= 0"),
]


@pytest.fixture
def graph(ros_node, launch):
    processes = {
        'sim': launch('icub_hand_sim', 'hand_sim_node',
                      parameters={'use_sim_time': True, 'real_time_factor': 1.0}),
        'evaluator': launch('icub_contact_evaluator', 'contact_evaluator_node',
                            parameters={'use_sim_time': True}),
        'controller': launch('icub_grasp_controller', 'grasp_controller_node',
                             parameters={'use_sim_time': True}),
        'planner': launch('icub_grasp_planner', 'planner_node'),
    }
    assert processes['planner'].wait_for_log('planner ready', timeout=30.0)
    assert processes['controller'].wait_for_log('grasp_controller ready', timeout=30.0)
    return processes


def _timed(call):
    started = time.monotonic()
    answer = call()
    return answer, time.monotonic() - started


def test_the_graph_survives_the_corpus_and_names_every_refusal(graph, ros_node):
    plan = ActionClient(ros_node, PlanGrasp, '/plan_grasp')
    execute = ActionClient(ros_node, ExecuteGrasp, '/execute_grasp')
    scene = ros_node.create_client(SetScene, '/sim/set_scene')
    send_goal_and_wait(ros_node, plan, PLAN_CORPUS[0][0], timeout=20.0)   # discovery
    for goal, code, reason in PLAN_CORPUS:
        outcome, seconds = _timed(lambda g=goal: send_goal_and_wait(ros_node, plan, g, ANSWER_S))
        assert outcome.status == GoalStatus.STATUS_ABORTED, reason
        assert outcome.result.error_code == code, outcome.result.error_msg
        assert outcome.result.error_msg.startswith(reason), outcome.result.error_msg
        assert seconds < ANSWER_S
    send_goal_and_wait(ros_node, execute, EXECUTE_CORPUS[0][0], timeout=20.0)
    for goal, reason in EXECUTE_CORPUS:
        outcome = wait_for_result(send_goal(execute, goal, ANSWER_S), ANSWER_S)
        assert outcome.status == GoalStatus.STATUS_ABORTED and not outcome.result.success
        assert outcome.result.message.startswith(reason), outcome.result.message
    for request, reason in SCENE_CORPUS:
        response = call_service(ros_node, scene, request, timeout=ANSWER_S + 5.0)
        assert response is not None and not response.success
        assert response.message and reason in response.message, response.message
    # Malformed messages on every input topic, a burst of each.
    burst = [
        (TactileArray, '/hand/tactile', TactileArray(finger_names=['ring'], values=b'\xff'),
         qos_profile_sensor_data),
        (Float64MultiArray, '/hand/position_commands', Float64MultiArray(data=[math.nan] * 3),
         10),
        (ContactState, '/hand/contacts', ContactState(finger_names=['thumb', 'thumb']),
         qos_profile_sensor_data),
        (PoseStamped, '/hand/base_pose_command', PoseStamped(), 10),
    ]
    for msg_type, topic, msg, qos in burst:
        publisher = ros_node.create_publisher(msg_type, topic, qos)
        for _ in range(20):
            publisher.publish(msg)
            time.sleep(0.005)
    time.sleep(0.5)
    for process in graph.values():
        assert process.alive(), process.log_text()
        assert 'Traceback' not in process.log_text(), process.log_text()
    clock = [wait_for_message(ros_node, Clock, '/clock', timeout=5.0) for _ in range(2)]
    assert clock[1].clock.sec * 1e9 + clock[1].clock.nanosec > \
        clock[0].clock.sec * 1e9 + clock[0].clock.nanosec, 'the simulation runs on'
    cube = send_goal_and_wait(ros_node, plan, _cube(), timeout=30.0)
    assert cube.result.error_code == PlanGrasp.Result.SUCCESS, cube.result.error_msg


@pytest.fixture
def big_planner(launch, ros_node):
    """A planner allowed a million samples, to show that cancel and budget still bind."""
    process = launch('icub_grasp_planner', 'planner_node',
                     parameters={'max_samples': 1_100_000, 'max_time_budget': 600.0})
    assert process.wait_for_log('planner ready', timeout=30.0)
    client = ActionClient(ros_node, PlanGrasp, '/plan_grasp')
    assert client.wait_for_server(timeout_sec=10.0)
    send_goal_and_wait(ros_node, client, _cube(grasp_points=1.0), timeout=20.0)  # discovery
    yield process, client
    client.destroy()


MILLION = dict(required_piope=(0.0, 0.0, 0.0), localisation_uncertainty=(0.005, 0.005, 0.005),
               sampling_resolution=0.0001)   # 101 ** 3 = 1,030,301 samples


def test_a_cancel_ends_a_million_sample_plan_within_half_a_second(big_planner, ros_node):
    process, client = big_planner
    outcome = send_goal(client, _cube(time_budget=300.0, **MILLION), timeout=10.0)
    assert outcome.accepted
    handle = outcome.goal_handle
    time.sleep(PLANNING_S)
    requested = time.monotonic()
    result = call_on_executor(ros_node.executor, handle.get_result_async)
    call_on_executor(ros_node.executor, handle.cancel_goal_async)
    while not result.done() and time.monotonic() < requested + 10.0:
        time.sleep(0.005)
    took = time.monotonic() - requested
    print(f'cancel of a {101 ** 3}-sample plan took {took:.3f} s')
    assert result.done() and result.result().status == GoalStatus.STATUS_CANCELED
    assert result.result().result.error_code == PlanGrasp.Result.CANCELED
    assert took <= CANCEL_S


def test_a_million_sample_plan_ends_within_its_budget(big_planner, ros_node):
    process, client = big_planner
    sent = send_goal(client, _cube(time_budget=3.0, **MILLION), timeout=10.0)
    outcome, seconds = _timed(lambda: wait_for_result(sent, 60.0))
    print(f'a {101 ** 3}-sample plan with a 3 s budget ended {seconds:.3f} s after its '
          f'acceptance (planning_time {outcome.result.planning_time:.3f} s)')
    assert outcome.result.error_code == PlanGrasp.Result.TIMEOUT, outcome.result.error_msg
    assert seconds <= 3.0 + CANCEL_S

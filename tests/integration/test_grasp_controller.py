"""grasp_controller_node through DDS: scripted hand and contacts, then the real sim."""

import math
import threading

from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Duration, Time
from harness import call_service, send_goal, wait_for_message, wait_for_result
from icub_grasp_interfaces.action import ExecuteGrasp
from icub_grasp_interfaces.msg import ContactState, FingerContact
from icub_hand_description import load_hand
import numpy as np
import pytest
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, qos_profile_sensor_data, QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

HAND = load_hand()
OPPOSE = HAND.motor_index('r_thumb_oppose')
START = np.zeros(len(HAND.motor_names))
START[OPPOSE] = 1.5
CONTACT_AT = {'thumb': 0.6, 'index': 0.72, 'middle': 0.84}   # proximal angle of contact, rad
STATUS_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ScriptedHand:
    """A stand-in simulator in the test's node: /clock, motor states that follow the
    commands exactly, and contacts once a finger's proximal motor passes CONTACT_AT,
    with g_sa rising as its proximal and distal motors go on past their contact values
    (while that is > 0). Steps 20 ms of sim time every 10 ms."""

    def __init__(self, node):
        self.node = node
        self.lock = threading.Lock()
        self.time_ns = 1_000_000_000
        self.positions = START.copy()
        self.flexion_at_contact = {}
        self.publish_contacts = True
        self.stale = False
        self.clock = node.create_publisher(Clock, '/clock', 10)
        self.states = node.create_publisher(JointState, '/hand/motor_states',
                                            qos_profile_sensor_data)
        self.contacts = node.create_publisher(ContactState, '/hand/contacts',
                                              qos_profile_sensor_data)
        self.subscription = node.create_subscription(
            Float64MultiArray, '/hand/position_commands', self.on_command, 10)
        self.timer = node.create_timer(0.01, self.step)

    def on_command(self, msg):
        with self.lock:
            if len(msg.data) == len(self.positions):
                self.positions = np.array(msg.data)

    def step(self):
        with self.lock:
            self.time_ns += 20_000_000
            stamp = Time(sec=self.time_ns // 1_000_000_000, nanosec=self.time_ns % 1_000_000_000)
            positions = self.positions.copy()
            fingers = []
            for name, finger in HAND.fingers.items():
                flexion = np.array([positions[HAND.motor_index(finger.proximal_motor)],
                                    positions[HAND.motor_index(finger.distal_motor)]])
                if flexion[0] >= CONTACT_AT[name] - 1e-6:
                    self.flexion_at_contact.setdefault(name, flexion)
                force = 0.0
                if name in self.flexion_at_contact:
                    pressed = float(np.sum(flexion - self.flexion_at_contact[name]))
                    force = float(np.clip(30.0 + 100.0 * pressed, 0.0, 255.0))
                touching = force > 0.0
                fingers.append(FingerContact(
                    finger=name, in_contact=bool(touching),
                    source=FingerContact.TACTILE if touching else FingerContact.NONE,
                    tactile_force=force))
        self.clock.publish(Clock(clock=stamp))
        self.states.publish(JointState(name=list(HAND.motor_names),
                                       position=positions.tolist()))
        state = ContactState(stale=self.stale, fingers=fingers)
        state.header.stamp = stamp
        if self.publish_contacts:
            self.contacts.publish(state)

    def close(self):
        self.node.destroy_timer(self.timer)


def closing_goal(duration_s=1.0):
    end = START.copy()
    for finger in HAND.fingers.values():
        end[HAND.motor_index(finger.proximal_motor)] = 1.2
        end[HAND.motor_index(finger.distal_motor)] = 2.0
    points = [JointTrajectoryPoint(positions=START.tolist(), time_from_start=Duration()),
              JointTrajectoryPoint(positions=end.tolist(),
                                   time_from_start=Duration(sec=int(duration_s)))]
    return ExecuteGrasp.Goal(
        trajectory=JointTrajectory(joint_names=list(HAND.motor_names), points=points),
        strategy=ExecuteGrasp.Goal.PLANNED, hardness=0.0, touch_timeout=0.0)


def warm_up(client):
    """Send invalid goals until one is answered: the first goal response can be lost
    while DDS still matches the response channel, after wait_for_server said ready."""
    for _ in range(10):
        try:
            assert refusal(client, ExecuteGrasp.Goal(), 1.0).startswith('invalid goal: ')
            return
        except TimeoutError:
            continue
    raise TimeoutError('the goal service never answered')


def refusal(client, goal, timeout: float) -> str:
    """The reason of a goal the controller ends at once, ABORTED and unsuccessful."""
    outcome = wait_for_result(send_goal(client, goal, timeout), timeout)
    assert outcome.status == GoalStatus.STATUS_ABORTED and not outcome.result.success
    return outcome.result.message


def execute_grasp_client(ros_node, timeout: float) -> ActionClient:
    """The /execute_grasp client once the controller commands, its goal service answering.

    The controller accepts a goal only once it has the motor states, which its first
    command shows.
    """
    assert wait_for_message(ros_node, Float64MultiArray, '/hand/position_commands',
                            timeout=timeout, qos=10) is not None
    client = ActionClient(ros_node, ExecuteGrasp, '/execute_grasp')
    assert client.wait_for_server(timeout_sec=10.0)
    warm_up(client)
    return client


@pytest.fixture
def scripted(ros_node, launch):
    # ros_node first: teardown then stops the controller before destroying the test's node
    hand = ScriptedHand(ros_node)
    controller = launch('icub_grasp_controller', 'grasp_controller_node',
                        parameters={'use_sim_time': True})
    assert controller.wait_for_log('grasp_controller ready', timeout=20.0)
    client = execute_grasp_client(ros_node, timeout=10.0)
    yield hand, controller, client
    hand.close()


def open_hand(ros_node):
    client = ros_node.create_client(Trigger, '/grasp_controller/open')
    return call_service(ros_node, client, Trigger.Request(), timeout=20.0)


def test_goal_touches_grasps_holds_and_opens(scripted, ros_node):
    hand, controller, client = scripted
    feedback = []
    outcome = wait_for_result(send_goal(client, closing_goal(), 10.0, feedback.append), 30.0)
    result = outcome.result
    assert result.success, result.message
    assert result.final_phase == ExecuteGrasp.Feedback.HOLD
    assert list(result.finger_names) == list(HAND.finger_names)
    assert all(f > 0.0 for f in result.forces)
    phases = [f.phase for f in feedback]
    assert ExecuteGrasp.Feedback.TOUCH in phases and ExecuteGrasp.Feedback.GRASP in phases
    assert any(all(f.in_contact) for f in feedback)
    # holding: a second goal ends at once with the reason in its result and on ~/status
    assert refusal(client, closing_goal(), 10.0) == \
        'busy: the hand is not open (phase HOLD); call ~/open first'
    assert controller.wait_for_log('goal refused: busy: the hand is not open', timeout=5.0)
    response = open_hand(ros_node)
    assert response is not None and response.success, response
    with hand.lock:
        positions = hand.positions.copy()
    expected = np.array([m.lower for m in HAND.motors])
    expected[OPPOSE] = START[OPPOSE]
    assert np.allclose(positions, expected, atol=1e-6)
    assert 'forces removed' in controller.log_text()


def test_stale_contacts_abort_with_the_reason(scripted, ros_node):
    hand, controller, client = scripted
    pending = send_goal(client, closing_goal(), 10.0)
    assert pending.accepted
    assert controller.wait_for_log('thumb touched', timeout=20.0)
    hand.publish_contacts = False
    result = wait_for_result(pending, 20.0).result
    assert not result.success
    assert result.message.startswith('sensor stream stale: no /hand/contacts for')
    status = wait_for_message(ros_node, String, '/grasp_controller/status', timeout=5.0,
                              qos=STATUS_QOS)
    assert status.data.startswith('STOPPED: sensor stream stale')


def test_stale_flag_aborts(scripted, ros_node):
    hand, controller, client = scripted
    pending = send_goal(client, closing_goal(), 10.0)
    assert controller.wait_for_log('TOUCH', timeout=20.0)
    hand.stale = True
    result = wait_for_result(pending, 20.0).result
    assert result.message == 'sensor stream stale: /hand/contacts reports stale inputs'
    assert result.final_phase == ExecuteGrasp.Feedback.TOUCH
    response = open_hand(ros_node)
    assert response.success and 'before: STOPPED: sensor stream stale' in response.message


@pytest.mark.parametrize('mutate, reason', [
    (lambda g: g.trajectory.points.clear(), 'trajectory.points is empty'),
    (lambda g: g.trajectory.joint_names.__setitem__(0, 'r_pinky'),
     "trajectory.joint_names: unknown motor 'r_pinky'"),
    (lambda g: g.trajectory.points[1].positions.__setitem__(2, math.nan),
     'trajectory.points[1].positions: r_thumb_proximal is nan'),
    (lambda g: setattr(g.trajectory.points[1], 'time_from_start', Duration()),
     'trajectory.points[1].time_from_start 0.0 s does not increase'),
    (lambda g: setattr(g, 'hardness', -1.0), 'hardness must be finite and >= 0'),
    (lambda g: setattr(g, 'touch_timeout', -2.0), 'touch_timeout must be finite and >= 0'),
    (lambda g: setattr(g, 'strategy', 9), 'strategy 9 is not PLANNED (0) or BASELINE (1)'),
])
def test_invalid_goal_ends_with_the_field_named(scripted, ros_node, mutate, reason):
    _, controller, client = scripted
    goal = closing_goal()
    goal.trajectory.points = list(goal.trajectory.points)
    goal.trajectory.joint_names = list(goal.trajectory.joint_names)
    for point in goal.trajectory.points:
        point.positions = list(point.positions)
    mutate(goal)
    assert refusal(client, goal, 10.0).startswith(f'invalid goal: {reason}')
    assert controller.alive()


# ----- with hand_sim_node, contact_evaluator_node and planner_node -----

def nominal_palm_pose(preset):
    """hand_base pose (world) that puts the preset, standing at the world origin, at its
    nominal pose in the palm frame: position list (3,), quaternion list (x, y, z, w)."""
    position, orientation = preset.palm_pose([0.0, 0.0, preset.height / 2.0])
    return position.tolist(), list(orientation)


@pytest.fixture
def rig(ros_node, launch):
    """The node graph on the cube at the nominal pose: (processes by name, client)."""
    from icub_grasp_planner.objects import preset
    cube = preset('cube')
    processes = {
        'sim': launch('icub_hand_sim', 'hand_sim_node', parameters={
            'use_sim_time': True, 'real_time_factor': 1.0, 'lockstep': True,
            'initial_scene': 'scene_cube', 'initial_base_position': nominal_palm_pose(cube)[0],
            'initial_base_orientation': nominal_palm_pose(cube)[1]}),
        'evaluator': launch('icub_contact_evaluator', 'contact_evaluator_node',
                            parameters={'use_sim_time': True}),
        # contacts_timeout as the jobs set it (nodes_experiments.yaml): at real-time factor
        # 1 on a loaded machine the evaluator can fall a few periods behind the lock-stepped
        # simulator, and with the default 0.18 s the controller can stop in HOLD during
        # the lift ('no /hand/contacts for 0.200 s')
        'controller': launch('icub_grasp_controller', 'grasp_controller_node',
                             parameters={'use_sim_time': True, 'contacts_timeout': 0.5}),
    }
    assert processes['controller'].wait_for_log('grasp_controller ready', timeout=30.0)
    # the first contact states can be the evaluator's stale ones, before its inputs flow
    assert wait_for_message(ros_node, ContactState, '/hand/contacts', timeout=30.0,
                            predicate=lambda m: not m.stale and m.header.stamp.sec >= 1)
    # Contacts flowing do not show that the controller has the motor states: on a slow
    # machine they can flow while a goal is still rejected with 'no /hand/motor_states
    # received yet'.
    client = execute_grasp_client(ros_node, timeout=30.0)
    return processes, client, cube


def planned_goal(ros_node, launch, cube):
    """ExecuteGrasp goal with planner_node's trajectory for the preset at its nominal pose."""
    from icub_grasp_interfaces.action import PlanGrasp
    from icub_grasp_planner.conversions import goal_from_preset
    launch('icub_grasp_planner', 'planner_node', parameters={'use_sim_time': True})
    client = ActionClient(ros_node, PlanGrasp, '/plan_grasp')
    assert client.wait_for_server(timeout_sec=30.0)
    outcome = wait_for_result(send_goal(client, goal_from_preset(cube, time_budget=10.0), 10.0),
                              60.0)
    assert len(outcome.result.trajectory.points) > 1, outcome.result.error_msg
    return ExecuteGrasp.Goal(trajectory=outcome.result.trajectory,
                             strategy=ExecuteGrasp.Goal.PLANNED)


def test_sim_planned_cube_reaches_hold_and_stays_when_lifted(rig, ros_node, launch):
    from geometry_msgs.msg import PoseStamped
    from icub_grasp_interfaces.msg import ObjectPoses
    processes, client, cube = rig
    goal = planned_goal(ros_node, launch, cube)
    result = wait_for_result(send_goal(client, goal, 10.0), 60.0).result
    assert result.success, result.message
    assert result.final_phase == ExecuteGrasp.Feedback.HOLD
    contacts = wait_for_message(ros_node, ContactState, '/hand/contacts', timeout=5.0)
    assert all(f.in_contact for f in contacts.fingers)
    before = wait_for_message(ros_node, ObjectPoses, '/sim/object_poses', timeout=5.0)
    lift = PoseStamped()
    lift.header.frame_id = 'world'
    base, orientation = nominal_palm_pose(cube)
    lift.pose.position.x, lift.pose.position.y, lift.pose.position.z = \
        base[0], base[1], base[2] + 0.05
    (lift.pose.orientation.x, lift.pose.orientation.y, lift.pose.orientation.z,
     lift.pose.orientation.w) = orientation
    ros_node.create_publisher(PoseStamped, '/hand/base_pose_command', 10).publish(lift)
    after = wait_for_message(
        ros_node, ObjectPoses, '/sim/object_poses', timeout=20.0,
        predicate=lambda m: m.header.stamp.sec >= before.header.stamp.sec + 2)
    def cube_height(poses):
        return poses.poses[list(poses.object_ids).index('cube')].position.z

    assert cube_height(after) - cube_height(before) > 0.04
    status = wait_for_message(ros_node, String, '/grasp_controller/status', timeout=5.0,
                              qos=STATUS_QOS)
    assert status.data.startswith('HOLD'), status.data
    assert open_hand(ros_node).success


def test_sim_killing_the_evaluator_aborts_with_the_stale_reason(rig, ros_node):
    # stopped with SIGINT, not SIGKILL: the harness asserts every exit code is 0, and
    # either way /hand/contacts stops
    processes, client, _ = rig
    pending = send_goal(client, ExecuteGrasp.Goal(strategy=ExecuteGrasp.Goal.BASELINE), 10.0)
    assert pending.accepted
    assert processes['controller'].wait_for_log('IDLE -> TOUCH', timeout=10.0)
    assert processes['evaluator'].stop() == 0
    result = wait_for_result(pending, 20.0).result
    assert not result.success
    assert result.message.startswith('sensor stream stale'), result.message


def test_sim_baseline_closes_and_holds(rig, ros_node):
    processes, client, _ = rig
    feedback = []
    result = wait_for_result(send_goal(
        client, ExecuteGrasp.Goal(strategy=ExecuteGrasp.Goal.BASELINE), 10.0, feedback.append),
        60.0).result
    assert result.success, result.message
    assert result.final_phase == ExecuteGrasp.Feedback.HOLD
    assert open_hand(ros_node).success

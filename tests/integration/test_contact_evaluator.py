"""contact_evaluator_node as a process: synthetic sensor streams in, /hand/contacts out."""

import itertools
import threading
import time

from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import Point, Pose, Vector3
from harness import call_service, collect_messages, wait_for_message
from icub_grasp_interfaces.msg import ContactState, FingerContact, SceneObject, TactileArray
from icub_grasp_interfaces.srv import SetScene
from icub_hand_description import load_hand
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

HAND = load_hand()
PERIOD_S = 0.02
PERIOD_NS = 20_000_000
CONFIG = f'{get_package_share_directory("icub_contact_evaluator")}/config/contact_evaluator.yaml'


class SyntheticHand:
    """Publishes /hand/tactile, /joint_states and /hand/motor_states from the test's node."""

    def __init__(self, node):
        self.node = node
        self.tactile = node.create_publisher(TactileArray, '/hand/tactile',
                                             qos_profile_sensor_data)
        self.joints = node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
        self.motors = node.create_publisher(JointState, '/hand/motor_states',
                                            qos_profile_sensor_data)
        self.motor_positions = np.full(len(HAND.motor_names), 0.4)
        self.joint_positions = HAND.free_motion_joints(self.motor_positions)
        self.peaks = {name: 0 for name in HAND.finger_names}
        self.send_joints = True
        self.send_tactile = True
        self.malformed_tactile = False
        self.published_stamps = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        # Stamps advance by exactly one period per sample, so that a busy machine
        # delaying this thread does not look like a gap in the sensor stream.
        start_ns = self.node.get_clock().now().nanoseconds
        for sample in itertools.count():
            if self._stop.is_set():
                return
            stamp = Time(nanoseconds=start_ns + sample * PERIOD_NS).to_msg()
            motors = JointState(name=list(HAND.motor_names),
                                position=self.motor_positions.tolist())
            motors.header.stamp = stamp
            self.motors.publish(motors)
            if self.send_joints:
                joints = JointState(name=list(HAND.joint_names),
                                    position=self.joint_positions.tolist())
                joints.header.stamp = stamp
                self.joints.publish(joints)
            if self.send_tactile:
                values = []
                for name in HAND.finger_names:
                    values += [self.peaks[name]] + [1] * 11
                msg = TactileArray(finger_names=list(HAND.finger_names), taxels_per_finger=12,
                                   values=values[:-1] if self.malformed_tactile else values)
                msg.header.stamp = stamp
                self.tactile.publish(msg)
                self.published_stamps.append((stamp.sec, stamp.nanosec))
            time.sleep(PERIOD_S)

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2.0)


@pytest.fixture
def evaluator(launch):
    return launch('icub_contact_evaluator', 'contact_evaluator_node', params_file=CONFIG,
                  parameters={'use_sim_time': False})


@pytest.fixture
def hand(ros_node):
    synthetic = SyntheticHand(ros_node)
    yield synthetic
    synthetic.stop()


def contacts(msg):
    return {f.finger: (f.in_contact, f.source) for f in msg.fingers}


def fresh(ros_node, predicate, timeout=10.0):
    return wait_for_message(ros_node, ContactState, '/hand/contacts', timeout=timeout,
                            predicate=lambda m: not m.stale and predicate(m))


def test_a_pressed_fingertip_flips_that_finger_only(evaluator, hand, ros_node):
    quiet = fresh(ros_node, lambda m: True, timeout=20.0)
    assert quiet is not None, evaluator.log_text()
    assert [f.finger for f in quiet.fingers] == list(HAND.finger_names)
    assert not any(f.in_contact for f in quiet.fingers)
    assert (quiet.header.stamp.sec, quiet.header.stamp.nanosec) in hand.published_stamps

    hand.peaks['index'] = 60
    pressed = fresh(ros_node, lambda m: contacts(m)['index'][0])
    assert pressed is not None, evaluator.log_text()
    assert contacts(pressed) == {'thumb': (False, FingerContact.NONE),
                                 'index': (True, FingerContact.TACTILE),
                                 'middle': (False, FingerContact.NONE)}
    assert pressed.fingers[1].tactile_force == 60.0

    hand.peaks['index'] = 0
    released = fresh(ros_node, lambda m: not contacts(m)['index'][0])
    assert released is not None, evaluator.log_text()
    assert not any(f.in_contact for f in released.fingers)


def test_a_blocked_phalanx_is_a_hall_contact(evaluator, hand, ros_node):
    assert fresh(ros_node, lambda m: True, timeout=20.0) is not None, evaluator.log_text()
    middle = HAND.fingers['middle']
    q2 = HAND.joint_names.index(middle.joint_names[1])
    blocked = hand.joint_positions.copy()
    blocked[q2] -= 0.15                      # joint 2 held back, joint 3 wound further
    blocked[q2 + 1] += 0.15
    hand.joint_positions = blocked
    msg = fresh(ros_node, lambda m: contacts(m)['middle'][0])
    assert msg is not None, evaluator.log_text()
    assert contacts(msg)['middle'] == (True, FingerContact.HALL)
    assert not contacts(msg)['thumb'][0] and not contacts(msg)['index'][0]
    assert msg.fingers[2].hall_deviation == pytest.approx(np.hypot(0.15, 0.15), abs=1e-9)


def test_stale_and_malformed_inputs_are_reported_and_survived(evaluator, hand, ros_node):
    assert fresh(ros_node, lambda m: True, timeout=20.0) is not None, evaluator.log_text()

    hand.send_joints = False
    stale = wait_for_message(ros_node, ContactState, '/hand/contacts', timeout=10.0,
                             predicate=lambda m: m.stale)
    assert stale is not None, evaluator.log_text()
    assert evaluator.wait_for_log('no recent message on /joint_states', timeout=5.0)
    hand.send_joints = True
    assert fresh(ros_node, lambda m: True) is not None, evaluator.log_text()

    hand.malformed_tactile = True
    assert evaluator.wait_for_log('dropped a message: TactileArray.values: expected 36 values',
                                  timeout=10.0), evaluator.log_text()
    hand.malformed_tactile = False
    assert fresh(ros_node, lambda m: True) is not None, evaluator.log_text()

    hand.send_tactile = False
    silent = wait_for_message(ros_node, ContactState, '/hand/contacts', timeout=10.0,
                              predicate=lambda m: m.stale)
    assert silent is not None, evaluator.log_text()
    assert evaluator.wait_for_log('no /hand/tactile sample for more than', timeout=5.0)
    assert evaluator.alive()


def test_bad_parameter_values_are_rejected_with_a_reason(evaluator, hand, ros_node):
    assert fresh(ros_node, lambda m: True, timeout=20.0) is not None, evaluator.log_text()
    client = ros_node.create_client(SetParameters, '/contact_evaluator/set_parameters')
    bad = Parameter('hall_deviation_thresholds', value=[0.1, -0.1, 0.1]).to_parameter_msg()
    response = call_service(ros_node, client, SetParameters.Request(parameters=[bad]),
                            timeout=10.0)
    assert response is not None
    assert not response.results[0].successful
    assert response.results[0].reason == ('hall_deviation_thresholds must be positive and '
                                          'finite, got [0.1, -0.1, 0.1]')
    good = Parameter('tactile_force_thresholds', value=[100.0, 100.0, 100.0])
    response = call_service(ros_node, client,
                            SetParameters.Request(parameters=[good.to_parameter_msg()]),
                            timeout=10.0)
    assert response is not None and response.results[0].successful
    # 40 lies below the new release level 0.5 h_sa: only the transient g_fa sees it,
    # for a few samples (the stream is recorded from before the press).
    received = []
    ros_node.create_subscription(ContactState, '/hand/contacts', received.append,
                                 qos_profile_sensor_data)
    assert fresh(ros_node, lambda m: True) is not None and received
    hand.peaks['thumb'] = 40
    time.sleep(1.5)
    thumb = [contacts(m)['thumb'][0] for m in list(received) if not m.stale]
    onset = thumb.index(True)
    assert not any(thumb[:onset]) and thumb[-1] is False and 0 < thumb[onset:].index(False) < 25


def world_from_palm(point, base):
    """The standard grasp pose: palm x = world x, palm y = world -y, palm z = world -z."""
    return np.array([base[0] + point[0], base[1] - point[1], base[2] - point[2]])


def test_hand_sim_fingertip_pressing_an_object_flips_that_finger_only(launch, ros_node):
    base = [0.0, 0.0, 0.05]
    sim = launch('icub_hand_sim', 'hand_sim_node',
                 parameters={'use_sim_time': True, 'initial_base_position': base})
    evaluator = launch('icub_contact_evaluator', 'contact_evaluator_node', params_file=CONFIG,
                       parameters={'use_sim_time': True})
    assert sim.wait_for_log('hand_sim ready', timeout=30.0), sim.log_text()
    # A box under the index fingertip pad: flexing the index presses the pad on it.
    index = HAND.fingers['index']
    theta0 = index.theta0_from_motor(0.0)
    tip, distal = index.joint_positions(theta0, np.zeros(3))[[3, 2]]
    pad = world_from_palm(tip + (distal - tip) * 0.007 / np.linalg.norm(distal - tip), base)
    top = pad[2] - index.phalanx_radius - 0.004
    box = SceneObject(id='block', shape=SceneObject.BOX,
                      size=Vector3(x=0.016, y=0.016, z=top),
                      pose=Pose(position=Point(x=pad[0], y=pad[1], z=top / 2.0)))
    response = call_service(ros_node, ros_node.create_client(SetScene, '/sim/set_scene'),
                            SetScene.Request(objects=[box]), timeout=20.0)
    assert response is not None and response.success, sim.log_text()
    quiet = fresh(ros_node, lambda m: True, timeout=20.0)
    assert quiet is not None, evaluator.log_text()
    assert not any(f.in_contact for f in quiet.fingers), quiet

    commands = ros_node.create_publisher(Float64MultiArray, '/hand/position_commands', 10)
    motors = np.zeros(len(HAND.motor_names))
    motors[HAND.motor_index('r_index_proximal')] = 0.8
    stop = threading.Event()

    def command():
        while not stop.is_set():
            commands.publish(Float64MultiArray(data=motors.tolist()))
            time.sleep(0.05)

    publisher = threading.Thread(target=command, daemon=True)
    publisher.start()
    try:
        touched = fresh(ros_node, lambda m: any(f.in_contact for f in m.fingers), timeout=20.0)
        assert touched is not None, evaluator.log_text()
        # The finger keeps pressing: it stays in contact, and only it.
        pressing = collect_messages(ros_node, ContactState, '/hand/contacts', duration=1.0)
    finally:
        stop.set()
        publisher.join(timeout=2.0)
    states = contacts(touched)
    assert states['index'][0], touched
    assert not states['thumb'][0] and not states['middle'][0], touched
    assert len(pressing) > 10
    assert all(not m.stale and [f.in_contact for f in m.fingers] == [False, True, False]
               for m in pressing), pressing[-1]
    assert pressing[-1].fingers[1].tactile_force > 8.0, pressing[-1]

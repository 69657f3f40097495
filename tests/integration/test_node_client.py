"""The demos' NodeClient against the test's node, which stands in for hand_sim's streams."""

import contextlib
import threading
import time

from geometry_msgs.msg import Pose
from harness import wait_until
from icub_grasp_demos.node_client import NodeClient, NodeError
from icub_grasp_demos.poses import Pose as DemoPose
from icub_grasp_interfaces.msg import ContactState, FingerContact, ObjectPoses
from icub_hand_sim.conversions import stamp
import pytest
from rcl_interfaces.msg import SetParametersResult
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState


def _poses(seconds: float, palm_z: float = 0.0) -> ObjectPoses:
    msg = ObjectPoses(object_ids=[ObjectPoses.PALM_ID, 'cube'], poses=[Pose(), Pose()])
    msg.poses[0].orientation.w = msg.poses[1].orientation.w = 1.0
    msg.poses[0].position.z = palm_z
    msg.header.stamp = stamp(seconds)
    return msg


@contextlib.contextmanager
def _client_with_clock_at_5_s(ros_node, name: str):
    """(NodeClient whose clock reads 5 s, the publisher of its /sim/object_poses)."""
    clock = ros_node.create_publisher(Clock, '/clock', 10)
    poses = ros_node.create_publisher(ObjectPoses, '/sim/object_poses', qos_profile_sensor_data)
    client = NodeClient(name)
    try:
        assert wait_until(lambda: poses.get_subscription_count() > 0, 10.0)

        def clock_at_5_s() -> bool:
            clock.publish(Clock(clock=stamp(5.0)))
            return client.now() == 5.0

        assert wait_until(clock_at_5_s, 10.0)
        yield client, poses
    finally:
        client.close()


def test_a_recording_leaves_out_samples_stamped_before_it_began(ros_node):
    # A client that lags behind its pose stream still finds the lift's last samples queued
    # when the hold's recording begins: they must not count as part of the hold.
    with _client_with_clock_at_5_s(ros_node, 'test_recording_client') as (client, poses):
        recorded = []
        recording = threading.Thread(target=lambda: recorded.append(client.record_poses(0.04)))
        recording.start()
        assert wait_until(lambda: client._recording is not None, 5.0)
        for seconds in (4.98, 5.0, 5.02, 5.04):
            poses.publish(_poses(seconds))
        recording.join(timeout=10.0)
    assert recorded, 'record_poses did not end with the sample stamped at its end'
    start, samples = recorded[0]
    assert start == 5.0
    assert [round(sample_stamp, 3) for sample_stamp, _, _ in samples] == [5.0, 5.02, 5.04]
    assert all(palm is not None and 'cube' in objects for _, palm, objects in samples)


def test_a_recording_from_a_past_start_keeps_the_samples_taken_since(ros_node):
    # A client that gets to the hold late records it from the palm's settle time: the
    # samples a read took meanwhile still count.
    with _client_with_clock_at_5_s(ros_node, 'test_late_recording_client') as (client, poses):
        for seconds in (4.98, 5.0, 5.02, 5.04):
            poses.publish(_poses(seconds))
            time.sleep(0.02)
        time.sleep(0.3)
        client.object_poses()       # takes the queued samples
        recorded = []
        recording = threading.Thread(target=lambda: recorded.append(
            client.record_poses(0.06, start=5.0)))
        recording.start()
        assert wait_until(lambda: client._recording is not None, 5.0)
        poses.publish(_poses(5.06))
        recording.join(timeout=10.0)
    assert recorded, 'record_poses did not end with the sample stamped at its end'
    start, samples = recorded[0]
    assert start == 5.0
    assert [round(sample_stamp, 3) for sample_stamp, _, _ in samples] == [5.0, 5.02, 5.04, 5.06]


def test_a_late_recording_keeps_its_window_after_more_than_2_s_of_samples(ros_node):
    # A client that lagged took 3 s of samples at once before its recording began: the
    # hold's first samples must still be there, or a Hanoi move judges a hold on none.
    with _client_with_clock_at_5_s(ros_node, 'test_lagging_client') as (client, poses):
        stamps = [5.0 + 0.02 * k for k in range(151)]
        for seconds in stamps:
            poses.publish(_poses(seconds))
            time.sleep(0.002)
        assert wait_until(lambda: client.object_poses() and client._object_stamp >= 8.0, 5.0)
        start, samples = client.record_poses(0.1, start=5.0, wall_timeout=5.0)
    assert start == 5.0
    assert [round(sample_stamp, 3) for sample_stamp, _, _ in samples] == \
        [5.0, 5.02, 5.04, 5.06, 5.08, 5.1]


def test_a_recording_whose_first_samples_are_gone_is_an_error(ros_node):
    with _client_with_clock_at_5_s(ros_node, 'test_lost_recording_client') as (client, poses):
        for seconds in (30.0, 30.02):
            poses.publish(_poses(seconds))
            time.sleep(0.02)
        assert wait_until(lambda: client.object_poses() and client._object_stamp >= 30.0, 5.0)
        with pytest.raises(NodeError, match=r'the poses of 5.00-30.0\d s of sim time are lost'):
            client.record_poses(1.0, start=5.0, wall_timeout=5.0)


def test_joint_and_contact_reads_take_the_first_message_stamped_since_the_call(ros_node):
    clock = ros_node.create_publisher(Clock, '/clock', 10)
    joints = ros_node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
    contacts = ros_node.create_publisher(ContactState, '/hand/contacts', qos_profile_sensor_data)
    joint_msg = JointState(name=['r_index_proximal', 'r_index_distal'], position=[0.1, 0.2])
    contact_msg = ContactState(fingers=[FingerContact(finger='index', in_contact=True),
                                        FingerContact(finger='thumb', in_contact=False)])
    joint_msg.header.stamp = contact_msg.header.stamp = stamp(4.98)
    publishing = threading.Event()

    def publish():
        while not publishing.is_set():
            joints.publish(joint_msg)
            contacts.publish(contact_msg)
            time.sleep(0.01)

    client = NodeClient('test_reads_client')
    streams = threading.Thread(target=publish)
    streams.start()
    try:
        def clock_at_5_s() -> bool:
            clock.publish(Clock(clock=stamp(5.0)))
            return client.now() == 5.0

        assert wait_until(clock_at_5_s, 10.0)
        # The spinning node takes no stream, /clock included: their readers belong to a
        # node of their own that no executor spins.
        assert not list(client.node.subscriptions)
        read = []
        reading = threading.Thread(target=lambda: read.append(
            (client.joint_positions(), client.fingers_in_contact())))
        reading.start()
        time.sleep(0.3)
        assert not read, 'a read returned a sample stamped before it began'
        contact_msg.fingers[1].in_contact = True
        joint_msg.position = [0.3, 0.4]
        joint_msg.header.stamp = contact_msg.header.stamp = stamp(5.0)
        reading.join(timeout=10.0)
        assert read == [({'r_index_proximal': 0.3, 'r_index_distal': 0.4}, ('index', 'thumb'))]
        contact_msg.stale = True
        assert client.fingers_in_contact() == ()
    finally:
        publishing.set()
        streams.join()
        client.close()


def test_a_move_waits_for_the_palm_to_arrive_then_settle_by_the_stamps(ros_node):
    # The client's clock says nothing here: only the samples of the palm rising to
    # 0.05 m, arriving (within 3 mm) at 2.04 s, and the settle 0.1 s later end the wait.
    poses = ros_node.create_publisher(ObjectPoses, '/sim/object_poses', qos_profile_sensor_data)
    client = NodeClient('test_arrival_client')
    done = threading.Event()
    try:
        assert wait_until(lambda: poses.get_subscription_count() > 0, 10.0)
        settled = []
        waiting = threading.Thread(target=lambda: (settled.append(client.wait_palm_settled(
            DemoPose.of([0.0, 0.0, 0.05]), 0.003, 0.02, 0.1)), done.set()))
        waiting.start()
        for step, palm_z in enumerate((0.0, 0.02, 0.04, 0.048, 0.05, 0.05, 0.05, 0.05)):
            poses.publish(_poses(1.98 + 0.02 * step, palm_z))
            time.sleep(0.05)
            assert not done.is_set(), f'ended after the sample of {1.98 + 0.02 * step:.2f} s'
        poses.publish(_poses(2.14, 0.05))
        assert wait_until(done.is_set, 10.0), 'still waiting after the sample of 2.14 s'
        waiting.join(timeout=10.0)
        assert settled == [pytest.approx(2.14)]     # the settle time, for a recording
    finally:
        client.close()


def test_parameters_are_set_through_the_node_s_service_and_a_refusal_names_its_reason(
        ros_node):
    ros_node.declare_parameter('lockstep', True)
    ros_node.declare_parameter('real_time_factor', 1.0)
    ros_node.add_on_set_parameters_callback(lambda parameters: SetParametersResult(
        successful=all(p.value >= 0.0 for p in parameters if p.name == 'real_time_factor'),
        reason='must be >= 0'))
    client = NodeClient('test_parameter_client')
    try:
        client.set_parameters(ros_node.get_name(), {'lockstep': False, 'real_time_factor': 0.0})
        assert client.parameters(ros_node.get_name(), ['lockstep', 'real_time_factor']) == {
            'lockstep': False, 'real_time_factor': 0.0}
        with pytest.raises(NodeError, match=r'refused real_time_factor = -1.0: must be >= 0'):
            client.set_parameters(ros_node.get_name(), {'real_time_factor': -1.0})
        assert ros_node.get_parameter('real_time_factor').value == 0.0
    finally:
        client.close()


def test_a_late_client_sees_the_palm_arrive_at_the_first_sample_there(ros_node):
    # Samples of the palm rising, arriving at 2.04 s, all queued before the client looks:
    # it takes them at once, and the settle time is still 2.04 + 0.1 s, not its own.
    poses = ros_node.create_publisher(ObjectPoses, '/sim/object_poses', qos_profile_sensor_data)
    client = NodeClient('test_late_arrival_client')
    try:
        assert wait_until(lambda: poses.get_subscription_count() > 0, 10.0)
        heights = (0.0, 0.02, 0.04, 0.048, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05)
        for step, palm_z in enumerate(heights):
            poses.publish(_poses(1.98 + 0.02 * step, palm_z))
            time.sleep(0.02)
        time.sleep(0.3)
        settled = client.wait_palm_settled(DemoPose.of([0.0, 0.0, 0.05]), 0.003, 0.02, 0.1,
                                           wall_timeout=5.0)
    finally:
        client.close()
    assert settled == pytest.approx(2.14)

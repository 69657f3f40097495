"""recorder_node and foxglove_bridge_node beside a real grasp.

The real hand_sim, contact_evaluator, grasp_controller and planner run a planned grasp
of the cube to HOLD while recorder_node writes a ros2 bag and foxglove_bridge_node
serves the streams to a WebSocket client of the test. The bag is then read with the
independent `rosbags` library; the client speaks Foxglove's protocol with `websockets`.
"""

import json
import pathlib
import struct
import threading
import time

from harness import send_goal, wait_for_message, wait_for_result
from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_interfaces.msg import ContactState
from icub_hand_description import load_hand
import pytest
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from std_msgs.msg import Float64MultiArray, UInt32
from websockets.sync.client import connect
import yaml

HAND = load_hand()
COUNTER_TOPIC = '/test/counter'
COUNTER_MESSAGES = 200
GRAPH_TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/hand/motor_states': 'sensor_msgs/msg/JointState',
    '/hand/tactile': 'icub_grasp_interfaces/msg/TactileArray',
    '/hand/contacts': 'icub_grasp_interfaces/msg/ContactState',
    '/hand/position_commands': 'std_msgs/msg/Float64MultiArray',
    '/sim/object_poses': 'icub_grasp_interfaces/msg/ObjectPoses',
    '/grasp_controller/status': 'std_msgs/msg/String',
    '/planner/markers': 'visualization_msgs/msg/MarkerArray',
    '/plan_grasp/_action/feedback': 'icub_grasp_interfaces/action/PlanGrasp_FeedbackMessage',
    '/plan_grasp/_action/status': 'action_msgs/msg/GoalStatusArray',
    '/execute_grasp/_action/feedback':
        'icub_grasp_interfaces/action/ExecuteGrasp_FeedbackMessage',
    '/execute_grasp/_action/status': 'action_msgs/msg/GoalStatusArray',
}
SCENE_CHANNELS = ('/scene/transforms', '/scene/hand', '/scene/taxels', '/scene/objects',
                  '/scene/desired_forces')
SUBPROTOCOL = 'foxglove.sdk.v1'
TACTILE_PERIOD_NS = 20_000_000       # 50 Hz of sim time
STATUS_SUCCEEDED = 4


class FoxgloveClient:
    """Connects, subscribes to every advertised channel, counts messages per topic."""

    def __init__(self, socket):
        self.socket = socket
        self.channels = {}               # id -> advertised channel
        self.received = {}               # topic -> [payload, ...]
        self.server_info = None
        self._subscriptions = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            try:
                message = self.socket.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:            # the server closed the connection
                return
            if isinstance(message, bytes):
                opcode, subscription = message[0], struct.unpack_from('<I', message, 1)[0]
                if opcode == 1 and subscription in self._subscriptions:
                    topic = self._subscriptions[subscription]
                    self.received.setdefault(topic, []).append(message[13:])
                continue
            data = json.loads(message)
            if data['op'] == 'serverInfo':
                self.server_info = data
            elif data['op'] == 'advertise':
                new = []
                for channel in data['channels']:
                    self.channels[channel['id']] = channel
                    subscription = len(self._subscriptions) + 1
                    self._subscriptions[subscription] = channel['topic']
                    new.append({'id': subscription, 'channelId': channel['id']})
                self.socket.send(json.dumps({'op': 'subscribe', 'subscriptions': new}))

    def topics(self) -> dict:
        """Advertised topic -> channel."""
        return {c['topic']: c for c in self.channels.values()}

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2.0)


def _nominal_palm_pose(preset):
    position, orientation = preset.palm_pose([0.0, 0.0, preset.height / 2.0])
    return position.tolist(), list(orientation)


def _warm_up(client):
    """The first goal response can be lost while DDS still matches the response channel."""
    for _ in range(10):
        try:
            outcome = wait_for_result(send_goal(client, ExecuteGrasp.Goal(), 1.0), 1.0)
            assert outcome.result.message.startswith('invalid goal: ')
            return
        except TimeoutError:
            continue
    raise TimeoutError('the goal service never answered')


def _listening_addresses(port: int) -> list[str]:
    """Local addresses of TCP sockets listening on port (from /proc/net/tcp*)."""
    found = []
    for table in ('tcp', 'tcp6'):
        path = pathlib.Path(f'/proc/net/{table}')
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, hex_port = fields[1].rsplit(':', 1)
            if int(hex_port, 16) == port and fields[3] == '0A':     # 0A: LISTEN
                found.append(address)
    return found


@pytest.mark.timeout(180)
def test_a_grasp_recorded_to_a_bag_and_served_to_foxglove(ros_node, launch, tmp_path):
    from icub_grasp_planner.objects import preset
    cube = preset('cube')
    position, orientation = _nominal_palm_pose(cube)
    launch('icub_hand_sim', 'hand_sim_node', parameters={
        'use_sim_time': True, 'real_time_factor': 1.0, 'lockstep': True,
        'initial_scene': 'scene_cube', 'initial_base_position': position,
        'initial_base_orientation': orientation})
    launch('icub_contact_evaluator', 'contact_evaluator_node', parameters={'use_sim_time': True})
    controller = launch('icub_grasp_controller', 'grasp_controller_node',
                        parameters={'use_sim_time': True, 'contacts_timeout': 0.5})
    launch('icub_grasp_planner', 'planner_node', parameters={'use_sim_time': True})
    bag = tmp_path / 'grasp_bag'
    topics = list(GRAPH_TOPICS) + [COUNTER_TOPIC]
    recorder = launch('icub_grasp_recorder', 'recorder_node', parameters={
        'output': str(bag), 'topics': topics})
    bridge = launch('icub_grasp_recorder', 'foxglove_bridge_node', parameters={
        'port': 0, 'topics': topics})
    counter = ros_node.create_publisher(UInt32, COUNTER_TOPIC, QoSProfile(
        depth=COUNTER_MESSAGES, reliability=ReliabilityPolicy.RELIABLE))
    assert controller.wait_for_log('grasp_controller ready', timeout=30.0)
    assert wait_for_message(ros_node, ContactState, '/hand/contacts', timeout=30.0,
                            predicate=lambda m: not m.stale and m.header.stamp.sec >= 1)
    assert wait_for_message(ros_node, Float64MultiArray, '/hand/position_commands',
                            timeout=30.0, qos=10) is not None
    assert bridge.wait_for_log('foxglove_bridge ready on ws://127.0.0.1:', timeout=30.0)
    port = int(bridge.log_text().split('foxglove_bridge ready on ws://127.0.0.1:')[1].split()[0])
    # bound to the loopback interface only: no other interface accepts a connection
    assert _listening_addresses(port) == ['0100007F'], _listening_addresses(port)
    with connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL], open_timeout=10) as socket:
        foxglove = FoxgloveClient(socket)
        grasp_id = _grasp(ros_node, recorder, counter, cube)
        assert recorder.stop() == 0
        foxglove_topics = foxglove.topics()
        received = dict(foxglove.received)
        foxglove.close()
    assert socket.subprotocol == SUBPROTOCOL
    assert 'bag closed' in recorder.log_text()
    _check_bag(bag, grasp_id)
    _check_bridge(foxglove_topics, received)


def _grasp(ros_node, recorder, counter, cube) -> bytes:
    """Plan and execute a grasp of the cube to HOLD while the counter topic is published.

    Returns the grasp goal's id.
    """
    from icub_grasp_planner.conversions import goal_from_preset

    execute = ActionClient(ros_node, ExecuteGrasp, '/execute_grasp')
    assert execute.wait_for_server(timeout_sec=10.0)
    _warm_up(execute)
    plan = ActionClient(ros_node, PlanGrasp, '/plan_grasp')
    assert plan.wait_for_server(timeout_sec=30.0)
    # The recorder subscribes to a topic once it sees its publisher: wait for all of them
    # (the planner's markers and feedback appear with the first plan, recorded latched /
    # from the first feedback on since the recorder looks every 0.2 s).
    assert recorder.wait_for_log(f'recording {COUNTER_TOPIC}', timeout=20.0)
    for index in range(COUNTER_MESSAGES):
        counter.publish(UInt32(data=index))
        time.sleep(0.002)
    planned = wait_for_result(send_goal(plan, goal_from_preset(cube, time_budget=10.0), 10.0),
                              60.0)
    assert len(planned.result.trajectory.points) > 1, planned.result.error_msg
    goal = ExecuteGrasp.Goal(trajectory=planned.result.trajectory,
                             strategy=ExecuteGrasp.Goal.PLANNED)
    grasp = wait_for_result(send_goal(execute, goal, 10.0), 60.0)
    result = grasp.result
    assert result.success, result.message
    assert recorder.wait_for_log('recording all 13 topics', timeout=10.0), recorder.log_text()
    time.sleep(1.0)        # the last status and feedback reach both nodes; the scene ticks
    return bytes(grasp.goal_handle.goal_id.uuid)


def _check_bag(bag, grasp_id: bytes):
    """The bag read by rosbags: topics, types, counts, order, and decoded messages."""
    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata['relative_file_paths'] == ['grasp_bag_0.mcap']
    expected_types = dict(GRAPH_TOPICS, **{COUNTER_TOPIC: 'std_msgs/msg/UInt32'})
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == expected_types
        counts = {c.topic: c.msgcount for c in reader.connections}
        messages = {topic: [] for topic in types}
        stamps = {topic: [] for topic in types}
        for connection, stamp, raw in reader.messages():
            messages[connection.topic].append(reader.deserialize(raw, connection.msgtype))
            stamps[connection.topic].append(stamp)
    assert all(count > 0 for count in counts.values()), counts
    assert {t: len(m) for t, m in messages.items()} == counts
    for topic, times in stamps.items():
        assert times == sorted(times), topic
    assert [m.data for m in messages[COUNTER_TOPIC]] == list(range(COUNTER_MESSAGES))
    # the best-effort 50 Hz stream lost nothing between its first and last recorded sample
    tactile_ns = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                  for m in messages['/hand/tactile']]
    assert len(tactile_ns) == (tactile_ns[-1] - tactile_ns[0]) // TACTILE_PERIOD_NS + 1
    assert len(tactile_ns) > 100
    state = messages['/joint_states'][-1]
    assert list(state.name) == list(HAND.joint_names)
    assert len(state.position) == len(HAND.joint_names) and state.header.stamp.sec >= 1
    tactile = messages['/hand/tactile'][-1]
    assert list(tactile.finger_names) == list(HAND.finger_names)
    assert tactile.taxels_per_finger == 12 and len(tactile.values) == 36
    assert max(tactile.values) > 0                        # holding: the pads are loaded
    assert any(s.data.startswith('HOLD') for s in messages['/grasp_controller/status'])
    # the warm-up goals ended ABORTED, the grasp SUCCEEDED
    final = {bytes(s.goal_info.goal_id.uuid): s.status
             for s in messages['/execute_grasp/_action/status'][-1].status_list}
    assert final[grasp_id] == STATUS_SUCCEEDED
    feedback = messages['/execute_grasp/_action/feedback'][-1]
    assert feedback.feedback.phase == ExecuteGrasp.Feedback.HOLD
    assert len(messages['/planner/markers'][-1].markers) > 0
    poses = messages['/sim/object_poses'][-1]
    assert list(poses.object_ids) == ['hand_base', 'cube']



def _check_bridge(foxglove_topics, received):
    """Every stream and scene channel advertised, each sent at least once."""
    expected_types = dict(GRAPH_TOPICS, **{COUNTER_TOPIC: 'std_msgs/msg/UInt32'})
    for topic, type_name in expected_types.items():
        channel = foxglove_topics[topic]
        assert (channel['encoding'], channel['schemaName'], channel['schemaEncoding']) == (
            'cdr', type_name, 'ros2msg'), channel
    assert set(SCENE_CHANNELS) <= set(foxglove_topics)
    missing = [t for t in list(expected_types) + list(SCENE_CHANNELS) if not received.get(t)]
    assert not missing, (missing, {t: len(p) for t, p in received.items()})
    desired = json.loads(received['/scene/desired_forces'][-1])
    assert desired['thumb'] == 2 * desired['index'] > 0          # thumb_force_ratio 2
    # a forwarded message decodes, with rosbags, from the schema the server advertised
    channel = foxglove_topics['/joint_states']
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(channel['schema'].split('=' * 80)[0],
                                      'sensor_msgs/msg/JointState'))
    state = store.deserialize_cdr(received['/joint_states'][-1], 'sensor_msgs/msg/JointState')
    assert list(state.name) == list(HAND.joint_names) and len(state.position) == 11

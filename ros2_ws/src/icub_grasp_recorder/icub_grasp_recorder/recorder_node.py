"""recorder_node: the graph's streams into a ros2 bag (MCAP), like ``ros2 bag record``.

Each topic of ``topics`` is subscribed once a publisher of it is discovered (checked
every ``discovery_period_s``), with its type from the graph and a QoS that matches every
publisher (reliable when all offer reliable, transient local when all offer it), as
rosbag2 adapts its QoS. Messages are taken serialized (``raw=True``) and written as
they came, stamped with the middleware's receive time (the publish time beside it).
On SIGINT or SIGTERM run_node destroys the node, which closes the bag: every message
taken before is in a readable file.
"""

import datetime
import importlib
import pathlib
import threading
import time

from icub_node_runner import run_node
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from icub_grasp_recorder.bag import BagWriter, qos_profile
from icub_grasp_recorder.definitions import DefinitionError, split_type

DEFAULT_TOPICS = [
    '/joint_states', '/hand/motor_states', '/hand/tactile', '/hand/contacts',
    '/hand/position_commands', '/hand/base_pose_command', '/sim/object_poses',
    '/grasp_controller/status', '/planner/markers',
    '/plan_grasp/_action/feedback', '/plan_grasp/_action/status',
    '/execute_grasp/_action/feedback', '/execute_grasp/_action/status',
]
_DEPTH = 100   # messages a subscription queues: a slow write must not drop a burst

PARAMETERS = {
    'output': ('', "bag folder to create; '' = bag_<date>-<time> in the working directory"),
    'topics': (DEFAULT_TOPICS, 'topics to record (hidden action topics included)'),
    'max_bag_size': (0, 'bytes after which the bag is split into a new file; 0 = no split'),
    'compression': (True, 'zstd-compress the MCAP chunks'),
    'discovery_period_s': (0.2, 'period of the look-up of publishers, wall s'),
}


def message_class(type_name: str):
    """The Python class of 'pkg/msg/Type' or of an action part 'pkg/action/A_Feedback...'."""
    package, kind, name = split_type(type_name)
    module = importlib.import_module(f'{package}.{kind}')
    if kind == 'action' and '_' in name:
        action, part = name.split('_', 1)
        return getattr(getattr(module, action).Impl, part)
    return getattr(module, name)


def _policy_name(policy) -> str:
    return policy.name.lower()


def _offered(endpoints) -> list[dict]:
    return [qos_profile(reliability=_policy_name(e.qos_profile.reliability),
                        durability=_policy_name(e.qos_profile.durability),
                        history=_policy_name(e.qos_profile.history),
                        depth=e.qos_profile.depth)
            for e in endpoints]


def _matching_qos(endpoints) -> QoSProfile:
    """The QoS that receives from every publisher: the weakest promise among them."""
    reliable = all(e.qos_profile.reliability == ReliabilityPolicy.RELIABLE for e in endpoints)
    latched = all(e.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                  for e in endpoints)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                    else DurabilityPolicy.VOLATILE))


def default_output(now: datetime.datetime) -> str:
    """The bag folder name when none is given: bag_<YYYYmmdd-HHMMSS>."""
    return f'bag_{now:%Y%m%d-%H%M%S}'


class RecorderNode(Node):
    """Subscribes to the configured topics as they appear and writes a ros2 bag."""

    def __init__(self):
        super().__init__('recorder')
        for name, (default, description) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=description))
        value = {name: self.get_parameter(name).value for name in PARAMETERS}
        if value['discovery_period_s'] <= 0.0:
            raise ValueError(f"discovery_period_s must be > 0, got {value['discovery_period_s']}")
        output = value['output'] or default_output(datetime.datetime.now())
        self._lock = threading.Lock()     # a write and the closing at shutdown
        self._bag = BagWriter(pathlib.Path(output).absolute(), value['max_bag_size'],
                              value['compression'])
        self._wanted = list(dict.fromkeys(value['topics']))
        self._streams = {}
        self._refused = set()
        self.create_timer(value['discovery_period_s'], self._discover,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recorder ready: {self._bag.folder}')
        self._discover()

    def _discover(self) -> None:
        missing = [t for t in self._wanted if t not in self._streams
                   and t not in self._refused]
        if not missing:
            return
        types = dict(self.get_topic_names_and_types())
        for topic in missing:
            if topic not in types:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            type_name = types[topic][0]
            try:
                msg_type = message_class(type_name)
                with self._lock:
                    self._bag.add_topic(topic, type_name, _offered(publishers))
            except (DefinitionError, ImportError, AttributeError) as error:
                self._refused.add(topic)
                self.get_logger().error(f'not recording {topic} ({type_name}): {error}')
                continue
            self._streams[topic] = self.create_subscription(
                msg_type, topic, self._writer_for(topic), _matching_qos(publishers), raw=True)
            self.get_logger().info(f'recording {topic} ({type_name})')
        if len(self._streams) + len(self._refused) == len(self._wanted):
            self.get_logger().info(f'recording all {len(self._streams)} topics')

    def _writer_for(self, topic: str):
        bag, lock = self._bag, self._lock

        def write(data: bytes, info) -> None:
            received = info.get('received_timestamp') or time.time_ns()
            with lock:
                if not bag.closed:
                    bag.write(topic, data, received, info.get('source_timestamp') or received)
        return write

    def destroy_node(self) -> None:
        """Destroy the subscriptions, then close the bag (its last file and metadata)."""
        for subscription in self._streams.values():
            self.destroy_subscription(subscription)
        with self._lock:
            self._bag.close()
        count = sum(t.message_count for t in self._bag.topics.values())
        self.get_logger().info(f'bag closed: {self._bag.folder} ({count} messages, '
                               f'{time.process_time():.2f} s of CPU)')
        super().destroy_node()


def main(args=None):
    """Run recorder_node until SIGINT or SIGTERM."""
    run_node(RecorderNode, args)

"""recorder_node: the graph's streams into a ros2 bag (MCAP), like ``ros2 bag record``.

Each topic of ``topics`` is subscribed once a publisher of it is discovered (checked
every ``discovery_period_s``), with its type from the graph and a QoS that matches every
publisher (reliable when all offer reliable, transient local when all offer it), as
rosbag2 adapts its QoS. Messages are taken serialized, in batches every
``drain_period_s`` (streams.py says why), and written oldest first, stamped with the
middleware's receive time (the publish time beside it). On SIGINT or SIGTERM run_node
destroys the node, which takes what is still held and closes the bag: every message
received before is in a readable file.
"""

import datetime
import pathlib
import time

from icub_node_runner import run_node
from icub_node_runner.parameters import declare
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from icub_grasp_recorder.bag import BagWriter
from icub_grasp_recorder.definitions import DefinitionError
from icub_grasp_recorder.parameters import RecorderParameters
from icub_grasp_recorder.streams import Streams




def default_output(now: datetime.datetime) -> str:
    """The bag folder name when none is given: bag_<YYYYmmdd-HHMMSS>."""
    return f'bag_{now:%Y%m%d-%H%M%S}'


class RecorderNode(Node):
    """Subscribes to the configured topics as they appear and writes a ros2 bag."""

    def __init__(self):
        super().__init__('recorder')
        params = declare(self, RecorderParameters)
        output = params.output or default_output(datetime.datetime.now())
        self._bag = BagWriter(pathlib.Path(output).absolute(), params.max_bag_size,
                              params.compression)
        self._streams = Streams(self, params.topics)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(params.discovery_period_s, self._discover, clock=steady)
        self.create_timer(params.drain_period_s, self._drain, clock=steady)
        self.get_logger().info(f'recorder ready: {self._bag.folder}')
        self._discover()

    def _discover(self) -> None:
        if self._streams.complete:
            return
        refused = set(self._streams.refused)
        for topic, type_name, offered in self._streams.discover():
            try:
                self._bag.add_topic(topic, type_name, offered)
            except DefinitionError as error:
                self._streams.refused[topic] = str(error)
                continue
            self.get_logger().info(f'recording {topic} ({type_name})')
        for topic in set(self._streams.refused) - refused:
            self.get_logger().error(f'not recording {topic}: {self._streams.refused[topic]}')
        if self._streams.complete:
            self.get_logger().info(f'recording all {len(self._bag.topics)} topics')

    def _drain(self) -> None:
        for received, topic, data, sent in self._streams.take_all():
            if topic in self._bag.topics:
                self._bag.write(topic, data, received, sent)

    def destroy_node(self) -> None:
        """Write what is still held, close the bag (last file, metadata), destroy the node."""
        self._drain()
        self._streams.destroy()
        self._bag.close()
        count = sum(t.message_count for t in self._bag.topics.values())
        self.get_logger().info(f'bag closed: {self._bag.folder} ({count} messages, '
                               f'{time.process_time():.2f} s of CPU)')
        super().destroy_node()


def main(args=None):
    """Run recorder_node until SIGINT or SIGTERM."""
    run_node(RecorderNode, args)

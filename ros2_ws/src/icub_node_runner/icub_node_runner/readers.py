"""Topic readers taken on demand: DDS holds a topic's newest samples until Python asks.

A reader's subscription belongs to a node that no executor spins (``reader_node``), so
its samples never wake an executor nor run a callback. For a stream that a node needs
only at another callback's pace (the joint states at each tactile sample, say) this
saves the executor's wake-up and dispatch of every message; the sample itself is
converted to Python only when taken.
"""

from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile


def reader_node(owner: str) -> Node:
    """A node for the readers of node owner: '<owner>_readers', no parameter services."""
    return Node(f'{owner}_readers', start_parameter_services=False)


class TopicReader:
    """The samples of one topic, sensor-data QoS, the newest depth of them held by DDS."""

    def __init__(self, node: Node, msg_type, topic: str, depth: int = 1):
        """node: from reader_node, never spun; depth: samples held untaken (KEEP_LAST)."""
        qos = QoSProfile(depth=depth, reliability=qos_profile_sensor_data.reliability,
                         durability=qos_profile_sensor_data.durability)
        self._subscription = node.create_subscription(msg_type, topic, lambda _: None, qos)

    def take(self):
        """The oldest sample held, taken from the reader, or None."""
        subscription = self._subscription
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        return None if taken is None else taken[0]

    def take_newest(self):
        """The newest sample held (older ones taken and dropped), or None."""
        newest = None
        while (msg := self.take()) is not None:
            newest = msg
        return newest

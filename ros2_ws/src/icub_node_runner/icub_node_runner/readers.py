"""Topic readers taken on demand: DDS holds a topic's newest samples until Python asks.

A reader's subscription belongs to a node that no executor spins (``reader_node``), so
its samples never wake an executor nor run a callback. For a stream that a node needs
only at another callback's pace (the joint states at each tactile sample, say) this
saves the executor's wake-up and dispatch of every message; the sample itself is
converted to Python only when taken. A thread of the node's own can also wait for a
sample (``wait``): it then takes the stream without the executor's wake-up and its
hand-over to that thread.
"""

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy


def reader_node(owner: str) -> Node:
    """A node for the readers of node owner: '<owner>_readers', no parameter services."""
    return Node(f'{owner}_readers', start_parameter_services=False)


class TopicReader:
    """The samples of one topic, sensor-data QoS, the newest depth of them held by DDS."""

    def __init__(self, node: Node, msg_type, topic: str, depth: int = 1,
                 reliable: bool = False):
        """node: from reader_node, never spun; depth: samples held untaken (KEEP_LAST).

        reliable: RELIABLE instead of sensor data's BEST_EFFORT (for commands).
        """
        reliability = (ReliabilityPolicy.RELIABLE if reliable
                       else qos_profile_sensor_data.reliability)
        qos = QoSProfile(depth=depth, reliability=reliability,
                         durability=qos_profile_sensor_data.durability)
        self._subscription = node.create_subscription(msg_type, topic, lambda _: None, qos)
        self._context = node.context
        self._wait_set = None

    def take(self):
        """The oldest sample held, taken from the reader, or None."""
        subscription = self._subscription
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        return None if taken is None else taken[0]

    def wait(self, timeout_s: float) -> bool:
        """Block until a sample is held (True) or timeout_s s have passed (False).

        For one thread at a time; the sample stays held until taken.
        """
        subscription = self._subscription
        if self._wait_set is None:
            self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self._context.handle)
        with self._context.handle, subscription.handle:
            self._wait_set.clear_entities()
            self._wait_set.add_subscription(subscription.handle)
            self._wait_set.wait(max(0, int(timeout_s * 1e9)))
            return subscription.handle.pointer in self._wait_set.get_ready_entities(
                'subscription')

    def take_newest(self):
        """The newest sample held (older ones taken and dropped), or None."""
        newest = None
        while (msg := self.take()) is not None:
            newest = msg
        return newest

"""The recorded topics, discovered as they appear and taken in batches, serialized.

The streams run at up to 50 Hz of sim time, which in the jobs' free-running loop is
several hundred messages per second per topic: woken by each of them, an executor
costs the recorder about as much CPU as a loop node. Here the subscriptions belong to a
node that no executor spins (``icub_node_runner.readers.reader_node``); DDS holds each
topic's samples (``DEPTH`` of them) until ``take_all`` drains every topic at once, one
wake-up per drain period for the lot.
"""

import importlib
import time

from icub_node_runner.readers import reader_node
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from icub_grasp_recorder.bag import qos_profile
from icub_grasp_recorder.definitions import DefinitionError, split_type

# Samples DDS holds per topic between two drains: 2 s of a 500 Hz stream.
DEPTH = 1000


def message_class(type_name: str):
    """The Python class of 'pkg/msg/Type' or of an action part 'pkg/action/A_Feedback...'."""
    package, kind, name = split_type(type_name)
    module = importlib.import_module(f'{package}.{kind}')
    if kind == 'action' and '_' in name:
        action, part = name.split('_', 1)
        return getattr(getattr(module, action).Impl, part)
    return getattr(module, name)


def offered_profiles(endpoints) -> list[dict]:
    """The publishers' QoS profiles as metadata.yaml lists them."""
    return [qos_profile(reliability=e.qos_profile.reliability.name.lower(),
                        durability=e.qos_profile.durability.name.lower(),
                        history=e.qos_profile.history.name.lower(),
                        depth=e.qos_profile.depth)
            for e in endpoints]


def matching_qos(endpoints, depth: int = DEPTH) -> QoSProfile:
    """The QoS that receives from every publisher: the weakest promise among them."""
    reliable = all(e.qos_profile.reliability == ReliabilityPolicy.RELIABLE for e in endpoints)
    latched = all(e.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                  for e in endpoints)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                    else DurabilityPolicy.VOLATILE))


class Streams:
    """Subscribes to wanted topics once they have a publisher; takes their samples raw."""

    def __init__(self, owner: Node, topics):
        """owner: the node whose graph view finds the publishers; topics: names wanted."""
        self._owner = owner
        self._readers = reader_node(owner.get_name())
        self.wanted = list(dict.fromkeys(topics))
        self.subscriptions = {}          # topic -> subscription
        self.types = {}                  # topic -> type name
        self.refused = {}                # topic -> reason

    @property
    def complete(self) -> bool:
        """True once every wanted topic is subscribed or refused."""
        return len(self.subscriptions) + len(self.refused) == len(self.wanted)

    def discover(self) -> list[tuple[str, str, list]]:
        """Subscribe to the wanted topics that have appeared: [(topic, type, offered QoS)].

        A topic whose type has no Python class is refused (see ``refused``).
        """
        missing = [t for t in self.wanted if t not in self.subscriptions
                   and t not in self.refused]
        if not missing:
            return []
        types = dict(self._owner.get_topic_names_and_types())
        found = []
        for topic in missing:
            publishers = (self._owner.get_publishers_info_by_topic(topic)
                          if topic in types else [])
            if not publishers:
                continue
            type_name = types[topic][0]
            try:
                msg_type = message_class(type_name)
            except (DefinitionError, ImportError, AttributeError) as error:
                self.refused[topic] = f'{type_name}: {error}'
                continue
            self.subscriptions[topic] = self._readers.create_subscription(
                msg_type, topic, lambda *_: None, matching_qos(publishers), raw=True)
            self.types[topic] = type_name
            found.append((topic, type_name, offered_profiles(publishers)))
        return found

    def take_all(self) -> list[tuple[int, str, bytes, int]]:
        """Every held sample of every topic, oldest first: (receive ns, topic, CDR, sent ns)."""
        taken = []
        for topic, subscription in self.subscriptions.items():
            with subscription.handle:
                while (sample := subscription.handle.take_message(subscription.msg_type,
                                                                  True)) is not None:
                    data, info = sample
                    received = info.get('received_timestamp') or time.time_ns()
                    taken.append((received, topic, data,
                                  info.get('source_timestamp') or received))
        taken.sort(key=lambda sample: sample[0])
        return taken

    def destroy(self) -> None:
        """Destroy the subscriptions and their node."""
        for subscription in self.subscriptions.values():
            self._readers.destroy_subscription(subscription)
        self.subscriptions = {}
        self._readers.destroy_node()

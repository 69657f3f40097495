"""A ros2 bag writer in MCAP storage, without rclpy: the folder rosbag2 records.

The bag is a folder holding ``metadata.yaml`` (rosbag2's format version 9, the one of
Jazzy) and ``<name>_0.mcap``, ``<name>_1.mcap``, ... Each file is an MCAP file of the
``ros2`` profile: per topic a ``ros2msg`` schema (the complete message definition) and
a ``cdr`` channel whose metadata holds the offered QoS profiles and the type hash, as
rosbag2_storage_mcap writes them. A file is closed and the next one opened once it has
reached ``max_bag_size`` bytes (0: never), the split of ``ros2 bag record -b``.

Messages are serialized CDR bytes taken as they arrived (no decoding). ``close()``
finishes the open file (its summary and index) and writes the metadata; the metadata is
also rewritten at each split, so that a bag whose writer was killed still lists its
closed files.
"""

from dataclasses import dataclass, field
import os
import pathlib

from mcap.writer import CompressionType, Writer
import yaml

from icub_grasp_recorder.definitions import complete_definition, type_hash

METADATA_FILE = 'metadata.yaml'
BAG_FORMAT_VERSION = 9         # rosbag2's metadata version of Jazzy
ROS_DISTRO = 'jazzy'
# Bytes of messages per MCAP chunk: rosbag2_storage_mcap's default. A split bag uses
# smaller chunks so that its files end near max_bag_size (a file grows a chunk at a time).
DEFAULT_CHUNK_SIZE = 786432
_MIN_CHUNK_SIZE = 4096
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}   # rmw's "infinite" duration


def qos_profile(reliability: str = 'reliable', durability: str = 'volatile',
                history: str = 'unknown', depth: int = 0) -> dict:
    """One offered QoS profile as metadata.yaml v9 writes it (policy names in lower case)."""
    return {'history': history, 'depth': depth, 'reliability': reliability,
            'durability': durability, 'deadline': dict(_INFINITE),
            'lifespan': dict(_INFINITE), 'liveliness': 'automatic',
            'liveliness_lease_duration': dict(_INFINITE),
            'avoid_ros_namespace_conventions': False}


def _qos_text(profiles: list[dict]) -> str:
    return yaml.safe_dump(profiles, sort_keys=False).strip() if profiles else ''


@dataclass
class Topic:
    """A recorded topic: name, type, offered QoS and its message count."""

    name: str
    type: str
    offered_qos_profiles: list = field(default_factory=list)
    message_count: int = 0
    definition: str = ''
    hash: str = ''


@dataclass
class BagFile:
    """One storage file of the bag and the span of its messages (ns since the epoch)."""

    path: str
    start_ns: int | None = None
    end_ns: int | None = None
    message_count: int = 0

    def add(self, log_time_ns: int) -> None:
        """Count a message logged at log_time_ns."""
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns,
                                                                      log_time_ns)
        self.end_ns = log_time_ns if self.end_ns is None else max(self.end_ns, log_time_ns)
        self.message_count += 1

    def information(self) -> dict:
        """This file's entry in metadata.yaml's files."""
        return {'path': self.path,
                'starting_time': {'nanoseconds_since_epoch': self.start_ns or 0},
                'duration': {'nanoseconds': (self.end_ns or 0) - (self.start_ns or 0)},
                'message_count': self.message_count}


class BagWriter:
    """Writes serialized messages into a new ros2 bag folder, splitting it by size."""

    def __init__(self, folder: str | os.PathLike, max_bag_size: int = 0,
                 compression: bool = True):
        """Create the bag folder (it must not exist); max_bag_size in bytes, 0 = no split.

        compression: zstd-compress the MCAP chunks (rosbag2's 'zstd_fast' preset does the
        same); without it the file holds the raw CDR bytes.
        """
        if max_bag_size < 0:
            raise ValueError(f'max_bag_size must be >= 0 bytes, got {max_bag_size}')
        self.folder = pathlib.Path(folder)
        if self.folder.exists():
            raise ValueError(f'bag folder {str(self.folder)!r} exists already')
        self.folder.mkdir(parents=True)
        self.name = self.folder.name
        self.max_bag_size = int(max_bag_size)
        self._compression = CompressionType.ZSTD if compression else CompressionType.NONE
        self._chunk_size = (DEFAULT_CHUNK_SIZE if not max_bag_size else
                            max(_MIN_CHUNK_SIZE, min(DEFAULT_CHUNK_SIZE, max_bag_size // 8)))
        self.topics: dict[str, Topic] = {}
        self.files: list[BagFile] = []
        self._stream = None
        self._writer = None
        self._channels: dict[str, int] = {}
        self._open_file()

    def add_topic(self, name: str, type_name: str, offered_qos_profiles=()) -> Topic:
        """Register a topic of type 'pkg/msg/Type'; DefinitionError if it is not installed."""
        if name in self.topics:
            raise ValueError(f'topic {name!r} is registered already')
        topic = Topic(name=name, type=type_name,
                      offered_qos_profiles=list(offered_qos_profiles),
                      definition=complete_definition(type_name), hash=type_hash(type_name))
        self.topics[name] = topic
        self._register(topic)
        return topic

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message of a registered topic (times in ns since the epoch)."""
        if self._writer is None:
            raise ValueError('the bag is closed')
        entry = self.topics[topic]
        entry.message_count += 1
        self._writer.add_message(
            self._channels[topic], log_time=int(log_time_ns), data=bytes(data),
            publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns),
            sequence=entry.message_count)
        self.files[-1].add(int(log_time_ns))
        if self.max_bag_size and self._stream.tell() >= self.max_bag_size:
            self._close_file()
            self._write_metadata()
            self._open_file()

    @property
    def closed(self) -> bool:
        """True once close() has run."""
        return self._writer is None

    def close(self) -> None:
        """Finish the open file and write metadata.yaml; a second call does nothing."""
        if self._writer is None:
            return
        self._close_file()
        if not self.files[-1].message_count and len(self.files) > 1:
            # The split left an empty last file: rosbag2 does not list one either.
            os.remove(self.folder / self.files.pop().path)
        self._write_metadata()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def _open_file(self) -> None:
        bag_file = BagFile(path=f'{self.name}_{len(self.files)}.mcap')
        self.files.append(bag_file)
        self._stream = open(self.folder / bag_file.path, 'wb')
        self._writer = Writer(self._stream, chunk_size=self._chunk_size,
                              compression=self._compression)
        self._writer.start(profile='ros2', library='icub_grasp_recorder')
        self._channels = {}
        for topic in self.topics.values():
            self._register(topic)

    def _register(self, topic: Topic) -> None:
        schema = self._writer.register_schema(
            name=topic.type, encoding='ros2msg', data=topic.definition.encode())
        self._channels[topic.name] = self._writer.register_channel(
            topic=topic.name, message_encoding='cdr', schema_id=schema,
            metadata={'offered_qos_profiles': _qos_text(topic.offered_qos_profiles),
                      'topic_type_hash': topic.hash})

    def _close_file(self) -> None:
        self._writer.add_metadata('rosbag2', {
            'serialized_metadata': yaml.safe_dump(self._information(), sort_keys=False)})
        self._writer.finish()
        self._stream.close()
        self._writer = None
        self._stream = None

    def _information(self) -> dict:
        starts = [f.start_ns for f in self.files if f.start_ns is not None]
        ends = [f.end_ns for f in self.files if f.end_ns is not None]
        start = min(starts) if starts else 0
        return {
            'version': BAG_FORMAT_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': (max(ends) - start) if ends else 0},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': sum(f.message_count for f in self.files),
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.name, 'type': t.type,
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': t.offered_qos_profiles,
                                    'type_description_hash': t.hash},
                 'message_count': t.message_count}
                for t in self.topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [f.path for f in self.files],
            'files': [f.information() for f in self.files],
            'custom_data': None,
            'ros_distro': ROS_DISTRO,
        }

    def _write_metadata(self) -> None:
        text = yaml.safe_dump({'rosbag2_bagfile_information': self._information()},
                              sort_keys=False)
        temporary = self.folder / (METADATA_FILE + '.tmp')
        temporary.write_text(text)
        temporary.replace(self.folder / METADATA_FILE)   # never a half-written metadata.yaml

import pathlib

from icub_grasp_recorder.bag import BagWriter, METADATA_FILE, qos_profile
from icub_grasp_recorder.definitions import (complete_definition, DefinitionError, field_types,
                                             SEPARATOR, type_hash)
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, get_types_from_msg, Stores
import yaml

STORE = get_typestore(Stores.ROS2_JAZZY)
T0 = 1_766_000_000_000_000_000          # ns since the epoch
JOINT_STATE = 'sensor_msgs/msg/JointState'
TACTILE = 'icub_grasp_interfaces/msg/TactileArray'
FEEDBACK = 'icub_grasp_interfaces/action/PlanGrasp_FeedbackMessage'


def _store_with(type_name):
    """A typestore that knows type_name from the bag's own definition text."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for part in complete_definition(type_name).split(SEPARATOR + '\n'):
        if part.startswith('MSG: '):
            name, text = part[5:].split('\n', 1)
        else:
            name, text = type_name, part
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def _joint_state(index):
    msg = STORE.types[JOINT_STATE]
    header = STORE.types['std_msgs/msg/Header'](
        stamp=STORE.types['builtin_interfaces/msg/Time'](sec=index, nanosec=5), frame_id='palm')
    return STORE.serialize_cdr(msg(header=header, name=['a', 'b'],
                                   position=np.array([0.1 * index, -0.5]),
                                   velocity=np.array([], dtype=float),
                                   effort=np.array([], dtype=float)), JOINT_STATE)


def test_definitions_follow_rosbag2_encoding():
    text = complete_definition(JOINT_STATE)
    assert text.startswith('# This is a message that holds data')
    assert f'{SEPARATOR}\nMSG: std_msgs/msg/Header\n' in text
    assert text.count('MSG: builtin_interfaces/msg/Time\n') == 1
    assert type_hash(JOINT_STATE).startswith('RIHS01_')
    tactile = complete_definition(TACTILE)
    assert 'MSG: std_msgs/msg/Header' in tactile
    feedback = complete_definition(FEEDBACK)
    assert feedback.startswith('unique_identifier_msgs/UUID goal_id\n'
                               'icub_grasp_interfaces/action/PlanGrasp_Feedback feedback\n')
    assert 'MSG: icub_grasp_interfaces/action/PlanGrasp_Feedback\n' in feedback
    assert 'float64 best_coverage' in feedback
    assert type_hash(FEEDBACK).startswith('RIHS01_')


@pytest.mark.parametrize('line, expected', [
    ('float64[] position', []),
    ('string<=10 name', []),
    ('uint8 SUCCESS=0', []),
    ('FingerContact[3] fingers  # one per finger', ['pkg/msg/FingerContact']),
    ('geometry_msgs/Point[<=4] points', ['geometry_msgs/msg/Point']),
    ('Header header', ['std_msgs/msg/Header']),
    ('pkg/action/A_Feedback feedback', ['pkg/action/A_Feedback']),
    ('# builtin_interfaces/Time commented', []),
])
def test_field_types(line, expected):
    assert field_types(line, 'pkg') == expected


@pytest.mark.parametrize('type_name, reason', [
    ('std_msgs/String', 'is not a type name'),
    ('no_such_package/msg/X', "package 'no_such_package' is not installed"),
    ('std_msgs/msg/NoSuchType', 'no definition of std_msgs/msg/NoSuchType'),
])
def test_unknown_types_are_refused(type_name, reason):
    with pytest.raises(DefinitionError, match=reason):
        complete_definition(type_name)


def test_a_bag_reads_back_with_rosbags(tmp_path):
    folder = tmp_path / 'run'
    with BagWriter(folder) as bag:
        bag.add_topic('/joint_states', JOINT_STATE, [qos_profile('best_effort')])
        bag.add_topic('/status', 'std_msgs/msg/String')
        for index in range(20):
            bag.write('/joint_states', _joint_state(index), T0 + index * 20_000_000,
                      T0 + index * 20_000_000 - 1000)
            if index % 5 == 0:
                string = STORE.types['std_msgs/msg/String'](data=f'TOUCH: {index}')
                bag.write('/status', STORE.serialize_cdr(string, 'std_msgs/msg/String'),
                          T0 + index * 20_000_000 + 1)
    assert sorted(p.name for p in folder.iterdir()) == [METADATA_FILE, 'run_0.mcap']
    with AnyReader([folder]) as reader:
        assert {c.topic: (c.msgtype, c.msgcount) for c in reader.connections} == {
            '/joint_states': (JOINT_STATE, 20), '/status': ('std_msgs/msg/String', 4)}
        qos = [c for c in reader.connections if c.topic == '/joint_states'][0].ext
        assert qos.offered_qos_profiles[0].reliability.name == 'BEST_EFFORT'
        stamps, decoded = [], []
        for connection, stamp, raw in reader.messages():
            stamps.append(stamp)
            decoded.append((connection.topic, reader.deserialize(raw, connection.msgtype)))
    assert stamps == sorted(stamps) and stamps[0] == T0 and len(stamps) == 24
    topic, state = decoded[2]
    assert topic == '/joint_states'
    assert (state.header.stamp.sec, state.header.stamp.nanosec) == (1, 5)
    assert state.header.frame_id == 'palm' and state.name == ['a', 'b']
    assert state.position.tolist() == [0.1, -0.5]
    assert decoded[1][1].data == 'TOUCH: 0'
    metadata = yaml.safe_load((folder / METADATA_FILE).read_text())['rosbag2_bagfile_information']
    assert metadata['version'] == 9 and metadata['storage_identifier'] == 'mcap'
    assert metadata['message_count'] == 24
    assert metadata['duration']['nanoseconds'] == 19 * 20_000_000


def test_an_icub_type_decodes_with_mcap_ros2_from_its_stored_definition(tmp_path):
    store = _store_with(TACTILE)
    msg = store.types[TACTILE]
    header = store.types['std_msgs/msg/Header'](
        stamp=store.types['builtin_interfaces/msg/Time'](sec=3, nanosec=0), frame_id='')
    data = store.serialize_cdr(msg(header=header, finger_names=['thumb'],
                                   taxels_per_finger=12,
                                   values=np.arange(12, dtype=np.uint8)), TACTILE)
    with BagWriter(tmp_path / 'tactile') as bag:
        bag.add_topic('/hand/tactile', TACTILE)
        bag.write('/hand/tactile', data, T0)
    with open(tmp_path / 'tactile' / 'tactile_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        (_, channel, _, decoded), = list(reader.iter_decoded_messages())
    assert channel.metadata['topic_type_hash'] == type_hash(TACTILE)
    assert decoded.finger_names == ['thumb'] and list(decoded.values)[:3] == [0, 1, 2]


def test_a_bag_splits_by_size_and_keeps_every_message(tmp_path):
    folder = tmp_path / 'split'
    with BagWriter(folder, max_bag_size=20_000, compression=False) as bag:
        bag.add_topic('/joint_states', JOINT_STATE)
        for index in range(600):
            bag.write('/joint_states', _joint_state(index), T0 + index * 1000)
    files = sorted(p.name for p in folder.glob('*.mcap'))
    metadata = yaml.safe_load((folder / METADATA_FILE).read_text())['rosbag2_bagfile_information']
    assert len(files) >= 3 and metadata['relative_file_paths'] == sorted(
        files, key=lambda name: int(name.split('_')[-1].split('.')[0]))
    assert sum(f['message_count'] for f in metadata['files']) == 600
    for name in files[:-1]:
        size = (folder / name).stat().st_size
        assert 20_000 <= size < 20_000 + 8 * 4096, (name, size)
    with AnyReader([folder]) as reader:
        stamps = [stamp for _, stamp, _ in reader.messages()]
    assert stamps == [T0 + index * 1000 for index in range(600)]


def test_bad_use_is_refused(tmp_path):
    with pytest.raises(ValueError, match='max_bag_size must be >= 0 bytes, got -1'):
        BagWriter(tmp_path / 'a', max_bag_size=-1)
    (tmp_path / 'b').mkdir()
    with pytest.raises(ValueError, match='exists already'):
        BagWriter(tmp_path / 'b')
    bag = BagWriter(tmp_path / 'c')
    bag.add_topic('/s', 'std_msgs/msg/String')
    with pytest.raises(ValueError, match="topic '/s' is registered already"):
        bag.add_topic('/s', 'std_msgs/msg/String')
    bag.close()
    bag.close()
    assert bag.closed
    with pytest.raises(ValueError, match='the bag is closed'):
        bag.write('/s', b'', T0)
    with AnyReader([pathlib.Path(tmp_path / 'c')]) as reader:
        assert [c.topic for c in reader.connections] == ['/s']

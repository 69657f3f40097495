"""recorder_node's and foxglove_bridge_node's parameters: one place of their defaults."""

from dataclasses import dataclass

from icub_hand_description.schema import check_fields, parameter

# The graph's streams, the planner's markers and the actions' hidden topics.
DEFAULT_TOPICS = (
    '/joint_states', '/hand/motor_states', '/hand/tactile', '/hand/contacts',
    '/hand/position_commands', '/hand/base_pose_command', '/sim/object_poses',
    '/grasp_controller/status', '/planner/markers',
    '/plan_grasp/_action/feedback', '/plan_grasp/_action/status',
    '/execute_grasp/_action/feedback', '/execute_grasp/_action/status',
)
_POSITIVE = dict(gt=0.0, rule='positive')


@dataclass(frozen=True)
class RecorderParameters:
    """Every parameter of recorder_node; ValueError naming the first bad one."""

    output: str = parameter(
        '', "bag folder to create; '' = bag_<date>-<time> in the working directory")
    topics: tuple[str, ...] = parameter(
        DEFAULT_TOPICS, 'topics to record (hidden action topics included)')
    max_bag_size: int = parameter(
        268435456, 'size after which the bag is split into a new file; 0 = no split',
        unit='bytes', ge=0, rule='non-negative')
    compression: bool = parameter(True, 'zstd-compress the MCAP chunks')
    discovery_period_s: float = parameter(
        0.2, 'period of the look-up of publishers (wall clock)', unit='s', **_POSITIVE)
    drain_period_s: float = parameter(
        0.05, 'period at which the held messages are taken and written (wall clock)',
        unit='s', **_POSITIVE)

    def __post_init__(self):
        """Check every bound."""
        check_fields(self)


@dataclass(frozen=True)
class FoxgloveBridgeParameters:
    """Every parameter of foxglove_bridge_node; ValueError naming the first bad one."""

    host: str = parameter(
        '127.0.0.1', 'address the WebSocket server binds; 0.0.0.0 opens it to the network')
    port: int = parameter(
        8765, 'TCP port of the WebSocket server; 0 = any free port (logged)',
        range=(0, 65535))
    topics: tuple[str, ...] = parameter(
        DEFAULT_TOPICS, 'topics forwarded to Foxglove as they came (CDR)')
    scene_rate_hz: float = parameter(
        20.0, 'rate of the 3D scene channels and of the forwarding of held messages (wall '
        'clock)', unit='Hz', **_POSITIVE)
    latched_period_s: float = parameter(
        1.0, "period at which a latched topic's last message is sent again", unit='s',
        **_POSITIVE)
    discovery_period_s: float = parameter(
        0.2, 'period of the look-up of publishers (wall clock)', unit='s', **_POSITIVE)

    def __post_init__(self):
        """Check every bound."""
        check_fields(self)

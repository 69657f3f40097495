"""foxglove_bridge_node: the graph's streams and a 3D scene of the grasp, live in Foxglove.

A Foxglove WebSocket server (foxglove-sdk), bound to ``host`` (127.0.0.1 by default, so
nothing outside this machine connects) on ``port``. Every topic of ``topics`` is taken
as it came (in batches at ``scene_rate_hz``, see streams.py) and forwarded: serialized
CDR on a channel of the same name whose schema is the complete ros2msg definition, so
Foxglove decodes it as from a ROS 2 bag (its 3D panel draws the planner's MarkerArray
itself). A latched topic's last message is sent again
every ``latched_period_s``, since the server keeps no history for a client that
connects later. Beside them, built from the hand description (scene.py):

- ``/scene/transforms`` (foxglove.FrameTransforms): world -> palm -> links and tips,
  world -> every object;
- ``/scene/hand`` (foxglove.SceneUpdate): the palm and phalanges as primitives;
- ``/scene/taxels``: each fingertip's 12 taxels coloured by their 8-bit value;
- ``/scene/objects``: the objects, drawn from the planner's presets by name;
- ``/scene/desired_forces`` (JSON): each finger's g_d, read from the controller's
  ~/status (it states them when the grasp phase starts), 0 once the hand is released.

The scene is sent at ``scene_rate_hz`` (wall clock) and only while a client listens.
"""

import time

import foxglove
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from foxglove.messages import (Color, CubePrimitive, CylinderPrimitive, FrameTransform,
                               FrameTransforms, Point3, Pose, Quaternion, SceneEntity,
                               SceneUpdate, SpherePrimitive, Timestamp, TriangleListPrimitive,
                               Vector3)
from icub_grasp_interfaces.msg import ObjectPoses, TactileArray
from icub_grasp_planner.objects import preset, PRESET_NAMES
from icub_hand_description import load_hand
from icub_node_runner import run_node
from icub_node_runner.parameters import declare
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from icub_grasp_recorder.definitions import complete_definition, DefinitionError
from icub_grasp_recorder.parameters import FoxgloveBridgeParameters
from icub_grasp_recorder.scene import (desired_forces, HandScene, Mesh, object_shape,
                                       PALM_FRAME, SCENE_TOPICS, WORLD_FRAME)
from icub_grasp_recorder.streams import Streams

# Topics the scene is built from, taken from the same serialized messages.
_SCENE_TYPES = {'/joint_states': JointState, '/sim/object_poses': ObjectPoses,
                '/hand/tactile': TactileArray, '/grasp_controller/status': String}


def _stamp(ns: int) -> Timestamp:
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _vector(values) -> Vector3:
    x, y, z = (float(v) for v in values)
    return Vector3(x=x, y=y, z=z)


def _quaternion(values) -> Quaternion:
    x, y, z, w = (float(v) for v in values)
    return Quaternion(x=x, y=y, z=z, w=w)


def _pose(position, orientation) -> Pose:
    return Pose(position=_vector(position), orientation=_quaternion(orientation))


def _color(rgba) -> Color:
    r, g, b, a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a)


def _entity(frame: str, entity_id: str, primitives, ns: int) -> SceneEntity:
    cubes, spheres, cylinders, triangles = [], [], [], []
    for p in primitives:
        if isinstance(p, Mesh):
            points = [Point3(x=float(x), y=float(y), z=float(z))
                      for x, y, z in p.vertices[p.triangles.ravel()]]
            triangles.append(TriangleListPrimitive(pose=_pose((0, 0, 0), (0, 0, 0, 1)),
                                                   points=points, color=_color(p.rgba)))
            continue
        kwargs = dict(pose=_pose(p.position, p.orientation), size=_vector(p.size),
                      color=_color(p.rgba))
        {'cube': cubes, 'sphere': spheres}.get(p.kind, cylinders).append(
            {'cube': CubePrimitive, 'sphere': SpherePrimitive}.get(p.kind, CylinderPrimitive)(
                **kwargs))
    return SceneEntity(timestamp=_stamp(ns), frame_id=frame, id=entity_id, frame_locked=True,
                       cubes=cubes, spheres=spheres, cylinders=cylinders, triangles=triangles)


class FoxgloveBridgeNode(Node):
    """Forwards the streams to a Foxglove WebSocket server and adds the 3D scene."""

    def __init__(self):
        super().__init__('foxglove_bridge')
        params = declare(self, FoxgloveBridgeParameters)
        self._scene = HandScene(load_hand())
        self._presets = {name: preset(name).model for name in PRESET_NAMES}
        self._latest = {}                  # scene topic -> (serialized, receive ns)
        self._changed = set()
        self._latched = {}                 # latched topic -> its last message, serialized
        self._channels = {}                # topic -> foxglove.Channel
        self._streams = Streams(self, params.topics)
        self._server = foxglove.start_server(name='icub-grasp', host=params.host,
                                             port=params.port)
        self._transforms = FrameTransformsChannel(SCENE_TOPICS['transforms'])
        self._hand_channel = SceneUpdateChannel(SCENE_TOPICS['hand'])
        self._taxel_channel = SceneUpdateChannel(SCENE_TOPICS['taxels'])
        self._object_channel = SceneUpdateChannel(SCENE_TOPICS['objects'])
        self._desired_channel = foxglove.Channel(SCENE_TOPICS['desired_forces'], schema={
            'type': 'object', 'additionalProperties': {'type': 'number'}})
        self._desired = {name: 0.0 for name in self._scene.hand.finger_names}
        self._hand_sent = 0.0
        self._latched_period = params.latched_period_s
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(params.discovery_period_s, self._discover, clock=steady)
        self.create_timer(1.0 / params.scene_rate_hz, self._on_scene_tick, clock=steady)
        self.create_timer(self._latched_period, self._resend_latched, clock=steady)
        self._discover()
        self.get_logger().info(f'foxglove_bridge ready on ws://{params.host}:'
                               f'{self._server.port}')

    def _discover(self) -> None:
        if self._streams.complete:
            return
        for topic, type_name, offered in self._streams.discover():
            try:
                schema = foxglove.Schema(name=type_name, encoding='ros2msg',
                                         data=complete_definition(type_name).encode())
            except DefinitionError as error:
                self._streams.refused[topic] = str(error)
                self.get_logger().error(f'not forwarding {topic}: {error}')
                continue
            self._channels[topic] = foxglove.Channel(topic, message_encoding='cdr',
                                                     schema=schema)
            if all(profile['durability'] == 'transient_local' for profile in offered):
                self._latched[topic] = None
            self.get_logger().info(f'forwarding {topic} ({type_name})')

    def _forward(self) -> None:
        for received, topic, data, _ in self._streams.take_all():
            channel = self._channels.get(topic)
            if channel is None:
                continue
            channel.log(data, log_time=received)
            if topic in self._latched:
                self._latched[topic] = data
            if topic in _SCENE_TYPES:
                self._latest[topic] = (data, received)
                self._changed.add(topic)

    def _resend_latched(self) -> None:
        for topic, data in self._latched.items():
            channel = self._channels[topic]
            if data is not None and channel.has_sinks():
                channel.log(data, log_time=time.time_ns())

    def _decoded(self, topic: str):
        data, received = self._latest[topic]
        return deserialize_message(data, _SCENE_TYPES[topic]), received

    def _on_scene_tick(self) -> None:
        self._forward()
        now = time.time_ns()
        changed, self._changed = self._changed, set()
        available = set(self._latest)
        if self._hand_channel.has_sinks() and time.monotonic() - self._hand_sent \
                >= self._latched_period:
            shapes = self._scene.hand_primitives()
            self._hand_channel.log(SceneUpdate(entities=[
                _entity(frame, f'hand/{frame}', primitives, now)
                for frame, primitives in shapes.items()]), log_time=now)
            self._hand_sent = time.monotonic()
        if changed & {'/joint_states', '/sim/object_poses'} and self._transforms.has_sinks():
            self._send_transforms(available, now)
        if '/grasp_controller/status' in changed:
            status, _ = self._decoded('/grasp_controller/status')
            self._desired = desired_forces(status.data, self._desired)
        if self._desired_channel.has_sinks():
            self._desired_channel.log(self._desired, log_time=now)
        if '/hand/tactile' in changed and self._taxel_channel.has_sinks():
            tactile, _ = self._decoded('/hand/tactile')
            shapes = self._scene.taxel_primitives(tactile.finger_names, list(tactile.values),
                                                  tactile.taxels_per_finger)
            self._taxel_channel.log(SceneUpdate(entities=[
                _entity(frame, f'taxels/{frame}', primitives, now)
                for frame, primitives in shapes.items()]), log_time=now)
        if '/sim/object_poses' in changed and self._object_channel.has_sinks():
            poses, _ = self._decoded('/sim/object_poses')
            self._object_channel.log(SceneUpdate(entities=[
                _entity(object_id, f'objects/{object_id}',
                        [object_shape(object_id, self._presets)], now)
                for object_id in poses.object_ids if object_id != ObjectPoses.PALM_ID]),
                log_time=now)

    def _send_transforms(self, available, now: int) -> None:
        joints, palm = {}, (None, None)
        objects = []
        if '/joint_states' in available:
            state, _ = self._decoded('/joint_states')
            joints = dict(zip(state.name, state.position))
        if '/sim/object_poses' in available:
            poses, _ = self._decoded('/sim/object_poses')
            for object_id, pose in zip(poses.object_ids, poses.poses):
                position = (pose.position.x, pose.position.y, pose.position.z)
                orientation = (pose.orientation.x, pose.orientation.y, pose.orientation.z,
                               pose.orientation.w)
                if object_id == ObjectPoses.PALM_ID:
                    palm = (position, orientation)
                else:
                    objects.append((object_id, position, orientation))
        transforms = [FrameTransform(
            timestamp=_stamp(now), parent_frame_id=t.parent, child_frame_id=t.child,
            translation=_vector(t.translation), rotation=_quaternion(t.rotation))
            for t in self._scene.transforms(joints, *palm)]
        for object_id, position, orientation in objects:
            transforms.append(FrameTransform(
                timestamp=_stamp(now), parent_frame_id=WORLD_FRAME, child_frame_id=object_id,
                translation=_vector(position), rotation=_quaternion(orientation)))
        if palm[0] is None:
            # Until the palm's pose arrives the hand hangs at the world origin.
            transforms.append(FrameTransform(timestamp=_stamp(now), parent_frame_id=WORLD_FRAME,
                                             child_frame_id=PALM_FRAME))
        self._transforms.log(FrameTransforms(transforms=transforms), log_time=now)

    def destroy_node(self) -> None:
        """Stop the WebSocket server (clients see the connection close), then the node."""
        self._streams.destroy()
        self._server.stop()
        super().destroy_node()


def main(args=None):
    """Run foxglove_bridge_node until SIGINT or SIGTERM."""
    run_node(FoxgloveBridgeNode, args)

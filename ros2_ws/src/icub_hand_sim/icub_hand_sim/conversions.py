"""Messages <-> the simulator's numpy values (the one other module that knows ROS types)."""

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose
from icub_grasp_interfaces.msg import SceneObject
import numpy as np

from icub_hand_sim.scene import SceneObjectSpec

_SHAPES = {SceneObject.BOX: 'box', SceneObject.OCTAGONAL_PRISM: 'octagonal_prism',
           SceneObject.MESH: 'mesh'}


def stamp(seconds: float) -> Time:
    """A builtin_interfaces/Time for a sim time (s)."""
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def pose_from_msg(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) m and quaternion (4,) xyzw of a geometry_msgs/Pose."""
    p, q = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])


def pose_to_msg(position, quat_xyzw) -> Pose:
    """A geometry_msgs/Pose from a position (3,) m and a quaternion (4,) xyzw."""
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position)
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = (float(v) for v in quat_xyzw)
    return pose


def scene_object_from_msg(msg: SceneObject) -> SceneObjectSpec:
    """The simulator's object for a SceneObject message; ValueError naming the field."""
    if msg.shape not in _SHAPES:
        raise ValueError(f'object {msg.id!r}: unknown shape {msg.shape}; known: '
                         + ', '.join(f'{k} ({v})' for k, v in _SHAPES.items()))
    position, quat = pose_from_msg(msg.pose)
    return SceneObjectSpec(id=msg.id, shape=_SHAPES[msg.shape],
                           size=(msg.size.x, msg.size.y, msg.size.z),
                           position=tuple(position), quat_xyzw=tuple(quat),
                           mass=msg.mass, friction=msg.friction, mesh_path=msg.mesh_path)

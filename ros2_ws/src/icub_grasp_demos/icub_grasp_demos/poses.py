"""Rigid poses as (position (3,) m, quaternion (4,) x, y, z, w) and the palm placements.

World: z up, table top at z = 0. The hand starts with the palm facing down
(PALM_DOWN: palm x = world x, palm y = world -y, palm z = world -z); it grasps
with the palm at the pose the object's preset gives (ObjectPreset.palm_pose).
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

PALM_DOWN = np.array([1.0, 0.0, 0.0, 0.0])   # quaternion (x, y, z, w), palm facing down


@dataclass(frozen=True)
class Pose:
    """A rigid transform: position (3,) m and unit quaternion (4,) (x, y, z, w)."""

    position: np.ndarray
    quaternion: np.ndarray

    @staticmethod
    def of(position, quaternion=(0.0, 0.0, 0.0, 1.0)) -> 'Pose':
        """A pose from sequences; ValueError on a wrong shape, NaN or a zero quaternion."""
        position = np.asarray(position, dtype=float).reshape(-1)
        quaternion = np.asarray(quaternion, dtype=float).reshape(-1)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f'position must be 3 finite numbers, got {position}')
        norm = np.linalg.norm(quaternion)
        if quaternion.shape != (4,) or not np.isfinite(norm) or norm < 1e-9:
            raise ValueError(f'quaternion must be 4 finite numbers, not all 0, got {quaternion}')
        return Pose(position, quaternion / norm)

    @property
    def rotation(self) -> Rotation:
        """The orientation as a scipy Rotation."""
        return Rotation.from_quat(self.quaternion)

    def compose(self, other: 'Pose') -> 'Pose':
        """The product self * other: other given in self's frame, mapped to the parent frame."""
        return Pose.of(self.position + self.rotation.apply(other.position),
                       (self.rotation * other.rotation).as_quat())

    def inverse(self) -> 'Pose':
        """The inverse transform."""
        inverse_rotation = self.rotation.inv()
        return Pose.of(-inverse_rotation.apply(self.position), inverse_rotation.as_quat())

    def transform_points(self, points) -> np.ndarray:
        """Points (..., 3) m of this frame in the parent frame."""
        return self.rotation.apply(np.asarray(points, dtype=float).reshape(-1, 3)).reshape(
            np.shape(points)) + self.position

    def offset_to(self, other: 'Pose') -> tuple[float, float]:
        """(distance m, angle rad) from this pose to other."""
        return (float(np.linalg.norm(other.position - self.position)),
                float((self.rotation.inv() * other.rotation).magnitude()))

    def translated(self, offset) -> 'Pose':
        """This pose moved by offset (3,) m in the parent frame."""
        return Pose.of(self.position + np.asarray(offset, dtype=float), self.quaternion)


def object_in_palm(palm_in_world: Pose, object_in_world: Pose) -> Pose:
    """The object's pose in the palm frame."""
    return palm_in_world.inverse().compose(object_in_world)


def yaw_pose(position, yaw: float = 0.0) -> Pose:
    """A pose at position (3,) m turned by yaw rad about world z."""
    return Pose.of(position, Rotation.from_euler('z', yaw).as_quat())


def tilt_angle(pose: Pose) -> float:
    """Angle rad between the pose's z axis and world z (0 for an upright object)."""
    z_axis = pose.rotation.apply([0.0, 0.0, 1.0])
    return float(np.arccos(np.clip(z_axis[2], -1.0, 1.0)))

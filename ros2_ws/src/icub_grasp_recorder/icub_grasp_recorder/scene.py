"""The 3D scene of the Foxglove bridge as numbers: frames, hand primitives, taxels, objects.

No rclpy and no Foxglove here: the bridge node turns these into foxglove.messages. The
frames are the URDF's (icub_hand_description.urdf): ``world`` -> ``palm`` (the palm's
ground-truth pose on /sim/object_poses) -> ``<finger>_link1..3`` and ``<finger>_tip``,
each link frame with x along the link, y the pad normal and z the flexion axis; the
transforms palm -> link come from the description's forward kinematics (eq. 3) at the
joint angles of /joint_states.
"""

from dataclasses import dataclass
import re

from icub_hand_description import HandDescription
import numpy as np
from scipy.spatial.transform import Rotation

WORLD_FRAME = 'world'
# The bridge's channels of the scene, beside the forwarded topics.
SCENE_TOPICS = {'transforms': '/scene/transforms', 'hand': '/scene/hand',
                'taxels': '/scene/taxels', 'objects': '/scene/objects',
                'desired_forces': '/scene/desired_forces'}
PALM_FRAME = 'palm'
# Primitives of a phalanx: Foxglove's cylinder stands along z; turned to lie along x.
_Z_TO_X = Rotation.from_euler('y', np.pi / 2).as_quat()      # (x, y, z, w)
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
LINK_RGBA = (0.75, 0.75, 0.78, 1.0)
PAD_RGBA = (0.2, 0.2, 0.22, 1.0)
OBJECT_RGBA = (0.8, 0.6, 0.35, 0.9)
UNKNOWN_OBJECT_SIZE = 0.02        # m, the sphere drawn for an object of unknown shape


@dataclass(frozen=True)
class Transform:
    """Pose of child in parent: translation (3,) m, rotation (x, y, z, w)."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class Primitive:
    """A cube, sphere or cylinder in frame: centre pose and full size (3,) m, colour RGBA."""

    kind: str                  # 'cube', 'sphere' or 'cylinder'
    position: np.ndarray
    orientation: np.ndarray    # (x, y, z, w)
    size: np.ndarray
    rgba: tuple


@dataclass(frozen=True)
class Mesh:
    """A triangle list in frame: vertices (N, 3) m, triangle indices (M, 3), colour RGBA."""

    vertices: np.ndarray
    triangles: np.ndarray
    rgba: tuple


def taxel_rgba(value: float) -> tuple:
    """Colour of an 8-bit taxel value: light grey at 0 (no load) to red at 255."""
    t = float(np.clip(value, 0.0, 255.0)) / 255.0
    return (0.85 + 0.15 * t, 0.85 * (1.0 - t), 0.85 * (1.0 - t), 1.0)


class HandScene:
    """Frames and primitives of the hand description, and its taxels coloured by value."""

    def __init__(self, hand: HandDescription):
        self.hand = hand

    def link_frames(self, finger: str) -> list[str]:
        """Frame names of a finger: its three links, then its tip."""
        return [f'{finger}_link{k}' for k in (1, 2, 3)] + [f'{finger}_tip']

    def transforms(self, joints: dict, palm_position=None,
                   palm_orientation=None) -> list[Transform]:
        """Transforms world -> palm (when the palm pose is given) and palm -> links and tips.

        joints: joint name -> angle (rad), as on /joint_states; a missing joint is 0.
        """
        found = []
        if palm_position is not None:
            found.append(Transform(WORLD_FRAME, PALM_FRAME, np.asarray(palm_position, float),
                                   np.asarray(palm_orientation, float)))
        for name, finger in self.hand.fingers.items():
            theta0 = float(joints.get(finger.theta0_joint, 0.0)) if finger.theta0_joint else 0.0
            q = np.array([float(joints.get(j, 0.0)) for j in finger.joint_names])
            positions = finger.joint_positions(theta0, q)         # (4, 3): joints 1-3, tip
            rotations = finger.link_rotations(theta0, q)          # (3, 3, 3)
            quats = Rotation.from_matrix(rotations).as_quat()
            for k, frame in enumerate(self.link_frames(name)):
                found.append(Transform(PALM_FRAME, frame, positions[k], quats[min(k, 2)]))
        return found

    def hand_primitives(self) -> dict[str, list[Primitive]]:
        """Frame -> primitives: the palm box and each phalanx as a capsule of 3 primitives."""
        hand = self.hand
        shapes = {PALM_FRAME: [Primitive('cube', hand.palm_center, _IDENTITY, hand.palm_size,
                                         LINK_RGBA)]}
        for name, finger in hand.fingers.items():
            radius = finger.phalanx_radius
            for k, frame in enumerate(self.link_frames(name)[:3]):
                length = float(finger.link_lengths[k])
                rgba = PAD_RGBA if k == 2 else LINK_RGBA
                diameter = np.full(3, 2 * radius)
                shapes[frame] = [
                    Primitive('cylinder', np.array([length / 2, 0.0, 0.0]), _Z_TO_X,
                              np.array([2 * radius, 2 * radius, length]), rgba),
                    Primitive('sphere', np.zeros(3), _IDENTITY, diameter, rgba),
                    Primitive('sphere', np.array([length, 0.0, 0.0]), _IDENTITY, diameter,
                              rgba)]
        return shapes

    def taxel_primitives(self, finger_names, values, per_finger: int) -> dict[str, list]:
        """Frame (a distal link) -> one sphere per taxel, coloured by its 8-bit value.

        values: the flat row-major array of a TactileArray (finger i, taxel j at
        i * per_finger + j); a row of the wrong length is skipped.
        """
        tip = self.hand.fingertip
        values = np.asarray(values, dtype=float)
        shapes = {}
        for i, finger in enumerate(finger_names):
            row = values[i * per_finger:(i + 1) * per_finger]
            if finger not in self.hand.fingers or len(row) != len(tip.taxel_positions):
                continue
            size = np.full(3, 2 * tip.taxel_radius)
            shapes[f'{finger}_link3'] = [
                Primitive('sphere', position, _IDENTITY, size, taxel_rgba(value))
                for position, value in zip(tip.taxel_positions, row)]
        return shapes


def object_shape(object_id: str, presets) -> Mesh | Primitive:
    """The object's drawing from presets (name -> ObjectModel), else a small sphere.

    /sim/object_poses names objects but carries no geometry: a preset of the same name
    (cube, octagon, hanoi_1..4), or one whose name starts the id, gives the shape.
    """
    for name in sorted(presets, key=len, reverse=True):
        if object_id == name or object_id.startswith(name + '_'):
            model = presets[name]
            return Mesh(np.asarray(model.vertices, float), np.asarray(model.triangles, int),
                        OBJECT_RGBA)
    return Primitive('sphere', np.zeros(3), _IDENTITY, np.full(3, UNKNOWN_OBJECT_SIZE),
                     OBJECT_RGBA)


_DESIRED_FORCE = re.compile(r'(\w+) g_d (-?[\d.]+)')
_RELEASED_PHASES = ('IDLE', 'OPEN')


def desired_forces(status: str, previous: dict) -> dict:
    """Finger -> g_d (8-bit units) after a controller status "<PHASE>: <cause>".

    The controller states g_d in the status of the change to GRASP; they hold until the
    hand is released (IDLE or OPEN: 0 for every finger known so far). A status of its
    log's form "<FROM> -> <PHASE>: <cause>" is read the same way.
    """
    found = {name: float(value) for name, value in _DESIRED_FORCE.findall(status)}
    if found:
        return found
    phase = status.split(':', 1)[0].split('->')[-1].strip()
    if phase in _RELEASED_PHASES:
        return {name: 0.0 for name in previous}
    return dict(previous)

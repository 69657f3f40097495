"""Objects of the simulated scene and the standard scenes of the model folder.

Object frame: origin at the object's centre, z along its height. Poses are in the
world frame (z up, table top at z = 0); quaternions are (x, y, z, w) as in ROS.
"""

from dataclasses import dataclass
import math

from icub_hand_description import HANOI_HEIGHT, HANOI_WIDTHS, TABLE_I
import numpy as np

SHAPES = ('box', 'octagonal_prism', 'mesh')

# Wood (SceneObject.msg: mass 0 means this density).
DEFAULT_DENSITY = 500.0  # kg/m^3


@dataclass(frozen=True)
class SceneObjectSpec:
    """One free object: shape, size (m), world pose, mass (kg) and friction.

    size: box full extents (x, y, z); octagonal prism (width across flats, unused,
    height); ignored for a mesh, whose file is in metres. mass 0 means wood density;
    friction 0 means the model default.
    """

    id: str
    shape: str
    size: tuple = (0.0, 0.0, 0.0)
    position: tuple = (0.0, 0.0, 0.0)
    quat_xyzw: tuple = (0.0, 0.0, 0.0, 1.0)
    mass: float = 0.0
    friction: float = 0.0
    mesh_path: str = ''

    def __post_init__(self):
        """Check every field; ValueError naming the field and the object."""
        if not self.id or not self.id.replace('_', '').replace('-', '').isalnum():
            raise ValueError(f'object id {self.id!r} must be a non-empty name of letters, '
                             'digits, "_" and "-"')
        if self.shape not in SHAPES:
            raise ValueError(f'object {self.id!r}: unknown shape {self.shape!r}; '
                             f'known: {", ".join(SHAPES)}')
        for field, length in (('size', 3), ('position', 3), ('quat_xyzw', 4)):
            values = np.asarray(getattr(self, field), dtype=float)
            if values.shape != (length,) or not np.all(np.isfinite(values)):
                raise ValueError(f'object {self.id!r}: {field} must be {length} finite '
                                 f'numbers, got {np.ravel(values).tolist()}')
            object.__setattr__(self, field, tuple(float(v) for v in values))
        norm = math.sqrt(sum(v * v for v in self.quat_xyzw))
        if norm < 1e-9:
            raise ValueError(f'object {self.id!r}: quat_xyzw has zero norm')
        object.__setattr__(self, 'quat_xyzw', tuple(v / norm for v in self.quat_xyzw))
        if self.shape == 'box' and min(self.size) <= 0.0:
            raise ValueError(f'object {self.id!r}: box size must be positive, got {self.size}')
        if self.shape == 'octagonal_prism' and (self.size[0] <= 0.0 or self.size[2] <= 0.0):
            raise ValueError(f'object {self.id!r}: octagonal prism needs size.x (width) and '
                             f'size.z (height) positive, got {self.size}')
        if self.shape == 'mesh' and not self.mesh_path:
            raise ValueError(f'object {self.id!r}: mesh shape needs a mesh_path')
        for field in ('mass', 'friction'):
            value = float(getattr(self, field))
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f'object {self.id!r}: {field} must be finite and >= 0, '
                                 f'got {value}')
            object.__setattr__(self, field, value)


def cube(position=(0.0, 0.0, None), object_id='cube') -> SceneObjectSpec:
    """The paper's cube (Table I) standing on the table at position (x, y)."""
    side = TABLE_I['cube']['width']
    x, y, z = position
    return SceneObjectSpec(object_id, 'box', (side, side, TABLE_I['cube']['height']),
                           (x, y, TABLE_I['cube']['height'] / 2.0 if z is None else z))


def octagon(position=(0.0, 0.0, None), object_id='octagon') -> SceneObjectSpec:
    """The paper's octagonal prism (Table I) standing on the table at position (x, y)."""
    width, height = TABLE_I['octagon']['width'], TABLE_I['octagon']['height']
    x, y, z = position
    return SceneObjectSpec(object_id, 'octagonal_prism', (width, 0.0, height),
                           (x, y, height / 2.0 if z is None else z))


def hanoi_tower(position=(0.0, 0.0)) -> tuple[SceneObjectSpec, ...]:
    """The four Hanoi blocks stacked at position (x, y), the smallest on top."""
    blocks = []
    for level, width in enumerate(sorted(HANOI_WIDTHS, reverse=True)):
        z = HANOI_HEIGHT * (level + 0.5)
        blocks.append(SceneObjectSpec(f'hanoi_{round(width * 1000)}', 'octagonal_prism',
                                      (width, 0.0, HANOI_HEIGHT), (position[0], position[1], z)))
    return tuple(blocks)


# The model folder's scene files: name -> objects.
STANDARD_SCENES = {
    'scene': (),
    'scene_cube': (cube(),),
    'scene_octagon': (octagon(),),
    'scene_hanoi': hanoi_tower(),
}

"""Object models for the planner, and the preset objects of the experiments.

A model is a convex polyhedron in the object frame (origin at the centre, z along
the height): a point cloud is triangulated as the paper does, by its convex hull
(the boundary of its Delaunay triangulation); a mesh is used through its convex
hull, and a closed non-convex mesh also keeps its true surface (``surface``), which
the touch simulator's distance grid plans against (``object_geometry``); an open
non-convex mesh is planned for as its hull.
"""

import dataclasses
from dataclasses import dataclass
import pathlib

from icub_hand_description import box_vertices, HANOI_BLOCKS, HANOI_HEIGHT, HANOI_WIDTHS, \
    octagonal_prism_vertices, TABLE_I
import numpy as np
from scipy.spatial import cKDTree, ConvexHull, QhullError
from scipy.spatial.transform import Rotation
import trimesh

from icub_grasp_planner.object_geometry import closest_on_triangles

_COPLANAR_TOLERANCE = 1e-9    # m, merging hull facets into faces
# A convex mesh of more triangles is its own hull: Qhull on a finely tessellated
# cylinder's cocircular, coplanar vertices takes minutes, merging facets.
_MESH_HULL_LIMIT = 1_000


@dataclass(frozen=True)
class ObjectModel:
    """A convex polyhedron: vertices (V, 3) m, triangles (F, 3), faces as half-spaces.

    A point x is inside when normals @ x <= offsets for every face; normals (P, 3)
    are unit and outward, offsets (P,) m. surface: the true surface of a closed
    non-convex mesh, vertices (V, 3) m and triangles (T, 3), else None (the hull is it).
    """

    vertices: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    convex: bool
    surface: tuple | None = None

    @property
    def bottom(self) -> float:
        """Lowest z (m) of the object frame: the support (table) plane."""
        return float(self.vertices[:, 2].min())

    @property
    def extents(self) -> np.ndarray:
        """Axis-aligned extents (3,) m."""
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)


def from_points(points, convex: bool = True) -> ObjectModel:
    """The convex hull of a point cloud (N, 3) m; ValueError if it has no volume."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 4:
        raise ValueError(f'object points must be (N >= 4, 3), got shape {points.shape}')
    if not np.all(np.isfinite(points)):
        raise ValueError('object points must be finite')
    try:
        hull = ConvexHull(points)
    except QhullError as error:
        raise ValueError(f'object points span no volume: {str(error).splitlines()[0]}') \
            from None
    # Qhull's facet equations are n.x + c <= 0 inside; merge coplanar triangles into faces.
    planes = np.round(hull.equations / _COPLANAR_TOLERANCE) * _COPLANAR_TOLERANCE
    _, unique = np.unique(planes, axis=0, return_index=True)
    equations = hull.equations[np.sort(unique)]
    used = np.unique(hull.simplices)
    remap = np.full(points.shape[0], -1)
    remap[used] = np.arange(used.size)
    return ObjectModel(vertices=points[used], triangles=remap[hull.simplices],
                       normals=equations[:, :3], offsets=-equations[:, 3], convex=convex)


def from_mesh(vertices, triangles) -> ObjectModel:
    """A mesh (V, 3) m, (F, 3) as its convex hull; ValueError for an unusable mesh."""
    vertices = np.asarray(vertices, dtype=float)
    triangles = np.asarray(triangles, dtype=int)
    if triangles.ndim != 2 or triangles.shape[1] != 3 or triangles.shape[0] < 4:
        raise ValueError(f'object mesh triangles must be (F >= 4, 3), got {triangles.shape}')
    if triangles.min() < 0 or triangles.max() >= len(vertices):
        raise ValueError('object mesh triangles index vertices that do not exist')
    mesh = trimesh.Trimesh(vertices, triangles, process=False)
    convex = bool(mesh.is_convex)
    if convex and len(triangles) > _MESH_HULL_LIMIT:
        return _convex_mesh(vertices, triangles)
    hull = from_points(vertices[np.unique(triangles)], convex=convex)
    # Watertight once duplicate vertices are merged: else no inside, only the hull.
    if convex or not trimesh.Trimesh(vertices, triangles).is_watertight:
        return hull
    return dataclasses.replace(hull, surface=(vertices, triangles))


def _convex_mesh(vertices, triangles) -> ObjectModel:
    """A convex mesh (V, 3) m, (F, 3) as its own hull: faces from its triangles."""
    corners = vertices[triangles]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(normals, axis=-1)
    keep = length > 0.0
    normals = normals[keep] / length[keep, None]
    used = np.unique(triangles)
    # Outward: the centroid of the vertices is inside a convex body.
    outward = ((corners[keep].mean(axis=1) - vertices[used].mean(axis=0)) * normals).sum(-1)
    normals *= np.where(outward < 0.0, -1.0, 1.0)[:, None]
    equations = np.hstack([normals, -(normals * corners[keep, 0]).sum(-1, keepdims=True)])
    planes = np.round(equations / _COPLANAR_TOLERANCE) * _COPLANAR_TOLERANCE
    _, unique = np.unique(planes, axis=0, return_index=True)
    equations = equations[np.sort(unique)]
    remap = np.full(vertices.shape[0], -1)
    remap[used] = np.arange(used.size)
    return ObjectModel(vertices=vertices[used], triangles=remap[triangles[keep]],
                       normals=equations[:, :3], offsets=-equations[:, 3], convex=True)


def surface_distance(model: ObjectModel, points, surface_points=(), surface_triangles=()
                     ) -> np.ndarray:
    """Distance (N,) m of points (N, 3) m to the object's surface, all in the object frame.

    The surface is the model's hull, plus the triangles (T, 3, 3) m of a non-convex mesh
    and the points (M, 3) m of a cloud as given (a point in a concavity lies on the mesh,
    not on its hull; a sparse cloud's hull is its surface).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    triangles = [model.vertices[model.triangles]]
    if len(surface_triangles):
        triangles.append(np.asarray(surface_triangles, dtype=float).reshape(-1, 3, 3))
    triangles = np.concatenate(triangles)
    closest = closest_on_triangles(points[:, None, :], triangles[None])      # (N, T, 3)
    # A degenerate triangle of a given mesh has no closest point (NaN): it is skipped.
    with np.errstate(invalid='ignore', divide='ignore'):
        distance = np.linalg.norm(closest - points[:, None, :], axis=-1)
    distance = np.nan_to_num(distance, nan=np.inf).min(axis=1)
    if len(surface_points):
        cloud = np.asarray(surface_points, dtype=float).reshape(-1, 3)
        distance = np.minimum(distance, cKDTree(cloud).query(points)[0])
    return distance


def load_mesh_file(path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of a mesh file (STL, OBJ, PLY...; m)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f'mesh file {str(path)!r} does not exist')
    mesh = trimesh.load(path, force='mesh')
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=int)


@dataclass(frozen=True)
class ObjectPreset:
    """An object of the experiments, ready to plan for the standard top-down grasp.

    grasp_points (3, 3) m, object frame, one row per finger of finger_names;
    position (3,) m and orientation (x, y, z, w) of the object in the palm frame;
    required_piope (3,) m half-widths along the palm axes.
    """

    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    finger_names: tuple[str, ...]
    grasp_points: np.ndarray
    position: np.ndarray
    orientation: tuple[float, float, float, float]
    required_piope: np.ndarray
    width: float
    height: float
    shape: str                       # 'box' or 'octagonal_prism'

    @property
    def model(self) -> ObjectModel:
        """The object as a convex polyhedron."""
        return from_points(self.vertices)

    def palm_pose(self, object_position, object_orientation=(0.0, 0.0, 0.0, 1.0)):
        """World pose (position (3,) m, quaternion xyzw) of the palm for the nominal grasp.

        The palm pose that puts the object, at object_position (3,) m and
        object_orientation (x, y, z, w) in the world, at its nominal pose in the palm.
        """
        world_object = Rotation.from_quat(object_orientation)
        palm_object = Rotation.from_quat(self.orientation)
        world_palm = world_object * palm_object.inv()
        position = np.asarray(object_position, dtype=float) - world_palm.apply(self.position)
        return position, tuple(float(v) for v in world_palm.as_quat())


# The grasp approach: the palm faces the table pitched by p about its y axis, i.e.
# object x = (cos p, 0, -sin p), y = -y, z = -(sin p, 0, cos p) in the palm frame.
# Only so can this hand's long thumb (85.8 mm from the palm when straight) oppose
# index and middle: the search below finds pads facing each other along the object's
# x axis at 30-40 deg of pitch, none with the palm level (see the package README).
def grasp_orientation(pitch_deg: float) -> tuple[float, float, float, float]:
    """The object's orientation (x, y, z, w) in the palm frame for a palm pitch (deg)."""
    half = np.radians(pitch_deg) / 2.0
    return (float(np.cos(half)), 0.0, float(-np.sin(half)), 0.0)


GRASP_PITCH = 40.0                               # deg, the blocks' (the cube's: below)
GRASP_ORIENTATION = grasp_orientation(GRASP_PITCH)
FINGER_NAMES = ('thumb', 'index', 'middle')

# Width (m) -> palm pitch (deg), nominal object centre (palm frame, m) and desired
# grasp points (object frame, m; thumb on the -x face, index and middle on the +x
# face). The blocks' come from a search over the fingers' pad postures (free-motion
# coupling) for pads that face each other across the width within 35 deg, at one
# height a quarter of the block's height above its centre, with the thumb between
# index and middle. The 46 mm block's centre lies between those of 40 and 52 mm:
# nearer the palm, the middle finger falls short of the block at the far end of the
# PIOPE (coverage 0.89). The cube is grasped at 25 deg: of the pitches 20-40 deg in
# MuJoCo (Experiment B), 25 and 30 deg give the largest planned actual PIOPE (1,058
# mm^2 at 25 deg on the 1 mm grid, 872 at 40), because the cube, lifted far on the
# thumb's side, does not turn out of the middle finger; at 25 deg the baseline's
# region is the smaller. The thumb, at the end of its opposition joint, lands 7 mm to
# the index's side at mid-height, so the cube's thumb point is there.
_OPPOSED_GRASPS = {
    0.030: (25.0, (0.0321, -0.0165, 0.0603),
            ((-0.0150, 0.0070, 0.0000), (0.0156, 0.0090, 0.0075), (0.0143, -0.0090, 0.0075))),
    0.034: (GRASP_PITCH, (0.0348, -0.0165, 0.0588),
            ((-0.0170, -0.0023, 0.0075), (0.0177, 0.0090, 0.0075), (0.0166, -0.0090, 0.0074))),
    0.040: (GRASP_PITCH, (0.0454, -0.0165, 0.0475),
            ((-0.0200, -0.0026, 0.0075), (0.0194, 0.0090, 0.0075), (0.0205, -0.0090, 0.0075))),
    0.046: (GRASP_PITCH, (0.0455, -0.0165, 0.0480),
            ((-0.0230, -0.0010, 0.0075), (0.0234, 0.0090, 0.0074), (0.0229, -0.0090, 0.0075))),
    0.052: (GRASP_PITCH, (0.0455, -0.0165, 0.0486),
            ((-0.0260, -0.0003, 0.0075), (0.0266, 0.0090, 0.0075), (0.0261, -0.0090, 0.0075))),
}


def _on_surface(model: ObjectModel, points) -> np.ndarray:
    """Points (N, 3) moved onto the polyhedron's surface by projecting on its faces."""
    points = np.array(points, dtype=float)
    for _ in range(4):
        distance = points @ model.normals.T - model.offsets          # (N, faces)
        face = np.argmax(distance, axis=1)
        points -= distance[np.arange(len(points)), face, None] * model.normals[face]
    return points


def _preset(name, vertices, shape, width, height, piope):
    pitch, centre, grasp_points = _OPPOSED_GRASPS[round(width, 3)]
    model = from_points(vertices)
    return ObjectPreset(
        name=name, vertices=vertices, triangles=model.triangles,
        finger_names=FINGER_NAMES, grasp_points=_on_surface(model, grasp_points),
        position=np.array(centre), orientation=grasp_orientation(pitch),
        required_piope=np.asarray(piope, dtype=float), width=width, height=height, shape=shape)


def preset(name: str) -> ObjectPreset:
    """The preset object called name: 'cube', 'octagon', 'hanoi_1' .. 'hanoi_4'."""
    if name == 'cube':
        size = TABLE_I['cube']
        return _preset(name, box_vertices([size['width']] * 2 + [size['height']]), 'box',
                       size['width'], size['height'], size['required_piope'])
    hanoi = dict(zip(HANOI_BLOCKS, HANOI_WIDTHS))
    if name == 'octagon' or name in hanoi:
        size = TABLE_I['octagon']
        width = size['width'] if name == 'octagon' else hanoi[name]
        height = size['height'] if name == 'octagon' else HANOI_HEIGHT
        return _preset(name, octagonal_prism_vertices(width, height), 'octagonal_prism',
                       width, height, size['required_piope'])
    raise ValueError(f'unknown object preset {name!r}; known: {", ".join(PRESET_NAMES)}')


PRESET_NAMES = ('cube', 'octagon') + HANOI_BLOCKS

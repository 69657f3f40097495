"""Where PlanGrasp messages meet numpy: goals, validation, results and markers."""

from dataclasses import dataclass
import hashlib

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, Vector3
from icub_grasp_interfaces.action import PlanGrasp
import numpy as np
from sensor_msgs.msg import PointField
from shape_msgs.msg import Mesh, MeshTriangle
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from icub_grasp_planner.objects import (from_mesh, from_points, ObjectModel, ObjectPreset,
                                        surface_distance)
from icub_grasp_planner.optimiser import PlanResult, PlanStatus
from icub_grasp_planner.piope import margin_count, required_piope, sample_count

PALM_FRAME = 'palm'
_STATUS_CODES = {PlanStatus.SUCCESS: PlanGrasp.Result.SUCCESS,
                 PlanStatus.INFEASIBLE: PlanGrasp.Result.INFEASIBLE,
                 PlanStatus.CANCELED: PlanGrasp.Result.CANCELED,
                 PlanStatus.TIMEOUT: PlanGrasp.Result.TIMEOUT}


def goal_from_geometry(vertices, triangles, finger_names, grasp_points, position, orientation,
                       localisation=(0.0, 0.0, 0.0), position_control=(0.0, 0.0, 0.0),
                       required_piope=(0.0, 0.0, 0.0), resolution=0.0, time_budget=0.0,
                       seed=-1, object_id='') -> PlanGrasp.Goal:
    """A PlanGrasp goal for a mesh (V, 3) m, (F, 3) with grasp points (3, 3) m."""
    goal = PlanGrasp.Goal()
    goal.object_id = object_id
    goal.object_mesh = Mesh(
        vertices=[Point(x=float(x), y=float(y), z=float(z)) for x, y, z in vertices],
        triangles=[MeshTriangle(vertex_indices=[int(i) for i in t]) for t in triangles])
    goal.finger_names = list(finger_names)
    goal.grasp_points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in grasp_points]
    goal.object_pose.header.frame_id = PALM_FRAME
    p = goal.object_pose.pose
    p.position.x, p.position.y, p.position.z = (float(v) for v in position)
    (p.orientation.x, p.orientation.y, p.orientation.z,
     p.orientation.w) = (float(v) for v in orientation)
    goal.localisation_uncertainty = _vector3(localisation)
    goal.position_control_uncertainty = _vector3(position_control)
    goal.required_piope = _vector3(required_piope)
    goal.sampling_resolution = float(resolution)
    goal.time_budget = float(time_budget)
    goal.random_seed = int(seed)
    return goal


def goal_from_preset(preset: ObjectPreset, localisation=(0.0, 0.0, 0.0),
                     position_control=(0.0, 0.0, 0.0), required_piope=None, resolution=0.0,
                     time_budget=0.0, seed=-1, position=None) -> PlanGrasp.Goal:
    """A PlanGrasp goal for a preset; required_piope None = the preset's (Table I)."""
    required = preset.required_piope if required_piope is None else required_piope
    return goal_from_geometry(
        preset.vertices, preset.triangles, preset.finger_names, preset.grasp_points,
        preset.position if position is None else position, preset.orientation,
        localisation, position_control, required, resolution, time_budget, seed, preset.name)


def _vector3(values) -> Vector3:
    x, y, z = (float(v) for v in values)
    return Vector3(x=x, y=y, z=z)


def vector(msg) -> np.ndarray:
    """A Point or Vector3 as (3,)."""
    return np.array([msg.x, msg.y, msg.z], dtype=float)


def cloud_points(cloud) -> np.ndarray:
    """The x, y, z float32 fields of a PointCloud2 as (N, 3) m; ValueError otherwise."""
    fields = {f.name: f for f in cloud.fields}
    if not all(k in fields and fields[k].datatype == PointField.FLOAT32 for k in 'xyz'):
        raise ValueError('object_cloud needs float32 fields x, y, z')
    for k in 'xyz':
        if fields[k].offset + 4 > cloud.point_step:
            raise ValueError(f'field {k} at offset {fields[k].offset} does not '
                             f'fit in point_step {cloud.point_step}')
    count = cloud.width * cloud.height
    raw = np.frombuffer(bytes(cloud.data), dtype=np.uint8)
    if count == 0 or raw.size < count * cloud.point_step:
        raise ValueError('object_cloud data is shorter than width * height * point_step')
    dtype = '>f4' if cloud.is_bigendian else '<f4'
    rows = raw[:count * cloud.point_step].reshape(count, cloud.point_step)
    return np.stack([rows[:, fields[k].offset:fields[k].offset + 4].copy().view(dtype)[:, 0]
                     for k in 'xyz'], axis=-1).astype(float)


@dataclass(frozen=True)
class GoalLimits:
    """What one goal may ask of the planner, so that its work and memory stay bounded.

    The sampling and margin settings are the node's, needed to count a goal's samples.
    """

    max_samples: int                 # PIOPE samples of a plan, margin samples included
    max_object_points: int           # points of object_cloud, vertices or triangles of a mesh
    max_time_budget: float           # s
    grasp_point_tolerance: float     # m, largest distance of a grasp point to the surface
    default_resolution: float        # m, sampling_resolution when the goal gives 0
    margin_scale: float
    margin_resolution: float         # m


def validate_goal(goal, finger_names, limits: GoalLimits) -> str | None:
    """Why the goal cannot be planned (naming the field), or None when it can."""
    has_cloud = goal.object_cloud.width * goal.object_cloud.height > 0
    has_mesh = len(goal.object_mesh.triangles) > 0 or len(goal.object_mesh.vertices) > 0
    if has_cloud == has_mesh:
        return ('object_cloud and object_mesh: exactly one must be non-empty, got '
                + ('both' if has_cloud else 'neither'))
    sizes = ({'object_cloud points (width * height)':
              goal.object_cloud.width * goal.object_cloud.height} if has_cloud else
             {'object_mesh.vertices': len(goal.object_mesh.vertices),
              'object_mesh.triangles': len(goal.object_mesh.triangles)})
    for name, size in sizes.items():
        if size > limits.max_object_points:
            return f'{name}: {size} is more than max_object_points ({limits.max_object_points})'
    try:
        model = object_model(goal)
    except ValueError as error:
        return f'{"object_cloud" if has_cloud else "object_mesh"}: {error}'
    if len(goal.finger_names) != len(finger_names):
        return (f'finger_names: expected {len(finger_names)} names ({", ".join(finger_names)}),'
                f' got {len(goal.finger_names)}')
    unknown = sorted(set(goal.finger_names) - set(finger_names))
    if unknown:
        return f'finger_names: unknown finger(s) {", ".join(unknown)}'
    if len(set(goal.finger_names)) != len(goal.finger_names):
        return 'finger_names: duplicate finger names'
    if len(goal.grasp_points) != len(goal.finger_names):
        return (f'grasp_points: expected one per finger ({len(goal.finger_names)}), '
                f'got {len(goal.grasp_points)}')
    points = np.array([vector(p) for p in goal.grasp_points])
    if not np.all(np.isfinite(points)):
        return 'grasp_points: must be finite'
    distance = object_surface_distance(goal, model, points)
    far = int(np.argmax(distance))
    if distance[far] > limits.grasp_point_tolerance:
        return (f'grasp_points[{far}] ({goal.finger_names[far]}): {distance[far]:.4f} m from '
                f"the object's surface, more than grasp_point_tolerance "
                f'({limits.grasp_point_tolerance:g} m)')
    if goal.object_pose.header.frame_id != PALM_FRAME:
        return (f'object_pose.header.frame_id: must be "{PALM_FRAME}", got '
                f'"{goal.object_pose.header.frame_id}"')
    pose = goal.object_pose.pose
    quaternion = np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z,
                           pose.orientation.w])
    if not np.all(np.isfinite(vector(pose.position))):
        return 'object_pose.pose.position: must be finite'
    with np.errstate(over='ignore'):      # a norm past 1e154 is refused, not warned of
        norm = np.linalg.norm(quaternion)
    if not np.all(np.isfinite(quaternion)) or abs(norm - 1.0) > 1e-3:
        return 'object_pose.pose.orientation: must be a finite unit quaternion'
    for name in ('localisation_uncertainty', 'position_control_uncertainty', 'required_piope'):
        value = vector(getattr(goal, name))
        if not np.all(np.isfinite(value)) or np.any(value < 0.0):
            return f'{name}: must be finite and non-negative, got {value.tolist()}'
    for name in ('sampling_resolution', 'time_budget'):
        value = getattr(goal, name)
        if not np.isfinite(value) or value < 0.0:
            return f'{name}: must be finite and non-negative (0 = default), got {value}'
    if goal.time_budget > limits.max_time_budget:
        return (f'time_budget: {goal.time_budget:g} s is more than max_time_budget '
                f'({limits.max_time_budget:g} s)')
    return _sample_limit_reason(goal, limits)


def _sample_limit_reason(goal, limits: GoalLimits) -> str | None:
    """Why the goal's PIOPE needs more samples than max_samples, or None."""
    e_r = goal_piope(goal)
    resolution = goal.sampling_resolution or limits.default_resolution
    count = sample_count(e_r, resolution) + margin_count(e_r, limits.margin_scale,
                                                         limits.margin_resolution)
    if count <= limits.max_samples:
        return None
    source = ('required_piope' if np.any(vector(goal.required_piope) > 0.0)
              else 'localisation_uncertainty + position_control_uncertainty')
    return (f'sampling_resolution and {source}: a PIOPE of +-{np.round(e_r, 6).tolist()} m '
            f'sampled every {resolution:g} m gives {count} samples (margin included), '
            f'more than max_samples ({limits.max_samples})')


def goal_piope(goal) -> np.ndarray:
    """The required PIOPE half-widths e_r (3,) m of a validated goal."""
    return required_piope(vector(goal.localisation_uncertainty),
                          vector(goal.position_control_uncertainty),
                          vector(goal.required_piope))


def object_surface_distance(goal, model: ObjectModel, points) -> np.ndarray:
    """Distance (N,) m of points (N, 3) m (object frame) to the goal's object surface."""
    if goal.object_cloud.width * goal.object_cloud.height > 0:
        return surface_distance(model, points, surface_points=cloud_points(goal.object_cloud))
    vertices, triangles = mesh_arrays(goal.object_mesh)
    return surface_distance(model, points, surface_triangles=vertices[triangles])


def mesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) m and triangles (F, 3) of a shape_msgs/Mesh, as given."""
    vertices = np.array([vector(v) for v in mesh.vertices]).reshape(-1, 3)
    triangles = np.array([t.vertex_indices for t in mesh.triangles], dtype=int).reshape(-1, 3)
    return vertices, triangles


def object_model(goal) -> ObjectModel:
    """The goal's object as a convex polyhedron; ValueError on bad geometry."""
    if goal.object_cloud.width * goal.object_cloud.height > 0:
        return from_points(cloud_points(goal.object_cloud))
    vertices, triangles = mesh_arrays(goal.object_mesh)
    if not np.all(np.isfinite(vertices)):
        raise ValueError('vertices must be finite')
    return from_mesh(vertices, triangles)


def grasp_points_in_order(goal, finger_names) -> np.ndarray:
    """The goal's grasp points (F, 3) m reordered to finger_names."""
    by_name = dict(zip(goal.finger_names, goal.grasp_points))
    return np.array([vector(by_name[name]) for name in finger_names])


def pose_of(goal) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) m and quaternion (x, y, z, w) of the goal's object pose."""
    pose = goal.object_pose.pose
    return vector(pose.position), np.array([pose.orientation.x, pose.orientation.y,
                                            pose.orientation.z, pose.orientation.w])


def cache_key(goal, resolution: float, settings: str) -> str:
    """Digest of what a plan depends on: the goal's geometry, pose and PIOPE, and more.

    Also the resolution and the planner's settings (the repr of its configuration,
    seed included): a plan made with other parameters is not reused.
    """
    parts = [bytes(goal.object_cloud.data),
             np.array([vector(v) for v in goal.object_mesh.vertices]).tobytes(),
             np.array([t.vertex_indices for t in goal.object_mesh.triangles]).tobytes(),
             '|'.join(goal.finger_names).encode(),
             np.array([vector(p) for p in goal.grasp_points]).tobytes(),
             np.concatenate(pose_of(goal)).tobytes(),
             np.concatenate([vector(goal.localisation_uncertainty),
                             vector(goal.position_control_uncertainty),
                             vector(goal.required_piope), [resolution]]).tobytes(),
             settings.encode()]
    return hashlib.sha256(b'\0'.join(parts)).hexdigest()


def _points(array) -> list:
    return [Point(x=x, y=y, z=z) for x, y, z in np.reshape(array, (-1, 3)).astype(float).tolist()]


def result_message(result: PlanResult, required_piope, from_cache=False) -> PlanGrasp.Result:
    """The action result of a plan."""
    msg = PlanGrasp.Result()
    msg.error_code = _STATUS_CODES[result.status]
    msg.error_msg = result.message
    if result.trajectory is not None:
        msg.trajectory = trajectory_message(result.trajectory)
    msg.finger_names = list(result.finger_names)
    msg.theta0 = [float(v) for v in result.theta0]
    msg.alpha = [float(v) for v in result.alpha]
    msg.beta = [float(v) for v in result.beta]
    msg.mean_grasp_point_error = float(result.mean_error)
    msg.piope_coverage = float(result.coverage)
    msg.required_piope = _vector3(required_piope)
    msg.predicted_contacts = _points(np.nan_to_num(result.nominal_contacts))
    # A canceled plan, or one without a candidate, predicts nothing, and its per-sample
    # lists (up to max_samples long) would take longer to build than a cancel may.
    if result.status is not PlanStatus.CANCELED and result.trajectory is not None:
        msg.sample_offsets = _points(result.sample_offsets)
        msg.sample_grasped = [bool(v) for v in result.sample_grasped]
        msg.sample_contacts = _points(np.nan_to_num(result.sample_contacts))
    msg.evaluations = int(result.evaluations)
    msg.planning_time = float(result.planning_time)
    msg.from_cache = bool(from_cache)
    return msg


def trajectory_message(trajectory) -> JointTrajectory:
    """A motor-space JointTrajectory (joint_names = motor names)."""
    msg = JointTrajectory()
    msg.header.frame_id = PALM_FRAME
    msg.joint_names = list(trajectory.motor_names)
    for t, q, v in zip(trajectory.times, trajectory.positions, trajectory.velocities):
        seconds, nanoseconds = divmod(int(round(float(t) * 1e9)), 1_000_000_000)
        msg.points.append(JointTrajectoryPoint(
            positions=[float(x) for x in q], velocities=[float(x) for x in v],
            time_from_start=Duration(sec=seconds, nanosec=nanoseconds)))
    return msg


def markers(stamp, model: ObjectModel, position, rotation, required_piope, grasp_points,
            result: PlanResult, fingertip_paths) -> MarkerArray:
    """RViz markers (palm frame): object, PIOPE box, desired/predicted contacts, paths."""
    def marker(ns, kind, rgba, scale):
        m = Marker(ns=ns, id=0, type=kind, action=Marker.ADD)
        m.header.frame_id = PALM_FRAME
        m.header.stamp = stamp
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = scale
        m.color.r, m.color.g, m.color.b, m.color.a = rgba
        return m

    def to_palm(points):
        return np.asarray(points) @ np.asarray(rotation).T + position

    shape = marker('object', Marker.TRIANGLE_LIST, (0.6, 0.6, 0.8, 0.6), 1.0)
    shape.points = _points(to_palm(model.vertices[model.triangles.ravel()]))
    box = marker('piope', Marker.CUBE, (1.0, 0.8, 0.0, 0.3), 1.0)
    box.pose.position.x, box.pose.position.y, box.pose.position.z = (float(v) for v in position)
    box.scale.x, box.scale.y, box.scale.z = (max(2.0 * float(v), 1e-4) for v in required_piope)
    desired = marker('desired_contacts', Marker.SPHERE_LIST, (0.0, 0.8, 0.0, 1.0), 0.004)
    desired.points = _points(to_palm(grasp_points))
    predicted = marker('predicted_contacts', Marker.SPHERE_LIST, (0.9, 0.1, 0.1, 1.0), 0.004)
    predicted.points = _points(to_palm(np.nan_to_num(result.nominal_contacts)))
    array = MarkerArray(markers=[shape, box, desired, predicted])
    for i, path in enumerate(fingertip_paths):
        line = marker('fingertip_paths', Marker.LINE_STRIP, (0.1, 0.3, 1.0, 1.0), 0.001)
        line.id = i
        line.points = _points(path)
        array.markers.append(line)
    return array

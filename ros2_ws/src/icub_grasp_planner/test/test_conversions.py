import math

import numpy as np
import pytest

from geometry_msgs.msg import Point
from icub_grasp_planner import conversions
from icub_grasp_planner.objects import preset
from icub_grasp_planner.optimiser import PlannerConfig
from icub_grasp_planner.touch_sim import quaternion_matrix
from sensor_msgs.msg import PointCloud2, PointField

FINGERS = ('thumb', 'index', 'middle')
LIMITS = conversions.GoalLimits(max_samples=20000, max_object_points=1000,
                                max_time_budget=60.0, grasp_point_tolerance=0.01,
                                default_resolution=0.008, margin_scale=0.0,
                                margin_resolution=0.003)


def _goal():
    return conversions.goal_from_preset(preset('cube'))


def test_preset_goal_is_valid_and_round_trips():
    goal = _goal()
    assert conversions.validate_goal(goal, FINGERS, LIMITS) is None
    model = conversions.object_model(goal)
    assert model.normals.shape == (6, 3)
    np.testing.assert_allclose(conversions.grasp_points_in_order(goal, FINGERS),
                               preset('cube').grasp_points)
    position, quaternion = conversions.pose_of(goal)
    pitch = np.radians(25.0)        # the cube's palm pitch: object x tilted toward -z
    expected = np.array([[np.cos(pitch), 0.0, -np.sin(pitch)], [0.0, -1.0, 0.0],
                         [-np.sin(pitch), 0.0, -np.cos(pitch)]])
    np.testing.assert_allclose(quaternion_matrix(quaternion), expected, atol=1e-6)
    np.testing.assert_allclose(position, preset('cube').position)


def _cloud(points):
    fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
              for i, n in enumerate('xyz')]
    data = np.asarray(points, dtype='<f4').tobytes()
    return PointCloud2(height=1, width=len(points), fields=fields, point_step=12,
                       row_step=12 * len(points), data=data, is_dense=True)


def test_point_cloud_geometry_is_triangulated():
    goal = _goal()
    vertices = preset('octagon').vertices
    goal.object_mesh.vertices, goal.object_mesh.triangles = [], []
    goal.object_cloud = _cloud(vertices)
    assert conversions.validate_goal(goal, FINGERS, LIMITS) is None
    assert conversions.object_model(goal).normals.shape == (10, 3)


def _mutate(field, value):
    def apply(goal):
        if field == 'both':
            goal.object_cloud = _cloud(preset('cube').vertices)
        elif field == 'neither':
            goal.object_mesh.vertices, goal.object_mesh.triangles = [], []
        elif field == 'nan_vertex':
            goal.object_mesh.vertices[0].x = math.nan
        elif field == 'flat':
            for v in goal.object_mesh.vertices:
                v.z = 0.0
        else:
            target, name = goal, field.split('.')
            for part in name[:-1]:
                target = getattr(target, part)
            setattr(target, name[-1], value)
        return goal
    return apply


@pytest.mark.parametrize('change, reason', [
    (_mutate('both', None), 'object_cloud and object_mesh: exactly one must be non-empty, '
                            'got both'),
    (_mutate('neither', None), 'object_cloud and object_mesh: exactly one must be non-empty, '
                               'got neither'),
    (_mutate('nan_vertex', None), 'object_mesh: vertices must be finite'),
    (_mutate('flat', None), 'object_mesh: object points span no volume'),
    (_mutate('finger_names', ['thumb', 'index']), 'finger_names: expected 3 names'),
    (_mutate('finger_names', ['thumb', 'index', 'ring']), 'finger_names: unknown finger(s) ring'),
    (_mutate('finger_names', ['thumb', 'index', 'index']), 'finger_names: duplicate'),
    (_mutate('grasp_points', [Point()] * 2), 'grasp_points: expected one per finger (3), got 2'),
    (_mutate('grasp_points', [Point(x=math.inf)] * 3), 'grasp_points: must be finite'),
    (_mutate('object_pose.header.frame_id', 'world'),
     'object_pose.header.frame_id: must be "palm", got "world"'),
    (_mutate('object_pose.pose.position.x', math.nan),
     'object_pose.pose.position: must be finite'),
    (_mutate('object_pose.pose.orientation.w', 3.0), 'object_pose.pose.orientation'),
    (_mutate('localisation_uncertainty.x', -0.001), 'localisation_uncertainty: must be finite'),
    (_mutate('position_control_uncertainty.y', math.nan), 'position_control_uncertainty'),
    (_mutate('required_piope.z', -1.0), 'required_piope: must be finite and non-negative'),
    (_mutate('sampling_resolution', -0.1), 'sampling_resolution: must be finite'),
    (_mutate('time_budget', math.inf), 'time_budget: must be finite'),
    (_mutate('time_budget', 61.0), 'time_budget: 61 s is more than max_time_budget (60 s)'),
    (_mutate('sampling_resolution', 1e-4),
     'sampling_resolution and required_piope: a PIOPE of +-[0.006, 0.004, 0.005] m sampled '
     'every 0.0001 m gives 989901 samples (margin included), more than max_samples (20000)'),
    (_mutate('grasp_points', [Point(x=1.0)] * 3),
     "grasp_points[0] (thumb): 0.9850 m from the object's surface, more than "
     'grasp_point_tolerance (0.01 m)'),
    (_mutate('object_mesh.vertices', [Point()] * 1001),
     'object_mesh.vertices: 1001 is more than max_object_points (1000)'),
])
def test_invalid_goals_name_the_field(change, reason):
    assert conversions.validate_goal(change(_goal()), FINGERS, LIMITS).startswith(reason)


def test_a_huge_uncertainty_names_its_fields_and_the_count():
    goal = _goal()
    goal.required_piope.x = goal.required_piope.y = goal.required_piope.z = 0.0
    goal.localisation_uncertainty.x = goal.localisation_uncertainty.y = 1000.0
    assert conversions.validate_goal(goal, FINGERS, LIMITS) == (
        'sampling_resolution and localisation_uncertainty + position_control_uncertainty: a '
        'PIOPE of +-[1000.0, 1000.0, 0.0] m sampled every 0.008 m gives 62500500001 samples '
        '(margin included), more than max_samples (20000)')


@pytest.mark.parametrize('offsets, point_step', [((0, 4, 8), 4), ((0, 4, 12), 12)])
def test_cloud_fields_past_the_point_step_are_refused(offsets, point_step):
    cloud = PointCloud2(width=8, height=1, point_step=point_step, data=bytes(8 * point_step),
                        fields=[PointField(name=n, offset=o, datatype=PointField.FLOAT32,
                                           count=1) for n, o in zip('xyz', offsets)])
    with pytest.raises(ValueError, match=r'field . at offset \d+ does not fit in point_step'):
        conversions.cloud_points(cloud)


def test_a_point_in_a_concavity_lies_on_a_non_convex_mesh_not_on_its_hull():
    import trimesh

    from icub_grasp_planner.objects import from_mesh, surface_distance
    # An L-shaped prism as two boxes; (25, 10, 10) mm is on the inner face of the L.
    parts = [trimesh.creation.box(bounds=[[0, 0, 0], [0.04, 0.01, 0.02]]),
             trimesh.creation.box(bounds=[[0, 0.01, 0], [0.01, 0.04, 0.02]])]
    shape = trimesh.util.concatenate(parts)
    model = from_mesh(shape.vertices, shape.faces)
    point = [[0.025, 0.01, 0.01]]
    assert not model.convex
    assert surface_distance(model, point)[0] > 0.005
    assert surface_distance(model, point, surface_triangles=shape.triangles)[0] < 1e-9


def test_cache_key_depends_on_what_the_plan_depends_on():
    first, second = _goal(), _goal()
    settings = repr(PlannerConfig())
    key = conversions.cache_key(first, 0.008, settings)
    assert key == conversions.cache_key(second, 0.008, settings)
    assert key != conversions.cache_key(first, 0.008, repr(PlannerConfig(seed=2)))
    assert key != conversions.cache_key(first, 0.008, repr(PlannerConfig(margin_scale=3.5)))
    second.required_piope.x = 0.001
    assert key != conversions.cache_key(second, 0.008, settings)


def test_trajectory_message_keeps_time_monotonic():
    from icub_grasp_planner.optimiser import Trajectory
    times = np.array([0.0, 0.9999999999, 1.0, 2.5])
    trajectory = Trajectory(('a',), times, np.zeros((4, 1)), np.zeros((4, 1)))
    points = conversions.trajectory_message(trajectory).points
    stamps = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in points]
    assert stamps == sorted(stamps)
    assert points[-1].time_from_start.sec == 2 and points[-1].time_from_start.nanosec == 5e8

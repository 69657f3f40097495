"""Property-based: no PlanGrasp goal, however malformed, makes validation raise or run
long; every refusal names a goal field; every goal it passes can be modelled and
sampled within the limits."""

import math
import time

from geometry_msgs.msg import Point
from hypothesis import given, HealthCheck, settings, strategies as st
from icub_grasp_planner import conversions
from icub_grasp_planner.objects import preset
from icub_grasp_planner.piope import margin_count, sample_count
import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

FINGERS = ('thumb', 'index', 'middle')
LIMITS = conversions.GoalLimits(max_samples=20000, max_object_points=2000,
                                max_time_budget=60.0, grasp_point_tolerance=0.01,
                                default_resolution=0.008, margin_scale=3.5,
                                margin_resolution=0.003)
FIELDS = ('object_cloud', 'object_mesh', 'finger_names', 'grasp_points', 'object_pose',
          'localisation_uncertainty', 'position_control_uncertainty', 'required_piope',
          'sampling_resolution', 'time_budget')
FUZZ = settings(max_examples=300, derandomize=True, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])

anything = st.floats(allow_nan=True, allow_infinity=True)
small = st.floats(-0.05, 0.05)
lengths = st.one_of(st.floats(0.0, 0.02), st.floats(1e-12, 1e4), anything)
sometimes = st.sampled_from([True, False, False, False, False])   # one field in five


@st.composite
def clouds(draw):
    """A PointCloud2 with fields, offsets, steps and data of any fit."""
    count = draw(st.integers(0, 40))
    step = draw(st.integers(0, 20))
    offsets = draw(st.lists(st.integers(0, 24), min_size=3, max_size=3))
    types = draw(st.lists(st.sampled_from([PointField.FLOAT32, PointField.FLOAT64,
                                           PointField.UINT8]), min_size=3, max_size=3))
    names = draw(st.sampled_from(['xyz', 'xy', 'xyy', 'abc']))
    fields = [PointField(name=n, offset=o, datatype=t, count=1)
              for n, o, t in zip(names, offsets, types)]
    size = draw(st.one_of(st.just(count * step), st.integers(0, 1000)))
    data = draw(st.one_of(
        st.binary(min_size=size, max_size=size),
        st.just(np.random.default_rng(count).normal(0, 0.02, size // 4 * 4 // 4)
                .astype('<f4').tobytes()[:size])))
    return PointCloud2(height=1, width=count, point_step=step, row_step=count * step,
                       fields=fields, data=data, is_bigendian=draw(st.booleans()))


@st.composite
def goals(draw):
    """A cube goal with any of its fields replaced by something arbitrary."""
    goal = conversions.goal_from_preset(preset('cube'))
    if draw(sometimes):
        goal.object_cloud = draw(clouds())
        if draw(st.integers(0, 5)):
            goal.object_mesh.vertices, goal.object_mesh.triangles = [], []
    elif draw(sometimes):
        count = draw(st.integers(0, 12))
        goal.object_mesh.vertices = [Point(x=draw(small), y=draw(small), z=draw(
            st.one_of(small, anything))) for _ in range(count)]
        triangles = draw(st.lists(st.lists(st.integers(0, 2 ** 32 - 1), min_size=3,
                                           max_size=3), max_size=16))
        for triangle, indices in zip(goal.object_mesh.triangles, triangles):
            triangle.vertex_indices = [i % max(count + draw(st.integers(0, 2)), 1)
                                       for i in indices]
    if draw(sometimes):
        goal.finger_names = draw(st.lists(st.sampled_from(FINGERS + ('ring', '')),
                                          max_size=4))
    if draw(sometimes):
        goal.grasp_points = [Point(x=draw(st.one_of(small, anything)), y=draw(small),
                                   z=draw(small)) for _ in range(draw(st.integers(0, 4)))]
    if draw(sometimes):
        goal.object_pose.header.frame_id = draw(st.sampled_from(['palm', 'world', '']))
        pose = goal.object_pose.pose
        pose.position.x = draw(st.one_of(small, anything))
        pose.orientation.x, pose.orientation.w = draw(anything), draw(anything)
    for name in ('localisation_uncertainty', 'position_control_uncertainty',
                 'required_piope'):
        if draw(sometimes):
            vector = getattr(goal, name)
            vector.x, vector.y, vector.z = draw(lengths), draw(lengths), draw(lengths)
    if draw(sometimes):
        goal.sampling_resolution = draw(lengths)
    if draw(sometimes):
        goal.time_budget = draw(st.one_of(st.floats(0.0, 100.0), anything))
    return goal


@FUZZ
@given(goals())
def test_validation_never_raises_answers_fast_and_names_a_field(goal):
    started = time.monotonic()
    reason = conversions.validate_goal(goal, FINGERS, LIMITS)
    assert time.monotonic() - started < 1.0
    if reason is not None:
        assert reason.startswith(FIELDS), reason
        return
    # What passes can be planned for, within the limits.
    conversions.object_model(goal)
    e_r = conversions.goal_piope(goal)
    resolution = goal.sampling_resolution or LIMITS.default_resolution
    assert sample_count(e_r, resolution) + margin_count(
        e_r, LIMITS.margin_scale, LIMITS.margin_resolution) <= LIMITS.max_samples
    assert math.isfinite(goal.time_budget) and 0.0 <= goal.time_budget <= 60.0

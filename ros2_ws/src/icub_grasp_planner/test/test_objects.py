import numpy as np
import pytest
import trimesh

from icub_hand_description import TABLE_I
from icub_grasp_planner.objects import from_mesh, from_points, grasp_orientation, preset, \
    PRESET_NAMES


@pytest.mark.parametrize('name', PRESET_NAMES)
def test_presets_put_grasp_points_on_the_side_faces(name):
    p = preset(name)
    model = p.model
    distance = p.grasp_points @ model.normals.T - model.offsets
    assert np.all(np.abs(distance.max(axis=-1)) < 1e-9)           # on the surface
    assert np.all(np.abs(p.grasp_points[:, 2]) < p.height / 2)      # not on top or bottom
    assert p.finger_names == ('thumb', 'index', 'middle')
    assert p.position[2] - p.height / 2 > 0.0                       # below the palm frame


def test_table_i_sizes_and_hanoi_widths():
    assert preset('cube').width == TABLE_I['cube']['width']
    np.testing.assert_allclose(preset('octagon').required_piope,
                               TABLE_I['octagon']['required_piope'])
    widths = [preset(f'hanoi_{i}').width for i in range(1, 5)]
    assert widths == [0.034, 0.040, 0.046, 0.052]
    np.testing.assert_allclose(preset('hanoi_2').required_piope,
                               TABLE_I['octagon']['required_piope'])


def test_the_cube_is_grasped_at_25_deg_of_palm_pitch_the_blocks_at_40():
    np.testing.assert_allclose(grasp_orientation(40.0), (0.939693, 0.0, -0.342020, 0.0),
                               atol=1e-6)
    assert preset('cube').orientation == grasp_orientation(25.0)
    for name in PRESET_NAMES[1:]:
        assert preset(name).orientation == grasp_orientation(40.0)


def test_unknown_preset_is_named():
    with pytest.raises(ValueError, match="unknown object preset 'sphere'"):
        preset('sphere')


def test_faces_of_the_hull_merge_coplanar_triangles():
    assert from_points(preset('cube').vertices).normals.shape == (6, 3)
    assert from_points(preset('octagon').vertices).normals.shape == (10, 3)


def test_non_convex_mesh_is_planned_as_its_hull():
    shape = trimesh.creation.annulus(r_min=0.01, r_max=0.02, height=0.02)
    model = from_mesh(shape.vertices, shape.faces)
    assert not model.convex
    assert np.all(model.vertices @ model.normals.T <= model.offsets + 1e-9)


def test_degenerate_points_are_rejected():
    with pytest.raises(ValueError, match='object points must be'):
        from_points(np.zeros((3, 3)))


def test_palm_pose_puts_the_object_at_its_nominal_pose():
    from scipy.spatial.transform import Rotation
    cube = preset('cube')
    object_position, object_orientation = [0.1, -0.2, 0.015], (0.0, 0.0, 0.3826834, 0.9238795)
    position, orientation = cube.palm_pose(object_position, object_orientation)
    palm = Rotation.from_quat(orientation)
    np.testing.assert_allclose(palm.inv().apply(np.subtract(object_position, position)),
                               cube.position, atol=1e-12)
    in_palm = palm.inv() * Rotation.from_quat(object_orientation)
    np.testing.assert_allclose(abs(np.dot(in_palm.as_quat(), cube.orientation)), 1.0, atol=1e-6)

import pathlib

from icub_grasp_planner.objects import preset, PRESET_NAMES
from icub_hand_description import load_hand
from icub_hand_description.urdf import hand_urdf
from icub_grasp_recorder.scene import (desired_forces, HandScene, Mesh, object_shape, PALM_FRAME,
                                       taxel_rgba,
                                       UNKNOWN_OBJECT_SIZE, WORLD_FRAME)
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
import yourdfpy

HAND = load_hand()
SCENE = HandScene(HAND)
PRESETS = {name: preset(name).model for name in PRESET_NAMES}


def test_frames_are_the_urdf_links(tmp_path):
    path = pathlib.Path(tmp_path / 'hand.urdf')
    path.write_text(hand_urdf(HAND))
    robot = yourdfpy.URDF.load(str(path), load_meshes=False)
    rng = np.random.default_rng(7)
    joints = {name: rng.uniform(0.0, 0.3) for name in HAND.joint_names}
    robot.update_cfg(joints)
    transforms = SCENE.transforms(joints, (0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0))
    assert (transforms[0].parent, transforms[0].child) == (WORLD_FRAME, PALM_FRAME)
    assert len(transforms) == 1 + 3 * 4
    for t in transforms[1:]:
        assert t.parent == PALM_FRAME
        expected = robot.get_transform(t.child, PALM_FRAME)
        np.testing.assert_allclose(t.translation, expected[:3, 3], atol=1e-9)
        np.testing.assert_allclose(Rotation.from_quat(t.rotation).as_matrix(), expected[:3, :3],
                                   atol=1e-9)


def test_missing_joints_are_zero_and_no_palm_pose_means_no_world_frame():
    transforms = SCENE.transforms({})
    assert all(t.parent == PALM_FRAME for t in transforms)
    middle_tip = [t for t in transforms if t.child == 'middle_tip'][0]
    np.testing.assert_allclose(middle_tip.translation,
                               HAND.fingers['middle'].joint_positions(0.0, np.zeros(3))[-1])


def test_hand_primitives_cover_palm_and_every_phalanx():
    shapes = SCENE.hand_primitives()
    assert set(shapes) == {PALM_FRAME} | {f'{f}_link{k}' for f in HAND.finger_names
                                          for k in (1, 2, 3)}
    cylinder = shapes['index_link2'][0]
    assert cylinder.kind == 'cylinder'
    assert cylinder.size[2] == pytest.approx(HAND.fingers['index'].link_lengths[1])
    # turned to lie along the link's x axis
    np.testing.assert_allclose(Rotation.from_quat(cylinder.orientation).apply([0, 0, 1]),
                               [1, 0, 0], atol=1e-12)


@pytest.mark.parametrize('value, rgba', [(0, (0.85, 0.85, 0.85, 1.0)), (255, (1.0, 0.0, 0.0, 1.0)),
                                         (-5, (0.85, 0.85, 0.85, 1.0)),
                                         (999, (1.0, 0.0, 0.0, 1.0))])
def test_taxel_colours(value, rgba):
    assert taxel_rgba(value) == pytest.approx(rgba)


def test_taxels_follow_the_tactile_rows():
    values = np.zeros(36)
    values[12 + 4] = 255
    shapes = SCENE.taxel_primitives(['thumb', 'index', 'middle'], values, 12)
    assert sorted(shapes) == ['index_link3', 'middle_link3', 'thumb_link3']
    assert shapes['index_link3'][4].rgba == pytest.approx((1.0, 0.0, 0.0, 1.0))
    np.testing.assert_allclose(shapes['index_link3'][4].position,
                               HAND.fingertip.taxel_positions[4])
    assert SCENE.taxel_primitives(['index', 'ring'], np.zeros(20), 10) == {}


@pytest.mark.parametrize('object_id, vertices', [('cube', 8), ('octagon', 16), ('hanoi_2', 16),
                                                 ('cube_1', 8)])
def test_objects_are_drawn_from_presets(object_id, vertices):
    shape = object_shape(object_id, PRESETS)
    assert isinstance(shape, Mesh) and len(shape.vertices) == vertices


def test_an_unknown_object_is_a_small_sphere():
    shape = object_shape('teapot', PRESETS)
    assert shape.kind == 'sphere' and shape.size[0] == UNKNOWN_OBJECT_SIZE


@pytest.mark.parametrize('status, previous, expected', [
    ('GRASP: every finger in contact; thumb g_d 120.0, index g_d 60.0, middle g_d 60.0',
     {}, {'thumb': 120.0, 'index': 60.0, 'middle': 60.0}),
    ('HOLD: forces at g_d - 10 or more for 0.6 s: thumb 127.0/120.0', {'thumb': 120.0},
     {'thumb': 120.0}),
    ('OPEN: ~/open called', {'thumb': 120.0}, {'thumb': 0.0}),
    ('HOLD -> OPEN: open requested', {'thumb': 120.0, 'index': 60.0},
     {'thumb': 0.0, 'index': 0.0}),
    ('IDLE: ready', {}, {}),
])
def test_desired_forces_from_the_controller_status(status, previous, expected):
    assert desired_forces(status, previous) == expected

import numpy as np
import pytest

from icub_hand_description import (box_vertices, load_hand, octagonal_prism_vertices, rotate,
                                   TABLE_I)

HAND = load_hand()


def test_names_follow_icub():
    assert HAND.finger_names == ('thumb', 'index', 'middle')
    assert HAND.motor_names == ('r_hand_finger', 'r_thumb_oppose', 'r_thumb_proximal',
                                'r_thumb_distal', 'r_index_proximal', 'r_index_distal',
                                'r_middle_proximal', 'r_middle_distal')
    assert len(HAND.joint_names) == 11 == len(set(HAND.joint_names))
    assert HAND.fingers['middle'].theta0_motor is None


@pytest.mark.parametrize('motor', [0.0, 0.4, 1.3, np.pi])
def test_free_motion_coupling_is_icub_half_split(motor):
    for finger in HAND.fingers.values():
        q2, q3 = finger.coupling.free_motion_joints(motor)
        assert q2 == pytest.approx(motor / 2) and q3 == pytest.approx(motor / 2)
        assert finger.coupling.motor_from_joints(q2, q3) == pytest.approx(motor)


def test_free_motion_coupling_follows_stiffness_ratio():
    coupling = HAND.fingers['index'].coupling
    stiffer = type(coupling)(coupling.pulley_radii, coupling.motor_pulley_radius,
                             np.array([0.03, 0.02]))
    q2, q3 = stiffer.free_motion_joints(1.0)
    assert q2 / q3 == pytest.approx(2.0 / 3.0)       # k_i q_i = r_i F, eq. (11)
    assert stiffer.motor_from_joints(q2, q3) == pytest.approx(1.0)


def test_extended_fingertips_match_urdf_within_splay():
    # Tips at q = 0 from the URDF (mm, dh frame); the description drops the splay.
    tips = {'index': (81.2, -30.1, -10.4), 'middle': (84.4, -7.6, -11.6)}
    for name, urdf_tip in tips.items():
        tip = HAND.fingers[name].joint_positions(0.0, [0.0, 0.0, 0.0])[-1] * 1000
        assert np.linalg.norm(tip - urdf_tip) < 5.0
    thumb_tip = HAND.fingers['thumb'].joint_positions(np.pi / 2, [0.0, 0.0, 0.0])[-1] * 1000
    assert np.linalg.norm(thumb_tip - (-18.7, -7.7, 84.3)) < 7.0


def test_flexion_moves_tips_toward_palm_side():
    for name, finger in HAND.fingers.items():
        theta0 = np.pi / 2 if name == 'thumb' else 0.0
        extended = finger.joint_positions(theta0, [0.0, 0.0, 0.0])[-1]
        flexed = finger.joint_positions(theta0, [0.5, 0.5, 0.5])[-1]
        if name == 'thumb':
            assert flexed[0] > extended[0]       # the opposed thumb closes toward +x
        else:
            assert flexed[2] > extended[2]       # fingers close toward +z


def test_link_lengths_are_kept_by_forward_kinematics():
    rng = np.random.default_rng(3)
    for finger in HAND.fingers.values():
        q = rng.uniform(0, np.pi / 2, size=(50, 3))
        theta0 = rng.uniform(*finger.theta0_range, size=50)
        points = finger.joint_positions(theta0, q)
        lengths = np.linalg.norm(np.diff(points, axis=-2), axis=-1)
        np.testing.assert_allclose(lengths, np.broadcast_to(finger.link_lengths, (50, 3)))


def test_link_rotations_are_proper_and_follow_links():
    finger = HAND.fingers['thumb']
    q = np.array([0.3, 0.6, 0.2])
    rotations = finger.link_rotations(1.2, q)
    points = finger.joint_positions(1.2, q)
    for i in range(3):
        np.testing.assert_allclose(rotations[i].T @ rotations[i], np.eye(3), atol=1e-12)
        assert np.linalg.det(rotations[i]) == pytest.approx(1.0)
        direction = (points[i + 1] - points[i]) / finger.link_lengths[i]
        np.testing.assert_allclose(rotations[i][:, 0], direction, atol=1e-12)


def test_theta0_motor_maps_round_trip():
    index = HAND.fingers['index']
    assert index.theta0_from_motor(0.0) == pytest.approx(np.deg2rad(20))
    assert index.motor_from_theta0(index.theta0_from_motor(0.6)) == pytest.approx(0.6)
    with pytest.raises(ValueError, match="finger 'middle' has no theta0 motor"):
        HAND.fingers['middle'].motor_from_theta0(0.1)


def test_free_motion_joints_of_the_whole_hand():
    motors = np.zeros(8)
    motors[HAND.motor_index('r_index_distal')] = 1.0
    motors[HAND.motor_index('r_thumb_oppose')] = 1.5
    joints = dict(zip(HAND.joint_names, HAND.free_motion_joints(motors)))
    assert joints['r_hand_index_2_joint'] == joints['r_hand_index_3_joint'] == 0.5
    assert joints['r_hand_thumb_0_joint'] == 1.5
    assert joints['r_hand_index_0_joint'] == pytest.approx(np.deg2rad(20))
    assert HAND.free_motion_joints(np.zeros((4, 8))).shape == (4, 11)


def test_unknown_motor_is_named():
    with pytest.raises(ValueError, match="unknown motor 'r_pinky'"):
        HAND.motor('r_pinky')


def test_taxels_lie_on_the_pad():
    tip = HAND.fingertip
    assert tip.taxel_positions.shape == (12, 3) == tip.taxel_normals.shape
    distal = HAND.fingers['index'].link_lengths[2]
    radius = HAND.fingers['index'].phalanx_radius
    # on the distal capsule's surface, each at its outward normal from the link's axis
    on_axis = np.zeros_like(tip.taxel_positions)
    on_axis[:, 0] = np.clip(tip.taxel_positions[:, 0], 0.0, distal)
    np.testing.assert_allclose(tip.taxel_positions, on_axis + radius * tip.taxel_normals,
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(tip.taxel_normals, axis=1), 1.0)
    # within the pad: its last pad_length of the capsule, the rounded end included
    assert np.all(tip.taxel_positions[:, 0] >= distal + radius - tip.pad_length)
    assert np.sum(tip.taxel_positions[:, 0] > distal) == 9     # three rows on the end
    assert np.all(tip.taxel_normals[:, 1] > 0)        # all face the flexion side


def test_rotate_is_rodrigues():
    np.testing.assert_allclose(rotate(np.array([0, 0, 1.0]), np.pi / 2, np.array([1.0, 0, 0])),
                               [0, 1, 0], atol=1e-12)


def test_object_shapes():
    assert box_vertices([0.03, 0.03, 0.03]).shape == (8, 3)
    prism = octagonal_prism_vertices(TABLE_I['octagon']['width'], 0.03)
    assert prism.shape == (16, 3)
    assert np.max(prism[:, 0]) == pytest.approx(0.020)        # flats face +-x
    with pytest.raises(ValueError, match='box size must be 3 positive finite extents'):
        box_vertices([0.03, -1, 0.03])
    with pytest.raises(ValueError, match='octagonal prism needs positive finite width'):
        octagonal_prism_vertices(float('nan'), 0.03)

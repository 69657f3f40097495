import pathlib
import xml.etree.ElementTree as ElementTree

from icub_hand_description import load_hand
from icub_hand_description.urdf import hand_urdf, ROOT_LINK, rpy_from_matrix, URDF_FILE
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
import yourdfpy

HAND = load_hand()
PACKAGED = pathlib.Path(__file__).resolve().parents[1] / 'urdf' / URDF_FILE


@pytest.fixture(scope='module')
def robot(tmp_path_factory):
    path = tmp_path_factory.mktemp('urdf') / URDF_FILE
    path.write_text(hand_urdf(HAND))
    return yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)


def test_packaged_urdf_is_current():
    # Regenerate with: scripts/run ros2_ws/install/icub_hand_description/lib/
    #   icub_hand_description/write_urdf ros2_ws/src/icub_hand_description/urdf
    assert PACKAGED.read_text() == hand_urdf(HAND)


def test_links_and_joints_follow_the_description(robot):
    assert robot.base_link == ROOT_LINK
    movable = [name for name, joint in robot.joint_map.items() if joint.type == 'revolute']
    assert sorted(movable) == sorted(HAND.joint_names)
    for finger in HAND.fingers.values():
        for k, name in enumerate(finger.joint_names):
            joint = robot.joint_map[name]
            assert joint.child == f'{finger.name}_link{k + 1}'
            assert (joint.limit.lower, joint.limit.upper) == pytest.approx(
                tuple(finger.joint_ranges[k]))
    root = ElementTree.fromstring(hand_urdf(HAND))
    names = [link.get('name') for link in root.iter('link')]
    assert len(names) == len(set(names)) == 1 + 2 + 3 * 4     # palm, 2 theta0, 3 x (3 + tip)


@pytest.mark.parametrize('seed', range(5))
def test_forward_kinematics_equal_the_description(robot, seed):
    rng = np.random.default_rng(seed)
    configuration = {}
    expected = {}
    for finger in HAND.fingers.values():
        low, high = np.asarray(finger.theta0_range)
        theta0 = rng.uniform(low, high) if finger.theta0_joint else 0.0
        q = rng.uniform(finger.joint_ranges[:, 0], finger.joint_ranges[:, 1])
        if finger.theta0_joint:
            configuration[finger.theta0_joint] = theta0
        configuration.update(zip(finger.joint_names, q))
        positions = finger.joint_positions(theta0, q)              # (4, 3): joints 1-3, tip
        rotations = finger.link_rotations(theta0, q)               # (3, 3, 3)
        for k in range(3):
            expected[f'{finger.name}_link{k + 1}'] = (positions[k], rotations[k])
        expected[f'{finger.name}_tip'] = (positions[3], rotations[2])
    robot.update_cfg(configuration)
    for link, (position, rotation) in expected.items():
        transform = robot.get_transform(link, ROOT_LINK)
        np.testing.assert_allclose(transform[:3, 3], position, atol=1e-9, err_msg=link)
        np.testing.assert_allclose(transform[:3, :3], rotation, atol=1e-9, err_msg=link)


@pytest.mark.parametrize('seed', range(3))
def test_rpy_round_trips(seed):
    matrix = Rotation.random(random_state=seed).as_matrix()
    rpy = rpy_from_matrix(matrix)
    np.testing.assert_allclose(Rotation.from_euler('xyz', rpy).as_matrix(), matrix, atol=1e-12)

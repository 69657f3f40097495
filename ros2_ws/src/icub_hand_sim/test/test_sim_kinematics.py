"""The model agrees with the description's forward kinematics (eq. 3) within 0.1 mm."""

import mujoco
import numpy as np
import pytest

from icub_hand_sim.simulator import HandSimulator

TOLERANCE = 1e-4  # m


@pytest.fixture(scope='module')
def sim(hand):
    return HandSimulator(hand)


def _palm_frame(sim):
    body = sim.model.body('hand_base').id
    return sim.data.xpos[body].copy(), sim.data.xmat[body].reshape(3, 3).copy()


@pytest.mark.parametrize('finger_name', ['thumb', 'index', 'middle'])
def test_joint_and_tip_positions_match_description(sim, finger_name):
    hand = sim.hand
    finger = hand.fingers[finger_name]
    rng = np.random.default_rng(11)
    names = list(hand.joint_names)
    for _ in range(50):
        theta0 = rng.uniform(*finger.theta0_range)
        q = rng.uniform(finger.joint_ranges[:, 0], finger.joint_ranges[:, 1])
        qpos = sim.data.qpos
        if finger.theta0_joint:
            qpos[sim._joint_qpos[names.index(finger.theta0_joint)]] = theta0
        for name, value in zip(finger.joint_names, q):
            qpos[sim._joint_qpos[names.index(name)]] = value
        mujoco.mj_kinematics(sim.model, sim.data)
        origin, rotation = _palm_frame(sim)
        expected = finger.joint_positions(theta0, q)                 # (4, 3) palm frame
        expected_rotations = finger.link_rotations(theta0, q)       # (3, 3, 3)
        for link in range(3):
            body = sim.model.body(f'{finger_name}_link{link + 1}').id
            palm = rotation.T @ (sim.data.xpos[body] - origin)
            np.testing.assert_allclose(palm, expected[link], atol=TOLERANCE)
            body_rotation = rotation.T @ sim.data.xmat[body].reshape(3, 3)
            np.testing.assert_allclose(body_rotation, expected_rotations[link], atol=1e-6)
        tip = rotation.T @ (sim.data.site(f'{finger_name}_tip').xpos - origin)
        np.testing.assert_allclose(tip, expected[3], atol=TOLERANCE)
        distal = expected_rotations[2]
        for index, taxel in enumerate(hand.fingertip.taxel_positions):
            site = rotation.T @ (sim.data.site(f'{finger_name}_taxel_{index}').xpos - origin)
            np.testing.assert_allclose(site, expected[2] + distal @ taxel, atol=TOLERANCE)
    sim.reset()


def test_palm_faces_down_at_the_standard_pose(sim):
    _, rotation = _palm_frame(sim)
    np.testing.assert_allclose(rotation, np.diag([1.0, -1.0, -1.0]), atol=1e-9)

"""Under-actuation: free motion follows eq. (11); a blocked phalanx leaves the other flexing."""

import numpy as np
import pytest

from icub_hand_sim.scene import SceneObjectSpec
from icub_hand_sim.simulator import HandSimulator, SimConfig


def _settle(sim, motors, periods=75):
    for _ in range(periods):
        sim.step_control_period(motors)


@pytest.mark.parametrize('finger_name', ['thumb', 'index', 'middle'])
def test_free_motion_follows_eq_11(hand, finger_name):
    finger = hand.fingers[finger_name]
    sim = HandSimulator(hand)
    distal = hand.motor_index(finger.distal_motor)
    joint2 = hand.joint_names.index(finger.joint_names[1])
    for motor in (0.5, 1.5, 2.5):
        command = np.array([m.lower for m in hand.motors])
        command[distal] = motor
        _settle(sim, command)
        q2, q3 = sim.joint_positions()[joint2:joint2 + 2]
        reading = sim.motor_positions()[distal]
        # The encoder reads the tendon length / r_m; the springs share it as eq. (11).
        assert reading == pytest.approx(finger.coupling.motor_from_joints(q2, q3), abs=1e-9)
        np.testing.assert_allclose((q2, q3), finger.coupling.free_motion_joints(reading),
                                   atol=0.01)
        assert reading == pytest.approx(motor, abs=0.05)   # servo error under spring load


def test_blocked_middle_phalanx_lets_the_distal_joint_flex(hand, index_straight):
    motors = index_straight
    config = SimConfig(initial_base_position=(0.0, 0.0, 0.06),
                       initial_motor_positions=tuple(motors))
    sim = HandSimulator(hand, config)
    joint2 = sim.data.body('index_link2').xpos.copy()
    joint3 = sim.data.body('index_link3').xpos.copy()
    radius = hand.fingers['index'].phalanx_radius
    # A heavy block under the middle phalanx only, 1 mm below it, clear of link 3.
    top = joint2[2] - radius - 0.001
    x0, x1 = joint2[0] + 0.003, joint3[0] - radius - 0.0015
    block = SceneObjectSpec('block', 'box', (x1 - x0, 0.010, top),
                            ((x0 + x1) / 2.0, joint2[1], top / 2.0), mass=50.0)
    sim.set_objects([block])
    distal = hand.motor_index('r_index_distal')
    index2 = hand.joint_names.index('r_hand_index_2_joint')
    previous_q3 = 0.0
    for motor in (0.5, 1.0, 1.5):
        command = motors.copy()
        command[distal] = motor
        _settle(sim, command)
        q2, q3 = sim.joint_positions()[index2:index2 + 2]
        free_q2, free_q3 = hand.fingers['index'].coupling.free_motion_joints(motor)
        assert q2 < 0.3 < free_q2 + 0.2, f'middle phalanx not blocked: q2 = {q2}'
        assert q3 > free_q3 + 0.1 and q3 > previous_q3 + 0.2, f'distal stopped: q3 = {q3}'
        previous_q3 = q3
    assert sim.warnings() == {}

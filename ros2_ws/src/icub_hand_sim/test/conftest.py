"""Fixtures of the hand simulator tests: the hand, and poses that put a finger on a cube."""

from icub_hand_description import load_hand, TABLE_I
import numpy as np
import pytest

from icub_hand_sim.scene import cube
from icub_hand_sim.simulator import HandSimulator, SimConfig


@pytest.fixture(scope='session')
def hand():
    return load_hand()


@pytest.fixture
def index_straight(hand) -> np.ndarray:
    """Motor angles (8,) rad: everything open, the index finger without abduction."""
    motors = np.array([m.lower for m in hand.motors])
    motors[hand.motor_index('r_hand_finger')] = hand.motor('r_hand_finger').upper
    return motors


@pytest.fixture
def index_on_cube(hand, index_straight):
    """Factory: a simulator (SimConfig keywords) with a cube 2 mm under the index pad."""
    def build(**config) -> HandSimulator:
        probe = HandSimulator(hand, SimConfig(initial_base_position=(0.0, 0.0, 0.1),
                                              initial_motor_positions=tuple(index_straight)))
        joint3 = probe.data.body('index_link3').xpos.copy()
        radius = hand.fingers['index'].phalanx_radius
        base_z = 0.1 - (joint3[2] - radius - TABLE_I['cube']['height'] - 0.002)
        # Centred under the pad, shifted away from the middle finger.
        position = (joint3[0] + hand.fingertip.pad_length / 2.0, joint3[1] + 0.005, None)
        return HandSimulator(hand, SimConfig(initial_base_position=(0.0, 0.0, base_z),
                                             initial_motor_positions=tuple(index_straight),
                                             **config), [cube(position)])
    return build

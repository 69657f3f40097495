import math

import numpy as np
import pytest

from icub_hand_description import load_hand
from icub_grasp_controller.trajectory import MotorTrajectory

HAND = load_hand()


def test_sample_and_velocity():
    traj = MotorTrajectory.from_points(HAND, ['r_index_proximal', 'r_index_distal'],
                                       [0.0, 1.0, 2.0], [[0.0, 0.0], [0.5, 1.0], [0.5, 2.0]])
    assert np.allclose(traj.sample(0.5), [0.25, 0.5])
    assert np.allclose(traj.sample(5.0), [0.5, 2.0])
    assert np.allclose(traj.velocity(0.5), [0.5, 1.0])
    assert np.allclose(traj.velocity(1.5), [0.0, 1.0])
    assert np.allclose(traj.velocity(2.0), [0.0, 0.0])
    out = traj.apply(0.5, np.zeros(8))
    assert out[HAND.motor_index('r_index_distal')] == pytest.approx(0.5)
    assert traj.duration == 2.0


@pytest.mark.parametrize('names, times, positions, text', [
    ([], [0.0], [[]], 'trajectory.joint_names is empty'),
    (['r_index_proximal', 'r_index_proximal'], [0.0], [[0.0, 0.0]],
     "trajectory.joint_names has duplicates: ['r_index_proximal', 'r_index_proximal']"),
    (['r_ring'], [0.0], [[0.0]], "trajectory.joint_names: unknown motor 'r_ring'"),
    (['r_index_proximal'], [], [], 'trajectory.points is empty'),
    (['r_index_proximal'], [0.0, 0.0], [[0.0], [0.1]],
     'trajectory.points[1].time_from_start 0.0 s does not increase'),
    (['r_index_proximal'], [-1.0], [[0.0]], 'trajectory.points[0].time_from_start is -1.0'),
    (['r_index_proximal'], [0.0], [[math.nan]],
     'trajectory.points[0].positions: r_index_proximal is nan'),
    (['r_index_proximal'], [0.0], [[0.0, 1.0]],
     'trajectory.points[0].positions has 2 values for 1 joint_names'),
    (['r_index_proximal'], [0.0], [[2.0]],
     'trajectory.points[0].positions: r_index_proximal = 2.0 rad outside'),
])
def test_invalid_points_name_the_field(names, times, positions, text):
    with pytest.raises(ValueError) as error:
        MotorTrajectory.from_points(HAND, names, times, positions)
    assert str(error.value).startswith(text)

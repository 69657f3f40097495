"""Tactile: 0 with no load, rising with force, saturating at 255, a pressed pad reads."""

import numpy as np
import pytest

from icub_hand_sim.simulator import HandSimulator, SimConfig
from icub_hand_sim.tactile import TactileModel


def _model(noise=0.0, seed=0):
    return TactileModel(full_scale_force=1.0, noise_std=noise, rng=np.random.default_rng(seed))


def test_reading_is_zero_without_load_and_saturates():
    readings = _model().read(np.array([0.0, 0.5, 1.0, 5.0, np.inf]))
    assert readings.dtype == np.uint8
    assert readings.tolist() == [0, 128, 255, 255, 255]


def test_reading_rises_with_force():
    readings = _model(noise=0.5).read(np.linspace(0.0, 1.0, 50))
    assert np.all(np.diff(readings.astype(int)) >= -2)
    assert readings[-1] > readings[0] + 200


def test_noise_is_seeded():
    forces = np.full(100, 0.3)
    np.testing.assert_array_equal(_model(1.0, seed=4).read(forces),
                                  _model(1.0, seed=4).read(forces))
    assert np.std(_model(1.0).read(forces).astype(float)) > 0.5


@pytest.mark.parametrize('arguments, message', [
    ((0.0, 0.5), 'full_scale_force must be > 0 N, got 0.0'),
    ((float('nan'), 0.5), 'full_scale_force must be > 0 N, got nan'),
    ((1.0, -1.0), 'noise_std must be >= 0 counts, got -1.0'),
])
def test_bad_arguments_are_refused(arguments, message):
    with pytest.raises(ValueError, match=message):
        TactileModel(*arguments, rng=np.random.default_rng(0))


def test_nothing_touching_reads_zero(hand):
    sim = HandSimulator(hand, SimConfig(tactile_noise_std=0.0))
    sim.set_motor_targets(sim.motor_upper)
    for _ in range(100):
        sim.step_control_period()
        assert not sim.tactile().any()
    noisy = HandSimulator(hand, SimConfig(tactile_noise_std=0.5))
    for _ in range(10):
        noisy.step_control_period()
        assert noisy.tactile().max() <= 3          # only the noise floor


def _press(sim, motors, proximal):
    command = motors.copy()
    command[sim.hand.motor_index('r_index_proximal')] = proximal
    for _ in range(50):
        sim.step_control_period(command)
    return sim.tactile(), sim.tactile_forces()


def test_pressed_fingertip_reads_above_noise_and_rises_with_force(index_on_cube, index_straight):
    sim = index_on_cube()
    free, _ = _press(sim, index_straight, 0.0)
    assert free.max() <= 3
    light, light_forces = _press(sim, index_straight, 0.06)
    firm, firm_forces = _press(sim, index_straight, 0.12)
    index = sim.hand.finger_names.index('index')
    assert light[index].max() > 10                   # 20 noise deviations
    assert firm_forces[index].sum() > light_forces[index].sum()
    assert firm[index].astype(int).sum() > light[index].astype(int).sum()
    others = [i for i in range(3) if i != index]
    assert free[others].max() <= 3 and firm[others].max() <= 3
    assert sim.warnings() == {}


def test_pressed_fingertip_saturates(index_on_cube, index_straight):
    sim = index_on_cube(tactile_full_scale_force=0.1)
    readings, _ = _press(sim, index_straight, 0.3)
    assert readings[sim.hand.finger_names.index('index')].max() == 255

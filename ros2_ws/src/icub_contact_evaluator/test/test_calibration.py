import numpy as np
import pytest
import yaml

from icub_contact_evaluator.calibration import (
    calibrate, CalibrationSettings, parameters_yaml, Recording, recorded_signals)
from icub_contact_evaluator.contact import ContactConfig, ContactEvaluator, hall_deviation
from icub_hand_description import load_hand

HAND = load_hand()
FINGERS = [HAND.fingers[name] for name in HAND.finger_names]
SAMPLES = 500
CONFIG = ContactConfig(force_disturbance_thresholds=[1.0] * 3,
                       tactile_force_thresholds=[1.0] * 3, hall_deviation_thresholds=[1.0] * 3)


def no_contact_recording(seed=11, noise=(1.0, 3.0, 0.0), hall_noise=(0.01, 0.02, 0.0)):
    """Fingers sweeping freely with taxel noise (8-bit) and Hall noise (rad) per finger."""
    rng = np.random.default_rng(seed)
    stamps = np.arange(SAMPLES) * 20_000_000
    taxels = np.clip(np.round(np.abs(rng.normal(0.0, 1.0, (SAMPLES, 3, 12)))
                              * np.asarray(noise)[None, :, None]), 0, 255)
    motors = np.tile(1.5 - 1.5 * np.cos(np.linspace(0.0, 4 * np.pi, SAMPLES))[:, None], (1, 3))
    joints = np.stack([f.coupling.free_motion_joints(motors[:, i])
                       for i, f in enumerate(FINGERS)], axis=1)
    joints = joints + rng.normal(0.0, 1.0, joints.shape) * np.asarray(hall_noise)[None, :, None]
    return Recording(finger_names=HAND.finger_names, stamps_ns=stamps, taxels=taxels,
                     distal_joints=joints, distal_motors=motors)


def test_thresholds_are_the_documented_multiple_of_the_noise():
    recording = no_contact_recording()
    settings = CalibrationSettings()
    calibration = calibrate(recording, FINGERS, CONFIG, settings)
    signals = recorded_signals(recording, FINGERS, CONFIG)
    for parameter, name, floor, margin in [
            ('tactile_force_thresholds', 'tactile_force', 1.0, 2.0),
            ('force_disturbance_thresholds', 'force_disturbance', 1.0, 2.0),
            ('hall_deviation_thresholds', 'hall_deviation', 0.005, 0.02)]:
        level = np.percentile(signals[name], 95.0, axis=0)
        np.testing.assert_allclose(calibration.noise_levels[name], level)
        np.testing.assert_allclose(calibration.thresholds[parameter],
                                   2.0 * np.maximum(level, floor) + margin)
    # The noisier finger gets the higher threshold; a silent one the floor.
    tactile = calibration.thresholds['tactile_force_thresholds']
    assert tactile[1] > tactile[0] > tactile[2] == pytest.approx(4.0)
    hall = calibration.thresholds['hall_deviation_thresholds']
    assert hall[1] > hall[0] > hall[2] == pytest.approx(0.03)


def test_calibrated_thresholds_report_no_contact_on_fresh_noise():
    calibration = calibrate(no_contact_recording(seed=1), FINGERS, CONFIG)
    config = ContactConfig(**{name: values for name, values in calibration.thresholds.items()})
    fresh = no_contact_recording(seed=2)
    evaluator = ContactEvaluator(config)
    hall = hall_deviation(FINGERS, fresh.distal_joints, fresh.distal_motors)
    assert not any(evaluator.update(stamp, taxels, h).in_contact.any()
                   for stamp, taxels, h in zip(fresh.stamps_ns, fresh.taxels, hall))


def test_parameter_file_loads_as_node_parameters(tmp_path):
    calibration = calibrate(no_contact_recording(), FINGERS, CONFIG)
    text = parameters_yaml(calibration)
    assert text.startswith('# Written by calibrate_contacts from 500 no-contact samples.')
    parameters = yaml.safe_load(text)['contact_evaluator']['ros__parameters']
    assert set(parameters) == {'force_disturbance_thresholds', 'tactile_force_thresholds',
                               'hall_deviation_thresholds'}
    for name, values in parameters.items():
        assert all(isinstance(v, float) for v in values)
        np.testing.assert_allclose(values, calibration.thresholds[name], atol=1e-4)
    ContactConfig(**parameters)


def test_recording_round_trip(tmp_path):
    recording = no_contact_recording()
    recording.save(tmp_path / 'quiet.npz')
    loaded = Recording.load(tmp_path / 'quiet.npz')
    assert loaded.finger_names == recording.finger_names
    for name in ('stamps_ns', 'taxels', 'distal_joints', 'distal_motors'):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(recording, name))


@pytest.mark.parametrize('change, message', [
    ({'stamps_ns': [0, 0, 1]}, 'stamps_ns must be strictly increasing'),
    ({'stamps_ns': [0]}, 'taxels must have shape (1, 3, 12), got (3, 3, 12)'),
    ({'distal_motors': np.zeros((3, 2))}, 'distal_motors must have shape (3, 3), got (3, 2)'),
    ({'taxels': np.full((3, 3, 12), np.nan)}, 'taxels must be finite'),
])
def test_bad_recording_raises(change, message):
    fields = dict(finger_names=HAND.finger_names, stamps_ns=[0, 1, 2],
                  taxels=np.zeros((3, 3, 12)), distal_joints=np.zeros((3, 3, 2)),
                  distal_motors=np.zeros((3, 3))) | change
    with pytest.raises(ValueError) as error:
        Recording(**fields)
    assert str(error.value) == message


@pytest.mark.parametrize('change, message', [
    ({'percentile': 0.0}, 'percentile must lie in (0, 100], got 0.0'),
    ({'factor': -1.0}, 'factor must be positive, got -1.0'),
    ({'hall_margin': -0.1}, 'hall_margin must not be negative, got -0.1'),
])
def test_bad_settings_raise(change, message):
    with pytest.raises(ValueError) as error:
        CalibrationSettings(**change)
    assert str(error.value) == message

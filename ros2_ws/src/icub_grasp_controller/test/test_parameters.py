from icub_hand_description import load_hand
from icub_hand_description.schema import from_values, specs
import numpy as np
import pytest

from icub_grasp_controller.baseline import default_baseline_config
from icub_grasp_controller.parameters import GraspControllerParameters
from icub_grasp_controller.state_machine import ControllerConfig

HAND = load_hand()


def test_defaults_are_the_cores():
    config = GraspControllerParameters().controller_config(HAND)
    baseline = default_baseline_config(HAND)
    np.testing.assert_array_equal(config.baseline.waypoints, baseline.waypoints)
    np.testing.assert_array_equal(config.baseline.velocities, baseline.velocities)
    assert config.baseline.thresholds == baseline.thresholds
    assert config.open_posture is None and config.force_pid.ki == 0.015
    assert config.grasp_timeout == ControllerConfig.grasp_timeout


def test_one_parameter_per_motor_and_finger_of_the_hand():
    names = set(specs(GraspControllerParameters))
    assert {f'baseline.waypoints.{m}' for m in HAND.motor_names} <= names
    assert {f'baseline.thresholds.{f}' for f in HAND.finger_names} <= names
    assert {'force_pid.kp', 'force_pid.output_max', 'baseline.contact_model'} <= names


@pytest.mark.parametrize('values, message', [
    ({'publish_rate_hz': 0.0}, 'publish_rate_hz must be > 0, got 0.0'),
    ({'open_speed': float('nan')}, 'open_speed must be finite, got nan'),
    ({'force_pid.ki': -0.1}, 'force_pid.ki must be >= 0, got -0.1'),
    ({'desired_force_min': 70.0},
     'desired_force_min 70.0 must be in [0, desired_force_max 60.0]'),
    ({'baseline.contact_model': 'visual'},
     "baseline.contact_model must be one of springy, tactile, got 'visual'"),
    ({'baseline.waypoints.r_hand_finger': [0.0]},
     'baseline.waypoints.<motor> must all have the same length'),
    ({'open_posture': [0.0] * 3}, 'open_posture needs 8 values (hand.motor_names), got 3'),
])
def test_bad_values_are_refused_naming_the_parameter(values, message):
    with pytest.raises(ValueError) as error:
        from_values(GraspControllerParameters, values)
    assert str(error.value) == message

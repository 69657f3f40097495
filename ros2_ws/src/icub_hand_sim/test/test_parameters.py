from icub_hand_description.schema import from_values, specs
import pytest

from icub_hand_sim.mjcf import ModelOptions
from icub_hand_sim.parameters import HandSimParameters
from icub_hand_sim.simulator import SimConfig


def test_defaults_build_the_simulators_default_config():
    assert HandSimParameters().sim_config() == SimConfig()
    assert specs(HandSimParameters)['timestep_s'].default == ModelOptions.timestep


def test_values_reach_the_simulator_config_under_its_field_names():
    config = from_values(HandSimParameters, {
        'timestep_s': 0.001, 'tactile_full_scale_force_n': 2.0,
        'position_error_m': [0.003, 0.002, 0.001],
        'initial_base_orientation': [0.0, 1.0, 0.0, 0.0], 'base_linear_speed': 0.2,
        'seed': 4}).sim_config()
    assert config.model.timestep == 0.001 and config.tactile_full_scale_force == 2.0
    assert config.position_error == (0.003, 0.002, 0.001)
    assert config.initial_base_quat_xyzw == (0.0, 1.0, 0.0, 0.0)
    assert config.base_linear_speed == 0.2 and config.seed == 4


@pytest.mark.parametrize('values, message', [
    ({'lockstep_timeout_s': 0.0}, 'lockstep_timeout_s must be > 0, got 0.0'),
    ({'free_run_until_s': -1.0}, 'free_run_until_s must be >= 0, got -1.0'),
    ({'real_time_factor': 2000.0}, 'real_time_factor must be in [0, 1000], got 2000.0'),
    ({'position_error_m': [0.001, -0.002, 0.0]},
     'position_error_m must be 3 half-widths >= 0 m, got [0.001, -0.002, 0.0]'),
    ({'initial_scene': 'kitchen'}, "initial_scene must be one of scene, scene_cube, "
     "scene_octagon, scene_hanoi, got 'kitchen'"),
    ({'initial_base_position': [0.0, 0.0]}, 'initial_base_position must have 3 values, got '
     '[0.0, 0.0]'),
    ({'lockstep': True, 'clock_period_s': 0.1},
     'lockstep needs a /clock at least every control period (0.02 s), but clock_period_s '
     'would be 0.1 s'),
    ({'timestep_s': 0.003}, 'control_period (0.02 s) must be a positive multiple of the '
     'timestep (0.003 s)'),
])
def test_bad_values_are_refused_naming_the_parameter(values, message):
    with pytest.raises(ValueError) as error:
        from_values(HandSimParameters, values)
    assert str(error.value) == message


def test_read_only_parameters_are_those_read_at_start_up():
    assert {name for name, spec in specs(HandSimParameters).items() if not spec.info.live} == {
        'seed', 'timestep_s', 'tactile_noise_std', 'tactile_full_scale_force_n',
        'initial_base_position', 'initial_base_orientation', 'initial_scene', 'viewer'}

from icub_hand_description.schema import from_values
import pytest

from icub_grasp_planner.optimiser import PlannerConfig
from icub_grasp_planner.parameters import PlannerParameters


def test_defaults_build_the_planners_default_config():
    assert PlannerParameters().planner_config() == PlannerConfig()


def test_a_goals_seed_and_budget_override_the_parameters():
    config = PlannerParameters(seed=4, time_budget=20.0).planner_config(seed=7, time_budget=2.0)
    assert (config.seed, config.time_budget) == (7, 2.0)
    config = PlannerParameters(seed=4, time_budget=20.0).planner_config()
    assert (config.seed, config.time_budget) == (4, 20.0)


@pytest.mark.parametrize('values, message', [
    ({'margin_resolution': 0.0}, 'margin_resolution must be positive, got 0.0'),
    ({'margin_weight': -1.0}, 'margin_weight must be non-negative, got -1.0'),
    ({'alpha_bounds': [0.07, 0.05]}, 'alpha_bounds must be [low, high] with low < high, got '
     '[0.07, 0.05]'),
    ({'beta_bounds': [1.6]}, 'beta_bounds must be [low, high] with low < high, got [1.6]'),
    ({'population_size': 1}, 'population_size must be at least 2, got 1'),
    ({'velocity_scale': 0.0}, 'velocity_scale must be in (0, 1], got 0.0'),
])
def test_bad_values_are_refused_naming_the_parameter(values, message):
    with pytest.raises(ValueError) as error:
        from_values(PlannerParameters, values)
    assert str(error.value) == message

import numpy as np
import pytest

from icub_hand_description import load_hand
from icub_grasp_planner.objects import preset, PRESET_NAMES
from icub_grasp_planner.optimiser import (GraspProblem, initial_population, plan, PlannerConfig,
                                          PlanStatus)
from icub_grasp_planner.piope import sample_offsets
from icub_grasp_planner.touch_sim import quaternion_matrix, TouchSimulator

HAND = load_hand()
CUBE = preset('cube')
OFFSETS = sample_offsets(CUBE.required_piope, 0.008)


@pytest.fixture(scope='module')
def simulator():
    return TouchSimulator(HAND, CUBE.model, CUBE.position, quaternion_matrix(CUBE.orientation))


def _plan(simulator, **overrides):
    # A budget no loaded machine spends: the generations, not the clock, end these plans.
    config = PlannerConfig(**{'max_generations': 6, 'time_budget': 600.0, **overrides})
    return plan(HAND, simulator, CUBE.grasp_points, OFFSETS, config)


def test_same_seed_same_result(simulator):
    first, second = _plan(simulator, seed=4), _plan(simulator, seed=4)
    np.testing.assert_array_equal(first.alpha, second.alpha)
    np.testing.assert_array_equal(first.beta, second.beta)
    np.testing.assert_array_equal(first.theta0, second.theta0)
    assert first.evaluations == second.evaluations


def test_vectorised_problem_matches_element_wise(simulator):
    problem = GraspProblem(simulator, CUBE.grasp_points, OFFSETS, PlannerConfig())
    rng = np.random.default_rng(0)
    x = problem.xl + rng.random((6, problem.n_var)) * (problem.xu - problem.xl)
    out = {}
    problem._evaluate(x, out)
    for i in range(x.shape[0]):
        single = {}
        problem._evaluate(x[i:i + 1], single)
        np.testing.assert_allclose(single['F'][0], out['F'][i], rtol=1e-12)
        np.testing.assert_allclose(single['G'][0], out['G'][i], rtol=1e-12)


def test_margin_term_widens_the_predicted_piope(simulator):
    """The margin term (a share of margin samples missed raises the cost) keeps the
    required PIOPE and grasps more of the plane around it than the paper's objective."""
    margin = {'margin_scale': 3.5, 'margin_weight': 3.0, 'stall_generations': 8}
    with_margin = _plan(simulator, max_generations=60, **margin)
    without = _plan(simulator, max_generations=60, stall_generations=8)
    assert with_margin.coverage == without.coverage == 1.0
    problem = GraspProblem(simulator, CUBE.grasp_points, OFFSETS, PlannerConfig(**margin))
    decision = [np.concatenate([r.theta0[problem.theta0_fingers], r.alpha, r.beta])
                for r in (with_margin, without)]
    outcome, missed = problem.outcome_and_margin_shortfall(np.array(decision))
    assert missed[0] < missed[1]
    # the one simulation of both sample sets gives the required samples' own outcome
    alone = problem.outcome(np.array(decision))
    for field in ('contacts', 'touched', 'good', 'contact_phi', 'stable', 'palm_clear'):
        np.testing.assert_array_equal(getattr(outcome, field), getattr(alone, field))


def test_no_margin_is_the_papers_objective(simulator):
    problem = GraspProblem(simulator, CUBE.grasp_points, OFFSETS, PlannerConfig())
    assert len(problem.margin_offsets) == 0
    outcome, missed = problem.outcome_and_margin_shortfall(problem.xl[None])
    np.testing.assert_array_equal(missed, [0.0])
    weighted = problem.scores(outcome, np.ones(1))[0]
    paper = problem.scores(outcome)[0]
    np.testing.assert_allclose(weighted, (1.0 + problem.margin_weight) * paper)


def test_cancel_stops_within_the_first_generation(simulator):
    seen = []
    result = plan(HAND, simulator, CUBE.grasp_points, OFFSETS, PlannerConfig(),
                  should_stop=lambda: True, on_progress=seen.append)
    assert result.status is PlanStatus.CANCELED
    assert len(seen) <= 1 and result.generations <= 1


def test_zero_time_budget_times_out(simulator):
    result = _plan(simulator, time_budget=0.0)
    assert result.status is PlanStatus.TIMEOUT
    assert result.generations == 1


def test_trajectory_is_in_motor_space_and_within_limits(simulator):
    result = _plan(simulator, seed=1, max_generations=3)
    trajectory = result.trajectory
    assert trajectory.motor_names == HAND.motor_names
    assert trajectory.positions.shape == (PlannerConfig().trajectory_points, 8)
    limits = np.array([HAND.motor(n).max_velocity for n in HAND.motor_names])
    assert np.all(np.abs(trajectory.velocities) <= limits + 1e-9)
    assert np.all(np.diff(trajectory.times) > 0.0)
    lower = np.array([HAND.motor(n).lower for n in HAND.motor_names])
    upper = np.array([HAND.motor(n).upper for n in HAND.motor_names])
    assert np.all(trajectory.positions >= lower) and np.all(trajectory.positions <= upper)


def test_bad_bounds_are_rejected():
    with pytest.raises(ValueError, match='alpha_bounds'):
        PlannerConfig(alpha_bounds=(0.07, 0.05))
    with pytest.raises(ValueError, match='margin_resolution'):
        PlannerConfig(margin_resolution=0.0)


def test_cancel_during_the_first_evaluation_returns_no_trajectory(simulator):
    calls = []

    def stop():
        calls.append(1)
        return True

    fine = sample_offsets(CUBE.required_piope, 0.001)     # many chunks per evaluation
    result = plan(HAND, simulator, CUBE.grasp_points, fine, PlannerConfig(), should_stop=stop)
    assert result.status is PlanStatus.CANCELED
    assert result.trajectory is None and result.coverage == 0.0
    assert len(calls) == 1


def test_screened_first_population_beats_as_many_random_draws(simulator):
    config = PlannerConfig(seed=2)
    problem = GraspProblem(simulator, CUBE.grasp_points, OFFSETS, config)
    first = initial_population(problem, config)
    assert first.shape == (config.population_size, problem.n_var)
    assert np.all((first >= problem.xl) & (first <= problem.xu))
    rng = np.random.default_rng(config.seed)
    drawn = problem.xl + rng.random((config.population_size, problem.n_var)) * (
        problem.xu - problem.xl)
    screened_cost, screened_violation = problem.scores(problem.outcome(first))
    drawn_cost, drawn_violation = problem.scores(problem.outcome(drawn))
    assert screened_violation.min() <= drawn_violation.min()
    assert screened_violation.min() < drawn_violation.min() or \
        screened_cost[screened_violation == 0].min() < drawn_cost[drawn_violation == 0].min()


@pytest.mark.parametrize('name', PRESET_NAMES)
def test_every_preset_is_planned_over_its_whole_piope(name):
    item = preset(name)
    simulator = TouchSimulator(HAND, item.model, item.position,
                               quaternion_matrix(item.orientation))
    result = plan(HAND, simulator, item.grasp_points, sample_offsets(item.required_piope, 0.008),
                  PlannerConfig(seed=1, time_budget=600.0))
    assert result.status is PlanStatus.SUCCESS, result.message
    assert result.coverage == 1.0
    assert result.mean_error < 0.012

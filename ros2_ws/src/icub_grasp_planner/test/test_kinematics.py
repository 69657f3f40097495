import numpy as np
import pytest

from icub_hand_description import load_hand
from icub_grasp_planner.kinematics import finger_chains
from icub_grasp_planner.template import (first_run, spiral_radius, template_motors,
                                         template_points, trapezoidal_timing)

HAND = load_hand()
CHAINS = finger_chains(HAND)


def random_flexions(seed: int, count: int, low: float):
    """Seeded q1 (count,) in [low, 1.5) and distal motor (count,) in [low, 3) rad; the rng."""
    rng = np.random.default_rng(seed)
    return rng.uniform(low, 1.5, count), rng.uniform(low, 3.0, count), rng


@pytest.mark.parametrize('name', HAND.finger_names)
def test_forward_kinematics_matches_the_description(name):
    chain = CHAINS[name]
    q1, distal, rng = random_flexions(0, 20, 0.0)
    theta0 = rng.uniform(*chain.finger.theta0_range, 20) if chain.finger.theta0_motor else 0.0
    q = np.stack([q1, distal / 2.0, distal / 2.0], axis=-1)      # iCub's free-motion split
    expected = chain.finger.joint_positions(np.broadcast_to(theta0, q1.shape), q)
    np.testing.assert_allclose(chain.joint_positions(theta0, q1, distal), expected, atol=1e-12)


@pytest.mark.parametrize('name', HAND.finger_names)
def test_reach_table_spans_the_chain(name):
    chain = CHAINS[name]
    assert chain.max_reach == pytest.approx(chain.finger.link_lengths.sum())
    assert np.all(np.diff(chain.reach) < 0.0)
    assert 0.02 < chain.min_reach < 0.03


@pytest.mark.parametrize('name', HAND.finger_names)
def test_inverse_kinematics_round_trip(name):
    chain = CHAINS[name]
    q1, distal, _ = random_flexions(1, 50, 0.05)
    theta0 = 0.3 if chain.finger.theta0_motor else 0.0
    tip = chain.joint_positions(theta0, q1, distal)[..., -1, :]
    q1_back, distal_back, reachable = chain.inverse(theta0, tip)
    assert reachable.all()
    np.testing.assert_allclose(q1_back, q1, atol=1e-5)
    np.testing.assert_allclose(distal_back, distal, atol=1e-5)


def test_unreachable_points_are_marked_not_raised():
    chain = CHAINS['index']
    _, _, reachable = chain.inverse_polar(np.array([0.1, 0.01, 0.05, 0.05, np.nan]),
                                          np.array([0.5, 0.5, -1.0, 3.0, 0.5]))
    assert not reachable.any()


def test_template_inverse_kinematics_reproduces_the_spiral():
    chain = CHAINS['middle']
    phi = np.linspace(0.0, 2.5, 60)
    q1, distal, reachable = template_motors(chain, 0.06, np.radians(100.0), phi)
    tips = chain.joint_positions(0.0, q1, distal)[..., -1, :]
    expected = template_points(chain, 0.0, 0.06, np.radians(100.0), phi)
    assert reachable.sum() > 20
    np.testing.assert_allclose(tips[reachable], expected[reachable], atol=1e-6)


def test_spiral_with_beta_90_degrees_is_a_circle():
    np.testing.assert_allclose(spiral_radius(0.05, np.pi / 2, np.linspace(0, 2, 5)), 0.05)


def test_first_run_keeps_only_the_first_stretch():
    mask = np.array([[0, 1, 1, 0, 1], [0, 0, 0, 0, 0]], dtype=bool)
    np.testing.assert_array_equal(first_run(mask), [[0, 1, 1, 0, 0], [0, 0, 0, 0, 0]])


def test_trapezoidal_timing_respects_the_velocity_limit():
    path = np.stack([np.linspace(0.0, 1.0, 30), np.linspace(0.0, 2.0, 30) ** 2], axis=-1)
    limit = np.array([1.0, 1.5])
    timed = trapezoidal_timing(path, limit, 5.0)
    assert np.all(np.diff(timed.times) > 0.0)
    assert np.all(np.abs(timed.velocities) <= limit * (1 + 1e-9))
    assert np.max(np.abs(timed.velocities) / limit) == pytest.approx(1.0, rel=0.05)

import numpy as np
import pytest

from icub_hand_description import box_vertices, load_hand
from icub_grasp_planner.objects import from_points, preset
from icub_grasp_planner.piope import sample_offsets
from icub_grasp_planner.touch_sim import quaternion_matrix, TouchConfig, TouchSimulator

HAND = load_hand()
CUBE = preset('cube')
# A cube plan of the optimiser (seeded), rounded: it grasps the whole Table I PIOPE.
THETA0 = np.radians([[83.0, 2.0, 0.0]])
ALPHA = np.array([[0.064, 0.060, 0.061]])
BETA = np.radians([[96.0, 91.0, 90.0]])


@pytest.fixture(scope='module')
def cube_sim():
    return TouchSimulator(HAND, CUBE.model, CUBE.position, quaternion_matrix(CUBE.orientation))


def test_centred_object_grasps_with_all_fingertips(cube_sim):
    outcome = cube_sim.simulate(THETA0, ALPHA, BETA, np.zeros((1, 3)))
    assert outcome.stable[0, 0]
    assert outcome.good[0, 0].all()
    # Contacts lie on the object's surface (object frame), within the block.
    assert np.all(np.abs(outcome.contacts[0, 0]) <= CUBE.width / 2 + 1e-3)


def test_plan_covers_the_table_i_piope(cube_sim):
    outcome = cube_sim.simulate(THETA0, ALPHA, BETA, sample_offsets(CUBE.required_piope, 0.008))
    assert outcome.stable.all()


def test_object_far_away_is_not_touched(cube_sim):
    outcome = cube_sim.simulate(THETA0, ALPHA, BETA, np.array([[0.05, 0.0, 0.0]]))
    assert not outcome.touched.any()
    assert not outcome.stable.any()


def test_object_too_close_hits_a_non_tip_phalanx():
    # A tall block under the straight index finger: its middle phalanx lands on the top edge.
    sim = TouchSimulator(HAND, from_points(box_vertices([0.02, 0.02, 0.06])),
                         [0.03, -0.025, 0.05], np.eye(3) * [1, -1, -1])
    straight = np.full((1, 3), 0.0645)
    outcome = sim.simulate(np.zeros((1, 3)), straight, np.full((1, 3), np.pi / 2),
                           np.zeros((1, 3)))
    assert outcome.touched[0, 0, 1] and not outcome.good[0, 0, 1]
    assert outcome.contacts[0, 0, 1, 2] == pytest.approx(0.03)      # on the top face


def test_palm_overlapping_the_object_is_not_stable(cube_sim):
    into_palm = HAND.palm_center - CUBE.position      # the cube's centre in the palm box
    outcome = cube_sim.simulate(THETA0, ALPHA, BETA, into_palm[None])
    assert not outcome.palm_clear[0]
    assert not outcome.stable.any()


def test_vectorised_and_per_sample_evaluation_agree(cube_sim):
    rng = np.random.default_rng(3)
    theta0 = np.concatenate([THETA0, rng.uniform(0.4, 1.1, (3, 3)) * [1, 0.2, 0]])
    alpha = np.concatenate([ALPHA, rng.uniform(0.045, 0.0648, (3, 3))])
    beta = np.concatenate([BETA, rng.uniform(1.6, 2.0, (3, 3))])
    offsets = sample_offsets(CUBE.required_piope, 0.006)
    together = cube_sim.simulate(theta0, alpha, beta, offsets)
    for p in range(theta0.shape[0]):
        for s in range(0, offsets.shape[0], 5):
            alone = cube_sim.simulate(theta0[p:p + 1], alpha[p:p + 1], beta[p:p + 1],
                                      offsets[s:s + 1])
            assert alone.stable[0, 0] == together.stable[p, s]
            np.testing.assert_array_equal(alone.good[0, 0], together.good[p, s])
            np.testing.assert_allclose(alone.contacts[0, 0], together.contacts[p, s],
                                       atol=1e-9, equal_nan=True)


def test_quaternion_of_the_top_down_grasp():
    np.testing.assert_allclose(quaternion_matrix((1, 0, 0, 0)), np.diag([1.0, -1.0, -1.0]))


def test_antipodal_check_accepts_opposed_contacts_and_rejects_sideways_ones():
    sim = TouchSimulator(HAND, CUBE.model, CUBE.position, quaternion_matrix(CUBE.orientation),
                         TouchConfig(antipodal_friction=0.5))
    contacts = np.array([[[[-0.015, 0.0, 0.0], [0.015, 0.005, 0.0], [0.015, -0.005, 0.0]]]])
    opposed = np.array([[[[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]]])
    sideways = np.array([[[[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]]])
    assert sim.antipodal(contacts, opposed)[0, 0]
    assert not sim.antipodal(contacts, sideways)[0, 0]


def test_preset_cube_grasp_is_antipodal():
    # The pitched approach lets the thumb oppose index and middle (see the README).
    sim = TouchSimulator(HAND, CUBE.model, CUBE.position, quaternion_matrix(CUBE.orientation),
                         TouchConfig(antipodal_friction=1.0))
    assert sim.simulate(THETA0, ALPHA, BETA, np.zeros((1, 3))).stable.all()


@pytest.mark.parametrize('mass, held', [(0.02, True), (2.0, False)])
def test_holding_check_passes_the_cube_plan_only_for_a_weight_it_can_hold(mass, held):
    # 2 kg weighs 19.6 N, more than friction 0.5 can give on the fingers' 8 N at most.
    sim = TouchSimulator(HAND, CUBE.model, CUBE.position, quaternion_matrix(CUBE.orientation),
                         TouchConfig(holding_mass=mass, holding_friction=0.5))
    outcome = sim.simulate(THETA0, ALPHA, BETA, np.zeros((1, 3)))
    assert outcome.stable[0, 0] == held
    assert outcome.touched[0, 0].all()


def test_holding_check_is_off_by_default(cube_sim):
    assert cube_sim.config.holding_mass == 0.0


def test_holding_values_are_checked():
    with pytest.raises(ValueError, match='holding_mass and holding_friction must be >= 0'):
        TouchConfig(holding_mass=-0.1)

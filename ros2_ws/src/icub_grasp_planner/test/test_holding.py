import numpy as np
import pytest

from icub_grasp_planner.holding import holds

UP = np.array([0.0, 0.0, 1.0])
# Thumb on the -x face of a 40 mm box, index and middle on the +x face.
PINCH = np.array([[-0.020, 0.0, 0.0], [0.020, 0.009, 0.0], [0.020, -0.009, 0.0]])
OPPOSED = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])   # inward
FORCE_MIN = np.array([1.0, 0.5, 0.5])        # N, the thumb pressing as both fingers
FORCE_MAX = np.array([4.0, 2.0, 2.0])        # N


def check(contacts, normals, mass, friction):
    return holds(contacts[None], normals[None], np.zeros((1, 3)), mass, friction, FORCE_MIN,
                 FORCE_MAX, UP)[0]


def test_antipodal_box_pinch_holds_a_light_box():
    assert check(PINCH, OPPOSED, mass=0.1, friction=0.5)


def test_weight_beyond_the_friction_of_the_strongest_squeeze_slips():
    # At most mu x 8 N = 4 N of friction (less the cones' linearisation): 0.5 kg weighs 4.9 N.
    assert check(PINCH, OPPOSED, mass=0.3, friction=0.5)
    assert not check(PINCH, OPPOSED, mass=0.5, friction=0.5)


@pytest.mark.parametrize('friction, expected', [(0.5, False), (1.0, True)])
def test_a_pinch_whose_line_leaves_the_friction_cone_slips(friction, expected):
    # The fingers' face turned 35 deg about z: the thumb-to-fingers line (along x) is
    # 35 deg off their normal, outside the 26.6 deg cone of mu 0.5, inside mu 1's 45.
    turn = np.radians(35.0)
    normals = OPPOSED.copy()
    normals[1:] = [-np.cos(turn), np.sin(turn), 0.0]
    assert check(PINCH, normals, mass=0.05, friction=friction) == expected


def test_samples_are_judged_independently():
    turn = np.radians(35.0)
    tilted = OPPOSED.copy()
    tilted[1:] = [-np.cos(turn), np.sin(turn), 0.0]
    normals = np.stack([OPPOSED, tilted, OPPOSED])
    contacts = np.stack([PINCH, PINCH, PINCH + [0.0, 0.0, 0.01]])
    centre = np.zeros((3, 3))
    together = holds(contacts, normals, centre, 0.05, 0.5, FORCE_MIN, FORCE_MAX, UP)
    np.testing.assert_array_equal(together, [True, False, True])


def test_no_friction_holds_nothing_against_gravity():
    assert not check(PINCH, OPPOSED, mass=0.01, friction=0.0)
    assert check(PINCH, OPPOSED, mass=0.0, friction=0.0)


def test_bad_values_name_themselves():
    with pytest.raises(ValueError, match='mass and friction must be non-negative, got -1.0'):
        check(PINCH, OPPOSED, mass=-1.0, friction=0.5)

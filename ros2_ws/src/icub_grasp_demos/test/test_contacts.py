from icub_hand_description import box_vertices, load_hand
import numpy as np
import pytest

from icub_grasp_demos.contacts import closest_points_on_triangles, distal_segments, \
    fingertip_contacts
from icub_grasp_demos.poses import Pose

HAND = load_hand()
OPEN = {name: 0.0 for name in HAND.joint_names}


def test_open_hand_segments_follow_the_description():
    segments = distal_segments(HAND, OPEN)
    index = HAND.fingers['index']
    expected = index.joint_positions(0.0, np.zeros(3))[2:4]
    np.testing.assert_allclose(segments['index'], expected)
    assert set(segments) == set(HAND.finger_names)
    with pytest.raises(KeyError):
        distal_segments(HAND, {})


@pytest.mark.parametrize('gap, touching', [(0.0, True), (0.0015, True), (0.004, False)])
def test_contact_in_front_of_the_index_tip(gap, touching):
    tip = distal_segments(HAND, OPEN)['index'][1]
    radius = HAND.fingers['index'].phalanx_radius
    vertices = box_vertices((0.02, 0.02, 0.02))
    centre = tip + np.array([radius + gap + 0.01, 0.0, 0.0])
    palm = Pose.of([0.1, 0.2, 0.3], [1.0, 0.0, 0.0, 0.0])
    obj = palm.compose(Pose.of(centre))
    contacts = fingertip_contacts(HAND, OPEN, palm, obj, vertices)
    assert np.all(np.isnan(contacts['thumb'])) and np.all(np.isnan(contacts['middle']))
    if touching:
        np.testing.assert_allclose(contacts['index'], [-0.01, 0.0, 0.0], atol=1e-9)
    else:
        assert np.all(np.isnan(contacts['index']))


def test_closest_points_on_a_triangle_cover_every_region():
    triangle = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    points = np.array([[0.2, 0.2, 1.0], [-1.0, -1.0, 0.0], [2.0, -0.5, 0.0], [-0.5, 2.0, 0.0],
                       [0.5, -1.0, 0.0], [-1.0, 0.5, 0.0], [1.0, 1.0, 0.0]])
    closest, distance = closest_points_on_triangles(points, triangle)
    np.testing.assert_allclose(closest, [[0.2, 0.2, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0],
                                         [0.5, 0, 0], [0, 0.5, 0], [0.5, 0.5, 0]], atol=1e-12)
    np.testing.assert_allclose(distance[:2], [1.0, np.sqrt(2.0)])

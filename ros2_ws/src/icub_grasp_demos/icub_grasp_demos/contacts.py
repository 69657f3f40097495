"""Where the fingertips touch an object, from joint angles and poses (no simulator access).

The distal link of each finger is a capsule (phalanx_radius) along the segment from
its distal joint to the tip (the hand description's forward kinematics, eq. (3)).
Its contact point is the point of the object's surface nearest to that segment,
when the capsule reaches the surface within a tolerance.
"""

from icub_hand_description import HandDescription
import numpy as np
from scipy.spatial import ConvexHull

from icub_grasp_demos.poses import Pose

_SEGMENT_SAMPLES = 25          # points along each distal segment


def distal_segments(hand: HandDescription, joints: dict[str, float]) -> dict[str, np.ndarray]:
    """Per finger, the distal joint and the tip (2, 3) m in the palm frame.

    joints: joint angle rad by name (every name of hand.joint_names); KeyError
    naming a missing joint.
    """
    segments = {}
    for name, finger in hand.fingers.items():
        theta0 = joints[finger.theta0_joint] if finger.theta0_joint else 0.0
        q = np.array([joints[j] for j in finger.joint_names])
        segments[name] = finger.joint_positions(theta0, q)[2:4]
    return segments


def closest_points_on_triangles(points, corners) -> tuple[np.ndarray, np.ndarray]:
    """Nearest point (P, 3) m on any triangle, and its distance (P,) m, for points (P, 3).

    corners: (T, 3, 3) m, the triangles' vertices (Ericson, Real-Time Collision
    Detection, sec. 5.1.5, vectorised over points and triangles).
    """
    p = np.asarray(points, dtype=float)[:, None, :]                  # (P, 1, 3)
    a, b, c = (corners[None, :, i, :] for i in range(3))             # (1, T, 3)
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.sum(ab * ap, -1), np.sum(ac * ap, -1)
    bp = p - b
    d3, d4 = np.sum(ab * bp, -1), np.sum(ac * bp, -1)
    cp = p - c
    d5, d6 = np.sum(ab * cp, -1), np.sum(ac * cp, -1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide='ignore', invalid='ignore'):
        denominator = va + vb + vc
        v = np.where(denominator != 0.0, vb / denominator, 0.0)
        w = np.where(denominator != 0.0, vc / denominator, 0.0)
        closest = a + v[..., None] * ab + w[..., None] * ac         # inside the face
        t_ab = np.clip(d1 / (d1 - d3), 0.0, 1.0)
        t_ac = np.clip(d2 / (d2 - d6), 0.0, 1.0)
        t_bc = np.clip((d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0, 1.0)
    regions = [
        (va <= 0.0) & (d4 - d3 >= 0.0) & (d5 - d6 >= 0.0), b + t_bc[..., None] * (c - b),
        (vb <= 0.0) & (d2 >= 0.0) & (d6 <= 0.0), a + t_ac[..., None] * ac,
        (vc <= 0.0) & (d1 >= 0.0) & (d3 <= 0.0), a + t_ab[..., None] * ab,
        (d6 >= 0.0) & (d5 <= d6), c + 0.0 * ap,
        (d3 >= 0.0) & (d4 <= d3), b + 0.0 * ap,
        (d1 <= 0.0) & (d2 <= 0.0), a + 0.0 * ap,
    ]
    # Later regions take precedence, as the early returns of the scalar algorithm.
    for mask, point in zip(regions[0::2], regions[1::2]):
        closest = np.where(mask[..., None], point, closest)
    distance = np.linalg.norm(closest - p, axis=-1)                 # (P, T)
    nearest = np.argmin(distance, axis=1)
    rows = np.arange(len(nearest))
    return closest[rows, nearest], distance[rows, nearest]


def fingertip_contacts(hand: HandDescription, joints: dict[str, float], palm: Pose,
                       obj: Pose, vertices, tolerance: float = 0.002) -> dict[str, np.ndarray]:
    """Contact point (3,) m in the object frame per finger; NaN where the tip does not touch.

    palm, obj: world poses; vertices (V, 3) m: the convex object in its frame;
    tolerance m: how far the capsule may stay from the surface and still touch.
    """
    hull = ConvexHull(np.asarray(vertices, dtype=float))
    corners = hull.points[hull.simplices]                             # (T, 3, 3)
    palm_to_object = obj.inverse().compose(palm)
    fractions = np.linspace(0.0, 1.0, _SEGMENT_SAMPLES)[:, None]
    contacts = {}
    for name, (start, tip) in distal_segments(hand, joints).items():
        axis = palm_to_object.transform_points(start + fractions * (tip - start))
        closest, distance = closest_points_on_triangles(axis, corners)
        # Inside the convex object the signed distance is the largest plane distance.
        plane_distance = np.max(axis @ hull.equations[:, :3].T + hull.equations[:, 3], axis=1)
        signed = np.where(plane_distance < 0.0, plane_distance, distance)
        gap = signed - hand.fingers[name].phalanx_radius
        best = int(np.argmin(gap))
        contacts[name] = closest[best] if gap[best] <= tolerance else np.full(3, np.nan)
    return contacts

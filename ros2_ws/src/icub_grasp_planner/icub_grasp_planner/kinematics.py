"""Finger kinematics for the planner, from the hand description.

Forward kinematics of every phalanx (eq. 3) under the touch-phase coupling of the
distal motor to joints 2 and 3 (eq. 11), and the reach table that inverts the
planar chain: with q2, q3 fixed by the distal motor, the distance from the
proximal flexion joint to the fingertip depends on the distal motor only, and the
proximal joint q1 then sets the direction.
"""

from dataclasses import dataclass

from icub_hand_description import Finger, HandDescription
import numpy as np

_REACH_TABLE_SAMPLES = 4097


@dataclass(frozen=True)
class FingerChain:
    """One finger's flexion chain in motor terms: q1 = proximal motor, distal motor m."""

    finger: Finger
    distal_range: tuple[float, float]     # rad, the distal motor's range
    proximal_range: tuple[float, float]   # rad, joint 1 = the proximal motor
    distal_grid: np.ndarray               # (M,) rad, distal motor angles of the table
    reach: np.ndarray                     # (M,) m, joint-1-to-tip distance, decreasing
    bend: np.ndarray                      # (M,) rad, tip direction from link 1's direction

    @classmethod
    def from_hand(cls, hand: HandDescription, finger_name: str) -> 'FingerChain':
        """Build the chain and its reach table for one finger of the hand."""
        finger = hand.fingers[finger_name]
        distal = hand.motor(finger.distal_motor)
        proximal = hand.motor(finger.proximal_motor)
        q1_range = (max(proximal.lower, finger.joint_ranges[0, 0]),
                    min(proximal.upper, finger.joint_ranges[0, 1]))
        grid = np.linspace(distal.lower, distal.upper, _REACH_TABLE_SAMPLES)
        q23 = finger.coupling.free_motion_joints(grid)                     # eq. (11)
        angles = np.stack([np.zeros_like(grid), q23[:, 0], q23[:, 0] + q23[:, 1]], axis=-1)
        chain = (finger.link_lengths * np.exp(1j * angles)).sum(axis=-1)
        reach, bend = np.abs(chain), np.angle(chain)
        # The inverse needs a one-to-one table: keep the decreasing prefix of the reach.
        rising = np.nonzero(np.diff(reach) >= 0.0)[0]
        end = rising[0] + 1 if rising.size else grid.size
        return cls(finger=finger, distal_range=(float(grid[0]), float(grid[end - 1])),
                   proximal_range=q1_range, distal_grid=grid[:end], reach=reach[:end],
                   bend=bend[:end])

    @property
    def max_reach(self) -> float:
        """Largest joint-1-to-tip distance (m), the extended finger."""
        return float(self.reach[0])

    @property
    def min_reach(self) -> float:
        """Smallest joint-1-to-tip distance (m), the distal joints fully flexed."""
        return float(self.reach[-1])

    def joint_angles(self, q1, distal) -> np.ndarray:
        """Flexion joints (..., 3) rad for q1 (...) and distal motor (...) in free motion."""
        q23 = self.finger.coupling.free_motion_joints(distal)               # eq. (11)
        return np.concatenate([np.asarray(q1, dtype=float)[..., None], q23], axis=-1)

    def frame(self, theta0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Origin, u, n (each (..., 3)) of the flexion plane for theta0 (...) rad."""
        origin, u, n, _ = self.finger.flexion_frame(theta0)
        return origin, u, n

    def joint_positions(self, theta0, q1, distal, frame=None) -> np.ndarray:
        """Joints 1-3 and the tip (..., 4, 3) m in the palm frame, eq. (3).

        theta0 broadcasts against q1 and distal; the flexion frame is computed at
        theta0's own shape (or given as frame, from ``frame(theta0)``), so one
        theta0 per candidate serves many postures cheaply.
        """
        origin, u, n = self.frame(theta0) if frame is None else frame
        angles = np.cumsum(self.joint_angles(q1, distal), axis=-1)          # (..., 3)
        steps = self.finger.link_lengths[:, None] * (
            np.cos(angles)[..., None] * u[..., None, :] + np.sin(angles)[..., None]
            * n[..., None, :])                                               # (..., 3, 3)
        joints = np.cumsum(steps, axis=-2) + origin[..., None, :]
        start = np.broadcast_to(origin[..., None, :], joints.shape[:-2] + (1, 3))
        return np.concatenate([start, joints], axis=-2)

    def phalanx_points(self, theta0, q1, distal, fractions, frame=None) -> np.ndarray:
        """Points (..., 3, K, 3) m along each phalanx axis at fractions (K,) of its length."""
        joints = self.joint_positions(theta0, q1, distal, frame)
        start, end = joints[..., :-1, None, :], joints[..., 1:, None, :]
        fractions = np.asarray(fractions, dtype=float)[:, None]
        return start + fractions * (end - start)

    def pad_normal(self, theta0, q1, distal, frame=None) -> np.ndarray:
        """Unit pad normal (..., 3) of the distal link in the palm frame."""
        _, u, n = self.frame(theta0) if frame is None else frame
        angle = self.joint_angles(q1, distal).sum(axis=-1)[..., None]
        return -np.sin(angle) * u + np.cos(angle) * n

    def inverse(self, theta0, tip) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q1, distal motor and reachability (each (...)) placing the tip (..., 3) m, eq. (14).

        The tip is projected onto the flexion plane of theta0 (...) rad; out-of-range
        points are marked unreachable, with q1 and the distal motor clipped to range.
        """
        origin, u, n, _ = self.finger.flexion_frame(theta0)
        offset = np.asarray(tip, dtype=float) - origin
        return self.inverse_polar(np.hypot((offset * u).sum(-1), (offset * n).sum(-1)),
                                  np.arctan2((offset * n).sum(-1), (offset * u).sum(-1)))

    def inverse_polar(self, radius, phi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q1, distal motor, reachability for a tip at radius (...) m, angle phi (...) rad.

        phi is measured in the flexion plane from the extended direction u toward n;
        the reach table inverts radius -> distal motor (closed form up to the table's
        interpolation), then q1 = phi - bend.
        """
        radius = np.asarray(radius, dtype=float)
        phi = np.asarray(phi, dtype=float)
        distal = np.interp(radius, self.reach[::-1], self.distal_grid[::-1])
        q1 = phi - np.interp(distal, self.distal_grid, self.bend)
        reachable = ((radius <= self.max_reach) & (radius >= self.min_reach)
                     & (q1 >= self.proximal_range[0]) & (q1 <= self.proximal_range[1]))
        return np.clip(q1, *self.proximal_range), distal, reachable


def finger_chains(hand: HandDescription) -> dict[str, FingerChain]:
    """Every finger's chain, in hand.finger_names order."""
    return {name: FingerChain.from_hand(hand, name) for name in hand.finger_names}

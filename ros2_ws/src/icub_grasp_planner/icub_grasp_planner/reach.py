"""Whether the fingers can reach an object at all: a cheap test before any simulation."""

from dataclasses import dataclass

import numpy as np

from icub_grasp_planner.kinematics import FingerChain
from icub_grasp_planner.objects import ObjectModel

_THETA0_SAMPLES = 9     # opposition angles at which a finger's base is placed


@dataclass(frozen=True)
class ReachShortfall:
    """A finger that reaches no point of the object anywhere in the PIOPE box."""

    finger: str
    distance: float     # m, least distance from the finger's joint 1 to the object
    reach: float        # m, the finger's reach from its joint 1, pad radius included

    def __str__(self) -> str:
        return (f'object out of reach: it is at least {self.distance:.3f} m from the '
                f'{self.finger} finger, which reaches {self.reach:.3f} m')


def reach_shortfall(chains: list[FingerChain], model: ObjectModel, position, rotation,
                    half_widths) -> ReachShortfall | None:
    """The first finger that cannot touch the object, or None when every one may.

    position (3,) m and rotation (3, 3) of the object in the palm frame; half_widths
    (3,) m of the PIOPE box the object may be moved by. Conservative: the distance is a
    lower bound (the largest face-plane distance) and the reach an upper bound (the
    extended finger from joint 1 at any opposition angle), so a finger said to fall
    short cannot touch the object.
    """
    rotation = np.asarray(rotation, dtype=float)
    slack = float(np.linalg.norm(half_widths))
    for chain in chains:
        finger = chain.finger
        theta0 = (np.linspace(*finger.theta0_range, _THETA0_SAMPLES)
                  if finger.theta0_motor is not None else np.zeros(1))
        origins = finger.flexion_frame(theta0)[0].reshape(-1, 3)
        in_object = (origins - np.asarray(position, dtype=float)) @ rotation   # (K, 3)
        outside = (in_object @ model.normals.T - model.offsets).max(axis=1)
        distance = float(max(0.0, outside.min()) - slack)
        reach = chain.max_reach + finger.phalanx_radius
        if distance > reach:
            return ReachShortfall(finger.name, distance, reach)
    return None

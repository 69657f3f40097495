"""The evaluator's loop step: one tactile sample with the newest joint and motor states.

``ContactLoop`` holds what contact_evaluator_node keeps between samples (the newest
distal joint and motor positions and their stamps, the last estimate) and evaluates
one tactile sample with them (eqs. 18-21). The node feeds it from messages, the batch
engine (icub_grasp_demos.batch) from the simulator's arrays: one code path for both.
"""

from dataclasses import dataclass

import numpy as np

from icub_contact_evaluator.contact import ContactConfig, ContactEstimate, ContactEvaluator
from icub_contact_evaluator.contact import hall_deviation

JOINT_STATES = '/joint_states'
MOTOR_STATES = '/hand/motor_states'


@dataclass(frozen=True)
class LoopSample:
    """One evaluated sample: the estimate, and the inputs missing or stale (topic names)."""

    estimate: ContactEstimate
    late: tuple[str, ...]


def distal_joint_names(fingers) -> tuple[str, ...]:
    """The (q2, q3) joint names of every finger, finger after finger."""
    return tuple(joint for finger in fingers for joint in finger.joint_names[1:])


def distal_motor_names(fingers) -> tuple[str, ...]:
    """Each finger's distal motor name."""
    return tuple(finger.distal_motor for finger in fingers)


class ContactLoop:
    """The contact evaluator between samples: inputs held, then one estimate per sample.

    fingers: the hand description's Finger objects in the order of the outputs;
    stale_timeout: s, joint or motor states stamped further than this from a tactile
    sample (or never received) mark it stale.
    """

    def __init__(self, fingers, config: ContactConfig, stale_timeout: float):
        self.fingers = tuple(fingers)
        self.distal_joints: np.ndarray | None = None     # (F, 2) rad
        self.distal_motors: np.ndarray | None = None     # (F,) rad
        # Stamps (ns) of the joint and motor states in use.
        self.input_stamps_ns = {JOINT_STATES: None, MOTOR_STATES: None}
        self.reconfigure(config, stale_timeout)

    def reconfigure(self, config: ContactConfig, stale_timeout: float) -> None:
        """A fresh evaluator with config; the inputs held are kept."""
        self.evaluator = ContactEvaluator(config)
        self.stale_timeout = float(stale_timeout)
        self.last_estimate: ContactEstimate | None = None

    def use_joints(self, stamp_ns: int, distal_joints) -> None:
        """The newest distal joint positions (F * 2,) rad (distal_joint_names), stamped."""
        self.distal_joints = np.asarray(distal_joints, dtype=float).reshape(len(self.fingers), 2)
        self.input_stamps_ns[JOINT_STATES] = int(stamp_ns)

    def use_motors(self, stamp_ns: int, distal_motors) -> None:
        """The newest distal motor positions (F,) rad (distal_motor_names), stamped."""
        self.distal_motors = np.asarray(distal_motors, dtype=float)
        self.input_stamps_ns[MOTOR_STATES] = int(stamp_ns)

    def late_inputs(self, stamp_ns: int) -> tuple[str, ...]:
        """Joint and motor topics whose state is missing or stamped far from stamp_ns."""
        # Both directions: after a sim reset the clock restarts behind the old stamps.
        timeout_ns = self.stale_timeout * 1e9
        return tuple(topic for topic, input_ns in self.input_stamps_ns.items()
                     if input_ns is None or abs(stamp_ns - input_ns) > timeout_ns)

    def step(self, stamp_ns: int, taxels: np.ndarray) -> LoopSample:
        """Evaluate taxels (F, T) 8-bit stamped stamp_ns ns; ValueError drops the sample."""
        late = self.late_inputs(stamp_ns)
        hall_known = self.distal_joints is not None and self.distal_motors is not None
        hall = (hall_deviation(self.fingers, self.distal_joints, self.distal_motors)  # eq. (20)
                if hall_known else np.zeros(len(self.fingers)))
        estimate = self.evaluator.update(stamp_ns, taxels, hall)
        self.last_estimate = estimate
        return LoopSample(estimate, late)

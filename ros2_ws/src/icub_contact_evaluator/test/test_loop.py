"""ContactLoop: the evaluator's loop step with held joint and motor states."""

import numpy as np
import pytest

from icub_contact_evaluator.contact import ContactConfig, ContactEvaluator, hall_deviation
from icub_contact_evaluator.loop import (
    ContactLoop, distal_joint_names, distal_motor_names, JOINT_STATES, MOTOR_STATES)
from icub_hand_description import load_hand

HAND = load_hand()
FINGERS = [HAND.fingers[name] for name in HAND.finger_names]
CONFIG = ContactConfig(force_disturbance_thresholds=[5.0] * 3,
                       tactile_force_thresholds=[8.0] * 3,
                       hall_deviation_thresholds=[0.1] * 3)
PERIOD_NS = 20_000_000


def test_names_follow_the_finger_order():
    assert distal_joint_names(FINGERS)[:2] == tuple(FINGERS[0].joint_names[1:])
    assert distal_motor_names(FINGERS) == tuple(f.distal_motor for f in FINGERS)


def test_missing_inputs_are_late_and_give_no_hall_deviation():
    loop = ContactLoop(FINGERS, CONFIG, 0.2)
    sample = loop.step(PERIOD_NS, np.zeros((3, 12)))
    assert sample.late == (JOINT_STATES, MOTOR_STATES)
    np.testing.assert_array_equal(sample.estimate.hall_deviation, np.zeros(3))


@pytest.mark.parametrize('age_s, late', [(0.0, ()), (0.2, ()), (0.21, (MOTOR_STATES,))])
def test_inputs_older_than_the_timeout_are_late(age_s, late):
    loop = ContactLoop(FINGERS, CONFIG, 0.2)
    stamp = 10 * PERIOD_NS
    loop.use_joints(stamp, np.zeros(6))
    loop.use_motors(stamp - round(age_s * 1e9), np.zeros(3))
    assert loop.step(stamp, np.zeros((3, 12))).late == late


def test_the_loop_equals_the_evaluator_fed_by_hand():
    loop = ContactLoop(FINGERS, CONFIG, 0.2)
    evaluator = ContactEvaluator(CONFIG)
    rng = np.random.default_rng(4)
    for n in range(1, 30):
        joints, motors = rng.uniform(0.0, 1.0, 6), rng.uniform(0.0, 2.0, 3)
        taxels = rng.uniform(0.0, 40.0, (3, 12))
        loop.use_joints(n * PERIOD_NS, joints)
        loop.use_motors(n * PERIOD_NS, motors)
        got = loop.step(n * PERIOD_NS, taxels).estimate
        want = evaluator.update(n * PERIOD_NS, taxels,
                                hall_deviation(FINGERS, joints.reshape(3, 2), motors))
        np.testing.assert_array_equal(got.in_contact, want.in_contact)
        np.testing.assert_array_equal(got.force_disturbance, want.force_disturbance)
        np.testing.assert_array_equal(got.hall_deviation, want.hall_deviation)
    assert loop.last_estimate is got

import numpy as np
import pytest

from icub_contact_evaluator.contact import ContactEstimate
from icub_contact_evaluator.conversions import (
    contact_state_msg, positions_by_name, stamp_to_ns, taxels_from_msg)
from icub_contact_evaluator.filters import IntervalHandling
from icub_grasp_interfaces.msg import FingerContact, TactileArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

FINGERS = ('thumb', 'index', 'middle')


def tactile(names=('middle', 'thumb', 'index'), per_finger=12, count=None):
    count = len(names) * per_finger if count is None else count
    return TactileArray(finger_names=list(names), taxels_per_finger=per_finger,
                        values=[i % 256 for i in range(count)])


def test_taxels_are_reordered_to_the_finger_order():
    rows = taxels_from_msg(tactile(), FINGERS, 12)
    np.testing.assert_array_equal(rows[0], np.arange(12, 24))     # thumb was row 1
    np.testing.assert_array_equal(rows[2], np.arange(0, 12))      # middle was row 0


@pytest.mark.parametrize('msg, message', [
    (tactile(names=('thumb', 'index', 'ring')),
     "TactileArray.finger_names: unknown finger(s) ['ring']; known: ['thumb', 'index', "
     "'middle']"),
    (tactile(names=('thumb', 'index', 'index')),
     "TactileArray.finger_names: repeated finger in ['thumb', 'index', 'index']"),
    (tactile(names=('thumb', 'index')), "TactileArray.finger_names: missing finger(s) "
     "['middle']"),
    (tactile(per_finger=10), 'TactileArray.taxels_per_finger: expected 12, got 10'),
    (tactile(count=35), 'TactileArray.values: expected 36 values (3 fingers x 12), got 35'),
])
def test_malformed_tactile_raises(msg, message):
    with pytest.raises(ValueError) as error:
        taxels_from_msg(msg, FINGERS, 12)
    assert str(error.value) == message


def test_positions_by_name_ignores_other_joints():
    msg = JointState(name=['a', 'b', 'c'], position=[1.0, 2.0, 3.0])
    np.testing.assert_array_equal(positions_by_name(msg, ('c', 'a'), '/joint_states'), [3, 1])


@pytest.mark.parametrize('msg, message', [
    (JointState(name=['a', 'b'], position=[1.0]), '/joint_states: 2 names but 1 positions'),
    (JointState(name=['a'], position=[1.0]), "/joint_states: missing ['b']"),
    (JointState(name=['a', 'b', 'b'], position=[1.0, 2.0, 2.0]), "/joint_states: repeated ['b']"),
    (JointState(name=['a', 'b'], position=[1.0, float('nan')]),
     "/joint_states: non-finite position of ['b']"),
])
def test_malformed_joint_state_raises(msg, message):
    with pytest.raises(ValueError) as error:
        positions_by_name(msg, ('a', 'b'), '/joint_states')
    assert str(error.value) == message


def test_contact_state_msg():
    header = Header(frame_id='palm')
    header.stamp.sec, header.stamp.nanosec = 3, 250
    estimate = ContactEstimate(
        in_contact=np.array([False, True, True]), source=np.array([0, 1, 3]),
        tactile_force=np.array([0.0, 40.0, 60.0]), force_disturbance=np.array([0.0, 5.0, 1.0]),
        hall_deviation=np.array([0.0, 0.01, 0.3]), interval_handling=IntervalHandling.NOMINAL)
    msg = contact_state_msg(header, FINGERS, estimate, stale=True)
    assert stamp_to_ns(msg.header.stamp) == 3_000_000_250 and msg.stale
    assert [f.finger for f in msg.fingers] == list(FINGERS)
    assert [f.source for f in msg.fingers] == [FingerContact.NONE, FingerContact.TACTILE,
                                               FingerContact.BOTH]
    assert msg.fingers[2].hall_deviation == 0.3 and msg.fingers[1].tactile_force == 40.0

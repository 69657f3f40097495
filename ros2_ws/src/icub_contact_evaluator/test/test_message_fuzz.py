"""Property-based: a TactileArray or JointState of any content is read or refused with a
ValueError naming the message's field; never another exception."""

from hypothesis import given, settings, strategies as st
from icub_contact_evaluator.conversions import positions_by_name, taxels_from_msg
from icub_grasp_interfaces.msg import TactileArray
import numpy as np
from sensor_msgs.msg import JointState

FINGERS = ('thumb', 'index', 'middle')
TAXELS = 12
FUZZ = settings(max_examples=400, derandomize=True, deadline=None)


@FUZZ
@given(names=st.lists(st.sampled_from(FINGERS + ('ring', '')), max_size=5),
       taxels=st.integers(0, 255), values=st.binary(max_size=80))
def test_a_tactile_array_is_read_or_refused_by_field(names, taxels, values):
    msg = TactileArray(finger_names=names, taxels_per_finger=taxels, values=values)
    try:
        rows = taxels_from_msg(msg, FINGERS, TAXELS)
    except ValueError as error:
        assert str(error).startswith(('TactileArray.finger_names', 'TactileArray.taxels',
                                      'TactileArray.values')), error
    else:
        assert rows.shape == (3, TAXELS) and np.all((rows >= 0) & (rows <= 255))


@FUZZ
@given(names=st.lists(st.sampled_from(['a', 'b', 'c', 'd']), max_size=6),
       positions=st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6))
def test_joint_positions_are_read_or_refused_naming_the_topic(names, positions):
    msg = JointState(name=names, position=positions)
    try:
        values = positions_by_name(msg, ('a', 'b', 'c'), '/joint_states')
    except ValueError as error:
        assert str(error).startswith('/joint_states: '), error
    else:
        assert values.shape == (3,) and np.all(np.isfinite(values))

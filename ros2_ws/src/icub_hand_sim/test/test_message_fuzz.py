"""Property-based: a SceneObject or a position command of any content is taken or
refused with a ValueError that says why; never another exception."""

from geometry_msgs.msg import Pose
from hypothesis import given, settings, strategies as st
from icub_grasp_interfaces.msg import SceneObject
from icub_hand_sim.conversions import scene_object_from_msg
import numpy as np
import pytest

from icub_hand_sim.simulator import HandSimulator, SimConfig

numbers = st.floats(allow_nan=True, allow_infinity=True)
sizes = st.one_of(st.floats(-0.1, 0.1), numbers)


@st.composite
def scene_objects(draw):
    msg = SceneObject(id=draw(st.text(max_size=8)), shape=draw(st.integers(0, 255)),
                      mesh_path=draw(st.sampled_from(['', '/nonexistent.stl', '/etc/hostname'])),
                      mass=draw(sizes), friction=draw(sizes))
    msg.size.x, msg.size.y, msg.size.z = draw(sizes), draw(sizes), draw(sizes)
    msg.pose = Pose()
    msg.pose.position.x, msg.pose.position.z = draw(sizes), draw(sizes)
    msg.pose.orientation.x, msg.pose.orientation.w = draw(sizes), draw(sizes)
    return msg


@settings(max_examples=400, derandomize=True, deadline=None)
@given(scene_objects())
def test_a_scene_object_is_taken_or_refused_with_a_reason(msg):
    try:
        spec = scene_object_from_msg(msg)
    except ValueError as error:
        assert str(error).startswith(('object ', 'unknown')), error
    else:
        assert spec.shape in ('box', 'octagonal_prism', 'mesh')
        assert np.all(np.isfinite(spec.position)) and spec.mass >= 0.0


@pytest.fixture(scope='module')
def simulator(hand):
    return HandSimulator(hand, SimConfig())


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.lists(st.one_of(st.floats(-10.0, 10.0), numbers), max_size=10))
def test_a_position_command_is_taken_clipped_or_refused(simulator, command):
    targets = simulator.motor_targets().copy()
    try:
        clipped = simulator.set_motor_targets(command)
    except ValueError as error:
        assert str(error).startswith(('expected 8 motor values', 'non-finite motor values'))
        assert np.array_equal(simulator.motor_targets(), targets), 'previous targets kept'
    else:
        assert set(clipped) <= set(simulator.hand.motor_names)

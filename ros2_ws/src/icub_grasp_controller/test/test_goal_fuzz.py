"""Property-based: an ExecuteGrasp goal of any content is either a Goal or a ValueError
that names its field, fast; never another exception."""

import time

from hypothesis import given, settings, strategies as st
from icub_grasp_controller.baseline import default_baseline_config
from icub_grasp_controller.pid import PidGains
from icub_grasp_controller.state_machine import ControllerConfig, validate_goal
from icub_hand_description import load_hand

HAND = load_hand()
CONFIG = ControllerConfig(baseline=default_baseline_config(HAND),
                          force_pid=PidGains(kp=0.002, ki=0.05, kd=0.0, output_min=-0.3,
                                             output_max=1.0))
FIELDS = ('strategy', 'hardness', 'touch_timeout', 'trajectory')
numbers = st.floats(allow_nan=True, allow_infinity=True)
names = st.lists(st.sampled_from(HAND.motor_names + ('r_pinky', '')), max_size=10)


@settings(max_examples=400, derandomize=True, deadline=None)
@given(strategy=st.integers(0, 255), names=names,
       times=st.lists(st.one_of(st.floats(0.0, 10.0), numbers), max_size=8),
       positions=st.lists(st.lists(st.one_of(st.floats(-1.0, 3.0), numbers), max_size=10),
                          max_size=8),
       hardness=st.one_of(st.floats(0.0, 10.0), numbers),
       touch_timeout=st.one_of(st.floats(0.0, 10.0), numbers))
def test_a_goal_validates_or_names_its_field(strategy, names, times, positions, hardness,
                                             touch_timeout):
    started = time.monotonic()
    try:
        goal = validate_goal(HAND, CONFIG, strategy, names, times, positions, hardness,
                             touch_timeout)
    except ValueError as error:
        assert str(error).startswith(FIELDS), error
    else:
        assert goal.hardness > 0.0 and goal.touch_timeout > 0.0
    assert time.monotonic() - started < 0.5


def test_a_trajectory_of_too_many_points_is_refused_at_once():
    from icub_grasp_controller.trajectory import MAX_POINTS
    count = MAX_POINTS + 1
    started = time.monotonic()
    try:
        validate_goal(HAND, CONFIG, 0, list(HAND.motor_names), [0.1 * i for i in range(count)],
                      [[0.0] * 8] * count, 0.0, 0.0)
    except ValueError as error:
        assert str(error) == f'trajectory.points: {count} points, more than {MAX_POINTS}'
    else:
        raise AssertionError('accepted')
    assert time.monotonic() - started < 0.1

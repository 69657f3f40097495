"""hand_sim_node as a process: its streams, commands, services and bad input."""

import os
import signal
import subprocess
import threading
import time

from geometry_msgs.msg import PoseStamped, Vector3
from harness import assert_parameter_cases, call_service, collect_messages, wait_for_message, \
    wait_until
from icub_grasp_interfaces.msg import ObjectPoses, SceneObject, TactileArray
from icub_grasp_interfaces.srv import SaveSnapshot, SetScene
from icub_hand_description import load_hand
from icub_node_runner.launcher import executable_path, write_parameters
import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

HAND = load_hand()
PERIOD = 0.02     # s, sim time between two samples of a 50 Hz stream
TIMESTEP = 0.002  # s


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _start(launch, ros_node, **parameters):
    parameters = {'use_sim_time': True, 'real_time_factor': 2.0, 'timestep_s': TIMESTEP,
                  'initial_scene': 'scene_cube', **parameters}
    process = launch('icub_hand_sim', 'hand_sim_node', parameters=parameters)
    assert process.wait_for_log('hand_sim ready', timeout=30.0), process.log_text()
    assert wait_for_message(ros_node, JointState, '/joint_states', timeout=10.0) is not None
    return process


class RepeatingPublisher:
    """Publishes one message every 50 ms (wall) from the test node until stopped."""

    def __init__(self, node, msg_type, topic, message):
        self.message = message
        self._publisher = node.create_publisher(msg_type, topic, 10)
        self._stopped = threading.Event()
        self.count = 0
        self._node = node
        self._timer = node.create_timer(0.05, self._publish)

    def _publish(self):
        if not self._stopped.is_set():
            self._publisher.publish(self.message)
            self.count += 1

    def stop(self):
        self._stopped.set()
        self._node.destroy_timer(self._timer)


@pytest.fixture
def hand_sim(launch, ros_node):
    return _start(launch, ros_node)


def _stamp_steps(messages) -> np.ndarray:
    return np.diff([_seconds(m.header.stamp) for m in messages])


def test_every_stream_at_its_rate_in_sim_time(hand_sim, ros_node):
    streams = {'/joint_states': JointState, '/hand/motor_states': JointState,
               '/hand/tactile': TactileArray, '/sim/object_poses': ObjectPoses}
    collected = {}
    threads = [threading.Thread(target=lambda t=topic, c=msg_type: collected.__setitem__(
        t, collect_messages(ros_node, c, t, 2.0))) for topic, msg_type in streams.items()]
    for thread in threads:
        thread.start()
    clock = collect_messages(ros_node, Clock, '/clock', 1.0)
    for thread in threads:
        thread.join()
    for topic, messages in collected.items():
        assert len(messages) >= 10, f'{topic}: only {len(messages)} messages'
        steps = _stamp_steps(messages)
        assert np.median(steps) == pytest.approx(PERIOD, abs=1e-6), topic
        np.testing.assert_allclose(np.round(steps / PERIOD), steps / PERIOD, atol=1e-4)
    joints, motors = collected['/joint_states'][-1], collected['/hand/motor_states'][-1]
    assert tuple(joints.name) == HAND.joint_names and len(joints.position) == 11
    assert len(joints.velocity) == 11
    assert tuple(motors.name) == HAND.motor_names
    assert len(motors.position) == len(motors.velocity) == len(motors.effort) == 8
    tactile = collected['/hand/tactile'][-1]
    assert tuple(tactile.finger_names) == HAND.finger_names
    assert tactile.taxels_per_finger == 12 and len(tactile.values) == 36
    objects = collected['/sim/object_poses'][-1]
    assert list(objects.object_ids) == ['hand_base', 'cube'] and objects.header.frame_id == 'world'
    assert len(clock) >= 10
    clock_steps = np.diff([_seconds(m.clock) for m in clock])
    assert np.min(clock_steps) == pytest.approx(TIMESTEP, abs=1e-6)   # one per physics step
    assert np.all(clock_steps > 0.0)


def test_position_command_moves_the_motors(hand_sim, ros_node):
    target = np.array([m.lower for m in HAND.motors]) + 0.3
    commands = RepeatingPublisher(ros_node, Float64MultiArray, '/hand/position_commands',
                                  Float64MultiArray(data=target.tolist()))
    try:
        reached = wait_for_message(
            ros_node, JointState, '/hand/motor_states', timeout=15.0,
            predicate=lambda msg: np.allclose(msg.position, target, atol=0.03))
    finally:
        commands.stop()
    assert reached is not None, 'motors did not reach the command'


@pytest.mark.parametrize('data, reason', [
    ([0.1, 0.2], 'expected 8 motor values'),
    ([0.1] * 7 + [float('nan')], 'non-finite motor values for r_middle_distal'),
    ([50.0] * 8, 'clipped to the motor ranges'),
])
def test_bad_command_is_logged_and_the_node_keeps_running(hand_sim, ros_node, data, reason):
    commands = RepeatingPublisher(ros_node, Float64MultiArray, '/hand/position_commands',
                                  Float64MultiArray(data=data))
    try:
        assert hand_sim.wait_for_log(reason, timeout=10.0), hand_sim.log_text()
    finally:
        commands.stop()
    assert hand_sim.alive()
    last = wait_for_message(ros_node, JointState, '/joint_states', timeout=10.0)
    later = wait_for_message(ros_node, JointState, '/joint_states', timeout=10.0,
                             predicate=lambda m: _seconds(m.header.stamp)
                             > _seconds(last.header.stamp) + 0.1)
    assert later is not None


def test_set_scene_reset_and_bad_scenes(hand_sim, ros_node):
    client = ros_node.create_client(SetScene, '/sim/set_scene')
    bad = [SceneObject(id='ball', shape=7, size=Vector3(x=0.03, y=0.03, z=0.03)),
           SceneObject(id='part', shape=SceneObject.MESH, mesh_path='/no/such/file.stl')]
    for obj, reason in zip(bad, ('unknown shape 7', 'is not a readable file')):
        response = call_service(ros_node, client, SetScene.Request(objects=[obj]), timeout=10.0)
        assert response is not None and not response.success
        assert reason in response.message
    block = SceneObject(id='block', shape=SceneObject.OCTAGONAL_PRISM,
                        size=Vector3(x=0.04, z=0.03))
    block.pose.position.x, block.pose.position.z = 0.1, 0.015
    response = call_service(ros_node, client, SetScene.Request(objects=[block]), timeout=10.0)
    assert response.success, response.message
    poses = wait_for_message(ros_node, ObjectPoses, '/sim/object_poses', timeout=10.0,
                             predicate=lambda m: list(m.object_ids) == ['hand_base', 'block'])
    assert poses is not None and poses.poses[1].position.x == pytest.approx(0.1, abs=1e-3)
    reset = call_service(ros_node, ros_node.create_client(Trigger, '/sim/reset'),
                         Trigger.Request(), timeout=10.0)
    assert reset.success
    assert hand_sim.alive()


def test_base_pose_command_moves_the_hand_and_logs_its_error(launch, ros_node):
    process = _start(launch, ros_node, position_error_m=[0.002, 0.002, 0.0], seed=4)
    command = PoseStamped()
    command.header.frame_id = 'world'
    command.pose.position.z = 0.12
    command.pose.orientation.x = 1.0
    command.pose.orientation.w = 0.0
    publisher = RepeatingPublisher(ros_node, PoseStamped, '/hand/base_pose_command', command)
    try:
        assert process.wait_for_log('with position error', timeout=10.0), process.log_text()
    finally:
        publisher.stop()
    wrong_frame = PoseStamped()
    wrong_frame.header.frame_id = 'palm'
    wrong_frame.pose.orientation.w = 1.0
    publisher = RepeatingPublisher(ros_node, PoseStamped, '/hand/base_pose_command',
                                   wrong_frame)
    try:
        assert process.wait_for_log("frame_id 'palm' is not", timeout=10.0)
    finally:
        publisher.stop()
    assert process.alive()


def test_snapshot_writes_a_png_or_answers_why(hand_sim, ros_node, tmp_path):
    client = ros_node.create_client(SaveSnapshot, '/sim/save_snapshot')
    path = tmp_path / 'scene.png'
    response = call_service(ros_node, client, SaveSnapshot.Request(
        path=str(path), width=160, height=120), timeout=20.0)
    assert response is not None
    if response.success:
        assert path.read_bytes()[:4] == b'\x89PNG'
    else:
        assert response.message
    refused = call_service(ros_node, client, SaveSnapshot.Request(
        path=str(path), camera='nowhere'), timeout=20.0)
    assert not refused.success and "unknown camera 'nowhere'" in refused.message
    assert hand_sim.alive()


def test_lockstep_waits_for_commands_and_never_hangs(launch, ros_node):
    process = _start(launch, ros_node, lockstep=True, lockstep_timeout_s=0.2)
    ros_node.create_publisher(Float64MultiArray, '/hand/position_commands', 10)  # silent
    assert process.wait_for_log('lockstep: no command within 0.2 s', timeout=15.0)
    first = wait_for_message(ros_node, JointState, '/joint_states', timeout=10.0)
    later = wait_for_message(ros_node, JointState, '/joint_states', timeout=10.0,
                             predicate=lambda m: _seconds(m.header.stamp)
                             > _seconds(first.header.stamp))
    assert later is not None


def test_lockstep_advances_one_period_per_command(launch, ros_node):
    process = _start(launch, ros_node, lockstep=True, lockstep_timeout_s=20.0,
                     real_time_factor=0.0)
    command = Float64MultiArray(data=[m.lower for m in HAND.motors])
    commands = RepeatingPublisher(ros_node, Float64MultiArray, '/hand/position_commands',
                                  command)
    try:
        first = wait_for_message(ros_node, JointState, '/joint_states', timeout=10.0)
        count_at_first = commands.count
        time.sleep(1.0)
        last = wait_for_message(ros_node, JointState, '/joint_states', timeout=10.0)
        count_at_last = commands.count
    finally:
        commands.stop()
    advanced = _seconds(last.header.stamp) - _seconds(first.header.stamp)
    # As fast as possible, yet held to one 20 ms period per command (plus the one in flight).
    assert 0.0 < advanced <= (count_at_last - count_at_first + 2) * PERIOD + 1e-9
    assert 'lockstep: no command' not in process.log_text()


def _collect_sim_times(ros_node) -> tuple[list, list]:
    """Lists that fill, as they arrive, with the sim times of /joint_states and /clock."""
    samples, clocks = [], []
    ros_node.create_subscription(JointState, '/joint_states', lambda m: samples.append(
        _seconds(m.header.stamp)), qos_profile_sensor_data)
    ros_node.create_subscription(Clock, '/clock', lambda m: clocks.append(_seconds(m.clock)),
                                 10)
    return samples, clocks


def _stopped(samples: list) -> bool:
    """Whether samples (filled as they arrive) got nothing new for 0.5 s."""
    before = list(samples)
    time.sleep(0.5)
    return bool(before) and samples == before


def test_a_free_run_goes_back_to_lockstep_by_itself(launch, ros_node):
    """free_run_until_s lets a lock-stepped simulator run without commands up to that time."""
    process = _start(launch, ros_node, lockstep=True, lockstep_timeout_s=20.0,
                     real_time_factor=0.0, clock_period_s=PERIOD)
    samples, clocks = _collect_sim_times(ros_node)
    # Free until a command publisher is matched; its first samples must reach the test first.
    assert wait_until(lambda: len(samples) >= 3, timeout=10.0)
    ros_node.create_publisher(Float64MultiArray, '/hand/position_commands', 10)  # silent

    # Once the publisher is matched the simulator waits for a command: its streams stop.
    assert wait_until(lambda: _stopped(samples), timeout=20.0)
    start = samples[-1]
    until = start + 0.5
    assert_parameter_cases(ros_node, 'hand_sim', [('free_run_until_s', until, True, '')])
    assert wait_until(lambda: samples[-1] >= until - 1e-9, timeout=20.0), samples[-3:]
    # Back in lockstep: no command, no period.
    assert wait_until(lambda: _stopped(samples), timeout=20.0)
    assert samples[-1] <= until + PERIOD + 1e-9, samples[-3:]
    # /clock every free_run_clock_period_s (0.1 s) while free, not every period.
    free = [t for t in clocks if start + PERIOD < t <= until]
    assert 3 <= len(free) <= 6 and np.all(np.diff(free) >= 0.1 - 1e-9), free
    assert 'lockstep: no command' not in process.log_text()


def test_a_command_taken_in_a_free_run_lets_the_next_lock_stepped_period_start(
        launch, ros_node):
    """The controller commands on /clock, which comes only after the lockstep wait."""
    process = _start(launch, ros_node, lockstep=True, lockstep_timeout_s=20.0,
                     real_time_factor=1.0, clock_period_s=PERIOD)
    samples, _ = _collect_sim_times(ros_node)
    assert wait_until(lambda: len(samples) >= 3, timeout=10.0)
    commands = ros_node.create_publisher(Float64MultiArray, '/hand/position_commands', 10)

    assert wait_until(lambda: _stopped(samples), timeout=20.0)
    start = samples[-1]
    until = start + 1.0
    assert_parameter_cases(ros_node, 'hand_sim', [('free_run_until_s', until, True, '')])
    assert wait_until(lambda: samples[-1] >= start + 0.3, timeout=20.0)   # free, at real time
    commands.publish(Float64MultiArray(data=[m.lower for m in HAND.motors]))
    assert wait_until(lambda: samples[-1] >= until - 1e-9, timeout=20.0), samples[-3:]
    assert wait_until(lambda: _stopped(samples), timeout=20.0)
    # One lock-stepped period on the command taken while free, then it waits again.
    assert until + PERIOD - 1e-9 <= samples[-1] <= until + 2 * PERIOD + 1e-9, samples[-3:]
    assert 'lockstep: no command' not in process.log_text()


def test_paused_holds_the_simulation_until_resumed(hand_sim, ros_node):
    """paused stops physics, /clock and the streams; resumed, the sim time goes on from there."""
    samples, clocks = _collect_sim_times(ros_node)
    assert wait_until(lambda: len(samples) >= 3, timeout=20.0)
    assert_parameter_cases(ros_node, 'hand_sim', [('paused', True, True, '')])
    time.sleep(0.5)                     # the period under way ends, its messages arrive
    held, held_clocks = list(samples), list(clocks)
    time.sleep(1.0)
    assert samples == held and clocks == held_clocks
    assert_parameter_cases(ros_node, 'hand_sim', [('paused', False, True, '')])
    assert wait_until(lambda: len(samples) >= len(held) + 5, timeout=20.0)
    # No sim time skipped or repeated across the pause: the next sample is one period on.
    assert abs(samples[len(held)] - held[-1] - PERIOD) < 1e-9, samples[len(held) - 2:]
    assert hand_sim.wait_for_log('paused', timeout=5.0) and \
        hand_sim.wait_for_log('resumed', timeout=5.0)


PARAMETER_CASES = [
    ('real_time_factor', 5.0, True, ''),
    ('position_error_m', [0.001, 0.002, 0.0], True, ''),
    ('lockstep_timeout_s', 0.0, False, 'lockstep_timeout_s must be > 0, got 0.0'),
    ('position_error_m', [0.001, -0.002, 0.0], False, 'position_error_m must be 3 half-widths'),
    ('seed', 3, False, 'read-only'),
    ('free_run_until_s', -1.0, False, 'free_run_until_s must be >= 0, got -1.0'),
]


def test_parameters_are_validated(hand_sim, ros_node):
    assert_parameter_cases(ros_node, 'hand_sim', PARAMETER_CASES)
    assert hand_sim.alive()


SLOW_CLOCK_IN_LOCKSTEP = ('lockstep needs a /clock at least every control period (0.02 s), '
                          'but clock_period_s would be 0.1 s')


def test_lockstep_is_refused_with_a_clock_slower_than_the_control_period(hand_sim, ros_node):
    # The controller commands on /clock: lockstep on a 0.1 s clock would stall in most
    # periods. Either order of the two settings that would lead there is refused.
    assert_parameter_cases(ros_node, 'hand_sim', [
        ('clock_period_s', 0.1, True, ''),
        ('lockstep', True, False, SLOW_CLOCK_IN_LOCKSTEP),
        ('clock_period_s', 0.02, True, ''),
        ('lockstep', True, True, ''),
        ('clock_period_s', 0.1, False, SLOW_CLOCK_IN_LOCKSTEP),
    ])
    assert hand_sim.alive()


def test_a_start_in_lockstep_with_a_slow_clock_ends_with_the_reason(ros_domain, tmp_path):
    parameters = write_parameters(tmp_path / 'params.yaml',
                                  {'lockstep': True, 'clock_period_s': 0.1})
    ended = subprocess.run([str(executable_path('icub_hand_sim', 'hand_sim_node')),
                            '--ros-args', '--params-file', str(parameters)],
                           timeout=60.0, capture_output=True, text=True, env=dict(os.environ))
    assert ended.returncode == 2, ended.stderr
    assert SLOW_CLOCK_IN_LOCKSTEP in ended.stderr
    assert 'Traceback' not in ended.stderr


def test_sigterm_exits_cleanly(hand_sim):
    hand_sim.signal(signal.SIGTERM)
    assert wait_until(lambda: not hand_sim.alive(), 10.0), 'still running 10 s after SIGTERM'
    assert hand_sim.stop() == 0

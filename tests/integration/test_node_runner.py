"""icub_node_runner.run_node: a stop signal ends a node with exit code 0, never mid-callback."""

import os
import pathlib
import signal
import subprocess
import sys
import time

from harness import wait_until
from icub_node_runner.launcher import SIGINT_GRACE_S
import pytest

DELIVERY_S = 0.3   # s (wall): ample for a local delivery
PROBE = pathlib.Path(__file__).parent.parent / 'support' / 'stop_probe_node.py'


@pytest.mark.parametrize('signal_name', ['SIGINT', 'SIGTERM'])
def test_a_signal_during_a_callback_lets_it_complete_and_ends_with_code_0(
        launch, signal_name):
    process = launch.script(PROBE, arguments=['signal-in-callback', signal_name])
    assert process.wait(timeout=20.0) == 0, process.log_text()
    log = process.log_text()
    assert 'callback completed' in log
    assert log.rstrip().endswith('run_node returned'), log
    assert 'Traceback' not in log


def test_a_runtime_error_in_one_callback_is_logged_and_spinning_goes_on(launch):
    process = launch.script(PROBE, arguments=['fail-once'])
    assert process.wait(timeout=20.0) == 0, process.log_text()
    log = process.log_text()
    assert 'callback failed: probe callback failure' in log
    assert 'spinning went on' in log and 'run_node returned' in log


def test_sigint_under_a_message_flood_ends_with_code_0(launch):
    # The failure this guards against: SIGINT landing while rclpy converts a taken message
    # (then "Unable to convert call argument '0'", exit code 1). Several stops at 1 kHz.
    for _ in range(4):
        process = launch.script(PROBE, arguments=['flood'])
        assert process.wait_for_log('flood received', timeout=20.0), process.log_text()
        process.signal(signal.SIGINT)
        assert process.wait(timeout=SIGINT_GRACE_S) == 0, process.log_text()
        assert 'run_node returned' in process.log_text()


def test_a_bad_parameter_ends_with_code_2_and_the_reason(ros_domain):
    ended = subprocess.run([sys.executable, str(PROBE), 'bad-parameter'], timeout=30.0,
                           capture_output=True, text=True, env=dict(os.environ))
    assert ended.returncode == 2, ended.stderr
    assert 'stop_probe_node.py: bad parameter: probe rejects its parameters' in ended.stderr
    assert 'Traceback' not in ended.stderr


def test_a_topic_reader_holds_the_newest_samples_until_taken(ros_node):
    from icub_node_runner.readers import reader_node, TopicReader
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import Int32

    publisher = ros_node.create_publisher(Int32, '/reader_probe', qos_profile_sensor_data)
    node = reader_node('test_reader_probe')
    try:
        assert node.get_name() == 'test_reader_probe_readers'
        reader = TopicReader(node, Int32, '/reader_probe', depth=2)
        assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0)
        assert reader.take() is None
        for value in (1, 2, 3):
            publisher.publish(Int32(data=value))
        time.sleep(DELIVERY_S)
        assert [reader.take().data, reader.take().data] == [2, 3], \
            'the reader holds the newest depth samples, oldest first'
        assert reader.take() is None
        for value in (4, 5):
            publisher.publish(Int32(data=value))
        time.sleep(DELIVERY_S)
        assert reader.take_newest().data == 5
        assert reader.take_newest() is None
    finally:
        node.destroy_node()


def test_a_reliable_topic_reader_waits_for_a_sample_and_keeps_it_until_taken(ros_node):
    import threading

    from icub_node_runner.readers import reader_node, TopicReader
    from std_msgs.msg import Int32

    publisher = ros_node.create_publisher(Int32, '/reader_wait_probe', 10)
    node = reader_node('test_reader_wait_probe')
    try:
        reader = TopicReader(node, Int32, '/reader_wait_probe', depth=10, reliable=True)
        assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0)
        started = time.monotonic()
        assert reader.wait(0.2) is False, 'nothing published: the wait times out'
        assert time.monotonic() - started >= 0.19
        later = threading.Timer(0.3, lambda: publisher.publish(Int32(data=7)))
        later.start()
        started = time.monotonic()
        assert reader.wait(5.0) is True
        assert 0.25 <= time.monotonic() - started < 2.0, 'woken by the sample, not the time-out'
        assert reader.wait(0.0) is True, 'an untaken sample keeps the reader ready'
        for value in (8, 9):
            publisher.publish(Int32(data=value))
        time.sleep(DELIVERY_S)
        assert [reader.take().data for _ in range(3)] == [7, 8, 9], 'every sample, in order'
        assert reader.take() is None and reader.wait(0.0) is False
    finally:
        node.destroy_node()


def test_the_cached_executor_runs_only_under_the_rclpy_it_was_written_for(ros_domain,
                                                                           monkeypatch):
    import icub_node_runner
    from icub_node_runner.executor import CachedWaitSetExecutor
    from rclpy.executors import SingleThreadedExecutor

    assert icub_node_runner.rclpy_version().startswith('7.1.')
    executor = icub_node_runner.default_executor()
    assert isinstance(executor, CachedWaitSetExecutor)
    executor.shutdown()
    monkeypatch.setattr(icub_node_runner, 'rclpy_version', lambda: '9.0.0')
    executor = icub_node_runner.default_executor()
    assert type(executor) is SingleThreadedExecutor
    executor.shutdown()


def test_a_fatal_fault_from_another_thread_ends_the_node_with_exit_code_1(launch):
    process = launch.script(PROBE, arguments=['fatal-from-thread'])
    assert process.wait(timeout=20.0) == 1, process.log_text()
    launch.processes.remove(process)      # its exit code 1 is the point, not a failure
    log = process.log_text()
    assert 'node unusable, ending it: probe worker failed' in log
    assert 'run_node returned' not in log

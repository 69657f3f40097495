"""Fixtures for tests that run real node processes over DDS on this machine only."""

import os
import pathlib
import sys

import pytest

# Shared memory only: no UDP socket opens and nothing leaves the machine.
os.environ['FASTDDS_BUILTIN_TRANSPORTS'] = 'SHM'
sys.path.insert(0, str(pathlib.Path(__file__).parent))

import harness  # noqa: E402
from icub_node_runner.launcher import Launcher  # noqa: E402
from icub_node_runner.local_domain import own_domain  # noqa: E402
import rclpy  # noqa: E402


@pytest.fixture(scope='session')
def ros_domain():
    """A ROS_DOMAIN_ID of this pytest session's own, reserved machine-wide."""
    with own_domain() as domain:
        rclpy.init()
        try:
            yield domain
        finally:
            rclpy.try_shutdown()


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    """Remember each phase's report on the test item, for the fixtures' teardown."""
    outcome = yield
    report = outcome.get_result()
    setattr(item, f'report_{report.when}', report)


@pytest.fixture
def ros_node(ros_domain, request):
    """An rclpy node for the test to act with, spun in a background thread."""
    name = 'test_' + ''.join(c if c.isalnum() else '_' for c in request.node.name)[:40]
    spinning = harness.SpinningNode(name)
    yield spinning.node
    spinning.shutdown()


@pytest.fixture
def launch(ros_node, request, tmp_path):
    """Start node processes; at teardown stop them and assert they all exited 0.

    It depends on ros_node so that the test's node outlives the processes.
    """
    launcher = Launcher(tmp_path)
    yield launcher
    codes = launcher.stop_all()
    failed = getattr(request.node, 'report_call', None)
    bad_exit = {name: code for name, code in codes.items() if code != 0}
    if (failed is not None and failed.failed) or bad_exit:
        for process in launcher.processes:
            sys.stderr.write(f'\n----- log of {process.name} (exit {process.returncode}) '
                             f'-----\n{process.log_text()}')
    assert not bad_exit, f'node processes exited non-zero: {bad_exit}'

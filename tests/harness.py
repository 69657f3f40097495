"""Launch-testing-style helpers for plain pytest: the rclpy side (waits, calls, goals).

The launch and launch_testing packages are not installable from PyPI: the node
processes start and stop through icub_node_runner.launcher (the `launch` fixture in
conftest.py), and the test acts through an rclpy node spun in a background thread.
"""

from dataclasses import dataclass
import os
import pathlib
import threading
import time

from icub_grasp_demos.node_client import call_on_executor
from icub_node_runner.executor import CachedWaitSetExecutor
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

# A server is "found" once the client has matched it, but the server may not yet have
# matched the client's response reader, and DDS drops a response sent before that.
DISCOVERY_SETTLE_S = 0.5


class SpinningNode:
    """An rclpy node spun by its own executor in a background thread.

    The nodes' executor: the tests make and destroy subscriptions from their own thread
    while it spins (wait_for_message), and rclpy 7.1's SingleThreadedExecutor then may
    meet a destroyed QoS event handler and end its thread (InvalidHandle), after which
    the node receives nothing.
    """

    def __init__(self, name: str):
        self.node = Node(name)
        self.executor = CachedWaitSetExecutor()
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def shutdown(self) -> None:
        """Stop spinning and destroy the node."""
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=2.0)
        self.node.destroy_node()


def wait_until(condition, timeout: float) -> bool:
    """Poll condition() every 10 ms until it holds or timeout s pass; its last answer."""
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    return bool(condition())


def wait_for_message(node: Node, msg_type, topic: str, timeout: float,
                     predicate=None, qos=qos_profile_sensor_data):
    """The first message on topic (satisfying predicate) within timeout s, else None.

    The default QoS is best effort, which matches reliable and best-effort publishers.
    """
    received = []
    event = threading.Event()

    def callback(msg):
        if not event.is_set() and (predicate is None or predicate(msg)):
            received.append(msg)
            event.set()

    subscription = node.create_subscription(msg_type, topic, callback, qos)
    try:
        event.wait(timeout)
    finally:
        node.destroy_subscription(subscription)
    return received[0] if received else None


def collect_messages(node: Node, msg_type, topic: str, duration: float,
                     qos=qos_profile_sensor_data) -> list:
    """Every message received on topic during duration s (wall time)."""
    received = []
    subscription = node.create_subscription(msg_type, topic, received.append, qos)
    try:
        time.sleep(duration)
    finally:
        node.destroy_subscription(subscription)
    return list(received)


def wait_for_action_server(client: ActionClient, timeout: float) -> bool:
    """True once the action server is discovered (both ways) within timeout s."""
    if not client.wait_for_server(timeout_sec=timeout):
        return False
    time.sleep(DISCOVERY_SETTLE_S)
    return True


def _wait_future(future, timeout: float):
    event = threading.Event()
    future.add_done_callback(lambda _: event.set())
    if not event.wait(timeout):
        return None
    return future.result()


def call_service(node: Node, client, request, timeout: float):
    """Call a service and return its response, or None on time-out."""
    deadline = time.monotonic() + timeout
    if not client.wait_for_service(timeout_sec=timeout):
        return None
    time.sleep(DISCOVERY_SETTLE_S)
    return _wait_future(client.call_async(request), max(0.0, deadline - time.monotonic()))


def assert_parameter_cases(node: Node, node_name: str, cases, timeout: float = 10.0) -> None:
    """Set each (name, value, accepted, reason) of cases on /node_name, one at a time, and
    assert it was accepted or refused as given, with reason in the refusal's text."""
    client = node.create_client(SetParameters, f'/{node_name}/set_parameters')
    try:
        for name, value, accepted, reason in cases:
            request = SetParameters.Request(
                parameters=[Parameter(name, value=value).to_parameter_msg()])
            response = call_service(node, client, request, timeout=timeout)
            assert response is not None, name
            result = response.results[0]
            assert result.successful == accepted, (name, value, result.reason)
            assert reason in result.reason, (name, value, result.reason)
    finally:
        node.destroy_client(client)


@dataclass
class GoalOutcome:
    """What became of an action goal."""

    accepted: bool
    status: int | None = None
    result: object = None
    goal_handle: object = None
    executor: object = None             # the client node's, which sends its requests


def send_goal(client: ActionClient, goal, timeout: float, feedback=None) -> GoalOutcome:
    """Send a goal and wait until it is accepted or rejected (not for its result)."""
    callback = (lambda msg: feedback(msg.feedback)) if feedback else None
    # Sent by the node's executor thread (call_on_executor); rclpy keeps the node private.
    executor = client._node.executor
    goal_handle = _wait_future(
        call_on_executor(executor, client.send_goal_async, goal, callback), timeout)
    if goal_handle is None:
        raise TimeoutError(f'no answer to the goal within {timeout} s')
    return GoalOutcome(accepted=goal_handle.accepted, goal_handle=goal_handle,
                       executor=executor)


def wait_for_result(outcome: GoalOutcome, timeout: float) -> GoalOutcome:
    """Wait for an accepted goal's result; fills status and result."""
    response = _wait_future(
        call_on_executor(outcome.executor, outcome.goal_handle.get_result_async), timeout)
    if response is None:
        raise TimeoutError(f'no result within {timeout} s')
    outcome.status, outcome.result = response.status, response.result
    return outcome


def send_goal_and_wait(node: Node, client: ActionClient, goal, timeout: float,
                       feedback=None) -> GoalOutcome:
    """Send a goal and wait for its result; a rejected goal returns accepted=False."""
    deadline = time.monotonic() + timeout
    if not client.wait_for_server(timeout_sec=timeout):
        raise TimeoutError(f'action server not found within {timeout} s')
    time.sleep(DISCOVERY_SETTLE_S)
    outcome = send_goal(client, goal, max(0.1, deadline - time.monotonic()), feedback)
    if not outcome.accepted:
        return outcome
    return wait_for_result(outcome, max(0.1, deadline - time.monotonic()))


def udp_sockets_of(pid: int) -> list[str]:
    """The UDP sockets (as /proc/net lines) that process pid holds open."""
    inodes = set()
    for fd in pathlib.Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith('socket:['):
            inodes.add(target[len('socket:['):-1])
    found = []
    for table in ('udp', 'udp6', 'udplite', 'udplite6'):
        path = pathlib.Path(f'/proc/{pid}/net/{table}')
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            if len(fields) > 9 and fields[9] in inodes:
                found.append(f'{table}: {line.strip()}')
    return found

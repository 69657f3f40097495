"""CachedWaitSetExecutor behaves as rclpy's SingleThreadedExecutor (each test runs on both)."""

import itertools
import threading
import time

from icub_grasp_interfaces.action import ExecuteGrasp
from harness import wait_until
from icub_node_runner import executor as executor_module
from icub_node_runner.executor import CachedWaitSetExecutor
import pytest
from rclpy.action import ActionClient, ActionServer
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from std_msgs.msg import String
from std_srvs.srv import Trigger

_NODE_NUMBERS = itertools.count()
EXECUTORS = [SingleThreadedExecutor, CachedWaitSetExecutor]
WAIT_S = 10.0


def _node_on(executor_class):
    """(node, executor) of a fresh node on a new executor_class; both cleaned up after."""
    node = Node(f'executor_test_{next(_NODE_NUMBERS)}')
    executor = executor_class()
    executor.add_node(node)
    yield node, executor
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()


@pytest.fixture(params=EXECUTORS, ids=lambda cls: cls.__name__)
def spin(ros_domain, request):
    """(node, executor) of a fresh node on the executor under test; both cleaned up."""
    yield from _node_on(request.param)


@pytest.fixture
def cached_spin(ros_domain):
    """(node, executor) on CachedWaitSetExecutor alone, for what rclpy's fails at."""
    yield from _node_on(CachedWaitSetExecutor)


def spin_until(executor, condition, timeout=WAIT_S):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, 'condition not reached'
        executor.spin_once(timeout_sec=0.05)


def test_ready_subscriptions_are_served_in_creation_order(spin):
    node, executor = spin
    received = []
    # Created second, then first: both messages are waiting when the executor wakes.
    node.create_subscription(String, 'order_second', lambda m: received.append(m.data), 10)
    node.create_subscription(String, 'order_first', lambda m: received.append(m.data), 10)
    first = node.create_publisher(String, 'order_first', 10)
    second = node.create_publisher(String, 'order_second', 10)
    spin_until(executor, lambda: first.get_subscription_count() and
               second.get_subscription_count())
    first.publish(String(data='first'))
    second.publish(String(data='second'))
    time.sleep(0.5)     # both delivered (to the DDS reader queues) before the next wait
    spin_until(executor, lambda: len(received) == 2)
    assert received == ['second', 'first']


def test_timers_fire_and_a_destroyed_timer_stops(spin):
    node, executor = spin
    ticks = []
    timer = node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    spin_until(executor, lambda: len(ticks) >= 5)
    node.destroy_timer(timer)
    count = len(ticks)
    end = time.monotonic() + 0.2
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    assert len(ticks) == count


def test_entities_created_while_spinning_in_another_thread_are_served(spin):
    node, executor = spin
    stop = Future()
    spinning = threading.Thread(target=executor.spin_until_future_complete, args=(stop,))
    spinning.start()
    try:
        fired = threading.Event()
        time.sleep(0.1)     # the executor waits on the node's entities as they were
        node.create_timer(0.01, fired.set)
        assert fired.wait(WAIT_S)
    finally:
        stop.set_result(True)
        spinning.join(WAIT_S)
    assert not spinning.is_alive()
    # The stop future holds one wake-up callback, however often the executor waited.
    assert len(stop._callbacks) <= 2


def test_a_service_answers_a_client_of_the_same_executor(spin):
    node, executor = spin
    node.create_service(Trigger, 'executor_test_trigger',
                        lambda request, response: Trigger.Response(success=True,
                                                                   message='answered'))
    client = node.create_client(Trigger, 'executor_test_trigger')
    spin_until(executor, client.service_is_ready)
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=WAIT_S)
    assert future.done() and future.result().message == 'answered'


def test_coroutine_callbacks_and_an_action_server_run_to_completion(spin):
    node, executor = spin
    released = Future()
    log = []

    async def wait_for_release():
        log.append('waiting')
        await released
        log.append('released')

    node.create_timer(0.01, lambda: released.done() or released.set_result(True))

    async def execute(goal_handle):
        await wait_for_release()
        goal_handle.succeed()
        return ExecuteGrasp.Result(success=True,
                                   message=f'hardness {goal_handle.request.hardness}')

    ActionServer(node, ExecuteGrasp, 'executor_test_action', execute)
    client = ActionClient(node, ExecuteGrasp, 'executor_test_action')
    spin_until(executor, client.server_is_ready)
    sent = client.send_goal_async(ExecuteGrasp.Goal(hardness=7.0))
    executor.spin_until_future_complete(sent, timeout_sec=WAIT_S)
    result = sent.result().get_result_async()
    executor.spin_until_future_complete(result, timeout_sec=WAIT_S)
    assert result.result().result.message == 'hardness 7.0'
    assert log == ['waiting', 'released']


def test_a_suspended_coroutine_keeps_its_mutually_exclusive_group(spin):
    node, executor = spin
    group = MutuallyExclusiveCallbackGroup()
    release = Future()
    events = []

    async def holder():
        if not events:
            events.append('holding')
            await release
            events.append('released')

    node.create_timer(0.01, holder, callback_group=group)
    node.create_timer(0.01, lambda: events.append('other'), callback_group=group)
    spin_until(executor, lambda: events)
    end = time.monotonic() + 0.2
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    assert events == ['holding']          # the other timer of the group waited
    release.set_result(True)
    spin_until(executor, lambda: 'other' in events)
    assert events.index('released') < events.index('other')


def test_a_callback_exception_reaches_the_spinning_caller(spin):
    node, executor = spin

    def fail():
        raise RuntimeError('callback failure')

    node.create_timer(0.01, fail)
    with pytest.raises(RuntimeError, match='callback failure'):
        for _ in range(200):
            executor.spin_once(timeout_sec=0.05)


def test_spin_once_with_nothing_to_do_returns_after_its_timeout(spin):
    node, executor = spin
    start = time.monotonic()
    executor.spin_once(timeout_sec=0.1)
    assert 0.05 <= time.monotonic() - start < 2.0


def test_a_qos_event_reaches_its_callback(spin):
    node, executor = spin
    incompatible = []
    node.create_subscription(
        String, 'executor_test_qos', lambda m: None,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE),
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=incompatible.append))
    node.create_publisher(String, 'executor_test_qos',
                          QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    spin_until(executor, lambda: incompatible)
    assert incompatible[0].total_count >= 1


def test_a_qos_event_left_out_of_a_wait_is_still_reported(cached_spin, monkeypatch):
    # QoS event handlers join a wait at most every QOS_EVENT_PERIOD_S (3 s here). A
    # message wakes spin right after a wait with them; the event comes during the next
    # wait, without them. It wakes that wait all the same (Fast DDS), and the next wait
    # takes it, long before the handlers are due.
    monkeypatch.setattr(executor_module, 'QOS_EVENT_PERIOD_S', 3.0)
    node, executor = cached_spin
    received, incompatible = [], []
    node.create_subscription(String, 'executor_test_wake', received.append, 10)
    node.create_subscription(
        String, 'executor_test_qos_late', lambda m: None,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE),
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=incompatible.append))
    other = Node(f'executor_test_{next(_NODE_NUMBERS)}')     # spun by no executor
    wake = other.create_publisher(String, 'executor_test_wake', 10)
    spinning = threading.Thread(target=executor.spin, daemon=True)
    try:
        assert wait_until(lambda: wake.get_subscription_count(), WAIT_S)
        spinning.start()
        time.sleep(0.3)                 # waiting, QoS event handlers included
        wake.publish(String(data='wake'))
        assert wait_until(lambda: received, WAIT_S)
        started = time.monotonic()      # now waiting without them for up to 3 s
        other.create_publisher(String, 'executor_test_qos_late',
                               QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        assert wait_until(lambda: incompatible, WAIT_S)
        assert incompatible[0].total_count >= 1
        assert time.monotonic() - started < 1.0
    finally:
        executor.shutdown(timeout_sec=1.0)
        spinning.join(timeout=5.0)
        other.destroy_node()


def test_an_event_handler_destroyed_while_still_listed_is_skipped(cached_spin):
    # The window of a subscription destroyed in another thread while the executor
    # prepares its wait: the QoS event handler's handle is gone, but the executor
    # listed the handler already. (rclpy 7.1's own executor raises InvalidHandle here:
    # it skips entering the handler but then adds it to the wait set.)
    node, executor = cached_spin
    received = []
    subscription = node.create_subscription(
        String, 'executor_test_destroyed_event', received.append, 10,
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=lambda event: None))
    publisher = node.create_publisher(String, 'executor_test_destroyed_event', 10)
    executor.spin_once(timeout_sec=0.01)
    for handler in subscription.event_handlers:
        handler.destroy()
    spin_until(executor, lambda: publisher.get_subscription_count())
    publisher.publish(String(data='after'))
    spin_until(executor, lambda: received)
    assert received[0].data == 'after'


def _subscription_with_event_handlers(node, topic, received):
    return node.create_subscription(
        String, topic, received.append, QoSProfile(depth=1,
                                                   reliability=ReliabilityPolicy.RELIABLE),
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=received.append))


def test_an_event_handler_destroyed_while_the_wait_set_is_built_is_skipped(cached_spin):
    # The next window: the other thread's destroy lands after the executor entered the
    # handler, before it adds the handler to the wait set (which enters its handle again).
    node, executor = cached_spin
    received = []
    subscription = _subscription_with_event_handlers(node, 'executor_test_adding', received)
    for handler in subscription.event_handlers:
        def destroyed_then_added(wait_set, handler=handler, add=handler.add_to_wait_set):
            handler.destroy()
            add(wait_set)
        handler.add_to_wait_set = destroyed_then_added
    publisher = node.create_publisher(String, 'executor_test_adding', 10)
    spin_until(executor, lambda: publisher.get_subscription_count())
    publisher.publish(String(data='after'))
    spin_until(executor, lambda: received)
    assert received[0].data == 'after'


def test_an_event_handler_destroyed_after_its_event_is_ready_is_skipped(cached_spin):
    # The last window: the event is ready, and the handler is destroyed before its data
    # is taken. The event's callback is not called; spinning goes on.
    node, executor = cached_spin
    received = []
    subscription = _subscription_with_event_handlers(node, 'executor_test_taking', received)
    destroyed = []
    for handler in subscription.event_handlers:
        def ready_then_destroyed(wait_set, handler=handler, is_ready=handler.is_ready):
            ready = is_ready(wait_set)
            if ready:
                handler.destroy()
                destroyed.append(handler)
            return ready
        handler.is_ready = ready_then_destroyed
    node.create_publisher(String, 'executor_test_taking',
                          QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    spin_until(executor, lambda: destroyed)
    executor.spin_once(timeout_sec=0.05)
    assert received == []


def test_an_action_client_destroyed_while_still_listed_is_skipped(cached_spin):
    # ActionClient.destroy() destroys its handle, then removes the client from its node:
    # in between, an executor in another thread may rebuild its wait set with the client
    # still listed. Counting its entities then raises RCLError 'action client pointer is
    # invalid', which would end the spinning thread; this executor skips it. rclpy 7.1's
    # own executor adds such a waitable to its wait set all the same.
    node, executor = cached_spin
    client = ActionClient(node, ExecuteGrasp, 'executor_test_destroyed_client')
    executor.spin_once(timeout_sec=0.01)
    node.remove_waitable = lambda waitable: None     # destroy() stops after its first step
    client.destroy()
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))  # entities changed
    spin_until(executor, lambda: len(ticks) >= 3)
    del node.remove_waitable                         # the node's own method again
    node.remove_waitable(client)                     # and destroy()'s second step
    spin_until(executor, lambda: len(ticks) >= 6)


def test_subscriptions_made_and_destroyed_from_another_thread_while_it_spins(cached_spin):
    # A client that reads through a subscription made for one message (as the tests'
    # wait_for_message does): subscribe, destroy, again, from its main thread while the
    # executor waits on the node's entities in its own. rclpy 7.1's own executor meets
    # the race of the event-handler cases above here (each subscription has QoS event
    # handlers): its thread can end, after which no sample arrives.
    node, executor = cached_spin
    publisher = node.create_publisher(String, 'executor_test_churn', 10)
    node.create_timer(0.005, lambda: publisher.publish(String(data='sample')))
    stop = Future()
    failures = []

    def spin_to_stop():
        try:
            executor.spin_until_future_complete(stop)
        except Exception as error:   # noqa: BLE001 - reported by the assertion below
            failures.append(error)

    spinning = threading.Thread(target=spin_to_stop)
    spinning.start()
    try:
        for _ in range(30):
            received = threading.Event()
            subscription = node.create_subscription(String, 'executor_test_churn',
                                                    lambda m, event=received: event.set(), 10)
            assert received.wait(WAIT_S)
            node.destroy_subscription(subscription)
    finally:
        stop.set_result(True)
        spinning.join(WAIT_S)
    assert not spinning.is_alive() and not failures

"""CachedWaitSetExecutor: rclpy's single-threaded executor, without its per-message rebuild.

On every wake-up rclpy 7.1's SingleThreadedExecutor gathers each node's entities
through generators and callback-group checks, enters every handle in an ExitStack
and allocates a new rcl wait set. Each callback then runs in a Task that triggers
the executor's own guard condition twice, so the next wait returns at once, with
nothing to do, and the whole wait set is built again. A node of the 50 Hz control
loop pays this for every message; without it, the loop nodes use about a quarter less
CPU per sim second (the package's README).

This executor keeps the entity lists, the map from rcl pointers back to entities,
and the wait set itself until a node's entities change (compared by identity on
each wake-up). Subscription and timer callbacks that are plain functions run at
once, without a Task and without waking the executor. Everything else goes through
rclpy's own handlers unchanged: services, clients, waitables (action servers and
clients, QoS event handlers), guard conditions, coroutine callbacks and tasks.
Callback groups keep their meaning; a group's ``can_execute`` is asked once per
wait, which assumes its answer does not depend on the entity (true of rclpy's
MutuallyExclusive and Reentrant groups).

QoS event handlers (rclpy makes some for every publisher and subscription, to report
incompatible QoS and types) join the wait at most every QOS_EVENT_PERIOD_S: adding
and checking a dozen of them in every wait cost the lock-stepped loop about 6 % of
its CPU per sim second (`bench/sim_bench.py --loop`). An event stays pending until
taken. With Fast DDS a pending event wakes a wait without its handler, which then
returns with nothing to do, and the next wait includes the handlers; in any case a
wait without them ends when they are due, so an event is reported at most
QOS_EVENT_PERIOD_S late, in an idle node too.
"""

import inspect
import time
from typing import Callable, Optional

from rclpy.event_handler import EventHandler
from rclpy.exceptions import InvalidHandle
from rclpy.executors import (ConditionReachedException, ExternalShutdownException,
                             ShutdownException, SingleThreadedExecutor, TimeoutException,
                             TimeoutObject)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.timer import Timer
from rclpy.utilities import timeout_sec_to_nsec

QOS_EVENT_PERIOD_S = 0.5     # s (wall): the longest a QoS event waits before it is seen


def _entity_key(nodes) -> tuple:
    """What the cached wait set was built from: every node's entities, by identity."""
    return tuple((node, tuple(node.timers), tuple(node.subscriptions), tuple(node.clients),
                  tuple(node.services), tuple(node.guards), tuple(node.waitables))
                 for node in nodes)


def _executable(entity, free_groups: dict) -> bool:
    """Whether to wait on entity now; free_groups caches each group's answer for this wait."""
    if entity._executor_event:
        return False          # a handler of it was made and has not taken its data yet
    group = entity.callback_group
    free = free_groups.get(group)
    if free is None:
        free = free_groups[group] = group.can_execute(entity)
    return free


def _enter(handle, entered: list) -> bool:
    """Mark handle in use for a wait (added to entered); False if it was destroyed."""
    try:
        handle.__enter__()
    except InvalidHandle:     # destroyed in another thread since the entities were listed
        return False
    entered.append(handle)
    return True


class _WaitSetCache:
    """The nodes' entities with their handles, rcl pointers back to them, and a wait set."""

    KINDS = ('subscription', 'client', 'service', 'timer')

    def __init__(self, key: tuple, executor_guards: tuple, context):
        self.key = key
        self.handles = {kind: [] for kind in self.KINDS}     # kind -> [(entity, handle)]
        self.by_pointer = {kind: {} for kind in self.KINDS}  # kind -> {pointer: (entity, node)}
        self.guards, self.waitables = [], []                 # [(entity, node)]
        self.qos_event_handlers = []                         # [(entity, node)]
        for node, timers, subscriptions, clients, services, guards, waitables in key:
            for kind, entities in (('subscription', subscriptions), ('client', clients),
                                   ('service', services), ('timer', timers)):
                for entity in entities:
                    try:
                        pointer = entity.handle.pointer
                    except InvalidHandle:
                        continue                # destroyed meanwhile: left out
                    self.handles[kind].append((entity, entity.handle))
                    self.by_pointer[kind][pointer] = (entity, node)
            self.guards += [(entity, node) for entity in guards]
            for entity in waitables:
                (self.qos_event_handlers if isinstance(entity, EventHandler)
                 else self.waitables).append((entity, node))
        # One timer more than the nodes have: the time-out timer of a timed wait.
        counts = [len(self.handles['subscription']), len(self.guards) + len(executor_guards),
                  len(self.handles['timer']) + 1, len(self.handles['client']),
                  len(self.handles['service']), 0]
        for waitable, _ in self.waitables + self.qos_event_handlers:
            try:
                with waitable:    # as rclpy's: held while counted; a destroyed one is left out
                    entities = waitable.get_num_entities()
            except InvalidHandle:
                continue          # the wait's _enter skips it as well
            for index, name in enumerate(('num_subscriptions', 'num_guard_conditions',
                                          'num_timers', 'num_clients', 'num_services',
                                          'num_events')):
                counts[index] += getattr(entities, name)
        self.wait_set = _rclpy.WaitSet(*counts, context.handle)


class _DirectCall:
    """A ready subscription's or timer's plain callback, run when called (a Task's interface)."""

    __slots__ = ('_call', '_entity', '_take_arguments')

    def __init__(self, call: Callable, entity, take_arguments: Callable):
        self._call, self._entity, self._take_arguments = call, entity, take_arguments

    def __call__(self) -> None:
        self._call(self._entity, self._take_arguments)

    def exception(self) -> None:
        return None       # an exception of the callback propagates from __call__

    def result(self) -> None:
        return None


class CachedWaitSetExecutor(SingleThreadedExecutor):
    """A SingleThreadedExecutor that builds its wait set only when the nodes' entities change."""

    def __init__(self, *, context=None):
        super().__init__(context=context)
        self._cache: Optional[_WaitSetCache] = None
        self._wakes_on: Optional[Future] = None
        self._qos_events_due = 0.0       # time.monotonic() when QoS events join a wait

    def spin_once_until_future_complete(self, future: Future, timeout_sec=None) -> None:
        """As rclpy's, but registers its wake-up on future once, not once per call."""
        if future is not self._wakes_on:
            future.add_done_callback(lambda _: self.wake())
            self._wakes_on = future
        self._spin_once_impl(timeout_sec, future.done)

    def _call_directly(self, entity, take_arguments: Callable) -> None:
        """Take a ready entity's data and run its callback now, in its callback group."""
        group = entity.callback_group
        if not group.beginning_execution(entity):
            return        # its group is busy: the data stays queued for a later wait
        try:
            with self._work_tracker:
                try:
                    with entity.handle:
                        arguments = take_arguments(entity)
                except InvalidHandle:
                    return
                if arguments is not None:
                    entity.callback(*arguments)
        finally:
            group.ending_execution(entity)

    @staticmethod
    def _message_arguments(subscription) -> Optional[tuple]:
        """The callback's arguments from a taken message, None when there was none."""
        taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return None
        if subscription._callback_type is Subscription.CallbackType.MessageOnly:
            return taken[:1]
        return taken

    @staticmethod
    def _timer_arguments(timer) -> Optional[tuple]:
        """No arguments once the timer is called; None when it was cancelled since the wait."""
        if not timer.handle.is_timer_ready():
            return None
        timer.handle.call_timer()
        return ()

    def _take_waitable(self, waitable):
        """As rclpy's, but nothing to do for a waitable destroyed since it was ready."""
        try:
            return super()._take_waitable(waitable)
        except InvalidHandle:   # a QoS event handler destroyed in another thread
            return None

    def _handler(self, entity, node, take_arguments: Callable, take: Callable):
        if inspect.iscoroutinefunction(entity.callback):
            return self._make_handler(entity, node, take)
        return _DirectCall(self._call_directly, entity, take_arguments)

    def _wait_for_ready_callbacks(self, timeout_sec=None, nodes=None,
                                  condition: Callable[[], bool] = lambda: False):
        """Yield (handler, entity, node) of ready work, as rclpy's; see the module docstring."""
        timeout_nsec = timeout_sec_to_nsec(
            timeout_sec.timeout if isinstance(timeout_sec, TimeoutObject) else timeout_sec)
        timeout_timer = None
        if timeout_nsec > 0:
            timeout_timer = Timer(None, None, timeout_nsec, self._clock, context=self._context)

        yielded_work = False
        while not yielded_work and not self._is_shutdown and not condition():
            nodes_to_use = self.get_nodes() if nodes is None else nodes
            # Tasks in progress first, as rclpy does.
            with self._tasks_lock:
                tasks = list(self._tasks)
            if tasks:
                for task, entity, node in reversed(tasks):
                    if not task.executing() and not task.done() and (
                            node is None or node in nodes_to_use):
                        yielded_work = True
                        yield task, entity, node
                with self._tasks_lock:
                    self._tasks = [t for t in self._tasks
                                   if not t[0].done() and not t[0].cancelled()]

            key = _entity_key(nodes_to_use)
            cache = self._cache
            executor_guards = (self._guard, self._sigint_gc)
            if cache is None or cache.key != key:
                cache = self._cache = _WaitSetCache(key, executor_guards, self._context)
            ready_work = []
            free_groups = {}
            wait_set = cache.wait_set
            entered = []
            wait_nsec, listed = timeout_nsec, cache.waitables
            if cache.qos_event_handlers:
                now = time.monotonic()
                if now >= self._qos_events_due:
                    listed = cache.waitables + cache.qos_event_handlers
                    self._qos_events_due = now + QOS_EVENT_PERIOD_S
                else:
                    until_due = int((self._qos_events_due - now) * 1e9) + 1
                    wait_nsec = until_due if timeout_nsec < 0 else min(timeout_nsec, until_due)
            try:
                wait_set.clear_entities()
                for kind, add in (('subscription', wait_set.add_subscription),
                                  ('client', wait_set.add_client),
                                  ('service', wait_set.add_service),
                                  ('timer', wait_set.add_timer)):
                    for entity, handle in cache.handles[kind]:
                        if _executable(entity, free_groups) and _enter(handle, entered):
                            add(handle)
                if timeout_timer is not None:
                    timeout_timer.handle.__enter__()
                    entered.append(timeout_timer.handle)
                    wait_set.add_timer(timeout_timer.handle)
                guards = [gc for gc, _ in cache.guards if _executable(gc, free_groups)]
                for gc in guards:
                    if gc._executor_triggered:
                        gc.trigger()   # retrigger one triggered but not handled (as rclpy)
                guards += executor_guards
                for gc in guards:
                    if _enter(gc.handle, entered):
                        wait_set.add_guard_condition(gc.handle)
                waitables = []
                for waitable, node in listed:
                    if _executable(waitable, free_groups) and _enter(waitable, entered):
                        try:
                            waitable.add_to_wait_set(wait_set)
                        except InvalidHandle:   # destruction requested since it was entered
                            continue
                        waitables.append((waitable, node))
                self._context.handle.__enter__()
                entered.append(self._context.handle)

                wait_set.wait(wait_nsec)
                if self._is_shutdown:
                    raise ShutdownException()
                if not self._context.ok():
                    raise ExternalShutdownException()

                ready = {kind: wait_set.get_ready_entities(kind) for kind in (
                    'subscription', 'guard_condition', 'timer', 'client', 'service')}
                guards_ready = set(ready['guard_condition'])
                for gc in guards:
                    if gc.handle.pointer in guards_ready:
                        gc._executor_triggered = True
                for waitable, node in waitables:
                    if waitable.is_ready(wait_set) and waitable.callback_group.can_execute(
                            waitable):
                        ready_work.append((waitable, node))
            finally:
                for handle in reversed(entered):
                    handle.__exit__(None, None, None)
            for waitable, node in ready_work:   # handlers made as they are yielded, as rclpy
                yielded_work = True
                yield self._make_handler(waitable, node, self._take_waitable), waitable, node

            # Then, like rclpy: timers, subscriptions (both in creation order: the wait set
            # reports them in the order they were added), guard conditions, clients and
            # services. Pointers of none of these belong to waitables (action clients and
            # servers add entities of their own), which the waitable handlers serve.
            timers = cache.by_pointer['timer']
            for pointer in ready['timer']:
                if pointer in timers:
                    timer, node = timers[pointer]
                    yielded_work = True
                    yield (self._handler(timer, node, self._timer_arguments, self._take_timer),
                           timer, node)
            subscriptions = cache.by_pointer['subscription']
            for pointer in ready['subscription']:
                if pointer in subscriptions:
                    subscription, node = subscriptions[pointer]
                    yielded_work = True
                    yield (self._handler(subscription, node, self._message_arguments,
                                         self._take_subscription), subscription, node)
            for gc, node in cache.guards:
                if gc._executor_triggered and gc.callback_group.can_execute(gc):
                    yielded_work = True
                    yield self._make_handler(gc, node, self._take_guard_condition), gc, node
            for kind, take in (('client', self._take_client), ('service', self._take_service)):
                entities = cache.by_pointer[kind]
                for pointer in ready[kind]:
                    if pointer in entities:
                        entity, node = entities[pointer]
                        if entity.callback_group.can_execute(entity):
                            yielded_work = True
                            yield self._make_handler(entity, node, take), entity, node

            if not yielded_work and listed is cache.waitables:
                # Woken with nothing to do: a pending QoS event of a handler left out
                # keeps its reader's DDS condition triggered (the wait would return at
                # once again and again). The next wait includes the handlers.
                self._qos_events_due = 0.0
            if timeout_nsec == 0 or (timeout_timer is not None and
                                     timeout_timer.handle.pointer in ready['timer']):
                raise TimeoutException()
        if self._is_shutdown:
            raise ShutdownException()
        if condition():
            raise ConditionReachedException()

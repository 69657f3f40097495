"""The one main loop of the icub-grasp nodes: spin until SIGINT or SIGTERM, exit code 0.

A failed callback (an exception of any type) is logged with its traceback and the node
goes on serving; only a fault that leaves the node unusable, a FatalNodeError raised in
a callback or reported from another thread with ``fail_node``, ends it, with exit code 1.

rclpy's own signal handler lets Python raise KeyboardInterrupt at whichever bytecode the
main thread runs when the signal lands. When that is the conversion of a taken message,
rclpy reports ``RuntimeError: Unable to convert call argument '0' to Python object``
instead and the node ends with exit code 1 (seen in CI, on a loaded machine). Here the
executor spins in a thread of its own, where Python never runs a signal handler, while
the main thread waits; a stop signal completes a future that ends the spinning, so a
signal never interrupts a callback. The executor waits without a time-out (with one,
rclpy creates a timer for every wait, a cost the control loops would pay each period). A
second signal of the same kind acts the default way, should a callback hang.
"""

import pathlib
import re
import signal
import sys
import threading
import traceback
from typing import Callable, Optional, Sequence

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from icub_node_runner.executor import CachedWaitSetExecutor

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
FATAL_EXIT_CODE = 1
BAD_PARAMETER_EXIT_CODE = 2
JOIN_POLL_S = 1.0   # s: how often the main thread checks that the spinning thread lives
# CachedWaitSetExecutor reuses rclpy internals (handlers, tasks, the wait set's C API) as
# they are in this release series; under another rclpy the nodes use rclpy's own.
CACHED_EXECUTOR_RCLPY = '7.1.'


class FatalNodeError(Exception):
    """A fault that leaves the node unusable: the process ends with FATAL_EXIT_CODE."""


def fail_node(node: Node, reason: str) -> None:
    """End node's process with FATAL_EXIT_CODE, from any thread (e.g. a worker's).

    The failure is raised as a FatalNodeError in a task of the node's executor, so it
    takes the same path as one raised by a callback.
    """
    def fail():
        raise FatalNodeError(reason)

    node.executor.create_task(fail)


def rclpy_version() -> str:
    """The installed rclpy's version (from its package.xml), '' when unknown."""
    try:
        manifest = pathlib.Path(get_package_share_directory('rclpy')) / 'package.xml'
        found = re.search(r'<version>([^<]+)</version>', manifest.read_text())
    except (PackageNotFoundError, OSError):
        return ''
    return found.group(1).strip() if found else ''


def default_executor() -> Executor:
    """CachedWaitSetExecutor under the rclpy it was written for, else rclpy's own."""
    version = rclpy_version()
    if version.startswith(CACHED_EXECUTOR_RCLPY):
        return CachedWaitSetExecutor()
    rclpy.logging.get_logger('icub_node_runner').warning(
        f'rclpy {version or "of unknown version"} is not {CACHED_EXECUTOR_RCLPY}x: using '
        "rclpy's SingleThreadedExecutor instead of CachedWaitSetExecutor")
    return SingleThreadedExecutor()


class StopRequest:
    """SIGINT and SIGTERM handlers that complete a future instead of raising."""

    def __init__(self):
        self.future = Future()
        self._previous = {}

    def __enter__(self) -> 'StopRequest':
        for signum in STOP_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._record)
        return self

    def __exit__(self, *exc_info) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _record(self, signum, frame) -> None:
        if not self.future.done():
            self.future.set_result(signum)
        signal.signal(signum, self._previous[signum])  # a second one acts the default way


def _spin(executor: Executor, node: Node, stop: Future, fatal: list) -> None:
    """Spin until stop completes or the context shuts down; log a failed callback.

    A FatalNodeError, or anything that escapes the loop itself, is appended to fatal.
    """
    try:
        while not stop.done() and rclpy.ok():
            try:
                executor.spin_until_future_complete(stop)
            except ExternalShutdownException:
                return
            except FatalNodeError as error:
                node.get_logger().fatal(f'node unusable, ending it: {error}')
                fatal.append(error)
                return
            except Exception as error:
                node.get_logger().error(
                    f'callback failed: {error} ({type(error).__name__})\n'
                    + ''.join(traceback.format_exception(error)).rstrip(),
                    throttle_duration_sec=1.0)
    except BaseException as error:  # the loop itself broke: the node cannot go on
        fatal.append(error)
        raise


def run_node(make_node: Callable[[], Node], args: Optional[Sequence[str]] = None,
             make_executor: Callable[[], Executor] = default_executor) -> None:
    """Build the node, spin it until a stop signal or a shutdown, then destroy it.

    A ValueError or ParameterException from ``make_node`` (a bad parameter) ends the
    process with exit code 2 and the reason on stderr. An exception out of one callback
    is logged (throttled, with its traceback) and spinning goes on: one bad message must
    not end a node. A FatalNodeError ends the process with exit code 1 after the node is
    destroyed.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    with StopRequest() as stop:
        try:
            node = make_node()
        except (ValueError, ParameterException) as error:
            print(f'{pathlib.Path(sys.argv[0]).name}: bad parameter: {error}', file=sys.stderr)
            rclpy.try_shutdown()
            sys.exit(BAD_PARAMETER_EXIT_CODE)
        executor = make_executor()
        executor.add_node(node)
        fatal = []
        spinning = threading.Thread(target=_spin, args=(executor, node, stop.future, fatal),
                                    name='spin')
        spinning.start()
        try:
            while spinning.is_alive():
                spinning.join(JOIN_POLL_S)
        except KeyboardInterrupt:  # a second SIGINT
            pass
        finally:
            executor.shutdown(timeout_sec=0.0)
            spinning.join(JOIN_POLL_S)
            node.destroy_node()
            rclpy.try_shutdown()
    if fatal:
        sys.exit(FATAL_EXIT_CODE)

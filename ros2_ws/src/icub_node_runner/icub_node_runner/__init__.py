"""The one main loop of the icub-grasp nodes: spin until SIGINT or SIGTERM, exit code 0.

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
import signal
import sys
import threading
from typing import Callable, Optional, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from icub_node_runner.executor import CachedWaitSetExecutor

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
BAD_PARAMETER_EXIT_CODE = 2
JOIN_POLL_S = 1.0   # s: how often the main thread checks that the spinning thread lives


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


def _spin(executor: Executor, node: Node, stop: Future) -> None:
    """Spin until stop completes or the context shuts down; log a failed callback."""
    while not stop.done() and rclpy.ok():
        try:
            executor.spin_until_future_complete(stop)
        except ExternalShutdownException:
            return
        except RuntimeError as error:
            node.get_logger().error(f'callback failed: {error}', throttle_duration_sec=1.0)


def run_node(make_node: Callable[[], Node], args: Optional[Sequence[str]] = None,
             make_executor: Callable[[], Executor] = CachedWaitSetExecutor) -> None:
    """Build the node, spin it until a stop signal or a shutdown, then destroy it.

    A ValueError or ParameterException from ``make_node`` (a bad parameter) ends the
    process with exit code 2 and the reason on stderr. A RuntimeError out of one callback
    is logged (throttled) and spinning goes on: one bad message must not end a node.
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
        spinning = threading.Thread(target=_spin, args=(executor, node, stop.future),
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

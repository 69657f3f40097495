"""The one main loop of the icub-grasp nodes: spin until SIGINT or SIGTERM, exit code 0.

rclpy's own signal handler lets Python raise KeyboardInterrupt at whichever bytecode the
main thread runs when the signal lands. When that is the conversion of a taken message,
rclpy reports ``RuntimeError: Unable to convert call argument '0' to Python object``
instead and the node ends with exit code 1 (seen in CI, on a loaded machine). Here a stop
signal only records the request; the spin loop, which wakes at least every ``poll_s``,
ends on it, so a signal never interrupts a callback. A second signal of the same kind
ends the process the default way, should a callback hang.
"""

import pathlib
import signal
import sys
import threading
from typing import Callable, Optional, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
BAD_PARAMETER_EXIT_CODE = 2


class StopRequest:
    """SIGINT and SIGTERM handlers that record a stop request instead of raising."""

    def __init__(self):
        self._requested = threading.Event()
        self._previous = {}

    def __enter__(self) -> 'StopRequest':
        for signum in STOP_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._record)
        return self

    def __exit__(self, *exc_info) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _record(self, signum, frame) -> None:
        self._requested.set()
        signal.signal(signum, self._previous[signum])  # a second one acts the default way

    @property
    def requested(self) -> bool:
        """Whether a stop signal arrived."""
        return self._requested.is_set()


def run_node(make_node: Callable[[], Node], args: Optional[Sequence[str]] = None,
             make_executor: Callable[[], Executor] = SingleThreadedExecutor,
             poll_s: float = 0.1) -> None:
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
        try:
            while not stop.requested and rclpy.ok():
                try:
                    executor.spin_once(timeout_sec=poll_s)
                except RuntimeError as error:
                    node.get_logger().error(f'callback failed: {error}',
                                            throttle_duration_sec=1.0)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.remove_node(node)
            node.destroy_node()
            rclpy.try_shutdown()

"""Test-only node run by icub_node_runner.run_node, to probe how a node process ends.

Behaviours (the first argument):
  signal-in-callback SIGNAL  a timer callback sends SIGNAL to its own process, then
                             keeps running Python code; it must complete undisturbed
  fail-once                  the first timer callback raises RuntimeError; the second
                             one logs that spinning went on, then sends SIGINT
  flood                      publishes JointState to itself at 1 kHz until stopped
  bad-parameter              the node's constructor raises ValueError
  fatal-from-thread          a worker thread of the node reports a fatal fault
Every run that ends prints 'run_node returned'.
"""

import os
import signal
import sys
import threading

from icub_node_runner import fail_node, run_node
from rclpy.node import Node
from sensor_msgs.msg import JointState


class StopProbeNode(Node):
    """Acts out one of the behaviours above."""

    def __init__(self, behaviour: str, argument: str | None):
        super().__init__('stop_probe')
        if behaviour == 'bad-parameter':
            raise ValueError('probe rejects its parameters')
        self._behaviour = behaviour
        self._argument = argument
        self._ticks = 0
        self._received = 0
        if behaviour == 'fatal-from-thread':
            threading.Timer(0.2, lambda: fail_node(self, 'probe worker failed')).start()
        if behaviour == 'flood':
            self._publisher = self.create_publisher(JointState, '/stop_probe/flood', 10)
            self.create_subscription(JointState, '/stop_probe/flood', self._on_flood, 10)
            self.create_timer(0.001, self._publish_flood)
        else:
            self.create_timer(0.05, self._tick)
        self.get_logger().info(f'stop probe ready: {behaviour}')

    def _tick(self) -> None:
        self._ticks += 1
        if self._behaviour == 'signal-in-callback' and self._ticks == 1:
            os.kill(os.getpid(), getattr(signal, self._argument))
            total = sum(range(200_000))  # Python bytecodes, where a raising handler would act
            self.get_logger().info(f'callback completed ({total})')
        elif self._behaviour == 'fail-once' and self._ticks == 1:
            raise RuntimeError('probe callback failure')
        elif self._behaviour == 'fail-once' and self._ticks == 2:
            self.get_logger().info('spinning went on')
            os.kill(os.getpid(), signal.SIGINT)

    def _publish_flood(self) -> None:
        self._publisher.publish(JointState(name=['a', 'b', 'c'], position=[0.1, 0.2, 0.3]))

    def _on_flood(self, msg: JointState) -> None:
        self._received += 1
        if self._received == 100:
            self.get_logger().info('flood received')


def main():
    behaviour = sys.argv[1]
    argument = sys.argv[2] if len(sys.argv) > 2 and not sys.argv[2].startswith('--') else None
    run_node(lambda: StopProbeNode(behaviour, argument))
    print('run_node returned', flush=True)


if __name__ == '__main__':
    main()

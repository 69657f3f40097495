"""Latency and CPU of contact_evaluator_node at 50 Hz, across processes.

Starts the node (use_sim_time false), publishes /hand/tactile, /joint_states and
/hand/motor_states at the rate from this process, and measures the time from
publishing a tactile sample (its stamp, system clock) to receiving the contact
state stamped with it. CPU percent is the node process tree's utime + stime from
/proc over the measuring window. Last line: JSON with latency_ms_p50,
latency_ms_p99 and cpu_percent.

    scripts/run python bench/evaluator_bench.py [--duration 10] [--rate 50] [--baseline]

--baseline first times the same streams through a bare relay node, so that the
transport floor of the (shared) machine can be told from the evaluator's cost.
"""

import argparse
import json
import os
import pathlib
import sys
import tempfile
import threading
import time

from icub_grasp_interfaces.msg import ContactState, TactileArray
from icub_hand_description import load_hand
from icub_node_runner.launcher import Launcher, node_config
from icub_node_runner.local_domain import own_domain
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

PACKAGE, EXECUTABLE = 'icub_contact_evaluator', 'contact_evaluator_node'
ECHO_NODE = pathlib.Path(__file__).parent.parent / 'tests' / 'support' / 'interface_echo_node.py'
ECHO_IN, ECHO_OUT = '/echo_in/TactileArray', '/echo_out/TactileArray'


class Streams:
    """The bench's node: publishers of the three inputs and the subscriber of the output.

    For the transport baseline the tactile samples go to the echo node's input and
    the echoed TactileArray is timed instead of the ContactState.
    """

    def __init__(self, baseline: bool):
        self.hand = load_hand()
        self.node = Node('evaluator_bench')
        if baseline:
            # The echo node's topics are reliable, depth 10.
            self.tactile = self.node.create_publisher(TactileArray, ECHO_IN, 10)
            self.node.create_subscription(TactileArray, ECHO_OUT, self._on_output, 10)
        else:
            self.tactile = self.node.create_publisher(TactileArray, '/hand/tactile',
                                                      qos_profile_sensor_data)
            self.node.create_subscription(ContactState, '/hand/contacts', self._on_output,
                                          qos_profile_sensor_data)
        self.joints = self.node.create_publisher(JointState, '/joint_states',
                                                 qos_profile_sensor_data)
        self.motors = self.node.create_publisher(JointState, '/hand/motor_states',
                                                 qos_profile_sensor_data)
        self.latencies_ns = []
        self.received = threading.Event()
        self.recording = False
        self._rng = np.random.default_rng(5)
        self._motor_positions = np.full(len(self.hand.motor_names), 0.5)

    def _on_output(self, msg) -> None:
        now_ns = time.time_ns()
        if getattr(msg, 'stale', False):
            return
        self.received.set()
        if self.recording:
            stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            self.latencies_ns.append(now_ns - stamp_ns)

    def publish_cycle(self, step: int) -> None:
        """One 50 Hz cycle: motors, joints, then the tactile sample (noise and presses)."""
        stamp = rclpy.time.Time(nanoseconds=time.time_ns()).to_msg()
        motors = JointState(name=list(self.hand.motor_names),
                            position=self._motor_positions.tolist())
        joints = JointState(name=list(self.hand.joint_names),
                            position=self.hand.free_motion_joints(self._motor_positions).tolist())
        motors.header.stamp = joints.header.stamp = stamp
        self.motors.publish(motors)
        self.joints.publish(joints)
        values = self._rng.integers(0, 4, size=(3, 12))
        values[step // 25 % 3, 4] = 80 if step % 50 < 25 else 0    # a press every second
        msg = TactileArray(finger_names=list(self.hand.finger_names), taxels_per_finger=12,
                           values=values.ravel().astype(np.uint8).tolist())
        msg.header.stamp = rclpy.time.Time(nanoseconds=time.time_ns()).to_msg()
        self.tactile.publish(msg)


def measure(start, baseline: bool, options) -> tuple[np.ndarray, float]:
    """Start a node (start(launcher)), stream at options.rate; latencies (ms), its CPU %."""
    with tempfile.TemporaryDirectory() as folder:
        launcher = Launcher(folder)
        return _measure(launcher, start(launcher), baseline, options)


def _measure(launcher, process, baseline: bool, options) -> tuple[np.ndarray, float]:
    rclpy.init()
    streams = Streams(baseline)
    executor = SingleThreadedExecutor()
    executor.add_node(streams.node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    period = 1.0 / options.rate
    step, next_time = 0, time.monotonic()

    def stream_for(seconds):
        nonlocal step, next_time
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            streams.publish_cycle(step)
            step, next_time = step + 1, next_time + period
            time.sleep(max(0.0, next_time - time.monotonic()))

    try:
        deadline = time.monotonic() + 30.0
        while not streams.received.is_set():
            if time.monotonic() > deadline:
                sys.exit(f'evaluator_bench: no output from {process.name} within 30 s')
            stream_for(period)
        stream_for(options.warmup)
        streams.recording = True
        ticks, wall = process.cpu_ticks(), time.monotonic()
        stream_for(options.duration)
        time.sleep(0.1)
        streams.recording = False
        ticks = process.cpu_ticks() - ticks
        wall = time.monotonic() - wall
    finally:
        launcher.stop_all()
        executor.shutdown(timeout_sec=2.0)
        spinner.join(timeout=2.0)
        streams.node.destroy_node()
        rclpy.try_shutdown()
    if process.returncode != 0:
        sys.exit(f'evaluator_bench: {process.name} exited with {process.returncode}:\n'
                 f'{process.log_text()}')
    return (np.array(streams.latencies_ns) * 1e-6,
            100.0 * ticks / os.sysconf('SC_CLK_TCK') / wall)


def summary(latencies_ms: np.ndarray, cpu_percent: float) -> dict:
    """The bench's figures."""
    return {'latency_ms_p50': round(float(np.percentile(latencies_ms, 50)), 3),
            'latency_ms_p99': round(float(np.percentile(latencies_ms, 99)), 3),
            'cpu_percent': round(cpu_percent, 2)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=10.0, help='measuring time, s')
    parser.add_argument('--warmup', type=float, default=2.0, help='warm-up time, s')
    parser.add_argument('--rate', type=float, default=50.0, help='sample rate, Hz')
    parser.add_argument('--baseline', action='store_true',
                        help='first time a bare relay of TactileArray (tests/support/'
                        'interface_echo_node.py): the transport floor of this machine')
    options = parser.parse_args()
    with own_domain():
        if options.baseline:
            latencies_ms, cpu = measure(lambda launcher: launcher.script(ECHO_NODE), True,
                                        options)
            print(f'evaluator_bench: transport baseline (echo relay): '
                  f'{json.dumps(summary(latencies_ms, cpu))}')
        latencies_ms, cpu = measure(lambda launcher: launcher.node(
            PACKAGE, EXECUTABLE, {'use_sim_time': False},
            params_files=[node_config(PACKAGE, EXECUTABLE)]), False, options)
    print(f'evaluator_bench: {latencies_ms.size} contact states at {options.rate} Hz over '
          f'{options.duration} s; latency max {latencies_ms.max():.3f} ms')
    print(json.dumps(summary(latencies_ms, cpu)))


if __name__ == '__main__':
    main()

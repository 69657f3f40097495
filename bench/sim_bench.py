"""Speed of hand_sim_node: sim seconds per wall second with every stream published.

Starts hand_sim_node (real_time_factor 0, lockstep off) as a process, reads /clock
once at the start and once at the end of a wall-clock window (so that the
measuring subscriber adds no load in between), stops the node and prints JSON as
its last line: {"real_time_factor": ..., "steps_per_second": ..., ...}.

Run: scripts/run python bench/sim_bench.py [--seconds 10] [--scene scene_cube]
"""

import argparse
import json
import os
import pathlib
import signal
import subprocess
import tempfile
import time

from ament_index_python.packages import get_package_prefix
import rclpy
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
import yaml


def first_clock(node, timeout: float) -> tuple[float, float]:
    """(wall time, sim time) of the next /clock message."""
    received = []
    subscription = node.create_subscription(
        Clock, '/clock', lambda msg: received.append(
            (time.monotonic(), msg.clock.sec + msg.clock.nanosec * 1e-9)),
        qos_profile_sensor_data)
    deadline = time.monotonic() + timeout
    while not received and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_subscription(subscription)
    if not received:
        raise RuntimeError(f'no /clock within {timeout} s')
    return received[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0, help='wall-clock window (s)')
    parser.add_argument('--scene', default='scene_cube', help='standard scene to load')
    parser.add_argument('--clock-period', type=float, default=0.0,
                        help='clock_period_s parameter (s); 0 = /clock every physics step')
    arguments = parser.parse_args()
    timestep = 0.002
    parameters = {'use_sim_time': True, 'real_time_factor': 0.0, 'lockstep': False,
                  'initial_scene': arguments.scene, 'timestep_s': timestep,
                  'clock_period_s': arguments.clock_period}
    executable = pathlib.Path(get_package_prefix('icub_hand_sim')) / 'lib/icub_hand_sim' \
        / 'hand_sim_node'
    with tempfile.TemporaryDirectory() as folder:
        params_file = pathlib.Path(folder) / 'params.yaml'
        params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': parameters}}))
        log = open(pathlib.Path(folder) / 'hand_sim.log', 'wb')
        process = subprocess.Popen([str(executable), '--ros-args', '--params-file',
                                    str(params_file)], stdout=log, stderr=subprocess.STDOUT,
                                   env=dict(os.environ), start_new_session=True)
        rclpy.init()
        node = rclpy.create_node('sim_bench')
        try:
            first_clock(node, 20.0)            # warm-up: the model is built, streams flow
            wall0, sim0 = first_clock(node, 5.0)
            time.sleep(arguments.seconds)
            wall1, sim1 = first_clock(node, 5.0)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
            process.send_signal(signal.SIGINT)
            try:
                exit_code = process.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                process.kill()
                exit_code = process.wait()
            log.close()
    factor = (sim1 - sim0) / (wall1 - wall0)
    print(json.dumps({'real_time_factor': round(factor, 2),
                      'steps_per_second': round(factor / timestep),
                      'scene': arguments.scene, 'clock_period_s': arguments.clock_period,
                      'wall_seconds': round(wall1 - wall0, 2), 'exit_code': exit_code}))


if __name__ == '__main__':
    main()

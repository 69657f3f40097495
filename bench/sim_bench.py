"""Speed of hand_sim_node: sim seconds per wall second with every stream published.

Starts hand_sim_node (real_time_factor 0, lockstep off) as a process, reads /clock
once at the start and once at the end of a wall-clock window (so that the
measuring subscriber adds no load in between), stops the node and prints JSON as
its last line: {"real_time_factor": ..., "steps_per_second": ..., ...}.

With --loop it measures the lock-stepped control loop of Experiments A and B
instead: hand_sim_node, contact_evaluator_node and grasp_controller_node (idle, its
50 Hz commands pacing the simulator) on the jobs' parameters
(icub_grasp_demos/config/nodes_experiments.yaml), and adds each process's CPU time
per second of sim time and the machine's busy share over the window.

Run: scripts/run python bench/sim_bench.py [--seconds 10] [--scene scene_cube] [--loop]
"""

import argparse
import json
import os
import pathlib
import tempfile
import time

from ament_index_python.packages import get_package_share_directory
from icub_node_runner.launcher import Launcher, node_config
from icub_node_runner.local_domain import own_domain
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


def cpu_seconds(processes: dict) -> dict[str, float]:
    """CPU time (user + system, s) each of processes {name: Popen} used so far."""
    return {name: process.cpu_ticks() / os.sysconf('SC_CLK_TCK')
            for name, process in processes.items()}


def machine_busy_ticks() -> tuple[int, int]:
    """(busy, total) CPU ticks of the whole machine since boot (/proc/stat)."""
    ticks = [int(value) for value in pathlib.Path('/proc/stat').read_text().split('\n')[0]
             .split()[1:]]
    idle = ticks[3] + ticks[4]
    return sum(ticks) - idle, sum(ticks)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0, help='wall-clock window (s)')
    parser.add_argument('--scene', default='scene_cube', help='standard scene to load')
    parser.add_argument('--clock-period', type=float, default=0.0,
                        help='clock_period_s parameter (s); 0 = /clock every physics step')
    parser.add_argument('--loop', action='store_true',
                        help='the lock-stepped loop of the experiments (three nodes)')
    parser.add_argument('--hold', action='store_true',
                        help="with --loop: the loop as the demos' holds run it, free of "
                        'lockstep (free_run_until_s), /clock every free_run_clock_period_s')
    arguments = parser.parse_args()
    timestep = 0.002
    parameters = {'use_sim_time': True, 'real_time_factor': 0.0, 'lockstep': False,
                  'initial_scene': arguments.scene, 'timestep_s': timestep,
                  'clock_period_s': arguments.clock_period}
    if arguments.loop:   # the jobs' file sets the loop's real_time_factor, lockstep, clock
        parameters = {'use_sim_time': True, 'initial_scene': arguments.scene}
    with own_domain(), tempfile.TemporaryDirectory() as folder:
        params_file = pathlib.Path(folder) / 'params.yaml'
        overrides = {'/**': {'ros__parameters': parameters}}
        if arguments.hold:     # free for longer than any window measures
            overrides['hand_sim'] = {'ros__parameters': {'free_run_until_s': 1e9}}
        params_file.write_text(yaml.safe_dump(overrides))
        launcher = Launcher(folder)
        nodes = {}
        if arguments.loop:
            jobs = pathlib.Path(get_package_share_directory('icub_grasp_demos')) / 'config' \
                / 'nodes_experiments.yaml'
            for package, node in (('icub_hand_sim', 'hand_sim'),
                                  ('icub_contact_evaluator', 'contact_evaluator'),
                                  ('icub_grasp_controller', 'grasp_controller')):
                own = node_config(package, f'{node}_node')
                nodes[f'{node}_node'] = launcher.node(package, f'{node}_node',
                                                      params_files=[own, jobs, params_file])
        else:
            nodes['hand_sim_node'] = launcher.node('icub_hand_sim', 'hand_sim_node',
                                                   params_files=[params_file])
        rclpy.init()
        node = rclpy.create_node('sim_bench')
        try:
            first_clock(node, 20.0)            # warm-up: the model is built, streams flow
            time.sleep(2.0 if arguments.loop else 0.0)   # the loop's nodes are up
            wall0, sim0 = first_clock(node, 5.0)
            cpu0, busy0 = cpu_seconds(nodes), machine_busy_ticks()
            time.sleep(arguments.seconds)
            wall1, sim1 = first_clock(node, 5.0)
            cpu1, busy1 = cpu_seconds(nodes), machine_busy_ticks()
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
            exit_codes = {name.split('#')[0]: code
                          for name, code in launcher.stop_all().items()}
    factor = (sim1 - sim0) / (wall1 - wall0)
    figures = {'real_time_factor': round(factor, 2),
               'steps_per_second': round(factor / timestep),
               'scene': arguments.scene, 'wall_seconds': round(wall1 - wall0, 2)}
    if arguments.loop:
        figures['cpu_ms_per_sim_s'] = {name: round(1e3 * (cpu1[name] - cpu0[name])
                                                   / (sim1 - sim0), 1) for name in cpu1}
        figures['machine_busy_share'] = round(
            (busy1[0] - busy0[0]) / max(1, busy1[1] - busy0[1]), 3)
    else:
        figures['clock_period_s'] = arguments.clock_period
    figures['exit_codes'] = exit_codes
    print(json.dumps(figures))


if __name__ == '__main__':
    main()

"""Grasp speed through the node graph: planned strategy and baseline on cube and octagon.

For each Table I object at the planner's nominal pose: starts hand_sim_node (the
object standing at the world origin, the hand above it), contact_evaluator_node,
grasp_controller_node and planner_node, plans, executes the PLANNED goal, opens,
resets the simulator, executes the BASELINE goal. Times are the controller's own,
in sim seconds (touch_s: goal to every finger in contact; grasp_s: force control
to HOLD; total_s their sum). Prints JSON as its last line:
{"planned": {"cube": {"touch_s", "grasp_s", "total_s", "success", "message"}, ...},
 "baseline": {...}, "planning_wall_s": {...}, "wall_s": ...}.

Run: scripts/run python bench/grasp_bench.py [--objects cube octagon] [--rtf 1.0]
"""

import argparse
import json
import pathlib
import re
import tempfile
import threading
import time

from icub_grasp_demos.node_client import call_on_executor
from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_interfaces.msg import ContactState
from icub_grasp_planner.conversions import goal_from_preset
from icub_grasp_planner.objects import preset
from icub_node_runner.launcher import Launcher
from icub_node_runner.local_domain import own_domain
import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from std_srvs.srv import Trigger

TIMINGS = re.compile(r'touch_s=([0-9.]+) grasp_s=([0-9.]+)')


def wait(future, timeout: float):
    """The future's result, or None after timeout s (wall)."""
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    return future.result() if done.wait(timeout) else None


def execute(executor, client, goal, timeout: float) -> dict:
    """Run one ExecuteGrasp goal (requests sent by executor's thread); timings, outcome."""
    handle = wait(call_on_executor(executor, client.send_goal_async, goal), 10.0)
    if handle is None or not handle.accepted:
        return {'success': False, 'message': 'goal not accepted'}
    response = wait(call_on_executor(executor, handle.get_result_async), timeout)
    if response is None:
        return {'success': False, 'message': f'no result within {timeout} s'}
    result = response.result
    entry = {'success': bool(result.success), 'message': result.message}
    match = TIMINGS.search(result.message)
    if match:
        touch, grasp = float(match.group(1)), float(match.group(2))
        entry.update(touch_s=touch, grasp_s=grasp, total_s=round(touch + grasp, 3))
    return entry


def call(node, service_type, name: str, timeout: float):
    """Call a Trigger-like service; the response or None."""
    client = node.create_client(service_type, name)
    if not client.wait_for_service(timeout_sec=timeout):
        return None
    return wait(client.call_async(service_type.Request()), timeout)


def bench_object(node, folder: pathlib.Path, name: str, rtf: float) -> tuple[dict, dict, float]:
    """(planned entry, baseline entry, planning wall s) for one preset object."""
    target = preset(name)
    # the scene files stand the object at the world origin
    base, orientation = target.palm_pose([0.0, 0.0, target.height / 2.0])
    scene = 'scene_cube' if name == 'cube' else 'scene_octagon'
    (folder / name).mkdir()
    launcher = Launcher(folder / name)
    launcher.node('icub_hand_sim', 'hand_sim_node', {
        'use_sim_time': True, 'real_time_factor': rtf, 'lockstep': True,
        'initial_scene': scene, 'initial_base_position': base.tolist(),
        'initial_base_orientation': list(orientation)})
    for package, executable in (('icub_contact_evaluator', 'contact_evaluator_node'),
                                ('icub_grasp_controller', 'grasp_controller_node'),
                                ('icub_grasp_planner', 'planner_node')):
        launcher.node(package, executable, {'use_sim_time': True})
    with launcher:
        contacts = []
        # the evaluator's first contact states can be stale ones, before its inputs flow
        subscription = node.create_subscription(
            ContactState, '/hand/contacts',
            lambda m: contacts.append(m) if not m.stale and m.header.stamp.sec >= 1 else None,
            qos_profile_sensor_data)
        deadline = time.monotonic() + 60.0
        while not contacts and time.monotonic() < deadline:
            time.sleep(0.1)
        node.destroy_subscription(subscription)
        controller = ActionClient(node, ExecuteGrasp, '/execute_grasp')
        planner = ActionClient(node, PlanGrasp, '/plan_grasp')
        if not (contacts and controller.wait_for_server(timeout_sec=30.0)
                and planner.wait_for_server(timeout_sec=30.0)):
            failed = {'success': False, 'message': 'the node graph did not come up'}
            return failed, failed, 0.0
        started = time.monotonic()
        handle = wait(call_on_executor(node.executor, planner.send_goal_async,
                                       goal_from_preset(target)), 30.0)
        plan = wait(call_on_executor(node.executor, handle.get_result_async), 120.0) \
            if handle and handle.accepted else None
        planning = time.monotonic() - started
        if plan is None or len(plan.result.trajectory.points) < 2:
            planned = {'success': False, 'message': 'no plan'}
        else:
            planned = execute(node.executor, controller, ExecuteGrasp.Goal(
                trajectory=plan.result.trajectory, strategy=ExecuteGrasp.Goal.PLANNED), 60.0)
        call(node, Trigger, '/grasp_controller/open', 20.0)
        call(node, Trigger, '/sim/reset', 20.0)
        baseline = execute(node.executor, controller,
                           ExecuteGrasp.Goal(strategy=ExecuteGrasp.Goal.BASELINE), 60.0)
        call(node, Trigger, '/grasp_controller/open', 20.0)
        return planned, baseline, round(planning, 2)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--objects', nargs='+', default=['cube', 'octagon'])
    parser.add_argument('--rtf', type=float, default=1.0, help='simulator real-time factor')
    arguments = parser.parse_args()
    report = {'planned': {}, 'baseline': {}, 'planning_wall_s': {}}
    started = time.monotonic()
    with own_domain(), tempfile.TemporaryDirectory() as folder:
        rclpy.init()
        node = rclpy.create_node('grasp_bench')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        try:
            for name in arguments.objects:
                planned, baseline, planning = bench_object(node, pathlib.Path(folder), name,
                                                           arguments.rtf)
                report['planned'][name] = planned
                report['baseline'][name] = baseline
                report['planning_wall_s'][name] = planning
        finally:
            executor.shutdown(timeout_sec=2.0)
            node.destroy_node()
            rclpy.try_shutdown()
    report['wall_s'] = round(time.monotonic() - started, 1)
    print(json.dumps(report))


if __name__ == '__main__':
    main()

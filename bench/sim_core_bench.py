"""Cost of the simulator core (no ROS): CPU time per 20 ms control period in a grasp.

For each object, HandSimulator puts the palm at the planner's nominal grasp pose
over it, drives every motor to `--closure` of its range (the fingertips pressing
the object) and lets it settle; then it times step_control_period (physics,
fingertip taxels, arm and set-point profiles) in blocks of 100 periods. Prints
JSON as its last line: {"cube": {"cpu_us_per_period": {"min", "median"},
"pads_touching", "contacts"}, ...}; the minimum is the figure to compare (this
machine's speed varies by tens of per cent).

Run: scripts/run python bench/sim_core_bench.py [--objects cube octagon] [--closure 0.45]
"""

import argparse
import json
import statistics
import time

from icub_grasp_planner.objects import preset
from icub_hand_description import load_hand
from icub_hand_sim.scene import STANDARD_SCENES
from icub_hand_sim.simulator import HandSimulator, SimConfig

IDENTITY_XYZW = (0.0, 0.0, 0.0, 1.0)


def grasp_period_cost(hand, name: str, closure: float, blocks: int) -> dict:
    """CPU µs per control period of a hand pressing the standard scene's object name."""
    sim = HandSimulator(hand, SimConfig(seed=1), STANDARD_SCENES[f'scene_{name}'])
    position, _ = sim.object_poses()[name]
    sim.set_base_target(*preset(name).palm_pose(position, IDENTITY_XYZW))
    for _ in range(150):                        # the arm arrives (3 s)
        sim.step_control_period()
    pressing = sim.motor_lower + closure * (sim.motor_upper - sim.motor_lower)
    for _ in range(100):                        # the fingers close and settle (2 s)
        sim.step_control_period(pressing)
    costs = []
    for _ in range(blocks):
        start = time.process_time()
        for _ in range(100):
            sim.step_control_period(pressing)
        costs.append((time.process_time() - start) / 100 * 1e6)
    return {'cpu_us_per_period': {'min': round(min(costs)), 'median': round(
                statistics.median(costs))},
            'pads_touching': int((sim.tactile_forces().sum(axis=1) > 0.0).sum()),
            'contacts': int(sim.data.ncon)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--objects', nargs='+', default=['cube', 'octagon'])
    parser.add_argument('--closure', type=float, default=0.45,
                        help='fraction of every motor range commanded')
    parser.add_argument('--blocks', type=int, default=7, help='blocks of 100 periods timed')
    arguments = parser.parse_args()
    hand = load_hand()
    print(json.dumps({name: grasp_period_cost(hand, name, arguments.closure, arguments.blocks)
                      for name in arguments.objects}))


if __name__ == '__main__':
    main()

"""Planning speed and quality for the Table I objects (paper sec. VI timing).

Plans the cube and the octagon presets with their Table I PIOPEs and the default
planner configuration (population 8) for several seeds; prints per object the
median planning time, the mean predicted PIOPE coverage and the mean grasp-point
error, and the simulator's evaluations per second. The last line is JSON.
"""

import argparse
import json
import statistics
import time

from icub_grasp_planner.objects import preset
from icub_grasp_planner.optimiser import plan, PlannerConfig
from icub_grasp_planner.piope import sample_offsets
from icub_grasp_planner.touch_sim import quaternion_matrix, TouchSimulator
from icub_hand_description import load_hand
import numpy as np


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=5, help='plans (seeds) per object')
    parser.add_argument('--resolution', type=float, default=0.008, help='PIOPE grid, m')
    args = parser.parse_args()
    hand = load_hand()
    report, evaluations, busy = {}, 0, 0.0
    for name in ('cube', 'octagon'):
        item = preset(name)
        offsets = sample_offsets(item.required_piope, args.resolution)
        simulator = TouchSimulator(hand, item.model, item.position,
                                   quaternion_matrix(item.orientation))
        times, coverage, errors, statuses = [], [], [], []
        for seed in range(args.runs):
            result = plan(hand, simulator, item.grasp_points, offsets, PlannerConfig(seed=seed))
            times.append(result.planning_time)
            coverage.append(result.coverage)
            errors.append(1000.0 * result.mean_error)
            statuses.append(result.status.value)
            evaluations += result.evaluations * len(offsets)
            busy += result.planning_time
            print(f'{name} seed {seed}: {result.status.value}, coverage {result.coverage:.3f}, '
                  f'error {1000 * result.mean_error:.1f} mm, {result.generations} generations, '
                  f'{result.planning_time:.2f} s', flush=True)
        report[name] = {'median_s': round(statistics.median(times), 3),
                        'coverage': round(float(np.mean(coverage)), 3),
                        'mean_error_mm': round(float(np.mean(errors)), 2),
                        'samples': len(offsets),
                        'successes': statuses.count('success'), 'runs': args.runs}
    # Raw simulator throughput: candidate x sample touch simulations per second.
    item = preset('cube')
    simulator = TouchSimulator(hand, item.model, item.position,
                               quaternion_matrix(item.orientation))
    offsets = sample_offsets(item.required_piope, args.resolution)
    rng = np.random.default_rng(0)
    theta0 = rng.uniform(0.4, 1.1, (8, 3)) * [1.0, 0.2, 0.0]
    alpha, beta = rng.uniform(0.045, 0.0648, (8, 3)), rng.uniform(1.6, 2.0, (8, 3))
    started, repeats = time.perf_counter(), 20
    for _ in range(repeats):
        simulator.simulate(theta0, alpha, beta, offsets)
    rate = repeats * 8 * len(offsets) / (time.perf_counter() - started)
    report['evaluations_per_second'] = round(rate, 1)
    report['planner_sample_evaluations_per_second'] = round(evaluations / busy, 1)
    print(json.dumps(report))


if __name__ == '__main__':
    main()

"""Planning speed and quality for the Table I objects (paper sec. VI timing).

Plans the cube and the octagon presets with their Table I PIOPEs and the default
planner configuration (population 8) for several seeds; prints per object the
median planning time, the mean predicted PIOPE coverage and the mean grasp-point
error, and the simulator's evaluations per second. The last line is JSON.

--params FILE takes the planner's settings from a node parameters file instead (its
planner section, e.g. the margin term of ros2_ws/src/icub_grasp_demos/config/
nodes_experiments.yaml), and reports the predicted actual PIOPE: the area (mm^2) of
the table-plane offsets, on a 1 mm grid within 5 times the required box, that the
plan is predicted to grasp stably.
"""

import argparse
import json
import statistics
import time
from pathlib import Path

from icub_grasp_planner.objects import preset
from icub_grasp_planner.optimiser import plan
from icub_grasp_planner.piope import sample_offsets
from icub_grasp_planner.parameters import PlannerParameters
from icub_grasp_planner.touch_sim import quaternion_matrix, TouchSimulator
from icub_hand_description import load_hand
from icub_hand_description.schema import flatten, from_values, specs
import numpy as np
import yaml

PREDICTED_EXTENT = 5.0        # x the required PIOPE: the grid of the predicted actual PIOPE


def planner_parameters(path: Path | None) -> PlannerParameters:
    """The planner node's parameter values: its defaults, then a parameters file's.

    The file's planner section; names the node does not declare are ignored, as by the
    node.
    """
    values = {}
    if path is not None:
        section = yaml.safe_load(path.read_text())['planner']['ros__parameters']
        values = {name: value for name, value in flatten(section).items()
                  if name in specs(PlannerParameters)}
    return from_values(PlannerParameters, values)


def predicted_area(simulator, required_piope, result) -> int:
    """mm^2 of table-plane offsets (1 mm grid) the plan is predicted to grasp stably."""
    axes = [np.arange(-PREDICTED_EXTENT * e, PREDICTED_EXTENT * e + 1e-9, 0.001)
            for e in required_piope[:2]]
    x, y = np.meshgrid(*axes, indexing='ij')
    grid = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=-1)
    outcome = simulator.simulate(result.theta0[None], result.alpha[None], result.beta[None],
                                 grid)
    return int(outcome.stable[0].sum())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=5, help='plans (seeds) per object')
    parser.add_argument('--resolution', type=float, default=0.008, help='PIOPE grid, m')
    parser.add_argument('--params', type=Path,
                        help='node parameters YAML whose planner section sets the planner')
    args = parser.parse_args()
    parameters = planner_parameters(args.params)
    hand = load_hand()
    report, evaluations, busy = {}, 0, 0.0
    for name in ('cube', 'octagon'):
        item = preset(name)
        offsets = sample_offsets(item.required_piope, args.resolution)
        simulator = TouchSimulator(hand, item.model, item.position,
                                   quaternion_matrix(item.orientation))
        times, coverage, errors, statuses, areas = [], [], [], [], []
        for seed in range(args.runs):
            config = parameters.planner_config(seed=seed)
            result = plan(hand, simulator, item.grasp_points, offsets, config)
            areas.append(predicted_area(simulator, item.required_piope, result))
            times.append(result.planning_time)
            coverage.append(result.coverage)
            errors.append(1000.0 * result.mean_error)
            statuses.append(result.status.value)
            evaluations += result.evaluations * len(offsets)
            busy += result.planning_time
            print(f'{name} seed {seed}: {result.status.value}, coverage {result.coverage:.3f}, '
                  f'error {1000 * result.mean_error:.1f} mm, {result.generations} generations, '
                  f'{result.planning_time:.2f} s, predicted actual PIOPE {areas[-1]} mm^2',
                  flush=True)
        report[name] = {'median_s': round(statistics.median(times), 3),
                        'coverage': round(float(np.mean(coverage)), 3),
                        'mean_error_mm': round(float(np.mean(errors)), 2),
                        'samples': len(offsets),
                        'predicted_piope_mm2': areas,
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

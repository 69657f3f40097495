"""experiment_a: paper Table II, grasp success and contact distance at offsets of the PIOPE.

Per object: plan once from the estimated pose; per trial put the object at the
trial's offset (palm axes) from the estimated pose, grasp, lift, hold 10 s of sim
time, judge by the three criteria, open. (The object stands at one table point and
the estimate, hence the palm, moves: the same relative offset.) Writes trials.csv,
experiment_a.json and table_ii.md into --results; trials.csv grows by a row as each
trial ends, so an interrupted run keeps the trials it finished.
"""

import argparse
import pathlib
import sys
import time

from icub_grasp_planner.objects import preset as object_preset
import numpy as np

from icub_grasp_demos.grasping import estimate_for_offset, Grasper, GraspSettings, \
    scene_object
from icub_grasp_demos.node_client import NodeClient, run
from icub_grasp_demos.poses import yaw_pose
from icub_grasp_demos.protocol import experiment_a_trials, hold_fields, mean_point_distance, \
    OFFSET_LEVELS
from icub_grasp_demos.report import CsvLog, summarise_trials, table_ii_markdown, write_json

TABLE_POINT = (0.0, 0.0)      # m, world (x, y) of the objects' estimated position


def parse_args(argv):
    """Command-line options."""
    parser = argparse.ArgumentParser(prog='experiment_a', description=__doc__.splitlines()[0])
    parser.add_argument('--results', type=pathlib.Path, required=True, help='output folder')
    parser.add_argument('--objects', nargs='+', default=['cube', 'octagon'],
                        help='planner presets (default: cube octagon)')
    parser.add_argument('--levels', nargs='+', default=list(OFFSET_LEVELS),
                        choices=list(OFFSET_LEVELS), help='offset levels (default: all)')
    parser.add_argument('--trials', type=int, default=4, help='trials per offset level')
    parser.add_argument('--hold', type=float, default=10.0, help='hold time, s of sim time')
    parser.add_argument('--hardness', type=float, default=0.0,
                        help="object hardness k_h of eq. (22), rad/s; 0 = the controller's")
    parser.add_argument('--seed', type=int, default=1,
                        help="the first trial's noise seed; trial n has seed + n")
    parser.add_argument('--ready-timeout', type=float, default=60.0, help='wall s')
    return parser.parse_args(argv)


def _mm(points) -> list:
    return (np.asarray(points, dtype=float) * 1e3).round(3).tolist()


def run_trials(client: NodeClient, args) -> int:
    """Run every trial; 0 when all ran (whatever their outcome), 1 on a node failure."""
    start = time.monotonic()
    client.wait_ready(args.ready_timeout)
    client.wait_for_subscribers()
    grasper = Grasper(client, GraspSettings(hold_time=args.hold, hardness=args.hardness))
    rows, plans = [], {}
    args.results.mkdir(parents=True, exist_ok=True)
    trial_log = CsvLog(args.results / 'trials.csv')      # a row as each trial ends
    for name in args.objects:
        preset = object_preset(name)
        true_pose = yaw_pose([TABLE_POINT[0], TABLE_POINT[1], preset.height / 2.0])
        plan = grasper.plan(preset)
        plans[name] = {'planning_time_s': plan.result.planning_time,
                       'wall_time_s': plan.wall_time,
                       'piope_coverage': plan.result.piope_coverage,
                       'mean_grasp_point_error_mm': plan.result.mean_grasp_point_error * 1e3,
                       'required_piope_mm': _mm(preset.required_piope),
                       'theta0': list(plan.result.theta0), 'alpha': list(plan.result.alpha),
                       'beta': list(plan.result.beta)}
        desired = np.asarray(preset.grasp_points)
        for trial in experiment_a_trials(preset.required_piope, args.levels, args.trials):
            estimated = estimate_for_offset(preset, true_pose, trial.offset)
            # Its own noise for every trial: a repeat of an offset is not a copy of it.
            seed = args.seed + len(rows)
            grasper.new_scene([scene_object(name, preset, true_pose)], seed)
            outcome = grasper.grasp(preset, name, estimated, plan)
            measured = np.array([outcome.contacts.get(f, np.full(3, np.nan))
                                 for f in preset.finger_names])
            predicted = plan.sample_contacts(trial.offset)
            distance = mean_point_distance(desired, measured) if outcome.contacts else np.nan
            # The paper's Table II: from the desired points on the object where it was
            # estimated to be, so the offset is part of the distance.
            in_estimate = measured + true_pose.rotation.apply(
                true_pose.position - estimated.position, inverse=True)
            paper_distance = (mean_point_distance(desired, in_estimate) if outcome.contacts
                              else np.nan)
            model_error = (mean_point_distance(predicted, measured)
                           if outcome.contacts and predicted.shape == measured.shape else np.nan)
            row = {
                'object': name, 'level': trial.level, 'label': trial.label,
                'trial': trial.index, 'offset_mm': _mm(trial.offset),
                'success': outcome.judgement.success, 'failed': outcome.failed_text,
                'controller_message': outcome.message,
                'seed': seed,
                'contact_distance_mm': distance * 1e3,
                'paper_distance_mm': paper_distance * 1e3,
                'predicted_to_measured_mm': model_error * 1e3,
                'measured_contacts_mm': _mm(measured), 'predicted_contacts_mm': _mm(predicted),
                **hold_fields(outcome.record),
                'execute_wall_s': outcome.execute_time,
            }
            rows.append(row)
            trial_log.append(row)
            verdict = 'ok' if row['success'] else f'FAILED ({row["failed"]})'
            print(f'[experiment_a] {name} {trial.label} #{trial.index + 1}: {verdict}, '
                  f'contact distance {row["contact_distance_mm"]:.1f} mm, displacement '
                  f'{row["max_displacement_mm"]:.1f} mm ({time.monotonic() - start:.0f} s)',
                  flush=True)
    grasper.finish()
    trial_log.close()
    summary = summarise_trials(rows)
    wall = time.monotonic() - start
    write_json(args.results / 'experiment_a.json',
               {'trials': rows, 'summary': summary, 'plans': plans, 'wall_time_s': wall,
                'hold_s': args.hold})
    table = table_ii_markdown(summary)
    (args.results / 'table_ii.md').write_text(
        f'# Experiment A (paper Table II): success, mean desired-to-actual contact '
        "distance (mm), in the paper's metric (desired points on the estimated object) "
        f'and in the true object frame\n\n{table}\nWall time {wall:.0f} s; hold {args.hold:g} s of sim '
        'time.\n')
    successes = sum(r['success'] for r in rows)
    print(table)
    print(f'[experiment_a] {successes}/{len(rows)} trials succeeded in {wall:.0f} s')
    print(f'[experiment_a] report: {args.results / "table_ii.md"}')
    return 0


def main(argv=None):
    """Console script."""
    args = parse_args(sys.argv[1:] if argv is None else argv)

    sys.exit(run(lambda client: run_trials(client, args), 'experiment_a'))

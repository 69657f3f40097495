"""experiment_a: paper Table II, grasp success and contact distance at offsets of the PIOPE.

Per object: plan once from the estimated pose; per trial put the object at the
trial's offset (palm axes) from the estimated pose, grasp, lift, hold 10 s of sim
time, judge by the three criteria, open. (The object stands at one table point and
the estimate, hence the palm, moves: the same relative offset.) Writes trials.csv,
experiment_a.json and table_ii.md into --results; trials.csv grows by a row as each
trial ends, so an interrupted run keeps the trials it finished.
"""

import csv
import json
import pathlib
import sys
import time

from icub_grasp_interfaces.action import ExecuteGrasp
from icub_grasp_planner.objects import preset as object_preset
import numpy as np

from icub_grasp_demos.grasping import estimate_for_offset, Grasper, GraspSettings, \
    scene_object
from icub_grasp_demos.node_client import NodeClient, run
from icub_grasp_demos.poses import yaw_pose
from icub_grasp_demos.progress import JobProgress
from icub_grasp_demos.protocol import experiment_a_trials, hold_fields, mean_point_distance, \
    OFFSET_LEVELS
from icub_grasp_demos.report import CsvLog, job_parser, summarise_trials, table_ii_markdown, \
    write_json

RUN_FILE = 'experiment_a_run.json'    # the settings that a resumed run must share
TABLE_POINT = (0.0, 0.0)      # m, world (x, y) of the objects' estimated position
STRATEGIES = {'planned': ExecuteGrasp.Goal.PLANNED, 'baseline': ExecuteGrasp.Goal.BASELINE}


def parse_args(argv):
    """Command-line options."""
    parser = job_parser('experiment_a', __doc__, objects=True)
    parser.add_argument('--levels', nargs='+', default=list(OFFSET_LEVELS),
                        choices=list(OFFSET_LEVELS), help='offset levels (default: all)')
    parser.add_argument('--trials', type=int, default=4, help='trials per offset level')
    parser.add_argument('--strategies', nargs='+', default=['planned'], choices=list(STRATEGIES),
                        help="grasp strategies (default: planned; Table II is the first's)")
    parser.add_argument('--hold', type=float, default=10.0, help='hold time, s of sim time')
    parser.add_argument('--hardness', type=float, default=0.0,
                        help="object hardness k_h of eq. (22), rad/s; 0 = the controller's")
    parser.add_argument('--seed', type=int, default=1,
                        help="the first trial's noise seed; trial n (from 0) has seed + n")
    parser.add_argument('--ready-timeout', type=float, default=60.0, help='wall s')
    parser.add_argument('--resume', type=pathlib.Path, metavar='FOLDER',
                        help='reuse the trials an earlier, interrupted run judged (its '
                        f'trials.csv and {RUN_FILE}); it must have the same hold and hardness')
    add_engine_options(parser)
    return parser.parse_args(argv)


def add_engine_options(parser) -> None:
    """--engine, --workers and --cluster (experiment_a and experiment_b)."""
    parser.add_argument('--engine', choices=('graph', 'batch'), default='graph',
                        help='graph: through the running node graph (default); batch: the '
                        "nodes' cores in this process and its workers (icub_grasp_demos.batch)")
    parser.add_argument('--workers', type=int, default=None,
                        help='batch: local worker processes (default: every core)')
    parser.add_argument('--cluster', metavar='ADDRESS',
                        help='batch: run the trials on a Dask cluster instead: its scheduler '
                        'address (tcp://127.0.0.1:8786) or local:N (N workers on 127.0.0.1)')


def _mm(points) -> list:
    return (np.asarray(points, dtype=float) * 1e3).round(3).tolist()


def _key(row: dict) -> tuple:
    return (row['object'], row['strategy'], row['level'], int(row['trial']))


def _floats(text: str, shape) -> list:
    return np.array([float(v) for v in text.split(';')]).reshape(shape).tolist()


def earlier_trials(args) -> dict:
    """{(object, strategy, level, trial): row} judged by the run in args.resume; ValueError."""
    if args.resume is None:
        return {}
    folder = args.resume
    if folder.resolve() == args.results.resolve():
        raise ValueError('it is the results folder of this run; give a new one')
    try:
        settings = json.loads((folder / RUN_FILE).read_text())
        with open(folder / 'trials.csv', newline='') as stream:
            rows = list(csv.DictReader(stream))
    except (OSError, ValueError) as error:
        raise ValueError(error) from None
    if settings != _run_settings(args):
        raise ValueError(f"its settings {settings} differ from this run's {_run_settings(args)}")
    known = {}
    for row in rows:
        if row.get('success') not in ('True', 'False') or not row.get('execute_wall_s'):
            continue                    # the row an interruption cut short
        row = dict(row, trial=int(row['trial']), seed=int(row['seed']),
                   success=row['success'] == 'True',
                   offset_mm=_floats(row['offset_mm'], (3,)),
                   measured_contacts_mm=_floats(row['measured_contacts_mm'], (-1, 3)),
                   predicted_contacts_mm=_floats(row['predicted_contacts_mm'], (-1, 3)),
                   **{k: float(row[k]) for k in (
                       'contact_distance_mm', 'paper_distance_mm', 'predicted_to_measured_mm',
                       'max_displacement_mm', 'min_rise_mm', 'hold_s', 'execute_wall_s')})
        known[_key(row)] = row
    return known


def _run_settings(args) -> dict:
    return {'hold_s': args.hold, 'hardness': args.hardness, 'seed': args.seed}


def _begin(args) -> dict | None:
    """The known trials of --resume, the results folder and its RUN_FILE; None: refused."""
    try:
        known = earlier_trials(args)
    except ValueError as error:
        print(f'[experiment_a] cannot resume {args.resume}: {error}', file=sys.stderr)
        return None
    args.results.mkdir(parents=True, exist_ok=True)
    write_json(args.results / RUN_FILE, _run_settings(args))
    return known


def run_trials(client: NodeClient, args) -> int:
    """Run every trial; 0 when all ran (whatever their outcome), 1 on a node failure.

    2 when the run to resume does not fit this one.
    """
    start = time.monotonic()
    known = _begin(args)
    if known is None:
        return 2
    client.wait_ready(args.ready_timeout)
    client.wait_for_subscribers()
    grasper = Grasper(client, GraspSettings(hold_time=args.hold, hardness=args.hardness))
    rows, plans = [], {}
    args.results.mkdir(parents=True, exist_ok=True)
    trial_log = CsvLog(args.results / 'trials.csv')      # a row as each trial ends
    trials = _numbered_trials(args)
    bar = JobProgress(sum((name, s, t.level, t.index) not in known
                          for name, items in trials.items() for s, t, _ in items),
                      'experiment_a')
    for name in args.objects:
        preset = object_preset(name)
        true_pose = _true_pose(preset)
        plan = grasper.plan(preset)
        plans[name] = plan_fields(preset, plan.result, plan.wall_time)
        for strategy, trial, seed in trials[name]:
            if (name, strategy, trial.level, trial.index) in known:
                row = known[(name, strategy, trial.level, trial.index)]
                rows.append(row)
                trial_log.append(row)
                continue
            estimated = estimate_for_offset(preset, true_pose, trial.offset)
            grasper.new_scene([scene_object(name, preset, true_pose)], seed)
            outcome = grasper.grasp(preset, name, estimated, plan, STRATEGIES[strategy])
            row = trial_row(name, preset, plan, trial, outcome, strategy, seed)
            rows.append(row)
            trial_log.append(row)
            bar.line(_row_text(row, start))
            bar.advance()
    bar.close()
    grasper.finish()
    trial_log.close()
    return write_report(args, rows, plans, start)


def _true_pose(preset):
    """Where the object stands: on the table point, its frame along the world's."""
    return yaw_pose([TABLE_POINT[0], TABLE_POINT[1], preset.height / 2.0])


def _numbered_trials(args) -> dict:
    """{object: [(strategy, Trial, seed)]}, strategy after strategy, object after object.

    Every trial has its own noise seed, args.seed + its number in the run, so that the
    repeats of an offset are independent trials and either engine runs the same ones.
    """
    numbered, count = {}, 0
    for name in args.objects:
        preset = object_preset(name)
        numbered[name] = []
        for strategy in args.strategies:
            for trial in experiment_a_trials(preset.required_piope, args.levels, args.trials):
                numbered[name].append((strategy, trial, args.seed + count))
                count += 1
    return numbered


def trial_row(name: str, preset, plan, trial, outcome, strategy: str, seed: int) -> dict:
    """One row of trials.csv: a trial's offset, judgement and contacts (mm).

    Two distances to the desired grasp points: from the points on the object where it
    stands (the true frame), and from those on the object where it was estimated to be
    (the paper's Table II, whose figures therefore hold the offset).
    """
    desired = np.asarray(preset.grasp_points)
    measured = np.array([outcome.contacts.get(f, np.full(3, np.nan))
                         for f in preset.finger_names])
    predicted = plan.sample_contacts(trial.offset)
    true_pose = _true_pose(preset)
    estimated = estimate_for_offset(preset, true_pose, trial.offset)
    in_estimate = measured + true_pose.rotation.apply(
        true_pose.position - estimated.position, inverse=True)
    distance, paper_distance = ((mean_point_distance(desired, measured),
                                 mean_point_distance(desired, in_estimate))
                                if outcome.contacts else (np.nan, np.nan))
    model_error = (mean_point_distance(predicted, measured)
                   if outcome.contacts and predicted.shape == measured.shape else np.nan)
    return {
        'object': name, 'strategy': strategy, 'level': trial.level, 'label': trial.label,
        'trial': trial.index, 'seed': seed, 'offset_mm': _mm(trial.offset),
        'success': outcome.judgement.success, 'failed': outcome.failed_text,
        'controller_message': outcome.message,
        'contact_distance_mm': distance * 1e3,
        'paper_distance_mm': paper_distance * 1e3,
        'predicted_to_measured_mm': model_error * 1e3,
        'measured_contacts_mm': _mm(measured), 'predicted_contacts_mm': _mm(predicted),
        **hold_fields(outcome.record),
        'execute_wall_s': outcome.execute_time,
    }


def plan_fields(preset, result, wall_time: float) -> dict:
    """A plan's entry of experiment_a.json."""
    return {'planning_time_s': result.planning_time, 'wall_time_s': wall_time,
            'piope_coverage': result.piope_coverage,
            'mean_grasp_point_error_mm': result.mean_grasp_point_error * 1e3,
            'required_piope_mm': _mm(preset.required_piope),
            'theta0': list(result.theta0), 'alpha': list(result.alpha),
            'beta': list(result.beta)}


def _row_text(row: dict, start: float) -> str:
    verdict = 'ok' if row['success'] else f'FAILED ({row["failed"]})'
    return (f'[experiment_a] {row["object"]} {row["label"]} #{row["trial"] + 1}: {verdict}, '
            f'contact distance {row["contact_distance_mm"]:.1f} mm, displacement '
            f'{row["max_displacement_mm"]:.1f} mm ({time.monotonic() - start:.0f} s)')


def run_batch(args) -> int:
    """Every trial on the batch engine (see icub_grasp_demos.batch); 0 when all ran."""
    from icub_grasp_demos import batch
    from icub_grasp_demos.sweep import Runner

    start = time.monotonic()
    known = _begin(args)
    if known is None:
        return 2
    parameters = batch.node_parameters()
    hand = batch.load_hand()
    planned = time.monotonic()
    results = batch.plan_presets(args.objects, GraspSettings().plan_seed, parameters)
    plan_wall = (time.monotonic() - planned) / max(1, len(args.objects))
    specs, trials, plans = [], {}, {}
    previous = None         # the open posture the node graph's controller would hold
    waypoints = parameters['grasp_controller'].controller_config(hand).baseline.waypoints
    for name, items in _numbered_trials(args).items():
        preset = object_preset(name)
        plans[name] = plan_fields(preset, results[name], plan_wall)
        for strategy, trial, seed in items:
            key = (name, strategy, trial.level, trial.index)
            trials[key] = trial
            specs.append(batch.TrialSpec(
                object=name, offset=tuple(trial.offset), strategy=STRATEGIES[strategy],
                seed=seed, hold=args.hold, hardness=args.hardness, open_posture=previous,
                key=key))
            previous = batch.open_posture_after(hand, results[name], STRATEGIES[strategy],
                                                waypoints)
    rows = {key: row for key, row in known.items() if key in trials}
    trial_log = CsvLog(args.results / 'trials.csv')      # a row as each trial ends
    for row in rows.values():
        trial_log.append(row)
    specs_to_run = [spec for spec in specs if spec.key not in rows]
    if args.resume is not None:
        print(f'[experiment_a] {len(rows)} trials reused from {args.resume}', flush=True)
    bar = JobProgress(len(specs_to_run), 'experiment_a')
    with Runner(parameters, results, args.workers, args.cluster) as runner:
        bar.line(f'[experiment_a] batch engine: {len(specs_to_run)} trials on '
                 f'{runner.description}')
        for result in runner.run(specs_to_run):
            key = result.spec.key
            name = key[0]
            row = trial_row(name, object_preset(name), batch.as_plan(name, results[name]),
                            trials[key], result.outcome, key[1], result.spec.seed)
            rows[key] = row
            trial_log.append(row)
            bar.line(_row_text(row, start))
            bar.advance()
    bar.close()
    trial_log.close()
    return write_report(args, [rows[spec.key] for spec in specs], plans, start)


def write_report(args, rows: list, plans: dict, start: float) -> int:
    """experiment_a.json and table_ii.md of the trials' rows; 0."""
    summary = summarise_trials([r for r in rows if r['strategy'] == args.strategies[0]])
    wall = time.monotonic() - start
    write_json(args.results / 'experiment_a.json',
               {'trials': rows, 'summary': summary, 'plans': plans, 'wall_time_s': wall,
                'hold_s': args.hold, 'engine': args.engine})
    table = table_ii_markdown(summary)
    (args.results / 'table_ii.md').write_text(
        f'# Experiment A (paper Table II): success, mean desired-to-actual contact '
        "distance (mm), in the paper's metric (desired points on the estimated object) "
        f'and in the true object frame\n\n{table}\nWall time {wall:.0f} s; hold '
        f'{args.hold:g} s of sim time.\n')
    successes = sum(r['success'] for r in rows)
    print(table)
    print(f'[experiment_a] {successes}/{len(rows)} trials succeeded in {wall:.0f} s')
    print(f'[experiment_a] report: {args.results / "table_ii.md"}')
    return 0


def main(argv=None):
    """Console script."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    if args.engine == 'batch':
        sys.exit(run_batch(args))
    sys.exit(run(lambda client: run_trials(client, args), 'experiment_a'))

"""experiment_b: paper Fig. 9, the actual PIOPE of the planned strategy and of the baseline.

Per object and strategy: grasp with the object at offsets of an XY grid around
its estimated position (a flood fill from the zero offset, or --full-grid),
judge each by the three criteria, and map the grasped offsets. Writes
experiment_b.json, piope_grid.csv and fig9_<object>.png into --results;
piope_grid.csv grows by a row as each offset is judged, beside experiment_b_run.json
(the run's settings and plans), so that --resume can take up an interrupted run: the
offsets it judged are reused, not grasped again.
With --combine it runs nothing: it writes experiment_b.json and the figures of
earlier runs' results together (one run per strategy, say) into --results.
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
from icub_grasp_demos.experiment_a import add_engine_options
from icub_grasp_demos.progress import JobProgress
from icub_grasp_demos.protocol import border_region, grasp_region, grasp_region_waves, \
    grasped_at_edge, grid_cell, region_area
from icub_grasp_demos.report import CsvLog, job_parser, plot_piope, write_json

TABLE_POINT = (0.0, 0.0)      # m, world (x, y) of the objects' estimated position
STRATEGIES = {'planned': ExecuteGrasp.Goal.PLANNED, 'baseline': ExecuteGrasp.Goal.BASELINE}
GRID_FILE = 'piope_grid.csv'
RUN_FILE = 'experiment_b_run.json'    # the settings and plans that a resumed run must share


def parse_args(argv):
    """Command-line options."""
    parser = job_parser('experiment_b', __doc__, objects=True)
    parser.add_argument('--strategies', nargs='+', default=list(STRATEGIES),
                        choices=list(STRATEGIES))
    parser.add_argument('--step', type=float, default=0.001, help='grid spacing, m')
    parser.add_argument('--extent', type=float, default=6.0,
                        help='grid half-widths as a multiple of the required PIOPE (the '
                        "planned cube's region reaches 4.5 times its PIOPE along x, the "
                        "octagon's 4 times); a region that reaches the edge is reported")
    parser.add_argument('--full-grid', action='store_true',
                        help='test every grid point, not only the connected region')
    parser.add_argument('--search', choices=('flood', 'border'), default='flood',
                        help='flood: the flood fill (the exact reference); border: a ray '
                        "bisected to the region's border, then the border traced (fewer "
                        'grasps; the same area for a region without holes)')
    parser.add_argument('--hold', type=float, default=2.0, help='hold time, s of sim time')
    parser.add_argument('--hardness', type=float, default=0.0,
                        help="object hardness k_h of eq. (22), rad/s; 0 = the controller's")
    parser.add_argument('--ready-timeout', type=float, default=60.0, help='wall s')
    earlier = parser.add_mutually_exclusive_group()
    earlier.add_argument('--resume', type=pathlib.Path, metavar='FOLDER',
                         help='reuse the offsets an earlier, interrupted run judged (its '
                         f'{GRID_FILE} and {RUN_FILE}); it must have the same step, hold '
                         'and hardness, and its plans must be the ones made now')
    earlier.add_argument('--combine', nargs='+', type=pathlib.Path, metavar='FOLDER',
                         help='run nothing: report the results of earlier runs (their '
                         'experiment_b.json, e.g. one run per strategy) together')
    add_engine_options(parser)
    return parser.parse_args(argv)


def grid_row(name: str, strategy: str, x_mm: float, y_mm: float, success: bool,
             failed: str) -> dict:
    """One row of GRID_FILE: an offset (mm) of one object and strategy, and its judgement."""
    return {'object': name, 'strategy': strategy, 'offset_x_mm': x_mm, 'offset_y_mm': y_mm,
            'success': success, 'failed': failed}


def map_region(grasper: Grasper, preset, true_pose, plan, strategy: str, args, extent,
               grid_log: CsvLog, known: dict, start: float) -> dict:
    """The actual PIOPE {(i, j): grasped} of one strategy within +-extent (2,) m.

    Logs a row per offset; an offset in known ({(i, j): row} of an earlier run) is
    logged and answered from its row, without a grasp. The region grows until its edge
    fails, so the count of offsets is not known beforehand: the bar has no ETA.
    """
    progress = JobProgress(None, f'experiment_b {preset.name} {strategy}', unit='offset')

    def is_grasped(offset_xy) -> bool:
        cell = grid_cell(offset_xy[0], offset_xy[1], args.step)
        progress.advance()
        if cell in known:
            grid_log.append(known[cell])
            return known[cell]['success']
        offset = np.array([offset_xy[0], offset_xy[1], 0.0])
        estimated = estimate_for_offset(preset, true_pose, offset)
        grasper.new_scene([scene_object(preset.name, preset, true_pose)])
        outcome = grasper.grasp(preset, preset.name, estimated, plan, STRATEGIES[strategy],
                                measure=False)
        grid_log.append(grid_row(preset.name, strategy, offset[0] * 1e3, offset[1] * 1e3,
                                 outcome.judgement.success, outcome.failed_text))
        progress.line(_cell_text(preset, strategy, offset, outcome, start))
        return outcome.judgement.success

    try:
        if args.search == 'border' and not args.full_grid:
            return border_region(lambda offsets: [is_grasped(o) for o in offsets], args.step,
                                 extent).region
        return grasp_region(is_grasped, args.step, extent, args.full_grid)
    finally:
        progress.close()


def _cell_text(preset, strategy: str, offset, outcome, start: float) -> str:
    """The log line of one grasped (or not) offset (m) of the map."""
    return (f'[experiment_b] {preset.name} {strategy} offset ({offset[0] * 1e3:+.1f}, '
            f'{offset[1] * 1e3:+.1f}) mm: '
            f'{"ok" if outcome.judgement.success else outcome.failed_text} '
            f'({time.monotonic() - start:.0f} s)')


class BatchMapper:
    """map_region on the batch engine: the flood fill's waves fanned out over a Runner."""

    def __init__(self, runner, plans: dict, hand, waypoints):
        self.runner = runner
        self.plans = plans
        self.hand = hand
        self.waypoints = waypoints
        self.previous = None            # the open posture the graph's controller would hold

    def map_region(self, preset, strategy: str, args, extent, grid_log: CsvLog, known: dict,
                   start: float) -> dict:
        """As map_region, one wave of untested offsets at a time."""
        from icub_grasp_demos import batch

        code = STRATEGIES[strategy]
        steady = batch.open_posture_after(self.hand, self.plans[preset.name], code,
                                          self.waypoints)
        bar = JobProgress(None, f'experiment_b {preset.name} {strategy}', unit='offset')

        def are_grasped(offsets) -> list:
            answers, specs = {}, []
            for offset_xy in offsets:
                cell = grid_cell(offset_xy[0], offset_xy[1], args.step)
                if cell in known:
                    grid_log.append(known[cell])
                    answers[cell] = known[cell]['success']
                    continue
                specs.append(batch.TrialSpec(
                    object=preset.name, offset=(offset_xy[0], offset_xy[1], 0.0),
                    strategy=code, hold=args.hold, hardness=args.hardness, measure=False,
                    open_posture=self.previous, key=cell))
                self.previous = steady
            for result in self.runner.run(specs):
                x, y = result.spec.offset[:2]
                outcome = result.outcome
                grid_log.append(grid_row(preset.name, strategy, x * 1e3, y * 1e3,
                                         outcome.judgement.success, outcome.failed_text))
                answers[result.spec.key] = outcome.judgement.success
                bar.advance()
                bar.line(_cell_text(preset, strategy, (x, y), outcome, start))
            return [answers[grid_cell(o[0], o[1], args.step)] for o in offsets]

        try:
            if args.search == 'border' and not args.full_grid:
                return border_region(are_grasped, args.step, extent).region
            return grasp_region_waves(are_grasped, args.step, extent, args.full_grid)
        finally:
            bar.close()


def run_settings(args) -> dict:
    """The settings an interrupted run and its resumption must share."""
    return {'step_mm': args.step * 1e3, 'hold_s': args.hold, 'hardness': args.hardness}


def plan_parameters(plan) -> dict:
    """A plan's template parameters (lists, rad and m), as kept in RUN_FILE."""
    return {k: [float(v) for v in getattr(plan.result, k)] for k in ('theta0', 'alpha', 'beta')}


def earlier_run(folder: pathlib.Path, settings: dict) -> tuple[dict, dict]:
    """The plans and the judged offsets of an earlier run in folder.

    Returns {object: plan parameters} and {(object, strategy): {(i, j): row}};
    ValueError when the run cannot be resumed with settings.
    """
    try:
        run = json.loads((folder / RUN_FILE).read_text())
        earlier = {k: run[k] for k in settings}
        with open(folder / GRID_FILE, newline='') as stream:
            rows = list(csv.DictReader(stream))
    except (OSError, ValueError, KeyError, TypeError) as error:
        reason = f'no {error} in {RUN_FILE}' if isinstance(error, KeyError) else error
        raise ValueError(reason) from None
    if earlier != settings:
        raise ValueError(f"its settings {earlier} differ from this run's {settings}")
    known = {}
    for row in rows:
        if row.get('success') not in ('True', 'False'):
            continue                    # the row an interruption cut short
        x_mm, y_mm = float(row['offset_x_mm']), float(row['offset_y_mm'])
        known.setdefault((row['object'], row['strategy']), {})[
            grid_cell(x_mm, y_mm, settings['step_mm'])] = grid_row(
                row['object'], row['strategy'], x_mm, y_mm, row['success'] == 'True',
                row['failed'] or '')
    return run.get('plans', {}), known


def object_report(folder: pathlib.Path, name: str, required_piope, step: float,
                  grasped: dict, tested: dict, at_edge: dict) -> dict:
    """One object's entry of experiment_b.json, and its Fig. 9 in folder.

    grasped: {strategy: [(i, j) grid cells grasped]}; tested: {strategy: cells tested};
    at_edge: {strategy: whether the region reached the grid's edge}.
    """
    regions = {s: dict.fromkeys(map(tuple, cells), True) for s, cells in grasped.items()}
    areas = {s: region_area(r, step) * 1e6 for s, r in regions.items()}
    ratio = (areas['planned'] / areas['baseline']
             if areas.get('baseline') and 'planned' in areas else None)
    figure = plot_piope(folder / f'fig9_{name}.png', regions, step, required_piope,
                        f'actual PIOPE, {name}')
    ratio_text = 'n/a' if ratio is None else f'{ratio:.2f}'
    print(f'[experiment_b] {name}: areas ' + ', '.join(
        f'{s} {a:.0f} mm^2' for s, a in areas.items()) + f', ratio {ratio_text}', flush=True)
    return {
        'required_piope_mm': (np.asarray(required_piope) * 1e3).tolist(),
        'required_area_mm2': float(4 * required_piope[0] * required_piope[1] * 1e6),
        'areas_mm2': areas, 'planned_to_baseline_ratio': ratio, 'tested': tested,
        'reached_grid_edge': at_edge,
        'grasped_offsets_mm': {s: [[i * step * 1e3, j * step * 1e3] for i, j in cells]
                               for s, cells in grasped.items()},
        'figure': figure.name}


def combine(args) -> int:
    """Report the experiment_b.json of earlier runs together; 2 on unusable input."""
    merged, sources = {}, []
    first = None                        # (step mm, hold s) of the first run
    for folder in args.combine:
        path = folder / 'experiment_b.json'
        try:
            data = json.loads(path.read_text())
            settings = (data['step_mm'], data['hold_s'])
            if first not in (None, settings):
                raise ValueError(f'step {settings[0]} mm and hold {settings[1]} s differ from '
                                 f'the first run ({first[0]} mm, {first[1]} s)')
            first = settings
            for name, entry in data['objects'].items():
                target = merged.setdefault(name, {
                    'required_piope_mm': entry['required_piope_mm'], 'grasped': {},
                    'tested': {}, 'at_edge': {}})
                for strategy, offsets in entry['grasped_offsets_mm'].items():
                    if strategy in target['grasped']:
                        raise ValueError(f'{name} {strategy} is in more than one run')
                    target['grasped'][strategy] = [
                        grid_cell(x, y, settings[0]) for x, y in offsets]
                    target['tested'][strategy] = entry['tested'][strategy]
                    target['at_edge'][strategy] = entry.get('reached_grid_edge', {}).get(
                        strategy)
        except (OSError, ValueError, KeyError, TypeError) as error:
            reason = f'no {error} in it' if isinstance(error, KeyError) else error
            print(f'[experiment_b] cannot combine {path}: {reason}', file=sys.stderr)
            return 2
        sources.append(str(path))
    step_mm, hold = first
    args.results.mkdir(parents=True, exist_ok=True)
    results = {name: object_report(args.results, name,
                                   np.asarray(m['required_piope_mm']) * 1e-3, step_mm * 1e-3,
                                   m['grasped'], m['tested'], m['at_edge'])
               for name, m in merged.items()}
    write_json(args.results / 'experiment_b.json',
               {'objects': results, 'step_mm': step_mm, 'hold_s': hold,
                'combined_from': sources})
    print(f'[experiment_b] report: {args.results / "experiment_b.json"}')
    return 0


def run_grid(client: NodeClient | None, args) -> int:
    """Map the actual PIOPE of every object and strategy.

    Returns 0, or 1 on a node failure, or 2 when the run to resume does not fit this one.
    client None: on the batch engine (args.engine 'batch').
    """
    start = time.monotonic()
    settings = run_settings(args)
    earlier_plans, known = {}, {}
    if args.resume is not None:
        try:
            if args.resume.resolve() == args.results.resolve():
                raise ValueError('it is the results folder of this run; give a new one')
            earlier_plans, known = earlier_run(args.resume, settings)
        except ValueError as error:
            print(f'[experiment_b] cannot resume {args.resume}: {error}', file=sys.stderr)
            return 2
    if client is None:
        return _run_grid_batch(args, start, settings, earlier_plans, known)
    client.wait_ready(args.ready_timeout)
    client.wait_for_subscribers()
    grasper = Grasper(client, GraspSettings(hold_time=args.hold, hardness=args.hardness))
    return _map_all(args, start, settings, earlier_plans, known, grasper.plan,
                    lambda *a: map_region(grasper, *a), grasper.finish)


def _run_grid_batch(args, start, settings, earlier_plans, known) -> int:
    from icub_grasp_demos import batch
    from icub_grasp_demos.sweep import Runner

    parameters = batch.node_parameters()
    hand = batch.load_hand()
    results = batch.plan_presets(args.objects, GraspSettings().plan_seed, parameters)
    waypoints = parameters['grasp_controller'].controller_config(hand).baseline.waypoints
    with Runner(parameters, results, args.workers, args.cluster) as runner:
        print(f'[experiment_b] batch engine on {runner.description}', flush=True)
        mapper = BatchMapper(runner, results, hand, waypoints)
        return _map_all(
            args, start, settings, earlier_plans, known,
            lambda preset: batch.as_plan(preset.name, results[preset.name]),
            lambda preset, true_pose, plan, *rest: mapper.map_region(preset, *rest),
            lambda: None)


def _map_all(args, start, settings, earlier_plans, known, plan_of, map_one, finish) -> int:
    """Every object's and strategy's map, the files and the report (both engines)."""
    args.results.mkdir(parents=True, exist_ok=True)
    run = {**settings, 'plans': {}}
    grid_log = CsvLog(args.results / GRID_FILE)
    results, reused = {}, 0
    for name in args.objects:
        preset = object_preset(name)
        true_pose = yaw_pose([TABLE_POINT[0], TABLE_POINT[1], preset.height / 2.0])
        plan = plan_of(preset)
        run['plans'][name] = plan_parameters(plan)
        write_json(args.results / RUN_FILE, run)
        if name in earlier_plans and earlier_plans[name] != run['plans'][name]:
            print(f'[experiment_b] cannot resume {args.resume}: its {name} plan differs from '
                  'the one made now (other planner settings?)', file=sys.stderr)
            finish()
            grid_log.close()
            return 2
        extent = np.asarray(preset.required_piope[:2]) * args.extent
        regions = {}
        for strategy in args.strategies:
            cells = known.get((name, strategy), {})
            regions[strategy] = map_one(preset, true_pose, plan, strategy, args, extent,
                                        grid_log, cells, start)
            reused += len(cells.keys() & regions[strategy].keys())
        at_edge = {s: grasped_at_edge(r, args.step, extent) for s, r in regions.items()}
        for strategy in (s for s, edge in at_edge.items() if edge):
            print(f'[experiment_b] warning: the {strategy} region of {name} reaches the '
                  f'grid edge (+-{extent[0] * 1e3:.1f}, +-{extent[1] * 1e3:.1f} mm): its '
                  'area is a lower bound; raise --extent', flush=True)
        results[name] = object_report(
            args.results, name, preset.required_piope, args.step,
            {s: [k for k, ok in r.items() if ok] for s, r in regions.items()},
            {s: len(r) for s, r in regions.items()}, at_edge)
    finish()
    grid_log.close()
    wall = time.monotonic() - start
    if args.resume is not None:
        print(f'[experiment_b] {reused} offsets reused from {args.resume}')
    write_json(args.results / 'experiment_b.json',
               {'objects': results, 'step_mm': args.step * 1e3, 'hold_s': args.hold,
                'full_grid': args.full_grid, 'wall_time_s': wall, 'engine': args.engine,
                'resumed_from': None if args.resume is None else str(args.resume),
                'reused_offsets': reused})
    print(f'[experiment_b] done in {wall:.0f} s')
    print(f'[experiment_b] report: {args.results / "experiment_b.json"}')
    return 0


def main(argv=None):
    """Console script."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    if args.combine:
        sys.exit(combine(args))
    if args.engine == 'batch':
        sys.exit(run_grid(None, args))

    sys.exit(run(lambda client: run_grid(client, args), 'experiment_b'))

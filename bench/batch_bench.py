"""Throughput of the batch engine: trials per minute on 1 and 2 local workers and on Dask.

Runs the same Experiment A trials (the cube's, PLANNED, --hold s of sim time each)
three ways: one worker in this process, a local pool of two worker processes, and a
Dask LocalCluster of two single-threaded worker processes on 127.0.0.1 (the cluster
code path of `--cluster`). The plan is made once, before the timing. Last line:
JSON with trials, hold_s and, per runner, wall_s and trials_per_minute, and the
ratios to one worker.

    scripts/run python bench/batch_bench.py [--trials 8] [--hold 10]
"""

import argparse
import json
import time

from icub_grasp_demos import batch
from icub_grasp_demos.protocol import experiment_a_trials
from icub_grasp_demos.sweep import Runner
from icub_grasp_planner.objects import preset as object_preset


def main() -> None:
    """Time the three runners on the same trials."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trials', type=int, default=8, help='trials per runner')
    parser.add_argument('--hold', type=float, default=10.0, help='hold, s of sim time')
    args = parser.parse_args()
    parameters = batch.node_parameters()
    plans = batch.plan_presets(['cube'], 1, parameters)
    preset = object_preset('cube')
    trials = experiment_a_trials(preset.required_piope)
    specs = [batch.TrialSpec('cube', tuple(trials[i % len(trials)].offset), hold=args.hold,
                             key=(i,)) for i in range(args.trials)]
    figures, outcomes = {}, {}
    for name, options in (('1 worker', {'workers': 1}), ('2 workers', {'workers': 2}),
                          ('dask local:2', {'cluster': 'local:2'})):
        with Runner(parameters, plans, **options) as runner:
            start = time.monotonic()
            results = sorted(runner.run(specs), key=lambda r: r.spec.key)
            wall = time.monotonic() - start
        outcomes[name] = [(r.success, r.outcome.failed_text) for r in results]
        figures[name] = {'wall_s': round(wall, 2),
                         'trials_per_minute': round(60.0 * len(specs) / wall, 1),
                         'successes': sum(r.success for r in results)}
        print(f'{name}: {len(specs)} trials in {wall:.1f} s '
              f'({figures[name]["trials_per_minute"]} trials/min)', flush=True)
    one = figures['1 worker']['trials_per_minute']
    for entry in figures.values():
        entry['ratio_to_1_worker'] = round(entry['trials_per_minute'] / one, 2)
    print(json.dumps({'trials': len(specs), 'hold_s': args.hold, 'runners': figures,
                      'same_outcomes': len({tuple(o) for o in outcomes.values()}) == 1}))


if __name__ == '__main__':
    main()

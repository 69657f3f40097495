"""The batch engine (icub_grasp_demos.batch) against the node graph, on a pool and on Dask.

The same reduced Experiment A (cube and octagon, two offsets, both strategies) runs
through the real node graph (scripts/experiment_a.sh) and through `experiment_a
--engine batch`; the outcomes must agree trial by trial: success, the failed
criteria, and every measured contact point within the node graph's own spread (see
CONTACT_TOLERANCE_MM and docs/batch.md: 0.1 mm is not reachable against a graph whose
trial timing depends on wall time). Then the same trials on
one worker, on a local pool of two and on a two-worker Dask LocalCluster on
127.0.0.1 give identical results (a trial is deterministic wherever it runs).
"""

import json
import math
import os
import pathlib
import subprocess

from icub_grasp_demos import batch
from icub_grasp_demos.sweep import Runner
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
# Offsets whose judgement does not depend on the instant it is made: at 0 % and 50 % X the
# octagon's baseline grasp has a finger whose contact flickers near the hold's end, and
# the node graph judges it some periods after the hold (docs/batch.md).
ARGS = ('--objects', 'cube', 'octagon', '--levels', '50Y', '100X', '--trials', '1',
        '--hold', '1.0', '--strategies', 'planned', 'baseline')
# mm: two runs of the node graph itself differ by up to 0.06 mm (planned) and 0.56 mm
# (baseline) in a contact point; a contact detected a period apart moves it by up to 1 mm.
CONTACT_TOLERANCE_MM = {'planned': 0.3, 'baseline': 1.0}
JOB_TIMEOUT_S = 300


def _rows(folder: pathlib.Path) -> dict:
    data = json.loads((folder / 'experiment_a.json').read_text())
    return {(t['object'], t['strategy'], t['level'], t['trial']): t for t in data['trials']}


@pytest.mark.timeout(2 * JOB_TIMEOUT_S + 30)
def test_the_batch_engine_judges_as_the_node_graph(tmp_path):
    graph, engine = tmp_path / 'graph', tmp_path / 'batch'
    process = subprocess.run(['bash', str(ROOT / 'scripts' / 'experiment_a.sh'), *ARGS],
                             env=dict(os.environ, RESULTS_DIR=str(graph)),
                             capture_output=True, text=True, timeout=JOB_TIMEOUT_S)
    assert process.returncode == 0, process.stderr[-3000:]
    executable = ROOT / 'ros2_ws' / 'install' / 'icub_grasp_demos' / 'lib' / \
        'icub_grasp_demos' / 'experiment_a'
    process = subprocess.run([str(executable), '--results', str(engine), '--engine', 'batch',
                              '--workers', '1', *ARGS],
                             capture_output=True, text=True, timeout=JOB_TIMEOUT_S)
    assert process.returncode == 0, process.stderr[-3000:]
    assert 'batch engine: 8 trials on 1 local worker' in process.stdout
    by_graph, by_engine = _rows(graph), _rows(engine)
    assert by_graph.keys() == by_engine.keys() and len(by_graph) == 8
    differences = []
    for key, row in by_graph.items():
        other = by_engine[key]
        for field in ('success', 'failed'):
            if row[field] != other[field]:
                differences.append(f'{key} {field}: graph {row[field]!r}, batch {other[field]!r}')
        for finger, (a, b) in enumerate(zip(row['measured_contacts_mm'],
                                            other['measured_contacts_mm'])):
            gap = max(abs(u - v) if not (math.isnan(u) or math.isnan(v))
                      else (0.0 if math.isnan(u) and math.isnan(v) else math.inf)
                      for u, v in zip(a, b))
            if gap > CONTACT_TOLERANCE_MM[key[1]]:
                differences.append(f'{key} finger {finger}: contact {a} (graph) vs {b} '
                                   f'(batch) mm, {gap:.3f} mm apart')
    assert not differences, '\n'.join(differences)
    assert any(row['success'] for row in by_engine.values())


@pytest.fixture(scope='module')
def cube_plan():
    parameters = batch.node_parameters()
    return parameters, batch.plan_presets(['cube'], 1, parameters)


def test_a_trial_gives_one_result_in_process_on_a_pool_and_on_dask(cube_plan):
    parameters, plans = cube_plan
    specs = [batch.TrialSpec('cube', (0.006, 0.0, 0.0), strategy=batch.PLANNED, hold=0.5,
                             key=(0,)),
             batch.TrialSpec('cube', (0.0, -0.004, 0.0), strategy=batch.BASELINE, hold=0.5,
                             key=(1,))]

    def outcomes(**options):
        with Runner(parameters, plans, **options) as runner:
            results = sorted(runner.run(specs), key=lambda r: r.spec.key)
        return [(r.success, r.outcome.failed_text, r.outcome.message, r.sim_time,
                 r.outcome.record, {f: tuple(p) for f, p in r.outcome.contacts.items()})
                for r in results]

    alone = outcomes(workers=1)
    assert alone[0][0], alone[0]
    assert outcomes(workers=2) == alone
    assert outcomes(cluster='local:2') == alone


def test_a_batch_run_resumes_without_redoing_judged_trials(tmp_path):
    executable = ROOT / 'ros2_ws' / 'install' / 'icub_grasp_demos' / 'lib' / \
        'icub_grasp_demos' / 'experiment_a'
    common = ('--engine', 'batch', '--workers', '1', '--objects', 'cube', '--trials', '1',
              '--hold', '0.5')
    first = subprocess.run([str(executable), '--results', str(tmp_path / 'first'), *common,
                            '--levels', '0XY', '50X'],
                           capture_output=True, text=True, timeout=JOB_TIMEOUT_S)
    assert first.returncode == 0, first.stderr[-3000:]
    second = subprocess.run([str(executable), '--results', str(tmp_path / 'second'), *common,
                             '--levels', '0XY', '50X', '100X', '--resume',
                             str(tmp_path / 'first')],
                            capture_output=True, text=True, timeout=JOB_TIMEOUT_S)
    assert second.returncode == 0, second.stderr[-3000:]
    assert '2 trials reused' in second.stdout
    assert 'batch engine: 1 trials on 1 local worker' in second.stdout
    before, after = _rows(tmp_path / 'first'), _rows(tmp_path / 'second')
    assert len(after) == 3
    for key, row in before.items():
        assert after[key]['success'] == row['success']
        np.testing.assert_allclose(after[key]['measured_contacts_mm'],
                                   row['measured_contacts_mm'], atol=1e-3)
    refused = subprocess.run([str(executable), '--results', str(tmp_path / 'third'), *common,
                              '--hold', '1.0', '--resume', str(tmp_path / 'first')],
                             capture_output=True, text=True, timeout=JOB_TIMEOUT_S)
    assert refused.returncode == 2 and 'cannot resume' in refused.stderr

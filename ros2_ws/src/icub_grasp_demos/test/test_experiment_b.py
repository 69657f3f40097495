import csv
import json
import time
import types

from icub_grasp_demos import experiment_b
from icub_grasp_demos.experiment_b import combine, earlier_run, map_region, parse_args
from icub_grasp_demos.report import CsvLog
import numpy as np
import pytest


def _run(folder, strategy, cells, step_mm=1.0, at_edge=False):
    folder.mkdir()
    entry = {'required_piope_mm': [6.0, 4.0, 0.0], 'areas_mm2': {strategy: len(cells)},
             'tested': {strategy: len(cells) + 4}, 'reached_grid_edge': {strategy: at_edge},
             'grasped_offsets_mm': {strategy: [[x * step_mm, y * step_mm] for x, y in cells]}}
    (folder / 'experiment_b.json').write_text(json.dumps(
        {'objects': {'cube': entry}, 'step_mm': step_mm, 'hold_s': 2.0}))
    return folder


def test_runs_of_one_strategy_each_are_reported_together(tmp_path):
    planned = _run(tmp_path / 'p', 'planned', [(i, j) for i in range(-2, 3) for j in (-1, 0, 1)])
    baseline = _run(tmp_path / 'b', 'baseline', [(0, 0), (1, 0), (0, 1)], at_edge=True)
    out = tmp_path / 'both'
    assert combine(parse_args(['--results', str(out), '--combine', str(planned),
                               str(baseline)])) == 0
    report = json.loads((out / 'experiment_b.json').read_text())
    cube = report['objects']['cube']
    assert cube['areas_mm2'] == pytest.approx({'planned': 15.0, 'baseline': 3.0})
    assert cube['planned_to_baseline_ratio'] == pytest.approx(5.0)
    assert cube['tested'] == {'planned': 19, 'baseline': 7}
    assert cube['reached_grid_edge'] == {'planned': False, 'baseline': True}
    assert cube['required_area_mm2'] == pytest.approx(96.0)
    assert sorted(map(tuple, cube['grasped_offsets_mm']['baseline'])) == \
        [(0.0, 0.0), (0.0, 1.0), (1.0, 0.0)]
    assert report['combined_from'] == [str(planned / 'experiment_b.json'),
                                       str(baseline / 'experiment_b.json')]
    assert (out / 'fig9_cube.png').read_bytes()[:4] == b'\x89PNG'


@pytest.mark.parametrize('second, reason', [
    (dict(strategy='planned'), 'cube planned is in more than one run'),
    (dict(strategy='baseline', step_mm=2.0), 'differ from the first run'),
])
def test_runs_that_do_not_fit_together_are_refused(tmp_path, capsys, second, reason):
    first = _run(tmp_path / 'a', 'planned', [(0, 0)])
    other = _run(tmp_path / 'b', cells=[(0, 0)], **second)
    assert combine(parse_args(['--results', str(tmp_path / 'out'), '--combine', str(first),
                               str(other)])) == 2
    assert reason in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()


def test_a_missing_run_is_refused(tmp_path, capsys):
    assert combine(parse_args(['--results', str(tmp_path / 'out'), '--combine',
                               str(tmp_path / 'none')])) == 2
    assert 'cannot combine' in capsys.readouterr().err


def test_a_file_that_is_no_experiment_b_report_is_refused(tmp_path, capsys):
    (tmp_path / 'run').mkdir()
    (tmp_path / 'run' / 'experiment_b.json').write_text('{"objects": {}}')
    assert combine(parse_args(['--results', str(tmp_path / 'out'), '--combine',
                               str(tmp_path / 'run')])) == 2
    assert "no 'step_mm' in it" in capsys.readouterr().err


class _Outcome:
    def __init__(self, success):
        self.judgement = types.SimpleNamespace(success=success)
        self.failed_text = '' if success else 'three contacts'
        self.message = ''


def _map(tmp_path, monkeypatch, known, file='grid.csv'):
    """Map a 1 mm grid of +-3 x +-1 mm with a fake grasper that grasps where |x| <= 2 mm
    and y = 0: the region, the cells grasped at and the rows logged.
    """
    args = parse_args(['--results', str(tmp_path), '--step', '0.001'])
    grasped_cells = []
    # the fake grasper is given the offset itself as the estimated pose
    monkeypatch.setattr(experiment_b, 'estimate_for_offset', lambda preset, pose, offset: offset)
    monkeypatch.setattr(experiment_b, 'scene_object', lambda *a: None)

    class Grasper:
        def new_scene(self, objects):
            pass

        def grasp(self, preset, name, offset, plan, strategy, measure):
            cell = (round(offset[0] * 1e3), round(offset[1] * 1e3))
            grasped_cells.append(cell)
            return _Outcome(abs(cell[0]) <= 2 and cell[1] == 0)

    with CsvLog(tmp_path / file) as log:
        region = map_region(Grasper(), types.SimpleNamespace(name='cube'), None, None,
                            'planned', args, np.array([0.003, 0.001]), log, known,
                            time.monotonic())
    with open(tmp_path / file, newline='') as stream:
        return region, grasped_cells, list(csv.DictReader(stream))


def _interrupted_run(folder, rows, settings=None):
    folder.mkdir()
    (folder / 'experiment_b_run.json').write_text(json.dumps(
        settings or {'step_mm': 1.0, 'hold_s': 2.0, 'hardness': 0.0,
                     'plans': {'cube': {'alpha': [0.06, 0.06, 0.06]}}}))
    with open(folder / 'piope_grid.csv', 'w', newline='') as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return folder


def test_a_resumed_run_grasps_only_the_offsets_the_interrupted_run_left(tmp_path,
                                                                          monkeypatch):
    region, grasped, rows = _map(tmp_path, monkeypatch, {}, 'first.csv')
    assert region == {(i, j): abs(i) <= 2 and j == 0 for i, j in grasped}
    assert len(rows) == len(grasped) == 17      # 5 grasped, their 12 failed neighbours
    # the run was interrupted after 4 offsets; the last row was cut short
    earlier = _interrupted_run(tmp_path / 'earlier', rows[:4] + [
        dict(rows[4], success='Tr', failed=None)])
    plans, known = earlier_run(earlier, {'step_mm': 1.0, 'hold_s': 2.0, 'hardness': 0.0})
    assert plans == {'cube': {'alpha': [0.06, 0.06, 0.06]}}
    assert len(known[('cube', 'planned')]) == 4
    resumed, grasped_again, resumed_rows = _map(tmp_path, monkeypatch,
                                                 known[('cube', 'planned')])
    assert resumed == region
    assert grasped_again == grasped[4:]
    assert resumed_rows == rows                 # the same file as one uninterrupted run


@pytest.mark.parametrize('change, reason', [
    ({'hold_s': 10.0}, 'differ from this run'),
    ({'step_mm': None}, "no 'step_mm'"),
])
def test_a_run_of_other_settings_is_not_resumed(tmp_path, change, reason):
    settings = {'step_mm': 1.0, 'hold_s': 2.0, 'hardness': 0.0, **change}
    settings = {k: v for k, v in settings.items() if v is not None}
    row = {'object': 'cube', 'strategy': 'planned', 'offset_x_mm': 0.0, 'offset_y_mm': 0.0,
           'success': True, 'failed': ''}
    folder = _interrupted_run(tmp_path / 'earlier', [row], settings)
    with pytest.raises(ValueError, match=reason):
        earlier_run(folder, {'step_mm': 1.0, 'hold_s': 2.0, 'hardness': 0.0})


def test_a_folder_without_a_run_is_not_resumed(tmp_path):
    with pytest.raises(ValueError, match='No such file'):
        earlier_run(tmp_path, {'step_mm': 1.0, 'hold_s': 2.0, 'hardness': 0.0})


def test_resume_and_combine_exclude_each_other(capsys):
    with pytest.raises(SystemExit):
        parse_args(['--results', 'r', '--resume', 'a', '--combine', 'b'])
    assert 'not allowed with argument' in capsys.readouterr().err

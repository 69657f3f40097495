import json

from icub_grasp_demos.experiment_b import combine, parse_args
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

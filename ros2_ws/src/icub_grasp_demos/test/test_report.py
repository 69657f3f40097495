import csv
import json

import numpy as np

from icub_grasp_demos.report import (CsvLog, hanoi_markdown, plot_piope, summarise_trials,
                                     table_ii_markdown, write_json)


def _row(obj, level, success, distance):
    return {'object': obj, 'level': level, 'success': success, 'contact_distance_mm': distance,
            'paper_distance_mm': distance + 3.0, 'offset_mm': np.array([1.0, 2.0, 0.0])}


ROWS = [_row('cube', '0XY', True, 1.0), _row('cube', '0XY', True, 2.0),
        dict(_row('cube', '110Y', False, 9.0), offset_mm=[[np.nan, 1.0], [2.5, 3.0]]),
        _row('cube', '110Y', False, 9.0), _row('octagon', '110Y', False, float('nan'))]


def test_summary_and_table_ii():
    summary = summarise_trials(ROWS)
    assert summary['cube']['0XY'] == {'trials': 2, 'successes': 2, 'mean_distance_mm': 1.5,
                                      'mean_paper_distance_mm': 4.5}
    assert summary['octagon']['110Y']['mean_distance_mm'] is None
    table = table_ii_markdown(summary).splitlines()
    assert table[0] == ("| offset | cube: ours, paper's metric | cube: ours, true frame | "
                        "cube: paper | octagon: ours, paper's metric | octagon: ours, true "
                        'frame | octagon: paper |')
    assert table[2] == '| 0 % XY | 2/2, 4.5 | 2/2, 1.5 | 4/4, 0.8 | - | - | 4/4, 0.9 |'
    assert table[3] == ('| 110 % Y | 0/2, N/A | 0/2, N/A | 4/4, 8.1 | 0/1, N/A | 0/1, N/A | '
                        '0/4, N/A |')


def _read_csv(path):
    with open(path, newline='') as stream:
        return list(csv.DictReader(stream))


def test_csv_and_json(tmp_path):
    with CsvLog(tmp_path / 't.csv') as log:
        for row in ROWS:
            log.append(row)
    rows = _read_csv(tmp_path / 't.csv')
    assert len(rows) == len(ROWS)
    assert rows[0]['offset_mm'] == '1;2;0' and rows[0]['success'] == 'True'
    assert rows[2]['offset_mm'] == 'nan;1;2.5;3'
    write_json(tmp_path / 't.json', {'rows': ROWS, 'n': np.int64(3)})
    data = json.loads((tmp_path / 't.json').read_text())
    assert data['n'] == 3 and data['rows'][4]['contact_distance_mm'] is None


def test_a_csv_log_holds_every_row_written_before_an_interruption(tmp_path):
    log = CsvLog(tmp_path / 'grid.csv')
    log.append(ROWS[0])
    log.append(ROWS[1])
    # read while the job would still run (or after it was killed): both rows are there
    assert [r['contact_distance_mm'] for r in _read_csv(tmp_path / 'grid.csv')] == ['1.0', '2.0']
    log.close()


def test_piope_png(tmp_path):
    regions = {'planned': {(0, 0): True, (1, 0): True, (2, 0): False},
               'baseline': {(0, 0): True, (0, 1): False}}
    path = plot_piope(tmp_path / 'fig9.png', regions, 0.001, (0.006, 0.004, 0.005), 'cube')
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_hanoi_markdown():
    move = {'game': 1, 'move': 1, 'block': 'hanoi_1', 'source': 0, 'target': 2,
            'piope_mm': [6.0, 4.0], 'coverage': 1.0, 'plan_time': 12.3, 'from_cache': False,
            'grasp': 'ok', 'placement_error_mm': 1.25, 'placed': True}
    text = hanoi_markdown([move], games=1, wall_time=100.0).splitlines()
    assert text[0] == '# Towers of Hanoi: 1/1 moves placed in 1 game(s), 100 s wall time'
    assert text[-1] == '| 1 | 1 | hanoi_1 | 0 | 2 | 6.0, 4.0 | 1.00 | 12.3 | no | ok | 1.2 |'

"""Result files: CSV/JSON of every trial, Table II in Markdown, a Fig. 9-style PNG."""

import argparse
import csv
import json
import math
import pathlib

import matplotlib
import numpy as np

from icub_grasp_demos.protocol import OFFSET_LEVELS

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the headless backend)

def job_parser(prog: str, doc: str, objects: bool = False) -> argparse.ArgumentParser:
    """A job's command line: --results (the output folder), and --objects for an experiment."""
    parser = argparse.ArgumentParser(prog=prog, description=doc.splitlines()[0])
    parser.add_argument('--results', type=pathlib.Path, required=True, help='output folder')
    if objects:
        parser.add_argument('--objects', nargs='+', default=['cube', 'octagon'],
                            help='planner presets (default: cube octagon)')
    return parser


# Paper Table II: (successes of 4 trials, mean desired-to-actual contact distance mm).
PAPER_TABLE_II = {
    '0XY': {'cube': (4, 0.8), 'octagon': (4, 0.9)},
    '50X': {'cube': (4, 4.2), 'octagon': (4, 5.4)},
    '50Y': {'cube': (4, 3.5), 'octagon': (4, 4.8)},
    '50XY': {'cube': (4, 4.8), 'octagon': (4, 6.1)},
    '100X': {'cube': (4, 7.7), 'octagon': (4, 9.8)},
    '100Y': {'cube': (4, 6.5), 'octagon': (4, 7.6)},
    '110X': {'cube': (4, 8.9), 'octagon': (4, 11.5)},
    '110Y': {'cube': (4, 8.1), 'octagon': (0, None)},
}
PAPER_TRIALS = 4


def _plain(value):
    """A JSON-ready copy of value (numpy arrays and scalars to lists and floats, NaN to None)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return None if not math.isfinite(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_json(path: pathlib.Path, data) -> pathlib.Path:
    """Write data as indented JSON (NaN as null)."""
    path = pathlib.Path(path)
    path.write_text(json.dumps(_plain(data), indent=2) + '\n')
    return path


def _csv_fields(row: dict) -> dict:
    """A row's CSV fields: sequences become ';'-joined text, NaN 'nan'."""
    return {k: ';'.join('nan' if x is None else f'{x:.6g}'
                        for x in np.ravel(np.array(v, dtype=object)))
            if isinstance(v, list) else v for k, v in _plain(row).items()}


class CsvLog:
    """A CSV file written row by row, each row flushed: an interrupted job keeps its rows.

    The first row's keys are the columns (every row has the same keys).
    """

    def __init__(self, path: pathlib.Path):
        self.path = pathlib.Path(path)
        self._stream = open(self.path, 'w', newline='')
        self._writer = None

    def append(self, row: dict) -> None:
        """Write one row and flush it to the file."""
        if self._writer is None:
            self._writer = csv.DictWriter(self._stream, fieldnames=list(row))
            self._writer.writeheader()
        self._writer.writerow(_csv_fields(row))
        self._stream.flush()

    def close(self) -> None:
        """Close the file."""
        self._stream.close()

    def __enter__(self) -> 'CsvLog':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# Table II's two distances: summary key <- trial row key (mm, successes only). The
# paper's is from the desired points on the estimated object (the offset included);
# the true-frame one from those on the object where it really stands.
_DISTANCES = {'mean_paper_distance_mm': 'paper_distance_mm',
              'mean_distance_mm': 'contact_distance_mm'}


def _finite(value) -> bool:
    return value is not None and math.isfinite(value)


def read_trials(path: pathlib.Path) -> list[dict]:
    """The rows of a trials.csv that CsvLog wrote: success as bool, distances as float."""
    with open(path, newline='') as stream:
        rows = list(csv.DictReader(stream))
    for row in rows:
        row['success'] = row['success'] == 'True'
        for field in _DISTANCES.values():
            row[field] = float(row[field]) if row.get(field) else float('nan')
    return rows


def summarise_trials(rows: list[dict]) -> dict[str, dict[str, dict]]:
    """Per object and offset level: trials, successes, both mean distances mm of successes."""
    summary: dict[str, dict[str, dict]] = {}
    for row in rows:
        cell = summary.setdefault(row['object'], {}).setdefault(
            row['level'], {'trials': 0, 'successes': 0, 'rows': []})
        cell['trials'] += 1
        if row['success']:
            cell['successes'] += 1
            cell['rows'].append(row)
    for cells in summary.values():
        for cell in cells.values():
            successes = cell.pop('rows')
            for key, field in _DISTANCES.items():
                values = [r[field] for r in successes if _finite(r.get(field))]
                cell[key] = float(np.mean(values)) if values else None
    return summary


def _cell_text(successes, trials, distance_mm) -> str:
    distance = 'N/A' if distance_mm is None else f'{distance_mm:.1f}'
    return f'{successes}/{trials}, {distance}'


def table_ii_markdown(summary: dict[str, dict[str, dict]]) -> str:
    """Table II (success, mean distance mm) of this run beside the paper's numbers.

    Per object: ours in the paper's metric (to the desired points on the estimated
    object), ours in the true object frame, and the paper's.
    """
    objects = list(summary)
    header = '| offset | ' + ' | '.join(
        f"{o}: ours, paper's metric | {o}: ours, true frame | {o}: paper" for o in objects) + ' |'
    lines = [header, '|---|' + '---|---|---|' * len(objects)]
    for level, (label, _, _) in OFFSET_LEVELS.items():
        if not any(level in summary[o] for o in objects):
            continue
        cells = []
        for obj in objects:
            ours = summary[obj].get(level)
            for key in _DISTANCES:
                cells.append(_cell_text(ours['successes'], ours['trials'], ours[key])
                             if ours else '-')
            paper = PAPER_TABLE_II.get(level, {}).get(obj)
            cells.append(_cell_text(paper[0], PAPER_TRIALS, paper[1]) if paper else '-')
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def plot_piope(path: pathlib.Path, regions: dict[str, dict[tuple[int, int], bool]],
               step: float, required_piope, title: str) -> pathlib.Path:
    """Fig. 9: the grasped grid cells of each strategy over each other, e_r boxed (mm axes)."""
    shades = ['0.75', '0.35']     # the paper's light and dark grey
    figure, axes = plt.subplots(figsize=(5.0, 4.5))
    step_mm = step * 1e3
    for (name, results), shade in zip(regions.items(), shades):
        cells = [key for key, grasped in results.items() if grasped]
        label = f'{name} ({len(cells) * step_mm ** 2:.0f} mm$^2$)'
        for n, (i, j) in enumerate(cells):
            axes.add_patch(plt.Rectangle(((i - 0.5) * step_mm, (j - 0.5) * step_mm), step_mm,
                                         step_mm, color=shade, alpha=0.8, linewidth=0,
                                         label=label if n == 0 else None))
    ex, ey = np.asarray(required_piope, dtype=float)[:2] * 1e3
    axes.add_patch(plt.Rectangle((-ex, -ey), 2 * ex, 2 * ey, fill=False, edgecolor='red',
                                 linewidth=1.5, linestyle='--', label='required PIOPE'))
    keys = [key for results in regions.values() for key in results] or [(0, 0)]
    reach = (max(max(abs(i), abs(j)) for i, j in keys) + 1) * step_mm
    reach = max(reach, 1.3 * max(ex, ey))
    axes.set_xlim(-reach, reach)
    axes.set_ylim(-reach, reach)
    axes.set_aspect('equal')
    axes.set_xlabel('offset x (mm, palm frame)')
    axes.set_ylabel('offset y (mm, palm frame)')
    axes.set_title(title)
    axes.legend(loc='upper right', fontsize='small')
    axes.grid(True, linewidth=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return pathlib.Path(path)


def hanoi_markdown(moves: list[dict], games: int, wall_time: float) -> str:
    """The Hanoi report: one row per move (PIOPE, plan time, grasp result, placement error)."""
    done = sum(1 for m in moves if m['placed'])
    lines = [f'# Towers of Hanoi: {done}/{len(moves)} moves placed in {games} game(s), '
             f'{wall_time:.0f} s wall time', '',
             '| game | move | block | from | to | required PIOPE x, y (mm) | coverage | '
             'plan time (s) | cached | grasp | placement error (mm) |',
             '|---|---|---|---|---|---|---|---|---|---|---|']
    for m in moves:
        error = ('-' if m['placement_error_mm'] is None
                 else f'{m["placement_error_mm"]:.1f}')
        lines.append(
            f'| {m["game"]} | {m["move"]} | {m["block"]} | {m["source"]} | {m["target"]} | '
            f'{m["piope_mm"][0]:.1f}, {m["piope_mm"][1]:.1f} | {m["coverage"]:.2f} | '
            f'{m["plan_time"]:.1f} | {"yes" if m["from_cache"] else "no"} | '
            f'{m["grasp"]} | {error} |')
    return '\n'.join(lines) + '\n'

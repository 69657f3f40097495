"""The reference results under results/reference/ hold up: their tables are recomputed
from their trial rows, so that no figure stands as prose alone."""

import pathlib

from icub_grasp_demos.report import read_trials, summarise_trials, table_ii_markdown

REFERENCE = pathlib.Path(__file__).resolve().parents[1] / 'results' / 'reference'
README = pathlib.Path(__file__).resolve().parents[1] / 'README.md'


def test_experiment_a_table_ii_is_recomputed_from_its_trials():
    folder = REFERENCE / 'experiment_a'
    rows = read_trials(folder / 'trials.csv')
    assert len(rows) == 64 and len({row['seed'] for row in rows}) == 64
    table = table_ii_markdown(summarise_trials(rows))
    assert table in (folder / 'table_ii.md').read_text()


def test_the_readme_quotes_the_reference_table_ii():
    table = (REFERENCE / 'experiment_a' / 'table_ii.md').read_text()
    rows = [line for line in table.splitlines() if line.startswith('| ')]
    readme = README.read_text()
    assert all(row in readme for row in rows), 'README Table II differs from the reference'

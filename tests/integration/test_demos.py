"""The demos end to end: the real launch-free scripts start the four real nodes.

Each test runs a reduced job (a reduced Experiment A; a two-block Towers of Hanoi;
a small Experiment B grid, interrupted and resumed) as a subprocess, like `make demo`
does, and checks its exit status, that every node stopped cleanly, that every grasp
succeeded, and the presence and form of its outputs.
"""

import csv
import json
import os
import pathlib
import signal
import subprocess
import time

import pytest
from rosbags.highlevel import AnyReader

ROOT = pathlib.Path(__file__).resolve().parents[2]
NODE_LOGS = ('hand_sim_node', 'contact_evaluator_node', 'grasp_controller_node',
             'planner_node')
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
JOB_TIMEOUT_S = 240
# Streams every job's bag holds (recorder_node's default topics that these jobs publish).
BAG_TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/hand/tactile': 'icub_grasp_interfaces/msg/TactileArray',
    '/hand/contacts': 'icub_grasp_interfaces/msg/ContactState',
    '/hand/position_commands': 'std_msgs/msg/Float64MultiArray',
    '/sim/object_poses': 'icub_grasp_interfaces/msg/ObjectPoses',
    '/grasp_controller/status': 'std_msgs/msg/String',
    '/execute_grasp/_action/status': 'action_msgs/msg/GoalStatusArray',
}


def _bag_messages(results: pathlib.Path) -> dict:
    """Topic -> decoded messages of the job's bag, read with rosbags; types checked."""
    bag = results / 'bag'
    assert (bag / 'metadata.yaml').is_file() and (bag / 'bag_0.mcap').is_file()
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert {t: types.get(t) for t in BAG_TOPICS} == BAG_TOPICS
        messages = {topic: [] for topic in types}
        for connection, _, raw in reader.messages():
            messages[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    assert all(messages[topic] for topic in BAG_TOPICS), {t: len(m) for t, m in messages.items()}
    return messages


def _run_script(script: str, results: pathlib.Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, RESULTS_DIR=str(results))
    process = subprocess.run(['bash', str(ROOT / 'scripts' / script), *args], env=env,
                             capture_output=True, text=True, timeout=JOB_TIMEOUT_S)
    print(process.stdout[-4000:])
    print(process.stderr[-4000:])
    return process


def _assert_clean_run(process: subprocess.CompletedProcess, results: pathlib.Path) -> None:
    assert process.returncode == 0, process.stderr[-3000:]
    assert 'exited with' not in process.stderr, 'a node did not exit cleanly'
    assert 'did not stop' not in process.stderr
    for name in NODE_LOGS:
        assert (results / 'logs' / f'{name}.log').is_file(), name
    lines = process.stdout.strip().splitlines()
    assert lines[-1].endswith(f'results and node logs: {results}')
    reports = [line.split('report: ')[1] for line in lines if 'report: ' in line]
    assert len(reports) == 1 and pathlib.Path(reports[0]).is_file()


@pytest.mark.timeout(JOB_TIMEOUT_S + 30)
def test_reduced_experiment_a(tmp_path):
    process = _run_script('experiment_a.sh', tmp_path, '--objects', 'cube',
                          '--levels', '0XY', '100X', '--trials', '1', '--no-record')
    _assert_clean_run(process, tmp_path)
    assert not (tmp_path / 'bag').exists()      # --no-record, taken out of the client's args
    data = json.loads((tmp_path / 'experiment_a.json').read_text())
    trials = data['trials']
    assert [(t['object'], t['level']) for t in trials] == [('cube', '0XY'), ('cube', '100X')]
    for trial in trials:
        assert trial['success'] == (trial['failed'] == ''), trial
        assert 0.0 <= trial['contact_distance_mm'] < 15.0
        assert len(trial['measured_contacts_mm']) == 3
        assert len(trial['predicted_contacts_mm']) == 3
    assert trials[1]['offset_mm'] == [6.0, 0.0, 0.0]
    assert [t['seed'] for t in trials] == [1, 2], 'each trial its own noise'
    # at no offset the estimated object is the true one: both metrics agree
    assert trials[0]['paper_distance_mm'] == pytest.approx(trials[0]['contact_distance_mm'])
    with open(tmp_path / 'trials.csv') as stream:
        rows = list(csv.DictReader(stream))
    assert [row['label'] for row in rows] == ['0 % XY', '100 % X']
    table = (tmp_path / 'table_ii.md').read_text().splitlines()
    assert ("| offset | cube: ours, paper's metric | cube: ours, true frame | cube: paper |"
            in table)
    assert any(line.startswith('| 0 % XY | ') and line.endswith('| 4/4, 0.8 |')
               for line in table)
    failed = [f"{t['label']}: {t['failed']}" for t in trials if not t['success']]
    assert not failed, failed
    assert all(t['hold_s'] >= 9.8 for t in trials)
    assert any(line.startswith('| 0 % XY | 1/1, ') for line in table)


@pytest.mark.timeout(JOB_TIMEOUT_S + 30)
def test_two_block_hanoi(tmp_path):
    process = _run_script('hanoi_demo.sh', tmp_path, '--blocks', '2')
    progress = [line for line in process.stdout.splitlines() if ' move ' in line]
    # exit status 2 would be the game stopping loudly at a dropped or misplaced block
    _assert_clean_run(process, tmp_path)
    data = json.loads((tmp_path / 'hanoi.json').read_text())
    assert len(progress) == 3, progress
    assert data['success'] and data['placed'] == 3
    moves = data['moves']
    assert [(m['block'], m['source'], m['target']) for m in moves] == [
        ('hanoi_1', 0, 1), ('hanoi_2', 0, 2), ('hanoi_1', 1, 2)]
    assert all(m['placed'] and m['grasp'] == 'ok' for m in moves)
    assert moves[2]['from_cache'] and not moves[0]['from_cache']
    assert all(0.0 <= m['placement_error_mm'] < 10.0 for m in moves)
    report = (tmp_path / 'report.md').read_text().splitlines()
    assert report[0].startswith('# Towers of Hanoi: 3/3 moves placed')
    assert len([line for line in report if line.startswith('| 1 |')]) == 3
    snapshots = sorted((tmp_path / 'snapshots').glob('*.png'))
    assert [p.name for p in snapshots] == ['move01_approached.png', 'move01_grasped.png',
                                           'move01_lifted.png']
    assert all(p.read_bytes()[:8] == PNG_SIGNATURE for p in snapshots)
    messages = _bag_messages(tmp_path)
    # the three grasps reached HOLD, and their goals succeeded (status 4)
    assert sum(m.data.startswith('HOLD: ') for m in messages['/grasp_controller/status']) == 3
    final = {bytes(s.goal_info.goal_id.uuid): s.status
             for m in messages['/execute_grasp/_action/status'] for s in m.status_list}
    assert len(final) == 3 and set(final.values()) == {4}, final


@pytest.mark.timeout(2 * JOB_TIMEOUT_S + 30)
def test_an_interrupted_experiment_b_keeps_its_offsets_and_resumes(tmp_path):
    # three offsets: (-4, 0), (0, 0) and (+4, 0) mm, all inside the cube's required PIOPE
    grid = ['--objects', 'cube', '--strategies', 'planned', '--step', '0.004',
            '--extent', '0.7', '--hold', '0.5']
    first = tmp_path / 'first'
    process = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'experiment_b.sh'), *grid],
                               env=dict(os.environ, RESULTS_DIR=str(first)),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + JOB_TIMEOUT_S
    judged = []
    for line in process.stdout:                 # Ctrl-C after the first judged offset
        if '[experiment_b] cube planned offset' in line:
            judged.append(line)
            process.send_signal(signal.SIGINT)
            break
        assert time.monotonic() < deadline
    _, stderr = process.communicate(timeout=60)
    print(stderr[-3000:])
    assert judged, 'no offset was judged'
    assert process.returncode == 130, stderr[-3000:]
    assert 'exited with' not in stderr and 'did not stop' not in stderr
    assert '[experiment_b] interrupted' in stderr and '[experiment_b] error' not in stderr
    _bag_messages(first)                  # the recorder closed its bag readable on SIGINT
    with open(first / 'piope_grid.csv') as stream:
        kept = list(csv.DictReader(stream))
    assert 1 <= len(kept) < 3
    assert kept[0]['offset_x_mm'] == '0.0' and kept[0]['success'] == 'True'

    second = tmp_path / 'second'
    process = _run_script('experiment_b.sh', second, *grid, '--resume', str(first))
    _assert_clean_run(process, second)
    data = json.loads((second / 'experiment_b.json').read_text())
    assert data['resumed_from'] == str(first) and data['reused_offsets'] == len(kept)
    assert data['objects']['cube']['tested'] == {'planned': 3}
    assert sorted(map(tuple, data['objects']['cube']['grasped_offsets_mm']['planned'])) == \
        [(-4.0, 0.0), (0.0, 0.0), (4.0, 0.0)]
    with open(second / 'piope_grid.csv') as stream:
        rows = list(csv.DictReader(stream))
    assert rows[:len(kept)] == kept and len(rows) == 3
    assert (second / 'fig9_cube.png').read_bytes()[:8] == PNG_SIGNATURE

"""icub_node_runner.launcher with plain Python processes standing in for nodes (no ROS)."""

import os
import signal
import subprocess
import sys
import time

from icub_node_runner import launcher
from icub_node_runner.launcher import Launcher, NotReady, process_alive
import pytest
import yaml

IGNORE_SIGINT = 'import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); ' \
    "print('up', flush=True); time.sleep(60)"
IGNORE_BOTH = 'import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); ' \
    "signal.signal(signal.SIGTERM, signal.SIG_IGN); print('up', flush=True); time.sleep(60)"
EXIT_ON_SIGINT = 'import signal, sys, time; ' \
    'signal.signal(signal.SIGINT, lambda *_: sys.exit(0)); ' \
    "print('up', flush=True); time.sleep(60)"


@pytest.fixture
def short_grace(monkeypatch):
    monkeypatch.setattr(launcher, 'SIGINT_GRACE_S', 0.3)
    monkeypatch.setattr(launcher, 'SIGTERM_GRACE_S', 0.3)


def python(code: str) -> list[str]:
    return [sys.executable, '-c', code]


@pytest.mark.parametrize('code, exit_code, least_s', [
    (EXIT_ON_SIGINT, 0, 0.0),                   # SIGINT is enough
    (IGNORE_SIGINT, -signal.SIGTERM, 0.3),      # SIGTERM after the SIGINT grace
    (IGNORE_BOTH, -signal.SIGKILL, 0.6),        # SIGKILL after both graces
])
def test_stop_escalates_from_sigint_to_sigkill(tmp_path, short_grace, code, exit_code,
                                                least_s):
    nodes = Launcher(tmp_path)
    process = nodes.start(python(code), 'probe')
    assert process.wait_for_log('up', timeout=10.0)
    started = time.monotonic()
    assert nodes.stop_all() == {'probe#0': exit_code}
    assert least_s <= time.monotonic() - started < least_s + 5.0
    assert not process.alive() and process.returncode == exit_code
    assert process.stop() == exit_code          # stopping again only reports


def test_processes_stop_last_started_first(tmp_path):
    nodes = Launcher(tmp_path)
    first, second = (nodes.start(python(EXIT_ON_SIGINT), 'probe') for _ in range(2))
    assert first.wait_for_log('up', 10.0) and second.wait_for_log('up', 10.0)
    assert list(nodes.stop_all()) == ['probe#1', 'probe#0']


def test_parameters_and_files_follow_ros_args_in_order(tmp_path):
    nodes = Launcher(tmp_path)
    job = tmp_path / 'job.yaml'
    job.write_text('{}')
    printer = python('import sys; print(sys.argv[1:], flush=True)')
    first = nodes.start(printer, 'printer', {'rate_hz': 50.0}, [job], ['--flag'])
    again = nodes.start(printer, 'printer')
    assert first.wait(10.0) == 0 and again.wait(10.0) == 0
    own = tmp_path / 'printer_params.yaml'
    assert first.log_path == tmp_path / 'printer.log'
    assert again.log_path == tmp_path / 'printer_1.log'
    assert first.log_text().strip() == str(
        ['--flag', '--ros-args', '--params-file', str(job), '--params-file', str(own)])
    assert yaml.safe_load(own.read_text()) == {'/**': {'ros__parameters': {'rate_hz': 50.0}}}
    assert again.log_text().strip() == '[]'


def test_wait_ready_is_bounded_and_fails_on_a_dead_process(tmp_path):
    nodes = Launcher(tmp_path)
    nodes.start(python(EXIT_ON_SIGINT), 'alive')
    started = time.monotonic()
    with pytest.raises(NotReady, match=r'^not ready within 0.5 s$'):
        nodes.wait_ready(lambda: False, 0.5)
    assert time.monotonic() - started < 5.0
    nodes.start(python('import sys; sys.exit(7)'), 'crash')
    with pytest.raises(NotReady, match=r'^ended before ready: crash \(exit 7\)$'):
        nodes.wait_ready(lambda: False, 30.0)
    nodes.wait_ready(lambda: True, 0.0)
    assert nodes.stop_all() == {'crash#1': 7, 'alive#0': 0}


def test_unknown_executable_names_make_setup(tmp_path):
    with pytest.raises(FileNotFoundError, match='run make setup'):
        launcher.executable_path('icub_node_runner', 'no_such_node')


def script(path, code: str) -> str:
    """An executable Python script (the launcher's client is an executable)."""
    path.write_text(f'#!{sys.executable}\n{code}\n')
    path.chmod(0o755)
    return str(path)


def job(tmp_path, *arguments):
    return subprocess.Popen(
        [sys.executable, '-m', 'icub_node_runner.launcher', '--job', 'probe',
         '--results', str(tmp_path), *arguments],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize('ready, client, status', [
    ('', 'import sys; sys.exit(5)', 5),                        # the client's status
    ('', 'import os, signal; os.kill(os.getpid(), signal.SIGKILL)', 128 + 9),
    ('import sys; sys.exit(1)', 'pass', 4),                    # never ready
    ('import sys; sys.exit(0)', 'import sys; print(sys.argv[1:])', 0),
])
def test_job_exits_with_the_clients_status(tmp_path, ready, client, status):
    arguments = ['--ready-command', f'{sys.executable} -c "{ready}"'] if ready else []
    process = job(tmp_path, *arguments, '--', script(tmp_path / 'client', client), '--level',
                  '1')
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == status, stderr
    lines = stdout.splitlines()
    assert lines[-1] == f'[probe] results and node logs: {tmp_path}'
    if status == 0:
        assert lines[0] == str(['--results', str(tmp_path), '--level', '1'])
    if status == 4:
        assert '[probe] the nodes did not become ready' in stderr


def test_a_node_that_is_not_installed_ends_the_job_with_2(tmp_path):
    process = job(tmp_path, '--node', 'icub_node_runner/no_such_node', '--', 'true')
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 2, stderr
    assert 'icub_node_runner/no_such_node is not installed' in stderr


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_to_the_job_stops_its_client(tmp_path, signum):
    marker = tmp_path / 'client_stopped'
    client = ('import pathlib, signal, sys, time\n'
              'def stop(*_):\n'
              f'    pathlib.Path({str(marker)!r}).write_text("stopped")\n'
              '    sys.exit(130)\n'
              'signal.signal(signal.SIGINT, stop)\n'
              'print("client up", flush=True)\n'
              'time.sleep(60)\n')
    process = job(tmp_path, '--', script(tmp_path / 'client', client))
    assert process.stdout.readline().strip() == 'client up'
    os.kill(process.pid, signum)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 130, stderr
    assert f'[probe] {signal.Signals(signum).name}: stopping the client' in stderr
    assert marker.read_text() == 'stopped'


def test_a_killed_launcher_leaves_no_process_behind(tmp_path):
    parent = subprocess.Popen(python(
        'import sys, time; from icub_node_runner.launcher import Launcher; '
        f'child = Launcher({str(tmp_path)!r}).start([sys.executable, "-c", '
        '"import time; time.sleep(60)"], "probe"); '
        'print(child.pid, flush=True); time.sleep(60)'), stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    os.kill(parent.pid, signal.SIGKILL)        # no chance to stop anything itself
    parent.wait(timeout=10)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and process_alive(child):
        time.sleep(0.05)
    assert not process_alive(child), 'the node outlived its launcher'


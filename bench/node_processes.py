"""Node processes for the benches: start one with parameter files, stop it, read its CPU.

Imported by the *_bench.py scripts beside it (run as scripts/run python bench/X_bench.py).
"""

import contextlib
import os
import pathlib
import signal
import subprocess

from ament_index_python.packages import get_package_prefix
from icub_node_runner.local_domain import local_domain

STOP_TIMEOUT_S = 10.0   # s after SIGINT before SIGKILL


@contextlib.contextmanager
def own_domain():
    """Reserve a ROS domain id machine-wide and set it (and SHM-only DDS) in os.environ."""
    os.environ['FASTDDS_BUILTIN_TRANSPORTS'] = 'SHM'
    with local_domain() as domain:
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        yield domain


def start_node(folder: pathlib.Path, package: str, executable: str,
               params_files: list) -> subprocess.Popen:
    """An installed node executable with params_files, logging to folder/<executable>.log."""
    command = [str(pathlib.Path(get_package_prefix(package)) / 'lib' / package / executable),
               '--ros-args']
    for params_file in params_files:
        command += ['--params-file', str(params_file)]
    with open(pathlib.Path(folder) / f'{executable}.log', 'ab') as log:
        return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                env=dict(os.environ), start_new_session=True)


def stop_node(process: subprocess.Popen) -> int:
    """SIGINT, then SIGKILL after STOP_TIMEOUT_S; the exit code."""
    process.send_signal(signal.SIGINT)
    try:
        return process.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()


def process_tree_cpu_ticks(root_pid: int) -> int:
    """utime + stime (clock ticks) of root_pid and all its descendants."""
    stats = {}
    for entry in pathlib.Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        # After the command name: state, ppid, ..., utime (field 14), stime (15).
        stats[int(entry.name)] = (int(fields[1]), int(fields[11]) + int(fields[12]))
    total, frontier = 0, [root_pid]
    while frontier:
        pid = frontier.pop()
        if pid in stats:
            total += stats[pid][1]
        frontier += [child for child, (parent, _) in stats.items() if parent == pid]
    return total

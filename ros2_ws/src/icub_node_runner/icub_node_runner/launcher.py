"""The one way to start node processes: with parameter files, ready within a bound, stopped.

ros2 launch and launch_testing are not installable from PyPI, so the job scripts, the
benches and the integration tests all start node executables through this module:

- `Launcher(workdir).node(package, executable, parameters=..., params_files=...)` starts
  an installed executable (where `ros2 run` finds it) in its own session, its output in
  `workdir/<executable>.log` and its working directory `workdir` (so files a node
  writes there, MuJoCo's MUJOCO_LOG.TXT, stay with its log);
- `Launcher.wait_ready(ready, timeout_s)` waits, bounded, until `ready()` holds and
  fails at once when a process dies;
- `Launcher.stop_all()` stops every process, last started first, with SIGINT, then
  SIGTERM and SIGKILL after `SIGINT_GRACE_S` and `SIGTERM_GRACE_S` (launch's escalation),
  and returns the exit codes.

`python -m icub_node_runner.launcher` does the same for a shell script: it reserves a ROS
domain, starts the nodes, runs a readiness command and then a client, and stops them all
however it ends (the client's end, an error, SIGINT or SIGTERM); see `main`.

No rclpy here: readiness is the caller's to define (a log line, a command, a callable).
"""

import argparse
import ctypes
import os
import pathlib
import shlex
import signal
import subprocess
import sys
import time

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from icub_node_runner.local_domain import own_domain, SCRIPT_DOMAINS
import yaml

SIGINT_GRACE_S = 5.0    # s: launch's escalation, SIGINT, then SIGTERM after 5 s,
SIGTERM_GRACE_S = 5.0   # s: then SIGKILL after 5 s more
_POLL_S = 0.05          # s between checks while waiting


def executable_path(package: str, executable: str) -> pathlib.Path:
    """Where colcon installed a package's executable (where `ros2 run` looks)."""
    path = pathlib.Path(get_package_prefix(package)) / 'lib' / package / executable
    if not path.exists():
        raise FileNotFoundError(f'{package}/{executable} is not installed at {path}; '
                                'run make setup')
    return path


def node_config(package: str, executable: str) -> pathlib.Path | None:
    """A node's own parameter file, share/<package>/config/<node>.yaml, if it has one.

    The node's name is its executable's without `_node` (hand_sim_node -> hand_sim).
    """
    name = executable[:-len('_node')] if executable.endswith('_node') else executable
    path = pathlib.Path(get_package_share_directory(package)) / 'config' / f'{name}.yaml'
    return path if path.is_file() else None


def write_parameters(path: pathlib.Path, parameters: dict) -> pathlib.Path:
    """Write parameters as a ROS 2 params file applying to every node."""
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': parameters}}))
    return path


def process_tree_cpu_ticks(root_pid: int) -> int:
    """Utime + stime (clock ticks) of root_pid and all its descendants."""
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


def stop_process(process: subprocess.Popen) -> int:
    """SIGINT, then SIGTERM after SIGINT_GRACE_S, SIGKILL after SIGTERM_GRACE_S; exit code."""
    for signum, grace in ((signal.SIGINT, SIGINT_GRACE_S), (signal.SIGTERM, SIGTERM_GRACE_S)):
        if process.poll() is not None:
            return process.returncode
        process.send_signal(signum)
        try:
            return process.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            continue
    process.kill()
    return process.wait()


_PR_SET_PDEATHSIG = 1      # prctl(2)


def _terminate_with_parent() -> None:
    """In a new child: SIGTERM it when the process that started it dies (Linux).

    The kernel signals when the *thread* that started the child ends, so a Launcher is
    used from a thread that outlives its processes (the main thread, everywhere here).
    """
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:             # not Linux: the launcher's own stop is all there is
        pass


def process_alive(pid: int) -> bool:
    """True while process pid runs (a zombie, not yet reaped, counts as ended)."""
    try:
        stat = pathlib.Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[-1].split()[0] != 'Z'


class NodeProcess:
    """One executable running as a process of its own session, its output in a log file."""

    def __init__(self, command: list[str], log_path: pathlib.Path, name: str,
                 cwd: os.PathLike | None = None):
        self.name = name
        self.command = command
        self.log_path = log_path
        self._log = open(log_path, 'wb')
        env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
        # A session of its own: a Ctrl-C in the terminal reaches the launcher alone, which
        # then stops the processes in order. Should the launcher itself be killed
        # (SIGKILL, a time-out), the kernel sends the process SIGTERM: nothing is orphaned.
        self._process = subprocess.Popen(
            command, stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=env, cwd=cwd, start_new_session=True, preexec_fn=_terminate_with_parent)
        self.returncode: int | None = None

    @property
    def pid(self) -> int:
        """Process id."""
        return self._process.pid

    def alive(self) -> bool:
        """True while the process runs."""
        return self._process.poll() is None

    def cpu_ticks(self) -> int:
        """CPU time (clock ticks, user + system) of the process and its children so far."""
        return process_tree_cpu_ticks(self.pid)

    def log_text(self) -> str:
        """Everything the process printed so far."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def wait_for_log(self, text: str, timeout: float) -> bool:
        """Wait until text appears in the log; False on time-out or if the process died."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.log_text():
                return True
            if not self.alive():
                return text in self.log_text()
            time.sleep(_POLL_S)
        return False

    def signal(self, signum: int) -> None:
        """Send a signal to the process."""
        if self.alive():
            self._process.send_signal(signum)

    def wait(self, timeout: float) -> int | None:
        """Wait up to timeout s for the process to end by itself: its exit code, else None."""
        if self.returncode is None:
            try:
                self._process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                return None
            self._ended()
        return self.returncode

    def stop(self) -> int:
        """SIGINT, escalating to SIGTERM and SIGKILL; return the exit code."""
        if self.returncode is not None:
            return self.returncode
        stop_process(self._process)
        return self._ended()

    def _ended(self) -> int:
        self.returncode = self._process.returncode
        self._log.close()
        return self.returncode


class NotReady(RuntimeError):
    """The processes did not become ready within the bound, or one of them ended."""


class Launcher:
    """Starts node processes in workdir and stops them all at the end (also as a context)."""

    def __init__(self, workdir: os.PathLike):
        self.workdir = pathlib.Path(workdir)
        self.processes: list[NodeProcess] = []

    def node(self, package: str, executable: str, parameters: dict | None = None,
             params_files=(), arguments: list[str] | None = None) -> NodeProcess:
        """Start an installed node executable with params_files, then parameters."""
        return self.start([str(executable_path(package, executable))], executable,
                          parameters, params_files, arguments)

    def __call__(self, package: str, executable: str, parameters: dict | None = None,
                 params_file: os.PathLike | None = None,
                 arguments: list[str] | None = None) -> NodeProcess:
        """Start an installed node executable (one params_file, then parameters)."""
        return self.node(package, executable, parameters,
                         [params_file] if params_file else (), arguments)

    def script(self, path: os.PathLike, parameters: dict | None = None,
               arguments: list[str] | None = None) -> NodeProcess:
        """Start a Python node script (e.g. a test-only node) with parameters."""
        return self.start([sys.executable, str(path)], pathlib.Path(path).stem, parameters,
                          (), arguments)

    def start(self, command: list[str], name: str, parameters: dict | None = None,
              params_files=(), arguments: list[str] | None = None) -> NodeProcess:
        """Start command + arguments + --ros-args with the parameter files."""
        # <name>.log, or <name>_<index>.log when the name is taken already
        taken = any(process.name == name for process in self.processes)
        label = f'{name}_{len(self.processes)}' if taken else name
        command = list(command) + list(arguments or [])
        ros_args = []
        for params_file in params_files:
            ros_args += ['--params-file', str(params_file)]
        if parameters:
            path = write_parameters(self.workdir / f'{label}_params.yaml', parameters)
            ros_args += ['--params-file', str(path)]
        if ros_args:
            command += ['--ros-args'] + ros_args
        process = NodeProcess(command, self.workdir / f'{label}.log', name, cwd=self.workdir)
        self.processes.append(process)
        return process

    def dead(self) -> list[NodeProcess]:
        """The processes that have ended."""
        return [process for process in self.processes if not process.alive()]

    def wait_ready(self, ready, timeout_s: float) -> None:
        """Wait until ready() is true; NotReady after timeout_s or as soon as a process ends."""
        deadline = time.monotonic() + timeout_s
        while not ready():
            dead = self.dead()
            if dead and not ready():
                raise NotReady('ended before ready: ' + ', '.join(
                    f'{process.name} (exit {process.wait(0)})' for process in dead))
            if time.monotonic() > deadline:
                raise NotReady(f'not ready within {timeout_s:g} s')
            time.sleep(_POLL_S)

    def stop_all(self) -> dict[str, int]:
        """Stop every process, last started first; their exit codes by `name#index`."""
        codes = {}
        for index, process in reversed(list(enumerate(self.processes))):
            codes[f'{process.name}#{index}'] = process.stop()
        return codes

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.stop_all()


class _Stop(Exception):
    """SIGINT or SIGTERM reached the launcher."""


def _raise_stop(signum, frame):
    # Once: a second signal (Ctrl-C pressed again, a SIGTERM from a caller that gave up
    # waiting) must not interrupt the stop it started.
    if not _raise_stop.raised:
        _raise_stop.raised = True
        raise _Stop(signal.Signals(signum).name)


_raise_stop.raised = False


def _log(job: str, text: str) -> None:
    print(f'[{job}] {text}', file=sys.stderr, flush=True)


def _node_spec(text: str) -> tuple[str, str]:
    package, _, executable = text.partition('/')
    if not package or not executable:
        raise argparse.ArgumentTypeError(f'expected PACKAGE/EXECUTABLE, got {text!r}')
    return package, executable


def parse_args(argv=None) -> argparse.Namespace:
    """The command line of `python -m icub_node_runner.launcher`."""
    parser = argparse.ArgumentParser(
        prog='python -m icub_node_runner.launcher',
        description='Start nodes on a ROS domain of their own, wait until a readiness '
        'command succeeds, run a client and stop every node however it ends; exit with '
        "the client's status (1 if it succeeded but a node exited non-zero).")
    parser.add_argument('--job', default='nodes', help='name in the log lines')
    parser.add_argument('--results', type=pathlib.Path,
                        help="the job's folder: given to the client as --results RESULTS "
                        '(before its own arguments), the node logs in RESULTS/logs')
    parser.add_argument('--log-dir', type=pathlib.Path,
                        help="the nodes' logs and working directory (default RESULTS/logs)")
    parser.add_argument('--node', type=_node_spec, action='append', default=[],
                        metavar='PACKAGE/EXECUTABLE',
                        help='a node to start with its own config/<node>.yaml (if any), '
                        'then every --params-file; in start order')
    parser.add_argument('--params-file', type=pathlib.Path, action='append', default=[],
                        help="the job's parameters, for every node")
    parser.add_argument('--ready-command', default='',
                        help='a command (one string) that exits 0 once the nodes are ready')
    parser.add_argument('--ready-timeout', type=float, default=60.0,
                        help='wall s: longest wait for the nodes')
    parser.add_argument('--client-niceness', type=int, default=0,
                        help="the client's niceness (it should not take CPU from the loop)")
    parser.add_argument('client', nargs=argparse.REMAINDER,
                        help='-- CLIENT [ARGS...]: the command to run once the nodes are ready')
    args = parser.parse_args(argv)
    if args.client[:1] == ['--']:
        args.client = args.client[1:]
    if not args.client:
        parser.error('no client command after --')
    if args.results is not None:
        args.results = args.results.resolve()
        args.client[1:1] = ['--results', str(args.results)]
        args.log_dir = args.log_dir or args.results / 'logs'
    if args.log_dir is None:
        parser.error('--log-dir or --results is required')
    for path in args.params_file:
        if not path.is_file():
            parser.error(f'missing parameter file {path}: run make setup first')
    return args


def run_job(args: argparse.Namespace) -> int:
    """Start args.node, wait for args.ready_command, run args.client, stop; the status."""
    args.log_dir.mkdir(parents=True, exist_ok=True)
    launcher = Launcher(args.log_dir)
    client = None
    status = 0
    with own_domain(SCRIPT_DOMAINS) as domain:
        try:
            _log(args.job, f'ROS_DOMAIN_ID={domain}, node logs in {args.log_dir}')
            for package, executable in args.node:
                own = node_config(package, executable)
                launcher.node(package, executable,
                              params_files=([own] if own else []) + args.params_file)
            if args.ready_command:
                _wait_for_command(launcher, shlex.split(args.ready_command), args.ready_timeout)
            _log(args.job, 'nodes ready: ' + ', '.join(p.name for p in launcher.processes))
            nice = ['nice', '-n', str(args.client_niceness)] if args.client_niceness else []
            # A session of its own too, so that it is stopped in turn; its output goes
            # to the terminal as it comes.
            client = subprocess.Popen(nice + args.client, start_new_session=True)
            status = client.wait()
            if status < 0:                      # ended by a signal: as a shell reports it
                status = 128 - status
        except FileNotFoundError as error:     # a node executable is not installed
            _log(args.job, str(error))
            status = 2
        except NotReady as error:
            _log(args.job, f'the nodes did not become ready: {error}')
            for process in launcher.processes:
                tail = '\n'.join(process.log_text().splitlines()[-15:])
                _log(args.job, f'----- last lines of {process.log_path.name}\n{tail}')
            status = 4
        except _Stop as stop:
            _log(args.job, f'{stop}: stopping the client and the nodes')
            status = 130
        finally:
            signal.signal(signal.SIGINT, signal.SIG_IGN)    # the stop is not interrupted
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            if client is not None:
                stop_process(client)
            for name, code in launcher.stop_all().items():
                if code != 0:
                    _log(args.job, f'{name} exited with {code} (log: {args.log_dir})')
                    status = status or 1
    if args.results is not None:
        print(f'[{args.job}] results and node logs: {args.results}', flush=True)
    return status


def _wait_for_command(launcher: Launcher, command: list[str], timeout_s: float) -> None:
    """Run command beside the nodes until it exits; NotReady unless it exits 0 in time."""
    ready = launcher.start(command, pathlib.Path(command[0]).name)
    try:
        launcher.wait_ready(lambda: not ready.alive(), timeout_s)
    finally:
        code = ready.stop()
        launcher.processes.remove(ready)
    if code != 0:
        raise NotReady(ready.log_text().strip() or f'{command[0]} exited with {code}')


def main(argv=None) -> int:
    """Console entry: see parse_args."""
    signal.signal(signal.SIGINT, _raise_stop)
    signal.signal(signal.SIGTERM, _raise_stop)
    try:
        return run_job(parse_args(argv))
    except _Stop:                               # while the domain was being reserved
        return 130


if __name__ == '__main__':
    sys.exit(main())

"""A ROS domain id of a job's own on this machine, its stale shared-memory ports removed.

Fast DDS keeps each shared-memory port of a domain in /dev/shm: the segment
fastrtps_port<N>, its _el and _sl files and the semaphore sem.fastrtps_port<N>_mutex.
A process killed at the wrong moment (SIGKILL) can leave a port in a state in which
the participants of that domain never discover each other again: every later job on
the domain then waits for its nodes in vain. The domain is reserved machine-wide
through domain_coordinator, so no other cooperating job is on it, and the files of
its ports are removed before the job's participants are created.

`own_domain()` also sets it in os.environ for the processes started from then on (the
launcher, the benches, the integration tests). A shell script can hold a domain with
`python -m icub_node_runner.local_domain`: it prints the id and keeps it reserved until
its standard input closes.
"""

from contextlib import contextmanager
import os
import pathlib
import re
import sys

import domain_coordinator

# RTPS port mapping (Fast DDS defaults): a domain's ports are PORT_BASE +
# DOMAIN_GAIN * domain + 0 .. DOMAIN_GAIN - 1.
PORT_BASE = 7400
DOMAIN_GAIN = 250
SHM_DIRECTORY = pathlib.Path('/dev/shm')
_PORT_FILE = re.compile(r'(?:sem\.)?fastrtps_port(\d+)(?:_el|_sl|_mutex)?')
# Ids tried first by the scripts: away from the small ids people pick by hand.
SCRIPT_DOMAINS = tuple(range(71, 101)) + tuple(range(1, 71))


def port_files(domain: int, directory: pathlib.Path = SHM_DIRECTORY) -> list[pathlib.Path]:
    """The shared-memory files of the domain's Fast DDS ports in directory."""
    first = PORT_BASE + DOMAIN_GAIN * domain
    files = []
    for path in directory.glob('*fastrtps_port*'):
        match = _PORT_FILE.fullmatch(path.name)
        if match and first <= int(match.group(1)) < first + DOMAIN_GAIN:
            files.append(path)
    return sorted(files)


def clear_port_files(domain: int, directory: pathlib.Path = SHM_DIRECTORY) -> int:
    """Remove the domain's port files (call only while holding the domain); how many."""
    removed = 0
    for path in port_files(domain, directory):
        try:
            path.unlink()
            removed += 1
        except FileNotFoundError:
            pass
    return removed


@contextmanager
def local_domain(preferred=None):
    """Reserve a domain id (from preferred, in order, when given), clear its ports, yield it."""
    selector = None
    if preferred is not None:
        ids = iter(preferred)
        selector = lambda: next(ids)  # noqa: E731
    with domain_coordinator.domain_id(selector=selector) as domain:
        clear_port_files(domain)
        yield domain


@contextmanager
def own_domain(preferred=None):
    """local_domain, set in os.environ (ROS_DOMAIN_ID, shared-memory-only DDS) while held."""
    os.environ['FASTDDS_BUILTIN_TRANSPORTS'] = 'SHM'
    with local_domain(preferred) as domain:
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        yield domain


def main() -> None:
    """Print a reserved domain id, hold it until standard input closes."""
    with local_domain(SCRIPT_DOMAINS) as domain:
        print(domain, flush=True)
        sys.stdin.read()


if __name__ == '__main__':
    main()

"""Point the ROS wheels' exported CMake files at this interpreter's include paths.

The ros-jazzy-* wheels were built with a Python at /opt/python/cp311-cp311 and name
its include directories in their exported CMake targets; an interface package that
depends on a message package then fails to configure. This rewrites those paths
to the venv's own Python and numpy include directories. Running it again is a no-op.
"""

import pathlib
import sys
import sysconfig

import numpy

WHEEL_PYTHON_INCLUDE = '/opt/python/cp311-cp311/include/python3.11'
WHEEL_NUMPY_INCLUDE = '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include'


def repair(prefix: pathlib.Path) -> int:
    """Rewrite every .cmake file under prefix/share; return how many changed."""
    replacements = {
        WHEEL_NUMPY_INCLUDE: numpy.get_include(),
        WHEEL_PYTHON_INCLUDE: sysconfig.get_paths()['include'],
    }
    changed = 0
    for path in (prefix / 'share').rglob('*.cmake'):
        text = path.read_text()
        repaired = text
        for wrong, right in replacements.items():
            repaired = repaired.replace(wrong, right)
        if repaired != text:
            path.write_text(repaired)
            changed += 1
    return changed


if __name__ == '__main__':
    count = repair(pathlib.Path(sys.argv[1]))
    print(f'[setup] {count} CMake files repaired')

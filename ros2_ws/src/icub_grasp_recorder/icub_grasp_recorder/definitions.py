"""Complete message definitions and type hashes of installed ROS 2 interfaces.

A bag carries, per topic, the ``ros2msg`` text of its type with every field type's
definition after it, as rosbag2 writes it (rosbag2's docs/message_definition_encoding.md):
the top-level .msg first, then each dependency once, behind a line of 80 ``=`` and
``MSG: <package>/msg/<Type>``. The texts are read from the installed share folders
found through the ament index, the same files rosbag2 reads; no rclpy is needed.

Action topics have no .msg file: ``<A>_FeedbackMessage`` (the feedback topic's type) is
a goal id and the ``<A>_Feedback`` section of the .action file, as rosidl generates it.
"""

import functools
import json
import pathlib
import re

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

SEPARATOR = '=' * 80
PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
_ACTION_PARTS = {'_Goal': 0, '_Result': 1, '_Feedback': 2}
_TYPE_NAME = re.compile(r'^([A-Za-z][\w]*)/(msg|action|srv)/([A-Za-z][\w]*)$')


class DefinitionError(LookupError):
    """A type whose definition is not installed (or not a message type)."""


def split_type(type_name: str) -> tuple[str, str, str]:
    """(package, kind, name) of 'package/kind/Name'; DefinitionError if malformed."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise DefinitionError(f'{type_name!r} is not a type name like package/msg/Name')
    return match.group(1), match.group(2), match.group(3)


def _share(package: str) -> pathlib.Path:
    try:
        return pathlib.Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError) as error:
        raise DefinitionError(f'package {package!r} is not installed: {error}') from error


def _read(path: pathlib.Path, type_name: str) -> str:
    try:
        return path.read_text()
    except OSError as error:
        raise DefinitionError(f'no definition of {type_name}: {error}') from error


@functools.lru_cache(maxsize=None)
def own_text(type_name: str) -> str:
    """The .msg text of one type alone (for an action part, its section of the .action)."""
    package, kind, name = split_type(type_name)
    if kind == 'msg':
        return _read(_share(package) / 'msg' / f'{name}.msg', type_name)
    if kind == 'action':
        if name.endswith('_FeedbackMessage'):
            action = name[:-len('_FeedbackMessage')]
            return (f'unique_identifier_msgs/UUID goal_id\n'
                    f'{package}/action/{action}_Feedback feedback\n')
        for suffix, index in _ACTION_PARTS.items():
            if name.endswith(suffix):
                action = name[:-len(suffix)]
                text = _read(_share(package) / 'action' / f'{action}.action', type_name)
                return _sections(text)[index]
    raise DefinitionError(f'{type_name} is not a message type with a definition')


def _sections(text: str) -> list[str]:
    """The parts of an .action or .srv text between its '---' lines."""
    parts, current = [], []
    for line in text.splitlines(keepends=True):
        if line.strip() == '---':
            parts.append(''.join(current))
            current = []
        else:
            current.append(line)
    parts.append(''.join(current))
    return parts


def field_types(text: str, package: str) -> list[str]:
    """Full names of the non-primitive field types of a .msg text, in order of appearance.

    A bare name refers to the same package (``FingerContact`` in icub_grasp_interfaces);
    ``pkg/Name`` to ``pkg/msg/Name``; array and bound suffixes are dropped.
    """
    found = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        token = line.split()[0]
        token = re.sub(r'\[[^\]]*\]$', '', token)
        token = re.sub(r'<=\d+$', '', token)
        if token in PRIMITIVES:
            continue
        if token.count('/') == 2:
            full = token
        elif '/' in token:
            dependency_package, name = token.split('/')
            full = f'{dependency_package}/msg/{name}'
        elif token == 'Header':
            full = 'std_msgs/msg/Header'
        else:
            full = f'{package}/msg/{token}'
        if full not in found:
            found.append(full)
    return found


@functools.lru_cache(maxsize=None)
def _dependency_order(type_name: str) -> tuple[str, ...]:
    """The type and every type its fields need, depth first, each once."""
    order = []

    def visit(name: str) -> None:
        if name in order:
            return
        order.append(name)
        package = split_type(name)[0]
        for dependency in field_types(own_text(name), package):
            visit(dependency)

    visit(type_name)
    return tuple(order)


def complete_definition(type_name: str) -> str:
    """The ros2msg text of type_name as rosbag2 stores it (see the module docstring)."""
    names = _dependency_order(type_name)
    parts = [own_text(names[0]).rstrip('\n')]
    for name in names[1:]:
        parts.append(f'{SEPARATOR}\nMSG: {name}\n{own_text(name).rstrip(chr(10))}')
    return '\n'.join(parts) + '\n'


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash rosidl installed for type_name ('' if none)."""
    package, kind, name = split_type(type_name)
    interface = name
    if kind == 'action':
        for suffix in ('_FeedbackMessage', *_ACTION_PARTS):
            if name.endswith(suffix):
                interface = name[:-len(suffix)]
                break
    path = _share(package) / kind / f'{interface}.json'
    try:
        hashes = json.loads(path.read_text())['type_hashes']
    except (OSError, ValueError, KeyError):
        return ''
    return next((h['hash_string'] for h in hashes if h['type_name'] == type_name), '')

"""A node's parameters described once: a dataclass whose fields are its ROS parameters (no rclpy).

Each field is made with ``parameter(default, description, unit=..., ...)``; its type
annotation gives the ROS type (``bool``, ``int``, ``float``, ``str``, ``tuple[float, ...]``,
``tuple[int, ...]``, ``tuple[str, ...]``, or a ``dict[str, ...]`` of one of those that
``per_key`` spreads over one parameter ``<name>.<key>`` per key of its default). From the
same fields ``icub_node_runner.parameters`` declares the node's parameters (description
with the unit, ranges, read-only) and the dataclass's own ``__post_init__`` validates them
by calling ``check_fields`` before the core's own checks, so a value is judged the same
whether it comes from a start-up file, a live ``ros2 param set`` or a unit test.

Example::

    @dataclass(frozen=True)
    class Pacing:
        real_time_factor: float = parameter(1.0, 'sim seconds per wall second', range=(0, 1e3))
        lockstep_timeout_s: float = parameter(1.0, 'wall time to wait', unit='s', gt=0.0)

        def __post_init__(self):
            check_fields(self)

    Pacing(**{'lockstep_timeout_s': 0.0})  # ValueError: lockstep_timeout_s must be > 0, got 0.0

Bounds: ``gt`` / ``ge`` / ``le`` apply to a number or to every element of an array; a
closed ``range=(low, high)`` is also declared to ROS (FloatingPointRange, IntegerRange).
One-sided bounds are the core's alone: a ROS range needs both ends, and rclpy's refusal
would not say which rule a value broke. Every float must be finite.
"""

import array
from collections.abc import Mapping
import dataclasses
import functools
import math
import typing

_KEY = 'icub_node_runner.parameter'
_SCALAR_TYPES = (bool, int, float, str)


@dataclasses.dataclass(frozen=True)
class ParameterInfo:
    """What the field metadata says about one parameter."""

    description: str
    unit: str = ''
    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    declare_range: bool = False     # declare [ge, le] to ROS as well
    length: int | None = None       # arrays: exactly this many elements
    choices: tuple | None = None    # strings: one of these
    live: bool = True               # False: read-only (read at start-up only)
    name: str | None = None         # the ROS name when it differs from the field's
    per_key: bool = False           # dict field: one parameter '<name>.<key>' per key
    rule: str | None = None         # the bounds in words, for the refusal's text


def parameter(default=dataclasses.MISSING, description: str = '', *,
              default_factory=dataclasses.MISSING, unit: str = '', range=None,
              gt=None, ge=None, le=None, length=None, choices=None, live: bool = True,
              name: str | None = None, per_key: bool = False, rule: str | None = None):
    """A dataclass field that is a node parameter (see the module docstring)."""
    if not description:
        raise ValueError('a parameter needs a description')
    if range is not None:
        ge, le = range
    info = ParameterInfo(description=description, unit=unit, gt=gt, ge=ge, le=le,
                         declare_range=range is not None, length=length,
                         choices=tuple(choices) if choices is not None else None, live=live,
                         name=name, per_key=per_key, rule=rule)
    if isinstance(default, (list, dict)):
        raise TypeError('use a tuple or default_factory for an array or dict default')
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata={_KEY: info})


@dataclasses.dataclass(frozen=True)
class Spec:
    """One ROS parameter of a schema."""

    name: str                       # ROS name
    field: str                      # dataclass field
    key: str | None                 # per_key: the dict key
    kind: type                      # bool, int, float or str (element type of an array)
    array: bool
    default: typing.Any             # the ROS value: a list for an array
    info: ParameterInfo

    @property
    def description(self) -> str:
        """The description with its unit and bounds, as ROS shows it."""
        text = self.info.description
        if self.key is not None:
            text = f'{text}: {self.key}'
        if self.info.unit:
            text = f'{self.info.unit}: {text}'
        info = self.info
        if info.ge is not None and info.le is not None:
            bounds = [f'in [{info.ge:g}, {info.le:g}]']
        else:
            bounds = [f'{sign} {value:g}' for sign, value in
                      (('>=', info.ge), ('<=', info.le)) if value is not None]
        if info.gt is not None:
            bounds.insert(0, f'> {info.gt:g}')
        if self.info.choices:
            bounds.append('one of ' + ', '.join(self.info.choices))
        if self.info.length is not None:
            bounds.append(f'{self.info.length} values')
        return f'{text} ({"; ".join(bounds)})' if bounds else text


def _kind_of(annotation) -> tuple[type, bool, bool]:
    """(element type, array, per-key dict) of a field's annotation."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    per_key = origin is dict
    if per_key:
        annotation = args[1]
        origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is tuple and args and args[0] in _SCALAR_TYPES:
        return args[0], True, per_key
    if annotation in _SCALAR_TYPES:
        return annotation, False, per_key
    raise TypeError(f'no ROS parameter type for {annotation!r}')


def _field_default(field: dataclasses.Field):
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    raise TypeError(f'parameter {field.name} has no default')


@functools.cache
def specs(cls) -> dict[str, Spec]:
    """The schema's parameters by ROS name, in field order (do not change the result)."""
    hints = typing.get_type_hints(cls)
    result = {}
    for field in dataclasses.fields(cls):
        info = field.metadata.get(_KEY)
        if info is None:
            continue
        kind, array, per_key = _kind_of(hints[field.name])
        if per_key != info.per_key:
            raise TypeError(f'{field.name}: per_key goes with a dict annotation')
        name = info.name or field.name
        default = _field_default(field)
        items = default.items() if per_key else [(None, default)]
        for key, value in items:
            ros_name = name if key is None else f'{name}.{key}'
            result[ros_name] = Spec(ros_name, field.name, key, kind, array,
                                    list(value) if array else value, info)
    return result


def _type_error(spec: Spec, value) -> str | None:
    """Why value is not of the parameter's ROS type, or None."""
    def fits(item):
        if spec.kind is float:
            return isinstance(item, float)
        if spec.kind is int:
            return isinstance(item, int) and not isinstance(item, bool)
        return isinstance(item, spec.kind)
    noun = {bool: 'bool', int: 'integer', float: 'float', str: 'string'}[spec.kind]
    if spec.array:
        # rclpy gives a double or integer array as an array.array.
        ok = isinstance(value, (list, tuple, array.array)) and all(fits(i) for i in value)
        wanted = f'a list of {noun}s'
    else:
        ok = fits(value)
        wanted = f'an {noun}' if noun == 'integer' else f'a {noun}'
    return None if ok else f'{spec.name} must be {wanted}, got {value!r}'


def _bound_error(spec: Spec, value) -> str | None:
    """Why value breaks the parameter's bounds, length or choices, or None."""
    reason = _bound_reason(spec, value)
    if reason and spec.info.rule:
        shown = list(value) if spec.array else value
        return f'{spec.name} must be {spec.info.rule}, got {shown}'
    return reason


def _bound_reason(spec: Spec, value) -> str | None:
    info = spec.info
    items = list(value) if spec.array else [value]
    shown = list(value) if spec.array else value
    if spec.array and info.length is not None and len(items) != info.length:
        return f'{spec.name} must have {info.length} values, got {shown}'
    if info.choices is not None and any(item not in info.choices for item in items):
        return f'{spec.name} must be one of {", ".join(info.choices)}, got {shown!r}'
    if spec.kind is float and not all(math.isfinite(item) for item in items):
        return f'{spec.name} must be finite, got {shown}'
    if spec.kind in (int, float):
        if info.ge is not None and info.le is not None and \
                not all(info.ge <= item <= info.le for item in items):
            return f'{spec.name} must be in [{info.ge:g}, {info.le:g}], got {shown}'
        for sign, bound, ok in (('>', info.gt, lambda item, b: item > b),
                                ('>=', info.ge, lambda item, b: item >= b),
                                ('<=', info.le, lambda item, b: item <= b)):
            if bound is not None and not all(ok(item, bound) for item in items):
                return f'{spec.name} must be {sign} {bound:g}, got {shown}'
    return None


def to_values(instance) -> dict[str, typing.Any]:
    """The ROS values of a schema instance by ROS name (arrays as lists)."""
    values = {}
    for spec in specs(type(instance)).values():
        value = getattr(instance, spec.field)
        if spec.key is not None:
            value = value[spec.key]
        values[spec.name] = list(value) if spec.array else value
    return values


def check_fields(instance) -> None:
    """ValueError naming the first parameter whose value breaks its bounds.

    Call it first in the schema's ``__post_init__``; it checks values, not types (a
    Python caller may pass an int for a float; ``from_values`` checks ROS types).
    """
    for spec, value in zip(specs(type(instance)).values(), to_values(instance).values()):
        reason = _bound_error(spec, value)
        if reason:
            raise ValueError(reason)


def from_values(cls, values: Mapping[str, typing.Any], base=None):
    """A schema instance from ROS values by name (others from base, or the defaults).

    ValueError naming the parameter for an unknown name, a wrong type or a bad value
    (the last from the class's own ``__post_init__``).
    """
    table = specs(cls)
    merged = to_values(base) if base is not None else {n: s.default for n, s in table.items()}
    for name, value in values.items():
        if name not in table:
            raise ValueError(f'unknown parameter {name}')
        reason = _type_error(table[name], value)
        if reason:
            raise ValueError(reason)
        merged[name] = value
    fields = {}
    for name, spec in table.items():
        value = tuple(merged[name]) if spec.array else merged[name]
        if spec.key is None:
            fields[spec.field] = value
        else:
            fields.setdefault(spec.field, {})[spec.key] = value
    return cls(**fields)


def flatten(document: Mapping, prefix: str = '') -> dict[str, typing.Any]:
    """A parameter file's nested ``ros__parameters`` mapping as dotted ROS names."""
    flat = {}
    for key, value in document.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def shared_fields(instance, target_cls) -> dict[str, typing.Any]:
    """The instance's field values that ``target_cls`` has fields of the same name for.

    A core config built as ``Config(**shared_fields(parameters, Config))`` takes every
    parameter named like one of its fields, so deleting the parameter takes one edit.
    """
    names = {field.name for field in dataclasses.fields(target_cls)}
    return {field.name: getattr(instance, field.name) for field in dataclasses.fields(instance)
            if field.name in names}

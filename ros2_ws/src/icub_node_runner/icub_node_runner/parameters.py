"""A node's ROS parameters declared from its schema (``icub_hand_description.schema``).

``declare(node, Schema)`` declares one parameter per schema entry (description with
unit and bounds, a FloatingPointRange or IntegerRange for a closed ``range``,
read-only unless ``live``) and returns the schema instance built from the values,
which the schema's ``__post_init__`` validated: a ValueError there ends a node that
``run_node`` started with exit code 2. ``on_change(node, Schema, current, apply)``
then validates a live change through the same core code and hands the new instance
to ``apply``; a ValueError or a reason ``apply`` returns refuses the change.
"""

from typing import Callable, TypeVar

from icub_hand_description import schema
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter

T = TypeVar('T')

_ARRAY_TYPES = {float: Parameter.Type.DOUBLE_ARRAY, int: Parameter.Type.INTEGER_ARRAY,
                str: Parameter.Type.STRING_ARRAY, bool: Parameter.Type.BOOL_ARRAY}


def descriptor(spec: schema.Spec) -> ParameterDescriptor:
    """The ROS descriptor of one schema parameter."""
    result = ParameterDescriptor(description=spec.description, read_only=not spec.info.live)
    if spec.info.declare_range:
        if spec.kind is float:
            result.floating_point_range = [FloatingPointRange(
                from_value=float(spec.info.ge), to_value=float(spec.info.le))]
        elif spec.kind is int:
            result.integer_range = [IntegerRange(
                from_value=int(spec.info.ge), to_value=int(spec.info.le), step=1)]
    return result


def declare(node: Node, cls: type[T]) -> T:
    """Declare the schema's parameters on node; the validated instance of their values."""
    table = schema.specs(cls)
    values = {}
    for name, spec in table.items():
        # An empty array has no type rclpy could infer: declare the type, no value.
        default = _ARRAY_TYPES[spec.kind] if spec.array and not spec.default else spec.default
        value = node.declare_parameter(name, default, descriptor(spec)).value
        if value is not None:
            values[name] = value
    return schema.from_values(cls, values)


def on_change(node: Node, cls: type[T], current: Callable[[], T],
              apply: Callable[[T], str | None]) -> None:
    """Validate live changes of the schema's parameters in the core, then apply them.

    ``current()`` is the instance in use; ``apply(new)`` takes the validated new one
    and returns None, or the reason it cannot (or raises ValueError): the change is
    then refused with that reason.
    """
    names = set(schema.specs(cls))

    def callback(parameters: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in parameters if p.name in names}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            reason = apply(schema.from_values(cls, changes, base=current()))
        except ValueError as error:
            reason = str(error)
        return SetParametersResult(successful=reason is None, reason=reason or '')

    node.add_on_set_parameters_callback(callback)

"""icub_node_runner.parameters: a schema declared on a node, its live changes validated by it."""

from dataclasses import dataclass

from icub_hand_description.schema import check_fields, parameter
from icub_node_runner.parameters import declare, on_change
import pytest
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter


@dataclass(frozen=True)
class Probe:
    rate_hz: float = parameter(50.0, 'loop rate', unit='Hz', gt=0.0, live=False)
    factor: float = parameter(1.0, 'speed-up', range=(0.0, 10.0))
    samples: int = parameter(2, 'samples', range=(1, 9))
    posture: tuple[float, ...] = parameter((), 'posture; empty = none', unit='rad')
    pid_kp: float = parameter(0.5, 'gain', name='pid.kp', ge=0.0)
    gains: dict[str, float] = parameter(default_factory=lambda: {'x': 1.0},
                                        description='gain per axis', per_key=True, gt=0.0)

    def __post_init__(self):
        check_fields(self)
        if self.factor > 5.0 and self.samples > 4:
            raise ValueError('factor > 5 takes at most 4 samples')


@pytest.fixture
def probe_node(ros_domain, request):
    def make(overrides=()):
        node = Node('parameters_probe', parameter_overrides=list(overrides))
        request.addfinalizer(node.destroy_node)
        return node
    return make


def test_declared_with_descriptions_ranges_and_read_only(probe_node):
    node = probe_node()
    values = declare(node, Probe)
    assert values == Probe()
    names = ['rate_hz', 'factor', 'samples', 'posture', 'pid.kp', 'gains.x']
    assert all(node.has_parameter(name) for name in names)
    rate, factor, samples = node.describe_parameters(['rate_hz', 'factor', 'samples'])
    assert rate.description == 'Hz: loop rate (> 0)' and rate.read_only
    assert not rate.floating_point_range
    assert (factor.floating_point_range[0].from_value,
            factor.floating_point_range[0].to_value) == (0.0, 10.0)
    assert (samples.integer_range[0].from_value, samples.integer_range[0].to_value) == (1, 9)
    assert not factor.read_only
    # Declared by type (an empty list has none rclpy could infer), no value: the default.
    assert node.describe_parameter('posture').type == Parameter.Type.DOUBLE_ARRAY.value


def test_start_up_values_are_built_and_validated(probe_node):
    node = probe_node([Parameter('pid.kp', value=0.25), Parameter('posture', value=[0.1, 0.2]),
                       Parameter('gains.x', value=3.0)])
    values = declare(node, Probe)
    assert values.pid_kp == 0.25 and values.posture == (0.1, 0.2) and values.gains == {'x': 3.0}
    with pytest.raises(ValueError, match=r'^rate_hz must be > 0, got 0.0$'):
        declare(probe_node([Parameter('rate_hz', value=0.0)]), Probe)


def test_a_wrong_type_at_start_up_is_a_parameter_exception(probe_node):
    with pytest.raises(ParameterException):
        declare(probe_node([Parameter('factor', value=2)]), Probe)


def test_live_changes_go_through_the_schema(probe_node):
    node = probe_node()
    current = [declare(node, Probe)]
    applied = []

    def apply(new):
        if new.pid_kp == 0.75:
            return 'the probe refuses 0.75'
        applied.append(new)
        current[0] = new
        return None

    on_change(node, Probe, lambda: current[0], apply)
    results = node.set_parameters([
        Parameter('factor', value=6.0), Parameter('pid.kp', value=-1.0),
        Parameter('pid.kp', value=0.75), Parameter('gains.x', value=2.0),
        Parameter('rate_hz', value=10.0), Parameter('samples', value=5),
        Parameter('samples', value=20)])
    assert [r.successful for r in results] == [True, False, False, True, False, False, False]
    assert results[1].reason == 'pid.kp must be >= 0, got -1.0'
    assert results[2].reason == 'the probe refuses 0.75'
    assert 'read-only' in results[4].reason
    assert results[5].reason == 'factor > 5 takes at most 4 samples'
    assert 'out of range' in results[6].reason         # rclpy's own check of the range
    assert current[0] == Probe(factor=6.0, gains={'x': 2.0}) and len(applied) == 2
    assert node.get_parameter('pid.kp').value == 0.5

import array
from dataclasses import dataclass, field

import pytest

from icub_hand_description.schema import check_fields, flatten, from_values, parameter, specs, \
    to_values


@dataclass(frozen=True)
class Example:
    rate_hz: float = parameter(50.0, 'loop rate', unit='Hz', gt=0.0, live=False)
    factor: float = parameter(1.0, 'speed-up', range=(0.0, 10.0))
    samples: int = parameter(2, 'samples to wait', ge=1)
    mode: str = parameter('a', 'the mode', choices=('a', 'b'))
    error_m: tuple[float, ...] = parameter((0.0, 0.0), 'half-widths', unit='m', length=2,
                                           ge=0.0, rule='2 half-widths >= 0 m')
    posture: tuple[float, ...] = parameter((), 'posture; empty = none', unit='rad')
    pid_kp: float = parameter(0.5, 'gain', name='pid.kp', ge=0.0)
    gains: dict[str, float] = parameter(default_factory=lambda: {'x': 1.0, 'y': 2.0},
                                        description='gain per axis', per_key=True, gt=0.0)
    not_a_parameter: int = field(default=7)

    def __post_init__(self):
        check_fields(self)
        if self.samples > 5 and self.mode == 'a':
            raise ValueError('mode a takes at most 5 samples')


def test_specs_list_every_ros_parameter_with_its_default_in_field_order():
    table = specs(Example)
    assert list(table) == ['rate_hz', 'factor', 'samples', 'mode', 'error_m', 'posture',
                           'pid.kp', 'gains.x', 'gains.y']
    assert table['error_m'].default == [0.0, 0.0] and table['error_m'].array
    assert table['gains.y'].default == 2.0 and table['gains.y'].field == 'gains'
    assert table['rate_hz'].description == 'Hz: loop rate (> 0)'
    assert table['factor'].description == 'speed-up (in [0, 10])'
    assert table['mode'].description == 'the mode (one of a, b)'
    assert table['gains.y'].description == 'gain per axis: y (> 0)'
    assert not table['rate_hz'].info.live and table['factor'].info.declare_range
    assert not table['samples'].info.declare_range


def test_from_values_takes_ros_names_and_folds_per_key_parameters():
    example = from_values(Example, {'pid.kp': 0.25, 'gains.y': 3.0, 'error_m': [0.1, 0.2]})
    assert example.pid_kp == 0.25 and example.gains == {'x': 1.0, 'y': 3.0}
    assert example.error_m == (0.1, 0.2)
    assert to_values(example)['gains.y'] == 3.0 and to_values(example)['error_m'] == [0.1, 0.2]
    assert from_values(Example, {'error_m': array.array('d', [0.1, 0.2])}).error_m == (0.1, 0.2)
    changed = from_values(Example, {'factor': 2.0}, base=example)
    assert changed.factor == 2.0 and changed.pid_kp == 0.25


@pytest.mark.parametrize('values, message', [
    ({'rate_hz': 0.0}, 'rate_hz must be > 0, got 0.0'),
    ({'rate_hz': float('nan')}, 'rate_hz must be finite, got nan'),
    ({'rate_hz': float('inf')}, 'rate_hz must be finite, got inf'),
    ({'factor': 10.5}, 'factor must be in [0, 10], got 10.5'),
    ({'samples': 0}, 'samples must be >= 1, got 0'),
    ({'mode': 'c'}, "mode must be one of a, b, got 'c'"),
    ({'error_m': [0.1, -0.1]}, 'error_m must be 2 half-widths >= 0 m, got [0.1, -0.1]'),
    ({'error_m': [0.1]}, 'error_m must be 2 half-widths >= 0 m, got [0.1]'),
    ({'gains.x': 0.0}, 'gains.x must be > 0, got 0.0'),
    ({'samples': 6}, 'mode a takes at most 5 samples'),
    ({'rate_hz': 50}, 'rate_hz must be a float, got 50'),
    ({'samples': 2.0}, 'samples must be an integer, got 2.0'),
    ({'samples': True}, 'samples must be an integer, got True'),
    ({'error_m': [0, 0]}, 'error_m must be a list of floats, got [0, 0]'),
    ({'mode': 1}, 'mode must be a string, got 1'),
    ({'unknown': 1.0}, 'unknown parameter unknown'),
    ({'gains.z': 1.0}, 'unknown parameter gains.z'),
])
def test_bad_values_raise_naming_the_parameter(values, message):
    with pytest.raises(ValueError) as error:
        from_values(Example, values)
    assert str(error.value) == message


def test_the_dataclass_validates_python_callers_too():
    with pytest.raises(ValueError, match=r'^factor must be in \[0, 10\], got -1$'):
        Example(factor=-1)
    assert Example(factor=3).factor == 3    # types are the ROS side's concern


def test_flatten_gives_dotted_names():
    assert flatten({'a': 1, 'pid': {'kp': 0.1, 'inner': {'x': [1.0]}}}) == {
        'a': 1, 'pid.kp': 0.1, 'pid.inner.x': [1.0]}


def test_mutable_defaults_are_refused():
    with pytest.raises(TypeError):
        parameter([1.0], 'a list')
    with pytest.raises(ValueError):
        parameter(1.0)

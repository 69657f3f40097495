"""Every node block of every package's config/*.yaml matches that node's parameter schema.

No ROS needed: each block's ``ros__parameters`` (nested names joined with dots, as
ROS does) is built into the node's schema dataclass, which refuses an unknown name,
a wrong type (an int where ROS declares a double) or a value out of bounds. A demo
file is loaded after each node's own file, so it is checked on top of that one.
"""

import pathlib

from icub_contact_evaluator.parameters import ContactEvaluatorParameters
from icub_grasp_controller.parameters import GraspControllerParameters
from icub_grasp_planner.parameters import PlannerParameters
from icub_grasp_recorder.parameters import FoxgloveBridgeParameters, RecorderParameters
from icub_hand_description.schema import flatten, from_values
from icub_hand_sim.parameters import HandSimParameters
import pytest
import yaml

SOURCES = pathlib.Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
SCHEMAS = {'hand_sim': HandSimParameters, 'contact_evaluator': ContactEvaluatorParameters,
           'grasp_controller': GraspControllerParameters, 'planner': PlannerParameters,
           'recorder': RecorderParameters, 'foxglove_bridge': FoxgloveBridgeParameters}
# Declared by rclpy itself on every node.
BUILT_IN = {'use_sim_time': bool}
# The files a node loads first (its own package's); the demos' files override them.
OWN_FILES = {'hand_sim': 'icub_hand_sim/config/hand_sim.yaml',
             'contact_evaluator': 'icub_contact_evaluator/config/contact_evaluator.yaml',
             'grasp_controller': 'icub_grasp_controller/config/grasp_controller.yaml',
             'planner': 'icub_grasp_planner/config/planner.yaml',
             'recorder': 'icub_grasp_recorder/config/recorder.yaml',
             'foxglove_bridge': 'icub_grasp_recorder/config/foxglove_bridge.yaml'}
FILES = sorted(SOURCES.glob('*/config/*.yaml'))


def node_blocks(path: pathlib.Path) -> dict[str, dict]:
    """Node name -> its parameters (dotted names) of one parameter file."""
    document = yaml.safe_load(path.read_text())
    assert isinstance(document, dict) and document, f'{path}: no node blocks'
    blocks = {}
    for node, block in document.items():
        assert node in SCHEMAS, f'{path}: unknown node {node!r}'
        assert set(block) == {'ros__parameters'}, f'{path}: {node} needs ros__parameters only'
        blocks[node] = flatten(block['ros__parameters'])
    return blocks


def schema_values(node: str, values: dict) -> dict:
    """values without rclpy's own parameters, whose types are checked here."""
    for name, kind in BUILT_IN.items():
        if name in values:
            assert isinstance(values[name], kind), f'{node}: {name} must be a {kind.__name__}'
    return {name: value for name, value in values.items() if name not in BUILT_IN}


def test_every_package_config_is_found():
    names = {str(path.relative_to(SOURCES)) for path in FILES}
    assert set(OWN_FILES.values()) <= names
    assert 'icub_grasp_demos/config/nodes_experiments.yaml' in names


@pytest.mark.parametrize('path', FILES, ids=lambda p: str(p.relative_to(SOURCES)))
def test_config_file_matches_the_node_schemas(path):
    for node, values in node_blocks(path).items():
        own = str(path.relative_to(SOURCES)) == OWN_FILES[node]
        base = {} if own else schema_values(node, node_blocks(SOURCES / OWN_FILES[node])[node])
        try:
            from_values(SCHEMAS[node], {**base, **schema_values(node, values)})
        except ValueError as error:
            pytest.fail(f'{path.relative_to(SOURCES)}: {node}: {error}')


@pytest.mark.parametrize('text, message', [
    ('hand_sim:\n  ros__parameters:\n    real_time_factr: 1.0\n',
     'unknown parameter real_time_factr'),
    ('hand_sim:\n  ros__parameters:\n    real_time_factor: 1\n',
     'real_time_factor must be a float, got 1'),
    ('grasp_controller:\n  ros__parameters:\n    force_pid:\n      ki: -0.1\n',
     'force_pid.ki must be >= 0, got -0.1'),
    ('grasp_controller:\n  ros__parameters:\n    baseline:\n      velocities:\n'
     '        r_hand_finger: 0.0\n', 'baseline.velocities.r_hand_finger must be > 0, got 0.0'),
    ('planner:\n  ros__parameters:\n    velocity_scale: 1.5\n',
     'velocity_scale must be in (0, 1], got 1.5'),
])
def test_a_bad_file_is_caught(tmp_path, text, message):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    (node, values), = node_blocks(path).items()
    with pytest.raises(ValueError) as error:
        from_values(SCHEMAS[node], values)
    assert str(error.value) == message

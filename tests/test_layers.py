"""Dependencies point one way: no module of a lower layer imports one of a higher layer.

The layers, lowest first (a module may import its own package and lower layers only):

0. interfaces and the description: messages, the hand, the object catalogue;
1. cores: the numeric modules of the simulator, planner, evaluator and controller,
   which never import rclpy;
2. infrastructure under the nodes: icub_node_runner (main loop, executor, readers,
   launcher, ROS domains);
3. nodes: the rclpy shells over the cores (the *_node modules and the planner's CLI
   client) and each package's own tests;
4. demos and tools: the clients of the node graph (icub_grasp_demos) and what
   watches it (icub_grasp_recorder: the ros2 bag recorder and the Foxglove bridge),
   with their tests.

Imports are read from the source with ast (nothing is imported), so the test needs no
ROS and takes well under a second.
"""

import ast
import pathlib

import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
DESCRIPTION, CORE, INFRASTRUCTURE, NODE, DEMO = range(5)
LAYER_NAMES = ('description', 'core', 'infrastructure', 'node', 'demo')
# Package -> the layer of its modules (the nodes' own modules: NODE_MODULES).
PACKAGE_LAYERS = {
    'icub_grasp_interfaces': DESCRIPTION,
    'icub_hand_description': DESCRIPTION,
    'icub_hand_sim': CORE,
    'icub_grasp_planner': CORE,
    'icub_contact_evaluator': CORE,
    'icub_grasp_controller': CORE,
    'icub_node_runner': INFRASTRUCTURE,
    'icub_grasp_demos': DEMO,
    'icub_grasp_recorder': DEMO,
}
NODE_MODULES = {
    'icub_hand_sim.hand_sim_node',
    'icub_grasp_planner.planner_node',
    'icub_grasp_planner.plan_client',
    'icub_contact_evaluator.contact_evaluator_node',
    'icub_grasp_controller.grasp_controller_node',
}
ROS_CLIENT_LIBRARIES = ('rclpy',)


def module_name(path: pathlib.Path) -> str:
    """The dotted name of a package module, or `<package>.test.<name>` for a test."""
    parts = path.relative_to(SRC).with_suffix('').parts
    package, rest = parts[0], parts[1:]
    if rest[0] == package:                       # <package>/<package>/...
        rest = rest[1:]
    if rest and rest[-1] == '__init__':
        rest = rest[:-1]
    return '.'.join((package,) + rest)


def layer(module: str) -> int:
    """The layer of a module of ros2_ws/src; a package's tests stand at its top layer."""
    package = module.split('.')[0]
    if package not in PACKAGE_LAYERS:
        raise KeyError(f'package {package} is in no layer: add it to PACKAGE_LAYERS')
    if module in NODE_MODULES or module.startswith(f'{package}.test'):
        return max(PACKAGE_LAYERS[package], NODE)
    return PACKAGE_LAYERS[package]


def imported_modules(path: pathlib.Path) -> list[tuple[int, str]]:
    """(line, module) of every absolute import in path; `from p import m` names p.m."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
            found += [(node.lineno, f'{node.module}.{alias.name}') for alias in node.names
                      if f'{node.module}.{alias.name}' in ALL_MODULES]
    return found


SOURCES = sorted(path for path in SRC.glob('*/**/*.py')
                 if 'build' not in path.relative_to(SRC).parts[1:2])
ALL_MODULES = {module_name(path) for path in SOURCES}


def test_every_package_and_node_module_is_in_the_map():
    packages = {path.relative_to(SRC).parts[0] for path in SOURCES}
    assert packages <= set(PACKAGE_LAYERS), packages - set(PACKAGE_LAYERS)
    assert NODE_MODULES <= ALL_MODULES, NODE_MODULES - ALL_MODULES
    assert len(SOURCES) > 50                     # the walk found the tree


@pytest.mark.parametrize('path', SOURCES, ids=lambda path: str(path.relative_to(SRC)))
def test_imports_point_down(path):
    importer = module_name(path)
    wrong = []
    for line, module in imported_modules(path):
        package = module.split('.')[0]
        if package == importer.split('.')[0]:
            continue                             # within a package: its own business
        if package in ROS_CLIENT_LIBRARIES and layer(importer) <= CORE:
            wrong.append(f'line {line}: {module} (a {LAYER_NAMES[layer(importer)]} module '
                         'never touches rclpy)')
        if not package.startswith('icub_'):
            continue
        # Across packages strictly downward: cores do not import each other either.
        if layer(module) >= layer(importer):
            wrong.append(f'line {line}: {module} ({LAYER_NAMES[layer(module)]}) from a '
                         f'{LAYER_NAMES[layer(importer)]} module')
    assert not wrong, f'{importer}: ' + '; '.join(wrong)


def test_the_walk_sees_each_kind_of_import(tmp_path, monkeypatch):
    probe = tmp_path / 'probe.py'
    probe.write_text('import rclpy.node\nfrom icub_grasp_planner import objects\n'
                     'from icub_hand_description import load_hand\nfrom . import x\n')
    monkeypatch.setitem(globals(), 'ALL_MODULES', ALL_MODULES | {'icub_grasp_planner.objects'})
    assert imported_modules(probe) == [
        (1, 'rclpy.node'), (2, 'icub_grasp_planner'), (2, 'icub_grasp_planner.objects'),
        (3, 'icub_hand_description')]
    assert layer('icub_grasp_planner.objects') == CORE
    assert layer('icub_grasp_planner.planner_node') == NODE
    assert layer('icub_grasp_planner.test.test_objects') == NODE
    assert layer('icub_grasp_demos.test.test_hanoi') == DEMO
    with pytest.raises(KeyError, match='add it to PACKAGE_LAYERS'):
        layer('icub_new_package.core')


# The demos are clients of the node graph: of the simulator they may know only its
# topics, services and parameters, so that they run against a real iCub driver too.
SIMULATOR_PACKAGES = ('icub_hand_sim',)


@pytest.mark.xfail(strict=True, reason='the demos time the stand-in arm with '
                   'icub_hand_sim.arm_motion.travel_time until hand_sim reports its arrival')
def test_the_demos_know_the_simulator_only_by_its_interface():
    wrong = [f'{module_name(path)} line {line}: {module}'
             for path in SOURCES if module_name(path).startswith('icub_grasp_demos')
             for line, module in imported_modules(path)
             if module.split('.')[0] in SIMULATOR_PACKAGES]
    assert not wrong, wrong

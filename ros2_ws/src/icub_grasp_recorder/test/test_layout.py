import json
import pathlib

from icub_grasp_recorder.scene import SCENE_TOPICS
import yaml

PACKAGE = pathlib.Path(__file__).resolve().parents[1]
LAYOUT = json.loads((PACKAGE / 'foxglove' / 'icub_grasp_layout.json').read_text())


def _recorded_topics():
    config = yaml.safe_load((PACKAGE / 'config' / 'recorder.yaml').read_text())
    return set(config['recorder']['ros__parameters']['topics'])


def _layout_topics():
    topics = set()
    for panel in LAYOUT['configById'].values():
        topics |= set(panel.get('topics', {}))
        paths = [p['value'] for p in panel.get('paths', [])]
        paths += [panel['topicPath']] if 'topicPath' in panel else []
        topics |= {path.split('.', 1)[0] for path in paths}
    return topics


def test_every_panel_of_the_layout_is_placed_and_configured():
    def leaves(node):
        if isinstance(node, str):
            return [node]
        return leaves(node['first']) + leaves(node['second'])

    assert sorted(leaves(LAYOUT['layout'])) == sorted(LAYOUT['configById'])


def test_the_layout_shows_only_topics_the_bridge_serves():
    served = _recorded_topics() | set(SCENE_TOPICS.values())
    assert _layout_topics() <= served, _layout_topics() - served
    assert {'/scene/hand', '/scene/taxels', '/hand/contacts',
            '/execute_grasp/_action/feedback'} <= _layout_topics()

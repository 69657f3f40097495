"""The Hanoi player's procedure against a stand-in for the node graph (no ROS graph)."""

import json

from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_planner.objects import preset
import numpy as np
from trajectory_msgs.msg import JointTrajectoryPoint

from icub_grasp_demos.grasping import (grasp_palm_pose, GraspSettings, Grasper,
                                       nominal_object_in_palm, scene_object)
from icub_grasp_demos.hanoi_player import parse_args, play
from icub_grasp_demos.poses import object_in_palm, Pose

FINGERS = ('thumb', 'index', 'middle')


class FakeGraph:
    """Blocks that stay where they are put, ride in a closed hand and fall when it opens."""

    def __init__(self, grasp_reach=0.02, drop_on_carry=False, lockstep=True, late=0.0,
                 paused=False, free_until=0.0):
        self.lockstep = lockstep
        self.free_until = free_until    # hand_sim's free_run_until_s
        self.paused = paused            # hand_sim's paused
        self.late = late            # s of sim time the client reacts late to a hold's end
        self.grasped_at = None
        self.palm_command = None
        self.poses: dict[str, Pose] = {}
        self.sizes: dict[str, tuple] = {}
        self.held: tuple[str, Pose] | None = None
        self.time = 0.0
        self.recording = None
        self.grasp_reach = grasp_reach
        self.drop_on_carry = drop_on_carry
        self.snapshots = []
        self.calls = []             # open signals, scene changes, palm commands, free runs

    # The parts of NodeClient the demos use.
    def wait_ready(self, timeout):
        pass

    def wait_for_subscribers(self):
        pass

    def parameters(self, node, names):
        values = {'base_linear_speed': 0.2, 'base_linear_acceleration': 1.0,
                  'base_angular_acceleration': 5.0, 'position_error_m': [0.0, 0.0, 0.0],
                  'initial_base_position': [0.0, 0.0, 0.15], 'base_angular_speed': 1.0,
                  'initial_base_orientation': [1.0, 0.0, 0.0, 0.0], 'lockstep': self.lockstep,
                  'paused': self.paused, 'free_run_until_s': self.free_until}
        return {name: values[name] for name in names}

    def set_parameters(self, node, values):
        assert node == 'hand_sim' and set(values) <= {'paused', 'free_run_until_s'}
        if 'paused' in values:
            self.paused = values['paused']
            self.calls.append('paused' if self.paused else 'resumed')
        if 'free_run_until_s' in values:
            self.free_until = values['free_run_until_s']
            self.calls.append('free run' if self.free_until > self.time else 'lockstep')

    def now(self):
        return self.time

    def _controller_acts(self):
        # The open, touch and grasp act on every period's contacts: only in lockstep.
        assert not self.lockstep or self.time >= self.free_until, 'hand_sim runs free'
        assert not self.paused, 'hand_sim is paused'

    def set_scene(self, objects, seed=0):
        self.calls.append('set_scene')
        self.poses = {o.id: Pose.of([o.pose.position.x, o.pose.position.y, o.pose.position.z])
                      for o in objects}
        self.sizes = {o.id: (o.size.x, o.size.z) for o in objects}
        self.held, self.palm_command = None, None

    def sleep(self, duration, wall_timeout=60.0):
        assert not self.paused, 'hand_sim is paused: sim time stands still'
        for _ in range(max(1, round(duration / 0.02))):     # a sample per control period
            self.time += 0.02
            if self.recording is not None:
                self.recording.append((self.time, self.palm_command, dict(self.poses)))

    def wait_palm_settled(self, target, tolerance, turn_tolerance, settle, wall_timeout=30.0):
        self.sleep(settle)          # a perfect arm: there when its travel time is over
        return self.time

    def object_poses(self, wall_timeout=10.0):
        return dict(self.poses)

    def scene_poses(self, wall_timeout=10.0):
        return self.palm_command, dict(self.poses)     # a perfect arm

    def command_palm(self, pose):
        self.calls.append(f'palm z {pose.position[2]:.3f}')
        self.palm_command = pose
        if self.held and self.drop_on_carry and \
                np.linalg.norm(pose.position[:2] - self.grasped_at) > 0.05:
            self._release()             # where it was: the arm leaves without it
        if self.held:
            name, relation = self.held
            self.poses[name] = pose.compose(relation)

    def plan(self, goal, timeout):
        self.calls.append('plan')
        result = PlanGrasp.Result(error_code=PlanGrasp.Result.SUCCESS, piope_coverage=1.0,
                                  planning_time=1.5, finger_names=list(FINGERS))
        result.trajectory.points = [JointTrajectoryPoint(positions=[0.0] * 8)]
        result.required_piope = goal.required_piope
        return result

    def execute(self, goal, timeout):
        self._controller_acts()
        def miss(name):     # distance m from where the fingers close on this block
            reach = self.palm_command.compose(nominal_object_in_palm(preset(name)))
            return np.linalg.norm(self.poses[name].position - reach.position)

        name = min(self.poses, key=miss)
        if miss(name) > self.grasp_reach:
            return ExecuteGrasp.Result(success=False, message='nothing to grasp')
        self.held = (name, object_in_palm(self.palm_command, self.poses[name]))
        self.grasped_at = self.palm_command.position[:2]
        self.calls.append('holds')
        return ExecuteGrasp.Result(success=True, message='HOLD reached')

    def _release(self):
        name, _ = self.held
        self.held = None
        pose = self.poses[name]
        width, height = self.sizes[name]
        support = 0.0
        for other, other_pose in self.poses.items():
            overlap = np.linalg.norm(other_pose.position[:2] - pose.position[:2]) < width / 2
            top = other_pose.position[2] + self.sizes[other][1] / 2
            if other != name and overlap and top <= pose.position[2]:
                support = max(support, top)
        self.poses[name] = Pose.of([*pose.position[:2], support + height / 2])

    def open_hand(self):
        return self.wait_open(self.start_open())

    def start_open(self):
        self._controller_acts()
        self.calls.append('start_open')
        if self.held:
            self._release()
        return 'opening'

    def wait_open(self, opening):
        self.calls.append(f'wait_open {opening}')
        return 'opened'

    def fingers_in_contact(self):
        return FINGERS if self.held else ()

    def joint_positions(self):
        return {}

    def record_poses(self, duration, start=None, wall_timeout=60.0):
        self.recording = []
        start = self.time if start is None else start
        self.sleep(start + duration - self.time)
        samples, self.recording = self.recording, None
        self.time += self.late
        return start, samples

    def save_snapshot(self, path, width=640, height=480, camera=''):
        self.snapshots.append(path)


def test_a_game_of_four_blocks_moves_the_tower(tmp_path, capsys):
    graph = FakeGraph()
    assert play(graph, parse_args(['--results', str(tmp_path)])) == 0
    data = json.loads((tmp_path / 'hanoi.json').read_text())
    assert data['success'] and data['placed'] == 15
    assert [m['from_cache'] for m in data['moves'][:4]] == [False, False, True, False]
    assert all(m['placement_error_mm'] < 4.0 for m in data['moves'])
    np.testing.assert_allclose([graph.poses[f'hanoi_{i}'].position[1] for i in (1, 2, 3, 4)],
                               0.13, atol=0.004)
    heights = [graph.poses[f'hanoi_{i}'].position[2] for i in (4, 3, 2, 1)]
    np.testing.assert_allclose(heights, [0.015, 0.045, 0.075, 0.105], atol=1e-9)
    assert len(graph.snapshots) == 3
    output = capsys.readouterr().out
    assert output.count('[hanoi] game 1 move') == 15
    assert (tmp_path / 'report.md').read_text().startswith('# Towers of Hanoi: 15/15')


def _grasper_with_one_block(graph, hold_time):
    """A Grasper on graph, and hanoi_1 set alone on the table: (grasper, preset, true pose)."""
    grasper = Grasper(graph, GraspSettings(hold_time=hold_time))
    block = preset('hanoi_1')
    true_pose = Pose.of([0.0, 0.13, block.height / 2])
    grasper.new_scene([scene_object('hanoi_1', block, true_pose)])
    return grasper, block, true_pose


def test_the_hand_opens_while_the_next_scene_is_set_and_before_the_descent():
    graph = FakeGraph()
    grasper, block, true_pose = _grasper_with_one_block(graph, 0.1)
    plan = grasper.plan(block)
    assert grasper.grasp(block, 'hanoi_1', true_pose, plan, measure=False).judgement.success
    graph.calls.clear()
    grasper.new_scene([scene_object('hanoi_1', block, true_pose)])
    palm_grasp = grasp_palm_pose(block, true_pose)
    grasper.approach(palm_grasp)
    hover, descent = (f'palm z {z:.3f}' for z in (
        palm_grasp.position[2] + grasper.settings.approach_height, palm_grasp.position[2]))
    # The free run of the 0.1 s hold is not over yet: lockstep before the open signal.
    assert graph.calls == ['lockstep', 'start_open', 'set_scene', hover,
                           'wait_open opening', descent]
    graph.calls.clear()
    grasper.finish()                # nothing held since the last open: nothing to send
    assert graph.calls == []


def test_a_dropped_block_stops_the_game(tmp_path):
    graph = FakeGraph(drop_on_carry=True)
    assert play(graph, parse_args(['--results', str(tmp_path), '--blocks', '2'])) == 2
    data = json.loads((tmp_path / 'hanoi.json').read_text())
    assert not data['success'] and len(data['moves']) == 1
    assert data['moves'][0]['problem'].startswith('dropped while carried')


def test_a_missed_grasp_stops_the_game(tmp_path):
    graph = FakeGraph(grasp_reach=0.0)
    assert play(graph, parse_args(['--results', str(tmp_path), '--games', '2'])) == 2
    moves = json.loads((tmp_path / 'hanoi.json').read_text())['moves']
    assert len(moves) == 1 and moves[0]['grasp'].startswith('failed')


def _pace_and_grasp_calls(graph):
    return [call for call in graph.calls
            if call in ('holds', 'start_open', 'free run', 'lockstep')]


def test_the_simulator_runs_free_only_while_the_controller_holds(tmp_path):
    graph = FakeGraph()
    assert play(graph, parse_args(['--results', str(tmp_path), '--blocks', '2'])) == 0
    # Free once the controller holds: for the lift and the hold, then for each move of the
    # carry (rise, travel, descent), each up to its own end; in lockstep again before every
    # open signal (FakeGraph asserts that the controller acts only in lockstep).
    assert _pace_and_grasp_calls(graph) == 3 * ['holds', *4 * ['free run'], 'lockstep',
                                                'start_open']
    assert graph.free_until == 0.0
    holding = False
    for previous, call in zip(graph.calls, graph.calls[1:]):
        holding = (holding or call == 'holds') and call != 'start_open'
        if holding and call.startswith('palm'):
            assert previous == 'free run', f'{call} sent without a free run of its own'


def test_palm_moves_run_free_no_more_once_the_hand_opens_without_a_release():
    graph = FakeGraph()
    grasper, block, true_pose = _grasper_with_one_block(graph, 0.1)
    assert grasper.grasp(block, 'hanoi_1', true_pose, grasper.plan(block), measure=False,
                         free_while_holding=True).judgement.success
    graph.calls.clear()
    grasper.new_scene([scene_object('hanoi_1', block, true_pose)])     # opens the hand
    grasper.approach(grasp_palm_pose(block, true_pose))
    assert 'start_open' in graph.calls and 'free run' not in graph.calls


def test_a_hold_runs_free_for_its_own_length_only(tmp_path):
    graph = FakeGraph(late=0.5)
    grasper, block, true_pose = _grasper_with_one_block(graph, 1.0)
    start = graph.time
    outcome = grasper.grasp(block, 'hanoi_1', true_pose, grasper.plan(block), measure=False)
    assert outcome.judgement.success
    # Up to the lift's travel and settle time, the hold and a margin: over before the
    # client, 0.5 s late, sends the open signal, which then needs no parameter call.
    assert start + 1.0 < graph.free_until < graph.time
    assert outcome.record.hold_duration >= 1.0 - 0.02
    graph.calls.clear()
    grasper.finish()
    assert _pace_and_grasp_calls(graph) == ['start_open']


def test_a_simulator_not_in_lockstep_is_left_so(tmp_path):
    graph = FakeGraph(lockstep=False)
    assert play(graph, parse_args(['--results', str(tmp_path), '--blocks', '2'])) == 0
    assert _pace_and_grasp_calls(graph) == 3 * ['holds', 'start_open']


def test_plans_are_made_with_the_simulator_paused_and_the_hand_open():
    graph = FakeGraph()
    grasper, block, true_pose = _grasper_with_one_block(graph, 0.1)
    assert grasper.grasp(block, 'hanoi_1', true_pose, grasper.plan(block),
                         measure=False).judgement.success
    graph.calls.clear()
    grasper.plan(preset('hanoi_2'))       # a new plan while the hand still holds
    assert [c for c in graph.calls if not c.startswith('palm')] == [
        'lockstep', 'start_open', 'wait_open opening', 'paused', 'plan', 'resumed']
    graph.calls.clear()
    grasper.plan(preset('hanoi_2'))       # the client's cache: no call at all
    assert graph.calls == [] and not graph.paused


def test_a_simulator_left_paused_or_running_free_by_a_stopped_client_runs_again():
    for graph in (FakeGraph(paused=True), FakeGraph(free_until=600.0)):
        _grasper_with_one_block(graph, 0.1)
        assert not graph.paused and graph.free_until == 0.0
        assert graph.calls[:2] == ['resumed', 'lockstep']
    graph = FakeGraph()
    _grasper_with_one_block(graph, 0.1)
    assert graph.calls == ['set_scene']       # nothing left over: no parameter call

"""hanoi: the Towers of Hanoi demo (paper sec. VI-E) through the node graph.

Four octagonal blocks, smallest on top, on the first of three table points; the
15 moves of the optimal solution carry them to the third. Per move: estimate the
block's pose with a seeded localisation error e_l, plan (cached per block size),
move the arm (hand_sim adds its position error e_p), grasp, lift, carry, place,
open, retreat, then check every block against the bookkeeping. Stops with a
non-zero status the moment a block is dropped, misplaced or out of order.
Writes hanoi.json, moves.csv, report.md and snapshots of one grasp into --results;
moves.csv grows by a row as each move ends, so an interrupted game keeps its moves.
"""

import pathlib
import sys
import time

from icub_grasp_interfaces.action import ExecuteGrasp
from icub_grasp_planner.objects import preset as object_preset
import numpy as np

from icub_grasp_demos.grasping import grasp_palm_pose, Grasper, GraspSettings, \
    nominal_object_in_palm, offset_in_world, scene_object
from icub_grasp_demos.hanoi import BLOCK_PRESETS, block_rest_centre, check_placement, \
    check_towers, solve, Towers
from icub_grasp_demos.node_client import NodeClient, NodeError, run
from icub_grasp_demos.poses import object_in_palm, Pose, yaw_pose
from icub_grasp_demos.protocol import hold_fields
from icub_grasp_demos.report import CsvLog, hanoi_markdown, job_parser, write_json

PEGS = np.array([[0.0, -0.13], [0.0, 0.0], [0.0, 0.13]])   # m, world (x, y) of the points
SAFETY_MARGIN = 0.05          # m between a carried block and the tallest stack
PLACE_CLEARANCE = 0.003       # m between a block being placed and its support
# A carried block farther than this fraction of its height from where it was held is lost.
DROP_DISTANCE_FRACTION = 0.5
STRATEGIES = {'planned': ExecuteGrasp.Goal.PLANNED, 'baseline': ExecuteGrasp.Goal.BASELINE}
# A block lands off its peg by its localisation error plus the difference of the arm's
# errors at grasping and at placing: up to 3 + 2 x 3 = 9 mm along x with the demo's
# e_l and e_p, and the grasp may shift it by a few mm more. The tower stands while a
# block's centre is over the block below (17 mm for the smallest).
PLACE_TOLERANCE = 0.012       # m
# k_h of eq. (22) for the blocks, twice the controller's default: the blocks weigh up
# to 34 g, 2.5 times the 13 g cube, and at k_h 2 the 46 and 52 mm blocks slipped out of
# the hand when lifted.
BLOCK_HARDNESS = 4.0          # rad/s
EXIT_FAILED_MOVE = 2          # exit status: a block dropped, misplaced or out of order


def parse_args(argv):
    """Command-line options."""
    parser = job_parser('hanoi', __doc__)
    parser.add_argument('--games', type=int, default=1, help='games in a row')
    parser.add_argument('--blocks', type=int, default=4, choices=range(1, 5),
                        help='blocks in the tower (the smallest ones)')
    parser.add_argument('--localisation-error', type=float, nargs=2, default=(0.003, 0.002),
                        metavar=('X', 'Y'), help='e_l half-widths, m (palm axes)')
    parser.add_argument('--hold', type=float, default=1.0, help='hold after lifting, s sim')
    parser.add_argument('--strategy', choices=list(STRATEGIES), default='planned',
                        help='grasp strategy of the controller')
    parser.add_argument('--seed', type=int, default=7, help='seed of the localisation error')
    parser.add_argument('--horizontal-tolerance', type=float, default=PLACE_TOLERANCE,
                        help='m, largest distance of a placed block from its peg')
    parser.add_argument('--vertical-tolerance', type=float, default=0.005, help='m')
    parser.add_argument('--max-tilt', type=float, default=0.17, help='rad')
    parser.add_argument('--snapshot-move', type=int, default=1,
                        help='move of game 1 whose grasp phases are rendered (0: none)')
    parser.add_argument('--hardness', type=float, default=BLOCK_HARDNESS,
                        help="object hardness k_h of eq. (22), rad/s; 0 = the controller's")
    parser.add_argument('--ready-timeout', type=float, default=60.0, help='wall s')
    return parser.parse_args(argv)


class HanoiGame:
    """One tower, played move by move through a Grasper."""

    def __init__(self, client: NodeClient, grasper: Grasper, args):
        self.client, self.grasper, self.args = client, grasper, args
        self.presets = [object_preset(name) for name in BLOCK_PRESETS[:args.blocks]]
        self.heights = [p.height for p in self.presets]
        self.rng = np.random.default_rng(args.seed)
        self.towers = Towers(args.blocks)
        # Palm height above a block's centre in the standard grasp (the nominal pose).
        self.palm_above = max(nominal_object_in_palm(p).inverse().position[2]
                              for p in self.presets)

    def block_id(self, block: int) -> str:
        """Scene id of a block (its preset name)."""
        return self.presets[block].name

    def scene(self) -> list:
        """The starting tower as SceneObject messages."""
        stack = self.towers.stacks[0]
        return [scene_object(self.block_id(b), self.presets[b],
                             yaw_pose(block_rest_centre(PEGS[0], self.heights, stack[:level], b)))
                for level, b in enumerate(stack)]

    def safe_palm_height(self) -> float:
        """Palm z m at which a carried block clears every stack."""
        tallest = max(sum(self.heights[b] for b in stack) for stack in self.towers.stacks)
        return tallest + SAFETY_MARGIN + max(self.heights) + self.palm_above

    def transfer(self, xy, quaternion=None) -> None:
        """Rise to the safe height, travel over xy (2,) m (palm position) at that height.

        quaternion (4,): the palm's orientation on arrival (default: as it is).
        """
        palm = self.grasper.palm()
        height = max(self.safe_palm_height(), palm.position[2])
        if palm.position[2] < height - 1e-4:
            self.grasper.move_palm(Pose.of([*palm.position[:2], height], palm.quaternion))
        self.grasper.move_palm(Pose.of([xy[0], xy[1], height],
                                       palm.quaternion if quaternion is None else quaternion))

    def _palm_and_block(self, block_id: str) -> tuple[Pose, Pose]:
        """The palm's and the block's true world poses, from one message."""
        palm, objects = self.client.scene_poses()
        return palm, objects[block_id]

    def play_move(self, game: int, move, snapshot_dir: pathlib.Path | None) -> dict:
        """Carry out one move; the row of the report (placed False when it failed)."""
        block_id = self.block_id(move.block)
        preset = self.presets[move.block]
        self.towers.check(move)
        true_pose = self.client.object_poses()[block_id]
        error_palm = np.append(self.rng.uniform(-1.0, 1.0, 2)
                               * np.asarray(self.args.localisation_error), 0.0)
        estimated = yaw_pose(true_pose.position).translated(
            offset_in_world(preset, yaw_pose(true_pose.position), error_palm))
        plan = self.grasper.plan(preset)
        palm_grasp = grasp_palm_pose(preset, estimated)
        self.transfer(palm_grasp.position[:2], palm_grasp.quaternion)

        def snapshot(phase):
            path = snapshot_dir / f'move{move.number:02d}_{phase}.png'
            try:
                self.client.save_snapshot(str(path))
            except NodeError as error:
                print(f'[hanoi] snapshot {path.name} failed: {error}', flush=True)

        outcome = self.grasper.grasp(preset, block_id, estimated, plan,
                                     STRATEGIES[self.args.strategy], hold_time=self.args.hold,
                                     measure=False, on_phase=snapshot if snapshot_dir else None,
                                     free_while_holding=True)
        row = {'game': game, 'move': move.number, 'block': block_id,
               'source': move.source, 'target': move.target,
               'piope_mm': [plan.result.required_piope.x * 1e3,
                            plan.result.required_piope.y * 1e3],
               'coverage': plan.result.piope_coverage,
               'plan_time': plan.result.planning_time if not plan.from_cache else 0.0,
               'from_cache': plan.from_cache,
               'localisation_error_mm': (error_palm * 1e3).round(2).tolist(),
               'grasp': 'ok' if outcome.judgement.success else f'failed: {outcome.failed_text}',
               'controller_message': outcome.message, **hold_fields(outcome.record),
               'placement_error_mm': None, 'placed': False, 'problem': ''}
        if not outcome.judgement.success:
            row['problem'] = f'grasp failed ({outcome.failed_text}): {outcome.message}'
            return row
        below = self.towers.stacks[move.target]
        target = block_rest_centre(PEGS[move.target], self.heights, below, move.block)
        # Horizontally, keep the palm-block relation the grasp was planned for (so that
        # e_l and e_p show in the placement); vertically, descend until the block rests,
        # here by the measured height of the block in the hand.
        held = object_in_palm(*self._palm_and_block(block_id))
        palm = self.client.palm_command
        place_xy = palm.position[:2] + (target[:2] - estimated.position[:2])
        drop = palm.position[2] - palm.compose(held).position[2]
        self.transfer(place_xy)
        self.grasper.move_palm(Pose.of([place_xy[0], place_xy[1],
                                        target[2] + PLACE_CLEARANCE + drop], palm.quaternion))
        carried = object_in_palm(*self._palm_and_block(block_id))
        slip = float(np.linalg.norm(carried.position - held.position))
        if slip > DROP_DISTANCE_FRACTION * preset.height:
            row['problem'] = f'dropped while carried: {slip * 1e3:.0f} mm from the hand'
            return row
        self.grasper.release(retreat_height=0.0)
        self.towers.apply(move)
        self.transfer(self.client.palm_command.position[:2])
        poses = self.client.object_poses()
        placement = check_placement(poses[block_id], target, self.args.horizontal_tolerance,
                                    self.args.vertical_tolerance, self.args.max_tilt)
        row['placement_error_mm'] = placement.horizontal_error * 1e3
        problems = check_towers(self.towers,
                                {b: poses[self.block_id(b)] for b in range(self.args.blocks)
                                 if self.block_id(b) in poses},
                                PEGS, self.heights, self.args.horizontal_tolerance,
                                self.args.vertical_tolerance, self.args.max_tilt)
        row['placed'] = placement.ok and not problems
        row['problem'] = '; '.join(([] if placement.ok else [f'misplaced: {placement.reason}'])
                                   + problems)
        return row


def play(client: NodeClient, args) -> int:
    """Play --games games; 0 when every move succeeded, EXIT_FAILED_MOVE at the first failure."""
    start = time.monotonic()
    client.wait_ready(args.ready_timeout)
    client.wait_for_subscribers()
    grasper = Grasper(client, GraspSettings(hold_time=args.hold, hardness=args.hardness))
    args.results.mkdir(parents=True, exist_ok=True)
    rows, status = [], 0
    move_log = CsvLog(args.results / 'moves.csv')        # a row as each move ends
    for game in range(1, args.games + 1):
        hanoi = HanoiGame(client, grasper, args)
        grasper.new_scene(hanoi.scene())
        client.sleep(0.5)
        moves = solve(args.blocks)
        for move in moves:
            snapshot_dir = None
            if game == 1 and move.number == args.snapshot_move:
                snapshot_dir = args.results / 'snapshots'
                snapshot_dir.mkdir(exist_ok=True)
            row = hanoi.play_move(game, move, snapshot_dir)
            rows.append(row)
            move_log.append(row)
            error = ('-' if row['placement_error_mm'] is None
                     else f'{row["placement_error_mm"]:.1f} mm')
            print(f'[hanoi] game {game} move {move.number:2d}/{len(moves)}: {row["block"]} '
                  f'{move.source} -> {move.target}, grasp {row["grasp"]}, placement error '
                  f'{error} ({time.monotonic() - start:.0f} s)', flush=True)
            if not row['placed']:
                print(f'[hanoi] FAILED at game {game} move {move.number}: {row["problem"]}',
                      file=sys.stderr, flush=True)
                status = EXIT_FAILED_MOVE
                break
        if status:
            break
        if not hanoi.towers.solved(2):
            print(f'[hanoi] game {game} ended unsolved: {hanoi.towers.stacks}', file=sys.stderr)
            status = EXIT_FAILED_MOVE
            break
    move_log.close()
    wall = time.monotonic() - start
    placed = sum(r['placed'] for r in rows)
    write_json(args.results / 'hanoi.json',
               {'moves': rows, 'games': args.games, 'blocks': args.blocks,
                'placed': placed, 'wall_time_s': wall, 'success': status == 0,
                'snapshots': sorted(p.name for p in (args.results / 'snapshots').glob('*.png'))
                if (args.results / 'snapshots').is_dir() else []})
    report = args.results / 'report.md'
    report.write_text(hanoi_markdown(rows, args.games, wall))
    print(f'[hanoi] {placed}/{len(rows)} moves placed in {wall:.0f} s; '
          f'{"success" if status == 0 else "FAILED"}')
    print(f'[hanoi] report: {report}')
    return status


def main(argv=None):
    """Console script."""
    args = parse_args(sys.argv[1:] if argv is None else argv)

    sys.exit(run(lambda client: play(client, args), 'hanoi'))

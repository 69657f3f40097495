import numpy as np
import pytest

from icub_grasp_demos.hanoi import (block_rest_centre, check_placement, check_towers,
                                    IllegalMoveError, Move, solve, Towers)
from icub_grasp_demos.poses import Pose, yaw_pose

HEIGHTS = [0.03, 0.03, 0.03, 0.03]
PEGS = np.array([[0.0, -0.1], [0.0, 0.0], [0.0, 0.1]])


@pytest.mark.parametrize('n', [1, 2, 3, 4, 5])
def test_solution_is_optimal_and_legal(n):
    moves = solve(n)
    assert len(moves) == 2 ** n - 1
    towers = Towers(n)
    for move in moves:
        towers.apply(move)
    assert towers.solved(2)
    assert towers.stacks[2] == list(range(n - 1, -1, -1))


def test_four_blocks_first_and_last_moves():
    moves = solve(4)
    assert moves[0] == Move(1, 0, 0, 1)
    assert moves[7] == Move(8, 3, 0, 2)
    assert moves[-1] == Move(15, 0, 1, 2)
    assert [m.number for m in moves] == list(range(1, 16))


@pytest.mark.parametrize('args, text', [((0,), 'n_blocks must be at least 1, got 0'),
                                        ((2, 0, 0, 2), 'pegs must differ, got 0, 0, 2')])
def test_solve_rejects(args, text):
    with pytest.raises(ValueError, match=text):
        solve(*args)


def test_illegal_moves_are_named():
    towers = Towers(3)
    towers.apply(Move(1, 0, 0, 2))
    with pytest.raises(IllegalMoveError, match='block 1 cannot go on the smaller block 0'):
        towers.apply(Move(2, 1, 0, 2))
    with pytest.raises(IllegalMoveError, match='block 2 is not on top of peg 0'):
        towers.check(Move(3, 2, 0, 1))
    with pytest.raises(IllegalMoveError, match='top: None'):
        towers.check(Move(3, 0, 1, 2))


def test_rest_centres_stack_up():
    np.testing.assert_allclose(block_rest_centre(PEGS[0], HEIGHTS, [], 3), [0, -0.1, 0.015])
    np.testing.assert_allclose(block_rest_centre(PEGS[2], HEIGHTS, [3, 2], 1), [0, 0.1, 0.075])


def test_placement_check():
    target = [0.0, 0.0, 0.015]
    good = check_placement(yaw_pose([0.002, 0.0, 0.016], 0.3), target, 0.005, 0.003, 0.1)
    assert good.ok and good.reason == ''
    assert good.horizontal_error == pytest.approx(0.002)
    tilted = Pose.of([0.0, 0.0, 0.015], [np.sin(0.1), 0.0, 0.0, np.cos(0.1)])
    bad = check_placement(tilted, [0.01, 0.0, 0.0], 0.005, 0.003, 0.1)
    assert not bad.ok
    assert bad.reason == ('10.0 mm off the peg (tolerance 5.0 mm); 15.0 mm off its level '
                          '(tolerance 3.0 mm); tilted 11.5 deg (at most 5.7)')


def test_check_towers_finds_a_block_out_of_place():
    towers = Towers(2)
    poses = {1: yaw_pose([0.0, -0.1, 0.015]), 0: yaw_pose([0.0, -0.1, 0.045])}
    assert check_towers(towers, poses, PEGS, HEIGHTS, 0.005, 0.003, 0.2) == []
    poses[0] = yaw_pose([0.0, 0.0, 0.015])
    problems = check_towers(towers, poses, PEGS, HEIGHTS, 0.005, 0.003, 0.2)
    assert len(problems) == 1 and problems[0].startswith('block 0 (peg 0, level 1): 100.0 mm')

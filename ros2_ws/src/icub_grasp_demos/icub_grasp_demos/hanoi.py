"""Towers of Hanoi (paper sec. VI-E): the optimal solution, stack bookkeeping, placement checks.

Blocks are numbered 0 (smallest) .. n-1 (largest); pegs 0, 1, 2 are the table points.
"""

from dataclasses import dataclass

from icub_hand_description import HANOI_BLOCKS
import numpy as np

from icub_grasp_demos.poses import Pose, tilt_angle

# The planner's presets of the blocks, smallest first (the catalogue's names).
BLOCK_PRESETS = HANOI_BLOCKS


@dataclass(frozen=True)
class Move:
    """Move number (1-based) of block from peg source to peg target."""

    number: int
    block: int
    source: int
    target: int


def solve(n_blocks: int, source: int = 0, spare: int = 1, target: int = 2) -> list[Move]:
    """The optimal 2^n - 1 moves that carry a tower of n_blocks from source to target."""
    if n_blocks < 1:
        raise ValueError(f'n_blocks must be at least 1, got {n_blocks}')
    if len({source, spare, target}) != 3:
        raise ValueError(f'pegs must differ, got {source}, {spare}, {target}')
    moves: list[tuple[int, int, int]] = []

    def carry(count, start, via, goal):
        if count == 0:
            return
        carry(count - 1, start, goal, via)
        moves.append((count - 1, start, goal))
        carry(count - 1, via, start, goal)

    carry(n_blocks, source, spare, target)
    return [Move(number, block, start, goal)
            for number, (block, start, goal) in enumerate(moves, start=1)]


class IllegalMoveError(ValueError):
    """A move that breaks the rules (empty source, larger block on a smaller one)."""


class Towers:
    """The stacks (bottom first) of blocks on the pegs, kept by the rules of the game."""

    def __init__(self, n_blocks: int, pegs: int = 3, start: int = 0):
        if n_blocks < 1 or pegs < 3 or not 0 <= start < pegs:
            raise ValueError(f'need n_blocks >= 1, pegs >= 3, 0 <= start < pegs; got '
                             f'{n_blocks}, {pegs}, {start}')
        self.stacks: list[list[int]] = [[] for _ in range(pegs)]
        self.stacks[start] = list(range(n_blocks - 1, -1, -1))

    def top(self, peg: int) -> int | None:
        """The block on top of peg, None when it is empty."""
        return self.stacks[peg][-1] if self.stacks[peg] else None

    def check(self, move: Move) -> None:
        """Raise IllegalMoveError unless move is legal now."""
        if self.top(move.source) != move.block:
            raise IllegalMoveError(f'move {move.number}: block {move.block} is not on top of '
                                   f'peg {move.source} (top: {self.top(move.source)})')
        below = self.top(move.target)
        if below is not None and below < move.block:
            raise IllegalMoveError(f'move {move.number}: block {move.block} cannot go on the '
                                   f'smaller block {below} on peg {move.target}')

    def apply(self, move: Move) -> None:
        """Carry out a legal move in the bookkeeping."""
        self.check(move)
        self.stacks[move.target].append(self.stacks[move.source].pop())

    def solved(self, target: int) -> bool:
        """True when every block is on peg target."""
        return all(not stack for peg, stack in enumerate(self.stacks) if peg != target)


def block_rest_centre(peg_position, heights, stack_below, block: int) -> np.ndarray:
    """Centre (3,) m of block resting on the blocks stack_below at peg_position (2,) m.

    heights: height m of every block, indexed by block.
    """
    base = sum(heights[b] for b in stack_below)
    return np.array([peg_position[0], peg_position[1], base + heights[block] / 2.0])


@dataclass(frozen=True)
class Placement:
    """How well a block sits where it should: errors in m and rad, and the verdict."""

    ok: bool
    horizontal_error: float
    vertical_error: float
    tilt: float
    reason: str


def check_placement(actual: Pose, target, horizontal_tolerance: float,
                    vertical_tolerance: float, max_tilt: float) -> Placement:
    """Compare a block's pose with its target centre (3,) m."""
    error = actual.position - np.asarray(target, dtype=float)
    horizontal = float(np.linalg.norm(error[:2]))
    vertical = float(abs(error[2]))
    tilt = tilt_angle(actual)
    reasons = []
    if horizontal > horizontal_tolerance:
        reasons.append(f'{horizontal * 1e3:.1f} mm off the peg (tolerance '
                       f'{horizontal_tolerance * 1e3:.1f} mm)')
    if vertical > vertical_tolerance:
        reasons.append(f'{vertical * 1e3:.1f} mm off its level (tolerance '
                       f'{vertical_tolerance * 1e3:.1f} mm)')
    if tilt > max_tilt:
        reasons.append(f'tilted {np.degrees(tilt):.1f} deg (at most {np.degrees(max_tilt):.1f})')
    return Placement(not reasons, horizontal, vertical, tilt, '; '.join(reasons))


def check_towers(towers: Towers, block_poses: dict[int, Pose], peg_positions, heights,
                 horizontal_tolerance: float, vertical_tolerance: float,
                 max_tilt: float) -> list[str]:
    """Every disagreement between the bookkeeping and the blocks' true poses."""
    problems = []
    for peg, stack in enumerate(towers.stacks):
        for level, block in enumerate(stack):
            if block not in block_poses:
                problems.append(f'block {block}: no pose')
                continue
            target = block_rest_centre(peg_positions[peg], heights, stack[:level], block)
            placement = check_placement(block_poses[block], target, horizontal_tolerance,
                                        vertical_tolerance, max_tilt)
            if not placement.ok:
                problems.append(f'block {block} (peg {peg}, level {level}): {placement.reason}')
    return problems

"""The experiments' protocol: Experiment A offsets, Experiment B grid, success criteria.

Offsets are along the palm frame's axes (the axes of the required PIOPE), in m,
from the object's estimated position (paper sec. VI, Table II and Fig. 9).
"""

from collections import deque
from dataclasses import dataclass
import math
from typing import Callable

import numpy as np
from scipy.spatial.transform import Rotation

# Experiment A offset levels: key, Table II label, PIOPE fractions (x, y), sign patterns.
# The paper's four trials per level are its +- signs and repeats.
_SINGLE_AXIS_SIGNS = ((1, 1), (-1, -1))
_BOTH_AXES_SIGNS = ((1, 1), (-1, -1), (1, -1), (-1, 1))
OFFSET_LEVELS = {
    '0XY': ('0 % XY', (0.0, 0.0), ((1, 1),)),
    '50X': ('50 % X', (0.5, 0.0), _SINGLE_AXIS_SIGNS),
    '50Y': ('50 % Y', (0.0, 0.5), _SINGLE_AXIS_SIGNS),
    '50XY': ('50 % XY', (0.5, 0.5), _BOTH_AXES_SIGNS),
    '100X': ('100 % X', (1.0, 0.0), _SINGLE_AXIS_SIGNS),
    '100Y': ('100 % Y', (0.0, 1.0), _SINGLE_AXIS_SIGNS),
    '110X': ('110 % X', (1.1, 0.0), _SINGLE_AXIS_SIGNS),
    '110Y': ('110 % Y', (0.0, 1.1), _SINGLE_AXIS_SIGNS),
}

# The paper's three success criteria (sec. VI-A), in the order they are judged.
LIFTED_AND_HELD = 'lifted_and_held'
DISPLACEMENT = 'displacement'
THREE_CONTACTS = 'three_contacts'
CRITERIA = (LIFTED_AND_HELD, DISPLACEMENT, THREE_CONTACTS)


@dataclass(frozen=True)
class Trial:
    """One Experiment A trial: its offset level, repeat index and offset (3,) m (palm axes)."""

    level: str
    label: str
    index: int
    offset: np.ndarray


def experiment_a_trials(required_piope, levels=tuple(OFFSET_LEVELS),
                        trials_per_level: int = 4) -> list[Trial]:
    """The trials of Experiment A for required PIOPE half-widths (3,) m."""
    piope = np.asarray(required_piope, dtype=float)
    if piope.shape != (3,) or not np.all(np.isfinite(piope)) or np.any(piope < 0.0):
        raise ValueError(f'required_piope must be 3 non-negative half-widths, got {piope}')
    if trials_per_level < 1:
        raise ValueError(f'trials_per_level must be at least 1, got {trials_per_level}')
    trials = []
    for level in levels:
        if level not in OFFSET_LEVELS:
            raise ValueError(f'unknown offset level {level!r}; known: {", ".join(OFFSET_LEVELS)}')
        label, (fx, fy), signs = OFFSET_LEVELS[level]
        for index in range(trials_per_level):
            sx, sy = signs[index % len(signs)]
            offset = np.array([sx * fx * piope[0], sy * fy * piope[1], 0.0])
            trials.append(Trial(level, label, index, offset))
    return trials


@dataclass(frozen=True)
class HoldRecord:
    """What was observed while lifting and holding an object.

    hold_duration: sim time s the hold lasted; min_rise: the object's smallest
    height above its resting height over the hold, m; max_displacement: the
    largest displacement of the object relative to the palm, m;
    fingers_in_contact: fingers the contact evaluator saw in contact at the end.
    """

    hold_duration: float
    min_rise: float
    max_displacement: float
    fingers_in_contact: tuple[str, ...]


def hold_fields(record: HoldRecord | None) -> dict:
    """A hold record as report fields (mm, s); NaN and none when the grasp never lifted."""
    if record is None:
        return {'max_displacement_mm': float('nan'), 'min_rise_mm': float('nan'),
                'hold_s': 0.0, 'fingers_in_contact': ''}
    return {'max_displacement_mm': record.max_displacement * 1e3,
            'min_rise_mm': record.min_rise * 1e3, 'hold_s': record.hold_duration,
            'fingers_in_contact': ' '.join(record.fingers_in_contact)}


@dataclass(frozen=True)
class Judgement:
    """The verdict on one grasp: success and the criteria that failed."""

    success: bool
    failed: tuple[str, ...]


def judge_grasp(record: HoldRecord, object_size: float, required_hold: float,
                required_rise: float, fingers=('thumb', 'index', 'middle'),
                displacement_fraction: float = 0.1) -> Judgement:
    """Judge a grasp by the paper's three criteria (object_size m, required_hold s)."""
    failed = []
    if record.hold_duration < required_hold or not record.min_rise >= required_rise:
        failed.append(LIFTED_AND_HELD)
    if not record.max_displacement < displacement_fraction * object_size:
        failed.append(DISPLACEMENT)
    if not set(fingers) <= set(record.fingers_in_contact):
        failed.append(THREE_CONTACTS)
    return Judgement(not failed, tuple(failed))


def max_relative_displacement(palm_poses, object_poses) -> float:
    """Largest displacement m of an object relative to the palm against the first sample.

    palm_poses, object_poses: sequences of poses.Pose taken at the same instants.
    """
    if len(palm_poses) != len(object_poses):
        raise ValueError(f'{len(palm_poses)} palm poses but {len(object_poses)} object poses')
    if not palm_poses:
        return float('nan')
    palm_positions = np.array([palm.position for palm in palm_poses])
    palm_rotations = Rotation.from_quat([palm.quaternion for palm in palm_poses])
    object_positions = np.array([obj.position for obj in object_poses])
    # One vectorised rotation: the hold's 500 samples one by one took 25 ms or more.
    relative = palm_rotations.apply(object_positions - palm_positions, inverse=True)
    return float(np.max(np.linalg.norm(relative - relative[0], axis=1)))


def mean_point_distance(points_a, points_b) -> float:
    """Mean distance m between corresponding points (N, 3) m; NaN if any point is NaN."""
    a = np.asarray(points_a, dtype=float).reshape(-1, 3)
    b = np.asarray(points_b, dtype=float).reshape(-1, 3)
    if a.shape != b.shape:
        raise ValueError(f'point sets differ in shape: {a.shape} and {b.shape}')
    return float(np.mean(np.linalg.norm(a - b, axis=1)))


def _grid_limits(extent, step: float) -> np.ndarray:
    """The largest grid index (2,) along x and y within +-extent (2,) m at spacing step m."""
    if not step > 0.0:
        raise ValueError(f'step must be positive, got {step}')
    return np.floor(np.asarray(extent, dtype=float) / step + 1e-9).astype(int)


def grid_cell(x: float, y: float, step: float) -> tuple[int, int]:
    """The grid index (i, j) of the offset (x, y) on a grid of spacing step (one unit)."""
    return int(round(x / step)), int(round(y / step))


def grid_offsets(extent, step: float) -> np.ndarray:
    """Every XY offset (N, 2) m of a grid with spacing step m within +-extent (2,) m."""
    counts = _grid_limits(extent, step)
    xs = np.arange(-counts[0], counts[0] + 1) * step
    ys = np.arange(-counts[1], counts[1] + 1) * step
    return np.array([(x, y) for x in xs for y in ys])


def grasp_region(is_grasped: Callable[[np.ndarray], bool], step: float, extent,
                 full_grid: bool = False) -> dict[tuple[int, int], bool]:
    """The actual PIOPE on a grid: {(i, j): grasped} with the offset (i, j) * step m.

    Unless full_grid, a flood fill from the zero offset (4-neighbours) tests only
    the connected region of successes and its border, within +-extent (2,) m.
    """
    limit = _grid_limits(extent, step)
    results: dict[tuple[int, int], bool] = {}
    if full_grid:
        for x, y in grid_offsets(extent, step):
            results[grid_cell(x, y, step)] = bool(is_grasped(np.array([x, y])))
        return results
    queue = deque([(0, 0)])
    while queue:
        key = queue.popleft()
        if key in results or abs(key[0]) > limit[0] or abs(key[1]) > limit[1]:
            continue
        results[key] = bool(is_grasped(np.array(key, dtype=float) * step))
        if results[key]:
            i, j = key
            queue.extend([(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)])
    return results


def grasp_region_waves(are_grasped: Callable[[list], list], step: float, extent,
                       full_grid: bool = False) -> dict[tuple[int, int], bool]:
    """grasp_region's map with the tests in waves: are_grasped([(2,) m offsets]) -> [bool].

    The flood fill's wave after wave (each the untested 4-neighbours of the last
    wave's successes), so that the tests of one wave may run in parallel; it tests the
    same cells as grasp_region, which is the reference.
    """
    limit = _grid_limits(extent, step)
    if full_grid:
        cells = [grid_cell(x, y, step) for x, y in grid_offsets(extent, step)]
        answers = are_grasped([np.array(cell, dtype=float) * step for cell in cells])
        return {cell: bool(ok) for cell, ok in zip(cells, answers)}
    results: dict[tuple[int, int], bool] = {}
    wave = [(0, 0)]
    while wave:
        wave = [key for key in dict.fromkeys(wave) if key not in results
                and abs(key[0]) <= limit[0] and abs(key[1]) <= limit[1]]
        if not wave:
            break
        answers = are_grasped([np.array(key, dtype=float) * step for key in wave])
        successors = []
        for (i, j), ok in zip(wave, answers):
            results[(i, j)] = bool(ok)
            if ok:
                successors.extend([(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)])
        wave = successors
    return results


@dataclass(frozen=True)
class BorderRegion:
    """An actual PIOPE found by its border: the cells tested, the region and its area.

    tested: {(i, j): grasped} of every test made; region: every cell within the traced
    border (the tested ones and those it encloses, marked True); area: m^2.
    """

    tested: dict
    region: dict
    area: float


def _contour_area(edges) -> float:
    """Cells enclosed by a closed contour of unit cell edges ((cell, outward d) pairs)."""
    total = 0.0
    for (i, j), (dx, dy) in edges:
        tx, ty = -dy, dx
        x0, y0 = i + 0.5 * (dx - tx), j + 0.5 * (dy - ty)
        x1, y1 = x0 + tx, y0 + ty
        total += x0 * y1 - x1 * y0
    return abs(total) / 2.0


def _enclosed_cells(edges) -> set:
    """The cells (i, j) inside a closed contour of cell edges (row by row, even-odd)."""
    crossings: dict[int, list] = {}
    for (i, j), (dx, dy) in edges:
        if dy == 0:                     # a vertical edge at x = i + dx / 2 crosses row j
            crossings.setdefault(j, []).append(i + 0.5 * dx)
    cells = set()
    for j, xs in crossings.items():
        xs = sorted(xs)
        for left, right in zip(xs[0::2], xs[1::2]):
            cells.update((i, j) for i in range(int(math.ceil(left)), int(math.floor(right)) + 1))
    return cells


def border_region(are_grasped: Callable[[list], list], step: float, extent,
                  max_tests: int = 100000) -> BorderRegion:
    """The region's area from its border alone: a ray bisected to it, then the border traced.

    are_grasped([(2,) m offsets]) -> [bool], as grasp_region_waves'. Along +x from the
    zero offset the last grasped cell is bisected (assuming the region is unbroken
    along that ray), then the region's outer border is followed cell edge by cell edge
    (4-neighbours, the region on the left), each step testing the cells ahead. The area
    enclosed equals grasp_region's (the flood fill, the reference) for a region without
    holes; if the traced border does not enclose the zero offset (the ray crossed a
    gap), the flood fill's map is returned instead.
    """
    limit = _grid_limits(extent, step)
    tested: dict[tuple[int, int], bool] = {}

    def test(cells) -> None:
        todo = [c for c in dict.fromkeys(cells) if c not in tested
                and abs(c[0]) <= limit[0] and abs(c[1]) <= limit[1]]
        if len(tested) + len(todo) > max_tests:
            raise RuntimeError(f'border search over {max_tests} tests')
        if todo:
            answers = are_grasped([np.array(c, dtype=float) * step for c in todo])
            tested.update((c, bool(a)) for c, a in zip(todo, answers))

    def inside(cell) -> bool:
        test([cell])
        return tested.get(cell, False)      # beyond the grid: not grasped, as the flood's

    if not inside((0, 0)):
        return BorderRegion(tested, {(0, 0): False}, 0.0)
    low, high = 0, int(limit[0]) + 1        # low grasped, high not (or beyond the grid)
    while high - low > 1:
        middle = (low + high) // 2
        if inside((middle, 0)):
            low = middle
        else:
            high = middle
    start = ((low, 0), (1, 0))
    edges = []
    cell, (dx, dy) = start
    while True:
        edges.append((cell, (dx, dy)))
        tx, ty = -dy, dx                    # along the border, the region on the left
        ahead = (cell[0] + tx, cell[1] + ty)
        diagonal = (ahead[0] + dx, ahead[1] + dy)
        test([ahead, diagonal])
        if not inside(ahead):
            dx, dy = tx, ty                 # turn around this cell
        elif inside(diagonal):
            cell, (dx, dy) = diagonal, (-tx, -ty)   # turn around the outside cell
        else:
            cell = ahead
        if (cell, (dx, dy)) == start:
            break
    enclosed = _enclosed_cells(edges)
    if (0, 0) not in enclosed:
        region = grasp_region_waves(are_grasped, step, extent)
        tested.update(region)
        return BorderRegion(tested, region, region_area(region, step))
    region = {**dict.fromkeys(enclosed, True), **{c: g for c, g in tested.items() if not g}}
    return BorderRegion(tested, region, _contour_area(edges) * step * step)


def grasped_at_edge(results: dict[tuple[int, int], bool], step: float, extent) -> bool:
    """Whether a grasped cell lies on the grid's edge: the region may reach beyond it."""
    limit = _grid_limits(extent, step)
    return any(grasped and (abs(i) >= limit[0] or abs(j) >= limit[1])
               for (i, j), grasped in results.items())


def region_area(results: dict[tuple[int, int], bool], step: float) -> float:
    """Area m^2 of the grasped cells of a grid region (each cell step x step)."""
    return sum(results.values()) * step * step


"""The objects the hand grasps, their sizes and shapes: the one catalogue.

The simulator's scenes, the planner's presets and the demos read the sizes here.

Object frame: origin at the centre of the object, z along its height (up when it
stands on the table). The octagonal prism has its flats facing +-x and +-y.
"""

import numpy as np

# Paper Table I (m): size (width, height) and required PIOPE half-widths (x, y, z).
TABLE_I = {
    'cube': {'width': 0.030, 'height': 0.030, 'required_piope': (0.006, 0.004, 0.005)},
    'octagon': {'width': 0.040, 'height': 0.030, 'required_piope': (0.008, 0.006, 0.005)},
}
# The Towers of Hanoi blocks (paper sec. VI-E): regular octagonal prisms of graded
# widths across flats (m), smallest first, named hanoi_1 .. hanoi_4 in that order.
HANOI_WIDTHS = (0.034, 0.040, 0.046, 0.052)
HANOI_HEIGHT = 0.030                                     # m
HANOI_BLOCKS = tuple(f'hanoi_{i + 1}' for i in range(len(HANOI_WIDTHS)))


def box_vertices(size) -> np.ndarray:
    """The 8 corners (8, 3) m of a box of full extents size (3,) m, centred on the origin."""
    half = np.asarray(size, dtype=float) / 2.0
    if half.shape != (3,) or not np.all(np.isfinite(half)) or np.any(half <= 0.0):
        raise ValueError(f'box size must be 3 positive finite extents, got {np.ravel(size)}')
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return signs * half


def octagonal_prism_vertices(width: float, height: float) -> np.ndarray:
    """The 16 corners (16, 3) m of a regular octagonal prism, width across flats."""
    if not (np.isfinite(width) and np.isfinite(height) and width > 0.0 and height > 0.0):
        raise ValueError(f'octagonal prism needs positive finite width and height, '
                         f'got width={width}, height={height}')
    circumradius = width / 2.0 / np.cos(np.pi / 8.0)
    # Corners at odd multiples of 22.5 deg put the flats' normals on the axes.
    angles = np.pi / 8.0 + np.arange(8) * np.pi / 4.0
    ring = np.stack([circumradius * np.cos(angles), circumradius * np.sin(angles)], axis=1)
    return np.concatenate([np.column_stack([ring, np.full(8, -height / 2.0)]),
                           np.column_stack([ring, np.full(8, height / 2.0)])])

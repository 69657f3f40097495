"""PIOPE sampling (eq. 15): object offsets over the required uncertainty box."""

import math

import numpy as np


def required_piope(localisation, position_control, required=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The PIOPE half-widths e_r (3,) m to plan for.

    A non-zero required e_r is used as given. Otherwise e_r = e_l + e_p per axis:
    the worst case of a localisation error and a position-control error that add up
    in the same direction (half-widths of boxes along the palm axes, m).
    """
    localisation, position_control, required = (
        np.asarray(v, dtype=float).reshape(3) for v in (localisation, position_control,
                                                          required))
    for name, value in (('localisation_uncertainty', localisation),
                        ('position_control_uncertainty', position_control),
                        ('required_piope', required)):
        if not np.all(np.isfinite(value)) or np.any(value < 0.0):
            raise ValueError(f'{name} must be finite and non-negative, got {value.tolist()}')
    return required if np.any(required > 0.0) else localisation + position_control


def _axis_counts(half_widths, resolution: float) -> list[int]:
    """Grid values per axis of sample_offsets: odd, spanning -e..+e at most resolution apart."""
    if not (np.isfinite(resolution) and resolution > 0.0):
        raise ValueError(f'sampling resolution must be positive, got {resolution}')
    # Capped so that absurd ratios (1e300 / 1e-300) still give a count, not an overflow.
    return [1 if half == 0.0 else 2 * math.ceil(min(half / resolution, 1e15) - 1e-9) + 1
            for half in np.asarray(half_widths, dtype=float).reshape(3)]


def sample_count(half_widths, resolution: float) -> int:
    """How many offsets sample_offsets(half_widths, resolution) gives, without making them."""
    return math.prod(_axis_counts(half_widths, resolution))


def margin_count(half_widths, scale: float, resolution: float) -> int:
    """An upper bound on len(margin_offsets(...)) (its grid, the required box included)."""
    if scale <= 1.0:
        return 0
    return sample_count(np.asarray(half_widths, dtype=float).reshape(3)
                        * np.array([scale, scale, 0.0]), resolution)


def sample_offsets(half_widths, resolution: float) -> np.ndarray:
    """Grid of object offsets (S, 3) m over the box +-half_widths (3,) m, eq. (15).

    Per axis the grid has an odd number of equally spaced values from -e to +e, no
    farther apart than resolution (m), so it always holds the corners, the face
    centres and the centre; an axis with e = 0 has the single value 0.
    """
    half_widths = np.asarray(half_widths, dtype=float).reshape(3)
    axes = [np.linspace(-half, half, count)
            for half, count in zip(half_widths, _axis_counts(half_widths, resolution))]
    grid = np.meshgrid(*axes, indexing='ij')
    return np.stack([g.ravel() for g in grid], axis=-1)


def margin_offsets(half_widths, scale: float, resolution: float) -> np.ndarray:
    """Object offsets (M, 3) m around the required box +-half_widths (3,) m, at z = 0.

    The grid of sample_offsets over the box +-scale * half_widths in x and y (the
    table plane, where Experiment B maps the actual PIOPE), without the samples inside
    the required box; none (0, 3) when scale <= 1.
    """
    half_widths = np.asarray(half_widths, dtype=float).reshape(3)
    if not (np.isfinite(scale) and scale >= 0.0):
        raise ValueError(f'margin scale must be finite and non-negative, got {scale}')
    if scale <= 1.0:
        return np.zeros((0, 3))
    grid = sample_offsets(half_widths * np.array([scale, scale, 0.0]), resolution)
    inside = np.all(np.abs(grid) <= half_widths + 1e-12, axis=-1)
    return grid[~inside]

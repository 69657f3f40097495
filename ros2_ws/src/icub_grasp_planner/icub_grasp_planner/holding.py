"""Whether point contacts with friction can hold an object against gravity (not in the paper).

The touch phase (eq. 12) ends with the fingers' first contacts; the paper's rule
counts a sample stable on their geometry alone. This check asks more: can contact
forces inside the friction cones, each finger pressing with a normal force the
controller can apply (between force_min and force_max), balance the object's weight
in force and torque (about its centre of mass)? Each Coulomb cone of coefficient mu
is linearised by CONE_EDGES edges inscribed in it (so the test is conservative, by
at most 1 - cos(pi / CONE_EDGES) = 8 % of mu for 8 edges), and every sample's
feasibility is one linear programme: all samples are solved as one block-diagonal
problem whose cost, the summed slack of the balance equations, is separable, so a
sample holds exactly when its own slack is zero.
"""

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

CONE_EDGES = 8                 # edges of each linearised friction cone
GRAVITY = 9.81                 # m/s^2
_TORQUE_SCALE = 0.03           # m: torque rows divided by it, to weigh like force rows
_SLACK_TOLERANCE = 1e-7        # of the weight: residual counted as balanced


def _tangents(normals):
    """Two unit tangents (..., 3) each, orthogonal to unit normals (..., 3)."""
    helper = np.where(np.abs(normals[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    first = np.cross(normals, helper)
    first /= np.linalg.norm(first, axis=-1, keepdims=True)
    return first, np.cross(normals, first)


def holds(contacts, inward_normals, centre, mass: float, friction: float, force_min,
          force_max, up) -> np.ndarray:
    """Whether each of K contact sets holds the object against gravity (K,).

    contacts (K, F, 3) m and unit inward surface normals (K, F, 3) (pointing into the
    object); centre (K, 3) m, the centre of mass; mass kg; friction the Coulomb
    coefficient; force_min, force_max (F,) N, the normal force range of each finger;
    up (3,) the unit vertical (gravity is -GRAVITY up). One frame for all.
    """
    contacts = np.asarray(contacts, dtype=float)
    normals = np.asarray(inward_normals, dtype=float)
    count, fingers = contacts.shape[:2]
    if not (np.isfinite(mass) and mass >= 0.0 and np.isfinite(friction) and friction >= 0.0):
        raise ValueError(f'mass and friction must be non-negative, got {mass}, {friction}')
    if count == 0:
        return np.zeros(0, dtype=bool)
    u, v = _tangents(normals)
    angle = 2.0 * np.pi * np.arange(CONE_EDGES) / CONE_EDGES
    # Cone edges (K, F, E, 3): n + mu (cos a u + sin a v); the normal part of each is 1,
    # so a finger's normal force is the sum of its edge weights.
    edges = normals[..., None, :] + friction * (np.cos(angle)[:, None] * u[..., None, :]
                                                + np.sin(angle)[:, None] * v[..., None, :])
    arm = (contacts - np.asarray(centre, dtype=float)[:, None, :])[..., None, :]
    moments = np.cross(np.broadcast_to(arm, edges.shape), edges) / _TORQUE_SCALE
    per_block = fingers * CONE_EDGES
    balance = np.concatenate([edges, moments], axis=-1).reshape(count, per_block, 6)
    balance = np.swapaxes(balance, 1, 2)                                  # (K, 6, F E)
    # Variables per block: F E edge weights, then 6 positive and 6 negative slacks.
    width = per_block + 12
    blocks = np.arange(count)
    rows = np.repeat(blocks * 6, 6 * per_block) + np.tile(np.repeat(np.arange(6), per_block),
                                                          count)
    cols = np.repeat(blocks * width, 6 * per_block) + np.tile(np.arange(per_block), 6 * count)
    slack_rows = np.repeat(blocks * 6, 12) + np.tile(np.r_[np.arange(6), np.arange(6)], count)
    slack_cols = np.repeat(blocks * width + per_block, 12) + np.tile(np.arange(12), count)
    slack_values = np.tile(np.r_[np.ones(6), -np.ones(6)], count)
    a_eq = sparse.coo_matrix(
        (np.concatenate([balance.ravel(), slack_values]),
         (np.concatenate([rows, slack_rows]), np.concatenate([cols, slack_cols]))),
        shape=(6 * count, width * count)).tocsr()
    weight = mass * GRAVITY
    b_eq = np.tile(np.r_[weight * np.asarray(up, dtype=float), np.zeros(3)], count)
    # Normal force of finger f: force_min[f] <= sum of its edge weights <= force_max[f].
    finger_rows = np.repeat(blocks * fingers, per_block) + np.tile(
        np.repeat(np.arange(fingers), CONE_EDGES), count)
    finger_cols = (np.repeat(blocks * width, per_block)
                   + np.tile(np.arange(per_block), count))
    sums = sparse.coo_matrix((np.ones(finger_rows.size), (finger_rows, finger_cols)),
                             shape=(fingers * count, width * count)).tocsr()
    a_ub = sparse.vstack([sums, -sums]).tocsr()
    b_ub = np.concatenate([np.tile(np.asarray(force_max, dtype=float), count),
                           -np.tile(np.asarray(force_min, dtype=float), count)])
    cost = np.tile(np.r_[np.zeros(per_block), np.ones(12)], count)
    result = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=(0.0, None),
                     method='highs')
    if result.status != 0:
        raise RuntimeError(f'holding check: linear programme failed: {result.message}')
    slack = result.x.reshape(count, width)[:, per_block:].sum(axis=-1)
    return slack <= _SLACK_TOLERANCE * max(weight, 1.0)

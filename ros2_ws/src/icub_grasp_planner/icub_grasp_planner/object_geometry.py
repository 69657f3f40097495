"""A signed-distance grid of an object's surface, for the touch simulator's contact test.

The touch simulator (eq. 12) asks, for every phalanx point of every candidate,
PIOPE sample and template step, how far the point is from the object. With the
object as half-spaces that costs one product per face, so a mesh or a cloud hull of
thousands of faces is slow; this grid answers in constant time per point whatever
the face count: the signed distance (m, negative inside) sampled once per object on
nodes ``spacing`` apart, trilinear in between, and saturated at ``band`` beyond the
surface (the simulator only needs it near the phalanx radius).

The node values come from samples of the true surface (every mesh vertex plus
seeded area-uniform points, ``SAMPLES_PER_AREA`` per square spacing): the distance
to the nearest sample is at least the true distance and at most it plus the
samples' covering radius rho. The sign comes from a flood fill of the nodes within
one cell of the surface (the nodes it does not reach are inside), so a non-convex
closed mesh (an L, a mug) keeps its true surface, cavities included. Nodes inside
need no more than their sign (any point inside is a contact), so only the nodes
outside and within the band are looked up among the samples.

Error bound: for a point outside the object between ``sqrt(3) h`` and ``band -
sqrt(3) h`` from it (h the node spacing), the trilinear value is within ``sqrt(3)/2
h + rho`` of the true distance: the interpolant is a convex combination of node
values, each within the distance to its node plus rho of the true value, and that
distance averages at most sqrt(3)/2 h over a cell (2.7 mm for h = 2 mm and the
estimated rho of 1 mm; random samples have no hard covering radius, so the tests
check the total against the exact hull). Where the distance is smooth, as it is on
the phalanx-radius offset surface where contact is decided, the error is far
smaller, (3/8) h^2 kappa with kappa <= 1 / radius: 0.06-0.13 mm measured, 0.2 mm
checked (``test_object_geometry.py``).

``closest_points`` refines a point onto the true surface exactly: the nearest point
of the triangles of its nearest samples (point-triangle distance, Ericson,
"Real-Time Collision Detection", 5.1.5).
"""

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

GRID_SPACING = 0.002       # m, node spacing h: (3/8) h^2 / 6.5 mm ~ 0.23 mm at the contact
SAMPLE_SPACING = 0.001     # m, surface samples are SAMPLES_PER_AREA per square of this
SAMPLES_PER_AREA = 4       # area-uniform samples per SAMPLE_SPACING^2 of surface
CANDIDATE_SAMPLES = 12     # nearest samples whose triangles the exact refinement tests
_SEED = 0                  # the surface sampling is seeded: one object, one grid
_CACHED_GRIDS = 8          # grids kept: a new pose of the same object reuses its grid
_GRIDS = {}                # (geometry, band, spacing) -> DistanceGrid, oldest first


def triangle_areas(corners) -> np.ndarray:
    """Areas (T,) m^2 of triangles given as corners (T, 3, 3) m."""
    return 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                         corners[:, 2] - corners[:, 0]), axis=-1)


def surface_samples(vertices, triangles, spacing: float = SAMPLE_SPACING):
    """Points (N, 3) m on the surface and the triangle (N,) each lies on.

    Every vertex (on one of its triangles) and seeded area-uniform points,
    SAMPLES_PER_AREA per spacing^2 of area: the count follows the area, not the
    triangle count, so slivers cost nothing extra.
    """
    vertices = np.asarray(vertices, dtype=float)
    triangles = np.asarray(triangles, dtype=int)
    corners = vertices[triangles]                                        # (T, 3, 3)
    areas = triangle_areas(corners)
    count = int(np.ceil(SAMPLES_PER_AREA * areas.sum() / spacing ** 2))
    rng = np.random.default_rng(_SEED)
    chosen = rng.choice(len(triangles), size=count, p=areas / areas.sum())
    u, v = rng.random((2, count))
    flip = u + v > 1.0
    u, v = np.where(flip, 1.0 - u, u), np.where(flip, 1.0 - v, v)
    c = corners[chosen]
    points = c[:, 0] + u[:, None] * (c[:, 1] - c[:, 0]) + v[:, None] * (c[:, 2] - c[:, 0])
    owner = np.full(len(vertices), -1)
    owner[triangles.ravel()] = np.repeat(np.arange(len(triangles)), 3)
    used = owner >= 0
    return (np.vstack([vertices[used], points]),
            np.concatenate([owner[used], chosen]))


def closest_on_triangles(points, corners) -> np.ndarray:
    """Closest points (..., 3) m on triangles corners (..., 3, 3) m to points (..., 3) m.

    Ericson's region test, vectorised: vertex, edge or face region of each point.
    """
    a, b, c = corners[..., 0, :], corners[..., 1, :], corners[..., 2, :]
    ab, ac, ap = b - a, c - a, points - a
    d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
    bp = points - b
    d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
    cp = points - c
    d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(invalid='ignore', divide='ignore'):
        face_v = vb / (va + vb + vc)
        face_w = vc / (va + vb + vc)
        ab_t = d1 / (d1 - d3)
        ac_t = d2 / (d2 - d6)
        bc_t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    result = a + np.nan_to_num(face_v)[..., None] * ab + np.nan_to_num(face_w)[..., None] * ac
    # Ericson tests A, B, AB, C, AC, BC in turn; applied in reverse, his first test wins.
    regions = [
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
         b + np.nan_to_num(bc_t)[..., None] * (c - b)),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + np.nan_to_num(ac_t)[..., None] * ac),
        ((d6 >= 0) & (d5 <= d6), c),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + np.nan_to_num(ab_t)[..., None] * ab),
        ((d3 >= 0) & (d4 <= d3), b),
        ((d1 <= 0) & (d2 <= 0), a),
    ]
    for mask, value in regions:
        result = np.where(mask[..., None], value, result)
    return result


@dataclass(frozen=True)
class DistanceGrid:
    """Signed distance of an object (object frame) on a regular grid of nodes.

    origin (3,) m is the first node, spacing h m; values (nx, ny, nz) m are signed
    distances (negative inside), saturated at +-band m, and cell_values (nx - 1,
    ny - 1, nz - 1, 8) the same per cell, its corners in the order 4 ix + 2 iy + iz;
    corners (T, 3, 3) m are the
    true surface's triangles and samples (N, 3) m points on them, sample_triangle (N,)
    the triangle of each, for the exact refinement.
    """

    origin: np.ndarray
    spacing: float
    values: np.ndarray
    cell_values: np.ndarray
    band: float
    covering: float
    corners: np.ndarray
    samples: np.ndarray
    sample_triangle: np.ndarray
    tree: cKDTree

    @classmethod
    def of_mesh(cls, vertices, triangles, band: float, spacing: float = GRID_SPACING
                ) -> 'DistanceGrid':
        """The grid of a closed mesh (V, 3) m, (T, 3), exact out to band (m) beyond it."""
        vertices = np.asarray(vertices, dtype=float)
        triangles = np.asarray(triangles, dtype=int)
        if not (np.isfinite(spacing) and spacing > 0.0 and np.isfinite(band) and band > 0.0):
            raise ValueError(f'spacing and band must be positive, got {spacing}, {band}')
        key = (vertices.tobytes(), triangles.tobytes(), float(band), float(spacing))
        if key in _GRIDS:
            return _GRIDS[key]
        samples, owner = surface_samples(vertices, triangles)
        tree = cKDTree(samples)
        # One cell beyond the band on every side, so that a saturated node bounds it.
        low = vertices.min(axis=0) - band - spacing
        counts = np.ceil((vertices.max(axis=0) + band + spacing - low) / spacing).astype(int) + 1
        # The nodes nearest the samples, and every node's distance to them (a C pass).
        marked = np.zeros(counts, dtype=bool)
        marked[tuple(np.rint((samples - low) / spacing).astype(int).T)] = True
        rough = ndimage.distance_transform_edt(~marked) * spacing
        # The marked nodes and their neighbours are a shell no 6-connected path of
        # nodes crosses (the samples are closer than a cell): the nodes the outside
        # does not reach are inside.
        shell = rough <= spacing
        inside = ndimage.binary_fill_holes(shell) & ~shell
        # Only the nodes outside and within the band need the nearest sample; inside,
        # any negative value makes a contact, so the rough distance serves.
        query = ~inside & (rough <= band + spacing)
        axes = [low[k] + spacing * np.arange(counts[k]) for k in range(3)]
        distance = np.minimum(rough, band)
        nodes = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1)[query]
        distance[query] = np.minimum(
            tree.query(nodes, distance_upper_bound=band, workers=-1)[0], band)
        # The estimated covering radius of the samples: the mean gap of area-uniform
        # points, times 2 for the tail (checked against the exact surface in the tests).
        covering = 2.0 * SAMPLE_SPACING / np.sqrt(SAMPLES_PER_AREA)
        values = np.where(inside, -distance, distance).astype(np.float32)
        cells = np.stack([values[i:i + counts[0] - 1, j:j + counts[1] - 1, k:k + counts[2] - 1]
                          for i in (0, 1) for j in (0, 1) for k in (0, 1)], axis=-1)
        grid = cls(origin=low, spacing=float(spacing), values=values, cell_values=cells,
                   band=float(band),
                   covering=float(covering), corners=vertices[triangles], samples=samples,
                   sample_triangle=owner, tree=tree)
        _GRIDS[key] = grid
        if len(_GRIDS) > _CACHED_GRIDS:
            _GRIDS.pop(next(iter(_GRIDS)))
        return grid

    @property
    def error_bound(self) -> float:
        """Worst-case error (m) of distance() from sqrt(3) h to band - sqrt(3) h outside."""
        return float(np.sqrt(3.0) / 2.0 * self.spacing + self.covering)

    def distance(self, points, with_gradient: bool = False):
        """Signed distance (...) m at points (..., 3) m, and optionally its gradient (..., 3).

        Trilinear in the cell of each point; a point beyond the grid adds its
        distance to the grid's box (it is then farther than the band anyway).
        """
        dtype = np.asarray(points).dtype
        return self.distance_at(
            (points - self.origin.astype(dtype)) / dtype.type(self.spacing), with_gradient)

    def distance_at(self, u, with_gradient: bool = False):
        """distance() at grid coordinates u (..., 3): (point - origin) / spacing."""
        dtype = u.dtype
        top = (np.array(self.values.shape) - 1).astype(dtype)
        clamped = np.clip(u, dtype.type(0.0), top)
        beyond = u - clamped
        outside = np.sqrt(np.einsum('...i,...i->...', beyond, beyond)) * dtype.type(self.spacing)
        index = np.minimum(clamped.astype(np.int32), (top - 1).astype(np.int32))
        t = clamped - index
        _, ny, nz = self.cell_values.shape[:3]
        # One gather of each cell's 8 corner values, k = 4 ix + 2 iy + iz.
        v = self.cell_values.reshape(-1, 8)[(index[..., 0] * ny + index[..., 1]) * nz
                                            + index[..., 2]]
        v = np.moveaxis(v, -1, 0)
        tx, ty, tz = t[..., 0], t[..., 1], t[..., 2]
        # Interpolate along z, then y, then x.
        z00, z01 = v[0] + tz * (v[1] - v[0]), v[2] + tz * (v[3] - v[2])
        z10, z11 = v[4] + tz * (v[5] - v[4]), v[6] + tz * (v[7] - v[6])
        y0, y1 = z00 + ty * (z01 - z00), z10 + ty * (z11 - z10)
        value = y0 + tx * (y1 - y0) + outside
        if not with_gradient:
            return value
        gx = y1 - y0
        gy = (1 - tx) * (z01 - z00) + tx * (z11 - z10)
        dz = [v[1] - v[0], v[3] - v[2], v[5] - v[4], v[7] - v[6]]
        gz = ((1 - tx) * ((1 - ty) * dz[0] + ty * dz[1])
              + tx * ((1 - ty) * dz[2] + ty * dz[3]))
        return value, np.stack([gx, gy, gz], axis=-1) / self.spacing

    def closest_points(self, points) -> np.ndarray:
        """Closest points (..., 3) m of the true surface to points (..., 3) m.

        Exact over the triangles of the CANDIDATE_SAMPLES nearest samples (a point
        always lands on the surface, and on its nearest triangle unless that has no
        sample near it, when a neighbour's point is as near within its width).
        """
        points = np.asarray(points, dtype=float)
        flat = points.reshape(-1, 3)
        if not len(flat):
            return points
        _, nearest = self.tree.query(flat, k=CANDIDATE_SAMPLES)
        corners = self.corners[self.sample_triangle[nearest]]            # (M, C, 3, 3)
        candidates = closest_on_triangles(flat[:, None, :], corners)     # (M, C, 3)
        best = np.argmin(((candidates - flat[:, None, :]) ** 2).sum(-1), axis=-1)
        return candidates[np.arange(len(flat)), best].reshape(points.shape)

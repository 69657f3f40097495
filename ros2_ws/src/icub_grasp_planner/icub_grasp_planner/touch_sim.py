"""The touch-phase simulator (eq. 12), vectorised over candidates, PIOPE samples and steps.

Every finger follows its template path (eqs. 13, 14) and stops at its first contact.
Phalanges are capsules of the hand's ``phalanx_radius`` around their axes, each axis
sampled at a few points; the table is a half-space under the object's bottom face.
The object is one of two representations, chosen by its complexity:

- a convex polyhedron of at most ``HALF_SPACE_FACE_LIMIT`` faces (the presets) as
  half-spaces: the distance of a point to it is the largest distance to its face
  planes, exact over the faces, slightly short near edges and corners (an edge is
  approached as if its two faces extended), which errs toward earlier contact;
- any other object (a hull of more faces, a point cloud's hull, a closed non-convex
  mesh's true surface) as a signed-distance grid (``object_geometry.DistanceGrid``),
  whose cost per point does not grow with the face count: trilinear distances for
  the search, the contact point then moved exactly onto the true surface.

The first step in contact is found
on a coarse phi grid (phalanx middles and ends) and refined by regula falsi on the
clearance between the last free and the first touching step. At that posture the
contact point is the point of the object surface nearest the touching phalanx (the
mean over that phalanx's points within ``CONTACT_TOLERANCE`` of the nearest, so that
a pad lying flat on a face touches at its middle, projected onto the object).

A finger's touch is good when its first contact is with the object (not the
table), on the distal link (the fingertip pad), not at the path's first posture
(it would start inside the object), and the pad normal is within
``normal_angle_limit`` of the inward surface normal. A sample grasps stably when
every finger's touch is good and the palm does not overlap the object. Optionally
(``antipodal_friction`` > 0, not in the paper) the thumb must also oppose the other
fingers within friction cones, a force-balance check the paper's rule lacks; and
(``holding_mass`` > 0, not in the paper either) the contacts must hold the object's
weight with friction ``holding_friction`` and normal forces in the fingers' ranges
(``holding.holds``): a sample that fails counts as not grasped.
"""

from dataclasses import dataclass

from icub_hand_description import HandDescription
import numpy as np

from icub_grasp_planner.holding import holds
from icub_grasp_planner.kinematics import finger_chains
from icub_grasp_planner.object_geometry import DistanceGrid, GRID_SPACING
from icub_grasp_planner.objects import ObjectModel
from icub_grasp_planner.template import first_run, template_motors

CONTACT_TOLERANCE = 0.0005     # m: points this close to the nearest one share the contact
REFINEMENT_ITERATIONS = 2      # regula falsi steps on the contact angle
MAX_CHUNK_ELEMENTS = 4_000_000  # largest candidate x sample x step x point x plane array
SURFACE_PROJECTIONS = 4        # face projections that put a contact point on the object
# More faces than this and the object is a distance grid: the half-spaces cost one pass
# per face and point, the grid about GRID_COST passes whatever the face count.
HALF_SPACE_FACE_LIMIT = 16
GRID_COST = 24                 # planes-equivalent memory per grid query, for the chunks
GRID_BAND_CELLS = 2            # grid exact this many cells beyond the phalanx radius
# Directions (besides both boxes' axes) of the separating-axis palm test of a grid
# object: a bounded set, so a many-faced hull costs no more; missing an axis can only
# report an overlap that is not there (conservative).
PALM_TEST_DIRECTIONS = 64


@dataclass(frozen=True)
class TouchConfig:
    """Sampling of the template and the stability rule of the simulator."""

    phi_start: float = 0.0                   # rad, template angle of the first step
    phi_end: float = np.radians(150.0)       # rad, template angle of the last step
    steps: int = 20                          # samples of phi along the path
    points_per_phalanx: int = 3              # samples along each phalanx axis
    normal_angle_limit: float = np.radians(60.0)   # rad, pad normal vs surface normal
    antipodal_friction: float = 0.0          # friction coefficient of the antipodal check; 0 = off
    holding_mass: float = 0.0                # kg, object mass of the holding check; 0 = off
    holding_friction: float = 0.5            # Coulomb coefficient of the holding check
    holding_force_min: tuple = (0.5, 0.25, 0.25)   # N, each finger's least normal force
    holding_force_max: tuple = (4.0, 2.0, 2.0)     # N, each finger's largest normal force

    def __post_init__(self):
        if not (np.isfinite(self.phi_start) and np.isfinite(self.phi_end)
                and self.phi_end > self.phi_start):
            raise ValueError(f'phi_end must exceed phi_start, got {self.phi_start}, '
                             f'{self.phi_end}')
        if self.steps < 2 or self.points_per_phalanx < 2:
            raise ValueError('steps and points_per_phalanx must be at least 2')
        if not (np.isfinite(self.antipodal_friction) and self.antipodal_friction >= 0.0):
            raise ValueError(f'antipodal_friction must be >= 0, got {self.antipodal_friction}')
        if not (np.isfinite(self.holding_mass) and self.holding_mass >= 0.0
                and np.isfinite(self.holding_friction) and self.holding_friction >= 0.0):
            raise ValueError(f'holding_mass and holding_friction must be >= 0, got '
                             f'{self.holding_mass}, {self.holding_friction}')
        if not 0.0 < self.normal_angle_limit <= np.pi:
            raise ValueError(f'normal_angle_limit must be in (0, pi], got '
                             f'{self.normal_angle_limit}')

    @property
    def phi(self) -> np.ndarray:
        """Template angles (T,) rad of the steps."""
        return np.linspace(self.phi_start, self.phi_end, self.steps)


@dataclass(frozen=True)
class TouchOutcome:
    """Result for P candidates x S samples x F fingers.

    contacts (P, S, F, 3) m in the object frame: the contact point, or for a finger
    that touches nothing the fingertip at the end of its path (NaN for a finger
    whose spiral is nowhere reachable); touched (P, S, F):
    first contact found on the object; good (P, S, F): a good fingertip touch;
    contact_phi (P, S, F) rad; stable (P, S); palm_clear (S,).
    """

    contacts: np.ndarray
    touched: np.ndarray
    good: np.ndarray
    contact_phi: np.ndarray
    stable: np.ndarray
    palm_clear: np.ndarray

    @staticmethod
    def concatenate(parts) -> 'TouchOutcome':
        """One outcome of the samples of parts, in order."""
        return TouchOutcome(**{field: np.concatenate([getattr(p, field) for p in parts],
                                                     0 if field == 'palm_clear' else 1)
                               for field in TouchOutcome.__dataclass_fields__})

    def samples(self, start: int, stop: int | None = None) -> 'TouchOutcome':
        """The outcome of samples start to stop (exclusive) only."""
        return TouchOutcome(**{field: (getattr(self, field)[start:stop]
                                       if field == 'palm_clear'
                                       else getattr(self, field)[:, start:stop])
                               for field in TouchOutcome.__dataclass_fields__})


def dot_rows(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Products (..., M) of points (..., 3) and matrix (3, M), as one matrix product.

    numpy multiplies a stacked operand slice by slice; flattened, the same dot
    products are a single BLAS call, several times faster for the small slices here.
    """
    return (points.reshape(-1, points.shape[-1]) @ matrix).reshape(points.shape[:-1] + (-1,))


def quaternion_matrix(quaternion) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class Interrupted(Exception):
    """A simulation stopped by its interrupt callback."""


def _nearest_link(obj, table):
    """The link (P, S) nearest the object or the table, and a picker of its entries.

    obj, table: distances (P, S, L, K) m of every link's points; the picker takes an
    array (P, S, L, K, ...) to its entries (P, S, K, ...) on that link.
    """
    link = np.argmin(np.minimum(obj, table).min(axis=-1), axis=-1)

    def on_link(array):
        index = link.reshape(link.shape + (1,) * (array.ndim - link.ndim))
        return np.take_along_axis(array, index, axis=link.ndim)[:, :, 0]

    return link, on_link


class TouchSimulator:
    """Touch phase of the hand's fingers on one object at an estimated pose (palm frame)."""

    def __init__(self, hand: HandDescription, model: ObjectModel, position, rotation,
                 config: TouchConfig = TouchConfig()):
        self.hand = hand
        self.chains = list(finger_chains(hand).values())
        self.model = model
        self.config = config
        self.position = np.asarray(position, dtype=float)
        self.rotation = np.asarray(rotation, dtype=float)
        self.radius = np.array([c.finger.phalanx_radius for c in self.chains])
        # Face planes at the estimated pose, then the table as the half-space under the
        # object's bottom face (its distance n.x - d is the height above the table).
        up = self.rotation[:, 2]
        normals = np.vstack([model.normals @ self.rotation.T, up])
        offsets = np.concatenate([model.offsets + normals[:-1] @ self.position,
                                  [model.bottom + up @ self.position]])
        self.plane_normals, self.plane_offsets = normals, offsets
        self.fractions = np.linspace(0.0, 1.0, config.points_per_phalanx)
        self.grid = None
        if model.surface is not None or model.normals.shape[0] > HALF_SPACE_FACE_LIMIT:
            vertices, triangles = (model.surface if model.surface is not None
                                   else (model.vertices, model.triangles))
            self.grid = DistanceGrid.of_mesh(
                vertices, triangles, band=float(self.radius.max())
                + GRID_BAND_CELLS * GRID_SPACING)
            # The palm test's axes and the hull's extent along each, once per object.
            k = np.arange(PALM_TEST_DIRECTIONS) + 0.5
            polar, azimuth = np.arccos(1.0 - 2.0 * k / PALM_TEST_DIRECTIONS), np.pi * (
                1.0 + np.sqrt(5.0)) * k
            spiral = np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar),
                               np.cos(polar)], axis=-1)
            self._palm_axes = np.vstack([np.eye(3), self.rotation.T, spiral @ self.rotation.T])
            projected = ((self.rotation @ model.vertices.T).T + self.position) @ self._palm_axes.T
            self._palm_extent = projected.min(axis=0), projected.max(axis=0)

    def palm_clear(self, offsets) -> np.ndarray:
        """Whether the palm box misses the object (S,) at each offset (S, 3) m.

        Separating-axis test on the palm's and the object's face normals (a grid
        object's hull: the palm's and object's axes and PALM_TEST_DIRECTIONS more).
        """
        half = self.hand.palm_size / 2.0
        if self.grid is None:
            corners = (self.rotation @ self.model.vertices.T).T + self.position
            axes = np.vstack([np.eye(3), self.plane_normals[:-1]])          # (A, 3)
            projected = corners @ axes.T                                    # (V, A)
            extent = projected.min(axis=0), projected.max(axis=0)
        else:
            axes, extent = self._palm_axes, self._palm_extent
        box_center = axes @ self.hand.palm_center
        box_radius = np.abs(axes) @ half
        shift = np.asarray(offsets, dtype=float) @ axes.T                   # (S, A)
        low = extent[0] + shift
        high = extent[1] + shift
        separated = (low > box_center + box_radius) | (high < box_center - box_radius)
        return separated.any(axis=-1)

    def _paths(self, frames, alpha, beta, phi):
        """Reachability (P, F, T) and phalanx points (P, F, T, L, K, 3) m along phi (T,).

        frames: each finger's flexion frame per candidate (``FingerChain.frame``).
        """
        run, points = [], []
        for f, chain in enumerate(self.chains):
            q, m, reachable = template_motors(chain, alpha[..., f, None], beta[..., f, None], phi)
            run.append(reachable)
            points.append(chain.phalanx_points(None, q, m, self.fractions, frames[f]))
        return np.stack(run, -2), np.stack(points, -5)

    def simulate(self, theta0, alpha, beta, offsets, interrupt=None) -> TouchOutcome:
        """Simulate candidates (P, F) each of theta0, alpha (m), beta (rad) at offsets (S, 3) m.

        Samples are simulated in chunks that bound the memory used; interrupt() is
        called between chunks and raises Interrupted when it returns True.
        """
        theta0, alpha, beta = (np.asarray(v, dtype=float) for v in (theta0, alpha, beta))
        offsets = np.asarray(offsets, dtype=float).reshape(-1, 3)
        per_sample = (theta0.shape[0] * len(self.chains) * self.config.steps * 3
                      * (self.config.points_per_phalanx - 1))
        cost = self.plane_normals.shape[0] if self.grid is None else GRID_COST
        chunk = max(1, MAX_CHUNK_ELEMENTS // (per_sample * cost))
        parts = []
        for start in range(0, offsets.shape[0], chunk):
            if interrupt is not None and parts and interrupt():
                raise Interrupted('touch simulation interrupted')
            parts.append(self._simulate(theta0, alpha, beta, offsets[start:start + chunk]))
        return parts[0] if len(parts) == 1 else TouchOutcome.concatenate(parts)

    def _simulate(self, theta0, alpha, beta, offsets) -> TouchOutcome:
        """Simulate one chunk of samples (see simulate)."""
        phi = self.config.phi
        # Each finger's flexion frame per candidate (P, 1, 3), for the paths and the refinement.
        frames = [chain.frame(theta0[:, f, None]) for f, chain in enumerate(self.chains)]
        reachable, points = self._paths(frames, alpha, beta, phi)
        run = first_run(reachable)                                          # (P, F, T)
        # Coarse search over the steps: the points at the middle and end of every
        # phalanx (joint 1 does not move), in float32 since it is the bulk of the work.
        moving = points[..., 1:, :].reshape(points.shape[:3] + (-1, 3)).astype(np.float32)
        # (S, planes); a grid object needs only the table's (the last) plane.
        used = slice(None) if self.grid is None else slice(-1, None)
        sample_planes = self.plane_offsets[used] + offsets @ self.plane_normals[used].T
        if self.grid is None:
            obstacle = self._half_space_clearance(moving, sample_planes)
        else:
            obstacle = np.minimum(*self._grid_distances(moving[:, None], sample_planes,
                                                        offsets, sample_axis=1))
        clearance = obstacle.min(axis=-1) - self.radius[:, None].astype(np.float32)
        clearance = np.where(run[:, None], clearance, np.inf)               # (P,S,F,T)
        touching = clearance <= 0.0
        touched_any = touching.any(axis=-1)
        first = np.argmax(touching, axis=-1)                                # (P,S,F)
        starts_inside = touched_any & (first == np.argmax(run, axis=-1)[:, None])
        touched = touched_any & ~starts_inside
        before = np.maximum(first - 1, 0)
        run_end = phi[reachable.shape[-1] - 1 - np.argmax(run[..., ::-1], axis=-1)]
        low = np.where(touched, phi[before], run_end[:, None])
        high = np.where(touched, phi[first], run_end[:, None])
        g_low = np.take_along_axis(clearance, before[..., None], -1)[..., 0].astype(float)
        g_high = np.take_along_axis(clearance, first[..., None], -1)[..., 0].astype(float)
        states = [self._refine(f, frames[f], alpha, beta, sample_planes, offsets, low[..., f],
                               high[..., f], g_low[..., f], g_high[..., f], touched[..., f])
                  for f in range(len(self.chains))]
        contact_phi = np.stack([state[0] for state in states], -1)
        contacts_palm = np.stack([state[1] for state in states], -2)        # (P,S,F,3)
        on_object = touched & ~np.stack([state[2] for state in states], -1)
        good = on_object & np.stack([state[3] for state in states], -1)
        if self.config.antipodal_friction > 0.0:
            normals = np.stack([state[4] for state in states], -2)           # (P,S,F,3)
            good = good & self.antipodal(contacts_palm, normals)[..., None]
        if self.config.holding_mass > 0.0:
            good = good & self.holding(contacts_palm, np.stack(
                [state[4] for state in states], -2), offsets, good.all(axis=-1))[..., None]
        palm_clear = self.palm_clear(offsets)
        contacts = dot_rows(contacts_palm - self.position - offsets[:, None, :], self.rotation)
        contacts = np.where(run.any(axis=-1)[:, None, :, None], contacts, np.nan)
        return TouchOutcome(contacts=contacts, touched=on_object, good=good,
                            contact_phi=contact_phi,
                            stable=good.all(axis=-1) & palm_clear[None, :],
                            palm_clear=palm_clear)

    def _half_space_clearance(self, moving, sample_planes) -> np.ndarray:
        """Distance (P, S, F, T, N) m of points moving (P, F, T, N, 3) to object or table.

        float32, planes outermost, so that every step is one elementwise pass.
        """
        projected = np.moveaxis(dot_rows(moving, self.plane_normals.T.astype(np.float32)),
                                -1, 0)
        planes = sample_planes.T.astype(np.float32)[:, None, :, None, None, None]
        table = projected[-1][:, None] - planes[-1]                         # (P,S,F,T,N)
        obstacle = projected[0][:, None] - planes[0]
        for k in range(1, projected.shape[0] - 1):
            np.maximum(obstacle, projected[k][:, None] - planes[k], out=obstacle)
        np.minimum(obstacle, table, out=obstacle)
        return obstacle

    def _grid_distances(self, points, sample_planes, offsets, sample_axis=1,
                        with_gradient=False):
        """Signed distances to the object and the table of palm-frame points (..., 3) m.

        points have a sample axis at sample_axis (size S or 1, for offsets (S, 3) m)
        and keep their dtype; with_gradient adds the object distance's unit outward
        gradient (..., 3) in the palm frame.
        """
        dtype = points.dtype
        lead = (1,) * sample_axis
        trail = (1,) * (points.ndim - 2 - sample_axis)
        table = (dot_rows(points, self.plane_normals[-1, :, None].astype(dtype))[..., 0]
                 - sample_planes[:, -1].astype(dtype).reshape(lead + (-1,) + trail))
        # Grid coordinates of the object frame x_o = R^T (x - position - offset):
        # u = x R / h - ((position + offset) R + origin) / h, the offset's part per sample.
        grid = self.grid
        u = dot_rows(points, (self.rotation / grid.spacing).astype(dtype))
        u = u - (((self.position + offsets) @ self.rotation + grid.origin) / grid.spacing
                 ).astype(dtype).reshape(lead + (-1,) + trail + (3,))
        if not with_gradient:
            return grid.distance_at(u), table
        distance, gradient = grid.distance_at(u, with_gradient=True)
        gradient = dot_rows(gradient, self.rotation.T)
        gradient /= np.maximum(np.linalg.norm(gradient, axis=-1, keepdims=True), 1e-12)
        return distance, table, gradient

    def holding(self, contacts, normals, offsets, candidates) -> np.ndarray:
        """Whether the contacts hold the object's weight (P, S) (``holding.holds``).

        contacts (P, S, F, 3) m and outward normals (P, S, F, 3), palm frame, at
        offsets (S, 3) m; only the candidates (P, S) are checked, the rest pass (their
        fingers already fail). Gravity is along -z of the object, which stands upright
        on the table, and acts at its centre.
        """
        held = np.ones(candidates.shape, dtype=bool)
        if candidates.any():
            centre = np.broadcast_to(self.position + offsets, contacts.shape[:2] + (3,))
            config = self.config
            held[candidates] = holds(contacts[candidates], -normals[candidates],
                                     centre[candidates], config.holding_mass,
                                     config.holding_friction,
                                     np.asarray(config.holding_force_min, dtype=float),
                                     np.asarray(config.holding_force_max, dtype=float),
                                     self.rotation[:, 2])
        return held

    def antipodal(self, contacts, normals) -> np.ndarray:
        """Whether thumb and the other fingers (as one) oppose within friction cones (P, S).

        The two virtual fingers: the first finger (the thumb) and the mean of the
        others; contacts (P, S, F, 3) m, outward normals (P, S, F, 3). Antipodal when
        the line between the two contact points lies inside both friction cones of
        half-angle atan(antipodal_friction) (Nguyen's two-finger condition).
        """
        inward_thumb = -normals[..., 0, :]
        inward_rest = -normals[..., 1:, :].mean(axis=-2)
        inward_rest /= np.maximum(np.linalg.norm(inward_rest, axis=-1, keepdims=True), 1e-12)
        line = contacts[..., 1:, :].mean(axis=-2) - contacts[..., 0, :]
        line /= np.maximum(np.linalg.norm(line, axis=-1, keepdims=True), 1e-12)
        cone = np.cos(np.arctan(self.config.antipodal_friction))
        return (((inward_thumb * line).sum(-1) >= cone)
                & ((inward_rest * -line).sum(-1) >= cone))

    def _refine(self, f, frame, alpha, beta, sample_planes, offsets, low, high, g_low,
                g_high, touched):
        """Regula falsi on phi between the last free and first touching step of finger f.

        frame: finger f's flexion frame per candidate. Returns the contact phi (P, S),
        the contact point (P, S, 3) m in the palm frame (the fingertip where the finger
        touches nothing), whether the contact is with the table (P, S), whether it is a
        good fingertip touch (P, S) and the outward surface normal (P, S, 3) there.
        """
        for _ in range(REFINEMENT_ITERATIONS):
            with np.errstate(invalid='ignore', divide='ignore'):
                share = np.where(touched, np.clip(g_low / (g_low - g_high), 0.0, 1.0), 1.0)
            phi = low + share * (high - low)
            points, _ = self._posture(f, frame, alpha, beta, phi, with_pad_normal=False)
            if self.grid is None:
                projected = (dot_rows(points, self.plane_normals.T)
                             - sample_planes[:, None, None, :])
                nearest = np.minimum(projected[..., :-1].max(axis=-1), projected[..., -1])
            else:
                nearest = np.minimum(*self._grid_distances(points, sample_planes, offsets))
            clearance = nearest.min(axis=(-1, -2)) - self.chains[f].finger.phalanx_radius
            free = touched & (clearance > 0.0)
            low, g_low = np.where(free, phi, low), np.where(free, clearance, g_low)
            high, g_high = np.where(free, high, phi), np.where(free, g_high, clearance)
        phi = np.where(touched, high, low)
        state = self._finger_state if self.grid is None else self._finger_state_on_grid
        point, hits_table, good, tip, normal = state(f, frame, alpha, beta, phi, sample_planes,
                                                     offsets)
        return phi, np.where(touched[..., None], point, tip), hits_table, good, normal

    def _posture(self, f, frame, alpha, beta, phi, with_pad_normal=True):
        """Phalanx points (P, S, L, K, 3) m and pad normals (P, S, 3) of finger f at phi.

        frame: finger f's flexion frame per candidate, each (P, 1, 3). The normals are
        None unless with_pad_normal.
        """
        chain = self.chains[f]
        q1, distal, _ = template_motors(chain, alpha[:, f, None], beta[:, f, None], phi)
        points = chain.phalanx_points(None, q1, distal, self.fractions, frame)
        return points, (chain.pad_normal(None, q1, distal, frame) if with_pad_normal else None)

    def _onto_object(self, point, sample_faces):
        """Move points (P, S, 3) m outside the object onto it by projections onto faces.

        The face-plane projection of a point beyond an edge lies outside the face;
        a few projections onto the most violated face bring it onto the edge.
        """
        normals = self.plane_normals[:-1]
        for _ in range(SURFACE_PROJECTIONS):
            excess = dot_rows(point, normals.T) - sample_faces               # (P, S, faces)
            worst = np.argmax(excess, axis=-1)
            amount = np.maximum(np.take_along_axis(excess, worst[..., None], -1), 0.0)
            point = point - amount * normals[worst]
        return point

    def _finger_state(self, f, frame, alpha, beta, phi, sample_planes, offsets=None):
        """Contact point, table contact, tip quality, fingertip, surface normal at phi (P, S)."""
        points, pad = self._posture(f, frame, alpha, beta, phi)
        projected = dot_rows(points, self.plane_normals.T) - sample_planes[:, None, None, :]
        obj, table = projected[..., :-1].max(axis=-1), projected[..., -1]
        link, on_link = _nearest_link(obj, table)
        link_nearest, link_obj = on_link(np.minimum(obj, table)), on_link(obj)   # (P,S,K)
        link_table, link_points = on_link(table), on_link(points)            # (P,S,K,3)
        closest = link_nearest.min(axis=-1)
        weight = (link_nearest <= closest[..., None] + CONTACT_TOLERANCE).astype(float)
        face_normal = self.plane_normals[np.argmax(on_link(projected)[..., :-1], axis=-1)]
        surface = link_points - link_obj[..., None] * face_normal            # (P,S,K,3)
        point = (weight[..., None] * surface).sum(-2) / weight.sum(-1)[..., None]
        point = self._onto_object(point, sample_planes[:, :-1])
        best = np.argmin(link_nearest, axis=-1)[..., None]
        normal = np.take_along_axis(face_normal, best[..., None], -2)[..., 0, :]
        hits_table = np.take_along_axis(link_table < link_obj, best, -1)[..., 0]
        aligned = -(pad * normal).sum(-1) >= np.cos(self.config.normal_angle_limit)
        return point, hits_table, (link == 2) & aligned, points[..., -1, -1, :], normal

    def _finger_state_on_grid(self, f, frame, alpha, beta, phi, sample_planes, offsets):
        """_finger_state of a grid object: the same rule, distances from the grid.

        The surface point of a phalanx point is its grid projection (the point minus
        its distance along the gradient); their weighted mean is then moved exactly
        onto the true surface (``DistanceGrid.closest_points``). The outward normal is
        the gradient at the nearest point, the direction of its nearest surface point.
        """
        points, pad = self._posture(f, frame, alpha, beta, phi)
        obj, table, gradient = self._grid_distances(points, sample_planes, offsets,
                                                    with_gradient=True)
        link, on_link = _nearest_link(obj, table)
        link_nearest, link_obj = on_link(np.minimum(obj, table)), on_link(obj)   # (P,S,K)
        link_table, link_points = on_link(table), on_link(points)            # (P,S,K,3)
        link_gradient = on_link(gradient)
        closest = link_nearest.min(axis=-1)
        weight = (link_nearest <= closest[..., None] + CONTACT_TOLERANCE).astype(float)
        surface = link_points - link_obj[..., None] * link_gradient         # (P,S,K,3)
        point = (weight[..., None] * surface).sum(-2) / weight.sum(-1)[..., None]
        # Onto the true surface, in the object frame of each sample; a finger that
        # touches nothing reports its fingertip instead, so only the others are moved.
        shift = self.position + offsets[None, :, :]
        near = closest <= self.chains[f].finger.phalanx_radius + CONTACT_TOLERANCE
        local = dot_rows(point - shift, self.rotation)
        local[near] = self.grid.closest_points(local[near])
        point = dot_rows(local, self.rotation.T) + shift
        best = np.argmin(link_nearest, axis=-1)[..., None]
        normal = np.take_along_axis(link_gradient, best[..., None], -2)[..., 0, :]
        hits_table = np.take_along_axis(link_table < link_obj, best, -1)[..., 0]
        aligned = -(pad * normal).sum(-1) >= np.cos(self.config.normal_angle_limit)
        return point, hits_table, (link == 2) & aligned, points[..., -1, -1, :], normal

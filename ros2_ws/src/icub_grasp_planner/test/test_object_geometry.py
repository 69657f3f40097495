import dataclasses

import numpy as np
import pytest
import trimesh

from icub_hand_description import load_hand
from icub_grasp_planner import touch_sim
from icub_grasp_planner.object_geometry import closest_on_triangles, DistanceGrid, GRID_SPACING
from icub_grasp_planner.objects import from_mesh, from_points, PRESET_NAMES, preset
from icub_grasp_planner.piope import sample_offsets
from icub_grasp_planner.touch_sim import quaternion_matrix, TouchSimulator

HAND = load_hand()
RADIUS = HAND.fingers['index'].phalanx_radius
BAND = RADIUS + touch_sim.GRID_BAND_CELLS * GRID_SPACING
# Largest grid error (m) on the phalanx-radius offset surface +-2 mm, where contact is
# decided: (3/8) h^2 / radius = 0.23 mm for h = 2 mm at worst (0.06-0.13 measured).
CONTACT_SHELL_TOLERANCE = 0.0002
# The 52 mm block's pose at 40 deg of pitch (objects._OPPOSED_GRASPS), for a tall object.
ROTATION = quaternion_matrix((np.cos(np.radians(20.0)), 0.0, -np.sin(np.radians(20.0)), 0.0))
POSITION = np.array([0.0455, -0.0165, 0.0486])


def position(top):
    """The object's centre (3,) m in the palm frame that puts its top where the block's is."""
    return POSITION - (top - 0.015) * ROTATION[:, 2]


def candidates(count, seed):
    """Random template parameters theta0, alpha, beta (each (count, 3)) near the plans'."""
    rng = np.random.default_rng(seed)
    theta0 = np.stack([rng.uniform(1.25, 1.55, count), rng.uniform(0.0, 0.25, count),
                       np.zeros(count)], axis=-1)
    return theta0, rng.uniform(0.050, 0.0648, (count, 3)), rng.uniform(1.6, 2.0, (count, 3))


def sphere_points(count, diameter=0.055):
    k = np.arange(count) + 0.5
    polar, azimuth = np.arccos(1.0 - 2.0 * k / count), np.pi * (1.0 + np.sqrt(5.0)) * k
    return diameter / 2.0 * np.stack([np.cos(azimuth) * np.sin(polar),
                                      np.sin(azimuth) * np.sin(polar), np.cos(polar)], -1)


def cylinder(sections=64):
    mesh = trimesh.creation.cylinder(0.025, 0.080, sections=sections)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def l_step():
    """A closed L-shaped step: a 50 x 30 x 20 mm base, a 20 mm thick upright on -x."""
    profile = np.array([[-0.025, -0.025], [0.025, -0.025], [0.025, -0.005], [-0.005, -0.005],
                        [-0.005, 0.025], [-0.025, 0.025]])                     # (x, z)
    n = len(profile)
    vertices = np.vstack([np.insert(profile, 1, -0.015, axis=1),
                          np.insert(profile, 1, 0.015, axis=1)])
    sides = [[i, (i + 1) % n, n + (i + 1) % n] for i in range(n)] + \
            [[i, n + (i + 1) % n, n + i] for i in range(n)]
    fan = [(3, (3 + j) % n, (3 + j + 1) % n) for j in range(1, n - 1)]     # 3 sees all
    return vertices, np.array(sides + [list(t) for t in fan]
                              + [[n + a, n + c, n + b] for a, b, c in fan])


def mug():
    """A closed mug: outer radius 30 mm, inner 26 mm, height 70 mm, floor 6 mm."""
    profile = np.array([[0.0, -0.035], [0.030, -0.035], [0.030, 0.035], [0.026, 0.035],
                        [0.026, -0.029], [0.0, -0.029]])
    mesh = trimesh.creation.revolve(profile, sections=48)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def exact_hull_distance(model, points):
    """Signed distance (N,) m of points (N, 3) m to the convex hull, by brute force."""
    corners = model.vertices[model.triangles]
    unsigned = np.full(len(points), np.inf)
    for start in range(0, len(corners), 400):
        foot = closest_on_triangles(points[:, None], corners[None, start:start + 400])
        unsigned = np.minimum(unsigned, np.linalg.norm(foot - points[:, None], axis=-1).min(1))
    inside = (points @ model.normals.T - model.offsets).max(axis=1)
    return np.where(inside <= 0.0, inside, unsigned)


def test_closest_point_on_a_triangle_in_each_region():
    triangle = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    points = np.array([[0.2, 0.2, 1.0], [-1.0, -1.0, 0.5], [2.0, -0.5, 0.0], [0.5, -1.0, 0.3],
                       [1.0, 1.0, 0.0], [-1.0, 0.5, 0.0]])
    expected = np.array([[0.2, 0.2, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 0.0],
                         [0.5, 0.5, 0.0], [0.0, 0.5, 0.0]])
    np.testing.assert_allclose(closest_on_triangles(points, np.broadcast_to(triangle, (6, 3, 3))),
                               expected, atol=1e-12)


@pytest.mark.parametrize('name', ['sphere_cloud_2000', 'cylinder_64_mesh'])
def test_grid_distance_is_within_its_bound_of_the_exact_hull(name):
    model = (from_points(sphere_points(2000)) if name == 'sphere_cloud_2000'
             else from_mesh(*cylinder()))
    grid = DistanceGrid.of_mesh(model.vertices, model.triangles, BAND)
    rng = np.random.default_rng(7)
    points = rng.uniform(model.vertices.min(0) - BAND, model.vertices.max(0) + BAND, (2500, 3))
    exact = exact_hull_distance(model, points)
    error = np.abs(grid.distance(points) - exact)
    cell = np.sqrt(3.0) * grid.spacing
    outside = (exact >= cell) & (exact <= BAND - cell)
    shell = np.abs(exact - RADIUS) <= 0.002
    assert outside.sum() > 200 and shell.sum() > 200
    assert error[outside].max() <= grid.error_bound
    assert error[shell].max() <= CONTACT_SHELL_TOLERANCE
    # Inside, deeper than the phalanx radius, the sign is right (a contact either way).
    assert np.all(grid.distance(points[exact < -RADIUS]) < 0.0)


def test_closest_points_are_exact_on_the_hull():
    model = from_points(sphere_points(2000))
    grid = DistanceGrid.of_mesh(model.vertices, model.triangles, BAND)
    rng = np.random.default_rng(8)
    direction = rng.normal(size=(300, 3))
    points = direction / np.linalg.norm(direction, axis=1, keepdims=True) * rng.uniform(
        0.020, 0.035, (300, 1))
    foot = grid.closest_points(points)
    # On the hull's surface, and as near as the exact distance outside it.
    np.testing.assert_allclose((foot @ model.normals.T - model.offsets).max(axis=1), 0.0,
                               atol=1e-12)
    exact = exact_hull_distance(model, points)
    out = exact > 0.0
    np.testing.assert_allclose(np.linalg.norm(foot - points, axis=1)[out], exact[out],
                               atol=1e-9)


@pytest.mark.parametrize('name', PRESET_NAMES)
def test_presets_keep_their_half_spaces(name):
    item = preset(name)
    simulator = TouchSimulator(HAND, item.model, item.position,
                               quaternion_matrix(item.orientation))
    assert simulator.grid is None


def test_many_faced_objects_and_non_convex_meshes_use_the_grid():
    assert TouchSimulator(HAND, from_mesh(*cylinder()), POSITION, ROTATION).grid is not None
    l_model = from_mesh(*l_step())
    assert l_model.normals.shape[0] <= touch_sim.HALF_SPACE_FACE_LIMIT
    assert TouchSimulator(HAND, l_model, POSITION, ROTATION).grid is not None


def test_an_open_non_convex_mesh_is_planned_as_its_hull():
    vertices, triangles = l_step()
    assert from_mesh(vertices, triangles[1:]).surface is None


def test_a_large_convex_mesh_is_its_own_hull():
    vertices, triangles = cylinder(sections=300)                  # 1,200 triangles
    fast, hull = from_mesh(vertices, triangles), from_points(vertices)
    assert fast.normals.shape == hull.normals.shape == (302, 3)
    planes = np.hstack([fast.normals, fast.offsets[:, None]])
    reference = np.hstack([hull.normals, hull.offsets[:, None]])
    distance = np.linalg.norm(planes[:, None] - reference[None], axis=-1).min(axis=1)
    assert distance.max() < 1e-9


def test_l_step_keeps_its_notch():
    model = from_mesh(*l_step())
    assert model.surface is not None and not model.convex
    simulator = TouchSimulator(HAND, model, POSITION, ROTATION)
    # In the notch above the base, 8 mm from the upright's inner face and 12.5 mm over
    # the base: inside the hull, outside the L.
    notch = np.array([[0.003, 0.0, 0.0075]])
    assert (notch @ model.normals.T - model.offsets).max() < 0.0
    assert simulator.grid.distance(notch)[0] == pytest.approx(0.008, abs=2e-4)
    near_face = np.array([[-0.005 + RADIUS, 0.0, 0.015]])          # a phalanx radius away
    assert simulator.grid.distance(near_face)[0] == pytest.approx(RADIUS, abs=2e-4)


def test_mug_cavity_is_outside_the_object():
    model = from_mesh(*mug())
    grid = TouchSimulator(HAND, model, POSITION, ROTATION).grid
    cavity = np.array([[0.0, 0.0, 0.0], [0.020, 0.0, 0.010]])    # 26 and 6 mm from the wall
    inside_wall = np.array([[0.028, 0.0, 0.0]])
    np.testing.assert_allclose(grid.distance(cavity), [grid.band, 0.006], atol=2e-4)
    assert grid.distance(inside_wall)[0] <= 0.002 + 2e-4


def test_grid_and_half_spaces_agree_on_a_64_sided_cylinder(monkeypatch):
    model = from_mesh(*cylinder())
    grid_sim = TouchSimulator(HAND, model, position(0.040), ROTATION)
    monkeypatch.setattr(touch_sim, 'HALF_SPACE_FACE_LIMIT', 10 ** 9)
    plane_sim = TouchSimulator(HAND, model, position(0.040), ROTATION)
    assert grid_sim.grid is not None and plane_sim.grid is None
    theta0, alpha, beta = candidates(12, 5)
    offsets = sample_offsets((0.010, 0.010, 0.0), 0.008)
    on_grid = grid_sim.simulate(theta0, alpha, beta, offsets)
    on_planes = plane_sim.simulate(theta0, alpha, beta, offsets)
    both = on_grid.touched & on_planes.touched
    assert both.sum() > 100
    assert (on_grid.good == on_planes.good).mean() >= 0.97
    assert (on_grid.stable == on_planes.stable).mean() >= 0.95
    gap = np.linalg.norm(on_grid.contacts - on_planes.contacts, axis=-1)[both]
    assert np.median(gap) < 2e-4 and np.percentile(gap, 95) < 1e-3


def test_vectorised_and_per_sample_evaluation_agree_on_the_grid():
    simulator = TouchSimulator(HAND, from_mesh(*mug()), position(0.035), ROTATION)
    theta0, alpha, beta = candidates(3, 4)
    offsets = sample_offsets((0.010, 0.010, 0.0), 0.008)
    together = simulator.simulate(theta0, alpha, beta, offsets)
    assert together.touched.sum() > 30
    for p in range(3):
        for s in range(0, len(offsets), 6):
            alone = simulator.simulate(theta0[p:p + 1], alpha[p:p + 1], beta[p:p + 1],
                                       offsets[s:s + 1])
            np.testing.assert_array_equal(alone.good[0, 0], together.good[p, s])
            np.testing.assert_allclose(alone.contacts[0, 0], together.contacts[p, s],
                                       atol=1e-6, equal_nan=True)


def test_grid_is_built_once_per_object():
    vertices, triangles = cylinder()
    first = DistanceGrid.of_mesh(vertices, triangles, BAND)
    assert DistanceGrid.of_mesh(vertices.copy(), triangles.copy(), BAND) is first
    assert dataclasses.is_dataclass(first)

"""Planning time for objects no preset names: meshes and clouds of many faces, non-convex.

Plans, through the planner core with the node's default parameters, a 64-sided
cylinder mesh (d 50 mm, h 80 mm), a sphere (d 55 mm) as clouds of 2,000 and 50,000
points, the cylinder as a 50,000-triangle mesh, and two closed non-convex meshes (an
L-shaped step and a mug), beside the cube preset. Grasp points follow the presets'
rule: thumb on the -x side opposing index and middle (y +-9 mm) on the +x side, 7.5 mm
below the top, with the object's top where the blocks' top is (pitch 40 deg). PIOPE
+-10 mm in x and y. Prints per shape the time to build the model (hull), the
simulator (its distance grid) and the plan, the status and coverage; the last line
is JSON. --half-spaces plans every object as its hull's half-spaces (the simulator
before the distance grid) to compare; --shapes picks shapes.
"""

import argparse
import dataclasses
import json
import statistics
import time

from icub_grasp_planner import touch_sim
from icub_grasp_planner.objects import from_mesh, from_points, preset
from icub_grasp_planner.optimiser import plan
from icub_grasp_planner.piope import sample_offsets
from icub_grasp_planner.planner_node import PARAMETERS, planner_config
from icub_grasp_planner.touch_sim import quaternion_matrix, TouchSimulator
from icub_hand_description import load_hand
import numpy as np
import trimesh

PIOPE = (0.010, 0.010, 0.0)            # m, half-widths of the required PIOPE
RESOLUTION = PARAMETERS['sampling_resolution'][0]
BLOCK_CENTRE = np.array([0.0455, -0.0165, 0.0486])   # m, the 52 mm block's (palm frame)
BLOCK_GRASP_HEIGHT = 0.0075            # m above the block's centre, 7.5 mm below its top
PITCH = 40.0                           # deg
FINGER_Y = (0.0, 0.009, -0.009)        # m, thumb, index, middle


def sphere_points(count, diameter=0.055):
    """Points (count, 3) m spread evenly over a sphere (a Fibonacci lattice)."""
    k = np.arange(count) + 0.5
    polar, azimuth = np.arccos(1.0 - 2.0 * k / count), np.pi * (1.0 + np.sqrt(5.0)) * k
    return diameter / 2.0 * np.stack([np.cos(azimuth) * np.sin(polar),
                                      np.sin(azimuth) * np.sin(polar), np.cos(polar)], -1)


def l_step():
    """A closed L-shaped step (V, 3) m, (T, 3): 50 x 30 x 20 mm base, 20 x 30 mm upright on -x."""
    profile = np.array([[-0.025, -0.025], [0.025, -0.025], [0.025, -0.005], [-0.005, -0.005],
                        [-0.005, 0.025], [-0.025, 0.025]])                     # (x, z)
    return extrude_y(profile, 0.030)


def extrude_y(profile, depth):
    """A closed prism (V, 3) m, (T, 3) of a simple polygon profile (N, 2) m in (x, z).

    The caps are fans from vertex 3, which sees every other vertex of the L.
    """
    n = len(profile)
    vertices = np.vstack([np.insert(profile, 1, -depth / 2, axis=1),
                          np.insert(profile, 1, depth / 2, axis=1)])
    sides = [[i, (i + 1) % n, n + (i + 1) % n] for i in range(n)] + \
            [[i, n + (i + 1) % n, n + i] for i in range(n)]
    apex = 3
    fan = [(apex, (apex + j) % n, (apex + j + 1) % n) for j in range(1, n - 1)]
    caps = [list(t) for t in fan] + [[n + a, n + c, n + b] for a, b, c in fan]
    return vertices, np.array(sides + caps)


def mug():
    """A closed mug without handle (V, 3) m, (T, 3): d 60 mm, h 70 mm, walls 4 mm."""
    outer, inner, half, floor = 0.030, 0.026, 0.035, 0.006
    profile = np.array([[0.0, -half], [outer, -half], [outer, half], [inner, half],
                        [inner, -half + floor], [0.0, -half + floor]])
    mesh = trimesh.creation.revolve(profile, sections=48)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def shapes():
    """name -> (object model, x of the thumb's and the fingers' faces or None (hull))."""
    cylinder = trimesh.creation.cylinder(0.025, 0.080, sections=64)
    fine = trimesh.creation.cylinder(0.025, 0.080, sections=12_500)
    return {
        'cylinder_64_mesh': lambda: from_mesh(cylinder.vertices, cylinder.faces),
        'sphere_cloud_2000': lambda: from_points(sphere_points(2_000)),
        'sphere_cloud_50000': lambda: from_points(sphere_points(50_000)),
        'cylinder_50k_triangle_mesh': lambda: from_mesh(fine.vertices, fine.faces),
        'l_step_mesh': lambda: from_mesh(*l_step()),
        'mug_mesh': lambda: from_mesh(*mug()),
    }


def grasp_points(model, surface_x=None):
    """Grasp points (3, 3) m, object frame, by the presets' rule on the model's hull.

    surface_x (thumb x, fingers x) replaces the hull's where the true surface differs.
    """
    top = model.vertices[:, 2].max()
    z = top - (0.015 - BLOCK_GRASP_HEIGHT)
    points = []
    for f, y in enumerate(FINGER_Y):
        # Where the line (t, y, z) leaves the hull on the thumb's (-x) or fingers' side.
        reach = model.offsets - model.normals[:, 1] * y - model.normals[:, 2] * z
        nx = model.normals[:, 0]
        with np.errstate(divide='ignore'):
            x = (np.max(reach[nx < 0] / nx[nx < 0]) if f == 0
                 else np.min(reach[nx > 0] / nx[nx > 0]))
        if surface_x is not None:
            x = surface_x[0 if f == 0 else 1]
        points.append((x, y, z))
    return np.array(points), z


def plan_shape(hand, model, points, height, config, seed):
    """Seconds to build the simulator and to plan, and the plan, for one model."""
    rotation = quaternion_matrix((np.cos(np.radians(PITCH) / 2), 0.0,
                                  -np.sin(np.radians(PITCH) / 2), 0.0))
    position = BLOCK_CENTRE - (height - BLOCK_GRASP_HEIGHT) * rotation[:, 2]
    started = time.perf_counter()
    simulator = TouchSimulator(hand, model, position, rotation, config.touch)
    built = time.perf_counter() - started
    result = plan(hand, simulator, points, sample_offsets(PIOPE, RESOLUTION), config)
    return built, result, simulator


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=1, help='plans (seeds) per shape')
    parser.add_argument('--shapes', nargs='*', help='shape names (default: all)')
    parser.add_argument('--half-spaces', action='store_true',
                        help='plan every object as its hull half-spaces (before the grid)')
    args = parser.parse_args()
    if args.half_spaces:
        touch_sim.HALF_SPACE_FACE_LIMIT = 10 ** 9
    hand = load_hand()
    defaults = {name: default for name, (default, _) in PARAMETERS.items()}
    cube = preset('cube')
    makers = {'cube': lambda: cube.model, **shapes()}
    report = {}
    for name in args.shapes or makers:
        started = time.perf_counter()
        model = makers[name]()
        modelled = time.perf_counter() - started
        if args.half_spaces:
            model = dataclasses.replace(model, surface=None)
        surface_x = (-0.025, -0.005) if name == 'l_step_mesh' else None
        points, height = grasp_points(model, surface_x)
        if name == 'cube':
            points, height = cube.grasp_points, BLOCK_GRASP_HEIGHT
        runs = []
        for seed in range(args.runs):
            config = planner_config(defaults, seed=seed)
            built, result, simulator = plan_shape(hand, model, points, height, config, seed)
            total = modelled + built + result.planning_time
            runs.append({'total_s': round(total, 3), 'model_s': round(modelled, 3),
                         'simulator_s': round(built, 3), 'plan_s': round(result.planning_time, 3),
                         'status': result.status.value, 'coverage': round(result.coverage, 3),
                         'error_mm': round(1000 * result.mean_error, 2),
                         'generations': result.generations})
            print(f'{name} seed {seed}: {"grid" if simulator.grid is not None else "planes"}'
                  f' ({model.normals.shape[0]} hull faces), {json.dumps(runs[-1])}', flush=True)
            modelled = 0.0                 # a second plan of the same object: model kept
        report[name] = {'median_total_s': round(statistics.median(r['total_s'] for r in runs), 3),
                        'max_total_s': max(r['total_s'] for r in runs),
                        'coverage': round(float(np.mean([r['coverage'] for r in runs])), 3),
                        'runs': runs}
    totals = [r['total_s'] for item in report.values() for r in item['runs']]
    report['median_total_s'] = round(statistics.median(totals), 3)
    report['max_total_s'] = max(totals)
    print(json.dumps(report))


if __name__ == '__main__':
    main()

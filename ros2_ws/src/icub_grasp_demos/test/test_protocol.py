import numpy as np
import pytest

from icub_grasp_demos.poses import object_in_palm, Pose, PALM_DOWN
from icub_grasp_demos.protocol import (border_region, experiment_a_trials, grasp_region,
                                       grasp_region_waves, grasped_at_edge, grid_offsets,
                                       HoldRecord, judge_grasp, max_relative_displacement,
                                       mean_point_distance, OFFSET_LEVELS, region_area)

CUBE_PIOPE = (0.006, 0.004, 0.005)


def test_experiment_a_has_four_trials_per_level_with_both_signs():
    trials = experiment_a_trials(CUBE_PIOPE)
    assert len(trials) == 4 * len(OFFSET_LEVELS)
    x100 = [t.offset for t in trials if t.level == '100X']
    np.testing.assert_allclose(x100, [[0.006, 0, 0], [-0.006, 0, 0]] * 2)
    xy50 = {tuple(np.round(t.offset * 1e3, 6)) for t in trials if t.level == '50XY'}
    assert xy50 == {(3.0, 2.0, 0.0), (-3.0, -2.0, 0.0), (3.0, -2.0, 0.0), (-3.0, 2.0, 0.0)}
    y110 = [t.offset for t in trials if t.level == '110Y']
    np.testing.assert_allclose(np.abs(y110)[:, 1], 0.0044)
    assert all(np.all(t.offset == 0) for t in trials if t.level == '0XY')


def test_reduced_experiment_a():
    trials = experiment_a_trials(CUBE_PIOPE, levels=('0XY', '100Y'), trials_per_level=1)
    assert [(t.label, t.index) for t in trials] == [('0 % XY', 0), ('100 % Y', 0)]


@pytest.mark.parametrize('kwargs, text', [
    ({'levels': ('7X',)}, "unknown offset level '7X'"),
    ({'trials_per_level': 0}, 'trials_per_level must be at least 1, got 0'),
])
def test_experiment_a_rejects(kwargs, text):
    with pytest.raises(ValueError, match=text):
        experiment_a_trials(CUBE_PIOPE, **kwargs)


def test_experiment_a_rejects_bad_piope():
    with pytest.raises(ValueError, match='required_piope must be 3 non-negative'):
        experiment_a_trials((0.006, np.nan, 0.0))


def _record(**changes):
    values = dict(hold_duration=10.0, min_rise=0.04, max_displacement=0.001,
                  fingers_in_contact=('thumb', 'index', 'middle'))
    values.update(changes)
    return HoldRecord(**values)


@pytest.mark.parametrize('changes, failed', [
    ({}, ()),
    ({'hold_duration': 9.0}, ('lifted_and_held',)),
    ({'min_rise': -0.01}, ('lifted_and_held',)),
    ({'min_rise': float('nan')}, ('lifted_and_held',)),
    ({'max_displacement': 0.003}, ('displacement',)),
    ({'max_displacement': float('nan')}, ('displacement',)),
    ({'fingers_in_contact': ('thumb', 'index')}, ('three_contacts',)),
    ({'hold_duration': 0.0, 'max_displacement': 0.01, 'fingers_in_contact': ()},
     ('lifted_and_held', 'displacement', 'three_contacts')),
])
def test_judge_grasp(changes, failed):
    judgement = judge_grasp(_record(**changes), object_size=0.03, required_hold=10.0,
                            required_rise=0.025)
    assert judgement.failed == failed
    assert judgement.success == (not failed)


def test_displacement_is_relative_to_the_palm():
    palms = [Pose.of([0, 0, 0.1 + dz], PALM_DOWN) for dz in (0.0, 0.02, 0.05)]
    riding = [Pose.of([0, 0, 0.05 + dz]) for dz in (0.0, 0.02, 0.05)]
    assert max_relative_displacement(palms, riding) == pytest.approx(0.0)
    slipping = [Pose.of([0, 0, 0.05 + dz]) for dz in (0.0, 0.019, 0.046)]
    assert max_relative_displacement(palms, slipping) == pytest.approx(0.004)
    assert np.isnan(max_relative_displacement([], []))
    with pytest.raises(ValueError, match='2 palm poses but 1 object poses'):
        max_relative_displacement(palms[:2], riding[:1])


def test_palm_pose_and_object_in_palm_round_trip():
    palm = Pose.of([0.1, 0.2, 0.1], PALM_DOWN)
    object_in_world = Pose.of([0.13, 0.19, 0.015])
    seen = object_in_palm(palm, object_in_world)
    np.testing.assert_allclose(seen.position, [0.03, 0.01, 0.085], atol=1e-12)
    np.testing.assert_allclose(palm.compose(seen).position, object_in_world.position)
    np.testing.assert_allclose(palm.rotation.apply([1, 2, 3]), [1, -2, -3], atol=1e-12)


def test_pose_rejects_bad_input():
    with pytest.raises(ValueError, match='position must be 3 finite numbers'):
        Pose.of([0, np.nan, 0])
    with pytest.raises(ValueError, match='quaternion must be 4 finite numbers, not all 0'):
        Pose.of([0, 0, 0], [0, 0, 0, 0])


def test_mean_point_distance():
    assert mean_point_distance([[0, 0, 0], [1, 0, 0]], [[0, 0, 1], [1, 0, 3]]) == 2.0
    assert np.isnan(mean_point_distance([[np.nan, 0, 0]], [[0, 0, 0]]))


def test_grid_offsets():
    grid = grid_offsets((0.002, 0.001), 0.001)
    assert grid.shape == (15, 2)
    np.testing.assert_allclose(grid.min(axis=0), [-0.002, -0.001])
    with pytest.raises(ValueError, match='step must be positive, got 0.0'):
        grid_offsets((0.002, 0.001), 0.0)


def test_flood_fill_tests_only_the_region_and_its_border():
    tested = []

    def ellipse(offset):
        tested.append(tuple(offset))
        return (offset[0] / 0.0035) ** 2 + (offset[1] / 0.0025) ** 2 <= 1.0

    region = grasp_region(ellipse, 0.001, (0.010, 0.010))
    full = grasp_region(ellipse, 0.001, (0.010, 0.010), full_grid=True)
    assert {k for k, v in region.items() if v} == {k for k, v in full.items() if v}
    assert len(tested) == len(region) + len(full) and len(region) < len(full) / 4
    assert region_area(region, 0.001) == pytest.approx(sum(full.values()) * 1e-6)


def test_flood_fill_stops_at_the_extent_and_at_a_failed_origin():
    everywhere = grasp_region(lambda offset: True, 0.001, (0.002, 0.001))
    assert len(everywhere) == 15 and all(everywhere.values())
    assert grasp_region(lambda offset: False, 0.001, (0.002, 0.001)) == {(0, 0): False}


def test_a_region_on_the_grid_edge_is_reported():
    disc = grasp_region(lambda offset: np.hypot(*offset) <= 0.0025, 0.001, (0.004, 0.004))
    assert not grasped_at_edge(disc, 0.001, (0.004, 0.004))
    wide = grasp_region(lambda offset: abs(offset[1]) <= 0.001, 0.001, (0.004, 0.004))
    assert grasped_at_edge(wide, 0.001, (0.004, 0.004))     # x runs on beyond +-4 mm
    assert not grasped_at_edge({(4, 0): False, (0, 0): True}, 0.001, (0.004, 0.004))


@pytest.mark.parametrize('full_grid', [False, True])
@pytest.mark.parametrize('shape', ['ellipse', 'ring', 'notched', 'none'])
def test_flood_fill_in_waves_tests_the_same_cells_as_the_reference(shape, full_grid):
    def grasped(offset):
        x, y = np.asarray(offset) / 0.001
        return {'ellipse': (x / 3.5) ** 2 + (y / 2.5) ** 2 <= 1.0,
                'ring': 1.5 <= np.hypot(x, y) <= 4.0 or (abs(y) < 0.5 and x <= 2.0),
                'notched': abs(x) <= 5 and abs(y) <= 3 and not (x > 0 and abs(y) < 1),
                'none': False}[shape]

    waves = []

    def in_waves(offsets):
        waves.append(len(offsets))
        return [grasped(offset) for offset in offsets]

    reference = grasp_region(grasped, 0.001, (0.008, 0.006), full_grid)
    region = grasp_region_waves(in_waves, 0.001, (0.008, 0.006), full_grid)
    assert region == reference and sum(waves) == len(reference)
    assert len(waves) == 1 if full_grid or shape == 'none' else len(waves) > 3


_SHAPES = {
    'ellipse': lambda x, y: (x / 9.5) ** 2 + (y / 6.5) ** 2 <= 1.0,
    'notched': lambda x, y: abs(x) <= 10 and abs(y) <= 7 and not (x > 2 and abs(y) < 2),
    'l_shape': lambda x, y: (-3 <= x <= 12 and -3 <= y <= 1) or (-3 <= x <= 0 and y <= 9),
    'strip': lambda x, y: abs(y) <= 1,                          # runs off the grid along x
    'wavy': lambda x, y: abs(y) <= 4 + 3 * np.sin(x / 2.0) and abs(x) <= 11,
}


@pytest.mark.parametrize('shape', sorted(_SHAPES))
def test_the_border_search_gives_the_flood_fills_area_with_fewer_tests(shape):
    def grasped(offset):
        x, y = np.round(np.asarray(offset) / 0.001)
        return bool(_SHAPES[shape](x, y))

    tests = []

    def batch(offsets):
        tests.extend(offsets)
        return [grasped(offset) for offset in offsets]

    extent = (0.015, 0.012)
    reference = grasp_region(grasped, 0.001, extent)
    found = border_region(batch, 0.001, extent)
    assert found.area == pytest.approx(region_area(reference, 0.001))
    assert {c for c, ok in found.region.items() if ok} == {c for c, ok in reference.items() if ok}
    assert len(tests) == len(found.tested) < len(reference)


def test_the_border_search_falls_back_to_the_flood_fill_when_its_ray_crosses_a_gap():
    def grasped(offset):
        x, y = np.round(np.asarray(offset) / 0.001)
        return bool(np.hypot(x, y) <= 2 or (6 <= x <= 12 and abs(y) <= 3))

    reference = grasp_region(grasped, 0.001, (0.015, 0.012))
    found = border_region(lambda offsets: [grasped(o) for o in offsets], 0.001, (0.015, 0.012))
    assert found.region == reference
    assert found.area == pytest.approx(13e-6)
    assert border_region(lambda offsets: [False] * len(offsets), 0.001, (0.01, 0.01)).area == 0

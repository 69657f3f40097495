import numpy as np
import pytest

from icub_grasp_planner.piope import margin_offsets, required_piope, sample_offsets


def test_grid_holds_corners_face_centres_and_centre():
    offsets = sample_offsets((0.006, 0.004, 0.005), 0.006)
    assert offsets.shape == (27, 3)
    rows = {tuple(np.round(o, 6)) for o in offsets}
    assert (0.006, 0.004, 0.005) in rows and (-0.006, -0.004, -0.005) in rows
    assert (0.006, 0.0, 0.0) in rows and (0.0, 0.0, 0.0) in rows


def test_resolution_sets_the_spacing():
    offsets = sample_offsets((0.008, 0.0, 0.002), 0.004)
    assert offsets.shape == (5 * 1 * 3, 3)
    assert np.all(offsets[:, 1] == 0.0)
    np.testing.assert_allclose(np.unique(offsets[:, 0]), [-0.008, -0.004, 0, 0.004, 0.008])


def test_required_piope_is_the_worst_case_sum_when_not_given():
    np.testing.assert_allclose(required_piope((0.003, 0.002, 0.001), (0.001, 0.001, 0.004)),
                               (0.004, 0.003, 0.005))
    np.testing.assert_allclose(required_piope((1, 1, 1), (1, 1, 1), (0.006, 0.0, 0.0)),
                               (0.006, 0.0, 0.0))


@pytest.mark.parametrize('bad', [(-0.001, 0, 0), (np.nan, 0, 0)])
def test_negative_or_nan_uncertainty_is_rejected(bad):
    with pytest.raises(ValueError, match='localisation_uncertainty'):
        required_piope(bad, (0, 0, 0))


def test_bad_resolution_is_rejected():
    with pytest.raises(ValueError, match='resolution'):
        sample_offsets((0.001, 0.001, 0.001), 0.0)


def test_margin_samples_surround_the_required_box_in_the_table_plane():
    half = np.array([0.006, 0.004, 0.005])
    offsets = margin_offsets(half, 3.0, 0.003)
    assert offsets.shape[1] == 3 and len(offsets) > 0
    assert np.all(offsets[:, 2] == 0.0)
    assert not np.any(np.all(np.abs(offsets) <= half, axis=-1))
    np.testing.assert_allclose(np.abs(offsets).max(axis=0), (0.018, 0.012, 0.0))


def test_no_margin_samples_at_scale_one_or_less():
    assert margin_offsets((0.006, 0.004, 0.005), 1.0, 0.003).shape == (0, 3)
    with pytest.raises(ValueError, match='margin scale'):
        margin_offsets((0.006, 0.004, 0.005), np.nan, 0.003)

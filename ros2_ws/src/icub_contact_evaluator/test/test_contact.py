import numpy as np
import pytest

from icub_contact_evaluator.contact import (
    ContactConfig, ContactEvaluator, hall_deviation, Source, tactile_force)
from icub_contact_evaluator.filters import IntervalHandling
from icub_hand_description import load_hand

HAND = load_hand()
FINGERS = [HAND.fingers[name] for name in HAND.finger_names]
PERIOD_NS = 20_000_000
TAXELS = 12
H_FA, H_SA, H_SP = 8.0, 12.0, 0.1


def make_config(**changes):
    settings = dict(force_disturbance_thresholds=[H_FA] * 3,
                    tactile_force_thresholds=[H_SA] * 3,
                    hall_deviation_thresholds=[H_SP] * 3) | changes
    return ContactConfig(**settings)


def taxels_with(peaks):
    """Taxel rows (3, 12) whose largest value per finger is peaks (3,)."""
    rows = np.zeros((3, TAXELS))
    rows[:, 5] = peaks
    rows[:, 2] = np.asarray(peaks) / 2.0
    return rows


def feed(evaluator, peaks, hall=None, start=0):
    """Run rows of peaks (N, 3) and Hall deviations (N, 3); the estimates."""
    hall = np.zeros((len(peaks), 3)) if hall is None else hall
    return [evaluator.update((start + n) * PERIOD_NS, taxels_with(p), h)
            for n, (p, h) in enumerate(zip(peaks, hall))]


def test_tactile_force_is_the_largest_taxel():
    taxels = np.arange(36).reshape(3, 12)
    np.testing.assert_array_equal(tactile_force(taxels), [11, 23, 35])


def test_hall_deviation_is_zero_in_free_motion():
    motors = np.array([0.3, 1.2, 2.5])
    joints = np.stack([f.coupling.free_motion_joints(m) for f, m in zip(FINGERS, motors)])
    np.testing.assert_allclose(hall_deviation(FINGERS, joints, motors), 0.0, atol=1e-12)


def test_hall_deviation_of_a_blocked_middle_phalanx():
    # Index motor at 1.2 rad: free motion (0.6, 0.6); joint 2 blocked at 0.2 rad.
    motors = np.array([0.0, 1.2, 0.0])
    joints = np.array([[0.0, 0.0], [0.2, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(hall_deviation(FINGERS, joints, motors),
                               [0.0, np.hypot(0.4, 0.4), 0.0])


def test_hall_deviation_broadcasts_over_samples():
    motors = np.zeros((4, 3))
    joints = np.zeros((4, 3, 2))
    joints[:, 2, 1] = 0.3
    np.testing.assert_allclose(hall_deviation(FINGERS, joints, motors),
                               np.tile([0.0, 0.0, 0.3], (4, 1)))


def test_no_contact_when_quiet():
    estimates = feed(ContactEvaluator(make_config()), np.full((20, 3), 3.0))
    assert not any(e.in_contact.any() for e in estimates)
    assert all((e.source == Source.NONE).all() for e in estimates)


@pytest.mark.parametrize('debounce, delay', [(1, 0), (2, 1)])
def test_step_in_pressure_is_detected_within_one_sample(debounce, delay):
    # A step of 11 units stays under h_sa = 12: only the high-pass g_fa sees it.
    peaks = np.zeros((10, 3))
    peaks[5:, 1] = 11.0
    estimates = feed(ContactEvaluator(make_config(debounce_samples=debounce,
                                                  force_disturbance_thresholds=[4.0] * 3)),
                     peaks)
    first = next(n for n, e in enumerate(estimates) if e.in_contact[1])
    assert first == 5 + delay
    assert estimates[first].source[1] == Source.TACTILE
    assert estimates[5].force_disturbance[1] == pytest.approx(11.0 * 0.79569918)
    assert not any(e.in_contact[[0, 2]].any() for e in estimates)


def test_steady_pressure_stays_in_contact_after_the_transient_decays():
    peaks = np.zeros((60, 3))
    peaks[5:, 0] = 40.0
    estimates = feed(ContactEvaluator(make_config()), peaks)
    assert abs(estimates[-1].force_disturbance[0]) < 1e-6
    assert all(e.in_contact[0] for e in estimates[5:])
    assert estimates[-1].tactile_force[0] == 40.0


def test_slow_press_is_found_by_the_level_threshold():
    peaks = np.zeros((100, 3))
    peaks[:, 2] = np.linspace(0.0, 30.0, 100)      # 15 units/s: g_fa stays near 0.6
    estimates = feed(ContactEvaluator(make_config()), peaks)
    assert max(e.force_disturbance[2] for e in estimates) < H_FA
    first = next(n for n, e in enumerate(estimates) if e.in_contact[2])
    assert estimates[first].tactile_force[2] > H_SA
    assert estimates[first - 1].tactile_force[2] <= H_SA


def test_release_after_release_samples_below_the_release_level():
    peaks = np.zeros((40, 3))
    peaks[5:20, 1] = 40.0
    estimates = feed(ContactEvaluator(make_config(release_samples=5)), peaks)
    in_contact = [bool(e.in_contact[1]) for e in estimates]
    assert in_contact[5:20] == [True] * 15
    # Unloading drives g_fa negative; five quiet samples later the finger is released.
    assert in_contact[20:25] == [True] * 4 + [False]
    assert not any(in_contact[25:])


def test_hall_detects_a_blocked_phalanx_with_tactile_below_threshold():
    motors = np.zeros(3)
    estimates = []
    evaluator = ContactEvaluator(make_config())
    for n in range(30):
        motors = motors + np.array([0.0, 0.05, 0.05])
        # The index middle phalanx stops at 0.3 rad; the tendon winds its distal joint.
        index = [min(motors[1] / 2.0, 0.3), motors[1] - min(motors[1] / 2.0, 0.3)]
        joints = np.array([[0.0, 0.0], index, [motors[2] / 2.0] * 2])
        hall = hall_deviation(FINGERS, joints, motors)
        estimates.append(evaluator.update(n * PERIOD_NS, taxels_with([0.0, 5.0, 0.0]), hall))
    last = estimates[-1]
    assert last.in_contact.tolist() == [False, True, False]
    assert last.source.tolist() == [Source.NONE, Source.HALL, Source.NONE]
    assert last.tactile_force[1] < H_SA and abs(last.force_disturbance[1]) < H_FA
    first = next(n for n, e in enumerate(estimates) if e.in_contact[1])
    assert estimates[first].hall_deviation[1] > H_SP >= estimates[first - 1].hall_deviation[1]


def test_both_sources():
    peaks = np.zeros((3, 3))
    peaks[1:, 0] = 50.0
    hall = np.zeros((3, 3))
    hall[1:, 0] = 0.5
    estimate = feed(ContactEvaluator(make_config()), peaks, hall)[-1]
    assert estimate.source.tolist() == [Source.BOTH, Source.NONE, Source.NONE]


def transitions(estimates, finger):
    states = [bool(e.in_contact[finger]) for e in estimates]
    return sum(a != b for a, b in zip(states, states[1:]))


def test_hysteresis_keeps_a_noisy_level_at_the_threshold_from_chattering():
    rng = np.random.default_rng(3)
    peaks = np.zeros((400, 3))
    peaks[10:, 1] = np.clip(np.round(H_SA + rng.normal(0.0, 2.0, 390)), 0, 255)
    smooth_fa = dict(force_disturbance_thresholds=[1000.0] * 3)
    with_hysteresis = feed(ContactEvaluator(make_config(**smooth_fa)), peaks)
    without = feed(ContactEvaluator(make_config(release_fraction=1.0, release_samples=1,
                                                **smooth_fa)), peaks)
    assert transitions(without, 1) > 50
    assert transitions(with_hysteresis, 1) == 1


def test_hysteresis_on_the_hall_detector():
    rng = np.random.default_rng(4)
    hall = np.zeros((300, 3))
    hall[10:, 2] = H_SP + rng.normal(0.0, 0.02, 290)
    estimates = feed(ContactEvaluator(make_config()), np.zeros((300, 3)), hall)
    assert transitions(estimates, 2) == 1


def test_gap_resets_the_filter_and_steady_pressure_still_counts():
    evaluator = ContactEvaluator(make_config())
    peaks = np.full((5, 3), [0.0, 30.0, 0.0])
    feed(evaluator, peaks)
    estimate = evaluator.update(4 * PERIOD_NS + 500_000_000, taxels_with([0.0, 30.0, 0.0]),
                                np.zeros(3))
    assert estimate.interval_handling is IntervalHandling.RESET
    assert estimate.force_disturbance[1] == 0.0
    assert estimate.in_contact.tolist() == [False, True, False]


def test_repeated_or_reordered_stamp_raises():
    evaluator = ContactEvaluator(make_config())
    evaluator.update(10 * PERIOD_NS, taxels_with([0.0] * 3), np.zeros(3))
    for stamp in (10 * PERIOD_NS, 9 * PERIOD_NS):
        with pytest.raises(ValueError) as error:
            evaluator.update(stamp, taxels_with([0.0] * 3), np.zeros(3))
        assert str(error.value) == (f'stamp {stamp} ns does not follow the previous sample '
                                    f'({10 * PERIOD_NS} ns)')


def test_clock_restart_resets_the_evaluator():
    evaluator = ContactEvaluator(make_config())
    feed(evaluator, np.full((5, 3), 50.0), start=100)
    estimate = evaluator.update(0, taxels_with([0.0] * 3), np.zeros(3))
    assert estimate.interval_handling is IntervalHandling.RESET
    assert not estimate.in_contact.any()


@pytest.mark.parametrize('taxels, hall, message', [
    (np.zeros((2, 12)), np.zeros(3), 'taxels must have shape (3, T), got (2, 12)'),
    (np.zeros((3, 0)), np.zeros(3), 'taxels must have shape (3, T), got (3, 0)'),
    (np.zeros((3, 12)), np.zeros(2), 'hall deviation must have shape (3,), got (2,)'),
    (np.full((3, 12), np.nan), np.zeros(3), 'taxels and hall deviation must be finite'),
    (np.zeros((3, 12)), np.array([0.0, np.inf, 0.0]), 'taxels and hall deviation must be finite'),
])
def test_malformed_samples_raise(taxels, hall, message):
    with pytest.raises(ValueError) as error:
        ContactEvaluator(make_config()).update(0, taxels, hall)
    assert str(error.value) == message


@pytest.mark.parametrize('changes, message', [
    ({'tactile_force_thresholds': [1.0, 2.0]},
     'tactile_force_thresholds must have one value per finger (3), got 2'),
    ({'hall_deviation_thresholds': [0.1, -0.1, 0.1]},
     'hall_deviation_thresholds must be positive and finite, got [0.1, -0.1, 0.1]'),
    ({'force_disturbance_thresholds': []},
     'force_disturbance_thresholds must be a non-empty list, got []'),
    ({'release_fraction': 0.0}, 'release_fraction must lie in (0, 1], got 0.0'),
    ({'debounce_samples': 0}, 'debounce_samples must be an integer of at least 1, got 0'),
    ({'release_samples': 1.5}, 'release_samples must be an integer of at least 1, got 1.5'),
    ({'cutoff_frequency_hz': 25.0}, 'cutoff_hz must lie in (0, sample_rate_hz / 2 = 25.0), '
                                    'got 25.0'),
    ({'max_sample_interval': 0.01}, 'max_interval must lie in [1 / sample_rate_hz = 0.02, '
                                    '1 / (2 cutoff_hz) = 0.125), got 0.01'),
])
def test_bad_config_raises(changes, message):
    with pytest.raises(ValueError) as error:
        make_config(**changes)
    assert str(error.value) == message

import numpy as np
import pytest
from scipy import signal

from icub_contact_evaluator.filters import (
    design_highpass, interval_highpass, IntervalHandling, StreamingHighPass)

RATE = 50.0
CUTOFF = 4.0


def run(filt, samples, interval=1.0 / RATE):
    outputs, handlings = [], []
    for n, value in enumerate(samples):
        output, handling = filt.update(value, None if n == 0 else interval)
        outputs.append(output)
        handlings.append(handling)
    return np.array(outputs), handlings


def test_paper_coefficients():
    b, a = design_highpass(CUTOFF, RATE)
    np.testing.assert_allclose(b, [0.7957, -0.7957], atol=1e-4)
    np.testing.assert_allclose(a, [1.0, -0.5914], atol=1e-4)


@pytest.mark.parametrize('interval', [0.001, 0.0137, 0.02, 0.021, 0.04, 0.0999, 0.124])
def test_interval_design_matches_scipy(interval):
    b, a = interval_highpass(CUTOFF, interval)
    b_ref, a_ref = design_highpass(CUTOFF, 1.0 / interval)
    np.testing.assert_allclose(b, b_ref, rtol=1e-12)
    np.testing.assert_allclose(a, a_ref, rtol=1e-12, atol=1e-15)


def test_dc_is_blocked():
    b, a = design_highpass(CUTOFF, RATE)
    assert abs(np.polyval(b, 1.0) / np.polyval(a, 1.0)) < 1e-12
    outputs, _ = run(StreamingHighPass(1, CUTOFF, RATE), np.full((50, 1), 120.0))
    np.testing.assert_allclose(outputs, 0.0, atol=1e-12)


def test_gain_is_minus_3_db_at_cutoff():
    b, a = design_highpass(CUTOFF, RATE)
    _, response = signal.freqz(b, a, worN=[CUTOFF], fs=RATE)
    assert 20.0 * np.log10(abs(response[0])) == pytest.approx(-3.0103, abs=1e-3)


def test_matches_scipy_lfilter_on_noise():
    rng = np.random.default_rng(7)
    samples = rng.uniform(0.0, 255.0, size=(400, 3))
    filt = StreamingHighPass(3, CUTOFF, RATE)
    outputs, handlings = run(filt, samples)
    b, a = design_highpass(CUTOFF, RATE)
    # The stream starts in the steady state of its first sample.
    zi = signal.lfilter_zi(b, a)[None, :] * samples[0][:, None]
    expected = np.stack([signal.lfilter(b, a, samples[:, i], zi=zi[i])[0] for i in range(3)],
                        axis=1)
    np.testing.assert_allclose(outputs, expected, atol=1e-9)
    assert handlings[0] is IntervalHandling.RESET
    assert set(handlings[1:]) == {IntervalHandling.NOMINAL}


def test_step_response_is_first_sample_b0_then_decays():
    samples = np.concatenate([np.zeros((5, 1)), np.full((5, 1), 100.0)])
    outputs, _ = run(StreamingHighPass(1, CUTOFF, RATE), samples)
    b, a = design_highpass(CUTOFF, RATE)
    assert outputs[5, 0] == pytest.approx(100.0 * b[0])
    assert outputs[6, 0] == pytest.approx(-a[1] * outputs[5, 0])


def test_channels_are_independent():
    samples = np.zeros((6, 3))
    samples[3:, 1] = 50.0
    outputs, _ = run(StreamingHighPass(3, CUTOFF, RATE), samples)
    assert np.all(outputs[:, [0, 2]] == 0.0)
    assert outputs[3, 1] > 0.0


def test_jitter_within_tolerance_keeps_nominal_coefficients():
    filt = StreamingHighPass(1, CUTOFF, RATE, interval_tolerance=0.1)
    filt.update([0.0], None)
    _, handling = filt.update([10.0], 0.021)
    assert handling is IntervalHandling.NOMINAL


def test_irregular_interval_redesigns_for_the_real_rate():
    filt = StreamingHighPass(1, CUTOFF, RATE, interval_tolerance=0.1, max_interval=0.1)
    filt.update([0.0], None)
    output, handling = filt.update([10.0], 0.04)
    assert handling is IntervalHandling.REDESIGNED
    b, _ = design_highpass(CUTOFF, 25.0)
    assert output[0] == pytest.approx(10.0 * b[0])


def test_gap_resets_to_steady_state():
    filt = StreamingHighPass(1, CUTOFF, RATE, max_interval=0.1)
    filt.update([0.0], None)
    output, handling = filt.update([80.0], 0.5)
    assert handling is IntervalHandling.RESET
    assert output[0] == 0.0
    output, handling = filt.update([80.0], 0.02)
    assert (output[0], handling) == (0.0, IntervalHandling.NOMINAL)


@pytest.mark.parametrize('kwargs, message', [
    ({'cutoff_hz': 30.0}, 'cutoff_hz must lie in (0, sample_rate_hz / 2 = 25.0), got 30.0'),
    ({'cutoff_hz': float('nan')}, 'cutoff_hz must lie in'),
    ({'sample_rate_hz': 0.0}, 'sample_rate_hz must be positive and finite, got 0.0'),
    ({'max_interval': 0.2}, 'max_interval must lie in [1 / sample_rate_hz = 0.02, '
                            '1 / (2 cutoff_hz) = 0.125), got 0.2'),
    ({'interval_tolerance': 1.0}, 'interval_tolerance must lie in [0, 1), got 1.0'),
    ({'channels': 0}, 'channels must be at least 1, got 0'),
])
def test_bad_settings_raise(kwargs, message):
    settings = dict(channels=1, cutoff_hz=CUTOFF, sample_rate_hz=RATE) | kwargs
    with pytest.raises(ValueError) as error:
        StreamingHighPass(**settings)
    assert str(error.value).startswith(message)


@pytest.mark.parametrize('value, interval, message', [
    ([1.0, 2.0], 0.02, 'expected 1 values, got shape (2,)'),
    ([np.nan], 0.02, 'input values must be finite'),
    ([1.0], 0.0, 'interval must be positive and finite, got 0.0'),
    ([1.0], np.inf, 'interval must be positive and finite, got inf'),
])
def test_bad_samples_raise(value, interval, message):
    filt = StreamingHighPass(1, CUTOFF, RATE)
    filt.update([0.0], None)
    with pytest.raises(ValueError, match=None) as error:
        filt.update(value, interval)
    assert str(error.value) == message

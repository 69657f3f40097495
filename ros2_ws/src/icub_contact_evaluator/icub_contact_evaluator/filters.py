"""Streaming first-order Butterworth high-pass filter, one channel per finger (eq. 19).

The paper filters the fingertip value g_sa with a 4 Hz first-order Butterworth
high-pass at the sensor's 50 Hz. A stream is not always regular, so every sample
comes with the interval since the previous one and the filter says what it did:

- an interval within ``interval_tolerance`` of the nominal period uses the
  nominal coefficients (sensor jitter);
- a longer or shorter one, up to ``max_interval``, uses coefficients designed
  for that interval (the same bilinear design at the rate 1 / interval, in the
  closed form of ``interval_highpass``: scipy's butter takes 0.3 ms or more per
  call, too slow to run per sample, and the tests pin the two together);
- a first sample, or one after a gap longer than ``max_interval``, resets the
  filter to the steady state of its current input: the output is 0 there, as if
  the input had always been at that level (a step hidden in a gap is not seen
  as a disturbance; the evaluator's level threshold still sees the pressure).
"""

import enum
import functools
import math

import numpy as np
from scipy import signal


class IntervalHandling(enum.Enum):
    """What the streaming filter did with a sample's interval."""

    NOMINAL = 'nominal'
    REDESIGNED = 'redesigned'
    RESET = 'reset'


@functools.lru_cache(maxsize=8)
def design_highpass(cutoff_hz: float, sample_rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients b (2,), a (2,) of the first-order Butterworth high-pass, eq. (19).

    scipy's bilinear design with the cut-off pre-warped, so the gain is exactly
    -3 dB at cutoff_hz; at 4 Hz and 50 Hz, b = [0.7957, -0.7957], a = [1, -0.5914].
    """
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0.0):
        raise ValueError(f'sample_rate_hz must be positive and finite, got {sample_rate_hz}')
    if not (math.isfinite(cutoff_hz) and 0.0 < cutoff_hz < sample_rate_hz / 2.0):
        raise ValueError(f'cutoff_hz must lie in (0, sample_rate_hz / 2 = '
                         f'{sample_rate_hz / 2.0}), got {cutoff_hz}')
    b, a = signal.butter(1, cutoff_hz, btype='highpass', fs=sample_rate_hz)
    b.setflags(write=False)
    a.setflags(write=False)
    return b, a


def interval_highpass(cutoff_hz: float, interval: float) -> tuple[np.ndarray, np.ndarray]:
    """design_highpass(cutoff_hz, 1 / interval) in closed form, for any interval (s).

    The bilinear transform of s / (s + w) with w pre-warped to (2 / T) tan(pi fc T)
    gives b = [1, -1] / (1 + K), a = [1, (K - 1) / (K + 1)] with K = tan(pi fc T).
    """
    k = math.tan(math.pi * cutoff_hz * interval)
    gain = 1.0 / (1.0 + k)
    return np.array([gain, -gain]), np.array([1.0, (k - 1.0) / (k + 1.0)])


class StreamingHighPass:
    """The high-pass of eq. (19) applied sample by sample to `channels` signals at once."""

    def __init__(self, channels: int, cutoff_hz: float, sample_rate_hz: float,
                 interval_tolerance: float = 0.1, max_interval: float = 0.1):
        if channels < 1:
            raise ValueError(f'channels must be at least 1, got {channels}')
        self._nominal = design_highpass(float(cutoff_hz), float(sample_rate_hz))
        if not (math.isfinite(interval_tolerance) and 0.0 <= interval_tolerance < 1.0):
            raise ValueError(f'interval_tolerance must lie in [0, 1), got {interval_tolerance}')
        nyquist_interval = 1.0 / (2.0 * cutoff_hz)
        if not (math.isfinite(max_interval) and 1.0 / sample_rate_hz <= max_interval
                < nyquist_interval):
            raise ValueError(
                f'max_interval must lie in [1 / sample_rate_hz = {1.0 / sample_rate_hz}, '
                f'1 / (2 cutoff_hz) = {nyquist_interval}), got {max_interval}')
        self.cutoff_hz = float(cutoff_hz)
        self.period = 1.0 / float(sample_rate_hz)
        self.interval_tolerance = float(interval_tolerance)
        self.max_interval = float(max_interval)
        self._previous_input = np.zeros(channels)
        self._previous_output = np.zeros(channels)
        self._primed = False

    def reset(self) -> None:
        """Forget the history: the next sample restarts the filter."""
        self._primed = False

    def update(self, value: np.ndarray, interval: float | None
               ) -> tuple[np.ndarray, IntervalHandling]:
        """Filter one sample (channels,) taken `interval` s after the previous one.

        interval None means there is no previous sample. Returns the output
        (channels,) and how the interval was handled.
        """
        value = np.asarray(value, dtype=float)
        if value.shape != self._previous_input.shape:
            raise ValueError(f'expected {self._previous_input.shape[0]} values, '
                             f'got shape {value.shape}')
        if not np.all(np.isfinite(value)):
            raise ValueError('input values must be finite')
        if interval is not None and not (math.isfinite(interval) and interval > 0.0):
            raise ValueError(f'interval must be positive and finite, got {interval}')
        if not self._primed or interval is None or interval > self.max_interval:
            self._previous_input = value.copy()
            self._previous_output = np.zeros_like(value)
            self._primed = True
            return self._previous_output.copy(), IntervalHandling.RESET
        if abs(interval - self.period) <= self.interval_tolerance * self.period:
            (b0, b1), (_, a1) = self._nominal
            handling = IntervalHandling.NOMINAL
        else:
            (b0, b1), (_, a1) = interval_highpass(self.cutoff_hz, interval)
            handling = IntervalHandling.REDESIGNED
        output = b0 * value + b1 * self._previous_input - a1 * self._previous_output
        self._previous_input = value.copy()
        self._previous_output = output
        return output.copy(), handling

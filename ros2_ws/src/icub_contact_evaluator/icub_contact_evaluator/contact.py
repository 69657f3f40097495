"""Per-finger contact from fingertip taxels and Hall-effect joint sensing (paper V-B).

Two detectors run per finger, each with its own hysteresis and debounce:

- tactile: g_fa > h_fa (eq. 21, a change of pressure) OR g_sa > h_sa. The level
  term g_sa > h_sa is our addition to eq. (21): the high-pass output g_fa decays
  to 0 within about 0.1 s of steady pressure, and a finger that keeps pressing
  must stay "in contact" through the grasp and the hold;
- Hall: g_sp > h_sp (eq. 21), the distal joints pushed off their free-motion
  coupling by an object, which finds soft or light objects the pads miss.

A detector switches on after `debounce_samples` consecutive samples above its
on-threshold(s), and off after `release_samples` consecutive samples with every
one of its signals below `release_fraction` times its threshold. A finger is in
contact while either detector is on; the source says which.
"""

from dataclasses import dataclass
import enum
import math

import numpy as np

from icub_contact_evaluator.filters import IntervalHandling, StreamingHighPass


class Source(enum.IntEnum):
    """The detector(s) reporting a contact; values of FingerContact's constants."""

    NONE = 0
    TACTILE = 1
    HALL = 2
    BOTH = 3


def tactile_force(taxels: np.ndarray) -> np.ndarray:
    """g_sa (..., F), eq. (18): the largest of each fingertip's taxels (..., F, T), 8-bit."""
    return np.max(np.asarray(taxels, dtype=float), axis=-1)


def hall_deviation(fingers, distal_joints: np.ndarray, distal_motors: np.ndarray) -> np.ndarray:
    """g_sp (..., F) rad, eq. (20): distance of the distal joints from free motion.

    fingers: the hand description's Finger objects, in the order of the rows;
    distal_joints (..., F, 2) rad, the measured (q2, q3) (the Hall sensors);
    distal_motors (..., F) rad, each finger's distal motor position. The deviation
    is the Euclidean norm of measured minus free-motion (q2, q3) of eq. (11), as
    iCub's springyFingers model, which compares with a learnt free-motion map.
    """
    distal_joints = np.asarray(distal_joints, dtype=float)
    distal_motors = np.asarray(distal_motors, dtype=float)
    free = np.stack([finger.coupling.free_motion_joints(distal_motors[..., i])
                     for i, finger in enumerate(fingers)], axis=-2)
    return np.linalg.norm(distal_joints - free, axis=-1)


def _thresholds(name: str, values, count: int | None) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f'{name} must be a non-empty list, got {values!r}')
    if count is not None and array.size != count:
        raise ValueError(f'{name} must have one value per finger ({count}), got {array.size}')
    if not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise ValueError(f'{name} must be positive and finite, got {array.tolist()}')
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class ContactConfig:
    """Detector settings; thresholds (F,) in finger order.

    force_disturbance_thresholds: h_fa, 8-bit units; tactile_force_thresholds: h_sa,
    8-bit units; hall_deviation_thresholds: h_sp, rad; release_fraction: a detector
    releases below this fraction of its thresholds; debounce_samples: consecutive
    samples above a threshold to switch on; release_samples: consecutive samples
    below the release level to switch off; cutoff_frequency_hz, sample_rate_hz: the
    high-pass of eq. (19) and the nominal tactile rate; interval_tolerance: fraction
    of the nominal period treated as jitter; max_sample_interval: s, longer gaps
    reset the filter.
    """

    force_disturbance_thresholds: tuple
    tactile_force_thresholds: tuple
    hall_deviation_thresholds: tuple
    release_fraction: float = 0.5
    debounce_samples: int = 1
    release_samples: int = 5
    cutoff_frequency_hz: float = 4.0
    sample_rate_hz: float = 50.0
    interval_tolerance: float = 0.1
    max_sample_interval: float = 0.1

    def __post_init__(self):
        count = len(np.atleast_1d(self.force_disturbance_thresholds))
        for name in ('force_disturbance_thresholds', 'tactile_force_thresholds',
                     'hall_deviation_thresholds'):
            object.__setattr__(self, name, _thresholds(name, getattr(self, name), count))
        if not (math.isfinite(self.release_fraction) and 0.0 < self.release_fraction <= 1.0):
            raise ValueError(f'release_fraction must lie in (0, 1], got {self.release_fraction}')
        for name in ('debounce_samples', 'release_samples'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f'{name} must be an integer of at least 1, got {value!r}')
        # Builds the filter once to validate the rates, tolerance and gap.
        self.highpass(1)

    @property
    def finger_count(self) -> int:
        """Number of fingers the thresholds are given for."""
        return self.force_disturbance_thresholds.size

    def highpass(self, channels: int) -> StreamingHighPass:
        """A fresh eq. (19) filter for `channels` signals with these settings."""
        return StreamingHighPass(channels, self.cutoff_frequency_hz, self.sample_rate_hz,
                                 self.interval_tolerance, self.max_sample_interval)


@dataclass(frozen=True)
class ContactEstimate:
    """Evaluator output for one tactile sample; arrays (F,) in finger order."""

    in_contact: np.ndarray          # bool
    source: np.ndarray              # int, Source values
    tactile_force: np.ndarray       # g_sa, 8-bit units
    force_disturbance: np.ndarray   # g_fa, 8-bit units
    hall_deviation: np.ndarray      # g_sp, rad
    interval_handling: IntervalHandling


class ContactEvaluator:
    """Streaming eqs. (18)-(21) for all fingers, fed one tactile sample at a time."""

    _TACTILE, _HALL = 0, 1

    def __init__(self, config: ContactConfig):
        self.config = config
        self._filter = config.highpass(config.finger_count)
        self.reset()

    def reset(self) -> None:
        """Forget all history: filter, debounce counters and detector states."""
        shape = (2, self.config.finger_count)
        self._filter.reset()
        self._last_stamp_ns: int | None = None
        self._active = np.zeros(shape, dtype=bool)
        self._on_count = np.zeros(shape, dtype=int)
        self._off_count = np.zeros(shape, dtype=int)

    def update(self, stamp_ns: int, taxels: np.ndarray, hall: np.ndarray) -> ContactEstimate:
        """Evaluate one sample: taxels (F, T) 8-bit at stamp_ns (ns), g_sp hall (F,) rad.

        A stamp that repeats the previous one or lies less than max_sample_interval
        before it raises ValueError (the sample is a duplicate or out of order); a
        jump further back (a restarted clock) resets the evaluator.
        """
        count = self.config.finger_count
        taxels = np.asarray(taxels, dtype=float)
        hall = np.asarray(hall, dtype=float)
        if taxels.ndim != 2 or taxels.shape[0] != count or taxels.shape[1] == 0:
            raise ValueError(f'taxels must have shape ({count}, T), got {taxels.shape}')
        if hall.shape != (count,):
            raise ValueError(f'hall deviation must have shape ({count},), got {hall.shape}')
        if not (np.all(np.isfinite(taxels)) and np.all(np.isfinite(hall))):
            raise ValueError('taxels and hall deviation must be finite')
        interval = None
        if self._last_stamp_ns is not None:
            step_ns = int(stamp_ns) - self._last_stamp_ns
            if step_ns <= 0 and -step_ns <= self.config.max_sample_interval * 1e9:
                raise ValueError(f'stamp {stamp_ns} ns does not follow the previous sample '
                                 f'({self._last_stamp_ns} ns)')
            if step_ns < 0:
                self.reset()
            else:
                interval = step_ns * 1e-9
        self._last_stamp_ns = int(stamp_ns)
        g_sa = tactile_force(taxels)                                    # eq. (18)
        g_fa, handling = self._filter.update(g_sa, interval)            # eq. (19)
        h_fa = self.config.force_disturbance_thresholds
        h_sa = self.config.tactile_force_thresholds
        h_sp = self.config.hall_deviation_thresholds
        release = self.config.release_fraction
        above_on = np.stack([(g_fa > h_fa) | (g_sa > h_sa), hall > h_sp])      # eq. (21)
        above_release = np.stack([(g_fa > release * h_fa) | (g_sa > release * h_sa),
                                  hall > release * h_sp])
        self._step_detectors(above_on, above_release)
        tactile, hall_on = self._active[self._TACTILE], self._active[self._HALL]
        source = np.where(tactile, Source.TACTILE, 0) + np.where(hall_on, Source.HALL, 0)
        return ContactEstimate(in_contact=tactile | hall_on, source=source.astype(int),
                               tactile_force=g_sa, force_disturbance=g_fa,
                               hall_deviation=hall.copy(), interval_handling=handling)

    def _step_detectors(self, above_on: np.ndarray, above_release: np.ndarray) -> None:
        self._on_count = np.where(~self._active & above_on, self._on_count + 1, 0)
        self._off_count = np.where(self._active & ~above_release, self._off_count + 1, 0)
        switch_on = ~self._active & (self._on_count >= self.config.debounce_samples)
        switch_off = self._active & (self._off_count >= self.config.release_samples)
        self._active = (self._active | switch_on) & ~switch_off
        self._on_count[switch_on | switch_off] = 0
        self._off_count[switch_on | switch_off] = 0

"""Contact thresholds from a stretch of no-contact data.

As iCub's skinManager (its 5 s baseline: per taxel the 95th percentile of the
no-touch noise, at least 1, and touch above that plus 2), each signal's noise
level is a percentile of the recorded signal per finger, and its threshold is

    threshold = factor * max(noise level, floor) + margin

with factor 2 by default: here a single sample above the threshold switches a
finger on, so the margin over the 5 % of noise samples above the percentile must
be wide. Record with the fingers moving freely through their range (as
springyFingers' calibration sweeps do), so that the Hall noise includes the
lag of the compliant joints in motion.
"""

from dataclasses import dataclass
import pathlib

import numpy as np
import yaml

from icub_contact_evaluator.contact import ContactConfig, hall_deviation, tactile_force


@dataclass(frozen=True)
class Recording:
    """Raw no-contact inputs, one row per tactile sample (fingers in finger_names order)."""

    finger_names: tuple[str, ...]
    stamps_ns: np.ndarray          # (N,) int, ns, strictly increasing
    taxels: np.ndarray             # (N, F, T), 8-bit
    distal_joints: np.ndarray      # (N, F, 2) rad, measured q2, q3
    distal_motors: np.ndarray      # (N, F) rad

    def __post_init__(self):
        object.__setattr__(self, 'finger_names', tuple(self.finger_names))
        object.__setattr__(self, 'stamps_ns', np.asarray(self.stamps_ns, dtype=np.int64))
        for name in ('taxels', 'distal_joints', 'distal_motors'):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        count, fingers = self.stamps_ns.size, len(self.finger_names)
        expected = {'stamps_ns': (count,), 'taxels': (count, fingers, self.taxels.shape[-1]),
                    'distal_joints': (count, fingers, 2), 'distal_motors': (count, fingers)}
        for name, shape in expected.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f'{name} must have shape {shape}, got '
                                 f'{getattr(self, name).shape}')
        if count < 2:
            raise ValueError(f'a recording needs at least 2 samples, got {count}')
        if np.any(np.diff(self.stamps_ns) <= 0):
            raise ValueError('stamps_ns must be strictly increasing')
        for name in ('taxels', 'distal_joints', 'distal_motors'):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f'{name} must be finite')

    def save(self, path: str | pathlib.Path) -> None:
        """Write the recording as a numpy .npz file."""
        np.savez(path, finger_names=np.array(self.finger_names), stamps_ns=self.stamps_ns,
                 taxels=self.taxels, distal_joints=self.distal_joints,
                 distal_motors=self.distal_motors)

    @classmethod
    def load(cls, path: str | pathlib.Path) -> 'Recording':
        """Read a recording written by save()."""
        with np.load(path) as data:
            return cls(finger_names=tuple(str(n) for n in data['finger_names']),
                       stamps_ns=data['stamps_ns'], taxels=data['taxels'],
                       distal_joints=data['distal_joints'], distal_motors=data['distal_motors'])


@dataclass(frozen=True)
class CalibrationSettings:
    """How noise levels become thresholds (tactile in 8-bit units, Hall in rad)."""

    percentile: float = 95.0
    factor: float = 2.0
    tactile_floor: float = 1.0
    tactile_margin: float = 2.0
    hall_floor: float = 0.005
    hall_margin: float = 0.02

    def __post_init__(self):
        if not 0.0 < self.percentile <= 100.0:
            raise ValueError(f'percentile must lie in (0, 100], got {self.percentile}')
        for name in ('factor', 'tactile_floor', 'hall_floor'):
            if not getattr(self, name) > 0.0:
                raise ValueError(f'{name} must be positive, got {getattr(self, name)}')
        for name in ('tactile_margin', 'hall_margin'):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f'{name} must not be negative, got {getattr(self, name)}')


@dataclass(frozen=True)
class Calibration:
    """Noise levels and thresholds (F,) per signal, keyed by the node's parameter names."""

    finger_names: tuple[str, ...]
    samples: int
    settings: CalibrationSettings
    noise_levels: dict[str, np.ndarray]
    thresholds: dict[str, np.ndarray]


# Parameter name -> (noise signal, unit, which floor and margin apply).
_THRESHOLDS = {
    'force_disturbance_thresholds': ('force_disturbance', '8-bit units', 'tactile'),
    'tactile_force_thresholds': ('tactile_force', '8-bit units', 'tactile'),
    'hall_deviation_thresholds': ('hall_deviation', 'rad', 'hall'),
}


def recorded_signals(recording: Recording, fingers, config: ContactConfig
                     ) -> dict[str, np.ndarray]:
    """g_sa, g_fa and g_sp (N, F) of a recording, with the evaluator's filter and gaps."""
    g_sa = tactile_force(recording.taxels)                                   # eq. (18)
    highpass = config.highpass(len(recording.finger_names))
    intervals = [None] + list(np.diff(recording.stamps_ns) * 1e-9)
    g_fa = np.stack([highpass.update(value, interval)[0]                     # eq. (19)
                     for value, interval in zip(g_sa, intervals)])
    g_sp = hall_deviation(fingers, recording.distal_joints, recording.distal_motors)
    return {'tactile_force': g_sa, 'force_disturbance': g_fa, 'hall_deviation': g_sp}


def calibrate(recording: Recording, fingers, config: ContactConfig,
              settings: CalibrationSettings = CalibrationSettings()) -> Calibration:
    """Per-finger noise levels and thresholds from no-contact data.

    fingers: the hand description's Finger objects in recording.finger_names order;
    config: the evaluator settings whose filter computes g_fa.
    """
    signals = recorded_signals(recording, fingers, config)
    noise = {name: np.percentile(values, settings.percentile, axis=0)
             for name, values in signals.items()}
    thresholds = {}
    for parameter, (name, _, kind) in _THRESHOLDS.items():
        floor = getattr(settings, f'{kind}_floor')
        margin = getattr(settings, f'{kind}_margin')
        thresholds[parameter] = settings.factor * np.maximum(noise[name], floor) + margin
    return Calibration(finger_names=recording.finger_names, samples=recording.stamps_ns.size,
                       settings=settings, noise_levels=noise, thresholds=thresholds)


def parameters_yaml(calibration: Calibration, node_name: str = 'contact_evaluator') -> str:
    """The thresholds as a ROS 2 parameter file (load with --params-file), noise in comments."""
    settings = calibration.settings
    lines = [f'# Written by calibrate_contacts from {calibration.samples} no-contact samples.',
             f'# threshold = {settings.factor} * max({settings.percentile:g}th percentile, '
             'floor) + margin',
             f'# (tactile floor {settings.tactile_floor}, margin {settings.tactile_margin}; '
             f'Hall floor {settings.hall_floor} rad, margin {settings.hall_margin} rad).',
             f'# Finger order: {", ".join(calibration.finger_names)}. Noise levels:']
    for parameter, (name, unit, _) in _THRESHOLDS.items():
        levels = ', '.join(f'{v:.4g}' for v in calibration.noise_levels[name])
        lines.append(f'#   {name}: [{levels}] ({unit}) -> {parameter}')
    parameters = {parameter: [round(float(v), 4) for v in calibration.thresholds[parameter]]
                  for parameter in _THRESHOLDS}
    document = {node_name: {'ros__parameters': parameters}}
    return '\n'.join(lines) + '\n' + yaml.safe_dump(document, default_flow_style=None,
                                                   sort_keys=False)

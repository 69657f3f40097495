"""The touch-phase trajectory in motor space, validated and sampled in time."""

from dataclasses import dataclass
import math

import numpy as np

# Positions may exceed a motor's range by this much (rad) from rounding in the planner.
_RANGE_SLACK = 1e-6
# The planner sends 40 points; the bound keeps the validation of a hostile goal short.
MAX_POINTS = 10_000


@dataclass(frozen=True)
class MotorTrajectory:
    """Piecewise-linear motor trajectory over a subset of the hand's motors.

    times (N,) s strictly increasing from >= 0; positions (N, K) rad, column k
    for the motor at motor_indices[k] of the hand's motor vector.
    """

    motor_indices: tuple[int, ...]
    times: np.ndarray
    positions: np.ndarray

    @classmethod
    def from_points(cls, hand, joint_names, times, positions) -> 'MotorTrajectory':
        """Validate a JointTrajectory's content; ValueError naming the bad field."""
        joint_names = list(joint_names)
        if not joint_names:
            raise ValueError('trajectory.joint_names is empty')
        if len(set(joint_names)) != len(joint_names):
            raise ValueError(f'trajectory.joint_names has duplicates: {joint_names}')
        indices = []
        for name in joint_names:
            if name not in hand.motor_names:
                raise ValueError(f'trajectory.joint_names: unknown motor {name!r}; '
                                 f'known: {", ".join(hand.motor_names)}')
            indices.append(hand.motor_index(name))
        if len(times) == 0:
            raise ValueError('trajectory.points is empty')
        if len(times) > MAX_POINTS:
            raise ValueError(f'trajectory.points: {len(times)} points, more than {MAX_POINTS}')
        if len(positions) != len(times):
            raise ValueError(f'trajectory.points: {len(positions)} positions for '
                             f'{len(times)} times')
        previous = -math.inf
        for i, t in enumerate(times):
            if not math.isfinite(t) or t < 0.0:
                raise ValueError(f'trajectory.points[{i}].time_from_start is {t}, '
                                 'must be finite and >= 0')
            if t <= previous:
                raise ValueError(f'trajectory.points[{i}].time_from_start {t} s does not '
                                 f'increase (previous {previous} s)')
            previous = t
        for i, row in enumerate(positions):
            if len(row) != len(joint_names):
                raise ValueError(f'trajectory.points[{i}].positions has {len(row)} values '
                                 f'for {len(joint_names)} joint_names')
            for name, value in zip(joint_names, row):
                if not math.isfinite(value):
                    raise ValueError(f'trajectory.points[{i}].positions: {name} is {value}')
                motor = hand.motor(name)
                if not motor.lower - _RANGE_SLACK <= value <= motor.upper + _RANGE_SLACK:
                    raise ValueError(f'trajectory.points[{i}].positions: {name} = {value} rad '
                                     f'outside [{motor.lower}, {motor.upper}]')
        return cls(tuple(indices), np.asarray(times, dtype=float),
                   np.asarray(positions, dtype=float).reshape(len(times), len(joint_names)))

    @property
    def duration(self) -> float:
        """Time of the last point (s)."""
        return float(self.times[-1])

    def sample(self, t: float) -> np.ndarray:
        """Positions (K,) rad at time t s, held constant before the first and after the last."""
        return np.array([np.interp(t, self.times, column) for column in self.positions.T])

    def velocity(self, t: float) -> np.ndarray:
        """Commanded velocities (K,) rad/s at time t: the slope of the segment containing t."""
        if len(self.times) < 2 or t < self.times[0] or t >= self.times[-1]:
            return np.zeros(len(self.motor_indices))
        i = int(np.searchsorted(self.times, t, side='right')) - 1
        return (self.positions[i + 1] - self.positions[i]) / (self.times[i + 1] - self.times[i])

    def apply(self, t: float, set_points: np.ndarray) -> np.ndarray:
        """A copy of set_points (M,) with the trajectory's motors set to their values at t."""
        out = np.array(set_points, dtype=float)
        out[list(self.motor_indices)] = self.sample(t)
        return out

"""A discrete PID controller with output limits and anti-windup."""

from dataclasses import dataclass
import math


@dataclass(frozen=True)
class PidGains:
    """Gains and limits of one PID loop (units: output per unit of error)."""

    kp: float
    ki: float
    kd: float
    output_min: float
    output_max: float

    def __post_init__(self):
        for name in ('kp', 'ki', 'kd', 'output_min', 'output_max'):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value}')
        for name in ('kp', 'ki', 'kd'):
            if getattr(self, name) < 0.0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)}')
        if self.output_min > self.output_max:
            raise ValueError(f'output_min {self.output_min} exceeds output_max {self.output_max}')


class Pid:
    """PID on an error signal, output clamped to [output_min, output_max].

    Anti-windup by clamping the integrator: it grows only up to the value that
    saturates the output, so the loop leaves saturation as soon as the error
    changes sign. The derivative acts on the
    error and is skipped on the first step (no previous error).
    """

    def __init__(self, gains: PidGains, initial_output: float = 0.0):
        self.gains = gains
        self.reset(initial_output)

    def reset(self, initial_output: float = 0.0) -> None:
        """Forget the history; the next output starts from initial_output (bumpless)."""
        self._integral = min(max(initial_output, self.gains.output_min), self.gains.output_max)
        self._previous_error = None
        self.output = self._integral

    def step(self, error: float, dt: float) -> float:
        """Advance by dt (s) with the current error; returns the clamped output."""
        if not math.isfinite(error):
            raise ValueError(f'error must be finite, got {error}')
        if not dt > 0.0:
            return self.output
        g = self.gains
        derivative = 0.0 if self._previous_error is None else (error - self._previous_error) / dt
        self._previous_error = error
        proportional, damping = g.kp * error, g.kd * derivative
        candidate = self._integral + g.ki * error * dt
        if error > 0.0:
            # grow at most to what saturates the output, never beyond (anti-windup)
            room = g.output_max - proportional - damping
            candidate = min(candidate, max(self._integral, room))
        elif error < 0.0:
            room = g.output_min - proportional - damping
            candidate = max(candidate, min(self._integral, room))
        self._integral = min(max(candidate, g.output_min), g.output_max)
        raw = proportional + self._integral + damping
        self.output = min(max(raw, g.output_min), g.output_max)
        return self.output

    @property
    def saturated_high(self) -> bool:
        """Whether the output sits at output_max (it can push no further)."""
        return self.output >= self.gains.output_max

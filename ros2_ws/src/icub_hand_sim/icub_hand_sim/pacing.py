"""The simulator's pacing as data: lockstep, free run, pause and real-time factor (no ROS).

hand_sim_node's simulation thread asks these, with "now" (wall s, monotonic) and the
sim time as arguments, what to do in each control period; a test drives them with a
fake clock. ``settings`` is anything with the pacing attributes of
``HandSimParameters`` (real_time_factor, lockstep, lockstep_timeout_s, clock_period_s,
free_run_until_s, free_run_clock_period_s).
"""

# Falling this far behind the requested pace restarts pacing instead of catching up.
MAX_PACING_LAG_S = 0.5
# The longest single wait for a command in lockstep, so that a free run set meanwhile
# (free_run_until_s) or a stop ends the wait this soon (wall s).
COMMAND_POLL_S = 0.1
# How often a paused simulation checks for a stop (wall s).
PAUSE_POLL_S = 0.1


def running_free(sim_time: float, settings) -> bool:
    """True while the simulator runs free of lockstep (sim time before free_run_until_s)."""
    return sim_time < settings.free_run_until_s


def clock_every(sim_time: float, settings, timestep: float) -> int:
    """Physics steps between /clock messages in the period starting at sim_time (>= 1)."""
    period = (settings.free_run_clock_period_s if running_free(sim_time, settings)
              else settings.clock_period_s)
    return max(1, round(period / timestep))


def lockstep_applies(sim_time: float, settings) -> bool:
    """True when the period starting at sim_time waits for a command (given a commander)."""
    return settings.lockstep and not running_free(sim_time, settings)


class CommandWait:
    """The bounded wait (lockstep_timeout_s of wall time) for one period's command."""

    def __init__(self, now: float, timeout_s: float):
        """Start waiting at now (wall s)."""
        self.deadline = now + timeout_s

    def next_wait(self, now: float) -> float | None:
        """The next wait for a command (wall s, at most COMMAND_POLL_S); None: time is up."""
        remaining = self.deadline - now
        if remaining <= 0.0:
            return None
        return min(remaining, COMMAND_POLL_S)


class Pacer:
    """Wall-clock pacing of control periods at a real-time factor.

    Each period is due control_period / real_time_factor after the one before; a
    factor of 0 runs as fast as possible, and a lag of more than MAX_PACING_LAG_S
    (a slow machine, a debugger) restarts the pacing from now instead of catching up.
    """

    def __init__(self, now: float):
        """Pace from now (wall s)."""
        self._next = now

    def restart(self, now: float) -> None:
        """Pace from now on, as after a pause: the time paused is not caught up."""
        self._next = now

    def delay(self, now: float, control_period: float, real_time_factor: float) -> float:
        """After a period ended at now: the wall time (s) to wait before the next one."""
        if real_time_factor <= 0.0:
            self._next = now
            return 0.0
        self._next += control_period / real_time_factor
        delay = self._next - now
        if delay > 0.0:
            return delay
        if delay < -MAX_PACING_LAG_S:
            self._next = now
        return 0.0

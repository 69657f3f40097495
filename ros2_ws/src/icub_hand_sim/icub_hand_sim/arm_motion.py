"""The stand-in arm's motion profile: trapezoidal speed along a straight path.

The arm accelerates at a bounded rate up to its speed limit and brakes to stop
on the target, as the iCub's Cartesian controller moves the wrist smoothly. A
start or stop at 0.2 m/s within one 2 ms physics step would jolt a held object
with 10 g. Pure: the simulator steps it, the demos time their moves with it.
"""

import math


def next_speed(speed: float, remaining: float, max_speed: float, max_acceleration: float,
               dt: float) -> float:
    """Speed for the next step (units/s): accelerate, cruise, or brake to stop at the end.

    The braking speed is the largest from which steps slowing by max_acceleration * dt
    each (v dt + (v - a dt) dt + ...) still end within remaining.
    """
    half_step = 0.5 * max_acceleration * dt
    braking = math.sqrt(half_step ** 2 + 2.0 * max_acceleration * max(remaining, 0.0)) \
        - half_step
    return min(max_speed, speed + max_acceleration * dt, braking)


def travel_time(distance: float, max_speed: float, max_acceleration: float) -> float:
    """Time (s) from rest to rest over distance at most max_speed and max_acceleration."""
    if distance <= 0.0:
        return 0.0
    if distance >= max_speed ** 2 / max_acceleration:      # reaches max_speed
        return distance / max_speed + max_speed / max_acceleration
    return 2.0 * math.sqrt(distance / max_acceleration)

"""The stand-in arm's trapezoidal profile: stepped speeds and the closed-form travel time."""

import pytest

from icub_hand_sim.arm_motion import next_speed, travel_time


def _stepped_time(distance, max_speed, max_acceleration, dt=0.002):
    """Step next_speed from rest to the end; (time s, largest speed, largest speed change)."""
    position = speed = top = jump = 0.0
    steps = 0
    while distance - position > speed * dt or steps == 0:
        new = next_speed(speed, distance - position, max_speed, max_acceleration, dt)
        top, jump = max(top, new), max(jump, abs(new - speed))
        speed = new
        position += speed * dt
        steps += 1
    return steps * dt, top, jump


@pytest.mark.parametrize('distance', [0.002, 0.01, 0.05, 0.3])
def test_travel_time_matches_the_stepped_profile(distance):
    elapsed, top, jump = _stepped_time(distance, 0.2, 1.0)
    assert elapsed == pytest.approx(travel_time(distance, 0.2, 1.0), abs=0.01)
    assert top <= 0.2 + 1e-12
    assert jump <= 1.0 * 0.002 + 1e-12


def test_travel_time_cruises_or_not():
    # 5 cm at 0.2 m/s and 1 m/s^2: 0.2 s to speed up and brake, 0.25 s of distance/speed
    assert travel_time(0.05, 0.2, 1.0) == pytest.approx(0.45)
    # 1 cm never reaches 0.2 m/s: a triangle of 2 sqrt(d / a)
    assert travel_time(0.01, 0.2, 1.0) == pytest.approx(0.2)
    assert travel_time(0.0, 0.2, 1.0) == 0.0

from dataclasses import replace

import pytest

from icub_hand_sim import pacing
from icub_hand_sim.parameters import HandSimParameters

PERIOD = 0.02       # s, control period
TIMESTEP = 0.002    # s, physics step


@pytest.fixture
def settings():
    return HandSimParameters()


def test_free_run_lasts_until_its_sim_time(settings):
    free = replace(settings, free_run_until_s=1.0)
    assert pacing.running_free(0.98, free) and not pacing.running_free(1.0, free)
    assert not pacing.running_free(0.0, settings)        # 0 = not free


@pytest.mark.parametrize('sim_time, expected', [(0.5, 50), (2.0, 10)])
def test_clock_period_is_the_free_runs_until_it_ends(settings, sim_time, expected):
    free = replace(settings, free_run_until_s=1.0, free_run_clock_period_s=0.1,
                   clock_period_s=0.02)
    assert pacing.clock_every(sim_time, free, TIMESTEP) == expected


@pytest.mark.parametrize('clock_period_s, expected', [(0.0, 1), (0.0001, 1), (0.003, 2),
                                                      (0.02, 10)])
def test_clock_every_is_at_least_every_physics_step(settings, clock_period_s, expected):
    assert pacing.clock_every(0.0, replace(settings, clock_period_s=clock_period_s),
                              TIMESTEP) == expected


def test_lockstep_applies_only_outside_a_free_run(settings):
    lockstep = replace(settings, lockstep=True, clock_period_s=0.02)
    assert pacing.lockstep_applies(0.0, lockstep)
    assert not pacing.lockstep_applies(0.0, settings)
    free = replace(lockstep, free_run_until_s=1.0)
    assert not pacing.lockstep_applies(0.5, free) and pacing.lockstep_applies(1.0, free)


def test_command_wait_polls_until_its_deadline():
    wait = pacing.CommandWait(now=10.0, timeout_s=0.25)
    assert wait.next_wait(10.0) == pacing.COMMAND_POLL_S
    assert wait.next_wait(10.2) == pytest.approx(0.05)
    assert wait.next_wait(10.25) is None and wait.next_wait(11.0) is None


def test_real_time_pacing_spaces_periods_by_period_over_factor():
    pacer = pacing.Pacer(now=100.0)
    # Each period took 5 ms of wall time: the rest of 20 ms / 2 is waited.
    assert pacer.delay(100.005, PERIOD, 2.0) == pytest.approx(0.005)
    assert pacer.delay(100.015, PERIOD, 2.0) == pytest.approx(0.005)
    # A period 3 ms late is made up by the next ones (the schedule stays put).
    assert pacer.delay(100.033, PERIOD, 2.0) == 0.0
    assert pacer.delay(100.035, PERIOD, 2.0) == pytest.approx(0.005)


def test_a_lag_beyond_the_limit_restarts_pacing_from_now():
    pacer = pacing.Pacer(now=0.0)
    assert pacer.delay(0.4, PERIOD, 1.0) == 0.0           # 0.38 s behind: catch up
    assert pacer.delay(0.41, PERIOD, 1.0) == 0.0          # still 0.37 s behind
    pacer = pacing.Pacer(now=0.0)
    assert pacer.delay(0.6, PERIOD, 1.0) == 0.0           # 0.58 s behind: give up
    assert pacer.delay(0.6, PERIOD, 1.0) == pytest.approx(PERIOD)


def test_factor_zero_runs_as_fast_as_possible_and_then_paces_from_now():
    pacer = pacing.Pacer(now=0.0)
    assert pacer.delay(5.0, PERIOD, 0.0) == 0.0
    assert pacer.delay(5.001, PERIOD, 1.0) == pytest.approx(0.019)


def test_a_pause_is_not_caught_up():
    pacer = pacing.Pacer(now=0.0)
    assert pacer.delay(0.01, PERIOD, 1.0) == pytest.approx(0.01)
    pacer.restart(30.0)                                   # resumed after 30 s paused
    assert pacer.delay(30.005, PERIOD, 1.0) == pytest.approx(0.015)

import math

import pytest

from icub_grasp_controller.pid import Pid, PidGains


def gains(**kw):
    values = dict(kp=1.0, ki=0.0, kd=0.0, output_min=-10.0, output_max=10.0)
    values.update(kw)
    return PidGains(**values)


def test_proportional_only():
    pid = Pid(gains(kp=2.0))
    assert pid.step(1.5, 0.02) == pytest.approx(3.0)


def test_step_response_of_first_order_plant_converges_without_overshoot_in_integral():
    # Plant: y' = (u - y) / tau; PI drives y to the set-point 1.
    pid = Pid(gains(kp=0.5, ki=2.0))
    y, dt, tau = 0.0, 0.01, 0.2
    for _ in range(2000):
        u = pid.step(1.0 - y, dt)
        y += (u - y) / tau * dt
    assert y == pytest.approx(1.0, abs=1e-3)


def test_output_limits_clamp():
    pid = Pid(gains(kp=100.0, output_min=-1.0, output_max=2.0))
    assert pid.step(1.0, 0.02) == 2.0
    assert pid.step(-1.0, 0.02) == -1.0


def test_anti_windup_leaves_saturation_at_once():
    g = gains(kp=0.0, ki=1.0, output_min=0.0, output_max=1.0)
    pid = Pid(g)
    for _ in range(1000):  # 10 s of error 1: an unclamped integral would reach 10
        pid.step(1.0, 0.01)
    assert pid.output == 1.0
    pid.step(-1.0, 0.1)
    assert pid.output == pytest.approx(0.9)


def test_derivative_skips_first_step_then_acts_on_error_change():
    pid = Pid(gains(kp=0.0, kd=1.0))
    assert pid.step(1.0, 0.1) == 0.0
    assert pid.step(2.0, 0.1) == pytest.approx(10.0)


def test_reset_is_bumpless():
    pid = Pid(gains(ki=1.0), initial_output=0.5)
    assert pid.output == 0.5
    assert pid.step(0.0, 0.1) == pytest.approx(0.5)


def test_zero_dt_keeps_output():
    pid = Pid(gains())
    pid.step(1.0, 0.1)
    assert pid.step(5.0, 0.0) == 1.0


@pytest.mark.parametrize('kw, text', [
    (dict(kp=-1.0), 'kp must be >= 0, got -1.0'),
    (dict(ki=math.nan), 'ki must be finite, got nan'),
    (dict(output_min=1.0, output_max=0.0), 'output_min 1.0 exceeds output_max 0.0'),
])
def test_bad_gains_raise(kw, text):
    with pytest.raises(ValueError) as error:
        gains(**kw)
    assert str(error.value) == text


def test_nan_error_raises():
    with pytest.raises(ValueError, match='error must be finite'):
        Pid(gains()).step(math.nan, 0.1)

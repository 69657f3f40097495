"""The human grasp template (eq. 13), its inverse kinematics (eq. 14) and its timing.

Eq. (13): the fingertip follows a logarithmic spiral in the finger's flexion plane,
``p(phi) = R_1 rotz(phi) [alpha e^(phi cot beta), 0, 0]^T``. Here R_1 maps the
plane's (x, y) to the palm frame's (u, n) of ``Finger.flexion_frame(theta0)``, with
the origin at the proximal flexion joint (joint 1, the MCP joint), and phi is
measured from the extended direction u toward the flexion direction n.

Why not the paper's bounds: the paper measures r from the MCP joint with alpha in
60-72 mm and beta in 90-105 deg, but the iCub's joint-1-to-tip reach is at most
64.7 mm (index), 64.8 mm (thumb), 66.6 mm (middle), and at least about 24 mm with
the distal joints fully flexed (``FingerChain.max_reach``, ``min_reach``). Any
alpha above the reach would leave the spiral's start unreachable. The planner's
default bounds (``optimiser.PlannerConfig``) keep alpha in 45-64.8 mm and beta in
90-120 deg, so that every candidate spiral starts inside the reach and curls
through the real workspace (r(pi/2)/alpha from 1 down to 0.40). Points a spiral
cannot reach (r out of the reach, or q1 out of its range) are marked, not used.
"""

from dataclasses import dataclass

import numpy as np

from icub_grasp_planner.kinematics import FingerChain


def spiral_radius(alpha, beta, phi) -> np.ndarray:
    """Fingertip distance (...) m from joint 1 at angle phi (...) rad, eq. (13)."""
    return np.asarray(alpha) * np.exp(np.asarray(phi) / np.tan(beta))


def template_points(chain: FingerChain, theta0, alpha, beta, phi) -> np.ndarray:
    """Template fingertip positions (..., 3) m in the palm frame, eq. (13)."""
    origin, u, n, _ = chain.finger.flexion_frame(theta0)
    radius = spiral_radius(alpha, beta, phi)[..., None]
    phi = np.asarray(phi)[..., None]
    return origin + radius * (np.cos(phi) * u + np.sin(phi) * n)


def template_motors(chain: FingerChain, alpha, beta, phi):
    """q1, distal motor and reachability (each (...)) along the template, eq. (14)."""
    return chain.inverse_polar(spiral_radius(alpha, beta, phi), phi)


def first_run(reachable: np.ndarray) -> np.ndarray:
    """Mask (..., T) of the first contiguous run of True along the last axis."""
    reachable = np.asarray(reachable, dtype=bool)
    started = np.cumsum(reachable, axis=-1) > 0
    broken = np.cumsum(started & ~reachable, axis=-1) > 0
    return reachable & ~broken


@dataclass(frozen=True)
class TimedPath:
    """A path sampled at times (T,) s with positions (T, J) and velocities (T, J)."""

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray


def trapezoidal_timing(path: np.ndarray, max_velocity: np.ndarray,
                       max_acceleration: float) -> TimedPath:
    """Time one path (T, J) with a common trapezoidal profile of its path parameter.

    All joints share one progress s(t) from 0 to 1 over the T samples (equally
    spaced in the template's phi), so every finger moves with the same velocity
    and acceleration profile. The cruise speed of s is the highest at which no
    joint exceeds its max_velocity (J,) rad/s; max_acceleration (rad/s^2) bounds
    the fastest joint's acceleration.
    """
    path = np.asarray(path, dtype=float)
    samples = path.shape[0]
    progress = np.linspace(0.0, 1.0, samples)
    slope = np.abs(np.gradient(path, progress, axis=0)) if samples > 1 else np.zeros_like(path)
    worst = np.max(slope / max_velocity, axis=0, initial=0.0)
    if samples < 2 or not np.any(worst > 0.0):
        return TimedPath(np.zeros(samples), path, np.zeros_like(path))
    speed = 1.0 / float(np.max(worst))                       # ds/dt at cruise, 1/s
    accel = max_acceleration / float(np.max(slope))          # d2s/dt2, 1/s^2
    ramp = min(speed * speed / (2.0 * accel), 0.5)           # s covered while accelerating
    speed = min(speed, float(np.sqrt(2.0 * accel * ramp)))
    ramp_time = speed / accel
    cruise_time = (1.0 - 2.0 * ramp) / speed
    times = np.where(
        progress < ramp, np.sqrt(2.0 * progress / accel),
        np.where(progress <= 1.0 - ramp, ramp_time + (progress - ramp) / speed,
                 2.0 * ramp_time + cruise_time
                 - np.sqrt(np.maximum(2.0 * (1.0 - progress) / accel, 0.0))))
    rate = np.where(progress < ramp, accel * times,
                    np.where(progress <= 1.0 - ramp, speed,
                             accel * (2.0 * ramp_time + cruise_time - times)))
    return TimedPath(times, path, slope * rate[:, None])

"""hand_sim_node's parameters: the one place of their defaults, units, bounds and checks.

Where a parameter sets a ``SimConfig`` or ``ModelOptions`` field, its default is that
field's; the pacing parameters (real-time factor, lockstep, free run, pause) are the
node's own. ``live`` ones apply at once when set; the others are read at start-up.
"""

from dataclasses import dataclass

from icub_hand_description.schema import check_fields, parameter, shared_fields

from icub_hand_sim.mjcf import ModelOptions
from icub_hand_sim.scene import STANDARD_SCENES
from icub_hand_sim.simulator import SimConfig


@dataclass(frozen=True)
class HandSimParameters:
    """Every parameter of hand_sim_node; ValueError naming the first bad one."""

    real_time_factor: float = parameter(
        1.0, 'sim seconds per wall second; 0 = as fast as possible', range=(0.0, 1000.0))
    lockstep: bool = parameter(
        False, 'advance a control period only after a command arrived for it (when '
        '/hand/position_commands has a publisher)')
    lockstep_timeout_s: float = parameter(
        1.0, 'wall time to wait for a command in lockstep', unit='s', gt=0.0)
    clock_period_s: float = parameter(
        0.0, 'sim time between /clock messages; 0 = every physics step', unit='s', ge=0.0)
    free_run_until_s: float = parameter(
        0.0, 'sim time until which the simulator runs free of lockstep, with /clock every '
        'free_run_clock_period_s; lockstep and clock_period_s apply again from then on '
        '(0 = not free)', unit='s', ge=0.0)
    free_run_clock_period_s: float = parameter(
        0.1, 'sim time between /clock messages while free of lockstep (free_run_until_s)',
        unit='s', ge=0.0)
    paused: bool = parameter(
        False, 'hold the simulation at the end of its current control period: no physics, '
        '/clock or sensor messages until false again')
    position_error_m: tuple[float, ...] = parameter(
        SimConfig.position_error, 'half-widths (x, y, z) of the uniform error added to every '
        'base pose command (e_p)', unit='m', length=3, ge=0.0, rule='3 half-widths >= 0 m')
    base_linear_speed: float = parameter(
        SimConfig.base_linear_speed, 'speed limit of the stand-in arm', unit='m/s', gt=0.0)
    base_angular_speed: float = parameter(
        SimConfig.base_angular_speed, 'angular speed limit of the stand-in arm', unit='rad/s',
        gt=0.0)
    base_linear_acceleration: float = parameter(
        SimConfig.base_linear_acceleration, 'acceleration limit of the stand-in arm '
        '(trapezoidal speed profile)', unit='m/s^2', gt=0.0)
    base_angular_acceleration: float = parameter(
        SimConfig.base_angular_acceleration, 'angular acceleration limit of the stand-in arm',
        unit='rad/s^2', gt=0.0)
    seed: int = parameter(
        SimConfig.seed, 'seed of the tactile noise and of the position error (reset re-seeds)',
        ge=0, live=False)
    timestep_s: float = parameter(
        ModelOptions.timestep, 'MuJoCo physics timestep', unit='s', gt=0.0, live=False)
    tactile_noise_std: float = parameter(
        SimConfig.tactile_noise_std, 'Gaussian noise of every taxel', unit='8-bit counts',
        ge=0.0, live=False)
    tactile_full_scale_force_n: float = parameter(
        SimConfig.tactile_full_scale_force, 'force on one taxel that reads 255', unit='N',
        gt=0.0, live=False)
    initial_base_position: tuple[float, ...] = parameter(
        SimConfig.initial_base_position, 'world position of hand_base at start and after '
        'reset', unit='m', length=3, live=False)
    initial_base_orientation: tuple[float, ...] = parameter(
        SimConfig.initial_base_quat_xyzw, 'quaternion (x, y, z, w) of hand_base at start; '
        '(1, 0, 0, 0) = palm facing down', length=4, live=False)
    initial_scene: str = parameter(
        'scene', 'standard scene at start', choices=STANDARD_SCENES, live=False)
    viewer: bool = parameter(
        False, 'open the MuJoCo viewer (only where DISPLAY is set)', live=False)

    def __post_init__(self):
        """Check every bound, then the simulator's config and lockstep against /clock."""
        check_fields(self)
        reason = lockstep_clock_problem(self.lockstep, self.clock_period_s,
                                        self.sim_config().control_period)
        if reason:
            raise ValueError(reason)

    def sim_config(self) -> SimConfig:
        """The simulator's config of these values; ValueError from its own checks."""
        return SimConfig(
            **shared_fields(self, SimConfig), model=ModelOptions(timestep=self.timestep_s),
            tactile_full_scale_force=self.tactile_full_scale_force_n,
            position_error=self.position_error_m,
            initial_base_quat_xyzw=self.initial_base_orientation)


def lockstep_clock_problem(lockstep: bool, clock_period_s: float, control_period: float
                           ) -> str | None:
    """The reason lockstep with this /clock period would stall, or None.

    In lockstep a period advances only after a command for it, and the controller
    commands on /clock: a /clock less often than every control period leaves the
    simulator waiting out lockstep_timeout_s in most periods.
    """
    if lockstep and clock_period_s > control_period + 1e-12:
        return (f'lockstep needs a /clock at least every control period ({control_period:g} '
                f's), but clock_period_s would be {clock_period_s:g} s')
    return None

"""planner_node's parameters: the one place of their defaults, units and bounds.

Where a parameter sets a ``PlannerConfig`` or ``TouchConfig`` field its default is
that field's; sampling_resolution (the goal's default PIOPE grid) is the node's own.
Every parameter can be set live: each goal is planned with the values of its start.
"""

from dataclasses import dataclass

from icub_hand_description.schema import check_fields, parameter, shared_fields

from icub_grasp_planner.optimiser import PlannerConfig
from icub_grasp_planner.touch_sim import TouchConfig

_THETA0 = PlannerConfig().theta0_bounds
_BOUNDS = '[low, high] with low < high'
_COUNT = dict(ge=2, rule='at least 2')
_NON_NEGATIVE = dict(ge=0.0, rule='non-negative')


def _bounds(default, description: str, unit: str):
    return parameter(tuple(default), description, unit=unit, length=2, rule=_BOUNDS)


@dataclass(frozen=True)
class PlannerParameters:
    """Every parameter of planner_node; ValueError naming the first bad one."""

    population_size: int = parameter(
        PlannerConfig.population_size, 'GA individuals per generation', **_COUNT)
    max_generations: int = parameter(
        PlannerConfig.max_generations, 'GA generations at most', **_COUNT)
    initial_candidates: int = parameter(
        PlannerConfig.initial_candidates, 'random candidates screened for the first '
        'population', **_NON_NEGATIVE)
    mutation_eta: float = parameter(
        PlannerConfig.mutation_eta, 'polynomial mutation distribution index, dimensionless',
        **_NON_NEGATIVE)
    stall_generations: int = parameter(
        PlannerConfig.stall_generations, 'feasible generations without improvement before '
        'stopping', **_NON_NEGATIVE)
    stall_tolerance: float = parameter(
        PlannerConfig.stall_tolerance, 'relative cost decrease that counts as improvement',
        **_NON_NEGATIVE)
    seed: int = parameter(
        PlannerConfig.seed, 'GA seed used when the goal gives a negative one', **_NON_NEGATIVE)
    theta0_thumb_bounds: tuple[float, ...] = _bounds(
        _THETA0['thumb'], 'thumb opposition bounds', 'rad')
    theta0_index_bounds: tuple[float, ...] = _bounds(
        _THETA0['index'], 'index abduction bounds', 'rad')
    alpha_bounds: tuple[float, ...] = _bounds(
        PlannerConfig.alpha_bounds, 'spiral scale bounds (joint 1 to tip)', 'm')
    beta_bounds: tuple[float, ...] = _bounds(
        PlannerConfig.beta_bounds, 'spiral angle bounds', 'rad')
    sampling_resolution: float = parameter(
        0.008, 'default PIOPE grid spacing', unit='m', **_NON_NEGATIVE)
    time_budget: float = parameter(
        PlannerConfig.time_budget, 'default wall-clock budget of a plan', unit='s',
        **_NON_NEGATIVE)
    normal_angle_limit: float = parameter(
        TouchConfig.normal_angle_limit, 'largest pad-to-surface normal angle', unit='rad',
        **_NON_NEGATIVE)
    antipodal_friction: float = parameter(
        TouchConfig.antipodal_friction, 'friction coefficient of the optional thumb-fingers '
        'antipodal check, dimensionless; 0 = off (paper)', **_NON_NEGATIVE)
    template_steps: int = parameter(
        TouchConfig.steps, 'phi samples of the touch-phase simulation', **_COUNT)
    phi_end: float = parameter(
        TouchConfig.phi_end, 'end of the template range', unit='rad', **_NON_NEGATIVE)
    trajectory_points: int = parameter(
        PlannerConfig.trajectory_points, 'points of the output trajectory', **_COUNT)
    velocity_scale: float = parameter(
        PlannerConfig.velocity_scale, 'share of each motor max velocity used', gt=0.0, le=1.0,
        rule='in (0, 1]')
    max_acceleration: float = parameter(
        PlannerConfig.max_acceleration, 'acceleration of the fastest motor', unit='rad/s^2',
        **_NON_NEGATIVE)
    margin_scale: float = parameter(
        PlannerConfig.margin_scale, 'margin box around the required PIOPE (x, y), as a '
        "multiple of it; <= 1 = no margin term (the paper's objective)", **_NON_NEGATIVE)
    margin_resolution: float = parameter(
        PlannerConfig.margin_resolution, 'spacing of the margin samples', unit='m', gt=0.0,
        rule='positive')
    margin_weight: float = parameter(
        PlannerConfig.margin_weight, 'cost factor per share of margin samples not grasped, '
        "dimensionless; 0 = the paper's objective", **_NON_NEGATIVE)
    # What one goal may ask for. max_samples bounds the work and memory of a plan and the
    # size of its result, whose per-sample lists must build within a cancel's 0.5 s.
    max_samples: int = parameter(
        5000, 'most PIOPE samples (margin samples included) one goal may ask for; a goal '
        'over it ends INVALID_GOAL', ge=1, rule='positive')
    max_object_points: int = parameter(
        100000, 'most object_cloud points, or object_mesh vertices or triangles, of one goal',
        ge=1, rule='positive')
    max_time_budget: float = parameter(
        120.0, 'largest time_budget a goal may ask for', unit='s', gt=0.0, rule='positive')
    grasp_point_tolerance: float = parameter(
        0.01, "largest distance of a goal's grasp point to the object's surface", unit='m',
        **_NON_NEGATIVE)

    def __post_init__(self):
        """Check every bound and bound pair, then the planner's config."""
        check_fields(self)
        for name in ('theta0_thumb_bounds', 'theta0_index_bounds', 'alpha_bounds',
                     'beta_bounds'):
            low, high = getattr(self, name)
            if not low < high:
                raise ValueError(f'{name} must be {_BOUNDS}, got {[low, high]}')
        self.planner_config()

    def planner_config(self, seed: int | None = None, time_budget: float = 0.0
                       ) -> PlannerConfig:
        """The PlannerConfig of these values; seed None and time_budget 0 take ours."""
        touch = TouchConfig(phi_end=self.phi_end, steps=self.template_steps,
                            normal_angle_limit=self.normal_angle_limit,
                            antipodal_friction=self.antipodal_friction)
        return PlannerConfig(**{
            **shared_fields(self, PlannerConfig),
            'seed': self.seed if seed is None else seed,
            'theta0_bounds': {'thumb': self.theta0_thumb_bounds,
                              'index': self.theta0_index_bounds},
            'time_budget': time_budget or self.time_budget, 'touch': touch})

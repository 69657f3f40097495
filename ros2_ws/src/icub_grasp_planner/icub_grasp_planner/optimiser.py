"""PIOPE-robust optimisation of the template parameters (eqs. 16, 17) with pymoo's GA.

Variables: theta0 of every finger that has one (thumb, index), then alpha (m) and
beta (rad) of every finger. Objective (eq. 17): the summed distance between the
simulated contacts and the desired grasp points over all PIOPE samples, times
(1 + margin_weight x the share of margin samples not grasped stably): margin samples
lie in the table plane around the required box, out to margin_scale times it, so
that among candidates of similar error the one with the larger actual PIOPE wins (a
secondary aim beyond the paper's, off by default; the experiments' jobs turn it on).
Constraint (eq. 16): every sample grasps stably, as G = mean over samples of the
fraction of fingers whose touch is not good, plus the fraction of samples where the
palm overlaps the object (G <= 0 feasible). The problem is evaluated vectorised
over the population (``elementwise=False``).
"""

from dataclasses import dataclass, field
import enum
import time

from icub_hand_description import HandDescription
import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.problem import Problem
from pymoo.operators.mutation.pm import PM

from icub_grasp_planner.piope import margin_offsets
from icub_grasp_planner.template import first_run, template_motors, trapezoidal_timing
from icub_grasp_planner.touch_sim import Interrupted, TouchConfig, TouchSimulator

NO_CONTACT_ERROR = 0.1     # m: grasp-point error charged to a finger with no reachable path
SCREEN_SHARE = 0.25        # of the initial candidates screened at the centre, kept for the corners


class PlanStatus(enum.Enum):
    """How a plan ended."""

    SUCCESS = 'success'
    INFEASIBLE = 'infeasible'
    CANCELED = 'canceled'
    TIMEOUT = 'timeout'


@dataclass(frozen=True)
class PlannerConfig:
    """GA settings and variable bounds; angles in rad, lengths in m, times in s."""

    population_size: int = 8
    initial_candidates: int = 512       # random candidates screened for the first population
    mutation_eta: float = 5.0           # polynomial mutation index (small = big steps)
    max_generations: int = 60
    stall_generations: int = 4          # stop after this many feasible gens without gain
    stall_tolerance: float = 0.02       # relative cost decrease counted as a gain
    seed: int = 1
    theta0_bounds: dict = field(default_factory=lambda: {
        'thumb': (np.radians(70.0), np.radians(90.0)), 'index': (0.0, np.radians(15.0))})
    alpha_bounds: tuple = (0.045, 0.0648)
    beta_bounds: tuple = (np.radians(90.0), np.radians(120.0))
    time_budget: float = 10.0
    touch: TouchConfig = TouchConfig()
    trajectory_points: int = 40
    max_acceleration: float = 5.0       # rad/s^2 of the fastest motor
    velocity_scale: float = 0.5         # share of every motor's max_velocity used
    margin_scale: float = 0.0           # margin box / required box (x, y); <= 1 = no margin
    margin_resolution: float = 0.003    # m, spacing of the margin samples
    margin_weight: float = 3.0          # cost factor per share of margin samples not grasped

    def __post_init__(self):
        if self.population_size < 2 or self.max_generations < 1:
            raise ValueError('population_size must be >= 2 and max_generations >= 1')
        for name in ('alpha_bounds', 'beta_bounds'):
            low, high = getattr(self, name)
            if not (np.isfinite(low) and np.isfinite(high) and 0.0 < low < high):
                raise ValueError(f'{name} must be 0 < low < high, got {(low, high)}')
        if not 0.0 < self.velocity_scale <= 1.0:
            raise ValueError(f'velocity_scale must be in (0, 1], got {self.velocity_scale}')
        for name in ('margin_scale', 'margin_weight'):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f'{name} must be non-negative, got {getattr(self, name)}')
        if not (np.isfinite(self.margin_resolution) and self.margin_resolution > 0.0):
            raise ValueError(f'margin_resolution must be positive, got {self.margin_resolution}')


class GraspProblem(Problem):
    """Eqs. (16), (17) for one object, pose, grasp-point set and PIOPE sample set."""

    def __init__(self, simulator: TouchSimulator, grasp_points, offsets, config: PlannerConfig,
                 interrupt=None):
        self.simulator = simulator
        self.interrupt = interrupt
        self.grasp_points = np.asarray(grasp_points, dtype=float)          # (F, 3)
        self.offsets = np.asarray(offsets, dtype=float)                    # (S, 3)
        self.margin_offsets = margin_offsets(np.abs(self.offsets).max(axis=0),
                                             config.margin_scale, config.margin_resolution)
        self.margin_weight = config.margin_weight
        self.best = None       # _BestSoFar of every population evaluated
        self.theta0_fingers = [i for i, c in enumerate(simulator.chains)
                               if c.finger.theta0_motor is not None]
        n_fingers = len(simulator.chains)
        low, high = [], []
        for i in self.theta0_fingers:
            name = simulator.chains[i].finger.name
            bounds = config.theta0_bounds.get(name, simulator.chains[i].finger.theta0_range)
            low.append(bounds[0])
            high.append(bounds[1])
        low += [config.alpha_bounds[0]] * n_fingers + [config.beta_bounds[0]] * n_fingers
        high += [config.alpha_bounds[1]] * n_fingers + [config.beta_bounds[1]] * n_fingers
        super().__init__(n_var=len(low), n_obj=1, n_ieq_constr=1, xl=np.array(low),
                         xu=np.array(high), elementwise=False)

    def decode(self, x):
        """theta0, alpha, beta (each (P, F)) of decision vectors x (P, n_var)."""
        x = np.atleast_2d(x)
        n_fingers, n_theta = len(self.simulator.chains), len(self.theta0_fingers)
        theta0 = np.zeros((x.shape[0], n_fingers))
        theta0[:, self.theta0_fingers] = x[:, :n_theta]
        alpha = x[:, n_theta:n_theta + n_fingers]
        beta = x[:, n_theta + n_fingers:]
        return theta0, alpha, beta

    def outcome(self, x):
        """The touch-phase outcome of decision vectors x (P, n_var), eq. (12)."""
        return self.simulator.simulate(*self.decode(x), self.offsets, self.interrupt)

    def outcome_and_margin_shortfall(self, x):
        """outcome(x) and the share (P,) of the margin samples that x misses.

        One simulation of both sample sets: its cost per call is shared.
        """
        if not len(self.margin_offsets):
            return self.outcome(x), np.zeros(np.atleast_2d(x).shape[0])
        both = self.simulator.simulate(*self.decode(x), np.vstack(
            [self.offsets, self.margin_offsets]), self.interrupt)
        count = self.offsets.shape[0]
        return both.samples(0, count), 1.0 - both.samples(count).stable.mean(axis=-1)

    def scores(self, outcome, margin_shortfall=0.0):
        """Objective (P,) m and constraint (P,) of an outcome, eqs. (16), (17).

        margin_shortfall (P,), from outcome_and_margin_shortfall(): 0 gives the paper's
        objective.
        """
        error = np.linalg.norm(outcome.contacts - self.grasp_points, axis=-1)
        error = np.where(np.isfinite(error), error, NO_CONTACT_ERROR)
        failing = 1.0 - outcome.good.mean(axis=-1).mean(axis=-1)
        objective = error.sum(axis=(1, 2)) * (1.0 + self.margin_weight * margin_shortfall)
        return objective, failing + (1.0 - outcome.palm_clear.mean())

    def _evaluate(self, x, out, *args, **kwargs):
        outcome, margin_shortfall = self.outcome_and_margin_shortfall(x)
        objective, constraint = self.scores(outcome, margin_shortfall)
        out['F'] = objective[:, None]
        out['G'] = constraint[:, None]
        out['coverage'] = outcome.stable.mean(axis=-1)
        self._keep_best(np.atleast_2d(x), outcome, objective, constraint)

    def _keep_best(self, x, outcome, objective, constraint) -> None:
        """Remember the best individual's samples, so a plan ends without simulating it again.

        Best as pymoo ranks a single objective: least violation, then least objective.
        """
        violation = np.maximum(constraint, 0.0)
        i = int(np.lexsort((objective, violation))[0])
        rank = (float(violation[i]), float(objective[i]))
        if self.best is None or rank < self.best.rank:
            self.best = _BestSoFar(rank, x[i].copy(), outcome.stable[i].copy(),
                                   outcome.contacts[i].copy())


@dataclass(frozen=True)
class _BestSoFar:
    """The best individual evaluated: its rank, x (n_var,), stable (S,), contacts (S, F, 3)."""

    rank: tuple
    x: np.ndarray
    stable: np.ndarray
    contacts: np.ndarray


@dataclass(frozen=True)
class Progress:
    """Feedback after one generation."""

    generation: int
    evaluations: int
    best_cost: float            # m, summed grasp-point error of the best individual, weighted
    best_coverage: float        # fraction of samples it grasps


@dataclass(frozen=True)
class Trajectory:
    """Motor-space trajectory: times (T,) s, positions and velocities (T, motors) rad."""

    motor_names: tuple
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray


@dataclass(frozen=True)
class PlanResult:
    """A plan: status, parameters (F,) per finger, predictions and the trajectory."""

    status: PlanStatus
    message: str
    finger_names: tuple
    theta0: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    trajectory: Trajectory | None
    mean_error: float                  # m, over fingers and samples
    coverage: float
    sample_offsets: np.ndarray         # (S, 3) m
    sample_grasped: np.ndarray         # (S,)
    sample_contacts: np.ndarray        # (S, F, 3) m, object frame
    nominal_contacts: np.ndarray       # (F, 3) m, object frame, at the estimated pose
    evaluations: int
    generations: int
    planning_time: float


def motor_trajectory(hand: HandDescription, simulator: TouchSimulator, theta0, alpha, beta,
                     config: PlannerConfig) -> Trajectory | None:
    """The template of one candidate (F,) as a timed motor trajectory, common phi(t).

    Every finger follows its spiral over the simulator's phi range; where a finger's
    spiral is not reachable yet (or any more) it holds its first (last) reachable
    posture, so it starts open and keeps closing past the expected contact. None
    when a finger's spiral is nowhere reachable.
    """
    phi = np.linspace(config.touch.phi_start, config.touch.phi_end, config.trajectory_points)
    positions = np.zeros((phi.size, len(hand.motor_names)))
    for f, chain in enumerate(simulator.chains):
        finger = chain.finger
        q1, distal, reachable = template_motors(chain, alpha[f], beta[f], phi)
        run = first_run(reachable)
        if not run.any():
            return None
        index = np.arange(phi.size)
        hold = np.clip(index, index[run][0], index[run][-1])
        positions[:, hand.motor_index(finger.proximal_motor)] = q1[hold]
        positions[:, hand.motor_index(finger.distal_motor)] = distal[hold]
        if finger.theta0_motor is not None:
            positions[:, hand.motor_index(finger.theta0_motor)] = finger.motor_from_theta0(
                theta0[f])
    lower = np.array([hand.motor(n).lower for n in hand.motor_names])
    upper = np.array([hand.motor(n).upper for n in hand.motor_names])
    positions = np.clip(positions, lower, upper)
    max_velocity = config.velocity_scale * np.array(
        [hand.motor(n).max_velocity for n in hand.motor_names])
    timed = trapezoidal_timing(positions, max_velocity, config.max_acceleration)
    return Trajectory(hand.motor_names, timed.times, timed.positions, timed.velocities)


def initial_population(problem: GraspProblem, config: PlannerConfig) -> np.ndarray:
    """The first population (N, n_var): the best of initial_candidates seeded random ones.

    Screened in two vectorised rounds: every candidate at the PIOPE's centre (the
    nominal sample), then the best SCREEN_SHARE of them also at its corners (the
    hardest samples); best = least constraint violation, then least cost. This gives
    the small population a better start than population_size random draws.
    """
    rng = np.random.default_rng(config.seed)
    count = max(config.initial_candidates, config.population_size)
    x = problem.xl + rng.random((count, problem.n_var)) * (problem.xu - problem.xl)
    extreme = np.abs(problem.offsets).max(axis=0)
    corners = np.all(np.isclose(np.abs(problem.offsets), extreme), axis=-1)
    centre = np.all(problem.offsets == 0.0, axis=-1)
    screens = [problem.offsets[centre]] if centre.any() else []
    for screen in screens + [problem.offsets[corners | centre]]:
        outcome = problem.simulator.simulate(*problem.decode(x), screen, problem.interrupt)
        cost, violation = problem.scores(outcome)
        kept = max(config.population_size, int(np.ceil(SCREEN_SHARE * len(x))))
        x = x[np.lexsort((cost, violation))[:kept]]
    return x[:config.population_size]


def plan(hand: HandDescription, simulator: TouchSimulator, grasp_points, offsets,
         config: PlannerConfig, should_stop=lambda: False, on_progress=lambda p: None
         ) -> PlanResult:
    """Optimise the template for the PIOPE samples offsets (S, 3) m, eqs. (16), (17).

    grasp_points (F, 3) m in the object frame, in hand.finger_names order.
    should_stop() (cancel) and the wall-clock time_budget are checked between the
    chunks of every simulation, so either ends the search within one chunk, at any
    sample count: a cancel with CANCELED, a budget about to be spent with TIMEOUT and
    the best candidate so far.
    """
    started = time.monotonic()
    deadline = started + config.time_budget
    canceled, last_check = False, started

    def interrupt() -> bool:
        # Stop before a chunk that would end past the deadline: the time since the last
        # check (a chunk, or more) estimates the next chunk's.
        nonlocal canceled, last_check
        now = time.monotonic()
        canceled = should_stop()
        overrun = now + (now - last_check) > deadline
        last_check = now
        return canceled or overrun

    problem = GraspProblem(simulator, grasp_points, offsets, config, interrupt=interrupt)
    status, reference_cost, stall, generation, algorithm = None, np.inf, 0, 0, None
    try:
        algorithm = GA(pop_size=config.population_size, eliminate_duplicates=True,
                       sampling=initial_population(problem, config),
                       mutation=PM(eta=config.mutation_eta))
        algorithm.setup(problem, termination=('n_gen', config.max_generations),
                        seed=config.seed, verbose=False)
        while algorithm.has_next():
            algorithm.next()
            generation = algorithm.n_gen - 1          # completed generations
            best = algorithm.opt[0]
            cost = float(best.F[0])
            on_progress(Progress(generation, int(algorithm.evaluator.n_eval), cost,
                                 float(best.get('coverage'))))
            if float(best.CV[0]) <= 0.0:
                # Stall: the cost fell by less than stall_tolerance (relative) in a while.
                if cost < reference_cost * (1.0 - config.stall_tolerance):
                    reference_cost, stall = cost, 0
                else:
                    stall += 1
                if stall >= config.stall_generations:
                    break
            if should_stop():
                status = PlanStatus.CANCELED
                break
            if time.monotonic() > deadline:
                status = PlanStatus.TIMEOUT
                break
    except Interrupted:
        status = PlanStatus.CANCELED if canceled else PlanStatus.TIMEOUT
    problem.interrupt = None
    has_best = algorithm is not None and algorithm.opt is not None and len(algorithm.opt) > 0
    n_fingers, n_samples = len(simulator.chains), problem.offsets.shape[0]
    if has_best:
        best = algorithm.opt[0]
        if status is None:
            status = PlanStatus.SUCCESS if float(best.CV[0]) <= 0.0 else PlanStatus.INFEASIBLE
        theta0, alpha, beta = (v[0] for v in problem.decode(best.X))
        if problem.best is not None and np.array_equal(problem.best.x, best.X):
            grasped, contacts = problem.best.stable, problem.best.contacts
        else:
            outcome = problem.outcome(best.X[None])
            grasped, contacts = outcome.stable[0], outcome.contacts[0]
        nominal = simulator.simulate(theta0[None], alpha[None], beta[None], np.zeros((1, 3)))
        error = np.linalg.norm(contacts - problem.grasp_points, axis=-1)
        mean_error = float(np.mean(np.where(np.isfinite(error), error, NO_CONTACT_ERROR)))
        nominal_contacts = nominal.contacts[0, 0]
        trajectory = motor_trajectory(hand, simulator, theta0, alpha, beta, config)
    else:
        theta0 = alpha = beta = np.full(n_fingers, np.nan)
        grasped = np.zeros(n_samples, dtype=bool)
        contacts = np.full((n_samples, n_fingers, 3), np.nan)
        nominal_contacts, trajectory = np.full((n_fingers, 3), np.nan), None
        mean_error = float('nan')
    messages = {
        PlanStatus.SUCCESS: 'every PIOPE sample is predicted to grasp stably',
        PlanStatus.INFEASIBLE: 'no candidate grasps the whole PIOPE; best coverage returned',
        PlanStatus.CANCELED: 'canceled',
        PlanStatus.TIMEOUT: 'time budget spent; best candidate so far returned',
    }
    return PlanResult(
        status=status, message=messages[status],
        finger_names=tuple(c.finger.name for c in simulator.chains),
        theta0=theta0, alpha=alpha, beta=beta, trajectory=trajectory, mean_error=mean_error,
        coverage=float(grasped.mean()), sample_offsets=problem.offsets,
        sample_grasped=grasped, sample_contacts=contacts, nominal_contacts=nominal_contacts,
        evaluations=int(algorithm.evaluator.n_eval) if algorithm is not None else 0,
        generations=generation,
        planning_time=time.monotonic() - started)

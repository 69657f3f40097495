"""The batch engine: the node graph's cores in one process, for sweeps of independent trials.

A trial (``TrialSpec``: one object, one offset, one strategy, one seed) runs the
experiments' own grasp procedure (``grasping.Grasper``, judged by ``protocol``) against
``SimClient``, which answers the calls a ``NodeClient`` answers from the node graph with
the cores the nodes wrap, stepped in the same lock-stepped 50 Hz loop:

    hand_sim            HandSimulator.step_period        (commands -> physics -> readings)
    contact_evaluator   ContactLoop.step                 (tactile, joints, motors -> contacts)
    grasp_controller    GraspStateMachine.step           (contacts, motors -> commands)

one after the other in every 20 ms period, each on the period's own outputs, the
command taking effect in the next period (as hand_sim takes it at a period's start).
The planner's core plans PLANNED grasps in process (``plan_in_process``). Messages
appear only where the procedure itself speaks them (the plan's PlanGrasp.Result, the
scene's SceneObject): no rclpy, no DDS, no other process.

The client is an infinitely fast one: every request lands between two periods, at
the earliest sim time the node graph's client could make it. The node graph's client
acts in wall time while the lock-stepped loop runs on, so its trials start their moves
some periods later; docs/batch.md says what that changes.
"""

from dataclasses import dataclass, field, replace
import math
import pathlib
import time

from ament_index_python.packages import get_package_share_directory
from icub_contact_evaluator.loop import ContactLoop, distal_joint_names, distal_motor_names
from icub_contact_evaluator.parameters import ContactEvaluatorParameters
from icub_grasp_controller.parameters import GraspControllerParameters
from icub_grasp_controller.state_machine import ContactReading, FingerReading, \
    GraspStateMachine, Strategy, validate_goal
from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_interfaces.msg import ObjectPoses
from icub_grasp_planner import conversions as plan_conversions
from icub_grasp_planner.goal_planning import plan_goal
from icub_grasp_planner.objects import preset as object_preset
from icub_grasp_planner.parameters import PlannerParameters
from icub_hand_description import load_hand
from icub_hand_description.schema import flatten, from_values, to_values
from icub_hand_sim.conversions import scene_object_from_msg
from icub_hand_sim.parameters import HandSimParameters
from icub_hand_sim.simulator import HandSimulator, set_warning_handler
import numpy as np
import yaml

from icub_grasp_demos.grasping import estimate_for_offset, Grasper, GraspOutcome, \
    GraspSettings, Plan, scene_object
from icub_grasp_demos.poses import Pose, yaw_pose

PLANNED, BASELINE = ExecuteGrasp.Goal.PLANNED, ExecuteGrasp.Goal.BASELINE
TABLE_POINT = (0.0, 0.0)      # m, world (x, y) of the objects' estimated position
JOB_PARAMETERS = 'nodes_experiments.yaml'
SCENE_CHANGE_S = 0.06         # sim s after a scene change (node_client.SCENE_CHANGE_S)
_STAMP_TOLERANCE_S = 1e-6     # sim s (node_client's)
_POSE_HISTORY = 1500          # samples kept (node_client.POSE_HISTORY_DEPTH)
_NODES = {'hand_sim': ('icub_hand_sim', HandSimParameters),
          'contact_evaluator': ('icub_contact_evaluator', ContactEvaluatorParameters),
          'grasp_controller': ('icub_grasp_controller', GraspControllerParameters),
          'planner': ('icub_grasp_planner', PlannerParameters)}


class BatchError(RuntimeError):
    """A trial could not run to its judgement (the message says why)."""


# Parameters ------------------------------------------------------------------------------

def node_parameters(job_file: str | None = JOB_PARAMETERS) -> dict:
    """{node: its parameter schema}: each node's config/<node>.yaml, then the job's file.

    The same files and order as scripts/lib_nodes.sh starts the nodes with, read into
    the schemas the nodes declare (so every default and check is the node's own).
    """
    job = {}
    if job_file:
        demos = pathlib.Path(get_package_share_directory('icub_grasp_demos'))
        job = yaml.safe_load((demos / 'config' / job_file).read_text()) or {}
    parameters = {}
    for node, (package, schema) in _NODES.items():
        own = pathlib.Path(get_package_share_directory(package)) / 'config' / f'{node}.yaml'
        document = yaml.safe_load(own.read_text()) if own.is_file() else {}
        values = flatten(document.get(node, {}).get('ros__parameters', {}))
        values.update(flatten(job.get(node, {}).get('ros__parameters', {})))
        values.pop('use_sim_time', None)       # rclpy's own, not the node's
        parameters[node] = from_values(schema, values)
    return parameters


def plan_in_process(hand, goal: PlanGrasp.Goal, parameters: PlannerParameters
                    ) -> PlanGrasp.Result:
    """A PlanGrasp goal planned by the planner's core in this process (planner_node's path).

    Without the node's limits, cache, markers and cancel; a goal it cannot plan ends
    with its error code, as the node's result would.
    """
    started = time.monotonic()
    config = parameters.planner_config(
        seed=goal.random_seed if goal.random_seed >= 0 else None, time_budget=goal.time_budget)
    planned = plan_goal(hand, goal, config,
                        goal.sampling_resolution or parameters.sampling_resolution, started)
    if planned.result is None:
        return PlanGrasp.Result(error_code=PlanGrasp.Result.INFEASIBLE,
                                error_msg=planned.refusal)
    return plan_conversions.result_message(planned.result, planned.required_piope)


# The client -----------------------------------------------------------------------------

def _readings(estimate, finger_names) -> dict:
    """A ContactEstimate as the controller's FingerReadings (the values a ContactState holds)."""
    return {name: FingerReading(in_contact=bool(estimate.in_contact[i]),
                                tactile_force=float(estimate.tactile_force[i]),
                                hall_deviation=float(estimate.hall_deviation[i]),
                                source=int(estimate.source[i]))
            for i, name in enumerate(finger_names)}


class SimClient:
    """NodeClient's calls answered by the cores in one lock-stepped loop (see the module).

    sim, the evaluator and the controller start afresh; open_posture (M,) rad, if given,
    is the set-points the controller holds open at the start (after an earlier grasp
    it keeps that grasp's thumb opposition), else the hand's initial posture.
    """

    def __init__(self, hand, sim: HandSimulator, parameters: dict, plans: dict,
                 open_posture=None, max_sim_time: float = 600.0):
        self.hand = hand
        self.sim = sim
        self.parameters_of = parameters
        self.plans = plans
        contact = parameters['contact_evaluator']
        self.fingers = tuple(hand.fingers[name] for name in hand.finger_names)
        self.contact_loop = ContactLoop(self.fingers, contact.contact_config(len(self.fingers)),
                                        contact.stale_timeout)
        self.machine = GraspStateMachine(
            hand, parameters['grasp_controller'].controller_config(hand))
        if open_posture is not None:
            self.machine.set_points = np.asarray(open_posture, dtype=float).copy()
        joint_names, motor_names = list(hand.joint_names), list(hand.motor_names)
        self._distal_joints = [joint_names.index(n) for n in distal_joint_names(self.fingers)]
        self._distal_motors = [motor_names.index(n) for n in distal_motor_names(self.fingers)]
        self._command = None
        self._readings = sim.readings()
        self._contacts = None           # (stamp s, LoopSample) of the last period
        self._history = []              # (stamp s, palm Pose, {id: Pose}) per period
        self.palm_command: Pose | None = None
        self._palm_command_time = -math.inf
        self._end = sim.time + max_sim_time
        self.periods = 0

    # The loop ------------------------------------------------------------------------

    def step(self) -> None:
        """One 20 ms period of the node graph's lock-stepped loop."""
        if self.sim.time >= self._end:
            raise BatchError(f'a trial ran past its limit of sim time ({self._end:.1f} s)')
        if self._command is not None:
            self.sim.set_motor_targets(self._command)
        readings = self.sim.step_period()
        self._readings = readings
        stamp_ns = int(round(readings.time * 1e9))
        loop = self.contact_loop
        loop.use_joints(stamp_ns, readings.joint_positions[self._distal_joints])
        loop.use_motors(stamp_ns, readings.motor_positions[self._distal_motors])
        sample = loop.step(stamp_ns, readings.tactile.astype(float))
        now = stamp_ns * 1e-9
        self._contacts = (now, sample)
        contacts = ContactReading(received=now, stale=bool(sample.late), fingers=_readings(
            sample.estimate, self.hand.finger_names))
        self._command = self.machine.step(now, contacts, readings.motor_positions)
        poses = {ObjectPoses.PALM_ID: Pose.of(*readings.base_pose)}
        poses.update({k: Pose.of(*v) for k, v in readings.object_poses.items()})
        self._history.append((now, poses[ObjectPoses.PALM_ID], poses))
        if len(self._history) > _POSE_HISTORY:
            del self._history[:len(self._history) - _POSE_HISTORY]
        self.periods += 1

    def _until(self, condition) -> None:
        while not condition():
            self.step()

    # NodeClient's interface ------------------------------------------------------------

    def now(self) -> float:
        """Sim time s of the last period's end."""
        return int(round(self._readings.time * 1e9)) * 1e-9

    def sleep(self, duration: float) -> None:
        """Run duration s of sim time."""
        end = self.now() + duration
        self._until(lambda: self.now() >= end)

    def parameters(self, node_name: str, names) -> dict:
        """The parameter values the nodes would have."""
        values = to_values(self.parameters_of[node_name])
        return {name: values[name] for name in names}

    def set_parameters(self, node_name: str, values: dict) -> None:
        """Pacing only (paused, free runs): no physics depends on it here."""
        unknown = set(values) - {'paused', 'free_run_until_s'}
        if node_name != 'hand_sim' or unknown:
            raise BatchError(f'the batch engine cannot set {node_name} {sorted(unknown)}')

    def set_scene(self, objects, seed: int = 0) -> None:
        """Replace the scene's objects (SceneObject messages); the hand restarts open.

        seed: of the scene's noise; 0 = the simulator's own (the trial's).
        """
        self.sim.set_objects([scene_object_from_msg(obj) for obj in objects], seed)
        self.palm_command = None
        self._readings = self.sim.readings()
        self.sleep(SCENE_CHANGE_S)

    def command_palm(self, pose: Pose) -> None:
        """Send the stand-in arm a palm pose (world)."""
        self.sim.set_base_target(pose.position, pose.quaternion)
        self.palm_command = pose
        self._palm_command_time = self.now()

    def wait_palm_settled(self, target: Pose, tolerance: float, turn_tolerance: float,
                          settle: float) -> float:
        """As NodeClient's: the first sample since the command at target, plus settle s."""
        checked = self._palm_command_time
        arrival = None
        while arrival is None:
            for stamp, palm, _ in self._history:
                if stamp <= checked:
                    continue
                checked = stamp
                distance, turn = palm.offset_to(target)
                if distance <= tolerance and turn <= turn_tolerance:
                    arrival = stamp
                    break
            if arrival is None:
                self.step()
        end = arrival + settle - _STAMP_TOLERANCE_S
        self._until(lambda: self.now() >= end)
        return arrival + settle

    def scene_poses(self) -> tuple[Pose, dict[str, Pose]]:
        """(palm, {id: object}) true world poses of the last period."""
        poses = dict(self._history[-1][2]) if self._history else {}
        palm = poses.pop(ObjectPoses.PALM_ID, None)
        if palm is None:
            self.step()
            return self.scene_poses()
        return palm, poses

    def object_poses(self) -> dict[str, Pose]:
        """Ground-truth world poses of every object."""
        return self.scene_poses()[1]

    def joint_positions(self) -> dict[str, float]:
        """Joint angles rad by name, of the last period."""
        return dict(zip(self.hand.joint_names, self._readings.joint_positions.tolist()))

    def fingers_in_contact(self) -> tuple[str, ...]:
        """Fingers in contact in the last period's contact state (none if stale)."""
        if self._contacts is None:
            self.step()
        _, sample = self._contacts
        if sample.late:
            return ()
        return tuple(name for name, touching in zip(self.hand.finger_names,
                                                    sample.estimate.in_contact) if touching)

    def record_poses(self, duration: float, start: float | None = None) -> tuple[float, list]:
        """(start, samples) from start for duration s, as NodeClient's."""
        start = self.now() if start is None else start
        end = start + duration
        self._until(lambda: self.now() >= end - _STAMP_TOLERANCE_S)
        window = (start - _STAMP_TOLERANCE_S, end + _STAMP_TOLERANCE_S)
        samples = [s for s in self._history if window[0] <= s[0] <= window[1]]
        if not samples or samples[0][0] > start + 0.1:
            raise BatchError(f'the poses of the hold from {start:.2f} s are not kept')
        return start, samples

    def plan(self, goal: PlanGrasp.Goal, wall_timeout: float = 0.0) -> PlanGrasp.Result:
        """The plan for goal: made before the trials (plan_presets) and handed in."""
        if goal.object_id not in self.plans:
            raise BatchError(f'no plan for {goal.object_id!r} was handed to the batch engine')
        return self.plans[goal.object_id]

    def execute(self, goal: ExecuteGrasp.Goal, wall_timeout: float = 0.0
                ) -> ExecuteGrasp.Result:
        """Run an ExecuteGrasp goal until it holds or fails (as the controller node's)."""
        result = ExecuteGrasp.Result(finger_names=list(self.hand.finger_names))
        traj = goal.trajectory
        try:
            valid = validate_goal(
                self.hand, self.machine.config, goal.strategy, list(traj.joint_names),
                [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in traj.points],
                [list(p.positions) for p in traj.points], goal.hardness, goal.touch_timeout)
            self.machine.start(self.now(), valid)
        except ValueError as error:
            result.message = f'goal refused: {error}'
            return result
        while (outcome := self.machine.take_outcome()) is None:
            self.step()
        result.success = outcome.success
        result.message = outcome.message
        result.final_phase = outcome.final_phase.feedback_phase
        result.forces = list(outcome.forces)
        return result

    def start_open(self) -> str:
        """The open signal; wait_open(returned) waits until the hand is open."""
        return self.machine.request_open(self.now())

    def wait_open(self, opening) -> str:
        """Run until the controller reports the hand open."""
        self._until(lambda: self.machine.is_open)
        return self.machine.status

    def open_hand(self) -> str:
        """The open signal, then wait until the hand is open."""
        return self.wait_open(self.start_open())


# Trials ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class TrialSpec:
    """One trial: object preset, offset (3,) m (palm axes), strategy, hand_sim seed, hold.

    open_posture: the controller's open set-points (M,) rad at the start (see
    open_posture_after), None for a freshly started graph; key: the caller's label.
    """

    object: str
    offset: tuple
    strategy: int = ExecuteGrasp.Goal.PLANNED
    seed: int | None = None             # None: hand_sim's seed parameter
    hold: float = 10.0                  # s of sim time
    hardness: float = 0.0               # rad/s; 0 = the controller's
    measure: bool = True
    open_posture: tuple | None = None
    key: tuple = field(default=())


@dataclass(frozen=True)
class TrialResult:
    """A judged trial: its spec, the grasp's outcome, sim s and wall s it took."""

    spec: TrialSpec
    outcome: GraspOutcome
    sim_time: float
    wall_time: float

    @property
    def success(self) -> bool:
        """Whether the grasp passed the three criteria."""
        return self.outcome.judgement.success


def open_posture_after(hand, plan: PlanGrasp.Result | None, strategy: int, baseline_waypoints
                       ) -> tuple:
    """The controller's open set-points (M,) rad after a grasp of strategy with plan.

    The open posture is every motor's lower limit, but the theta0 motors (thumb
    opposition, finger abduction) stay where the grasp commanded them.
    """
    posture = np.array([m.lower for m in hand.motors])
    if strategy == ExecuteGrasp.Goal.PLANNED:
        names = list(plan.trajectory.joint_names)
        last = plan.trajectory.points[-1].positions
        commanded = {name: float(last[names.index(name)]) for name in names}
    else:
        commanded = dict(zip(hand.motor_names, np.asarray(baseline_waypoints)[-1]))
    for finger in hand.fingers.values():
        if finger.theta0_motor and finger.theta0_motor in commanded:
            posture[hand.motor_index(finger.theta0_motor)] = commanded[finger.theta0_motor]
    return tuple(float(v) for v in posture)


class World:
    """One worker's hand description, parameters and plans, reused trial after trial."""

    def __init__(self, parameters: dict, plans: dict):
        set_warning_handler(lambda message: None)
        self.hand = load_hand()
        self.parameters = parameters
        self.plans = plans
        self.config = parameters['hand_sim'].sim_config()

    def run(self, spec: TrialSpec) -> TrialResult:
        """Run and judge one trial."""
        started = time.monotonic()
        seed = self.config.seed if spec.seed is None else spec.seed
        # A simulator of its own, from sim time 0: the cores' arithmetic on times (a
        # trajectory's tau = t - start, say) rounds alike wherever and after whatever
        # the trial runs, so a trial's result is a function of its spec.
        sim = HandSimulator(self.hand, replace(self.config, seed=seed))
        client = SimClient(self.hand, sim, self.parameters, self.plans, spec.open_posture)
        begin = client.now()
        grasper = Grasper(client, GraspSettings(hold_time=spec.hold, hardness=spec.hardness))
        preset = object_preset(spec.object)
        true_pose = yaw_pose([TABLE_POINT[0], TABLE_POINT[1], preset.height / 2.0])
        plan = grasper.plan(preset, log=lambda text: None)
        estimated = estimate_for_offset(preset, true_pose, np.asarray(spec.offset, float))
        grasper.new_scene([scene_object(spec.object, preset, true_pose)])
        outcome = grasper.grasp(preset, spec.object, estimated, plan, spec.strategy,
                                measure=spec.measure)
        return TrialResult(spec, outcome, client.now() - begin, time.monotonic() - started)


def plan_presets(names, plan_seed: int = 1, parameters: dict | None = None) -> dict:
    """{preset name: PlanGrasp.Result} for the presets' nominal poses (as Grasper.plan asks)."""
    parameters = parameters or node_parameters()
    hand = load_hand()
    settings = GraspSettings(plan_seed=plan_seed)
    plans = {}
    for name in names:
        goal = plan_conversions.goal_from_preset(object_preset(name), seed=settings.plan_seed)
        result = plan_in_process(hand, goal, parameters['planner'])
        if not result.trajectory.points:
            raise BatchError(f'planning for {name} failed (error {result.error_code}): '
                             f'{result.error_msg}')
        plans[name] = result
    return plans


def as_plan(name: str, result: PlanGrasp.Result) -> Plan:
    """A grasping.Plan of a preset's planner result (as Grasper.plan returns it)."""
    return Plan(object_preset(name), result, 0.0, False)


_WORLD: World | None = None


def init_worker(parameters: dict, plans: dict) -> None:
    """Build this process's World (the pool's initializer)."""
    global _WORLD
    _WORLD = World(parameters, plans)


def run_trial(spec: TrialSpec, parameters: dict | None = None, plans: dict | None = None
              ) -> TrialResult:
    """Run one trial in this process's World (built on first use from the arguments)."""
    global _WORLD
    if _WORLD is None or (parameters is not None and (
            parameters != _WORLD.parameters or plans.keys() != _WORLD.plans.keys())):
        if parameters is None or plans is None:
            raise BatchError('run_trial needs parameters and plans in a fresh process')
        _WORLD = World(parameters, plans)
    return _WORLD.run(spec)


def is_planned(strategy: int) -> bool:
    """Whether strategy is the PLANNED one."""
    return Strategy(strategy) is Strategy.PLANNED

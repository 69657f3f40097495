"""The grasp procedure every demo shares, on top of NodeClient.

A grasp: put the palm (palm facing down) where the object's *estimated* pose
sits at the preset's nominal pose in the palm frame, first above it, then
descend; plan (PlanGrasp, cached per preset); execute (ExecuteGrasp); measure
where the fingertips touch; lift; hold while sampling the object relative to the
palm; judge by the paper's three criteria; open; retreat.
"""

import contextlib
from dataclasses import dataclass
import time
from typing import TYPE_CHECKING

from geometry_msgs.msg import Pose as PoseMsg
from geometry_msgs.msg import Vector3
from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_interfaces.msg import SceneObject
from icub_grasp_planner.conversions import goal_from_preset
from icub_grasp_planner.objects import ObjectPreset
from icub_hand_description import load_hand
from icub_hand_sim.arm_motion import travel_time
import numpy as np

from icub_grasp_demos.contacts import fingertip_contacts
from icub_grasp_demos.poses import Pose
from icub_grasp_demos.protocol import (CRITERIA, HoldRecord, judge_grasp, Judgement,
                                       max_relative_displacement)

if TYPE_CHECKING:   # the batch engine drives a Grasper without rclpy (batch.SimClient)
    from icub_grasp_demos.node_client import NodeClient


# s of sim time that hand_sim runs free of lockstep beyond a hold's or move's expected end
FREE_RUN_MARGIN = 0.2


@dataclass(frozen=True)
class GraspSettings:
    """How the demos move and judge (units in the field names' comments)."""

    approach_height: float = 0.04     # m above the grasp pose for the pre-grasp pose
    lift_height: float = 0.05         # m
    hold_time: float = 10.0           # s of sim time (paper: 10 s)
    settle_time: float = 0.1          # s of sim time after each arm move has arrived
    arrival_tolerance: float = 0.003  # m from the target (beyond the arm's error): arrived
    arrival_turn_tolerance: float = 0.02   # rad from the target orientation: arrived
    required_rise_fraction: float = 0.5   # of lift_height the object must rise
    plan_timeout: float = 900.0       # wall s
    execute_timeout: float = 120.0    # wall s
    plan_seed: int = 1
    hardness: float = 0.0             # rad/s: k_h of eq. (22) for ExecuteGrasp; 0 = node's
    initial_palm_position: tuple = (0.0, 0.0, 0.15)   # m: hand_sim's initial_base_position


@dataclass(frozen=True)
class Plan:
    """A planner result for a preset, how long it took (wall s) and whether it was cached."""

    preset: ObjectPreset
    result: PlanGrasp.Result
    wall_time: float
    from_cache: bool

    def sample_contacts(self, offset) -> np.ndarray:
        """Predicted contacts (3, 3) m, object frame, of the PIOPE sample nearest offset (3,)."""
        offsets = np.array([[p.x, p.y, p.z] for p in self.result.sample_offsets])
        fingers = len(self.result.finger_names) or 3
        if not len(offsets):
            return np.array([[p.x, p.y, p.z] for p in self.result.predicted_contacts])
        nearest = int(np.argmin(np.linalg.norm(offsets - np.asarray(offset), axis=1)))
        contacts = self.result.sample_contacts[nearest * fingers:(nearest + 1) * fingers]
        return np.array([[p.x, p.y, p.z] for p in contacts])


@dataclass(frozen=True)
class GraspOutcome:
    """One grasp from approach to judgement."""

    judgement: Judgement
    message: str                        # the controller's result message
    record: HoldRecord | None
    contacts: dict                      # finger -> (3,) m, object frame (NaN: no contact)
    palm_grasp: Pose                    # commanded palm pose of the grasp
    execute_time: float                 # wall s of ExecuteGrasp

    @property
    def failed_text(self) -> str:
        """The failed criteria, ';'-joined ('' on success)."""
        return ';'.join(self.judgement.failed)


def scene_object(object_id: str, preset: ObjectPreset, pose: Pose,
                 friction: float = 0.0) -> SceneObject:
    """The SceneObject of a preset's shape at a world pose."""
    msg = SceneObject(id=object_id)
    if preset.shape == 'box':
        msg.shape = SceneObject.BOX
        msg.size = Vector3(x=preset.width, y=preset.width, z=preset.height)
    else:
        msg.shape = SceneObject.OCTAGONAL_PRISM
        msg.size = Vector3(x=preset.width, y=0.0, z=preset.height)
    msg.pose = pose_msg(pose)
    msg.friction = float(friction)
    return msg


def pose_msg(pose: Pose) -> PoseMsg:
    """A geometry_msgs/Pose of a Pose."""
    msg = PoseMsg()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in pose.position)
    (msg.orientation.x, msg.orientation.y, msg.orientation.z,
     msg.orientation.w) = (float(v) for v in pose.quaternion)
    return msg


def nominal_object_in_palm(preset: ObjectPreset) -> Pose:
    """The preset's object pose in the palm frame (the pose the plan is made for)."""
    return Pose.of(preset.position, preset.orientation)


def grasp_palm_pose(preset: ObjectPreset, estimated: Pose) -> Pose:
    """Palm pose (world) that puts the estimated object pose at the preset's nominal one."""
    return Pose.of(*preset.palm_pose(estimated.position, estimated.quaternion))


def offset_in_world(preset: ObjectPreset, estimated: Pose, offset_palm) -> np.ndarray:
    """An offset (3,) m along the grasping palm's axes (the PIOPE's), in world axes."""
    return grasp_palm_pose(preset, estimated).rotation.apply(np.asarray(offset_palm, float))


def estimate_for_offset(preset: ObjectPreset, true_pose: Pose, offset_palm) -> Pose:
    """The estimated pose that puts the true object at offset (3,) m (palm axes) from it.

    The object stays on the table and the palm moves instead: the pitched palm's axes
    are not horizontal, but only the object's pose relative to the palm matters.
    """
    return true_pose.translated(-offset_in_world(preset, true_pose, offset_palm))


def object_size(preset: ObjectPreset) -> float:
    """The size the displacement criterion is a fraction of: the larger of width and height."""
    return max(preset.width, preset.height)


class Grasper:
    """Runs the grasp procedure through a NodeClient."""

    def __init__(self, client: 'NodeClient', settings: GraspSettings):
        self.client = client
        self.settings = settings
        self.hand = load_hand()
        sim = client.parameters('hand_sim', (
            'base_linear_speed', 'base_angular_speed', 'base_linear_acceleration',
            'base_angular_acceleration', 'position_error_m', 'initial_base_position',
            'initial_base_orientation', 'lockstep', 'paused', 'free_run_until_s'))
        self.arm_speed = float(sim['base_linear_speed'])              # m/s
        self.arm_turn_speed = float(sim['base_angular_speed'])        # rad/s
        self.arm_acceleration = float(sim['base_linear_acceleration'])      # m/s^2
        self.arm_turn_acceleration = float(sim['base_angular_acceleration'])  # rad/s^2
        self.arm_error = float(max(sim['position_error_m']))          # m, largest e_p
        self.initial_palm = Pose.of(sim['initial_base_position'],
                                    sim['initial_base_orientation'])
        # The jobs' hand_sim waits for every command (lockstep) while the controller acts;
        # while it holds, hand_sim runs free up to a sim time set here (_run_free).
        self._lockstep = bool(sim['lockstep'])
        self._free_until = 0.0          # sim s: the end of the free run last set
        self._free_while_holding = False    # palm moves run free (lift_and_hold to open)
        # A client stopped while it planned or held leaves hand_sim paused or running
        # free: this one starts it running, in its lockstep.
        if sim['paused'] or sim['free_run_until_s'] > client.now():
            client.set_parameters('hand_sim', {'paused': False, 'free_run_until_s': 0.0})
        self._plans: dict[str, Plan] = {}
        self._grasping = False          # the controller holds (or stopped) a grasp: open first
        self._opening = None            # the open signal's pending answer (NodeClient.start_open)

    def plan(self, preset: ObjectPreset, log=print) -> Plan:
        """The plan for preset at its nominal pose; planned once, then from this cache."""
        if preset.name in self._plans:
            cached = self._plans[preset.name]
            return Plan(cached.preset, cached.result, 0.0, True)
        goal = goal_from_preset(preset, seed=self.settings.plan_seed)
        start = time.monotonic()
        with self._simulator_paused():
            result = self.client.plan(goal, self.settings.plan_timeout)
        wall = time.monotonic() - start
        # An infeasible or timed-out plan is the planner's best candidate: run it and let
        # the grasp be judged.
        usable = result.error_code in (PlanGrasp.Result.SUCCESS, PlanGrasp.Result.INFEASIBLE,
                                       PlanGrasp.Result.TIMEOUT)
        if not usable or not result.trajectory.points:
            raise RuntimeError(f'planning for {preset.name} failed '
                               f'(error {result.error_code}): {result.error_msg}')
        if result.error_code != PlanGrasp.Result.SUCCESS:
            log(f'warning: {preset.name}: {result.error_msg}')
        log(f'planned {preset.name} in {wall:.1f} s: PIOPE coverage '
            f'{result.piope_coverage:.2f}, mean grasp-point error '
            f'{result.mean_grasp_point_error * 1e3:.1f} mm, {result.evaluations} evaluations'
            + (' (planner cache)' if result.from_cache else ''))
        plan = Plan(preset, result, wall, bool(result.from_cache))
        self._plans[preset.name] = plan
        return plan

    @contextlib.contextmanager
    def _simulator_paused(self):
        """hand_sim holds still (its paused parameter), with the hand open, meanwhile.

        Idle, the lock-stepped loop would otherwise run as fast as it can, on the cores
        the planner needs; nothing acts on the scene meanwhile. The hand opens first: in
        its sensing phases the controller takes a stopped clock for a fault.
        """
        self.finish()
        self.client.set_parameters('hand_sim', {'paused': True})
        try:
            yield
        finally:
            self.client.set_parameters('hand_sim', {'paused': False})

    def palm(self) -> Pose:
        """The palm pose last commanded; the initial one after a new scene."""
        if self.client.palm_command is None:
            return self.initial_palm
        return self.client.palm_command

    def arm_travel_time(self, pose: Pose) -> float:
        """Sim s the arm takes from the palm pose last commanded to pose."""
        distance, turn = self.palm().offset_to(pose)
        # The arm's error may lengthen the path by up to twice its largest 3D size.
        distance += 2.0 * np.sqrt(3.0) * self.arm_error
        return max(travel_time(distance, self.arm_speed, self.arm_acceleration),
                   travel_time(turn, self.arm_turn_speed, self.arm_turn_acceleration))

    def move_palm(self, pose: Pose) -> float:
        """Command the arm; wait for its travel time, its arrival, and its settle time.

        The arrival is seen in the ground truth (as iCub's checkMotionDone reports it).
        Returns the sim time s the palm counts as settled from. While the hand holds
        after lift_and_hold(free_while_holding=True), the simulator runs free for the
        move's travel and settle time.
        """
        duration = self.arm_travel_time(pose)
        if self._free_while_holding:
            self._run_free(duration + self.settings.settle_time)
        self.client.command_palm(pose)
        self.client.sleep(duration)
        return self.client.wait_palm_settled(
            pose, np.sqrt(3.0) * self.arm_error + self.settings.arrival_tolerance,
            self.settings.arrival_turn_tolerance, self.settings.settle_time)

    def approach(self, palm_grasp: Pose) -> None:
        """Pre-grasp above the grasp pose, then, once the hand is open, descend to it."""
        self.move_palm(palm_grasp.translated([0.0, 0.0, self.settings.approach_height]))
        self._wait_open()
        self.move_palm(palm_grasp)

    def execute(self, plan: Plan | None, strategy: int) -> ExecuteGrasp.Result:
        """Close the hand: the planned trajectory (PLANNED) or the baseline (BASELINE)."""
        goal = ExecuteGrasp.Goal(strategy=strategy, hardness=self.settings.hardness)
        self._grasping = True
        if plan is not None and strategy == ExecuteGrasp.Goal.PLANNED:
            goal.trajectory = plan.result.trajectory
        return self.client.execute(goal, self.settings.execute_timeout)

    def measure_contacts(self, preset: ObjectPreset, object_id: str) -> dict:
        """Where each fingertip touches the object now (object frame; NaN: no contact)."""
        palm, objects = self.client.scene_poses()
        return fingertip_contacts(self.hand, self.client.joint_positions(), palm,
                                  objects[object_id], preset.vertices)

    def lift_and_hold(self, object_id: str, rest_height: float, hold_time: float,
                      on_phase=None, free_while_holding: bool = False) -> HoldRecord:
        """Lift the palm, hold for hold_time s, sampling the object against the palm.

        The simulator runs free meanwhile (see _run_free) for the lift and the hold,
        and with free_while_holding also for every palm move after them until release().
        """
        lifted = self.client.palm_command.translated([0.0, 0.0, self.settings.lift_height])
        self._run_free(self.arm_travel_time(lifted) + self.settings.settle_time + hold_time)
        settled = self.move_palm(lifted)
        self._free_while_holding = free_while_holding
        if on_phase:
            on_phase('lifted')
        # The hold is timed from the settled palm, however late this client gets to it.
        start, recorded = self.client.record_poses(hold_time, start=settled)
        in_contact = self.client.fingers_in_contact()       # at the hold's end
        samples = [s for s in recorded if object_id in s[2] and s[1] is not None]
        if not samples:
            return HoldRecord(0.0, float('nan'), float('nan'), in_contact)
        rises = [s[2][object_id].position[2] - rest_height for s in samples]
        displacement = max_relative_displacement([s[1] for s in samples],
                                                 [s[2][object_id] for s in samples])
        # The hold lasted from the start of the recording to its last sample: a sample
        # the transport lost does not shorten it (an object cannot leave the hand and
        # come back), while every sample that arrived must show it lifted and in place.
        duration = samples[-1][0] - start
        return HoldRecord(duration, float(min(rises)), displacement, in_contact)

    def grasp(self, preset: ObjectPreset, object_id: str, estimated: Pose, plan: Plan | None,
              strategy: int = ExecuteGrasp.Goal.PLANNED, hold_time: float | None = None,
              measure: bool = True, on_phase=None,
              free_while_holding: bool = False) -> GraspOutcome:
        """Approach the estimated pose, grasp, lift and hold; the hand keeps holding.

        on_phase(name), if given, is called at 'approached', 'grasped' and 'lifted';
        free_while_holding: see lift_and_hold.
        """
        hold_time = self.settings.hold_time if hold_time is None else hold_time
        palm_grasp = grasp_palm_pose(preset, estimated)
        rest_height = self.client.object_poses()[object_id].position[2]
        self.approach(palm_grasp)
        if on_phase:
            on_phase('approached')
        start = time.monotonic()
        result = self.execute(plan, strategy)
        execute_time = time.monotonic() - start
        # Measured also after a failed grasp: where the fingers stopped tells why.
        contacts = self.measure_contacts(preset, object_id) if measure else {}
        if not result.success:
            return GraspOutcome(Judgement(False, CRITERIA), result.message, None, contacts,
                                palm_grasp, execute_time)
        if on_phase:
            on_phase('grasped')
        record = self.lift_and_hold(object_id, rest_height, hold_time, on_phase,
                                    free_while_holding)
        judgement = judge_grasp(
            record, object_size(preset), required_hold=hold_time * 0.98,
            required_rise=self.settings.required_rise_fraction * self.settings.lift_height,
            fingers=self.hand.finger_names)
        return GraspOutcome(judgement, result.message, record, contacts, palm_grasp,
                            execute_time)

    def new_scene(self, objects, seed: int = 0) -> None:
        """Replace the scene's objects; the hand opens from the last grasp meanwhile.

        The open signal goes first and approach waits for its end only before it
        descends: the controller's return to the open posture runs while the simulator
        changes the scene and while the arm moves to the next pre-grasp pose. (The
        object released goes with the old scene; the simulator restarts the hand at its
        initial posture, from which the thumb's opposition motor turns back to the angle
        that the open posture keeps: about 0.9 s of sim time after a cube grasp.)
        """
        self._start_open()
        self.client.set_scene(objects, seed)

    def finish(self) -> None:
        """Open the hand if the controller still holds (or stopped) a grasp; wait until open."""
        self._start_open()
        self._wait_open()

    def _start_open(self) -> None:
        """Send the open signal if the controller still holds (or stopped) a grasp."""
        if self._grasping:
            self._end_free_run()
            self._opening = self.client.start_open()
            self._grasping = False

    def _run_free(self, duration: float) -> None:
        """Let a lock-stepped hand_sim run free for duration s of sim time (and the margin).

        Only while the controller holds: in HOLD (and STOPPED) it keeps the set-points as
        they settled, so waiting for each of its commands changes no physics. hand_sim
        then runs at its own pace, with /clock every free_run_clock_period_s (nothing acts
        at the control rate meanwhile, and every /clock wakes the controller and
        evaluator), and goes back to lockstep by itself at the end, so that a client that
        reacts late to the end of a hold, on cores the free simulator keeps busy, does
        not let it run on. A free run has an end for the same reason: one lasting from
        the lift to the open signal can let the simulator run more than 10 s of sim time
        ahead of a starved client in a Hanoi game, which then loses the hold's samples.
        The open, the touch and the grasp act on every period's contacts.
        """
        if not self._lockstep:
            return
        until = self.client.now() + duration + FREE_RUN_MARGIN
        self.client.set_parameters('hand_sim', {'free_run_until_s': until})
        self._free_until = until

    def _end_free_run(self) -> None:
        """Lockstep again now, unless the free run is over already (before an open signal).

        No palm move runs free after it either, until the next lift_and_hold asks so.
        """
        if self._free_until > self.client.now():
            self.client.set_parameters('hand_sim', {'free_run_until_s': 0.0})
        self._free_until = 0.0
        self._free_while_holding = False

    def _wait_open(self) -> None:
        if self._opening is not None:
            opening, self._opening = self._opening, None
            self.client.wait_open(opening)

    def release(self, retreat_height: float | None = None) -> None:
        """Open the hand (the controller's open signal), then move the palm up."""
        self._end_free_run()
        self.client.open_hand()
        self._grasping = False
        if self.client.palm_command is not None:
            up = self.settings.approach_height if retreat_height is None else retreat_height
            self.move_palm(self.client.palm_command.translated([0.0, 0.0, up]))


"""The one module of the demos that touches rclpy: a client of the running nodes.

``NodeClient`` talks to hand_sim (scene, stand-in arm, ground truth, snapshots),
planner (/plan_grasp), grasp_controller (/execute_grasp, /grasp_controller/open)
and contact_evaluator (/hand/contacts) through their public interfaces only. Its
time is the simulator's: the newest /clock, taken when asked. Every wait is
bounded in wall time and raises NodeError with the reason when it runs out.
"""

import argparse
from collections import deque
import itertools
import sys
import threading
import time

from geometry_msgs.msg import PoseStamped
from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_interfaces.msg import ContactState, ObjectPoses
from icub_grasp_interfaces.srv import SaveSnapshot, SetScene
from icub_node_runner.executor import CachedWaitSetExecutor
from icub_node_runner.launcher import process_alive
from icub_node_runner.readers import reader_node, TopicReader
import numpy as np
import rclpy
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.action import ActionClient
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.task import Future
from rclpy.time import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from icub_grasp_demos.poses import Pose

_POLL_S = 0.005                 # wall s between checks of a wait
_LONGEST_POLL_S = 0.1           # wall s: longest time between two checks of a wait
_FASTEST_REAL_TIME_FACTOR = 50.0  # sim s per wall s the simulator can run at (alone: 28-39)
_STAMP_TOLERANCE_S = 1e-6       # sim s: stamps are whole nanoseconds of float times
POSE_HISTORY_DEPTH = 1500       # samples (30 s at 50 Hz) of /sim/object_poses held untaken
# Samples taken, kept for a recording that starts late: a client that took more than
# this many since a hold's start can no longer record it (record_poses says so).
_RECENT_POSES = POSE_HISTORY_DEPTH
_RECORDING_START_GAP_S = 0.1    # sim s: a recording's first sample later than this is lost
SCENE_CHANGE_S = 0.06           # sim s to wait after a scene change (3 control periods)
NODE_NAMES = ('hand_sim', 'contact_evaluator', 'grasp_controller', 'planner')


class NodeError(RuntimeError):
    """A node did not answer in time or refused a request; the message says which."""


def call_on_executor(executor, call, *args) -> Future:
    """The future that call(*args) returns, with the call made by executor's own thread.

    For ActionClient.send_goal_async, ClientGoalHandle.get_result_async and
    cancel_goal_async from another thread: rclpy 7.1 files such a request only after
    sending it, so an answer that the spinning thread takes in between is dropped
    ("Ignoring unexpected goal response") and its future never completes. Made between
    two of the executor's callbacks, the call cannot be overtaken by its answer.
    """
    forwarded = Future()

    def forward(done: Future) -> None:
        if done.exception() is not None:
            forwarded.set_exception(done.exception())
        else:
            forwarded.set_result(done.result())

    def send() -> None:
        try:
            call(*args).add_done_callback(forward)
        except Exception as error:  # handed to the waiting thread
            forwarded.set_exception(error)

    executor.create_task(send)
    return forwarded


def _seconds(stamp) -> float:
    """Sim time s of a builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def _pose_from_msg(msg) -> Pose:
    p, q = msg.position, msg.orientation
    return Pose.of([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])


def _poses_from_msg(msg: ObjectPoses) -> dict[str, Pose]:
    """{id: pose} of an ObjectPoses message, leaving out invalid poses."""
    poses = {}
    for object_id, pose in zip(msg.object_ids, msg.poses):
        try:
            poses[object_id] = _pose_from_msg(pose)
        except ValueError:
            continue
    return poses


class NodeClient:
    """Services and actions of the node graph from a background spin; its streams on demand."""

    def __init__(self, name: str):
        # The spun node serves only services and actions; on wall time, it takes no /clock.
        self.node = Node(name)
        self._lock = threading.Lock()
        self._clock = 0.0
        self._latest_poses: ObjectPoses | None = None
        self._latest_converted: dict[str, Pose] | None = None   # of _latest_poses, once
        self._object_stamp = -1.0
        self._recording: list | None = None
        self._recent = deque(maxlen=_RECENT_POSES)     # (stamp s, msg) of the last taken
        self._recording_window = (0.0, 0.0)   # sim s: first and last stamp recorded
        self.palm_command: Pose | None = None
        self._palm_command_time = -float('inf')     # sim s the last palm command was sent
        self.waiting_for = 'the node graph'
        # Every stream is read on demand (icub_node_runner.readers): Python takes samples
        # only when a call or a wait asks. Taken by an executor, /clock and
        # /sim/object_poses woke this client twice per 20 ms control period, on two cores
        # shared with the loop it watches; a subscription made per read of /joint_states
        # or /hand/contacts waited 0.3-0.5 s of sim time for its discovery.
        self._reader_node = reader_node(name)
        self._readers = {topic: TopicReader(self._reader_node, msg_type, topic, depth)
                         for msg_type, topic, depth in (
                             (Clock, '/clock', 1),
                             (ObjectPoses, '/sim/object_poses', POSE_HISTORY_DEPTH),
                             (ContactState, '/hand/contacts', 1),
                             (JointState, '/joint_states', 1))}
        node = self.node
        self._base_publisher = node.create_publisher(PoseStamped, '/hand/base_pose_command', 10)
        self._set_scene = node.create_client(SetScene, '/sim/set_scene')
        self._snapshot = node.create_client(SaveSnapshot, '/sim/save_snapshot')
        self._open = node.create_client(Trigger, '/grasp_controller/open')
        self._plan = ActionClient(node, PlanGrasp, '/plan_grasp')
        self._execute = ActionClient(node, ExecuteGrasp, '/execute_grasp')
        self._parameter_setters = {}    # node name -> its set_parameters client, made once
        self._executor = CachedWaitSetExecutor()
        self._executor.add_node(node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except ExternalShutdownException:
            pass                # SIGINT/SIGTERM: every wait raises it in the main thread

    def close(self) -> None:
        """Stop spinning and destroy the node."""
        self._executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=2.0)
        self._reader_node.destroy_node()
        self.node.destroy_node()

    # Streams ---------------------------------------------------------------------------

    def _take_poses(self) -> None:
        """Take every /sim/object_poses sample held: the newest, and a recording's."""
        with self._lock:
            while (msg := self._readers['/sim/object_poses'].take()) is not None:
                stamp = _seconds(msg.header.stamp)
                self._recent.append((stamp, msg))
                converted = None
                if self._recording is not None and \
                        self._recording_window[0] <= stamp <= self._recording_window[1]:
                    sample = self._recorded(stamp, msg)
                    self._recording.append(sample)
                    converted = sample[2]
                self._latest_poses, self._latest_converted = msg, converted
                self._object_stamp = stamp

    @staticmethod
    def _recorded(stamp: float, msg: ObjectPoses) -> tuple:
        """A recording's sample of a message: (stamp s, palm pose, {id: pose})."""
        converted = _poses_from_msg(msg)
        return stamp, converted.get(ObjectPoses.PALM_ID), converted

    def _object_poses(self) -> dict[str, Pose]:
        """{id: pose} of the newest /sim/object_poses sample taken (palm included).

        Converted once per sample, when first asked for (or when recorded).
        """
        with self._lock:
            if self._latest_converted is None and self._latest_poses is not None:
                self._latest_converted = _poses_from_msg(self._latest_poses)
            return dict(self._latest_converted or {})

    def now(self) -> float:
        """Sim time s of the newest /clock (0 until the first)."""
        with self._lock:
            msg = self._readers['/clock'].take()
            if msg is not None:
                self._clock = _seconds(msg.clock)
            return self._clock

    def _wait(self, condition, wall_timeout: float, what: str,
              sim_end: float | None = None, woken_by: Future | None = None) -> None:
        """Poll condition() until it holds, taking the pose samples before each check.

        A wait that ends at sim time sim_end s polls less often while the end is far:
        at the fastest pace the graph runs, never past it. A wait for a future
        (woken_by) is woken by its completion and checks only every _LONGEST_POLL_S
        meanwhile.
        """
        woken = None
        if woken_by is not None:
            woken = threading.Event()
            woken_by.add_done_callback(lambda _: woken.set())
        deadline = time.monotonic() + wall_timeout
        while True:
            self._take_poses()
            if condition():
                return
            if not self.node.context.ok():
                raise ExternalShutdownException()
            if time.monotonic() > deadline:
                raise NodeError(f'timed out after {wall_timeout:.0f} s waiting for {what}')
            if woken is not None:
                woken.wait(min(_LONGEST_POLL_S, max(0.0, deadline - time.monotonic())))
                continue
            poll = _POLL_S
            if sim_end is not None:
                remaining = sim_end - max(self._clock, self._object_stamp)
                poll = min(max(poll, remaining / _FASTEST_REAL_TIME_FACTOR), _LONGEST_POLL_S)
            time.sleep(poll)

    def sleep(self, duration: float, wall_timeout: float = 60.0) -> None:
        """Wait duration s of sim time."""
        end = self.now() + duration
        self._wait(lambda: self.now() >= end, wall_timeout,
                   f'{duration:.2f} s of sim time (is /clock running?)', sim_end=end)

    def scene_poses(self, wall_timeout: float = 10.0) -> tuple[Pose, dict[str, Pose]]:
        """(palm, {id: object}) true world poses from one message newer than this call.

        The palm's pose includes the arm's error and sag.
        """
        since = self.now()
        self._wait(lambda: self._object_stamp >= since, wall_timeout, '/sim/object_poses')
        poses = self._object_poses()
        palm = poses.pop(ObjectPoses.PALM_ID, None)
        if palm is None:
            raise RuntimeError(f'/sim/object_poses carries no {ObjectPoses.PALM_ID!r} pose')
        return palm, poses

    def object_poses(self, wall_timeout: float = 10.0) -> dict[str, Pose]:
        """Ground-truth world poses of every object, as scene_poses."""
        return self.scene_poses(wall_timeout)[1]

    def _message_since(self, topic: str, since: float, wall_timeout: float):
        """The first message on topic (a reader's) stamped at sim time since s or later."""
        taken = []

        def newer() -> bool:
            msg = self._readers[topic].take()
            if msg is not None and _seconds(msg.header.stamp) >= since - _STAMP_TOLERANCE_S:
                taken.append(msg)
            return bool(taken)

        self._wait(newer, wall_timeout, f'a message on {topic}')
        return taken[0]

    def fingers_in_contact(self, wall_timeout: float = 10.0) -> tuple[str, ...]:
        """Fingers the contact evaluator reports in contact now (none if its data is stale)."""
        msg = self._message_since('/hand/contacts', self.now(), wall_timeout)
        if msg.stale:
            return ()
        return tuple(f.finger for f in msg.fingers if f.in_contact)

    def joint_positions(self, wall_timeout: float = 10.0) -> dict[str, float]:
        """The hand's joint angles rad by joint name, from a /joint_states stamped since now."""
        msg = self._message_since('/joint_states', self.now(), wall_timeout)
        return dict(zip(msg.name, msg.position))

    def wait_palm_settled(self, target: Pose, tolerance: float, turn_tolerance: float,
                          settle: float, wall_timeout: float = 30.0) -> float:
        """Wait until /sim/object_poses shows the palm at target, then settle s more.

        At target: within tolerance m and turn_tolerance rad. Timed by the samples'
        stamps, not by this client's clock: the clock of a client that fell behind
        the simulator is stale, and a wait measured from it ends early. Every sample
        since the last palm command counts, those a late client took at once too
        (the last _RECENT_POSES): the arrival is the first that shows the palm at
        target. Returns the sim time s the palm counts as settled from (its arrival
        plus settle).
        """
        arrival = []
        checked = self._palm_command_time       # the newest stamp looked at

        def arrived() -> bool:
            nonlocal checked
            with self._lock:        # the samples newer than checked, from the newest back
                new = list(itertools.takewhile(lambda sample: sample[0] > checked,
                                               reversed(self._recent)))
            for stamp, msg in reversed(new):
                checked = stamp
                palm = _poses_from_msg(msg).get(ObjectPoses.PALM_ID)
                if palm is None:
                    continue
                distance, turn = palm.offset_to(target)
                if distance <= tolerance and turn <= turn_tolerance:
                    arrival.append(stamp)
                    break
            return bool(arrival)

        self._wait(arrived, wall_timeout,
                   f'the palm to reach {np.round(target.position, 4).tolist()} m')
        end = arrival[0] + settle - _STAMP_TOLERANCE_S
        self._wait(lambda: self._object_stamp >= end, wall_timeout,
                   f'{settle:.2f} s of /sim/object_poses after the palm arrived', sim_end=end)
        return arrival[0] + settle

    def record_poses(self, duration: float, start: float | None = None,
                     wall_timeout: float = 60.0) -> tuple[float, list]:
        """(start, samples): every (stamp s, palm pose, object poses) from start for duration s.

        start: sim time s the recording begins, e.g. the palm's settle time, now if None.
        A client that comes late still records from there: the samples taken since
        are kept (the last _RECENT_POSES), the queued ones are taken next. Samples
        stamped before start (a lagging client would otherwise record the lift as
        part of the hold) or after its end are left out. Recording ends with the
        first sample stamped at the end, not with the clock reaching it: /clock runs
        ahead of the poses of the same instant, so the last sample would otherwise be
        missed whenever DDS delivers it late. NodeError when the samples of the
        recording's first _RECORDING_START_GAP_S are gone: the client fell so far behind
        the simulator that they left its history (a hold judged on the rest would be
        judged on part of it, or on nothing).
        """
        start = self.now() if start is None else start
        end = start + duration
        window = (start - _STAMP_TOLERANCE_S, end + _STAMP_TOLERANCE_S)
        with self._lock:
            self._recording = [self._recorded(stamp, msg) for stamp, msg in self._recent
                               if window[0] <= stamp <= window[1]]
            self._recording_window = window
        try:
            self._wait(lambda: self._object_stamp >= end - _STAMP_TOLERANCE_S, wall_timeout,
                       f'{duration:.2f} s of /sim/object_poses', sim_end=end)
        finally:
            with self._lock:
                samples, self._recording = self._recording or [], None
        first = samples[0][0] if samples else self._object_stamp
        if first > start + _RECORDING_START_GAP_S:
            raise NodeError(f'the poses of {start:.2f}-{first:.2f} s of sim time are lost: '
                            'this client fell more than the '
                            f'{_RECENT_POSES} samples it keeps behind the simulator')
        return start, samples

    # Readiness -------------------------------------------------------------------------

    def wait_ready(self, wall_timeout: float) -> None:
        """Wait until every service, action server and stream of the graph is up.

        waiting_for names what is missing while it waits ('' once ready).
        """
        try:
            self._wait_ready(wall_timeout)
        except NodeError as error:
            self.waiting_for = str(error)
            raise
        self.waiting_for = ''

    def _wait_ready(self, wall_timeout: float) -> None:
        deadline = time.monotonic() + wall_timeout
        for client, name in ((self._set_scene, '/sim/set_scene'),
                             (self._snapshot, '/sim/save_snapshot'),
                             (self._open, '/grasp_controller/open')):
            self.waiting_for = f'service {name}'
            if not client.wait_for_service(timeout_sec=max(0.1, deadline - time.monotonic())):
                raise NodeError(f'service {name} is not available')
        for client, name in ((self._plan, '/plan_grasp'), (self._execute, '/execute_grasp')):
            self.waiting_for = f'action server {name}'
            if not client.wait_for_server(timeout_sec=max(0.1, deadline - time.monotonic())):
                raise NodeError(f'action server {name} is not available')
        self.waiting_for = '/clock and /sim/object_poses'
        remaining = max(0.1, deadline - time.monotonic())
        self._wait(lambda: self.now() > 0.0 and self._object_stamp >= 0.0, remaining,
                   '/clock and /sim/object_poses')
        for topic in ('/hand/contacts', '/joint_states'):
            self.waiting_for = topic
            self._message_since(topic, 0.0, max(0.1, deadline - time.monotonic()))

    def missing_nodes(self) -> list[str]:
        """Nodes of the graph that have not appeared yet."""
        present = set(self.node.get_node_names())
        return [name for name in NODE_NAMES if name not in present]

    # Services --------------------------------------------------------------------------

    def _request(self, client, request, wall_timeout: float, name: str) -> Future:
        if not client.wait_for_service(timeout_sec=wall_timeout):
            raise NodeError(f'service {name} is not available')
        return client.call_async(request)

    def _answer(self, future: Future, wall_timeout: float, name: str):
        self._wait(future.done, wall_timeout, f'the answer of {name}', woken_by=future)
        response = future.result()
        if hasattr(response, 'success') and not response.success:
            raise NodeError(f'{name} failed: {response.message}')
        return response

    def _call(self, client, request, wall_timeout: float, name: str):
        return self._answer(self._request(client, request, wall_timeout, name), wall_timeout,
                            name)

    def set_scene(self, objects, seed: int = 0, wall_timeout: float = 30.0) -> None:
        """Replace the scene's objects (SceneObject messages); the hand restarts open.

        seed: of the scene's noise; 0 = the simulator's own.
        """
        self._call(self._set_scene, SetScene.Request(objects=list(objects), seed=seed),
                   wall_timeout, '/sim/set_scene')
        self.palm_command = None
        # Messages from before the change may still be on their way, stamped later than
        # this client's clock: once the clock has passed the change, every message
        # stamped from then on shows the new scene.
        self.sleep(SCENE_CHANGE_S)

    def open_hand(self, wall_timeout: float = 30.0) -> str:
        """The controller's open signal; returns its message once the hand is open."""
        return self.wait_open(self.start_open(wall_timeout), wall_timeout)

    def start_open(self, wall_timeout: float = 30.0) -> Future:
        """Send the controller's open signal; wait_open(returned) waits for the hand open."""
        return self._request(self._open, Trigger.Request(), wall_timeout,
                             '/grasp_controller/open')

    def wait_open(self, opening: Future, wall_timeout: float = 30.0) -> str:
        """The message of an open signal that start_open sent, once the hand is open."""
        return self._answer(opening, wall_timeout, '/grasp_controller/open').message

    def parameters(self, node_name: str, names, wall_timeout: float = 10.0) -> dict:
        """Current values of parameters of another node, by name."""
        client = self.node.create_client(GetParameters, f'/{node_name}/get_parameters')
        try:
            response = self._call(client, GetParameters.Request(names=list(names)),
                                  wall_timeout, f'/{node_name}/get_parameters')
        finally:
            self.node.destroy_client(client)
        return {name: parameter_value_to_python(value)
                for name, value in zip(names, response.values)}

    def set_parameters(self, node_name: str, values: dict, wall_timeout: float = 10.0) -> None:
        """Set parameters of another node by name; NodeError if it refuses one."""
        client = self._parameter_setters.get(node_name)
        if client is None:
            client = self._parameter_setters[node_name] = self.node.create_client(
                SetParameters, f'/{node_name}/set_parameters')
        request = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        response = self._call(client, request, wall_timeout, f'/{node_name}/set_parameters')
        for name, result in zip(values, response.results):
            if not result.successful:
                raise NodeError(f'{node_name} refused {name} = {values[name]!r}: {result.reason}')

    def save_snapshot(self, path: str, width: int = 640, height: int = 480,
                      camera: str = '', wall_timeout: float = 30.0) -> None:
        """Render the scene to a PNG."""
        self._call(self._snapshot, SaveSnapshot.Request(path=str(path), camera=camera,
                                                        width=width, height=height),
                   wall_timeout, '/sim/save_snapshot')

    # Stand-in arm ----------------------------------------------------------------------

    def command_palm(self, pose: Pose) -> None:
        """Send the stand-in arm a palm (hand_base) pose in the world frame."""
        msg = PoseStamped()
        msg.header.frame_id = 'world'
        msg.header.stamp = Time(nanoseconds=round(self.now() * 1e9)).to_msg()
        (msg.pose.position.x, msg.pose.position.y, msg.pose.position.z) = (
            float(v) for v in pose.position)
        (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
         msg.pose.orientation.w) = (float(v) for v in pose.quaternion)
        self._base_publisher.publish(msg)
        self.palm_command = pose
        self._palm_command_time = _seconds(msg.header.stamp)

    def wait_for_subscribers(self, wall_timeout: float = 10.0) -> None:
        """Wait until the simulator listens to the arm's pose commands."""
        self._wait(lambda: self._base_publisher.get_subscription_count() > 0, wall_timeout,
                   'a subscriber of /hand/base_pose_command')

    # Actions ---------------------------------------------------------------------------

    def _run_goal(self, client, goal, wall_timeout: float, name: str):
        if not client.wait_for_server(timeout_sec=min(wall_timeout, 10.0)):
            raise NodeError(f'action server {name} is not available')
        sent = call_on_executor(self._executor, client.send_goal_async, goal)
        self._wait(sent.done, 10.0, f'{name} to accept the goal', woken_by=sent)
        handle = sent.result()
        if not handle.accepted:
            raise NodeError(f'{name} rejected the goal (see its log)')
        result = call_on_executor(self._executor, handle.get_result_async)
        try:
            self._wait(result.done, wall_timeout, f'the result of {name}', woken_by=result)
        except NodeError:
            call_on_executor(self._executor, handle.cancel_goal_async)
            raise
        return result.result().result

    def plan(self, goal: PlanGrasp.Goal, wall_timeout: float = 600.0) -> PlanGrasp.Result:
        """Run a PlanGrasp goal to its end."""
        return self._run_goal(self._plan, goal, wall_timeout, '/plan_grasp')

    def execute(self, goal: ExecuteGrasp.Goal, wall_timeout: float = 60.0) -> ExecuteGrasp.Result:
        """Run an ExecuteGrasp goal until it holds (success) or fails."""
        return self._run_goal(self._execute, goal, wall_timeout, '/execute_grasp')


def run(program, name: str, argv=None) -> int:
    """Run program(client) -> exit status with rclpy set up and torn down.

    A RuntimeError (NodeError: a node failing; or a plan that cannot be used) is
    printed as "[name] error: ..." and gives 1; SIGINT gives 130, also when it shut
    rclpy down under a call that then failed.
    """
    rclpy.init(args=argv)
    client = NodeClient(name)
    try:
        return int(program(client))
    except RuntimeError as error:
        if not client.node.context.ok():
            print(f'[{name}] interrupted', file=sys.stderr)
            return 130
        print(f'[{name}] error: {error}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        print(f'[{name}] interrupted', file=sys.stderr)
        return 130
    finally:
        client.close()
        rclpy.try_shutdown()


def wait_for_nodes_main(argv=None) -> int:
    """Console script: wait until the node graph is ready; 1 on time-out or a dead node."""
    parser = argparse.ArgumentParser(description=wait_for_nodes_main.__doc__)
    parser.add_argument('--timeout', type=float, default=60.0, help='wall s')
    parser.add_argument('--pids', type=int, nargs='*', default=[],
                        help='node process ids: fail at once if one of them dies')
    args = parser.parse_args(argv)

    def program(client: NodeClient) -> int:
        deadline = time.monotonic() + args.timeout

        def wait_ready():
            try:
                client.wait_ready(args.timeout)
            except NodeError:
                pass            # waiting_for says what is missing

        ready = threading.Thread(target=wait_ready, daemon=True)
        ready.start()
        while ready.is_alive():
            if not client.node.context.ok():
                return 130
            dead = [pid for pid in args.pids if not process_alive(pid)]
            if dead or time.monotonic() > deadline:
                print(f'node processes {dead} died' if dead else
                      f'not ready after {args.timeout:.0f} s', end='; ')
                print(f'nodes not in the graph: {client.missing_nodes() or "none"}; '
                      f'waiting for: {client.waiting_for}')
                return 1
            time.sleep(0.1)
        if client.waiting_for:
            print(f'not ready: {client.waiting_for}')
            return 1
        print('ready: ' + ', '.join(NODE_NAMES))
        return 0

    return run(program, 'demo_wait_for_nodes', sys.argv[:1])

"""hand_sim_node: the MuJoCo hand standing in for the iCub driver (thin shell over the core).

A simulation thread steps ``HandSimulator`` one 20 ms control period at a time,
publishing /clock during the period and the 50 Hz sensor streams after it. It takes
the position commands itself, at the start of each period (in lockstep it waits for
one there), from a reader that no executor spins; the executor thread serves the
palm commands and the services, which take the simulator's lock.
"""

import array
import os
import threading
import time
import traceback

from geometry_msgs.msg import PoseStamped
from icub_grasp_interfaces.msg import ObjectPoses, TactileArray
from icub_grasp_interfaces.srv import SaveSnapshot, SetScene
from icub_hand_description import load_hand
from icub_node_runner import fail_node, run_node
from icub_node_runner.parameters import declare, on_change
from icub_node_runner.readers import reader_node, TopicReader
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from icub_hand_sim import pacing
from icub_hand_sim.conversions import pose_from_msg, pose_to_msg, scene_object_from_msg, stamp
from icub_hand_sim.scene import STANDARD_SCENES
from icub_hand_sim.parameters import HandSimParameters
from icub_hand_sim.simulator import HandSimulator, SensorReadings, set_warning_handler

COMMAND_TOPIC = '/hand/position_commands'
LOG_THROTTLE_S = 2.0


class HandSimNode(Node):
    """Publishes the simulated hand's sensors and /clock; takes motor and base commands."""

    def __init__(self):
        """Declare parameters, build the simulator, start the simulation thread."""
        super().__init__('hand_sim')
        # The source of /clock does not listen to it: with use_sim_time the executor
        # would handle every /clock message of its own and cut the real-time factor
        # several-fold. Messages are stamped with the simulator's time directly.
        if self.get_parameter('use_sim_time').value:
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        params = declare(self, HandSimParameters)
        self._params = params
        on_change(self, HandSimParameters, lambda: self._params, self._apply_parameters)
        # MuJoCo's default handler would append its warnings to ./MUJOCO_LOG.TXT. The
        # handler holds the logger, not the node: MuJoCo keeps it to the interpreter's
        # end, and a node destroyed that late (after a failed start) crashed the exit.
        logger = self.get_logger()
        set_warning_handler(lambda message: logger.warning(
            f'MuJoCo: {message}', throttle_duration_sec=LOG_THROTTLE_S))
        self.hand = load_hand()
        self.sim = HandSimulator(self.hand, params.sim_config(),
                                 STANDARD_SCENES[params.initial_scene])
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._running = threading.Event()       # cleared while paused
        if not params.paused:
            self._running.set()

        self._clock_pub = self.create_publisher(Clock, '/clock', 10)
        self._joint_pub = self.create_publisher(JointState, '/joint_states',
                                                qos_profile_sensor_data)
        self._motor_pub = self.create_publisher(JointState, '/hand/motor_states',
                                                qos_profile_sensor_data)
        self._tactile_pub = self.create_publisher(TactileArray, '/hand/tactile',
                                                  qos_profile_sensor_data)
        self._objects_pub = self.create_publisher(ObjectPoses, '/sim/object_poses',
                                                  qos_profile_sensor_data)
        # Taken by the simulation thread: through the executor, each command cost a
        # wake-up of its thread and a hand-over to this one in every lock-stepped period.
        self._reader_node = reader_node(self.get_name())
        self._command_reader = TopicReader(self._reader_node, Float64MultiArray,
                                           COMMAND_TOPIC, depth=10, reliable=True)
        self._commanded = False     # a command taken since the last lock-stepped period
        self.create_subscription(PoseStamped, '/hand/base_pose_command',
                                 self._on_base_pose_command, 10)
        self.create_service(SetScene, '/sim/set_scene', self._on_set_scene)
        self.create_service(Trigger, '/sim/reset', self._on_reset)
        self.create_service(SaveSnapshot, '/sim/save_snapshot', self._on_save_snapshot)

        self._clock_msg = Clock()
        self._viewer = None
        self._viewer_wanted = params.viewer
        if self._viewer_wanted and not os.environ.get('DISPLAY'):
            self.get_logger().warning('viewer requested but DISPLAY is not set: headless')
            self._viewer_wanted = False
        self._thread = threading.Thread(target=self._run, name='hand_sim', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'hand_sim ready: scene {params.initial_scene!r}, timestep '
            f'{self.sim.model.opt.timestep} s, real_time_factor {params.real_time_factor}, '
            f'lockstep {params.lockstep}')

    # Parameters ------------------------------------------------------------------------

    def _apply_parameters(self, params: HandSimParameters) -> None:
        """Apply validated live values (the read-only ones cannot have changed)."""
        if params.paused != self._params.paused:
            self.get_logger().info('paused' if params.paused else 'resumed')
        self._params = params
        if params.paused:
            self._running.clear()
        else:
            self._running.set()
        with self._lock:
            self.sim.config = params.sim_config()

    # Commands and services -------------------------------------------------------------

    def _take_position_commands(self) -> None:
        """Apply the position commands held since the last period, oldest first."""
        while (msg := self._command_reader.take()) is not None:
            self._commanded = True
            try:
                with self._lock:
                    clipped = self.sim.set_motor_targets(msg.data)
            except ValueError as error:
                self.get_logger().warning(f'ignored {COMMAND_TOPIC}: {error}',
                                          throttle_duration_sec=LOG_THROTTLE_S)
                continue
            if clipped:
                self.get_logger().warning(
                    f'{COMMAND_TOPIC}: clipped to the motor ranges: {", ".join(clipped)}',
                    throttle_duration_sec=LOG_THROTTLE_S)

    def _on_base_pose_command(self, msg: PoseStamped) -> None:
        if msg.header.frame_id not in ('', 'world'):
            self.get_logger().warning(f'ignored /hand/base_pose_command: frame_id '
                                      f'{msg.header.frame_id!r} is not "world"')
            return
        position, quat = pose_from_msg(msg.pose)
        try:
            with self._lock:
                error = self.sim.set_base_target(position, quat)
        except ValueError as error:
            self.get_logger().warning(f'ignored /hand/base_pose_command: {error}')
            return
        self.get_logger().info(f'base target {position.round(4).tolist()} with position '
                               f'error {error.round(5).tolist()} m')

    def _on_set_scene(self, request: SetScene.Request, response: SetScene.Response):
        try:
            objects = [scene_object_from_msg(obj) for obj in request.objects]
            with self._lock:
                self.sim.set_objects(objects, request.seed)
                self._close_viewer()
        except Exception as error:  # a bad object may fail anywhere in MuJoCo's compiler
            response.success, response.message = False, str(error) or repr(error)
            self.get_logger().warning(f'/sim/set_scene refused: {error!r}')
            return response
        response.success = True
        response.message = f'scene with {len(objects)} objects: ' + ', '.join(
            obj.id for obj in objects) + f', noise seed {request.seed or self.sim.config.seed}'
        self.get_logger().info(response.message)
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response):
        with self._lock:
            self.sim.reset()
        response.success, response.message = True, 'scene reset to its initial state'
        return response

    def _on_save_snapshot(self, request: SaveSnapshot.Request, response: SaveSnapshot.Response):
        try:
            if not request.path:
                raise ValueError('path is empty')
            with self._lock:
                self.sim.render(request.path, request.width or 640, request.height or 480,
                                request.camera)
        except (ValueError, RuntimeError) as error:
            response.success, response.message = False, str(error)
            self.get_logger().warning(f'/sim/save_snapshot failed: {error}')
            return response
        response.success, response.message = True, f'wrote {request.path}'
        return response

    # Simulation thread -----------------------------------------------------------------

    def _publish_clock(self, sim_time: float) -> None:
        nanoseconds = round(sim_time * 1e9)
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(
            nanoseconds, 1_000_000_000)
        self._clock_pub.publish(self._clock_msg)

    def _running_free(self) -> bool:
        return pacing.running_free(self.sim.time, self._params)

    def _take_commands_for_period(self) -> None:
        """Apply the position commands held; in lockstep first wait (bounded) for one.

        In lockstep the period waits until a command has arrived since the last
        lock-stepped period. One taken while the simulator ran free or out of lockstep
        counts: the controller commands on /clock, which the simulator sends only after
        this wait. A free run set meanwhile (free_run_until_s) or a stop ends the wait
        within pacing.COMMAND_POLL_S.
        """
        if not pacing.lockstep_applies(self.sim.time, self._params) or \
                self.count_publishers(COMMAND_TOPIC) == 0:
            self._take_position_commands()
            return
        wait = pacing.CommandWait(time.monotonic(), self._params.lockstep_timeout_s)
        while not self._commanded and not self._stop.is_set() and not self._running_free():
            timeout = wait.next_wait(time.monotonic())
            if timeout is None:
                self.get_logger().warning(
                    f'lockstep: no command within {self._params.lockstep_timeout_s} s; '
                    'continuing with the last one', throttle_duration_sec=LOG_THROTTLE_S)
                break
            if self._command_reader.wait(timeout):
                break
        self._take_position_commands()
        self._commanded = False

    def _run(self) -> None:
        """The simulation thread; without it the node is of no use, so its death ends it."""
        try:
            self._run_periods()
        except Exception as error:
            if not self._stop.is_set() and rclpy.ok():
                self.get_logger().fatal(f'simulation thread failed: {error!r}\n'
                                        + traceback.format_exc().rstrip())
                fail_node(self, f'simulation thread failed: {error!r}')

    def _run_periods(self) -> None:
        pacer = pacing.Pacer(time.monotonic())
        while not self._stop.is_set():
            if not self._running.is_set():
                self._running.wait(pacing.PAUSE_POLL_S)     # paused; checks _stop meanwhile
                pacer.restart(time.monotonic())
                continue
            self._take_commands_for_period()
            clock_every = pacing.clock_every(self.sim.time, self._params,
                                             self.sim.model.opt.timestep)
            try:
                with self._lock:
                    diverged = self.sim.diverged
                    readings = self.sim.step_period(step_callback=self._publish_clock,
                                                    callback_every=clock_every)
                    messages = self._sensor_messages(readings)
                    self._sync_viewer()
                if self.sim.diverged != diverged:
                    self.get_logger().error('the physics diverged: scene reset to its '
                                            'initial state')
                for publisher, msg in zip((self._joint_pub, self._motor_pub, self._tactile_pub,
                                           self._objects_pub), messages):
                    publisher.publish(msg)
            except Exception as error:
                if self._stop.is_set() or not rclpy.ok():
                    return              # the context is closing: end quietly
                self.get_logger().error(f'simulation step failed: {error!r}',
                                        throttle_duration_sec=LOG_THROTTLE_S)
                self._stop.wait(0.1)
                continue
            delay = pacer.delay(time.monotonic(), self.sim.config.control_period,
                                self._params.real_time_factor)
            if delay > 0.0:
                self._stop.wait(delay)

    def _sensor_messages(self, readings: SensorReadings):
        """JointState (joints), JointState (motors), TactileArray, ObjectPoses of readings."""
        header_stamp = stamp(readings.time)
        joints = JointState()
        joints.header.stamp = header_stamp
        joints.name = list(self.hand.joint_names)
        joints.position = readings.joint_positions.tolist()
        joints.velocity = readings.joint_velocities.tolist()
        motors = JointState()
        motors.header.stamp = header_stamp
        motors.name = list(self.hand.motor_names)
        motors.position = readings.motor_positions.tolist()
        motors.velocity = readings.motor_velocities.tolist()
        motors.effort = readings.motor_efforts.tolist()
        tactile = TactileArray()
        tactile.header.stamp = header_stamp
        tactile.finger_names = list(self.hand.finger_names)
        tactile.taxels_per_finger = readings.tactile.shape[1]
        tactile.values = array.array('B', readings.tactile.tobytes())
        objects = ObjectPoses()
        objects.header.stamp = header_stamp
        objects.header.frame_id = 'world'
        poses = {ObjectPoses.PALM_ID: readings.base_pose, **readings.object_poses}
        for object_id, (position, quat) in poses.items():
            objects.object_ids.append(object_id)
            objects.poses.append(pose_to_msg(position, quat))
        return joints, motors, tactile, objects

    def _sync_viewer(self) -> None:
        if not self._viewer_wanted:
            return
        try:
            if self._viewer is None:
                import mujoco.viewer

                self._viewer = mujoco.viewer.launch_passive(self.sim.model, self.sim.data)
            if self._viewer.is_running():
                self._viewer.sync()
        except Exception as error:  # no GL window here: stay headless
            self.get_logger().warning(f'viewer unavailable, headless: {error}')
            self._viewer_wanted = False
            self._viewer = None

    def _close_viewer(self) -> None:
        """Close the viewer of a replaced model (it reopens on the new one)."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def destroy_node(self) -> None:
        """Stop the simulation thread, then destroy the node."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._close_viewer()
        self._reader_node.destroy_node()
        super().destroy_node()


def main(args=None):
    """Run hand_sim_node until SIGINT/SIGTERM."""
    run_node(HandSimNode, args)


if __name__ == '__main__':
    main()

"""hand_sim_node: the MuJoCo hand standing in for the iCub driver (thin shell over the core).

A simulation thread steps ``HandSimulator`` one 20 ms control period at a time,
publishing /clock during the period and the 50 Hz sensor streams after it. It takes
the position commands itself, at the start of each period (in lockstep it waits for
one there), from a reader that no executor spins; the executor thread serves the
palm commands and the services, which take the simulator's lock.
"""

import array
import dataclasses
import os
import threading
import time
import traceback

from geometry_msgs.msg import PoseStamped
from icub_grasp_interfaces.msg import ObjectPoses, TactileArray
from icub_grasp_interfaces.srv import SaveSnapshot, SetScene
from icub_hand_description import load_hand
from icub_node_runner import fail_node, run_node
from icub_node_runner.readers import reader_node, TopicReader
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from icub_hand_sim.conversions import pose_from_msg, pose_to_msg, scene_object_from_msg, stamp
from icub_hand_sim.mjcf import ModelOptions
from icub_hand_sim.scene import STANDARD_SCENES
from icub_hand_sim.simulator import HandSimulator, set_warning_handler, SimConfig

COMMAND_TOPIC = '/hand/position_commands'
LOG_THROTTLE_S = 2.0
# Falling this far behind the requested pace restarts pacing instead of catching up.
MAX_PACING_LAG_S = 0.5

# name: (default, description with unit, live). live parameters apply at once;
# the others are read at start-up (changing them is refused).
PARAMETERS = {
    'real_time_factor': (1.0, 'sim seconds per wall second; 0 = as fast as possible', True),
    'lockstep': (False, 'advance a control period only after a command arrived for it '
                 '(when /hand/position_commands has a publisher)', True),
    'lockstep_timeout_s': (1.0, 's of wall time to wait for a command in lockstep', True),
    'clock_period_s': (0.0, 's of sim time between /clock messages; 0 = every physics step',
                       True),
    'free_run_until_s': (0.0, 's of sim time until which the simulator runs free of lockstep, '
                         'with /clock every free_run_clock_period_s; lockstep and '
                         'clock_period_s apply again from then on (0 = not free)', True),
    'free_run_clock_period_s': (0.1, 's of sim time between /clock messages while free of '
                                'lockstep (free_run_until_s)', True),
    'paused': (False, 'hold the simulation at the end of its current control period: no '
               'physics, /clock or sensor messages until false again', True),
    'position_error_m': ([0.0, 0.0, 0.0], 'm, half-widths (x, y, z) of the uniform error '
                         'added to every base pose command (e_p)', True),
    'base_linear_speed': (0.1, 'm/s, speed limit of the stand-in arm', True),
    'base_angular_speed': (1.0, 'rad/s, angular speed limit of the stand-in arm', True),
    'base_linear_acceleration': (1.0, 'm/s^2, acceleration limit of the stand-in arm '
                                 '(trapezoidal speed profile)', True),
    'base_angular_acceleration': (5.0, 'rad/s^2, angular acceleration limit of the '
                                  'stand-in arm', True),
    'seed': (0, 'seed of the tactile noise and of the position error (reset re-seeds)', False),
    'timestep_s': (0.002, 's, MuJoCo physics timestep', False),
    'tactile_noise_std': (0.5, '8-bit counts, Gaussian noise of every taxel', False),
    'tactile_full_scale_force_n': (1.0, 'N on one taxel that reads 255', False),
    'initial_base_position': ([0.0, 0.0, 0.15], 'm, world position of hand_base at start '
                              'and after reset', False),
    'initial_base_orientation': ([1.0, 0.0, 0.0, 0.0], 'quaternion (x, y, z, w) of hand_base '
                                 'at start; (1, 0, 0, 0) = palm facing down', False),
    'initial_scene': ('scene', 'standard scene at start: ' + ', '.join(STANDARD_SCENES), False),
    'viewer': (False, 'open the MuJoCo viewer (only where DISPLAY is set)', False),
}
# The stand-in arm's limits: SimConfig fields of the same names, live.
_ARM_LIMITS = ('base_linear_speed', 'base_angular_speed', 'base_linear_acceleration',
               'base_angular_acceleration')


def _check_parameter(name: str, value) -> str | None:
    """The reason a parameter value is invalid, or None when it is valid."""
    if name in ('real_time_factor', 'clock_period_s', 'free_run_until_s',
                'free_run_clock_period_s') and not value >= 0.0:
        return f'{name} must be >= 0, got {value}'
    if name in ('lockstep_timeout_s', *_ARM_LIMITS, 'timestep_s',
                'tactile_full_scale_force_n') and not value > 0.0:
        return f'{name} must be > 0, got {value}'
    if name == 'tactile_noise_std' and not value >= 0.0:
        return f'{name} must be >= 0, got {value}'
    if name == 'position_error_m' and (len(value) != 3 or not all(v >= 0.0 for v in value)):
        return f'{name} must be 3 half-widths >= 0 m, got {list(value)}'
    if name == 'initial_base_position' and len(value) != 3:
        return f'{name} must have 3 values, got {list(value)}'
    if name == 'initial_base_orientation' and (len(value) != 4 or not any(value)):
        return f'{name} must be a non-zero quaternion (x, y, z, w), got {list(value)}'
    if name == 'initial_scene' and value not in STANDARD_SCENES:
        return f'{name} must be one of {", ".join(STANDARD_SCENES)}, got {value!r}'
    return None


def _check_lockstep_clock(lockstep: bool, clock_period_s: float, control_period: float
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
        for name, (default, description, live) in PARAMETERS.items():
            descriptor = ParameterDescriptor(description=description, read_only=not live)
            if name == 'real_time_factor':
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=0.0, to_value=1000.0)]
            self.declare_parameter(name, default, descriptor)
        values = {name: self.get_parameter(name).value for name in PARAMETERS}
        for name, value in values.items():
            reason = _check_parameter(name, value)
            if reason:
                raise ValueError(reason)
        config = SimConfig(
            model=ModelOptions(timestep=values['timestep_s']),
            seed=values['seed'], tactile_noise_std=values['tactile_noise_std'],
            tactile_full_scale_force=values['tactile_full_scale_force_n'],
            **{name: values[name] for name in _ARM_LIMITS},
            position_error=tuple(values['position_error_m']),
            initial_base_position=tuple(values['initial_base_position']),
            initial_base_quat_xyzw=tuple(values['initial_base_orientation']))
        reason = _check_lockstep_clock(values['lockstep'], values['clock_period_s'],
                                       config.control_period)
        if reason:
            raise ValueError(reason)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # MuJoCo's default handler would append its warnings to ./MUJOCO_LOG.TXT. The
        # handler holds the logger, not the node: MuJoCo keeps it to the interpreter's
        # end, and a node destroyed that late (after a failed start) crashed the exit.
        logger = self.get_logger()
        set_warning_handler(lambda message: logger.warning(
            f'MuJoCo: {message}', throttle_duration_sec=LOG_THROTTLE_S))
        self.hand = load_hand()
        self.sim = HandSimulator(self.hand, config, STANDARD_SCENES[values['initial_scene']])
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._live = {name: values[name] for name, spec in PARAMETERS.items() if spec[2]}
        self._running = threading.Event()       # cleared while paused
        if not values['paused']:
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
        self._viewer_wanted = values['viewer']
        if self._viewer_wanted and not os.environ.get('DISPLAY'):
            self.get_logger().warning('viewer requested but DISPLAY is not set: headless')
            self._viewer_wanted = False
        self._thread = threading.Thread(target=self._run, name='hand_sim', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'hand_sim ready: scene {values["initial_scene"]!r}, timestep '
            f'{self.sim.model.opt.timestep} s, real_time_factor {values["real_time_factor"]}, '
            f'lockstep {values["lockstep"]}')

    # Parameters ------------------------------------------------------------------------

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name not in PARAMETERS:
                continue
            reason = _check_parameter(parameter.name, parameter.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        live = dict(self._live)
        live.update((p.name, p.value) for p in parameters if p.name in live)
        reason = _check_lockstep_clock(live['lockstep'], live['clock_period_s'],
                                       self.sim.config.control_period)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        if live['paused'] != self._live['paused']:
            self.get_logger().info('paused' if live['paused'] else 'resumed')
        self._live = live
        if live['paused']:
            self._running.clear()
        else:
            self._running.set()
        with self._lock:
            self.sim.config = dataclasses.replace(
                self.sim.config, position_error=tuple(self._live['position_error_m']),
                **{name: self._live[name] for name in _ARM_LIMITS})
        return SetParametersResult(successful=True)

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
        return self.sim.time < self._live['free_run_until_s']

    def _take_commands_for_period(self) -> None:
        """Apply the position commands held; in lockstep first wait (bounded) for one.

        In lockstep the period waits until a command has arrived since the last
        lock-stepped period. One taken while the simulator ran free or out of lockstep
        counts: the controller commands on /clock, which the simulator sends only after
        this wait. A free run set meanwhile (free_run_until_s) or a stop ends the wait
        within 0.1 s.
        """
        if self._running_free() or not self._live['lockstep'] or \
                self.count_publishers(COMMAND_TOPIC) == 0:
            self._take_position_commands()
            return
        deadline = time.monotonic() + self._live['lockstep_timeout_s']
        while not self._commanded and not self._stop.is_set() and not self._running_free():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                self.get_logger().warning(
                    f'lockstep: no command within {self._live["lockstep_timeout_s"]} s; '
                    'continuing with the last one', throttle_duration_sec=LOG_THROTTLE_S)
                break
            if self._command_reader.wait(min(remaining, 0.1)):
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
        next_wall = time.monotonic()
        while not self._stop.is_set():
            if not self._running.is_set():
                self._running.wait(0.1)             # paused; checks _stop every 0.1 s
                next_wall = time.monotonic()
                continue
            self._take_commands_for_period()
            free = self._running_free()
            timestep = self.sim.model.opt.timestep
            clock_period = self._live['free_run_clock_period_s' if free else 'clock_period_s']
            clock_every = max(1, round(clock_period / timestep))
            try:
                with self._lock:
                    diverged = self.sim.diverged
                    self.sim.step_control_period(step_callback=self._publish_clock,
                                                 callback_every=clock_every)
                    messages = self._sensor_messages()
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
            factor = self._live['real_time_factor']
            if factor > 0.0:
                next_wall += self.sim.config.control_period / factor
                delay = next_wall - time.monotonic()
                if delay > 0.0:
                    self._stop.wait(delay)
                elif delay < -MAX_PACING_LAG_S:
                    next_wall = time.monotonic()
            else:
                next_wall = time.monotonic()

    def _sensor_messages(self):
        """JointState (joints), JointState (motors), TactileArray, ObjectPoses, now."""
        header_stamp = stamp(self.sim.time)
        joints = JointState()
        joints.header.stamp = header_stamp
        joints.name = list(self.hand.joint_names)
        joints.position = self.sim.joint_positions().tolist()
        joints.velocity = self.sim.joint_velocities().tolist()
        motors = JointState()
        motors.header.stamp = header_stamp
        motors.name = list(self.hand.motor_names)
        motors.position = self.sim.motor_positions().tolist()
        motors.velocity = self.sim.motor_velocities().tolist()
        motors.effort = self.sim.motor_efforts().tolist()
        tactile = TactileArray()
        tactile.header.stamp = header_stamp
        tactile.finger_names = list(self.hand.finger_names)
        readings = self.sim.tactile()
        tactile.taxels_per_finger = readings.shape[1]
        tactile.values = array.array('B', readings.tobytes())
        objects = ObjectPoses()
        objects.header.stamp = header_stamp
        objects.header.frame_id = 'world'
        poses = {ObjectPoses.PALM_ID: self.sim.base_pose(), **self.sim.object_poses()}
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

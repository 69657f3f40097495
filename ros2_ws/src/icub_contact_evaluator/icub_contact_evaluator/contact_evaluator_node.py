"""contact_evaluator_node: /hand/tactile, /joint_states, /hand/motor_states -> /hand/contacts.

One ContactState per tactile sample, stamped with the sample's stamp. It is marked
stale when the joint or motor state it used is older (or newer) than stale_timeout by the
messages' own stamps (the sensor's time, so executor delays on a busy machine do
not count), or has never arrived (its Hall deviation then reads 0). While
/hand/tactile itself is silent for longer than stale_timeout of the node clock,
a stale ContactState with the last known values is published every stale_timeout.

Also the `calibrate_contacts` command, which records no-contact samples through
the same input handling (or reads a recording) and writes a parameter file.
"""

import argparse
import pathlib
import sys
import time

from ament_index_python.packages import get_package_share_directory
from icub_contact_evaluator.calibration import (
    calibrate, CalibrationSettings, parameters_yaml, Recording)
from icub_contact_evaluator.contact import ContactEstimate
from icub_contact_evaluator.conversions import (
    contact_state_msg, positions_by_name, stamp_to_ns, taxels_from_msg)
from icub_contact_evaluator.filters import IntervalHandling
from icub_contact_evaluator.loop import (
    ContactLoop, distal_joint_names, distal_motor_names, JOINT_STATES, MOTOR_STATES)
from icub_contact_evaluator.parameters import ContactEvaluatorParameters
from icub_grasp_interfaces.msg import ContactState, TactileArray
from icub_hand_description import load_hand
from icub_hand_description.schema import flatten, from_values, specs, to_values
from icub_node_runner import run_node
from icub_node_runner.parameters import declare, on_change
from icub_node_runner.readers import reader_node, TopicReader
import numpy as np
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
import yaml

_LOG_THROTTLE_S = 2.0


class ContactEvaluatorNode(Node):
    """Publishes per-finger contact once per tactile sample (paper eqs. 18-21).

    sample_sink, if given, receives (stamp_ns, taxels (F, T), distal_joints (F, 2),
    distal_motors (F,)) of every sample whose inputs are all fresh (calibration).
    """

    def __init__(self, node_name: str = 'contact_evaluator', parameter_overrides=None,
                 sample_sink=None, publish_contacts: bool = True):
        super().__init__(node_name, parameter_overrides=parameter_overrides)
        hand = load_hand()
        self._finger_names = hand.finger_names
        self._fingers = tuple(hand.fingers[name] for name in self._finger_names)
        self._distal_joint_names = distal_joint_names(self._fingers)
        self._distal_motor_names = distal_motor_names(self._fingers)
        self._taxels_per_finger = len(hand.fingertip.taxel_positions)
        parameters = declare(self, ContactEvaluatorParameters)
        self._params = parameters
        self._stale_timeout = parameters.stale_timeout
        # The loop step (inputs held, eqs. 18-21), shared with the batch engine.
        self._loop = ContactLoop(self._fingers, parameters.contact_config(
            len(self._finger_names)), self._stale_timeout)
        self._last_tactile_time = None      # node-clock time of the last tactile sample
        self._sample_sink = sample_sink
        on_change(self, ContactEvaluatorParameters, lambda: self._params,
                  self._apply_parameters)
        self._publisher = (self.create_publisher(ContactState, '/hand/contacts',
                                                 qos_profile_sensor_data)
                           if publish_contacts else None)
        # The joint and motor states are taken at each tactile sample, the newest of each
        # (hand_sim publishes them before the tactile sample of the same instant): read
        # on demand, they do not wake the executor twice more per sample.
        self._reader_node = reader_node(self.get_name())
        self._joint_reader = TopicReader(self._reader_node, JointState, '/joint_states')
        self._motor_reader = TopicReader(self._reader_node, JointState, '/hand/motor_states')
        self.create_subscription(TactileArray, '/hand/tactile', self._on_tactile,
                                 qos_profile_sensor_data)
        self._watchdog = self.create_timer(self._stale_timeout, self._on_watchdog)
        self.get_logger().info(
            f'evaluating the contact of {", ".join(self._finger_names)} at a nominal '
            f'{parameters.sample_rate_hz} Hz, high-pass cut-off '
            f'{parameters.cutoff_frequency_hz} Hz')

    @property
    def finger_names(self) -> tuple[str, ...]:
        """Finger order of every published ContactState and recorded sample."""
        return self._finger_names

    def _apply_parameters(self, parameters: ContactEvaluatorParameters) -> None:
        """Restart the evaluator with validated new values."""
        self._params = parameters
        self._loop.reconfigure(parameters.contact_config(len(self._finger_names)),
                               parameters.stale_timeout)
        if parameters.stale_timeout != self._stale_timeout:
            self._stale_timeout = parameters.stale_timeout
            self.destroy_timer(self._watchdog)
            self._watchdog = self.create_timer(self._stale_timeout, self._on_watchdog)
        self.get_logger().info('parameters changed: contact evaluator restarted')

    def _use_joint_states(self, msg: JointState) -> None:
        try:
            positions = positions_by_name(msg, self._distal_joint_names, JOINT_STATES)
        except ValueError as error:
            self.get_logger().warning(f'dropped a message: {error}',
                                      throttle_duration_sec=_LOG_THROTTLE_S)
            return
        self._loop.use_joints(stamp_to_ns(msg.header.stamp), positions)

    def _use_motor_states(self, msg: JointState) -> None:
        try:
            positions = positions_by_name(msg, self._distal_motor_names, MOTOR_STATES)
        except ValueError as error:
            self.get_logger().warning(f'dropped a message: {error}',
                                      throttle_duration_sec=_LOG_THROTTLE_S)
            return
        self._loop.use_motors(stamp_to_ns(msg.header.stamp), positions)

    def _on_tactile(self, msg: TactileArray) -> None:
        try:
            taxels = taxels_from_msg(msg, self._finger_names, self._taxels_per_finger)
        except ValueError as error:
            self.get_logger().warning(f'dropped a message: {error}',
                                      throttle_duration_sec=_LOG_THROTTLE_S)
            return
        self._last_tactile_time = self.get_clock().now()
        if (joints := self._joint_reader.take_newest()) is not None:
            self._use_joint_states(joints)
        if (motors := self._motor_reader.take_newest()) is not None:
            self._use_motor_states(motors)
        stamp_ns = stamp_to_ns(msg.header.stamp)
        previous = self._loop.last_estimate
        try:
            sample = self._loop.step(stamp_ns, taxels)
        except ValueError as error:
            self.get_logger().warning(f'dropped a tactile sample: {error}',
                                      throttle_duration_sec=_LOG_THROTTLE_S)
            return
        estimate, late = sample.estimate, list(sample.late)
        if estimate.interval_handling is IntervalHandling.RESET and previous:
            self.get_logger().info('gap or restart in /hand/tactile: high-pass filter reset',
                                   throttle_duration_sec=_LOG_THROTTLE_S)
        if late:
            self.get_logger().warning(
                f'no recent message on {", ".join(late)} (time-out {self._stale_timeout} s): '
                'contact state marked stale', throttle_duration_sec=_LOG_THROTTLE_S)
        elif self._sample_sink is not None:
            self._sample_sink(stamp_ns, taxels, self._loop.distal_joints.copy(),
                              self._loop.distal_motors.copy())
        if self._publisher is not None:
            self._publisher.publish(contact_state_msg(msg.header, self._finger_names, estimate,
                                                      stale=bool(late)))

    def destroy_node(self) -> None:
        """Destroy the readers' node, then this one."""
        self._reader_node.destroy_node()
        super().destroy_node()

    def _on_watchdog(self) -> None:
        """Publish stale states while /hand/tactile is silent: silence is never 'no contact'."""
        now = self.get_clock().now()
        if (self._last_tactile_time is not None
                and (now - self._last_tactile_time).nanoseconds <= self._stale_timeout * 1e9):
            return
        self.get_logger().warning(
            f'no /hand/tactile sample for more than {self._stale_timeout} s: contact state '
            'stale', throttle_duration_sec=_LOG_THROTTLE_S)
        if self._publisher is None:
            return
        count = len(self._fingers)
        estimate = self._loop.last_estimate or ContactEstimate(
            in_contact=np.zeros(count, dtype=bool), source=np.zeros(count, dtype=int),
            tactile_force=np.zeros(count), force_disturbance=np.zeros(count),
            hall_deviation=np.zeros(count), interval_handling=IntervalHandling.RESET)
        header = Header(stamp=now.to_msg())
        self._publisher.publish(contact_state_msg(header, self._finger_names, estimate,
                                                  stale=True))


def main(args=None):
    """Run contact_evaluator_node until SIGINT or SIGTERM."""
    run_node(ContactEvaluatorNode, args)


def _record(values: dict, samples: int, timeout: float, args) -> Recording:
    """Record `samples` fresh tactile samples from the live topics (wall-clock timeout)."""
    rows = []
    rclpy.init(args=args)
    node = ContactEvaluatorNode(
        'contact_calibration', publish_contacts=False, sample_sink=lambda *row: rows.append(row),
        parameter_overrides=[Parameter(name, value=value) for name, value in values.items()])
    names = node.finger_names
    deadline = time.monotonic() + timeout
    try:
        while len(rows) < samples and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if len(rows) < samples:
        raise RuntimeError(f'recorded {len(rows)} of {samples} samples within {timeout} s; '
                           'are /hand/tactile, /joint_states and /hand/motor_states published?')
    stamps, taxels, joints, motors = zip(*rows)
    return Recording(finger_names=names, stamps_ns=stamps, taxels=taxels,
                     distal_joints=joints, distal_motors=motors)


_SETTINGS_FIELDS = ('percentile', 'factor', 'tactile_floor', 'tactile_margin', 'hall_floor',
                    'hall_margin')


def calibrate_main(args=None):
    """calibrate_contacts: no-contact data -> a threshold parameter file."""
    all_args = list(args if args is not None else sys.argv)
    argv = rclpy.utilities.remove_ros_args(all_args)[1:]
    default_config = (pathlib.Path(get_package_share_directory('icub_contact_evaluator'))
                      / 'config' / 'contact_evaluator.yaml')
    parser = argparse.ArgumentParser(
        prog='calibrate_contacts',
        description='Record the hand with nothing touching it (fingers moving freely is '
        'best) and write per-finger contact thresholds at a multiple of the noise.')
    parser.add_argument('--output', '-o', required=True, help='parameter YAML file to write')
    parser.add_argument('--recording', help='calibrate from this .npz recording instead of '
                        'the live topics')
    parser.add_argument('--save-recording', help='also write the live recording (.npz) here')
    parser.add_argument('--samples', type=int, default=250,
                        help='tactile samples to record (default 250: 5 s at 50 Hz)')
    parser.add_argument('--timeout', type=float, default=60.0,
                        help='wall-clock limit of a live recording, s (default 60)')
    parser.add_argument('--config', default=str(default_config),
                        help='the evaluator parameter file (filter settings; default: '
                        'the installed config/contact_evaluator.yaml)')
    defaults = CalibrationSettings()
    for field in _SETTINGS_FIELDS:
        parser.add_argument(f'--{field.replace("_", "-")}', type=float,
                            default=getattr(defaults, field),
                            help=f'default {getattr(defaults, field)}')
    options = parser.parse_args(argv)
    try:
        settings = CalibrationSettings(**{field: getattr(options, field)
                                          for field in _SETTINGS_FIELDS})
        document = yaml.safe_load(pathlib.Path(options.config).read_text())
        names = specs(ContactEvaluatorParameters)
        parameters = from_values(ContactEvaluatorParameters, {
            name: value for name, value in flatten(
                document.get('contact_evaluator', {}).get('ros__parameters', {})).items()
            if name in names})
        hand = load_hand()
        config = parameters.contact_config(len(hand.finger_names))
        if options.recording:
            recording = Recording.load(options.recording)
        else:
            recording = _record(to_values(parameters),
                                options.samples, options.timeout, all_args)
            if options.save_recording:
                recording.save(options.save_recording)
        fingers = [hand.fingers[name] for name in recording.finger_names]
        calibration = calibrate(recording, fingers, config, settings)
    except (OSError, ValueError, KeyError, RuntimeError, ParameterException) as error:
        print(f'calibrate_contacts: {error}', file=sys.stderr)
        sys.exit(1)
    pathlib.Path(options.output).write_text(parameters_yaml(calibration))
    print(f'calibrate_contacts: wrote {options.output} from {calibration.samples} samples')

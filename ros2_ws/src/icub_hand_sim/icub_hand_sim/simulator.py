"""The simulated hand: MuJoCo stepping, motor servos, stand-in arm and sensors (no ROS).

``HandSimulator(hand, config)`` owns one MuJoCo model of the hand, the table and
the scene objects. Vectors are in the description's orders: motors as
``hand.motor_names`` (8), joints as ``hand.joint_names`` (11), tactile rows as
``hand.finger_names`` (3 x 12). Poses are world-frame positions (3,) m and
quaternions (x, y, z, w).

Example::

    sim = HandSimulator(load_hand(), SimConfig())
    sim.set_objects([cube()])
    sim.set_base_target((0.0, 0.0, 0.10), (1.0, 0.0, 0.0, 0.0))
    for _ in range(50):
        sim.step_control_period(targets)     # 20 ms each
    sim.joint_positions(), sim.motor_positions(), sim.tactile(), sim.object_poses()
"""

from dataclasses import dataclass, field
import os
import pathlib
import struct
from typing import Callable
import zlib

from icub_hand_description import HandDescription
import numpy as np

# Offscreen rendering needs a GL backend chosen before mujoco is imported.
if not os.environ.get('DISPLAY'):
    os.environ.setdefault('MUJOCO_GL', 'egl')
import mujoco  # noqa: E402

from icub_hand_sim.arm_motion import next_speed  # noqa: E402
from icub_hand_sim.mjcf import (  # noqa: E402
    BASE_BODY, compile_scene, ModelOptions, OVERVIEW_CAMERA, PAD_CONTACT_SLOTS, PAD_SLOTS_WIDTH,
    TARGET_BODY)
from icub_hand_sim.scene import SceneObjectSpec  # noqa: E402
from icub_hand_sim.tactile import TactileModel  # noqa: E402

_DIVERGENCE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                        mujoco.mjtWarning.mjWARN_BADQVEL)


@dataclass(frozen=True)
class SimConfig:
    """Everything the simulator needs beyond the hand description (units in comments)."""

    model: ModelOptions = field(default_factory=ModelOptions)
    control_period: float = 0.02              # s; sensors are sampled once per period
    seed: int = 0
    tactile_noise_std: float = 0.5            # 8-bit counts
    tactile_full_scale_force: float = 1.0     # N on one taxel that reads 255
    base_linear_speed: float = 0.10           # m/s, stand-in arm
    base_angular_speed: float = 1.0           # rad/s
    base_linear_acceleration: float = 1.0     # m/s^2, stand-in arm (arm_motion)
    base_angular_acceleration: float = 5.0    # rad/s^2
    position_error: tuple = (0.0, 0.0, 0.0)   # m, half-widths of the uniform e_p per axis
    initial_base_position: tuple = (0.0, 0.0, 0.15)    # m, world
    initial_base_quat_xyzw: tuple = (1.0, 0.0, 0.0, 0.0)  # palm facing down
    initial_motor_positions: tuple | None = None        # rad (8,); None = every lower limit

    def __post_init__(self):
        """Check the values that MuJoCo would not reject; ValueError naming the field."""
        steps = self.control_period / self.model.timestep
        if self.model.timestep <= 0.0 or self.control_period <= 0.0 \
                or abs(steps - round(steps)) > 1e-6:
            raise ValueError(f'control_period ({self.control_period} s) must be a positive '
                             f'multiple of the timestep ({self.model.timestep} s)')
        for name in ('base_linear_speed', 'base_angular_speed', 'base_linear_acceleration',
                     'base_angular_acceleration'):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) <= 0.0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)}')
        error = np.asarray(self.position_error, dtype=float)
        if error.shape != (3,) or not np.all(np.isfinite(error)) or np.any(error < 0.0):
            raise ValueError(f'position_error must be 3 half-widths >= 0 m, got {error.tolist()}')
        _check_pose(self.initial_base_position, self.initial_base_quat_xyzw, 'initial_base')


@dataclass(frozen=True)
class SensorReadings:
    """What the hand's sensors read at the end of one control period (the node publishes it).

    Arrays in the description's orders: joints (11,) rad and rad/s, motors (8,) rad,
    rad/s and N m, tactile (3, 12) uint8; poses are world-frame (position (3,) m,
    quaternion (4,) xyzw): base_pose the palm's, object_poses by object id.
    """

    time: float                         # s of sim time
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    motor_positions: np.ndarray
    motor_velocities: np.ndarray
    motor_efforts: np.ndarray
    tactile: np.ndarray
    base_pose: tuple
    object_poses: dict


def _check_pose(position, quat_xyzw, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) and unit quaternion (4,) xyzw as arrays; ValueError naming the field."""
    position = np.asarray(position, dtype=float)
    quat = np.asarray(quat_xyzw, dtype=float)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise ValueError(f'{name} position must be 3 finite numbers, got '
                         f'{np.ravel(position).tolist()}')
    if quat.shape != (4,) or not np.all(np.isfinite(quat)) or np.linalg.norm(quat) < 1e-9:
        raise ValueError(f'{name} orientation must be a non-zero finite quaternion, got '
                         f'{np.ravel(quat).tolist()}')
    return position, quat / np.linalg.norm(quat)


def _wxyz(quat_xyzw: np.ndarray) -> np.ndarray:
    return np.array([quat_xyzw[3], quat_xyzw[0], quat_xyzw[1], quat_xyzw[2]])


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    return np.array([quat_wxyz[1], quat_wxyz[2], quat_wxyz[3], quat_wxyz[0]])


def set_warning_handler(handler: Callable[[str], None]) -> None:
    """Send MuJoCo's warnings (process-wide) to handler instead of ./MUJOCO_LOG.TXT."""
    mujoco.set_mju_user_warning(handler)


def write_png(path: str | pathlib.Path, pixels: np.ndarray) -> None:
    """Write an RGB image (H, W, 3) uint8 as a PNG file."""
    height, width, _ = pixels.shape
    raw = b''.join(b'\x00' + pixels[row].tobytes() for row in range(height))

    def chunk(kind: bytes, payload: bytes) -> bytes:
        return (struct.pack('>I', len(payload)) + kind + payload
                + struct.pack('>I', zlib.crc32(kind + payload) & 0xFFFFFFFF))

    header = struct.pack('>IIBBBBB', width, height, 8, 2, 0, 0, 0)
    pathlib.Path(path).write_bytes(b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', header)
                                   + chunk(b'IDAT', zlib.compress(raw, 6)) + chunk(b'IEND', b''))


class HandSimulator:
    """MuJoCo hand, table and objects, stepped one control period at a time."""

    def __init__(self, hand: HandDescription, config: SimConfig = SimConfig(), objects=()):
        """Build the scene with objects (SceneObjectSpec); ValueError if it cannot be built."""
        self.hand = hand
        self.config = config
        lower = np.array([m.lower for m in hand.motors])
        upper = np.array([m.upper for m in hand.motors])
        self.motor_lower, self.motor_upper = lower, upper
        self.max_velocity = np.array([m.max_velocity for m in hand.motors])
        initial = lower if config.initial_motor_positions is None else np.asarray(
            config.initial_motor_positions, dtype=float)
        if initial.shape != lower.shape or not np.all((initial >= lower) & (initial <= upper)):
            raise ValueError(f'initial_motor_positions must be {len(lower)} values within the '
                             f'motor ranges, got {np.ravel(initial).tolist()}')
        self.initial_motor_positions = initial
        # ctrl = offset + gain * motor, per actuator (= per motor): eqs. (5), (9).
        self._ctrl_gain = np.ones(len(lower))
        self._ctrl_offset = np.zeros(len(lower))
        for finger in hand.fingers.values():
            if finger.theta0_motor:
                index = hand.motor_index(finger.theta0_motor)
                self._ctrl_gain[index] = finger.theta0_motor_gain
                self._ctrl_offset[index] = finger.theta0_motor_offset
            self._ctrl_gain[hand.motor_index(finger.distal_motor)] = \
                finger.coupling.motor_pulley_radius
        self._objects: tuple[SceneObjectSpec, ...] = ()
        self._steps = 0     # physics steps since start: sim time = steps * timestep
        self.diverged = 0   # times the physics diverged and the scene was reset
        self._load(tuple(objects))

    # Scene -----------------------------------------------------------------------------

    def _load(self, objects: tuple[SceneObjectSpec, ...], seed: int = 0) -> None:
        model = compile_scene(self.hand, objects, self.config.model,
                              self.config.initial_base_position,
                              self.config.initial_base_quat_xyzw)
        self.model = model
        self.data = mujoco.MjData(model)
        self._objects = objects
        self._seed = seed or self.config.seed
        self._joint_qpos = np.array([model.joint(n).qposadr[0] for n in self.hand.joint_names])
        self._joint_dof = np.array([model.joint(n).dofadr[0] for n in self.hand.joint_names])
        self._object_bodies = np.array([model.body(o.id).id for o in objects], dtype=int)
        self._mocap = model.body(TARGET_BODY).mocapid[0]
        self._base_body = model.body(BASE_BODY).id
        self._steps_per_period = int(round(self.config.control_period / model.opt.timestep))
        self.reset()

    def set_objects(self, objects, seed: int = 0) -> None:
        """Replace every object (SceneObjectSpec); the hand returns to its initial posture.

        seed: of the new scene's noise (0 = config.seed); reset() starts it again.
        ValueError (the old scene stays) if an object is invalid or the mesh unreadable.
        """
        self._load(tuple(objects), seed)

    @property
    def objects(self) -> tuple[SceneObjectSpec, ...]:
        """The objects of the current scene."""
        return self._objects

    def reset(self) -> None:
        """Restore the initial state of the current scene; sim time keeps running."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.time = self._steps * self.model.opt.timestep
        self.data.qpos[self._joint_qpos] = self.hand.free_motion_joints(
            self.initial_motor_positions)
        self.rng = np.random.default_rng(self._seed)
        self.tactile_model = TactileModel(self.config.tactile_full_scale_force,
                                          self.config.tactile_noise_std, self.rng)
        self._setpoints = self.initial_motor_positions.copy()
        self._targets = self.initial_motor_positions.copy()
        self._setpoints_moving = False
        self.data.ctrl[:] = self._ctrl_offset + self._ctrl_gain * self._setpoints
        self._base_target_position = self.data.mocap_pos[self._mocap].copy()
        self._base_target_quat = self.data.mocap_quat[self._mocap].copy()
        self._base_moving = False
        self._base_speed = 0.0          # m/s along the path to the target
        self._base_turn_speed = 0.0     # rad/s
        mujoco.mj_forward(self.model, self.data)
        self._taxel_forces = self._spread_over_taxels([self.data.sensordata.copy()])
        self._tactile = self.tactile_model.read(self._taxel_forces)

    # Commands --------------------------------------------------------------------------

    def set_motor_targets(self, motors) -> list[str]:
        """Set the motor set-points (8,) rad, clipped to the motor ranges.

        Returns the names of the motors whose value was clipped; ValueError (the
        previous targets stay) on a wrong length or a non-finite value.
        """
        motors = np.asarray(motors, dtype=float)
        if motors.shape != self.motor_lower.shape:
            raise ValueError(f'expected {len(self.motor_lower)} motor values '
                             f'({", ".join(self.hand.motor_names)}), got {motors.size}')
        if not np.all(np.isfinite(motors)):
            bad = [n for n, v in zip(self.hand.motor_names, motors) if not np.isfinite(v)]
            raise ValueError(f'non-finite motor values for {", ".join(bad)}')
        clipped = np.clip(motors, self.motor_lower, self.motor_upper)
        self._targets = clipped
        self._setpoints_moving = bool(np.any(self._setpoints != clipped))
        return [n for n, a, b in zip(self.hand.motor_names, motors, clipped) if a != b]

    def set_base_target(self, position, quat_xyzw) -> np.ndarray:
        """Move the wrist (palm frame) toward a world pose; returns the error (3,) m added.

        The error is drawn uniformly within config.position_error per axis (e_p).
        ValueError on a non-finite position or a zero quaternion.
        """
        position, quat = _check_pose(position, quat_xyzw, 'base target')
        error = self.rng.uniform(-1.0, 1.0, 3) * np.asarray(self.config.position_error)
        self._base_target_position = position + error
        self._base_target_quat = _wxyz(quat)
        self._base_moving = True
        return error

    # Stepping --------------------------------------------------------------------------

    def _advance_setpoints(self, dt: float) -> None:
        step = self.max_velocity * dt
        self._setpoints += np.clip(self._targets - self._setpoints, -step, step)
        self.data.ctrl[:] = self._ctrl_offset + self._ctrl_gain * self._setpoints
        self._setpoints_moving = not np.array_equal(self._setpoints, self._targets)

    def _advance_base(self, dt: float) -> None:
        """Move the mocap wrist one step along the trapezoidal profile (arm_motion)."""
        config = self.config
        pos = self.data.mocap_pos[self._mocap]
        offset = self._base_target_position - pos
        distance = float(np.linalg.norm(offset))
        self._base_speed = next_speed(self._base_speed, distance, config.base_linear_speed,
                                      config.base_linear_acceleration, dt)
        step = self._base_speed * dt
        arrived = distance <= step
        if arrived:
            pos += offset
            self._base_speed = 0.0
        else:
            pos += offset * (step / distance)
        quat = self.data.mocap_quat[self._mocap]
        difference = np.zeros(3)
        mujoco.mju_subQuat(difference, self._base_target_quat, quat)
        angle = float(np.linalg.norm(difference))
        self._base_turn_speed = next_speed(self._base_turn_speed, angle,
                                           config.base_angular_speed,
                                           config.base_angular_acceleration, dt)
        turn = self._base_turn_speed * dt
        turned = angle <= turn
        if turned:
            quat[:] = self._base_target_quat
            self._base_turn_speed = 0.0
        else:
            mujoco.mju_quatIntegrate(quat, difference / angle, turn)
        self._base_moving = not (arrived and turned)

    def step_control_period(self, motor_targets=None,
                            step_callback: Callable[[float], None] | None = None,
                            callback_every: int = 1) -> None:
        """Advance one control period (config.control_period s) and sample the sensors.

        motor_targets (8,) rad, if given, replaces the set-points first (see
        set_motor_targets). step_callback(sim_time), e.g. publishing /clock, runs
        once every callback_every physics steps, *before* them, with the time they
        reach (at most the period's end): a listener answering the clock then works
        while this period is computed. Should the physics diverge, the scene is
        reset (see reset) and self.diverged counts it.
        """
        if motor_targets is not None:
            self.set_motor_targets(motor_targets)
        dt = self.model.opt.timestep
        divergences = self._divergences()
        start = self._steps
        end = start + self._steps_per_period
        samples = []
        for step in range(start, end):
            if step_callback is not None and step % callback_every == 0:
                step_callback(min(step + callback_every, end) * dt)
            if self._setpoints_moving:
                self._advance_setpoints(dt)
            if self._base_moving:
                self._advance_base(dt)
            mujoco.mj_step(self.model, self.data)
            samples.append(self.data.sensordata.copy())
        self._steps = end
        if self._divergences() != divergences:
            # MuJoCo reset its data after a divergence: restart the scene from its
            # initial state instead, keeping sim time monotonic.
            self.diverged += 1
            self.reset()
            return
        self.data.time = self._steps * dt
        # The pad's silicone and the sensor's sampling average the period's forces.
        self._taxel_forces = self._spread_over_taxels(samples)
        self._tactile = self.tactile_model.read(self._taxel_forces)

    def step_period(self, step_callback: Callable[[float], None] | None = None,
                    callback_every: int = 1) -> SensorReadings:
        """The simulator's loop step: one control period with the targets set, then readings.

        hand_sim_node and the batch engine both step the hand with this; see
        step_control_period for the callback.
        """
        self.step_control_period(step_callback=step_callback, callback_every=callback_every)
        return self.readings()

    def readings(self) -> SensorReadings:
        """Every sensor stream's values now (end of the last control period)."""
        return SensorReadings(
            time=self.time, joint_positions=self.joint_positions(),
            joint_velocities=self.joint_velocities(), motor_positions=self.motor_positions(),
            motor_velocities=self.motor_velocities(), motor_efforts=self.motor_efforts(),
            tactile=self.tactile(), base_pose=self.base_pose(),
            object_poses=self.object_poses())

    def _spread_over_taxels(self, samples: list) -> np.ndarray:
        """Normal force (3, 12) N on each taxel, averaged over the steps' sensordata samples.

        Each pad contact's normal force spreads over the taxels with a Gaussian of its
        distance to them (the silicone's spread, ModelOptions.taxel_spread), so that
        the reading does not depend on where MuJoCo puts the contact point.
        """
        # A sample holds the pads' sensors only, finger after finger (mjcf.hand_xml).
        per_pad = np.asarray(samples).reshape(len(samples), len(self.hand.finger_names), -1)
        slots = per_pad[:, :, :PAD_SLOTS_WIDTH].reshape(
            per_pad.shape[:2] + (PAD_CONTACT_SLOTS, -1))     # found, force (3), pos (3)
        # Every slot's first value is the number of contacts found; the unused are zero.
        used = np.arange(PAD_CONTACT_SLOTS) < slots[:, :, :1, 0]
        forces = np.zeros((len(self.hand.finger_names),
                           len(self.hand.fingertip.taxel_positions)))
        if not used.any():
            return forces
        steps, fingers, _ = used.nonzero()
        contacts = slots[used]
        pads = per_pad[steps, fingers, PAD_SLOTS_WIDTH:]    # origin (3), axes (3 x 3), world
        # With elliptic cones a contact's first force component is its normal force.
        normal = contacts[:, 1]
        offsets = contacts[:, 4:7] - pads[:, :3]
        axes = pads[:, 3:].reshape(-1, 3, 3)
        local = np.einsum('ni,nji->nj', offsets, axes)
        distance2 = np.sum((local[:, None, :] - self.hand.fingertip.taxel_positions) ** 2,
                           axis=-1)
        spread = self.config.model.taxel_spread
        np.add.at(forces, fingers, normal[:, None] * np.exp(-distance2 / (2.0 * spread ** 2)))
        return forces / len(samples)

    def _divergences(self) -> int:
        return sum(int(self.data.warning[w].number) for w in _DIVERGENCE_WARNINGS)

    # Sensors ---------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Sim time (s) since the simulator started."""
        return float(self.data.time)

    @property
    def steps_per_period(self) -> int:
        """Physics steps in one control period."""
        return self._steps_per_period

    def joint_positions(self) -> np.ndarray:
        """Joint angles (11,) rad in hand.joint_names order (the Hall sensors)."""
        return self.data.qpos[self._joint_qpos].copy()

    def joint_velocities(self) -> np.ndarray:
        """Joint velocities (11,) rad/s."""
        return self.data.qvel[self._joint_dof].copy()

    def motor_positions(self) -> np.ndarray:
        """Motor encoder angles (8,) rad; a distal motor reads tendon length / r_m."""
        return (self.data.actuator_length - self._ctrl_offset) / self._ctrl_gain

    def motor_velocities(self) -> np.ndarray:
        """Motor velocities (8,) rad/s."""
        return self.data.actuator_velocity / self._ctrl_gain

    def motor_efforts(self) -> np.ndarray:
        """Motor torques (8,) N m at the motor shaft (a distal motor: tendon force * r_m)."""
        return self.data.actuator_force * self._ctrl_gain

    def motor_setpoints(self) -> np.ndarray:
        """The rate-limited set-points (8,) rad the servos follow now."""
        return self._setpoints.copy()

    def motor_targets(self) -> np.ndarray:
        """The last commanded motor targets (8,) rad, after clipping."""
        return self._targets.copy()

    def tactile_forces(self) -> np.ndarray:
        """Normal force (3, 12) N on each taxel over the last control period, no noise."""
        return self._taxel_forces.copy()

    def tactile(self) -> np.ndarray:
        """8-bit taxel readings (3, 12) uint8 sampled at the end of the last control period."""
        return self._tactile.copy()

    def object_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Object id -> (position (3,) m, quaternion (4,) xyzw), world frame."""
        return {obj.id: (self.data.xpos[body].copy(), _xyzw(self.data.xquat[body]))
                for obj, body in zip(self._objects, self._object_bodies)}

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The wrist (palm frame) pose: position (3,) m, quaternion (4,) xyzw, world frame."""
        return (self.data.xpos[self._base_body].copy(),
                _xyzw(self.data.xquat[self._base_body]))

    def base_target(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the arm is taking the wrist (the command plus its error)."""
        return self._base_target_position.copy(), _xyzw(self._base_target_quat)

    def site_position(self, name: str) -> np.ndarray:
        """World position (3,) m of a model site, e.g. 'index_tip' or 'thumb_taxel_4'."""
        return self.data.site(name).xpos.copy()

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised since the last reset: name -> count (empty if none)."""
        return {mujoco.mjtWarning(i).name: int(self.data.warning[i].number)
                for i in range(len(self.data.warning)) if self.data.warning[i].number > 0}

    # Rendering -------------------------------------------------------------------------

    def render(self, path: str | pathlib.Path, width: int = 640, height: int = 480,
               camera: str = '') -> None:
        """Write a PNG of the scene from a model camera ('' = overview).

        ValueError for a bad size or unknown camera, RuntimeError if rendering fails.
        """
        camera = camera or OVERVIEW_CAMERA
        if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise ValueError(f'unknown camera {camera!r}')
        limits = (self.model.vis.global_.offwidth, self.model.vis.global_.offheight)
        if not (0 < width <= limits[0] and 0 < height <= limits[1]):
            raise ValueError(f'image size {width} x {height} must be within 1 x 1 and '
                             f'{limits[0]} x {limits[1]}')
        try:
            renderer = mujoco.Renderer(self.model, height, width)
        except Exception as error:  # GL context creation raises backend-specific types
            raise RuntimeError(f'no offscreen renderer (MUJOCO_GL='
                               f'{os.environ.get("MUJOCO_GL", "")}): {error}') from error
        try:
            renderer.update_scene(self.data, camera=camera)
            pixels = renderer.render()
        except Exception as error:
            raise RuntimeError(f'rendering failed: {error}') from error
        finally:
            renderer.close()
        try:
            write_png(path, pixels)
        except OSError as error:
            raise RuntimeError(f'cannot write {path}: {error}') from error

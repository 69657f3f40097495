"""The right iCub hand as data: geometry, joints, motors and couplings.

Everything is loaded from ``right_hand.yaml`` beside this module; no other file
states a dimension of the hand. Arrays are numpy, in the ``palm`` frame, in m and
rad. Functions that take joint angles broadcast over leading dimensions.
"""

from dataclasses import dataclass
import importlib.resources
import pathlib

import numpy as np
import yaml

DEFAULT_DESCRIPTION = 'right_hand.yaml'


def _unit(vector) -> np.ndarray:
    vector = np.asarray(vector, dtype=float)
    norm = np.linalg.norm(vector)
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f'axis {vector.tolist()} has no direction')
    return vector / norm


def rotate(axis: np.ndarray, angle, vector: np.ndarray) -> np.ndarray:
    """Rotate vector (3,) about the unit axis (3,) by angle (...) rad (Rodrigues)."""
    angle = np.asarray(angle, dtype=float)[..., None]
    cos, sin = np.cos(angle), np.sin(angle)
    return (vector * cos + np.cross(axis, vector) * sin
            + axis * np.dot(axis, vector) * (1.0 - cos))


@dataclass(frozen=True)
class Motor:
    """One actuated motor: range (rad) and speed limit (rad/s)."""

    name: str
    lower: float
    upper: float
    max_velocity: float


@dataclass(frozen=True)
class DistalCoupling:
    """Tendon over joints 2 and 3 with a return spring on each (eqs. 5, 9, 11)."""

    pulley_radii: np.ndarray          # (2,) m: r_2, r_3
    motor_pulley_radius: float        # m: r_m
    spring_stiffness: np.ndarray      # (2,) N m/rad: k_2, k_3

    def free_motion_joints(self, motor) -> np.ndarray:
        """Joint angles (..., 2) rad of joints 2, 3 for a distal motor angle (...), eq. (11).

        With no contact the tendon tension F balances the springs, k_i q_i = r_i F,
        and the tendon length r_2 q_2 + r_3 q_3 equals r_m * motor.
        """
        motor = np.asarray(motor, dtype=float)
        compliance = self.pulley_radii / self.spring_stiffness
        share = compliance * self.motor_pulley_radius / np.dot(self.pulley_radii, compliance)
        return motor[..., None] * share

    def motor_from_joints(self, q2, q3) -> np.ndarray:
        """Distal motor angle (...) rad that puts the tendon at the length of joints q2, q3."""
        r2, r3 = self.pulley_radii
        return (r2 * np.asarray(q2) + r3 * np.asarray(q3)) / self.motor_pulley_radius


@dataclass(frozen=True)
class Fingertip:
    """The tactile pad on the distal link and its 12 taxels.

    Taxel positions and normals are in the distal link frame: x along the link
    from the distal joint, y the pad normal (the flexion direction), z the
    flexion axis.
    """

    pad_length: float
    taxel_positions: np.ndarray       # (12, 3) m
    taxel_normals: np.ndarray         # (12, 3)
    taxel_radius: float


@dataclass(frozen=True)
class Finger:
    """One finger: an optional theta0 joint, then a planar 3-link flexion chain."""

    name: str
    theta0_joint: str | None
    theta0_motor: str | None
    theta0_origin: np.ndarray         # (3,) m
    theta0_axis: np.ndarray           # (3,)
    theta0_range: tuple[float, float]
    theta0_motor_offset: float        # theta0 = offset + gain * motor
    theta0_motor_gain: float
    flexion_origin: np.ndarray        # (3,) m, at theta0 = 0
    extension_direction: np.ndarray   # (3,) u at theta0 = 0
    flexion_axis: np.ndarray          # (3,) a at theta0 = 0
    link_lengths: np.ndarray          # (3,) m
    joint_names: tuple[str, str, str]
    joint_ranges: np.ndarray          # (3, 2) rad
    proximal_motor: str
    distal_motor: str
    coupling: DistalCoupling
    phalanx_radius: float

    @property
    def motor_names(self) -> tuple[str, ...]:
        """Motors that move this finger, theta0 motor first where there is one."""
        own = (self.proximal_motor, self.distal_motor)
        return ((self.theta0_motor,) + own) if self.theta0_motor else own

    def flexion_frame(self, theta0=0.0):
        """Origin, u, n, a (each (..., 3)) of the flexion plane for theta0 (...) rad.

        u is the extended finger's direction, a the flexion axis and n = a x u
        the direction in which the tip moves as the finger starts to flex.
        """
        theta0 = np.asarray(theta0, dtype=float)
        origin = self.theta0_origin + rotate(
            self.theta0_axis, theta0, self.flexion_origin - self.theta0_origin)
        u = rotate(self.theta0_axis, theta0, self.extension_direction)
        a = rotate(self.theta0_axis, theta0, self.flexion_axis)
        return origin, u, np.cross(a, u), a

    def joint_positions(self, theta0, q) -> np.ndarray:
        """Positions (..., 4, 3) m of joints 1, 2, 3 and the tip, eq. (3).

        theta0 (...) rad; q (..., 3) rad, the flexion joints 1-3.
        """
        origin, u, n, _ = self.flexion_frame(theta0)
        link_angles = np.cumsum(np.asarray(q, dtype=float), axis=-1)     # (..., 3)
        steps = (np.cos(link_angles)[..., None] * u[..., None, :]
                 + np.sin(link_angles)[..., None] * n[..., None, :])      # (..., 3, 3)
        steps = steps * self.link_lengths[:, None]
        return np.concatenate(
            [origin[..., None, :], origin[..., None, :] + np.cumsum(steps, axis=-2)], axis=-2)

    def link_rotations(self, theta0, q) -> np.ndarray:
        """Orientations (..., 3, 3, 3) of links 1-3: columns link direction, pad normal, a."""
        _, u, n, a = self.flexion_frame(theta0)
        link_angles = np.cumsum(np.asarray(q, dtype=float), axis=-1)[..., None]
        x = np.cos(link_angles) * u[..., None, :] + np.sin(link_angles) * n[..., None, :]
        y = -np.sin(link_angles) * u[..., None, :] + np.cos(link_angles) * n[..., None, :]
        z = np.broadcast_to(a[..., None, :], x.shape)
        return np.stack([x, y, z], axis=-1)

    def theta0_from_motor(self, motor) -> np.ndarray:
        """theta0 (...) rad for a theta0 motor angle (...); 0 for a finger without one."""
        return self.theta0_motor_offset + self.theta0_motor_gain * np.asarray(motor, dtype=float)

    def motor_from_theta0(self, theta0) -> np.ndarray:
        """The theta0 motor angle (...) rad that sets theta0 (...)."""
        if self.theta0_motor is None:
            raise ValueError(f'finger {self.name!r} has no theta0 motor')
        theta0 = np.asarray(theta0, dtype=float)
        return (theta0 - self.theta0_motor_offset) / self.theta0_motor_gain


@dataclass(frozen=True)
class HandDescription:
    """The whole hand: fingers, motors (in command order), palm and fingertips."""

    fingers: dict[str, Finger]
    motors: tuple[Motor, ...]
    palm_center: np.ndarray           # (3,) m
    palm_size: np.ndarray             # (3,) m, full extents
    fingertip: Fingertip

    @property
    def finger_names(self) -> tuple[str, ...]:
        """Finger names in description order (thumb, index, middle)."""
        return tuple(self.fingers)

    @property
    def motor_names(self) -> tuple[str, ...]:
        """Motor names in the order of every motor-space vector."""
        return tuple(m.name for m in self.motors)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every hand joint: per finger its theta0 joint (if any), then joints 1-3."""
        names = []
        for finger in self.fingers.values():
            if finger.theta0_joint:
                names.append(finger.theta0_joint)
            names.extend(finger.joint_names)
        return tuple(names)

    def motor(self, name: str) -> Motor:
        """The motor called name; ValueError naming it if there is none."""
        for motor in self.motors:
            if motor.name == name:
                return motor
        raise ValueError(f'unknown motor {name!r}; known: {", ".join(self.motor_names)}')

    def motor_index(self, name: str) -> int:
        """Position of a motor in motor-space vectors."""
        return self.motor_names.index(self.motor(name).name)

    def free_motion_joints(self, motors) -> np.ndarray:
        """Joint angles (..., len(joint_names)) for motor angles (..., len(motor_names)).

        The distal joints follow the free-motion coupling of eq. (11).
        """
        motors = np.asarray(motors, dtype=float)
        columns = []
        for finger in self.fingers.values():
            if finger.theta0_motor:
                columns.append(finger.theta0_from_motor(
                    motors[..., self.motor_index(finger.theta0_motor)]))
            columns.append(motors[..., self.motor_index(finger.proximal_motor)])
            distal = finger.coupling.free_motion_joints(
                motors[..., self.motor_index(finger.distal_motor)])
            columns.extend([distal[..., 0], distal[..., 1]])
        return np.stack(columns, axis=-1)


def _finger(name: str, data: dict, coupling: DistalCoupling, radius: float) -> Finger:
    theta0 = data.get('theta0')
    flexion_origin = np.asarray(data['flexion_origin'], dtype=float)
    u = _unit(data['extension_direction'])
    a = _unit(data['flexion_axis'])
    if abs(np.dot(u, a)) > 1e-9:
        raise ValueError(f'finger {name!r}: flexion_axis is not perpendicular to '
                         'extension_direction')
    return Finger(
        name=name,
        theta0_joint=theta0['joint'] if theta0 else None,
        theta0_motor=theta0['motor'] if theta0 else None,
        theta0_origin=np.asarray(theta0['origin'], dtype=float) if theta0 else flexion_origin,
        theta0_axis=_unit(theta0['axis']) if theta0 else a,
        theta0_range=tuple(theta0['range']) if theta0 else (0.0, 0.0),
        theta0_motor_offset=float(theta0['motor_offset']) if theta0 else 0.0,
        theta0_motor_gain=float(theta0['motor_gain']) if theta0 else 0.0,
        flexion_origin=flexion_origin,
        extension_direction=u,
        flexion_axis=a,
        link_lengths=np.asarray(data['link_lengths'], dtype=float),
        joint_names=tuple(data['joints']),
        joint_ranges=np.asarray(data['joint_ranges'], dtype=float),
        proximal_motor=data['proximal_motor'],
        distal_motor=data['distal_motor'],
        coupling=coupling,
        phalanx_radius=radius,
    )


def _fingertip(data: dict, radius: float, distal_length: float) -> Fingertip:
    """Taxels on the pad's surface: rows at arc lengths from the fingertip's end pole.

    The distal capsule ends in a hemisphere of the phalanx radius beyond the link's
    end: a row within a quarter arc (pi r / 2) of the pole lies on that cap, a farther
    one on the cylinder, so that the pad's taxels cover its rounded end as well.
    """
    positions, normals = [], []
    quarter = np.pi * radius / 2.0
    for from_tip in data['taxel_rows_from_tip']:
        for angle in data['taxel_column_angles']:
            around = np.array([0.0, np.cos(angle), np.sin(angle)])
            if from_tip <= quarter:
                polar = from_tip / radius                 # angle from the link's axis
                normal = np.cos(polar) * np.array([1.0, 0.0, 0.0]) + np.sin(polar) * around
                centre = np.array([distal_length, 0.0, 0.0])
            else:
                normal = around
                centre = np.array([distal_length - (from_tip - quarter), 0.0, 0.0])
            positions.append(centre + radius * normal)
            normals.append(normal)
    return Fingertip(pad_length=float(data['pad_length']),
                     taxel_positions=np.array(positions),
                     taxel_normals=np.array(normals),
                     taxel_radius=float(data['taxel_radius']))


def load_hand(path: str | pathlib.Path | None = None) -> HandDescription:
    """Load a hand description; the packaged right hand when path is None."""
    if path is None:
        text = importlib.resources.files(__package__).joinpath(DEFAULT_DESCRIPTION).read_text()
    else:
        text = pathlib.Path(path).read_text()
    data = yaml.safe_load(text)
    coupling_data = data['distal_coupling']
    coupling = DistalCoupling(
        pulley_radii=np.asarray(coupling_data['pulley_radii'], dtype=float),
        motor_pulley_radius=float(coupling_data['motor_pulley_radius']),
        spring_stiffness=np.asarray(coupling_data['spring_stiffness'], dtype=float))
    radius = float(data['phalanx_radius'])
    fingers = {name: _finger(name, finger, coupling, radius)
               for name, finger in data['fingers'].items()}
    distal_lengths = {float(f.link_lengths[2]) for f in fingers.values()}
    if len(distal_lengths) != 1:
        raise ValueError('every finger must share one distal link length for one fingertip model')
    motors = tuple(Motor(m['name'], float(m['range'][0]), float(m['range'][1]),
                         float(m['max_velocity'])) for m in data['motors'])
    hand = HandDescription(
        fingers=fingers, motors=motors,
        palm_center=np.asarray(data['palm']['center'], dtype=float),
        palm_size=np.asarray(data['palm']['size'], dtype=float),
        fingertip=_fingertip(data['fingertip'], radius, distal_lengths.pop()))
    for finger in fingers.values():
        for motor in finger.motor_names:
            hand.motor(motor)
    return hand

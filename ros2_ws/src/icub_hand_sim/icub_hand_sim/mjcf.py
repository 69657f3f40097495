"""MJCF text of the hand and its scenes, generated from the hand description.

Every dimension of the hand comes from ``icub_hand_description.load_hand()``; this
module adds only simulation choices (gains, contact softness, friction), gathered
in ``ModelOptions``. The scene files include the hand file, as in
mujoco_menagerie; ``compile_scene`` compiles them in memory, with no file.

Actuators are in motor order (``hand.motor_names``): theta0 motors drive their
theta0 joint, proximal motors joint 1, and each distal motor a position servo on a
fixed tendon over joints 2 and 3 whose target length is r_m * motor (eqs. 5, 9).
Joints 2 and 3 have return springs, so the coupling of eq. (11) and the compliance
on contact come out of the physics.
"""

from dataclasses import dataclass
import pathlib

from icub_hand_description import HandDescription, octagonal_prism_vertices
import mujoco
import numpy as np

from icub_hand_sim.scene import DEFAULT_DENSITY, SceneObjectSpec, STANDARD_SCENES

HAND_FILE = 'right_hand.xml'
OVERVIEW_CAMERA = 'overview'
TARGET_BODY = 'hand_target'
BASE_BODY = 'hand_base'
# Collision bits: hand geoms collide with objects and the table, never with each other.
_HAND_CONTYPE, _HAND_CONAFFINITY = 2, 1
_WORLD_CONTYPE, _WORLD_CONAFFINITY = 1, 3
# Contacts a pad's sensor reports per physics step: a capsule touches an object or the
# table at one or two points each. A slot holds found (1), force (3) and pos (3).
PAD_CONTACT_SLOTS = 8
PAD_SLOTS_WIDTH = 7 * PAD_CONTACT_SLOTS
# Each pad's sensors, in sensordata order: its contacts, its origin and axes (world).
PAD_SENSOR_QUANTITIES = ('contacts', 'pos', 'xaxis', 'yaxis', 'zaxis')


@dataclass(frozen=True)
class ModelOptions:
    """Simulation choices of the model (est.; README.md says why each value)."""

    timestep: float = 0.002                   # s
    noslip_iterations: int = 3                # passes removing the soft contacts' friction creep
    joint_armature: float = 2e-5              # kg m^2, reflected motor inertia
    joint_damping: float = 0.002              # N m s/rad
    joint_kp: float = 2.0                     # N m/rad, theta0 and proximal servos
    joint_kv: float = 0.03                    # N m s/rad
    joint_force_limit: float = 0.2            # N m
    tendon_kp: float = 20000.0                # N/m, distal servo on the tendon length
    tendon_kv: float = 60.0                   # N s/m
    tendon_force_limit: float = 12.0          # N
    hand_density: float = 1000.0              # kg/m^3
    link_friction: float = 0.8
    pad_friction: float = 1.2                 # silicone
    pad_solref: tuple = (0.005, 1.0)          # s, damping ratio
    pad_solimp: tuple = (0.85, 0.95, 0.003)   # soft pad: impedance over 3 mm
    taxel_spread: float = 0.0035              # m, silicone spread of a contact over taxels
    base_weld_solref: tuple = (0.01, 1.0)     # s, damping ratio
    rigid_solref: tuple = (0.004, 1.0)        # s, damping ratio: links, palm, table, objects
    joint_limit_solref: tuple = (0.004, 1.0)  # s, damping ratio: stiff joint end stops
    object_friction: float = 0.5              # wood
    table_friction: float = 0.6
    table_size: tuple = (0.6, 0.6, 0.04)      # m, full extents; top at z = 0


def _v(values) -> str:
    return ' '.join(f'{float(x) + 0.0:.9g}' for x in np.ravel(values))   # no '-0'


def _xyaxes(rotation: np.ndarray) -> str:
    return _v(np.concatenate([rotation[:, 0], rotation[:, 1]]))


def _finger_xml(hand: HandDescription, name: str, indent: str) -> list[str]:
    finger = hand.fingers[name]
    lines = []
    pad = indent
    if finger.theta0_joint:
        lines.append(f'{pad}<body name="{name}_base" pos="{_v(finger.theta0_origin)}" '
                     'gravcomp="1">')
        lines.append(f'{pad}  <joint name="{finger.theta0_joint}" class="theta0" '
                     f'axis="{_v(finger.theta0_axis)}" range="{_v(finger.theta0_range)}"/>')
        pad += '  '
        link1_pos = finger.flexion_origin - finger.theta0_origin
    else:
        link1_pos = finger.flexion_origin
    rotation = finger.link_rotations(0.0, np.zeros(3))[0]
    positions = [link1_pos, (finger.link_lengths[0], 0, 0), (finger.link_lengths[1], 0, 0)]
    for link in range(3):
        attributes = f'pos="{_v(positions[link])}"'
        if link == 0:
            attributes += f' xyaxes="{_xyaxes(rotation)}"'
        lines.append(f'{pad}<body name="{name}_link{link + 1}" {attributes} gravcomp="1">')
        spring = ('' if link == 0 else
                  f' stiffness="{_v(finger.coupling.spring_stiffness[link - 1])}"')
        lines.append(f'{pad}  <joint name="{finger.joint_names[link]}" '
                     f'class="{"proximal" if link == 0 else "distal"}"{spring} '
                     f'range="{_v(finger.joint_ranges[link])}"/>')
        lines.append(f'{pad}  <geom name="{name}_link{link + 1}" '
                     f'class="{"pad" if link == 2 else "link"}" '
                     f'size="{_v(finger.phalanx_radius)}" '
                     f'fromto="0 0 0 {_v(finger.link_lengths[link])} 0 0"/>')
        pad += '  '
    lines.append(f'{pad}<site name="{name}_tip" pos="{_v((finger.link_lengths[2], 0, 0))}"/>')
    for index, position in enumerate(hand.fingertip.taxel_positions):
        lines.append(f'{pad}<site name="{name}_taxel_{index}" class="taxel" '
                     f'pos="{_v(position)}"/>')
    for _ in range(3):
        pad = pad[:-2]
        lines.append(f'{pad}</body>')
    if finger.theta0_joint:
        lines.append(f'{indent}</body>')
    return lines


def hand_xml(hand: HandDescription, options: ModelOptions = ModelOptions(),
             base_position=(0.0, 0.0, 0.15), base_quat_xyzw=(1.0, 0.0, 0.0, 0.0)) -> str:
    """The hand file: palm on a free body welded to a mocap target, fingers, sensors."""
    o = options
    x, y, z, w = base_quat_xyzw
    base_pose = f'pos="{_v(base_position)}" quat="{_v((w, x, y, z))}"'
    lines = [
        '<mujoco model="icub_right_hand">',
        '  <!-- Generated by icub_hand_sim.mjcf from icub_hand_description; do not edit. -->',
        # The theta0 bodies carry no geom: bound their mass instead of inventing a part.
        '  <compiler angle="radian" autolimits="true" boundmass="0.001" boundinertia="1e-8"/>',
        f'  <option timestep="{_v(o.timestep)}" integrator="implicitfast" cone="elliptic" '
        f'impratio="10" noslip_iterations="{o.noslip_iterations}"/>',
        '  <default>',
        '    <default class="icub_hand">',
        f'      <joint type="hinge" armature="{_v(o.joint_armature)}" '
        f'damping="{_v(o.joint_damping)}" solreflimit="{_v(o.joint_limit_solref)}" '
        'limited="true"/>',
        f'      <geom contype="{_HAND_CONTYPE}" conaffinity="{_HAND_CONAFFINITY}" '
        f'density="{_v(o.hand_density)}" friction="{_v(o.link_friction)} 0.005 0.0001" '
        f'solref="{_v(o.rigid_solref)}" rgba="0.75 0.75 0.78 1"/>',
        f'      <site size="{_v(hand.fingertip.taxel_radius / 2)}" group="4"/>',
        '      <default class="theta0"/>',
        '      <default class="proximal"><joint axis="0 0 1"/></default>',
        '      <default class="distal"><joint axis="0 0 1" springref="0"/></default>',
        '      <default class="link"><geom type="capsule"/></default>',
        '      <default class="pad"><geom type="capsule" condim="4" '
        f'priority="1" friction="{_v(o.pad_friction)} 0.005 0.0001" '
        f'solref="{_v(o.pad_solref)}" solimp="{_v(o.pad_solimp)}" '
        'rgba="0.2 0.2 0.22 1"/></default>',
        f'      <default class="taxel"><site type="sphere" '
        f'size="{_v(hand.fingertip.taxel_radius)}" '
        'rgba="0.9 0.5 0.1 0.5"/></default>',
        '    </default>',
        '  </default>',
        '  <worldbody>',
        f'    <body name="{TARGET_BODY}" mocap="true" {base_pose}/>',
        f'    <body name="{BASE_BODY}" childclass="icub_hand" {base_pose} gravcomp="1">',
        f'      <freejoint name="{BASE_BODY}"/>',
        f'      <geom name="palm" type="box" pos="{_v(hand.palm_center)}" '
        f'size="{_v(hand.palm_size / 2.0)}"/>',
    ]
    for name in hand.finger_names:
        lines.extend(_finger_xml(hand, name, '      '))
    lines += ['    </body>', '  </worldbody>', '  <equality>',
              f'    <weld name="arm" body1="{TARGET_BODY}" body2="{BASE_BODY}" '
              f'relpose="0 0 0 1 0 0 0" solref="{_v(o.base_weld_solref)}"/>',
              '  </equality>', '  <tendon>']
    for name, finger in hand.fingers.items():
        r2, r3 = finger.coupling.pulley_radii
        lines += [f'    <fixed name="{name}_tendon">',
                  f'      <joint joint="{finger.joint_names[1]}" coef="{_v(r2)}"/>',
                  f'      <joint joint="{finger.joint_names[2]}" coef="{_v(r3)}"/>',
                  '    </fixed>']
    lines += ['  </tendon>', '  <actuator>']
    for motor in hand.motors:
        lines.append('    ' + _actuator_xml(hand, motor.name, o))
    # Taxels are read from the pad's contact forces (simulator.py), not touch sensors:
    # a capsule touches at one or two points, which a touch site's volume often misses.
    # MuJoCo's contact sensors collect those forces and points in every physics step,
    # and frame sensors the pad's pose, so that a step's sample is one array.
    lines += ['  </actuator>', '  <sensor>']
    for name in hand.finger_names:
        pad = f'{name}_link3'
        lines.append(f'    <contact name="{pad_sensor(name, "contacts")}" geom1="{pad}" '
                     f'num="{PAD_CONTACT_SLOTS}" data="found force pos"/>')
        lines.append(f'    <framepos name="{pad_sensor(name, "pos")}" objtype="xbody" '
                     f'objname="{pad}"/>')
        for axis in 'xyz':
            lines.append(f'    <frame{axis}axis name="{pad_sensor(name, axis + "axis")}" '
                         f'objtype="xbody" objname="{pad}"/>')
    lines += ['  </sensor>', '</mujoco>', '']
    return '\n'.join(lines)


def pad_sensor(finger: str, quantity: str) -> str:
    """Name of a pad's sensor: quantity 'contacts', 'pos', 'xaxis', 'yaxis' or 'zaxis'."""
    return f'{finger}_pad_{quantity}'


def _actuator_xml(hand: HandDescription, motor_name: str, o: ModelOptions) -> str:
    motor = hand.motor(motor_name)
    for name, finger in hand.fingers.items():
        if motor_name == finger.theta0_motor:
            ends = finger.theta0_from_motor(np.array([motor.lower, motor.upper]))
            return (f'<position name="{motor_name}" joint="{finger.theta0_joint}" '
                    f'kp="{_v(o.joint_kp)}" kv="{_v(o.joint_kv)}" '
                    f'ctrlrange="{_v(np.sort(ends))}" '
                    f'forcerange="{_v((-o.joint_force_limit, o.joint_force_limit))}"/>')
        if motor_name == finger.proximal_motor:
            return (f'<position name="{motor_name}" joint="{finger.joint_names[0]}" '
                    f'kp="{_v(o.joint_kp)}" kv="{_v(o.joint_kv)}" '
                    f'ctrlrange="{_v((motor.lower, motor.upper))}" '
                    f'forcerange="{_v((-o.joint_force_limit, o.joint_force_limit))}"/>')
        if motor_name == finger.distal_motor:
            r_m = finger.coupling.motor_pulley_radius
            return (f'<position name="{motor_name}" tendon="{name}_tendon" '
                    f'kp="{_v(o.tendon_kp)}" kv="{_v(o.tendon_kv)}" '
                    f'ctrlrange="{_v((r_m * motor.lower, r_m * motor.upper))}" '
                    f'forcerange="{_v((-o.tendon_force_limit, o.tendon_force_limit))}"/>')
    raise ValueError(f'motor {motor_name!r} drives no finger of the description')


def _object_xml(obj: SceneObjectSpec, options: ModelOptions) -> tuple[list[str], list[str]]:
    """Asset lines and body lines of one free object."""
    x, y, z, w = obj.quat_xyzw
    inertial = f'mass="{_v(obj.mass)}"' if obj.mass > 0.0 else f'density="{_v(DEFAULT_DENSITY)}"'
    friction = obj.friction if obj.friction > 0.0 else options.object_friction
    common = (f'name="{obj.id}" contype="{_WORLD_CONTYPE}" conaffinity="{_WORLD_CONAFFINITY}" '
              f'{inertial} friction="{_v(friction)} 0.005 0.0001" '
              f'solref="{_v(options.rigid_solref)}" rgba="0.8 0.6 0.35 1"')
    assets = []
    if obj.shape == 'box':
        geom = f'<geom type="box" size="{_v(np.asarray(obj.size) / 2.0)}" {common}/>'
    else:
        if obj.shape == 'octagonal_prism':
            vertices = octagonal_prism_vertices(obj.size[0], obj.size[2])
            assets.append(f'    <mesh name="{obj.id}" inertia="convex" '
                          f'vertex="{_v(vertices)}"/>')
        else:
            vertices, faces = load_mesh(obj.mesh_path)
            assets.append(f'    <mesh name="{obj.id}" inertia="convex" vertex="{_v(vertices)}" '
                          f'face="{" ".join(str(int(i)) for i in np.ravel(faces))}"/>')
        geom = f'<geom type="mesh" mesh="{obj.id}" {common}/>'
    body = [f'    <body name="{obj.id}" pos="{_v(obj.position)}" quat="{_v((w, x, y, z))}">',
            f'      <freejoint name="{obj.id}"/>',
            f'      {geom}',
            '    </body>']
    return assets, body


def load_mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, 3) m and triangles (M, 3) of an STL/OBJ/PLY file; ValueError if unusable."""
    import trimesh

    file = pathlib.Path(path)
    if not file.is_file():
        raise ValueError(f'mesh_path {path!r} is not a readable file')
    try:
        mesh = trimesh.load(file, force='mesh')
    except Exception as error:  # trimesh raises many types on bad files
        raise ValueError(f'mesh_path {path!r} could not be read: {error}') from error
    vertices = np.asarray(getattr(mesh, 'vertices', ()), dtype=float)
    faces = np.asarray(getattr(mesh, 'faces', ()), dtype=int)
    if vertices.ndim != 2 or len(vertices) < 4 or len(faces) < 4 \
            or not np.all(np.isfinite(vertices)):
        raise ValueError(f'mesh_path {path!r} holds no usable triangle mesh')
    extent = np.ptp(vertices, axis=0)
    if np.min(extent) <= 0.0 or np.max(extent) > 2.0:
        raise ValueError(f'mesh_path {path!r}: extents {extent.tolist()} m are flat or larger '
                         'than 2 m (is the file in metres?)')
    return vertices, faces


def scene_xml(objects=(), options: ModelOptions = ModelOptions(), name: str = 'scene') -> str:
    """A scene file: the hand file included, light, camera, the table and objects."""
    assets, bodies = [], []
    ids = [obj.id for obj in objects]
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        raise ValueError(f'object ids must be unique; repeated: {", ".join(duplicates)}')
    reserved = {TARGET_BODY, BASE_BODY, 'table', 'world'}
    for obj in objects:
        if obj.id in reserved or obj.id.startswith(('thumb_', 'index_', 'middle_')):
            raise ValueError(f'object id {obj.id!r} is reserved by the model')
        obj_assets, obj_body = _object_xml(obj, options)
        assets += obj_assets
        bodies += obj_body
    table = np.asarray(options.table_size, dtype=float)
    lines = [
        f'<mujoco model="icub_hand_{name}">',
        '  <!-- Generated by icub_hand_sim.mjcf from icub_hand_description; do not edit. -->',
        f'  <include file="{HAND_FILE}"/>',
        '  <statistic center="0 0 0.06" extent="0.3"/>',
        '  <visual>',
        '    <global offwidth="1280" offheight="960" azimuth="150" elevation="-25"/>',
        '    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>',
        '  </visual>',
        '  <asset>',
        '    <material name="table" rgba="0.45 0.5 0.55 1"/>',
        *assets,
        '  </asset>',
        '  <worldbody>',
        '    <light pos="0 0 1.0" dir="0 0 -1" directional="true"/>',
        f'    <camera name="{OVERVIEW_CAMERA}" pos="0.3 -0.3 0.3" '
        'xyaxes="0.7071068 0.7071068 0 -0.4082483 0.4082483 0.8164966"/>',
        f'    <geom name="table" type="box" pos="{_v((0.0, 0.0, -table[2] / 2.0))}" '
        f'size="{_v(table / 2.0)}" material="table" contype="{_WORLD_CONTYPE}" '
        f'conaffinity="{_WORLD_CONAFFINITY}" friction="{_v(options.table_friction)} 0.005 '
        f'0.0001" solref="{_v(options.rigid_solref)}"/>',
        *bodies,
        '  </worldbody>',
        '</mujoco>',
        '',
    ]
    return '\n'.join(lines)


def compile_scene(hand: HandDescription, objects=(), options: ModelOptions = ModelOptions(),
                  base_position=(0.0, 0.0, 0.15),
                  base_quat_xyzw=(1.0, 0.0, 0.0, 0.0)) -> mujoco.MjModel:
    """Compile the scene with objects in memory; ValueError with MuJoCo's reason on failure."""
    xml = scene_xml(objects, options)
    hand_file = hand_xml(hand, options, base_position, base_quat_xyzw)
    try:
        return mujoco.MjModel.from_xml_string(xml, {HAND_FILE: hand_file.encode()})
    except ValueError as error:
        raise ValueError(f'the scene does not compile: {error}') from error


def model_files(hand: HandDescription, options: ModelOptions = ModelOptions()) -> dict[str, str]:
    """File name -> text of the model folder: the hand file and every standard scene."""
    files = {HAND_FILE: hand_xml(hand, options)}
    for name, objects in STANDARD_SCENES.items():
        files[f'{name}.xml'] = scene_xml(objects, options, name)
    return files


def write_model_files(folder: str | pathlib.Path) -> None:
    """Regenerate the model folder's XML files from the packaged description."""
    from icub_hand_description import load_hand

    for name, text in model_files(load_hand()).items():
        (pathlib.Path(folder) / name).write_text(text)


if __name__ == '__main__':
    import sys

    write_model_files(sys.argv[1] if len(sys.argv) > 1 else
                      pathlib.Path(__file__).resolve().parents[1] / 'model')
